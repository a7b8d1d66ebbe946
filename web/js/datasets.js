// Datasets: the list with O/E/P/config counts, and one dataset with its trajectories filtered by
// object, environment, success (server side) and source, with downloads and the 3D viewer, and
// its contact sheet: the first and last camera frame of its first trajectories, rendered by the
// server.

import { get, imageUrl, url } from "./api.js";
import { archiveButtons } from "./exports.js";
import { h, clear, badge, fmtInt, fmtPct, fmtBytes, fmtAgo, table, statCard } from "./ui.js";

export async function renderList(main) {
  const ds = await get("/datasets");
  clear(main,
    h("div.page-head", h("div", h("h1", "Datasets"), h("span.sub", `${ds.length} datasets`))),
    h("section.panel.flush", table(
      ["Dataset", "Task", "Source", "Job", { label: "O", class: "num" }, { label: "E", class: "num" }, { label: "P", class: "num" },
        { label: "Configs", class: "num" }, { label: "Gen. SR", class: "num" }, "Created", "Download"],
      ds.map((d) => h("tr.clickable", { on: { click: (ev) => { if (!ev.target.closest("a,button")) location.hash = `#/datasets/${d.id}`; } } },
        h("td", h("a", { href: `#/datasets/${d.id}` }, `#${d.id}`)), h("td", d.task), h("td", d.source),
        h("td", d.job_id != null ? h("a", { href: `#/jobs/${d.job_id}` }, `#${d.job_id}`) : "—"),
        h("td.num", fmtInt(d.objects)), h("td.num", fmtInt(d.envs)), h("td.num", fmtInt(d.poses)), h("td.num", fmtInt(d.configs)),
        h("td.num", d.attempts ? fmtPct(d.successes / d.attempts, 1) : "—"),
        h("td.muted", fmtAgo(d.created_at)), h("td", archiveButtons(d.id)))),
      { empty: "No datasets yet: an augment or flywheel job makes one." })));
}

/** Rows of the server's contact sheet (`SHEET_ROWS` in server/src/frames.rs), each 112 px and 2 apart. */
const SHEET_ROWS = 12;
const SHEET_ROW_PX = 112;
const SHEET_GAP_PX = 2;

/**
 * The contact sheet beside a label for each of its rows: the sheet shows the dataset's first
 * trajectories in the listing's order, so the same listing names them.
 */
function contactSheet(id, signal) {
  const img = h("img#contact-sheet", { alt: "contact sheet: first and last camera frame of each trajectory" });
  const labels = h("div.sheet-labels");
  const note = h("span.hint", "Loading…");
  const box = h("section.panel#contact-sheet-panel", { style: { marginTop: "16px" } },
    h("div.panel-head", h("h2", "Contact sheet"), note),
    h("div.sheet", img, labels));
  let objectUrl = null;
  (async () => {
    try {
      const [u, ts] = await Promise.all([
        imageUrl(`/datasets/${id}/contact-sheet`, { signal }),
        get(`/datasets/${id}/trajectories?limit=${SHEET_ROWS}`),
      ]);
      if (signal.aborted) { URL.revokeObjectURL(u); return; }
      objectUrl = u;
      img.src = u;
      note.textContent = `first and last frame of the first ${ts.length} trajectories, default camera; the strip is green for a success`;
      clear(labels, ts.map((t) => h("a.sheet-label", { href: `#/trajectories/${t.id}`, style: { height: `${SHEET_ROW_PX}px`, marginBottom: `${SHEET_GAP_PX}px` } },
        h("span.mono", `#${t.id}`), h("span", `${t.object_id} · env ${t.env_id} · pose ${t.pose_id}`),
        t.success ? badge("success", "ok") : badge("failed", "bad"))));
    } catch (e) {
      if (e.name === "AbortError") return;
      if (e.code === "empty_dataset") box.hidden = true;
      else note.textContent = `no contact sheet: ${e.message}`;
    }
  })();
  return { box, dispose: () => { if (objectUrl) URL.revokeObjectURL(objectUrl); } };
}

