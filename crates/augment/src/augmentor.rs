//! The `Augmentor`: A_EP end to end. Resolve the scenario space, sample scenarios, and for each
//! attempt pick a source, edit its actions for the scenario, simulate them in a fresh world and
//! keep the successes (finite mode); with a target, top up with fresh scenarios in rounds until
//! it is reached or the attempt cap is; then downsample and write the dataset.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use dexfly_core::{EnvId, ObjectId, Pose, PoseId, Scenario, Source, Task};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::{
    ActionReplay, Episode, EpisodeLimits, Provenance, run_episode, to_trajectory,
};
use dexfly_sim::tasks::FailureKind;
use dexfly_sim::world::{SimConfig, SimWorld, from_rpose};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::config::{AugmentConfig, PoseJitter};
use crate::finite::{self, Fill, FiniteMode, Next, Stopped};
use crate::output::{self, Manifest, ManifestFile, ManifestSource};
use crate::sampler::{Sampling, ScenarioSampler, ScenarioSpec};
use crate::seeds::{Stream, derive};
use crate::source::{self, SourceDemo};
use crate::transform::{add_noise, edit_actions, hold_last, reindexed_subtasks};
use crate::{Error, Result, curriculum};

/// One attempt, as written to `attempts.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AttemptRecord {
    pub scenario_index: usize,
    pub try_index: u32,
    pub object_id: ObjectId,
    pub env_id: EnvId,
    pub pose_id: PoseId,
    /// The object's initial pose actually used (after any jitter).
    pub object_pose: Pose,
    /// The second object's initial pose where the task has one (pour: the bowl); with the
    /// fields above, the attempt's whole scenario (what [`replay_attempt`] simulates again).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_pose: Option<Pose>,
    pub sim_seed: u64,
    /// Id of the source demo the attempt edited.
    pub source: String,
    pub success: bool,
    /// Why a failed attempt failed, in the success test's terms ("object lifted 0.12 m of
    /// 0.20 m while held"); absent for successes (and in records written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// The condition of the success test a failed attempt missed (`lift_short`, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure_kind: Option<FailureKind>,
    /// With `keep_failed`: the failed attempt's trajectory, relative to the output directory
    /// (`.failed/<scenario>-<try>.mcap`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failed_file: Option<String>,
    /// Control steps simulated.
    pub steps: u32,
    /// Id the trajectory has (successes only).
    pub trajectory_id: Option<String>,
    /// Whether it survived downsampling and was written to `trajectories/`.
    pub kept: bool,
    /// Wall-clock seconds of the attempt (not deterministic; everything else is).
    pub wall_s: f64,
}

/// Attempts and successes of one object.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObjectTally {
    pub object: ObjectId,
    pub category: String,
    pub attempts: usize,
    pub successes: usize,
}

/// Attempts and successes of one object category.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CategoryTally {
    pub category: String,
    pub objects: usize,
    pub attempts: usize,
    pub successes: usize,
}

/// The figures of a run. `objects`, `envs`, `poses` and `configs` count distinct values in the
/// written dataset (the paper's O, E, P and scenario count).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AugmentReport {
    pub task: Task,
    pub config_hash: String,
    /// Scenarios sampled (every round of a top-up).
    pub scenarios: usize,
    /// Whether the sample covers every object, env and pose given.
    pub coverage_complete: bool,
    pub attempts: usize,
    pub successes: usize,
    /// successes / attempts.
    pub generation_success_rate: f64,
    pub scenarios_ok: usize,
    /// Scenarios below `successes_per_scenario` after `max_tries`.
    pub scenarios_failed: usize,
    /// Trajectories written (after downsampling).
    pub trajectories: usize,
    pub objects: usize,
    pub envs: usize,
    pub poses: usize,
    pub configs: usize,
    /// Wall-clock seconds per successful attempt (`None` without successes).
    pub seconds_per_success: Option<f64>,
    pub wall_s: f64,
    pub per_object: Vec<ObjectTally>,
    pub per_category: Vec<CategoryTally>,
    pub warnings: Vec<String>,
    /// With a target: how it was filled (target, reached, attempts, cap, rounds, why the
    /// draws stopped). Absent without a target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill: Option<Fill>,
}

