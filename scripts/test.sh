#!/usr/bin/env bash
# The test command (README, .ci/run): format, lints, Rust tests, Python interop tests, the
# dashboard in headless Chromium.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh

echo "== cargo fmt --check"
cargo fmt --all --check
echo "== cargo clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== cargo doc (warnings denied)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet
echo "== cargo test"
cargo test --workspace --locked
echo "== python interop tests"
cargo build --locked -p dexfly-cli --bin dexfly -p dexfly-dataset --example write_fixture
cargo build --locked -p dexfly-server -p dexfly-worker
export DEXFLY_SERVER_BIN="$CARGO_TARGET_DIR/debug/dexfly-server"
export DEXFLY_WORKER_BIN="$CARGO_TARGET_DIR/debug/dexfly-worker"
export DEXFLY_BIN="$CARGO_TARGET_DIR/debug/dexfly"
export DEXFLY_DATASET_EXAMPLE="$CARGO_TARGET_DIR/debug/examples/write_fixture"
python -m pytest -q tests/python
echo "== dashboard browser tests"
node --test tests/browser/
