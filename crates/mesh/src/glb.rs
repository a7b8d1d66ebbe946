//! Binary glTF 2.0 (`.glb`) through the `gltf` crate: every triangle primitive of the default
//! scene (or of every mesh when there is no scene), with its nodes' transforms applied. Buffers
//! must be inside the file (the `BIN` chunk): a `.glb` that points at other files or `data:`
//! URIs is refused, as are sparse accessors. Every accessor is checked against its buffer view
//! and the chunk before it is read, and its count against the caps. glTF is y-up; the result is
//! z-up like the world (x, y, z → x, −z, y).

use gltf::accessor::{DataType, Dimensions};
use gltf::buffer::Source;
use gltf::mesh::{Mode, Semantic};

use crate::stl::Welder;
use crate::{Error, Format, Limits, Mesh};

fn bad(at: impl Into<String>, reason: impl Into<String>) -> Error {
    Error::Malformed {
        format: Format::Glb,
        at: at.into(),
        reason: reason.into(),
    }
}

/// A 4×4 column-major matrix, as glTF writes them.
type Mat = [[f32; 4]; 4];

const IDENTITY: Mat = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

fn mul(a: &Mat, b: &Mat) -> Mat {
    let mut m = [[0.0; 4]; 4];
    for (c, col) in m.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    m
}

fn apply(m: &Mat, p: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r])
}

pub(crate) fn parse(bytes: &[u8], limits: &Limits) -> crate::Result<Mesh> {
    if !bytes.starts_with(b"glTF") {
        return Err(bad(
            "the header",
            "not a binary glTF (.glb) file: it does not start with `glTF` (a .gltf JSON file with separate buffers is not read; export as .glb)",
        ));
    }
    let g = gltf::Gltf::from_slice(bytes).map_err(|e| bad("the container", e.to_string()))?;
    let blob = g.blob.as_deref().unwrap_or_default();
    // Every mesh instance to read, with its world transform.
    let mut instances: Vec<(gltf::Mesh, Mat)> = Vec::new();
    match g.default_scene().or_else(|| g.scenes().next()) {
        Some(scene) => {
            let mut stack: Vec<(gltf::Node, Mat)> = scene.nodes().map(|n| (n, IDENTITY)).collect();
            let mut visited = 0usize;
            while let Some((node, parent)) = stack.pop() {
                visited += 1;
                if visited > g.nodes().len() * 4 + 16 {
                    return Err(bad("the scene", "its node hierarchy does not end"));
                }
                let m = mul(&parent, &node.transform().matrix());
                if let Some(mesh) = node.mesh() {
                    instances.push((mesh, m));
                }
                stack.extend(node.children().map(|c| (c, m)));
            }
        }
        None => instances.extend(g.meshes().map(|m| (m, IDENTITY))),
    }
    let mut out = Mesh::default();
    let mut weld = Welder::default();
    for (mesh, m) in instances {
        for (pi, prim) in mesh.primitives().enumerate() {
            let at = format!("mesh {} primitive {pi}", mesh.index());
            if prim.mode() != Mode::Triangles {
                continue; // points and lines enclose nothing
            }
            let pos = prim
                .get(&Semantic::Positions)
                .ok_or_else(|| bad(&at, "no POSITION attribute"))?;
            check_accessor(&pos, blob, &at, &[DataType::F32], Dimensions::Vec3)?;
            let idx = prim.indices();
            if let Some(a) = &idx {
                let unsigned = [DataType::U8, DataType::U16, DataType::U32];
                check_accessor(a, blob, &at, &unsigned, Dimensions::Scalar)?;
            }
            let n_idx = idx.as_ref().map_or(pos.count(), |a| a.count());
            if out.triangles.len() + n_idx / 3 > limits.max_triangles {
                return Err(Error::TooMany {
                    what: "triangles",
                    max: limits.max_triangles,
                });
            }
            let reader = prim.reader(|b| match b.source() {
                Source::Bin => Some(blob),
                Source::Uri(_) => None,
            });
            let positions = reader
                .read_positions()
                .ok_or_else(|| bad(&at, "positions could not be read"))?;
            // Exporters split vertices per face (normals, UVs): equal points are merged so the
            // surface's closure can be checked, as for STL.
            let mut ids = Vec::with_capacity(pos.count());
            for p in positions {
                let [x, y, z] = apply(&m, p);
                ids.push(weld.vertex(&mut out, [x, -z, y], limits)?);
            }
            let n = ids.len() as u32;
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None if idx.is_some() => return Err(bad(&at, "indices could not be read")),
                None => (0..n).collect(),
            };
            if !indices.len().is_multiple_of(3) {
                return Err(bad(&at, "the index count is not a multiple of 3"));
            }
            for t in indices.chunks_exact(3) {
                if let Some(&i) = t.iter().find(|&&i| i >= n) {
                    return Err(bad(
                        &at,
                        format!("vertex index {i} out of range (the primitive has {n} vertices)"),
                    ));
                }
                let [a, b, c] = [0, 1, 2].map(|k| ids[t[k] as usize]);
                if a != b && b != c && a != c {
                    out.triangles.push([a, b, c]);
                }
            }
        }
    }
    Ok(out)
}

