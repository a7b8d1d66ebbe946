//! Object shape families (the catalog's and an upload's `category`): similarity between
//! objects is judged first by family, then by size.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::Error;

/// Shape families.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    Ball,
    Box,
    Can,
    Bottle,
    /// Elongated fruit and vegetables lying on their side.
    Produce,
    /// Source containers for pour.
    Cup,
    /// Target containers for pour.
    Bowl,
    /// Other convex shapes: wedges, prisms, stones.
    Irregular,
}

impl Category {
    pub const ALL: [Category; 8] = [
        Category::Ball,
        Category::Box,
        Category::Can,
        Category::Bottle,
        Category::Produce,
        Category::Cup,
        Category::Bowl,
        Category::Irregular,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Category::Ball => "ball",
            Category::Box => "box",
            Category::Can => "can",
            Category::Bottle => "bottle",
            Category::Produce => "produce",
            Category::Cup => "cup",
            Category::Bowl => "bowl",
            Category::Irregular => "irregular",
        }
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Category {
    type Err = Error;
    fn from_str(s: &str) -> Result<Category, Error> {
        Category::ALL
            .into_iter()
            .find(|c| c.as_str() == s)
            .ok_or_else(|| Error::UnknownCategory(s.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_category_parses_from_its_name_and_the_error_lists_them() {
        let err = "nope".parse::<Category>().unwrap_err().to_string();
        for c in Category::ALL {
            assert_eq!(c.as_str().parse::<Category>().unwrap(), c);
            assert_eq!(serde_json::to_value(c).unwrap(), c.as_str());
            assert!(err.contains(c.as_str()), "{err}");
        }
    }
}
