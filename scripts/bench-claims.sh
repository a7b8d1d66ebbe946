#!/usr/bin/env bash
# Queue throughput on both backends (BENCHMARKS.md, "Queue"): `dexfly-server bench-claims` on a
# fresh SQLite file (WAL, synchronous=NORMAL, as the service opens it) and on a fresh database in
# a throw-away PostgreSQL 15 cluster with durable commits (fsync on, as production runs it).
# Usage: bash scripts/bench-claims.sh [--jobs N] [--claimers 1,4,16]   (JSON lines on stdout)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh >/dev/null
cargo build --profile test --locked --workspace --bins --quiet
BIN="$CARGO_TARGET_DIR/debug/dexfly-server"
DIR="$(mktemp -d)"
source scripts/pg.sh
DEXFLY_PG_DURABLE=1 pg_start
trap 'pg_stop; rm -rf "$DIR"' EXIT
"$BIN" --db "sqlite://$DIR/claims.db" bench-claims --json "$@" | tail -1
psql "$DEXFLY_TEST_POSTGRES" -qc "CREATE DATABASE claims"
"$BIN" --db "${DEXFLY_TEST_POSTGRES%/postgres}/claims" bench-claims --json "$@" | tail -1
