//! The flywheel as stages over a run directory (paper Figure 2): warm-up A_EP → D_1; per
//! iteration train base on D_i, train the residual on the frozen base over the iteration's new
//! objects (not in iteration 1), evaluate on T_O(i) and T_OEP, roll the combined policy out on the
//! new objects (D_O^i) and A_EP them over environments and poses into D_i+1. Baselines reuse the
//! same stages with a different data stage. Each stage writes a marker when complete; a re-run
//! skips marked stages, so a killed run resumes where it stopped.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use dexfly_augment::{AugmentConfig, Augmentor, Factors, ScenarioSpec, SourceDemo};
use dexfly_core::{EnvId, ObjectId, PoseId, Task, Trajectory};
use dexfly_policy::{BaseDataset, BasePolicy, Environment, ResidualConfig, ResidualPolicy};
use dexfly_sim::catalog::Catalog;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::evalset::{SetId, SetResult, evaluate_set, objects_set, oep_set};
use crate::metrics::{Diversity, FileEntry, dataset_joint_diff, diversity, file_entry};
use crate::plan::{AepObjects, FlywheelConfig, Plan};
use crate::player::{Job, PlayOptions, play};
use crate::report::{self, RunReport};
use crate::rundir::{self, RunDir, read_json, write_json};
use crate::seeds::{Stream, derive};
use crate::{Error, Result, SimEnv, load_demonstrations};

/// The stages, in the words of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// A_EP from the seed (or a baseline's data generation) → D_1.
    Warmup,
    DatasetStats,
    TrainBase,
    TrainResidual,
    EvalObjects,
    EvalOep,
    Rollout,
    Augment,
    Report,
}

impl Stage {
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Warmup => "warmup",
            Stage::DatasetStats => "dataset_stats",
            Stage::TrainBase => "train_base",
            Stage::TrainResidual => "train_residual",
            Stage::EvalObjects => "eval_objects",
            Stage::EvalOep => "eval_oep",
            Stage::Rollout => "rollout",
            Stage::Augment => "augment",
            Stage::Report => "report",
        }
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A progress snapshot: `done` of `total` units (scenarios, gradient steps, transitions,
/// episodes) of `stage` in `iteration` (0 for run-level stages). `skipped` marks a stage read
/// back from its marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Progress {
    pub stage: Stage,
    pub iteration: usize,
    pub done: u64,
    pub total: u64,
    pub skipped: bool,
}

/// How a caller (the CLI, the service worker) watches and stops a run. `cancel` is polled
/// between stages and between batches of episodes; training stages check it at their end (a
/// killed process resumes from the checkpoints they write).
pub struct Hooks<'a> {
    pub progress: &'a (dyn Fn(&Progress) + Sync),
    pub cancel: &'a (dyn Fn() -> bool + Sync),
}

impl std::fmt::Debug for Hooks<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hooks").finish_non_exhaustive()
    }
}

impl Hooks<'static> {
    /// No progress, never canceled.
    pub fn none() -> Self {
        Hooks {
            progress: &|_| {},
            cancel: &|| false,
        }
    }
}

/// Output of a data-generating stage (A_EP, rollouts, a baseline's generator).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DataOut {
    pub dir: String,
    pub attempts: usize,
    pub successes: usize,
    pub scenarios: usize,
    pub scenarios_ok: usize,
    pub files: Vec<FileEntry>,
    pub wall_s: f64,
    /// Per object: (attempts, successes).
    pub per_object: BTreeMap<String, (usize, usize)>,
    pub warnings: Vec<String>,
}

impl DataOut {
    pub fn success_rate(&self) -> Option<f64> {
        (self.attempts > 0).then(|| self.successes as f64 / self.attempts as f64)
    }
}

