//! The residual policy `π_res` of each flywheel iteration: SAC on top of the frozen base policy,
//! executing `ã = a_base + α·Δa` with progressive exploration (Yuan et al., policy decorator).
//! The trainer collects data through the episode runner (several environments in lockstep),
//! feeds one replay buffer, and checkpoints at episode-round boundaries so that a killed job resumes exactly.

mod checkpoint;
mod collect;
mod config;
mod eval;
mod net;
mod policy;
mod trainer;

pub use crate::base::BaseActor;
pub use crate::bench::bench_residual_update_ms;
pub use config::{ResidualConfig, exploration_probability, success_bonus};
pub use eval::{Combined, EvalReport, evaluate};
pub use policy::ResidualPolicy;
pub use trainer::{Counters, ResidualProgress, ResidualTrainer, train_residual};
