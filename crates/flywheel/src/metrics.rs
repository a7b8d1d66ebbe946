//! The paper's figures computed from what a run wrote: dataset diversity (O, E, P, configs),
//! success rate mean ± std over runs with a bootstrap interval over configurations, and JointDiff (mean absolute arm-joint difference from the
//! nominal seed trajectory, over normalised time).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use dexfly_core::Trajectory;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Mean and sample standard deviation (n − 1; 0 for one value).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
}

pub fn mean_std(v: &[f64]) -> MeanStd {
    if v.is_empty() {
        return MeanStd {
            mean: 0.0,
            std: 0.0,
        };
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    MeanStd {
        mean,
        std: var.sqrt(),
    }
}

/// A confidence interval `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

/// Resamples of [`bootstrap_ci95`].
pub const BOOTSTRAP_RESAMPLES: usize = 2000;
/// The fixed seed of [`bootstrap_ci95`]'s resampling: the same successes give the same interval.
pub const BOOTSTRAP_SEED: u64 = 0xB007_57A9;

/// 95 % percentile bootstrap interval of a set's success rate over its configurations:
/// `per_config[k]` is configuration k's success rate over the runs; [`BOOTSTRAP_RESAMPLES`]
/// resamples draw as many configurations with replacement (ChaCha8 from [`BOOTSTRAP_SEED`]), and
/// the interval is the 2.5 % and 97.5 % order statistics of their means. It measures how much the
/// rate depends on which configurations the set happened to hold (with 40 of them, about ± 15
/// points at 50 %), which the std over runs does not. `None` for no configurations.
pub fn bootstrap_ci95(per_config: &[f64]) -> Option<Interval> {
    use rand::{Rng, SeedableRng};
    let n = per_config.len();
    if n == 0 {
        return None;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
    let mut means: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            (0..n)
                .map(|_| per_config[rng.random_range(0..n)])
                .sum::<f64>()
                / n as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    let b = BOOTSTRAP_RESAMPLES as f64;
    let lo = (0.025 * b).floor() as usize;
    let hi = ((0.975 * b).ceil() as usize).saturating_sub(1);
    Some(Interval {
        lo: means[lo],
        hi: means[hi.min(means.len() - 1)],
    })
}

/// A set's figures from its episodes' outcomes, `success[r][k]` = run r, configuration k.
#[derive(Debug, Clone, PartialEq)]
pub struct SuccessStats {
    /// Success rate of each run.
    pub per_run: Vec<f64>,
    /// Mean ± sample std of `per_run`.
    pub sr: MeanStd,
    /// Success rate of each configuration over the runs.
    pub per_config: Vec<f64>,
    /// [`bootstrap_ci95`] of `per_config`.
    pub ci95: Option<Interval>,
}

/// [`SuccessStats`] of `success` (runs × configurations, every run the same length).
pub fn success_stats(success: &[Vec<bool>]) -> SuccessStats {
    let rate = |n: usize, of: usize| n as f64 / of.max(1) as f64;
    let per_run: Vec<f64> = success
        .iter()
        .map(|r| rate(r.iter().filter(|s| **s).count(), r.len()))
        .collect();
    let configs = success.first().map_or(0, Vec::len);
    let per_config: Vec<f64> = (0..configs)
        .map(|k| {
            let hits = success.iter().filter(|r| r.get(k) == Some(&true)).count();
            rate(hits, success.len())
        })
        .collect();
    SuccessStats {
        sr: mean_std(&per_run),
        ci95: bootstrap_ci95(&per_config),
        per_run,
        per_config,
    }
}

/// One trajectory file of a dataset, as the report lists it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    /// Relative to the run directory.
    pub path: String,
    pub sha256: String,
    pub size_bytes: u64,
    pub object_id: String,
    pub env_id: u32,
    pub pose_id: u32,
    pub success: bool,
}

/// Diversity of a dataset: distinct objects, environments, poses and (object, env, pose) triples.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Diversity {
    pub o: usize,
    pub e: usize,
    pub p: usize,
    pub configs: usize,
    pub trajectories: usize,
}

pub fn diversity(files: &[FileEntry]) -> Diversity {
    let o: BTreeSet<_> = files.iter().map(|f| f.object_id.as_str()).collect();
    let e: BTreeSet<_> = files.iter().map(|f| f.env_id).collect();
    let p: BTreeSet<_> = files.iter().map(|f| f.pose_id).collect();
    let c: BTreeSet<_> = files
        .iter()
        .map(|f| (f.object_id.as_str(), f.env_id, f.pose_id))
        .collect();
    Diversity {
        o: o.len(),
        e: e.len(),
        p: p.len(),
        configs: c.len(),
        trajectories: files.len(),
    }
}

/// Reads `file` (relative to `root`), hashes it and lists it.
pub fn file_entry(root: &Path, file: &Path) -> Result<FileEntry> {
    use sha2::{Digest, Sha256};
    let bytes = std::fs::read(file).map_err(|source| Error::Io {
        path: file.display().to_string(),
        source,
    })?;
    let traj = dexfly_dataset::read_bytes(&bytes).map_err(|source| Error::Dataset {
        path: file.display().to_string(),
        source,
    })?;
    let rel = file.strip_prefix(root).unwrap_or(file);
    Ok(FileEntry {
        path: rel.to_string_lossy().into_owned(),
        sha256: hex::encode(Sha256::digest(&bytes)),
        size_bytes: bytes.len() as u64,
        object_id: traj.meta.scenario.object_id.to_string(),
        env_id: traj.meta.scenario.env_id.0,
        pose_id: traj.meta.scenario.pose_id.0,
        success: traj.meta.success,
    })
}

