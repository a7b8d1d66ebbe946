//! Wavefront OBJ: `v` records (the first three numbers; a trailing w or colour is ignored) and
//! `f` records (`i`, `i/t`, `i//n`, `i/t/n`, negative indices relative to the last vertex),
//! polygons fanned into triangles. Texture, normal, group and material records are skipped;
//! a line that is not an OBJ record is refused, so a binary file sent as OBJ fails at once.

use crate::{Error, Format, Limits, Mesh, Result, index, push_fan, push_vertex};

pub(crate) fn parse(bytes: &[u8], limits: &Limits) -> Result<Mesh> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        malformed(line, "not UTF-8 text (is it a binary file?)".into())
    })?;
    let mut mesh = Mesh::default();
    let mut poly = Vec::with_capacity(8);
    for (n, raw) in text.lines().enumerate() {
        let line_no = n + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut tok = line.split_ascii_whitespace();
        let Some(key) = tok.next() else { continue };
        match key {
            "v" => {
                let mut c = [0f32; 3];
                for (k, slot) in c.iter_mut().enumerate() {
                    let t = tok.next().ok_or_else(|| {
                        malformed(line_no, format!("a vertex needs 3 coordinates, found {k}"))
                    })?;
                    *slot = t
                        .parse()
                        .map_err(|_| malformed(line_no, format!("{t:?} is not a number")))?;
                }
                push_vertex(&mut mesh, c, limits)?;
            }
            "f" => {
                poly.clear();
                for t in tok {
                    let i = t.split('/').next().unwrap_or("");
                    let i: i64 = i.parse().map_err(|_| {
                        malformed(line_no, format!("{t:?} is not a vertex reference"))
                    })?;
                    let nv = mesh.vertices.len();
                    let zero_based = match i {
                        0 => {
                            return Err(malformed(
                                line_no,
                                "vertex index 0 (OBJ counts from 1)".into(),
                            ));
                        }
                        i if i > 0 => i - 1,
                        i => nv as i64 + i,
                    };
                    poly.push(index(zero_based, nv, Format::Obj, || {
                        format!("line {line_no}")
                    })?);
                }
                if poly.len() < 3 {
                    return Err(malformed(
                        line_no,
                        format!("a face needs at least 3 vertices, found {}", poly.len()),
                    ));
                }
                push_fan(&mut mesh, &poly, limits)?;
            }
            k if k.bytes().all(|b| b.is_ascii_alphabetic() || b == b'_') => {}
            k => {
                let shown: String = k.chars().take(16).collect();
                return Err(malformed(
                    line_no,
                    format!("{shown:?} is not an OBJ record"),
                ));
            }
        }
    }
    Ok(mesh)
}

fn malformed(line: usize, reason: String) -> Error {
    Error::Malformed {
        format: Format::Obj,
        at: format!("line {line}"),
        reason,
    }
}
