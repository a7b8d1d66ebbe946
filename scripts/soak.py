#!/usr/bin/env python3
"""Soak test of the service (issue 10; opt-in, not part of the test command).

Starts the real dexfly-server and dexfly-worker on a temp SQLite file and a free port, then for
--seconds runs a mixed, bounded load on loopback: readers (job list, dataset list, trajectory
listings), downloaders (trajectory files with and without Range, a dataset archive), a job
submitter (a small augment job every --job-every seconds, --max-jobs at most) and SSE subscribers
that follow each job to its end. Every request is counted by class with its status and latency;
the server's resident memory is sampled every 10 s. Pass: zero 5xx and zero transport errors,
every submitted job succeeded, and the last memory sample within 25 % (and 64 MiB) of the first
one taken after warm-up. The last stdout line is the JSON summary.

    python scripts/soak.py --seconds 600      # binaries from DEXFLY_SERVER_BIN / DEXFLY_WORKER_BIN
"""

import argparse
import json
import os
import pathlib
import random
import sys
import tempfile
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
import test_service_e2e as e2e  # noqa: E402  (the same Service harness as the e2e tests)


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def pct(xs, q):
    if not xs:
        return None
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=600)
    ap.add_argument("--readers", type=int, default=4)
    ap.add_argument("--downloaders", type=int, default=2)
    ap.add_argument("--job-every", type=float, default=20)
    ap.add_argument("--max-jobs", type=int, default=40)
    ap.add_argument("--max-requests", type=int, default=2_000_000, help="bound on the request count")
    a = ap.parse_args()

    tmp = pathlib.Path(tempfile.mkdtemp(prefix="dexfly-soak-"))
    svc = e2e.Service(tmp)
    lock = threading.Lock()
    stats = {}  # class -> {"n", "5xx", "4xx", "lat"}
    errors = []
    stop = threading.Event()
    total = [0]

    def record(cls, status, dt):
        with lock:
            s = stats.setdefault(cls, {"n": 0, "4xx": 0, "5xx": 0, "lat": []})
            s["n"] += 1
            s["lat"].append(dt)
            if 400 <= status < 500:
                s["4xx"] += 1
            if status >= 500:
                s["5xx"] += 1
            total[0] += 1
            if total[0] >= a.max_requests:
                stop.set()

    def call(cls, method, path, body=None, token=None, headers=None):
        t0 = time.perf_counter()
        try:
            status, h, data = svc.request(method, path, body, token, headers)
        except Exception as ex:  # a transport error is a failure of the soak
            with lock:
                errors.append(f"{cls}: {ex!r}")
            return None, None, None
        record(cls, status, time.perf_counter() - t0)
        return status, h, data

    try:
        token, _ = svc.token("soak")
        grasp = (e2e.SEEDS / "grasp.mcap").read_bytes()
        seed = svc.json("POST", "/api/v1/seeds?task=grasp", grasp, token=token, expect=201)
        jobs = []

        def submit():
            k = 0
            while not stop.is_set() and k < a.max_jobs:
                status, _, data = call("submit", "POST", "/api/v1/jobs",
                                       {"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]],
                                        "preset": "smoke",
                                        "overrides": {"scenarios": 1, "max_tries": 1, "threads": 1, "seed": k}},
                                       token=token)
                if status == 202:
                    job = json.loads(data)
                    with lock:
                        jobs.append(job["id"])
                    threading.Thread(target=follow, args=(job["id"],), daemon=True).start()
                k += 1
                stop.wait(a.job_every)

        def follow(job_id):
            t0 = time.perf_counter()
            try:
                kinds = [ev for ev, _ in e2e.sse_events(svc, job_id, deadline_s=600)]
                record("sse", 200, time.perf_counter() - t0)
                if not kinds or kinds[-1] not in ("succeeded", "failed", "canceled"):
                    with lock:
                        errors.append(f"sse {job_id}: stream ended without a final event: {kinds[-3:]}")
            except Exception as ex:
                with lock:
                    errors.append(f"sse {job_id}: {ex!r}")

        def reader(i):
            rng = random.Random(i)
            while not stop.is_set():
                call("jobs", "GET", "/api/v1/jobs")
                status, _, data = call("datasets", "GET", "/api/v1/datasets")
                if status == 200:
                    ds = json.loads(data)
                    if ds:
                        d = rng.choice(ds)
                        call("trajectories", "GET", f"/api/v1/datasets/{d['id']}/trajectories")

        def downloader(i):
            rng = random.Random(100 + i)
            while not stop.is_set():
                status, _, data = call("datasets", "GET", "/api/v1/datasets")
                ds = json.loads(data) if status == 200 else []
                if not ds:
                    stop.wait(0.5)
                    continue
                d = rng.choice(ds)
                status, _, data = call("trajectories", "GET", f"/api/v1/datasets/{d['id']}/trajectories")
                ts = json.loads(data) if status == 200 else []
                if ts:
                    t = rng.choice(ts)
                    call("download", "GET", f"/api/v1/trajectories/{t['id']}/file")
                    call("download_range", "GET", f"/api/v1/trajectories/{t['id']}/file", headers={"Range": "bytes=0-4095"})
                if rng.random() < 0.05:
                    call("archive", "GET", f"/api/v1/datasets/{d['id']}/archive?format=mcap")

        threads = [threading.Thread(target=submit, daemon=True)]
        threads += [threading.Thread(target=reader, args=(i,), daemon=True) for i in range(a.readers)]
        threads += [threading.Thread(target=downloader, args=(i,), daemon=True) for i in range(a.downloaders)]
        t_start = time.monotonic()
        for t in threads:
            t.start()
        mem = []
        while not stop.is_set() and time.monotonic() - t_start < a.seconds:
            mem.append((round(time.monotonic() - t_start), rss_kib(svc.server.pid)))
            stop.wait(10)
        stop.set()
        for t in threads:
            t.join(timeout=120)
        # Let the last jobs finish so "every job succeeded" is checked, not assumed.
        for j in list(jobs):
            e2e.wait_job(svc, j, deadline_s=600)
        statuses = {j: svc.json("GET", f"/api/v1/jobs/{j}")["status"] for j in jobs}
        wall = time.monotonic() - t_start
    finally:
        svc.close()

    warm = [m for t, m in mem if t >= 60] or [m for _, m in mem]
    first, last = (warm[0], warm[-1]) if warm else (0, 0)
    summary = {
        "seconds": round(wall, 1),
        "requests": total[0],
        "requests_per_s": round(total[0] / wall, 1) if wall else None,
        "http_5xx": sum(s["5xx"] for s in stats.values()),
        "http_4xx": sum(s["4xx"] for s in stats.values()),
        "transport_errors": len(errors),
        "errors": errors[:10],
        "jobs": len(statuses),
        "jobs_succeeded": sum(1 for s in statuses.values() if s == "succeeded"),
        "by_class": {c: {"n": s["n"], "5xx": s["5xx"], "p50_ms": round(1000 * pct(s["lat"], 0.5), 2),
                         "p99_ms": round(1000 * pct(s["lat"], 0.99), 2)} for c, s in sorted(stats.items())},
        "p99_ms_all": round(1000 * pct([x for s in stats.values() for x in s["lat"]], 0.99), 2),
        "server_rss_kib": {"first_after_warmup": first, "last": last, "max": max((m for _, m in mem), default=0),
                           "samples": len(mem)},
    }
    ok = (summary["http_5xx"] == 0 and not errors and summary["jobs_succeeded"] == summary["jobs"]
          and last <= max(first * 1.25, first + 64 * 1024))
    summary["pass"] = ok
    print(json.dumps(summary))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
