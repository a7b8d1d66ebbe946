// The dashboard shell: hash routes → page modules, the token box, and the 401 banner. Every
// page is `render(main, params) → cleanup?`: the router calls the cleanup (closes SSE streams,
// stops timers, frees the WebGL context) before rendering the next page.

import { getToken, setToken } from "./api.js";
import { h, clear, toast } from "./ui.js";
import * as jobs from "./jobs.js";
import * as job from "./job.js";
import * as datasets from "./datasets.js";
import * as viewer from "./viewer.js";
import * as seeds from "./seeds.js";
import * as environments from "./environments.js";
import * as objects from "./objects.js";
import * as teleop from "./teleop.js";

const ROUTES = [
  [/^\/?$/, () => { location.replace("#/jobs"); return null; }],
  [/^\/jobs$/, (m) => jobs.render(m, {}), "jobs"],
  [/^\/jobs\/(\d+)$/, (m, [id]) => job.render(m, { id: Number(id) }), "jobs"],
  [/^\/datasets$/, (m) => datasets.renderList(m), "datasets"],
  [/^\/datasets\/(\d+)$/, (m, [id]) => datasets.renderOne(m, { id: Number(id) }), "datasets"],
  [/^\/trajectories\/(\d+)$/, (m, [id]) => viewer.render(m, { kind: "trajectory", id: Number(id) }), "datasets"],
  [/^\/failures\/(\d+)$/, (m, [id]) => viewer.render(m, { kind: "failure", id: Number(id) }), "jobs"],
  [/^\/seeds$/, (m) => seeds.render(m), "seeds"],
  [/^\/seeds\/(\d+)\/view$/, (m, [id]) => viewer.render(m, { kind: "seed", id: Number(id) }), "seeds"],
  [/^\/environments$/, (m) => environments.render(m), "environments"],
  [/^\/objects$/, (m) => objects.render(m), "objects"],
  [/^\/teleop$/, (m) => teleop.render(m), "teleop"],
];

let cleanup = null;

async function route() {
  const path = location.hash.replace(/^#/, "").split("?")[0];
  const main = document.getElementById("main");
  if (typeof cleanup === "function") {
    try { cleanup(); } catch (e) { console.warn("page cleanup", e); }
  }
  cleanup = null;
  banner(null);
  for (const [re, fn, nav] of ROUTES) {
    const m = path.match(re);
    if (!m) continue;
    for (const a of document.querySelectorAll("#nav a[data-route]")) a.classList.toggle("active", a.dataset.route === nav);
    clear(main);
    try {
      cleanup = await fn(main, m.slice(1));
    } catch (e) {
      clear(main, h("div.panel", h("div.msg.error", `Could not load this page: ${e.message}`)));
    }
    return;
  }
  clear(main, h("div.panel", h("h2", "Not found"), h("p", "No page at ", h("code", path), ". ", h("a", { href: "#/jobs" }, "Go to jobs"))));
}

function banner(text) {
  const b = document.getElementById("banner");
  b.hidden = !text;
  b.textContent = text || "";
}

function tokenUi() {
  const input = document.getElementById("token-input");
  const state = document.getElementById("token-state");
  const show = () => {
    const t = getToken();
    state.textContent = t ? "token saved" : "read-only";
    state.classList.toggle("on", !!t);
    state.title = t ? "Writes send this token" : "Uploads, new jobs and cancels need a token";
    input.value = "";
    input.placeholder = t ? `••••${t.slice(-4)}` : "API token (dfw_…)";
  };
  document.getElementById("token-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const t = input.value.trim();
    if (!t) { input.focus(); return; }
    setToken(t);
    toast("Token saved in this browser.", "ok");
  });
  document.getElementById("token-clear").addEventListener("click", () => { setToken(""); toast("Token cleared: read-only."); });
  window.addEventListener("token-changed", () => { show(); banner(null); });
  window.addEventListener("unauthorized", (ev) => {
    banner(ev.detail.message);
    input.focus();
  });
  show();
}

tokenUi();
window.addEventListener("hashchange", route);
route();
