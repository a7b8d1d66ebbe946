"""Refactors change no result: the smoke augment, the smoke flywheel and a smoke baseline must
write byte-identical trajectory files and the same report figures as the code the pins in
tests/golden/smoke.json were taken from (issue 18's acceptance).

A deliberate change of results re-pins with `DEXFLY_GOLDEN_WRITE=1 python -m pytest -q
tests/python/test_golden.py`, and the commit that does it says why the figures moved.

Binaries come from DEXFLY_BIN (scripts/test.sh builds it)."""

import hashlib
import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SEEDS = ROOT / "assets" / "seeds"
PINS = ROOT / "tests" / "golden" / "smoke.json"

RUNS = {
    "augment": ["augment", "--task", "grasp", "--source", str(SEEDS / "grasp.mcap"), "--scenarios",
                "6", "--new-objects", "2", "--envs", "2", "--poses", "3", "--preset", "smoke",
                "--threads", "2"],
    "flywheel": ["flywheel", "--task", "grasp", "--seed", str(SEEDS / "grasp.mcap"), "--preset",
                 "smoke"],
    "baseline": ["baseline", "--kind", "replay_only_default", "--task", "grasp", "--seed",
                 str(SEEDS / "grasp.mcap"), "--preset", "smoke"],
}

# Figures that are measurements of the machine, not results of the run.
VOLATILE = ("wall_s", "gen_wall_s", "elapsed_s", "seconds_per_trajectory", "seconds_per_success",
            "share")


def dexfly(*args):
    binary = os.environ.get("DEXFLY_BIN")
    if not binary:
        pytest.skip("DEXFLY_BIN not set (scripts/test.sh sets it)")
    proc = subprocess.run([binary, *args], capture_output=True, text=True, timeout=900)
    if proc.returncode != 0:
        raise AssertionError(f"dexfly {args} failed: {proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def strip(value, out_dir):
    """The figures of a JSON value without wall times, with the run's own path made relative."""
    if isinstance(value, dict):
        return {k: strip(v, out_dir) for k, v in value.items()
                if k not in VOLATILE and not k.endswith("_wall_s")}
    if isinstance(value, list):
        return [strip(v, out_dir) for v in value]
    if isinstance(value, str):
        return value.replace(str(out_dir), "<out>")
    if isinstance(value, float):
        return round(value, 9)
    return value


def trajectory_hashes(out_dir):
    # Hidden folders hold copies of the inputs (A_EP's `.sources/`) and kept failures, not results.
    files = sorted(p for p in out_dir.rglob("*.mcap") if p.is_file()
                   and not any(part.startswith(".") for part in p.relative_to(out_dir).parts))
    return {str(p.relative_to(out_dir)): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


def observe(name, tmp_path):
    out = tmp_path / name
    figures = dexfly(*RUNS[name], "--out", str(out), "--json")
    report = out / "report.json"
    return {
        "trajectories": trajectory_hashes(out),
        "figures": strip(figures, out),
        "report": strip(json.loads(report.read_text()), out) if report.is_file() else None,
    }


@pytest.fixture(scope="module")
def pins():
    if os.environ.get("DEXFLY_GOLDEN_WRITE") == "1":
        return None
    return json.loads(PINS.read_text())


@pytest.mark.parametrize("name", list(RUNS))
def test_smoke_outputs_match_their_pins(name, pins, tmp_path):
    seen = observe(name, tmp_path)
    assert seen["trajectories"], f"{name}: the smoke run wrote no trajectory file"
    if pins is None:
        current = json.loads(PINS.read_text()) if PINS.is_file() else {}
        current[name] = seen
        PINS.parent.mkdir(parents=True, exist_ok=True)
        PINS.write_text(json.dumps(current, indent=1, sort_keys=True) + "\n")
        pytest.skip(f"re-pinned {name}")
    pinned = pins[name]
    assert seen["trajectories"].keys() == pinned["trajectories"].keys(), f"{name}: other files"
    changed = [p for p, h in seen["trajectories"].items() if pinned["trajectories"][p] != h]
    assert not changed, f"{name}: {len(changed)} trajectory files differ, e.g. {changed[:3]}"
    assert seen["figures"] == pinned["figures"], f"{name}: the --json figures moved"
    assert seen["report"] == pinned["report"], f"{name}: report.json figures moved"