export async function renderOne(main, { id }) {
  const ds = await get(`/datasets/${id}`);
  const abort = new AbortController();
  const scen = ds.scenarios || [];
  const objects = [...new Set(scen.map((s) => s.object_id))].sort();
  const envs = [...new Set(scen.map((s) => s.env_id))].sort((a, b) => a - b);
  const sel = (name, label, opts) => h(`select#filter-${name}`, { name }, h("option", { value: "" }, label), opts.map((o) => h("option", { value: o }, String(o))));
  const fObject = sel("object", "any object", objects);
  const fEnv = sel("env", "any environment", envs);
  const fSuccess = h("select#filter-success", h("option", { value: "" }, "success or not"), h("option", { value: "true" }, "successful"), h("option", { value: "false" }, "failed"));
  const fSource = sel("source", "any source", ["seed", "teleop", "augmented", "rollout", "baseline"]);
  const listBox = h("div#trajectory-table");
  const shown = h("span.hint");

  const load = async () => {
    const q = new URLSearchParams();
    if (fObject.value) q.set("object", fObject.value);
    if (fEnv.value) q.set("env", fEnv.value);
    if (fSuccess.value) q.set("success", fSuccess.value);
    let ts = await get(`/datasets/${id}/trajectories?${q}`);
    // The API filters object/env/success; source is one value per dataset today, filtered here.
    if (fSource.value) ts = ts.filter((t) => t.source === fSource.value);
    shown.textContent = `${ts.length} shown`;
    clear(listBox, table(
      ["Trajectory", "Object", { label: "Env", class: "num" }, { label: "Pose", class: "num" }, "Source", { label: "Iter.", class: "num" },
        { label: "Steps", class: "num" }, "Success", { label: "Size", class: "num" }, ""],
      ts.map((t) => h("tr", { dataset: { trajectoryId: t.id } },
        h("td.mono", { title: t.name }, `#${t.id} ${t.name.slice(0, 10)}`), h("td", t.object_id), h("td.num", t.env_id), h("td.num", t.pose_id),
        h("td", t.source), h("td.num", t.iteration), h("td.num", fmtInt(t.length)),
        h("td", t.success ? badge("success", "ok") : badge("failed", "bad")), h("td.num", fmtBytes(t.size_bytes)),
        h("td", h("div.btns",
          h("a.btn.small", { href: `#/trajectories/${t.id}` }, "▶ View 3D"),
          h("a.btn.small.ghost.dl-traj", { href: url(`/trajectories/${t.id}/file`), download: `${t.name}.mcap` }, "⤓ .mcap"))))),
      { empty: "No trajectory matches these filters." }));
  };
  for (const f of [fObject, fEnv, fSuccess, fSource]) f.addEventListener("change", load);
  let sheet = null;

  clear(main,
    h("div.page-head",
      h("div", h("h1", `Dataset #${ds.id} · ${ds.task}`),
        h("span.sub", `${ds.source} · config ${ds.config_hash.slice(0, 12)} · `, ds.job_id != null ? h("a", { href: `#/jobs/${ds.job_id}` }, `job #${ds.job_id}`) : "no job")),
      archiveButtons(ds.id, { ids: true })),
    h("div.stats#dataset-stats",
      statCard("objects (O)", fmtInt(ds.objects)), statCard("environments (E)", fmtInt(ds.envs)), statCard("poses (P)", fmtInt(ds.poses)),
      statCard("configurations", fmtInt(ds.configs)), statCard("trajectories", fmtInt(ds.trajectories)),
      statCard("successful", fmtInt(ds.successful_trajectories)),
      statCard("generation SR", ds.attempts ? fmtPct(ds.successes / ds.attempts, 1) : "—"), statCard("size", fmtBytes(ds.total_bytes))),
    h("section.panel", { style: { marginTop: "16px" } },
      h("div.row", { style: { marginBottom: "12px" } }, h("label", "Object", fObject), h("label", "Environment", fEnv),
        h("label", "Success", fSuccess), h("label", "Source", fSource), shown)),
    h("section.panel.flush", { style: { marginTop: "16px" } }, listBox),
    ds.trajectories ? (sheet = contactSheet(id, abort.signal)).box : null,
    scen.length ? h("section.panel.flush", { style: { marginTop: "16px" } }, h("h2", "Scenarios"), table(
      [{ label: "#", class: "num" }, "Object", { label: "Env", class: "num" }, { label: "Pose", class: "num" },
        { label: "Attempts", class: "num" }, { label: "Successes", class: "num" }, { label: "SR", class: "num" }],
      scen.map((s) => h("tr", h("td.num", s.scenario_index), h("td", s.object_id), h("td.num", s.env_id), h("td.num", s.pose_id),
        h("td.num", s.attempts), h("td.num", s.successes), h("td.num", s.attempts ? fmtPct(s.successes / s.attempts) : "—"))))) : null);
  await load();
  return () => {
    abort.abort();
    sheet?.dispose();
  };
}