/// The accessor is plain (not sparse), of the expected type, inside its view, and its view
/// inside the file's `BIN` chunk: what the `gltf` reader assumes without checking.
fn check_accessor(
    a: &gltf::Accessor,
    blob: &[u8],
    at: &str,
    types: &[DataType],
    dims: Dimensions,
) -> crate::Result<()> {
    if a.sparse().is_some() {
        return Err(bad(at, "sparse accessors are not read"));
    }
    if !types.contains(&a.data_type()) || a.dimensions() != dims {
        return Err(bad(
            at,
            format!(
                "accessor {} is {:?} {:?}, not one of {types:?} {dims:?}",
                a.index(),
                a.data_type(),
                a.dimensions()
            ),
        ));
    }
    if a.count() == 0 {
        return Err(bad(at, format!("accessor {} is empty", a.index())));
    }
    let view = a
        .view()
        .ok_or_else(|| bad(at, format!("accessor {} has no buffer view", a.index())))?;
    if !matches!(view.buffer().source(), Source::Bin) {
        return Err(bad(
            at,
            "its data is outside the file (a URI): export as .glb with embedded buffers",
        ));
    }
    let size = a.size();
    let stride = view.stride().unwrap_or(size);
    let end = (a.count() - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(a.offset()))
        .and_then(|x| x.checked_add(size));
    let view_end = view.offset().checked_add(view.length());
    match (end, view_end) {
        (Some(end), Some(view_end))
            if stride >= size && end <= view.length() && view_end <= blob.len() =>
        {
            Ok(())
        }
        _ => Err(bad(
            at,
            format!(
                "accessor {} reaches past its buffer view or the BIN chunk",
                a.index()
            ),
        )),
    }
}

impl Mesh {
    /// The mesh as binary glTF 2.0 (one node, one triangle primitive, y-up), for fixtures.
    pub fn to_glb(&self) -> Vec<u8> {
        let mut bin = Vec::new();
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for v in &self.vertices {
            // z-up → y-up: (x, y, z) → (x, z, −y).
            let p = [v[0], v[2], -v[1]];
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
                bin.extend_from_slice(&p[k].to_le_bytes());
            }
        }
        let pos_len = bin.len();
        for i in self.triangles.iter().flatten() {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        let idx_len = bin.len() - pos_len;
        let f = |v: [f32; 3]| format!("[{},{},{}]", v[0], v[1], v[2]);
        let mut json = format!(
            concat!(
                r#"{{"asset":{{"version":"2.0","generator":"dexfly-mesh"}},"scene":0,"scenes":[{{"nodes":[0]}}],"#,
                r#""nodes":[{{"mesh":0}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"mode":4}}]}}],"#,
                r#""buffers":[{{"byteLength":{bl}}}],"#,
                r#""bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{pl}}},{{"buffer":0,"byteOffset":{pl},"byteLength":{il}}}],"#,
                r#""accessors":[{{"bufferView":0,"componentType":5126,"count":{nv},"type":"VEC3","min":{lo},"max":{hi}}},"#,
                r#"{{"bufferView":1,"componentType":5125,"count":{ni},"type":"SCALAR"}}]}}"#
            ),
            bl = bin.len(),
            pl = pos_len,
            il = idx_len,
            nv = self.vertices.len(),
            ni = self.triangles.len() * 3,
            lo = f(lo),
            hi = f(hi),
        )
        .into_bytes();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}
