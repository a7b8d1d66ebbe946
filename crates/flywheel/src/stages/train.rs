//! The learning stages: the diffusion base on `D_i` (imitation), and the SAC residual on top of
//! the frozen base over iteration i's new objects. Both checkpoint under their stage folder, so a
//! killed run resumes inside the stage.

use std::path::PathBuf;
use std::time::Instant;

use dexfly_core::ObjectId;
use dexfly_policy::{BaseDataset, BasePolicy, Environment, ResidualConfig, ResidualPolicy};
use serde::{Deserialize, Serialize};

use super::DatasetOut;
use crate::context::Ctx;
use crate::heldout::{ANCHOR_ENV, ANCHOR_POSE, anchor, key};
use crate::seeds::{Stream, derive};
use crate::{Result, SimEnv, Stage, load_demonstrations};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaseOut {
    pub model: String,
    pub episodes: usize,
    pub samples: usize,
    pub steps: usize,
    pub final_loss: f32,
    pub wall_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualOut {
    pub model: String,
    pub objects: Vec<String>,
    pub transitions: u64,
    pub wall_s: f64,
}

pub(crate) fn train_base(ctx: &mut Ctx, i: usize, ds: &DatasetOut) -> Result<BasePolicy> {
    let rel = format!("iter-{i}/base");
    // D_i, whichever stages made it, holds no test-set configuration.
    let configs = ds
        .files
        .iter()
        .map(|f| (f.object_id.clone(), f.env_id, f.pose_id));
    ctx.check_held_out(&format!("train_base (iteration {i}, D_{i})"), configs)?;
    let out = ctx.stage(Stage::TrainBase, i, |ctx| {
        let t0 = Instant::now();
        let paths: Vec<PathBuf> = ds.files.iter().map(|f| ctx.abs(&f.path)).collect();
        let demos = load_demonstrations(&paths, Some(ctx.task()))?;
        let (episodes, samples) = (demos.episodes.len(), demos.samples());
        let data = BaseDataset::from_episodes(demos.episodes)?;
        let mut cfg = ctx.cfg().base.clone();
        cfg.seed = derive(ctx.cfg().seed, Stream::Base, i as u64, 0);
        let ckpt = ctx.abs(&format!("{rel}/ckpt"));
        let every = (cfg.steps / 10).max(cfg.log_every);
        let total = cfg.steps as u64;
        // Nothing steps physics while the base trains: libtorch gets the stepping threads'
        // cores (one torch thread everywhere else; the weights are the same either way).
        let _threads = dexfly_policy::TorchThreads::scoped(ctx.cfg().eval.threads);
        let (policy, report) = BasePolicy::fit_resumable(&data, &cfg, &ckpt, every, &mut |p| {
            ctx.progress(Stage::TrainBase, i, p.step as u64, total)
        })?;
        let model = format!("{rel}/model");
        policy.save(&ctx.abs(&model))?;
        Ok(BaseOut {
            model,
            episodes,
            samples,
            steps: policy.trained_steps(),
            final_loss: report.final_loss,
            wall_s: t0.elapsed().as_secs_f64(),
        })
    })?;
    ctx.artifact(format!("iter-{i}:base"), &out.model)?;
    Ok(BasePolicy::load(&ctx.abs(&out.model))?)
}

pub(crate) fn train_residual(
    ctx: &mut Ctx,
    i: usize,
    base: &BasePolicy,
    objects: &[ObjectId],
) -> Result<ResidualPolicy> {
    let rel = format!("iter-{i}/residual");
    let configs = objects.iter().map(|o| key(&anchor(o)));
    ctx.check_held_out(&format!("train_residual (iteration {i})"), configs)?;
    let out = ctx.stage(Stage::TrainResidual, i, |ctx| {
        let t0 = Instant::now();
        let run = ctx.cfg();
        let cfg = ResidualConfig {
            n_action_steps: base.config().n_action_steps,
            max_episode_steps: run.residual_max_steps as usize,
            seed: derive(run.seed, Stream::Residual, i as u64, 0),
            ..run.residual.clone()
        };
        let mut envs: Vec<Box<dyn Environment + Send>> = Vec::new();
        for _ in 0..run.eval.threads.max(1) {
            let env = SimEnv::for_objects(
                ctx.catalog().clone(),
                ctx.task(),
                objects,
                ANCHOR_ENV,
                ANCHOR_POSE,
            )?
            .with_max_steps(run.residual_max_steps);
            envs.push(Box::new(env));
        }
        let ckpt = ctx.abs(&format!("{rel}/ckpt"));
        let total = cfg.total_steps;
        let mut transitions = 0;
        let (policy, _) =
            dexfly_policy::train_residual(&mut envs, base, &cfg, Some(&ckpt), &mut |p| {
                transitions = p.counters.env_steps;
                // The parallel envs step together, so the last round may pass the budget.
                ctx.progress(
                    Stage::TrainResidual,
                    i,
                    p.counters.env_steps.min(total),
                    total,
                );
            })?;
        let model = format!("{rel}/model");
        policy.save(&ctx.abs(&model))?;
        Ok(ResidualOut {
            model,
            objects: objects.iter().map(|o| o.to_string()).collect(),
            transitions,
            wall_s: t0.elapsed().as_secs_f64(),
        })
    })?;
    ctx.artifact(format!("iter-{i}:residual"), &out.model)?;
    Ok(ResidualPolicy::load(&ctx.abs(&out.model))?)
}
