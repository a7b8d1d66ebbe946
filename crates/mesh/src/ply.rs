//! PLY: an ASCII header naming elements and their properties, then the data in ASCII or
//! binary (either byte order). The `vertex` element's `x y z` and the `face` element's
//! `vertex_indices` (or `vertex_index`) list are read; every other element and property is
//! skipped by its declared type. Counts are checked against the caps before anything is read.

use crate::{Error, Format, Limits, Mesh, Result, index, push_fan, push_vertex};

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Debug)]
enum Prop {
    Scalar(String, Scalar),
    List(String, Scalar, Scalar),
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Le,
    Be,
}

/// The data after the header, read one value at a time.
struct Data<'a> {
    enc: Encoding,
    bytes: &'a [u8],
    pos: usize,
}

impl Data<'_> {
    fn value(&mut self, kind: Scalar) -> Result<f64> {
        match self.enc {
            Encoding::Ascii => {
                while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
                    self.pos += 1;
                }
                let start = self.pos;
                while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
                    self.pos += 1;
                }
                if start == self.pos {
                    return Err(malformed(
                        format!("byte {start}"),
                        "the data ends early".into(),
                    ));
                }
                let tok = std::str::from_utf8(&self.bytes[start..self.pos]).unwrap_or("?");
                tok.parse::<f64>().map_err(|_| {
                    malformed(format!("byte {start}"), format!("{tok:?} is not a number"))
                })
            }
            Encoding::Le | Encoding::Be => {
                let n = kind.size();
                let Some(b) = self.bytes.get(self.pos..self.pos + n) else {
                    return Err(malformed(
                        format!("byte {}", self.pos),
                        "the data ends early".into(),
                    ));
                };
                self.pos += n;
                let mut a = [0u8; 8];
                a[..n].copy_from_slice(b);
                if self.enc == Encoding::Be {
                    a[..n].reverse();
                }
                Ok(match kind {
                    Scalar::I8 => f64::from(a[0] as i8),
                    Scalar::U8 => f64::from(a[0]),
                    Scalar::I16 => f64::from(i16::from_le_bytes([a[0], a[1]])),
                    Scalar::U16 => f64::from(u16::from_le_bytes([a[0], a[1]])),
                    Scalar::I32 => f64::from(i32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                    Scalar::U32 => f64::from(u32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                    Scalar::F32 => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                    Scalar::F64 => f64::from_le_bytes(a),
                })
            }
        }
    }
}

const MAX_HEADER_BYTES: usize = 64 * 1024;

