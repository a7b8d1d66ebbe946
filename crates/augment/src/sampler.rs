//! The scenario sampler (paper appendix "Scenario Sampling Strategy"): pick N scenarios from
//! objects × environments × poses so that every factor value is represented, the rest at random
//! without replacement, deterministically for a seed. Configurations held out of training (the
//! flywheel's test sets) can be excluded: the sampler then never picks them, and keeps covering
//! every factor value with the configurations that are left.

use std::collections::HashSet;

use dexfly_core::{EnvId, ObjectId, PoseId};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// One scenario configuration before it is placed in a world.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ScenarioSpec {
    pub object: ObjectId,
    pub env: EnvId,
    pub pose: PoseId,
}

/// What the sampler picked.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sampling {
    /// Sorted by (object in the given order, env, pose); the index is the scenario's index.
    pub scenarios: Vec<ScenarioSpec>,
    /// Whether every object, env and pose appears at least once.
    pub complete: bool,
    pub warnings: Vec<String>,
}

/// Samples scenarios from O × E × P, minus any excluded configurations.
#[derive(Debug, Clone)]
pub struct ScenarioSampler {
    objects: Vec<ObjectId>,
    envs: Vec<EnvId>,
    poses: Vec<PoseId>,
    /// Excluded configurations, as indices into the factor lists.
    excluded: HashSet<Idx>,
}

/// A configuration as indices into the factor lists: (object, env, pose).
type Idx = (usize, usize, usize);

fn dedup<T: Clone + Eq + std::hash::Hash>(v: &[T]) -> Vec<T> {
    let mut seen = HashSet::new();
    v.iter().filter(|x| seen.insert(*x)).cloned().collect()
}

impl ScenarioSampler {
    /// Factor lists, duplicates dropped (first occurrence kept); none may be empty.
    pub fn new(objects: &[ObjectId], envs: &[EnvId], poses: &[PoseId]) -> Result<Self> {
        let s = ScenarioSampler {
            objects: dedup(objects),
            envs: dedup(envs),
            poses: dedup(poses),
            excluded: HashSet::new(),
        };
        for (empty, what) in [
            (s.objects.is_empty(), "objects"),
            (s.envs.is_empty(), "environments"),
            (s.poses.is_empty(), "poses"),
        ] {
            if empty {
                return Err(Error::EmptyFactor(what));
            }
        }
        Ok(s)
    }

    /// The same sampler that never picks `specs` (those outside O × E × P change nothing).
    pub fn excluding(mut self, specs: &[ScenarioSpec]) -> Self {
        for s in specs {
            let o = self.objects.iter().position(|x| *x == s.object);
            let e = self.envs.iter().position(|x| *x == s.env);
            let p = self.poses.iter().position(|x| *x == s.pose);
            if let (Some(o), Some(e), Some(p)) = (o, e, p) {
                self.excluded.insert((o, e, p));
            }
        }
        self
    }

    /// |O| · |E| · |P| less the excluded configurations: how many scenarios can be drawn.
    pub fn space_size(&self) -> usize {
        self.objects.len() * self.envs.len() * self.poses.len() - self.excluded.len()
    }

    fn spec(&self, (o, e, p): Idx) -> ScenarioSpec {
        ScenarioSpec {
            object: self.objects[o].clone(),
            env: self.envs[e],
            pose: self.poses[p],
        }
    }

    /// Every configuration not excluded and not in `taken`, in (object, env, pose) order.
    fn rest(&self, taken: &HashSet<Idx>) -> Vec<Idx> {
        let (no, ne, np) = (self.objects.len(), self.envs.len(), self.poses.len());
        (0..no)
            .flat_map(|o| (0..ne).flat_map(move |e| (0..np).map(move |p| (o, e, p))))
            .filter(|t| !taken.contains(t) && !self.excluded.contains(t))
            .collect()
    }

