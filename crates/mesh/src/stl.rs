//! STL: binary (80-byte header, a triangle count, 50 bytes per triangle: the size must match)
//! or ASCII (`solid` … `facet` … `vertex x y z` … `endsolid`). STL has no shared vertices:
//! equal coordinates are merged so that the mesh's edges can be checked for closure.

use std::collections::HashMap;

use crate::{Error, Format, Limits, Mesh, Result, push_fan, push_vertex};

pub(crate) fn parse(bytes: &[u8], limits: &Limits) -> Result<Mesh> {
    if is_binary(bytes) {
        binary(bytes, limits)
    } else {
        ascii(bytes, limits)
    }
}

/// Binary when the size matches the count in the header. An ASCII file starts with `solid`,
/// but so do some binary headers, so the size decides.
fn is_binary(bytes: &[u8]) -> bool {
    bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        84 + 50 * n == bytes.len() as u64
    } || !bytes.trim_ascii_start().starts_with(b"solid")
}

/// Merges equal coordinates into one vertex.
#[derive(Default)]
pub(crate) struct Welder {
    seen: HashMap<[u32; 3], u32>,
}

impl Welder {
    pub(crate) fn vertex(&mut self, mesh: &mut Mesh, v: [f32; 3], limits: &Limits) -> Result<u32> {
        // -0.0 and 0.0 are the same point.
        let key = v.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
        if let Some(&i) = self.seen.get(&key) {
            return Ok(i);
        }
        push_vertex(mesh, v, limits)?;
        let i = (mesh.vertices.len() - 1) as u32;
        self.seen.insert(key, i);
        Ok(i)
    }
}

fn binary(bytes: &[u8], limits: &Limits) -> Result<Mesh> {
    if bytes.len() < 84 {
        return Err(malformed(
            "the header",
            "shorter than the 84-byte binary header".into(),
        ));
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    let expected = 84 + 50 * n as u64;
    if expected != bytes.len() as u64 {
        return Err(malformed(
            "the header",
            format!(
                "it counts {n} triangles ({expected} bytes) but the file has {} bytes",
                bytes.len()
            ),
        ));
    }
    if n > limits.max_triangles {
        return Err(Error::TooMany {
            what: "triangles",
            max: limits.max_triangles,
        });
    }
    let mut mesh = Mesh::default();
    let mut weld = Welder {
        seen: HashMap::with_capacity(n),
    };
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    for t in 0..n {
        let rec = &bytes[84 + 50 * t..84 + 50 * (t + 1)];
        let mut tri = [0u32; 3];
        for (k, slot) in tri.iter_mut().enumerate() {
            let o = 12 + 12 * k;
            let v = [f(&rec[o..]), f(&rec[o + 4..]), f(&rec[o + 8..])];
            *slot = weld.vertex(&mut mesh, v, limits)?;
        }
        push_fan(&mut mesh, &tri, limits)?;
    }
    Ok(mesh)
}

fn ascii(bytes: &[u8], limits: &Limits) -> Result<Mesh> {
    let text = std::str::from_utf8(bytes)
        .map_err(|_| malformed("the start", "neither binary STL nor ASCII text".into()))?;
    let mut mesh = Mesh::default();
    let mut weld = Welder {
        seen: HashMap::new(),
    };
    let mut facet: Vec<u32> = Vec::with_capacity(3);
    let mut in_loop = false;
    for (n, raw) in text.lines().enumerate() {
        let at = || format!("line {}", n + 1);
        let mut tok = raw.split_ascii_whitespace();
        match tok.next() {
            None | Some("solid" | "endsolid" | "facet" | "endfacet") => {}
            Some("outer") => {
                if in_loop {
                    return Err(malformed(&at(), "a loop inside a loop".into()));
                }
                in_loop = true;
                facet.clear();
            }
            Some("vertex") => {
                if !in_loop {
                    return Err(malformed(&at(), "a vertex outside `outer loop`".into()));
                }
                let mut c = [0f32; 3];
                for (k, slot) in c.iter_mut().enumerate() {
                    let t = tok.next().ok_or_else(|| {
                        malformed(&at(), format!("a vertex needs 3 coordinates, found {k}"))
                    })?;
                    *slot = t
                        .parse()
                        .map_err(|_| malformed(&at(), format!("{t:?} is not a number")))?;
                }
                facet.push(weld.vertex(&mut mesh, c, limits)?);
            }
            Some("endloop") => {
                if !in_loop || facet.len() < 3 {
                    return Err(malformed(
                        &at(),
                        format!("a facet needs 3 vertices, found {}", facet.len()),
                    ));
                }
                in_loop = false;
                push_fan(&mut mesh, &facet, limits)?;
            }
            Some(k) => {
                let shown: String = k.chars().take(16).collect();
                return Err(malformed(&at(), format!("{shown:?} is not an STL keyword")));
            }
        }
    }
    if in_loop {
        return Err(malformed(
            "the end",
            "the last facet's loop is not closed".into(),
        ));
    }
    Ok(mesh)
}

fn malformed(at: &str, reason: String) -> Error {
    Error::Malformed {
        format: Format::Stl,
        at: at.to_owned(),
        reason,
    }
}
