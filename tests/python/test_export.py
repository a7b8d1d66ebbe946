"""`dexfly export`, checked with the readers users train with: the LeRobot export loads with the real
`lerobot` package (LeRobotDataset on the local folder, offline), the HDF5 export reads with h5py in
robomimic's layout, and both carry the values of the MCAP source frame for frame.

The fixture is a real dataset: `dexfly augment` (smoke preset) on the bundled grasp seed. The binary
comes from DEXFLY_BIN (scripts/test.sh builds it)."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest
from mcap.reader import make_reader

ROOT = pathlib.Path(__file__).resolve().parents[2]
SEED = ROOT / "assets" / "seeds" / "grasp.mcap"

# No hub access, ever: the export must load from the local folder alone.
os.environ["HF_HUB_OFFLINE"] = "1"
os.environ["HF_DATASETS_OFFLINE"] = "1"


def dexfly(*args, check=True):
    binary = os.environ.get("DEXFLY_BIN")
    if not binary:
        pytest.skip("DEXFLY_BIN not set (scripts/test.sh sets it)")
    proc = subprocess.run([binary, *map(str, args)], capture_output=True, text=True, timeout=900)
    if check and proc.returncode != 0:
        raise AssertionError(f"dexfly {args} failed: {proc.stderr}")
    return proc


def last_json(proc):
    return json.loads(proc.stdout.strip().splitlines()[-1])


def read_source(path):
    """Steps of one trajectory file, decoded from the embedded protobuf descriptor."""
    from mcap_protobuf.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        steps = [
            {"t": m.t, "obs": list(m.obs), "action": list(m.action), "reward": m.reward, "success": m.success}
            for _, _, _, m in reader.iter_decoded_messages(topics=["/dexfly/step"])
        ]
    return json.loads(meta["dexfly.trajectory"]["meta"]), steps


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("dexfly_export")
    ds = tmp / "ds"
    dexfly("augment", "--task", "grasp", "--source", SEED, "--scenarios", "2", "--preset", "smoke", "--out", ds, "--json")
    files = sorted((ds / "trajectories").glob("*.mcap"))
    assert files, "augment kept no trajectory"
    sources = [read_source(p) for p in files]
    lerobot = last_json(dexfly("export", "--dataset", ds, "--format", "lerobot", "--out", tmp / "lerobot", "--json"))
    hdf5 = last_json(dexfly("export", "--dataset", ds, "--format", "hdf5", "--out", tmp / "robomimic", "--json"))
    layout = json.loads(dexfly("layout", "--task", "grasp").stdout)
    return {"tmp": tmp, "ds": ds, "files": files, "sources": sources, "lerobot": lerobot, "hdf5": hdf5, "layout": layout}


def test_export_reports_its_figures(exported):
    frames = sum(len(steps) for _, steps in exported["sources"])
    for fig in (exported["lerobot"], exported["hdf5"]):
        assert fig["episodes"] == len(exported["files"])
        assert fig["frames"] == frames
        assert fig["wall_s"] > 0 and fig["frames_per_s"] > 0


def test_lerobot_dataset_loads_with_lerobot(exported):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = exported["tmp"] / "lerobot"
    ds = LeRobotDataset("dexfly/grasp-export-test", root=root)
    sources = exported["sources"]
    assert ds.num_episodes == len(sources)
    assert ds.num_frames == sum(len(steps) for _, steps in sources)
    assert len(ds) == ds.num_frames
    assert ds.fps == round(sources[0][0]["control_hz"])
    assert ds.meta.robot_type == "panda_inspire"
    assert ds.features["observation.state"]["names"] == exported["layout"]["obs_names"]
    assert ds.features["action"]["names"] == exported["layout"]["action_names"]

    # One frame in the middle of the last episode, against its MCAP step.
    ep = len(sources) - 1
    meta, steps = sources[ep]
    k = len(steps) // 2
    start = int(ds.meta.episodes[ep]["dataset_from_index"])
    assert start == sum(len(s) for _, s in sources[:ep])
    item = ds[start + k]
    assert int(item["episode_index"]) == ep
    assert int(item["frame_index"]) == k
    np.testing.assert_array_equal(item["observation.state"].numpy(), np.array(steps[k]["obs"], dtype=np.float32))
    np.testing.assert_array_equal(item["action"].numpy(), np.array(steps[k]["action"], dtype=np.float32))
    assert float(item["timestamp"]) == pytest.approx(steps[k]["t"])
    assert item["task"].startswith("grasp the ")
    assert meta["scenario"]["object_id"].replace("_", " ") in item["task"]

    # Scenario columns ride along in the episodes table.
    row = ds.meta.episodes[ep]
    assert row["dexfly/object_id"] == meta["scenario"]["object_id"]
    assert row["dexfly/sim_seed"] == meta["sim_seed"]
    assert row["dexfly/success"] == meta["success"]
    assert ds.meta.stats["observation.state"]["mean"].shape == (len(steps[0]["obs"]),)


def test_hdf5_export_has_the_robomimic_layout_and_source_values(exported):
    import h5py

    path = pathlib.Path(exported["hdf5"]["out"])
    assert path.name == "dataset.hdf5"
    sources = exported["sources"]
    layout = exported["layout"]
    with h5py.File(path, "r") as f:
        data = f["data"]
        assert data.attrs["total"] == sum(len(s) for _, s in sources)
        env_args = json.loads(data.attrs["env_args"])
        assert env_args["env_kwargs"]["task"] == "grasp"
        assert json.loads(data.attrs["action_names"]) == layout["action_names"]
        obs_names = json.loads(data.attrs["obs_names"])
        demos = sorted(data.keys(), key=lambda k: int(k.split("_")[1]))
        assert demos == [f"demo_{i}" for i in range(len(sources))]
        for name, (meta, steps) in zip(demos, sources):
            demo = data[name]
            n = len(steps)
            assert demo.attrs["num_samples"] == n
            assert demo.attrs["dexfly_object_id"] == meta["scenario"]["object_id"]
            obs = np.array([s["obs"] for s in steps], dtype=np.float32)
            np.testing.assert_array_equal(demo["actions"][()], np.array([s["action"] for s in steps], dtype=np.float32))
            np.testing.assert_array_equal(demo["states"][()], obs)
            np.testing.assert_array_equal(demo["rewards"][()], np.array([s["reward"] for s in steps], dtype=np.float32))
            assert list(demo["dones"][()]) == [0] * (n - 1) + [1]
            for key in ("object", "robot0_joint_pos", "robot0_gripper_qpos", "robot0_eef_pos", "robot0_eef_quat"):
                cols = [layout["obs_names"].index(c) for c in obs_names[key]]
                np.testing.assert_array_equal(demo["obs"][key][()], obs[:, cols])
                np.testing.assert_array_equal(demo["next_obs"][key][:-1], obs[1:, cols])
            assert obs_names["robot0_eef_pos"] == ["right.ee.x", "right.ee.y", "right.ee.z"]
        # robomimic reads the filter keys as byte strings.
        train = [e.decode("utf-8") for e in np.array(f["mask/train"][:])]
        valid = [e.decode("utf-8") for e in np.array(f["mask/valid"][:])]
        assert sorted(train + valid, key=lambda k: int(k.split("_")[1])) == demos
        assert not set(train) & set(valid)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--dataset", "/nonexistent/ds", "--format", "lerobot"], "not a directory"),
        (["--dataset", "{empty}", "--format", "hdf5"], "no .mcap"),
        (["--dataset", str(SEED.parent), "--format", "parquet"], "invalid value"),
    ],
)
def test_bad_input_exits_nonzero_with_a_reason(tmp_path, args, needle):
    (tmp_path / "empty").mkdir()
    args = [a.replace("{empty}", str(tmp_path / "empty")) for a in args]
    proc = dexfly("export", *args, "--out", tmp_path / "out", check=False)
    assert proc.returncode != 0
    assert needle in proc.stderr.lower()
    assert not (tmp_path / "out").exists()


def test_mixed_tasks_are_refused(tmp_path):
    # The bundled seeds are four tasks: one export holds one task's layout.
    proc = dexfly("export", "--dataset", SEED.parent, "--format", "lerobot", "--out", tmp_path / "out", check=False)
    assert proc.returncode != 0
    assert "one task at a time" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