    /// `n` more scenarios that are neither excluded nor in `used`, uniformly without
    /// replacement (fewer when the space runs out), sorted like [`ScenarioSampler::sample`]'s:
    /// the fresh draws of a top-up.
    pub fn sample_fresh(&self, n: usize, seed: u64, used: &[ScenarioSpec]) -> Vec<ScenarioSpec> {
        let index = |s: &ScenarioSpec| -> Option<Idx> {
            Some((
                self.objects.iter().position(|x| *x == s.object)?,
                self.envs.iter().position(|x| *x == s.env)?,
                self.poses.iter().position(|x| *x == s.pose)?,
            ))
        };
        let taken: HashSet<Idx> = used.iter().filter_map(index).collect();
        let rest = self.rest(&taken);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let k = n.min(rest.len());
        let mut picked: Vec<Idx> = rand::seq::index::sample(&mut rng, rest.len(), k)
            .iter()
            .map(|i| rest[i])
            .collect();
        picked.sort_unstable();
        picked.into_iter().map(|t| self.spec(t)).collect()
    }

    /// N scenarios, distinct. When N ≥ max(|O|, |E|, |P|) every object, env and pose appears at
    /// least once (a first pass walks shuffled copies of the three lists side by side, so the
    /// smaller lists repeat evenly), and the remaining N − max picks are uniform without
    /// replacement from the rest of the space. When N is smaller the first pass is cut short:
    /// each factor then shows min(N, its size) distinct values, `complete` is false and a
    /// warning says so — the run goes on covering as much as it can rather than failing, because
    /// an early flywheel iteration (5 scenarios for 20 trajectories) cannot cover 12
    /// environments and should not have to. N = 0 or N > |O|·|E|·|P| is an error.
    ///
    /// Excluded configurations are never picked: a first-pass tuple that is excluded gives way
    /// to the allowed tuple keeping most of its values that would otherwise go uncovered, and
    /// the uniform picks come from what is allowed. Without exclusions the draw is the same as
    /// before they existed. Should exclusions leave a factor value uncovered, `complete` is
    /// false and a warning says how many.
    pub fn sample(&self, n: usize, seed: u64) -> Result<Sampling> {
        if n == 0 {
            return Err(Error::NoScenarios);
        }
        let space = self.space_size();
        if n > space {
            return Err(Error::TooManyScenarios {
                requested: n,
                available: space,
            });
        }
        let (no, ne, np) = (self.objects.len(), self.envs.len(), self.poses.len());
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut shuffled = |k: usize| {
            let mut v: Vec<usize> = (0..k).collect();
            v.shuffle(&mut rng);
            v
        };
        let (so, se, sp) = (shuffled(no), shuffled(ne), shuffled(np));
        let widest = no.max(ne).max(np);
        // The first pass: the shuffled lists side by side. Without exclusions its tuples are
        // distinct (i ≠ j below widest ≤ lcm(no, ne, np) differ in some list) and allowed.
        let wanted: Vec<Idx> = (0..n.min(widest))
            .map(|i| (so[i % no], se[i % ne], sp[i % np]))
            .collect();
        let mut covered = [vec![false; no], vec![false; ne], vec![false; np]];
        let mut taken: HashSet<Idx> = HashSet::new();
        let mut picked: Vec<Idx> = Vec::with_capacity(n);
        for (i, &w) in wanted.iter().enumerate() {
            let t = if !taken.contains(&w) && !self.excluded.contains(&w) {
                Some(w)
            } else {
                self.replacement(w, &wanted[i + 1..], &covered, &taken, [&so, &se, &sp])
            };
            if let Some(t) = t {
                taken.insert(t);
                picked.push(t);
                covered[0][t.0] = true;
                covered[1][t.1] = true;
                covered[2][t.2] = true;
            }
        }
        if !self.excluded.is_empty() && n >= widest {
            self.cover_the_rest(&mut picked, &mut taken, n);
        }
        if picked.len() < n {
            let rest = self.rest(&taken);
            let idx = rand::seq::index::sample(&mut rng, rest.len(), n - picked.len());
            picked.extend(idx.iter().map(|i| rest[i]));
        }
        picked.sort_unstable();
        let mut uncovered = Vec::new();
        for &(o, e, p) in &picked {
            covered[0][o] = true;
            covered[1][e] = true;
            covered[2][p] = true;
        }
        for (f, what) in ["objects", "environments", "poses"].iter().enumerate() {
            let k = covered[f].iter().filter(|c| !**c).count();
            if k > 0 {
                uncovered.push(format!("{k} {what}"));
            }
        }
        let scenarios = picked.into_iter().map(|t| self.spec(t)).collect();
        let mut warnings = Vec::new();
        if n < widest {
            warnings.push(format!(
                "{n} scenarios cannot cover {no} objects, {ne} environments and {np} poses; \
                 each factor shows min({n}, its size) distinct values"
            ));
        } else if !uncovered.is_empty() {
            warnings.push(format!(
                "the excluded (held-out) configurations leave {} without a scenario",
                uncovered.join(", ")
            ));
        }
        Ok(Sampling {
            scenarios,
            complete: warnings.is_empty(),
            warnings,
        })
    }

