"""The `dexfly` CLI contract, driven as a user would: JSON on the last stdout line, success read
from re-simulation, and bad input exiting non-zero with a one-line reason.

The binary comes from DEXFLY_BIN (scripts/test.sh builds it)."""

import json
import os
import pathlib
import subprocess

import pytest
from mcap.reader import make_reader

ROOT = pathlib.Path(__file__).resolve().parents[2]
SEEDS = ROOT / "assets" / "seeds"
TASKS = ["grasp", "pour", "lift", "handover"]


def dexfly(*args, check=True):
    binary = os.environ.get("DEXFLY_BIN")
    if not binary:
        pytest.skip("DEXFLY_BIN not set (scripts/test.sh sets it)")
    proc = subprocess.run([binary, *args], capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"dexfly {args} failed: {proc.stderr}")
    return proc


def last_json(proc):
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("task", TASKS)
def test_bundled_seed_replays_successfully(task):
    figures = last_json(dexfly("replay", str(SEEDS / f"{task}.mcap"), "--json"))
    assert figures["task"] == task
    assert figures["success"] is True
    assert figures["steps"] == figures["recorded_steps"]


def test_seed_command_writes_a_file_the_official_reader_opens(tmp_path):
    out = tmp_path / "grasp.mcap"
    figures = last_json(dexfly("seed", "--task", "grasp", "--out", str(out), "--json"))
    assert figures["success"] is True and out.stat().st_size == figures["size_bytes"]
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
        assert {"/dexfly/step", "/tf", "/scene"} <= topics
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        trajectory = json.loads(meta["dexfly.trajectory"]["meta"])
        assert trajectory["source"] == "seed" and trajectory["success"] is True
        assert trajectory["length"] == figures["steps"]


def test_swapping_the_object_reports_an_outcome_not_an_error():
    figures = last_json(dexfly("replay", str(SEEDS / "grasp.mcap"), "--object", "water_bottle", "--json"))
    assert isinstance(figures["success"], bool)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["replay", "/nonexistent/x.mcap"], "nonexistent"),
        (["seed", "--task", "stack", "--out", "/tmp/x.mcap"], "unknown task"),
        (["replay", str(SEEDS / "grasp.mcap"), "--object", "../etc"], "object ids"),
        (["replay", str(SEEDS / "grasp.mcap"), "--object", "bowl"], "cannot be used"),
        (["replay", str(SEEDS / "grasp.mcap"), "--env", "99"], "environment"),
    ],
)
def test_bad_input_exits_nonzero_with_a_reason(args, needle):
    proc = dexfly(*args, check=False)
    assert proc.returncode != 0
    assert needle in proc.stderr.lower()


def test_garbage_file_is_rejected(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"this is not an mcap file at all")
    proc = dexfly("replay", str(bad), check=False)
    assert proc.returncode != 0 and proc.stderr.strip()


@pytest.mark.parametrize("task, obs_dim, action_dim", [("grasp", 58, 13), ("pour", 71, 13), ("lift", 103, 26)])
def test_layout_names_every_dimension(task, obs_dim, action_dim):
    layout = last_json(dexfly("layout", "--task", task))
    assert layout["obs_dim"] == obs_dim == len(layout["obs_names"])
    assert layout["action_dim"] == action_dim == len(layout["action_names"])
    assert layout["action_names"][0] == "right.ee_target.x"


