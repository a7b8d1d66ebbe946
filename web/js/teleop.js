// Teleoperate: record a seed live. `POST /teleop/sessions` opens a session (a worker's live
// lane runs the simulator in real time), this page opens its WebSocket, draws the scene from the
// streamed frame poses (the 3D viewer's stage; no video) and sends one input sample per control
// period from the keyboard, a gamepad or WebXR hand tracking, behind one input abstraction
// (`sample(arms)` → one input per arm). Record resets the world and starts the episode; Save
// stores it as a seed (source teleop) whose replay check is queued. In a headset the scene is
// drawn in the immersive session and a pinch starts, then saves, the recording.

import { getToken, post } from "./api.js";
import { h, clear, badge, busy, message, TASKS } from "./ui.js";
import * as THREE from "three";
import { stage, setPoses } from "./viewer.js";

const SPEED = 0.1; // m/s, the palm at full key
const TURN = 0.8; // rad/s
const FINE = 0.25; // with Shift
const CLOSE_RATE = 1.0; // closure per second while C / V is held
const PERIOD_MS = 50; // one input sample per control period (20 Hz)
const RECONNECT_MS = 10_000;

const MARKERS = {
  grasp: ["approach", "grasp", "lift"],
  pour: ["approach", "grasp", "lift", "move", "pour"],
  lift: ["approach", "squeeze", "lift"],
  handover: ["approach", "grasp", "lift", "receive", "hold", "release"],
};

const KEYS = [
  ["W / S", "palm forward / back (x)"], ["A / D", "palm left / right (y)"], ["R / F", "palm up / down (z)"],
  ["Q / E", "turn (yaw)"], ["I / K", "tilt (pitch)"], ["J / L", "roll"],
  ["C / V", "close / open the hand (hold)"], ["Ctrl + wheel", "close / open the hand (mouse)"],
  ["drag, wheel", "orbit and zoom the view (mouse)"], ["Shift", "fine: a quarter of the speed"],
  ["Tab", "the other arm (two-arm tasks)"], ["M", "mirror: the other arm follows, mirrored in y"],
  ["Enter", "record (resets the world first)"],
];
const MAPPED = new Set(["KeyW", "KeyS", "KeyA", "KeyD", "KeyR", "KeyF", "KeyQ", "KeyE", "KeyI", "KeyK", "KeyJ", "KeyL",
  "KeyC", "KeyV", "Tab", "KeyM", "Enter"]);

/**
 * The keyboard as an input device: keys held now → per arm a rate command (world-frame palm
 * velocity and turn rate) and a closure that C / V move at CLOSE_RATE per sample period.
 */
class Keyboard {
  /** `live()`: whether a session is on (only then are the keys taken from the page). */
  constructor(onCommand, live) {
    this.name = "keyboard";
    this.live = live;
    this.down = new Set();
    this.active = 0;
    this.mirror = false;
    this.closure = [0, 0];
    this.onCommand = onCommand;
    this.onKey = (ev) => {
      if (!this.live() || (ev.target.closest && ev.target.closest("input,textarea,select"))) return;
      if (!MAPPED.has(ev.code) && !ev.code.startsWith("Shift")) return;
      if (MAPPED.has(ev.code)) ev.preventDefault();
      if (ev.type === "keydown") {
        if (!ev.repeat) {
          if (ev.code === "Tab") this.onCommand("arm");
          if (ev.code === "KeyM") this.onCommand("mirror");
          if (ev.code === "Enter") this.onCommand("record");
        }
        this.down.add(ev.code);
      } else this.down.delete(ev.code);
    };
    this.onBlur = () => this.down.clear();
    window.addEventListener("keydown", this.onKey);
    window.addEventListener("keyup", this.onKey);
    window.addEventListener("blur", this.onBlur);
  }

  touched() { return [...this.down].some((c) => MAPPED.has(c)); }

  /** Ctrl + mouse wheel: closure of the driven arm (a notch is 0.05). */
  wheel(ev) {
    if (!this.live()) return;
    ev.preventDefault();
    ev.stopPropagation();
    const a = this.active;
    this.closure[a] = Math.min(1, Math.max(0, this.closure[a] - Math.sign(ev.deltaY) * 0.05));
  }

