//! The held-out test sets, by construction. Before any training configuration is made, the run
//! draws `T_OEP` twice from (every object of the run) × (every environment) × (the widest pose
//! range): the development set (presets and hyper-parameters are tuned on it) and, outside it,
//! the final set (the headline). Both leave out the configurations that training uses by
//! design — each object in environment 0 at pose 0: `T_O(i)`, the residual's training, the
//! rollouts and the seed's own scenario. Every A_EP stage then excludes the sets' triples, and
//! every stage that trains or collects checks its configurations here: a triple of a test set
//! is an internal error ([`crate::Error::HeldOutLeak`]), never a silent overlap.

use std::collections::BTreeSet;

use dexfly_augment::{ScenarioSampler, ScenarioSpec};
use dexfly_core::{EnvId, ObjectId, PoseId};
use serde::{Deserialize, Serialize};

use crate::plan::Plan;
use crate::{Error, Result};

/// A configuration as the files and markers write it: (object, environment, pose).
pub type Config = (String, u32, u32);

/// Environment and pose of the configurations every run trains and collects on by design.
pub const ANCHOR_ENV: EnvId = EnvId(0);
pub const ANCHOR_POSE: PoseId = PoseId(0);

/// The configuration every run trains and collects on by design for object `o`: environment 0,
/// pose 0. Never part of a test set.
pub fn anchor(o: &ObjectId) -> ScenarioSpec {
    ScenarioSpec {
        object: o.clone(),
        env: ANCHOR_ENV,
        pose: ANCHOR_POSE,
    }
}

pub(crate) fn key(s: &ScenarioSpec) -> Config {
    (s.object.to_string(), s.env.0, s.pose.0)
}

/// The two test sets of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeldOut {
    /// The final `T_OEP` (`oep_seed`): the report's headline.
    pub final_set: Vec<ScenarioSpec>,
    /// The development `T_OEP` (`oep_dev_seed`), disjoint from the final set.
    pub dev: Vec<ScenarioSpec>,
}

impl HeldOut {
    /// Draws the development set with `dev_seed`, then the final set with `final_seed` from
    /// what is left, `size` configurations each (fewer if the space is smaller), every factor
    /// value represented when `size` allows.
    pub fn draw(plan: &Plan, size: usize, dev_seed: u64, final_seed: u64) -> Result<Self> {
        let objects = plan.all_objects();
        let poses: Vec<PoseId> = plan.poses[..plan.max_target().poses.max(1)].to_vec();
        let anchors: Vec<ScenarioSpec> = objects.iter().map(anchor).collect();
        let sampler = ScenarioSampler::new(&objects, &plan.envs, &poses)?.excluding(&anchors);
        let one = |s: &ScenarioSampler, seed: u64, what: &str| -> Result<Vec<ScenarioSpec>> {
            let n = size.min(s.space_size());
            if n == 0 {
                return Err(Error::Invalid(format!(
                    "no configuration is left for the {what} T_OEP"
                )));
            }
            Ok(s.sample(n, seed)?.scenarios)
        };
        let dev = one(&sampler, dev_seed, "development")?;
        let final_set = one(&sampler.excluding(&dev), final_seed, "final")?;
        Ok(HeldOut { final_set, dev })
    }

    fn configs(&self) -> BTreeSet<Config> {
        self.final_set.iter().chain(&self.dev).map(key).collect()
    }

