//! The scenario sampler (paper appendix "Scenario Sampling Strategy"): pick N scenarios from
//! objects × environments × poses so that every factor value is represented, the rest at random
//! without replacement, deterministically for a seed.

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

/// Samples scenarios from O × E × P.
#[derive(Debug, Clone)]
pub struct ScenarioSampler {
    objects: Vec<ObjectId>,
    envs: Vec<EnvId>,
    poses: Vec<PoseId>,
}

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

    /// |O| · |E| · |P|.
    pub fn space_size(&self) -> usize {
        self.objects.len() * self.envs.len() * self.poses.len()
    }

    /// N scenarios, distinct. When N ≥ max(|O|, |E|, |P|) every object, env and pose appears at
    /// least once (a first pass walks shuffled copies of the three lists side by side, so the
    /// smaller lists repeat evenly), and the remaining N − max picks are uniform without
    /// replacement from the rest of the space. When N is smaller the first pass is cut short:
    /// each factor then shows min(N, its size) distinct values, `complete` is false and a
    /// warning says so — the run goes on covering as much as it can rather than failing, because
    /// an early flywheel iteration (5 scenarios for 20 trajectories) cannot cover 12
    /// environments and should not have to. N = 0 or N > |O|·|E|·|P| is an error.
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
        // Tuples as indices into the factor lists: (object, env, pose).
        let mut picked: Vec<(usize, usize, usize)> = (0..n.min(widest))
            .map(|i| (so[i % no], se[i % ne], sp[i % np]))
            .collect();
        if n > widest {
            let taken: HashSet<_> = picked.iter().copied().collect();
            let rest: Vec<(usize, usize, usize)> = (0..no)
                .flat_map(|o| (0..ne).flat_map(move |e| (0..np).map(move |p| (o, e, p))))
                .filter(|t| !taken.contains(t))
                .collect();
            let idx = rand::seq::index::sample(&mut rng, rest.len(), n - widest);
            picked.extend(idx.iter().map(|i| rest[i]));
        }
        picked.sort_unstable();
        let scenarios = picked
            .into_iter()
            .map(|(o, e, p)| ScenarioSpec {
                object: self.objects[o].clone(),
                env: self.envs[e],
                pose: self.poses[p],
            })
            .collect();
        let complete = n >= widest;
        let warnings = if complete {
            Vec::new()
        } else {
            vec![format!(
                "{n} scenarios cannot cover {no} objects, {ne} environments and {np} poses; \
                 each factor shows min({n}, its size) distinct values"
            )]
        };
        Ok(Sampling {
            scenarios,
            complete,
            warnings,
        })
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
