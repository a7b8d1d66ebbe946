//! The environments' looks, read from the environment catalog (`assets/environments.json`)
//! without its physics: what the server, the exports and the CLI need to render a trajectory in
//! the look of the environment it recorded (`meta.scenario.env_id`) without linking the
//! simulator. The simulator's catalog reads the same file in full and checks it the same way
//! (`Look::validate`).

use dexfly_core::{EnvId, Look};
use serde::Deserialize;

use crate::Error;

/// `assets/environments.json`, compiled in.
pub const ENVIRONMENTS_JSON: &str = include_str!("../../../assets/environments.json");

/// One environment as the renderer sees it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct EnvironmentLook {
    pub id: EnvId,
    pub name: String,
    pub look: Look,
}

/// Every environment's look, by id.
#[derive(Debug, Clone, PartialEq)]
pub struct Looks {
    envs: Vec<EnvironmentLook>,
}

#[derive(Deserialize)]
struct File {
    environments: Vec<EnvironmentLook>,
}

impl Looks {
    /// The bundled environments.
    pub fn bundled() -> Self {
        Self::parse(ENVIRONMENTS_JSON).expect("assets/environments.json is checked by the tests")
    }

    /// Parses an environment catalog (fields other than `id`, `name` and `look` are the
    /// simulator's and are not read here).
    pub fn parse(json: &str) -> Result<Self, Error> {
        let f: File = serde_json::from_str(json).map_err(|e| Error::Catalog(e.to_string()))?;
        for e in &f.environments {
            e.look
                .validate()
                .map_err(|m| Error::Catalog(format!("environment {}: look.{m}", e.id.0)))?;
        }
        Ok(Looks {
            envs: f.environments,
        })
    }

    /// The look of environment `env`.
    pub fn get(&self, env: EnvId) -> Result<&Look, Error> {
        self.envs
            .iter()
            .find(|e| e.id == env)
            .map(|e| &e.look)
            .ok_or(Error::UnknownEnvironment(env.0))
    }

    /// Every environment, in catalog order.
    pub fn all(&self) -> &[EnvironmentLook] {
        &self.envs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_catalog_has_twelve_distinct_looks() {
        let looks = Looks::bundled();
        assert_eq!(looks.all().len(), 12);
        for (i, a) in looks.all().iter().enumerate() {
            for b in &looks.all()[i + 1..] {
                assert_ne!(a.look, b.look, "{} and {}", a.name, b.name);
            }
        }
        assert!(matches!(
            looks.get(EnvId(99)),
            Err(Error::UnknownEnvironment(99))
        ));
    }
}
