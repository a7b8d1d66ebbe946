// Small DOM helpers shared by the pages: element builder, formatting, badges, progress bars,
// toasts and error messages.

/** h("tag.class#id", {attrs, on: {click}}, ...children) */
export function h(spec, attrs, ...children) {
  if (attrs == null || typeof attrs !== "object" || attrs instanceof Node || Array.isArray(attrs)) {
    if (attrs !== undefined && attrs !== null) children.unshift(attrs);
    attrs = {};
  }
  const [, tag = "div", rest = ""] = spec.match(/^([a-z0-9]*)(.*)$/i);
  const el = document.createElement(tag || "div");
  for (const part of rest.match(/[.#][^.#]+/g) || []) {
    if (part[0] === ".") el.classList.add(part.slice(1));
    else el.id = part.slice(1);
  }
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "on") for (const [ev, fn] of Object.entries(v)) el.addEventListener(ev, fn);
    else if (k === "style" && typeof v === "object") Object.assign(el.style, v);
    else if (k === "dataset") Object.assign(el.dataset, v);
    else if (k in el && typeof v !== "string") el[k] = v;
    else el.setAttribute(k, v === true ? "" : v);
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const c of children.flat(Infinity)) {
    if (c === undefined || c === null || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
}

export function clear(el, ...children) {
  el.replaceChildren();
  append(el, children);
  return el;
}

export const fmtInt = (n) => (n == null ? "—" : Number(n).toLocaleString("en-US"));
export const fmtPct = (x, digits = 0) => (x == null ? "—" : `${(100 * x).toFixed(digits)}%`);
export function fmtPm(mean, std) {
  if (mean == null) return "—";
  return std == null ? fmtPct(mean, 1) : `${(100 * mean).toFixed(1)} ± ${(100 * std).toFixed(1)}%`;
}

export function fmtBytes(b) {
  if (b == null) return "—";
  const u = ["B", "KiB", "MiB", "GiB", "TiB"];
  let i = 0;
  let v = Number(b);
  while (v >= 1024 && i < u.length - 1) { v /= 1024; i++; }
  return `${v.toFixed(i === 0 ? 0 : 1)} ${u[i]}`;
}

export function fmtDuration(s) {
  if (s == null || !isFinite(s)) return "—";
  s = Math.max(0, Math.round(s));
  if (s < 60) return `${s}s`;
  if (s < 3600) return `${Math.floor(s / 60)}m ${String(s % 60).padStart(2, "0")}s`;
  return `${Math.floor(s / 3600)}h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")}m`;
}

export function fmtTime(ms) {
  if (ms == null) return "—";
  const d = new Date(ms);
  const today = new Date().toDateString() === d.toDateString();
  return today ? d.toLocaleTimeString([], { hour12: false }) : d.toLocaleString([], { hour12: false });
}

export function fmtAgo(ms) {
  if (ms == null) return "—";
  return fmtDuration((Date.now() - ms) / 1000) + " ago";
}

export function badge(text, cls = text) {
  return h(`span.badge.${String(cls).replace(/[^a-z_]/gi, "")}`, text);
}

/** Seconds left from the rate so far (null when it cannot be told yet). */
export function eta(job, now = Date.now()) {
  const { progress_done: done, progress_total: total, started_at: started } = job;
  if (job.status !== "running" || !started || !total || !done || done >= total) return null;
  return ((now - started) / 1000 / done) * (total - done);
}

export function progressBar(job) {
  const done = job.progress_done || 0;
  const total = job.progress_total || 0;
  const frac = total > 0 ? Math.min(1, done / total) : job.status === "succeeded" ? 1 : 0;
  const cls = job.status === "succeeded" ? ".done" : job.status === "failed" || job.status === "canceled" ? ".failed" : "";
  const indet = job.status === "running" && total === 0 ? ".indeterminate" : "";
  const bar = h(`div.progress${cls}${indet}`, { role: "progressbar", "aria-valuemin": 0, "aria-valuemax": total,
    "aria-valuenow": done, dataset: { done, total } }, h("span", { style: { width: `${(100 * frac).toFixed(1)}%` } }));
  const left = eta(job);
  let label = total > 0 ? `${done} / ${total}` : job.status === "running" ? "starting…" : "";
  if (total > 0) label += ` · ${Math.round(100 * frac)}%`;
  if (left != null) label += ` · ETA ${fmtDuration(left)}`;
  else if (job.status === "succeeded" && job.started_at && job.finished_at) label += ` · took ${fmtDuration((job.finished_at - job.started_at) / 1000)}`;
  return h("div.progress-wrap", bar, h("div.progress-label", label));
}

export function toast(text, kind = "") {
  const el = h(`div.toast${kind ? "." + kind : ""}`, text);
  document.getElementById("toasts").append(el);
  setTimeout(() => el.remove(), kind === "error" ? 9000 : 4000);
}

/** An inline message box for a form; `err` is an ApiError, an Error or a string. */
export function message(el, err, kind = "error") {
  if (!err) { el.replaceChildren(); el.hidden = true; return; }
  el.hidden = false;
  const text = typeof err === "string" ? err : err.message;
  const code = err && err.code ? h("code", err.code) : null;
  clear(el, h(`div.msg.${kind}`, code, code ? " " : null, text));
}

// Runs `send` with `button` disabled and saying `busyText` (its label comes back after); an
// error `send` throws is shown in `msg`.
export async function busy(button, msg, busyText, send) {
  const label = button.textContent;
  button.disabled = true;
  button.textContent = busyText;
  try {
    await send();
  } catch (e) {
    message(msg, e);
  } finally {
    button.disabled = false;
    button.textContent = label;
  }
}

export function statCard(k, v) {
  return h("div.stat", h("div.v", v), h("div.k", k));
}

export function table(headers, rows, { empty = "Nothing here yet." } = {}) {
  const thead = h("thead", h("tr", headers.map((x) => (typeof x === "string" ? h("th", x) : h("th", { class: x.class }, x.label)))));
  const tbody = h("tbody", rows);
  const t = h("table", thead, tbody);
  if (rows.length === 0) tbody.append(h("tr", h("td.empty", { colSpan: headers.length }, empty)));
  return t;
}

export const TASKS = ["grasp", "pour", "lift", "handover"];

/** A list page's refresh loop: `load()` fetches, `draw(list)` shows it, and it runs again every
 * `ms` while `pending(list)` holds (a replay or preparation still going); a failed fetch shows
 * `onError(e)`. `poll()` refreshes at once (after an upload); `stop()` ends it with the page. */
export function listPoller({ load, draw, pending, onError, ms = 1500 }) {
  let alive = true;
  let timer = null;
  const poll = async () => {
    clearTimeout(timer);
    try {
      const list = await load();
      if (!alive) return;
      draw(list);
      if (pending(list)) timer = setTimeout(poll, ms);
    } catch (e) {
      if (alive) onError(e);
    }
  };
  return { poll, stop: () => { alive = false; clearTimeout(timer); } };
}
