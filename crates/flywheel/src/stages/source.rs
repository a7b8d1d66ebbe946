//! Where `D_1` comes from: the data-source strategy that makes the flywheel, its baselines and
//! its ablations one graph. The flywheel and the loop ablations start from A_EP of the seed (the
//! warm-up); the baselines of the paper's Table 2 generate their one dataset here and then run
//! the same base-training and `T_OEP` stages. Human teleoperation is stood in for by the scripted
//! seed replayed with action noise and pose jitter (different sim seeds), DexMimicGen by A_EP
//! across objects with no policy in the loop.

use dexfly_augment::AugmentConfig;

use super::{DataOut, augment};
use crate::context::Ctx;
use crate::plan::RunKind;
use crate::{Result, Stage};

/// How a run kind makes `D_1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DataSource {
    /// A_EP of the seed over iteration 1's environments and poses (the flywheel, the ablations).
    SeedAep,
    /// 20 demos in the seed's scenario (`enhanced: false`) or across scenarios (`true`).
    HumanDemos { enhanced: bool },
    /// A_EP from the seed (or, enhanced, 10 seed demos) across every object, environment and
    /// pose of the run: the final dataset size at once, no policy.
    ReplayOnly { enhanced: bool },
}

impl DataSource {
    pub(crate) fn of(kind: RunKind) -> Self {
        match kind {
            RunKind::Flywheel | RunKind::NoResidual | RunKind::NoAep | RunKind::NoBoth => {
                DataSource::SeedAep
            }
            RunKind::HumanDemoDefault => DataSource::HumanDemos { enhanced: false },
            RunKind::HumanDemoEnhanced => DataSource::HumanDemos { enhanced: true },
            RunKind::ReplayOnlyDefault => DataSource::ReplayOnly { enhanced: false },
            RunKind::ReplayOnlyEnhanced => DataSource::ReplayOnly { enhanced: true },
        }
    }

    /// `D_1`, through its stage (`warmup`, or `iter-1-augment` for replay-only).
    pub(crate) fn first_dataset(self, ctx: &mut Ctx) -> Result<DataOut> {
        let plan = ctx.plan();
        let first = plan.iteration(1).target;
        let widest = plan.max_target();
        let final_trajectories = plan
            .iterations
            .last()
            .map_or(first.trajectories, |it| it.target.trajectories);
        let objects = plan.objects[..widest.objects.min(plan.objects.len())].to_vec();
        let seed_object = plan.seed_object.clone();
        let seed = vec![ctx.seed().clone()];
        match self {
            DataSource::SeedAep => ctx.stage(Stage::Warmup, 0, |ctx| {
                let cfg = augment::config(
                    ctx,
                    1,
                    vec![seed_object],
                    first.envs,
                    first.poses,
                    first.trajectories,
                );
                augment::run(ctx, "d1", 1, Stage::Warmup, seed, cfg)
            }),
            DataSource::HumanDemos { enhanced: false } => ctx.stage(Stage::Warmup, 0, |ctx| {
                let cfg = demos_in_seed_scenario(ctx, first.trajectories, 1);
                augment::run(ctx, "d1", 1, Stage::Warmup, seed, cfg)
            }),
            DataSource::HumanDemos { enhanced: true } => ctx.stage(Stage::Warmup, 0, |ctx| {
                let n = first.trajectories;
                let mut cfg =
                    augment::config(ctx, 1, objects.clone(), widest.envs, widest.poses, n);
                cfg.scenarios = n.min(augment::space(&cfg));
                cfg.successes_per_scenario = 1;
                augment::run(ctx, "d1", 1, Stage::Warmup, seed, cfg)
            }),
            DataSource::ReplayOnly { enhanced } => {
                let sources = if enhanced {
                    // 10 seed demonstrations first (the "enhanced" row's extra human effort).
                    let demos = ctx.stage(Stage::Warmup, 0, |ctx| {
                        let cfg = demos_in_seed_scenario(ctx, 10, 0);
                        augment::run(ctx, "seeds", 0, Stage::Warmup, seed, cfg)
                    })?;
                    let files: Vec<_> = demos.files.iter().collect();
                    augment::sources_of(ctx, &files)?
                } else {
                    seed
                };
                ctx.stage(Stage::Augment, 1, |ctx| {
                    let cfg = augment::config(
                        ctx,
                        1,
                        objects.clone(),
                        widest.envs,
                        widest.poses,
                        final_trajectories,
                    );
                    augment::run(ctx, "d1", 1, Stage::Augment, sources, cfg)
                })
            }
        }
    }
}

/// `n` demos of the seed's own scenario (seed object, environment 0, pose 0): one scenario,
/// tries until `n` successes (at most 3n), differing by sim seed, action noise and pose jitter.
fn demos_in_seed_scenario(ctx: &Ctx, n: usize, iteration: usize) -> AugmentConfig {
    let seed_object = ctx.plan().seed_object.clone();
    let mut cfg = augment::config(ctx, iteration.max(1), vec![seed_object], 1, 1, n);
    cfg.iteration = iteration as u32;
    cfg.scenarios = 1;
    cfg.successes_per_scenario = n as u32;
    cfg.max_tries = 3 * n as u32;
    cfg
}
