//! What the episode runner needs from a simulator: flat observation and action vectors in
//! `dexfly_core::Layout` order, a seeded reset and a step, each failing with an [`EnvError`].
//! The flywheel's `SimEnv` implements it for the real tasks; [`PointReach`] is a tiny pure-Rust
//! task that makes SAC testable in seconds.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One environment transition.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    pub obs: Vec<f32>,
    pub reward: f32,
    /// The task's success test held at this step. A successful `done` ends the episode as a true
    /// terminal (no bootstrapping); any other `done` is treated as a time limit.
    pub success: bool,
    pub done: bool,
}

/// Why an environment could not start or continue an episode. The episode runner ends that
/// episode (a failure) and goes on with the others.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EnvError {
    #[error("reset failed: {0}")]
    Reset(String),
    #[error("step failed: {0}")]
    Step(String),
    #[error("action has {got} values, the environment takes {expected}")]
    ActionDim { expected: usize, got: usize },
    /// A step without a live episode: before the first reset, or after an error ended it.
    #[error("no episode to step (reset first)")]
    NotReset,
}

/// A simulated task seen as flat vectors (`Layout::obs_dim` / `Layout::action_dim` long).
pub trait Environment {
    fn obs_dim(&self) -> usize;
    fn action_dim(&self) -> usize;
    /// Called by the episode runner before [`Environment::reset`] with the index (in the
    /// runner's `specs`) of the episode this environment plays next. An environment whose
    /// episodes differ by more than the seed (the flywheel's one world per job) picks it here;
    /// by default nothing happens.
    fn prepare(&mut self, _episode: usize) {}
    /// Starts a new episode; the same seed must give the same episode.
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError>;
    fn step(&mut self, action: &[f32]) -> Result<StepResult, EnvError>;
}

/// Boxes and `&mut` borrows of an environment are environments too (the runner takes
/// `&mut [E]` of either).
macro_rules! forward_environment {
    ($($ty:ty),*) => {$(
        impl<T: Environment + ?Sized> Environment for $ty {
            fn obs_dim(&self) -> usize {
                (**self).obs_dim()
            }
            fn action_dim(&self) -> usize {
                (**self).action_dim()
            }
            fn prepare(&mut self, episode: usize) {
                (**self).prepare(episode)
            }
            fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
                (**self).reset(seed)
            }
            fn step(&mut self, action: &[f32]) -> Result<StepResult, EnvError> {
                (**self).step(action)
            }
        }
    )*};
}

forward_environment!(Box<T>, &mut T);

/// A 2-D point-mass reaching task with a hidden per-object grasp offset.
///
/// obs = `[p, g, p − g, one-hot(kind)]` (2-D each), action = absolute target position. The point
/// moves toward the target by at most `max_step` per step. Success is resting (moving less than
/// `tolerance / 2` in a step) within `tolerance` of `g + offset[kind]`. The scripted base ([`PointReach::scripted_chunk`]) aims at `g`, which is
/// right for kind 0 and a few centimetres off for the others, so only a residual that reads the
/// object kind can fix it: the same structure as a base policy meeting a new object.
#[derive(Debug, Clone)]
pub struct PointReach {
    pub offsets: Vec<[f32; 2]>,
    pub max_step: f32,
    pub tolerance: f32,
    /// The point starts uniformly within ±this of the nominal object position.
    pub start_spread: f32,
    pub horizon: usize,
    pos: [f32; 2],
    goal: [f32; 2],
    kind: usize,
    t: usize,
}

impl Default for PointReach {
    fn default() -> Self {
        PointReach {
            offsets: vec![[0.0, 0.0], [0.04, 0.0], [0.0, -0.04], [-0.03, 0.03]],
            max_step: 0.1,
            tolerance: 0.02,
            start_spread: 0.15,
            horizon: 12,
            pos: [0.0; 2],
            goal: [0.0; 2],
            kind: 0,
            t: 0,
        }
    }
}

impl PointReach {
    pub fn new() -> Self {
        Self::default()
    }

