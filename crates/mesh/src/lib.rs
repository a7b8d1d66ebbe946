//! Triangle meshes of user objects (issue 25): one reader per format (`obj`, `stl`, `ply`)
//! behind [`Format`], bounded while they read (the server parses uploads at the edge with
//! them), then [`load`] scales to metres and checks what the simulator needs: finite
//! coordinates, a real volume, and a size the robot's hand and workspace fit. Convex
//! decomposition and the physics checks come after, in a worker (`dexfly_sim::custom`).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

mod decimate;
pub mod fixtures;
mod glb;
mod obj;
mod ply;
mod stl;
mod validate;

pub use decimate::Decimation;
pub use validate::{MeshReport, check};

/// A triangle mesh: vertices (in the file's units until [`Mesh::scaled`]) and triangles as
/// indices into them, counter-clockwise seen from outside where the file says so.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Mesh {
    pub vertices: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// Every vertex multiplied by `k`.
    pub fn scaled(mut self, k: f32) -> Mesh {
        for v in &mut self.vertices {
            for c in v.iter_mut() {
                *c *= k;
            }
        }
        self
    }

    /// Axis-aligned bounds (min, max); `None` for a mesh without vertices.
    pub fn aabb(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.vertices.first()?;
        let (mut lo, mut hi) = (first, first);
        for v in &self.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        Some((lo, hi))
    }

    /// Enclosed volume by the divergence theorem (positive for outward-facing triangles; only
    /// meaningful for a closed mesh).
    pub fn signed_volume(&self) -> f64 {
        let p = |i: u32| self.vertices[i as usize].map(f64::from);
        self.triangles
            .iter()
            .map(|t| {
                let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum()
    }

    /// Total triangle area.
    pub fn area(&self) -> f64 {
        self.triangles.iter().map(|&t| self.triangle_area(t)).sum()
    }

    /// One triangle's area.
    pub fn triangle_area(&self, t: [u32; 3]) -> f64 {
        let p = |i: u32| self.vertices[i as usize].map(f64::from);
        let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
        let (u, v) = (sub(b, a), sub(c, a));
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
    }

    /// Wavefront OBJ text of the mesh (`v` and `f` lines), for fixtures and downloads.
    pub fn to_obj(&self) -> String {
        let mut s = String::with_capacity(32 * (self.vertices.len() + self.triangles.len()));
        for v in &self.vertices {
            s.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
        }
        for t in &self.triangles {
            s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        s
    }

    /// Binary STL of the mesh (facet normals from the winding).
    pub fn to_stl(&self) -> Vec<u8> {
        let mut out = vec![0u8; 80];
        out.extend_from_slice(&(self.triangles.len() as u32).to_le_bytes());
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            let (u, v) = (sub32(b, a), sub32(c, a));
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
                .sqrt()
                .max(f32::MIN_POSITIVE);
            for x in n.map(|x| x / len).iter().chain(&a).chain(&b).chain(&c) {
                out.extend_from_slice(&x.to_le_bytes());
            }
            out.extend_from_slice(&[0, 0]);
        }
        out
    }

    /// ASCII PLY of the mesh.
    pub fn to_ply(&self) -> String {
        let mut s = format!(
            "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
            self.vertices.len(),
            self.triangles.len()
        );
        for v in &self.vertices {
            s.push_str(&format!("{} {} {}\n", v[0], v[1], v[2]));
        }
        for t in &self.triangles {
            s.push_str(&format!("3 {} {} {}\n", t[0], t[1], t[2]));
        }
        s
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn sub32(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The mesh file formats read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// Wavefront OBJ (`v` and `f` records; polygons are fanned into triangles).
    Obj,
    /// STL, binary or ASCII.
    Stl,
    /// PLY, ASCII or binary (either byte order).
    Ply,
    /// Binary glTF 2.0, buffers inside the file.
    Glb,
}

impl Format {
    pub const ALL: [Format; 4] = [Format::Obj, Format::Stl, Format::Ply, Format::Glb];

    pub fn as_str(self) -> &'static str {
        match self {
            Format::Obj => "obj",
            Format::Stl => "stl",
            Format::Ply => "ply",
            Format::Glb => "glb",
        }
    }

    /// The file extension's format (`mug.OBJ` → OBJ).
    pub fn from_file_name(name: &str) -> Option<Format> {
        let ext = name.rsplit_once('.')?.1;
        ext.parse().ok()
    }

    /// The format a media type names: `model/obj`, `model/stl` (and `model/x.stl-binary`,
    /// `application/sla`), `model/ply` (and `application/ply`, `model/x-ply`), `model/gltf-binary`.
    pub fn from_media_type(media: &str) -> Option<Format> {
        let m = media.split(';').next()?.trim().to_ascii_lowercase();
        match m.as_str() {
            "model/obj" | "text/x-obj" | "application/x-tgif" => Some(Format::Obj),
            "model/stl" | "model/x.stl-binary" | "model/x.stl-ascii" | "application/sla" => {
                Some(Format::Stl)
            }
            "model/ply" | "application/ply" | "model/x-ply" | "text/x-ply" => Some(Format::Ply),
            "model/gltf-binary" => Some(Format::Glb),
            _ => None,
        }
    }

    /// Reads `bytes` in this format, refusing past `limits` while reading.
    pub fn parse(self, bytes: &[u8], limits: &Limits) -> Result<Mesh> {
        if bytes.is_empty() {
            return Err(Error::Empty);
        }
        if bytes.len() as u64 > limits.max_bytes {
            return Err(Error::TooManyBytes {
                bytes: bytes.len() as u64,
                max: limits.max_bytes,
            });
        }
        let mesh = match self {
            Format::Obj => obj::parse(bytes, limits)?,
            Format::Stl => stl::parse(bytes, limits)?,
            Format::Ply => ply::parse(bytes, limits)?,
            Format::Glb => glb::parse(bytes, limits)?,
        };
        if mesh.triangles.is_empty() {
            return Err(Error::Empty);
        }
        Ok(mesh)
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Format {
    type Err = Error;
    fn from_str(s: &str) -> Result<Format> {
        match s.to_ascii_lowercase().as_str() {
            "obj" => Ok(Format::Obj),
            "stl" => Ok(Format::Stl),
            "ply" => Ok(Format::Ply),
            "glb" => Ok(Format::Glb),
            _ => Err(Error::UnknownFormat(s.to_owned())),
        }
    }
}

/// The length unit a file's coordinates are in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Units {
    #[default]
    M,
    Cm,
    Mm,
    In,
}

impl Units {
    pub const ALL: [Units; 4] = [Units::M, Units::Cm, Units::Mm, Units::In];

    pub fn as_str(self) -> &'static str {
        match self {
            Units::M => "m",
            Units::Cm => "cm",
            Units::Mm => "mm",
            Units::In => "in",
        }
    }

    /// Metres per unit.
    pub fn metres(self) -> f32 {
        match self {
            Units::M => 1.0,
            Units::Cm => 0.01,
            Units::Mm => 0.001,
            Units::In => 0.0254,
        }
    }
}

impl fmt::Display for Units {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Units {
    type Err = Error;
    fn from_str(s: &str) -> Result<Units> {
        Units::ALL
            .into_iter()
            .find(|u| u.as_str().eq_ignore_ascii_case(s))
            .ok_or_else(|| Error::UnknownUnits(s.to_owned()))
    }
}

/// Caps an upload must stay under, and the object sizes the robot can handle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    pub max_bytes: u64,
    pub max_vertices: usize,
    pub max_triangles: usize,
    /// The largest extent must be at least this (m): smaller objects slip between the fingers.
    pub min_size_m: f32,
    /// ... and at most this (m): the hand spans ≈ 0.2 m, the table's reachable area ≈ 0.6 m.
    pub max_size_m: f32,
    /// Every extent at least this (m): thinner is a sheet the table contact cannot hold.
    pub min_thickness_m: f32,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_bytes: 64 * 1024 * 1024,
            max_vertices: 200_000,
            max_triangles: 200_000,
            min_size_m: 0.02,
            max_size_m: 0.30,
            min_thickness_m: 0.003,
        }
    }
}

