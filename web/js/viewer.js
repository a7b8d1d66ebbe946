// The trajectory viewer: a three.js replay of `/trajectories/{id}/replay` (or a seed's): the
// table, objects and the arm and hand links as the scene primitives the file carries, each
// attached to its frame and moved by the frame poses, interpolated between samples. Z is up.
// Beside it, the camera image of the current step as the server renders it
// (`/trajectories/{id}/frame`), one request at a time: while playing, the newest step wins.

import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { ConvexGeometry } from "three/addons/geometries/ConvexGeometry.js";
import { get, imageUrl, url } from "./api.js";
import { h, clear, badge, fmtInt } from "./ui.js";

// The browser test counts pixels that differ from this clear colour.
const BACKGROUND = 0xdfe5ee;
const SPEEDS = [0.25, 0.5, 1, 2, 4];

function geometryOf(shape) {
  switch (shape.type) {
    case "cuboid": {
      const [x, y, z] = shape.half_extents;
      return new THREE.BoxGeometry(2 * x, 2 * y, 2 * z);
    }
    case "sphere":
      return new THREE.SphereGeometry(shape.radius, 24, 16);
    case "cylinder":
      // three's cylinders run along y; the file's along z.
      return new THREE.CylinderGeometry(shape.radius, shape.radius, 2 * shape.half_height, 24).rotateX(Math.PI / 2);
    case "capsule":
      return new THREE.CapsuleGeometry(shape.radius, 2 * shape.half_height, 6, 16).rotateX(Math.PI / 2);
    case "convex_hull": {
      const pts = shape.points.map(([x, y, z]) => new THREE.Vector3(x, y, z));
      try {
        return new ConvexGeometry(pts);
      } catch {
        const box = new THREE.Box3().setFromPoints(pts);
        const s = box.getSize(new THREE.Vector3()).max(new THREE.Vector3(1e-3, 1e-3, 1e-3));
        return new THREE.BoxGeometry(s.x, s.y, s.z).translate(...box.getCenter(new THREE.Vector3()).toArray());
      }
    }
    case "mesh": {
      // An uploaded object's own surface (its collisions use the convex decomposition).
      const g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.Float32BufferAttribute(shape.vertices.flat(), 3));
      g.setIndex(shape.triangles.flat());
      g.computeVertexNormals();
      return g;
    }
    default:
      return null;
  }
}

function setPose(obj, p) {
  obj.position.set(p[0], p[1], p[2]);
  obj.quaternion.set(p[3], p[4], p[5], p[6]);
}

/** Builds the scene; returns the frame groups in `replay.frames` order. */
function buildScene(scene, replay) {
  const root = new THREE.Group();
  scene.add(root);
  const groups = replay.frames.map((name) => {
    const g = new THREE.Group();
    g.name = name;
    root.add(g);
    return g;
  });
  const byName = new Map(replay.frames.map((n, i) => [n, groups[i]]));
  for (const o of replay.shapes) {
    const geom = geometryOf(o.shape);
    if (!geom) continue;
    const [r, g, b, a] = o.color;
    const mat = new THREE.MeshStandardMaterial({
      color: new THREE.Color(r, g, b), roughness: 0.65, metalness: 0.05,
      transparent: a < 1, opacity: a, flatShading: o.shape.type === "convex_hull",
      // A file's winding may be either way round.
      side: o.shape.type === "mesh" ? THREE.DoubleSide : THREE.FrontSide,
    });
    const mesh = new THREE.Mesh(geom, mat);
    mesh.name = o.name;
    setPose(mesh, [...o.local.pos, ...o.local.quat]);
    (byName.get(o.frame) || root).add(mesh);
  }
  return { root, groups };
}

/**
 * The camera panel: a camera selector and the server-rendered image of the step asked for last.
 * At most one image request is in flight; a step asked for meanwhile replaces the one waiting.
 */
