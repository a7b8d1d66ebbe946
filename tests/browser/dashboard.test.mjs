// The dashboard in a real headless Chromium (Debian's /usr/bin/chromium, driven by
// playwright-core) against the real dexfly-server and dexfly-worker on a temp SQLite database
// and a free port: token entry, a refused write, seed upload (good and bad), a smoke augment job
// started from the form and followed to the end, the job's report, a cancel, dataset filters and a
// download, the dataset's contact sheet, the 3D trajectory viewer drawing non-blank pixels beside
// the server-rendered camera image of its step, the environments page's twelve thumbnails, and
// the objects page (a refused upload, an uploaded box prepared by the worker); then a
// hand-tracking recording uploaded on the seeds page and retargeted into a seed by the worker;
// then a live teleop session on the teleop page, driven from the keyboard to a grasp, saved as a
// seed whose replay succeeds; and one driven by WebXR hand tracking under Meta's emulator (iwer,
// from npm): a synthetic hand moved and pinched in the immersive session records a seed. Also
// derived datasets from their pages: a filter saved, a split by scenario, the halves merged back
// from the list, the merge deleted.
// No console errors allowed
// beyond the refusals the test provokes. No sleeps as synchronisation: waits poll with deadlines.
//
// Binaries come from DEXFLY_SERVER_BIN / DEXFLY_WORKER_BIN (scripts/test.sh sets them);
// screenshots go to $DEXFLY_ARTIFACTS or tests/browser/artifacts.

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import { spawnSync } from "node:child_process";
import { ARTIFACTS, Harness, ROOT, SEED, pixelShare, skip, submitJobForm } from "./harness.mjs";

// Generous: simulation speed depends on the machine and its load; correctness does not.
const JOB_DEADLINE_MS = 240_000;
const MCAP_MAGIC = Buffer.from([0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a]);

const h = new Harness("dexfly-browser-", "browser-worker");
let tmp, base, token, page;
let passed = false;
const consoleErrors = h.consoleErrors;
const until = (what, fn, deadlineMs) => h.until(what, fn, deadlineMs);

async function shot(name, locator = page) {
  await locator.screenshot({ path: path.join(ARTIFACTS, `${name}.png`) });
}

before(async () => {
  if (skip) return;
  await h.start([
    // WebGL without a GPU: SwiftShader through ANGLE.
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
  ]);
  ({ tmp, base, token, page } = h);
});

after(async () => {
  // Logs and the database stay behind for a failed run.
  await h.stop(passed);
});

