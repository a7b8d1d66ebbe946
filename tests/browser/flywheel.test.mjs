// The flywheel side of the dashboard in headless Chromium against the real dexfly-server and
// dexfly-worker: a smoke flywheel job (2 iterations) started from the new-job form and followed to
// the end on its page, Table 1 with one filled row per iteration, the SR-per-iteration chart drawn,
// the stage-time bars, report.html served; the run's dataset archives as LeRobot and HDF5 tars; and an evaluate job of
// the finished run queued with the job page's "Evaluate this run" button, with its result shown.
// No console errors. No sleeps as synchronisation: waits poll with deadlines.
//
// Binaries come from DEXFLY_SERVER_BIN / DEXFLY_WORKER_BIN (scripts/test.sh sets them);
// screenshots go to $DEXFLY_ARTIFACTS or tests/browser/artifacts; with DEXFLY_UPDATE_SCREENSHOTS=1
// the flywheel job page also replaces docs/screenshots/dashboard-flywheel.png (a test run never
// changes the repository otherwise).

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import { ARTIFACTS, Harness, ROOT, SEED, pixelShare, skip, submitJobForm } from "./harness.mjs";

const DOC_SHOT = path.join(ROOT, "docs/screenshots/dashboard-flywheel.png");
// Generous: a smoke flywheel run takes ~15-25 s on an idle machine; correctness does not depend on it.
const JOB_DEADLINE_MS = 240_000;

const h = new Harness("dexfly-browser-flywheel-", "browser-flywheel-worker");
let tmp, base, token, page;
let passed = false;
const consoleErrors = h.consoleErrors;
const until = (what, fn, deadlineMs) => h.until(what, fn, deadlineMs);

/** Waits for the job page's status badge to reach a terminal state; fails unless succeeded. */
async function untilSucceeded(jobId) {
  const status = await until(`job ${jobId} to finish`, async () => {
    const b = await page.$(".page-head .badge");
    const cls = b ? await b.getAttribute("class") : "";
    return ["succeeded", "failed", "canceled"].find((s) => cls.includes(s));
  }, JOB_DEADLINE_MS);
  if (status !== "succeeded") {
    const err = await page.textContent("#job-status").catch(() => "");
    throw new Error(`job ${jobId} ${status}: ${err}; see ${tmp}/worker.log`);
  }
}

/** Share of a canvas's pixels that are drawn on (neither transparent nor near-white). */
async function inked(selector) {
  return pixelShare(page, selector, (r, g, b, a) => a > 0 && r + g + b < 3 * 230);
}

/** "12.5%", "12.5 ± 3.0%" → 12.5; "—" → null. */
function pct(text) {
  const m = text.trim().match(/^(-?\d+(?:\.\d+)?)(?: ± \d+(?:\.\d+)?)?%$/);
  return m ? Number(m[1]) : null;
}

before(async () => {
  if (skip) return;
  await h.start();
  ({ tmp, base, token, page } = h);
});

after(async () => {
  // Logs and the database stay behind for a failed run.
  await h.stop(passed);
});

