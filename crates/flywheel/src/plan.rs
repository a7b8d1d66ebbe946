//! What a run does, as data: the run kind (the flywheel, a baseline or an ablation), the preset
//! sizes, and the curriculum plan — which objects, environments and poses each iteration covers —
//! resolved against the catalog before anything runs, so the evaluation sets are fixed up front.

use std::sync::Arc;

use dexfly_augment::{ActionNoise, AugmentConfig, FiniteMode, PoseJitter};
use dexfly_core::{EnvId, ObjectId, PoseId, Task};
use dexfly_policy::{BaseConfig, ResidualConfig};
use dexfly_sim::catalog::{Catalog, ObjectSpec};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

pub use dexfly_spec::{AepObjects, Preset, RunKind};

/// Diversity targets of `D_i`: objects, environments and poses it may cover (the first k of each
/// curriculum order) and the trajectories it is downsampled to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct DatasetTarget {
    pub objects: usize,
    pub envs: usize,
    pub poses: usize,
    pub trajectories: usize,
}

/// Evaluation protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalConfig {
    /// Scenario configurations in `T_OEP` (paper: 40).
    pub oep_size: usize,
    /// Independent runs (sim and policy seeds) per set (paper: 5).
    pub runs: usize,
    /// Episodes are cut here (a failure); the task's horizon unless a smoke run shortens it.
    pub max_steps: u32,
    /// Threads stepping the worlds (A_EP's and the residual trainer's too).
    pub threads: usize,
    /// Worlds played in lockstep by evaluation and rollouts, the policy planning for all of them
    /// in one batch; results do not depend on it.
    #[serde(default = "default_batch")]
    pub batch: usize,
}

/// Worlds in lockstep unless a run says otherwise (`EvalConfig::batch`).
pub const DEFAULT_BATCH: usize = 32;

fn default_batch() -> usize {
    DEFAULT_BATCH
}

/// Every knob of a run. Serialised into `run.json`; a resumed run must have the same config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlywheelConfig {
    pub task: Task,
    pub kind: RunKind,
    pub preset: Preset,
    /// Run seed; every stage's seed derives from it.
    pub seed: u64,
    pub iterations: usize,
    /// `D_1`, `D_2`, …; iterations past the end repeat the last target.
    pub schedule: Vec<DatasetTarget>,
    /// Finite-mode knobs of every A_EP stage (factors, scenarios and target are set per stage).
    pub augment: AugmentConfig,
    pub base: BaseConfig,
    pub residual: ResidualConfig,
    /// Residual training episodes are cut here.
    pub residual_max_steps: u32,
    /// Finite-mode policy rollouts on new objects (`D_O^i`).
    pub rollout: FiniteMode,
    pub eval: EvalConfig,
    /// Seed of the final `T_OEP`, the set the headline figures come from (`--oep-seed`; the
    /// preset's is fixed per task). No preset or hyper-parameter was tuned on it.
    pub oep_seed: u64,
    /// Seed of the development `T_OEP`: the set presets and hyper-parameters are tuned on (the
    /// presets' is the seed every choice before the two sets existed was tuned on). Both sets
    /// are drawn before any training configuration and held out of every one.
    #[serde(default)]
    pub oep_dev_seed: u64,
    /// Objects of `D_i+1`'s A_EP (`collected`, the paper's loop, in both presets: on grasp,
    /// `introduced` ended iteration 3 at 55.0 % on T_OEP against 67.5 %; RESULTS.md). Absent
    /// from the JSON when `collected`, so the configs and hashes of runs made before the field
    /// existed are unchanged.
    #[serde(default, skip_serializing_if = "AepObjects::is_collected")]
    pub aep_objects: AepObjects,
    /// Objects from outside the catalog (uploads, as prepared: hulls, mass, surface, source),
    /// introduced first: `T_O(1)` begins with them in this order, ahead of the catalog's next
    /// objects by similarity, so iteration 1's policy is tested on them, its rollouts collect
    /// them (with `aep_objects: introduced`, `D_2`'s A_EP also edits onto them) and both
    /// `T_OEP`s draw from them. The run directory keeps them in `run.json`, so it is
    /// evaluated and resumed without the service. Absent from the JSON when empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub introduce: Vec<ObjectSpec>,
}

