//! Procedural patterns: a brightness factor `1 ± contrast / 2` at a 2-D point. Integer-lattice
//! hashing and plain f32 arithmetic only, so the same point gives the same factor on every run.

use dexfly_core::Texture;

/// Brightness factor of `t` at (`u`, `v`) (metres on the table, radians on the background).
#[cfg(test)]
pub(crate) fn factor(t: &Texture, u: f32, v: f32) -> f32 {
    Pattern::new(t).factor(u, v)
}

/// A texture ready to evaluate: reciprocal scales precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Pattern {
    Plain,
    Checker { inv_size: f32, contrast: f32 },
    Wood { inv_scale: f32, contrast: f32 },
    Noise { inv_scale: f32, contrast: f32 },
}

impl Pattern {
    pub(crate) fn new(t: &Texture) -> Pattern {
        match *t {
            Texture::Plain => Pattern::Plain,
            Texture::Checker { size, contrast } => Pattern::Checker {
                inv_size: 1.0 / size,
                contrast,
            },
            Texture::Wood { scale, contrast } => Pattern::Wood {
                inv_scale: 1.0 / scale,
                contrast,
            },
            Texture::Noise { scale, contrast } => Pattern::Noise {
                inv_scale: 1.0 / scale,
                contrast,
            },
        }
    }

    pub(crate) fn is_plain(&self) -> bool {
        matches!(self, Pattern::Plain)
    }

    /// Brightness factor at (`u`, `v`).
    #[inline]
    pub(crate) fn factor(&self, u: f32, v: f32) -> f32 {
        match *self {
            Pattern::Plain => 1.0,
            Pattern::Checker { inv_size, contrast } => {
                let parity = (floor_i64(u * inv_size) + floor_i64(v * inv_size)).rem_euclid(2);
                1.0 + contrast * (parity as f32 - 0.5)
            }
            Pattern::Wood {
                inv_scale,
                contrast,
            } => {
                // Bands across v, bent by low-frequency noise, with fine streaks along u.
                let (u, v) = (u * inv_scale, v * inv_scale);
                let warp = 1.5 * value_noise(0.25 * u, 0.25 * v);
                let rings = sin_turns(v + warp);
                let streak = value_noise(2.0 * u, 20.0 * v) - 0.5;
                1.0 + contrast * (0.4 * rings + 0.6 * streak)
            }
            Pattern::Noise {
                inv_scale,
                contrast,
            } => {
                let (u, v) = (u * inv_scale, v * inv_scale);
                let n =
                    0.65 * value_noise(u, v) + 0.35 * value_noise(2.0 * u + 17.0, 2.0 * v + 5.0);
                1.0 + contrast * (n - 0.5) * 2.0
            }
        }
    }
}

/// `x.floor()` as an integer without a libm call (the baseline x86-64 target has no rounding
/// instruction); saturates far out of range like `as`.
#[inline]
pub(crate) fn floor_i64(x: f32) -> i64 {
    let t = x as i64;
    t.saturating_sub(i64::from((t as f32) > x))
}

/// `x.ceil()` as an integer, likewise.
#[inline]
pub(crate) fn ceil_i64(x: f32) -> i64 {
    let t = x as i64;
    t.saturating_add(i64::from((t as f32) < x))
}

/// sin(2π `t`): the phase reduced to a quarter turn, then an odd polynomial (Taylor to the 11th
/// power, error below 1e-6). Plain f32 arithmetic, so the same on every machine.
#[inline]
fn sin_turns(t: f32) -> f32 {
    let f = t - floor_i64(t) as f32; // 0..1
    // Fold onto -1/4..=1/4, where sin is odd and monotonic.
    let x = if f < 0.25 {
        f
    } else if f < 0.75 {
        0.5 - f
    } else {
        f - 1.0
    };
    let a = std::f32::consts::TAU * x;
    let a2 = a * a;
    a * (1.0
        + a2 * (-1.0 / 6.0
            + a2 * (1.0 / 120.0
                + a2 * (-1.0 / 5040.0 + a2 * (1.0 / 362_880.0 + a2 * (-1.0 / 39_916_800.0))))))
}

#[inline]
fn lattice(x: i64, y: i64) -> f32 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    // 24 bits: exact in f32, and a 32-bit conversion (cheaper than from u64).
    ((h >> 40) as u32) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Smoothly interpolated lattice noise in 0..1.
#[inline]
fn value_noise(u: f32, v: f32) -> f32 {
    let (ix, iy) = (floor_i64(u), floor_i64(v));
    let (fx, fy) = (u - ix as f32, v - iy as f32);
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let (l00, l10) = (lattice(ix, iy), lattice(ix + 1, iy));
    let (l01, l11) = (lattice(ix, iy + 1), lattice(ix + 1, iy + 1));
    let a = l00 + (l10 - l00) * sx;
    let b = l01 + (l11 - l01) * sx;
    a + (b - a) * sy
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_stay_within_their_contrast_and_vary() {
        let textures = [
            Texture::Checker {
                size: 0.1,
                contrast: 0.3,
            },
            Texture::Wood {
                scale: 0.04,
                contrast: 0.3,
            },
            Texture::Noise {
                scale: 0.05,
                contrast: 0.3,
            },
        ];
        for t in textures {
            let vals: Vec<f32> = (0..400)
                .map(|i| factor(&t, (i % 20) as f32 * 0.013, (i / 20) as f32 * 0.017))
                .collect();
            let (lo, hi) = vals
                .iter()
                .fold((f32::MAX, f32::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
            assert!(lo >= 0.7 - 1e-4 && hi <= 1.3 + 1e-4, "{t:?}: {lo}..{hi}");
            assert!(hi - lo > 0.1, "{t:?} barely varies: {lo}..{hi}");
        }
        assert_eq!(factor(&Texture::Plain, 0.3, 0.2), 1.0);
    }

    #[test]
    fn floors_ceilings_and_the_sine_match_libm() {
        for i in -2000..2000 {
            let x = i as f32 * 0.137 + 0.01;
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
            assert_eq!(ceil_i64(x), x.ceil() as i64, "{x}");
            let s = sin_turns(x);
            let exact = (std::f64::consts::TAU * f64::from(x)).sin();
            assert!((f64::from(s) - exact).abs() < 2e-6, "{x}: {s} vs {exact}");
        }
        for x in [
            0.0,
            -0.0,
            3.0,
            -3.0,
            1e30,
            -1e30,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
            assert_eq!(ceil_i64(x), x.ceil() as i64, "{x}");
        }
    }
}
