//! The SAC replay buffer: a bounded ring of transitions stored row-major in one `Vec<f32>`.
//! Checkpoints store it as fixed-size segment files; a segment untouched since the previous
//! checkpoint is hard-linked from it instead of rewritten, so a large full buffer costs little
//! per checkpoint.

use std::fs;
use std::path::Path;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Tensor};

use crate::{Error, Result, dim_check, io_err};

/// One sampled minibatch; actions are in normalised coordinates.
#[derive(Debug)]
pub(crate) struct Batch {
    pub obs: Tensor,
    pub base: Tensor,
    pub action: Tensor,
    pub reward: Tensor,
    pub mask: Tensor,
    pub next_obs: Tensor,
    pub next_base: Tensor,
}

/// One transition as the trainer records it (all normalised).
#[derive(Debug)]
pub(crate) struct Transition<'a> {
    pub obs: &'a [f32],
    pub base: &'a [f32],
    pub action: &'a [f32],
    pub reward: f32,
    /// 0 for a true terminal (no bootstrapping), else 1.
    pub mask: f32,
    pub next_obs: &'a [f32],
    pub next_base: &'a [f32],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct ReplayMeta {
    pub obs_dim: usize,
    pub action_dim: usize,
    pub capacity: usize,
    pub segment: usize,
    pub len: usize,
    pub next: usize,
}

#[derive(Debug)]
pub(crate) struct ReplayBuffer {
    obs_dim: usize,
    action_dim: usize,
    width: usize,
    capacity: usize,
    segment: usize,
    data: Vec<f32>,
    len: usize,
    next: usize,
    dirty: Vec<bool>,
}

fn seg_name(i: usize) -> String {
    format!("replay-{i:05}.bin")
}

