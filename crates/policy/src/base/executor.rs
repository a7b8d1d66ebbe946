//! Receding-horizon execution of a chunked base policy: the per-episode queue that the episode
//! runner, the residual trainer and the flywheel's players step through.

use std::collections::VecDeque;

use super::{BaseActor, mix_seed};
use crate::{Error, Result};

/// Receding-horizon execution: plan a chunk, execute its first `n_action_steps` actions, re-plan.
#[derive(Debug, Clone)]
pub struct ChunkExecutor {
    n_action_steps: usize,
    seed: u64,
    planned: u64,
    queue: VecDeque<Vec<f32>>,
}

impl ChunkExecutor {
    pub fn new(n_action_steps: usize, seed: u64) -> Self {
        ChunkExecutor {
            n_action_steps: n_action_steps.max(1),
            seed,
            planned: 0,
            queue: VecDeque::new(),
        }
    }

    /// Drops the current chunk (new episode); chunk seeds restart from `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.seed = seed;
        self.planned = 0;
        self.queue.clear();
    }

    /// The action for this step, planning a new chunk at `obs` when the current one is used up.
    pub fn next_action(&mut self, base: &dyn BaseActor, obs: &[f32]) -> Result<Vec<f32>> {
        if let Some(seed) = self.wants_chunk() {
            self.fill(base.act_chunk(obs, seed)?)?;
        }
        self.pop()
    }

    /// The seed of the chunk to plan before the next [`ChunkExecutor::pop`], when the current one
    /// is used up: the episode runner plans every environment that wants one in one batch.
    pub fn wants_chunk(&self) -> Option<u64> {
        self.queue
            .is_empty()
            .then(|| mix_seed(self.seed, self.planned))
    }

    /// Takes the chunk planned with the seed [`ChunkExecutor::wants_chunk`] gave.
    pub fn fill(&mut self, chunk: Vec<Vec<f32>>) -> Result<()> {
        if chunk.is_empty() {
            return Err(Error::Invalid("base policy returned an empty chunk".into()));
        }
        if chunk.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::Invalid(
                "base policy returned non-finite actions".into(),
            ));
        }
        self.planned += 1;
        self.queue
            .extend(chunk.into_iter().take(self.n_action_steps));
        Ok(())
    }

    /// The next action of the current chunk.
    pub fn pop(&mut self) -> Result<Vec<f32>> {
        self.queue
            .pop_front()
            .ok_or_else(|| Error::Invalid("empty action queue (plan a chunk first)".into()))
    }
}