impl AugmentReport {
    /// The run in one sentence (the CLI's summary line and the service's report page): attempts,
    /// scenarios, trajectories with O/E/P and configurations, wall time.
    pub fn summary(&self) -> String {
        format!(
            "{}/{} attempts succeeded ({:.1} %), {}/{} scenarios ok, {} trajectories \
             (O={} E={} P={}, {} configs) in {:.1} s",
            self.successes,
            self.attempts,
            100.0 * self.generation_success_rate,
            self.scenarios_ok,
            self.scenarios,
            self.trajectories,
            self.objects,
            self.envs,
            self.poses,
            self.configs,
            self.wall_s,
        )
    }
}

/// A run's report with the per-attempt records and the written files.
#[derive(Debug, Clone, PartialEq)]
pub struct AugmentOutcome {
    pub report: AugmentReport,
    /// In (scenario, try) order.
    pub attempts: Vec<AttemptRecord>,
    pub files: Vec<ManifestFile>,
}

/// Progress snapshot, reported as each scenario finishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    pub scenarios_done: usize,
    pub scenarios_total: usize,
    pub attempts: usize,
    pub successes: usize,
}

/// A_EP over a set of source demos of one task.
#[derive(Debug)]
pub struct Augmentor<'a> {
    catalog: &'a Catalog,
    task: Task,
    sources: Vec<SourceDemo>,
    config: AugmentConfig,
    config_hash: String,
    sampler: ScenarioSampler,
    sampling: Sampling,
    scenarios: Vec<Scenario>,
}

/// What an attempt hands back to the collector.
#[derive(Debug)]
struct AttemptOut {
    record: AttemptRecord,
    written: Option<dexfly_dataset::WrittenFile>,
}

impl<'a> Augmentor<'a> {
    /// Validate the sources and the configuration, resolve the default factors (the first
    /// source's object, every environment, the first 10 poses) and sample the scenarios.
    pub fn new(
        catalog: &'a Catalog,
        task: Task,
        sources: Vec<SourceDemo>,
        mut config: AugmentConfig,
    ) -> Result<Self> {
        config.validate()?;
        let first = sources.first().ok_or(Error::NoSources)?;
        for s in &sources {
            if s.task() != task {
                return Err(Error::SourceTask {
                    source_id: s.id.clone(),
                    expected: task,
                    found: s.task(),
                });
            }
        }
        let defaults = curriculum::default_factors(catalog, task, &first.scenario().object_id);
        let f = &mut config.factors;
        if f.objects.is_empty() {
            f.objects = defaults.objects;
        }
        if f.envs.is_empty() {
            f.envs = defaults.envs;
        }
        if f.poses.is_empty() {
            f.poses = defaults.poses;
        }
        for o in &f.objects {
            let spec = catalog.object(o)?;
            if !spec.used_for(task) || spec.is_pour_target() {
                return Err(dexfly_sim::Error::ObjectNotForTask(o.to_string(), task).into());
            }
        }
        for &e in &f.envs {
            catalog.env(e)?;
        }
        for &p in &f.poses {
            catalog.pose(task, p)?;
        }
        let sampler =
            ScenarioSampler::new(&f.objects, &f.envs, &f.poses)?.excluding(&config.exclude);
        let sampling =
            sampler.sample(config.scenarios, derive(config.seed, Stream::Sampler, 0, 0))?;
        let scenarios = sampling
            .scenarios
            .iter()
            .map(|s| dexfly_sim::tasks::scenario(catalog, task, &s.object, s.env, s.pose))
            .collect::<dexfly_sim::Result<Vec<_>>>()?;
        let config_hash = config.hash();
        Ok(Augmentor {
            catalog,
            task,
            sources,
            config,
            config_hash,
            sampler,
            sampling,
            scenarios,
        })
    }

    /// The configuration with its factors resolved.
    pub fn config(&self) -> &AugmentConfig {
        &self.config
    }

    pub fn config_hash(&self) -> &str {
        &self.config_hash
    }

    pub fn sampling(&self) -> &Sampling {
        &self.sampling
    }

    /// The first round's scenarios placed on the table, in scenario-index order (a top-up
    /// appends fresh ones while it runs).
    pub fn scenarios(&self) -> &[Scenario] {
        &self.scenarios
    }

    pub fn sources(&self) -> &[SourceDemo] {
        &self.sources
    }

    /// Run and write everything under `out`; see [`Augmentor::run_detailed`].
    pub fn run(&self, out: &Path, progress: &(dyn Fn(&Progress) + Sync)) -> Result<AugmentReport> {
        Ok(self.run_detailed(out, progress)?.report)
    }

