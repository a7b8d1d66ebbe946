//! Integration tests of the policy crate: the diffusion base policy learns and round-trips, SAC
//! improves on a wrong base in the toy task, and checkpoints resume exactly.

use dexfly_policy::{
    BaseActor, BaseConfig, BaseDataset, BasePolicy, ChunkExecutor, Environment, Episode,
    PointReach, ResidualConfig, ResidualTrainer, Result, evaluate, exploration_probability,
    residual_success_bonus, train_residual,
};

fn threads() {
    // cargo runs tests in parallel on 2 cores: one torch thread per test.
    dexfly_policy::set_torch_threads(1);
}

fn demo_episodes() -> Vec<Episode> {
    (0..2)
        .map(|e| {
            let sign = if e == 0 { -1.0f32 } else { 1.0 };
            let n = 30;
            Episode {
                obs: (0..n)
                    .map(|t| vec![t as f32 / n as f32, sign, 0.5])
                    .collect(),
                actions: (0..n)
                    .map(|t| {
                        let x = t as f32 / n as f32;
                        vec![(std::f32::consts::PI * x).sin() * sign, 0.3 * sign + x]
                    })
                    .collect(),
            }
        })
        .collect()
}

fn overfit_config() -> BaseConfig {
    BaseConfig {
        steps: 1500,
        batch_size: 64,
        warmup_steps: 50,
        lr: 3e-3,
        log_every: 100,
        ..BaseConfig::smoke()
    }
}

#[test]
fn diffusion_policy_overfits_demos_and_round_trips() -> Result<()> {
    threads();
    let data = BaseDataset::from_episodes(demo_episodes())?;
    let cfg = overfit_config();
    let mut curve = Vec::new();
    let (policy, report) = BasePolicy::fit(&data, &cfg, &mut |p| curve.push(p.loss))?;
    assert_eq!(curve.len(), 15);
    assert!(
        report.final_loss < curve[0] * 0.5,
        "loss did not fall: {curve:?}"
    );
    // Actions span [-1, 1] (dim 0) and [-0.3, 1.27] (dim 1); an untrained policy is off by ~1.
    let (mut worst, mut sum, mut n) = (0f32, 0f32, 0usize);
    for (e, ep) in data.episodes().iter().enumerate() {
        for t in 0..ep.obs.len() {
            let chunk = policy.act(&ep.obs[t], (100 * e + t) as u64)?;
            let demo = data.chunk(e, t, cfg.horizon).unwrap();
            assert_eq!(chunk.len(), cfg.horizon);
            for (a, d) in chunk.iter().zip(&demo) {
                for (x, y) in a.iter().zip(d.iter()) {
                    worst = worst.max((x - y).abs());
                    sum += (x - y).abs();
                    n += 1;
                }
            }
        }
    }
    let mean = sum / n as f32;
    assert!(
        mean < 0.08 && worst < 0.4,
        "act() is off the demo chunks: mean {mean}, worst {worst}"
    );

    // Same seed → same chunk; save/load keeps it bit for bit.
    let obs = &data.episodes()[1].obs[7];
    assert_eq!(policy.act(obs, 5)?, policy.act(obs, 5)?);
    let dir = tempfile::tempdir().unwrap();
    policy.save(&dir.path().join("base"))?;
    let loaded = BasePolicy::load(&dir.path().join("base"))?;
    assert_eq!(loaded.act(obs, 5)?, policy.act(obs, 5)?);
    assert_eq!(loaded.trained_steps(), cfg.steps);
    // Saving again over an existing model replaces it.
    policy.save(&dir.path().join("base"))?;
    assert!(BasePolicy::load(&dir.path().join("base")).is_ok());
    Ok(())
}

