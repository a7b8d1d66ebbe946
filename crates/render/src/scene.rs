//! A scene ready to draw: every piece of geometry of a trajectory's `scene` tessellated once in
//! its own frame (distinct corners, indexed triangles, normals and a bounding sphere), with the
//! index of the frame it moves with. Per step, `Scene::placed` gives each part's world pose.

use std::collections::HashMap;

use dexfly_core::{Pose, SceneObject};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::Error;
use crate::mesh::{Tri, tessellate};

/// What a surface is drawn as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Material {
    /// Its own colour.
    Solid,
    /// The environment's table colour and texture.
    Table,
}

/// One shape, tessellated in its own frame: shared corners and indexed triangles. Public
/// read-only (through [`Scene::placed`]) so that another engine can draw the very same
/// triangles (the wgpu study, `wgpu-study/`).
#[derive(Debug, Clone)]
pub struct Part {
    /// Index into the step's frames; `None` for `world`.
    pub frame: Option<usize>,
    pub local: Isometry3<f32>,
    /// Distinct corners, in the shape's frame.
    pub verts: Vec<Point3<f32>>,
    /// Triangles with an area (corner indices), outward-wound.
    pub tris: Vec<[u32; 3]>,
    /// Unit outward normal of each of `tris`, in the shape's frame.
    pub normals: Vec<Vector3<f32>>,
    /// A sphere around every corner (centre in the shape's frame, radius).
    pub centre: Point3<f32>,
    pub radius: f32,
    /// Triangles the tessellation made (degenerate ones included).
    pub tessellated: usize,
    /// Linear RGB.
    pub color: [f32; 3],
    pub material: Material,
}

impl Part {
    fn new(
        frame: Option<usize>,
        local: Isometry3<f32>,
        tris: &[Tri],
        color: [f32; 3],
        material: Material,
    ) -> Part {
        let mut index: HashMap<[u32; 3], u32> = HashMap::new();
        let mut verts = Vec::new();
        let mut id = |p: &Point3<f32>| {
            *index
                .entry([p.x, p.y, p.z].map(f32::to_bits))
                .or_insert_with(|| {
                    verts.push(*p);
                    (verts.len() - 1) as u32
                })
        };
        let mut out = Vec::with_capacity(tris.len());
        let mut normals = Vec::with_capacity(tris.len());
        for t in tris {
            let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
            let len = n.norm();
            if len > 0.0 && len.is_finite() {
                out.push([id(&t[0]), id(&t[1]), id(&t[2])]);
                normals.push(n / len);
            }
        }
        let (lo, hi) = verts.iter().fold(
            (
                Point3::from([f32::INFINITY; 3]),
                Point3::from([f32::NEG_INFINITY; 3]),
            ),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        let centre = if verts.is_empty() {
            Point3::origin()
        } else {
            nalgebra::center(&lo, &hi)
        };
        let radius = verts
            .iter()
            .map(|p| (p - centre).norm())
            .fold(0.0, f32::max);
        Part {
            frame,
            local,
            verts,
            tris: out,
            normals,
            centre,
            radius,
            tessellated: tris.len(),
            color,
            material,
        }
    }
}

/// A trajectory's geometry, tessellated.
#[derive(Debug, Clone)]
pub struct Scene {
    parts: Vec<Part>,
    frame_names: Vec<String>,
}

/// sRGB component (0..1) → linear.
pub(crate) fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl Scene {
    /// The geometry of `objects`, each on one of `frame_names` or on `world`. The piece named
    /// `table` takes the environment's table look.
    pub fn new(objects: &[SceneObject], frame_names: &[String]) -> Result<Scene, Error> {
        let parts = objects
            .iter()
            .map(|o| {
                let frame = if o.frame == "world" {
                    None
                } else {
                    let i = frame_names
                        .iter()
                        .position(|n| *n == o.frame)
                        .ok_or_else(|| Error::UnknownFrame {
                            shape: o.name.clone(),
                            frame: o.frame.clone(),
                        })?;
                    Some(i)
                };
                Ok(Part::new(
                    frame,
                    o.local.to_isometry(),
                    &tessellate(&o.shape),
                    [0, 1, 2].map(|k| srgb_to_linear(o.color[k].clamp(0.0, 1.0))),
                    if o.name == "table" {
                        Material::Table
                    } else {
                        Material::Solid
                    },
                ))
            })
            .collect::<Result<Vec<_>, Error>>()?;
        Ok(Scene {
            parts,
            frame_names: frame_names.to_vec(),
        })
    }

    pub fn frame_names(&self) -> &[String] {
        &self.frame_names
    }

    /// Triangles in the scene.
    pub fn triangles(&self) -> usize {
        self.parts.iter().map(|p| p.tessellated).sum()
    }

    /// The world pose of frame `name` at a step (`world` is the identity).
    pub fn frame_pose(&self, name: &str, frames: &[Pose]) -> Result<Pose, Error> {
        if name == "world" {
            return Ok(Pose::IDENTITY);
        }
        let i = self
            .frame_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| Error::UnknownFrame {
                shape: "camera".into(),
                frame: name.to_owned(),
            })?;
        frames.get(i).copied().ok_or(Error::MissingFrames {
            expected: self.frame_names.len(),
            found: frames.len(),
        })
    }

    /// The parts, each with its pose in the world given `frames` (one pose per frame name).
    pub fn placed(
        &self,
        frames: &[Pose],
    ) -> Result<impl Iterator<Item = (&Part, Isometry3<f32>)>, Error> {
        let needs_frames = self.parts.iter().any(|p| p.frame.is_some());
        if needs_frames && frames.len() != self.frame_names.len() {
            return Err(Error::MissingFrames {
                expected: self.frame_names.len(),
                found: frames.len(),
            });
        }
        Ok(self.parts.iter().map(move |p| {
            let iso = p
                .frame
                .map_or(p.local, |i| frames[i].to_isometry() * p.local);
            (p, iso)
        }))
    }
}
