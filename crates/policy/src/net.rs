//! Network building blocks shared by the base and residual policies: MLPs, the sinusoidal time
//! embedding, the two diffusion denoisers, and host-side seeded noise (all randomness of a
//! training run comes from one `rand_chacha` stream so that a checkpoint can restore it).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

use crate::Result;

#[derive(Debug, Clone, Copy)]
pub(crate) enum Activation {
    Relu,
    Mish,
}

impl Activation {
    fn apply(self, x: &Tensor) -> Tensor {
        match self {
            Activation::Relu => x.relu(),
            Activation::Mish => x.mish(),
        }
    }
}

/// How a forward pass treats its batch. `Fused` multiplies the whole batch in one matrix product
/// (training). `PerRow` computes every row as a product of its own (one `bmm` item per row), so a
/// row's output is bit-identical whatever else shares the batch: `addmm` does not promise that
/// (MKL takes a gemv kernel for one row and blocked gemm kernels for more, and they round
/// differently in the last bits). Inference uses `PerRow`, so an episode's actions do not depend
/// on how many other episodes are planned with it (tested in `base::policy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Rows {
    Fused,
    PerRow,
}

/// `x·Wᵀ + b` over the last dimension of `x`, batched as `rows` says.
pub(crate) fn linear(l: &nn::Linear, x: &Tensor, rows: Rows) -> Tensor {
    match rows {
        Rows::Fused => l.forward(x),
        Rows::PerRow => {
            let mut shape = x.size();
            let k = shape.last().copied().unwrap_or(1);
            let n = l.ws.size()[0];
            let m = x.numel() as i64 / k.max(1);
            let w = l.ws.transpose(0, 1).unsqueeze(0).expand([m, k, n], false);
            let y = x.reshape([m, 1, k]).bmm(&w);
            if let Some(last) = shape.last_mut() {
                *last = n;
            }
            let y = y.reshape(shape.as_slice());
            match &l.bs {
                Some(b) => y + b,
                None => y,
            }
        }
    }
}

/// `sizes[0] → sizes[1] → … → sizes[n]`, activation between layers, none after the last.
#[derive(Debug)]
pub(crate) struct Mlp {
    layers: Vec<nn::Linear>,
    act: Activation,
}

impl Mlp {
    pub fn new(p: nn::Path, sizes: &[usize], act: Activation) -> Mlp {
        let layers = sizes
            .windows(2)
            .enumerate()
            .map(|(i, w)| nn::linear(&p / i, w[0] as i64, w[1] as i64, Default::default()))
            .collect();
        Mlp { layers, act }
    }

    pub fn forward(&self, x: &Tensor) -> Tensor {
        self.forward_rows(x, Rows::Fused)
    }

    pub fn forward_rows(&self, x: &Tensor, rows: Rows) -> Tensor {
        let n = self.layers.len();
        let mut h = x.shallow_clone();
        for (i, l) in self.layers.iter().enumerate() {
            h = linear(l, &h, rows);
            if i + 1 < n {
                h = self.act.apply(&h);
            }
        }
        h
    }
}

/// Transformer-style sinusoidal embedding of diffusion timesteps `t` (shape `[B]`) → `[B, dim]`.
pub(crate) fn sinusoidal(t: &Tensor, dim: usize) -> Tensor {
    let half = (dim / 2).max(1) as i64;
    let denom = (half - 1).max(1) as f64;
    let freqs =
        (Tensor::arange(half, (Kind::Float, t.device())) * (-(10000f64.ln()) / denom)).exp();
    let args = t.to_kind(Kind::Float).unsqueeze(1) * freqs.unsqueeze(0);
    Tensor::cat(&[args.sin(), args.cos()], 1)
}

/// Which denoiser the diffusion base policy uses, with its size.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DenoiserKind {
    /// A residual MLP over the flattened noisy chunk: an input projection to `width`, `blocks`
    /// residual blocks `z += W2·mish(W1·[z, c])`, a linear output. Every layer reads the
    /// condition `c` (normalised obs + sinusoidal time embedding), which fits far better than
    /// feeding it at the input only, and the residual path keeps the map near-linear in the
    /// noisy input, so rare large start-noise values do not throw samples off. The CPU default.
    Mlp {
        width: usize,
        blocks: usize,
        time_embed: usize,
    },
    /// Pre-LN transformer encoder over `[time, obs, a_1 … a_H]` tokens (the paper's family).
    Transformer {
        embed: usize,
        layers: usize,
        heads: usize,
        dropout: f64,
    },
}