#[test]
fn bad_shapes_are_errors_not_panics() -> Result<()> {
    threads();
    let data = BaseDataset::from_episodes(demo_episodes())?;
    let policy = BasePolicy::new(3, 2, data.fit_normalizers()?, &BaseConfig::smoke())?;
    assert!(policy.act(&[0.0, 1.0], 0).is_err());
    assert!(policy.act(&[0.0, f32::NAN, 1.0], 0).is_err());
    let ragged = vec![Episode {
        obs: vec![vec![0.0; 3], vec![0.0; 2]],
        actions: vec![vec![0.0; 2]; 2],
    }];
    assert!(BaseDataset::from_episodes(ragged).is_err());
    let uneven = vec![Episode {
        obs: vec![vec![0.0; 3]; 2],
        actions: vec![vec![0.0; 2]; 3],
    }];
    assert!(BaseDataset::from_episodes(uneven).is_err());
    assert!(BaseDataset::from_episodes(Vec::new()).is_err());
    let mut other = overfit_config();
    other.denoiser = dexfly_policy::DenoiserKind::Mlp {
        width: 8,
        blocks: 1,
        time_embed: 4,
    };
    let mut p = BasePolicy::new(3, 2, data.fit_normalizers()?, &BaseConfig::smoke())?;
    assert!(
        p.train(&data, &other, &mut |_| {}).is_err(),
        "architecture change is refused"
    );
    let wrong = BaseDataset::from_episodes(vec![Episode {
        obs: vec![vec![0.0; 4]],
        actions: vec![vec![0.0; 2]],
    }])?;
    assert!(p.train(&wrong, &BaseConfig::smoke(), &mut |_| {}).is_err());
    let mut envs: Vec<Box<dyn Environment + Send>> = vec![Box::new(PointReach::new())];
    let r = ResidualTrainer::new(
        5,
        2,
        dexfly_policy::Normalizers::identity(5, 2),
        &ResidualConfig::smoke(),
        None,
    )?;
    assert!(
        evaluate(&mut envs, &Scripted, r.policy(), 2, 0).is_err(),
        "obs_dim 8 vs 5"
    );
    Ok(())
}

/// A 2-layer, 32-wide transformer denoiser: the paper's family at a test's size.
fn small_transformer() -> dexfly_policy::DenoiserKind {
    dexfly_policy::DenoiserKind::Transformer {
        embed: 32,
        layers: 2,
        heads: 4,
        dropout: 0.1,
    }
}

#[test]
fn transformer_denoiser_trains() -> Result<()> {
    threads();
    let data = BaseDataset::from_episodes(demo_episodes())?;
    let cfg = BaseConfig {
        denoiser: small_transformer(),
        steps: 60,
        log_every: 30,
        ..overfit_config()
    };
    let (policy, report) = BasePolicy::fit(&data, &cfg, &mut |_| {})?;
    assert!(report.final_loss.is_finite() && report.loss_curve[1].1 < report.loss_curve[0].1 * 1.5);
    let chunk = policy.act(&data.episodes()[0].obs[0], 1)?;
    assert_eq!(chunk.len(), 8);
    assert!(chunk.iter().flatten().all(|x| x.is_finite()));
    Ok(())
}

#[test]
fn chunk_executor_replans_every_n_steps() -> Result<()> {
    struct Counting(std::cell::Cell<usize>);
    impl BaseActor for Counting {
        fn act_chunk(&self, _obs: &[f32], _seed: u64) -> Result<Vec<Vec<f32>>> {
            self.0.set(self.0.get() + 1);
            Ok((0..8).map(|k| vec![k as f32]).collect())
        }
    }
    let base = Counting(std::cell::Cell::new(0));
    let mut ex = ChunkExecutor::new(4, 0);
    let acts: Vec<f32> = (0..10)
        .map(|_| ex.next_action(&base, &[0.0]).unwrap()[0])
        .collect();
    assert_eq!(acts, vec![0.0, 1.0, 2.0, 3.0, 0.0, 1.0, 2.0, 3.0, 0.0, 1.0]);
    assert_eq!(base.0.get(), 3);
    Ok(())
}

#[test]
fn progressive_exploration_schedule() {
    let p = |s| exploration_probability(s, 1_500, 10_000);
    assert_eq!(p(0), 0.0);
    assert_eq!(p(1_499), 0.0);
    assert_eq!(p(1_500), 0.0);
    assert!((p(5_750) - 0.5).abs() < 1e-12);
    assert_eq!(p(10_000), 1.0);
    assert_eq!(p(50_000), 1.0);
    let cfg = ResidualConfig::paper();
    assert_eq!(
        (cfg.exploration_start, cfg.exploration_full),
        (1_500, 10_000)
    );
    assert_eq!(cfg.updates_per_round(), 1, "5 transitions × UTD 0.2");
}

