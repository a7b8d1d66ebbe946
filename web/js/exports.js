// Dataset downloads. The MCAP tar streams at once; a LeRobot or HDF5 export is built by an
// `export` job of the worker the first time it is asked for: the button asks (HEAD), and while
// the server answers 202 it follows that job (progress bar, link to the job) and starts the
// download when the job has succeeded. Later clicks download the kept export at once.

import { get, url } from "./api.js";
import { h, clear, progressBar } from "./ui.js";

const LABELS = { lerobot: "LeRobot", hdf5: "HDF5" };
const POLL_MS = 1000;

function download(href) {
  const a = h("a", { href, download: "" });
  document.body.append(a);
  a.click();
  a.remove();
}

/** Ask for the `format` export of dataset `id`, following its job in `status`. */
async function exportAndDownload(id, format, status, button) {
  const href = url(`/datasets/${id}/archive?format=${format}`);
  button.disabled = true;
  try {
    for (;;) {
      const resp = await fetch(href, { method: "HEAD" });
      if (resp.status === 200) {
        clear(status);
        download(href);
        return;
      }
      if (resp.status !== 202) {
        let text = `${LABELS[format]} export refused (${resp.status})`;
        const again = await fetch(href).catch(() => null);
        if (again && !again.ok) {
          try { const b = await again.json(); if (b.message) text += `: ${b.message}`; } catch { /* keep */ }
        }
        clear(status, h("div.msg.error", text));
        return;
      }
      const jobId = Number((resp.headers.get("Location") || "").split("/").pop());
      const job = await followJob(jobId, format, status);
      if (job.status !== "succeeded") {
        clear(status, h("div.msg.error", `${LABELS[format]} export `, h("a", { href: `#/jobs/${job.id}` }, `job #${job.id}`),
          ` ${job.status}${job.error ? `: ${job.error}` : ""}`));
        return;
      }
    }
  } finally {
    button.disabled = false;
  }
}

async function followJob(jobId, format, status) {
  for (;;) {
    const job = await get(`/jobs/${jobId}`);
    clear(status, h("div.export-progress", { dataset: { job: job.id, format } },
      h("span", `Building the ${LABELS[format]} export: `, h("a", { href: `#/jobs/${job.id}` }, `job #${job.id}`), ` ${job.status}`),
      progressBar(job)));
    if (["succeeded", "failed", "canceled"].includes(job.status)) return job;
    if (!status.isConnected) return job; // the page was left: stop polling
    await new Promise((r) => setTimeout(r, POLL_MS));
  }
}

/** The download buttons of dataset `id`: MCAP tar, LeRobot, HDF5, with a status line for
 * exports being built. `ids` gives the buttons ids (`dl-<format>`), for one dataset a page. */
export function archiveButtons(id, { ids = false, small = true } = {}) {
  const status = h("div.export-status");
  const cls = small ? ".small" : "";
  const exportButton = (format, title) => {
    const b = h(`button.btn${cls}.ghost${ids ? `#dl-${format}` : ""}`, { type: "button", title, dataset: { format } }, `⤓ ${LABELS[format]}`);
    b.addEventListener("click", () => exportAndDownload(id, format, status, b));
    return b;
  };
  return h("div.archive",
    h("div.btns",
      h(`a.btn${cls}${ids ? "#dl-mcap" : ""}`, { href: url(`/datasets/${id}/archive?format=mcap`), download: "" }, "⤓ MCAP (tar)"),
      exportButton("lerobot", "LeRobot v3 dataset (tar; built by an export job the first time)"),
      exportButton("hdf5", "robomimic-style HDF5 (tar; built by an export job the first time)")),
    status);
}
