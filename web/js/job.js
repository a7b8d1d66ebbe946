// One job: live status over SSE (`/jobs/{id}/events`), the stage timeline built from its event
// log, and once it has finished its report: the paper's Table 1, SR plots, links and downloads.

import { get, post, url } from "./api.js";
import { h, clear, badge, progressBar, fmtTime, fmtDuration, fmtInt, fmtPct, fmtPm, table, statCard, toast, message } from "./ui.js";
import { cancelJob, stageText } from "./jobs.js";
import { archiveButtons } from "./exports.js";
import { lineChart, barChart } from "./charts.js";
import { failuresSection } from "./failures.js";

const EVENT_KINDS = ["queued", "started", "progress", "cancel_requested", "lease_expired", "succeeded", "failed", "canceled"];
const TERMINAL = new Set(["succeeded", "failed", "canceled"]);
/** Job kinds that record failed attempts (the failure browser). */
const FAILURE_KINDS = new Set(["augment", "flywheel", "baseline"]);

/** Collapses the event log into timeline entries: runs of progress events become one stage. */
export function timeline(events) {
  const out = [];
  for (const ev of events) {
    const d = ev.data || {};
    if (ev.kind === "progress") {
      const last = out[out.length - 1];
      if (last && last.kind === "stage" && last.stage === d.stage && last.iteration === d.iteration) {
        Object.assign(last, { end: ev.at, done: d.done, total: d.total, detail: d.detail });
        continue;
      }
      out.push({ kind: "stage", stage: d.stage, iteration: d.iteration, start: ev.at, end: ev.at, done: d.done, total: d.total, detail: d.detail });
    } else {
      out.push({ kind: ev.kind, start: ev.at, data: d });
    }
  }
  return out;
}

function describe(e, t0) {
  const rel = e.start && t0 ? ` (+${fmtDuration((e.start - t0) / 1000)})` : "";
  const when = h("div.when", fmtTime(e.start), rel);
  switch (e.kind) {
    case "stage": {
      const it = e.iteration != null ? ` · iteration ${e.iteration}` : "";
      const det = e.detail && typeof e.detail === "object"
        ? Object.entries(e.detail).map(([k, v]) => `${k} ${typeof v === "number" ? fmtInt(v) : v}`).join(", ") : "";
      return [h("b", `stage ${e.stage}`), it, ` — ${e.done}/${e.total}`,
        e.end > e.start ? ` in ${fmtDuration((e.end - e.start) / 1000)}` : "", det ? h("div.hint", det) : null, when];
    }
    case "started":
      return [h("b", "started"), e.data.worker ? ` on ${e.data.worker}` : "", e.data.attempt ? ` (attempt ${e.data.attempt})` : "", when];
    case "failed":
      return [h("b", "failed"), e.data.error ? h("div.msg.error", e.data.error) : null, when];
    default:
      return [h("b", e.kind.replace("_", " ")), when];
  }
}

function table1(report, job) {
  // A flywheel/baseline run report has one row per iteration; an augment report is one row.
  const its = Array.isArray(report.iterations) ? report.iterations : [{
    iteration: job.payload?.overrides?.iteration ?? 1,
    o: report.objects, e: report.envs, p: report.poses, configs: report.configs, trajectories: report.trajectories,
    gen_success_rate: report.generation_success_rate ?? job.result?.generation_success_rate,
  }];
  const boost = (it) => {
    if (it.sr_to_base == null) return "—";
    if (it.sr_to_combined == null) return h("span", h("span.nowrap", fmtPm(it.sr_to_base, it.sr_to_base_std)), h("span.hint", " (base only)"));
    const d = 100 * (it.sr_to_combined - it.sr_to_base);
    return h("span", h("span.nowrap", fmtPm(it.sr_to_base, it.sr_to_base_std)), " → ", h("b.nowrap", fmtPm(it.sr_to_combined, it.sr_to_combined_std)),
      h("span.hint", ` (${d >= 0 ? "+" : ""}${d.toFixed(1)} pt)`));
  };
  return table(
    ["Iter.", { label: "O", class: "num" }, { label: "E", class: "num" }, { label: "P", class: "num" },
      { label: "Configs", class: "num" }, { label: "Trajectories", class: "num" }, "SR on T_O: base → combined", "SR on T_OEP (± std)", { label: "Gen. SR", class: "num" }],
    its.map((it) => h("tr", { dataset: { iteration: it.iteration } }, h("td", `i=${it.iteration}`), h("td.num", fmtInt(it.o)), h("td.num", fmtInt(it.e)), h("td.num", fmtInt(it.p)),
      h("td.num", fmtInt(it.configs)), h("td.num", fmtInt(it.trajectories)), h("td.boost", boost(it)), h("td.nowrap.sr-oep", fmtPm(it.sr_oep_mean, it.sr_oep_std)),
      h("td.num", fmtPct(it.gen_success_rate, 0)))));
}