    /// Collect in finite mode, downsample, and write `trajectories/`, `attempts.jsonl` and
    /// `manifest.json` under `out` (which must not hold a finished run already).
    pub fn run_detailed(
        &self,
        out: &Path,
        progress: &(dyn Fn(&Progress) + Sync),
    ) -> Result<AugmentOutcome> {
        self.run_cancellable(out, progress, &|| false)
    }

    /// [`Augmentor::run_detailed`] with a cancellation check, polled before every attempt: once
    /// it returns true the run stops with [`Error::Canceled`] and publishes nothing.
    pub fn run_cancellable(
        &self,
        out: &Path,
        progress: &(dyn Fn(&Progress) + Sync),
        cancel: &(dyn Fn() -> bool + Sync),
    ) -> Result<AugmentOutcome> {
        let t0 = Instant::now();
        output::prepare(out)?;
        // The sources beside the output, so a failed attempt can be simulated again from its
        // record alone (`replay_attempt`).
        for src in &self.sources {
            let path = out.join(output::source_rel_path(&src.id));
            if !path.exists() {
                dexfly_dataset::write_trajectory(&path, &src.trajectory)?;
            }
        }
        let mode = FiniteMode {
            max_tries: self.config.max_tries,
            successes_per_scenario: self.config.successes_per_scenario,
        };
        let (done, attempts, successes) = (
            AtomicUsize::new(0),
            AtomicUsize::new(0),
            AtomicUsize::new(0),
        );
        let mut scenarios: Vec<Scenario> = self.scenarios.clone();
        let mut specs: Vec<ScenarioSpec> = self.sampling.scenarios.clone();
        let mut outcomes = Vec::new();
        let (mut from, mut rounds, mut fill_stop) = (0, 0, None);
        // Rounds: the sample, then (with a target) fresh scenarios while it is missed. Every
        // decision depends on counts only, so the rounds are the same on any thread count.
        loop {
            let round = &scenarios[from..];
            let total = scenarios.len();
            let got = finite::collect(
                round.len(),
                mode,
                self.config.resolved_threads(),
                |s, t| {
                    if cancel() {
                        return Err(crate::Error::Canceled);
                    }
                    self.attempt(from + s, &round[s], t, out)
                        .map(|a| (a.record.success, a))
                },
                |o| {
                    let n_ok = o.attempts.iter().filter(|a| a.success).count();
                    progress(&Progress {
                        scenarios_done: done.fetch_add(1, Ordering::Relaxed) + 1,
                        scenarios_total: total,
                        attempts: attempts.fetch_add(o.attempts.len(), Ordering::Relaxed)
                            + o.attempts.len(),
                        successes: successes.fetch_add(n_ok, Ordering::Relaxed) + n_ok,
                    });
                },
            )?;
            outcomes.extend(got);
            rounds += 1;
            let Some(target) = self.config.target else {
                break;
            };
            let n_attempts = outcomes.iter().map(|o| o.attempts.len()).sum();
            let n_ok = outcomes.iter().map(|o| o.successes as usize).sum();
            let cap = self.config.attempt_cap();
            let k = match finite::next_round(target, cap, mode, total, n_attempts, n_ok) {
                Next::Stop(why) => {
                    fill_stop = Some(why);
                    break;
                }
                Next::Draw(k) => k,
            };
            let seed = derive(self.config.seed, Stream::Sampler, rounds as u64, 0);
            let fresh = self.sampler.sample_fresh(k, seed, &specs);
            if fresh.is_empty() {
                fill_stop = Some(Stopped::Space);
                break;
            }
            from = scenarios.len();
            for f in fresh {
                let sc =
                    dexfly_sim::tasks::scenario(self.catalog, self.task, &f.object, f.env, f.pose)?;
                scenarios.push(sc);
                specs.push(f);
            }
        }
        let scenarios_ok = outcomes.iter().filter(|o| o.ok).count();
        let scenarios_failed = outcomes.len() - scenarios_ok;
        let mut all: Vec<AttemptOut> = outcomes
            .into_iter()
            .flat_map(|o| o.attempts.into_iter().map(|a| a.value))
            .collect();

        // Downsample over every success, in (scenario, try) order.
        let success_idx: Vec<usize> = (0..all.len()).filter(|&i| all[i].record.success).collect();
        let keep = finite::downsample(
            success_idx.len(),
            self.config.target,
            derive(self.config.seed, Stream::Downsample, 0, 0),
        );
        let mut files = Vec::with_capacity(keep.len());
        for k in keep {
            let a = &mut all[success_idx[k]];
            a.record.kept = true;
            let (Some(id), Some(w)) = (&a.record.trajectory_id, &a.written) else {
                continue;
            };
            output::publish(out, id)?;
            files.push(ManifestFile {
                id: id.clone(),
                path: output::final_rel_path(id),
                size_bytes: w.size_bytes,
                sha256: w.sha256.clone(),
                scenario_index: a.record.scenario_index,
                try_index: a.record.try_index,
                object_id: a.record.object_id.to_string(),
                env_id: a.record.env_id.0,
                pose_id: a.record.pose_id.0,
                sim_seed: a.record.sim_seed,
                parent: a.record.source.clone(),
            });
        }
        output::finish(out)?;
        let records: Vec<AttemptRecord> = all.into_iter().map(|a| a.record).collect();
        let fill = fill_stop.map(|stopped| Fill {
            target: self.config.target.unwrap_or(0),
            reached: records.iter().filter(|r| r.kept).count(),
            successes: records.iter().filter(|r| r.success).count(),
            attempts: records.len(),
            cap: self.config.attempt_cap(),
            scenarios: scenarios.len(),
            rounds,
            stopped,
        });
        let mut report = self.report(
            &records,
            scenarios_ok,
            scenarios_failed,
            t0.elapsed().as_secs_f64(),
        );
        report.scenarios = scenarios.len();
        if let Some(f) = &fill
            && f.stopped != Stopped::Target
        {
            report.warnings.push(format!(
                "{} of the target's {} trajectories after {} attempts: stopped by the {}",
                f.reached,
                f.target,
                f.attempts,
                match f.stopped {
                    Stopped::Cap => format!("attempt cap ({})", f.cap),
                    _ => "end of the scenario space".to_string(),
                }
            ));
        }
        report.fill = fill;
        output::write_jsonl(&out.join(output::ATTEMPTS_FILE), &records)?;
        let manifest = Manifest {
            generator: concat!("dexfly-augment ", env!("CARGO_PKG_VERSION")).to_string(),
            config: self.config.clone(),
            config_hash: self.config_hash.clone(),
            sources: self
                .sources
                .iter()
                .map(|s| ManifestSource {
                    id: s.id.clone(),
                    object_id: s.scenario().object_id.to_string(),
                    env_id: s.scenario().env_id.0,
                    pose_id: s.scenario().pose_id.0,
                })
                .collect(),
            report: report.clone(),
            files: files.clone(),
        };
        output::write_json(&out.join(output::MANIFEST_FILE), &manifest)?;
        Ok(AugmentOutcome {
            report,
            attempts: records,
            files,
        })
    }