    fn target(&self) -> [f32; 2] {
        let o = self.offsets[self.kind];
        [self.goal[0] + o[0], self.goal[1] + o[1]]
    }

    fn distance(&self) -> f32 {
        let t = self.target();
        ((self.pos[0] - t[0]).powi(2) + (self.pos[1] - t[1]).powi(2)).sqrt()
    }

    fn obs(&self) -> Vec<f32> {
        let rel = [self.pos[0] - self.goal[0], self.pos[1] - self.goal[1]];
        let mut o = vec![
            self.pos[0],
            self.pos[1],
            self.goal[0],
            self.goal[1],
            rel[0],
            rel[1],
        ];
        o.extend((0..self.offsets.len()).map(|k| if k == self.kind { 1.0 } else { 0.0 }));
        o
    }

    /// The scripted base: a chunk of `horizon` targets at the object's nominal position `g`,
    /// read from obs[2..4]. Returns an empty chunk for an obs that is too short.
    pub fn scripted_chunk(obs: &[f32], horizon: usize) -> Vec<Vec<f32>> {
        match obs.get(2..4) {
            Some(g) => vec![g.to_vec(); horizon],
            None => Vec::new(),
        }
    }
}

impl Environment for PointReach {
    fn obs_dim(&self) -> usize {
        6 + self.offsets.len()
    }

    fn action_dim(&self) -> usize {
        2
    }

    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        self.goal = [rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)];
        let s = self.start_spread.abs().max(1e-6);
        self.pos = [
            self.goal[0] + rng.random_range(-s..s),
            self.goal[1] + rng.random_range(-s..s),
        ];
        self.kind = rng.random_range(0..self.offsets.len().max(1));
        self.t = 0;
        Ok(self.obs())
    }

    fn step(&mut self, action: &[f32]) -> Result<StepResult, EnvError> {
        let &[x, y] = action else {
            return Err(EnvError::ActionDim {
                expected: 2,
                got: action.len(),
            });
        };
        let a = [x, y];
        let d = [a[0] - self.pos[0], a[1] - self.pos[1]];
        let n = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let s = if n > self.max_step {
            self.max_step / n
        } else {
            1.0
        };
        let mut moved = 0.0;
        if s.is_finite() && n.is_finite() {
            self.pos = [self.pos[0] + d[0] * s, self.pos[1] + d[1] * s];
            moved = n * s;
        }
        self.t += 1;
        let dist = self.distance();
        // Success means coming to rest at the target, like a grasp that must close and hold:
        // merely passing through it on the way to the nominal position does not count.
        let success = dist < self.tolerance && moved < 0.5 * self.tolerance;
        // Negative per-step reward: finishing early is always better than lingering.
        let reward = -10.0 * dist;
        Ok(StepResult {
            obs: self.obs(),
            reward,
            success,
            done: success || self.t >= self.horizon,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripted_base_succeeds_only_for_kind_zero() {
        let mut env = PointReach::new();
        let mut by_kind = [(0usize, 0usize); 4];
        for seed in 0..200 {
            let mut obs = env.reset(seed).unwrap();
            let kind = env.kind;
            let success = loop {
                let a = PointReach::scripted_chunk(&obs, 1).remove(0);
                let r = env.step(&a).unwrap();
                obs = r.obs;
                if r.done {
                    break r.success;
                }
            };
            by_kind[kind].0 += 1;
            by_kind[kind].1 += usize::from(success);
        }
        assert_eq!(
            by_kind[0].0, by_kind[0].1,
            "kind 0 is the base's home object"
        );
        for (n, s) in &by_kind[1..] {
            assert!(*n > 0 && *s == 0);
        }
    }

    #[test]
    fn reset_is_seeded() {
        let mut a = PointReach::new();
        let mut b = PointReach::new();
        assert_eq!(a.reset(7), b.reset(7));
        assert_ne!(a.reset(7), a.reset(8));
        assert_eq!(
            a.step(&[0.0]),
            Err(EnvError::ActionDim {
                expected: 2,
                got: 1
            })
        );
    }
}