pub(crate) fn parse(bytes: &[u8], limits: &Limits) -> Result<Mesh> {
    let end =
        find(&bytes[..bytes.len().min(MAX_HEADER_BYTES)], b"end_header").ok_or_else(|| {
            malformed(
                "the header".into(),
                "no `end_header` in the first 64 KiB".into(),
            )
        })?;
    let header = std::str::from_utf8(&bytes[..end])
        .map_err(|_| malformed("the header".into(), "the header is not text".into()))?;
    // The data starts after the end_header line's newline.
    let mut data_start = end + b"end_header".len();
    while data_start < bytes.len() && bytes[data_start] != b'\n' {
        data_start += 1;
    }
    data_start = (data_start + 1).min(bytes.len());

    let mut lines = header.lines().map(str::trim);
    if lines.next() != Some("ply") {
        return Err(malformed(
            "line 1".into(),
            "a PLY file starts with `ply`".into(),
        ));
    }
    let mut enc = None;
    let mut elements: Vec<Element> = Vec::new();
    for (n, line) in lines.enumerate() {
        let at = || format!("header line {}", n + 2);
        let tok: Vec<&str> = line.split_ascii_whitespace().collect();
        match tok.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _version] => {
                enc = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Le,
                    "binary_big_endian" => Encoding::Be,
                    other => return Err(malformed(at(), format!("unknown format {other:?}"))),
                });
            }
            ["element", name, count] => {
                let count: usize = count
                    .parse()
                    .map_err(|_| malformed(at(), format!("{count:?} is not an element count")))?;
                elements.push(Element {
                    name: (*name).to_owned(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", c, i, name] => {
                let (Some(c), Some(i)) = (Scalar::parse(c), Scalar::parse(i)) else {
                    return Err(malformed(at(), format!("unknown list types in {line:?}")));
                };
                let el = elements
                    .last_mut()
                    .ok_or_else(|| malformed(at(), "a property before any element".into()))?;
                el.props.push(Prop::List((*name).to_owned(), c, i));
            }
            ["property", t, name] => {
                let t = Scalar::parse(t)
                    .ok_or_else(|| malformed(at(), format!("unknown type {t:?}")))?;
                let el = elements
                    .last_mut()
                    .ok_or_else(|| malformed(at(), "a property before any element".into()))?;
                el.props.push(Prop::Scalar((*name).to_owned(), t));
            }
            _ => {
                return Err(malformed(
                    at(),
                    format!("{line:?} is not a PLY header line"),
                ));
            }
        }
    }
    let enc = enc.ok_or_else(|| malformed("the header".into(), "no `format` line".into()))?;
    let remaining = bytes.len() - data_start;
    for el in &elements {
        match el.name.as_str() {
            "vertex" if el.count > limits.max_vertices => {
                return Err(Error::TooMany {
                    what: "vertices",
                    max: limits.max_vertices,
                });
            }
            "face" if el.count > limits.max_triangles => {
                return Err(Error::TooMany {
                    what: "triangles",
                    max: limits.max_triangles,
                });
            }
            // Every row takes at least one byte (two in ASCII): a count past the data is a lie.
            _ if el.count > remaining => {
                return Err(malformed(
                    "the header".into(),
                    format!(
                        "{} {} elements cannot fit in {remaining} bytes",
                        el.count, el.name
                    ),
                ));
            }
            _ => {}
        }
    }

    let mut data = Data {
        enc,
        bytes: &bytes[data_start..],
        pos: 0,
    };
    let mut mesh = Mesh::default();
    let mut poly: Vec<u32> = Vec::with_capacity(8);
    for el in &elements {
        let xyz: Vec<Option<usize>> = el
            .props
            .iter()
            .map(|p| match p {
                Prop::Scalar(n, _) => ["x", "y", "z"].iter().position(|a| a == n),
                Prop::List(..) => None,
            })
            .collect();
        if el.name == "vertex" && (0..3).any(|k| !xyz.contains(&Some(k))) {
            return Err(malformed(
                "the header".into(),
                "the vertex element lacks x, y or z".into(),
            ));
        }
        for row in 0..el.count {
            let mut v = [0f32; 3];
            for (p, slot) in el.props.iter().zip(&xyz) {
                match p {
                    Prop::Scalar(_, t) => {
                        let x = data.value(*t)?;
                        if let (true, Some(k)) = (el.name == "vertex", slot) {
                            v[*k] = x as f32;
                        }
                    }
                    Prop::List(name, c, i) => {
                        let len = data.value(*c)?;
                        if !(0.0..=1024.0).contains(&len) || len.fract() != 0.0 {
                            return Err(malformed(
                                format!("{} {row}", el.name),
                                format!("list length {len}"),
                            ));
                        }
                        let is_face = el.name == "face"
                            && (name == "vertex_indices" || name == "vertex_index");
                        poly.clear();
                        for _ in 0..len as usize {
                            let x = data.value(*i)?;
                            if is_face {
                                let nv = mesh.vertices.len();
                                poly.push(index(x as i64, nv, Format::Ply, || {
                                    format!("face {row}")
                                })?);
                            }
                        }
                        if is_face {
                            if poly.len() < 3 {
                                return Err(malformed(
                                    format!("face {row}"),
                                    format!(
                                        "a face needs at least 3 vertices, found {}",
                                        poly.len()
                                    ),
                                ));
                            }
                            push_fan(&mut mesh, &poly, limits)?;
                        }
                    }
                }
            }
            if el.name == "vertex" {
                push_vertex(&mut mesh, v, limits)?;
            }
        }
    }
    Ok(mesh)
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn malformed(at: String, reason: String) -> Error {
    Error::Malformed {
        format: Format::Ply,
        at,
        reason,
    }
}