test("dashboard: token, seed upload, augment job, report, dataset, download, 3D viewer", { skip, timeout: 300_000 }, async () => {
  await page.goto(`${base}/#/seeds`);
  await page.waitForSelector("#seed-form");

  // A write without a token is refused with a message that says what to do.
  await page.setInputFiles("#seed-file", SEED);
  await page.click("#seed-submit");
  await page.waitForSelector("#seed-message .msg.error");
  assert.match(await page.textContent("#seed-message"), /401.*token/i);
  assert.match(await page.textContent("#banner"), /token/i);
  const refused = 1;

  // Enter the token (kept in localStorage).
  await page.fill("#token-input", token);
  await page.click("#token-form button[type=submit]");
  await page.waitForSelector("#token-state.on");
  assert.equal(await page.evaluate(() => localStorage.getItem("dexfly.token")), token);

  // A bad upload shows the server's validation message.
  const truncated = path.join(tmp, "truncated.mcap");
  const bytes = fs.readFileSync(SEED);
  fs.writeFileSync(truncated, bytes.subarray(0, bytes.length >> 1));
  await page.setInputFiles("#seed-file", truncated);
  await page.click("#seed-submit");
  await until("the validation message", async () => /truncated_file/.test(await page.textContent("#seed-message")));
  const rejected = 1;

  // The real seed: stored, then replayed by the worker.
  await page.selectOption("#seed-task", "grasp");
  await page.setInputFiles("#seed-file", SEED);
  await page.click("#seed-submit");
  await page.waitForSelector("#seed-message .msg.ok");
  await page.waitForSelector("#seeds-table tr[data-seed-id]");
  const seedId = await page.getAttribute("#seeds-table tr[data-seed-id]", "data-seed-id");
  await until("the seed replay", async () => (await page.getAttribute(`tr[data-seed-id="${seedId}"]`, "data-replay")) !== "pending", 120_000);
  assert.equal(await page.getAttribute(`tr[data-seed-id="${seedId}"]`, "data-replay"), "succeeded");
  await shot("seeds");

  // A smoke augment job from the form, followed on the jobs page.
  await page.click(`tr[data-seed-id="${seedId}"] a:has-text("Augment")`);
  await page.waitForSelector("#job-form");
  await page.selectOption("#job-kind", "augment");
  await page.selectOption("#job-task", "grasp");
  // The form offers the quick preset first, and picks it unless told otherwise.
  assert.equal(await page.$eval("#job-preset", (s) => s.options[0].value), "quick");
  assert.equal(await page.$eval("#job-preset", (s) => s.value), "quick");
  await page.selectOption("#job-preset", "smoke");
  await page.fill("#job-scenarios", "3");
  await page.fill("#job-overrides", '{"threads": 2}');
  assert.equal(await page.isChecked(`#job-seeds input[value="${seedId}"]`), true);
  const jobId = await submitJobForm(page);
  const row = `#jobs-table tr[data-job-id="${jobId}"]`;
  const seen = new Set();
  let shotRunning = false;
  await until("the augment job to finish", async () => {
    const r = await page.$(row);
    if (!r) return false;
    const status = await r.getAttribute("data-status");
    const bar = await r.$(".progress");
    const done = Number(await bar.getAttribute("data-done"));
    const total = Number(await bar.getAttribute("data-total"));
    seen.add(`${done}/${total}`);
    if (status === "running" && done > 0 && !shotRunning) { shotRunning = true; await shot("jobs-running"); }
    if (status === "failed" || status === "canceled") throw new Error(`job ${jobId} ${status}; see ${tmp}/worker.log`);
    return status === "succeeded";
  }, JOB_DEADLINE_MS);
  assert.ok(seen.has("3/3"), [...seen].join(" "));
  assert.ok(seen.size >= 2, `the progress bar never moved: ${[...seen].join(" ")}`);
  assert.match(await page.textContent(`${row} .progress-label`), /3 \/ 3/);

  // The job page: timeline from the event log, Table 1 and the chart from the report.
  await page.click(`${row} a[href="#/jobs/${jobId}"]`);
  await page.waitForSelector("#job-report table");
  await page.waitForSelector("#job-timeline li.succeeded");
  await page.waitForSelector("#job-report .uplot");
  assert.match(await page.textContent("#job-timeline"), /stage augment/);
  assert.match(await page.textContent("#job-report"), /Table 1/);
  await shot("job");

  // The dataset list, then the dataset: counts, a filter, a trajectory download.
  await page.click('#nav a[data-route="datasets"]');
  await page.waitForSelector("main table tbody tr.clickable");
  await page.goBack();
  await page.waitForSelector('#job-report a:has-text("Dataset #")');
  await page.click('#job-report a:has-text("Dataset #")');
  await page.waitForSelector("#dataset-stats");
  await page.waitForSelector("#trajectory-table tr[data-trajectory-id]");
  await page.selectOption("#filter-success", "true");
  await page.waitForSelector("#trajectory-table tr[data-trajectory-id]");
  const nTraj = (await page.$$("#trajectory-table tr[data-trajectory-id]")).length;
  assert.ok(nTraj >= 1);
  await page.selectOption("#filter-success", "false");
  await until("the failure filter", async () => (await page.$$("#trajectory-table tr[data-trajectory-id]")).length === 0);
  await page.selectOption("#filter-success", "");
  await page.waitForSelector("#trajectory-table tr[data-trajectory-id]");
  // The contact sheet: a row (112 px, 2 px apart) per trajectory, up to 12, each labelled.
  await until("the contact sheet", async () => page.$eval("#contact-sheet", (i) => i.complete && i.naturalWidth > 0));
  const sheet = await page.$eval("#contact-sheet", (i) => [i.naturalWidth, i.naturalHeight]);
  const sheetRows = (await page.$$("#contact-sheet-panel .sheet-label")).length;
  assert.ok(sheetRows >= 1 && sheetRows <= 12, `${sheetRows} rows`);
  assert.deepEqual(sheet, [4 + 2 * (2 + 112), sheetRows * 114 - 2]);
  await shot("dataset");
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("#trajectory-table .dl-traj >> nth=0")]);
  const saved = path.join(ARTIFACTS, download.suggestedFilename());
  await download.saveAs(saved);
  const file = fs.readFileSync(saved);
  assert.ok(file.subarray(0, 8).equals(MCAP_MAGIC), "the download is not an MCAP file");
  assert.ok(file.length > 10_000);

  // The 3D viewer: the canvas shows more than the background, playback moves time on.
  await page.click('#trajectory-table a:has-text("View 3D") >> nth=0');
  await page.waitForSelector("#viewer-canvas");
  await until("the first frame", async () => Number(await page.getAttribute("#viewer", "data-rendered")) >= 1);
  // The clear colour is #dfe5ee.
  const lit = await pixelShare(page, "#viewer-canvas",
    (r, g, b) => Math.abs(r - 0xdf) + Math.abs(g - 0xe5) + Math.abs(b - 0xee) > 24);
  assert.ok(lit > 0.03, `only ${(100 * lit).toFixed(2)} % of the canvas differs from the background`);
  const t0 = await page.textContent("#viewer-time");
  await page.click("#viewer-play");
  await until("playback", async () => (await page.textContent("#viewer-time")) !== t0, 10_000);
  await page.click("#viewer-play");
  await page.$eval("#viewer-scrub", (s) => { s.value = s.max; s.dispatchEvent(new Event("input")); });
  await page.waitForSelector("#viewer-success .badge.ok");
  // Beside it, the camera image of the step shown (the last one now), 224 px from the server.
  const steps = await page.evaluate(async () => (await (await fetch(`/api/v1${location.hash.slice(1)}/replay`)).json()).steps);
  const camImg = "#viewer-camera-image";
  await until("the last step's camera image", async () => page.$eval(camImg, (i, last) => i.complete && i.naturalWidth > 0 && i.dataset.step === last, String(steps - 1)));
  assert.equal(await page.$eval(camImg, (i) => i.naturalWidth), 224);
  assert.equal(await page.$eval(camImg, (i) => i.dataset.camera), "front");
  await page.selectOption("#viewer-camera", "wrist");
  await until("the wrist camera's image", async () => page.$eval(camImg, (i) => i.complete && i.dataset.camera === "wrist"));
  await page.selectOption("#viewer-camera", "front");
  await shot("viewer");
  await shot("viewer-canvas", page.locator("#viewer"));

  // A seed opens in the same viewer.
  await page.goto(`${base}/#/seeds/${seedId}/view`);
  await until("the seed's first frame", async () => Number(await page.getAttribute("#viewer", "data-rendered")) >= 1);
  assert.match(await page.textContent("h1"), new RegExp(`Seed #${seedId}`));
  await until("the seed's camera image", async () => page.$eval("#viewer-camera-image", (i) => i.complete && i.naturalWidth === 224));

  // The environments: twelve thumbnails, each with its name and look.
  await page.click('#nav a[data-route="environments"]');
  await page.waitForSelector("#environments figure.env-card");
  assert.equal((await page.$$("#environments figure.env-card")).length, 12);
  await until("twelve thumbnails", async () => (await page.$$eval("#environments img.env-img",
    (imgs) => imgs.filter((i) => i.complete && i.naturalWidth === 224).length)) === 12);
  assert.match(await page.textContent("#environments"), /lab_default/);
  assert.match(await page.textContent("#environments"), /intensity/);
  await shot("environments");

  // Objects: the built-in catalog listed; a flat mesh refused with the server's reason; a box
  // of 6 × 4 × 5 cm stored, then prepared by the worker (decomposed, drop-tested) to "ready".
  await page.click('#nav a[data-route="objects"]');
  await page.waitForSelector("#object-form");
  await until("the built-in catalog", async () => (await page.$$("#objects-table tr[data-object-key]")).length > 100);
  const objFile = (name, text) => { const f = path.join(tmp, name); fs.writeFileSync(f, text); return f; };
  const flat = objFile("flat.obj", "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0.02 0.02 0\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n");
  await page.setInputFiles("#object-file", flat);
  await page.fill("#object-name", "flat");
  await page.click("#object-submit");
  await until("the refusal", async () => /zero_volume.*flat/s.test(await page.textContent("#object-message")));
  const objectRejected = 1;
  const [x, y, z] = [0.03, 0.02, 0.025];
  const corners = [];
  for (let k = 0; k < 8; k++) corners.push(`v ${k & 1 ? x : -x} ${k & 2 ? y : -y} ${k & 4 ? z : -z}`);
  const faces = ["1 3 4 2", "5 6 8 7", "1 2 6 5", "3 7 8 4", "1 5 7 3", "2 4 8 6"].map((f) => `f ${f}`);
  await page.setInputFiles("#object-file", objFile("box.obj", [...corners, ...faces].join("\n") + "\n"));
  await page.fill("#object-name", "Test box");
  await page.selectOption("#object-category", "box");
  await page.click("#object-submit");
  await page.waitForSelector("#object-message .msg.ok");
  // The form resets to its defaults for the next upload.
  assert.equal(await page.inputValue("#object-mass"), "0.2");
  assert.equal(await page.isChecked('#object-form input[value="grasp"]'), true);
  const boxRow = '#objects-table tr[data-object-key^="u"]';
  await page.waitForSelector(boxRow);
  await until("the object's preparation", async () => (await page.getAttribute(boxRow, "data-status")) !== "pending", 120_000);
  assert.equal(await page.getAttribute(boxRow, "data-status"), "ready", await page.textContent(boxRow));
  assert.match(await page.textContent(boxRow), /6\.0 × 4\.0 × 5\.0 cm/);
  await shot("objects");

  // A_EP onto the uploaded box from its row: the job form comes prefilled with the object, and
  // one of the job's trajectories opens in the 3D viewer with the box drawn.
  const boxKey = await page.getAttribute(boxRow, "data-object-key");
  // Its row also offers a flywheel run that introduces it.
  assert.equal(await page.getAttribute(`${boxRow} a:has-text("Flywheel")`, "href"),
    `#/jobs?kind=flywheel&task=grasp&objects=${boxKey}`);
  await page.click(`${boxRow} a:has-text("Augment")`);
  await page.waitForSelector("#job-form");
  assert.equal(await page.$eval("#job-kind", (s) => s.value), "augment");
  assert.deepEqual(JSON.parse(await page.inputValue("#job-overrides")), { objects: [boxKey] });
  await page.selectOption("#job-preset", "smoke");
  await page.fill("#job-scenarios", "2");
  assert.equal(await page.isChecked(`#job-seeds input[value="${seedId}"]`), true);
  const boxJob = await submitJobForm(page);
  const api = async (p) => (await fetch(`${base}/api/v1${p}`, { headers: { Authorization: `Bearer ${token}` } })).json();
  let boxDone;
  await until("A_EP on the uploaded box", async () => {
    boxDone = await api(`/jobs/${boxJob}`);
    if (boxDone.status === "failed" || boxDone.status === "canceled") throw new Error(`job ${boxJob} ${boxDone.status}: ${boxDone.error}`);
    return boxDone.status === "succeeded";
  }, JOB_DEADLINE_MS);
  const boxTrajs = await api(`/datasets/${boxDone.result.dataset_id}/trajectories`);
  assert.ok(boxTrajs.length > 0, `A_EP kept nothing on the box: ${JSON.stringify(boxDone.result)}`);
  assert.equal(boxTrajs[0].object_id, boxKey);
  await page.goto(`${base}/#/trajectories/${boxTrajs[0].id}`);
  await until("the box trajectory's first frame", async () => Number(await page.getAttribute("#viewer", "data-rendered")) >= 1);
  await shot("viewer-uploaded-object", page.locator("#viewer"));

  // Cancel from the job page reaches a running job (its page follows the job over SSE).
  await page.goto(`${base}/#/jobs?task=grasp&seed=${seedId}`);
  await page.waitForSelector("#job-form");
  await page.fill("#job-scenarios", "40");
  await page.fill("#job-overrides", '{"threads": 1}');
  const longId = await submitJobForm(page);
  await page.click(`#jobs-table a[href="#/jobs/${longId}"]`);
  await page.waitForSelector("#job-timeline li.stage", { timeout: 60_000 });
  page.once("dialog", (d) => d.accept());
  await page.click("#job-cancel");
  await page.waitForSelector(".page-head .badge.canceled", { timeout: 60_000 });
  await page.waitForSelector("#job-timeline li.canceled");
  assert.equal(await page.$("#job-cancel"), null);

  // Only the two refusals the test provoked reached the console (Chromium logs failed fetches).
  const unexpected = consoleErrors.filter((e) => !/status of (401|422)/.test(e));
  assert.deepEqual(unexpected, []);
  assert.equal(consoleErrors.length, refused + rejected + objectRejected, consoleErrors.join("\n"));
  passed = true;
});