/// The paper's Table 1 row of `task` as dataset targets: O, E and P of `D_1`, `D_2`, `D_3`
/// (grasp 1/11/22, 3/8/12, 5/10/15; pour 1/4/12, 7/9/12, 3/8/10; lift 1/6/26, 1/5/12, 1/2/5;
/// handover 1/6/20, 1/5/12, 1/2/5), and 20 / 100 / 500 trajectories for every task (paper §4.1).
/// Where the catalog has fewer objects, environments or poses, [`Plan::new`] caps the target
/// and records it in `Plan::schedule_notes`.
pub fn paper_schedule(task: Task) -> Vec<DatasetTarget> {
    let (o, e, p): ([usize; 3], [usize; 3], [usize; 3]) = match task {
        Task::Grasp => ([1, 11, 22], [3, 8, 12], [5, 10, 15]),
        Task::Pour => ([1, 4, 12], [7, 9, 12], [3, 8, 10]),
        Task::Lift => ([1, 6, 26], [1, 5, 12], [1, 2, 5]),
        Task::Handover => ([1, 6, 20], [1, 5, 12], [1, 2, 5]),
    };
    (0..3)
        .map(|k| DatasetTarget {
            objects: o[k],
            envs: e[k],
            poses: p[k],
            trajectories: [20, 100, 500][k],
        })
        .collect()
}

/// The `quick` preset's base: gradient steps and batch (the paper preset's 20 000 at 256). At
/// 6 000 steps grasp's first base reached 0 % on T_O(1) and its rollouts collected no new
/// object; at 10 000, 40 %.
pub const QUICK_BASE_STEPS: usize = 10_000;
pub const QUICK_BASE_BATCH: usize = 128;
/// The `quick` preset's residual: environment transitions (the paper preset's 6 000).
pub const QUICK_RESIDUAL_STEPS: u64 = 1_500;
/// The `quick` preset's evaluation and rollout horizon (control steps): grasp's successful
/// rollouts of a first quick run ended in 73–356 steps, and every failure costs the full horizon.
pub const QUICK_HORIZON: u32 = 400;

/// The residual's reward for finishing: `r_max / (1 − γ)` of the task's shaped reward (see
/// `ResidualConfig::success_bonus`). Without it, grasp's best-paid residual training episode
/// (return 3 892) held the object near the success height for 300 steps and never finished.
pub fn task_success_bonus(task: Task, gamma: f64) -> f64 {
    dexfly_policy::residual_success_bonus(
        f64::from(dexfly_sim::tasks::max_step_reward(task)),
        gamma,
    )
}

/// `augment` with its action noise `(pos_sigma_m, rot_sigma_rad)` and pose jitter
/// `(xy_m, yaw_rad)` set: without them the tries of one scenario are identical simulations.
fn perturbed(mut augment: AugmentConfig, noise: (f32, f32), jitter: (f32, f32)) -> AugmentConfig {
    augment.noise = ActionNoise {
        pos_sigma_m: noise.0,
        rot_sigma_rad: noise.1,
    };
    augment.jitter = PoseJitter {
        xy_m: jitter.0,
        yaw_rad: jitter.1,
    };
    augment
}

impl FlywheelConfig {
    /// Iterations the run reports: the loop's, or 1 for a baseline (one dataset, one base).
    pub fn reported_iterations(&self) -> usize {
        if self.kind.is_loop() {
            self.iterations
        } else {
            1
        }
    }

