"""The Python client against the real dexfly-server and dexfly-worker (binaries from
DEXFLY_SERVER_BIN / DEXFLY_WORKER_BIN): the generated operations (dexfly_api) queue a job and read
its dataset; the hand-written layer (dexfly_client) uploads a seed, follows the job over SSE and
downloads the dataset's archive and its LeRobot export through a proxy that cuts the first
download half-way, so the client must resume with Range / If-Range. Run with the client venv:
`$DEXFLY_CLIENT_PYTHON -m pytest clients/python/tests` (scripts/test.sh does)."""

import hashlib
import json
import os
import pathlib
import socket
import subprocess
import tarfile
import threading
import urllib.parse

import pytest

from dexfly_api.api.datasets import get_dataset
from dexfly_api.api.jobs import create_job
from dexfly_api.models import JobKind, JobRequest
from dexfly_client import Dexfly, DexflyError

ROOT = pathlib.Path(__file__).resolve().parents[3]
SEED = ROOT / "assets" / "seeds" / "grasp.mcap"


def binary(var):
    path = os.environ.get(var)
    if not path:
        pytest.skip(f"{var} not set (scripts/test.sh sets it)")
    return path


class CuttingProxy:
    """Forwards TCP to `upstream`; the first 200 answer to a request whose line matches
    `cut_path` (and carries no Range header) is cut after `cut_after` bytes. Records each
    request head."""

    def __init__(self, upstream, cut_path, cut_after):
        self.upstream, self.cut_path, self.cut_after = upstream, cut_path, cut_after
        self.cuts, self.requests = 0, []
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while True:
            try:
                client, _ = self.sock.accept()
            except OSError:
                return
            threading.Thread(target=self._serve, args=(client,), daemon=True).start()

    def _serve(self, client):
        up = socket.create_connection(self.upstream)
        head = b""
        while b"\r\n\r\n" not in head:
            data = client.recv(65536)
            if not data:
                break
            head += data
        self.requests.append(head.split(b"\r\n\r\n")[0].decode("latin-1"))
        up.sendall(head)
        first_line = head.split(b"\r\n")[0].decode("latin-1")
        may_cut = self.cut_path in first_line and b"\r\nrange:" not in head.lower()

        def upstream_to_client():
            sent, cut = 0, None
            try:
                while True:
                    data = up.recv(65536)
                    if not data:
                        break
                    if cut is None:  # only a whole (200) answer is cut, and only once
                        cut = may_cut and data.startswith(b"HTTP/1.1 200") and self.cuts == 0
                        if cut:
                            self.cuts += 1
                    if cut and sent + len(data) > self.cut_after:
                        client.sendall(data[: self.cut_after - sent])
                        break
                    client.sendall(data)
                    sent += len(data)
            except OSError:
                pass
            finally:
                for s in (client, up):
                    try:
                        s.shutdown(socket.SHUT_RDWR)
                    except OSError:
                        pass
                    s.close()

        threading.Thread(target=upstream_to_client, daemon=True).start()

        def client_to_upstream():
            try:
                while True:
                    data = client.recv(65536)
                    if not data:
                        break
                    up.sendall(data)
            except OSError:
                pass

        threading.Thread(target=client_to_upstream, daemon=True).start()


