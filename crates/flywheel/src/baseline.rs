//! Baselines of the paper's Table 2 as run kinds: one dataset, one base policy with the
//! flywheel's base configuration, scored on the same `T_OEP`. Human teleoperation is stood in for
//! by the scripted seed replayed with action noise and pose jitter (different sim seeds), and
//! DexMimicGen by A_EP across objects with no policy in the loop. The ablations (w/o residual,
//! w/o A_EP, w/o both) are loop kinds and run in `pipeline`.

use dexfly_augment::SourceDemo;

use crate::Result;
use crate::pipeline::{DataOut, Runner, Stage};
use crate::plan::RunKind;

pub(crate) fn run_baseline(r: &mut Runner) -> Result<()> {
    let first = r.plan.iteration(1).target;
    let widest = r.plan.max_target();
    let final_trajectories = r
        .plan
        .iterations
        .last()
        .map_or(first.trajectories, |it| it.target.trajectories);
    let objects = r.plan.objects[..widest.objects.min(r.plan.objects.len())].to_vec();
    let seed_object = r.plan.seed_object.clone();
    let kind = r.cfg.kind;
    let data: DataOut = match kind {
        RunKind::HumanDemoDefault => r.stage(Stage::Warmup, 0, |r| {
            let sources = vec![r.seed.clone()];
            let cfg = demos_in_seed_scenario(r, first.trajectories, 1);
            r.augment("d1", 1, Stage::Warmup, sources, cfg)
        })?,
        RunKind::HumanDemoEnhanced => r.stage(Stage::Warmup, 0, |r| {
            let n = first.trajectories;
            let mut cfg = r.augment_config(1, objects.clone(), widest.envs, widest.poses, n);
            let space = objects.len() * cfg.factors.envs.len() * cfg.factors.poses.len();
            cfg.scenarios = n.min(space);
            cfg.successes_per_scenario = 1;
            let sources = vec![r.seed.clone()];
            r.augment("d1", 1, Stage::Warmup, sources, cfg)
        })?,
        RunKind::ReplayOnlyDefault | RunKind::ReplayOnlyEnhanced => {
            let sources = if kind == RunKind::ReplayOnlyEnhanced {
                // 10 seed demonstrations first (the "enhanced" row's extra human effort).
                let seeds = r.stage(Stage::Warmup, 0, |r| {
                    let cfg = demos_in_seed_scenario(r, 10, 0);
                    let sources = vec![r.seed.clone()];
                    r.augment("seeds", 0, Stage::Warmup, sources, cfg)
                })?;
                seeds
                    .files
                    .iter()
                    .map(|f| {
                        let p = r.abs(&f.path);
                        SourceDemo::from_file(&p)
                            .map_err(|e| crate::Error::Invalid(format!("{}: {e}", p.display())))
                    })
                    .collect::<Result<Vec<_>>>()?
            } else {
                vec![r.seed.clone()]
            };
            r.stage(Stage::Augment, 1, |r| {
                let cfg = r.augment_config(
                    1,
                    objects.clone(),
                    widest.envs,
                    widest.poses,
                    final_trajectories,
                );
                r.augment("d1", 1, Stage::Augment, sources, cfg)
            })?
        }
        _ => unreachable_kind(kind)?,
    };
    let _ = seed_object;
    let ds = r.dataset_stats(1, data.files.clone(), &[data])?;
    if ds.files.is_empty() {
        return Err(crate::Error::Invalid(format!(
            "the {kind} baseline generated no successful trajectory"
        )));
    }
    let base = r.train_base(1, &ds)?;
    r.eval_oep(1, &base, None, None)?;
    Ok(())
}

fn unreachable_kind(kind: RunKind) -> Result<DataOut> {
    Err(crate::Error::Invalid(format!(
        "{kind} is a loop kind, not a baseline"
    )))
}

/// `n` demos of the seed's own scenario (seed object, environment 0, pose 0): one scenario,
/// tries until `n` successes (at most 3n), differing by sim seed, action noise and pose jitter.
fn demos_in_seed_scenario(r: &Runner, n: usize, iteration: usize) -> dexfly_augment::AugmentConfig {
    let mut cfg = r.augment_config(iteration.max(1), vec![r.plan.seed_object.clone()], 1, 1, n);
    cfg.iteration = iteration as u32;
    cfg.scenarios = 1;
    cfg.successes_per_scenario = n as u32;
    cfg.max_tries = 3 * n as u32;
    cfg
}
