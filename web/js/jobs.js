// Jobs: the live list (polled once a second while the page is open) with progress, ETA and
// cancel, and the form that queues a flywheel / augment / baseline / evaluate job.

import { get, post } from "./api.js";
import { h, clear, badge, progressBar, fmtAgo, toast, message, table, TASKS } from "./ui.js";

const POLL_MS = 1000;
// The knobs of crates/store/src/spec.rs.
const ABLATIONS = ["no_residual", "no_aep", "no_both"];
const BASELINE_KINDS = ["human_demo_default", "human_demo_enhanced", "replay_only_default", "replay_only_enhanced",
  "no_residual", "no_aep", "no_both"];
const KINDS = [
  ["augment", "augment — A_EP from seeds"],
  ["flywheel", "flywheel — full pipeline"],
  ["baseline", "baseline — comparison run"],
  ["evaluate", "evaluate — a finished run"],
];

export function stageText(j) {
  if (!j.stage) return j.status === "queued" ? "waiting for a worker" : "—";
  return j.iteration != null ? `${j.stage} · i=${j.iteration}` : j.stage;
}

export async function cancelJob(j) {
  if (!confirm(`Cancel job ${j.id} (${j.kind})?`)) return null;
  try {
    const r = await post(`/jobs/${j.id}/cancel`);
    toast(r.status === "canceled" ? `Job ${j.id} canceled.` : `Cancel sent to job ${j.id}; it stops within a heartbeat.`, "ok");
    return r;
  } catch (e) {
    toast(e.message, "error");
    return null;
  }
}

function jobRow(j, highlight) {
  const live = j.status === "queued" || j.status === "running";
  const open = () => { location.hash = `#/jobs/${j.id}`; };
  return h("tr.clickable", { dataset: { jobId: j.id, status: j.status }, class: highlight ? "clickable fresh" : "clickable",
    on: { click: (ev) => { if (!ev.target.closest("button,a")) open(); } } },
    h("td.num", h("a", { href: `#/jobs/${j.id}` }, `#${j.id}`)),
    h("td", j.kind),
    h("td", j.task || "—"),
    h("td", badge(j.status), j.cancel_requested && live ? h("span.hint", " cancel requested") : null),
    h("td.stage", stageText(j)),
    h("td", { style: { width: "26%" } }, progressBar(j)),
    h("td.muted", { title: new Date(j.created_at).toISOString() }, fmtAgo(j.created_at)),
    h("td", live ? h("button.btn.small.danger", { type: "button", on: { click: () => cancelJob(j) } }, "Cancel") : null),
  );
}

