//! What the environment catalog (E) holds: the table the robot works on and how the scene
//! looks. Physics reads only the table height and friction; colours and lighting are for
//! rendering.

use dexfly_core::EnvId;
use serde::{Deserialize, Serialize};

use super::checks::{check, unit_interval};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// Direction the light travels (world frame, need not be unit length).
    pub direction: [f32; 3],
    pub intensity: f32,
    /// RGB in 0..1.
    pub color: [f32; 3],
}

/// One environment: the table the robot works on and how the scene looks. Physics reads only
/// the table height and friction; colours and lighting are for rendering.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSpec {
    pub id: EnvId,
    pub name: String,
    /// World z of the table's top surface (m).
    pub table_height_m: f32,
    pub table_friction: f32,
    pub table_color: [f32; 4],
    pub background_color: [f32; 4],
    pub lighting: Lighting,
}

impl EnvironmentSpec {
    /// Checks the values physics and rendering rely on; the message names the field.
    pub(super) fn validate(&self) -> Result<(), String> {
        check((0.5..=1.1).contains(&self.table_height_m), || {
            format!("table_height_m {} outside 0.5..=1.1", self.table_height_m)
        })?;
        check((0.1..=2.0).contains(&self.table_friction), || {
            format!("table_friction {} outside 0.1..=2.0", self.table_friction)
        })?;
        unit_interval(&self.table_color, "table_color")?;
        unit_interval(&self.background_color, "background_color")?;
        unit_interval(&self.lighting.color, "lighting.color")?;
        check(
            self.lighting.intensity.is_finite() && self.lighting.intensity >= 0.0,
            || format!("lighting.intensity {} must be ≥ 0", self.lighting.intensity),
        )?;
        let d = self.lighting.direction;
        check(
            d.iter().all(|v| v.is_finite()) && d.iter().any(|v| *v != 0.0),
            || format!("lighting.direction {d:?} must be a finite non-zero vector"),
        )?;
        Ok(())
    }
}
