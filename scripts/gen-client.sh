#!/usr/bin/env bash
# The Python client's generated half (clients/python/dexfly_api) and the OpenAPI document it is
# made from (clients/python/openapi.json), regenerated from the server itself: `dexfly-server
# openapi` prints the document, openapi-python-client (pinned in scripts/setup.sh, with its
# ruff) turns it into the package. Always generated in a temp folder, so the output does not
# depend on where it runs.
#   bash scripts/gen-client.sh          # rewrite both in the checkout
#   bash scripts/gen-client.sh --check  # fail, showing the diff, if either would change (CI)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
MODE="${1:---write}"
: "${DEXFLY_CLIENT_VENV:?source scripts/setup.sh first}"
SERVER="${DEXFLY_SERVER_BIN:-$CARGO_TARGET_DIR/debug/dexfly-server}"
OUT="$ROOT/clients/python"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$SERVER" openapi > "$tmp/openapi.json"
(cd "$tmp" && PATH="$DEXFLY_CLIENT_VENV/bin:$PATH" openapi-python-client generate \
  --path openapi.json --config "$OUT/generator.yaml" --meta none --output-path dexfly_api \
  --overwrite > generate.log 2>&1) || { cat "$tmp/generate.log" >&2; exit 1; }
rm -rf "$tmp/dexfly_api/.ruff_cache"
case "$MODE" in
  --write)
    rm -rf "$OUT/dexfly_api"
    cp -r "$tmp/dexfly_api" "$OUT/dexfly_api"
    cp "$tmp/openapi.json" "$OUT/openapi.json"
    echo "regenerated $OUT/dexfly_api and openapi.json" >&2
    ;;
  --check)
    if ! diff -ru "$OUT/openapi.json" "$tmp/openapi.json" > "$tmp/diff" ||
       ! diff -ru -x __pycache__ -x .ruff_cache "$OUT/dexfly_api" "$tmp/dexfly_api" >> "$tmp/diff"; then
      head -200 "$tmp/diff" >&2
      echo "the Python client is out of date: run bash scripts/gen-client.sh and commit the result" >&2
      exit 1
    fi
    echo "the Python client matches the server's OpenAPI document" >&2
    ;;
  *) echo "usage: $0 [--write|--check]" >&2; exit 2 ;;
esac
