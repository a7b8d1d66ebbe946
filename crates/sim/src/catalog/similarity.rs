//! The similarity order the object curriculum walks: same category first, then similar size,
//! then nearby categories. Category distances say how differently a hand holds two families.

use dexfly_core::{ObjectId, Task};

use super::Catalog;
use super::object::{Category, ObjectSpec};
use crate::Result;

/// How differently a hand has to hold the two families, 0 (same) ..= 1 (unrelated).
/// Round cross-sections (ball, can, bottle, cup) are near each other; flat faces (box,
/// irregular) are near each other; elongated produce sits between balls and cans.
pub fn category_distance(x: Category, y: Category) -> f32 {
    use Category::*;
    if x == y {
        return 0.0;
    }
    let (a, b) = if x < y { (x, y) } else { (y, x) };
    {
        match (a, b) {
            (Can, Bottle) => 0.3,
            (Box, Irregular) => 0.4,
            (Can, Cup) | (Cup, Bowl) => 0.4,
            (Ball, Produce) => 0.5,
            (Ball, Can) | (Box, Can) | (Bottle, Cup) => 0.6,
            (Can, Irregular) | (Produce, Irregular) => 0.6,
            (Can, Produce) | (Bottle, Produce) => 0.7,
            (Ball, Bottle) | (Ball, Irregular) | (Box, Bottle) | (Bottle, Irregular) => 0.8,
            (Can, Bowl) => 0.8,
            (Box, Produce) | (Ball, Cup) | (Ball, Bowl) | (Box, Cup) => 0.9,
            (Bottle, Bowl) | (Cup, Irregular) | (Bowl, Irregular) => 0.9,
            _ => 1.0,
        }
    }
}

impl Catalog {
    /// The task's objects ordered from most to least similar to `seed` (the seed itself first
    /// when it belongs to the task): its own category first, nearest size first; then the
    /// others by category distance plus |ln size ratio|. From a tennis ball: every other ball,
    /// then produce of similar size, cans of similar size, boxes of similar size, and produce
    /// three times larger only after those boxes. Ties break by id, so the order is stable.
    pub fn objects_by_similarity(&self, task: Task, seed: &ObjectId) -> Result<Vec<&ObjectSpec>> {
        let seed = self.object(seed)?;
        let key = |o: &ObjectSpec| {
            let size = (o.size_m / seed.size_m).ln().abs();
            let rank = if o.id == seed.id {
                0
            } else if o.category == seed.category {
                1
            } else {
                2
            };
            (rank, size + category_distance(o.category, seed.category))
        };
        let mut out = self.objects_for(task);
        out.sort_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then_with(|| a.id.cmp(&b.id))
        });
        Ok(out)
    }
}
