#!/usr/bin/env bash
# The service on one machine: dexfly-server + dexfly-worker on an embedded SQLite database under
# DIR (default out/service), the four bundled seeds uploaded at start (once), and the dashboard
# URL printed. Ctrl-C stops both. Env: DEXFLY_BIND (default 127.0.0.1:8080), DEXFLY_WORKERS (1).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo build --release --locked -p dexfly-server -p dexfly-worker
BIN="$CARGO_TARGET_DIR/release"
DIR="${1:-out/service}"
BIND="${DEXFLY_BIND:-127.0.0.1:8080}"
WORKERS="${DEXFLY_WORKERS:-1}"
mkdir -p "$DIR"
DB="sqlite://$DIR/dexfly.db"
DATA="$DIR/data"

PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT INT TERM

: >"$DIR/server.out"
"$BIN/dexfly-server" --db "$DB" --data "$DATA" --bind "$BIND" --web web >"$DIR/server.out" 2>"$DIR/server.log" &
PIDS+=($!)
URL=""
for _ in $(seq 1 300); do # up to 30 s for the first stdout line (migrations run first)
  URL="$(sed -n 's/^dexfly-server listening on //p' "$DIR/server.out")"
  [ -n "$URL" ] && break
  kill -0 "${PIDS[0]}" 2>/dev/null || { cat "$DIR/server.log" >&2; exit 1; }
  sleep 0.1
done
[ -n "$URL" ] || { echo "dexfly-server did not start; see $DIR/server.log" >&2; exit 1; }

if [ ! -s "$DIR/token" ]; then
  (umask 077 && "$BIN/dexfly-server" --db "$DB" token create --name serve.sh >"$DIR/token")
fi
TOKEN="$(cat "$DIR/token")"

for i in $(seq 1 "$WORKERS"); do
  # --server: each worker's live lane dials this server for teleop sessions (#/teleop).
  "$BIN/dexfly-worker" --db "$DB" --data "$DATA" --id "local-$i" --server "$URL" 2>>"$DIR/worker-$i.log" &
  PIDS+=($!)
done

if [ "$(curl -fsS "$URL/api/v1/seeds")" = "[]" ]; then
  for task in grasp pour lift handover; do
    curl -fsS -X POST -H "Authorization: Bearer $TOKEN" -H "Content-Type: application/octet-stream" \
      --data-binary "@assets/seeds/$task.mcap" "$URL/api/v1/seeds?task=$task" >/dev/null
    echo "uploaded seed $task (its replay job is queued)"
  done
fi

echo "dashboard: $URL/"
echo "API docs:  $URL/api/v1/docs/   token: $DIR/token   logs: $DIR/*.log"
echo "try: curl -H \"Authorization: Bearer \$(cat $DIR/token)\" -H 'Content-Type: application/json' \\"
echo "       -d '{\"kind\":\"augment\",\"task\":\"grasp\",\"seed_ids\":[1],\"preset\":\"smoke\"}' $URL/api/v1/jobs"
wait "${PIDS[0]}"
