//! Every reader on the fixtures (round trips through each format), the checks' figures, and
//! the refusals: each bad input gets its own error kind.

use dexfly_mesh::{Error, Format, Limits, Mesh, Units, fixtures, load};

fn fixtures() -> Vec<(&'static str, Mesh)> {
    vec![
        ("mug", fixtures::mug()),
        ("l_bracket", fixtures::l_bracket()),
        ("torus", fixtures::torus(0.05, 0.015, 32, 16)),
        ("cube", fixtures::cuboid([0.05, 0.05, 0.05])),
    ]
}

fn ascii_stl(m: &Mesh) -> String {
    let mut s = String::from("solid fixture\n");
    for t in &m.triangles {
        s.push_str("  facet normal 0 0 0\n    outer loop\n");
        for &i in t {
            let v = m.vertices[i as usize];
            s.push_str(&format!("      vertex {} {} {}\n", v[0], v[1], v[2]));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid fixture\n");
    s
}

fn binary_ply(m: &Mesh, big_endian: bool) -> Vec<u8> {
    let order = if big_endian {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let mut out = format!(
        "ply\nformat {order} 1.0\ncomment made by the test\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.vertices.len(),
        m.triangles.len()
    )
    .into_bytes();
    let f = |x: f32| {
        if big_endian {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    let i = |x: i32| {
        if big_endian {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    for v in &m.vertices {
        for c in v {
            out.extend_from_slice(&f(*c));
        }
        out.push(200);
    }
    for t in &m.triangles {
        out.push(3);
        for &k in t {
            out.extend_from_slice(&i(k as i32));
        }
    }
    out
}

/// A GLB with its JSON chunk edited by `f` (the BIN chunk kept).
fn rewrap(glb: &[u8], f: impl Fn(String) -> String) -> Vec<u8> {
    let n = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut json = f(String::from_utf8(glb[20..20 + n].to_vec()).unwrap()).into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin = &glb[20 + n..];
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((20 + json.len() + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(bin);
    out
}

#[test]
fn glb_applies_node_transforms_and_reads_y_up_as_z_up() {
    let lim = Limits::default();
    let m = fixtures::cuboid([0.04, 0.06, 0.1]);
    let (back, _) = load(&m.to_glb(), Format::Glb, Units::M, &lim).unwrap();
    assert_eq!(back.aabb(), m.aabb(), "z stays up through the y-up file");
    let half = rewrap(&m.to_glb(), |j| {
        j.replace(
            r#""nodes":[{"mesh":0}]"#,
            r#""nodes":[{"mesh":0,"scale":[0.5,0.5,0.5]}]"#,
        )
    });
    let (back, report) = load(&half, Format::Glb, Units::M, &lim).unwrap();
    let e = report.extents_m;
    assert!(
        (e[0] - 0.02).abs() < 1e-6 && (e[2] - 0.05).abs() < 1e-6,
        "{e:?}"
    );
    assert_eq!(back.triangles.len(), 12);
    // A child node's mesh is reached through its parent, both transforms applied.
    let nested = rewrap(&m.to_glb(), |j| {
        j.replace(
            r#""nodes":[{"mesh":0}]"#,
            r#""nodes":[{"children":[1],"scale":[2,2,2]},{"mesh":0,"translation":[0,1,0]}]"#,
        )
    });
    let (back, _) = Format::Glb.parse(&nested, &lim).map(|m| (m, ())).unwrap();
    let (lo, hi) = back.aabb().unwrap();
    // y-up translation 1 → z-up z + 1, then doubled: z in [2 − 0.1, 2 + 0.1].
    assert!(
        (lo[2] - 1.9).abs() < 1e-5 && (hi[2] - 2.1).abs() < 1e-5,
        "{lo:?} {hi:?}"
    );
}

#[test]
fn every_format_reads_every_fixture_back_to_the_same_mesh() {
    let lim = Limits::default();
    for (name, m) in fixtures() {
        let files: Vec<(Format, Vec<u8>)> = vec![
            (Format::Obj, m.to_obj().into_bytes()),
            (Format::Stl, m.to_stl()),
            (Format::Stl, ascii_stl(&m).into_bytes()),
            (Format::Ply, m.to_ply().into_bytes()),
            (Format::Ply, binary_ply(&m, false)),
            (Format::Ply, binary_ply(&m, true)),
            (Format::Glb, m.to_glb()),
        ];
        for (k, (format, bytes)) in files.iter().enumerate() {
            let (back, report) = load(bytes, *format, Units::M, &lim)
                .unwrap_or_else(|e| panic!("{name} file {k} ({format}): {e}"));
            assert_eq!(back.triangles.len(), m.triangles.len(), "{name} {k}");
            assert_eq!(
                back.vertices.len(),
                m.vertices.len(),
                "{name} {k}: STL welds back"
            );
            assert!(report.closed, "{name} {k}: {report:?}");
            let v0 = m.signed_volume();
            let v = report.volume_m3.unwrap();
            assert!((v - v0).abs() <= 1e-6 * v0, "{name} {k}: {v} vs {v0}");
        }
    }
}

#[test]
fn figures_of_the_fixtures() {
    let lim = Limits::default();
    let (_, cube) = load(
        fixtures::cuboid([0.05, 0.04, 0.03]).to_obj().as_bytes(),
        Format::Obj,
        Units::M,
        &lim,
    )
    .unwrap();
    assert!((cube.volume_m3.unwrap() - 6e-5).abs() < 1e-9);
    assert!((cube.area_m2 - 2.0 * (0.05 * 0.04 + 0.05 * 0.03 + 0.04 * 0.03)).abs() < 1e-7);
    assert_eq!(cube.triangles, 12);
    let (_, mug) = load(&fixtures::mug().to_stl(), Format::Stl, Units::M, &lim).unwrap();
    // The cup's walls and bottom: π(R²h − (R−w)²(h−w)), plus the handle's ring.
    let (r, h, w) = (0.04f64, 0.09, 0.005);
    let cup = std::f64::consts::PI * (r * r * h - (r - w) * (r - w) * (h - w));
    let v = mug.volume_m3.unwrap();
    assert!(
        v > 0.95 * cup && v < 1.3 * cup,
        "mug volume {v} vs cup alone {cup}"
    );
    assert!(
        mug.extents_m[0] > 0.11 && mug.extents_m[0] < 0.14,
        "{:?}",
        mug.extents_m
    );
}

#[test]
fn units_scale_to_metres() {
    let lim = Limits::default();
    let mm = fixtures::cuboid([50.0, 40.0, 30.0]).to_obj();
    let (_, r) = load(mm.as_bytes(), Format::Obj, Units::Mm, &lim).unwrap();
    assert!((r.extents_m[0] - 0.05).abs() < 1e-6);
    // The same file read as metres is 50 m across: refused as out of scale.
    let e = load(mm.as_bytes(), Format::Obj, Units::M, &lim).unwrap_err();
    assert_eq!(e.kind(), "out_of_scale", "{e}");
    assert!(e.to_string().contains("check the units"), "{e}");
}

#[test]
fn obj_accepts_its_usual_forms() {
    let text = "# a comment\nmtllib x.mtl\no cube\nv 0 0 0\nv 0.05 0 0\nv 0.05 0.05 0\nv 0 0.05 0\nv 0 0 0.05\nv 0.05 0 0.05\nv 0.05 0.05 0.05\nv 0 0.05 0.05 1.0\nvt 0 0\nvn 0 0 1\ng side\nusemtl red\ns off\nf 1/1 4/1 3/1 2/1\nf 5//1 6//1 7//1 8//1\nf -8/1/1 -7/1/1 -3/1/1 -4/1/1\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
    let (m, r) = load(text.as_bytes(), Format::Obj, Units::M, &Limits::default()).unwrap();
    assert_eq!((m.vertices.len(), m.triangles.len()), (8, 12));
    assert!(r.closed);
}

#[test]
fn refusals_name_the_problem() {
    let lim = Limits::default();
    let cube = fixtures::cuboid([0.05; 3]);
    let big = fixtures::cuboid([10_000.0, 10.0, 10.0]);
    let mut nan = cube.to_obj();
    nan = nan.replacen("v -0.025", "v NaN", 1);
    let mut short_stl = cube.to_stl();
    short_stl.truncate(short_stl.len() - 7);
    let glb = cube.to_glb();
    let mut short_glb = glb.clone();
    short_glb.truncate(glb.len() - 20);
    let mut bad_index = glb.clone();
    let k = bad_index.len() - 4;
    bad_index[k..].copy_from_slice(&1000u32.to_le_bytes());
    let past_view = rewrap(&glb, |j| j.replace(r#""count":36"#, r#""count":99"#));
    let external = rewrap(&glb, |j| {
        j.replace(r#""buffers":[{"#, r#""buffers":[{"uri":"cube.bin","#)
    });
    let sparse = rewrap(&glb, |j| {
        j.replace(
            r#""count":36,"type":"SCALAR""#,
            r#""count":36,"type":"SCALAR","sparse":{"count":1,"indices":{"bufferView":1,"componentType":5125},"values":{"bufferView":1}}"#,
        )
    });
    let cases: Vec<(&str, Format, Vec<u8>, &str, &str)> = vec![
        ("empty", Format::Obj, vec![], "empty", "no triangles"),
        ("only comments", Format::Obj, b"# nothing\n".to_vec(), "empty", "no triangles"),
        ("a vertex of 2 numbers", Format::Obj, b"v 0 0\n".to_vec(), "malformed", "line 1"),
        ("a word as a coordinate", Format::Obj, b"v 0 0 0\nv 1 x 0\n".to_vec(), "malformed", "line 2"),
        ("index past the end", Format::Obj, b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".to_vec(), "malformed", "out of range"),
        ("index 0", Format::Obj, b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n".to_vec(), "malformed", "counts from 1"),
        ("a two-vertex face", Format::Obj, b"v 0 0 0\nv 1 0 0\nf 1 2\n".to_vec(), "malformed", "at least 3"),
        ("binary bytes sent as OBJ", Format::Obj, cube.to_stl(), "malformed", "binary"),
        ("NaN", Format::Obj, nan.into_bytes(), "non_finite", "vertex 0"),
        ("a 10 km object", Format::Obj, big.to_obj().into_bytes(), "out_of_scale", "10000.000 m"),
        ("a 1 mm object", Format::Obj, fixtures::cuboid([0.001; 3]).to_obj().into_bytes(), "out_of_scale", "too small"),
        ("flat", Format::Obj, fixtures::flat().to_obj().into_bytes(), "zero_volume", "flat"),
        ("truncated binary STL", Format::Stl, short_stl, "malformed", "counts 12 triangles"),
        ("ASCII STL without endloop", Format::Stl, b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n".to_vec(), "malformed", "not closed"),
        ("PLY without end_header", Format::Ply, b"ply\nformat ascii 1.0\nelement vertex 3\n".to_vec(), "malformed", "end_header"),
        ("PLY counting more than it holds", Format::Ply, b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec(), "too_large", "vertices"),
        ("PLY with a lying element count", Format::Ply, b"ply\nformat binary_little_endian 1.0\nelement thing 1000\nproperty float a\nend_header\nxx".to_vec(), "malformed", "cannot fit"),
        ("a glTF JSON file sent as GLB", Format::Glb, br#"{"asset":{"version":"2.0"}}"#.to_vec(), "malformed", "not a binary glTF"),
        ("truncated GLB", Format::Glb, short_glb, "malformed", "the container"),
        ("GLB index past the end", Format::Glb, bad_index, "malformed", "vertex index 1000 out of range"),
        ("GLB accessor past its view", Format::Glb, past_view, "malformed", "reaches past"),
        ("GLB buffer in another file", Format::Glb, external, "malformed", "outside the file"),
        ("GLB sparse accessor", Format::Glb, sparse, "malformed", "sparse"),
        ("PLY without z", Format::Ply, b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n".to_vec(), "malformed", "x, y or z"),
    ];
    for (name, format, bytes, kind, needle) in cases {
        let e = load(&bytes, format, Units::M, &lim).expect_err(name);
        assert_eq!(e.kind(), kind, "{name}: {e}");
        assert!(
            e.to_string().contains(needle),
            "{name}: {e:?} should mention {needle:?}"
        );
    }
    // Caps stop a reader while it reads.
    let small = Limits {
        max_triangles: 100,
        ..Limits::default()
    };
    let e = load(
        fixtures::mug().to_obj().as_bytes(),
        Format::Obj,
        Units::M,
        &small,
    )
    .unwrap_err();
    assert_eq!(
        e,
        Error::TooMany {
            what: "triangles",
            max: 100
        }
    );
    let e = Format::Obj
        .parse(
            &[b' '; 100],
            &Limits {
                max_bytes: 10,
                ..Limits::default()
            },
        )
        .unwrap_err();
    assert_eq!(e.kind(), "too_large");
}

#[test]
fn formats_from_names_and_media_types() {
    assert_eq!(Format::from_file_name("Mug.OBJ"), Some(Format::Obj));
    assert_eq!(Format::from_file_name("part.stl"), Some(Format::Stl));
    assert_eq!(Format::from_file_name("scan.ply"), Some(Format::Ply));
    assert_eq!(Format::from_file_name("README"), None);
    assert_eq!(Format::from_media_type("model/obj"), Some(Format::Obj));
    assert_eq!(
        Format::from_media_type("model/stl; charset=binary"),
        Some(Format::Stl)
    );
    assert_eq!(Format::from_media_type("application/octet-stream"), None);
    assert!("gltf".parse::<Format>().is_err());
    assert_eq!(Format::from_file_name("scan.GLB"), Some(Format::Glb));
    assert_eq!(
        Format::from_media_type("model/gltf-binary"),
        Some(Format::Glb)
    );
    assert_eq!("MM".parse::<Units>().unwrap(), Units::Mm);
}
