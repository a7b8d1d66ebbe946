//! Imitation training of the base: AdamW with warm-up + cosine LR, the EMA of the weights, and
//! resumable checkpoints that continue bit-identically after a kill.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Tensor};

use super::config::{BaseConfig, Prediction, TrainProgress, TrainReport};
use super::data::BaseDataset;
use super::mix_seed;
use super::policy::{BasePolicy, FORMAT_VERSION};
use crate::checkpoint::{RngState, latest, publish, read_json, write_dir_atomically, write_json};
use crate::net::{normal_tensor, sorted_vars};
use crate::optim::{AdamW, cosine_with_warmup, ema_decay};
use crate::{Error, Result, dim_check};

impl BasePolicy {
    /// Fits normalizers on `data`, builds a policy and trains it for `cfg.steps` steps.
    pub fn fit(
        data: &BaseDataset,
        cfg: &BaseConfig,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<(Self, TrainReport)> {
        let mut p = BasePolicy::untrained_for(data, cfg)?;
        let report = p.train(data, cfg, progress)?;
        Ok((p, report))
    }

    /// An untrained policy shaped for `data`, with normalizers fitted on it.
    fn untrained_for(data: &BaseDataset, cfg: &BaseConfig) -> Result<Self> {
        BasePolicy::new(
            data.obs_dim(),
            data.action_dim(),
            data.fit_normalizers()?,
            cfg,
        )
    }

    /// Trains for `cfg.steps` more gradient steps (AdamW, warm-up + cosine LR, EMA). `cfg` must
    /// describe the same network as the one the policy was built with; the optimisation fields
    /// (steps, lr, batch, seed, …) may differ, e.g. to fine-tune on the next iteration's data.
    pub fn train(
        &mut self,
        data: &BaseDataset,
        cfg: &BaseConfig,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<TrainReport> {
        self.check_train(data, cfg)?;
        let trainer = Trainer::new(self, data, cfg)?;
        self.train_loop(trainer, LoopState::default(), None, progress)
    }

    fn check_train(&self, data: &BaseDataset, cfg: &BaseConfig) -> Result<()> {
        cfg.validate()?;
        if cfg.denoiser != self.cfg.denoiser
            || cfg.horizon != self.cfg.horizon
            || cfg.train_timesteps != self.cfg.train_timesteps
            || cfg.prediction != self.cfg.prediction
        {
            return Err(Error::Config(
                "train config describes a different network than this policy".into(),
            ));
        }
        dim_check("dataset obs", self.obs_dim, data.obs_dim())?;
        dim_check("dataset action", self.action_dim, data.action_dim())
    }

    /// [`BasePolicy::fit`] that survives a kill: every `every_steps` steps the policy, the AdamW
    /// moments, the RNG and the loss curve go to `root/ckpt-<step>/` (atomically, `root/LATEST`
    /// names the newest). Called again with the same data and config, it continues from there
    /// and ends with the same weights as an uninterrupted run.
    pub fn fit_resumable(
        data: &BaseDataset,
        cfg: &BaseConfig,
        root: &Path,
        every_steps: usize,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<(Self, TrainReport)> {
        let every = every_steps.max(1);
        let fingerprint = data.fingerprint();
        let Some(dir) = latest(root)? else {
            let mut p = BasePolicy::untrained_for(data, cfg)?;
            let trainer = Trainer::new(&p, data, cfg)?;
            let state = LoopState {
                fingerprint,
                ..LoopState::default()
            };
            let report = p.train_loop(trainer, state, Some((root, every)), progress)?;
            return Ok((p, report));
        };
        let st: TrainState = read_json(&dir.join("train.json"))?;
        let bad = |reason: &str| Error::Checkpoint {
            path: dir.display().to_string(),
            reason: reason.into(),
        };
        if st.config != *cfg {
            return Err(bad("made with a different base config"));
        }
        if st.state.fingerprint != fingerprint {
            return Err(bad("made on a different dataset"));
        }
        let mut p = BasePolicy::load(&dir)?;
        p.check_train(data, cfg)?;
        let mut trainer = Trainer::new(&p, data, cfg)?;
        trainer.rng = st.rng.restore()?;
        trainer.start_step = st.start_step;
        let moments: HashMap<_, _> = Tensor::read_safetensors(dir.join("optim.safetensors"))?
            .into_iter()
            .collect();
        trainer.opt.load_state("adamw", &moments, st.optim_step)?;
        let report = p.train_loop(trainer, st.state, Some((root, every)), progress)?;
        Ok((p, report))
    }

    fn train_loop(
        &mut self,
        mut trainer: Trainer,
        mut st: LoopState,
        checkpoints: Option<(&Path, usize)>,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<TrainReport> {
        let total = trainer.cfg.steps;
        let (log_every, start, first) = (trainer.cfg.log_every, Instant::now(), st.step);
        while st.step < total {
            let (loss, lr) = trainer.step(self, st.step)?;
            st.step += 1;
            st.acc += loss as f64;
            st.n += 1;
            if st.step.is_multiple_of(log_every) || st.step == total {
                let mean = (st.acc / st.n as f64) as f32;
                st.curve.push((st.step, mean));
                progress(TrainProgress {
                    step: st.step,
                    total_steps: total,
                    loss: mean,
                    lr,
                });
                (st.acc, st.n) = (0.0, 0);
            }
            if let Some((root, every)) = checkpoints
                && (st.step.is_multiple_of(every) || st.step == total)
            {
                self.save_train_checkpoint(root, &trainer, &st)?;
            }
        }
        let seconds = start.elapsed().as_secs_f64();
        Ok(TrainReport {
            steps: total,
            final_loss: st.curve.last().map_or(f32::NAN, |c| c.1),
            loss_curve: st.curve,
            seconds,
            steps_per_s: (total - first) as f64 / seconds.max(1e-9),
        })
    }

    fn save_train_checkpoint(&self, root: &Path, trainer: &Trainer, st: &LoopState) -> Result<()> {
        let name = format!("ckpt-{:09}", st.step);
        write_dir_atomically(&root.join(&name), |tmp| {
            self.write_model(tmp)?;
            Tensor::write_safetensors(&trainer.opt.state("adamw"), tmp.join("optim.safetensors"))?;
            write_json(
                &tmp.join("train.json"),
                &TrainState {
                    format_version: FORMAT_VERSION,
                    config: trainer.cfg.clone(),
                    start_step: trainer.start_step,
                    optim_step: trainer.opt.step,
                    rng: RngState::of(&trainer.rng),
                    state: st.clone(),
                },
            )
        })?;
        publish(root, &name)
    }
}

/// Progress of one training call that a checkpoint must carry besides weights and optimiser.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct LoopState {
    step: usize,
    acc: f64,
    n: usize,
    curve: Vec<(usize, f32)>,
    /// (samples, obs dim, action dim, sum of all values): refuses resuming on other data.
    fingerprint: (usize, usize, usize, f64),
}

#[derive(Debug, Serialize, Deserialize)]
struct TrainState {
    format_version: u32,
    config: BaseConfig,
    start_step: usize,
    optim_step: i64,
    rng: RngState,
    state: LoopState,
}

/// Per-`train`-call state: the optimiser, the normalised data and the sampling RNG.
pub(crate) struct Trainer {
    pub(super) opt: AdamW,
    pub(super) ema_pairs: Vec<(Tensor, Tensor)>,
    pub(super) obs: Vec<Vec<f32>>,
    pub(super) act: Vec<Vec<f32>>,
    pub(super) index: Vec<(u32, u32)>,
    pub(super) rng: ChaCha8Rng,
    pub(super) cfg: BaseConfig,
    pub(super) device: Device,
    pub(super) start_step: usize,
}

impl Trainer {
    pub(crate) fn new(p: &BasePolicy, data: &BaseDataset, cfg: &BaseConfig) -> Result<Trainer> {
        let mut obs = Vec::new();
        let mut act = Vec::new();
        let mut index = Vec::new();
        for (e, ep) in data.episodes().iter().enumerate() {
            let mut o = Vec::with_capacity(ep.obs.len() * p.obs_dim);
            let mut a = Vec::with_capacity(ep.actions.len() * p.action_dim);
            for (t, (ob, ac)) in ep.obs.iter().zip(&ep.actions).enumerate() {
                o.extend(p.norm.obs.normalize(ob)?);
                a.extend(p.norm.action.normalize(ac)?);
                index.push((e as u32, t as u32));
            }
            obs.push(o);
            act.push(a);
        }
        if index.is_empty() {
            return Err(Error::Invalid("empty dataset".into()));
        }
        let ema_pairs = sorted_vars(&p.ema_vs)
            .into_iter()
            .zip(sorted_vars(&p.vs))
            .map(|((_, e), (_, w))| (e, w))
            .collect();
        Ok(Trainer {
            opt: AdamW::new(&p.vs, cfg.lr, cfg.betas, cfg.weight_decay),
            ema_pairs,
            obs,
            act,
            index,
            rng: ChaCha8Rng::seed_from_u64(mix_seed(cfg.seed, p.trained_steps as u64)),
            cfg: cfg.clone(),
            device: p.vs.device(),
            start_step: p.trained_steps,
        })
    }

    pub(crate) fn step(&mut self, p: &mut BasePolicy, step: usize) -> Result<(f32, f64)> {
        let (b, h, o, a) = (
            self.cfg.batch_size,
            self.cfg.horizon,
            p.obs_dim,
            p.action_dim,
        );
        let mut ob = Vec::with_capacity(b * o);
        let mut ac = Vec::with_capacity(b * h * a);
        for _ in 0..b {
            let (e, t) = self.index[self.rng.random_range(0..self.index.len())];
            let (e, t) = (e as usize, t as usize);
            ob.extend_from_slice(&self.obs[e][t * o..(t + 1) * o]);
            let steps = self.act[e].len() / a;
            for k in t..t + h {
                let k = k.min(steps - 1);
                ac.extend_from_slice(&self.act[e][k * a..(k + 1) * a]);
            }
        }
        let (bi, hi, ai) = (b as i64, h as i64, a as i64);
        let cond = Tensor::from_slice(&ob)
            .reshape([bi, o as i64])
            .to_device(self.device);
        let x0 = Tensor::from_slice(&ac)
            .reshape([bi, hi, ai])
            .to_device(self.device);
        let noise = normal_tensor(&mut self.rng, &[bi, hi, ai], self.device);
        let ts: Vec<i64> = (0..b)
            .map(|_| self.rng.random_range(0..self.cfg.train_timesteps as i64))
            .collect();
        let t = Tensor::from_slice(&ts).to_device(self.device);
        let xt = p.sched.add_noise(&x0, &noise, &t);
        let pred = p.net.forward(&xt, &t, &cond, true);
        let target = match self.cfg.prediction {
            Prediction::Epsilon => &noise,
            Prediction::Sample => &x0,
        };
        let loss = pred.mse_loss(target, tch::Reduction::Mean);
        let lr = cosine_with_warmup(self.cfg.lr, step, self.cfg.warmup_steps, self.cfg.steps);
        self.opt.lr = lr;
        self.opt.zero_grad();
        loss.f_backward()?;
        self.opt.step();
        p.trained_steps += 1;
        let decay = ema_decay(
            p.trained_steps - self.start_step,
            self.cfg.ema_power,
            self.cfg.ema_max_decay,
        );
        tch::no_grad(|| {
            for (e, w) in &mut self.ema_pairs {
                let _ = e.lerp_(w, 1.0 - decay);
            }
        });
        let l = loss.double_value(&[]) as f32;
        if !l.is_finite() {
            return Err(Error::Invalid(format!(
                "training diverged at step {step} (loss {l})"
            )));
        }
        Ok((l, lr))
    }
}
