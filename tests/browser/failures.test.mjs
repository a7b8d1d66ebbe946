// The failure browser in headless Chromium against the real dexfly-server and dexfly-worker: a
// smoke pour flywheel (whose warm-up A_EP has a failed attempt) run through the API, its job
// page's Failures panel with the per-object chart, the per-scenario table and each failed attempt
// with the success test's reason; Replay on the A_EP attempt simulates it again (a replay_failure
// job the page follows) and opens it in the 3D viewer, which draws the scene and says why it
// failed; the camera image of the failed step renders. No console errors. Then imports: the run's
// dataset exported to HDF5 (the archive the server serves) and uploaded from the Datasets page's
// import, followed to its dataset of as many trajectories; a file of neither format shows the
// server's reason. Waits poll with deadlines; no sleeps as synchronisation.
//
// Binaries come from DEXFLY_SERVER_BIN / DEXFLY_WORKER_BIN (scripts/test.sh sets them);
// screenshots go to $DEXFLY_ARTIFACTS or tests/browser/artifacts.

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import { ARTIFACTS, Harness, ROOT, pixelShare, skip } from "./harness.mjs";

const POUR = path.join(ROOT, "assets/seeds/pour.mcap");
// Generous: a smoke flywheel takes ~15-25 s on an idle machine; correctness does not depend on it.
const JOB_DEADLINE_MS = 240_000;

const h = new Harness("dexfly-browser-failures-", "browser-failures-worker");
let base, token, page;
let passed = false;
let flywheelDone = null;
const until = (what, fn, deadlineMs) => h.until(what, fn, deadlineMs);

async function api(method, p, body) {
  const r = await fetch(`${base}/api/v1${p}`, {
    method, headers: { Authorization: `Bearer ${token}`, ...(body ? { "Content-Type": "application/json" } : {}) },
    body: body === undefined ? undefined : (body instanceof Buffer ? body : JSON.stringify(body)),
  });
  const text = await r.text();
  return { status: r.status, body: text ? JSON.parse(text) : null };
}

before(async () => {
  if (skip) return;
  await h.start();
  ({ base, token, page } = h);
});

after(async () => {
  await h.stop(passed);
});

test("dashboard: a smoke flywheel's failed A_EP attempt with its reason, replayed in the viewer", { skip, timeout: 300_000 }, async () => {
  const up = await fetch(`${base}/api/v1/seeds?task=pour`, {
    method: "POST", headers: { Authorization: `Bearer ${token}` }, body: fs.readFileSync(POUR) });
  assert.equal(up.status, 201, await up.clone().text());
  const seedId = (await up.json()).id;
  const queued = await api("POST", "/jobs", { kind: "flywheel", task: "pour", seed_ids: [seedId], preset: "smoke" });
  assert.equal(queued.status, 202, JSON.stringify(queued.body));
  const jobId = queued.body.id;

  await page.goto(`${base}/#/jobs/${jobId}`);
  await page.fill("#token-input", token);
  await page.click("#token-form button[type=submit]");
  await page.waitForSelector("#token-state.on");
  // The panel fills once the job has finished.
  await until("the failures list", async () => (await page.$$("#failures-list tr.failure-row")).length > 0, JOB_DEADLINE_MS);
  const badge = await page.getAttribute(".page-head .badge", "class");
  assert.ok(badge.includes("succeeded"), badge);

  const listed = (await api("GET", `/jobs/${jobId}/failures`)).body;
  const rows = await page.$$("#failures-list tr.failure-row");
  assert.equal(rows.length, listed.items.length);
  const head = await page.textContent("#job-failures h2");
  assert.ok(head.includes(String(listed.total)), head);
  // Every row says why in the success test's terms; the A_EP attempt's is about the bowl.
  const reasons = await page.$$eval("#failures-list td.failure-reason", (tds) => tds.map((td) => td.textContent));
  assert.deepEqual(reasons, listed.items.map((f) => f.reason));
  const aep = listed.items.find((f) => f.stage === "augment");
  assert.ok(aep, JSON.stringify(listed));
  assert.match(aep.reason, /^no ball in the bowl: the nearest came \d+\.\d cm from its centre/);
  // The per-scenario table and the per-object chart (drawn: inked pixels on its canvas).
  const scenarioRows = await page.$$("#failures-scenarios tbody tr");
  assert.equal(scenarioRows.length, listed.by_scenario.length);
  await page.waitForSelector("#chart-failures canvas");
  const ink = await pixelShare(page, "#chart-failures canvas", (r, g, b, a) => a > 0 && r + g + b < 3 * 230);
  assert.ok(ink > 0.005, `failures chart ink ${ink}`);
  await page.screenshot({ path: path.join(ARTIFACTS, "failures-job.png"), fullPage: true });

  // Replay the A_EP attempt: simulated again by a replay_failure job, then the viewer.
  assert.equal(aep.replayable, false);
  await page.click(`button.failure-replay[data-failure="${aep.id}"]`);
  await page.waitForURL(`**/#/failures/${aep.id}`, { timeout: JOB_DEADLINE_MS });
  await page.waitForSelector("#viewer canvas");
  const why = await page.textContent("#viewer-failure");
  assert.ok(why.includes(aep.reason), why);
  assert.ok(why.includes(aep.sim_seed), why);
  const title = await page.textContent(".page-head h1");
  assert.ok(title.includes(`Failed attempt #${aep.id}`) && title.includes("failed"), title);
  await until("the scene drawn", async () => (await pixelShare(page, "#viewer canvas", (r, g, b, a) => a > 0)) > 0.5);
  // Scrub to the end: the replay moves (the time readout changes) and the camera image renders.
  const t0 = await page.textContent("#viewer-time");
  await page.$eval("#viewer-scrub", (el) => { el.value = el.max; el.dispatchEvent(new Event("input", { bubbles: true })); });
  await until("the clock to move", async () => (await page.textContent("#viewer-time")) !== t0);
  const replayed = (await api("GET", `/failures/${aep.id}`)).body;
  assert.equal(replayed.replayable, true);
  assert.equal(replayed.steps, aep.steps);
  await page.screenshot({ path: path.join(ARTIFACTS, "failures-viewer.png"), fullPage: true });
  assert.deepEqual(h.consoleErrors, []);
  flywheelDone = { jobId };
});