def test_flywheel_smoke_writes_a_consistent_report_and_resumes(tmp_path):
    out = tmp_path / "run"
    args = ["flywheel", "--task", "grasp", "--seed", str(SEEDS / "grasp.mcap"), "--preset", "smoke",
            "--out", str(out), "--json"]
    figures = last_json(dexfly(*args))
    assert figures["task"] == "grasp" and figures["complete"] is True
    assert len(figures["iterations"]) == 2 and figures["wall_s"] > 0
    for it in figures["iterations"]:
        assert it["configs"] <= it["o"] * it["e"] * it["p"] and it["configs"] <= it["trajectories"]
        for k in ["sr_to_base", "sr_to_combined", "sr_oep_mean", "gen_success_rate"]:
            assert it[k] is None or 0.0 <= it[k] <= 1.0
    assert figures["iterations"][0]["sr_to_combined"] is None  # iteration 1 is IL only
    report = json.loads((out / "report.json").read_text())
    # Two test sets named by their seeds, both held out of every stage's configurations.
    assert figures["oep_seen_in_training"] == 0 and figures["oep_dev_seen_in_training"] == 0
    assert figures["oep_seed"] == report["oep_seed"] == report["config"]["oep_seed"]
    assert figures["oep_dev_seed"] == report["oep_dev_seed"] == report["config"]["oep_dev_seed"]
    assert figures["oep_seed"] != figures["oep_dev_seed"]
    final = {(s["object"], s["env"], s["pose"]) for s in report["oep"]}
    dev = {(s["object"], s["env"], s["pose"]) for s in report["oep_dev"]}
    assert len(final) == figures["oep_configs"] > 0 and len(dev) == figures["oep_dev_configs"] > 0
    assert not final & dev
    # Recounted from what each A_EP stage attempted, failures included (attempts.jsonl).
    attempted = set()
    for rec in out.rglob("attempts.jsonl"):
        for line in rec.read_text().splitlines():
            a = json.loads(line)
            attempted.add((a["object_id"], a["env_id"], a["pose_id"]))
    assert attempted and not attempted & (final | dev)
    for it, fig in zip(report["iterations"], figures["iterations"]):
        assert all((out / f["path"]).is_file() for f in it["dataset"])
        # The headline is the final set; the development set is reported beside it.
        assert fig["sr_oep_mean"] == it["oep"]["sr"]["mean"]
        assert fig["sr_oep_dev_mean"] == it["oep_dev"]["sr"]["mean"]
        assert it["oep"]["configs"] == len(final) and it["oep_dev"]["configs"] == len(dev)
        fill = fig["fill"]
        assert fill["stopped"] in ("target", "cap", "space") and fill["attempts"] <= fill["cap"]
        assert (fill["stopped"] == "target") == (fill["reached"] == fill["target"])
    assert "<svg" in (out / "report.html").read_text()
    # A second run finds every stage done.
    again = dexfly(*args)
    assert "skipped" in again.stderr
    assert last_json(again)["iterations"] == figures["iterations"]
    ev = last_json(dexfly("eval", "--run", str(out), "--set", "oep", "--runs", "1", "--json"))
    assert ev["runs"] == 1 and 0.0 <= ev["sr_base_mean"] <= 1.0

    # `dexfly tables` over this run and a baseline: the run's own figures, in the paper's layout.
    base_out = tmp_path / "baselines" / "replay_only_default"
    dexfly("baseline", "--kind", "replay_only_default", "--task", "grasp", "--seed",
           str(SEEDS / "grasp.mcap"), "--preset", "smoke", "--out", str(base_out))
    tables = last_json(dexfly("tables", "--runs", str(tmp_path), "--out", str(tmp_path / "tables"), "--json"))
    assert tables["preset"] == "smoke" and len(tables["runs"]) == 2, tables["runs"]
    rows = tables["table1"]
    assert [r["iteration"] for r in rows] == [1, 2]
    for row, it in zip(rows, figures["iterations"]):
        assert row["o"]["mean"] == it["o"] and row["configs"]["mean"] == it["configs"]
        assert row["sr_oep"]["per_run"] == [it["sr_oep_mean"]] and row["sr_oep"]["runs"] == 1
        assert row["paper"]["iteration"] == it["iteration"]
    kinds = {m["kind"]: m for m in tables["methods"]}
    assert set(kinds) == {"flywheel", "replay_only_default"}
    assert kinds["replay_only_default"]["paper_sr_oep"] == [0.303, 0.038]
    md = (tmp_path / "tables" / "tables.md").read_text()
    assert "| grasp | i=2 |" in md and "DexMimicGen (Default)" in md
    assert json.loads((tmp_path / "tables" / "tables.json").read_text())["preset"] == "smoke"


# The development set's seed of the grasp presets (FlywheelConfig::preset): the final set needs
# another.
GRASP_DEV_SEED = 0x0E9_0000


@pytest.mark.parametrize("args", [
    ["flywheel", "--task", "grasp", "--seed", "/no/such.mcap", "--preset", "smoke", "--out", "/tmp/x"],
    ["flywheel", "--task", "grasp", "--seed", str(SEEDS / "grasp.mcap"), "--preset", "smoke",
     "--out", "/tmp/dexfly-same-oep-seeds", "--oep-seed", str(GRASP_DEV_SEED)],
    ["eval", "--run", "/no/such/run", "--set", "oep"],
    ["eval", "--run", "/tmp", "--set", "sideways"],
    ["baseline", "--kind", "teleop", "--task", "grasp", "--out", "/tmp/x", "--preset", "smoke"],
    ["tables", "--runs", "/no/such/runs"],
])
def test_flywheel_commands_reject_bad_input_with_one_line(args):
    proc = dexfly(*args, check=False)
    assert proc.returncode != 0
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def png_header(path):
    """(width, height, bit depth, colour type) from a PNG's IHDR chunk."""
    import struct
    data = pathlib.Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    w, h, depth, colour = struct.unpack(">IIBB", data[16:26])
    return w, h, depth, colour


