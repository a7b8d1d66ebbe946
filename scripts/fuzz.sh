#!/usr/bin/env bash
# Opt-in long fuzz runs (issue 10), one target after the other:
#   scripts/fuzz.sh [reader|upload|all] [SECONDS per target, default 900]
# reader: crates/dataset/fuzz `read_trajectory` (any bytes through the trajectory reader/validator)
# upload: server/fuzz `upload` (any request through the real router's POST /api/v1/seeds)
# Needs cargo-fuzz (`cargo install cargo-fuzz`) and a nightly toolchain (or stable with
# RUSTC_BOOTSTRAP=1, used when no nightly is installed). A crash stops the run with its input in
# <target>/fuzz/artifacts/; turn it into a regression test before fixing it.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
set +u
which="${1:-all}"
secs="${2:-900}"
if rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
  fuzz=(cargo +nightly fuzz)
else
  export RUSTC_BOOTSTRAP=1
  fuzz=(cargo fuzz)
fi
# libFuzzer flags: memory caps make an unbounded allocation a finding, not a swap storm.
flags=(-max_total_time="$secs" -rss_limit_mb=2048 -malloc_limit_mb=512 -timeout=10 -print_final_stats=1)
run_reader() {
  mkdir -p crates/dataset/fuzz/corpus/read_trajectory
  if [ ! -e crates/dataset/fuzz/corpus/read_trajectory/grasp-zstd.mcap ]; then
    cargo test -p dexfly-dataset --test integration write_fuzz_seeds -- --ignored
  fi
  (cd crates/dataset/fuzz && "${fuzz[@]}" run read_trajectory corpus/read_trajectory -- "${flags[@]}")
}
run_upload() {
  (cd server/fuzz && "${fuzz[@]}" run upload corpus/upload -- "${flags[@]}")
}
case "$which" in
  reader) run_reader ;;
  upload) run_upload ;;
  all) run_reader; run_upload ;;
  *) echo "usage: scripts/fuzz.sh [reader|upload|all] [SECONDS]" >&2; exit 2 ;;
esac
