// What both browser tests share: a real dexfly-server and dexfly-worker on a temp SQLite database
// and a free port, a token, headless Chromium (Debian's /usr/bin/chromium through playwright-core)
// with console errors collected, polling with deadlines, and teardown that keeps the logs of a
// failed run. Not a test file itself (node --test only runs *.test.mjs).

import assert from "node:assert/strict";
import { spawn, spawnSync } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import readline from "node:readline";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

export const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
export const ARTIFACTS = process.env.DEXFLY_ARTIFACTS || path.join(ROOT, "tests/browser/artifacts");
export const CHROMIUM = process.env.DEXFLY_CHROMIUM || "/usr/bin/chromium";
export const SEED = path.join(ROOT, "assets/seeds/grasp.mcap");

const serverBin = process.env.DEXFLY_SERVER_BIN;
const workerBin = process.env.DEXFLY_WORKER_BIN;
/** `false`, or why the browser tests cannot run here (for node:test's `skip`). */
export const skip = !serverBin || !workerBin ? "DEXFLY_SERVER_BIN / DEXFLY_WORKER_BIN not set (scripts/test.sh sets them)"
  : !fs.existsSync(CHROMIUM) ? `${CHROMIUM} missing (scripts/setup.sh installs Debian's chromium)` : false;

/**
 * Share of a canvas's pixels for which `test(r, g, b, a)` holds. The canvas (2-D or WebGL) is
 * copied onto a 2-D one in the page and its RGBA bytes come back, so `test` runs here.
 */
export async function pixelShare(page, selector, test) {
  const b64 = await page.$eval(selector, (c) => {
    const t = document.createElement("canvas");
    t.width = c.width;
    t.height = c.height;
    const ctx = t.getContext("2d");
    ctx.drawImage(c, 0, 0);
    const px = ctx.getImageData(0, 0, t.width, t.height).data;
    let bytes = "";
    for (let i = 0; i < px.length; i += 0x8000) bytes += String.fromCharCode(...px.subarray(i, i + 0x8000));
    return btoa(bytes);
  });
  const px = Buffer.from(b64, "base64");
  let n = 0;
  for (let i = 0; i < px.length; i += 4) if (test(px[i], px[i + 1], px[i + 2], px[i + 3])) n++;
  return n / (px.length / 4);
}

/** Submits the new-job form and returns the id of the job it queued (as text). */
export async function submitJobForm(page) {
  await page.click("#job-submit");
  await page.waitForSelector("#job-form .msg.ok");
  return (await page.textContent("#job-form .msg.ok")).match(/#(\d+)/)[1];
}

export class Harness {
  /** `prefix`: of the temp folder; `workerId`: the worker's --id. */
  constructor(prefix, workerId) {
    this.prefix = prefix;
    this.workerId = workerId;
    this.procs = [];
    this.consoleErrors = [];
  }

  /** Server, token, worker, browser and page; `chromiumArgs` are added to --no-sandbox. */
  async start(chromiumArgs = []) {
    this.tmp = fs.mkdtempSync(path.join(os.tmpdir(), this.prefix));
    fs.mkdirSync(ARTIFACTS, { recursive: true });
    const db = `sqlite://${path.join(this.tmp, "service.db")}`;
    const data = path.join(this.tmp, "data");
    this.base = await this.#startServer(db, data);
    this.token = this.#createToken(db);
    this.#startWorker(db, data);
    this.browser = await chromium.launch({ executablePath: CHROMIUM, args: ["--no-sandbox", ...chromiumArgs] });
    const context = await this.browser.newContext({ viewport: { width: 1440, height: 900 }, acceptDownloads: true });
    this.page = await context.newPage();
    this.page.on("console", (m) => { if (m.type() === "error") this.consoleErrors.push(`${m.text()} @ ${m.location().url}`); });
    this.page.on("pageerror", (e) => this.consoleErrors.push(`pageerror: ${e.message}`));
    return this;
  }

  /** Closes the browser, stops the processes; logs and the database stay behind unless `passed`. */
  async stop(passed) {
    await this.browser?.close();
    for (const p of this.procs.reverse()) if (p.exitCode === null) p.kill("SIGTERM");
    await Promise.all(this.procs.map((p) => (p.exitCode !== null ? null : new Promise((r) => p.once("exit", r)))));
    if (passed) fs.rmSync(this.tmp, { recursive: true, force: true });
    else if (this.tmp) console.error(`server and worker logs kept in ${this.tmp}`);
  }

  /** Polls `fn` (async, truthy = done) until the deadline. */
  async until(what, fn, deadlineMs = 30_000) {
    const end = Date.now() + deadlineMs;
    for (;;) {
      const v = await fn();
      if (v) return v;
      if (Date.now() > end) throw new Error(`timed out waiting for ${what}; logs in ${this.tmp}`);
      await new Promise((r) => setTimeout(r, 100)); // poll interval, not synchronisation
    }
  }

  #startServer(db, data) {
    const log = fs.openSync(path.join(this.tmp, "server.log"), "w");
    const p = spawn(serverBin, ["--db", db, "--data", data, "--bind", "127.0.0.1:0", "--web", path.join(ROOT, "web"),
      "--sse-poll-ms", "50"], { stdio: ["ignore", "pipe", log] });
    this.procs.push(p);
    return new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error(`server did not start; see ${this.tmp}/server.log`)), 60_000);
      p.once("exit", (code) => reject(new Error(`server exited with ${code}; see ${this.tmp}/server.log`)));
      // The server prints its URL first, then nothing.
      readline.createInterface({ input: p.stdout }).once("line", (line) => {
        clearTimeout(timer);
        const m = line.match(/listening on (http:\/\/\S+)/);
        if (m) resolve(m[1].replace(/\/$/, ""));
        else reject(new Error(`unexpected first line ${JSON.stringify(line)}`));
      });
    });
  }

  #startWorker(db, data) {
    const log = fs.openSync(path.join(this.tmp, "worker.log"), "w");
    // --server: its live lane dials this server's teleop bridge.
    this.procs.push(spawn(workerBin, ["--db", db, "--data", data, "--id", this.workerId, "--poll-ms", "50",
      "--heartbeat-ms", "300", "--threads", "2", "--server", this.base], { stdio: ["ignore", "ignore", log] }));
  }

  #createToken(db) {
    const p = spawnSync(serverBin, ["--db", db, "token", "create", "--name", "browser"], { encoding: "utf8", timeout: 60_000 });
    assert.equal(p.status, 0, p.stderr);
    return p.stdout.trim().split("\n").pop();
  }
}
