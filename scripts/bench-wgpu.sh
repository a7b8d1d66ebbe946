#!/usr/bin/env bash
# The wgpu half of the renderer engine study (issue 19; crates/render/README.md, "The engine
# study"): builds crates/render/wgpu-study (its own workspace, its own target dir) and runs it
# on Mesa's lavapipe (Vulkan on the CPU) with LP_NUM_THREADS = 1, 2, and 1 again, each run
# next to our software renderer on the same scenes, then prints frames/s and whether the
# frames' hashes agree across runs.
#   scripts/bench-wgpu.sh [OUT_DIR, default /tmp/wgpu-study] [PASSES, default 3]
# Installs nothing itself: it checks for the Vulkan loader and the lavapipe driver and says what
# to install (Debian: apt-get install -y mesa-vulkan-drivers libvulkan1; vulkan-tools optional);
# the project's scripts/setup.sh, sourced for the toolchain, says what it installs.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-/tmp/wgpu-study}"
passes="${2:-3}"
icd="${DEXFLY_LVP_ICD:-/usr/share/vulkan/icd.d/lvp_icd.x86_64.json}"

missing=()
ldconfig -p 2>/dev/null | grep -q 'libvulkan\.so\.1 ' || missing+=("libvulkan1 (the Vulkan loader)")
[ -f "$icd" ] || missing+=("mesa-vulkan-drivers (lavapipe: $icd)")
if [ "${#missing[@]}" -gt 0 ]; then
  echo "bench-wgpu: missing: ${missing[*]}" >&2
  echo "bench-wgpu: on Debian/Ubuntu: sudo apt-get install -y mesa-vulkan-drivers libvulkan1" >&2
  exit 1
fi

# The study's own target dir, set before the project's toolchain set-up (scripts/setup.sh, which
# logs anything it installs) so that its disk-space clean-up only ever touches this one.
export CARGO_TARGET_DIR="${DEXFLY_WGPU_TARGET:-$HOME/.cache/dexfly/target-wgpu}"
source scripts/setup.sh
set +u
(cd crates/render/wgpu-study && cargo build --release --locked)
bin="$CARGO_TARGET_DIR/release/dexfly-wgpu-study"

mkdir -p "$out"
# Only lavapipe, whatever else the machine has (VK_DRIVER_FILES: loaders ≥ 1.3.234).
export VK_ICD_FILENAMES="$icd" VK_DRIVER_FILES="$icd" WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
echo "bench-wgpu: $(date -u '+%Y-%m-%d %H:%M UTC'), load: $(cut -d' ' -f1-3 /proc/loadavg)" | tee "$out/meta.txt"
for run in 1 2 1b; do
  threads="${run%b}"
  LP_NUM_THREADS="$threads" "$bin" --passes "$passes" --out "$out/png-$run" > "$out/lp$run.jsonl"
  echo "bench-wgpu: LP_NUM_THREADS=$threads done, load: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$out/meta.txt"
done

python3 - "$out" <<'PY'
import json, sys, pathlib
out = pathlib.Path(sys.argv[1])
runs = {r: [json.loads(l) for l in (out / f"lp{r}.jsonl").read_text().splitlines()] for r in ["1", "2", "1b"]}
modes = ["flat", "flat_batch_8", "indexed", "indexed_batch_8", "no_triangles"]
for r, label in [("1", "LP_NUM_THREADS=1"), ("2", "LP_NUM_THREADS=2"), ("1b", "LP_NUM_THREADS=1, again")]:
    print(f"\n{label}: frames/s wall (frames per CPU second, cores busy)\n")
    print("| task (camera) | triangles | ours, 1 thread | " + " | ".join(f"wgpu {m}" for m in modes) + " |")
    print("|---|---|---|" + "---|" * len(modes))
    for t in runs[r]:
        f = lambda v: f"{v['frames_per_s']:.0f} ({v['frames_per_cpu_s']:.0f}, {v['cores_busy']:.2f})"
        print(f"| {t['task']} ({t['camera']}) | {t['triangles']} | {f(t['software'])} | " + " | ".join(f(t["wgpu"][m]) for m in modes) + " |")
print()
for i, t in enumerate(runs["1"]):
    rs = [runs[r][i] for r in ["1", "2", "1b"]]
    same = len({x["wgpu_sha256"] for x in rs}) == 1 and all(x["wgpu_passes_identical"] for x in rs)
    print(f"{t['task']}: wgpu bytes identical across LP_NUM_THREADS 1/2/1 and passes: {'yes' if same else 'NO'}")
    worst = lambda m, k, op: op(a[m][k] for a in t["agreement"])
    for m in ["flat", "indexed"]:
        print(f"  {m} vs ours without textures: pixels hit by one only <= {worst(m, 'hit_by_one_only_pct', max):.3f} %, "
              f"depth within 1 mm >= {worst(m, 'depth_within_1mm_pct_of_common', min):.2f} %, "
              f"RGB within 2 levels >= {worst(m, 'rgb_within_2_levels_pct', min):.2f} %, "
              f"max depth difference {worst(m, 'max_depth_diff_m', max):.3f} m")
print("adapter:", runs["1"][0]["adapter"], runs["1"][0]["backend"], "; llvmpipe threads seen per run:",
      [runs[r][0]["llvmpipe_threads_seen"] for r in ["1", "2", "1b"]])
PY
