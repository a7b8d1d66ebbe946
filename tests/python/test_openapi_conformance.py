"""The OpenAPI document against the real `dexfly-server`: schemathesis (pinned in scripts/setup.sh)
generates requests from /api/v1/openapi.json alone, as a new user of the API would, and checks
that no answer is a 5xx, that every status and content type is one the operation documents, that
bodies match their schemas, that schema-valid requests are not refused as malformed and
schema-invalid ones are refused. Deterministic (derandomized: the same cases every run) and bounded (a fixed
number of cases per operation).

The server has one seed (the bundled grasp demonstration) and no worker (a live lane is entered
in the database, so teleop sessions open); every job it queues is canceled at once by the hook
below, so `/jobs/{id}/events` streams always end."""

import json
import os
import pathlib
import sqlite3
import subprocess
import sys
import textwrap

from test_service_e2e import SEEDS, Service

# Schema-valid requests may still name records that do not exist (404), jobs that ended (409) or
# seeds of another task (422): only a 400/413/415 would say the schema is looser than the parser.
POSITIVE_OK = ["2xx", "401", "404", "409", "422"]
EXAMPLES_PER_OPERATION = 100

HOOKS = textwrap.dedent('''
    """Cancels every job the run queues, so no job (and no event stream) stays open."""
    import http.client, json, os, urllib.parse
    import schemathesis

    BASE = urllib.parse.urlsplit(os.environ["DEXFLY_CONFORMANCE_URL"])
    TOKEN = os.environ["DEXFLY_CONFORMANCE_TOKEN"]

    def cancel(job_id):
        c = http.client.HTTPConnection(BASE.hostname, BASE.port, timeout=30)
        c.request("POST", f"/api/v1/jobs/{job_id}/cancel", headers={"Authorization": f"Bearer {TOKEN}"})
        c.getresponse().read()
        c.close()

    # Mesh bodies go on the wire as the bytes generated for them (schemathesis has no
    # serializer of its own for model/*, so it would drop those cases).
    @schemathesis.serializer("model/obj", "model/stl", "model/ply", "model/gltf-binary")
    def mesh_bytes(ctx, value):
        if isinstance(value, (bytes, bytearray)):
            return bytes(value)
        if isinstance(value, str):
            return value.encode()
        return json.dumps(value).encode()

    @schemathesis.hook
    def after_call(context, case, response):
        if case.method.upper() != "POST" or response.status_code not in (201, 202):
            return
        body = json.loads(response.content)
        if case.path == "/api/v1/jobs":
            cancel(body["id"])
        elif case.path == "/api/v1/seeds" and body.get("replay_job_id"):
            cancel(body["replay_job_id"])
        elif case.path in ("/api/v1/objects", "/api/v1/teleop/sessions"):
            cancel(body["job"]["id"])
''')

CONFIG = textwrap.dedent(f'''
    [checks.positive_data_acceptance]
    expected-statuses = {json.dumps(POSITIVE_OK)}
''')


def test_generated_requests_conform_to_the_openapi_document(tmp_path):
    svc = Service(tmp_path, worker=False)
    try:
        token, _ = svc.token()
        seed = svc.json("POST", "/api/v1/seeds?task=grasp", (SEEDS / "grasp.mcap").read_bytes(),
                        token=token, expect=201)
        svc.json("POST", f"/api/v1/jobs/{seed['replay_job_id']}/cancel", token=token)
        # A live lane with room for every session the run opens (the hook cancels each), so
        # opening one is not the 503 of a service without workers (tests/e2e covers that).
        with sqlite3.connect(tmp_path / "service.db") as db:
            db.execute("INSERT INTO workers (id, live_slots, seen_at) VALUES ('conformance', 100000, 1 << 62)")
        hooks = tmp_path / "conformance_hooks.py"
        hooks.write_text(HOOKS)
        config = tmp_path / "schemathesis.toml"
        config.write_text(CONFIG)
        base = f"http://{svc.base.hostname}:{svc.base.port}"
        env = dict(os.environ, SCHEMATHESIS_HOOKS=str(hooks), DEXFLY_CONFORMANCE_URL=base,
                   DEXFLY_CONFORMANCE_TOKEN=token)
        cmd = [sys.executable, "-m", "schemathesis.cli", "--config-file", str(config), "run",
               f"{base}/api/v1/openapi.json", "--checks", "all",
               "--phases", "examples,coverage,fuzzing",
               "--max-examples", str(EXAMPLES_PER_OPERATION),
               "--generation-deterministic",
               "--workers", "1", "--request-timeout", "30", "--no-color",
               "-H", f"Authorization: Bearer {token}"]
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600, cwd=tmp_path)
        print(p.stdout[-3000:])  # the summary, shown with `pytest -s` or on failure
        assert p.returncode == 0, f"schemathesis found failures:\n{p.stdout[-20000:]}\n{p.stderr[-5000:]}"
        assert "No issues found" in p.stdout or "passed" in p.stdout, p.stdout[-5000:]
    finally:
        svc.close()
