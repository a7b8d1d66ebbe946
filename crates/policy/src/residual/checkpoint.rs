//! The trainer's checkpoints: everything SAC needs to continue bit-identically (weights, AdamW
//! moments, replay ring, RNG, counters), written at round boundaries and restored by `resume`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tch::Tensor;

use super::config::ResidualConfig;
use super::trainer::{Counters, ResidualTrainer};
use crate::checkpoint::{RngState, latest, publish, read_json, write_dir_atomically, write_json};
use crate::normalize::Normalizers;
use crate::replay::{ReplayBuffer, ReplayMeta};
use crate::{Error, Result};

/// Trainer checkpoints: 2 since the critics see (obs, a_base, Δa) instead of (obs, ã).
const TRAINER_FORMAT_VERSION: u32 = 2;

#[derive(Debug, Serialize, Deserialize)]
struct TrainerMeta {
    format_version: u32,
    obs_dim: usize,
    action_dim: usize,
    config: ResidualConfig,
    normalizers: Normalizers,
    counters: Counters,
    rng: RngState,
    replay: ReplayMeta,
    optim_steps: [i64; 3],
    recent: Vec<(bool, f32)>,
    last_losses: (f64, f64),
}

impl ResidualTrainer {
    /// Restores the checkpoint `root/LATEST` names; later checkpoints go to `root` too.
    pub fn resume(root: &Path) -> Result<Self> {
        let dir = latest(root)?.ok_or_else(|| Error::Checkpoint {
            path: root.display().to_string(),
            reason: "no LATEST checkpoint".into(),
        })?;
        let meta: TrainerMeta = read_json(&dir.join("trainer.json"))?;
        if meta.format_version != TRAINER_FORMAT_VERSION {
            return Err(Error::Checkpoint {
                path: dir.display().to_string(),
                reason: format!(
                    "trainer format version {} (expected {TRAINER_FORMAT_VERSION}); \
                     start the residual again without --resume",
                    meta.format_version
                ),
            });
        }
        let mut t = ResidualTrainer::new(
            meta.obs_dim,
            meta.action_dim,
            meta.normalizers,
            &meta.config,
            Some(root.to_path_buf()),
        )?;
        t.policy.vs.load(dir.join("actor.safetensors"))?;
        t.critic_vs.load(dir.join("critic.safetensors"))?;
        t.target_vs.load(dir.join("target.safetensors"))?;
        t.alpha_vs.load(dir.join("alpha.safetensors"))?;
        let moments: std::collections::HashMap<_, _> =
            Tensor::read_safetensors(dir.join("optim.safetensors"))?
                .into_iter()
                .collect();
        t.actor_opt
            .load_state("actor", &moments, meta.optim_steps[0])?;
        t.critic_opt
            .load_state("critic", &moments, meta.optim_steps[1])?;
        t.alpha_opt
            .load_state("alpha", &moments, meta.optim_steps[2])?;
        if (meta.replay.obs_dim, meta.replay.action_dim) != (meta.obs_dim, meta.action_dim) {
            return Err(Error::Checkpoint {
                path: dir.display().to_string(),
                reason: "replay buffer dimensions differ from the model's".into(),
            });
        }
        t.buffer = ReplayBuffer::load(&dir, &meta.replay)?;
        t.rng = meta.rng.restore()?;
        t.counters = meta.counters;
        t.recent = meta.recent.into_iter().collect();
        t.last_losses = meta.last_losses;
        t.last_checkpoint = Some(dir);
        Ok(t)
    }

    /// Writes `root/ckpt-<env_steps>/` atomically and points `root/LATEST` at it.
    pub fn save_checkpoint(&mut self, root: &Path) -> Result<PathBuf> {
        let name = format!("ckpt-{:012}", self.counters.env_steps);
        let target = root.join(&name);
        let prev = self.last_checkpoint.clone().filter(|p| p.exists());
        let mut moments = self.actor_opt.state("actor");
        moments.extend(self.critic_opt.state("critic"));
        moments.extend(self.alpha_opt.state("alpha"));
        write_dir_atomically(&target, |tmp| {
            self.policy.vs.save(tmp.join("actor.safetensors"))?;
            self.critic_vs.save(tmp.join("critic.safetensors"))?;
            self.target_vs.save(tmp.join("target.safetensors"))?;
            self.alpha_vs.save(tmp.join("alpha.safetensors"))?;
            Tensor::write_safetensors(&moments, tmp.join("optim.safetensors"))?;
            let replay = self.buffer.save(tmp, prev.as_deref())?;
            let meta = TrainerMeta {
                format_version: TRAINER_FORMAT_VERSION,
                obs_dim: self.policy.obs_dim,
                action_dim: self.policy.action_dim,
                config: self.policy.cfg.clone(),
                normalizers: self.policy.norm.clone(),
                counters: self.counters.clone(),
                rng: RngState::of(&self.rng),
                replay,
                optim_steps: [
                    self.actor_opt.step,
                    self.critic_opt.step,
                    self.alpha_opt.step,
                ],
                recent: self.recent.iter().copied().collect(),
                last_losses: self.last_losses,
            };
            write_json(&tmp.join("trainer.json"), &meta)
        })?;
        publish(root, &name)?;
        self.buffer.mark_clean();
        self.last_checkpoint = Some(target.clone());
        self.counters.episodes_at_checkpoint = self.counters.episodes;
        Ok(target)
    }
}