  sample(armNames) {
    const nArms = armNames.length;
    const k = (a, b) => (this.down.has(a) ? 1 : 0) - (this.down.has(b) ? 1 : 0);
    const f = this.down.has("ShiftLeft") || this.down.has("ShiftRight") ? FINE : 1;
    const vel = [k("KeyW", "KeyS"), k("KeyA", "KeyD"), k("KeyR", "KeyF")].map((v) => v * SPEED * f);
    const ang = [k("KeyJ", "KeyL"), k("KeyI", "KeyK"), k("KeyQ", "KeyE")].map((v) => v * TURN * f);
    const dc = k("KeyC", "KeyV") * CLOSE_RATE * (PERIOD_MS / 1000);
    const arms = [];
    for (let a = 0; a < nArms; a++) {
      const mine = a === this.active;
      const follows = !mine && this.mirror;
      if (mine || follows) this.closure[a] = Math.min(1, Math.max(0, this.closure[a] + dc));
      const v = mine ? vel : follows ? [vel[0], -vel[1], vel[2]] : [0, 0, 0];
      const w = mine ? ang : follows ? [-ang[0], ang[1], -ang[2]] : [0, 0, 0];
      arms.push({ mode: "rate", vel: v, ang: w, closure: Number(this.closure[a].toFixed(3)) });
    }
    return arms;
  }

  dispose() {
    window.removeEventListener("keydown", this.onKey);
    window.removeEventListener("keyup", this.onKey);
    window.removeEventListener("blur", this.onBlur);
  }
}

/**
 * A gamepad (the standard mapping) as an input device: left stick x/y, right stick z and yaw,
 * the right trigger closes the hand; A records, shoulder buttons switch the arm.
 */
class Gamepad {
  constructor(onCommand) {
    this.name = "gamepad";
    this.onCommand = onCommand;
    this.active = 0;
    this.prev = [];
  }

  pad() {
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    return [...pads].find((p) => p && p.connected) || null;
  }

  touched() {
    const p = this.pad();
    return !!p && (p.axes.some((x) => Math.abs(x) > 0.15) || p.buttons.some((b) => b.pressed));
  }

  sample(armNames) {
    const nArms = armNames.length;
    const p = this.pad();
    if (!p) return null;
    const dz = (x) => (Math.abs(x) < 0.15 ? 0 : x);
    const pressed = p.buttons.map((b) => b.pressed);
    const edge = (i) => pressed[i] && !this.prev[i];
    if (edge(0)) this.onCommand("record");
    if (edge(4) || edge(5)) this.onCommand("arm");
    this.prev = pressed;
    const vel = [-dz(p.axes[1] || 0), -dz(p.axes[0] || 0), -dz(p.axes[3] || 0)].map((v) => v * SPEED);
    const ang = [0, 0, -dz(p.axes[2] || 0) * TURN];
    const closure = p.buttons[7] ? p.buttons[7].value : 0;
    return Array.from({ length: nArms }, (_, a) => (a === this.active
      ? { mode: "rate", vel, ang, closure }
      : { mode: "rate", vel: [0, 0, 0], ang: [0, 0, 0], closure: 0 }));
  }

  dispose() {}
}

// The 25 joints of a WebXR XRHand, in the order `dexfly.hand-tracking/1` and the worker use.
const JOINT_NAMES = ["wrist",
  "thumb-metacarpal", "thumb-phalanx-proximal", "thumb-phalanx-distal", "thumb-tip",
  "index-finger-metacarpal", "index-finger-phalanx-proximal", "index-finger-phalanx-intermediate", "index-finger-phalanx-distal", "index-finger-tip",
  "middle-finger-metacarpal", "middle-finger-phalanx-proximal", "middle-finger-phalanx-intermediate", "middle-finger-phalanx-distal", "middle-finger-tip",
  "ring-finger-metacarpal", "ring-finger-phalanx-proximal", "ring-finger-phalanx-intermediate", "ring-finger-phalanx-distal", "ring-finger-tip",
  "pinky-finger-metacarpal", "pinky-finger-phalanx-proximal", "pinky-finger-phalanx-intermediate", "pinky-finger-phalanx-distal", "pinky-finger-tip"];