function cameraPanel(path, replay) {
  const n = replay.t.length;
  const img = h("img.camera#viewer-camera-image", { alt: "camera image", width: 224, height: 224 });
  const select = h("select#viewer-camera", { "aria-label": "camera" }, replay.cameras.map((c) => h("option", { value: c }, c)));
  const note = h("span.hint#viewer-camera-step");
  const abort = new AbortController();
  const canRender = n > 0 && replay.poses.length > 0 && replay.cameras.length > 0;
  let wanted = null;
  let shown = null;
  let busy = false;
  let objectUrl = null;

  const pump = async () => {
    if (busy || wanted == null || wanted.key === shown || abort.signal.aborted) return;
    const { key, camera, step } = wanted;
    busy = true;
    try {
      const u = await imageUrl(`${path}/frame?camera=${encodeURIComponent(camera)}&step=${step}`, { signal: abort.signal });
      if (abort.signal.aborted) { URL.revokeObjectURL(u); return; }
      img.src = u;
      if (objectUrl) URL.revokeObjectURL(objectUrl);
      objectUrl = u;
      img.dataset.camera = camera;
      img.dataset.step = String(step);
      note.textContent = `${camera} · step ${step}`;
    } catch (e) {
      if (e.name === "AbortError") return;
      note.textContent = `no image: ${e.message}`;
    } finally {
      shown = key;
      busy = false;
    }
    pump();
  };

  /** Asks for the image of sample `i` (the last sample is the last step). */
  const show = (i) => {
    if (!canRender) return;
    const step = i >= n - 1 ? replay.steps - 1 : i * replay.stride;
    wanted = { key: `${select.value}/${step}`, camera: select.value, step };
    pump();
  };

  const panel = h("section.panel#viewer-camera-panel",
    h("div.panel-head", h("h2", "Camera"), canRender ? select : null),
    canRender ? [h("div.camera-box", img), note]
      : h("div.msg.error", replay.cameras.length ? "This file recorded no frame poses: there is nothing to render." : "No camera is defined for this task."));
  const dispose = () => {
    abort.abort();
    if (objectUrl) URL.revokeObjectURL(objectUrl);
  };
  return { panel, select, show, dispose };
}

function lerpPoses(groups, a, b, f) {
  const qa = new THREE.Quaternion();
  const qb = new THREE.Quaternion();
  for (let k = 0; k < groups.length; k++) {
    const pa = a[k];
    const pb = b[k];
    groups[k].position.set(pa[0] + (pb[0] - pa[0]) * f, pa[1] + (pb[1] - pa[1]) * f, pa[2] + (pb[2] - pa[2]) * f);
    qa.set(pa[3], pa[4], pa[5], pa[6]);
    qb.set(pb[3], pb[4], pb[5], pb[6]);
    groups[k].quaternion.slerpQuaternions(qa, qb, f);
  }
}

/**
 * A three.js stage in `holder` for a scene description (`frames`, `shapes`, `table`: a replay's
 * or a live session's hello): renderer, lights, a z-up camera with orbit controls, the grid, and
 * the frame groups. `onChange` runs when the view needs a redraw (resize, orbit). The teleop
 * page draws its live session with the same stage, without antialiasing at pixel ratio 1 (a
 * frame every control step must stay cheap where WebGL runs on the CPU).
 */
export function stage(holder, model, canvasId, onChange, { antialias = true, maxPixelRatio = 2 } = {}) {
  const renderer = new THREE.WebGLRenderer({ antialias, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(maxPixelRatio, window.devicePixelRatio || 1));
  renderer.setClearColor(BACKGROUND);
  holder.append(renderer.domElement);
  renderer.domElement.id = canvasId;
  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(1.5, -1.0, 3.0);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 50);
  camera.up.set(0, 0, 1);
  const { root, groups } = buildScene(scene, model);
  const grid = new THREE.GridHelper(4, 40, 0x9aa6b8, 0xc2cad6);
  grid.rotation.x = Math.PI / 2;
  grid.position.z = model.table ? model.table.center[2] - model.table.size[2] / 2 - 0.7 : 0;
  scene.add(grid);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.addEventListener("change", onChange);
  /** Poses the groups (`poses`: per frame `[x, y, z, qx, qy, qz, qw]`) and frames the camera. */
  const frameAll = (poses) => {
    if (poses) setPoses(groups, poses);
    // Frame the robot and the objects (the moving frames); the table alone when nothing moves.
    const box = new THREE.Box3();
    for (const g of groups) box.expandByObject(g);
    if (box.isEmpty()) box.setFromObject(root);
    const c = box.isEmpty() ? new THREE.Vector3(0.5, 0, 0.3) : box.getCenter(new THREE.Vector3());
    const r = box.isEmpty() ? 1 : Math.max(0.35, box.getSize(new THREE.Vector3()).length() * 0.62);
    camera.position.set(c.x + 0.9 * r, c.y - 1.6 * r, c.z + 0.9 * r);
    controls.target.copy(c);
    controls.update();
  };
  const resize = () => {
    const w = holder.clientWidth || 640;
    const hh = holder.clientHeight || 480;
    renderer.setSize(w, hh, false);
    camera.aspect = w / hh;
    camera.updateProjectionMatrix();
    onChange();
  };
  const ro = new ResizeObserver(resize);
  ro.observe(holder);
  resize();
  const dispose = () => {
    ro.disconnect();
    controls.dispose();
    scene.traverse((o) => { o.geometry?.dispose(); o.material?.dispose(); });
    renderer.dispose();
  };
  return { renderer, scene, camera, controls, root, groups, frameAll, dispose };
}