#[test]
fn the_success_bonus_is_the_value_of_the_best_reward_forever() {
    // r_max / (1 − γ) = Σ γ^k r_max: grasp's 21 per step at γ = 0.97 is worth 700.
    assert!((residual_success_bonus(21.0, 0.97) - 700.0).abs() < 1e-9);
    let forever: f64 = (0..10_000).map(|k| 21.0 * 0.97f64.powi(k)).sum();
    assert!((residual_success_bonus(21.0, 0.97) - forever).abs() < 1e-6);
    assert_eq!(
        residual_success_bonus(21.0, 1.0),
        0.0,
        "undiscounted: no finite bonus"
    );
    assert_eq!(residual_success_bonus(-3.0, 0.9), 0.0);
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let cfg = ResidualConfig {
            success_bonus: bad,
            ..ResidualConfig::smoke()
        };
        assert!(cfg.validate().is_err(), "success_bonus {bad} accepted");
    }
    // Configs saved before the field existed still load (it defaults to 0).
    let mut v = serde_json::to_value(ResidualConfig::smoke()).unwrap();
    v.as_object_mut().unwrap().remove("success_bonus");
    let old: ResidualConfig = serde_json::from_value(v).unwrap();
    assert_eq!(old.success_bonus, 0.0);
}

#[test]
fn an_untrained_residual_is_exactly_the_base() -> Result<()> {
    let env = PointReach::new();
    let (o, a) = (env.obs_dim(), env.action_dim());
    let norm = dexfly_policy::Normalizers::identity(o, a);
    let policy = dexfly_policy::ResidualPolicy::new(o, a, norm, &ResidualConfig::smoke())?;
    let obs = PointReach::new().reset(5).unwrap();
    assert!(policy.residual(&obs)?.iter().all(|d| *d == 0.0));
    assert_eq!(policy.combine(&obs, &[0.1, 0.2])?, vec![0.1, 0.2]);
    Ok(())
}

#[test]
fn plain_sac_without_the_pull_toward_the_base_learns_the_toy_task_too() -> Result<()> {
    threads();
    let cfg = ResidualConfig {
        seed: 11,
        residual_penalty: 0.0,
        ..ResidualConfig::smoke()
    };
    assert!(ResidualConfig::smoke().residual_penalty > 0.0);
    let (_, report) = train_residual(&mut toy_envs(2), &Scripted, &cfg, None, &mut |_| {})?;
    assert!(
        report.combined_success_rate >= report.base_success_rate + 0.3,
        "combined {} vs base {}",
        report.combined_success_rate,
        report.base_success_rate
    );
    Ok(())
}

/// The toy task's scripted base: aims at the nominal object position, wrong for kinds 1–3.
struct Scripted;

impl BaseActor for Scripted {
    fn act_chunk(&self, obs: &[f32], _seed: u64) -> Result<Vec<Vec<f32>>> {
        Ok(PointReach::scripted_chunk(obs, 8))
    }
}

fn toy_envs(n: usize) -> Vec<Box<dyn Environment + Send>> {
    (0..n)
        .map(|_| Box::new(PointReach::new()) as Box<dyn Environment + Send>)
        .collect()
}

#[test]
fn sac_residual_beats_the_base_on_the_toy_task() -> Result<()> {
    threads();
    let mut envs = toy_envs(2);
    let cfg = ResidualConfig {
        seed: 11,
        ..ResidualConfig::smoke()
    };
    assert_eq!(cfg.total_steps, 1_200);
    let t0 = std::time::Instant::now();
    let mut last = None;
    let (policy, report) = train_residual(&mut envs, &Scripted, &cfg, None, &mut |p| {
        last = Some(p.clone())
    })?;
    let last = last.unwrap();
    eprintln!("{report:?} in {:.1}s; {last:?}", t0.elapsed().as_secs_f64());
    assert!(last.counters.env_steps >= cfg.total_steps);
    assert!(
        report.base_success_rate < 0.5,
        "base is only right for one kind of four"
    );
    assert!(
        report.combined_success_rate >= report.base_success_rate + 0.3,
        "combined {} vs base {}",
        report.combined_success_rate,
        report.base_success_rate
    );
    assert!(report.mean_rnr > 0.0 && report.mean_rnr < 1.0);
    // The saved residual policy applies the same correction.
    let dir = tempfile::tempdir().unwrap();
    policy.save(&dir.path().join("res"))?;
    let loaded = dexfly_policy::ResidualPolicy::load(&dir.path().join("res"))?;
    let obs = PointReach::new().reset(3).unwrap();
    assert_eq!(
        loaded.combine(&obs, &[0.1, 0.2])?,
        policy.combine(&obs, &[0.1, 0.2])?
    );
    Ok(())
}

