//! Every knob of an augmentation run in one serialisable value: its JSON is written to the
//! manifest and its SHA-256 stamps each generated trajectory (`config_hash`), so equal
//! configurations are recognisable across runs.

use dexfly_core::{EnvId, ObjectId, PoseId};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::sampler::ScenarioSpec;

/// How an attempt picks its source demo when several are given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SourceSelection {
    /// Uniformly at random (seeded by run seed, scenario and try).
    Random,
    /// The source whose initial object pose is nearest: position distance (m) + 0.1 × |yaw
    /// difference| (rad). Ties go to the earlier source.
    NearestPose,
}

/// Gaussian noise added to every edited end-effector target (after the transform). Zero by
/// default: the edited demo is then a pure function of source and scenario.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ActionNoise {
    /// Standard deviation per position axis (m).
    pub pos_sigma_m: f32,
    /// Standard deviation per axis of a small rotation vector (rad).
    pub rot_sigma_rad: f32,
}

impl ActionNoise {
    pub fn is_zero(&self) -> bool {
        self.pos_sigma_m == 0.0 && self.rot_sigma_rad == 0.0
    }
}

/// Uniform jitter of the object's initial pose on the table, drawn per attempt. Off by default so
/// that a pose id names exactly one spatial configuration.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseJitter {
    /// Half-width of the uniform x and y offsets (m).
    pub xy_m: f32,
    /// Half-width of the uniform yaw offset (rad).
    pub yaw_rad: f32,
}

impl PoseJitter {
    pub fn is_zero(&self) -> bool {
        self.xy_m == 0.0 && self.yaw_rad == 0.0
    }
}

/// The scenario space of a run: O × E × P. Empty lists mean the A_EP defaults, resolved by the
/// [`crate::Augmentor`] against the catalog: the seed object only, all environments, the first 10
/// poses (near → far).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Factors {
    pub objects: Vec<ObjectId>,
    pub envs: Vec<EnvId>,
    pub poses: Vec<PoseId>,
}

/// All knobs of an augmentation run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AugmentConfig {
    /// Run seed: every random choice derives from it (see [`crate::seeds`]).
    pub seed: u64,
    /// Scenarios to sample from the factor space.
    pub scenarios: usize,
    pub factors: Factors,
    /// Finite mode: attempts per scenario at most ("try time").
    pub max_tries: u32,
    /// Finite mode: stop a scenario after this many successes ("success threshold"); a scenario
    /// with fewer after `max_tries` is flagged failed.
    pub successes_per_scenario: u32,
    /// Downsample the kept trajectories to this many (seeded); `None` keeps all. With a target,
    /// a run that falls short after its `scenarios` keeps drawing fresh ones (top-up, see
    /// [`AugmentConfig::max_attempts`]).
    pub target: Option<usize>,
    /// The attempt cap of a top-up: with a `target`, fresh scenarios (same factors, same
    /// exclusions, none drawn before) are drawn in rounds until the target's successes are in,
    /// no scenario is left, or another round could pass this many attempts in all. `None`: the
    /// fixed budget, `scenarios × max_tries`. Absent from the JSON when `None`, so the configs
    /// and hashes of runs made before it existed are unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_attempts: Option<usize>,
    /// Configurations never to sample (the flywheel's held-out test sets). Absent from the JSON
    /// when empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exclude: Vec<ScenarioSpec>,
    /// Steps at the start of each object/target segment that blend from the previous target
    /// into the transformed segment (replacing, not inserting, those steps).
    pub blend_steps: u32,
    /// Steps the last action is held after the source's actions run out. Seeds end on the step
    /// their success test passed; a moved scenario may need a moment longer.
    pub hold_steps: u32,
    pub noise: ActionNoise,
    pub jitter: PoseJitter,
    pub source_selection: SourceSelection,
    /// Flywheel iteration stamped on the generated trajectories (1 for the warm-up's D_1).
    pub iteration: u32,
    /// Worker threads; 0 = `available_parallelism`. Results do not depend on it, so it is left
    /// out of [`AugmentConfig::hash`].
    pub threads: usize,
    /// Write each failed attempt's trajectory to `failed/` (for the failure browser's replay;
    /// without it a failed attempt is re-simulated from its record, [`crate::replay_attempt`]).
    /// Changes no result, so it is left out of the hash (and of the JSON while false).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub keep_failed: bool,
}

