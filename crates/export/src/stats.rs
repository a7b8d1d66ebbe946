//! Per-dimension min / max / mean / std / count, the statistics LeRobot normalizes with. Sums are
//! kept in f64 around a per-dimension shift (the first value seen) so the variance does not lose
//! its digits to cancellation on large values such as the global frame `index`.

use serde_json::{Value, json};

#[derive(Debug, Clone)]
pub(crate) struct Stats {
    min: Vec<f64>,
    max: Vec<f64>,
    shift: Vec<f64>,
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
    count: u64,
}

impl Stats {
    pub fn new(dim: usize) -> Stats {
        Stats {
            min: vec![f64::INFINITY; dim],
            max: vec![f64::NEG_INFINITY; dim],
            shift: vec![0.0; dim],
            sum: vec![0.0; dim],
            sum_sq: vec![0.0; dim],
            count: 0,
        }
    }

    /// Adds one frame (`row.len()` must be the dimension).
    pub fn push(&mut self, row: impl IntoIterator<Item = f64>) {
        let first = self.count == 0;
        for (j, x) in row.into_iter().enumerate() {
            if first {
                self.shift[j] = x;
            }
            self.min[j] = self.min[j].min(x);
            self.max[j] = self.max[j].max(x);
            let d = x - self.shift[j];
            self.sum[j] += d;
            self.sum_sq[j] += d * d;
        }
        self.count += 1;
    }

    /// Adds every frame of `other` (same dimension).
    pub fn merge(&mut self, other: &Stats) {
        if other.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = other.clone();
            return;
        }
        let (n, m) = (self.count as f64, other.count as f64);
        for j in 0..self.min.len() {
            self.min[j] = self.min[j].min(other.min[j]);
            self.max[j] = self.max[j].max(other.max[j]);
            // Re-express other's sums around our shift: x - a = (x - b) + (b - a).
            let delta = other.shift[j] - self.shift[j];
            self.sum[j] += other.sum[j] + m * delta;
            self.sum_sq[j] += other.sum_sq[j] + 2.0 * delta * other.sum[j] + m * delta * delta;
        }
        self.count = (n + m) as u64;
    }

    pub fn count(&self) -> u64 {
        self.count
    }
    pub fn min(&self) -> Vec<f64> {
        self.min.clone()
    }
    pub fn max(&self) -> Vec<f64> {
        self.max.clone()
    }
    pub fn mean(&self) -> Vec<f64> {
        let n = self.count.max(1) as f64;
        (0..self.sum.len())
            .map(|j| self.shift[j] + self.sum[j] / n)
            .collect()
    }
    /// Population standard deviation (what LeRobot's `compute_episode_stats` reports).
    pub fn std(&self) -> Vec<f64> {
        let n = self.count.max(1) as f64;
        (0..self.sum.len())
            .map(|j| {
                let m = self.sum[j] / n;
                (self.sum_sq[j] / n - m * m).max(0.0).sqrt()
            })
            .collect()
    }

    /// The per-dimension statistics LeRobot stores beside `count`, by name.
    pub const NAMES: [&'static str; 4] = ["min", "max", "mean", "std"];

    /// One of [`Stats::NAMES`] (`std` for any other name).
    pub fn named(&self, name: &str) -> Vec<f64> {
        match name {
            "min" => self.min(),
            "max" => self.max(),
            "mean" => self.mean(),
            _ => self.std(),
        }
    }

    /// `{"min": [...], "max": [...], "mean": [...], "std": [...], "count": [n]}`.
    pub fn to_json(&self) -> Value {
        json!({
            "min": self.min(),
            "max": self.max(),
            "mean": self.mean(),
            "std": self.std(),
            "count": [self.count],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merged_stats_equal_stats_of_the_concatenation() {
        let a: Vec<f64> = (0..50).map(|i| 1.0e6 + i as f64 * 0.5).collect();
        let b: Vec<f64> = (0..30).map(|i| -3.0 + i as f64).collect();
        let (mut sa, mut sb, mut all) = (Stats::new(1), Stats::new(1), Stats::new(1));
        a.iter().for_each(|&x| sa.push([x]));
        b.iter().for_each(|&x| sb.push([x]));
        a.iter().chain(&b).for_each(|&x| all.push([x]));
        sa.merge(&sb);
        let xs: Vec<f64> = a.iter().chain(&b).copied().collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
        for s in [&sa, &all] {
            assert_eq!(s.count(), 80);
            assert!((s.mean()[0] - mean).abs() < 1e-6);
            assert!((s.std()[0] - std).abs() < 1e-6, "{} vs {std}", s.std()[0]);
            assert_eq!(s.min()[0], -3.0);
            assert_eq!(s.max()[0], 1.0e6 + 24.5);
        }
    }
}
