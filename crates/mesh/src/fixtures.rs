//! Meshes the project makes itself, for tests and benchmarks (no file from elsewhere): a mug
//! with a handle, an L-bracket, a torus, a box, and a flat one that must be refused. All in
//! metres, closed, triangles facing out.

use crate::Mesh;

/// A surface of revolution about z: `profile` is (radius, z) from one end to the other; a point
/// with radius 0 is a pole (one vertex), every other point a ring of `n` vertices.
pub fn lathe(profile: &[(f32, f32)], n: usize) -> Mesh {
    let mut m = Mesh::default();
    let mut rings: Vec<Vec<u32>> = Vec::new();
    for &(r, z) in profile {
        let start = m.vertices.len() as u32;
        if r == 0.0 {
            m.vertices.push([0.0, 0.0, z]);
            rings.push(vec![start; n]);
        } else {
            for k in 0..n {
                let a = std::f32::consts::TAU * k as f32 / n as f32;
                m.vertices.push([r * a.cos(), r * a.sin(), z]);
            }
            rings.push((start..start + n as u32).collect());
        }
    }
    for w in rings.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        for k in 0..n {
            let k1 = (k + 1) % n;
            if a[k] != a[k1] {
                m.triangles.push([a[k], a[k1], b[k1]]);
            }
            if b[k] != b[k1] {
                m.triangles.push([a[k], b[k1], b[k]]);
            }
        }
    }
    orient_outward(m)
}

/// A torus in the xy plane about the origin: `major` to the tube's centre, `minor` the tube.
pub fn torus(major: f32, minor: f32, n: usize, m: usize) -> Mesh {
    let mut mesh = Mesh::default();
    for i in 0..n {
        let u = std::f32::consts::TAU * i as f32 / n as f32;
        for j in 0..m {
            let v = std::f32::consts::TAU * j as f32 / m as f32;
            let r = major + minor * v.cos();
            mesh.vertices
                .push([r * u.cos(), r * u.sin(), minor * v.sin()]);
        }
    }
    let id = |i: usize, j: usize| ((i % n) * m + (j % m)) as u32;
    for i in 0..n {
        for j in 0..m {
            mesh.triangles
                .push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            mesh.triangles
                .push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    orient_outward(mesh)
}

/// A box of the given size, centred on the origin.
pub fn cuboid(size: [f32; 3]) -> Mesh {
    let h = size.map(|s| s / 2.0);
    let vertices = (0..8)
        .map(|k| {
            [
                if k & 1 == 0 { -h[0] } else { h[0] },
                if k & 2 == 0 { -h[1] } else { h[1] },
                if k & 4 == 0 { -h[2] } else { h[2] },
            ]
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    orient_outward(Mesh {
        vertices,
        triangles,
    })
}

/// A prism: the polygon `outline` (x, z, counter-clockwise, star-shaped from its first point)
/// extruded over y ∈ [-width/2, width/2].
pub fn extrude(outline: &[(f32, f32)], width: f32) -> Mesh {
    let n = outline.len();
    let mut m = Mesh::default();
    for &y in &[-width / 2.0, width / 2.0] {
        for &(x, z) in outline {
            m.vertices.push([x, y, z]);
        }
    }
    let n32 = n as u32;
    for k in 1..n32 - 1 {
        m.triangles.push([0, k, k + 1]);
        m.triangles.push([n32, n32 + k + 1, n32 + k]);
    }
    for k in 0..n32 {
        let k1 = (k + 1) % n32;
        m.triangles.push([k, n32 + k, n32 + k1]);
        m.triangles.push([k, n32 + k1, k1]);
    }
    orient_outward(m)
}

/// An L-bracket: legs of 8 and 6 cm, 1 cm thick, 3 cm wide.
pub fn l_bracket() -> Mesh {
    // Star-shaped from the inner corner (0.01, 0.01).
    extrude(
        &[
            (0.01, 0.01),
            (0.01, 0.06),
            (0.0, 0.06),
            (0.0, 0.0),
            (0.08, 0.0),
            (0.08, 0.01),
        ],
        0.03,
    )
}

/// A mug: a cup 8 cm across and 9 cm tall with 5 mm walls, and a ring handle on its side.
pub fn mug() -> Mesh {
    let (r, h, w) = (0.04, 0.09, 0.005);
    let cup = lathe(
        &[
            (0.0, 0.0),
            (r, 0.0),
            (r, h),
            (r - w, h),
            (r - w, w),
            (0.0, w),
        ],
        32,
    );
    let mut handle = torus(0.022, 0.006, 24, 12);
    // Stand the ring in the xz plane, its inner edge inside the wall.
    for v in &mut handle.vertices {
        *v = [v[0] + r + 0.012, v[2], v[1] + h / 2.0];
    }
    handle = orient_outward(handle);
    merge(cup, &handle)
}

/// A closed, zero-thickness tetrahedron (all four points in one plane): must be refused.
pub fn flat() -> Mesh {
    Mesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [0.05, 0.0, 0.0],
            [0.0, 0.05, 0.0],
            [0.02, 0.02, 0.0],
        ],
        triangles: vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]],
    }
}

/// Both meshes as one (their vertices and triangles side by side).
pub fn merge(mut a: Mesh, b: &Mesh) -> Mesh {
    let off = a.vertices.len() as u32;
    a.vertices.extend_from_slice(&b.vertices);
    a.triangles
        .extend(b.triangles.iter().map(|t| t.map(|i| i + off)));
    a
}

fn orient_outward(mut m: Mesh) -> Mesh {
    if m.signed_volume() < 0.0 {
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
    }
    m
}