    /// After an excluded first pass, brings in each factor value still uncovered: with a tuple
    /// of its own while `picked` has room for `n`, else by swapping out a picked tuple whose
    /// values that nothing else covers the newcomer covers too. A value no allowed tuple can
    /// bring in stays uncovered (the warning says so). Deterministic: no randomness, fixed order.
    fn cover_the_rest(&self, picked: &mut Vec<Idx>, taken: &mut HashSet<Idx>, n: usize) {
        let sizes = [self.objects.len(), self.envs.len(), self.poses.len()];
        let vals = |t: Idx| [t.0, t.1, t.2];
        let mut gave_up: HashSet<(usize, usize)> = HashSet::new();
        loop {
            let mut count = [vec![0usize; sizes[0]], vec![0; sizes[1]], vec![0; sizes[2]]];
            for &t in picked.iter() {
                for (f, v) in vals(t).into_iter().enumerate() {
                    count[f][v] += 1;
                }
            }
            let missing = (0..3)
                .flat_map(|f| (0..sizes[f]).map(move |v| (f, v)))
                .find(|&(f, v)| count[f][v] == 0 && !gave_up.contains(&(f, v)));
            let Some((f, v)) = missing else {
                return;
            };
            let with_v: Vec<Idx> = self
                .rest(taken)
                .into_iter()
                .filter(|&t| vals(t)[f] == v)
                .collect();
            let gain = |t: Idx| (0..3).filter(|&g| count[g][vals(t)[g]] == 0).count();
            let mut placed = false;
            if picked.len() < n {
                // The first best by the values it brings in.
                let mut best: Option<(usize, Idx)> = None;
                for &t in &with_v {
                    if best.is_none_or(|(b, _)| gain(t) > b) {
                        best = Some((gain(t), t));
                    }
                }
                if let Some((_, t)) = best {
                    picked.push(t);
                    taken.insert(t);
                    placed = true;
                }
            } else {
                'swap: for i in 0..picked.len() {
                    let old = vals(picked[i]);
                    for &t in &with_v {
                        let new = vals(t);
                        // What only the old tuple covers, the new one must cover too.
                        if (0..3).all(|g| count[g][old[g]] > 1 || new[g] == old[g]) {
                            taken.remove(&picked[i]);
                            picked[i] = t;
                            taken.insert(t);
                            placed = true;
                            break 'swap;
                        }
                    }
                }
            }
            if !placed {
                gave_up.insert((f, v));
            }
        }
    }

    /// A stand-in for the first pass's tuple `w` when it is excluded: the allowed, untaken
    /// tuple that keeps most of `w`'s values that would otherwise go uncovered (not covered yet
    /// and not wanted again in `later`), then most of its values; ties go to the first in the
    /// shuffled order. `None` when every allowed tuple is taken.
    fn replacement(
        &self,
        w: Idx,
        later: &[Idx],
        covered: &[Vec<bool>; 3],
        taken: &HashSet<Idx>,
        order: [&[usize]; 3],
    ) -> Option<Idx> {
        let needed = [
            !covered[0][w.0] && !later.iter().any(|l| l.0 == w.0),
            !covered[1][w.1] && !later.iter().any(|l| l.1 == w.1),
            !covered[2][w.2] && !later.iter().any(|l| l.2 == w.2),
        ];
        let mut best: Option<((usize, usize), Idx)> = None;
        for &o in order[0] {
            for &e in order[1] {
                for &p in order[2] {
                    let t = (o, e, p);
                    if taken.contains(&t) || self.excluded.contains(&t) {
                        continue;
                    }
                    let same = [o == w.0, e == w.1, p == w.2];
                    let kept = (0..3).filter(|&f| same[f] && needed[f]).count();
                    let score = (kept, same.iter().filter(|s| **s).count());
                    if best.is_none_or(|(b, _)| score > b) {
                        best = Some((score, t));
                    }
                }
            }
        }
        best.map(|(_, t)| t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sampler(o: usize, e: usize, p: usize) -> ScenarioSampler {
        let objects: Vec<ObjectId> = (0..o)
            .map(|i| ObjectId::parse(&format!("obj_{i}")).unwrap())
            .collect();
        let envs: Vec<EnvId> = (0..e as u32).map(EnvId).collect();
        let poses: Vec<PoseId> = (0..p as u32).map(PoseId).collect();
        ScenarioSampler::new(&objects, &envs, &poses).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        #[test]
        fn covers_every_factor_counts_and_is_deterministic(
            o in 1usize..6, e in 1usize..13, p in 1usize..11, extra in 0usize..40, seed: u64,
        ) {
            let s = sampler(o, e, p);
            let widest = o.max(e).max(p);
            let n = (widest + extra).min(s.space_size());
            let got = s.sample(n, seed).unwrap();
            prop_assert!(got.complete);
            prop_assert_eq!(got.scenarios.len(), n);
            let distinct: HashSet<_> = got.scenarios.iter().collect();
            prop_assert_eq!(distinct.len(), n);
            let objs: HashSet<_> = got.scenarios.iter().map(|s| &s.object).collect();
            let envs: HashSet<_> = got.scenarios.iter().map(|s| s.env).collect();
            let poses: HashSet<_> = got.scenarios.iter().map(|s| s.pose).collect();
            prop_assert_eq!((objs.len(), envs.len(), poses.len()), (o, e, p));
            prop_assert_eq!(&got, &s.sample(n, seed).unwrap());
        }

        #[test]
        fn too_few_scenarios_cover_as_many_as_possible(
            e in 2usize..13, p in 1usize..11, n in 1usize..13, seed: u64,
        ) {
            let s = sampler(1, e, p);
            prop_assume!(n < e.max(p));
            let got = s.sample(n, seed).unwrap();
            prop_assert!(!got.complete);
            prop_assert_eq!(got.warnings.len(), 1);
            let envs: HashSet<_> = got.scenarios.iter().map(|s| s.env).collect();
            let poses: HashSet<_> = got.scenarios.iter().map(|s| s.pose).collect();
            prop_assert_eq!(envs.len(), n.min(e));
            prop_assert_eq!(poses.len(), n.min(p));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(96))]

        /// Held-out configurations are never drawn, whatever the seed and size, and the
        /// coverage flag tells the truth.
        #[test]
        fn excluded_configurations_are_never_picked(
            o in 1usize..5, e in 1usize..13, p in 1usize..11, held in 0usize..12,
            extra in 0usize..30, seed: u64,
        ) {
            let s = sampler(o, e, p);
            let all = s.sample(s.space_size(), 0).unwrap().scenarios;
            let excluded: Vec<ScenarioSpec> =
                all.iter().step_by(all.len() / held.max(1) + 1).take(held).cloned().collect();
            let s = s.excluding(&excluded);
            prop_assume!(s.space_size() > 0);
            let n = (o.max(e).max(p) + extra).min(s.space_size());
            let got = s.sample(n, seed).unwrap();
            prop_assert_eq!(got.scenarios.len(), n);
            prop_assert!(got.scenarios.iter().all(|x| !excluded.contains(x)));
            let distinct: HashSet<_> = got.scenarios.iter().collect();
            prop_assert_eq!(distinct.len(), n);
            let objs: HashSet<_> = got.scenarios.iter().map(|s| &s.object).collect();
            let envs: HashSet<_> = got.scenarios.iter().map(|s| s.env).collect();
            let poses: HashSet<_> = got.scenarios.iter().map(|s| s.pose).collect();
            let all_covered = (objs.len(), envs.len(), poses.len()) == (o, e, p);
            prop_assert_eq!(got.complete, all_covered, "{:?}", got.warnings);
            let fresh = s.sample_fresh(5, seed, &got.scenarios);
            prop_assert_eq!(fresh.len(), 5.min(s.space_size() - n));
            prop_assert!(fresh.iter().all(|x| !excluded.contains(x) && !got.scenarios.contains(x)));
        }
    }

    /// Holding out a configuration the first pass wanted keeps every factor value covered.
    #[test]
    fn a_held_out_first_pass_pick_is_replaced_keeping_coverage() {
        let s = sampler(3, 12, 2);
        for seed in 0..50 {
            let plain = s.sample(12, seed).unwrap();
            let held = &plain.scenarios[..3];
            let got = s.clone().excluding(held).sample(12, seed).unwrap();
            assert!(got.complete, "seed {seed}: {:?}", got.warnings);
            assert!(got.scenarios.iter().all(|x| !held.contains(x)));
        }
        // The smoke warm-up's shape: 1 object × 2 envs × 2 poses, n = 2, any one configuration
        // held out: the two picks still cover both envs and both poses (a swap if need be).
        let small = sampler(1, 2, 2);
        for held in small.sample(4, 0).unwrap().scenarios {
            for seed in 0..20 {
                let got = small
                    .clone()
                    .excluding(std::slice::from_ref(&held))
                    .sample(2, seed);
                let got = got.unwrap();
                assert!(got.complete, "{held:?}, seed {seed}: {:?}", got.scenarios);
                assert!(!got.scenarios.contains(&held));
            }
        }
        // Excluding nothing changes nothing.
        assert_eq!(
            s.clone().excluding(&[]).sample(20, 3).unwrap(),
            s.sample(20, 3).unwrap()
        );
        // Exclusions count against the space.
        let one = sampler(1, 1, 2);
        let first = one.sample(1, 0).unwrap().scenarios;
        let one = one.excluding(&first);
        assert_eq!(one.space_size(), 1);
        assert!(matches!(
            one.sample(2, 0),
            Err(Error::TooManyScenarios {
                requested: 2,
                available: 1
            })
        ));
    }

    #[test]
    fn rejects_zero_and_oversized_requests() {
        let s = sampler(2, 3, 2);
        assert!(matches!(s.sample(0, 1), Err(Error::NoScenarios)));
        assert!(matches!(
            s.sample(13, 1),
            Err(Error::TooManyScenarios {
                requested: 13,
                available: 12
            })
        ));
        assert_eq!(s.sample(12, 1).unwrap().scenarios.len(), 12);
        assert!(ScenarioSampler::new(&[], &[EnvId(0)], &[PoseId(0)]).is_err());
    }

    #[test]
    fn different_seeds_pick_differently() {
        let s = sampler(3, 12, 10);
        assert_ne!(s.sample(30, 1).unwrap(), s.sample(30, 2).unwrap());
    }
}