    /// The held-out configurations inside objects × envs × poses: what an A_EP stage over
    /// that space must exclude.
    pub fn within(
        &self,
        objects: &[ObjectId],
        envs: &[EnvId],
        poses: &[PoseId],
    ) -> Vec<ScenarioSpec> {
        let mut v: Vec<ScenarioSpec> = self
            .final_set
            .iter()
            .chain(&self.dev)
            .filter(|s| objects.contains(&s.object) && envs.contains(&s.env))
            .filter(|s| poses.contains(&s.pose))
            .cloned()
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// `Ok` unless one of `configs`, which `stage` would train or collect on, is in a test
    /// set: then the internal error that names both.
    pub fn check(&self, stage: &str, configs: impl IntoIterator<Item = Config>) -> Result<()> {
        let held = self.configs();
        for c in configs {
            if held.contains(&c) {
                let set = if self.final_set.iter().any(|s| key(s) == c) {
                    "final"
                } else {
                    "development"
                };
                return Err(Error::HeldOutLeak {
                    stage: stage.to_string(),
                    config: format!("({}, env {}, pose {}) of the {set} T_OEP", c.0, c.1, c.2),
                });
            }
        }
        Ok(())
    }
}

/// How many configurations of `set` are among `seen`.
pub fn seen_in(set: &[ScenarioSpec], seen: &BTreeSet<Config>) -> usize {
    set.iter().filter(|s| seen.contains(&key(s))).count()
}

#[cfg(test)]
mod tests {
    use dexfly_core::Task;
    use dexfly_sim::catalog::Catalog;

    use super::*;
    use crate::plan::{FlywheelConfig, Preset, RunKind};

    fn plan(task: Task, preset: Preset) -> (Plan, FlywheelConfig) {
        let cat = Catalog::bundled().unwrap();
        let cfg = FlywheelConfig::preset(task, RunKind::Flywheel, preset);
        let seed = cat.seed_object(task).id.clone();
        (Plan::new(&cat, &cfg, &seed).unwrap(), cfg)
    }

    #[test]
    fn the_two_sets_are_disjoint_cover_the_factors_and_leave_the_anchors_out() {
        for task in [Task::Grasp, Task::Lift] {
            let (plan, cfg) = plan(task, Preset::Paper);
            let h = HeldOut::draw(&plan, 40, cfg.oep_dev_seed, cfg.oep_seed).unwrap();
            assert_eq!((h.final_set.len(), h.dev.len()), (40, 40));
            let f: BTreeSet<_> = h.final_set.iter().map(key).collect();
            let d: BTreeSet<_> = h.dev.iter().map(key).collect();
            assert!(f.is_disjoint(&d));
            assert!(
                h.final_set
                    .iter()
                    .chain(&h.dev)
                    .all(|s| (s.env, s.pose) != (EnvId(0), PoseId(0)))
            );
            let objects: BTreeSet<_> = h.final_set.iter().map(|s| &s.object).collect();
            assert_eq!(objects.len(), plan.all_objects().len().min(40));
            // Same seeds, same sets; another final seed, another final set.
            assert_eq!(
                h,
                HeldOut::draw(&plan, 40, cfg.oep_dev_seed, cfg.oep_seed).unwrap()
            );
            let other = HeldOut::draw(&plan, 40, cfg.oep_dev_seed, 5).unwrap();
            assert_eq!(other.dev, h.dev);
            assert_ne!(other.final_set, h.final_set);
        }
    }

    /// The guard: a test-set triple among a stage's configurations is the internal error, in
    /// either set; the A_EP exclusion list holds exactly the held-out triples of its space.
    #[test]
    fn a_planted_test_set_triple_fails_the_check() {
        let (plan, cfg) = plan(Task::Grasp, Preset::Smoke);
        let h = HeldOut::draw(&plan, cfg.eval.oep_size, cfg.oep_dev_seed, cfg.oep_seed).unwrap();
        let clean: Vec<Config> = plan.all_objects().iter().map(|o| key(&anchor(o))).collect();
        h.check("train_residual", clean.clone()).unwrap();
        for planted in [&h.final_set[0], &h.dev[0]] {
            let mut leaky = clean.clone();
            leaky.push(key(planted));
            let e = h.check("warmup", leaky).unwrap_err();
            assert!(matches!(e, Error::HeldOutLeak { .. }), "{e}");
            assert!(
                e.to_string().contains("warmup") && e.to_string().contains(planted.object.as_str())
            );
        }
        let s = &h.final_set[0];
        let within = h.within(std::slice::from_ref(&s.object), &[s.env], &[s.pose]);
        assert_eq!(within, vec![s.clone()]);
        assert!(
            h.within(std::slice::from_ref(&s.object), &[EnvId(0)], &[PoseId(0)])
                .is_empty()
        );
    }
}
