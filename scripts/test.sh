#!/usr/bin/env bash
# The test command (README, .ci/run): format, lints, Rust tests, Python interop tests, the
# dashboard in headless Chromium.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
# Each stage prints when it starts, so a slow CI log shows where the time went.
stage() { echo "== $* (at $((SECONDS / 60)) min $((SECONDS % 60)) s)"; }

stage "cargo fmt --check"
cargo fmt --all --check
# Every cargo command here uses the test profile, the one `cargo test` must use: cargo names
# artifacts by profile, so under the dev profile clippy, doc and the binaries below would run the
# build scripts (libtorch's C++ bindings: 7 minutes; SQLite, zstd) and build every dependency a
# second time on a cold cache. `cargo build --unit-graph` shows them shared (BENCHMARKS, "CI").
stage "cargo clippy"
cargo clippy --profile test --workspace --all-targets --locked -- -D warnings
stage "cargo doc (warnings denied)"
RUSTDOCFLAGS="-D warnings" cargo doc --profile test --workspace --no-deps --locked --quiet
stage "cargo test (the store suite on SQLite and PostgreSQL, the object store on a folder, memory and S3, the service on SQLite)"
# A throw-away PostgreSQL cluster on a loopback port for the whole run, stopped at exit.
source scripts/pg.sh
pg_start
# And an S3-compatible server for the object store's tests (crates/blobs).
source scripts/s3.sh
s3_start
trap 'pg_stop; s3_stop' EXIT
cargo test --workspace --locked
stage "the service's end-to-end tests again, on PostgreSQL"
DEXFLY_E2E_DB=postgres cargo test --workspace --locked --test service
stage "python interop tests"
# The whole workspace under the test profile, so features and profile are those of `cargo test
# --workspace` and every dependency built there is reused (per-package builds under the dev
# profile rebuilt rapier, torch-sys and the rest: stop 30's CI ran out of time there).
cargo build --profile test --locked --workspace --bins --examples
export DEXFLY_SERVER_BIN="$CARGO_TARGET_DIR/debug/dexfly-server"
export DEXFLY_WORKER_BIN="$CARGO_TARGET_DIR/debug/dexfly-worker"
export DEXFLY_BIN="$CARGO_TARGET_DIR/debug/dexfly"
export DEXFLY_DATASET_EXAMPLE="$CARGO_TARGET_DIR/debug/examples/write_fixture"
python -m pytest -q tests/python
stage "python client (generated from the OpenAPI document: no drift; its tests)"
bash scripts/gen-client.sh --check
# Its own venv and torch-free: our LD_LIBRARY_PATH (torch 2.13's libs) stays out of it.
(cd clients/python && PYTHONPATH=. env -u LD_LIBRARY_PATH "$DEXFLY_CLIENT_PYTHON" -m pytest -q tests)
stage "dashboard browser tests"
node --test tests/browser/
stage "done"