#[derive(Debug)]
pub(crate) struct Block {
    ln1: nn::LayerNorm,
    qkv: nn::Linear,
    proj: nn::Linear,
    ln2: nn::LayerNorm,
    fc1: nn::Linear,
    fc2: nn::Linear,
}

#[derive(Debug)]
pub(crate) enum Denoiser {
    Mlp {
        input: nn::Linear,
        blocks: Vec<(nn::Linear, nn::Linear)>,
        output: nn::Linear,
        time_embed: usize,
    },
    Transformer {
        embed: usize,
        heads: usize,
        dropout: f64,
        action_in: nn::Linear,
        obs_in: nn::Linear,
        time_mlp: Mlp,
        pos: Tensor,
        blocks: Vec<Block>,
        ln_f: nn::LayerNorm,
        head: nn::Linear,
    },
}

impl Denoiser {
    pub fn new(
        p: nn::Path,
        kind: &DenoiserKind,
        obs_dim: usize,
        action_dim: usize,
        horizon: usize,
    ) -> Denoiser {
        match kind {
            DenoiserKind::Mlp {
                width,
                blocks,
                time_embed,
            } => {
                let (c, w, x) = (
                    (obs_dim + time_embed) as i64,
                    *width as i64,
                    (horizon * action_dim) as i64,
                );
                let lin =
                    |name: String, i: i64, o: i64| nn::linear(&p / name, i, o, Default::default());
                Denoiser::Mlp {
                    input: lin("input".into(), x + c, w),
                    blocks: (0..*blocks)
                        .map(|k| {
                            (
                                lin(format!("block{k}a"), w + c, w),
                                lin(format!("block{k}b"), w, w),
                            )
                        })
                        .collect(),
                    output: lin("output".into(), w, x),
                    time_embed: *time_embed,
                }
            }
            DenoiserKind::Transformer {
                embed,
                layers,
                heads,
                dropout,
            } => {
                let d = *embed as i64;
                let ln = || nn::LayerNormConfig::default();
                let blocks = (0..*layers)
                    .map(|i| {
                        let b = &p / "blocks" / i;
                        Block {
                            ln1: nn::layer_norm(&b / "ln1", vec![d], ln()),
                            qkv: nn::linear(&b / "qkv", d, 3 * d, Default::default()),
                            proj: nn::linear(&b / "proj", d, d, Default::default()),
                            ln2: nn::layer_norm(&b / "ln2", vec![d], ln()),
                            fc1: nn::linear(&b / "fc1", d, 4 * d, Default::default()),
                            fc2: nn::linear(&b / "fc2", 4 * d, d, Default::default()),
                        }
                    })
                    .collect();
                Denoiser::Transformer {
                    embed: *embed,
                    heads: *heads,
                    dropout: *dropout,
                    action_in: nn::linear(
                        &p / "action_in",
                        action_dim as i64,
                        d,
                        Default::default(),
                    ),
                    obs_in: nn::linear(&p / "obs_in", obs_dim as i64, d, Default::default()),
                    time_mlp: Mlp::new(
                        &p / "time_mlp",
                        &[*embed, 4 * embed, *embed],
                        Activation::Mish,
                    ),
                    pos: p.randn("pos", &[1, horizon as i64 + 2, d], 0.0, 0.02),
                    blocks,
                    ln_f: nn::layer_norm(&p / "ln_f", vec![d], ln()),
                    head: nn::linear(&p / "head", d, action_dim as i64, Default::default()),
                }
            }
        }
    }

    /// Predicts the noise in `x` (`[B, H, A]`) at timesteps `t` (`[B]`) given `cond` (`[B, O]`).
    pub fn forward(&self, x: &Tensor, t: &Tensor, cond: &Tensor, train: bool) -> Tensor {
        self.forward_rows(x, t, cond, train, Rows::Fused)
    }