/// Parses `bytes` as `format` in `units`, scales to metres and checks it ([`check`]).
pub fn load(
    bytes: &[u8],
    format: Format,
    units: Units,
    limits: &Limits,
) -> Result<(Mesh, MeshReport)> {
    let mesh = format.parse(bytes, limits)?.scaled(units.metres());
    let report = check(&mesh, format, units, limits)?;
    Ok((mesh, report))
}

/// Why a mesh was refused. The messages name the problem in the user's terms (line numbers,
/// sizes in the units of the check).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    #[error("unknown mesh format {0:?} (obj, stl, ply or glb)")]
    UnknownFormat(String),
    #[error("unknown units {0:?} (m, cm, mm or in)")]
    UnknownUnits(String),
    #[error("the file holds no triangles")]
    Empty,
    #[error("the file is {bytes} bytes, more than the {max} allowed")]
    TooManyBytes { bytes: u64, max: u64 },
    #[error("more than {max} {what} (the cap for an object mesh)")]
    TooMany { what: &'static str, max: usize },
    #[error("malformed {format} at {at}: {reason}")]
    Malformed {
        format: Format,
        /// "line 12", "byte 84", "the header".
        at: String,
        reason: String,
    },
    #[error("a coordinate is not finite (vertex {vertex})")]
    NonFinite { vertex: usize },
    #[error(
        "the object is {size_m:.3} m across ({what}); objects must be {min_m}–{max_m} m across (check the units)"
    )]
    OutOfScale {
        size_m: f32,
        min_m: f32,
        max_m: f32,
        what: &'static str,
    },
    #[error("the mesh encloses no volume: {0}")]
    ZeroVolume(String),
}

