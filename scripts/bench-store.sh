#!/usr/bin/env bash
# Object-store throughput (BENCHMARKS.md, "Object store"): `dexfly-server bench-store` on a
# folder (the default store) and on S3 over loopback (moto's server, scripts/s3.sh).
# Usage: bash scripts/bench-store.sh [--mib N]   (JSON lines on stdout)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh >/dev/null
cargo build --profile test --locked --workspace --bins --quiet
BIN="$CARGO_TARGET_DIR/debug/dexfly-server"
DIR="$(mktemp -d)"
source scripts/s3.sh
s3_start
trap 's3_stop; rm -rf "$DIR"' EXIT
"$BIN" bench-store --store "$DIR/store" --json "$@" | tail -1
"$BIN" bench-store --store "s3://$DEXFLY_TEST_S3_BUCKET/bench?endpoint=$DEXFLY_TEST_S3&region=us-east-1" --json "$@" | tail -1
