//! A_EP stages: the configuration of one A_EP run over a slice of the curriculum (the held-out
//! test sets excluded), the run itself (into a fresh folder of the run directory, topped up to
//! its target within an attempt cap, its scenarios checked against the test sets), and the stage
//! that makes `D_i+1` from `D_i` and the rollouts `D_O^i`.

use std::collections::BTreeMap;

use dexfly_augment::{AugmentConfig, Augmentor, Factors, SourceDemo};
use dexfly_core::{EnvId, ObjectId, PoseId};

use super::DataOut;
use crate::context::{Ctx, Progress};
use crate::heldout::key;
use crate::metrics::file_entry;
use crate::plan::AepObjects;
use crate::seeds::{Stream, derive};
use crate::{Error, Result, Stage};

/// An A_EP stage with a target draws fresh scenarios until it is reached or its attempts reach
/// this many times its fixed budget (scenarios × max_tries): the cap the report states.
pub(crate) const TOP_UP_BUDGETS: usize = 3;

/// A_EP over the first `envs` environments and `poses` poses of the curriculum and `objects`,
/// less the held-out test sets' configurations, sized to reach `trajectories` (at least one
/// scenario per factor level), seeded per iteration.
pub(crate) fn config(
    ctx: &Ctx,
    iteration: usize,
    objects: Vec<ObjectId>,
    envs: usize,
    poses: usize,
    trajectories: usize,
) -> AugmentConfig {
    let plan = ctx.plan();
    let mut cfg = ctx.cfg().augment.clone();
    let envs: Vec<EnvId> = plan.envs[..envs.min(plan.envs.len())].to_vec();
    let poses: Vec<PoseId> = plan.poses[..poses.min(plan.poses.len())].to_vec();
    cfg.exclude = ctx.held_out().within(&objects, &envs, &poses);
    let space = objects.len() * envs.len() * poses.len() - cfg.exclude.len();
    let per = cfg.successes_per_scenario.max(1) as usize;
    let wanted = trajectories
        .div_ceil(per)
        .max(objects.len())
        .max(envs.len())
        .max(poses.len());
    cfg.scenarios = wanted.min(space).max(1);
    cfg.factors = Factors {
        objects,
        envs,
        poses,
    };
    cfg.target = Some(trajectories);
    cfg.iteration = iteration as u32;
    cfg.seed = derive(ctx.cfg().seed, Stream::Augment, iteration as u64, 0);
    cfg.threads = ctx.cfg().eval.threads;
    cfg
}

/// Scenarios `cfg` can draw: its factor space less its exclusions (which lie inside it).
pub(crate) fn space(cfg: &AugmentConfig) -> usize {
    let f = &cfg.factors;
    (f.objects.len() * f.envs.len() * f.poses.len()).saturating_sub(cfg.exclude.len())
}

/// One A_EP run into `rel` (emptied first), reporting progress as `stage` of `iteration`. With a
/// target it tops up within `TOP_UP_BUDGETS` × its fixed budget of attempts. Every scenario it
/// samples or tops up with is checked against the held-out test sets.
pub(crate) fn run(
    ctx: &mut Ctx,
    rel: &str,
    iteration: usize,
    stage: Stage,
    sources: Vec<SourceDemo>,
    mut cfg: AugmentConfig,
) -> Result<DataOut> {
    let out = ctx.dir().fresh_dir(rel)?;
    if cfg.target.is_some() {
        cfg.max_attempts = Some(TOP_UP_BUDGETS * cfg.scenarios * cfg.max_tries as usize);
    }
    let aug = Augmentor::new(ctx.catalog(), ctx.task(), sources, cfg)?;
    let what = format!("{stage} (iteration {iteration})");
    ctx.check_held_out(&what, aug.sampling().scenarios.iter().map(key))?;
    let hooks = ctx.hooks();
    let outcome = aug
        .run_cancellable(
            &out,
            &|p| {
                (hooks.progress)(&Progress {
                    stage,
                    iteration,
                    done: p.scenarios_done as u64,
                    total: p.scenarios_total as u64,
                    skipped: false,
                })
            },
            &|| (hooks.cancel)(),
        )
        .map_err(|e| match e {
            dexfly_augment::Error::Canceled => Error::Canceled,
            e => e.into(),
        })?;
    // The top-up's fresh scenarios too: nothing of a test set may reach the data.
    let attempted = outcome
        .attempts
        .iter()
        .map(|a| (a.object_id.to_string(), a.env_id.0, a.pose_id.0));
    ctx.check_held_out(&what, attempted)?;
    let report = outcome.report;
    let mut files = Vec::new();
    for f in crate::find_trajectories(&out)? {
        files.push(file_entry(&ctx.dir().root, &f)?);
    }
    let mut per_object = BTreeMap::new();
    for o in &report.per_object {
        per_object.insert(o.object.to_string(), (o.attempts, o.successes));
    }
    ctx.artifact(format!("{rel}:dataset"), rel)?;
    Ok(DataOut {
        dir: rel.to_string(),
        attempts: report.attempts,
        successes: report.successes,
        scenarios: report.scenarios,
        scenarios_ok: report.scenarios_ok,
        files,
        wall_s: report.wall_s,
        per_object,
        warnings: report.warnings,
        fill: report.fill,
    })
}

/// Reads the trajectory files of a stage's output as A_EP sources.
pub(crate) fn sources_of(
    ctx: &Ctx,
    files: &[&crate::metrics::FileEntry],
) -> Result<Vec<SourceDemo>> {
    files
        .iter()
        .map(|f| {
            let p = ctx.abs(&f.path);
            SourceDemo::from_file(&p).map_err(|e| crate::corrupt(&p, e))
        })
        .collect()
}

/// `D_i+1`: A_EP of `D_i ∪ D_O^i` over iteration i+1's environments and poses, onto the objects
/// [`AepObjects`] allows.
pub(crate) fn next_dataset(
    ctx: &mut Ctx,
    i: usize,
    data: &[crate::metrics::FileEntry],
    rollout: &DataOut,
    new_objects: &[ObjectId],
) -> Result<DataOut> {
    let next = ctx.plan().iteration(i + 1).target;
    ctx.stage(Stage::Augment, i, |ctx| {
        let files: Vec<_> = data.iter().chain(&rollout.files).collect();
        let sources = sources_of(ctx, &files)?;
        let objects_with_sources: Vec<ObjectId> = sources
            .iter()
            .map(|s| s.scenario().object_id.clone())
            .collect();
        // `collected` (the paper): only objects the data holds, so new objects come in through
        // policy rollouts alone. `introduced`: also the objects introduced so far that the
        // rollouts missed (see `AepObjects`).
        let introduced = ctx.cfg().aep_objects == AepObjects::Introduced;
        let mut objects: Vec<ObjectId> = ctx.plan().objects[..next.objects]
            .iter()
            .filter(|o| introduced || objects_with_sources.contains(o))
            .cloned()
            .collect();
        if introduced {
            for o in new_objects {
                if !objects.contains(o) {
                    objects.push(o.clone());
                }
            }
        }
        let cfg = config(
            ctx,
            i + 1,
            objects,
            next.envs,
            next.poses,
            next.trajectories,
        );
        run(
            ctx,
            &format!("iter-{i}/aep"),
            i,
            Stage::Augment,
            sources,
            cfg,
        )
    })
}