impl Error {
    /// A stable snake_case name of the refusal, for API error codes.
    pub fn kind(&self) -> &'static str {
        match self {
            Error::UnknownFormat(_) => "unknown_format",
            Error::UnknownUnits(_) => "unknown_units",
            Error::Empty => "empty",
            Error::TooManyBytes { .. } | Error::TooMany { .. } => "too_large",
            Error::Malformed { .. } => "malformed",
            Error::NonFinite { .. } => "non_finite",
            Error::OutOfScale { .. } => "out_of_scale",
            Error::ZeroVolume(_) => "zero_volume",
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Shared by the readers: a vertex index checked against the vertices read so far.
fn index(i: i64, n: usize, format: Format, at: impl Fn() -> String) -> Result<u32> {
    if i < 0 || i as u64 >= n as u64 {
        return Err(Error::Malformed {
            format,
            at: at(),
            reason: format!("vertex index {i} out of range (the file has {n} vertices so far)"),
        });
    }
    Ok(i as u32)
}

/// Shared by the readers: pushes the triangles of a convex polygon (a fan), refusing past the cap.
fn push_fan(mesh: &mut Mesh, poly: &[u32], limits: &Limits) -> Result<()> {
    for k in 1..poly.len().saturating_sub(1) {
        if mesh.triangles.len() >= limits.max_triangles {
            return Err(Error::TooMany {
                what: "triangles",
                max: limits.max_triangles,
            });
        }
        mesh.triangles.push([poly[0], poly[k], poly[k + 1]]);
    }
    Ok(())
}

/// Shared by the readers: pushes a vertex, refusing past the cap and non-finite coordinates.
fn push_vertex(mesh: &mut Mesh, v: [f32; 3], limits: &Limits) -> Result<()> {
    if mesh.vertices.len() >= limits.max_vertices {
        return Err(Error::TooMany {
            what: "vertices",
            max: limits.max_vertices,
        });
    }
    if !v.iter().all(|c| c.is_finite()) {
        return Err(Error::NonFinite {
            vertex: mesh.vertices.len(),
        });
    }
    mesh.vertices.push(v);
    Ok(())
}