test("dashboard: flywheel job from the form, Table 1, SR chart, report.html, archives, evaluate", { skip, timeout: 300_000 }, async () => {
  // The seed through the API (the first browser test covers the upload form).
  const up = await fetch(`${base}/api/v1/seeds?task=grasp`, {
    method: "POST", headers: { Authorization: `Bearer ${token}` }, body: fs.readFileSync(SEED) });
  const upBody = await up.text();
  assert.equal(up.status, 201, upBody);
  const seedId = JSON.parse(upBody).id;

  // The token through the header form, then a smoke flywheel job (2 iterations) from the new-job form.
  await page.goto(`${base}/#/jobs?task=grasp&seed=${seedId}`);
  await page.fill("#token-input", token);
  await page.click("#token-form button[type=submit]");
  await page.waitForSelector("#token-state.on");
  await page.waitForSelector(`#job-seeds input[value="${seedId}"]`);
  await page.selectOption("#job-kind", "flywheel");
  assert.equal(await page.isVisible("#job-iterations"), true);
  assert.equal(await page.isVisible("#job-evaluate-fields"), false);
  await page.selectOption("#job-task", "grasp");
  await page.selectOption("#job-preset", "smoke");
  await page.fill("#job-iterations", "2");
  assert.equal(await page.isChecked(`#job-seeds input[value="${seedId}"]`), true);
  const jobId = await submitJobForm(page);
  const job = await (await fetch(`${base}/api/v1/jobs/${jobId}`)).json();
  assert.equal(job.kind, "flywheel");
  assert.deepEqual(job.payload.overrides, { iterations: 2 });
  assert.deepEqual(job.payload.seed_ids, [Number(seedId)]);

  // Its page follows it over SSE to the end, then shows the report.
  await page.click(`#jobs-table a[href="#/jobs/${jobId}"]`);
  await page.waitForSelector("#job-timeline");
  await untilSucceeded(jobId);
  await page.waitForSelector("#table1 table");
  await page.waitForSelector("#chart-sr canvas");
  assert.match(await page.textContent("#job-timeline"), /stage train_residual/);
  assert.match(await page.textContent("#job-report"), /Table 1/);

  // Table 1: one row per iteration, every count a number, every SR a percentage in 0–100.
  const rows = await page.$$eval("#table1 tbody tr", (trs) => trs.map((tr) => ({
    iteration: tr.dataset.iteration, cells: [...tr.querySelectorAll("td")].map((td) => td.textContent.trim()) })));
  assert.deepEqual(rows.map((r) => r.iteration), ["1", "2"]);
  for (const { cells } of rows) {
    // Iter. | O | E | P | Configs | Trajectories | SR on T_O: base → combined | SR on T_OEP | Gen. SR
    for (const c of cells.slice(1, 6)) assert.match(c, /^\d[\d,]*$/, `a count cell reads ${JSON.stringify(c)}`);
    assert.ok(Number(cells[5]) >= 1, "an iteration with no trajectories");
    const srs = [...cells[6].matchAll(/(-?\d+(?:\.\d+)?) ± \d+(?:\.\d+)?%/g)].map((m) => Number(m[1]));
    assert.ok(srs.length >= 1, `no SR on T_O in ${JSON.stringify(cells[6])}`);
    for (const v of [...srs, pct(cells[7]), pct(cells[8])]) {
      assert.ok(v != null && v >= 0 && v <= 100, `an SR out of range in ${JSON.stringify(cells)}`);
    }
  }
  // Iteration 2 trains a residual: base → combined.
  assert.match(rows[1].cells[6], /→/);

  // The SR-per-iteration chart is drawn (axes, grid and series on its canvas).
  const ink = await inked("#chart-sr canvas");
  assert.ok(ink > 0.01, `the SR chart canvas is blank (${(100 * ink).toFixed(2)} % drawn)`);
  assert.match(await page.textContent("#chart-sr"), /T_OEP/);

  // Where the time goes: a bar for the warm-up and one per iteration, a segment per finished
  // stage sized by its wall time, the widest bar's segments filling it.
  const bars = await page.$$eval("#stage-times .time-row", (rs) => rs.map((r) => ({
    iteration: r.dataset.iteration,
    stages: [...r.querySelectorAll(".time-seg")].map((s) => s.dataset.stage),
    width: [...r.querySelectorAll(".time-seg")].reduce((a, s) => a + s.getBoundingClientRect().width, 0),
    full: r.querySelector(".time-bar").getBoundingClientRect().width })));
  assert.deepEqual(bars.map((b) => b.iteration), ["0", "1", "2"]);
  assert.deepEqual(bars[0].stages, ["warmup"]);
  assert.ok(bars[1].stages.includes("train_base") && bars[1].stages.includes("eval_oep"), JSON.stringify(bars[1]));
  assert.ok(bars[2].stages.includes("train_residual"), JSON.stringify(bars[2]));
  const widest = Math.max(...bars.map((b) => b.width));
  assert.ok(Math.abs(widest - bars[0].full) <= 2 + 0.01 * bars[0].full, `the widest bar spans ${widest} of ${bars[0].full} px`);

  // report.html: the link is served, a self-contained page with inline SVG plots.
  const reportHref = await page.getAttribute("#job-report-html", "href");
  const html = await page.evaluate(async (href) => {
    const r = await fetch(href);
    return { status: r.status, type: r.headers.get("content-type"), body: await r.text() };
  }, reportHref);
  assert.equal(html.status, 200);
  assert.match(html.type, /text\/html/);
  assert.match(html.body, /<svg/);

  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: path.join(ARTIFACTS, "flywheel-job.png"), fullPage: true });
  if (process.env.DEXFLY_UPDATE_SCREENSHOTS === "1") {
    fs.mkdirSync(path.dirname(DOC_SHOT), { recursive: true });
    await page.screenshot({ path: DOC_SHOT, fullPage: true });
  }

  // "Evaluate this run" queues an evaluate job of this run's policies (followed below, after the
  // archives, so the worker runs it meanwhile).
  await page.fill("#evaluate-runs", "2");
  await page.selectOption("#evaluate-set", "oep");
  await page.click("#evaluate-run");
  await page.waitForSelector("#evaluate-message .msg.ok");
  const evalId = (await page.textContent("#evaluate-message .msg.ok")).match(/#(\d+)/)[1];

  // The run's dataset: LeRobot and HDF5 archives download as tar files. The first click queues
  // an export job (after the evaluate job, on the one worker): the page follows it with a
  // progress bar and a link to the job, then downloads.
  await page.click('#job-links a:has-text("Dataset #")');
  await page.waitForSelector("#dataset-stats");
  const datasetId = Number(page.url().match(/#\/datasets\/(\d+)/)[1]);
  for (const fmt of ["lerobot", "hdf5"]) {
    const downloading = page.waitForEvent("download", { timeout: 240_000 });
    await page.click(`#dl-${fmt}`);
    if (fmt === "lerobot") {
      const status = await page.waitForSelector(".export-progress a", { timeout: 30_000 });
      assert.match(await status.textContent(), /^job #\d+$/);
    }
    const download = await downloading;
    const saved = path.join(ARTIFACTS, download.suggestedFilename() || `dataset-${fmt}.tar`);
    await download.saveAs(saved);
    const file = fs.readFileSync(saved);
    assert.ok(file.length > 10_240, `the ${fmt} archive is ${file.length} bytes`);
    assert.equal(file.subarray(257, 262).toString("latin1"), "ustar", `the ${fmt} download is not a tar`);
    const head = await page.evaluate(async (href) => {
      const r = await fetch(href);
      return { status: r.status, type: r.headers.get("content-type"), size: (await r.arrayBuffer()).byteLength };
    }, `/api/v1/datasets/${datasetId}/archive?format=${fmt}`);
    assert.equal(head.status, 200);
    assert.equal(head.type, "application/x-tar");
    assert.equal(head.size, file.length);
  }
  assert.equal(await page.$(".export-status .msg.error"), null, "an export reported an error");
  const exportJobs = await page.evaluate(async (id) => (await (await fetch("/api/v1/jobs")).json())
    .filter((j) => j.kind === "export" && j.payload.overrides.dataset_id === id)
    .map((j) => `${j.payload.overrides.format}:${j.status}`).sort(), datasetId);
  assert.deepEqual(exportJobs, ["hdf5:succeeded", "lerobot:succeeded"]);

  // The evaluate job's page: SR of the base (and base + residual) ± std, per-object table, charts.
  await page.goto(`${base}/#/jobs/${evalId}`);
  await page.waitForSelector("#job-timeline");
  await untilSucceeded(evalId);
  await page.waitForSelector("#evaluate-stats");
  assert.match(await page.textContent("#evaluate-summary"), new RegExp(`run job #${jobId}.*T_OEP.*2 independent runs`));
  const stats = await page.$$eval("#evaluate-stats .stat", (ss) => Object.fromEntries(ss.map((s) =>
    [s.querySelector(".k").textContent, s.querySelector(".v").textContent])));
  const baseKey = Object.keys(stats).find((k) => /^SR base( ±|$)/.test(k));
  const combinedKey = Object.keys(stats).find((k) => /^SR base \+ residual/.test(k));
  assert.ok(baseKey && combinedKey, JSON.stringify(stats));
  for (const k of [baseKey, combinedKey]) {
    const v = pct(stats[k]);
    assert.ok(v != null && v >= 0 && v <= 100, `${k}: ${stats[k]}`);
  }
  assert.equal(stats.runs, "2");
  const objects = await page.$$eval("#job-report tr[data-object] td:last-child", (tds) => tds.map((td) => td.textContent));
  assert.ok(objects.length >= 1, "no per-object rows");
  for (const o of objects) assert.ok(pct(o) >= 0 && pct(o) <= 100, o);
  await page.waitForSelector("#chart-runs canvas");
  assert.ok((await inked("#chart-runs canvas")) > 0.01, "the per-run chart is blank");
  await page.screenshot({ path: path.join(ARTIFACTS, "evaluate-job.png"), fullPage: true });

  assert.deepEqual(consoleErrors, []);
  passed = true;
});
