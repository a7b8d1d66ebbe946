"""Interop: files written by dexfly-dataset must read with the official PyPI `mcap` reader, and
their protobuf channels must decode with `mcap-protobuf-support` from the embedded descriptors
alone (no .proto files, no dexfly code).

The file comes from `crates/dataset/examples/write_fixture.rs`: the binary named by
DEXFLY_DATASET_EXAMPLE if set, else `cargo run -q -p dexfly-dataset --example write_fixture`.
"""

import json
import os
import pathlib
import subprocess

import pytest
from mcap.reader import make_reader

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def fixture(tmp_path_factory):
    out = tmp_path_factory.mktemp("dexfly_mcap") / "fixture.mcap"
    example = os.environ.get("DEXFLY_DATASET_EXAMPLE")
    if example:
        cmd = [example, str(out)]
    else:
        cmd = ["cargo", "run", "-q", "-p", "dexfly-dataset", "--example", "write_fixture", "--", str(out)]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, f"{cmd} failed:\n{res.stderr}"
    expected = json.loads(res.stdout.strip().splitlines()[-1])
    return out, expected


def decoder_factory():
    try:
        from mcap_protobuf.decoder import DecoderFactory
    except ImportError:
        pytest.fail("mcap-protobuf-support is missing: pip install it (scripts/setup.sh PY_TEST_PKGS)")
    return DecoderFactory()


def decoded(path, topic):
    """Every message on `topic`, decoded from the schemas the file embeds."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[decoder_factory()])
        return list(reader.iter_decoded_messages(topics=[topic]))


def test_channels_schemas_and_counts(fixture):
    path, expected = fixture
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None, "file must have a summary section"
    by_topic = {c.topic: c for c in summary.channels.values()}
    want = {
        "/dexfly/step": "dexfly.Step",
        "/tf": "foxglove.FrameTransforms",
        "/scene": "foxglove.SceneUpdate",
    }
    assert set(want) <= set(by_topic)
    for topic, schema_name in want.items():
        ch = by_topic[topic]
        schema = summary.schemas[ch.schema_id]
        assert ch.message_encoding == "protobuf", topic
        assert (schema.name, schema.encoding) == (schema_name, "protobuf"), topic
        assert len(schema.data) > 0, topic

    step_meta = by_topic["/dexfly/step"].metadata
    assert step_meta["task"] == "grasp"
    assert len(json.loads(step_meta["obs_names"])) == len(expected["probe"]["obs"])
    assert len(json.loads(step_meta["action_names"])) == len(expected["probe"]["action"])

    counts = summary.statistics.channel_message_counts
    n = expected["steps"]
    assert counts[by_topic["/dexfly/step"].id] == n
    assert counts[by_topic["/tf"].id] == n
    assert counts[by_topic["/scene"].id] == 1
    assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)
    assert path.stat().st_size == expected["size_bytes"]


def test_metadata_record(fixture):
    path, expected = fixture
    with open(path, "rb") as f:
        records = [m for m in make_reader(f).iter_metadata() if m.name == "dexfly.trajectory"]
    assert len(records) == 1
    flat = records[0].metadata
    meta = json.loads(flat["meta"])
    assert meta["task"] == flat["task"] == "grasp"
    assert meta["length"] == int(flat["length"]) == expected["steps"]
    assert meta["success"] is True and flat["success"] == "true"
    assert int(flat["format_version"]) == meta["format_version"] == 1
    assert flat["source"] == meta["source"]
    assert meta["frame_names"] == expected["frame_names"]
    assert len(meta["scene"]) == expected["scene_objects"]


def test_step_values_decode_from_embedded_descriptor(fixture):
    path, expected = fixture
    probe = expected["probe"]
    steps = decoded(path, "/dexfly/step")
    assert len(steps) == expected["steps"]
    assert [d.decoded_message.index for d in steps] == list(range(expected["steps"]))
    times = [d.message.log_time for d in steps]
    assert times == sorted(times) and len(set(times)) == len(times)

    hit = steps[probe["index"]]
    msg = hit.decoded_message
    assert hit.message.log_time == probe["log_time_ns"]
    assert msg.t == pytest.approx(probe["t"], rel=1e-6)
    assert list(msg.obs) == pytest.approx(probe["obs"], rel=1e-6, abs=1e-7)
    assert list(msg.action) == pytest.approx(probe["action"], rel=1e-6, abs=1e-7)
    assert msg.reward == pytest.approx(probe["reward"], rel=1e-6, abs=1e-7)
    assert msg.success == probe["success"]
    assert len(msg.frames) == 7 * len(expected["frame_names"])


def test_foxglove_views_decode(fixture):
    path, expected = fixture
    probe = expected["probe"]
    tf = decoded(path, "/tf")
    scene = decoded(path, "/scene")

    transforms = tf[probe["index"]].decoded_message.transforms
    assert [t.child_frame_id for t in transforms] == expected["frame_names"]
    assert all(t.parent_frame_id == "world" for t in transforms)
    first = transforms[0]
    x, y, z, qx, qy, qz, qw = probe["first_frame"]
    assert (first.translation.x, first.translation.y, first.translation.z) == pytest.approx((x, y, z), abs=1e-6)
    assert (first.rotation.x, first.rotation.y, first.rotation.z, first.rotation.w) == pytest.approx(
        (qx, qy, qz, qw), abs=1e-6
    )
    stamp = first.timestamp.seconds * 10**9 + first.timestamp.nanos
    assert stamp == probe["log_time_ns"]

    (update,) = [d.decoded_message for d in scene]
    entities = update.entities
    assert len(entities) == expected["scene_objects"]
    frames = set(expected["frame_names"]) | {"world"}
    assert all(e.frame_locked and e.frame_id in frames for e in entities)
    kinds = {
        "cubes": sum(len(e.cubes) for e in entities),
        "cylinders": sum(len(e.cylinders) for e in entities),
        "spheres": sum(len(e.spheres) for e in entities),
        "triangles": sum(len(e.triangles) for e in entities),
    }
    assert all(v > 0 for v in kinds.values()), kinds
    hull = next(t for e in entities for t in e.triangles)
    assert len(hull.indices) % 3 == 0 and max(hull.indices) < len(hull.points)