function links(job) {
  const r = job.result || {};
  return h("div.btns#job-links",
    r.report_html ? h("a.btn.ghost#job-report-html", { href: url(`/jobs/${job.id}/report.html`), target: "_blank", rel: "noopener" }, "report.html ↗") : null,
    r.report_json ? h("a.btn.ghost#job-report-json", { href: url(`/jobs/${job.id}/report`), target: "_blank", rel: "noopener" }, "report.json ↗") : null,
    r.dataset_id != null ? [
      h("a.btn", { href: `#/datasets/${r.dataset_id}` }, `Dataset #${r.dataset_id}`),
      archiveButtons(r.dataset_id, { small: false }),
    ] : null);
}

/** Lays the chart specs out (one per row, or two side by side), then draws them: a uPlot drawn
 * before its column narrows would keep the wider size. */
// Where the time goes (report.json's stage_times): a bar per iteration, the warm-up its own, split
// by stage and drawn on one scale, each segment titled with its stage, time and share.
const STAGE_COLORS = { warmup: "#8a94a6", dataset_stats: "#c98a00", train_base: "#2f6fed", train_residual: "#7a4fd6",
  eval_objects: "#1f9d55", eval_oep: "#0f8a8a", rollout: "#d64545", augment: "#e07b39" };

export function stageTimes(times) {
  if (!Array.isArray(times) || !times.length) return null;
  const rows = new Map();
  for (const t of times) {
    if (!rows.has(t.iteration)) rows.set(t.iteration, []);
    rows.get(t.iteration).push(t);
  }
  const sum = (ts) => ts.reduce((a, t) => a + t.wall_s, 0);
  const longest = Math.max(1e-9, ...[...rows.values()].map(sum));
  const stages = [...new Set(times.map((t) => t.stage))];
  const color = (st) => STAGE_COLORS[st] || "#555";
  return h("div.panel#stage-times",
    [...rows.entries()].map(([i, ts]) => h("div.time-row", { dataset: { iteration: String(i) } },
      h("span.time-label", i === 0 ? "warm-up" : `i=${i}`),
      h("div.time-bar", ts.map((t) => h("span.time-seg", {
        dataset: { stage: t.stage },
        title: `${t.stage} (${i === 0 ? "warm-up" : `i=${i}`}): ${fmtDuration(t.wall_s)}, ${(100 * t.share).toFixed(1)}% of the run`,
        style: { width: `${(100 * t.wall_s) / longest}%`, background: color(t.stage) },
      }))),
      h("span.time-total.num", fmtDuration(sum(ts))))),
    h("div.legend", stages.map((st) => h("span", { style: `--c: ${color(st)}` }, st))));
}

function drawCharts(grid, specs, charts) {
  if (specs.length > 1) grid.classList.add("halves");
  const els = specs.map(([id, title]) => {
    const el = h(`div.chart#${id}`);
    grid.append(h("div", h("h3", title), el));
    return el;
  });
  specs.forEach(([, , make], i) => charts.push(make(els[i])));
}

