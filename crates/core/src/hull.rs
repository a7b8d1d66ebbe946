//! Convex hull triangulation: `Shape::ConvexHull` stores points only; Foxglove's 3D view and the
//! renderer draw triangles. Incremental hull in f64, O(points x faces), fine for the 1024-point cap.
//! Degenerate input (flat, a line, a point) returns `None`; the caller decides what to draw instead.

use std::collections::HashMap;

type V = [f64; 3];

fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: V, b: V) -> V {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: V) -> f64 {
    dot(a, a).sqrt()
}

struct Face {
    v: [usize; 3],
    n: V,
    d: f64,
    alive: bool,
}

fn face(p: &[V], v: [usize; 3]) -> Face {
    let n = cross(sub(p[v[1]], p[v[0]]), sub(p[v[2]], p[v[0]]));
    let len = norm(n).max(f64::MIN_POSITIVE);
    let n = [n[0] / len, n[1] / len, n[2] / len];
    Face {
        v,
        n,
        d: dot(n, p[v[0]]),
        alive: true,
    }
}

/// Triangles (indices into `points`, counter-clockwise seen from outside) of the convex hull.
pub fn triangulate(points: &[[f32; 3]]) -> Option<Vec<[u32; 3]>> {
    let p: Vec<V> = points.iter().map(|q| q.map(f64::from)).collect();
    if p.len() < 4 {
        return None;
    }
    let extent = (0..3)
        .map(|k| {
            let (lo, hi) = p.iter().fold((f64::MAX, f64::MIN), |(lo, hi), q| {
                (lo.min(q[k]), hi.max(q[k]))
            });
            hi - lo
        })
        .fold(0.0, f64::max);
    let eps = extent * 1e-7;
    if !extent.is_finite() || extent <= 0.0 {
        return None;
    }

    // Initial tetrahedron from extreme points, so it is as far from degenerate as the input.
    let i0 = (0..p.len()).min_by(|&a, &b| p[a][0].total_cmp(&p[b][0]))?;
    let far = |f: &dyn Fn(usize) -> f64| (0..p.len()).max_by(|&a, &b| f(a).total_cmp(&f(b)));
    let i1 = far(&|i| norm(sub(p[i], p[i0])))?;
    let axis = sub(p[i1], p[i0]);
    let i2 = far(&|i| norm(cross(axis, sub(p[i], p[i0]))))?;
    if norm(cross(axis, sub(p[i2], p[i0]))) <= eps * norm(axis) {
        return None;
    }
    let base = face(&p, [i0, i1, i2]);
    let i3 = far(&|i| (dot(base.n, p[i]) - base.d).abs())?;
    let h = dot(base.n, p[i3]) - base.d;
    if h.abs() <= eps {
        return None;
    }
    let mut faces = if h > 0.0 {
        // i3 lies on the normal's side: flip the base so every normal points away from i3.
        vec![
            face(&p, [i0, i2, i1]),
            face(&p, [i0, i1, i3]),
            face(&p, [i1, i2, i3]),
            face(&p, [i2, i0, i3]),
        ]
    } else {
        vec![
            face(&p, [i0, i1, i2]),
            face(&p, [i1, i0, i3]),
            face(&p, [i2, i1, i3]),
            face(&p, [i0, i2, i3]),
        ]
    };
    // Directed edge (a, b) -> face holding it; each edge's twin (b, a) is in the neighbour.
    let mut edges: HashMap<(usize, usize), usize> = HashMap::new();

    let index_edges = |faces: &[Face], edges: &mut HashMap<(usize, usize), usize>| {
        edges.clear();
        for (fi, f) in faces.iter().enumerate() {
            for k in 0..3 {
                edges.insert((f.v[k], f.v[(k + 1) % 3]), fi);
            }
        }
    };
    index_edges(&faces, &mut edges);
    let mut alive = faces.len();
    for (pi, &q) in p.iter().enumerate() {
        if [i0, i1, i2, i3].contains(&pi) {
            continue;
        }
        let visible: Vec<usize> = (0..faces.len())
            .filter(|&fi| faces[fi].alive && dot(faces[fi].n, q) - faces[fi].d > eps)
            .collect();
        if visible.is_empty() {
            continue;
        }
        let mut horizon = Vec::new();
        for &fi in &visible {
            let v = faces[fi].v;
            for k in 0..3 {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                let twin_visible = edges.get(&(b, a)).is_some_and(|&t| visible.contains(&t));
                if !twin_visible {
                    horizon.push((a, b));
                }
            }
        }
        for &fi in &visible {
            faces[fi].alive = false;
            let v = faces[fi].v;
            for k in 0..3 {
                edges.remove(&(v[k], v[(k + 1) % 3]));
            }
        }
        alive = alive + horizon.len() - visible.len();
        for (a, b) in horizon {
            let fi = faces.len();
            faces.push(face(&p, [a, b, pi]));
            for e in [(a, b), (b, pi), (pi, a)] {
                edges.insert(e, fi);
            }
        }
        // Drop dead faces now and then, so the visibility scan stays O(hull size).
        if faces.len() > 2 * alive + 64 {
            faces.retain(|f| f.alive);
            index_edges(&faces, &mut edges);
        }
    }
    Some(
        faces
            .iter()
            .filter(|f| f.alive)
            .map(|f| f.v.map(|i| i as u32))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corners() -> Vec<[f32; 3]> {
        let mut v = Vec::new();
        for x in [-1.0, 1.0] {
            for y in [-1.0, 1.0] {
                for z in [-1.0, 1.0] {
                    v.push([x, y, z]);
                }
            }
        }
        v
    }

    #[test]
    fn cube_hull_is_closed_and_outward() {
        let mut pts = corners();
        pts.push([0.0, 0.0, 0.0]);
        pts.push([0.5, 0.2, -0.3]);
        let tris = triangulate(&pts).unwrap();
        assert_eq!(tris.len(), 12);
        let p: Vec<V> = pts.iter().map(|q| q.map(f64::from)).collect();
        let mut edge_count: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &tris {
            let f = face(&p, t.map(|i| i as usize));
            assert!(f.d > 0.5, "normal must point away from the centre: {t:?}");
            for k in 0..3 {
                *edge_count.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        // Closed, consistently oriented surface: every directed edge once, its twin once.
        for (&(a, b), &n) in &edge_count {
            assert_eq!(n, 1);
            assert_eq!(edge_count.get(&(b, a)), Some(&1));
        }
    }

    #[test]
    fn degenerate_inputs_give_none() {
        assert!(triangulate(&[[0.0; 3]; 5]).is_none());
        assert!(
            triangulate(&[
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 1.0, 0.0]
            ])
            .is_none()
        );
        assert!(triangulate(&corners()[..3]).is_none());
    }

    #[test]
    fn sphere_points_hull_uses_every_point() {
        let pts: Vec<[f32; 3]> = (0..1024)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / 1024.0;
                let r = (1.0 - z * z).sqrt();
                let phi = i as f32 * 2.399_963;
                [r * phi.cos(), r * phi.sin(), z]
            })
            .collect();
        let tris = triangulate(&pts).unwrap();
        // Euler: a triangulated sphere with V vertices has 2V - 4 faces.
        assert_eq!(tris.len(), 2 * pts.len() - 4);
        let mut used: Vec<u32> = tris.iter().flatten().copied().collect();
        used.sort();
        used.dedup();
        assert_eq!(used.len(), pts.len());
    }
}