/**
 * WebXR hand tracking as an input device: the newest frame's joints of each tracked hand (in
 * the session's reference space, WebXR axes), sent raw; the worker retargets the fingers and
 * anchors the wrist on the robot's start palm. An arm whose hand is not tracked stays put.
 */
class WebXRHands {
  constructor() {
    this.name = "webxr";
    this.latest = {};
    this.on = false;
  }

  touched() { return this.on && Object.keys(this.latest).length > 0; }

  /** Reads the hands of `frame` (an XRFrame) in `ref`. */
  read(frame, ref) {
    const latest = {};
    for (const src of frame.session.inputSources) {
      if (!src.hand) continue;
      const poses = JOINT_NAMES.map((n) => frame.getJointPose(src.hand.get(n), ref));
      if (poses.some((p) => !p)) continue;
      const w = poses[0].transform;
      const r = (v) => Number(v.toFixed(5));
      latest[src.handedness] = {
        mode: "hand",
        wrist: [w.position.x, w.position.y, w.position.z, w.orientation.x, w.orientation.y, w.orientation.z, w.orientation.w].map(r),
        joints: poses.map((p) => [p.transform.position.x, p.transform.position.y, p.transform.position.z].map(r)),
      };
    }
    this.latest = latest;
    this.seen = Object.keys(latest).join(",");
  }

  sample(arms) {
    if (!this.touched()) return null;
    return arms.map((a) => this.latest[a] || { mode: "rate", vel: [0, 0, 0], ang: [0, 0, 0], closure: 0 });
  }

  dispose() {}
}

function quantile(xs, q) {
  if (!xs.length) return null;
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.round((s.length - 1) * q)];
}

