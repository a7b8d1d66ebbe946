// Objects: the built-in catalog and your own, in one list; upload a mesh (OBJ, STL, PLY or GLB) with
// its mass, friction, category and tasks. The server checks it at once and says why when it
// refuses; a worker then decomposes it into convex hulls and drop-tests it on the table. Form
// defaults are attributes, so a reset after an upload restores them.

import { get, post, url } from "./api.js";
import { h, clear, badge, busy, fmtInt, fmtBytes, fmtAgo, toast, message, table, listPoller } from "./ui.js";

const CATEGORIES = ["irregular", "box", "can", "bottle", "cup", "ball", "produce"];
const OBJECT_TASKS = ["grasp", "lift", "handover"];

function statusCell(o) {
  if (o.status === "pending") return badge("preparing…", "running");
  if (o.status === "ready") return badge("ready", "ok");
  if (o.status === "rejected") return [badge("rejected", "bad"), h("div.hint", o.upload?.reason ?? "")];
  return badge(o.status, o.status);
}

const cm = (m) => (100 * m).toFixed(1);

export async function render(main) {
  const file = h("input#object-file", { type: "file", name: "file", accept: ".obj,.stl,.ply,.glb", required: true });
  const name = h("input#object-name", { name: "name", required: true, maxlength: 80, placeholder: "Lab mug" });
  const category = h("select#object-category", { name: "category" }, CATEGORIES.map((c) => h("option", { value: c }, c)));
  const units = h("select#object-units", { name: "units" }, ["m", "cm", "mm", "in"].map((u) => h("option", { value: u }, u)));
  const mass = h("input#object-mass", { name: "mass_kg", type: "number", min: 0.005, max: 5, step: 0.001, value: "0.2", required: true });
  const friction = h("input#object-friction", { name: "friction", type: "number", min: 0.05, max: 2, step: 0.05, value: "0.8" });
  const tasks = OBJECT_TASKS.map((t) => h("input", { type: "checkbox", name: "tasks", value: t, checked: t !== "handover" ? "" : null }));
  const submit = h("button.btn#object-submit", { type: "submit" }, "Upload object");
  const msg = h("div#object-message", { hidden: true });
  const form = h("form.stack#object-form",
    h("div.row", h("label", "Mesh (OBJ, STL, PLY, GLB)", file), h("label", "Units", units)),
    h("div.row", h("label", "Name", name), h("label", "Category", category)),
    h("div.row", h("label", "Mass (kg)", mass), h("label", "Friction", friction)),
    h("div", h("span.hint", "Tasks"), h("div.checks", OBJECT_TASKS.map((t, i) => h("label", tasks[i], t)))),
    h("p.hint", "Resting as it should stand on the table, 2–30 cm across. Pour needs the catalog's cups and bowls."),
    msg, h("div.btns", submit));
  const listBox = h("div#objects-table");
  const lister = listPoller({
    load: () => get("/objects"),
    draw: (objects) => {
      const uploaded = objects.filter((o) => o.source === "uploaded");
      const builtin = objects.filter((o) => o.source === "builtin");
      clear(listBox,
        h("h2", `Your objects (${uploaded.length})`),
        table(["Object", "Category", "Tasks", "Status", { label: "Size", class: "num" }, { label: "Hulls", class: "num" },
          { label: "Mass", class: "num" }, { label: "Triangles", class: "num" }, { label: "File", class: "num" }, "Uploaded", ""],
        uploaded.map((o) => h("tr", { dataset: { objectKey: o.key, status: o.status } },
          h("td", h("b", o.name), h("div.mono.small", o.key)), h("td", o.category), h("td", o.tasks.join(", ")),
          h("td", statusCell(o)),
          h("td.num", o.upload.extents_m.map(cm).join(" × ") + " cm"),
          h("td.num", o.upload.hull_count ?? "—"),
          h("td.num", o.mass_kg != null ? `${o.mass_kg.toFixed(3)} kg` : "—"),
          h("td.num", fmtInt(o.upload.triangles)), h("td.num", fmtBytes(o.upload.size_bytes)),
          h("td.muted", fmtAgo(o.upload.created_at)),
          h("td", h("div.btns",
            o.status === "ready"
              ? h("a.btn.small", { href: `#/jobs?kind=augment&task=${o.tasks[0]}&objects=${o.key}` }, "Augment…") : null,
            // A flywheel run that introduces it: T_O(1) begins with it, T_OEP draws from it.
            o.status === "ready"
              ? h("a.btn.small.ghost", { href: `#/jobs?kind=flywheel&task=${o.tasks[0]}&objects=${o.key}` }, "Flywheel…") : null,
            o.upload.prepare_job_id ? h("a.btn.small.ghost", { href: `#/jobs/${o.upload.prepare_job_id}` }, "Job") : null,
            h("a.btn.small.ghost", { href: url(`/objects/${o.key}/mesh`), download: `${o.key}.${o.upload.format}` }, "⤓"))))),
        { empty: "No uploads yet: add one with the form." }),
        h("h2", `Built-in catalog (${builtin.length})`),
        table(["Object", "Category", "Tasks", { label: "Size", class: "num" }],
          builtin.map((o) => h("tr", { dataset: { objectKey: o.key } },
            h("td", o.name, h("div.mono.small", o.key)), h("td", o.category), h("td", o.tasks.join(", ")),
            h("td.num", `${cm(o.size_m)} cm`)))));
    },
    pending: (objects) => objects.some((o) => o.source === "uploaded" && o.status === "pending"),
    onError: (e) => clear(listBox, h("div.msg.error", `Could not list objects: ${e.message}`)),
  });

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    message(msg, null);
    const f = file.files[0];
    if (!f) { message(msg, "Choose a mesh file first."); return; }
    const chosen = tasks.filter((t) => t.checked).map((t) => t.value);
    if (!chosen.length) { message(msg, "Choose at least one task."); return; }
    const q = new URLSearchParams({
      name: name.value.trim(), category: category.value, units: units.value,
      mass_kg: mass.value, friction: friction.value, tasks: chosen.join(","),
    });
    const body = new FormData();
    body.append("file", f, f.name);
    await busy(submit, msg, "Uploading…", async () => {
      const r = await post(`/objects?${q}`, body);
      const o = r.object;
      message(msg, `${o.name} stored as ${o.key} (${fmtInt(o.upload.triangles)} triangles); its preparation is queued.`, "ok");
      toast(`Object ${o.key} uploaded.`, "ok");
      form.reset();
      lister.poll();
    });
  });

  clear(main,
    h("div.page-head", h("div", h("h1", "Objects"), h("span.sub", "The catalog (O) the flywheel draws from, and your own meshes"))),
    h("div.grid.two", h("section.panel.flush", listBox), h("section.panel", h("h2", "Upload an object"), form)));
  await lister.poll();
  return lister.stop;
}
