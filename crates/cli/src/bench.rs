//! `dexfly bench`: wall-clock figures for BENCHMARKS.md. Single-threaded by construction (one
//! world at a time), so the numbers are per core.

use std::time::Instant;

use anyhow::{Context, Result};
use clap::ValueEnum;
use dexfly_core::Task;
use dexfly_sim::episode::replay;
use dexfly_sim::world::SimConfig;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum What {
    /// Physics and control steps per second, and seconds per successful seed replay, per task.
    Sim,
    /// Trajectory file read + decode speed.
    Dataset,
    /// Camera frames per second per core, per task scene (224², the task's default camera).
    Render,
    /// Uploaded-object preparation (decomposition time, hull count) on the fixtures, and
    /// physics steps/s with a decomposed mesh against a box of the same size.
    Objects,
    /// Hand retargeting solves per second, and a synthetic grasp recording (60 Hz) retargeted
    /// and run into a seed.
    Retarget,
    All,
}

pub fn bar(len: u64, msg: &'static str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    b.set_message(msg);
    b
}

/// A second simulator timed beside rapier on the same model (`dexfly bench sim --against`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Against {
    /// MuJoCo from its PyPI package, run as a subprocess of `$DEXFLY_PYTHON` (or `python3`).
    Mujoco,
}

pub fn run(what: What, against: Option<Against>, json: bool) -> Result<()> {
    let mut out = serde_json::Map::new();
    if against.is_some() && !matches!(what, What::Sim) {
        anyhow::bail!("--against compares simulators: use it with `dexfly bench sim`");
    }
    if let Some(Against::Mujoco) = against {
        out.insert("sim".into(), bench_against_mujoco(json)?);
    } else if matches!(what, What::Sim | What::All) {
        out.insert("sim".into(), bench_sim(json)?);
    }
    if matches!(what, What::Dataset | What::All) {
        out.insert("dataset".into(), bench_dataset(json)?);
    }
    if matches!(what, What::Render | What::All) {
        out.insert("render".into(), bench_render(json)?);
    }
    if matches!(what, What::Objects | What::All) {
        out.insert("objects".into(), bench_objects(json)?);
    }
    if matches!(what, What::Retarget | What::All) {
        out.insert("retarget".into(), bench_retarget(json)?);
    }
    if json {
        println!("{}", serde_json::Value::Object(out));
    }
    Ok(())
}

fn bench_sim(json: bool) -> Result<serde_json::Value> {
    let cat = Catalog::bundled()?;
    let cfg = SimConfig::default();
    let mut per_task = serde_json::Map::new();
    let b = bar(Task::ALL.len() as u64, "bench sim");
    for task in Task::ALL {
        let seed = dexfly_sim::seed::record_seed(&cat, task, 0, cfg)?;
        // Best of 3 replays: the figure is the machine's speed, not its noise.
        let mut best = f64::INFINITY;
        let mut rep = None;
        for _ in 0..3 {
            let t0 = Instant::now();
            let r = replay(&cat, &seed, cfg)?;
            best = best.min(t0.elapsed().as_secs_f64());
            rep = Some(r);
        }
        let r = rep.expect("three replays ran");
        let fig = json!({
            "success": r.success,
            "control_steps": r.steps,
            "physics_steps": r.physics_steps,
            "physics_steps_per_s": r.physics_steps as f64 / best,
            "control_steps_per_s": r.steps as f64 / best,
            "wall_s_per_successful_replay": if r.success { best } else { f64::NAN },
        });
        if !json {
            println!(
                "{:<9} physics {:>7.0} steps/s  control {:>6.1} steps/s  replay {:.2} s ({} steps, {})",
                task.as_str(),
                fig["physics_steps_per_s"].as_f64().unwrap_or(0.0),
                fig["control_steps_per_s"].as_f64().unwrap_or(0.0),
                best,
                r.steps,
                if r.success { "success" } else { "FAILED" }
            );
        }
        per_task.insert(task.as_str().into(), fig);
        b.inc(1);
    }
    b.finish_and_clear();
    Ok(serde_json::Value::Object(per_task))
}