    /// One attempt: everything random in it derives from (run seed, scenario, try).
    fn attempt(
        &self,
        s: usize,
        placed: &Scenario,
        try_index: u32,
        out: &Path,
    ) -> Result<AttemptOut> {
        let t0 = Instant::now();
        let cfg = &self.config;
        let rng = |stream| {
            ChaCha8Rng::seed_from_u64(derive(cfg.seed, stream, s as u64, u64::from(try_index)))
        };
        let mut scenario = placed.clone();
        jitter(&mut scenario, cfg.jitter, &mut rng(Stream::Jitter));
        let src = &self.sources[source::select(
            &self.sources,
            &scenario,
            cfg.source_selection,
            &mut rng(Stream::Source),
        )];
        let sim = simulate(self.catalog, cfg, src, &scenario, s, try_index)?;
        let (success, steps) = (sim.episode.success, sim.episode.steps.len() as u32);
        let failure = sim.episode.failure.clone();

        let mut record = AttemptRecord {
            scenario_index: s,
            try_index,
            object_id: scenario.object_id.clone(),
            env_id: scenario.env_id,
            pose_id: scenario.pose_id,
            object_pose: scenario.object_pose,
            target_pose: scenario.target_pose,
            sim_seed: sim.sim_seed,
            source: src.id.clone(),
            success,
            failure_kind: failure.as_ref().map(|f| f.kind),
            failure: failure.map(|f| f.reason),
            failed_file: None,
            steps,
            trajectory_id: None,
            kept: false,
            wall_s: 0.0,
        };
        let written = if success {
            let id = trajectory_id(&src.id, &scenario, sim.sim_seed, try_index);
            let traj = sim.trajectory(&self.config_hash);
            let w = dexfly_dataset::write_trajectory(output::staging_path(out, &id), &traj)?;
            record.trajectory_id = Some(id);
            Some(w)
        } else {
            if cfg.keep_failed {
                let rel = output::failed_rel_path(s, try_index);
                let traj = sim.trajectory(&self.config_hash);
                dexfly_dataset::write_trajectory(out.join(&rel), &traj)?;
                record.failed_file = Some(rel);
            }
            None
        };
        record.wall_s = t0.elapsed().as_secs_f64();
        Ok(AttemptOut { record, written })
    }