    /// The preset for a task and run kind.
    ///
    /// `paper`: the paper's counts (20 / 100 / 500 trajectories; O, E and P per iteration from
    /// the task's row of its Table 1, [`paper_schedule`]; finite mode 10 tries / 4 successes;
    /// T_OEP 40 × 5 runs) with CPU-sized learning: the base's `BaseConfig::paper()` (MLP denoiser, 20 000
    /// steps) and a residual of 6 000 transitions (episodes cut at 300 steps) instead of 1.5 M —
    /// see crates/flywheel/README.md for what that costs.
    ///
    /// `quick`: the first real run, minutes on 2 cores: two iterations of the paper's schedule
    /// (`D_1`, `D_2` of [`paper_schedule`], A_EP as in `paper`), a base of [`QUICK_BASE_STEPS`]
    /// steps at batch [`QUICK_BASE_BATCH`], a residual of [`QUICK_RESIDUAL_STEPS`] transitions,
    /// finite mode 6 tries / 3 successes, episodes cut at [`QUICK_HORIZON`], and `T_OEP` of 20
    /// configurations × 2 runs (both sets). Its figures are a demonstration, not the paper's:
    /// the report names the preset.
    ///
    /// `smoke`: every stage with tiny counts, seconds each.
    pub fn preset(task: Task, kind: RunKind, preset: Preset) -> Self {
        // The development set keeps the seed that choices were tuned on; the final set's is new.
        let oep_dev_seed = 0x0E9_0000 + task as u64;
        let oep_seed = 0xF17A_0000 + task as u64;
        // `base` with its transition budget and exploration schedule (start, full), no
        // evaluation episodes inside training, and the task's success bonus.
        let residual =
            |base: ResidualConfig, (total, start, full): (u64, u64, u64)| ResidualConfig {
                total_steps: total,
                exploration_start: start,
                exploration_full: full,
                eval_episodes: 0,
                success_bonus: task_success_bonus(task, base.gamma),
                ..base
            };
        // (iterations, schedule, augment, base, residual, residual episode cut, finite mode
        // (tries, successes), T_OEP size, evaluation runs, evaluation horizon)
        let (iterations, schedule, augment, base, residual, residual_max_steps, finite, eval) =
            match preset {
                Preset::Paper => (
                    3,
                    paper_schedule(task),
                    perturbed(AugmentConfig::paper(), (0.002, 0.01), (0.01, 0.1)),
                    // The full 20 000 steps: cut to 6 000 the base reached 0 % on T_O(1)'s ten
                    // objects (100 episodes, every one to the horizon), at 20 000 it reaches 31 %
                    // (RESULTS.md), and D_O^1 is only as diverse as that base is successful.
                    BaseConfig::paper(),
                    residual(ResidualConfig::paper(), (6_000, 1_000, 4_000)),
                    // The combined policy's successes end in ≈ 60–120 steps: cutting training
                    // episodes at 300 turns 6 000 transitions into ≥ 20 episodes instead of 10.
                    300.min(task.max_steps()),
                    (10, 4),
                    (40, 5, task.max_steps()),
                ),
                Preset::Quick => (
                    2,
                    paper_schedule(task).into_iter().take(2).collect(),
                    perturbed(AugmentConfig::paper(), (0.002, 0.01), (0.01, 0.1)),
                    BaseConfig {
                        steps: QUICK_BASE_STEPS,
                        batch_size: QUICK_BASE_BATCH,
                        ..BaseConfig::paper()
                    },
                    residual(
                        ResidualConfig::paper(),
                        (QUICK_RESIDUAL_STEPS, 300, QUICK_RESIDUAL_STEPS * 2 / 3),
                    ),
                    300.min(task.max_steps()),
                    (6, 3),
                    (20, 2, QUICK_HORIZON.min(task.max_steps())),
                ),
                Preset::Smoke => (
                    2,
                    [(1, 2, 2, 2), (2, 2, 2, 2)]
                        .map(|(objects, envs, poses, trajectories)| DatasetTarget {
                            objects,
                            envs,
                            poses,
                            trajectories,
                        })
                        .to_vec(),
                    perturbed(AugmentConfig::smoke(), (0.001, 0.0), (0.005, 0.05)),
                    BaseConfig {
                        steps: 60,
                        ..BaseConfig::smoke()
                    },
                    residual(
                        ResidualConfig {
                            learning_starts: 40,
                            batch_size: 32,
                            ..ResidualConfig::smoke()
                        },
                        (120, 20, 80),
                    ),
                    40,
                    (1, 1),
                    (3, 2, 60.min(task.max_steps())),
                ),
            };
        FlywheelConfig {
            task,
            kind,
            preset,
            seed: 0,
            iterations,
            schedule,
            augment,
            base,
            residual,
            residual_max_steps,
            rollout: FiniteMode {
                max_tries: finite.0,
                successes_per_scenario: finite.1,
            },
            eval: EvalConfig {
                oep_size: eval.0,
                runs: eval.1,
                max_steps: eval.2,
                threads: 2,
                batch: DEFAULT_BATCH,
            },
            oep_seed,
            oep_dev_seed,
            aep_objects: AepObjects::Collected,
            introduce: Vec::new(),
        }
    }

