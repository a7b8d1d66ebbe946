//! Per-dimension min/max normalisation to [-1, 1], fitted once on the training set and saved
//! with every model, so the base policy, the residual policy and the critics all see the same
//! coordinates. Diffusion clips its samples to [-1, 1], i.e. to the demonstrated action range.

use serde::{Deserialize, Serialize};

use crate::{Error, Result, dim_check};

/// A dimension whose demonstrated range is narrower than this is "constant": it is only shifted
/// to 0, never divided by its (near-zero) range, so it cannot blow up.
pub const RANGE_EPS: f32 = 1e-4;

/// `x_n = (x - center) / scale`; `scale = (max - min) / 2`, or 1 for constant dimensions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    pub center: Vec<f32>,
    pub scale: Vec<f32>,
}

impl Normalizer {
    /// The identity map on `dim` dimensions.
    pub fn identity(dim: usize) -> Self {
        Normalizer {
            center: vec![0.0; dim],
            scale: vec![1.0; dim],
        }
    }

    /// Fits on rows of equal length; errors on an empty set, ragged rows or non-finite values.
    pub fn fit<'a>(rows: impl IntoIterator<Item = &'a [f32]>) -> Result<Self> {
        let mut lo: Vec<f32> = Vec::new();
        let mut hi: Vec<f32> = Vec::new();
        let mut n = 0usize;
        for row in rows {
            if n == 0 {
                lo = vec![f32::INFINITY; row.len()];
                hi = vec![f32::NEG_INFINITY; row.len()];
            }
            dim_check("normalizer row", lo.len(), row.len())?;
            for (i, &x) in row.iter().enumerate() {
                if !x.is_finite() {
                    return Err(Error::Invalid(format!(
                        "non-finite value {x} in dimension {i}"
                    )));
                }
                lo[i] = lo[i].min(x);
                hi[i] = hi[i].max(x);
            }
            n += 1;
        }
        if n == 0 {
            return Err(Error::Invalid(
                "cannot fit a normalizer on an empty set".into(),
            ));
        }
        let center = lo.iter().zip(&hi).map(|(l, h)| 0.5 * (l + h)).collect();
        let scale = lo
            .iter()
            .zip(&hi)
            .map(|(l, h)| {
                let half = 0.5 * (h - l);
                if half < 0.5 * RANGE_EPS { 1.0 } else { half }
            })
            .collect();
        Ok(Normalizer { center, scale })
    }

    pub fn dim(&self) -> usize {
        self.center.len()
    }

    pub fn normalize(&self, x: &[f32]) -> Result<Vec<f32>> {
        dim_check("normalize input", self.dim(), x.len())?;
        Ok(x.iter()
            .zip(&self.center)
            .zip(&self.scale)
            .map(|((x, c), s)| (x - c) / s)
            .collect())
    }

    pub fn denormalize(&self, x: &[f32]) -> Result<Vec<f32>> {
        dim_check("denormalize input", self.dim(), x.len())?;
        Ok(x.iter()
            .zip(&self.center)
            .zip(&self.scale)
            .map(|((x, c), s)| x * s + c)
            .collect())
    }

    pub(crate) fn validate(&self) -> Result<()> {
        dim_check("normalizer scale", self.center.len(), self.scale.len())?;
        if self.scale.iter().any(|s| !(s.is_finite() && *s > 0.0))
            || self.center.iter().any(|c| !c.is_finite())
        {
            return Err(Error::Invalid(
                "normalizer has non-finite or non-positive entries".into(),
            ));
        }
        Ok(())
    }
}

/// The observation and action normalizers of one model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizers {
    pub obs: Normalizer,
    pub action: Normalizer,
}

impl Normalizers {
    pub fn identity(obs_dim: usize, action_dim: usize) -> Self {
        Normalizers {
            obs: Normalizer::identity(obs_dim),
            action: Normalizer::identity(action_dim),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_range() {
        let rows = [
            vec![0.0, 10.0, -1.0],
            vec![2.0, 30.0, 1.0],
            vec![1.0, 20.0, 0.5],
        ];
        let n = Normalizer::fit(rows.iter().map(|r| r.as_slice())).unwrap();
        let x = n.normalize(&rows[0]).unwrap();
        assert_eq!(x, vec![-1.0, -1.0, -1.0]);
        assert_eq!(n.normalize(&rows[1]).unwrap(), vec![1.0, 1.0, 1.0]);
        for r in &rows {
            let back = n.denormalize(&n.normalize(r).unwrap()).unwrap();
            for (a, b) in back.iter().zip(r) {
                assert!((a - b).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn constant_dims_do_not_blow_up() {
        let rows = [vec![5.0, 1.0], vec![5.0, 3.0], vec![5.00001, 2.0]];
        let n = Normalizer::fit(rows.iter().map(|r| r.as_slice())).unwrap();
        let x = n.normalize(&[5.0, 2.0]).unwrap();
        assert!(x[0].abs() < 1e-4, "constant dim maps near 0, got {}", x[0]);
        assert_eq!(n.scale[0], 1.0);
        let y = n.normalize(&[6.0, 2.0]).unwrap();
        assert!(
            (y[0] - 1.0).abs() < 1e-4,
            "off-range values shift, not explode: {}",
            y[0]
        );
        let back = n.denormalize(&x).unwrap();
        assert!((back[0] - 5.0).abs() < 1e-5);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(Normalizer::fit(std::iter::empty()).is_err());
        let ragged = [vec![1.0, 2.0], vec![1.0]];
        assert!(Normalizer::fit(ragged.iter().map(|r| r.as_slice())).is_err());
        let nan = [vec![f32::NAN]];
        assert!(Normalizer::fit(nan.iter().map(|r| r.as_slice())).is_err());
        assert!(Normalizer::identity(2).normalize(&[1.0]).is_err());
    }
}
