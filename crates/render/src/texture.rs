//! Procedural patterns: a brightness factor `1 ± contrast / 2` at a 2-D point. Integer-lattice
//! hashing and plain f32 arithmetic only, so the same point gives the same factor on every run.

use dexfly_core::Texture;

/// Brightness factor of `t` at (`u`, `v`) (metres on the table, radians on the background).
pub(crate) fn factor(t: &Texture, u: f32, v: f32) -> f32 {
    match *t {
        Texture::Plain => 1.0,
        Texture::Checker { size, contrast } => {
            let parity = ((u / size).floor() as i64 + (v / size).floor() as i64).rem_euclid(2);
            1.0 + contrast * (parity as f32 - 0.5)
        }
        Texture::Wood { scale, contrast } => {
            // Bands across v, bent by low-frequency noise, with fine streaks along u.
            let warp = 1.5 * value_noise(u / (4.0 * scale), v / (4.0 * scale));
            let rings = (std::f32::consts::TAU * (v / scale + warp)).sin();
            let streak = value_noise(u / (0.5 * scale), v / (0.05 * scale)) - 0.5;
            1.0 + contrast * (0.4 * rings + 0.6 * streak)
        }
        Texture::Noise { scale, contrast } => {
            let n = 0.65 * value_noise(u / scale, v / scale)
                + 0.35 * value_noise(2.0 * u / scale + 17.0, 2.0 * v / scale + 5.0);
            1.0 + contrast * (n - 0.5) * 2.0
        }
    }
}

fn lattice(x: i64, y: i64) -> f32 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Smoothly interpolated lattice noise in 0..1.
fn value_noise(u: f32, v: f32) -> f32 {
    let (x0, y0) = (u.floor(), v.floor());
    let (fx, fy) = (u - x0, v - y0);
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let (ix, iy) = (x0 as i64, y0 as i64);
    let a = lattice(ix, iy) + (lattice(ix + 1, iy) - lattice(ix, iy)) * sx;
    let b = lattice(ix, iy + 1) + (lattice(ix + 1, iy + 1) - lattice(ix, iy + 1)) * sx;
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
}
