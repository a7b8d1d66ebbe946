"""`dexfly export`, checked with the readers users train with: the LeRobot export loads with the real
`lerobot` package (LeRobotDataset on the local folder, offline; 0.4.4 in this venv and the current
release in its own, through lerobot_check.py), the HDF5 export reads with h5py in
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


def read_with_current_lerobot(root, probes=()):
    """What the current lerobot release (its own venv, $DEXFLY_LEROBOT_PYTHON) reads of a LeRobot
    folder: tests/python/lerobot_check.py's JSON. Its torch is not ours: our LD_LIBRARY_PATH (torch
    2.13's lib folder, for the Rust binaries) must not reach it."""
    python = os.environ.get("DEXFLY_LEROBOT_PYTHON")
    if not python:
        if os.environ.get("CI"):
            raise AssertionError("DEXFLY_LEROBOT_PYTHON not set: scripts/setup.sh installs the current lerobot")
        pytest.skip("DEXFLY_LEROBOT_PYTHON not set (scripts/setup.sh sets it)")
    env = {k: v for k, v in os.environ.items() if k not in ("LD_LIBRARY_PATH", "PYTHONPATH")}
    proc = subprocess.run([python, str(ROOT / "tests" / "python" / "lerobot_check.py"), str(root), *probes],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, f"the current lerobot could not read {root}:\n{proc.stderr[-4000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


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


def test_lerobot_export_loads_with_the_current_lerobot_release(exported):
    """The same export in the current lerobot (0.7.x, Python 3.12, its own torch): counts, names
    and a frame of every episode equal to the MCAP source."""
    sources = exported["sources"]
    probes = [f"{ep}:{len(steps) // 2}" for ep, (_, steps) in enumerate(sources)]
    got = read_with_current_lerobot(exported["tmp"] / "lerobot", probes)
    assert got["lerobot"].split(".")[:2] >= ["0", "7"], got["lerobot"]
    assert (got["episodes"], got["frames"], got["len"]) == (
        len(sources), sum(len(s) for _, s in sources), sum(len(s) for _, s in sources))
    assert got["fps"] == round(sources[0][0]["control_hz"]) and got["robot_type"] == "panda_inspire"
    assert got["state_names"] == exported["layout"]["obs_names"]
    assert got["action_names"] == exported["layout"]["action_names"]
    for item, (_, steps) in zip(got["items"], sources):
        k = item["frame"]
        assert (item["episode_index"], item["frame_index"]) == (item["episode"], k)
        np.testing.assert_array_equal(np.array(item["state"], dtype=np.float32), np.array(steps[k]["obs"], dtype=np.float32))
        np.testing.assert_array_equal(np.array(item["action"], dtype=np.float32), np.array(steps[k]["action"], dtype=np.float32))
        assert item["timestamp"] == pytest.approx(steps[k]["t"])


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


# ---- camera frames (issue 19): exports with --cameras and trajectories with frames embedded ----


def rendered(tmp, file, camera, step, size=224):
    """`dexfly render` of one step: the reference the exported and embedded frames must equal."""
    from PIL import Image

    out = tmp / f"ref-{file.stem}-{camera}-{step}-{size}.png"
    depth = tmp / f"ref-{file.stem}-{camera}-{step}-{size}-depth.png"
    if not out.exists():
        dexfly("render", "--trajectory", file, "--camera", camera, "--step", step, "--image-size", size,
               "--out", out, "--depth-out", depth)
    return np.asarray(Image.open(out).convert("RGB")), np.asarray(Image.open(depth)).astype(np.float64) / 1000.0


@pytest.fixture(scope="module")
def with_cameras(exported):
    tmp = exported["tmp"]
    lerobot = last_json(dexfly("export", "--dataset", exported["ds"], "--format", "lerobot", "--cameras", "front",
                               "--out", tmp / "lerobot-front", "--json"))
    hdf5 = last_json(dexfly("export", "--dataset", exported["ds"], "--format", "hdf5", "--cameras", "front,wrist",
                            "--image-size", "64", "--out", tmp / "robomimic-cams", "--json"))
    return {"lerobot": lerobot, "hdf5": hdf5}


def test_lerobot_export_with_a_camera_loads_images_equal_to_the_rendered_frames(exported, with_cameras):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    assert with_cameras["lerobot"]["cameras"] == ["front"]
    root = exported["tmp"] / "lerobot-front"
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["features"]["observation.images.front"]["dtype"] == "image"
    assert info["features"]["observation.images.front"]["shape"] == [224, 224, 3]
    ds = LeRobotDataset("dexfly/grasp-export-cameras", root=root)
    assert ds.meta.camera_keys == ["observation.images.front"]
    stats = ds.meta.stats["observation.images.front"]
    assert stats["mean"].shape == (3, 1, 1) and 0 < stats["mean"].min() and stats["max"].max() <= 1
    sources = exported["sources"]
    ep = len(sources) - 1
    start = int(ds.meta.episodes[ep]["dataset_from_index"])
    n = len(sources[ep][1])
    for k in (0, n // 2, n - 1):
        image = ds[start + k]["observation.images.front"]
        assert tuple(image.shape) == (3, 224, 224)
        ref, _ = rendered(exported["tmp"], exported["files"][ep], "front", k)
        # PNG is lossless: the decoded tensor is the rendered frame exactly (÷ 255).
        got = np.rint(image.numpy().transpose(1, 2, 0) * 255).astype(np.uint8)
        np.testing.assert_array_equal(got, ref)
    # Frames differ along an episode (the arm moves), so the test above compares real images.
    first = ds[start]["observation.images.front"]
    last = ds[start + n - 1]["observation.images.front"]
    assert float((first - last).abs().mean()) > 1e-3


def test_hdf5_export_with_cameras_has_robomimic_image_and_depth_obs(exported, with_cameras):
    import h5py

    path = pathlib.Path(with_cameras["hdf5"]["out"])
    with h5py.File(path, "r") as f:
        env_kwargs = json.loads(f["data"].attrs["env_args"])["env_kwargs"]
        assert env_kwargs["camera_names"] == ["front", "wrist"]
        assert env_kwargs["camera_heights"] == [64, 64]
        for i, (meta, steps) in enumerate(exported["sources"]):
            demo = f[f"data/demo_{i}"]
            n = len(steps)
            for cam in ("front", "wrist"):
                img, depth = demo["obs"][f"{cam}_image"], demo["obs"][f"{cam}_depth"]
                assert img.shape == (n, 64, 64, 3) and img.dtype == np.uint8
                assert depth.shape == (n, 64, 64, 1) and depth.dtype == np.float32
                np.testing.assert_array_equal(demo["next_obs"][f"{cam}_image"][: n - 1], img[1:])
            if i == 0:
                k = n // 2
                ref, ref_depth = rendered(exported["tmp"], exported["files"][0], "front", k, size=64)
                np.testing.assert_array_equal(demo["obs"]["front_image"][k], ref)
                # The reference depth is a millimetre PNG: equal to within half a millimetre.
                np.testing.assert_allclose(demo["obs"]["front_depth"][k][..., 0], ref_depth, atol=5.1e-4)
                assert demo["obs"]["front_depth"][k].max() > 0.2


def test_frames_embedded_in_the_mcap_decode_with_python_mcap(exported, tmp_path):
    from mcap_protobuf.decoder import DecoderFactory
    from PIL import Image
    import io

    src = exported["files"][0]
    out = tmp_path / "with-frames.mcap"
    fig = last_json(dexfly("render", "--trajectory", src, "--cameras", "front,wrist", "--out", out, "--json"))
    n = len(exported["sources"][0][1])
    assert fig["frames"] == 2 * n and fig["size_bytes"] > fig["state_only_bytes"]
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        images = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/camera/front/image"])]
        f.seek(0)
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        depth = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/camera/wrist/depth"])]
        f.seek(0)
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        calib = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/camera/front/calibration"])]
        f.seek(0)
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        tf = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/tf"])]
    assert len(images) == n and len(depth) == n and len(calib) == 1
    assert images[0].format == "png" and images[0].frame_id == "camera_front"
    frames = [np.asarray(Image.open(io.BytesIO(m.data)).convert("RGB")) for m in images]
    assert all(fr.shape == (224, 224, 3) for fr in frames)
    k = n // 2
    ref, _ = rendered(exported["tmp"], src, "front", k)
    np.testing.assert_array_equal(frames[k], ref)
    d = np.frombuffer(depth[k].data, dtype="<f4").reshape(depth[k].height, depth[k].width)
    assert depth[k].encoding == "32FC1" and d.shape == (224, 224) and d.max() > 0
    c = calib[0]
    assert (c.width, c.height) == (224, 224) and c.K[2] == 112 and c.K[8] == 1
    # The optical frames ride on /tf: the front camera on the world, the wrist one on the flange.
    parents = {t.child_frame_id: t.parent_frame_id for m in tf for t in m.transforms}
    assert parents["camera_front"] == "world" and parents["camera_wrist"] == "right.link7"
    # The file is still a trajectory: dexfly reads it back and renders from it.
    again = tmp_path / "again.png"
    dexfly("render", "--trajectory", out, "--camera", "front", "--step", k, "--out", again)
    np.testing.assert_array_equal(np.asarray(Image.open(again).convert("RGB")), ref)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--cameras", "nope"], "no camera `nope`"),
        (["--cameras", "front,front"], "twice"),
        (["--cameras", "front", "--image-size", "4"], "--image-size 4"),
    ],
)
def test_bad_camera_requests_are_refused(exported, tmp_path, args, needle):
    proc = dexfly("export", "--dataset", exported["ds"], "--format", "hdf5", *args, "--out", tmp_path / "o",
                  check=False)
    assert proc.returncode != 0 and needle in proc.stderr, proc.stderr
    assert not (tmp_path / "o").exists()


def test_embedding_refuses_single_frame_flags_and_unknown_cameras(exported, tmp_path):
    src = exported["files"][0]
    proc = dexfly("render", "--trajectory", src, "--cameras", "front", "--out", tmp_path / "x.png", check=False)
    assert proc.returncode != 0 and ".mcap --out" in proc.stderr
    proc = dexfly("render", "--trajectory", src, "--cameras", "top", "--out", tmp_path / "x.mcap", check=False)
    assert proc.returncode != 0 and "no camera `top`" in proc.stderr
    assert not (tmp_path / "x.mcap").exists()