/// `D_i`: its files and figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetOut {
    pub iteration: usize,
    pub files: Vec<FileEntry>,
    pub diversity: Diversity,
    pub joint_diff_rad: Option<f64>,
    /// Attempts and successes of the stages that generated it, and their wall time.
    pub attempts: usize,
    pub successes: usize,
    pub gen_wall_s: f64,
    pub rollout_success_rate: Option<f64>,
    pub augment_success_rate: Option<f64>,
    pub wall_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaseOut {
    pub model: String,
    pub episodes: usize,
    pub samples: usize,
    pub steps: usize,
    pub final_loss: f32,
    pub wall_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualOut {
    pub model: String,
    pub objects: Vec<String>,
    pub transitions: u64,
    pub wall_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalObjectsOut {
    pub base: SetResult,
    pub combined: Option<SetResult>,
    pub wall_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalOepOut {
    pub result: SetResult,
    pub wall_s: f64,
    /// Why the base alone was evaluated although a residual was trained (`residual_gate_reason`).
    #[serde(default)]
    pub residual_gate: Option<String>,
}

/// `run.json`: what the run is and where its artifacts are.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub generator: String,
    pub config: FlywheelConfig,
    pub config_hash: String,
    pub seed_file: String,
    pub seed_sha256: String,
    pub plan: Plan,
    pub oep: Vec<ScenarioSpec>,
    pub stages_done: Vec<String>,
    /// Per iteration: dataset directory(ies), base and residual models.
    pub artifacts: BTreeMap<String, String>,
}

pub(crate) fn config_hash(cfg: &FlywheelConfig) -> String {
    let json = serde_json::to_vec(cfg).unwrap_or_default();
    hex::encode(Sha256::digest(&json))
}

/// One run in progress.
pub(crate) struct Runner<'a> {
    pub catalog: Arc<Catalog>,
    pub cfg: FlywheelConfig,
    pub dir: RunDir,
    pub hooks: &'a Hooks<'a>,
    pub plan: Plan,
    pub oep: Vec<ScenarioSpec>,
    pub seed: SourceDemo,
    pub manifest: Manifest,
}

/// Runs (or resumes) `cfg` with `seed_file` as the seed demonstration, writing everything under
/// `out`, and returns the report (also written as `out/report.json` and `out/report.html`).
/// An existing run directory must hold the same configuration and seed.
pub fn run(
    catalog: Arc<Catalog>,
    cfg: &FlywheelConfig,
    seed_file: &Path,
    out: &Path,
    hooks: &Hooks,
) -> Result<RunReport> {
    let mut r = Runner::open(catalog, cfg, seed_file, out, hooks)?;
    if cfg.kind.is_loop() {
        r.run_loop()?;
    } else {
        crate::baseline::run_baseline(&mut r)?;
    }
    r.finish()
}

impl<'a> Runner<'a> {
    fn open(
        catalog: Arc<Catalog>,
        cfg: &FlywheelConfig,
        seed_file: &Path,
        out: &Path,
        hooks: &'a Hooks<'a>,
    ) -> Result<Self> {
        cfg.validate()?;
        let bytes = std::fs::read(seed_file).map_err(rundir::io_err(seed_file))?;
        let seed_sha256 = hex::encode(Sha256::digest(&bytes));
        let traj = dexfly_dataset::read_bytes(&bytes).map_err(|source| Error::Dataset {
            path: seed_file.display().to_string(),
            source,
        })?;
        if traj.meta.task != cfg.task {
            return Err(Error::Invalid(format!(
                "{} is a {} seed, not {}",
                seed_file.display(),
                traj.meta.task,
                cfg.task
            )));
        }
        let seed = SourceDemo::with_id(seed_sha256[..16].to_string(), traj)
            .map_err(|e| Error::Invalid(format!("{}: {e}", seed_file.display())))?;
        let plan = Plan::new(&catalog, cfg, &seed.scenario().object_id)?;
        let oep = oep_set(&plan, cfg.eval.oep_size, cfg.oep_seed)?;
        let dir = RunDir::new(out);
        std::fs::create_dir_all(out).map_err(rundir::io_err(out))?;
        let hash = config_hash(cfg);
        let mpath = dir.path(rundir::MANIFEST);
        if mpath.exists() {
            let old: Manifest = read_json(&mpath)?;
            if old.config_hash != hash || old.seed_sha256 != seed_sha256 {
                return Err(Error::Invalid(format!(
                    "{} holds a run with another configuration or seed; choose another --out",
                    out.display()
                )));
            }
        }
        // The run keeps its own copy of the seed, so it can be inspected and served alone.
        let seed_copy = dir.path("seed.mcap");
        if !seed_copy.exists() {
            rundir::write_atomic(&seed_copy, &bytes)?;
        }
        let manifest = Manifest {
            generator: concat!("dexfly-flywheel ", env!("CARGO_PKG_VERSION")).to_string(),
            config: cfg.clone(),
            config_hash: hash,
            seed_file: seed_file.display().to_string(),
            seed_sha256,
            plan: plan.clone(),
            oep: oep.clone(),
            stages_done: dir.done_stages(),
            artifacts: BTreeMap::new(),
        };
        let r = Runner {
            catalog,
            cfg: cfg.clone(),
            dir,
            hooks,
            plan,
            oep,
            seed,
            manifest,
        };
        r.save_manifest()?;
        Ok(r)
    }

    fn save_manifest(&self) -> Result<()> {
        write_json(&self.dir.path(rundir::MANIFEST), &self.manifest)
    }

    pub(crate) fn task(&self) -> Task {
        self.cfg.task
    }

    pub(crate) fn progress(&self, stage: Stage, iteration: usize, done: u64, total: u64) {
        (self.hooks.progress)(&Progress {
            stage,
            iteration,
            done,
            total,
            skipped: false,
        });
    }

    pub(crate) fn canceled(&self) -> bool {
        (self.hooks.cancel)()
    }

    /// Runs `f` unless `name`'s marker exists, then writes the marker with its output.
    pub(crate) fn stage<T: Serialize + DeserializeOwned>(
        &mut self,
        stage: Stage,
        iteration: usize,
        f: impl FnOnce(&mut Self) -> Result<T>,
    ) -> Result<T> {
        let name = if iteration > 0 {
            format!("iter-{iteration}-{stage}")
        } else {
            stage.to_string()
        };
        let marker = self.dir.marker(&name);
        if marker.is_file() {
            (self.hooks.progress)(&Progress {
                stage,
                iteration,
                done: 1,
                total: 1,
                skipped: true,
            });
            return read_json(&marker);
        }
        if self.canceled() {
            return Err(Error::Canceled);
        }
        let out = f(self)?;
        if self.canceled() {
            return Err(Error::Canceled);
        }
        write_json(&marker, &out)?;
        self.manifest.stages_done = self.dir.done_stages();
        self.save_manifest()?;
        Ok(out)
    }

    pub(crate) fn artifact(&mut self, key: String, rel: &str) -> Result<()> {
        self.manifest.artifacts.insert(key, rel.to_string());
        self.save_manifest()
    }

    pub(crate) fn abs(&self, rel: &str) -> PathBuf {
        self.dir.path(rel)
    }

    fn run_loop(&mut self) -> Result<()> {
        let target = self.plan.iteration(1).target;
        let warm = self.stage(Stage::Warmup, 0, |r| {
            let cfg = r.augment_config(
                1,
                vec![r.plan.seed_object.clone()],
                target.envs,
                target.poses,
                target.trajectories,
            );
            let sources = vec![r.seed.clone()];
            r.augment("d1", 1, Stage::Warmup, sources, cfg)
        })?;
        let mut files = warm.files.clone();
        let mut generated = vec![warm];
        for i in 1..=self.cfg.iterations {
            if files.is_empty() {
                return Err(Error::Invalid(format!(
                    "D_{i} holds no successful trajectory: nothing to train the base on"
                )));
            }
            let ds = self.dataset_stats(i, files.clone(), &generated)?;
            let base = self.train_base(i, &ds)?;
            let new_objects = self.plan.iteration(i).new_objects.clone();
            let residual = if self.cfg.kind.uses_residual() && i >= 2 && !new_objects.is_empty() {
                Some(self.train_residual(i, &base, &new_objects)?)
            } else {
                None
            };
            let to = if new_objects.is_empty() {
                None
            } else {
                Some(self.eval_objects(i, &base, residual.as_ref())?)
            };
            // The iteration's policy is base + residual unless the residual lowered the base's
            // SR on T_O(i), the objects it was trained on (`residual_gate_reason`): a residual
            // trained on a short budget can hurt, and D_O^i is only as diverse as the policy
            // collecting it is successful. T_OEP stays unseen by this choice.
            let gate = residual_gate_reason(to.as_ref(), residual.is_some());
            let policy_residual = residual.as_ref().filter(|_| gate.is_none());
            self.eval_oep(i, &base, policy_residual, gate.clone())?;
            // A partial report after every iteration: a long run can be read while it goes.
            self.write_report()?;
            if i == self.cfg.iterations {
                break;
            }
            // D_O^i, then D_i+1.
            let rollout = self.rollout(i, &base, policy_residual, &new_objects, gate)?;
            generated = vec![rollout.clone()];
            files = if self.cfg.kind.uses_aep() {
                let next = self.plan.iteration(i + 1).target;
                let aep = self.stage(Stage::Augment, i, |r| {
                    let mut sources = Vec::new();
                    let mut objects_with_sources = Vec::new();
                    for f in ds.files.iter().chain(&rollout.files) {
                        let p = r.abs(&f.path);
                        let s = SourceDemo::from_file(&p)
                            .map_err(|e| Error::Invalid(format!("{}: {e}", p.display())))?;
                        objects_with_sources.push(s.scenario().object_id.clone());
                        sources.push(s);
                    }
                    // `collected` (the paper): only objects the data holds, so new objects
                    // come in through policy rollouts alone. `introduced`: also the objects
                    // introduced so far that the rollouts missed (see `AepObjects`).
                    let introduced = r.cfg.aep_objects == AepObjects::Introduced;
                    let mut objects: Vec<ObjectId> = r.plan.objects[..next.objects]
                        .iter()
                        .filter(|o| introduced || objects_with_sources.contains(o))
                        .cloned()
                        .collect();
                    if introduced {
                        for o in &new_objects {
                            if !objects.contains(o) {
                                objects.push(o.clone());
                            }
                        }
                    }
                    let cfg =
                        r.augment_config(i + 1, objects, next.envs, next.poses, next.trajectories);
                    r.augment(&format!("iter-{i}/aep"), i, Stage::Augment, sources, cfg)
                })?;
                generated.push(aep.clone());
                aep.files
            } else {
                // Without A_EP: D_i+1 = D_i ∪ D_O^i.
                ds.files.iter().chain(&rollout.files).cloned().collect()
            };
        }
        Ok(())
    }

    pub(crate) fn augment_config(
        &self,
        iteration: usize,
        objects: Vec<ObjectId>,
        envs: usize,
        poses: usize,
        trajectories: usize,
    ) -> AugmentConfig {
        let mut cfg = self.cfg.augment.clone();
        let envs: Vec<EnvId> = self.plan.envs[..envs.min(self.plan.envs.len())].to_vec();
        let poses: Vec<PoseId> = self.plan.poses[..poses.min(self.plan.poses.len())].to_vec();
        let space = objects.len() * envs.len() * poses.len();
        let per = cfg.successes_per_scenario.max(1) as usize;
        let wanted = trajectories
            .div_ceil(per)
            .max(objects.len())
            .max(envs.len())
            .max(poses.len());
        cfg.scenarios = wanted.min(space).max(1);
        cfg.factors = Factors {
            objects,
            envs,
            poses,
        };
        cfg.target = Some(trajectories);
        cfg.iteration = iteration as u32;
        cfg.seed = derive(self.cfg.seed, Stream::Augment, iteration as u64, 0);
        cfg.threads = self.cfg.eval.threads;
        cfg
    }

    /// One A_EP run into `rel` (emptied first).
    pub(crate) fn augment(
        &mut self,
        rel: &str,
        iteration: usize,
        stage: Stage,
        sources: Vec<SourceDemo>,
        cfg: AugmentConfig,
    ) -> Result<DataOut> {
        let out = self.dir.fresh_dir(rel)?;
        let aug = Augmentor::new(&self.catalog, self.task(), sources, cfg)?;
        let total = aug.scenarios().len() as u64;
        let hooks = self.hooks;
        let report = aug
            .run_cancellable(
                &out,
                &|p| {
                    (hooks.progress)(&Progress {
                        stage,
                        iteration,
                        done: p.scenarios_done as u64,
                        total,
                        skipped: false,
                    })
                },
                &|| (hooks.cancel)(),
            )
            .map_err(|e| match e {
                dexfly_augment::Error::Canceled => Error::Canceled,
                e => e.into(),
            })?
            .report;
        let mut files = Vec::new();
        for f in crate::find_trajectories(&out)? {
            files.push(file_entry(&self.dir.root, &f)?);
        }
        let mut per_object = BTreeMap::new();
        for o in &report.per_object {
            per_object.insert(o.object.to_string(), (o.attempts, o.successes));
        }
        self.artifact(format!("{rel}:dataset"), rel)?;
        Ok(DataOut {
            dir: rel.to_string(),
            attempts: report.attempts,
            successes: report.successes,
            scenarios: report.scenarios,
            scenarios_ok: report.scenarios_ok,
            files,
            wall_s: report.wall_s,
            per_object,
            warnings: report.warnings,
        })
    }

    pub(crate) fn dataset_stats(
        &mut self,
        i: usize,
        files: Vec<FileEntry>,
        generated: &[DataOut],
    ) -> Result<DatasetOut> {
        let generated = generated.to_vec();
        self.stage(Stage::DatasetStats, i, move |r| {
            let t0 = Instant::now();
            let paths: Vec<PathBuf> = files.iter().map(|f| r.abs(&f.path)).collect();
            let joint_diff_rad = dataset_joint_diff(&r.seed.trajectory, &paths)?;
            // The stages of the previous iteration (or the warm-up) that generated D_i's data.
            let producers: Vec<&DataOut> = generated.iter().collect();
            let rollout = producers.iter().find(|g| g.dir.ends_with("rollout"));
            let aep = producers.iter().find(|g| !g.dir.ends_with("rollout"));
            Ok(DatasetOut {
                iteration: i,
                diversity: diversity(&files),
                files,
                joint_diff_rad,
                attempts: producers.iter().map(|g| g.attempts).sum(),
                successes: producers.iter().map(|g| g.successes).sum(),
                gen_wall_s: producers.iter().map(|g| g.wall_s).sum(),
                rollout_success_rate: rollout.and_then(|g| g.success_rate()),
                augment_success_rate: aep.and_then(|g| g.success_rate()),
                wall_s: t0.elapsed().as_secs_f64(),
            })
        })
    }

    pub(crate) fn train_base(&mut self, i: usize, ds: &DatasetOut) -> Result<BasePolicy> {
        let rel = format!("iter-{i}/base");
        let out = self.stage(Stage::TrainBase, i, |r| {
            let t0 = Instant::now();
            let paths: Vec<PathBuf> = ds.files.iter().map(|f| r.abs(&f.path)).collect();
            let demos = load_demonstrations(&paths, Some(r.task()))?;
            let (episodes, samples) = (demos.episodes.len(), demos.samples());
            let data = BaseDataset::from_episodes(demos.episodes)?;
            let mut cfg = r.cfg.base.clone();
            cfg.seed = derive(r.cfg.seed, Stream::Base, i as u64, 0);
            let ckpt = r.abs(&format!("{rel}/ckpt"));
            let every = (cfg.steps / 10).max(cfg.log_every);
            let total = cfg.steps as u64;
            let (policy, report) =
                BasePolicy::fit_resumable(&data, &cfg, &ckpt, every, &mut |p| {
                    r.progress(Stage::TrainBase, i, p.step as u64, total)
                })?;
            let model = format!("{rel}/model");
            policy.save(&r.abs(&model))?;
            Ok(BaseOut {
                model,
                episodes,
                samples,
                steps: policy.trained_steps(),
                final_loss: report.final_loss,
                wall_s: t0.elapsed().as_secs_f64(),
            })
        })?;
        self.artifact(format!("iter-{i}:base"), &out.model)?;
        Ok(BasePolicy::load(&self.abs(&out.model))?)
    }

    fn train_residual(
        &mut self,
        i: usize,
        base: &BasePolicy,
        objects: &[ObjectId],
    ) -> Result<ResidualPolicy> {
        let rel = format!("iter-{i}/residual");
        let out = self.stage(Stage::TrainResidual, i, |r| {
            let t0 = Instant::now();
            let cfg = ResidualConfig {
                n_action_steps: base.config().n_action_steps,
                max_episode_steps: r.cfg.residual_max_steps as usize,
                seed: derive(r.cfg.seed, Stream::Residual, i as u64, 0),
                ..r.cfg.residual.clone()
            };
            let mut envs: Vec<Box<dyn Environment + Send>> = Vec::new();
            for _ in 0..r.cfg.eval.threads.max(1) {
                let env =
                    SimEnv::for_objects(r.catalog.clone(), r.task(), objects, EnvId(0), PoseId(0))?
                        .with_max_steps(r.cfg.residual_max_steps);
                envs.push(Box::new(env));
            }
            let ckpt = r.abs(&format!("{rel}/ckpt"));
            let total = cfg.total_steps;
            let mut transitions = 0;
            let (policy, _) =
                dexfly_policy::train_residual(&mut envs, base, &cfg, Some(&ckpt), &mut |p| {
                    transitions = p.counters.env_steps;
                    // The parallel envs step together, so the last round may pass the budget.
                    r.progress(
                        Stage::TrainResidual,
                        i,
                        p.counters.env_steps.min(total),
                        total,
                    );
                })?;
            let model = format!("{rel}/model");
            policy.save(&r.abs(&model))?;
            Ok(ResidualOut {
                model,
                objects: objects.iter().map(|o| o.to_string()).collect(),
                transitions,
                wall_s: t0.elapsed().as_secs_f64(),
            })
        })?;
        self.artifact(format!("iter-{i}:residual"), &out.model)?;
        Ok(ResidualPolicy::load(&self.abs(&out.model))?)
    }

    pub(crate) fn eval_set(
        &self,
        stage: Stage,
        i: usize,
        set: SetId,
        specs: &[ScenarioSpec],
        base: &BasePolicy,
        residual: Option<&ResidualPolicy>,
        offset: u64,
        total: u64,
    ) -> Result<SetResult> {
        let hooks = self.hooks;
        evaluate_set(
            &self.catalog,
            self.task(),
            set,
            specs,
            base,
            residual,
            base.config().n_action_steps,
            &self.cfg.eval,
            self.cfg.seed,
            &|| (hooks.cancel)(),
            &mut |d, _| self.progress(stage, i, offset + d as u64, total),
        )
    }

    fn eval_objects(
        &mut self,
        i: usize,
        base: &BasePolicy,
        residual: Option<&ResidualPolicy>,
    ) -> Result<EvalObjectsOut> {
        self.stage(Stage::EvalObjects, i, |r| {
            let t0 = Instant::now();
            let specs = objects_set(&r.plan, i);
            let n = (specs.len() * r.cfg.eval.runs) as u64;
            let total = if residual.is_some() { 2 * n } else { n };
            let set = SetId::Objects(i);
            let b = r.eval_set(Stage::EvalObjects, i, set, &specs, base, None, 0, total)?;
            let c = residual
                .map(|res| {
                    r.eval_set(
                        Stage::EvalObjects,
                        i,
                        set,
                        &specs,
                        base,
                        Some(res),
                        n,
                        total,
                    )
                })
                .transpose()?;
            Ok(EvalObjectsOut {
                base: b,
                combined: c,
                wall_s: t0.elapsed().as_secs_f64(),
            })
        })
    }

    pub(crate) fn eval_oep(
        &mut self,
        i: usize,
        base: &BasePolicy,
        residual: Option<&ResidualPolicy>,
        residual_gate: Option<String>,
    ) -> Result<EvalOepOut> {
        self.stage(Stage::EvalOep, i, |r| {
            let t0 = Instant::now();
            let specs = r.oep.clone();
            let total = (specs.len() * r.cfg.eval.runs) as u64;
            let result = r.eval_set(
                Stage::EvalOep,
                i,
                SetId::Oep,
                &specs,
                base,
                residual,
                0,
                total,
            )?;
            Ok(EvalOepOut {
                result,
                wall_s: t0.elapsed().as_secs_f64(),
                residual_gate,
            })
        })
    }

    /// D_O^i: the iteration's policy (base + residual, or the base: `residual_gate_reason`) on
    /// each new object (environment 0, pose 0) in finite mode — waves of one try per unfinished
    /// object until it has `successes_per_scenario` successes or `max_tries` tries; successes are
    /// written as `rollout` trajectories.
    fn rollout(
        &mut self,
        i: usize,
        base: &BasePolicy,
        residual: Option<&ResidualPolicy>,
        objects: &[ObjectId],
        gate: Option<String>,
    ) -> Result<DataOut> {
        let rel = format!("iter-{i}/rollout");
        let out = self.stage(Stage::Rollout, i, |r| {
            let t0 = Instant::now();
            let dir = r.dir.fresh_dir(&rel)?;
            let traj_dir = dir.join("trajectories");
            std::fs::create_dir_all(&traj_dir).map_err(rundir::io_err(&traj_dir))?;
            let scenarios = objects
                .iter()
                .map(|o| dexfly_sim::tasks::scenario(&r.catalog, r.task(), o, EnvId(0), PoseId(0)))
                .collect::<Result<Vec<_>, _>>()?;
            let mode = r.cfg.rollout;
            let mut successes = vec![0u32; scenarios.len()];
            let mut per_object: BTreeMap<String, (usize, usize)> = BTreeMap::new();
            let mut files = Vec::new();
            let (mut attempts, mut total_ok) = (0usize, 0usize);
            let total = (scenarios.len() as u64) * u64::from(mode.max_tries);
            let opts = PlayOptions {
                max_steps: r.cfg.eval.max_steps,
                n_action_steps: base.config().n_action_steps,
                threads: r.cfg.eval.threads,
                record: true,
            };
            let cfg_hash = r.manifest.config_hash.clone();
            for t in 0..mode.max_tries {
                let open: Vec<usize> = (0..scenarios.len())
                    .filter(|&k| successes[k] < mode.successes_per_scenario)
                    .collect();
                if open.is_empty() {
                    break;
                }
                let jobs: Vec<Job> = open
                    .iter()
                    .map(|&k| {
                        let key = (i as u64) << 32 | k as u64;
                        Job {
                            scenario: scenarios[k].clone(),
                            sim_seed: derive(r.cfg.seed, Stream::RolloutSim, key, u64::from(t)),
                            policy_seed: derive(
                                r.cfg.seed,
                                Stream::RolloutPolicy,
                                key,
                                u64::from(t),
                            ),
                        }
                    })
                    .collect();
                let hooks = r.hooks;
                let done0 = attempts as u64;
                let played = play(
                    &r.catalog,
                    &jobs,
                    base,
                    residual,
                    opts,
                    &|| (hooks.cancel)(),
                    &mut |d| r.progress(Stage::Rollout, i, done0 + d as u64, total),
                )?;
                for ((k, job), p) in open.iter().zip(&jobs).zip(played) {
                    attempts += 1;
                    let e = per_object
                        .entry(scenarios[*k].object_id.to_string())
                        .or_default();
                    e.0 += 1;
                    if !p.success {
                        continue;
                    }
                    e.1 += 1;
                    successes[*k] += 1;
                    total_ok += 1;
                    let Some(mut traj) = p.trajectory else {
                        continue;
                    };
                    stamp(
                        &mut traj,
                        i,
                        &cfg_hash,
                        job.sim_seed,
                        &format!("iter-{i}/base"),
                    );
                    let id = trajectory_id(&traj, *k, t);
                    let path = traj_dir.join(format!("{id}.mcap"));
                    dexfly_dataset::write_trajectory(&path, &traj).map_err(|source| {
                        Error::Dataset {
                            path: path.display().to_string(),
                            source,
                        }
                    })?;
                    files.push(file_entry(&r.dir.root, &path)?);
                }
            }
            let ok = successes
                .iter()
                .filter(|&&s| s >= mode.successes_per_scenario)
                .count();
            let out = DataOut {
                dir: rel.clone(),
                attempts,
                successes: total_ok,
                scenarios: scenarios.len(),
                scenarios_ok: ok,
                files,
                wall_s: t0.elapsed().as_secs_f64(),
                per_object,
                warnings: gate.into_iter().collect(),
            };
            write_json(&dir.join("manifest.json"), &out)?;
            Ok(out)
        })?;
        self.artifact(format!("iter-{i}:rollout"), &rel)?;
        Ok(out)
    }

    fn finish(mut self) -> Result<RunReport> {
        let report = self.stage(Stage::Report, 0, |r| {
            // Always rebuilt (below); the marker only records that a report was made.
            Ok(r.manifest.stages_done.len())
        });
        report?;
        let rep = self.write_report()?;
        self.manifest.stages_done = self.dir.done_stages();
        self.save_manifest()?;
        Ok(rep)
    }

    fn write_report(&self) -> Result<RunReport> {
        let rep = report::build(self)?;
        write_json(&self.dir.path(rundir::REPORT_JSON), &rep)?;
        rundir::write_atomic(
            &self.dir.path(rundir::REPORT_HTML),
            report::html(&rep).as_bytes(),
        )?;
        Ok(rep)
    }

    /// A stage's marker output, if the stage is complete.
    pub(crate) fn marker<T: DeserializeOwned>(&self, stage: Stage, i: usize) -> Option<T> {
        let name = if i > 0 {
            format!("iter-{i}-{stage}")
        } else {
            stage.to_string()
        };
        read_json(&self.dir.marker(&name)).ok()
    }
}

fn stamp(traj: &mut Trajectory, i: usize, cfg_hash: &str, sim_seed: u64, parent: &str) {
    traj.meta.iteration = i as u32;
    traj.meta.config_hash = cfg_hash.to_string();
    traj.meta.sim_seed = sim_seed;
    traj.meta.parent = Some(parent.to_string());
}

fn trajectory_id(traj: &Trajectory, k: usize, t: u32) -> String {
    let key = serde_json::json!({
        "scenario": traj.meta.scenario,
        "sim_seed": traj.meta.sim_seed,
        "iteration": traj.meta.iteration,
        "index": k,
        "try": t,
    });
    hex::encode(&Sha256::digest(key.to_string().as_bytes())[..8])
}

/// The datasets `D_1, D_2, …` of a run directory whose statistics stage has finished, in order
/// (what the service registers as the run's datasets).
pub fn run_datasets(run_dir: &Path) -> Result<Vec<DatasetOut>> {
    let dir = RunDir::new(run_dir);
    let mut out = Vec::new();
    for i in 1.. {
        let marker = dir.marker(&format!("iter-{i}-{}", Stage::DatasetStats));
        if !marker.is_file() {
            break;
        }
        out.push(read_json(&marker)?);
    }
    Ok(out)
}

/// Re-evaluates a finished run's policies on a set with `runs` runs (`dexfly eval`). The
/// iteration defaults to the set's own (`T_O(i)`) or the last one (`T_OEP`).
pub fn reevaluate(
    catalog: Arc<Catalog>,
    run_dir: &Path,
    set: SetId,
    runs: usize,
    iteration: Option<usize>,
    hooks: &Hooks,
) -> Result<(usize, SetResult, Option<SetResult>)> {
    let m: Manifest = read_json(&run_dir.join(rundir::MANIFEST))?;
    if runs == 0 {
        return Err(Error::Invalid("runs must be at least 1".into()));
    }
    let last = (1..=m.config.iterations)
        .rev()
        .find(|i| m.artifacts.contains_key(&format!("iter-{i}:base")))
        .ok_or_else(|| Error::Invalid(format!("{} has no trained base yet", run_dir.display())))?;
    let i = iteration.unwrap_or(match set {
        SetId::Objects(i) => i,
        SetId::Oep => last,
    });
    let base_rel = m.artifacts.get(&format!("iter-{i}:base")).ok_or_else(|| {
        Error::Invalid(format!(
            "iteration {i} of {} has no base policy",
            run_dir.display()
        ))
    })?;
    let base = BasePolicy::load(&run_dir.join(base_rel))?;
    let residual = m
        .artifacts
        .get(&format!("iter-{i}:residual"))
        .map(|r| ResidualPolicy::load(&run_dir.join(r)))
        .transpose()?;
    let specs = match set {
        SetId::Oep => m.oep.clone(),
        SetId::Objects(k) => {
            if k == 0 || k > m.plan.iterations.len() {
                return Err(Error::Invalid(format!(
                    "T_O({k}): the run has iterations 1..={}",
                    m.plan.iterations.len()
                )));
            }
            objects_set(&m.plan, k)
        }
    };
    if specs.is_empty() {
        return Err(Error::Invalid(format!(
            "{} is empty for this run",
            set.name()
        )));
    }
    let eval = crate::plan::EvalConfig {
        runs,
        ..m.config.eval.clone()
    };
    let n = (specs.len() * runs) as u64;
    let total = if residual.is_some() { 2 * n } else { n };
    let prog = |d: u64| {
        (hooks.progress)(&Progress {
            stage: Stage::EvalOep,
            iteration: i,
            done: d,
            total,
            skipped: false,
        })
    };
    let b = evaluate_set(
        &catalog,
        m.config.task,
        set,
        &specs,
        &base,
        None,
        base.config().n_action_steps,
        &eval,
        m.config.seed,
        &|| (hooks.cancel)(),
        &mut |d, _| prog(d as u64),
    )?;
    let c = residual
        .as_ref()
        .map(|res| {
            evaluate_set(
                &catalog,
                m.config.task,
                set,
                &specs,
                &base,
                Some(res),
                base.config().n_action_steps,
                &eval,
                m.config.seed,
                &|| (hooks.cancel)(),
                &mut |d, _| prog(n + d as u64),
            )
        })
        .transpose()?;
    Ok((i, b, c))
}

/// `Some(why)` when the iteration's policy (T_OEP, rollouts) is the base alone: the combined policy's SR on T_O(i) is
/// below the base's. `None` (roll out base + residual, or the base when there is no residual).
fn residual_gate_reason(to: Option<&EvalObjectsOut>, has_residual: bool) -> Option<String> {
    let to = to.filter(|_| has_residual)?;
    let c = to.combined.as_ref()?;
    (c.sr.mean < to.base.sr.mean).then(|| {
        format!(
            "the residual lowered SR on T_O(i) ({:.1} % → {:.1} %): rolled out the base alone",
            100.0 * to.base.sr.mean,
            100.0 * c.sr.mean
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::MeanStd;

    fn set(mean: f64) -> SetResult {
        SetResult {
            set: SetId::Objects(2),
            configs: 4,
            runs: 5,
            per_run: vec![mean; 5],
            sr: MeanStd { mean, std: 0.0 },
            per_object: BTreeMap::new(),
            rnr: None,
            sim_errors: 0,
        }
    }

    fn to(base: f64, combined: Option<f64>) -> EvalObjectsOut {
        EvalObjectsOut {
            base: set(base),
            combined: combined.map(set),
            wall_s: 0.0,
        }
    }

    #[test]
    fn the_residual_is_kept_unless_it_lowers_the_base_on_t_o() {
        // Lower: gated, with both rates in the reason.
        let why = residual_gate_reason(Some(&to(0.255, Some(0.0))), true).unwrap();
        assert!(why.contains("25.5 %") && why.contains("0.0 %"), "{why}");
        // Equal or better: kept.
        assert_eq!(residual_gate_reason(Some(&to(0.2, Some(0.2))), true), None);
        assert_eq!(residual_gate_reason(Some(&to(0.2, Some(0.6))), true), None);
        // No residual, no T_O(i): nothing to gate.
        assert_eq!(residual_gate_reason(Some(&to(0.5, None)), false), None);
        assert_eq!(residual_gate_reason(None, true), None);
    }
}
