//! Vertex-clustering decimation: vertices are snapped to a cubic grid, each occupied cell becomes
//! one vertex (the mean of its members), and triangles that collapse or repeat are dropped. The
//! cell is the smallest (found by bisection) that leaves at most the asked number of triangles.
//! Crude next to edge collapse, but deterministic, linear in the mesh and enough for what it
//! serves: a bounded input to the convex decomposition and a surface to draw.

use std::collections::{HashMap, HashSet};

use crate::Mesh;

/// What [`Mesh::decimated`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decimation {
    pub triangles_before: usize,
    pub triangles_after: usize,
    /// The grid cell (in the mesh's units); 0 when the mesh already had few enough triangles.
    pub cell: f32,
}

impl Mesh {
    /// At most `max_triangles` triangles, by vertex clustering. A mesh already under the cap is
    /// returned unchanged (cell 0).
    pub fn decimated(&self, max_triangles: usize) -> (Mesh, Decimation) {
        let before = self.triangles.len();
        let unchanged = |m: &Mesh| {
            (
                m.clone(),
                Decimation {
                    triangles_before: before,
                    triangles_after: before,
                    cell: 0.0,
                },
            )
        };
        let Some((lo, hi)) = self.aabb() else {
            return unchanged(self);
        };
        if before <= max_triangles {
            return unchanged(self);
        }
        let diag = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f32>().sqrt();
        // Bisect on the cell between one that keeps too many and one that keeps few enough.
        let (mut fine, mut coarse) = (diag * 1e-4, diag);
        let mut best = cluster(self, lo, coarse);
        for _ in 0..24 {
            let mid = 0.5 * (fine + coarse);
            let m = cluster(self, lo, mid);
            if m.triangles.len() <= max_triangles {
                coarse = mid;
                best = m;
            } else {
                fine = mid;
            }
        }
        let after = best.triangles.len();
        (
            best,
            Decimation {
                triangles_before: before,
                triangles_after: after,
                cell: coarse,
            },
        )
    }
}

fn cluster(mesh: &Mesh, lo: [f32; 3], cell: f32) -> Mesh {
    let mut cells: HashMap<[i64; 3], u32> = HashMap::new();
    let mut sums: Vec<([f64; 3], u32)> = Vec::new();
    let remap: Vec<u32> = mesh
        .vertices
        .iter()
        .map(|v| {
            let key = [0, 1, 2].map(|k| ((v[k] - lo[k]) / cell).floor() as i64);
            let id = *cells.entry(key).or_insert_with(|| {
                sums.push(([0.0; 3], 0));
                (sums.len() - 1) as u32
            });
            let s = &mut sums[id as usize];
            for k in 0..3 {
                s.0[k] += f64::from(v[k]);
            }
            s.1 += 1;
            id
        })
        .collect();
    let vertices = sums
        .iter()
        .map(|(s, n)| s.map(|c| (c / f64::from(*n)) as f32))
        .collect();
    let mut seen = HashSet::new();
    let mut triangles = Vec::new();
    for t in &mesh.triangles {
        let r = t.map(|i| remap[i as usize]);
        if r[0] == r[1] || r[1] == r[2] || r[0] == r[2] {
            continue;
        }
        // The same three corners in either winding is the same triangle.
        let mut key = r;
        key.sort_unstable();
        if seen.insert(key) {
            triangles.push(r);
        }
    }
    Mesh {
        vertices,
        triangles,
    }
}

#[cfg(test)]
mod tests {
    use crate::fixtures;

    #[test]
    fn a_fine_torus_is_cut_to_the_cap_and_keeps_its_size() {
        let m = fixtures::torus(0.05, 0.015, 160, 80);
        assert_eq!(m.triangles.len(), 160 * 80 * 2);
        let (d, r) = m.decimated(2_000);
        assert!(d.triangles.len() <= 2_000, "{}", d.triangles.len());
        // Not collapsed to nothing: at least a quarter of the budget is used.
        assert!(d.triangles.len() >= 500, "{}", d.triangles.len());
        assert_eq!(r.triangles_before, 25_600);
        assert_eq!(r.triangles_after, d.triangles.len());
        assert!(r.cell > 0.0);
        let (a, b) = (m.aabb().unwrap(), d.aabb().unwrap());
        for k in 0..3 {
            let (wa, wb) = (a.1[k] - a.0[k], b.1[k] - b.0[k]);
            assert!((wa - wb).abs() < 0.1 * wa, "axis {k}: {wa} vs {wb}");
        }
        // The enclosed volume stays near the original's.
        let (va, vb) = (m.signed_volume(), d.signed_volume());
        assert!((va - vb).abs() < 0.2 * va.abs(), "{va} vs {vb}");
        // Every index is in range.
        let n = d.vertices.len() as u32;
        assert!(d.triangles.iter().flatten().all(|&i| i < n));
    }

    #[test]
    fn a_mesh_under_the_cap_is_unchanged() {
        let m = fixtures::mug();
        let (d, r) = m.decimated(100_000);
        assert_eq!(d, m);
        assert_eq!(r.cell, 0.0);
        assert_eq!(r.triangles_after, m.triangles.len());
    }
}