const RUN_KINDS = new Set(["flywheel", "baseline"]);

/** "Evaluate this run": queues an evaluate job on a finished flywheel/baseline run's policies. */
function evaluateForm(job, its) {
  // report.json's sr_oep_* are the final T_OEP (the headline); sr_oep_dev_* the development set.
  const sets = [["oep", "T_OEP (final held-out O × E × P)"], ["oep_dev", "T_OEP dev (development set)"],
    ...its.filter((i) => i.sr_to_base != null).map((i) => [`o:${i.iteration}`, `T_O(${i.iteration}) (objects of iteration ${i.iteration})`])];
  const set = h("select#evaluate-set", sets.map(([v, l]) => h("option", { value: v }, l)));
  const runs = h("input#evaluate-runs", { type: "number", min: 1, max: 20, value: 5 });
  const msg = h("div#evaluate-message", { hidden: true });
  const submit = h("button.btn#evaluate-run", { type: "submit" }, "Evaluate this run");
  const form = h("form.stack#evaluate-form",
    h("div.row", h("label", "Set", set), h("label", "Runs", runs)), msg, h("div.btns", submit));
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    message(msg, null);
    submit.disabled = true;
    try {
      const j = await post("/jobs", { kind: "evaluate", task: job.task, preset: job.payload?.preset,
        overrides: { run_job: job.id, set: set.value, runs: Number(runs.value) || 5 } });
      message(msg, `Evaluate job #${j.id} queued.`, "ok");
      msg.querySelector(".msg").append(" ", h("a", { href: `#/jobs/${j.id}` }, "Follow it →"));
      toast(`Job #${j.id} (evaluate) queued.`, "ok");
    } catch (e) {
      message(msg, e);
    } finally {
      submit.disabled = false;
    }
  });
  return h("div", { style: { marginTop: "16px" } }, h("h3", "Evaluate this run again"),
    h("p.hint", "Runs the run's policies on a set again (an evaluate job)."), form);
}

/** An evaluate job: SR of the base (and base + residual) over independent runs, per object. */
function evaluateSection(box, job, charts) {
  const r = job.result;
  const combined = r.sr_combined_mean != null;
  const figures = h("div.stats#evaluate-stats",
    statCard("set", r.set ?? "—"),
    statCard("policies of", r.iteration != null ? `i=${r.iteration}` : "—"),
    statCard("configs", fmtInt(r.configs)),
    statCard("runs", fmtInt(r.runs)),
    statCard(`SR base${r.sr_base_std != null ? ` ± ${(100 * r.sr_base_std).toFixed(1)}` : ""}`, fmtPct(r.sr_base_mean, 1)),
    statCard(`SR base + residual${r.sr_combined_std != null ? ` ± ${(100 * r.sr_combined_std).toFixed(1)}` : ""}`, combined ? fmtPct(r.sr_combined_mean, 1) : "—"),
    r.rnr != null ? statCard("RNR", r.rnr.toFixed(4)) : null);
  const perObject = Object.entries(r.per_object || {});
  const specs = [];
  const base = r.sr_base_per_run || [];
  if (base.length) {
    const series = [{ label: "base", values: base }];
    if (Array.isArray(r.sr_combined_per_run)) series.push({ label: "base + residual", values: r.sr_combined_per_run });
    specs.push(["chart-runs", "SR per run", (el) => barChart(el, { labels: base.map((_, i) => `run ${i + 1}`), series })]);
  }
  if (perObject.length) {
    specs.push(["chart-objects", `SR per object (${combined ? "base + residual" : "base"})`, (el) => barChart(el, {
      labels: perObject.map(([o]) => o), series: [{ label: "SR", values: perObject.map(([, v]) => v) }] })]);
  }
  const grid = h("div.grid#job-charts", { style: { marginTop: "16px" } });
  clear(box,
    h("h2", "Evaluation"),
    h("p.sub#evaluate-summary", "Policies of ", h("a", { href: `#/jobs/${r.run_job}` }, `run job #${r.run_job}`), ` on ${r.set}, ${r.runs} independent runs.`),
    figures,
    perObject.length ? [h("h3", "Per object"), h("div.panel.flush", table(["Object", { label: "SR", class: "num" }],
      perObject.map(([o, v]) => h("tr", { dataset: { object: o } }, h("td", o), h("td.num", fmtPct(v, 1))))))] : null,
    grid);
  drawCharts(grid, specs, charts);
}

