//! A run in progress: its configuration, plan, test set and seed, the run directory it writes
//! into, and the caller's hooks. Stages run through [`Ctx::stage`], which skips a stage whose
//! marker exists (reading its output back) and writes the marker when the stage returns, so a
//! killed run resumes where it stopped.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use dexfly_augment::{ScenarioSpec, SourceDemo};
use dexfly_core::Task;
use dexfly_sim::catalog::Catalog;
use serde::Serialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};

use crate::heldout::{Config, HeldOut};
use crate::plan::{FlywheelConfig, Plan};
use crate::rundir::{self, Manifest, RunDir, StageKey, config_hash};
use crate::{Error, Result, Stage};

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

/// One run in progress. Fields are private: stages read them through the accessors and change
/// the run only through [`Ctx::stage`] and [`Ctx::artifact`].
pub(crate) struct Ctx<'a> {
    catalog: Arc<Catalog>,
    cfg: FlywheelConfig,
    dir: RunDir,
    hooks: &'a Hooks<'a>,
    plan: Plan,
    held_out: HeldOut,
    seed: SourceDemo,
    manifest: Manifest,
}

impl<'a> Ctx<'a> {
    /// Opens (or resumes) the run of `cfg` from `seed_file` in `out`. An existing run directory
    /// must hold the same configuration and seed.
    pub(crate) fn open(
        catalog: Arc<Catalog>,
        cfg: &FlywheelConfig,
        seed_file: &Path,
        out: &Path,
        hooks: &'a Hooks<'a>,
    ) -> Result<Self> {
        cfg.validate()?;
        let catalog = cfg.catalog(catalog)?;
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
            .map_err(|e| crate::corrupt(seed_file, e))?;
        let plan = Plan::new(&catalog, cfg, &seed.scenario().object_id)?;
        // The test sets first: every training configuration made later excludes them.
        let held_out = HeldOut::draw(&plan, cfg.eval.oep_size, cfg.oep_dev_seed, cfg.oep_seed)?;
        let dir = RunDir::new(out);
        std::fs::create_dir_all(out).map_err(rundir::io_err(out))?;
        let hash = config_hash(cfg);
        if dir.path(rundir::MANIFEST).exists() {
            let old = dir.manifest()?;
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
            oep: held_out.final_set.clone(),
            oep_dev: held_out.dev.clone(),
            stages_done: dir.done_stages(),
            artifacts: BTreeMap::new(),
        };
        let ctx = Ctx {
            catalog,
            cfg: cfg.clone(),
            dir,
            hooks,
            plan,
            held_out,
            seed,
            manifest,
        };
        ctx.dir.write_manifest(&ctx.manifest)?;
        Ok(ctx)
    }

    pub(crate) fn catalog(&self) -> &Arc<Catalog> {
        &self.catalog
    }

    pub(crate) fn cfg(&self) -> &FlywheelConfig {
        &self.cfg
    }

    pub(crate) fn dir(&self) -> &RunDir {
        &self.dir
    }

    pub(crate) fn hooks(&self) -> &'a Hooks<'a> {
        self.hooks
    }

    pub(crate) fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The final `T_OEP` of the run.
    pub(crate) fn oep(&self) -> &[ScenarioSpec] {
        &self.held_out.final_set
    }

    /// The development `T_OEP`.
    pub(crate) fn oep_dev(&self) -> &[ScenarioSpec] {
        &self.held_out.dev
    }

    pub(crate) fn held_out(&self) -> &HeldOut {
        &self.held_out
    }

    /// Fails with the internal [`Error::HeldOutLeak`] if `stage` would train or collect on a
    /// test-set configuration.
    pub(crate) fn check_held_out(
        &self,
        stage: &str,
        configs: impl IntoIterator<Item = Config>,
    ) -> Result<()> {
        self.held_out.check(stage, configs)
    }

    /// The seed demonstration.
    pub(crate) fn seed(&self) -> &SourceDemo {
        &self.seed
    }

    pub(crate) fn config_hash(&self) -> &str {
        &self.manifest.config_hash
    }

    pub(crate) fn task(&self) -> Task {
        self.cfg.task
    }

    pub(crate) fn abs(&self, rel: &str) -> PathBuf {
        self.dir.path(rel)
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

    /// Runs `f` unless the marker of (`stage`, `iteration`) exists, then writes the marker with
    /// its output. Cancellation is checked before and after `f`: a canceled stage leaves no
    /// marker.
    pub(crate) fn stage<T: Serialize + DeserializeOwned>(
        &mut self,
        stage: Stage,
        iteration: usize,
        f: impl FnOnce(&mut Self) -> Result<T>,
    ) -> Result<T> {
        let key = StageKey::new(stage, iteration);
        let marker = self.dir.marker(key);
        if marker.is_file() {
            (self.hooks.progress)(&Progress {
                stage,
                iteration,
                done: 1,
                total: 1,
                skipped: true,
            });
            return rundir::read_json(&marker);
        }
        if self.canceled() {
            return Err(Error::Canceled);
        }
        let out = f(self)?;
        if self.canceled() {
            return Err(Error::Canceled);
        }
        self.dir.write_marker(key, &out)?;
        self.manifest.stages_done = self.dir.done_stages();
        self.dir.write_manifest(&self.manifest)?;
        Ok(out)
    }

    /// Records an artifact (a dataset folder, a model) of the run in its manifest.
    pub(crate) fn artifact(&mut self, key: String, rel: &str) -> Result<()> {
        self.manifest.artifacts.insert(key, rel.to_string());
        self.dir.write_manifest(&self.manifest)
    }

    /// Brings the manifest's list of finished stages up to date.
    pub(crate) fn sync_stages(&mut self) -> Result<()> {
        self.manifest.stages_done = self.dir.done_stages();
        self.dir.write_manifest(&self.manifest)
    }
}