    /// `base` with the run's introduced objects added (`base` itself when there are none).
    pub fn catalog(&self, base: Arc<Catalog>) -> Result<Arc<Catalog>> {
        if self.introduce.is_empty() {
            return Ok(base);
        }
        for o in &self.introduce {
            if !o.used_for(self.task) {
                return Err(Error::Invalid(format!(
                    "object {} is not for {} (its tasks: {})",
                    o.id,
                    self.task,
                    o.tasks
                        .iter()
                        .map(|t| t.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        }
        let with = (*base)
            .clone()
            .with_objects(self.introduce.iter().cloned())
            .map_err(|e| Error::Invalid(format!("introduced objects: {e}")))?;
        Ok(Arc::new(with))
    }

    /// The dataset target of `D_i` (1-based).
    pub fn target(&self, i: usize) -> DatasetTarget {
        let k = i.clamp(1, self.schedule.len().max(1)) - 1;
        self.schedule[k]
    }

    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::Invalid(m.to_string()));
        if self.iterations == 0 {
            return bad("iterations must be at least 1");
        }
        if self.schedule.is_empty() {
            return bad("the schedule needs at least one dataset target");
        }
        for t in &self.schedule {
            if t.objects == 0 || t.envs == 0 || t.poses == 0 || t.trajectories == 0 {
                return bad("every dataset target needs objects, envs, poses and trajectories");
            }
        }
        if self.eval.runs == 0 || self.eval.oep_size == 0 || self.eval.max_steps == 0 {
            return bad("evaluation needs runs, a T_OEP size and a step limit");
        }
        if self.oep_seed == self.oep_dev_seed {
            return bad("the final T_OEP needs another seed than the development set's");
        }
        if self.rollout.max_tries == 0
            || self.rollout.successes_per_scenario == 0
            || self.rollout.successes_per_scenario > self.rollout.max_tries
        {
            return bad("rollouts need 1 <= successes_per_scenario <= max_tries");
        }
        self.base.validate()?;
        Ok(())
    }
}

/// The resolved curriculum: objects by similarity to the seed object, envs and poses near → far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub task: Task,
    pub seed_object: ObjectId,
    /// The task's objects ordered by similarity to the seed object, seed first.
    pub objects: Vec<ObjectId>,
    pub envs: Vec<EnvId>,
    pub poses: Vec<PoseId>,
    pub iterations: Vec<IterationPlan>,
    /// Where the catalog could not give what the schedule asks (a target capped to the
    /// catalog's objects, environments or poses; fewer new objects for `T_O(i)` than the
    /// schedule's step), one sentence each; the report repeats them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub schedule_notes: Vec<String>,
}

/// One iteration's part of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationPlan {
    pub iteration: usize,
    /// What `D_i` may cover.
    pub target: DatasetTarget,
    /// Objects introduced in this iteration: the residual trains on them, the rollouts collect
    /// them, and they form `T_O(i)`. Iteration 1's are the next ones after the seed's.
    pub new_objects: Vec<ObjectId>,
}

/// What the resolved `iterations` give up of `cfg`'s schedule, given the catalog's counts of
/// the task's objects, environments and poses.
fn schedule_notes(
    cfg: &FlywheelConfig,
    iterations: &[IterationPlan],
    have: [usize; 3],
) -> Vec<String> {
    let task = cfg.task;
    let mut notes = Vec::new();
    for it in iterations {
        let (want, got) = (cfg.target(it.iteration), it.target);
        for (what, w, g, n) in [
            ("O", want.objects, got.objects, have[0]),
            ("E", want.envs, got.envs, have[1]),
            ("P", want.poses, got.poses, have[2]),
        ] {
            if g < w {
                notes.push(format!(
                    "iteration {}: {what} = {g}, not the schedule's {w}: the catalog has {n} for {task}",
                    it.iteration
                ));
            }
        }
        // The schedule's step in objects (uncapped), as `Plan::new` computes it.
        let next = cfg.target(it.iteration + 1).objects;
        let step = if next > want.objects {
            next - want.objects
        } else if it.iteration > 1 {
            let prev = cfg.target(it.iteration - 1).objects;
            (want.objects - prev.min(want.objects)).max(1)
        } else {
            want.objects.max(1)
        };
        if it.new_objects.len() < step {
            notes.push(format!(
                "iteration {}: T_O({}) has {} new objects, not {step}: the catalog's {} {task} objects are used up{}",
                it.iteration,
                it.iteration,
                it.new_objects.len(),
                have[0],
                if it.new_objects.is_empty() {
                    " (no residual is trained and T_O(i) is not evaluated in this iteration)"
                } else {
                    ""
                }
            ));
        }
    }
    notes
}

impl Plan {
    pub fn new(catalog: &Catalog, cfg: &FlywheelConfig, seed_object: &ObjectId) -> Result<Self> {
        let task = cfg.task;
        let mut objects: Vec<ObjectId> = catalog
            .objects_by_similarity(task, seed_object)?
            .into_iter()
            .filter(|o| !o.is_pour_target())
            .map(|o| o.id.clone())
            .collect();
        if objects.first() != Some(seed_object) {
            return Err(Error::Invalid(format!(
                "seed object {seed_object} is not a {task} object"
            )));
        }
        // The introduced objects come right after the seed's, in their order.
        for (k, o) in cfg.introduce.iter().enumerate() {
            let at = objects.iter().position(|x| x == &o.id).ok_or_else(|| {
                Error::Invalid(format!("introduced object {} is not a {task} object", o.id))
            })?;
            if at == 0 {
                return Err(Error::Invalid(format!(
                    "introduced object {} is the seed's own",
                    o.id
                )));
            }
            let id = objects.remove(at);
            objects.insert(1 + k, id);
        }
        let envs: Vec<EnvId> = catalog.environments().iter().map(|e| e.id).collect();
        let poses: Vec<PoseId> = catalog.pose_set(task).into_iter().map(|p| p.id).collect();
        let cap = |t: DatasetTarget| DatasetTarget {
            objects: t.objects.min(objects.len()),
            envs: t.envs.min(envs.len()),
            poses: t.poses.min(poses.len()),
            trajectories: t.trajectories,
        };
        let mut iterations = Vec::with_capacity(cfg.iterations);
        for i in 1..=cfg.iterations {
            let target = cap(cfg.target(i));
            let next = cap(cfg.target(i + 1)).objects;
            // Past the schedule, keep bringing in as many objects as the last step did.
            let step = if next > target.objects {
                next - target.objects
            } else {
                let prev = if i > 1 {
                    cap(cfg.target(i - 1)).objects
                } else {
                    0
                };
                (target.objects - prev.min(target.objects)).max(1)
            };
            let from = target.objects.min(objects.len());
            let to = (from + step).min(objects.len());
            iterations.push(IterationPlan {
                iteration: i,
                target,
                new_objects: objects[from..to].to_vec(),
            });
        }
        let schedule_notes =
            schedule_notes(cfg, &iterations, [objects.len(), envs.len(), poses.len()]);
        Ok(Plan {
            task,
            seed_object: seed_object.clone(),
            objects,
            envs,
            poses,
            iterations,
            schedule_notes,
        })
    }