async function reportSection(box, job, charts) {
  const r = job.result || {};
  if (job.kind === "evaluate" && r.sr_base_mean !== undefined) {
    evaluateSection(box, job, charts);
    return;
  }
  if (!r.report_json) {
    clear(box, h("h2", "Result"), job.result ? h("pre.mono", JSON.stringify(job.result, null, 2)) : h("p.muted", "No report for this job."), links(job));
    return;
  }
  // The run's report.json; a flywheel/baseline job's result carries the same figures, so a
  // report that cannot be read still gives Table 1.
  let report;
  let warning = null;
  try {
    report = await get(`/jobs/${job.id}/report`);
  } catch (e) {
    if (!Array.isArray(r.iterations)) throw e;
    report = r;
    warning = `report.json could not be read (${e.message}); showing the job's figures.`;
  }
  const its = Array.isArray(report.iterations) ? report.iterations : Array.isArray(r.iterations) ? r.iterations : null;
  const last = its?.[its.length - 1];
  const wall = r.wall_s ?? report.wall_s ?? r.stage_wall_s;
  const pm = (std) => (std != null ? ` ± ${(100 * std).toFixed(1)}` : "");
  const figures = its ? h("div.stats#run-stats",
    statCard("iterations", fmtInt(its.length)),
    statCard(`SR on T_OEP (last${pm(last?.sr_oep_std)})`, fmtPct(last?.sr_oep_mean, 1)),
    statCard("generation SR (last)", fmtPct(last?.gen_success_rate, 1)),
    statCard("trajectories (last)", fmtInt(last?.trajectories)),
    wall != null ? statCard("wall time", fmtDuration(wall)) : null)
    : h("div.stats",
      r.attempts != null ? statCard("attempts", fmtInt(r.attempts)) : null,
      r.successes != null ? statCard("successes", fmtInt(r.successes)) : null,
      r.generation_success_rate != null ? statCard("generation SR", fmtPct(r.generation_success_rate, 1)) : null,
      r.trajectories != null ? statCard("trajectories", fmtInt(r.trajectories)) : null,
      r.seconds_per_success != null ? statCard("s / success", r.seconds_per_success.toFixed(2)) : null,
      wall != null ? statCard("wall time", fmtDuration(wall)) : null);
  const specs = [];
  if (its && its.length > 1) {
    specs.push(["chart-sr", "Success rate per iteration", (el) => lineChart(el, {
      xs: its.map((i) => i.iteration),
      series: [
        { label: "T_OEP (combined)", values: its.map((i) => i.sr_oep_mean ?? null), color: "#2f6fed" },
        { label: "T_O base", values: its.map((i) => i.sr_to_base ?? null), color: "#8a94a6" },
        { label: "T_O combined", values: its.map((i) => i.sr_to_combined ?? null), color: "#1f9d55" },
      ],
    })]);
  }
  // This run's headline beside the comparison rows (other runs placed under its baselines/).
  const comparisons = Array.isArray(report.comparisons) ? report.comparisons : Array.isArray(r.comparisons) ? r.comparisons : [];
  if (its && (comparisons.length || its.length === 1)) {
    const rows = [{ label: `this run (${report.kind ?? r.kind ?? job.kind})`, sr_oep_mean: last?.sr_oep_mean },
      ...comparisons.map((c) => ({ label: c.label ?? c.kind, sr_oep_mean: c.sr_oep_mean }))];
    specs.push(["chart-compare", comparisons.length ? "Baseline comparison: SR on T_OEP" : "SR on T_OEP", (el) => barChart(el, {
      labels: rows.map((x) => x.label), series: [{ label: "SR on T_OEP", values: rows.map((x) => x.sr_oep_mean ?? null) }] })]);
  }
  if (r.dataset_id != null && !its) {
    // An augment job: success per scenario (object, env, pose) of the generation run.
    const ds = await get(`/datasets/${r.dataset_id}`);
    const sc = ds.scenarios || [];
    if (sc.length) {
      specs.push(["chart-scenarios", "Generation success per scenario", (el) => barChart(el, {
        labels: sc.map((s) => `${s.object_id} e${s.env_id} p${s.pose_id}`),
        series: [{ label: "success rate", values: sc.map((s) => (s.attempts ? s.successes / s.attempts : null)) }],
      })]);
    }
  }
  const grid = h("div.grid#job-charts", { style: { marginTop: "16px" } });
  const times = stageTimes(report.stage_times ?? r.stage_times);
  const warnings = [...(Array.isArray(report.warnings) ? report.warnings : []), ...(warning ? [warning] : [])];
  clear(box,
    h("h2", "Report"),
    its ? h("p.sub#run-kind", `${report.kind ?? r.kind ?? job.kind} run · ${report.preset ?? r.preset ?? ""} preset`,
      (report.complete ?? r.complete) === false ? " · incomplete" : "") : null,
    figures,
    h("h3", "Table 1 — data diversity and policy performance"), h("div.panel.flush.scroll#table1", table1(report, job)),
    comparisons.length ? [h("h3", "Comparison runs"), h("div.panel.flush#comparisons", table(
      ["Run", { label: "SR on T_OEP (± std)", class: "num" }, { label: "Gen. SR", class: "num" }, { label: "Trajectories", class: "num" },
        { label: "Objects", class: "num" }],
      comparisons.map((c) => h("tr", h("td", c.label ?? c.kind), h("td.num", fmtPm(c.sr_oep_mean, c.sr_oep_std)),
        h("td.num", fmtPct(c.gen_success_rate, 1)), h("td.num", fmtInt(c.trajectories)), h("td.num", fmtInt(c.objects))))))] : null,
    grid,
    its && times ? [h("h3", "Where the time goes"), times] : null,
    warnings.length ? h("div.msg.error", warnings.join("; ")) : null,
    h("div", { style: { marginTop: "12px" } }, links(job)),
    its && RUN_KINDS.has(job.kind) ? evaluateForm(job, its) : null);
  drawCharts(grid, specs, charts);
}