/// Arm joint positions (the 7 arm joints of every arm) per step.
fn arm_joints(t: &Trajectory) -> Vec<Vec<f32>> {
    t.steps
        .iter()
        .map(|s| {
            s.obs
                .arms
                .iter()
                .flat_map(|a| a.joint_pos.iter().take(7).copied())
                .collect()
        })
        .collect()
}

/// Mean absolute joint difference (rad) between `adapted` and `nominal`, both resampled to
/// normalised time (100 points, nearest step): the paper's JointDiff.
pub fn joint_diff(nominal: &Trajectory, adapted: &Trajectory) -> Option<f64> {
    let (a, b) = (arm_joints(nominal), arm_joints(adapted));
    if a.is_empty() || b.is_empty() || a[0].len() != b[0].len() {
        return None;
    }
    const N: usize = 100;
    fn at(v: &[Vec<f32>], k: usize) -> &[f32] {
        &v[(k * (v.len() - 1)) / (N - 1)]
    }
    let mut sum = 0.0;
    let mut n = 0usize;
    for k in 0..N {
        for (x, y) in at(&a, k).iter().zip(at(&b, k)) {
            sum += f64::from((x - y).abs());
            n += 1;
        }
    }
    Some(sum / n.max(1) as f64)
}

/// Mean JointDiff of `files` against `nominal` (files that fail to read are an error).
pub fn dataset_joint_diff(nominal: &Trajectory, files: &[PathBuf]) -> Result<Option<f64>> {
    let mut v = Vec::new();
    for f in files {
        let t = dexfly_dataset::read_trajectory(f).map_err(|source| Error::Dataset {
            path: f.display().to_string(),
            source,
        })?;
        if let Some(d) = joint_diff(nominal, &t) {
            v.push(d);
        }
    }
    Ok((!v.is_empty()).then(|| mean_std(&v).mean))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_std_matches_hand_values() {
        let m = mean_std(&[0.2, 0.4, 0.6]);
        assert!((m.mean - 0.4).abs() < 1e-12);
        assert!((m.std - 0.2).abs() < 1e-12);
        assert_eq!(mean_std(&[1.0]).std, 0.0);
        assert_eq!(mean_std(&[]).mean, 0.0);
    }

    #[test]
    fn bootstrap_interval_of_a_known_dataset() {
        // 40 configurations, half of them always succeed: the bootstrap mean is
        // Binomial(40, 0.5) / 40, whose 2.5 % and 97.5 % quantiles are 14/40 and 26/40.
        let v: Vec<f64> = (0..40).map(|k| f64::from(u8::from(k % 2 == 0))).collect();
        let ci = bootstrap_ci95(&v).unwrap();
        assert!((ci.lo - 0.35).abs() <= 0.025 + 1e-12, "{ci:?}");
        assert!((ci.hi - 0.65).abs() <= 0.025 + 1e-12, "{ci:?}");
        // Deterministic: the same data give the same interval.
        assert_eq!(bootstrap_ci95(&v), Some(ci));
        // Certain outcomes have a degenerate interval; one configuration is its own rate.
        assert_eq!(
            bootstrap_ci95(&[1.0; 40]),
            Some(Interval { lo: 1.0, hi: 1.0 })
        );
        assert_eq!(
            bootstrap_ci95(&[0.0; 7]),
            Some(Interval { lo: 0.0, hi: 0.0 })
        );
        assert_eq!(bootstrap_ci95(&[0.6]), Some(Interval { lo: 0.6, hi: 0.6 }));
        assert_eq!(bootstrap_ci95(&[]), None);
        // Fewer configurations, wider interval.
        let few = bootstrap_ci95(&v[..10]).unwrap();
        assert!(few.hi - few.lo > ci.hi - ci.lo, "{few:?} {ci:?}");
    }

    #[test]
    fn success_stats_per_run_and_per_config() {
        let s = success_stats(&[
            vec![true, false, false, true],
            vec![true, true, false, false],
        ]);
        assert_eq!(s.per_run, vec![0.5, 0.5]);
        assert_eq!(s.per_config, vec![1.0, 0.5, 0.0, 0.5]);
        assert_eq!(s.sr.std, 0.0);
        let ci = s.ci95.unwrap();
        assert!(
            ci.lo < 0.5 && ci.hi > 0.5 && ci.lo >= 0.0 && ci.hi <= 1.0,
            "{ci:?}"
        );
        let all = success_stats(&[vec![true; 3], vec![true; 3]]);
        assert_eq!(all.ci95, Some(Interval { lo: 1.0, hi: 1.0 }));
    }

    #[test]
    fn diversity_counts_distinct_values() {
        let f = |o: &str, e, p| FileEntry {
            path: String::new(),
            sha256: String::new(),
            size_bytes: 0,
            object_id: o.into(),
            env_id: e,
            pose_id: p,
            success: true,
        };
        let d = diversity(&[f("a", 0, 0), f("a", 0, 0), f("b", 1, 0), f("a", 1, 2)]);
        assert_eq!((d.o, d.e, d.p, d.configs, d.trajectories), (2, 2, 2, 3, 4));
    }
}
