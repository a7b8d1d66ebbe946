//! The 3D replay view: Foxglove well-known messages built from a trajectory, so Foxglove or
//! Lichtblick show the robot links and objects moving. Write-only: the reader ignores these
//! channels, the step channel is the source of truth.

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, KeyValuePair, Point3,
    Pose as FoxPose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp,
    TriangleListPrimitive, Vector3,
};

use dexfly_core::{Pose, SceneObject, Shape, TrajectoryMeta};

use crate::WORLD_FRAME;

pub(crate) fn timestamp(log_time_ns: u64) -> Timestamp {
    // u32 seconds covers 136 years; step times are capped far below that.
    Timestamp::new(
        (log_time_ns / 1_000_000_000) as u32,
        (log_time_ns % 1_000_000_000) as u32,
    )
}

fn vec3(v: [f32; 3]) -> Vector3 {
    Vector3 {
        x: v[0].into(),
        y: v[1].into(),
        z: v[2].into(),
    }
}

fn fox_pose(p: &Pose) -> FoxPose {
    let [x, y, z, w] = p.quat.map(f64::from);
    FoxPose {
        position: Some(vec3(p.pos)),
        orientation: Some(Quaternion { x, y, z, w }),
    }
}

fn color(c: [f32; 4]) -> Color {
    Color {
        r: c[0].into(),
        g: c[1].into(),
        b: c[2].into(),
        a: c[3].into(),
    }
}

/// One transform per named frame, each relative to `world`.
pub(crate) fn frame_transforms(
    names: &[String],
    poses: &[Pose],
    log_time_ns: u64,
) -> FrameTransforms {
    let ts = timestamp(log_time_ns);
    FrameTransforms {
        transforms: names
            .iter()
            .zip(poses)
            .map(|(name, p)| {
                let [x, y, z, w] = p.quat.map(f64::from);
                FrameTransform {
                    timestamp: Some(ts),
                    parent_frame_id: WORLD_FRAME.to_owned(),
                    child_frame_id: name.clone(),
                    translation: Some(vec3(p.pos)),
                    rotation: Some(Quaternion { x, y, z, w }),
                }
            })
            .collect(),
    }
}

fn entity(o: &SceneObject, ts: Timestamp) -> SceneEntity {
    let mut e = SceneEntity {
        timestamp: Some(ts),
        frame_id: o.frame.clone(),
        id: o.name.clone(),
        // No lifetime: the entity stays until replaced; frame-locked so it follows its frame as
        // /tf moves it.
        lifetime: None,
        frame_locked: true,
        metadata: vec![KeyValuePair {
            key: "shape".into(),
            value: shape_name(&o.shape).into(),
        }],
        ..Default::default()
    };
    let c = Some(color(o.color));
    match &o.shape {
        Shape::Cuboid { half_extents } => e.cubes.push(CubePrimitive {
            pose: Some(fox_pose(&o.local)),
            size: Some(vec3(half_extents.map(|h| 2.0 * h))),
            color: c,
        }),
        Shape::Sphere { radius } => e.spheres.push(sphere(&o.local, *radius, c)),
        Shape::Cylinder {
            radius,
            half_height,
        } => e.cylinders.push(CylinderPrimitive {
            pose: Some(fox_pose(&o.local)),
            size: Some(vec3([2.0 * radius, 2.0 * radius, 2.0 * half_height])),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: c,
        }),
        Shape::Capsule {
            radius,
            half_height,
        } => {
            // Foxglove has no capsule: a cylinder with a sphere on each end.
            e.cylinders.push(CylinderPrimitive {
                pose: Some(fox_pose(&o.local)),
                size: Some(vec3([2.0 * radius, 2.0 * radius, 2.0 * half_height])),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: c,
            });
            for z in [-half_height, *half_height] {
                let end = o.local.compose(&Pose::from_pos([0.0, 0.0, z]));
                e.spheres.push(sphere(&end, *radius, c));
            }
        }
        Shape::ConvexHull { points } => match dexfly_core::hull::triangulate(points) {
            Some(tris) => e.triangles.push(triangle_list(&o.local, points, &tris, c)),
            None => e.cubes.push(bounding_box(&o.local, points, c)),
        },
        Shape::Mesh {
            vertices,
            triangles,
        } => e
            .triangles
            .push(triangle_list(&o.local, vertices, triangles, c)),
    }
    e
}

/// Indexed triangles as Foxglove's triangle list.
fn triangle_list(
    local: &Pose,
    points: &[[f32; 3]],
    triangles: &[[u32; 3]],
    color: Option<Color>,
) -> TriangleListPrimitive {
    TriangleListPrimitive {
        pose: Some(fox_pose(local)),
        points: points
            .iter()
            .map(|p| Point3 {
                x: p[0].into(),
                y: p[1].into(),
                z: p[2].into(),
            })
            .collect(),
        color,
        colors: Vec::new(),
        indices: triangles.iter().flatten().copied().collect(),
    }
}

fn sphere(pose: &Pose, radius: f32, color: Option<Color>) -> SpherePrimitive {
    SpherePrimitive {
        pose: Some(fox_pose(pose)),
        size: Some(vec3([2.0 * radius; 3])),
        color,
    }
}

/// A flat or degenerate hull still gets drawn: its axis-aligned box, at least 1 mm thick.
fn bounding_box(local: &Pose, points: &[[f32; 3]], color: Option<Color>) -> CubePrimitive {
    let mut lo = [f32::MAX; 3];
    let mut hi = [f32::MIN; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let size = [0, 1, 2].map(|k| (hi[k] - lo[k]).max(1e-3));
    CubePrimitive {
        pose: Some(fox_pose(&local.compose(&Pose::from_pos(centre)))),
        size: Some(vec3(size)),
        color,
    }
}

fn shape_name(s: &Shape) -> &'static str {
    match s {
        Shape::Cuboid { .. } => "cuboid",
        Shape::Sphere { .. } => "sphere",
        Shape::Cylinder { .. } => "cylinder",
        Shape::Capsule { .. } => "capsule",
        Shape::ConvexHull { .. } => "convex_hull",
        Shape::Mesh { .. } => "mesh",
    }
}

/// Every scene object of the trajectory as one update, published once at the first step.
pub(crate) fn scene_update(meta: &TrajectoryMeta, log_time_ns: u64) -> SceneUpdate {
    let ts = timestamp(log_time_ns);
    SceneUpdate {
        deletions: Vec::new(),
        entities: meta.scene.iter().map(|o| entity(o, ts)).collect(),
    }
}
