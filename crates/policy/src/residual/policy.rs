//! The trained residual `ResidualPolicy`: the actor, its normalizers and scale, how it corrects a
//! base action, and its on-disk form (`residual.json` + `actor.safetensors`).

use std::path::Path;

use serde::{Deserialize, Serialize};
use tch::nn;

use super::config::ResidualConfig;
use super::net::Actor;
use crate::base::{mix_seed, seeded_init};
use crate::checkpoint::{read_json, write_dir_atomically, write_json};
use crate::net::{param_count, rows_tensor, sorted_vars, to_vec};
use crate::normalize::Normalizers;
use crate::{Error, Result, check_shapes, default_device, dim_check};

pub(super) const FORMAT_VERSION: u32 = 1;

#[derive(Debug, Serialize, Deserialize)]
pub(super) struct ResidualMeta {
    format_version: u32,
    obs_dim: usize,
    action_dim: usize,
    config: ResidualConfig,
    normalizers: Normalizers,
}

/// The trained residual actor plus what is needed to apply it: normalizers and scale.
#[derive(Debug)]
pub struct ResidualPolicy {
    pub(super) cfg: ResidualConfig,
    pub(super) obs_dim: usize,
    pub(super) action_dim: usize,
    pub(super) norm: Normalizers,
    pub(super) vs: nn::VarStore,
    pub(super) actor: Actor,
}

impl ResidualPolicy {
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        normalizers: Normalizers,
        cfg: &ResidualConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        check_shapes(obs_dim, action_dim, &normalizers)?;
        let vs = nn::VarStore::new(default_device());
        let mut actor = Actor::new(vs.root() / "actor", obs_dim, action_dim, &cfg.hidden);
        seeded_init(&vs, mix_seed(cfg.seed, 1));
        // Δa starts at exactly 0: the untrained combined policy is the base.
        tch::no_grad(|| {
            let _ = actor.mean.ws.zero_();
            if let Some(b) = actor.mean.bs.as_mut() {
                let _ = b.zero_();
            }
        });
        Ok(ResidualPolicy {
            cfg: cfg.clone(),
            obs_dim,
            action_dim,
            norm: normalizers,
            vs,
            actor,
        })
    }

    pub fn config(&self) -> &ResidualConfig {
        &self.cfg
    }

    pub fn normalizers(&self) -> &Normalizers {
        &self.norm
    }

    pub fn param_count(&self) -> usize {
        param_count(&self.vs)
    }

    pub(super) fn normalize_obs(&self, obs: &[f32]) -> Result<Vec<f32>> {
        if obs.iter().any(|x| !x.is_finite()) {
            return Err(Error::Invalid("observation has non-finite values".into()));
        }
        self.norm.obs.normalize(obs)
    }

    /// Deterministic correction Δa ∈ (-1, 1)^A (tanh of the Gaussian mean) for `obs`.
    pub fn residual(&self, obs: &[f32]) -> Result<Vec<f32>> {
        Ok(self.residuals(&[obs])?.remove(0))
    }

    /// [`ResidualPolicy::residual`] for several observations in one forward pass; each row's
    /// correction is bit-identical to the one it gets alone.
    pub fn residuals(&self, obs: &[&[f32]]) -> Result<Vec<Vec<f32>>> {
        if obs.is_empty() {
            return Ok(Vec::new());
        }
        let normalized = obs
            .iter()
            .map(|o| {
                dim_check("observation", self.obs_dim, o.len())?;
                self.normalize_obs(o)
            })
            .collect::<Result<Vec<_>>>()?;
        let rows: Vec<&[f32]> = normalized.iter().map(Vec::as_slice).collect();
        let x = rows_tensor(&rows, self.obs_dim, self.vs.device());
        let flat = to_vec(&tch::no_grad(|| self.actor.deterministic(&x)))?;
        Ok(flat.chunks(self.action_dim).map(<[f32]>::to_vec).collect())
    }

    /// `ã` in raw units: `denorm(norm(a_base) + α·Δa)`, i.e. `a_base + α·scale·Δa`.
    pub fn combine(&self, obs: &[f32], base_action: &[f32]) -> Result<Vec<f32>> {
        let da = self.residual(obs)?;
        self.apply(base_action, &da)
    }

    /// [`ResidualPolicy::combine`] for a batch of (observation, base action) rows.
    pub fn combine_rows(&self, obs: &[&[f32]], base_actions: &[&[f32]]) -> Result<Vec<Vec<f32>>> {
        if obs.len() != base_actions.len() {
            return Err(Error::Invalid(format!(
                "{} observations for {} base actions",
                obs.len(),
                base_actions.len()
            )));
        }
        self.residuals(obs)?
            .iter()
            .zip(base_actions)
            .map(|(da, b)| self.apply(b, da))
            .collect()
    }

    pub(super) fn apply(&self, base_action: &[f32], da: &[f32]) -> Result<Vec<f32>> {
        dim_check("base action", self.action_dim, base_action.len())?;
        let mut n = self.norm.action.normalize(base_action)?;
        for (x, d) in n.iter_mut().zip(da) {
            *x += self.cfg.residual_scale * d;
        }
        self.norm.action.denormalize(&n)
    }

    /// `dir/residual.json` + `dir/actor.safetensors`, replacing `dir` atomically.
    pub fn save(&self, dir: &Path) -> Result<()> {
        write_dir_atomically(dir, |tmp| {
            self.vs.save(tmp.join("actor.safetensors"))?;
            write_json(&tmp.join("residual.json"), &self.meta())
        })
    }

    fn meta(&self) -> ResidualMeta {
        ResidualMeta {
            format_version: FORMAT_VERSION,
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            config: self.cfg.clone(),
            normalizers: self.norm.clone(),
        }
    }

    pub fn load(dir: &Path) -> Result<Self> {
        let meta: ResidualMeta = read_json(&dir.join("residual.json"))?;
        check_version(dir, meta.format_version)?;
        let mut p = ResidualPolicy::new(
            meta.obs_dim,
            meta.action_dim,
            meta.normalizers,
            &meta.config,
        )?;
        p.vs.load(dir.join("actor.safetensors"))?;
        Ok(p)
    }

    /// Actor weights by name, for comparing runs.
    pub fn weights(&self) -> Result<Vec<(String, Vec<f32>)>> {
        sorted_vars(&self.vs)
            .into_iter()
            .map(|(n, t)| Ok((n, to_vec(&t)?)))
            .collect()
    }
}

pub(super) fn check_version(dir: &Path, v: u32) -> Result<()> {
    if v == FORMAT_VERSION {
        Ok(())
    } else {
        Err(Error::Checkpoint {
            path: dir.display().to_string(),
            reason: format!("format version {v} (expected {FORMAT_VERSION})"),
        })
    }
}