    fn report(
        &self,
        records: &[AttemptRecord],
        scenarios_ok: usize,
        scenarios_failed: usize,
        wall_s: f64,
    ) -> AugmentReport {
        let attempts = records.len();
        let successes = records.iter().filter(|r| r.success).count();
        let kept: Vec<&AttemptRecord> = records.iter().filter(|r| r.kept).collect();
        let distinct = |f: &dyn Fn(&AttemptRecord) -> String| {
            kept.iter().map(|r| f(r)).collect::<BTreeSet<_>>().len()
        };
        let category = |o: &ObjectId| {
            self.catalog
                .object(o)
                .map(|s| s.category.as_str().to_string())
                .unwrap_or_default()
        };
        let per_object: Vec<ObjectTally> = self
            .config
            .factors
            .objects
            .iter()
            .filter_map(|o| {
                let mine = records.iter().filter(|r| &r.object_id == o);
                let (n, ok) = mine.fold((0, 0), |(n, ok), r| (n + 1, ok + usize::from(r.success)));
                (n > 0).then(|| ObjectTally {
                    object: o.clone(),
                    category: category(o),
                    attempts: n,
                    successes: ok,
                })
            })
            .collect();
        let mut cats: BTreeMap<String, CategoryTally> = BTreeMap::new();
        for t in &per_object {
            let c = cats
                .entry(t.category.clone())
                .or_insert_with(|| CategoryTally {
                    category: t.category.clone(),
                    objects: 0,
                    attempts: 0,
                    successes: 0,
                });
            c.objects += 1;
            c.attempts += t.attempts;
            c.successes += t.successes;
        }
        let mut warnings = self.sampling.warnings.clone();
        if scenarios_failed > 0 {
            warnings.push(format!(
                "{scenarios_failed} of {} scenarios flagged failed (< {} successes in {} tries)",
                scenarios_ok + scenarios_failed,
                self.config.successes_per_scenario,
                self.config.max_tries
            ));
        }
        if self.config.noise.is_zero() && self.config.jitter.is_zero() && self.task != Task::Pour {
            warnings.push(
                "no action noise and no pose jitter: the tries of a scenario are identical \
                 simulations (only pour's ball placement follows the sim seed)"
                    .into(),
            );
        }
        AugmentReport {
            task: self.task,
            config_hash: self.config_hash.clone(),
            scenarios: self.scenarios.len(),
            coverage_complete: self.sampling.complete,
            attempts,
            successes,
            generation_success_rate: if attempts > 0 {
                successes as f64 / attempts as f64
            } else {
                0.0
            },
            scenarios_ok,
            scenarios_failed,
            trajectories: kept.len(),
            objects: distinct(&|r| r.object_id.to_string()),
            envs: distinct(&|r| r.env_id.to_string()),
            poses: distinct(&|r| r.pose_id.to_string()),
            configs: distinct(&|r| format!("{} {} {}", r.object_id, r.env_id, r.pose_id)),
            seconds_per_success: (successes > 0).then(|| wall_s / successes as f64),
            wall_s,
            per_object,
            per_category: cats.into_values().collect(),
            warnings,
            fill: None,
        }
    }
}

/// One simulated attempt: its world at the end, the episode and what its trajectory needs.
struct Simulated<'s> {
    world: SimWorld,
    episode: Episode,
    src: &'s SourceDemo,
    iteration: u32,
    sim_seed: u64,
    /// Actions planned (the edited demo plus the hold), for the subtask boundaries.
    planned: u32,
}

impl Simulated<'_> {
    /// The attempt as an `augmented` trajectory (its success as simulated).
    fn trajectory(self, config_hash: &str) -> dexfly_core::Trajectory {
        let prov = Provenance {
            source: Source::Augmented,
            iteration: self.iteration,
            config_hash: config_hash.to_string(),
            sim_seed: self.sim_seed,
            subtasks: reindexed_subtasks(&self.src.segments, self.planned),
            parent: Some(self.src.id.clone()),
        };
        to_trajectory(&self.world, self.episode, prov)
    }
}