@pytest.mark.parametrize("task,camera", [("grasp", "front"), ("lift", "top"), ("handover", "wrist_left")])
def test_render_writes_a_224_frame_and_depth(tmp_path, task, camera):
    out, depth = tmp_path / "rgb.png", tmp_path / "depth.png"
    figures = last_json(dexfly("render", "--trajectory", str(SEEDS / f"{task}.mcap"), "--camera", camera,
                               "--step", "5", "--out", str(out), "--depth-out", str(depth), "--json"))
    assert figures["camera"] == camera and figures["width"] == 224 and figures["triangles"] > 1000
    assert png_header(out) == (224, 224, 8, 2)      # 8-bit RGB
    assert png_header(depth) == (224, 224, 16, 0)   # 16-bit grey, millimetres
    # The default camera is the task's first: front for grasp, top for lift.
    default = last_json(dexfly("render", "--trajectory", str(SEEDS / f"{task}.mcap"), "--out", str(out), "--json"))
    assert default["camera"] == ("front" if task == "grasp" else "top")


@pytest.mark.parametrize("args,reason", [
    (["--camera", "top"], "has no camera `top`"),
    (["--step", "100000"], "past the trajectory's last step"),
    (["--image-size", "3"], "image size 3"),
    (["--env", "99"], "99"),
])
def test_render_rejects_bad_requests_with_a_reason(tmp_path, args, reason):
    out = tmp_path / "x.png"
    proc = dexfly("render", "--trajectory", str(SEEDS / "grasp.mcap"), "--out", str(out), *args, check=False)
    assert proc.returncode != 0 and reason in proc.stderr, proc.stderr
    assert not out.exists()


def box_obj(x, y, z):
    """A closed box of x × y × z (in the file's units) as OBJ text."""
    v = [f"v {x if k & 1 else -x} {y if k & 2 else -y} {z if k & 4 else -z}" for k in range(8)]
    faces = ["1 3 4 2", "5 6 8 7", "1 2 6 5", "3 7 8 4", "1 5 7 3", "2 4 8 6"]
    return "\n".join(v + [f"f {f}" for f in faces]) + "\n"


def test_object_add_writes_a_catalog_entry_in_metres(tmp_path):
    mesh = tmp_path / "block.obj"
    mesh.write_text(box_obj(30, 20, 25))  # millimetres: 6 × 4 × 5 cm
    out = tmp_path / "objects"
    proc = dexfly("object", "add", str(mesh), "--name", "Wood block", "--category", "box",
                  "--tasks", "grasp,lift", "--mass-kg", "0.12", "--units", "mm",
                  "--preset", "smoke", "--out", str(out), "--json")
    fig = last_json(proc)
    assert fig["id"] == "wood_block"
    assert [round(e, 4) for e in fig["mesh"]["extents_m"]] == [0.06, 0.04, 0.05]
    assert fig["mesh"]["closed"] is True
    assert fig["hull_count"] >= 1 and fig["rest"]["rests"] is True
    assert abs(fig["mass_kg"] - 0.12) < 1e-6
    assert {s["task"] for s in fig["seeds"]} == {"grasp", "lift"}
    entry = json.loads((out / "wood_block.json").read_text())
    assert entry["object"]["geometry"]["type"] == "hulls"
    assert entry["decomposition"]["resolution"] == 32
    assert "drop test: rests" in proc.stdout


