//! Wall-clock figures of the learning half for BENCHMARKS.md: base training throughput, DDIM
//! inference latency and the SAC update cost. `examples/bench.rs` and `dexfly bench policy` print
//! them; nothing in training or evaluation calls this module.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::Result;
use crate::base::{BaseConfig, BaseDataset, BasePolicy, Episode, Trainer};
use crate::normalize::Normalizers;
use crate::replay::Transition;
use crate::residual::{ResidualConfig, ResidualTrainer};

/// Training throughput (steps/s) and single-observation inference latency (ms per 16-step DDIM
/// chunk) of the `paper()` base policy at the real tasks' sizes (obs 100, action 24), on this
/// machine with the current torch thread setting.
pub fn bench_figures() -> Result<(f64, f64)> {
    let (obs_dim, action_dim) = (100, 24);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let episodes = (0..4)
        .map(|_| Episode {
            obs: (0..200)
                .map(|_| (0..obs_dim).map(|_| rng.random_range(-1.0..1.0)).collect())
                .collect(),
            actions: (0..200)
                .map(|_| {
                    (0..action_dim)
                        .map(|_| rng.random_range(-1.0..1.0))
                        .collect()
                })
                .collect(),
        })
        .collect();
    let data = BaseDataset::from_episodes(episodes)?;
    let cfg = BaseConfig::paper();
    let mut policy = BasePolicy::new(obs_dim, action_dim, data.fit_normalizers()?, &cfg)?;
    let mut trainer = Trainer::new(&policy, &data, &cfg)?;
    for s in 0..10 {
        trainer.step(&mut policy, s)?;
    }
    let n = 100;
    let t0 = Instant::now();
    for s in 0..n {
        trainer.step(&mut policy, 10 + s)?;
    }
    let steps_per_s = n as f64 / t0.elapsed().as_secs_f64();
    let obs: Vec<f32> = vec![0.1; obs_dim];
    for s in 0..3 {
        policy.act(&obs, s)?;
    }
    let m = 50;
    let t0 = Instant::now();
    for s in 0..m {
        policy.act(&obs, s)?;
    }
    let infer_ms = t0.elapsed().as_secs_f64() * 1e3 / m as f64;
    Ok((steps_per_s, infer_ms))
}

/// Milliseconds per 16-step DDIM call of the `paper()` base planning `rows` observations at
/// once (each row its own seed and computed on its own, as the episode runner calls it), next
/// to the same rows planned one call each: `(batched, one at a time)`.
pub fn bench_batched_inference_ms(rows: usize) -> Result<(f64, f64)> {
    let (obs_dim, action_dim) = (100, 24);
    let policy = BasePolicy::new(
        obs_dim,
        action_dim,
        Normalizers::identity(obs_dim, action_dim),
        &BaseConfig::paper(),
    )?;
    let obs: Vec<Vec<f32>> = (0..rows)
        .map(|r| (0..obs_dim).map(|k| ((r + k) as f32 * 0.1).sin()).collect())
        .collect();
    let views: Vec<&[f32]> = obs.iter().map(Vec::as_slice).collect();
    let seeds: Vec<u64> = (0..rows as u64).collect();
    policy.act_rows(&views, &seeds)?;
    let reps = 10;
    let t0 = Instant::now();
    for _ in 0..reps {
        policy.act_rows(&views, &seeds)?;
    }
    let batched = t0.elapsed().as_secs_f64() * 1e3 / reps as f64;
    let t0 = Instant::now();
    for _ in 0..reps {
        for (o, s) in views.iter().zip(&seeds) {
            policy.act(o, *s)?;
        }
    }
    let alone = t0.elapsed().as_secs_f64() * 1e3 / reps as f64;
    Ok((batched, alone))
}

/// Milliseconds per SAC update (critics + actor + entropy + targets) of the `paper()` config at
/// the given sizes, measured on a buffer of random transitions.
pub fn bench_residual_update_ms(obs_dim: usize, action_dim: usize) -> Result<f64> {
    let cfg = ResidualConfig::paper();
    let mut t = ResidualTrainer::new(
        obs_dim,
        action_dim,
        Normalizers::identity(obs_dim, action_dim),
        &cfg,
        None,
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut v = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-1.0..1.0)).collect() };
    for _ in 0..4 * cfg.batch_size {
        let (o, b, act, no, nb) = (
            v(obs_dim),
            v(action_dim),
            v(action_dim),
            v(obs_dim),
            v(action_dim),
        );
        t.buffer.push(&Transition {
            obs: &o,
            base: &b,
            action: &act,
            reward: 0.0,
            mask: 1.0,
            next_obs: &no,
            next_base: &nb,
        })?;
    }
    t.update()?;
    let n = 10;
    let start = Instant::now();
    for _ in 0..n {
        t.update()?;
    }
    Ok(start.elapsed().as_secs_f64() * 1e3 / n as f64)
}