/** Sets each frame group to its pose (`[x, y, z, qx, qy, qz, qw]`). */
export function setPoses(groups, poses) {
  for (let k = 0; k < groups.length && k < poses.length; k++) setPose(groups[k], poses[k]);
}

export async function render(main, { kind, id }) {
  const path = kind === "seed" ? `/seeds/${id}` : kind === "failure" ? `/failures/${id}` : `/trajectories/${id}`;
  const [replay, record] = await Promise.all([get(`${path}/replay`), get(path)]);
  const n = replay.t.length;
  const duration = n ? replay.t[n - 1] : 0;

  // --- layout
  const holder = h("div.viewer#viewer");
  const status = h("span#viewer-success");
  const play = h("button.btn#viewer-play", { type: "button" }, "▶ Play");
  const slider = h("input#viewer-scrub", { type: "range", min: 0, max: Math.max(0, n - 1), step: "any", value: 0, "aria-label": "time" });
  const scrub = h("div.scrub", slider);
  const clock = h("span.time#viewer-time");
  const speed = h("select#viewer-speed", SPEEDS.map((s) => h("option", { value: s, selected: s === 1 }, `${s}×`)));
  const loop = h("input", { type: "checkbox", checked: true });
  const title = kind === "seed" ? `Seed #${id}` : kind === "failure" ? `Failed attempt #${id}` : `Trajectory #${id}`;
  const cam = cameraPanel(path, replay);
  const back = kind === "seed" ? h("a.btn.ghost", { href: "#/seeds" }, "← Seeds")
    : kind === "failure" ? h("a.btn.ghost", { href: `#/jobs/${record.job_id}` }, `← Job #${record.job_id}`)
      : h("a.btn.ghost", { href: `#/datasets/${record.dataset_id}` }, `← Dataset #${record.dataset_id}`);
  const file = kind === "failure" ? null
    : h("a.btn.ghost#viewer-download", { href: url(`${path}/file`), download: `${record.name || "seed-" + id}.mcap` }, "⤓ .mcap");
  const why = kind === "failure"
    ? h("div.msg.error#viewer-failure", { style: { marginTop: "12px" } }, h("strong", "Why it failed: "), record.reason,
      h("div.muted", `${record.stage === "augment" ? "A_EP attempt" : "rollout"} · scenario ${record.scenario_index}, try ${record.try_index} · sim seed ${record.sim_seed} · source ${record.source}`))
    : null;
  clear(main,
    h("div.page-head",
      h("div", h("h1", `${title} · ${replay.task}`, " ", replay.success ? badge("success", "ok") : badge("failed", "bad")),
        h("span.sub", `${replay.source} · object ${replay.object_id} · ${replay.robot}`)),
      h("div.btns", back, file)),
    h("div.grid.two",
      h("section.panel", holder,
        h("div.controls", play, scrub, clock),
        h("div.controls", h("label", "Speed", speed), h("div.checks", h("label", loop, "loop")), status,
          h("span.hint", { style: { marginLeft: "auto" } }, "drag to orbit · scroll to zoom · space to play/pause"))),
      h("div.stack", cam.panel, h("section.panel",
        h("h2", "Trajectory"),
        h("dl.kv",
          h("dt", "task"), h("dd", replay.task), h("dt", "robot"), h("dd", replay.robot),
          h("dt", "object"), h("dd", replay.object_id), h("dt", "source"), h("dd", replay.source),
          record.env_id != null ? [h("dt", "env / pose"), h("dd", h("a", { href: "#/environments", title: "the environments" }, record.env_id), ` / ${record.pose_id}`)] : null,
          record.iteration != null ? [h("dt", "iteration"), h("dd", record.iteration)] : null,
          h("dt", "steps"), h("dd", `${fmtInt(replay.steps)} (${n} samples, every ${replay.stride})`),
          h("dt", "duration"), h("dd", `${duration.toFixed(2)} s at ${replay.fps.toFixed(1)} samples/s`),
          h("dt", "frames"), h("dd", `${replay.frames.length} moving, ${replay.shapes.length} shapes`),
          h("dt", "success"), h("dd", replay.success_sample != null ? `from t = ${replay.t[replay.success_sample].toFixed(2)} s` : "never"),
          record.sha256 ? [h("dt", "sha256"), h("dd.mono", record.sha256.slice(0, 16) + "…")] : null),
        why,
        replay.poses.length === 0 ? h("div.msg.error", { style: { marginTop: "12px" } }, "This file recorded no frame poses: the scene is static.") : null))));

  if (replay.success_sample != null && n > 1) {
    scrub.append(h("span.mark", { title: "success", style: { left: `calc(${(100 * replay.success_sample) / (n - 1)}% )` } }));
  }

  let playhead = 0; // fractional sample index
  let playing = false;
  let last = null;
  let raf = 0;
  let dirty = true;

  // --- three.js
  const view = stage(holder, replay, "viewer-canvas", () => { dirty = true; });
  const { renderer, scene, camera, groups } = view;

  // A ring around the object appears once the task counts as solved.
  const objGroup = groups.find((g) => g.name === replay.object_id) || groups.find((g) => /object|obj/.test(g.name));
  const ring = new THREE.Mesh(new THREE.TorusGeometry(0.09, 0.006, 8, 48), new THREE.MeshBasicMaterial({ color: 0x1f9d55 }));
  ring.visible = false;
  scene.add(ring);
  const frameAll = () => view.frameAll(replay.poses[0]);

  const apply = () => {
    if (n && replay.poses.length) {
      const i = Math.min(n - 1, Math.floor(playhead));
      const j = Math.min(n - 1, i + 1);
      lerpPoses(groups, replay.poses[i], replay.poses[j], playhead - i);
    }
    const i = Math.min(n - 1, Math.round(playhead));
    const solved = replay.success_sample != null && i >= replay.success_sample;
    if (objGroup) {
      ring.visible = solved;
      ring.position.copy(objGroup.position);
    }
    const t = n ? replay.t[i] : 0;
    clock.textContent = `${t.toFixed(2)} / ${duration.toFixed(2)} s · step ${i * replay.stride}`;
    clear(status, solved ? badge("✓ success", "ok") : replay.success_sample != null ? badge("not yet solved") : badge("never solved", "bad"));
    if (Number(slider.value) !== playhead) slider.value = playhead;
    cam.show(i);
    dirty = true;
  };

  // Episode seconds per sample, for real-time playback at 1×.
  const dtSample = n > 1 ? duration / (n - 1) : 1;
  const tick = (now) => {
    raf = requestAnimationFrame(tick);
    if (playing && last != null && n > 1) {
      playhead += ((now - last) / 1000) * Number(speed.value) / dtSample;
      if (playhead >= n - 1) {
        if (loop.checked) playhead = 0;
        else { playhead = n - 1; setPlaying(false); }
      }
      apply();
    }
    last = now;
    if (dirty) {
      renderer.render(scene, camera);
      dirty = false;
      holder.dataset.rendered = String(Number(holder.dataset.rendered || 0) + 1);
    }
  };
  const setPlaying = (p) => {
    playing = p;
    play.textContent = p ? "❚❚ Pause" : "▶ Play";
    holder.dataset.playing = String(p);
  };
  play.addEventListener("click", () => {
    if (!playing && playhead >= n - 1) playhead = 0;
    setPlaying(!playing);
  });
  slider.addEventListener("input", () => { playhead = Number(slider.value); apply(); });
  cam.select.addEventListener("change", apply);
  const onKey = (ev) => {
    if (ev.code === "Space" && !ev.target.closest("input,textarea,select,button")) {
      ev.preventDefault();
      play.click();
    }
  };
  window.addEventListener("keydown", onKey);

  frameAll();
  apply();
  raf = requestAnimationFrame(tick);

  return () => {
    cancelAnimationFrame(raf);
    cam.dispose();
    window.removeEventListener("keydown", onKey);
    view.dispose();
  };
}
