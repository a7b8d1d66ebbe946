// The failure browser on a job's page: every failed A_EP attempt and rollout of the job with the
// success test's reason (`/jobs/{id}/failures`), counted per object and condition as a chart and
// per scenario as a table, and each one's Replay: `POST /failures/{id}/replay` answers at once
// when the trajectory is there, or with the `replay_failure` job that simulates the attempt again
// (followed here until it ends); then the 3D viewer opens at `#/failures/{id}`.

import { get, post } from "./api.js";
import { h, clear, table, fmtInt, message } from "./ui.js";
import { countChart } from "./charts.js";

const KIND_WORDS = {
  never_held: "never held",
  lift_short: "lift short",
  ball_missed: "ball missed the bowl",
  palms_apart: "palms never together",
  not_lifted: "not lifted",
  not_released: "not released",
  hold_short: "hold too short",
  lost_after_success: "lost after success",
  unknown: "unknown",
};
const kindText = (k) => KIND_WORDS[k] || k;

/** Waits for job `id` to end (polling: a replay takes seconds). */
async function waitJob(id, note) {
  for (;;) {
    const j = await get(`/jobs/${id}`);
    if (j.status === "succeeded") return j;
    if (j.status === "failed" || j.status === "canceled") throw new Error(`replay job #${id} ${j.status}: ${j.error || ""}`);
    note(`simulating again… (job #${id}, ${j.status})`);
    await new Promise((r) => setTimeout(r, 700));
  }
}

/** Replays failure `f`: makes its trajectory if needed, then opens the viewer. */
async function replay(f, btn, note) {
  btn.disabled = true;
  try {
    let r = await post(`/failures/${f.id}/replay`, {});
    if (!r.replay && r.job) {
      await waitJob(r.job.id, note);
      r = await post(`/failures/${f.id}/replay`, {});
    }
    location.hash = `#/failures/${f.id}`;
  } catch (e) {
    note(e.message, true);
    btn.disabled = false;
  }
}

function row(f) {
  const status = h("span.muted.failure-note");
  const note = (text, bad = false) => { status.textContent = text; status.className = bad ? "error failure-note" : "muted failure-note"; };
  const btn = h("button.btn.small.failure-replay", { type: "button", "data-failure": f.id,
    title: f.replayable ? "open in the 3D viewer" : "simulate again from its seed and scenario, then open" }, "▶ Replay");
  btn.addEventListener("click", () => replay(f, btn, note));
  return h("tr.failure-row", { "data-failure": f.id },
    h("td", f.stage === "augment" ? "A_EP" : "rollout", f.iteration != null ? ` · it ${f.iteration}` : ""),
    h("td", f.object_id), h("td", `${f.env_id} / ${f.pose_id}`),
    h("td", h("span.tag", kindText(f.kind))),
    h("td.failure-reason", f.reason),
    h("td.mono", { title: `sim seed ${f.sim_seed}, scenario ${f.scenario_index}, try ${f.try_index}` }, `${f.sim_seed.slice(0, 8)}…`),
    h("td.num", fmtInt(f.steps)),
    h("td", btn, " ", status));
}

/** Fills `box` with the job's failures; pushes its chart onto `charts` (destroyed with the page). */
export async function failuresSection(box, job, charts) {
  let page;
  try {
    page = await get(`/jobs/${job.id}/failures?limit=200`);
  } catch (e) {
    message(box, e);
    return;
  }
  if (page.total === 0) {
    clear(box, h("h2", "Failures"), h("p.muted#failures-none", "No failed attempts: every A_EP attempt and rollout of this job succeeded."));
    return;
  }
  const objects = [...new Set(page.by_object.map((c) => c.object_id))];
  const kinds = [...new Set(page.by_object.map((c) => c.kind))];
  const series = kinds.map((k) => ({
    label: kindText(k),
    values: objects.map((o) => page.by_object.find((c) => c.object_id === o && c.kind === k)?.count ?? 0),
  }));
  const chart = h("div.chart#chart-failures");
  const byScenario = table(["object", "env / pose", "condition missed", { label: "failures", class: "num" }],
    page.by_scenario.map((c) => h("tr", h("td", c.object_id), h("td", `${c.env_id} / ${c.pose_id}`),
      h("td", kindText(c.kind)), h("td.num", fmtInt(c.count)))));
  const list = table(["stage", "object", "env / pose", "condition", "why it failed", "seed", { label: "steps", class: "num" }, ""],
    page.items.map(row));
  clear(box,
    h("h2", `Failures · ${fmtInt(page.total)}`),
    h("p.muted", "Every failed A_EP attempt and rollout with the success test's reason. Replay opens one in the 3D viewer; one the run did not keep is simulated again from its seed and scenario first."),
    h("h3", "Per object and condition"), chart,
    h("h3", "Per scenario"), h("div#failures-scenarios", byScenario),
    h("h3", page.total > page.items.length ? `Failed attempts (first ${page.items.length} of ${fmtInt(page.total)})` : "Failed attempts"),
    h("div#failures-list", list));
  charts.push(countChart(chart, { labels: objects, series }));
}