/// The python that runs MuJoCo: `$DEXFLY_PYTHON` (scripts/setup.sh sets it), else `python3`.
fn python() -> String {
    std::env::var("DEXFLY_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Rapier and MuJoCo on the same model per task: the world of the task's seed scenario written
/// as MJCF (`dexfly_sim::mjcf`), both driven by the seed's joint targets per control step with
/// physics alone (no IK or task code on either side), same timestep; best of 3 timed passes on
/// each side after one untimed pass that counts contacts.
fn bench_against_mujoco(json: bool) -> Result<serde_json::Value> {
    let dir = std::env::temp_dir().join(format!("dexfly-bench-mujoco-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let res = against_mujoco_in(&dir, json);
    std::fs::remove_dir_all(&dir).ok();
    res
}

fn against_mujoco_in(dir: &std::path::Path, json: bool) -> Result<serde_json::Value> {
    use anyhow::Context;
    use dexfly_sim::mjcf;
    let cat = Catalog::bundled()?;
    let cfg = SimConfig::default();
    let py = python();
    let script = dir.join("mujoco_bench.py");
    std::fs::write(&script, include_str!("py/mujoco_bench.py"))?;
    let mut per_task = serde_json::Map::new();
    let b = bar(Task::ALL.len() as u64, "bench sim vs mujoco");
    for task in Task::ALL {
        let seed = dexfly_sim::seed::record_seed(&cat, task, 0, cfg)?;
        let trace = mjcf::target_trace(&cat, &seed, cfg)?;
        let fresh =
            || dexfly_sim::world::SimWorld::new(&cat, &seed.meta.scenario, seed.meta.sim_seed, cfg);
        let scene = mjcf::to_mjcf(&fresh()?)?;
        let xml = dir.join(format!("{}.xml", task.as_str()));
        std::fs::write(&xml, &scene.xml)?;
        // Rapier: one untimed pass (contacts, where the object ends), then the timed ones.
        let mut w = fresh()?;
        let mut contacts = 0;
        for c in &trace {
            mjcf::drive(&mut w, c)?;
            contacts += mjcf::contact_points(&w);
        }
        let object_z = w.object_pose(0).translation.z;
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let mut w = fresh()?;
            let t0 = Instant::now();
            for c in &trace {
                mjcf::drive(&mut w, c)?;
            }
            best = best.min(t0.elapsed().as_secs_f64());
        }
        let steps = trace.len() * cfg.physics_per_control();
        let job = dir.join(format!("{}.json", task.as_str()));
        std::fs::write(
            &job,
            serde_json::to_vec(&json!({
                "xml": xml,
                "ctrl": trace,
                "physics_per_control": cfg.physics_per_control(),
                "object_body": w.objects[0].name,
                "passes": 3,
            }))?,
        )?;
        let out = std::process::Command::new(&py)
            .arg(&script)
            .arg(&job)
            .output()
            .with_context(|| format!("running {py} for MuJoCo"))?;
        let mj: serde_json::Value = serde_json::from_slice(&out.stdout).with_context(|| {
            format!(
                "MuJoCo's bench printed no result (exit {}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            )
        })?;
        if let Some(e) = mj.get("error") {
            anyhow::bail!(
                "MuJoCo is not available: {} (install it with `{py} -m pip install mujoco`)",
                e.as_str().unwrap_or_default()
            );
        }
        let rapier_rate = steps as f64 / best;
        let mujoco_rate = mj["steps_per_s"].as_f64().unwrap_or(f64::NAN);
        let fig = json!({
            "physics_steps": steps,
            "timestep_s": 1.0 / cfg.physics_hz,
            "hinges": scene.hinges,
            "actuators": scene.actuators.len(),
            "free_bodies": scene.free_bodies,
            "geoms": scene.geoms,
            "rapier_steps_per_s": rapier_rate,
            "mujoco_steps_per_s": mujoco_rate,
            "ratio": rapier_rate / mujoco_rate,
            "rapier_contacts_per_control_step": contacts as f64 / trace.len().max(1) as f64,
            "mujoco_contacts_per_control_step": mj["contacts_per_control_step"],
            "rapier_object_final_z": object_z,
            "mujoco_object_final_z": mj["object_final_z"],
            "mujoco": mj,
        });
        if !json {
            println!(
                "{:<9} rapier {:>7.0} steps/s  mujoco {:>7.0} steps/s  ratio {:.2}  ({} hinges, {} geoms; contacts/step {:.1} vs {:.1})",
                task.as_str(),
                rapier_rate,
                mujoco_rate,
                rapier_rate / mujoco_rate,
                scene.hinges,
                scene.geoms,
                fig["rapier_contacts_per_control_step"]
                    .as_f64()
                    .unwrap_or(0.0),
                fig["mujoco_contacts_per_control_step"]
                    .as_f64()
                    .unwrap_or(0.0),
            );
        }
        per_task.insert(task.as_str().into(), fig);
        b.inc(1);
    }
    b.finish_and_clear();
    Ok(serde_json::Value::Object(per_task))
}

fn bench_dataset(json: bool) -> Result<serde_json::Value> {
    let cat = Catalog::bundled()?;
    let traj = dexfly_sim::seed::record_seed(&cat, Task::Grasp, 0, SimConfig::default())?;
    let dir = std::env::temp_dir().join(format!("dexfly-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("grasp.mcap");
    let t0 = Instant::now();
    let written = dexfly_dataset::write_trajectory(&path, &traj)?;
    let write_s = t0.elapsed().as_secs_f64();
    let bytes = std::fs::read(&path)?;
    let reps = 20;
    let t0 = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(dexfly_dataset::read_bytes(&bytes)?);
    }
    let read_s = t0.elapsed().as_secs_f64() / reps as f64;
    std::fs::remove_dir_all(&dir).ok();
    let mb = written.size_bytes as f64 / 1e6;
    let fig = json!({
        "file_bytes": written.size_bytes,
        "steps": traj.steps.len(),
        "write_s": write_s,
        "read_mb_per_s": mb / read_s,
        "read_steps_per_s": traj.steps.len() as f64 / read_s,
    });
    if !json {
        println!(
            "dataset: {} steps, {} bytes; read+decode {:.1} MB/s, {:.0} steps/s",
            traj.steps.len(),
            written.size_bytes,
            mb / read_s,
            traj.steps.len() as f64 / read_s
        );
    }
    Ok(fig)
}

use dexfly_sim::catalog::Catalog;

/// Frames/s on one thread for each task's seed scene, over every step of the seed (so the arm
/// moves through the image), best of 3 passes.
fn bench_render(json: bool) -> Result<serde_json::Value> {
    use dexfly_render::{CameraCatalog, RenderOptions, Scene, render};
    let cat = Catalog::bundled()?;
    let cams = CameraCatalog::bundled();
    let mut per_task = serde_json::Map::new();
    let b = bar(Task::ALL.len() as u64, "bench render");
    for task in Task::ALL {
        let seed = dexfly_sim::seed::record_seed(&cat, task, 0, SimConfig::default())?;
        let scene = Scene::new(&seed.meta.scene, &seed.meta.frame_names)?;
        let look = cat.env(seed.meta.scenario.env_id)?.look;
        let name = cams.names(task)[0];
        let size = cams.image_size;
        let cam = cams.camera(task, name, seed.meta.scenario.env_id, size)?;
        let opts = RenderOptions::default();
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t0 = Instant::now();
            for s in &seed.steps {
                std::hint::black_box(render(&scene, &s.frames, &look, &cam, &opts)?);
            }
            best = best.min(t0.elapsed().as_secs_f64());
        }
        let fps = seed.steps.len() as f64 / best;
        if !json {
            println!(
                "{:<9} camera {name:<6} {size}x{size}  {fps:>6.0} frames/s per core ({} triangles)",
                task.as_str(),
                scene.triangles()
            );
        }
        per_task.insert(
            task.as_str().into(),
            json!({"camera": name, "image_size": size, "frames": seed.steps.len(),
                   "triangles": scene.triangles(), "frames_per_s_per_core": fps}),
        );
        b.inc(1);
    }
    b.finish_and_clear();
    Ok(serde_json::Value::Object(per_task))
}

/// Each fixture prepared with the default and the smoke decomposition (best of 2), then the
/// grasp seed replayed (best of 3) on the decomposed mug and on a box of the mug's size.
fn bench_objects(json: bool) -> Result<serde_json::Value> {
    use dexfly_core::{Category, ObjectId};
    use dexfly_sim::catalog::{Geometry, Mass, ObjectProperties, ObjectSpec};
    use dexfly_sim::custom::{Decomposition, prepare};
    use dexfly_sim::episode::replay_in;
    let cat = Catalog::bundled()?;
    let cfg = SimConfig::default();
    let seed = dexfly_sim::seed::record_seed(&cat, Task::Grasp, 0, cfg)?;
    let props = ObjectProperties {
        name: "bench".into(),
        category: Category::Irregular,
        mass: Mass::Kg(0.2),
        friction: 0.9,
        restitution: 0.1,
        color: [0.8, 0.3, 0.2, 1.0],
        tasks: vec![Task::Grasp],
    };
    let fixtures = [
        ("mug", dexfly_mesh::fixtures::mug()),
        ("l_bracket", dexfly_mesh::fixtures::l_bracket()),
        ("torus", dexfly_mesh::fixtures::torus(0.05, 0.015, 32, 16)),
        // 51 200 triangles, like a scan: decimated to 20 000 before V-HACD, 2 000 to draw.
        (
            "fine_torus",
            dexfly_mesh::fixtures::torus(0.05, 0.015, 160, 160),
        ),
    ];
    let mut prep = serde_json::Map::new();
    let mut mug = None;
    let b = bar(2 * fixtures.len() as u64, "bench objects");
    for (name, mesh) in &fixtures {
        let mut per = serde_json::Map::new();
        for (dname, d) in [
            ("default", Decomposition::default()),
            ("smoke", Decomposition::smoke()),
        ] {
            let mut best = f64::INFINITY;
            let mut p = None;
            for _ in 0..2 {
                let t0 = Instant::now();
                let r = prepare(
                    &cat,
                    ObjectId::parse(&format!("bench_{name}"))?,
                    mesh,
                    &props,
                    &d,
                    &[],
                )?;
                best = best.min(t0.elapsed().as_secs_f64());
                p = Some(r);
            }
            let p = p.context("prepared")?;
            if !json {
                let t = p.triangles.context("triangle counts")?;
                println!(
                    "object {name} ({} triangles; {} decomposed, {} drawn), {dname} decomposition: {} hulls ({} points) in {best:.2} s, rests: {}",
                    mesh.triangles.len(),
                    t.decomposed,
                    t.drawn,
                    p.hull_count,
                    p.hull_points,
                    p.rest.rests
                );
            }
            per.insert(
                dname.into(),
                json!({"triangles": mesh.triangles.len(), "triangle_counts": p.triangles, "hulls": p.hull_count, "hull_points": p.hull_points, "prepare_s": best, "rests": p.rest.rests, "decomposition": p.decomposition}),
            );
            if *name == "mug" && dname == "default" {
                mug = Some(p.object.clone());
            }
            b.inc(1);
        }
        prep.insert((*name).into(), serde_json::Value::Object(per));
    }
    b.finish_and_clear();
    let mug = mug.context("the mug prepared")?;
    let e = mug.geometry.extents();
    let boxed = ObjectSpec::new(
        ObjectId::parse("bench_box")?,
        Geometry::Cuboid {
            half_extents: [e[0] / 2.0, e[1] / 2.0, e[2] / 2.0],
        },
        &props,
    )
    .map_err(anyhow::Error::msg)?;
    let with = cat.clone().with_objects([mug.clone(), boxed.clone()])?;
    let mut rates = serde_json::Map::new();
    for o in [&mug, &boxed] {
        let mut scenario = seed.meta.scenario.clone();
        scenario.object_id = o.id.clone();
        let mut best = f64::INFINITY;
        let (mut steps, mut success) = (0, false);
        for _ in 0..3 {
            let t0 = Instant::now();
            let r = replay_in(&with, &scenario, seed.meta.sim_seed, &seed, cfg)?;
            best = best.min(t0.elapsed().as_secs_f64());
            (steps, success) = (r.physics_steps, r.success);
        }
        let rate = steps as f64 / best;
        if !json {
            println!(
                "grasp seed on {}: {steps} physics steps, {rate:.0} steps/s (the seed {})",
                o.id,
                if success { "succeeds" } else { "fails" }
            );
        }
        rates.insert(
            o.id.to_string(),
            json!({"physics_steps": steps, "steps_per_s": rate, "seed_success": success}),
        );
    }
    Ok(json!({"prepare": prep, "physics": rates}))
}

/// Retargeting: solves/s of one hand stream over the grasp fixture's frames (warm-started, as
/// live), and the whole recording → seed path (retargeting + simulation) timed per task.
fn bench_retarget(json: bool) -> Result<serde_json::Value> {
    use dexfly_core::{EnvId, PoseId};
    use dexfly_sim::teleop::{config_hash, scripted_recording, seed_from_recording};
    use dexfly_teleop::{RetargetConfig, Retargeter};

    let cat = Catalog::bundled()?;
    let cfg = SimConfig::default();
    let mut out = serde_json::Map::new();
    for task in [Task::Grasp, Task::Lift] {
        let object = cat.seed_object(task).id.clone();
        let sc = dexfly_sim::tasks::scenario(&cat, task, &object, EnvId(0), PoseId(0))?;
        let rec = scripted_recording(&cat, &sc, 0, cfg, 60.0)?;
        let arm = task.robot().arms()[0];
        let hands: Vec<_> = rec
            .frames
            .iter()
            .filter_map(|f| f.hand(arm).copied())
            .collect();
        // Solves: every frame of the recording, five passes, best pass.
        let mut best = f64::INFINITY;
        let mut iterations = 0u32;
        for _ in 0..5 {
            let mut r = Retargeter::new(RetargetConfig::default(), arm);
            let t0 = Instant::now();
            iterations = hands.iter().map(|h| r.solve(h).iterations).sum();
            best = best.min(t0.elapsed().as_secs_f64());
        }
        let rc = RetargetConfig::default();
        let t0 = Instant::now();
        let seed = seed_from_recording(&cat, &sc, &rec, &rc, 0, cfg, config_hash("bench", &rc))?;
        let wall = t0.elapsed().as_secs_f64();
        let fig = json!({
            "frames": hands.len(),
            "solves_per_s": hands.len() as f64 / best,
            "us_per_solve": best * 1e6 / hands.len() as f64,
            "mean_iterations": f64::from(iterations) / hands.len() as f64,
            "seed_success": seed.trajectory.meta.success,
            "seed_steps": seed.trajectory.steps.len(),
            "mean_residual_mm": seed.stats.mean_residual_m * 1000.0,
            "recording_to_seed_s": wall,
        });
        if !json {
            println!(
                "{:<6} retarget {:>8.0} solves/s ({:.1} µs, {:.1} iterations)  recording -> seed {:.2} s ({} steps, {}, residual {:.1} mm)",
                task.as_str(),
                fig["solves_per_s"].as_f64().unwrap_or(0.0),
                fig["us_per_solve"].as_f64().unwrap_or(0.0),
                fig["mean_iterations"].as_f64().unwrap_or(0.0),
                wall,
                seed.trajectory.steps.len(),
                if seed.trajectory.meta.success {
                    "success"
                } else {
                    "FAILED"
                },
                seed.stats.mean_residual_m * 1000.0,
            );
        }
        out.insert(task.as_str().into(), fig);
    }
    Ok(serde_json::Value::Object(out))
}
