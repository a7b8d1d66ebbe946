"""The hand-written layer over the generated `dexfly_api` package: what generators do badly.

- `Dexfly.download(path, dest)`: a file or archive streamed to disk, resumed after a dropped
  connection with `Range` + `If-Range` (the server's ETag), so an interrupted multi-gigabyte
  export continues where it stopped instead of starting over (and starts over when the file
  changed meanwhile).
- `Dexfly.download_archive(dataset_id, dest, format=...)`: an export that is not built yet is a
  202 with its `export` job: wait for the job, then download.
- `Dexfly.upload_seed(task, path)`: an MCAP seed as the raw body.
- `Dexfly.wait_job(job_id)`: follows the job's server-sent events with a progress bar on stderr
  and returns the job as it ended.

Everything else is the generated client: `Dexfly.api` is a `dexfly_api.AuthenticatedClient` (or
`Client` without a token) for `dexfly_api.api.<tag>.<operation>.sync(client=...)`.
"""

from __future__ import annotations

import io
import json
import os
import sys
import tarfile
import time
import urllib.parse
from pathlib import Path
from typing import Any, Callable, Optional

import httpx

from dexfly_api import AuthenticatedClient, Client

__all__ = ["Dexfly", "DexflyError", "JobFailed", "NotReady"]

TERMINAL = ("succeeded", "failed", "canceled")


class DexflyError(Exception):
    """An answer with the API's `{code, message}` error body."""

    def __init__(self, status: int, code: str, message: str):
        super().__init__(f"{status} {code}: {message}")
        self.status, self.code, self.message = status, code, message


class JobFailed(DexflyError):
    """`wait_job(..., check=True)` on a job that did not succeed."""

    def __init__(self, job: dict):
        super().__init__(200, job.get("status", "?"), job.get("error") or f"job {job.get('id')} {job.get('status')}")
        self.job = job


class NotReady(DexflyError):
    """A 202: the export is being built by `job` (download again once it has succeeded)."""

    def __init__(self, job: dict):
        super().__init__(202, "not_ready", f"being built by {job.get('kind', 'a')} job {job.get('id')}")
        self.job = job


def _error(r: httpx.Response) -> DexflyError:
    try:
        body = r.json()
        return DexflyError(r.status_code, body.get("code", "?"), body.get("message", r.text))
    except ValueError:
        return DexflyError(r.status_code, "?", r.text[:500])


class _Bar:
    """A one-line progress bar on stderr (no dependency); silent when `enabled` is false."""

    def __init__(self, label: str, enabled: bool):
        self.label, self.enabled, self.last = label, enabled, 0.0

    def show(self, done: float, total: Optional[float], note: str = "", force: bool = False):
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self.last < 0.2:
            return
        self.last = now
        if total:
            frac = max(0.0, min(1.0, done / total))
            bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
            line = f"\r{self.label} [{bar}] {100 * frac:5.1f}% {note}"
        else:
            line = f"\r{self.label} {note}"
        sys.stderr.write(line[:160].ljust(80))
        sys.stderr.flush()

    def done(self):
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


