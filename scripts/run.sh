#!/usr/bin/env bash
# The main job on a fresh machine: set up, build, record the four scripted seeds, replay each in
# simulation and write the results under out/ (the flywheel stages join here as they land).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo build --release --locked -p dexfly-cli
DEXFLY="$CARGO_TARGET_DIR/release/dexfly"
OUT="${1:-out}"
mkdir -p "$OUT/seeds"
for task in grasp pour lift handover; do
  "$DEXFLY" seed --task "$task" --out "$OUT/seeds/$task.mcap"
  "$DEXFLY" replay "$OUT/seeds/$task.mcap"
done
"$DEXFLY" bench sim
