//! Identifier newtypes. Parse, don't validate: an `ObjectId` is always a catalog-safe slug.

use serde::{Deserialize, Serialize};
use std::fmt;

use crate::Error;

/// Catalog object id: lowercase ascii letters, digits and `_`, 1..=64 chars (e.g. `tennis_ball`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct ObjectId(String);

impl ObjectId {
    pub fn parse(s: &str) -> crate::Result<Self> {
        let ok = !s.is_empty()
            && s.len() <= 64
            && s.bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
        if ok {
            Ok(Self(s.to_owned()))
        } else {
            Err(Error::InvalidId(
                s.to_owned(),
                "object ids are 1-64 chars of [a-z0-9_]",
            ))
        }
    }
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl TryFrom<String> for ObjectId {
    type Error = Error;
    fn try_from(s: String) -> crate::Result<Self> {
        Self::parse(&s)
    }
}
impl From<ObjectId> for String {
    fn from(id: ObjectId) -> String {
        id.0
    }
}
impl fmt::Display for ObjectId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

macro_rules! index_id {
    ($name:ident, $doc:literal, $prefix:literal) => {
        #[doc = $doc]
        #[derive(
            Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
        )]
        #[serde(transparent)]
        pub struct $name(pub u32);

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, concat!($prefix, "{:02}"), self.0)
            }
        }
    };
}

index_id!(
    EnvId,
    "Environment index into the environment catalog.",
    "env_"
);
index_id!(
    PoseId,
    "Spatial-configuration index into a task's pose set (0 = the seed's pose).",
    "pose_"
);

/// Content-derived trajectory id (hex), unique within a data directory.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TrajectoryId(pub String);

impl fmt::Display for TrajectoryId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn object_id_rejects_unsafe_names() {
        assert!(ObjectId::parse("tennis_ball").is_ok());
        for bad in ["", "../etc", "Tennis", "a b", &"x".repeat(65)] {
            assert!(ObjectId::parse(bad).is_err(), "{bad:?} accepted");
        }
        let err = serde_json::from_str::<ObjectId>("\"../x\"").unwrap_err();
        assert!(err.to_string().contains("object ids"));
    }

    #[test]
    fn index_ids_display_padded() {
        assert_eq!(EnvId(3).to_string(), "env_03");
        assert_eq!(PoseId(12).to_string(), "pose_12");
    }
}