impl Default for AugmentConfig {
    fn default() -> Self {
        Self::paper()
    }
}

impl AugmentConfig {
    /// The paper's finite mode: 10 tries, 4 successes per scenario, K = 10 blend steps. The
    /// per-iteration trajectory targets (20/100/500) belong to the flywheel: set `target`.
    ///
    /// Each try draws small end-effector noise (2 mm, 0.01 rad) and a small object-pose jitter
    /// inside its pose cell (±1 cm, ±0.05 rad), as MimicGen does: without them the tries of a
    /// scenario would be identical simulations and the 4 kept trajectories copies of each other.
    pub fn paper() -> Self {
        AugmentConfig {
            seed: 0,
            scenarios: 24,
            factors: Factors::default(),
            max_tries: 10,
            successes_per_scenario: 4,
            target: None,
            max_attempts: None,
            exclude: Vec::new(),
            blend_steps: 10,
            hold_steps: 20,
            noise: ActionNoise {
                pos_sigma_m: 0.002,
                rot_sigma_rad: 0.01,
            },
            jitter: PoseJitter {
                xy_m: 0.01,
                yaw_rad: 0.05,
            },
            source_selection: SourceSelection::NearestPose,
            iteration: 1,
            threads: 0,
            keep_failed: false,
        }
    }

    /// A tiny run for tests and smoke checks: 2 scenarios, 2 tries, 1 success each.
    pub fn smoke() -> Self {
        AugmentConfig {
            scenarios: 2,
            max_tries: 2,
            successes_per_scenario: 1,
            ..Self::paper()
        }
    }

    /// Preset by name (`smoke`, or `paper` for both `quick` and `paper`: a quick run is shorter
    /// in its learning and evaluation, not in how A_EP collects).
    pub fn preset(preset: dexfly_spec::Preset) -> Self {
        match preset {
            dexfly_spec::Preset::Smoke => Self::smoke(),
            dexfly_spec::Preset::Quick | dexfly_spec::Preset::Paper => Self::paper(),
        }
    }

    /// Lowercase hex SHA-256 of the configuration's JSON, with `threads` zeroed (it does not
    /// change results).
    pub fn hash(&self) -> String {
        let canonical = AugmentConfig {
            threads: 0,
            keep_failed: false,
            ..self.clone()
        };
        // Serialising plain data (no maps with non-string keys) cannot fail.
        let json = serde_json::to_vec(&canonical).unwrap_or_default();
        hex::encode(Sha256::digest(&json))
    }

    /// The attempt cap: `max_attempts`, or the fixed budget `scenarios × max_tries`.
    pub fn attempt_cap(&self) -> usize {
        self.max_attempts
            .unwrap_or(self.scenarios * self.max_tries as usize)
    }

    /// Worker threads to use.
    pub fn resolved_threads(&self) -> usize {
        if self.threads > 0 {
            self.threads
        } else {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        }
    }

    pub(crate) fn validate(&self) -> crate::Result<()> {
        let bad = |m: String| Err(crate::Error::BadConfig(m));
        if self.scenarios == 0 {
            return Err(crate::Error::NoScenarios);
        }
        if self.max_tries == 0 {
            return bad("max_tries must be at least 1".into());
        }
        if self.successes_per_scenario == 0 || self.successes_per_scenario > self.max_tries {
            return bad(format!(
                "successes_per_scenario must be in 1..=max_tries ({}), got {}",
                self.max_tries, self.successes_per_scenario
            ));
        }
        if let Some(cap) = self.max_attempts {
            let budget = self.scenarios * self.max_tries as usize;
            if cap < budget {
                return bad(format!(
                    "max_attempts {cap} is below the fixed budget scenarios × max_tries = {budget}"
                ));
            }
        }
        let finite_nonneg = |v: f32| v.is_finite() && v >= 0.0;
        if !(finite_nonneg(self.noise.pos_sigma_m) && finite_nonneg(self.noise.rot_sigma_rad)) {
            return bad("noise sigmas must be finite and >= 0".into());
        }
        if !(finite_nonneg(self.jitter.xy_m) && finite_nonneg(self.jitter.yaw_rad)) {
            return bad("jitter half-widths must be finite and >= 0".into());
        }
        Ok(())
    }
}

