//! What the environment catalog (E) holds: the table the robot works on and how the scene
//! looks. Physics reads only the table height and friction; colours and lighting are for
//! rendering.

use dexfly_core::{EnvId, Look};
use serde::{Deserialize, Serialize};

use super::checks::check;

/// One environment: the table the robot works on and how the scene looks. Physics reads only
/// the table height and friction; the look is for rendering.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSpec {
    pub id: EnvId,
    pub name: String,
    /// World z of the table's top surface (m).
    pub table_height_m: f32,
    pub table_friction: f32,
    pub look: Look,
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
        self.look.validate().map_err(|e| format!("look.{e}"))
    }
}
