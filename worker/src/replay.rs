//! `replay_seed`: re-simulate an uploaded seed's actions in its recorded scenario (what
//! `dexfly replay` does) and store the result on the seed record.

use anyhow::{Context, Result, bail};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::replay;
use dexfly_sim::world::SimConfig;
use dexfly_store::{Progress, SeedReplay};
use serde_json::json;

use crate::jobs::{JobCtx, JobOutput};

pub fn run(ctx: &JobCtx) -> Result<JobOutput> {
    let [seed] = ctx.seeds.as_slice() else {
        bail!("a replay_seed job names exactly one seed");
    };
    ctx.report(Progress {
        stage: dexfly_store::spec::Stage::Replay,
        iteration: None,
        done: 0,
        total: 1,
        detail: json!({ "seed_id": seed.id }),
    });
    let cat = Catalog::bundled().context("loading the bundled catalogs")?;
    let path = ctx.data_dir.join(&seed.path);
    let traj = dexfly_dataset::read_trajectory(&path)
        .with_context(|| format!("reading seed {}", seed.id))?;
    let t0 = std::time::Instant::now();
    let r = replay(&cat, &traj, SimConfig::default()).context("replaying the seed")?;
    Ok(JobOutput {
        result: json!({
            "kind": "replay_seed",
            "seed_id": seed.id,
            "task": seed.task,
            "success": r.success,
            "recorded_success": traj.meta.success,
            "steps": r.steps,
            "recorded_steps": r.recorded_steps,
            "wall_s": t0.elapsed().as_secs_f64(),
        }),
        dataset: None,
        seed_replay: Some(SeedReplay {
            seed_id: seed.id,
            success: r.success,
            steps: i64::from(r.steps),
        }),
        object_prepared: None,
        seed_made: None,
        failures: Vec::new(),
        failure_file: None,
    })
}