export async function render(main) {
  const task = h("select#teleop-task", { name: "task" }, TASKS.map((t) => h("option", { value: t }, t)));
  const object = h("input#teleop-object", { type: "text", placeholder: "the task's seed object" });
  const env = h("input#teleop-env", { type: "number", min: 0, max: 11, value: 0 });
  const pose = h("input#teleop-pose", { type: "number", min: 0, value: 0 });
  const start = h("button.btn#teleop-start", { type: "submit" }, "Start session");
  const msg = h("div#teleop-message", { hidden: true });
  const form = h("form.stack#teleop-form",
    h("div.row", h("label", "Task", task), h("label", "Object (optional)", object),
      h("label", "Environment", env), h("label", "Pose", pose)),
    h("p.hint", "A worker's live lane runs the simulator in real time while you drive the palm; Record restarts the episode from the scenario's start, Save stores it as a seed whose replay is checked."),
    msg, h("div.btns", start));

  const holder = h("div.viewer#teleop-view");
  const status = h("span#teleop-status", badge("no session", "warn"));
  const stepEl = h("span#teleop-step.mono", { dataset: { step: "0" } }, "step 0");
  const success = h("span#teleop-success");
  const subtask = h("span#teleop-subtask.hint");
  const latency = h("span#teleop-latency.hint");
  const source = h("span#teleop-source.hint");
  const armEl = h("span#teleop-arm.hint");
  const record = h("button.btn#teleop-record", { type: "button", disabled: true }, "● Record");
  const reset = h("button.btn.ghost#teleop-reset", { type: "button", disabled: true }, "↺ Reset");
  const save = h("button.btn#teleop-save", { type: "button", disabled: true }, "✓ Save as seed");
  const discard = h("button.btn.danger#teleop-discard", { type: "button", disabled: true }, "✕ Discard");
  const xrButton = h("button.btn.ghost#teleop-xr", { type: "button", disabled: true, title: "needs a WebXR browser with hand tracking (Quest Browser, Vision Pro Safari) over HTTPS or localhost" }, "Enter VR (hand tracking)");
  const markers = h("div.btns#teleop-markers");
  const sessionMsg = h("div#teleop-session-message", { hidden: true });
  const help = h("section.panel#teleop-help",
    h("h2", "Keys"),
    h("dl.kv", KEYS.map(([k, v]) => [h("dt.mono", k), h("dd", v)])),
    h("p.hint", "Gamepad: left stick moves in x/y, right stick up/down and turns, the right trigger closes the hand, A records, the shoulder buttons switch arms."),
    h("p.hint", "Markers name the subtask that starts now (A_EP edits each one in its own frame); without any, A_EP segments the seed from the simulator's signals."),
    h("p.hint", "With a headset (Quest Browser, Vision Pro Safari: the page must come over HTTPS, see dexfly-server --tls-cert, or localhost): Enter VR, then your hands drive the arms (the wrist is the palm target, the fingers are retargeted onto the robot hand); pinch once to record, again to save. Or record the hand tracking elsewhere and upload it on the Seeds page."));
  clear(main,
    h("div.page-head", h("div", h("h1", "Teleoperate"), h("span.sub", "record a seed live, with the keyboard or a gamepad"))),
    h("section.panel", h("h2", "New session"), form),
    h("div.grid.two",
      h("section.panel", holder,
        h("div.controls", status, stepEl, success, subtask, armEl, source, latency),
        h("div.controls", record, reset, markers, save, discard, xrButton),
        sessionMsg),
      help));

  let ws = null;
  let session = null;
  let hello = null;
  let view = null;
  let dirty = false;
  let raf = 0;
  let timer = 0;
  let seq = 0;
  let ended = false;
  let lastState = null;
  let goneAt = null;
  const sent = new Map();
  const lat = []; // input sample sent → its state drawn, ms
  const recv = []; // input sample sent → its state received, ms
  let awaiting = null; // [ack, arrival] of the newest state, measured when drawn
  const onCommand = (c) => {
    if (!hello) return;
    if (c === "record") send({ type: "record" });
    if (c === "save") send({ type: "stop", save: true });
    if (c === "arm" && hello.arms.length > 1) { keyboard.active = gamepad.active = 1 - keyboard.active; showArm(); }
    if (c === "mirror" && hello.arms.length > 1) { keyboard.mirror = !keyboard.mirror; showArm(); }
  };
  const keyboard = new Keyboard(onCommand, () => !!hello && !ended);
  const gamepad = new Gamepad(onCommand);
  const hands = new WebXRHands();
  const devices = [hands, gamepad, keyboard];
  let device = keyboard;

  const showArm = () => {
    if (!hello) return;
    armEl.textContent = hello.arms.length > 1
      ? `driving the ${hello.arms[keyboard.active]} arm${keyboard.mirror ? " (other mirrored)" : ""}` : "";
  };
  const say = (text, kind = "error") => message(sessionMsg, text, kind);
  const send = (m) => { if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(m)); };
  const setControls = (on) => {
    for (const b of [record, reset, save, discard]) b.disabled = !on;
    for (const b of markers.querySelectorAll("button")) b.disabled = !on;
  };

  const showState = (st) => {
    lastState = st;
    stepEl.dataset.step = String(st.step);
    stepEl.dataset.recording = String(st.recording);
    stepEl.textContent = `step ${st.step} / ${hello.horizon}${st.recording ? " · recording" : " · practice"}`;
    clear(success, st.success ? badge("✓ success", "ok") : badge("not solved", "warn"));
    success.dataset.success = String(st.success);
    success.dataset.held = String(st.held);
    subtask.textContent = st.subtasks.some((s) => s) ? `subtask: ${st.subtasks.map((s) => s || "–").join(" / ")}` : "";
    if (st.held) say(st.success ? "Solved: save the take as a seed, or discard it." : "The horizon is reached: save or discard.", st.success ? "ok" : "error");
    if (view) { setPoses(view.groups, st.poses); dirty = true; }
  };

  const onHello = (m) => {
    hello = m;
    if (!view) {
      view = stage(holder, { frames: m.frames, shapes: m.shapes, table: null }, "teleop-canvas", () => { dirty = true; },
        { antialias: false, maxPixelRatio: 1 });
      view.frameAll(m.state.poses);
      clear(markers, (MARKERS[m.task] || []).map((name) => h("button.btn.small.ghost", {
        type: "button", id: `teleop-marker-${name}`,
        onclick: () => send({ type: "marker", name }),
      }, `⚑ ${name}`)));
    }
    clear(status, badge("live", "ok"));
    message(msg, `Session #${m.session}: live (${m.task}, object ${m.object_id}, environment ${m.env_id}, pose ${m.pose_id}).`, "ok");
    holder.dataset.session = String(m.session);
    if (navigator.xr) {
      navigator.xr.isSessionSupported("immersive-vr").then((ok) => { xrButton.disabled = !ok || ended; }).catch(() => {});
    }
    setControls(true);
    showArm();
    showState(m.state);
  };

  const onMessage = (ev) => {
    const m = JSON.parse(ev.data);
    if (m.type === "hello") onHello(m);
    else if (m.type === "state") {
      const t0 = sent.get(m.ack);
      if (t0 != null) {
        recv.push(performance.now() - t0);
        if (recv.length > 400) recv.shift();
      }
      awaiting = [m.ack, performance.now()];
      showState(m);
    } else if (m.type === "ended") {
      ended = true;
      setControls(false);
      xrButton.disabled = true;
      clear(status, badge(m.reason, m.reason === "saved" ? "ok" : "warn"));
      message(sessionMsg, m.message, m.reason === "saved" ? "ok" : "error");
      if (m.seed_id != null) {
        sessionMsg.firstChild.append(" · ", h("a#teleop-seed-link", { href: `#/seeds/${m.seed_id}/view` }, `view seed #${m.seed_id} in 3D`),
          " · ", h("a", { href: "#/seeds" }, "all seeds"));
      }
      sessionMsg.dataset.reason = m.reason;
      if (m.seed_id != null) sessionMsg.dataset.seed = String(m.seed_id);
      start.disabled = false;
      ws.close();
    } else if (m.type === "status") {
      if (m.state === "ended") { ended = true; setControls(false); say(m.message); start.disabled = false; }
      else clear(status, badge(m.state.replaceAll("_", " "), m.state === "worker_attached" ? "running" : "warn"));
    } else if (m.type === "error") say(m.message);
  };

  const connect = () => {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    ws = new WebSocket(`${proto}//${location.host}/api/v1/teleop/sessions/${session}/ws?token=${encodeURIComponent(getToken())}`);
    ws.onmessage = onMessage;
    ws.onopen = () => { goneAt = null; };
    ws.onclose = () => {
      if (ended) return;
      // A dropped socket: the worker keeps the episode for 10 s.
      goneAt = goneAt ?? Date.now();
      if (Date.now() - goneAt > RECONNECT_MS) { say("The connection is gone for good: the session ended."); setControls(false); return; }
      clear(status, badge("reconnecting…", "warn"));
      setTimeout(connect, 500);
    };
  };

  // One input sample per control period from the device in use (a gamepad once it is touched).
  const tick = () => {
    if (!hello || ended) return;
    for (const d of devices) if (d !== device && d.touched()) device = d;
    const arms = device.sample(hello.arms) || keyboard.sample(hello.arms);
    seq += 1;
    sent.set(seq, performance.now());
    if (sent.size > 200) sent.delete(sent.keys().next().value);
    source.textContent = `input: ${device.name}`;
    send({ type: "input", seq, source: device.name, arms });
  };

  const draw = () => {
    raf = requestAnimationFrame(draw);
    if (view && dirty && !hands.on) {
      view.renderer.render(view.scene, view.camera);
      dirty = false;
      holder.dataset.rendered = String(Number(holder.dataset.rendered || 0) + 1);
      if (awaiting) {
        const t0 = sent.get(awaiting[0]);
        if (t0 != null) {
          lat.push(performance.now() - t0);
          if (lat.length > 400) lat.shift();
          const p50 = quantile(lat, 0.5);
          const p95 = quantile(lat, 0.95);
          latency.dataset.p50 = p50.toFixed(1);
          latency.dataset.p95 = p95.toFixed(1);
          latency.dataset.samples = String(lat.length);
          latency.dataset.recvP50 = quantile(recv, 0.5).toFixed(1);
          latency.dataset.recvP95 = quantile(recv, 0.95).toFixed(1);
          latency.title = `input → state received: p50 ${latency.dataset.recvP50} ms, p95 ${latency.dataset.recvP95} ms`;
          latency.textContent = `input → screen p50 ${p50.toFixed(0)} ms · p95 ${p95.toFixed(0)} ms`;
        }
        awaiting = null;
      }
    }
  };

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    if (!getToken()) { message(msg, "A live session needs an API token: paste one in the token box at the top right."); return; }
    const body = { task: task.value, env: Number(env.value), pose: Number(pose.value) };
    if (object.value.trim()) body.object = object.value.trim();
    let opened = false;
    await busy(start, msg, "Opening…", async () => {
      const s = await post("/teleop/sessions", body);
      session = s.id;
      holder.dataset.job = String(s.job.id);
      ended = false;
      opened = true;
      message(msg, `Session #${s.id} opened (job #${s.job.id}); waiting for the worker…`, "ok");
      clear(status, badge("connecting…", "running"));
      connect();
    });
    // One session at a time on this page, until it ends.
    if (opened) start.disabled = true;
  });
  // The immersive session: three's WebXR manager draws the scene in the headset (z-up turned
  // y-up, the robot's forward away from the operator); each XR frame's hands are read for the
  // next input sample; a pinch (select) records, the next one saves.
  xrButton.addEventListener("click", async () => {
    if (!view || hands.on) return;
    try {
      const session = await navigator.xr.requestSession("immersive-vr", { requiredFeatures: ["hand-tracking"], optionalFeatures: ["local-floor"] });
      const r = view.renderer;
      r.xr.enabled = true;
      // The floor at y = 0 where the headset offers it (the table at waist height); otherwise
      // `local` (the origin at the head) with the scene lowered by a standing eye height.
      const floor = !session.enabledFeatures || session.enabledFeatures.includes("local-floor");
      r.xr.setReferenceSpaceType(floor ? "local-floor" : "local");
      await r.xr.setSession(session);
      const q = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), Math.PI / 2)
        .multiply(new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(1, 0, 0), -Math.PI / 2));
      view.root.quaternion.copy(q);
      view.root.position.set(0, floor ? 0 : -1.5, 0);
      hands.on = true;
      device = hands;
      holder.dataset.xr = "on";
      session.addEventListener("select", () => onCommand(lastState && lastState.recording ? "save" : "record"));
      r.setAnimationLoop((t, frame) => {
        if (frame) hands.read(frame, r.xr.getReferenceSpace());
        r.render(view.scene, view.camera);
        holder.dataset.xrFrames = String(Number(holder.dataset.xrFrames || 0) + 1);
        holder.dataset.xrHands = hands.seen || "";
      });
      session.addEventListener("end", () => {
        r.setAnimationLoop(null);
        r.xr.enabled = false;
        view.root.quaternion.identity();
        view.root.position.set(0, 0, 0);
        hands.on = false;
        hands.latest = {};
        device = keyboard;
        holder.dataset.xr = "off";
        dirty = true;
      });
    } catch (e) {
      say(`Could not enter VR: ${e.message}`);
    }
  });
  // Ctrl + wheel over the view closes the hand; the capture phase keeps it from the orbit zoom.
  holder.addEventListener("wheel", (ev) => { if (ev.ctrlKey) keyboard.wheel(ev); }, { capture: true, passive: false });
  record.addEventListener("click", () => onCommand("record"));
  reset.addEventListener("click", () => send({ type: "reset" }));
  save.addEventListener("click", () => {
    if (!lastState || !lastState.recording) { say("Nothing is recorded yet: press Record first."); return; }
    send({ type: "stop", save: true });
  });
  discard.addEventListener("click", () => send({ type: "stop", save: false }));
  timer = setInterval(tick, PERIOD_MS);
  raf = requestAnimationFrame(draw);

  return () => {
    clearInterval(timer);
    cancelAnimationFrame(raf);
    ended = true;
    if (ws) ws.close();
    if (view && view.renderer.xr.getSession()) view.renderer.xr.getSession().end().catch(() => {});
    keyboard.dispose();
    gamepad.dispose();
    if (view) view.dispose();
  };
}
