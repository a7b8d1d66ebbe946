// Datasets: the list with O/E/P/config counts (tick two or more of one task to merge them), and
// one dataset with its trajectories filtered by object, environment, success and source (server
// side), with downloads and the 3D viewer, its contact sheet (the first and last camera frame of
// its first trajectories, rendered by the server), its lineage, and the derived datasets made of
// it: the filter as shown saved as a dataset, a split by scenario, a sample per scenario; delete.

import { get, imageUrl, post, request, url } from "./api.js";
import { archiveButtons } from "./exports.js";
import { h, clear, badge, busy, message, toast, fmtInt, fmtPct, fmtBytes, fmtAgo, table, statCard } from "./ui.js";

/** How a derived dataset was made, in words ("filter of #5: objects cube, mug; successful"). */
export function describeOperation(op) {
  if (!op) return null;
  const of = (op.parents || []).map((p) => `#${p}`).join(" + ");
  if (op.op === "filter") {
    const s = op.select || {};
    const parts = [];
    const list = (k, label) => { if (s[k]) parts.push(`${label} ${s[k].join(", ")}`); };
    if (s.task) parts.push(`task ${s.task}`);
    list("objects", "objects"); list("categories", "categories"); list("envs", "envs"); list("poses", "poses");
    list("iterations", "iterations"); list("sources", "sources");
    if (s.success != null) parts.push(s.success ? "successful" : "failed");
    if (s.min_length != null || s.max_length != null) parts.push(`length ${s.min_length ?? 0}–${s.max_length ?? "∞"}`);
    return `filter of ${of}: ${parts.join("; ")}`;
  }
  if (op.op === "merge") return `merge of ${of}`;
  if (op.op === "split") return `${op.part} part of a split of ${of} by scenario (validation ${Math.round(100 * (op.validation ?? 0.2))} %, seed ${op.seed ?? 0})`;
  if (op.op === "sample") return `sample of ${of}: ${op.per_scenario} per scenario (seed ${op.seed ?? 0})`;
  return `${op.op} of ${of}`;
}