def test_an_object_file_joins_a_flywheel_run_its_replays_and_exports(tmp_path):
    mesh = tmp_path / "block.obj"
    mesh.write_text(box_obj(30, 20, 25))
    objs = tmp_path / "objects"
    dexfly("object", "add", str(mesh), "--name", "Wood block", "--category", "box", "--tasks", "grasp",
           "--mass-kg", "0.12", "--units", "mm", "--preset", "smoke", "--out", str(objs))
    entry = objs / "wood_block.json"
    prepared = json.loads(entry.read_text())
    assert prepared["object"]["source"]["version"] == 1
    assert prepared["object"]["render_mesh"]["triangles"]  # drawn as uploaded: 12 triangles
    out = tmp_path / "run"
    dexfly("flywheel", "--task", "grasp", "--seed", str(SEEDS / "grasp.mcap"), "--preset", "smoke",
           "--iterations", "2", "--aep-objects", "introduced", "--object-file", str(entry),
           "--out", str(out), "--json")
    run = json.loads((out / "run.json").read_text())
    assert run["plan"]["iterations"][0]["new_objects"] == ["wood_block"]
    assert run["config"]["introduce"][0]["id"] == "wood_block"
    # D_2's A_EP edited the seed onto it; those files name the object's preparation.
    on_it = []
    for rec in (out / "iter-1" / "aep").glob("attempts.jsonl"):
        on_it += [json.loads(l) for l in rec.read_text().splitlines()]
    assert any(a["object_id"] == "wood_block" for a in on_it), on_it
    kept = json.loads((out / "stages" / "iter-1-augment.json").read_text())["files"]
    files = [out / f["path"] for f in kept if f["object_id"] == "wood_block"]
    assert files, kept
    # Replaying one needs the entry; without it the error says so.
    proc = dexfly("replay", str(files[0]), check=False)
    assert proc.returncode != 0 and "--object-file" in proc.stderr, proc.stderr
    fig = last_json(dexfly("replay", str(files[0]), "--object-file", str(entry), "--json"))
    assert fig["success"] is True
    # The run re-evaluates from its directory alone; exports carry the object's source.
    dexfly("eval", "--run", str(out), "--set", "oep", "--runs", "1", "--json")
    exp = tmp_path / "export"
    dexfly("export", "--dataset", str(out / "iter-1" / "aep"), "--format", "lerobot", "--out", str(exp))
    rows = [json.loads(l) for l in (exp / "meta" / "dexfly_episodes.jsonl").read_text().splitlines()]
    sources = [r["meta"].get("object_source") for r in rows if r["meta"]["scenario"]["object_id"] == "wood_block"]
    assert sources and all(s == prepared["object"]["source"] for s in sources), rows


@pytest.mark.parametrize("size, args, reason", [
    (10_000, [], "20000.000 m across"),     # a 20 km box read as metres
    (30, ["--units", "furlong"], "unknown units"),
    (30, ["--tasks", "pour"], "pour needs a container"),
    (30, ["--category", "plate"], "unknown category"),
])
def test_object_add_refuses_with_a_reason_and_writes_nothing(tmp_path, size, args, reason):
    mesh = tmp_path / "block.obj"
    mesh.write_text(box_obj(size, 20, 25))
    out = tmp_path / "objects"
    base = {"--name": "x", "--category": "box", "--tasks": "grasp", "--mass-kg": "0.1"}
    for k, v in zip(args[::2], args[1::2]):
        base[k] = v
    flat = [a for kv in base.items() for a in kv]
    proc = dexfly("object", "add", str(mesh), *flat, "--preset", "smoke", "--out", str(out),
                  check=False)
    assert proc.returncode != 0
    assert reason in proc.stderr, proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("fmt", ["lerobot", "hdf5"])
def test_export_imports_back_and_a_seed_replays(tmp_path, fmt):
    """`dexfly import`: a smoke augment's export read back into as many trajectories (the same
    file names), one episode as a seed that `dexfly replay` succeeds with, and a renamed LeRobot
    feature refused with its name and nothing written."""
    aug = tmp_path / "aug"
    dexfly("augment", "--task", "grasp", "--source", str(SEEDS / "grasp.mcap"), "--scenarios", "2",
           "--preset", "smoke", "--threads", "1", "--out", str(aug))
    names = sorted(p.name for p in (aug / "trajectories").glob("*.mcap"))
    exported = tmp_path / f"export-{fmt}"
    dexfly("export", "--dataset", str(aug), "--format", fmt, "--out", str(exported))
    back = tmp_path / "back"
    figures = last_json(dexfly("import", "--input", str(exported), "--out", str(back), "--json"))
    assert figures["episodes"] == len(names), figures
    assert sorted(p.name for p in (back / "trajectories").glob("*.mcap")) == names
    seed = tmp_path / "seed.mcap"
    dexfly("import", "--input", str(exported), "--episode", "0", "--seed-out", str(seed))
    assert last_json(dexfly("replay", str(seed), "--json"))["success"] is True
    if fmt == "lerobot":
        info = exported / "meta" / "info.json"
        info.write_text(info.read_text().replace('"observation.state"', '"observation.joints"'))
        proc = dexfly("import", "--input", str(exported), "--out", str(tmp_path / "bad"), check=False)
        assert proc.returncode != 0
        assert "observation.state" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert not (tmp_path / "bad").exists()
