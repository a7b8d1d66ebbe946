//! Shapes as triangle lists in their own frame (convex hulls through `dexfly_core::hull`), wound so that every normal points away from the
//! shape's centre (all shapes here are convex), which lets the rasterizer cull back faces.

use dexfly_core::Shape;
use nalgebra::Point3;

/// A triangle's corners in the shape's frame.
pub(crate) type Tri = [Point3<f32>; 3];

/// Segments around a round shape's axis; rings per hemisphere.
const SEGMENTS: usize = 16;
const RINGS: usize = 4;

/// The triangles of `shape`, outward-wound.
pub(crate) fn tessellate(shape: &Shape) -> Vec<Tri> {
    let (tris, centre) = match shape {
        Shape::Cuboid {
            half_extents: [x, y, z],
        } => (cuboid(*x, *y, *z), Point3::origin()),
        Shape::Sphere { radius } => (capsule(*radius, 0.0), Point3::origin()),
        Shape::Capsule {
            radius,
            half_height,
        } => (capsule(*radius, *half_height), Point3::origin()),
        Shape::Cylinder {
            radius,
            half_height,
        } => (cylinder(*radius, *half_height), Point3::origin()),
        Shape::ConvexHull { points } => {
            let pts: Vec<Point3<f32>> = points.iter().map(|p| Point3::from(*p)).collect();
            let n = pts.len().max(1) as f32;
            let centre = pts.iter().fold(Point3::origin(), |c, p| c + p.coords / n);
            (convex_hull(&pts), centre)
        }
        // A mesh is not convex and a file's winding may be either way: both sides of every
        // triangle, so back-face culling keeps the one facing the camera.
        Shape::Mesh {
            vertices,
            triangles,
        } => {
            let at = |i: u32| vertices.get(i as usize).map(|v| Point3::from(*v));
            return triangles
                .iter()
                .filter_map(|t| Some([at(t[0])?, at(t[1])?, at(t[2])?]))
                .flat_map(|[a, b, c]| [[a, b, c], [a, c, b]])
                .collect();
        }
    };
    tris.into_iter().map(|t| outward(t, centre)).collect()
}

fn outward(t: Tri, centre: Point3<f32>) -> Tri {
    let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
    let mid = Point3::from((t[0].coords + t[1].coords + t[2].coords) / 3.0);
    if n.dot(&(mid - centre)) < 0.0 {
        [t[0], t[2], t[1]]
    } else {
        t
    }
}

fn quad(a: Point3<f32>, b: Point3<f32>, c: Point3<f32>, d: Point3<f32>) -> [Tri; 2] {
    [[a, b, c], [a, c, d]]
}

fn cuboid(x: f32, y: f32, z: f32) -> Vec<Tri> {
    let p = |sx: f32, sy: f32, sz: f32| Point3::new(sx * x, sy * y, sz * z);
    let mut out = Vec::with_capacity(12);
    for s in [-1.0, 1.0] {
        out.extend(quad(
            p(s, -1., -1.),
            p(s, 1., -1.),
            p(s, 1., 1.),
            p(s, -1., 1.),
        ));
        out.extend(quad(
            p(-1., s, -1.),
            p(1., s, -1.),
            p(1., s, 1.),
            p(-1., s, 1.),
        ));
        out.extend(quad(
            p(-1., -1., s),
            p(1., -1., s),
            p(1., 1., s),
            p(-1., 1., s),
        ));
    }
    out
}