export async function renderList(main) {
  const ds = await get("/datasets");
  const picked = new Set();
  const mergeBtn = h("button.btn#merge-datasets", { disabled: true }, "Merge selected");
  const msg = h("div#merge-msg", { hidden: true });
  const sync = () => {
    const tasks = new Set(ds.filter((d) => picked.has(d.id)).map((d) => d.task));
    mergeBtn.disabled = picked.size < 2 || tasks.size !== 1;
    mergeBtn.title = tasks.size > 1 ? "a merge is of one task" : "";
  };
  mergeBtn.addEventListener("click", () => busy(mergeBtn, msg, "Merging…", async () => {
    const made = await post("/datasets", { op: "merge", parents: [...picked].sort((a, b) => a - b) });
    toast(`merged into dataset #${made[0].id}`);
    location.hash = `#/datasets/${made[0].id}`;
  }));
  // Import: a robomimic HDF5 file or a tar of a LeRobot v3.0 folder, checked by the server at once.
  const importFile = h("input#import-file", { type: "file", accept: ".hdf5,.h5,.tar", "aria-label": "dataset file" });
  const importAs = h("select#import-as", h("option", { value: "dataset" }, "as a dataset"), h("option", { value: "seed" }, "episode as a seed"));
  const importEpisode = h("input#import-episode", { type: "number", min: 0, value: 0, style: { width: "5em" }, title: "episode (as a seed)" });
  const importBtn = h("button.btn#import-submit", { type: "button" }, "Import");
  importBtn.addEventListener("click", () => busy(importBtn, msg, "Checking…", async () => {
    const file = importFile.files[0];
    if (!file) throw new Error("Choose an .hdf5 file or a .tar of a LeRobot dataset folder first.");
    const q = importAs.value === "seed" ? `?as=seed&episode=${Number(importEpisode.value) || 0}` : "";
    const r = await post(`/imports${q}`, file, { headers: { "Content-Type": "application/octet-stream" } });
    toast(`${r.format} · ${r.task} · ${r.episodes} episodes checked; import job #${r.job.id} queued`);
    location.hash = `#/jobs/${r.job.id}`;
  }));
  clear(main,
    h("div.page-head", h("div", h("h1", "Datasets"), h("span.sub", `${ds.length} datasets`)),
      h("div.btns", h("span.hint", "Import LeRobot v3.0 (.tar) or robomimic (.hdf5):"), importFile, importAs, importEpisode, importBtn, mergeBtn)),
    msg,
    h("section.panel.flush", table(
      ["", "Dataset", "Task", "Source", "Job", { label: "O", class: "num" }, { label: "E", class: "num" }, { label: "P", class: "num" },
        { label: "Configs", class: "num" }, { label: "Gen. SR", class: "num" }, "Created", "Download"],
      ds.map((d) => h("tr.clickable", { on: { click: (ev) => { if (!ev.target.closest("a,button,input")) location.hash = `#/datasets/${d.id}`; } } },
        h("td", h("input.pick", { type: "checkbox", title: "select to merge", dataset: { datasetId: d.id },
          on: { change: (ev) => { if (ev.target.checked) picked.add(d.id); else picked.delete(d.id); sync(); } } })),
        h("td", h("a", { href: `#/datasets/${d.id}` }, `#${d.id}`)), h("td", d.task),
        h("td", { title: describeOperation(d.operation) || "" }, d.source),
        h("td", d.job_id != null ? h("a", { href: `#/jobs/${d.job_id}` }, `#${d.job_id}`) : "—"),
        h("td.num", fmtInt(d.objects)), h("td.num", fmtInt(d.envs)), h("td.num", fmtInt(d.poses)), h("td.num", fmtInt(d.configs)),
        h("td.num", d.attempts ? fmtPct(d.successes / d.attempts, 1) : "—"),
        h("td.muted", fmtAgo(d.created_at)), h("td", archiveButtons(d.id)))),
      { empty: "No datasets yet: an augment or flywheel job makes one, or import one above." })));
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

  // Derived datasets of this one, each opened when made.
  const deriveMsg = h("div#derive-msg", { hidden: true });
  const made = (list) => {
    toast(list.length > 1 ? `made datasets ${list.map((d) => `#${d.id}`).join(", ")}` : `made dataset #${list[0].id}`);
    location.hash = `#/datasets/${list[0].id}`;
  };
  const saveFilter = h("button.btn.small#save-filter", "Save as dataset");
  saveFilter.addEventListener("click", () => busy(saveFilter, deriveMsg, "Saving…", async () => {
    const select = {};
    if (fObject.value) select.objects = [fObject.value];
    if (fEnv.value) select.envs = [Number(fEnv.value)];
    if (fSuccess.value) select.success = fSuccess.value === "true";
    if (fSource.value) select.sources = [fSource.value];
    if (!Object.keys(select).length) throw new Error("choose a filter first: a copy of the dataset is not a filter");
    made(await post("/datasets", { op: "filter", parents: [ds.id], select }));
  }));
  const share = h("input#split-validation", { type: "number", min: "0.05", max: "0.95", step: "0.05", value: "0.2", style: { width: "5em" } });
  const seed = h("input#derive-seed", { type: "number", step: "1", value: "0", style: { width: "5em" } });
  const perScenario = h("input#sample-per-scenario", { type: "number", min: "1", step: "1", value: "1", style: { width: "5em" } });
  const splitBtn = h("button.btn.small#split-dataset", "Split by scenario");
  splitBtn.addEventListener("click", () => busy(splitBtn, deriveMsg, "Splitting…", async () =>
    made(await post("/datasets", { op: "split", parents: [ds.id], validation: Number(share.value), seed: Number(seed.value) }))));
  const sampleBtn = h("button.btn.small#sample-dataset", "Sample");
  sampleBtn.addEventListener("click", () => busy(sampleBtn, deriveMsg, "Sampling…", async () =>
    made(await post("/datasets", { op: "sample", parents: [ds.id], per_scenario: Number(perScenario.value), seed: Number(seed.value) }))));
  const deleteBtn = h("button.btn.small.danger#delete-dataset", "Delete dataset");
  deleteBtn.addEventListener("click", () => {
    const kids = ds.lineage?.children?.length ? ` Datasets derived from it (${ds.lineage.children.map((c) => `#${c}`).join(", ")}) keep the files they use.` : "";
    if (!confirm(`Delete dataset #${ds.id}, its exports and the trajectory files no other dataset uses?${kids}`)) return;
    busy(deleteBtn, deriveMsg, "Deleting…", async () => {
      const r = await request("DELETE", `/datasets/${ds.id}`);
      toast(`deleted dataset #${ds.id}: ${r.files_removed} files removed (${fmtBytes(r.bytes_freed)}), ${r.files_kept} kept for other datasets`);
      location.hash = "#/datasets";
    });
  });
  const lineage = ds.lineage || { parents: [], children: [] };
  const link = (id, exists = true) => exists
    ? h("a.lineage-link", { href: `#/datasets/${id}` }, `#${id}`)
    : h("span.lineage-link", `#${id} `, badge("deleted", "bad"));
  const lineageBox = (lineage.parents.length || lineage.children.length) ? h("section.panel#lineage", { style: { marginTop: "16px" } },
    h("div.panel-head", h("h2", "Lineage")),
    ds.operation ? h("p#lineage-op", describeOperation(ds.operation)) : null,
    lineage.parents.length ? h("div.row", h("span.k", "made from"), lineage.parents.map((p) => link(p.id, p.exists))) : null,
    lineage.children.length ? h("div.row", h("span.k", "derived from it"), lineage.children.map((c) => link(c))) : null) : null;

  clear(main,
    h("div.page-head",
      h("div", h("h1", `Dataset #${ds.id} · ${ds.task}`),
        h("span.sub", `${ds.source} · config ${ds.config_hash.slice(0, 12)} · `, ds.job_id != null ? h("a", { href: `#/jobs/${ds.job_id}` }, `job #${ds.job_id}`)
          : (ds.operation ? describeOperation(ds.operation) : "no job"))),
      archiveButtons(ds.id, { ids: true })),
    h("div.stats#dataset-stats",
      statCard("objects (O)", fmtInt(ds.objects)), statCard("environments (E)", fmtInt(ds.envs)), statCard("poses (P)", fmtInt(ds.poses)),
      statCard("configurations", fmtInt(ds.configs)), statCard("trajectories", fmtInt(ds.trajectories)),
      statCard("successful", fmtInt(ds.successful_trajectories)),
      statCard("generation SR", ds.attempts ? fmtPct(ds.successes / ds.attempts, 1) : "—"), statCard("size", fmtBytes(ds.total_bytes))),
    h("section.panel", { style: { marginTop: "16px" } },
      h("div.row", { style: { marginBottom: "12px" } }, h("label", "Object", fObject), h("label", "Environment", fEnv),
        h("label", "Success", fSuccess), h("label", "Source", fSource), shown, saveFilter),
      h("div.row#derive-row", h("label", "Validation share", share), splitBtn, h("label", "Per scenario", perScenario), sampleBtn,
        h("label", "Seed", seed), deleteBtn),
      deriveMsg),
    lineageBox,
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