impl ReplayBuffer {
    pub fn new(obs_dim: usize, action_dim: usize, capacity: usize, segment: usize) -> Result<Self> {
        if capacity == 0 || segment == 0 {
            return Err(Error::Config(
                "replay capacity and segment size must be positive".into(),
            ));
        }
        let width = 2 * obs_dim + 3 * action_dim + 2;
        let segments = capacity.div_ceil(segment);
        Ok(ReplayBuffer {
            obs_dim,
            action_dim,
            width,
            capacity,
            segment,
            data: Vec::new(),
            len: 0,
            next: 0,
            dirty: vec![false; segments],
        })
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn push(&mut self, t: &Transition) -> Result<()> {
        let (o, a) = (self.obs_dim, self.action_dim);
        dim_check("replay obs", o, t.obs.len())?;
        dim_check("replay next obs", o, t.next_obs.len())?;
        dim_check("replay base action", a, t.base.len())?;
        dim_check("replay next base action", a, t.next_base.len())?;
        dim_check("replay action", a, t.action.len())?;
        let mut row = Vec::with_capacity(self.width);
        row.extend_from_slice(t.obs);
        row.extend_from_slice(t.base);
        row.extend_from_slice(t.action);
        row.push(t.reward);
        row.push(t.mask);
        row.extend_from_slice(t.next_obs);
        row.extend_from_slice(t.next_base);
        let start = self.next * self.width;
        if start == self.data.len() {
            // Still filling: grow instead of allocating the whole capacity up front.
            self.data.extend_from_slice(&row);
        } else {
            self.data[start..start + self.width].copy_from_slice(&row);
        }
        self.dirty[self.next / self.segment] = true;
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        Ok(())
    }

    /// Uniform sample with replacement; draws `n` indices from `rng`.
    pub fn sample(&self, rng: &mut ChaCha8Rng, n: usize, device: Device) -> Result<Batch> {
        if self.len == 0 {
            return Err(Error::Invalid(
                "cannot sample an empty replay buffer".into(),
            ));
        }
        let (o, a) = (self.obs_dim, self.action_dim);
        let mut cols: [Vec<f32>; 7] = Default::default();
        let widths = [o, a, a, 1, 1, o, a];
        for (c, w) in cols.iter_mut().zip(widths) {
            c.reserve(n * w);
        }
        for _ in 0..n {
            let i = rng.random_range(0..self.len);
            let row = &self.data[i * self.width..(i + 1) * self.width];
            let mut off = 0;
            for (c, w) in cols.iter_mut().zip(widths) {
                c.extend_from_slice(&row[off..off + w]);
                off += w;
            }
        }
        let n = n as i64;
        let t = |v: &[f32], w: usize| {
            Tensor::from_slice(v)
                .reshape([n, w as i64])
                .to_device(device)
        };
        Ok(Batch {
            obs: t(&cols[0], o),
            base: t(&cols[1], a),
            action: t(&cols[2], a),
            reward: t(&cols[3], 1),
            mask: t(&cols[4], 1),
            next_obs: t(&cols[5], o),
            next_base: t(&cols[6], a),
        })
    }

    pub fn meta(&self) -> ReplayMeta {
        ReplayMeta {
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            capacity: self.capacity,
            segment: self.segment,
            len: self.len,
            next: self.next,
        }
    }

    /// Writes the segment files into `dir`, hard-linking clean ones from `prev` when possible.
    /// Segments stay dirty until [`ReplayBuffer::mark_clean`]: only a published checkpoint may
    /// serve as a hard-link source.
    pub fn save(&self, dir: &Path, prev: Option<&Path>) -> Result<ReplayMeta> {
        let rows = self.data.len() / self.width;
        for s in 0..self.dirty.len() {
            let lo = s * self.segment;
            if lo >= rows {
                break;
            }
            let hi = ((s + 1) * self.segment).min(rows);
            let dst = dir.join(seg_name(s));
            let linked = !self.dirty[s]
                && prev.is_some_and(|p| fs::hard_link(p.join(seg_name(s)), &dst).is_ok());
            if !linked {
                let floats = &self.data[lo * self.width..hi * self.width];
                let mut bytes = Vec::with_capacity(floats.len() * 4);
                for x in floats {
                    bytes.extend_from_slice(&x.to_le_bytes());
                }
                fs::write(&dst, bytes).map_err(io_err(&dst))?;
            }
        }
        Ok(self.meta())
    }

    pub fn mark_clean(&mut self) {
        self.dirty.iter_mut().for_each(|d| *d = false);
    }

    pub fn load(dir: &Path, meta: &ReplayMeta) -> Result<Self> {
        let mut buf =
            ReplayBuffer::new(meta.obs_dim, meta.action_dim, meta.capacity, meta.segment)?;
        if meta.len > meta.capacity || meta.next >= meta.capacity {
            return Err(Error::Checkpoint {
                path: dir.display().to_string(),
                reason: "bad replay counters".into(),
            });
        }
        let mut data = Vec::with_capacity(meta.len * buf.width);
        let mut s = 0;
        while data.len() < meta.len * buf.width {
            let p = dir.join(seg_name(s));
            let bytes = fs::read(&p).map_err(io_err(&p))?;
            if bytes.len() % (4 * buf.width) != 0 {
                return Err(Error::Checkpoint {
                    path: p.display().to_string(),
                    reason: "truncated replay segment".into(),
                });
            }
            data.extend(
                bytes
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
            );
            s += 1;
        }
        if data.len() != meta.len * buf.width {
            return Err(Error::Checkpoint {
                path: dir.display().to_string(),
                reason: "replay size mismatch".into(),
            });
        }
        buf.data = data;
        buf.len = meta.len;
        buf.next = meta.next;
        Ok(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn tr(x: f32) -> Vec<f32> {
        vec![x; 2]
    }

    #[test]
    fn ring_wraps_and_round_trips() {
        let mut b = ReplayBuffer::new(2, 2, 5, 2).unwrap();
        let dir = tempfile::tempdir().unwrap();
        for i in 0..7 {
            let v = tr(i as f32);
            b.push(&Transition {
                obs: &v,
                base: &v,
                action: &v,
                reward: i as f32,
                mask: 1.0,
                next_obs: &v,
                next_base: &v,
            })
            .unwrap();
        }
        assert_eq!(b.len(), 5);
        assert_eq!(b.next, 2);
        let a = dir.path().join("a");
        fs::create_dir(&a).unwrap();
        let meta = b.save(&a, None).unwrap();
        b.mark_clean();
        let c = dir.path().join("c");
        fs::create_dir(&c).unwrap();
        b.save(&c, Some(&a)).unwrap(); // all clean: hard links
        let loaded = ReplayBuffer::load(&c, &meta).unwrap();
        assert_eq!(loaded.data, b.data);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let batch = loaded.sample(&mut rng, 16, Device::Cpu).unwrap();
        let r = crate::net::to_vec(&batch.reward).unwrap();
        assert!(
            r.iter().all(|x| (2.0..=6.0).contains(x)),
            "oldest rows were overwritten: {r:?}"
        );
        let short = vec![0.0];
        assert!(
            b.push(&Transition {
                obs: &short,
                base: &short,
                action: &short,
                reward: 0.0,
                mask: 1.0,
                next_obs: &short,
                next_base: &short
            })
            .is_err()
        );
    }
}
