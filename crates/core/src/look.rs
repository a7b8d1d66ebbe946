//! How an environment looks: the light, the table's and the background's colour and surface
//! pattern. Physics never reads these; the renderer (`dexfly-render`) does. The environment
//! catalog (`assets/environments.json`, read by `dexfly-sim`) stores them per environment.

use serde::{Deserialize, Serialize};

/// One directional light.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// Direction the light travels (world frame, need not be unit length).
    pub direction: [f32; 3],
    pub intensity: f32,
    /// RGB in 0..1.
    pub color: [f32; 3],
}

/// A procedural surface pattern that modulates a base colour: the brightness factor at a point
/// is `1 ± contrast / 2`. Evaluated on world x, y (the table) or on the view direction (the
/// background), so it needs no texture coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Texture {
    /// The base colour alone.
    #[default]
    Plain,
    /// Squares `size` wide (metres on the table, radians on the background).
    Checker { size: f32, contrast: f32 },
    /// Wood grain: wavy bands `scale` apart along y.
    Wood { scale: f32, contrast: f32 },
    /// Smooth value noise with features about `scale` wide.
    Noise { scale: f32, contrast: f32 },
}

impl Texture {
    /// Checks the numbers; the message names the field.
    pub fn validate(&self, what: &str) -> Result<(), String> {
        let (size, contrast) = match *self {
            Texture::Plain => return Ok(()),
            Texture::Checker { size, contrast } => (size, contrast),
            Texture::Wood { scale, contrast } | Texture::Noise { scale, contrast } => {
                (scale, contrast)
            }
        };
        if !(size.is_finite() && size > 0.0) {
            return Err(format!(
                "{what}: the size or scale must be positive, got {size}"
            ));
        }
        if !(0.0..=1.0).contains(&contrast) {
            return Err(format!("{what}: contrast {contrast} outside 0..=1"));
        }
        Ok(())
    }
}

/// Everything the renderer needs to know about an environment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Look {
    /// RGBA in 0..1 (sRGB).
    pub table_color: [f32; 4],
    pub table_texture: Texture,
    pub background_color: [f32; 4],
    pub background_texture: Texture,
    pub lighting: Lighting,
    /// Share of the light that reaches every surface whatever its orientation (0..1).
    pub ambient: f32,
}

impl Look {
    /// Checks the values rendering relies on; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let unit = |v: &[f32], what: &str| {
            if v.iter().all(|c| (0.0..=1.0).contains(c)) {
                Ok(())
            } else {
                Err(format!("{what} components must be in 0..=1, got {v:?}"))
            }
        };
        unit(&self.table_color, "table_color")?;
        unit(&self.background_color, "background_color")?;
        unit(&self.lighting.color, "lighting.color")?;
        unit(&[self.ambient], "ambient")?;
        let l = &self.lighting;
        if !(l.intensity.is_finite() && l.intensity >= 0.0) {
            return Err(format!("lighting.intensity {} must be ≥ 0", l.intensity));
        }
        let d = l.direction;
        if !(d.iter().all(|v| v.is_finite()) && d.iter().any(|v| *v != 0.0)) {
            return Err(format!(
                "lighting.direction {d:?} must be a finite non-zero vector"
            ));
        }
        self.table_texture.validate("table_texture")?;
        self.background_texture.validate("background_texture")
    }
}