class Dexfly:
    """A session with one DexFlyWheel server (`base_url` without `/api/v1`)."""

    def __init__(self, base_url: str, token: Optional[str] = None, timeout: float = 60.0,
                 verify: Any = True, progress: Optional[bool] = None):
        self.base_url = base_url.rstrip("/")
        self.token = token
        self.timeout = timeout
        self.verify = verify
        # A bar only where someone watches (a terminal), unless told.
        self.progress = sys.stderr.isatty() if progress is None else progress
        if token:
            self.api = AuthenticatedClient(base_url=self.base_url, token=token, timeout=httpx.Timeout(timeout),
                                           verify_ssl=verify, raise_on_unexpected_status=True)
        else:
            self.api = Client(base_url=self.base_url, timeout=httpx.Timeout(timeout), verify_ssl=verify,
                              raise_on_unexpected_status=True)

    # -- plain requests -------------------------------------------------------------------------

    def _headers(self) -> dict:
        return {"Authorization": f"Bearer {self.token}"} if self.token else {}

    def _http(self, timeout: Optional[float] = None) -> httpx.Client:
        return httpx.Client(base_url=self.base_url, headers=self._headers(), verify=self.verify,
                            timeout=httpx.Timeout(timeout or self.timeout))

    def request(self, method: str, path: str, **kw) -> Any:
        """`/api/v1{path}` as JSON; an error answer raises `DexflyError` with its code."""
        with self._http() as c:
            r = c.request(method, f"/api/v1{path}", **kw)
        if r.status_code >= 400:
            raise _error(r)
        return r.json() if r.content else None

    # -- uploads --------------------------------------------------------------------------------

    def upload_seed(self, task: str, path: os.PathLike | str) -> dict:
        """Uploads an MCAP seed for `task`; returns the seed record (its replay job queued)."""
        data = Path(path).read_bytes()
        return self.request("POST", f"/seeds?task={task}", content=data,
                            headers={"Content-Type": "application/octet-stream"})

    def import_dataset(self, path: os.PathLike | str, *, as_seed: bool = False, episode: int = 0,
                       task: Optional[str] = None, wait: bool = True, **fill) -> dict:
        """Imports a robomimic `.hdf5`/`.h5` file or a LeRobot v3.0 dataset: a folder (sent as a
        tar of it), or a `.tar` as the archive routes serve. The server checks the headers at
        once (a mismatch raises `DexflyError` with code `import_mismatch`, naming the feature);
        with `wait` this follows the import job and returns it (`result.dataset_id`, or
        `result.seed_id` with `as_seed`), else the accepted answer. `fill`: `object`, `env`,
        `pose` for files without this project's metadata."""
        src = Path(path)
        if src.is_dir():
            buf = io.BytesIO()
            with tarfile.open(fileobj=buf, mode="w") as t:
                t.add(src, arcname=src.name)
            data = buf.getvalue()
        else:
            data = src.read_bytes()
        q = {"as": "seed" if as_seed else "dataset"}
        if as_seed:
            q["episode"] = str(episode)
        if task:
            q["task"] = task
        q.update({k: str(v) for k, v in fill.items() if v is not None})
        accepted = self.request("POST", "/imports?" + urllib.parse.urlencode(q), content=data,
                                headers={"Content-Type": "application/octet-stream"})
        if not wait:
            return accepted
        return self.wait_job(accepted["job"]["id"], check=True)

    def failures(self, job_id: int, **filters) -> dict:
        """A job's failed A_EP attempts and rollouts with their reasons (`items`, every page
        followed) and the counts per object and per scenario. `filters`: `stage`, `object`,
        `kind`, `env`, `pose`."""
        q = {k: str(v) for k, v in filters.items() if v is not None}
        items, page = [], None
        while page is None or len(items) < page["total"]:
            q.update(limit="1000", offset=str(len(items)))
            page = self.request("GET", f"/jobs/{job_id}/failures?" + urllib.parse.urlencode(q))
            if not page["items"]:
                break
            items.extend(page["items"])
        page["items"] = items
        return page

    # -- jobs -----------------------------------------------------------------------------------

    def wait_job(self, job_id: int, *, timeout: Optional[float] = None, check: bool = False,
                 on_progress: Optional[Callable[[dict], None]] = None) -> dict:
        """Follows `/jobs/{id}/events` (server-sent events; reconnecting with `Last-Event-ID`
        if the stream drops) until the job ends; returns the job. With `check`, a job that did
        not succeed raises `JobFailed`."""
        deadline = None if timeout is None else time.monotonic() + timeout

        def check_deadline():
            if deadline and time.monotonic() > deadline:
                raise TimeoutError(f"job {job_id} still running after {timeout} s")

        bar = _Bar(f"job {job_id}", self.progress)
        last_id = None
        try:
            while True:
                job = self.request("GET", f"/jobs/{job_id}")
                if job["status"] in TERMINAL:
                    break
                headers = {"Accept": "text/event-stream"}
                if last_id:
                    headers["Last-Event-ID"] = last_id
                try:
                    with self._http(timeout=None) as c, c.stream("GET", f"/api/v1/jobs/{job_id}/events",
                                                                 headers=headers) as r:
                        if r.status_code >= 400:
                            r.read()
                            raise _error(r)
                        event, data = None, []
                        for line in r.iter_lines():
                            check_deadline()
                            if line.startswith("id:"):
                                last_id = line[3:].strip()
                            elif line.startswith("event:"):
                                event = line[6:].strip()
                            elif line.startswith("data:"):
                                data.append(line[5:].strip())
                            elif line == "" and data:
                                ev = json.loads("\n".join(data))
                                data = []
                                if on_progress:
                                    on_progress(ev)
                                d = ev.get("data") or {}
                                if event == "progress":
                                    note = f"{d.get('stage', '')} {d.get('done', '')}/{d.get('total', '')}"
                                    bar.show(d.get("done") or 0, d.get("total"), note)
                except httpx.TransportError:  # includes a stream cut mid-way (RemoteProtocolError)
                    time.sleep(0.2)  # the stream dropped: read the job again, then reconnect
                check_deadline()
        finally:
            bar.done()
        if check and job["status"] != "succeeded":
            raise JobFailed(job)
        return job

    # -- downloads ------------------------------------------------------------------------------

    def download(self, path: str, dest: os.PathLike | str, *, retries: int = 5) -> Path:
        """Streams `/api/v1{path}` to `dest` (through `dest.part`), resuming after a dropped
        connection with `Range: bytes=N-` and `If-Range: <ETag>`; a server answering 200 to a
        resume (the file changed) restarts it. Returns `dest` once complete (length checked)."""
        dest = Path(dest)
        part = dest.with_name(dest.name + ".part")
        etag, total, tries = None, None, 0
        bar = _Bar(dest.name, self.progress)
        try:
            while True:
                have = part.stat().st_size if part.exists() and etag else 0
                # The bytes as stored: a resume counts offsets in them.
                headers = {"Accept-Encoding": "identity"}
                if have:
                    headers["Range"] = f"bytes={have}-"
                    headers["If-Range"] = etag
                try:
                    with self._http(timeout=None) as c, c.stream("GET", f"/api/v1{path}", headers=headers) as r:
                        if r.status_code == 202:
                            r.read()
                            raise NotReady(r.json())
                        if r.status_code >= 400:
                            r.read()
                            raise _error(r)
                        if r.status_code == 206:
                            mode = "ab"
                        else:  # 200: the whole file (first try, or it changed since)
                            mode, have = "wb", 0
                            total = int(r.headers["content-length"]) if "content-length" in r.headers else None
                            etag = r.headers.get("etag")
                        with open(part, mode) as f:
                            # Written as it arrives, so a cut loses nothing already received.
                            for piece in r.iter_raw():
                                f.write(piece)
                                have += len(piece)
                                bar.show(have, total, f"{have / 1e6:.1f} MB")
                    if total is None or have == total:
                        break
                    raise httpx.RemoteProtocolError(f"ended at {have} of {total} bytes")
                except httpx.TransportError as e:  # a cut stream is a RemoteProtocolError
                    tries += 1
                    if tries > retries or not etag:
                        raise
                    bar.show(have, total, f"interrupted ({e.__class__.__name__}); resuming at {have}", force=True)
                    time.sleep(min(0.2 * 2 ** tries, 5.0))
        finally:
            bar.done()
        os.replace(part, dest)
        return dest

    def download_archive(self, dataset_id: int, dest: os.PathLike | str, *, format: Optional[str] = None,
                         cameras: Optional[list[str]] = None, wait: bool = True, **kw) -> Path:
        """A dataset's tar (`format` None: its MCAP files and `dataset.json`; `lerobot` or
        `hdf5`: its export). An export not built yet is queued by the first request; with `wait`
        this follows its job and then downloads."""
        q = []
        if format:
            q.append(f"format={format}")
        if cameras:
            q.append("cameras=" + ",".join(cameras))
        path = f"/datasets/{dataset_id}/archive" + ("?" + "&".join(q) if q else "")
        while True:
            try:
                return self.download(path, dest, **kw)
            except NotReady as e:
                if not wait:
                    raise
                self.wait_job(e.job["id"], check=True)
