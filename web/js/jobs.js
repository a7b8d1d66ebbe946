// Jobs: the live list (polled once a second while the page is open) with progress, ETA and
// cancel, and the form that queues a flywheel / augment / baseline / evaluate job.

import { get, post } from "./api.js";
import { h, clear, badge, progressBar, fmtAgo, toast, message, table, TASKS } from "./ui.js";

const POLL_MS = 1000;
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
  const preset = h("select#job-preset", { name: "preset" }, h("option", { value: "smoke" }, "smoke (minutes)"), h("option", { value: "paper" }, "paper (hours)"));
  const scenarios = h("input#job-scenarios", { type: "number", min: 1, placeholder: "preset default", name: "scenarios" });
  const overrides = h("textarea#job-overrides", { name: "overrides", placeholder: '{"threads": 2}' });
  const seedBox = h("div.checks#job-seeds");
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
  task.addEventListener("change", drawSeeds);
  const kindChanged = () => { scenarios.disabled = kind.value !== "augment"; };
  kind.addEventListener("change", kindChanged);
  kindChanged();
  drawSeeds();
  const submit = h("button.btn#job-submit", { type: "submit" }, "Start job");
  const form = h("form.stack#job-form",
    h("div.row", h("label", "Kind", kind), h("label", "Task", task)),
    h("label", "Seeds", seedBox),
    h("div.row", h("label", "Preset", preset), h("label", "Scenarios (augment)", scenarios)),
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
    if (scenarios.value && kind.value === "augment") extra.scenarios = Number(scenarios.value);
    const body = {
      kind: kind.value,
      task: task.value,
      seed_ids: [...seedBox.querySelectorAll("input:checked")].map((c) => Number(c.value)),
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
  const prefill = { task: params.get("task"), seed: params.get("seed") };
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
      if (!internal.checked) jobs = jobs.filter((j) => j.kind !== "replay_seed");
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
      h("div.row", h("label", "Filter", status), h("div.checks", h("label", internal, "seed replays")))),
    h("div.grid.two",
      h("section.panel.flush", listBox),
      h("section.panel", h("h2", "New job"), jobForm(seeds, prefill, (j) => { fresh = j.id; refresh(); }))));
  await refresh();
  timer = setInterval(() => { if (!document.hidden) refresh(); }, POLL_MS);
  return () => { alive = false; clearInterval(timer); };
}