impl AugmentConfig {
    /// This preset with `ov` applied, for `task` with sources whose first object is
    /// `seed_object`: what `dexfly augment` and an augment job both run. Errors name the
    /// override (`scenarios`, `new_objects`, `objects`).
    pub fn with_overrides(
        mut self,
        ov: &dexfly_spec::AugmentOverrides,
        catalog: &dexfly_sim::catalog::Catalog,
        task: dexfly_core::Task,
        seed_object: &ObjectId,
    ) -> crate::Result<Self> {
        use crate::curriculum;
        let bad = |m: String| crate::Error::BadConfig(m);
        if let Some(s) = ov.seed {
            self.seed = s;
        }
        if let Some(n) = ov.scenarios {
            if n == 0 {
                return Err(bad("scenarios must be at least 1".into()));
            }
            self.scenarios = n;
        }
        self.factors.objects = if let Some(k) = ov.new_objects {
            let objs = curriculum::new_objects(catalog, task, seed_object, k)?;
            if objs.is_empty() {
                return Err(bad(format!(
                    "new_objects {k}: the task has no objects besides {seed_object}"
                )));
            }
            objs
        } else {
            ov.objects
                .iter()
                .flatten()
                .map(|o| ObjectId::parse(o.trim()).map_err(|e| bad(format!("objects: {e}"))))
                .collect::<crate::Result<Vec<_>>>()?
        };
        if let Some(k) = ov.envs {
            self.factors.envs = curriculum::first_envs(catalog, k);
        }
        if let Some(k) = ov.poses {
            self.factors.poses = curriculum::near_poses(catalog, task, k);
        }
        if let Some(t) = ov.threads {
            self.threads = t;
        }
        if let Some(n) = ov.max_tries {
            self.max_tries = n;
            self.successes_per_scenario = self.successes_per_scenario.min(n);
        }
        if let Some(n) = ov.successes_per_scenario {
            self.successes_per_scenario = n;
        }
        self.target = ov.target.or(self.target);
        let set = |slot: &mut u32, v: Option<u32>| *slot = v.unwrap_or(*slot);
        set(&mut self.blend_steps, ov.blend_steps);
        set(&mut self.hold_steps, ov.hold_steps);
        let setf = |slot: &mut f32, v: Option<f32>| *slot = v.unwrap_or(*slot);
        setf(&mut self.noise.pos_sigma_m, ov.noise_pos_m);
        setf(&mut self.noise.rot_sigma_rad, ov.noise_rot_rad);
        setf(&mut self.jitter.xy_m, ov.jitter_xy_m);
        setf(&mut self.jitter.yaw_rad, ov.jitter_yaw_rad);
        match ov.select {
            None => {}
            Some(dexfly_spec::SourceSelect::Random) => {
                self.source_selection = SourceSelection::Random
            }
            Some(dexfly_spec::SourceSelect::Nearest) => {
                self.source_selection = SourceSelection::NearestPose
            }
        }
        if let Some(i) = ov.iteration {
            self.iteration = i;
        }
        if let Some(k) = ov.keep_failed {
            self.keep_failed = k;
        }
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_ignores_threads_but_not_knobs() {
        let a = AugmentConfig::paper();
        let b = AugmentConfig {
            threads: 7,
            ..a.clone()
        };
        let c = AugmentConfig {
            blend_steps: 5,
            ..a.clone()
        };
        assert_eq!(a.hash(), b.hash());
        assert_ne!(a.hash(), c.hash());
        assert_eq!(a.hash().len(), 64);
    }

    #[test]
    fn presets_validate() {
        AugmentConfig::paper().validate().unwrap();
        AugmentConfig::smoke().validate().unwrap();
        assert_eq!(
            AugmentConfig::preset(dexfly_spec::Preset::Smoke),
            AugmentConfig::smoke()
        );
        let bad = AugmentConfig {
            successes_per_scenario: 11,
            ..AugmentConfig::paper()
        };
        assert!(bad.validate().is_err());
    }
}