fn ring(r: f32, z: f32) -> Vec<Point3<f32>> {
    (0..SEGMENTS)
        .map(|k| {
            let a = std::f32::consts::TAU * k as f32 / SEGMENTS as f32;
            Point3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// Side quads between consecutive rings.
fn band(lo: &[Point3<f32>], hi: &[Point3<f32>], out: &mut Vec<Tri>) {
    for k in 0..SEGMENTS {
        let j = (k + 1) % SEGMENTS;
        out.extend(quad(lo[k], lo[j], hi[j], hi[k]));
    }
}

fn fan(ring: &[Point3<f32>], apex: Point3<f32>, out: &mut Vec<Tri>) {
    for k in 0..SEGMENTS {
        out.push([ring[k], ring[(k + 1) % SEGMENTS], apex]);
    }
}

fn cylinder(r: f32, h: f32) -> Vec<Tri> {
    let (lo, hi) = (ring(r, -h), ring(r, h));
    let mut out = Vec::new();
    band(&lo, &hi, &mut out);
    fan(&lo, Point3::new(0.0, 0.0, -h), &mut out);
    fan(&hi, Point3::new(0.0, 0.0, h), &mut out);
    out
}

/// A capsule along z (a sphere when `h` is 0): two hemispheres of [`RINGS`] rings joined by a
/// band.
fn capsule(r: f32, h: f32) -> Vec<Tri> {
    let mut out = Vec::new();
    let rings = |sign: f32| -> Vec<Vec<Point3<f32>>> {
        (0..RINGS)
            .map(|i| {
                let a = std::f32::consts::FRAC_PI_2 * i as f32 / RINGS as f32;
                ring(r * a.cos(), sign * (h + r * a.sin()))
            })
            .collect()
    };
    for sign in [-1.0, 1.0] {
        let rs = rings(sign);
        for w in rs.windows(2) {
            band(&w[0], &w[1], &mut out);
        }
        fan(
            &rs[RINGS - 1],
            Point3::new(0.0, 0.0, sign * (h + r)),
            &mut out,
        );
    }
    if h > 0.0 {
        band(&ring(r, -h), &ring(r, h), &mut out);
    }
    out
}

/// The convex hull's faces (`dexfly_core::hull`); input without volume gives no faces.
fn convex_hull(points: &[Point3<f32>]) -> Vec<Tri> {
    let raw: Vec<[f32; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
    dexfly_core::hull::triangulate(&raw)
        .unwrap_or_default()
        .into_iter()
        .map(|f| f.map(|k| points[k as usize]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn volume(tris: &[Tri]) -> f32 {
        tris.iter()
            .map(|t| t[0].coords.dot(&t[1].coords.cross(&t[2].coords)) / 6.0)
            .sum()
    }

    #[test]
    fn the_hull_of_a_cube_with_inner_points_is_its_twelve_faces() {
        let mut pts = Vec::new();
        for x in [-1.0, 1.0] {
            for y in [-1.0, 1.0] {
                for z in [-1.0, 1.0] {
                    pts.push(Point3::new(x, y, z));
                }
            }
        }
        pts.push(Point3::new(0.1, 0.2, -0.3));
        pts.push(Point3::new(0.0, 0.0, 0.0));
        let tris = tessellate(&Shape::ConvexHull {
            points: pts.iter().map(|p| [p.x, p.y, p.z]).collect(),
        });
        assert_eq!(tris.len(), 12);
        assert!((volume(&tris) - 8.0).abs() < 1e-4, "{}", volume(&tris));
    }

    #[test]
    fn round_shapes_are_closed_and_outward() {
        // Outward winding makes the signed volume positive and close to the true one.
        let cases = [
            (
                Shape::Sphere { radius: 1.0 },
                4.0 / 3.0 * std::f32::consts::PI,
            ),
            (
                Shape::Cylinder {
                    radius: 1.0,
                    half_height: 1.0,
                },
                2.0 * std::f32::consts::PI,
            ),
            (
                Shape::Cuboid {
                    half_extents: [1.0, 2.0, 3.0],
                },
                48.0,
            ),
        ];
        for (shape, v) in cases {
            let got = volume(&tessellate(&shape));
            assert!(
                got > 0.9 * v && got <= v * 1.0001,
                "{shape:?}: {got} vs {v}"
            );
        }
    }

    #[test]
    fn a_mesh_is_drawn_from_both_sides_and_bad_indices_are_skipped() {
        let shape = Shape::Mesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2], [0, 1, 7]],
        };
        let tris = tessellate(&shape);
        assert_eq!(
            tris.len(),
            2,
            "one triangle, both windings; the bad one dropped"
        );
        let n = |t: &Tri| (t[1] - t[0]).cross(&(t[2] - t[0])).z;
        assert!(n(&tris[0]) * n(&tris[1]) < 0.0);
    }
}