    /// [`Denoiser::forward`] batched as `rows` says.
    pub fn forward_rows(
        &self,
        x: &Tensor,
        t: &Tensor,
        cond: &Tensor,
        train: bool,
        rows: Rows,
    ) -> Tensor {
        let lin = |l: &nn::Linear, x: &Tensor| linear(l, x, rows);
        let (b, h, a) = x.size3().unwrap_or((1, 1, 1));
        match self {
            Denoiser::Mlp {
                input,
                blocks,
                output,
                time_embed,
            } => {
                let c = Tensor::cat(&[cond.shallow_clone(), sinusoidal(t, *time_embed)], 1);
                let mut z = lin(input, &Tensor::cat(&[&x.reshape([b, h * a]), &c], 1));
                for (w1, w2) in blocks {
                    z = &z + lin(w2, &lin(w1, &Tensor::cat(&[&z, &c], 1)).mish());
                }
                lin(output, &z).reshape([b, h, a])
            }
            Denoiser::Transformer {
                embed,
                heads,
                dropout,
                action_in,
                obs_in,
                time_mlp,
                pos,
                blocks,
                ln_f,
                head,
            } => {
                let d = *embed as i64;
                let tt = time_mlp
                    .forward_rows(&sinusoidal(t, *embed), rows)
                    .unsqueeze(1);
                let ot = lin(obs_in, cond).unsqueeze(1);
                let at = lin(action_in, x);
                let mut z = (Tensor::cat(&[tt, ot, at], 1) + pos).dropout(*dropout, train);
                let nh = *heads as i64;
                let dh = d / nh;
                let l = h + 2;
                for blk in blocks {
                    let y = blk.ln1.forward(&z);
                    let qkv = lin(&blk.qkv, &y)
                        .reshape([b, l, 3, nh, dh])
                        .permute([2, 0, 3, 1, 4]);
                    // Contiguous heads: a strided view's layout depends on the batch size, and
                    // the matrix products would then round differently per batch size.
                    let (q, k, v) = (
                        qkv.get(0).contiguous(),
                        qkv.get(1).contiguous(),
                        qkv.get(2).contiguous(),
                    );
                    let att = (q.matmul(&k.transpose(-2, -1)) * (1.0 / (dh as f64).sqrt()))
                        .softmax(-1, Kind::Float)
                        .dropout(*dropout, train);
                    let y = att
                        .matmul(&v)
                        .transpose(1, 2)
                        .contiguous()
                        .reshape([b, l, d]);
                    z = &z + lin(&blk.proj, &y).dropout(*dropout, train);
                    let y = lin(&blk.fc2, &lin(&blk.fc1, &blk.ln2.forward(&z)).gelu("none"));
                    z = &z + y.dropout(*dropout, train);
                }
                lin(head, &ln_f.forward(&z.narrow(1, 2, h)))
            }
        }
    }
}

/// Standard normal samples from the host RNG (Box–Muller), so noise is seeded and resumable
/// independently of libtorch's global generator.
pub(crate) fn normal_vec(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(n + 1);
    while out.len() < n {
        // u1 in (0, 1]: never take ln(0).
        let u1: f32 = 1.0 - rng.random::<f32>();
        let u2: f32 = rng.random::<f32>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f32::consts::TAU * u2).sin_cos();
        out.push(r * c);
        out.push(r * s);
    }
    out.truncate(n);
    out
}

pub(crate) fn normal_tensor(rng: &mut ChaCha8Rng, shape: &[i64], device: Device) -> Tensor {
    let n: i64 = shape.iter().product();
    Tensor::from_slice(&normal_vec(rng, n.max(0) as usize))
        .reshape(shape)
        .to_device(device)
}

/// `[rows, cols]` tensor from row vectors already checked to have `cols` entries.
pub(crate) fn rows_tensor(rows: &[&[f32]], cols: usize, device: Device) -> Tensor {
    let mut flat = Vec::with_capacity(rows.len() * cols);
    for r in rows {
        flat.extend_from_slice(r);
    }
    Tensor::from_slice(&flat)
        .reshape([rows.len() as i64, cols as i64])
        .to_device(device)
}

pub(crate) fn to_vec(t: &Tensor) -> Result<Vec<f32>> {
    let t = t
        .to_device(Device::Cpu)
        .to_kind(Kind::Float)
        .contiguous()
        .view(-1);
    Ok(Vec::<f32>::try_from(&t)?)
}

/// Number of scalar parameters in a var store.
pub(crate) fn param_count(vs: &nn::VarStore) -> usize {
    vs.trainable_variables().iter().map(|t| t.numel()).sum()
}

/// Variables sorted by name: a stable order for optimizer state and EMA pairing.
pub(crate) fn sorted_vars(vs: &nn::VarStore) -> Vec<(String, Tensor)> {
    let mut v: Vec<_> = vs.variables().into_iter().collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}