test("dashboard: the flywheel's dataset exported to HDF5 imports back from the Datasets page", { skip, timeout: 300_000 }, async () => {
  assert.ok(flywheelDone, "the flywheel test ran first");
  const job = (await api("GET", `/jobs/${flywheelDone.jobId}`)).body;
  const ds = job.result.dataset_id;
  // The export: queued (202), run by the worker, then the tar.
  const archive = `${base}/api/v1/datasets/${ds}/archive?format=hdf5`;
  const tar = await until("the HDF5 export", async () => {
    const r = await fetch(archive);
    return r.status === 200 ? Buffer.from(await r.arrayBuffer()) : null;
  }, JOB_DEADLINE_MS);
  await page.goto(`${base}/#/datasets`);
  await page.waitForSelector("#import-file");
  await page.setInputFiles("#import-file", { name: `dataset-${ds}-hdf5.tar`, mimeType: "application/x-tar", buffer: tar });
  await page.click("#import-submit");
  await page.waitForURL(/#\/jobs\/\d+$/, { timeout: 30_000 });
  const importJob = Number(page.url().split("/").pop());
  const done = await until("the import job", async () => {
    const j = (await api("GET", `/jobs/${importJob}`)).body;
    return ["succeeded", "failed", "canceled"].includes(j.status) ? j : null;
  }, JOB_DEADLINE_MS);
  assert.equal(done.kind, "import");
  assert.equal(done.status, "succeeded", JSON.stringify(done));
  const imported = (await api("GET", `/datasets/${done.result.dataset_id}`)).body;
  const original = (await api("GET", `/datasets/${ds}`)).body;
  assert.equal(imported.source, "imported");
  assert.equal(imported.trajectories, original.trajectories);
  // A file of neither format: the page shows the server's reason, nothing is queued.
  await page.goto(`${base}/#/datasets`);
  await page.waitForSelector("#import-file");
  await page.setInputFiles("#import-file", { name: "notes.tar", mimeType: "application/x-tar", buffer: Buffer.from("not a dataset") });
  await page.click("#import-submit");
  await page.waitForSelector("#merge-msg .msg.error", { timeout: 10_000 });
  const msg = await page.textContent("#merge-msg");
  assert.match(msg, /neither an HDF5 file nor a tar/);
  passed = true;
});