#[test]
fn checkpoint_resume_reproduces_the_uninterrupted_run() -> Result<()> {
    threads();
    let cfg = ResidualConfig {
        hidden: vec![32, 32],
        batch_size: 64,
        total_steps: 600,
        learning_starts: 50,
        exploration_start: 50,
        exploration_full: 200,
        checkpoint_every_episodes: 6,
        // Smaller than the run and a few segments long: exercises wrap-around and hard links.
        buffer_capacity: 400,
        buffer_segment: 64,
        seed: 5,
        ..ResidualConfig::smoke()
    };
    let (o, a) = (PointReach::new().obs_dim(), 2);
    let norm = || dexfly_policy::Normalizers::identity(o, a);

    let mut whole = ResidualTrainer::new(o, a, norm(), &cfg, None)?;
    whole.run(&mut toy_envs(2), &Scripted, &mut |_| {})?;

    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ckpt");
    let mut first = ResidualTrainer::new(o, a, norm(), &cfg, Some(root.clone()))?;
    first.run_until(&mut toy_envs(2), &Scripted, 300, &mut |_| {})?;
    let killed_at = first.counters().clone();
    drop(first); // the "kill": everything after the last periodic checkpoint is lost
    // Debris of a checkpoint that was being written when the process died is ignored.
    std::fs::create_dir_all(root.join(".ckpt-000000000999.tmp-1")).unwrap();
    std::fs::write(root.join(".ckpt-000000000999.tmp-1/trainer.json"), b"{").unwrap();

    let mut resumed = ResidualTrainer::resume(&root)?;
    let from = resumed.counters().clone();
    assert!(
        from.env_steps > 0 && from.env_steps <= killed_at.env_steps,
        "{from:?} vs {killed_at:?}"
    );
    assert!(from.grad_steps > 0 && resumed.replay_len() > 0);
    resumed.run(&mut toy_envs(2), &Scripted, &mut |_| {})?;
    let (c, w) = (resumed.counters(), whole.counters());
    assert_eq!(
        (c.env_steps, c.episodes, c.grad_steps, c.rounds),
        (w.env_steps, w.episodes, w.grad_steps, w.rounds)
    );
    assert!(c.env_steps >= cfg.total_steps);
    assert_eq!(
        resumed.policy().weights()?,
        whole.policy().weights()?,
        "resume is bit-exact"
    );
    assert_eq!(resumed.entropy_coef(), whole.entropy_coef());

    // One published checkpoint remains; train_residual on it resumes a finished run (no more
    // training) and refuses a different config.
    let ckpts: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.starts_with("ckpt-"))
        .collect();
    assert_eq!(ckpts.len(), 1, "{ckpts:?}");
    let cfg_eval = ResidualConfig {
        eval_episodes: 4,
        ..cfg.clone()
    };
    assert!(
        train_residual(
            &mut toy_envs(1),
            &Scripted,
            &cfg_eval,
            Some(&root),
            &mut |_| {}
        )
        .is_err()
    );
    let mut last = None;
    let (policy, report) =
        train_residual(&mut toy_envs(2), &Scripted, &cfg, Some(&root), &mut |p| {
            last = Some(p.clone())
        })?;
    assert_eq!(last.unwrap().counters.env_steps, w.env_steps);
    assert_eq!(policy.weights()?, whole.policy().weights()?);
    assert_eq!(report.episodes, cfg.eval_episodes);
    Ok(())
}