    pub fn iteration(&self, i: usize) -> &IterationPlan {
        &self.iterations[i - 1]
    }

    /// Every object the run ever trains or evaluates on: the seed's and each `T_O(i)`.
    pub fn all_objects(&self) -> Vec<ObjectId> {
        let mut v = vec![self.seed_object.clone()];
        for it in &self.iterations {
            for o in &it.new_objects {
                if !v.contains(o) {
                    v.push(o.clone());
                }
            }
        }
        v
    }

    /// The widest environment and pose ranges of the run.
    pub fn max_target(&self) -> DatasetTarget {
        let mut t = self.iterations[0].target;
        for it in &self.iterations {
            t.objects = t.objects.max(it.target.objects);
            t.envs = t.envs.max(it.target.envs);
            t.poses = t.poses.max(it.target.poses);
            t.trajectories = t.trajectories.max(it.target.trajectories);
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_flags() {
        // Names and their round trip are dexfly-spec's tests.
        assert!(RunKind::Flywheel.uses_residual() && RunKind::Flywheel.uses_aep());
        assert!(!RunKind::NoBoth.uses_residual() && !RunKind::NoBoth.uses_aep());
        assert!(!RunKind::ReplayOnlyDefault.is_loop());
    }

    #[test]
    fn quick_is_the_papers_first_two_iterations_with_shorter_learning_and_episodes() {
        let cat = Catalog::bundled().unwrap();
        for task in Task::ALL {
            let quick = FlywheelConfig::preset(task, RunKind::Flywheel, Preset::Quick);
            let paper = FlywheelConfig::preset(task, RunKind::Flywheel, Preset::Paper);
            quick.validate().unwrap();
            assert_eq!(quick.iterations, 2, "{task}");
            assert_eq!(quick.schedule, paper.schedule[..2], "{task}");
            assert_eq!(
                quick.augment, paper.augment,
                "{task}: A_EP collects as in paper"
            );
            assert_eq!(quick.eval.max_steps, QUICK_HORIZON.min(task.max_steps()));
            assert!(quick.eval.max_steps < paper.eval.max_steps, "{task}");
            assert_eq!(
                (quick.base.steps, quick.base.batch_size),
                (QUICK_BASE_STEPS, QUICK_BASE_BATCH)
            );
            assert!(quick.base.steps < paper.base.steps);
            assert_eq!(quick.base.denoiser, paper.base.denoiser, "the same network");
            assert!(quick.residual.total_steps < paper.residual.total_steps);
            assert_eq!((quick.eval.oep_size, quick.eval.runs), (20, 2));
            // The same held-out sets' seeds: a quick run is scored like a paper run, on fewer
            // configurations.
            assert_eq!(
                (quick.oep_seed, quick.oep_dev_seed),
                (paper.oep_seed, paper.oep_dev_seed)
            );
            let seed = cat.seed_object(task).id.clone();
            Plan::new(&cat, &quick, &seed).unwrap();
        }
    }

    #[test]
    fn paper_schedules_follow_each_tasks_table_1_row() {
        let cat = Catalog::bundled().unwrap();
        // (O, E, P) of i = 1, 2, 3 in the paper's Table 1.
        let rows = [
            (Task::Grasp, [(1, 3, 5), (11, 8, 10), (22, 12, 15)]),
            (Task::Pour, [(1, 7, 3), (4, 9, 8), (12, 12, 10)]),
            (Task::Lift, [(1, 1, 1), (6, 5, 2), (26, 12, 5)]),
            (Task::Handover, [(1, 1, 1), (6, 5, 2), (20, 12, 5)]),
        ];
        for (task, row) in rows {
            let cfg = FlywheelConfig::preset(task, RunKind::Flywheel, Preset::Paper);
            cfg.validate().unwrap();
            let got: Vec<_> = cfg
                .schedule
                .iter()
                .map(|t| (t.objects, t.envs, t.poses))
                .collect();
            assert_eq!(got, row, "{task}");
            let traj: Vec<_> = cfg.schedule.iter().map(|t| t.trajectories).collect();
            assert_eq!(traj, [20, 100, 500], "{task}");
            let seed = cat.seed_object(task).id.clone();
            let plan = Plan::new(&cat, &cfg, &seed).unwrap();
            let n = plan.objects.len();
            for (it, want) in plan.iterations.iter().zip(row) {
                let t = it.target;
                assert_eq!(
                    (t.objects, t.envs, t.poses),
                    (want.0.min(n), want.1, want.2)
                );
            }
            let notes = plan.schedule_notes.join("\n");
            match task {
                // 78 and 77 objects: the rows fit.
                Task::Grasp | Task::Handover => assert!(notes.is_empty(), "{task}: {notes}"),
                // 12 cups: D_3 holds them all, none is left for T_O(3).
                Task::Pour => {
                    assert_eq!(n, 12);
                    assert!(plan.iteration(3).new_objects.is_empty());
                    assert_eq!(plan.schedule_notes.len(), 1, "{notes}");
                    assert!(notes.contains("T_O(3) has 0 new objects, not 8"), "{notes}");
                }
                // 19 lift objects against the row's 26.
                Task::Lift => {
                    assert_eq!(n, 19);
                    assert_eq!(plan.iteration(2).new_objects.len(), 13);
                    assert!(
                        notes.contains("iteration 3: O = 19, not the schedule's 26"),
                        "{notes}"
                    );
                    assert!(
                        notes.contains("T_O(2) has 13 new objects, not 20"),
                        "{notes}"
                    );
                    assert!(
                        notes.contains("T_O(3) has 0 new objects, not 20"),
                        "{notes}"
                    );
                }
            }
        }
        // The smoke preset is the same small schedule for every task and fits every catalog.
        for task in [Task::Grasp, Task::Pour, Task::Lift, Task::Handover] {
            let cfg = FlywheelConfig::preset(task, RunKind::Flywheel, Preset::Smoke);
            let seed = cat.seed_object(task).id.clone();
            assert!(
                Plan::new(&cat, &cfg, &seed)
                    .unwrap()
                    .schedule_notes
                    .is_empty()
            );
        }
    }

    #[test]
    fn paper_plan_follows_the_curriculum() {
        let cat = Catalog::bundled().unwrap();
        let cfg = FlywheelConfig::preset(Task::Grasp, RunKind::Flywheel, Preset::Paper);
        cfg.validate().unwrap();
        let seed = cat.seed_object(Task::Grasp).id.clone();
        let plan = Plan::new(&cat, &cfg, &seed).unwrap();
        assert_eq!(plan.iterations.len(), 3);
        assert_eq!(plan.iteration(1).new_objects.len(), 10);
        assert_eq!(plan.iteration(2).new_objects.len(), 11);
        assert_eq!(plan.iteration(3).new_objects.len(), 11);
        assert_eq!(plan.iteration(1).new_objects[0], plan.objects[1]);
        assert_eq!(plan.all_objects().len(), 33);
        let sm = FlywheelConfig::preset(Task::Lift, RunKind::NoBoth, Preset::Smoke);
        sm.validate().unwrap();
    }

    fn upload(id: &str, tasks: Vec<Task>) -> ObjectSpec {
        use dexfly_sim::catalog::{Category, Geometry, Mass, ObjectProperties};
        let props = ObjectProperties {
            name: id.into(),
            category: Category::Box,
            mass: Mass::Kg(0.1),
            friction: 0.8,
            restitution: 0.1,
            color: [0.5, 0.5, 0.5, 1.0],
            tasks,
        };
        let geometry = Geometry::Cuboid {
            half_extents: [0.025; 3],
        };
        ObjectSpec::new(ObjectId::parse(id).unwrap(), geometry, &props).unwrap()
    }

    #[test]
    fn introduced_objects_come_right_after_the_seeds_and_stay_in_the_run_config() {
        let base = Arc::new(Catalog::bundled().unwrap());
        let mut cfg = FlywheelConfig::preset(Task::Grasp, RunKind::Flywheel, Preset::Paper);
        let seed = base.seed_object(Task::Grasp).id.clone();
        let plain = Plan::new(&base, &cfg, &seed).unwrap();
        // No introduced objects: the very same catalog and config JSON as before the field.
        assert!(Arc::ptr_eq(&cfg.catalog(base.clone()).unwrap(), &base));
        assert!(!serde_json::to_string(&cfg).unwrap().contains("introduce"));
        cfg.introduce = vec![
            upload("u7_block", vec![Task::Grasp]),
            upload("u8_brick", vec![Task::Grasp, Task::Lift]),
        ];
        let cat = cfg.catalog(base.clone()).unwrap();
        let plan = Plan::new(&cat, &cfg, &seed).unwrap();
        assert_eq!(plan.objects[0], seed);
        assert_eq!(plan.objects[1].as_str(), "u7_block");
        assert_eq!(plan.objects[2].as_str(), "u8_brick");
        // The catalog's own follow in their order, shifted by two.
        assert_eq!(plan.objects[3..], plain.objects[1..]);
        let to1: Vec<&str> = plan.iterations[0]
            .new_objects
            .iter()
            .map(|o| o.as_str())
            .collect();
        assert_eq!(to1[..2], ["u7_block", "u8_brick"]);
        // The run keeps them: its config reads back to the same JSON (so the same hash).
        let json = serde_json::to_value(&cfg).unwrap();
        let back: FlywheelConfig = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(serde_json::to_value(&back).unwrap(), json);
        assert_eq!(json["introduce"][1]["id"], "u8_brick");
        // An object made for another task is refused, naming it.
        cfg.introduce = vec![upload("u9_tray", vec![Task::Lift])];
        let e = cfg.catalog(base).unwrap_err().to_string();
        assert!(e.contains("u9_tray is not for grasp"), "{e}");
    }
}