/// Attempt `try_index` of scenario `s` with `scenario` already jittered and `src` chosen:
/// edit, hold, noise, simulate. Everything random derives from (run seed, s, try), so the same
/// arguments simulate the same episode on any machine and thread count.
fn simulate<'s>(
    catalog: &Catalog,
    cfg: &AugmentConfig,
    src: &'s SourceDemo,
    scenario: &Scenario,
    s: usize,
    try_index: u32,
) -> Result<Simulated<'s>> {
    let seed_for = |stream| derive(cfg.seed, stream, s as u64, u64::from(try_index));
    let sim_seed = seed_for(Stream::Sim);
    let mut world = SimWorld::new(catalog, scenario, sim_seed, SimConfig::default())?;
    let start: Vec<Pose> = (0..world.rigs.len())
        .map(|a| from_rpose(&world.palm_pose(a)))
        .collect();
    let mut actions = edit_actions(src, scenario, &start, cfg.blend_steps)?;
    hold_last(
        &mut actions,
        cfg.hold_steps,
        scenario.task.max_steps() as usize,
    );
    add_noise(
        &mut actions,
        cfg.noise,
        &mut ChaCha8Rng::seed_from_u64(seed_for(Stream::Noise)),
    );
    let planned = actions.len() as u32;
    let mut ctl = ActionReplay { actions };
    let episode = run_episode(&mut world, &mut ctl, EpisodeLimits::for_task(scenario.task))?;
    Ok(Simulated {
        world,
        episode,
        src,
        iteration: cfg.iteration,
        sim_seed,
        planned,
    })
}

/// A failed (or any) attempt simulated again from its record.
#[derive(Debug, Clone)]
pub struct ReplayedAttempt {
    /// The attempt as an `augmented` trajectory (success as simulated).
    pub trajectory: dexfly_core::Trajectory,
    pub success: bool,
    pub failure: Option<dexfly_sim::tasks::Failure>,
    pub steps: u32,
}

/// Simulates `record`'s attempt again from what the run directory `dir` holds: the
/// configuration in its `manifest.json`, the source demos in `.sources/` and the scenario and
/// seed indices in the record. `catalog` must be the one the run used (uploaded objects
/// included). Deterministic: the episode equals the one the run simulated (the tests check the
/// reason and step count against the record).
pub fn replay_attempt(
    catalog: &Catalog,
    dir: &Path,
    record: &AttemptRecord,
) -> Result<ReplayedAttempt> {
    let manifest: Manifest = output::read_json(&dir.join(output::MANIFEST_FILE))?;
    let src_path = dir.join(output::source_rel_path(&record.source));
    let bytes = std::fs::read(&src_path).map_err(|e| Error::io("read", &src_path, e))?;
    let src = SourceDemo::with_id(record.source.clone(), dexfly_dataset::read_bytes(&bytes)?)?;
    let scenario = Scenario {
        task: src.task(),
        object_id: record.object_id.clone(),
        env_id: record.env_id,
        pose_id: record.pose_id,
        object_pose: record.object_pose,
        target_pose: record.target_pose,
    };
    let sim = simulate(
        catalog,
        &manifest.config,
        &src,
        &scenario,
        record.scenario_index,
        record.try_index,
    )?;
    let (success, steps) = (sim.episode.success, sim.episode.steps.len() as u32);
    let failure = sim.episode.failure.clone();
    Ok(ReplayedAttempt {
        trajectory: sim.trajectory(&manifest.config_hash),
        success,
        failure,
        steps,
    })
}

/// Uniform xy and yaw jitter of the object's initial pose (yaw about world z through it).
fn jitter(scenario: &mut Scenario, j: PoseJitter, rng: &mut ChaCha8Rng) {
    if j.is_zero() {
        return;
    }
    let mut u = |h: f32| {
        if h > 0.0 {
            rng.random_range(-h..=h)
        } else {
            0.0
        }
    };
    let (dx, dy, dyaw) = (u(j.xy_m), u(j.xy_m), u(j.yaw_rad));
    let mut iso = scenario.object_pose.to_isometry();
    iso.translation.vector += Vector3::new(dx, dy, 0.0);
    iso.rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), dyaw) * iso.rotation;
    scenario.object_pose = crate::transform::normalised(Pose::from_isometry(&iso));
}

/// First 16 hex digits of the SHA-256 of (parent id, scenario, sim seed, try).
pub fn trajectory_id(parent: &str, scenario: &Scenario, sim_seed: u64, try_index: u32) -> String {
    let key = serde_json::json!({
        "parent": parent,
        "scenario": scenario,
        "sim_seed": sim_seed,
        "try": try_index,
    });
    hex::encode(&Sha256::digest(key.to_string().as_bytes())[..8])
}
