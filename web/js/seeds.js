// Seeds: upload a demonstration (MCAP) for a task — the server validates it and says why when it
// refuses — or a hand-tracking recording that a worker retargets into one, and the list with
// each seed's replay result, 3D view and download.

import { get, post, url } from "./api.js";
import { h, clear, badge, busy, fmtInt, fmtBytes, fmtAgo, toast, message, table, listPoller, TASKS } from "./ui.js";

function replayCell(s) {
  if (s.replay_status === "pending") return badge("replaying…", "running");
  if (s.replay_status === "succeeded") {
    return s.replay_success
      ? [badge("replay ok", "ok"), h("span.hint", ` ${fmtInt(s.replay_steps)} steps`)]
      : badge("replay failed", "bad");
  }
  return badge(s.replay_status, s.replay_status);
}

export async function render(main) {
  const task = h("select#seed-task", { name: "task" }, TASKS.map((t) => h("option", { value: t }, t)));
  const file = h("input#seed-file", { type: "file", name: "file", accept: ".mcap,application/octet-stream", required: true });
  const submit = h("button.btn#seed-submit", { type: "submit" }, "Upload seed");
  const msg = h("div#seed-message", { hidden: true });
  const form = h("form.stack#seed-form",
    h("div.row", h("label", "Task", task), h("label", "Seed file (MCAP)", file)),
    h("p.hint", "Teleoperated demos or `dexfly seed --task T --out FILE.mcap`. The server checks the file and replays it in a worker."),
    msg, h("div.btns", submit));
  const listBox = h("div#seeds-table");
  const lister = listPoller({
    load: () => get("/seeds"),
    draw: (seeds) => clear(listBox, table(
      ["Seed", "Task", "Source", "Object", { label: "Env", class: "num" }, { label: "Pose", class: "num" }, { label: "Steps", class: "num" },
        "Recorded", "Replay", { label: "Size", class: "num" }, "Uploaded", ""],
      seeds.map((s) => h("tr", { dataset: { seedId: s.id, replay: s.replay_status, source: s.source } },
        h("td", `#${s.id}`), h("td", s.task), h("td", s.source === "teleop" ? badge("teleop", "ok") : h("span.muted", s.source)), h("td", s.object_id), h("td.num", s.env_id), h("td.num", s.pose_id), h("td.num", fmtInt(s.steps)),
        h("td", s.recorded_success ? badge("success", "ok") : badge("failed", "bad")),
        h("td", replayCell(s)), h("td.num", fmtBytes(s.size_bytes)), h("td.muted", fmtAgo(s.created_at)),
        h("td", h("div.btns",
          h("a.btn.small", { href: `#/seeds/${s.id}/view` }, "▶ View 3D"),
          h("a.btn.small.ghost", { href: `#/jobs?task=${s.task}&seed=${s.id}` }, "Augment…"),
          h("a.btn.small.ghost", { href: url(`/seeds/${s.id}/file`), download: `seed-${s.id}.mcap` }, "⤓"))))),
      { empty: "No seeds yet: upload one." })),
    pending: (seeds) => seeds.some((s) => s.replay_status === "pending"),
    onError: (e) => clear(listBox, h("div.msg.error", `Could not list seeds: ${e.message}`)),
  });

  // A hand-tracking recording: checked by the server, retargeted and simulated by a worker's
  // retarget_seed job; the seed appears in the list when the job ends.
  const htTask = h("select#ht-task", { name: "task" }, TASKS.map((t) => h("option", { value: t }, t)));
  const htFormat = h("select#ht-format", { name: "format" },
    h("option", { value: "dexfly" }, "dexfly.hand-tracking/1 (JSON)"),
    h("option", { value: "vuer" }, "Vuer HAND_MOVE log (JSON lines)"));
  const htFile = h("input#ht-file", { type: "file", name: "file", accept: ".json,.jsonl,application/json", required: true });
  const htObject = h("input#ht-object", { type: "text", name: "object", placeholder: "the task's seed object" });
  const htSubmit = h("button.btn#ht-submit", { type: "submit" }, "Retarget into a seed");
  const htMsg = h("div#ht-message", { hidden: true });
  const htForm = h("form.stack#ht-form",
    h("div.row", h("label", "Task", htTask), h("label", "Format", htFormat)),
    h("div.row", h("label", "Recording", htFile), h("label", "Object (optional)", htObject)),
    h("p.hint", "With a headset: a WebXR page that saves each frame's XRHand joints (25 per hand) and wrist pose in the dexfly.hand-tracking/1 format, or Open-TeleVision's Vuer log. Without one: `dexfly teleop fixture --task grasp --out rec.json` writes a synthetic recording to try. Fingers are retargeted onto the robot hand, the wrist becomes the palm target."),
    htMsg, h("div.btns", htSubmit));

  async function followRetarget(job) {
    for (;;) {
      const j = await get(`/jobs/${job.id}`);
      if (j.status === "succeeded") {
        const r = j.result || {};
        message(htMsg, `Seed #${r.seed_id} made from the recording: ${fmtInt(r.steps)} steps, ${r.success ? "success" : "failed its success test"}.`, r.success ? "ok" : "error");
        lister.poll();
        return;
      }
      if (j.status === "failed" || j.status === "canceled") {
        message(htMsg, `Job #${j.id} ${j.status}: ${j.error || ""}`);
        return;
      }
      await new Promise((res) => setTimeout(res, 1000));
    }
  }

  htForm.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    message(htMsg, null);
    const f = htFile.files[0];
    if (!f) { message(htMsg, "Choose a recording first."); return; }
    await busy(htSubmit, htMsg, "Uploading…", async () => {
      const q = new URLSearchParams({ task: htTask.value, format: htFormat.value });
      if (htObject.value.trim()) q.set("object", htObject.value.trim());
      const job = await post(`/seeds/hand-tracking?${q}`, f, { headers: { "Content-Type": "application/json" } });
      message(htMsg, `Recording stored; job #${job.id} retargets it…`, "ok");
      htForm.reset();
      await followRetarget(job);
    });
  });

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    message(msg, null);
    const f = file.files[0];
    if (!f) { message(msg, "Choose an MCAP file first."); return; }
    await busy(submit, msg, "Uploading…", async () => {
      const s = await post(`/seeds?task=${encodeURIComponent(task.value)}`, f, { headers: { "Content-Type": "application/octet-stream" } });
      message(msg, `Seed #${s.id} stored (${fmtInt(s.steps)} steps, object ${s.object_id}); its replay is queued.`, "ok");
      toast(`Seed #${s.id} uploaded.`, "ok");
      form.reset();
      task.value = s.task;
      lister.poll();
    });
  });

  clear(main,
    h("div.page-head", h("div", h("h1", "Seeds"), h("span.sub", "Demonstrations the flywheel starts from"))),
    h("div.grid.two", h("section.panel.flush", listBox),
      h("div.stack", h("section.panel", h("h2", "Upload a seed"), form),
        h("section.panel", h("h2", "Seed from hand tracking"), htForm))));
  await lister.poll();
  return lister.stop;
}
