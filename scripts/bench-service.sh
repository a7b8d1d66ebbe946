#!/usr/bin/env bash
# Service figures for BENCHMARKS.md: requests/s and p99 of GET /api/v1/jobs (100 jobs listed) and
# trajectory download throughput on loopback, with `dexfly-server bench` (closed-loop keep-alive
# HTTP/1.1 load generator). Sets up its own temp service: one smoke augment job for a trajectory,
# then 100 queued-and-canceled jobs so the list is full. Usage: scripts/bench-service.sh [PROFILE]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
PROFILE="${1:-release}"
if [ "$PROFILE" = release ]; then
  cargo build --release --locked -p dexfly-server -p dexfly-worker
  BIN="$CARGO_TARGET_DIR/release"
else
  cargo build --locked -p dexfly-server -p dexfly-worker
  BIN="$CARGO_TARGET_DIR/debug"
fi
DIR="$(mktemp -d)"
DB="sqlite://$DIR/bench.db"
PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; rm -rf "$DIR"; }
trap cleanup EXIT INT TERM
"$BIN/dexfly-server" --db "$DB" --data "$DIR/data" --bind 127.0.0.1:0 --web web >"$DIR/server.out" 2>"$DIR/server.log" &
PIDS+=($!)
URL=""
for _ in $(seq 1 300); do
  URL="$(sed -n 's/^dexfly-server listening on //p' "$DIR/server.out")"
  [ -n "$URL" ] && break
  sleep 0.1
done
TOKEN="$("$BIN/dexfly-server" --db "$DB" token create --name bench)"
AUTH=(-H "Authorization: Bearer $TOKEN")
SEED="$(curl -fsS -X POST "${AUTH[@]}" --data-binary @assets/seeds/grasp.mcap "$URL/api/v1/seeds?task=grasp" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')"
JOB="$(curl -fsS -X POST "${AUTH[@]}" -H 'Content-Type: application/json' \
  -d "{\"kind\":\"augment\",\"task\":\"grasp\",\"seed_ids\":[$SEED],\"preset\":\"smoke\"}" "$URL/api/v1/jobs" |
  python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')"
"$BIN/dexfly-worker" --db "$DB" --data "$DIR/data" --exit-when-empty 2>"$DIR/worker.log"
for _ in $(seq 1 100); do
  ID="$(curl -fsS -X POST "${AUTH[@]}" -H 'Content-Type: application/json' \
    -d "{\"kind\":\"augment\",\"task\":\"grasp\",\"seed_ids\":[$SEED]}" "$URL/api/v1/jobs" |
    python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')"
  curl -fsS -X POST "${AUTH[@]}" "$URL/api/v1/jobs/$ID/cancel" >/dev/null
done
DS="$(curl -fsS "$URL/api/v1/jobs/$JOB" | python3 -c 'import json,sys; print(json.load(sys.stdin)["result"]["dataset_id"])')"
TRAJ="$(curl -fsS "$URL/api/v1/datasets/$DS/trajectories" | python3 -c 'import json,sys; t=json.load(sys.stdin)[0]; print(t["id"], t["size_bytes"])')"
set -- $TRAJ
echo "== $PROFILE build; $(nproc) cores; trajectory $1 is $2 bytes; $(curl -fsS "$URL/api/v1/jobs" | python3 -c 'import json,sys; print(len(json.load(sys.stdin)))') jobs listed"
for c in 1 16; do
  "$BIN/dexfly-server" bench --url "$URL" --path /api/v1/jobs --connections "$c" --duration-s 10
  "$BIN/dexfly-server" bench --url "$URL" --path "/api/v1/trajectories/$1/file" --connections "$c" --duration-s 10
done
"$BIN/dexfly-server" bench --url "$URL" --path /healthz --connections 16 --duration-s 5
