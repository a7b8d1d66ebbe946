//! The evaluation sets a success rate is measured on (paper appendix "Evaluation Test Set").

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::ParseError;

/// Which set: `T_O(i)` (iteration i's new objects) or `T_OEP` (objects × environments × poses):
/// the final set that the headline figures come from, or the development set that presets and
/// hyper-parameters are tuned on (another seed; both held out of training). Written `o:N`,
/// `oep` and `oep_dev` on the command line and in an evaluate job's overrides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "set", content = "iteration")]
pub enum SetId {
    /// `T_O(i)`.
    Objects(usize),
    /// `T_OEP`, the final set.
    Oep,
    /// `T_OEP(dev)`, the development set.
    OepDev,
}

impl SetId {
    /// The paper's name: `T_O(3)`, `T_OEP`.
    pub fn name(self) -> String {
        match self {
            SetId::Objects(i) => format!("T_O({i})"),
            SetId::Oep => "T_OEP".into(),
            SetId::OepDev => "T_OEP(dev)".into(),
        }
    }

    /// The key of the set's evaluation seeds (distinct for every set).
    pub fn stream_key(self) -> u64 {
        match self {
            SetId::Objects(i) => i as u64,
            SetId::Oep => 1 << 32,
            SetId::OepDev => 1 << 32 | 1,
        }
    }
}

impl fmt::Display for SetId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetId::Objects(i) => write!(f, "o:{i}"),
            SetId::Oep => f.write_str("oep"),
            SetId::OepDev => f.write_str("oep_dev"),
        }
    }
}

impl FromStr for SetId {
    type Err = ParseError;
    /// `oep`, `oep_dev` or `o:N` with N ≥ 1.
    fn from_str(s: &str) -> Result<Self, ParseError> {
        match s {
            "oep" => return Ok(SetId::Oep),
            "oep_dev" => return Ok(SetId::OepDev),
            _ => {}
        }
        if let Some(n) = s.strip_prefix("o:")
            && let Ok(i) = n.parse::<usize>()
            && i >= 1
        {
            return Ok(SetId::Objects(i));
        }
        Err(ParseError {
            what: "evaluation set",
            given: s.to_owned(),
            expected: vec!["oep", "oep_dev", "o:N with N >= 1"],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_round_trip_through_their_names() {
        for s in [
            SetId::Oep,
            SetId::OepDev,
            SetId::Objects(1),
            SetId::Objects(12),
        ] {
            assert_eq!(s.to_string().parse::<SetId>(), Ok(s));
        }
        for bad in ["o:0", "o:", "o:x", "OEP", ""] {
            assert!(bad.parse::<SetId>().is_err(), "{bad}");
        }
        // The run directory's JSON form is unchanged.
        assert_eq!(
            serde_json::to_string(&SetId::Objects(2)).unwrap(),
            r#"{"set":"objects","iteration":2}"#
        );
        assert_eq!(
            serde_json::to_string(&SetId::Oep).unwrap(),
            r#"{"set":"oep"}"#
        );
    }
}
