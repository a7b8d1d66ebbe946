//! Imitation data for the base: demonstrations as flat vectors and the chunked samples
//! `(obs_t, a_t … a_{t+H-1})` the denoiser is trained on.

use serde::{Deserialize, Serialize};

use crate::normalize::{Normalizer, Normalizers};
use crate::{Error, Result, dim_check};

/// One demonstration as flat vectors in `dexfly_core::Layout` order, `obs[t]` paired with
/// `actions[t]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    pub obs: Vec<Vec<f32>>,
    pub actions: Vec<Vec<f32>>,
}

/// Imitation data: every step of every episode is one sample `(obs_t, a_t … a_{t+H-1})`; past the
/// end of an episode the chunk is padded by repeating its last action (diffusion policy's
/// `pad_after`), which teaches the policy to hold still when the demo is done.
#[derive(Debug, Clone)]
pub struct BaseDataset {
    obs_dim: usize,
    action_dim: usize,
    episodes: Vec<Episode>,
}

impl BaseDataset {
    pub fn from_episodes(episodes: Vec<Episode>) -> Result<Self> {
        let first = episodes
            .iter()
            .find(|e| !e.obs.is_empty())
            .ok_or_else(|| Error::Invalid("dataset has no non-empty episode".into()))?;
        let obs_dim = first.obs[0].len();
        let action_dim = first.actions.first().map_or(0, |a| a.len());
        if obs_dim == 0 || action_dim == 0 {
            return Err(Error::Invalid(
                "observations and actions must be non-empty vectors".into(),
            ));
        }
        for (i, e) in episodes.iter().enumerate() {
            if e.obs.len() != e.actions.len() {
                return Err(Error::Invalid(format!(
                    "episode {i} has {} observations but {} actions",
                    e.obs.len(),
                    e.actions.len()
                )));
            }
            for o in &e.obs {
                dim_check("episode observation", obs_dim, o.len())?;
            }
            for a in &e.actions {
                dim_check("episode action", action_dim, a.len())?;
            }
            if e.obs
                .iter()
                .chain(&e.actions)
                .flatten()
                .any(|x| !x.is_finite())
            {
                return Err(Error::Invalid(format!("episode {i} has non-finite values")));
            }
        }
        let episodes = episodes.into_iter().filter(|e| !e.obs.is_empty()).collect();
        Ok(BaseDataset {
            obs_dim,
            action_dim,
            episodes,
        })
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Number of training samples (= total steps).
    pub fn len(&self) -> usize {
        self.episodes.iter().map(|e| e.obs.len()).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn episodes(&self) -> &[Episode] {
        &self.episodes
    }

    pub(super) fn fingerprint(&self) -> (usize, usize, usize, f64) {
        let sum = self
            .episodes
            .iter()
            .flat_map(|e| e.obs.iter().chain(&e.actions))
            .flatten();
        (
            self.len(),
            self.obs_dim,
            self.action_dim,
            sum.map(|&x| x as f64).sum(),
        )
    }

    /// Min/max normalizers over every observation and action of the set.
    pub fn fit_normalizers(&self) -> Result<Normalizers> {
        let obs = Normalizer::fit(
            self.episodes
                .iter()
                .flat_map(|e| e.obs.iter().map(|v| v.as_slice())),
        )?;
        let action = Normalizer::fit(
            self.episodes
                .iter()
                .flat_map(|e| e.actions.iter().map(|v| v.as_slice())),
        )?;
        Ok(Normalizers { obs, action })
    }

    /// The chunk of `horizon` actions starting at step `t` of episode `e`, end-padded.
    pub fn chunk(&self, e: usize, t: usize, horizon: usize) -> Option<Vec<&[f32]>> {
        let ep = self.episodes.get(e)?;
        let last = ep.actions.len().checked_sub(1)?;
        Some(
            (t..t + horizon)
                .map(|k| ep.actions[k.min(last)].as_slice())
                .collect(),
        )
    }
}