#[test]
fn base_training_resumes_after_a_kill() -> Result<()> {
    threads();
    let data = BaseDataset::from_episodes(demo_episodes())?;
    let cfg = BaseConfig {
        steps: 160,
        log_every: 20,
        ..overfit_config()
    };
    let (whole, whole_report) = BasePolicy::fit(&data, &cfg, &mut |_| {})?;

    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("base-ckpt");
    // Kill the run at step 100 from inside its progress callback; checkpoints every 40 steps,
    // so steps 81..100 are lost and redone.
    let killed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        BasePolicy::fit_resumable(&data, &cfg, &root, 40, &mut |p| {
            if p.step == 100 {
                panic!("simulated kill at step 100");
            }
        })
    }));
    assert!(killed.is_err());
    let mut steps = Vec::new();
    let (resumed, report) =
        BasePolicy::fit_resumable(&data, &cfg, &root, 40, &mut |p| steps.push(p.step))?;
    assert_eq!(
        steps,
        vec![100, 120, 140, 160],
        "continues after the step-80 checkpoint"
    );
    assert_eq!(report.loss_curve, whole_report.loss_curve);
    assert_eq!(resumed.trained_steps(), cfg.steps);
    let obs = &data.episodes()[0].obs[4];
    assert_eq!(
        resumed.act(obs, 3)?,
        whole.act(obs, 3)?,
        "resume is bit-exact"
    );
    // Other data or another config is refused rather than silently mixed in.
    let other = BaseConfig {
        lr: 1e-4,
        ..cfg.clone()
    };
    assert!(BasePolicy::fit_resumable(&data, &other, &root, 40, &mut |_| {}).is_err());
    Ok(())
}

/// Observations of a 100-dim task (the size of a real layout), varied per row.
fn obs_rows(n: usize, dim: usize) -> Vec<Vec<f32>> {
    (0..n)
        .map(|r| {
            (0..dim)
                .map(|k| ((r * 31 + k * 7) as f32 * 0.37).sin() * (1.0 + r as f32))
                .collect()
        })
        .collect()
}

/// Every row of a batched call equals the same row planned alone, bit for bit, at any batch
/// size and position, for both denoisers and the residual's correction: the property that
/// makes lockstep evaluation independent of its batch size (the episode runner's and the
/// flywheel's tests check it end to end).
#[test]
fn batched_inference_equals_one_row_at_a_time() -> Result<()> {
    threads();
    let (o, a) = (100usize, 24usize);
    let norm = || dexfly_policy::Normalizers::identity(o, a);
    let transformer = BaseConfig {
        denoiser: small_transformer(),
        ..BaseConfig::smoke()
    };
    let obs = obs_rows(33, o);
    for cfg in [BaseConfig::paper(), transformer] {
        let policy = BasePolicy::new(o, a, norm(), &cfg)?;
        let alone: Vec<_> = obs
            .iter()
            .enumerate()
            .map(|(r, x)| policy.act(x, 1000 + r as u64))
            .collect::<Result<_>>()?;
        for n in [2usize, 5, 33] {
            // Rows in reverse order, so every row also changes position.
            let rows: Vec<&[f32]> = obs[..n].iter().rev().map(Vec::as_slice).collect();
            let seeds: Vec<u64> = (0..n as u64).rev().map(|r| 1000 + r).collect();
            let batch = policy.act_chunks(&rows, &seeds)?;
            for (k, chunk) in batch.iter().enumerate() {
                assert_eq!(chunk, &alone[n - 1 - k], "batch {n}, row {k}");
            }
        }
        assert_ne!(
            alone[0], alone[1],
            "rows must differ for the test to mean anything"
        );
    }
    let residual = dexfly_policy::ResidualPolicy::new(o, a, norm(), &ResidualConfig::paper())?;
    let alone: Vec<_> = obs
        .iter()
        .map(|x| residual.residual(x))
        .collect::<Result<_>>()?;
    let rows: Vec<&[f32]> = obs.iter().map(Vec::as_slice).collect();
    assert_eq!(residual.residuals(&rows)?, alone);
    assert!(
        residual
            .combine_rows(&rows[..2], &[&[0.0; 24][..]])
            .is_err(),
        "2 observations for 1 base action"
    );
    Ok(())
}