function jobForm(seeds, prefill, onQueued) {
  const msg = h("div", { hidden: true });
  const kind = h("select#job-kind", { name: "kind" }, KINDS.map(([v, l]) => h("option", { value: v }, l)));
  const task = h("select#job-task", { name: "task" }, TASKS.map((t) => h("option", { value: t }, t)));
  // quick first: the flywheel visibly turning in minutes is the run to try first.
  const preset = h("select#job-preset", { name: "preset" },
    h("option", { value: "quick" }, "quick (≈15–20 min on 2 cores, 2 iterations: see the flywheel turn)"),
    h("option", { value: "smoke" }, "smoke (seconds, a pipeline check: policies do not succeed)"),
    h("option", { value: "paper" }, "paper (hours, the paper's counts)"));
  const scenarios = h("input#job-scenarios", { type: "number", min: 1, placeholder: "preset default", name: "scenarios" });
  const overrides = h("textarea#job-overrides", { name: "overrides", placeholder: '{"threads": 2}' });
  const seedBox = h("div.checks#job-seeds");
  // Kind-specific knobs (merged into the overrides; they win over the JSON box).
  const iterations = h("input#job-iterations", { type: "number", min: 1, max: 10, placeholder: "preset default", name: "iterations" });
  const ablation = h("select#job-ablation", { name: "ablation" }, h("option", { value: "" }, "full loop"),
    ABLATIONS.map((a) => h("option", { value: a }, a)));
  const baselineKind = h("select#job-baseline-kind", { name: "baseline_kind" }, BASELINE_KINDS.map((k) => h("option", { value: k }, k)));
  const runJob = h("select#job-run", { name: "run_job" });
  const evalSet = h("input#job-eval-set", { type: "text", value: "oep", placeholder: "oep or o:N", name: "set" });
  const evalRuns = h("input#job-eval-runs", { type: "number", min: 1, max: 20, value: 5, name: "runs" });
  const runsBox = h("div.row#job-flywheel-fields", h("label", "Iterations", iterations), h("label", "Ablation", ablation));
  const baselineBox = h("div.row#job-baseline-fields", h("label", "Baseline kind", baselineKind));
  const evalBox = h("div.row#job-evaluate-fields", h("label", "Run job (finished flywheel / baseline)", runJob),
    h("label", "Set", evalSet), h("label", "Runs", evalRuns));
  const seedLabel = h("label", "Seeds", seedBox);
  let runs = [];
  const drawRuns = () => {
    const mine = runs.filter((j) => j.task === task.value);
    const want = prefill.run ?? runJob.value;
    clear(runJob, mine.length ? mine.map((j) => h("option", { value: j.id, selected: String(j.id) === String(want) }, `#${j.id} ${j.kind}${j.payload?.overrides?.kind ? " " + j.payload.overrides.kind : ""}`))
      : h("option", { value: "" }, `no finished ${task.value} run`));
  };
  const loadRuns = async () => {
    try {
      runs = (await get("/jobs?status=succeeded")).filter((j) => j.kind === "flywheel" || j.kind === "baseline");
    } catch { runs = []; }
    drawRuns();
  };
  if (prefill.task && TASKS.includes(prefill.task)) task.value = prefill.task;
  else {
    const first = seeds[0];
    if (first) task.value = first.task;
  }
  const drawSeeds = () => {
    const mine = seeds.filter((s) => s.task === task.value);
    clear(seedBox, mine.length ? mine.map((s) => h("label", h("input", { type: "checkbox", name: "seed", value: s.id,
      checked: prefill.seed ? String(s.id) === String(prefill.seed) : s === mine[0] }),
      `#${s.id} ${s.object_id}`, s.replay_success === false ? badge("replay failed", "bad") : null))
      : h("span.hint", "No ", h("b", task.value), " seeds yet — ", h("a", { href: "#/seeds" }, "upload one"), "."));
  };
  task.addEventListener("change", () => { drawSeeds(); drawRuns(); });
  if (prefill.kind && KINDS.some(([v]) => v === prefill.kind)) kind.value = prefill.kind;
  // From the objects page: A_EP onto an uploaded object, or a flywheel introducing it, named
  // in the overrides.
  if (prefill.objects) overrides.value = JSON.stringify({ objects: prefill.objects.split(",") });
  const kindChanged = () => {
    const k = kind.value;
    scenarios.disabled = k !== "augment";
    runsBox.hidden = k !== "flywheel" && k !== "baseline";
    ablation.parentElement.hidden = k !== "flywheel";
    baselineBox.hidden = k !== "baseline";
    evalBox.hidden = k !== "evaluate";
    seedLabel.hidden = k === "evaluate";
    if (k === "evaluate") loadRuns();
  };
  kind.addEventListener("change", kindChanged);
  kindChanged();
  drawSeeds();
  const submit = h("button.btn#job-submit", { type: "submit" }, "Start job");
  const form = h("form.stack#job-form",
    h("div.row", h("label", "Kind", kind), h("label", "Task", task)),
    seedLabel,
    h("div.row", h("label", "Preset", preset), h("label", "Scenarios (augment)", scenarios)),
    runsBox, baselineBox, evalBox,
    h("label", "Overrides (JSON, optional)", overrides),
    msg,
    h("div.btns", submit));
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    message(msg, null);
    let extra = {};
    try {
      extra = overrides.value.trim() ? JSON.parse(overrides.value) : {};
      if (typeof extra !== "object" || Array.isArray(extra) || extra === null) throw new Error("not an object");
    } catch (e) {
      message(msg, `Overrides must be a JSON object (${e.message}).`);
      return;
    }
    const k = kind.value;
    if (scenarios.value && k === "augment") extra.scenarios = Number(scenarios.value);
    if (iterations.value && (k === "flywheel" || k === "baseline")) extra.iterations = Number(iterations.value);
    if (ablation.value && k === "flywheel") extra.ablation = ablation.value;
    if (k === "baseline" && !extra.kind) extra.kind = baselineKind.value;
    if (k === "evaluate") {
      if (runJob.value) extra.run_job = Number(runJob.value);
      if (extra.run_job == null) {
        message(msg, `An evaluate job needs a finished ${task.value} flywheel or baseline run.`);
        return;
      }
      if (evalSet.value.trim()) extra.set = evalSet.value.trim();
      if (evalRuns.value) extra.runs = Number(evalRuns.value);
    }
    const body = {
      kind: k,
      task: task.value,
      seed_ids: k === "evaluate" ? [] : [...seedBox.querySelectorAll("input:checked")].map((c) => Number(c.value)),
      preset: preset.value,
      overrides: Object.keys(extra).length ? extra : undefined,
    };
    submit.disabled = true;
    try {
      const j = await post("/jobs", body);
      message(msg, `Job #${j.id} queued.`, "ok");
      toast(`Job #${j.id} (${j.kind}) queued.`, "ok");
      onQueued(j);
    } catch (e) {
      message(msg, e);
    } finally {
      submit.disabled = false;
    }
  });
  return form;
}

