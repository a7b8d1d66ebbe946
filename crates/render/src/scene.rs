//! A scene ready to draw: every piece of geometry of a trajectory's `scene` tessellated once in
//! its own frame, with the index of the frame it moves with. Per step, `Scene::world_triangles`
//! places them with the step's frame poses.

use dexfly_core::{Pose, SceneObject};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::Error;
use crate::mesh::{Tri, tessellate};

/// What a surface is drawn as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Material {
    /// Its own colour.
    Solid,
    /// The environment's table colour and texture.
    Table,
}

#[derive(Debug, Clone)]
struct Part {
    /// Index into the step's frames; `None` for `world`.
    frame: Option<usize>,
    local: Isometry3<f32>,
    tris: Vec<Tri>,
    /// Linear RGB.
    color: [f32; 3],
    material: Material,
}

/// One triangle placed in the world.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WorldTri {
    pub v: [Point3<f32>; 3],
    /// Unit outward normal.
    pub n: Vector3<f32>,
    pub color: [f32; 3],
    pub material: Material,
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
                Ok(Part {
                    frame,
                    local: o.local.to_isometry(),
                    tris: tessellate(&o.shape),
                    color: [0, 1, 2].map(|k| srgb_to_linear(o.color[k].clamp(0.0, 1.0))),
                    material: if o.name == "table" {
                        Material::Table
                    } else {
                        Material::Solid
                    },
                })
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
        self.parts.iter().map(|p| p.tris.len()).sum()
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

    /// Every triangle placed with `frames` (one pose per frame name).
    pub(crate) fn world_triangles(&self, frames: &[Pose]) -> Result<Vec<WorldTri>, Error> {
        let needs_frames = self.parts.iter().any(|p| p.frame.is_some());
        if needs_frames && frames.len() != self.frame_names.len() {
            return Err(Error::MissingFrames {
                expected: self.frame_names.len(),
                found: frames.len(),
            });
        }
        let poses: Vec<Isometry3<f32>> = frames.iter().map(Pose::to_isometry).collect();
        let mut out = Vec::with_capacity(self.triangles());
        for p in &self.parts {
            let iso = p.frame.map_or(p.local, |i| poses[i] * p.local);
            for t in &p.tris {
                let v = t.map(|q| iso * q);
                let n = (v[1] - v[0]).cross(&(v[2] - v[0]));
                let len = n.norm();
                if len > 0.0 && len.is_finite() {
                    out.push(WorldTri {
                        v,
                        n: n / len,
                        color: p.color,
                        material: p.material,
                    });
                }
            }
        }
        Ok(out)
    }
}
