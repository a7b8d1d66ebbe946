//! What an upload must be before it is stored: a size the robot handles, some thickness, and
//! (when the surface is closed) a real enclosed volume. The report keeps the figures a user
//! wants to see about their mesh.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::{Error, Format, Limits, Mesh, Result, Units};

/// Figures of a mesh that passed [`check`] (in metres).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshReport {
    pub format: Format,
    pub units: Units,
    pub vertices: usize,
    pub triangles: usize,
    /// Bounding-box size along x, y, z (m).
    pub extents_m: [f32; 3],
    pub area_m2: f64,
    /// Every edge is shared by exactly two triangles.
    pub closed: bool,
    /// Edges of one triangle only (holes) and of more than two (non-manifold).
    pub boundary_edges: usize,
    pub non_manifold_edges: usize,
    /// Triangles with (numerically) zero area.
    pub degenerate_triangles: usize,
    /// The enclosed volume (m³) when the surface is closed; an open surface's volume is what
    /// the convex decomposition finds.
    pub volume_m3: Option<f64>,
}

/// Checks a mesh already in metres against `limits`.
pub fn check(mesh: &Mesh, format: Format, units: Units, limits: &Limits) -> Result<MeshReport> {
    let (lo, hi) = mesh.aabb().ok_or(Error::Empty)?;
    let extents = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let largest = extents.iter().copied().fold(0.0, f32::max);
    if largest > limits.max_size_m {
        return Err(Error::OutOfScale {
            size_m: largest,
            min_m: limits.min_size_m,
            max_m: limits.max_size_m,
            what: "too large for the hand and the table",
        });
    }
    if largest < limits.min_size_m {
        return Err(Error::OutOfScale {
            size_m: largest,
            min_m: limits.min_size_m,
            max_m: limits.max_size_m,
            what: "too small to grasp",
        });
    }
    let (axis, thinnest) =
        extents
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f32::INFINITY),
                |a, (k, e)| if e < a.1 { (k, e) } else { a },
            );
    if thinnest < limits.min_thickness_m {
        return Err(Error::ZeroVolume(format!(
            "it is flat: {:.1} mm thick along {} (at least {:.1} mm)",
            thinnest * 1e3,
            ["x", "y", "z"][axis],
            limits.min_thickness_m * 1e3
        )));
    }

    let mut edges: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 3 / 2);
    let mut degenerate = 0;
    for t in &mesh.triangles {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            degenerate += 1;
            continue;
        }
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let boundary = edges.values().filter(|&&c| c == 1).count();
    let non_manifold = edges.values().filter(|&&c| c > 2).count();
    let closed = boundary == 0 && non_manifold == 0 && !edges.is_empty();
    let area = mesh.area();
    degenerate += mesh
        .triangles
        .iter()
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .filter(|&&t| mesh.triangle_area(t) < 1e-14)
        .count();
    let volume = closed.then(|| mesh.signed_volume().abs());
    let box_volume = f64::from(extents[0]) * f64::from(extents[1]) * f64::from(extents[2]);
    if let Some(v) = volume
        && v < 1e-3 * box_volume
    {
        return Err(Error::ZeroVolume(format!(
            "its closed surface encloses {:.3} cm³ inside a {:.1} cm³ bounding box",
            v * 1e6,
            box_volume * 1e6
        )));
    }
    Ok(MeshReport {
        format,
        units,
        vertices: mesh.vertices.len(),
        triangles: mesh.triangles.len(),
        extents_m: extents,
        area_m2: area,
        closed,
        boundary_edges: boundary,
        non_manifold_edges: non_manifold,
        degenerate_triangles: degenerate,
        volume_m3: volume,
    })
}
