//! `dexfly render`: one camera frame of a recorded trajectory, rendered from the scene and frame
//! poses the file carries, in the look of the trajectory's environment.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use dexfly_render::{CameraCatalog, RenderOptions, Scene, render};
use serde_json::json;

#[derive(Parser, Debug)]
pub struct Args {
    /// A trajectory or seed file (MCAP).
    #[arg(long)]
    trajectory: PathBuf,
    /// Camera name (`front`, `top`, `wrist`, …; the task's first default camera if left out).
    #[arg(long)]
    camera: Option<String>,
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
    /// The RGB image (PNG).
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
