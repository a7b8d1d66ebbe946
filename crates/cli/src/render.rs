//! `dexfly render`: one camera frame of a recorded trajectory, rendered from the scene and frame
//! poses the file carries, in the look of the trajectory's environment — or, with an `.mcap`
//! output, the whole trajectory again with every step's camera frames embedded (Foxglove
//! `CompressedImage` PNG + `RawImage` depth + `CameraCalibration` per camera).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use dexfly_core::{Pose, Trajectory};
use dexfly_dataset::CameraStream;
use dexfly_render::{CameraCatalog, Looks, RenderOptions, Scene, TrajectoryView, render};
use serde_json::json;

#[derive(Parser, Debug)]
pub struct Args {
    /// A trajectory or seed file (MCAP).
    #[arg(long)]
    trajectory: PathBuf,
    /// Camera name (`front`, `top`, `wrist`, …; the task's first default camera if left out).
    #[arg(long, conflicts_with = "cameras")]
    camera: Option<String>,
    /// With an `.mcap` output: the cameras to embed (default: the task's default cameras).
    #[arg(long, value_delimiter = ',')]
    cameras: Vec<String>,
    /// With an `.mcap` output: leave the depth channels out.
    #[arg(long)]
    no_depth: bool,
    /// Control step (0-based).
    #[arg(long, default_value_t = 0)]
    step: usize,
    /// Image width and height in pixels.
    #[arg(long, default_value_t = 224)]
    image_size: u32,
    /// Render another environment's look instead of the recorded one.
    #[arg(long)]
    env: Option<u32>,
    /// Samples per pixel side (1 = no anti-aliasing).
    #[arg(long, default_value_t = 1)]
    antialias: u32,
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// The RGB image (PNG), or an `.mcap` file: the trajectory with camera frames embedded.
    #[arg(long)]
    out: PathBuf,
    /// Also write depth as a 16-bit PNG in millimetres (0 = nothing hit).
    #[arg(long)]
    depth_out: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Result<()> {
    let traj = dexfly_dataset::read_trajectory(&a.trajectory)
        .with_context(|| format!("reading {}", a.trajectory.display()))?;
    if a.out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
    {
        return embed(&a, &traj);
    }
    if !a.cameras.is_empty() || a.no_depth {
        bail!("--cameras and --no-depth go with an .mcap --out (frames embedded in a trajectory)");
    }
    let meta = &traj.meta;
    let Some(step) = traj.steps.get(a.step) else {
        bail!(
            "step {} is past the trajectory's last step {}",
            a.step,
            traj.steps.len().saturating_sub(1)
        );
    };
    if step.frames.is_empty() {
        bail!(
            "{} recorded no frame poses: nothing to place the scene with",
            a.trajectory.display()
        );
    }
    let cams = CameraCatalog::bundled();
    let name = match &a.camera {
        Some(n) => n.clone(),
        None => cams.names(meta.task)[0].to_owned(),
    };
    let env = dexfly_core::EnvId(a.env.unwrap_or(meta.scenario.env_id.0));
    let look = crate::catalog()?.env(env)?.look;
    let cam = cams.camera(meta.task, &name, env, a.image_size)?;
    let scene = Scene::new(&meta.scene, &meta.frame_names)?;
    let opts = RenderOptions {
        threads: a.threads,
        antialias: a.antialias,
    };
    let t0 = Instant::now();
    let frame = render(&scene, &step.frames, &look, &cam, &opts)?;
    let render_s = t0.elapsed().as_secs_f64();
    let png = frame.png()?;
    dexfly_infra::fs::write_atomic(&a.out, &png)
        .with_context(|| format!("writing {}", a.out.display()))?;
    if let Some(p) = &a.depth_out {
        let bytes = frame.depth_png_mm()?;
        dexfly_infra::fs::write_atomic(p, &bytes)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    let figures = json!({
        "trajectory": a.trajectory.display().to_string(),
        "task": meta.task.as_str(),
        "camera": name,
        "step": a.step,
        "env_id": env.0,
        "width": frame.width,
        "height": frame.height,
        "triangles": scene.triangles(),
        "render_s": render_s,
        "out": a.out.display().to_string(),
        "depth_out": a.depth_out.as_ref().map(|p| p.display().to_string()),
    });
    crate::emit(a.json, &figures, || {
        format!(
            "{} camera `{name}` step {} ({}×{}, env {}) -> {}",
            meta.task.as_str(),
            a.step,
            frame.width,
            frame.height,
            env.0,
            a.out.display()
        )
    });
    Ok(())
}

/// Streams of `names` (the task's defaults when empty) for every step of `traj`, ready to embed.
pub fn camera_streams(
    traj: &Trajectory,
    names: &[String],
    size: u32,
    depth: bool,
    opts: &RenderOptions,
    progress: &dyn Fn(),
) -> Result<Vec<CameraStream>> {
    let cams = CameraCatalog::bundled();
    let views = TrajectoryView::all(&traj.meta, names, size, &cams, &Looks::bundled())?;
    let mut out = Vec::with_capacity(views.len());
    for v in &views {
        let c = v.camera();
        let (t, q) = (c.pose.translation.vector, c.pose.rotation.coords);
        let mut s = CameraStream {
            name: v.name().to_owned(),
            parent_frame: c.frame.clone(),
            pose: Pose {
                pos: [t.x, t.y, t.z],
                quat: [q.x, q.y, q.z, q.w],
            },
            width: c.width,
            height: c.height,
            fx: c.fx.into(),
            fy: c.fy.into(),
            cx: c.cx.into(),
            cy: c.cy.into(),
            rgb_png: Vec::with_capacity(traj.steps.len()),
            depth: Vec::new(),
        };
        for step in &traj.steps {
            let f = v.render(&step.frames, opts)?;
            s.rgb_png.push(f.png()?);
            if depth {
                s.depth.push(f.depth);
            }
            progress();
        }
        out.push(s);
    }
    Ok(out)
}

fn embed(a: &Args, traj: &Trajectory) -> Result<()> {
    if a.camera.is_some() || a.depth_out.is_some() || a.env.is_some() || a.step != 0 {
        bail!(
            "--camera, --step, --env and --depth-out are for a PNG --out; an .mcap --out embeds \
             every step of --cameras (default: the task's cameras) in the recorded environment"
        );
    }
    if traj.steps.iter().any(|s| s.frames.is_empty()) {
        bail!(
            "{} recorded no frame poses: nothing to place the scene with",
            a.trajectory.display()
        );
    }
    if a.out == a.trajectory {
        bail!("--out must differ from --trajectory (the recorded file is kept as it is)");
    }
    let opts = RenderOptions {
        threads: a.threads,
        antialias: a.antialias,
    };
    let names = if a.cameras.is_empty() {
        CameraCatalog::bundled()
            .defaults
            .get(&traj.meta.task)
            .cloned()
            .unwrap_or_default()
    } else {
        a.cameras.clone()
    };
    let bar = crate::bench::bar((names.len() * traj.steps.len()) as u64, "rendering frames");
    let t0 = Instant::now();
    let streams = camera_streams(traj, &names, a.image_size, !a.no_depth, &opts, &|| {
        bar.inc(1)
    })?;
    let render_s = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let written = dexfly_dataset::write_trajectory_with_cameras(&a.out, traj, &streams)
        .with_context(|| format!("writing {}", a.out.display()))?;
    let state_only = dexfly_dataset::write_bytes(traj)?.len();
    let figures = json!({
        "trajectory": a.trajectory.display().to_string(),
        "task": traj.meta.task.as_str(),
        "cameras": names,
        "image_size": a.image_size,
        "depth": !a.no_depth,
        "steps": traj.steps.len(),
        "frames": names.len() * traj.steps.len(),
        "render_s": render_s,
        "out": a.out.display().to_string(),
        "size_bytes": written.size_bytes,
        "state_only_bytes": state_only,
        "sha256": written.sha256,
    });
    crate::emit(a.json, &figures, || {
        format!(
            "{} steps × {} camera(s) ({}) embedded -> {} ({:.1} MB; {:.2} MB without frames)",
            traj.steps.len(),
            names.len(),
            names.join(", "),
            a.out.display(),
            written.size_bytes as f64 / 1e6,
            state_only as f64 / 1e6
        )
    });
    Ok(())
}