test("dashboard: a dataset filtered, split by scenario, merged back and deleted from its pages", { skip, timeout: 300_000 }, async () => {
  const errorsBefore = consoleErrors.length;
  const api = async (p) => fetch(`${base}/api/v1${p}`, { headers: { Authorization: `Bearer ${token}` } });
  // The first test's augment dataset: the produced one with the most scenarios.
  const all = await (await api("/datasets")).json();
  const parent = all.filter((d) => d.job_id != null).sort((a, b) => b.configs - a.configs)[0];
  assert.ok(parent && parent.configs >= 2, JSON.stringify(all));
  const idOf = () => Number(new URL(page.url()).hash.match(/#\/datasets\/(\d+)/)?.[1]);
  const opened = async (what, prev) => {
    await until(what, async () => Number.isFinite(idOf()) && idOf() !== prev && (await page.$("#lineage-op")) !== null);
    return idOf();
  };

  // The filter shown, saved as a dataset: its page names the parent and the operation.
  await page.goto(`${base}/#/datasets/${parent.id}`);
  await page.waitForSelector("#trajectory-table tr[data-trajectory-id]");
  await page.selectOption("#filter-success", "true");
  await page.waitForSelector("#trajectory-table tr[data-trajectory-id]");
  await page.click("#save-filter");
  const child = await opened("the filtered dataset", parent.id);
  assert.match(await page.textContent("#lineage-op"), new RegExp(`filter of #${parent.id}: successful`));
  assert.equal(await page.getAttribute(`#lineage a[href="#/datasets/${parent.id}"]`, "href"), `#/datasets/${parent.id}`);

  // Split by scenario: the train half opens; the two halves' scenarios do not meet.
  await page.fill("#split-validation", "0.5");
  await page.click("#split-dataset");
  const train = await opened("the train half", child);
  assert.match(await page.textContent("#lineage-op"), new RegExp(`train part of a split of #${child}`));
  await shot("dataset-lineage");
  const childDs = await (await api(`/datasets/${child}`)).json();
  const [, val] = childDs.lineage.children;
  const scen = async (id) => new Set((await (await api(`/datasets/${id}/trajectories`)).json()).map((t) => `${t.object_id}/${t.env_id}/${t.pose_id}`));
  const [st, sv] = [await scen(train), await scen(val)];
  assert.ok(st.size >= 1 && sv.size >= 1 && [...st].every((k) => !sv.has(k)), `${[...st]} | ${[...sv]}`);

  // The halves ticked on the list and merged: the child's trajectories again.
  await page.click('#nav a[data-route="datasets"]');
  await page.waitForSelector("#merge-datasets");
  assert.equal(await page.isDisabled("#merge-datasets"), true);
  await page.check(`input.pick[data-dataset-id="${train}"]`);
  await page.check(`input.pick[data-dataset-id="${val}"]`);
  await page.click("#merge-datasets");
  const merged = await opened("the merged dataset", undefined);
  assert.match(await page.textContent("#lineage-op"), new RegExp(`merge of #${train} \\+ #${val}`));
  const m = await (await api(`/datasets/${merged}`)).json();
  assert.equal(m.trajectories, childDs.trajectories);

  // Deleted from its page (after a confirmation): gone from the API, its parents untouched.
  page.once("dialog", (d) => d.accept());
  await page.click("#delete-dataset");
  await until("the list after the delete", async () => new URL(page.url()).hash === "#/datasets");
  assert.equal((await api(`/datasets/${merged}`)).status, 404);
  assert.equal((await api(`/datasets/${train}`)).status, 200);
  assert.deepEqual(consoleErrors.slice(errorsBefore), []);
});

test("dashboard: a hand-tracking recording becomes a seed", { skip, timeout: 300_000 }, async () => {
  passed = false;
  // The synthetic recording of the grasp seed, written by the CLI (DEXFLY_BIN).
  const bin = process.env.DEXFLY_BIN;
  assert.ok(bin, "DEXFLY_BIN must point at the dexfly binary");
  const rec = path.join(tmp, "grasp-hands.json");
  const made = spawnSync(bin, ["teleop", "fixture", "--task", "grasp", "--out", rec], { encoding: "utf8", timeout: 120_000 });
  assert.equal(made.status, 0, made.stderr);
  await page.goto(`${base}/#/seeds`);
  await page.waitForSelector("#ht-form");
  // Counted from the API: the page's table may not have loaded yet (CI once counted 0 rows
  // there and then waited for 1 beside a full table).
  const listed = await fetch(`${base}/api/v1/seeds`, { headers: { Authorization: `Bearer ${token}` } });
  const before = (await listed.json()).length;
  await page.selectOption("#ht-task", "grasp");
  await page.setInputFiles("#ht-file", rec);
  await page.click("#ht-submit");
  await until("the retargeted seed", async () => /Seed #\d+ made/.test(await page.textContent("#ht-message")), JOB_DEADLINE_MS);
  assert.match(await page.textContent("#ht-message"), /success/);
  await until("the new seed row", async () => (await page.$$("#seeds-table tr[data-seed-id]")).length === before + 1);
  const id = await page.getAttribute("#seeds-table tr[data-seed-id]", "data-seed-id");
  assert.equal(await page.getAttribute(`tr[data-seed-id="${id}"]`, "data-replay"), "succeeded");
  assert.equal(await page.getAttribute(`tr[data-seed-id="${id}"]`, "data-source"), "teleop");
  await shot("seed-from-hand-tracking");
  passed = true;
});

/** The teleop page with the token set (so a test also runs alone), a session of `task` live. */
async function openTeleopSession(task) {
  await page.goto(`${base}/#/teleop`);
  await page.evaluate((t) => localStorage.setItem("dexfly.token", t), token);
  await page.reload();
  await page.waitForSelector("#teleop-form");
  await page.selectOption("#teleop-task", task);
  await page.click("#teleop-start");
  await until("the live session", async () => /live/.test(await page.textContent("#teleop-status")), JOB_DEADLINE_MS);
}

test("dashboard: a live keyboard session records a grasp seed that replays", { skip, timeout: 300_000 }, async () => {
  passed = false;
  await openTeleopSession("grasp");
  await until("the drawn scene", async () => Number(await page.getAttribute("#teleop-view", "data-rendered")) > 0);
  const step = async () => Number(await page.getAttribute("#teleop-step", "data-step"));
  await page.click("#teleop-record");
  await until("the recording", async () => (await page.getAttribute("#teleop-step", "data-recording")) === "true" && (await step()) < 5);
  // The keyboard plan (0.1 m/s, one input sample per 50 ms): forward to above the object, down,
  // close, up; each key held until the step the plan switches at.
  const hold = async (key, untilStep) => {
    await page.keyboard.down(key);
    // Polled on every animation frame in the page, so the key comes up within a step.
    await page.waitForFunction((n) => Number(document.querySelector("#teleop-step").dataset.step) >= n
      || document.querySelector("#teleop-success").dataset.held === "true", untilStep, { polling: "raf", timeout: 60_000 });
    await page.keyboard.up(key);
  };
  await page.click("#teleop-marker-approach");
  await hold("KeyW", 7);
  await hold("KeyF", 38);
  await page.click("#teleop-marker-grasp");
  await hold("KeyC", 58);
  await page.click("#teleop-marker-lift");
  await hold("KeyR", 400);
  assert.equal(await page.getAttribute("#teleop-success", "data-held"), "true");
  assert.equal(await page.getAttribute("#teleop-success", "data-success"), "true", "the keyboard plan grasps");
  const steps = await step();
  const p50 = Number(await page.getAttribute("#teleop-latency", "data-p50"));
  const p95 = Number(await page.getAttribute("#teleop-latency", "data-p95"));
  const samples = Number(await page.getAttribute("#teleop-latency", "data-samples"));
  const recv = [await page.getAttribute("#teleop-latency", "data-recv-p50"), await page.getAttribute("#teleop-latency", "data-recv-p95")];
  console.log(`live keyboard grasp: ${steps} steps; input sample → state received p50 ${recv[0]} ms, p95 ${recv[1]} ms; → drawn p50 ${p50} ms, p95 ${p95} ms (${samples} samples)`);
  assert.ok(samples > 50 && p95 > 0);
  await shot("teleop-live-grasp");
  await page.click("#teleop-save");
  await until("the saved seed", async () => (await page.getAttribute("#teleop-session-message", "data-reason")) === "saved", JOB_DEADLINE_MS);
  const id = await page.getAttribute("#teleop-session-message", "data-seed");
  const seed = await until("the seed's replay", async () => {
    const r = await fetch(`${base}/api/v1/seeds/${id}`);
    const s = await r.json();
    return s.replay_status !== "pending" && s;
  }, JOB_DEADLINE_MS);
  assert.equal(seed.source, "teleop");
  assert.equal(seed.steps, steps);
  assert.equal(seed.replay_status, "succeeded");
  assert.equal(seed.replay_success, true, "the stored take replays to success");
  passed = true;
});

test("dashboard: WebXR hand tracking (emulated by iwer) drives a live session and records a seed", { skip, timeout: 300_000 }, async () => {
  passed = false;
  // The emulated headset (a Quest 3 with hand tracking) replaces the browser's WebXR runtime.
  await page.addInitScript({ path: path.join(ROOT, "tests/browser/node_modules/iwer/build/iwer.min.js") });
  await page.addInitScript(() => {
    const d = new IWER.XRDevice(IWER.metaQuest3);
    d.installRuntime({ forceInstall: true });
    d.primaryInputMode = "hand";
    window.__xrDevice = d;
  });
  await openTeleopSession("grasp");
  await page.waitForSelector("#teleop-xr:not([disabled])");
  await page.click("#teleop-xr");
  await until("the immersive session", async () => (await page.getAttribute("#teleop-view", "data-xr")) === "on"
    && Number(await page.getAttribute("#teleop-view", "data-xr-frames")) > 5);
  const step = async () => Number(await page.getAttribute("#teleop-step", "data-step"));
  // A pinch (select) starts the recording.
  const pinch = async () => {
    await page.evaluate(() => window.__xrDevice.hands.right.updatePinchValue(1));
    await page.waitForFunction(() => window.__xrDevice.hands.right.pinchValue === 1, null, { polling: "raf" });
    await page.evaluate(() => window.__xrDevice.hands.right.updatePinchValue(0));
  };
  await pinch();
  await until("the recording", async () => (await page.getAttribute("#teleop-step", "data-recording")) === "true");
  // The hand moves forward and down for two seconds (a synthetic stream, one step per frame).
  await page.evaluate(() => new Promise((resolve) => {
    const hand = window.__xrDevice.hands.right;
    const p0 = [hand.position.x, hand.position.y, hand.position.z];
    const t0 = performance.now();
    const id = setInterval(() => {
      const s = Math.min(1, (performance.now() - t0) / 2000);
      hand.position.set(p0[0], p0[1] - 0.08 * s, p0[2] - 0.05 * s);
      if (s >= 1) { clearInterval(id); resolve(); }
    }, 16);
  }));
  const recorded = await step();
  assert.match(await page.getAttribute("#teleop-view", "data-xr-hands"), /right/, "the emulated right hand is tracked");
  assert.ok(recorded >= 20, `the session stepped while the hand moved (${recorded} steps)`);
  // Look down at the table (the hands are tracked in the reference space, not the head's).
  await page.evaluate(() => window.__xrDevice.quaternion.set(Math.sin(-0.4), 0, 0, Math.cos(-0.4)));
  await page.waitForFunction((n) => Number(document.querySelector("#teleop-view").dataset.xrFrames) > n,
    Number(await page.getAttribute("#teleop-view", "data-xr-frames")) + 3, { polling: "raf" });
  await shot("teleop-webxr-iwer");
  // A second pinch saves the take.
  await pinch();
  await until("the saved seed", async () => (await page.getAttribute("#teleop-session-message", "data-reason")) === "saved", JOB_DEADLINE_MS);
  const id = await page.getAttribute("#teleop-session-message", "data-seed");
  const job = await (await fetch(`${base}/api/v1/jobs/${await page.getAttribute("#teleop-view", "data-job")}`)).json();
  assert.equal(job.status, "succeeded");
  assert.ok(job.result.input_sources.webxr >= 20, `the steps were driven by the hands: ${JSON.stringify(job.result.input_sources)}`);
  const seed = await until("the seed's replay", async () => {
    const s = await (await fetch(`${base}/api/v1/seeds/${id}`)).json();
    return s.replay_status !== "pending" && s;
  }, JOB_DEADLINE_MS);
  assert.equal(seed.source, "teleop");
  assert.equal(seed.replay_status, "succeeded", "the stored take replays (it need not solve the task)");
  passed = true;
});