@pytest.fixture
def service(tmp_path):
    server_bin, worker_bin = binary("DEXFLY_SERVER_BIN"), binary("DEXFLY_WORKER_BIN")
    db, data = f"sqlite://{tmp_path / 'service.db'}", tmp_path / "data"
    procs = []
    server = subprocess.Popen([server_bin, "--db", db, "--data", str(data), "--bind", "127.0.0.1:0",
                               "--web", str(ROOT / "web"), "--sse-poll-ms", "50"],
                              stdout=subprocess.PIPE, stderr=open(tmp_path / "server.log", "w"), text=True)
    procs.append(server)
    line = server.stdout.readline()
    assert "listening on http://" in line, line
    base = line.split()[-1]
    procs.append(subprocess.Popen([worker_bin, "--db", db, "--data", str(data), "--id", "client-test",
                                   "--poll-ms", "50", "--heartbeat-ms", "300", "--threads", "2"],
                                  stdout=subprocess.DEVNULL, stderr=open(tmp_path / "worker.log", "w")))
    token = subprocess.run([server_bin, "--db", db, "token", "create", "--name", "client"],
                           capture_output=True, text=True, check=True, timeout=60).stdout.strip().splitlines()[-1]
    try:
        yield base, token
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def sha256(path):
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def test_generated_client_and_resumed_downloads(service, tmp_path):
    base, token = service
    dx = Dexfly(base, token, progress=False)
    # The document the client was generated from is the one this server serves.
    served = dx.request("GET", "/openapi.json")
    assert served == json.loads((ROOT / "clients" / "python" / "openapi.json").read_text())
    seed = dx.upload_seed("grasp", SEED)
    assert seed["task"] == "grasp" and seed["size_bytes"] == SEED.stat().st_size

    # The generated operation queues the job; the layer follows it to its end over SSE.
    job = create_job.sync(client=dx.api, body=JobRequest.from_dict(
        {"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]], "preset": "smoke",
         "overrides": {"scenarios": 2, "threads": 1}}))
    assert job.kind == JobKind.AUGMENT and job.status.value == "queued"
    events = []
    done = dx.wait_job(job.id, check=True, timeout=600, on_progress=events.append)
    assert done["status"] == "succeeded", done
    assert any(e.get("kind") == "progress" for e in events), events
    ds_id = done["result"]["dataset_id"]
    ds = get_dataset.sync(id=ds_id, client=dx.api)
    assert ds.id == ds_id and ds.trajectories >= 1 and ds.lineage.parents == []

    # The archive straight, then through a proxy that cuts the first try half-way.
    direct = dx.download_archive(ds_id, tmp_path / "direct.tar")
    size = direct.stat().st_size
    up = urllib.parse.urlsplit(base)
    proxy = CuttingProxy((up.hostname, up.port), "/archive", size // 2)
    via = Dexfly(f"http://127.0.0.1:{proxy.port}", token, progress=False)
    resumed = via.download_archive(ds_id, tmp_path / "resumed.tar")
    assert proxy.cuts == 1
    ranges = [r for r in proxy.requests if "/archive" in r and "range: bytes=" in r.lower()]
    assert len(ranges) == 1 and "if-range:" in ranges[0].lower(), proxy.requests
    assert sha256(resumed) == sha256(direct)
    with tarfile.open(resumed) as t:
        names = t.getnames()
    assert f"dataset-{ds_id}/dataset.json" in names
    assert sum(n.endswith(".mcap") for n in names) == ds.trajectories

    # The LeRobot export: a 202 with its job first; the layer waits, then downloads (cut again).
    proxy2 = CuttingProxy((up.hostname, up.port), "format=lerobot", 3000)
    via2 = Dexfly(f"http://127.0.0.1:{proxy2.port}", token, progress=False)
    export = via2.download_archive(ds_id, tmp_path / "lerobot.tar", format="lerobot")
    assert proxy2.cuts == 1
    assert any("range: bytes=" in r.lower() for r in proxy2.requests), proxy2.requests
    with tarfile.open(export) as t:
        assert f"dataset-{ds_id}-lerobot/meta/info.json" in t.getnames()
    assert sha256(export) == sha256(dx.download_archive(ds_id, tmp_path / "lerobot2.tar", format="lerobot"))

    # The LeRobot export imported back, from its unpacked folder (the layer sends it as a tar):
    # a dataset of as many trajectories; a folder whose info.json names another feature is
    # refused naming it.
    folder = tmp_path / "unpacked"
    with tarfile.open(export) as t:
        t.extractall(folder, filter="data")
    root = folder / f"dataset-{ds_id}-lerobot"
    imported = dx.import_dataset(root)
    assert imported["status"] == "succeeded", imported
    new = get_dataset.sync(id=imported["result"]["dataset_id"], client=dx.api)
    assert new.trajectories == ds.trajectories and new.source == "imported"
    info = root / "meta" / "info.json"
    info.write_text(info.read_text().replace('"action"', '"actions"'))
    with pytest.raises(DexflyError) as e:
        dx.import_dataset(root)
    assert e.value.status == 422 and e.value.code == "import_mismatch"
    assert e.value.message.startswith("action"), e.value.message
    # The failures of an augment that 10 cm of action noise wrecks: each with its reason, and
    # the counts cover them.
    wrecked = create_job.sync(client=dx.api, body=JobRequest.from_dict(
        {"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]], "preset": "smoke",
         "overrides": {"scenarios": 2, "threads": 1, "noise_pos_m": 0.1, "noise_rot_rad": 0.5}}))
    dx.wait_job(wrecked.id, check=True, timeout=600)
    f = dx.failures(wrecked.id, stage="augment")
    assert f["total"] > 0 and f["total"] == len(f["items"]), f
    assert all(x["reason"] and x["kind"] != "unknown" for x in f["items"]), f
    assert sum(c["count"] for c in f["by_object"]) == f["total"]

    # Errors keep the API's code.
    with pytest.raises(DexflyError) as e:
        dx.download_archive(424242, tmp_path / "nope.tar")
    assert e.value.status == 404 and e.value.code == "not_found"
    assert not (tmp_path / "nope.tar").exists()