export async function render(main) {
  const params = new URLSearchParams(location.hash.split("?")[1] || "");
  const prefill = { task: params.get("task"), seed: params.get("seed"), kind: params.get("kind"), run: params.get("run"),
    objects: params.get("objects") };
  const status = h("select#job-status-filter", h("option", { value: "" }, "all statuses"),
    ["queued", "running", "succeeded", "failed", "canceled"].map((s) => h("option", { value: s }, s)));
  const internal = h("input", { type: "checkbox", checked: true });
  const listBox = h("div#jobs-table");
  const counts = h("span.sub");
  let fresh = null;
  let timer = null;
  let inflight = false;
  let alive = true;

  const refresh = async () => {
    if (inflight || !alive) return;
    inflight = true;
    try {
      const q = status.value ? `?status=${status.value}` : "";
      let jobs = await get(`/jobs${q}`);
      const running = jobs.filter((j) => j.status === "running").length;
      const queued = jobs.filter((j) => j.status === "queued").length;
      counts.textContent = `${jobs.length} jobs · ${running} running · ${queued} queued`;
      if (!internal.checked) jobs = jobs.filter((j) => j.kind !== "replay_seed" && j.kind !== "prepare_object");
      if (!alive) return;
      clear(listBox, table(
        ["Job", "Kind", "Task", "Status", "Stage", "Progress", "Created", ""],
        jobs.map((j) => jobRow(j, j.id === fresh)),
        { empty: "No jobs yet. Start one with the form." }));
    } catch (e) {
      clear(listBox, h("div.msg.error", `Could not list jobs: ${e.message}`));
    } finally {
      inflight = false;
    }
  };
  status.addEventListener("change", refresh);
  internal.addEventListener("change", refresh);

  const seeds = await get("/seeds").catch(() => []);
  clear(main,
    h("div.page-head", h("div", h("h1", "Jobs"), counts),
      h("div.row", h("label", "Filter", status), h("div.checks", h("label", internal, "uploads' jobs (seed replays, object preparations)")))),
    h("div.grid.two",
      h("section.panel.flush", listBox),
      h("section.panel", h("h2", "New job"), jobForm(seeds, prefill, (j) => { fresh = j.id; refresh(); }))));
  await refresh();
  timer = setInterval(() => { if (!document.hidden) refresh(); }, POLL_MS);
  return () => { alive = false; clearInterval(timer); };
}
