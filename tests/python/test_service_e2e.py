"""End-to-end tests of the service: the real `dexfly-server` and `dexfly-worker` binaries on a temp
SQLite database and a free port, driven over HTTP as a user would (stdlib http.client only).

The binaries come from DEXFLY_SERVER_BIN and DEXFLY_WORKER_BIN (scripts/test.sh builds them).
No sleeps as synchronisation: every wait polls with a deadline."""

import hashlib
import http.client
import io
import json
import os
import pathlib
import resource
import signal
import subprocess
import tarfile
import time
import urllib.parse

import pytest
from mcap.reader import make_reader

ROOT = pathlib.Path(__file__).resolve().parents[2]
SEEDS = ROOT / "assets" / "seeds"
MCAP_MAGIC = b"\x89MCAP0\r\n"
# Generous: simulation speed depends on the machine and its load; correctness does not.
JOB_DEADLINE_S = 900


def binary(var):
    path = os.environ.get(var)
    if not path:
        pytest.skip(f"{var} not set (scripts/test.sh sets it)")
    return path


class Service:
    """A server (and optionally a worker) on a temp directory."""

    def __init__(self, tmp, server_args=(), worker=True, server_preexec=None):
        self.tmp = tmp
        self.db = f"sqlite://{tmp / 'service.db'}"
        self.data = tmp / "data"
        self.server_bin = binary("DEXFLY_SERVER_BIN")
        self.procs = []
        self.server_log = open(tmp / "server.log", "w")
        self.server = subprocess.Popen(
            [self.server_bin, "--db", self.db, "--data", str(self.data), "--bind", "127.0.0.1:0",
             "--web", str(ROOT / "web"), "--sse-poll-ms", "50", *server_args],
            stdout=subprocess.PIPE, stderr=self.server_log, text=True, preexec_fn=server_preexec)
        self.procs.append(self.server)
        line = self.server.stdout.readline()  # the server prints its URL first, then nothing
        assert "listening on http://" in line, f"server did not start: {line!r}; see {tmp / 'server.log'}"
        self.base = urllib.parse.urlsplit(line.split()[-1])
        if worker:
            self.worker_log = open(tmp / "worker.log", "w")
            self.procs.append(subprocess.Popen(
                [binary("DEXFLY_WORKER_BIN"), "--db", self.db, "--data", str(self.data), "--id", "e2e-worker",
                 "--poll-ms", "50", "--heartbeat-ms", "300", "--threads", "2"],
                stdout=subprocess.DEVNULL, stderr=self.worker_log))
            self.worker = self.procs[-1]

    def token(self, name="e2e"):
        p = subprocess.run([self.server_bin, "--db", self.db, "token", "create", "--name", name],
                           capture_output=True, text=True, timeout=60, check=True)
        token_id = int(p.stderr.split("created token ")[1].split()[0])
        return p.stdout.strip().splitlines()[-1], token_id

    def revoke(self, token_id):
        subprocess.run([self.server_bin, "--db", self.db, "token", "revoke", str(token_id)],
                       capture_output=True, text=True, timeout=60, check=True)

    def upload_grasp_seed(self, token):
        """The bundled grasp seed as a stored seed record."""
        grasp = (SEEDS / "grasp.mcap").read_bytes()
        return self.json("POST", "/api/v1/seeds?task=grasp", grasp, token=token, expect=201)

    def submit_smoke_flywheel(self, token, seed):
        """A queued 2-iteration smoke flywheel job from `seed`."""
        return self.json("POST", "/api/v1/jobs", {"kind": "flywheel", "task": "grasp", "seed_ids": [seed["id"]],
                                                  "preset": "smoke", "overrides": {"iterations": 2}},
                         token=token, expect=202)

    def smoke_augment(self, token, seed, scenarios):
        """A smoke augment job of `seed` over `scenarios` scenarios, run to its end: its dataset id."""
        job = self.json("POST", "/api/v1/jobs", {"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]],
                                                 "preset": "smoke", "overrides": {"scenarios": scenarios, "threads": 1}},
                        token=token, expect=202)
        done = wait_job(self, job["id"])
        assert done["status"] == "succeeded", f"{done}; see {self.tmp}"
        return done["result"]["dataset_id"]

    def conn(self, timeout=120):
        return http.client.HTTPConnection(self.base.hostname, self.base.port, timeout=timeout)

    def request(self, method, path, body=None, token=None, headers=None):
        h = dict(headers or {})
        if token:
            h["Authorization"] = f"Bearer {token}"
        if isinstance(body, (dict, list)):
            body = json.dumps(body).encode()
            h.setdefault("Content-Type", "application/json")
        c = self.conn()
        c.request(method, path, body=body, headers=h)
        r = c.getresponse()
        data = r.read()
        c.close()
        return r.status, dict((k.lower(), v) for k, v in r.getheaders()), data

    def json(self, method, path, body=None, token=None, expect=200, headers=None):
        status, _, data = self.request(method, path, body, token, headers)
        assert status == expect, f"{method} {path}: {status} {data[:500]!r}"
        return json.loads(data) if data else None

    def poll(self, what, fn, deadline_s=JOB_DEADLINE_S):
        end = time.monotonic() + deadline_s
        while time.monotonic() < end:
            v = fn()
            if v:
                return v
            time.sleep(0.05)  # poll interval, not synchronisation: the deadline bounds the wait
        raise AssertionError(f"timed out waiting for {what}; logs in {self.tmp}")

    def close(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in reversed(self.procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.fixture
def service(tmp_path):
    s = Service(tmp_path)
    yield s
    s.close()


def sse_events(svc, job_id, deadline_s=JOB_DEADLINE_S):
    """Follows /jobs/{id}/events until the server ends the stream; yields (event, data)."""
    end = time.monotonic() + deadline_s
    c = svc.conn(timeout=deadline_s)
    c.request("GET", f"/api/v1/jobs/{job_id}/events", headers={"Accept": "text/event-stream"})
    r = c.getresponse()
    assert r.status == 200, r.read()
    assert r.getheader("Content-Type").startswith("text/event-stream")
    event, data = None, []
    while time.monotonic() < end:
        line = r.readline()
        if not line:
            break
        line = line.decode().rstrip("\r\n")
        if line == "":
            if data:
                yield event, json.loads("\n".join(data))
            event, data = None, []
        elif line.startswith(":"):
            continue
        elif line.startswith("event:"):
            event = line[6:].strip()
        elif line.startswith("data:"):
            data.append(line[5:].lstrip())
    c.close()


def validate_mcap(path, length):
    """The downloaded file is a complete, readable trajectory MCAP (official reader)."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        steps = sum(1 for _, ch, _ in reader.iter_messages() if ch.topic == "/dexfly/step")
        f.seek(0)
        metas = [m for m in make_reader(f).iter_metadata() if m.name == "dexfly.trajectory"]
    assert steps == length
    assert len(metas) == 1
    meta = json.loads(metas[0].metadata["meta"])
    assert meta["length"] == length
    return meta


def test_upload_augment_follow_download(service, tmp_path):
    svc = service
    assert svc.json("GET", "/healthz") == {"status": "ok"}
    token, token_id = svc.token()
    grasp = (SEEDS / "grasp.mcap").read_bytes()

    # Writes without (or with a bad) token are refused; reads are open by default.
    for bad in (None, "dfw_not_a_token"):
        status, _, body = svc.request("POST", "/api/v1/seeds?task=grasp", grasp, token=bad)
        assert status == 401 and json.loads(body)["code"] == "unauthorized"
        status, _, body = svc.request("POST", "/api/v1/jobs", {"kind": "augment", "task": "grasp"}, token=bad)
        assert status == 401 and json.loads(body)["code"] == "unauthorized"
    assert svc.json("GET", "/api/v1/seeds") == []

    seed = svc.json("POST", "/api/v1/seeds?task=grasp", grasp, token=token, expect=201,
                    headers={"Content-Type": "application/octet-stream"})
    assert seed["task"] == "grasp" and seed["recorded_success"] is True
    assert seed["sha256"] == hashlib.sha256(grasp).hexdigest() and seed["size_bytes"] == len(grasp)
    assert seed["replay_status"] == "pending" and seed["replay_job_id"]

    # Every kind's payload is checked before it is queued, with a stable code.
    bad_jobs = [
        ({"kind": "replay_seed", "task": "grasp", "seed_ids": [seed["id"]]}, 422, "unsupported_kind"),
        ({"kind": "flywheel", "task": "grasp", "seed_ids": [seed["id"], seed["id"]]}, 422, "invalid_overrides"),
        ({"kind": "flywheel", "task": "grasp", "seed_ids": [seed["id"]], "overrides": {"iterations": 0}}, 422, "invalid_overrides"),
        ({"kind": "flywheel", "task": "grasp", "seed_ids": [seed["id"]], "overrides": {"ablation": "nope"}}, 422, "invalid_overrides"),
        ({"kind": "baseline", "task": "grasp", "seed_ids": [seed["id"]]}, 422, "invalid_overrides"),
        ({"kind": "baseline", "task": "grasp", "seed_ids": [seed["id"]], "overrides": {"kind": "flywheel"}}, 422, "invalid_overrides"),
        ({"kind": "evaluate", "task": "grasp", "overrides": {"set": "oep"}}, 422, "invalid_overrides"),
        ({"kind": "evaluate", "task": "grasp", "overrides": {"run_job": 999}}, 422, "unknown_job"),
        ({"kind": "evaluate", "task": "grasp", "overrides": {"run_job": seed["replay_job_id"]}}, 422, "unknown_job"),
        ({"kind": "flywheel", "task": "grasp", "seed_ids": [seed["id"]], "preset": "huge"}, 422, "unknown_preset"),
    ]
    for req, want_status, want_code in bad_jobs:
        status, _, body = svc.request("POST", "/api/v1/jobs", req, token=token)
        assert (status, json.loads(body)["code"]) == (want_status, want_code), (req, body)
    status, _, body = svc.request("POST", "/api/v1/jobs", {"kind": "augment", "task": "pour", "seed_ids": [seed["id"]]}, token=token)
    assert status == 422 and json.loads(body)["code"] == "task_mismatch"
    status, _, body = svc.request("POST", "/api/v1/jobs", {"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]],
                                                           "overrides": {"nonsense": 1}}, token=token)
    assert status == 422 and json.loads(body)["code"] == "invalid_overrides"

    job = svc.json("POST", "/api/v1/jobs", {"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]],
                                            "preset": "smoke", "overrides": {"scenarios": 2, "threads": 2}},
                   token=token, expect=202)
    assert job["status"] == "queued" and job["kind"] == "augment"

    kinds, last = [], None
    for event, data in sse_events(svc, job["id"]):
        assert data["job_id"] == job["id"] and data["kind"] == event
        kinds.append(event)
        last = data
    assert kinds[0] == "queued" and "started" in kinds and "progress" in kinds, kinds
    assert kinds[-1] == "succeeded", f"{kinds}: {last}; see {tmp_path / 'worker.log'}"
    progress = [k for k in kinds if k == "progress"]
    assert len(progress) >= 1

    done = svc.json("GET", f"/api/v1/jobs/{job['id']}")
    assert done["status"] == "succeeded" and done["error"] is None
    assert done["progress_done"] == done["progress_total"] == 2
    result = done["result"]
    ds_id = result["dataset_id"]

    # The seed's replay ran as its own job (queued first, so already done).
    seed = svc.poll("seed replay", lambda: (s := svc.json("GET", f"/api/v1/seeds/{seed['id']}"))["replay_status"] != "pending" and s)
    assert seed["replay_status"] == "succeeded" and seed["replay_success"] is True

    assert ds_id in [d["id"] for d in svc.json("GET", "/api/v1/datasets")]
    ds = svc.json("GET", f"/api/v1/datasets/{ds_id}")
    assert ds["job_id"] == job["id"] and ds["task"] == "grasp"
    assert ds["trajectories"] == result["trajectories"] >= 1, ds
    assert ds["successful_trajectories"] == ds["trajectories"]
    assert len(ds["scenarios"]) == 2 and sum(s["attempts"] for s in ds["scenarios"]) == result["attempts"]

    trajs = svc.json("GET", f"/api/v1/datasets/{ds_id}/trajectories?success=true")
    assert len(trajs) == ds["trajectories"]
    assert svc.json("GET", f"/api/v1/datasets/{ds_id}/trajectories?object=no_such_object") == []
    env = trajs[0]["env_id"]
    assert all(t["env_id"] == env for t in svc.json("GET", f"/api/v1/datasets/{ds_id}/trajectories?env={env}"))
    t = trajs[0]
    size = t["size_bytes"]

    # Range download in two pieces, then the whole file: same bytes, matching SHA-256.
    url = f"/api/v1/trajectories/{t['id']}/file"
    status, h, head = svc.request("GET", url, headers={"Range": "bytes=0-99"})
    assert status == 206 and len(head) == 100 and head.startswith(MCAP_MAGIC)
    assert h["content-range"] == f"bytes 0-99/{size}"
    status, _, rest = svc.request("GET", url, headers={"Range": "bytes=100-"})
    assert status == 206 and len(rest) == size - 100
    status, h, full = svc.request("GET", url)
    assert status == 200 and full == head + rest
    assert hashlib.sha256(full).hexdigest() == t["sha256"]
    assert h["etag"] == f'"{t["sha256"]}"' and h["accept-ranges"] == "bytes"
    status, _, _ = svc.request("GET", url, headers={"If-None-Match": h["etag"]})
    assert status == 304
    status, _, _ = svc.request("GET", url, headers={"Range": f"bytes={size + 10}-"})
    assert status == 416
    path = tmp_path / "download.mcap"
    path.write_bytes(full)
    meta = validate_mcap(path, t["length"])
    assert meta["task"] == "grasp" and meta["source"] == "augmented" and meta["success"] is True

    # The dataset archive: a tar with dataset.json and every trajectory, byte-identical.
    status, h, tar_bytes = svc.request("GET", f"/api/v1/datasets/{ds_id}/archive?format=mcap")
    assert status == 200 and h["content-type"] == "application/x-tar"
    assert int(h["content-length"]) == len(tar_bytes)
    with tarfile.open(fileobj=io.BytesIO(tar_bytes)) as tf:
        names = tf.getnames()
        assert f"dataset-{ds_id}/dataset.json" in names
        member = tf.extractfile(f"dataset-{ds_id}/trajectories/{t['name']}.mcap").read()
        assert member == full
        assert len([n for n in names if n.endswith(".mcap")]) == ds["trajectories"]
    check_export_archives(svc, ds_id, ds["trajectories"], tmp_path, token)

    report = svc.json("GET", f"/api/v1/jobs/{job['id']}/report")
    assert report["attempts"] == result["attempts"] and report["task"] == "grasp"
    status, h, html = svc.request("GET", f"/api/v1/jobs/{job['id']}/report.html")
    assert status == 200 and h["content-type"].startswith("text/html") and b"A_EP" in html

    status, _, body = svc.request("POST", f"/api/v1/jobs/{job['id']}/cancel", token=token)
    assert status == 409 and json.loads(body)["code"] == "job_finished"
    status, _, body = svc.request("GET", "/api/v1/jobs/12345")
    assert status == 404 and json.loads(body)["code"] == "not_found"

    # Docs, OpenAPI and the dashboard.
    spec = svc.json("GET", "/api/v1/openapi.json")
    for p in ("/api/v1/seeds", "/api/v1/jobs", "/api/v1/jobs/{id}/events", "/api/v1/trajectories/{id}/file"):
        assert p in spec["paths"], p
    status, _, _ = svc.request("GET", "/api/v1/docs/")
    assert status == 200
    status, h, _ = svc.request("GET", "/")
    assert status == 200 and h["content-type"].startswith("text/html")

    # Cancel reaches a running job: a long augment job, canceled once running.
    long_job = svc.json("POST", "/api/v1/jobs", {"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]],
                                                 "preset": "smoke", "overrides": {"scenarios": 40, "threads": 1}},
                        token=token, expect=202)
    svc.poll("the long job to run", lambda: svc.json("GET", f"/api/v1/jobs/{long_job['id']}")["status"] == "running")
    status, _, body = svc.request("POST", f"/api/v1/jobs/{long_job['id']}/cancel", token=token)
    assert status == 202, body
    canceled = svc.poll("cancel to reach the worker",
                        lambda: (j := svc.json("GET", f"/api/v1/jobs/{long_job['id']}"))["status"] != "running" and j,
                        deadline_s=60)
    assert canceled["status"] == "canceled" and canceled["result"] is None

    # A revoked token no longer writes.
    svc.revoke(token_id)
    status, _, body = svc.request("POST", "/api/v1/seeds?task=grasp", grasp, token=token)
    assert status == 401


def check_export_archives(svc, ds_id, episodes, tmp_path, token):
    """The LeRobot and HDF5 archives of a dataset: the first request queues an export job (202,
    `Location` the job), requests while it runs join that job, then the archive streams; the
    kept export serves again without a second job."""
    import h5py

    status, _, body = svc.request("GET", f"/api/v1/datasets/{ds_id}/archive?format=parquet")
    assert status == 422 and json.loads(body)["code"] == "unsupported_format"
    for fmt in ("lerobot", "hdf5"):
        url = f"/api/v1/datasets/{ds_id}/archive?format={fmt}"
        status, h, body = svc.request("GET", url)
        assert status == 202 and h["content-type"] == "application/json", (status, body[:300])
        job = json.loads(body)
        assert job["kind"] == "export" and h["location"] == f"/api/v1/jobs/{job['id']}"
        assert int(h["retry-after"]) >= 1
        assert job["payload"]["overrides"] == {"dataset_id": ds_id, "format": fmt}
        status, _, body = svc.request("GET", url)
        if status == 202:
            assert json.loads(body)["id"] == job["id"], "a second request queued a second build"
        else:
            assert status == 200, (status, body[:300])
        done = wait_job(svc, job["id"])
        assert done["status"] == "succeeded", done
        assert done["stage"] == "export" and done["progress_done"] == done["progress_total"] == episodes
        r = done["result"]
        assert (r["dataset_id"], r["format"], r["episodes"]) == (ds_id, fmt, episodes), r
        assert r["path"] == f"exports/dataset-{ds_id}-{fmt}" and r["cached"] is False
        status, h, tar_bytes = svc.request("GET", url)
        assert status == 200 and h["content-type"] == "application/x-tar", tar_bytes[:300]
        assert int(h["content-length"]) == len(tar_bytes)
        root = tmp_path / f"export-{fmt}"
        with tarfile.open(fileobj=io.BytesIO(tar_bytes)) as tf:
            tf.extractall(root, filter="data")
        top = root / f"dataset-{ds_id}-{fmt}"
        if fmt == "lerobot":
            info = json.loads((top / "meta" / "info.json").read_text())
            assert info["codebase_version"] == "v3.0" and info["total_episodes"] == episodes
            assert (top / "meta" / "episodes" / "chunk-000" / "file-000.parquet").is_file()
        else:
            files = list(top.glob("*.hdf5"))
            assert len(files) == 1, list(top.iterdir())
            with h5py.File(files[0], "r") as f:
                assert len([k for k in f["data"].keys() if k.startswith("demo_")]) == episodes
        # Served from the kept export the second time: the same files, no new job.
        status, _, again = svc.request("GET", url)
        assert status == 200
        with tarfile.open(fileobj=io.BytesIO(again)) as a, tarfile.open(fileobj=io.BytesIO(tar_bytes)) as b:
            assert a.getnames() == b.getnames()
        exports = [j for j in svc.json("GET", "/api/v1/jobs") if j["kind"] == "export"
                   and j["payload"]["overrides"] == {"dataset_id": ds_id, "format": fmt}]
        assert [j["id"] for j in exports] == [job["id"]], exports

    # An export job asked for directly: validated like every kind; on a kept export it ends at once.
    bad = [({"dataset_id": ds_id}, "invalid_overrides"),
           ({"dataset_id": 99_999, "format": "hdf5"}, "unknown_dataset")]
    for overrides, code in bad:
        status, _, body = svc.request("POST", "/api/v1/jobs", {"kind": "export", "task": "grasp",
                                                               "overrides": overrides}, token=token)
        assert status == 422 and json.loads(body)["code"] == code, (overrides, body)
    status, _, body = svc.request("POST", "/api/v1/jobs", {"kind": "export", "task": "lift",
                                                           "overrides": {"dataset_id": ds_id, "format": "hdf5"}}, token=token)
    assert status == 422 and json.loads(body)["code"] == "task_mismatch", body
    job = svc.json("POST", "/api/v1/jobs", {"kind": "export", "task": "grasp",
                                            "overrides": {"dataset_id": ds_id, "format": "hdf5"}}, token=token, expect=202)
    done = wait_job(svc, job["id"])
    assert done["status"] == "succeeded" and done["result"]["cached"] is True, done


def wait_job(svc, job_id, deadline_s=JOB_DEADLINE_S):
    return svc.poll(f"job {job_id} to end",
                    lambda: (j := svc.json("GET", f"/api/v1/jobs/{job_id}"))["status"] not in ("queued", "running") and j,
                    deadline_s=deadline_s)


def test_flywheel_and_evaluate_jobs(service, tmp_path):
    """A smoke flywheel job through the service: every stage, its report, its dataset; then an
    evaluate job on its policies, and a baseline job."""
    svc = service
    token, _ = svc.token()
    seed = svc.upload_grasp_seed(token)
    fly = svc.submit_smoke_flywheel(token, seed)
    stages = set()
    for event, data in sse_events(svc, fly["id"]):
        if event == "progress":
            stages.add(data["data"]["stage"])
    done = wait_job(svc, fly["id"])
    assert done["status"] == "succeeded", f"{done}; see {tmp_path / 'worker.log'}"
    assert {"warmup", "train_base", "eval_oep", "rollout"} <= stages, stages
    result = done["result"]
    assert result["kind"] == "flywheel" and result["complete"] is True
    its = result["iterations"]
    assert [i["iteration"] for i in its] == [1, 2]
    for i in its:
        assert i["sr_oep_mean"] is not None and 0.0 <= i["sr_oep_mean"] <= 1.0
        assert i["trajectories"] >= 1 and i["configs"] <= i["trajectories"]
    report = svc.json("GET", f"/api/v1/jobs/{fly['id']}/report")
    assert len(report["iterations"]) == 2 and report["task"] == "grasp"
    status, h, html = svc.request("GET", f"/api/v1/jobs/{fly['id']}/report.html")
    assert status == 200 and b"<svg" in html

    ds = svc.json("GET", f"/api/v1/datasets/{result['dataset_id']}")
    assert ds["job_id"] == fly["id"] and ds["trajectories"] >= 1
    trajs = svc.json("GET", f"/api/v1/datasets/{ds['id']}/trajectories")
    assert len(trajs) == ds["trajectories"]
    status, _, body = svc.request("GET", f"/api/v1/trajectories/{trajs[0]['id']}/file")
    assert status == 200 and hashlib.sha256(body).hexdigest() == trajs[0]["sha256"]

    ev = svc.json("POST", "/api/v1/jobs", {"kind": "evaluate", "task": "grasp",
                                           "overrides": {"run_job": fly["id"], "set": "o:2", "runs": 2}},
                  token=token, expect=202)
    status, _, body = svc.request("POST", "/api/v1/jobs", {"kind": "evaluate", "task": "lift",
                                                           "overrides": {"run_job": fly["id"]}}, token=token)
    assert status == 422 and json.loads(body)["code"] == "task_mismatch"
    ev_done = wait_job(svc, ev["id"])
    assert ev_done["status"] == "succeeded", ev_done
    r = ev_done["result"]
    assert r["set"] == "T_O(2)" and r["runs"] == 2 and len(r["sr_base_per_run"]) == 2
    assert 0.0 <= r["sr_base_mean"] <= 1.0

    bl = svc.json("POST", "/api/v1/jobs", {"kind": "baseline", "task": "grasp", "seed_ids": [seed["id"]],
                                           "preset": "smoke", "overrides": {"kind": "replay_only_default"}},
                  token=token, expect=202)
    bl_done = wait_job(svc, bl["id"])
    assert bl_done["status"] == "succeeded", bl_done
    assert bl_done["result"]["kind"] == "replay_only_default"


def start_worker(svc, name, lease_ms, env=None):
    log = open(svc.tmp / f"{name}.log", "w")
    p = subprocess.Popen(
        [binary("DEXFLY_WORKER_BIN"), "--db", svc.db, "--data", str(svc.data), "--id", name,
         "--poll-ms", "50", "--heartbeat-ms", "200", "--lease-ms", str(lease_ms), "--threads", "2"],
        stdout=subprocess.DEVNULL, stderr=log, env={**os.environ, **(env or {})})
    svc.procs.append(p)
    return p


# The long stages of a flywheel job: A_EP collection of D_1, base training, residual training
# (iteration 2: iteration 1 is IL only), policy rollouts on new objects, A_EP of D_2.
@pytest.mark.parametrize("stage", ["warmup", "train_base", "train_residual", "rollout", "augment"])
def test_a_worker_killed_in_a_long_stage_resumes_and_lists_every_trajectory_once(tmp_path, stage):
    """kill -9 the worker half-way through a stage (the worker's fault hook parks it there, so
    the kill lands in that stage every time): once its lease expires another worker claims the
    job, reads back the stages that finished (their markers stay as they were), reruns the killed
    one, and the job's dataset lists every trajectory exactly once, each matching its checksum."""
    svc = Service(tmp_path, worker=False)
    try:
        token, _ = svc.token()
        seed = svc.upload_grasp_seed(token)
        fly = svc.submit_smoke_flywheel(token, seed)
        w1 = start_worker(svc, "w1", lease_ms=1500, env={"DEXFLY_FAULT_HOLD_STAGE": stage})
        svc.poll(f"w1 to be half-way through {stage}",
                 lambda: f"fault hook: holding in stage {stage} " in (tmp_path / "w1.log").read_text())
        svc.poll(f"the job's progress to show {stage}",
                 lambda: (j := svc.json("GET", f"/api/v1/jobs/{fly['id']}"))["status"] == "running"
                 and j["stage"] == stage)
        stages_dir = svc.data / "jobs" / str(fly["id"]) / "run" / "stages"
        w1.send_signal(signal.SIGKILL)
        w1.wait(timeout=30)
        # The markers of the stages finished before the kill (a marker is written when its
        # stage is complete): the resumed job must read them back, not rerun their stages.
        before = {m.name: (m.stat().st_mtime_ns, m.read_bytes()) for m in stages_dir.glob("*.json")}
        assert not any(stage in name for name in before), (stage, sorted(before))
        if stage != "warmup":
            assert "warmup.json" in before, sorted(before)

        start_worker(svc, "w2", lease_ms=5000)
        done = wait_job(svc, fly["id"])
        assert done["status"] == "succeeded", f"{done}; see {tmp_path}"
        assert done["attempts"] == 2
        kinds = [e for e, _ in sse_events(svc, fly["id"])]
        assert "lease_expired" in kinds, kinds
        after = {m.name: (m.stat().st_mtime_ns, m.read_bytes()) for m in stages_dir.glob("*.json")}
        for name, old in before.items():
            assert after.get(name) == old, f"stage {name} was rerun or rewritten after the kill"
        assert any(stage in name for name in set(after) - set(before)), f"{stage} never finished"

        ds = svc.json("GET", f"/api/v1/datasets/{done['result']['dataset_id']}")
        trajs = svc.json("GET", f"/api/v1/datasets/{ds['id']}/trajectories")
        assert len(trajs) == ds["trajectories"] >= 1
        assert len({t["name"] for t in trajs}) == len(trajs), "a trajectory is listed twice"
        assert len({t["sha256"] for t in trajs}) == len(trajs), "two entries share one file"
        for t in trajs:
            status, _, body = svc.request("GET", f"/api/v1/trajectories/{t['id']}/file")
            assert status == 200 and hashlib.sha256(body).hexdigest() == t["sha256"], t["name"]
    finally:
        svc.close()


def test_three_workers_share_twenty_jobs_each_run_once(tmp_path):
    """3 worker processes over 20 queued jobs on one SQLite file: every job succeeds, each is
    claimed exactly once (one `started` event, attempts 1), and no worker error reaches a user."""
    svc = Service(tmp_path, worker=False)
    try:
        token, _ = svc.token()
        seed = svc.upload_grasp_seed(token)
        jobs = [svc.json("POST", "/api/v1/jobs", {"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]],
                                                  "preset": "smoke",
                                                  "overrides": {"scenarios": 1, "max_tries": 1, "threads": 1, "seed": k}},
                         token=token, expect=202) for k in range(20)]
        for n in range(3):
            start_worker(svc, f"w{n}", lease_ms=30_000)
        for j in jobs:
            done = wait_job(svc, j["id"])
            assert done["status"] == "succeeded" and done["attempts"] == 1, done
            started = [d for e, d in sse_events(svc, j["id"]) if e == "started"]
            assert len(started) == 1, started
        assert len(svc.json("GET", "/api/v1/datasets?limit=100")) == 20
        for n in range(3):
            log = (tmp_path / f"w{n}.log").read_text()
            assert "database is locked" not in log and "SQLITE_BUSY" not in log, log[-2000:]
    finally:
        svc.close()


def send_half_an_upload(svc, token, body, timeout=120):
    """Starts a seed upload of `body` and sends only its first half; returns the open connection."""
    c = svc.conn(timeout=timeout)
    c.putrequest("POST", "/api/v1/seeds?task=grasp")
    c.putheader("Authorization", f"Bearer {token}")
    c.putheader("Content-Type", "application/octet-stream")
    c.putheader("Content-Length", str(len(body)))
    c.endheaders()
    c.send(body[: len(body) // 2])
    return c


def test_a_server_killed_during_an_upload_leaves_no_seed(tmp_path):
    """kill -9 the server while a seed upload is half sent: after a restart on the same database
    and data directory no seed is listed, no file is stored, the temp file is gone, and the same
    upload then succeeds."""
    grasp = (SEEDS / "grasp.mcap").read_bytes()
    svc = Service(tmp_path, worker=False)
    try:
        token, _ = svc.token()
        c = send_half_an_upload(svc, token, grasp)
        svc.poll("the upload to reach disk", lambda: any((svc.data / "tmp").iterdir()), deadline_s=60)
        svc.server.send_signal(signal.SIGKILL)
        svc.server.wait(timeout=30)
        c.close()
    finally:
        svc.close()
    assert not any((svc.data / "seeds").iterdir())

    again = Service(tmp_path, worker=False)
    try:
        assert again.json("GET", "/api/v1/seeds") == []
        assert not any((again.data / "tmp").iterdir()), "the interrupted upload's temp file is swept at start"
        token, _ = again.token("second")
        seed = again.json("POST", "/api/v1/seeds?task=grasp", grasp, token=token, expect=201,
                          headers={"Content-Type": "application/octet-stream"})
        assert seed["sha256"] == hashlib.sha256(grasp).hexdigest()
    finally:
        again.close()


def multipart(field, filename, data):
    boundary = "dexflyboundary1234"
    body = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"{field}\"; filename=\"{filename}\"\r\n"
            f"Content-Type: application/octet-stream\r\n\r\n").encode() + data + f"\r\n--{boundary}--\r\n".encode()
    return body, {"Content-Type": f"multipart/form-data; boundary={boundary}"}


def test_bad_uploads_get_codes_and_leave_nothing(tmp_path):
    cap = 200_000
    grasp = (SEEDS / "grasp.mcap").read_bytes()
    handover = (SEEDS / "handover.mcap").read_bytes()
    assert len(grasp) < cap < len(handover)
    svc = Service(tmp_path, server_args=("--max-upload-bytes", str(cap)), worker=False)
    try:
        token, _ = svc.token()
        cases = [
            ("truncated", "grasp", grasp[: len(grasp) // 2], 422, "truncated_file"),
            ("not mcap", "grasp", b"hello world\n" * 100, 422, "not_mcap"),
            ("empty", "grasp", b"", 422, "not_mcap"),
            ("wrong task", "pour", grasp, 422, "task_mismatch"),
            ("unknown task", "juggle", grasp, 422, "unknown_task"),
            ("oversized", "handover", handover, 413, "payload_too_large"),
        ]
        for name, task, data, status, code in cases:
            got, h, body = svc.request("POST", f"/api/v1/seeds?task={task}", data, token=token)
            err = json.loads(body)
            assert (got, err["code"]) == (status, code), f"{name}: {got} {err}"
            assert err["message"] and h["content-type"] == "application/json"
        # A corrupted byte in the middle: the reader names the problem, still a 4xx.
        bad = bytearray(grasp)
        bad[len(bad) // 2] ^= 0xFF
        got, _, body = svc.request("POST", "/api/v1/seeds?task=grasp", bytes(bad), token=token)
        assert got == 422 and json.loads(body)["code"] in ("invalid_trajectory", "truncated_file"), body
        # Nothing was left behind: no record, no file, no temp file.
        assert svc.json("GET", "/api/v1/seeds") == []
        assert list((svc.data / "seeds").iterdir()) == []
        assert list((svc.data / "tmp").iterdir()) == []
        assert svc.json("GET", "/api/v1/jobs") == []
        # The same file as a multipart form is accepted.
        body, headers = multipart("file", "grasp.mcap", grasp)
        seed = svc.json("POST", "/api/v1/seeds?task=grasp", body, token=token, expect=201, headers=headers)
        assert seed["sha256"] == hashlib.sha256(grasp).hexdigest()
        status, _, got = svc.request("GET", f"/api/v1/seeds/{seed['id']}/file")
        assert status == 200 and got == grasp
    finally:
        svc.close()


def test_a_full_disk_during_an_upload_is_507_and_keeps_what_was_stored(tmp_path):
    """The server's file size limit (RLIMIT_FSIZE, SIGXFSZ ignored: writes past it fail with EFBIG,
    as on a full disk) is below one upload: that upload gets 507 with a JSON code, its temp file is
    gone, the seed stored before it is untouched, and the next upload that fits succeeds."""
    limit = 1 << 20
    grasp = (SEEDS / "grasp.mcap").read_bytes()
    lift = (SEEDS / "lift.mcap").read_bytes()
    assert len(grasp) < limit and len(lift) < limit

    def small_disk():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    svc = Service(tmp_path, worker=False, server_preexec=small_disk)
    try:
        token, _ = svc.token()
        first = svc.json("POST", "/api/v1/seeds?task=grasp", grasp, token=token, expect=201)
        big = MCAP_MAGIC + os.urandom(2 * limit)
        status, h, body = svc.request("POST", "/api/v1/seeds?task=grasp", big, token=token,
                                      headers={"Content-Type": "application/octet-stream"})
        err = json.loads(body)
        assert (status, err["code"]) == (507, "insufficient_storage"), (status, err)
        assert "disk" in err["message"] and h["content-type"] == "application/json"
        assert list((svc.data / "tmp").iterdir()) == [], "the failed upload's temp file is left"
        seeds = svc.json("GET", "/api/v1/seeds")
        assert [s["id"] for s in seeds] == [first["id"]]
        status, _, stored = svc.request("GET", f"/api/v1/seeds/{first['id']}/file")
        assert status == 200 and hashlib.sha256(stored).hexdigest() == first["sha256"]
        second = svc.json("POST", "/api/v1/seeds?task=lift", lift, token=token, expect=201)
        assert second["sha256"] == hashlib.sha256(lift).hexdigest()
        assert len(list((svc.data / "seeds").iterdir())) == 2
    finally:
        svc.close()


def test_a_stalled_upload_gets_408_and_leaves_nothing(tmp_path):
    """A client that stops sending half-way through an upload is cut off at the request timeout
    with a JSON 408; no seed and no temp file remain, and the server keeps serving."""
    grasp = (SEEDS / "grasp.mcap").read_bytes()
    svc = Service(tmp_path, server_args=("--request-timeout-ms", "1500"), worker=False)
    try:
        token, _ = svc.token()
        c = send_half_an_upload(svc, token, grasp, timeout=60)
        r = c.getresponse()  # the server answers without waiting for the rest
        err = json.loads(r.read())
        c.close()
        assert (r.status, err["code"]) == (408, "request_timeout"), (r.status, err)
        assert svc.json("GET", "/api/v1/seeds") == []
        svc.poll("the temp file to be removed", lambda: not any((svc.data / "tmp").iterdir()), deadline_s=30)
        assert not any((svc.data / "seeds").iterdir())
        svc.json("POST", "/api/v1/seeds?task=grasp", grasp, token=token, expect=201,
                 headers={"Content-Type": "application/octet-stream"})
    finally:
        svc.close()


def test_an_export_cut_off_by_a_crash_is_swept_and_rebuilt(tmp_path):
    """A worker killed while it builds a LeRobot export leaves the build's hidden staging folder
    under data/exports/ and no published export (the build renames the folder into place only
    when complete), so the archive is never served half-built. The next export job of that
    dataset and format removes the staging folder and builds the export whole; another
    export's staging folder is left alone."""
    svc = Service(tmp_path)
    try:
        token, _ = svc.token()
        seed = svc.upload_grasp_seed(token)
        ds_id = svc.smoke_augment(token, seed, 1)
        svc.worker.send_signal(signal.SIGKILL)
        svc.worker.wait(timeout=30)
    finally:
        svc.close()
    # What the kill leaves mid-build: the staging folder with part of the export in it.
    staging = svc.data / "exports" / f".dataset-{ds_id}-lerobot.k9Xq2a"
    (staging / "meta").mkdir(parents=True)
    (staging / "meta" / "info.json").write_text('{"codebase_version": "v3.0", "total_epis')
    other = svc.data / "exports" / f".dataset-{ds_id + 1}-lerobot.Zz81pQ"
    other.mkdir()
    again = Service(tmp_path)
    try:
        url = f"/api/v1/datasets/{ds_id}/archive?format=lerobot"
        status, _, body = again.request("GET", url)
        assert status == 202, (status, body[:300])
        done = wait_job(again, json.loads(body)["id"])
        assert done["status"] == "succeeded", done
        assert not staging.exists(), "the interrupted export's staging folder is left"
        assert other.exists(), "another export's staging folder was removed"
        status, h, tar_bytes = again.request("GET", url)
        assert status == 200 and h["content-type"] == "application/x-tar", tar_bytes[:300]
        with tarfile.open(fileobj=io.BytesIO(tar_bytes)) as tf:
            info = json.load(tf.extractfile(f"dataset-{ds_id}-lerobot/meta/info.json"))
        ds = again.json("GET", f"/api/v1/datasets/{ds_id}")
        assert info["codebase_version"] == "v3.0" and info["total_episodes"] == ds["trajectories"]
        names = sorted(p.name for p in (again.data / "exports").iterdir())
        assert names == [other.name, f"dataset-{ds_id}-lerobot"], names
    finally:
        again.close()


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(data):
    """(width, height) of a PNG, from its signature and IHDR chunk."""
    assert data[:8] == PNG_SIGNATURE, data[:16]
    assert data[12:16] == b"IHDR", data[:32]
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_camera_frames_contact_sheet_and_environment_thumbnails(tmp_path):
    """Camera images rendered by the server over HTTP, with reads behind the token
    (--auth-reads): a seed's and a trajectory's frame (PNG, 224 px by default, the size asked
    for otherwise, an ETag that answers 304), refusals with their codes, a dataset's contact
    sheet (a row per trajectory), the twelve environments and a thumbnail."""
    svc = Service(tmp_path, server_args=["--auth-reads"])
    try:
        token, _ = svc.token()
        seed = svc.upload_grasp_seed(token)
        status, _, body = svc.request("GET", f"/api/v1/seeds/{seed['id']}/frame")
        assert status == 401 and json.loads(body)["code"] == "unauthorized"

        status, h, png = svc.request("GET", f"/api/v1/seeds/{seed['id']}/frame", token=token)
        assert status == 200 and h["content-type"] == "image/png", png[:300]
        assert png_size(png) == (224, 224)
        status, _, again = svc.request("GET", f"/api/v1/seeds/{seed['id']}/frame", token=token,
                                       headers={"If-None-Match": h["etag"]})
        assert status == 304 and again == b""
        last = seed["steps"] - 1
        status, _, png = svc.request("GET", f"/api/v1/seeds/{seed['id']}/frame?camera=wrist&step={last}&size=96",
                                     token=token)
        assert status == 200 and png_size(png) == (96, 96)
        for query, want in [("camera=top", (422, "unknown_camera")), (f"step={last + 1}", (422, "step_out_of_range")),
                            ("size=4096", (400, "bad_request"))]:
            status, _, body = svc.request("GET", f"/api/v1/seeds/{seed['id']}/frame?{query}", token=token)
            assert (status, json.loads(body)["code"]) == want, (query, status, body)

        job = svc.json("POST", "/api/v1/jobs", {"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]],
                                                "preset": "smoke", "overrides": {"scenarios": 2, "threads": 2}},
                       token=token, expect=202)
        done = svc.poll(f"job {job['id']} to end",
                        lambda: (j := svc.json("GET", f"/api/v1/jobs/{job['id']}", token=token))["status"]
                        not in ("queued", "running") and j)
        assert done["status"] == "succeeded", done
        ds_id = done["result"]["dataset_id"]
        trajs = svc.json("GET", f"/api/v1/datasets/{ds_id}/trajectories", token=token)
        t = trajs[0]
        replay = svc.json("GET", f"/api/v1/trajectories/{t['id']}/replay", token=token)
        assert replay["cameras"][0] == "front" and "wrist" in replay["cameras"]
        status, h, png = svc.request("GET", f"/api/v1/trajectories/{t['id']}/frame?step={t['length'] - 1}",
                                     token=token)
        assert status == 200 and h["content-type"] == "image/png" and png_size(png) == (224, 224)

        status, h, sheet = svc.request("GET", f"/api/v1/datasets/{ds_id}/contact-sheet", token=token)
        assert status == 200 and h["content-type"] == "image/png", sheet[:300]
        rows = min(12, len(trajs))
        assert png_size(sheet) == (4 + 2 * (2 + 112), rows * 112 + (rows - 1) * 2)

        envs = svc.json("GET", "/api/v1/environments", token=token)
        assert [e["id"] for e in envs] == list(range(12))
        assert {"id", "name", "table_height_m", "table_friction", "look"} <= set(envs[0])
        status, h, thumb = svc.request("GET", "/api/v1/environments/11/thumbnail.png", token=token)
        assert status == 200 and png_size(thumb) == (224, 224)
        status, _, body = svc.request("GET", "/api/v1/environments/12/thumbnail.png", token=token)
        assert status == 404 and json.loads(body)["code"] == "not_found"
    finally:
        svc.close()


def dataset_cli(svc, *args, ok=True):
    """`dexfly-server dataset ...` on the service's database: the JSON lines it prints."""
    p = subprocess.run([svc.server_bin, "--db", svc.db, "dataset", *map(str, args)],
                       capture_output=True, text=True, timeout=120)
    if not ok:
        assert p.returncode != 0, p.stdout
        return p.stderr
    assert p.returncode == 0, p.stderr
    return [json.loads(line) for line in p.stdout.splitlines() if line.strip()]


def test_datasets_derived_and_deleted_from_the_command_line(service, tmp_path):
    """`dexfly-server dataset filter|split|merge|sample|delete` against the running service's
    database: what it makes is what the API then serves, its refusals exit non-zero naming the
    code, and a delete keeps the files a derived dataset uses."""
    svc = service
    token, _ = svc.token()
    seed = svc.upload_grasp_seed(token)
    parent = svc.smoke_augment(token, seed, 3)
    rows = svc.json("GET", f"/api/v1/datasets/{parent}/trajectories")
    assert len({(t["object_id"], t["env_id"], t["pose_id"]) for t in rows}) >= 2, rows

    [child] = dataset_cli(svc, "filter", parent, "--success", "true")
    assert child["operation"] == {"op": "filter", "parents": [parent], "select": {"success": True}}
    assert child["trajectories"] == sum(t["success"] for t in rows)
    assert svc.json("GET", f"/api/v1/datasets/{child['id']}")["lineage"]["parents"] == [{"id": parent, "exists": True}]
    train, val = dataset_cli(svc, "split", child["id"], "--validation", "0.5", "--seed", "2")
    assert (train["operation"]["part"], val["operation"]["part"]) == ("train", "validation")
    assert train["trajectories"] + val["trajectories"] == child["trajectories"]
    [merged] = dataset_cli(svc, "merge", train["id"], val["id"])
    assert merged["trajectories"] == child["trajectories"]
    [sampled] = dataset_cli(svc, "sample", merged["id"], "--per-scenario", "1")
    assert sampled["trajectories"] == sampled["configs"]
    [shown] = dataset_cli(svc, "show", child["id"])
    assert shown["lineage"]["children"] == [train["id"], val["id"]]

    err = dataset_cli(svc, "filter", parent, "--object", "no_such_object", ok=False)
    assert "invalid_derivation" in err and "no_such_object" in err, err
    err = dataset_cli(svc, "merge", parent, 424242, ok=False)
    assert "unknown_dataset" in err, err

    # The parent goes; the files the derived datasets use stay and still download.
    [gone] = dataset_cli(svc, "delete", parent, "--data", svc.data)
    assert gone["trajectories"] == len(rows) and gone["files_kept"] == child["trajectories"], gone
    assert svc.request("GET", f"/api/v1/datasets/{parent}")[0] == 404
    t = svc.json("GET", f"/api/v1/datasets/{child['id']}/trajectories")[0]
    status, _, body = svc.request("GET", f"/api/v1/trajectories/{t['id']}/file")
    assert status == 200 and hashlib.sha256(body).hexdigest() == t["sha256"]


def test_a_flywheel_dataset_filtered_and_split_exports_to_the_current_lerobot(tmp_path):
    """Issue 24's acceptance, as a user scripts it: a smoke flywheel's dataset filtered to the
    successes of two objects, split by scenario, the train split exported to LeRobot and loaded by
    the current lerobot release; the parent cannot be deleted while a job holds it, and can after."""
    from test_export import read_with_current_lerobot

    svc = Service(tmp_path, worker=False)
    try:
        token, _ = svc.token()
        worker = start_worker(svc, "w1", 10_000)
        seed = svc.upload_grasp_seed(token)
        fly = svc.json("POST", "/api/v1/jobs", {"kind": "flywheel", "task": "grasp", "seed_ids": [seed["id"]],
                                                "preset": "smoke", "overrides": {"aep_objects": "introduced"}},
                       token=token, expect=202)
        done = wait_job(svc, fly["id"])
        assert done["status"] == "succeeded", f"{done}; see {tmp_path / 'w1.log'}"
        worker.send_signal(signal.SIGTERM)
        worker.wait(timeout=60)
        parent = done["result"]["dataset_id"]
        rows = svc.json("GET", f"/api/v1/datasets/{parent}/trajectories")
        two = sorted({t["object_id"] for t in rows})[:2]
        assert len(two) == 2, rows

        [child] = svc.json("POST", "/api/v1/datasets", {"op": "filter", "parents": [parent],
                                                        "select": {"objects": two, "success": True}},
                           token=token, expect=201)
        assert child["trajectories"] == sum(t["object_id"] in two and t["success"] for t in rows)
        train, val = svc.json("POST", "/api/v1/datasets", {"op": "split", "parents": [child["id"]], "validation": 0.5},
                              token=token, expect=201)
        scen = lambda d: {(t["object_id"], t["env_id"], t["pose_id"])
                          for t in svc.json("GET", f"/api/v1/datasets/{d['id']}/trajectories")}
        assert scen(train) and scen(val) and not scen(train) & scen(val)

        # Exports are jobs: queued now, built once a worker runs. The parent's holds the parent.
        export = svc.json("GET", f"/api/v1/datasets/{train['id']}/archive?format=lerobot", expect=202)
        holder = svc.json("GET", f"/api/v1/datasets/{parent}/archive?format=hdf5", expect=202)
        status, _, body = svc.request("DELETE", f"/api/v1/datasets/{parent}", token=token)
        assert status == 409 and json.loads(body)["code"] == "dataset_in_use", body
        assert f"job {holder['id']}" in json.loads(body)["message"]
        start_worker(svc, "w2", 10_000)
        for j in (export, holder):
            assert wait_job(svc, j["id"])["status"] == "succeeded"
        status, _, tar = svc.request("GET", f"/api/v1/datasets/{train['id']}/archive?format=lerobot")
        assert status == 200
        with tarfile.open(fileobj=io.BytesIO(tar)) as t:
            t.extractall(tmp_path / "download", filter="data")
        got = read_with_current_lerobot(tmp_path / "download" / f"dataset-{train['id']}-lerobot", ["0:0"])
        assert got["episodes"] == train["trajectories"], got
        assert got["items"][0]["frame_index"] == 0

        gone = svc.json("DELETE", f"/api/v1/datasets/{parent}", token=token)
        assert gone["files_kept"] == child["trajectories"] and gone["exports_removed"] == [f"exports/dataset-{parent}-hdf5"]
    finally:
        svc.close()