function overridesText(job) {
  const o = job.payload?.overrides;
  if (!o || typeof o !== "object" || job.kind === "evaluate") return null;
  const parts = Object.entries(o).map(([k, v]) => `${k} ${typeof v === "object" ? JSON.stringify(v) : v}`);
  return parts.length ? ` · ${parts.join(", ")}` : null;
}

export async function render(main, { id }) {
  let job = await get(`/jobs/${id}`);
  const events = [];
  const charts = [];
  let es = null;
  let reported = false;

  const head = h("div.page-head");
  const status = h("section.panel#job-status");
  const tl = h("ol.timeline#job-timeline");
  const report = h("section.panel#job-report", h("p.muted", "The report appears here when the job has finished."));
  const failures = FAILURE_KINDS.has(job.kind) ? h("section.panel#job-failures", h("h2", "Failures"), h("p.muted", "Failed attempts appear here when the job has finished.")) : null;
  clear(main, head, h("div.grid.two", h("div.grid", status, report), h("section.panel", h("h2", "Stage timeline"), tl)), failures);

  const draw = () => {
    const live = !TERMINAL.has(job.status);
    clear(head,
      h("div", h("h1", `Job #${job.id} · ${job.kind}`, " ", badge(job.status)),
        h("span.sub", `${job.task || ""} · preset ${job.payload?.preset ?? "—"} · `, job.kind === "evaluate" && job.payload?.overrides?.run_job != null
          ? ["run ", h("a", { href: `#/jobs/${job.payload.overrides.run_job}` }, `job #${job.payload.overrides.run_job}`),
            ` · set ${job.payload.overrides.set ?? "oep"}`]
          : `seeds ${(job.payload?.seed_ids || []).map((s) => "#" + s).join(", ") || "—"}`,
        overridesText(job))),
      h("div.btns", h("a.btn.ghost", { href: "#/jobs" }, "← Jobs"),
        live ? h("button.btn.danger#job-cancel", { type: "button", on: { click: async () => { const r = await cancelJob(job); if (r) { job = r; draw(); } } } }, "Cancel job") : null));
    clear(status,
      h("h2", "Progress"), progressBar(job),
      h("dl.kv", { style: { marginTop: "12px" } },
        h("dt", "stage"), h("dd", stageText(job)),
        h("dt", "created"), h("dd", fmtTime(job.created_at)),
        h("dt", "started"), h("dd", fmtTime(job.started_at)),
        h("dt", "finished"), h("dd", fmtTime(job.finished_at)),
        h("dt", "attempts"), h("dd", `${job.attempts} of ${job.max_attempts}`),
        job.lease_owner ? [h("dt", "worker"), h("dd", job.lease_owner)] : null),
      job.error ? h("div.msg.error", { style: { marginTop: "12px" } }, job.error) : null);
    const items = timeline(events);
    const t0 = events[0]?.at;
    clear(tl, items.length ? items.map((e) => h(`li.${e.kind}`, describe(e, t0)))
      : h("li", h("span.muted", TERMINAL.has(job.status) ? "no events recorded" : "waiting for events…")));
  };

  const finish = async () => {
    if (reported) return;
    reported = true;
    job = await get(`/jobs/${id}`);
    draw();
    if (job.status === "succeeded") {
      try {
        await reportSection(report, job, charts);
      } catch (e) {
        clear(report, h("div.msg.error", `Could not load the report: ${e.message}`));
      }
      if (failures) await failuresSection(failures, job, charts);
    } else {
      clear(report, h("p.muted", `This job ${job.status === "canceled" ? "was canceled" : "failed"}: it wrote no report.`));
    }
  };

  draw();
  es = new EventSource(url(`/jobs/${id}/events`));
  const onEvent = (msg) => {
    const ev = JSON.parse(msg.data);
    events.push(ev);
    const d = ev.data || {};
    if (ev.kind === "progress") {
      Object.assign(job, { status: "running", stage: d.stage, iteration: d.iteration, progress_done: d.done, progress_total: d.total });
    } else if (ev.kind === "started") {
      Object.assign(job, { status: "running", started_at: job.started_at ?? ev.at });
    } else if (TERMINAL.has(ev.kind)) {
      job.status = ev.kind;
    }
    draw();
    if (TERMINAL.has(ev.kind)) {
      // The server ends the stream after the final event: close it before EventSource reconnects.
      es.close();
      finish();
    }
  };
  for (const k of EVENT_KINDS) es.addEventListener(k, onEvent);
  let poll = null;
  es.onerror = () => {
    // EventSource gave up (a server started with --auth-reads refuses it: it cannot send the
    // token): follow the job by polling instead.
    if (es.readyState !== EventSource.CLOSED || poll) return;
    poll = setInterval(async () => {
      try {
        job = await get(`/jobs/${id}`);
      } catch {
        return;
      }
      draw();
      if (TERMINAL.has(job.status)) { clearInterval(poll); finish(); }
    }, 1000);
  };
  if (TERMINAL.has(job.status) && events.length === 0) {
    // Finished long ago: the stream still replays the log; the report does not wait for it.
    finish();
  }
  return () => { es?.close(); clearInterval(poll); for (const c of charts) c.destroy(); };
}
