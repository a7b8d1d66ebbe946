//! Catalog entries made physical: rapier bodies and colliders for objects and the table, where
//! an object rests, and the shapes the 3D view draws. Collision groups for the whole world are
//! defined here so the robot code filters contacts the same way.

use dexfly_core::{Pose, Shape};
use rapier3d::dynamics::{RigidBodyBuilder, RigidBodyHandle, RigidBodySet};
use rapier3d::geometry::{
    ColliderBuilder, ColliderHandle, ColliderSet, Group, InteractionGroups, InteractionTestMode,
    SharedShape,
};
use rapier3d::math::{Pose as RPose, Rotation, Vector};

use crate::catalog::{Container, EnvironmentSpec, Geometry, ObjectSpec};
use crate::{Error, Result};

/// Membership of the table top.
pub const GROUP_TABLE: Group = Group::GROUP_1;
/// Membership of catalog objects (and pour's balls).
pub const GROUP_OBJECT: Group = Group::GROUP_2;
/// Membership of robot links; the robot code decides which robot parts touch each other.
pub const GROUP_ROBOT: Group = Group::GROUP_3;

/// Centre of the table top in the world xy plane (m); the robot base is at the origin facing +x.
pub const TABLE_CENTER_XY: [f32; 2] = [0.5, 0.0];
/// Table top size along world x, y and its thickness (m).
pub const TABLE_SIZE_M: [f32; 3] = [1.2, 1.6, 0.05];

/// Objects touch everything: the table, each other, the robot.
pub fn object_groups() -> InteractionGroups {
    InteractionGroups::new(GROUP_OBJECT, Group::ALL, InteractionTestMode::And)
}

pub fn table_groups() -> InteractionGroups {
    InteractionGroups::new(GROUP_TABLE, Group::ALL, InteractionTestMode::And)
}

/// Handles of one spawned object. Every object, containers included, has one collider today;
/// the list leaves room for multi-collider objects without an API change.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObjectHandles {
    pub body: RigidBodyHandle,
    pub colliders: Vec<ColliderHandle>,
}

/// A file pose as a rapier pose.
pub fn to_rapier_pose(p: &Pose) -> RPose {
    let [x, y, z, w] = p.quat;
    RPose::from_parts(
        Vector::new(p.pos[0], p.pos[1], p.pos[2]),
        Rotation::from_xyzw(x, y, z, w).normalize(),
    )
}

/// A rapier pose as a file pose.
pub fn from_rapier_pose(p: &RPose) -> Pose {
    let (t, q) = (p.translation, p.rotation);
    Pose {
        pos: [t.x, t.y, t.z],
        quat: [q.x, q.y, q.z, q.w],
    }
}

/// rapier's cylinders run along y; ours (and `dexfly_core::Shape`'s) along z.
fn y_to_z() -> Rotation {
    Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)
}

/// The parts of a container in the body frame: wall boxes, then the bottom disc.
fn container_parts(c: &Container) -> Vec<(Pose, Shape)> {
    let half_len = c.wall_half_length();
    let mid = c.radius - 0.5 * c.wall;
    let mut parts: Vec<(Pose, Shape)> = (0..c.segments)
        .map(|i| {
            let a = c.wall_angle(i);
            let (s, co) = (0.5 * a).sin_cos();
            let local = Pose {
                pos: [mid * a.cos(), mid * a.sin(), 0.5 * c.height],
                quat: [0.0, 0.0, s, co],
            };
            (
                local,
                Shape::Cuboid {
                    half_extents: [0.5 * c.wall, half_len, 0.5 * c.height],
                },
            )
        })
        .collect();
    // The disc reaches into the walls so a ball cannot slip between bottom and wall.
    parts.push((
        Pose::from_pos([0.0, 0.0, 0.5 * c.wall]),
        Shape::Cylinder {
            radius: c.radius - 0.5 * c.wall,
            half_height: 0.5 * c.wall,
        },
    ));
    parts
}

fn primitive(shape: &Shape) -> Result<(RPose, SharedShape)> {
    Ok(match shape {
        Shape::Cuboid { half_extents: h } => {
            (RPose::IDENTITY, SharedShape::cuboid(h[0], h[1], h[2]))
        }
        Shape::Sphere { radius } => (RPose::IDENTITY, SharedShape::ball(*radius)),
        Shape::Cylinder {
            radius,
            half_height,
        } => (
            RPose::from_rotation(y_to_z()),
            SharedShape::cylinder(*half_height, *radius),
        ),
        Shape::Capsule {
            radius,
            half_height,
        } => (
            RPose::IDENTITY,
            SharedShape::capsule_z(*half_height, *radius),
        ),
        Shape::ConvexHull { points } => {
            let pts: Vec<Vector> = points
                .iter()
                .map(|p| Vector::new(p[0], p[1], p[2]))
                .collect();
            let hull = SharedShape::convex_hull(&pts).ok_or_else(|| {
                Error::Catalog(format!("convex hull of {} points is degenerate", pts.len()))
            })?;
            (RPose::IDENTITY, hull)
        }
        // Never a collider part: an uploaded surface collides through its decomposition.
        Shape::Mesh { .. } => {
            return Err(Error::Catalog(
                "a triangle mesh is drawn, not simulated: collide with its hulls".into(),
            ));
        }
    })
}

/// The geometry as primitive shapes in the body frame: one shape, or a container's wall boxes
/// and bottom disc. The colliders and the 3D view are both built from this.
fn body_parts(geometry: &Geometry) -> Vec<(Pose, Shape)> {
    let one = |shape| vec![(Pose::IDENTITY, shape)];
    match geometry {
        Geometry::Cuboid { half_extents } => one(Shape::Cuboid {
            half_extents: *half_extents,
        }),
        Geometry::Sphere { radius } => one(Shape::Sphere { radius: *radius }),
        Geometry::Cylinder {
            radius,
            half_height,
        } => one(Shape::Cylinder {
            radius: *radius,
            half_height: *half_height,
        }),
        Geometry::ConvexHull { points } => one(Shape::ConvexHull {
            points: points.clone(),
        }),
        Geometry::Hulls { hulls } => hulls
            .iter()
            .map(|points| {
                (
                    Pose::IDENTITY,
                    Shape::ConvexHull {
                        points: points.clone(),
                    },
                )
            })
            .collect(),
        Geometry::Cup(c) | Geometry::Bowl(c) => container_parts(c),
    }
}

/// The collision shape of a geometry and its pose in the body frame. A container becomes ONE
/// compound: one collider is ~25 % faster than one per wall (DESIGN, pour study).
pub fn collider_shape(geometry: &Geometry) -> Result<(RPose, SharedShape)> {
    let mut parts = body_parts(geometry)
        .iter()
        .map(|(local, shape)| {
            let (inner, s) = primitive(shape)?;
            Ok((to_rapier_pose(local) * inner, s))
        })
        .collect::<Result<Vec<_>>>()?;
    if parts.len() == 1 {
        Ok(parts.remove(0))
    } else {
        Ok((RPose::IDENTITY, SharedShape::compound(parts)))
    }
}

/// Centre of mass of a resting object must be this far inside its support face (m).
const SUPPORT_MARGIN_M: f32 = 0.002;
/// ... and the object must tilt at least this far before it tips over.
const MIN_TIP_ANGLE_RAD: f32 = 0.15;

/// Checks that a convex hull stands still on a flat table in its body orientation: it needs a
/// flat bottom face of at most 4 vertices with the centre of mass above it. rapier (parry
/// 0.31) builds a face contact from only the first 4 vertices of a polyhedron face, so a hull
/// standing on, say, a 16-gon gets a lopsided contact and rocks and walks across the table.
pub fn check_hull_support(points: &[[f32; 3]]) -> std::result::Result<(), String> {
    let pts: Vec<Vector> = points
        .iter()
        .map(|p| Vector::new(p[0], p[1], p[2]))
        .collect();
    let shape = SharedShape::convex_hull(&pts).ok_or("the points span no volume")?;
    let poly = shape
        .as_convex_polyhedron()
        .ok_or("not a convex polyhedron")?;
    let com = shape.mass_properties(1.0).local_com;
    let down = Vector::new(0.0, 0.0, -1.0);
    let face = poly
        .faces()
        .iter()
        .max_by(|a, b| a.normal.dot(down).total_cmp(&b.normal.dot(down)))
        .ok_or("the hull has no faces")?;
    if face.normal.dot(down) < 0.9999 {
        return Err("no flat bottom face to rest on".into());
    }
    let n = face.num_vertices_or_edges as usize;
    if n > 4 {
        return Err(format!(
            "its bottom face has {n} vertices; rapier contacts use only 4, so it rocks: \
             give it a bottom face of 3 or 4 vertices"
        ));
    }
    let first = face.first_vertex_or_edge as usize;
    let ring: Vec<Vector> = poly.vertices_adj_to_face()[first..first + n]
        .iter()
        .map(|&v| poly.points()[v as usize])
        .collect();
    // Signed distance of the centre of mass to each edge, positive inside whatever the winding.
    let area2: f32 = (0..n)
        .map(|k| {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum();
    let inside = (0..n)
        .map(|k| {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            let e = b - a;
            let cross = e.x * (com.y - a.y) - e.y * (com.x - a.x);
            cross.signum() * area2.signum() * cross.abs() / e.x.hypot(e.y)
        })
        .fold(f32::INFINITY, f32::min);
    // A narrow face under a high centre of mass tips at the first knock (the 2 mm drop onto the
    // table is enough): ask for a tipping angle too.
    let height = com.z - ring[0].z;
    let needed = SUPPORT_MARGIN_M.max(height * MIN_TIP_ANGLE_RAD.tan());
    if inside < needed {
        return Err(format!(
            "its centre of mass is {:.1} mm inside its bottom face and {:.1} mm above it; \
             it needs {:.1} mm to stand",
            inside * 1e3,
            height * 1e3,
            needed * 1e3
        ));
    }
    Ok(())
}

/// Spawns `spec` as a dynamic body at `pose` (world frame, body origin) with its material,
/// mass and the object collision groups.
pub fn spawn_object(
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    spec: &ObjectSpec,
    pose: &Pose,
) -> Result<ObjectHandles> {
    let (local, shape) = collider_shape(&spec.geometry)?;
    let body = bodies.insert(RigidBodyBuilder::dynamic().pose(to_rapier_pose(pose)));
    let builder = ColliderBuilder::new(shape)
        .position(local)
        .friction(spec.friction)
        .restitution(spec.restitution)
        .collision_groups(object_groups());
    // A given mass is set as a mass so no volume round-trip changes it.
    let builder = match spec.given_mass_kg() {
        Some(m) => builder.mass(m),
        None => builder.density(spec.density_kg_m3()),
    };
    let collider = colliders.insert_with_parent(builder, body, bodies);
    Ok(ObjectHandles {
        body,
        colliders: vec![collider],
    })
}

/// Height (m) of the body origin above the table top when the object rests on it with an
/// identity orientation: upright for cylinders, cans and bottles, flat for boxes, on the flat
/// face for hulls, on the bottom for cups and bowls (their origin is at the bottom).
pub fn resting_height(spec: &ObjectSpec) -> f32 {
    match &spec.geometry {
        Geometry::Cup(_) | Geometry::Bowl(_) => 0.0,
        g => -g.aabb().0[2],
    }
}

/// World pose of `spec` resting on the environment's table at (x, y), turned by `yaw` about z.
pub fn resting_pose(spec: &ObjectSpec, env: &EnvironmentSpec, xy: [f32; 2], yaw: f32) -> Pose {
    let (s, c) = (0.5 * yaw).sin_cos();
    Pose {
        pos: [xy[0], xy[1], env.table_height_m + resting_height(spec)],
        quat: [0.0, 0.0, s, c],
    }
}

/// Shapes to draw for `spec`, each with its pose in the body frame. They are exactly the
/// colliders' parts: containers are their wall boxes plus the bottom disc.
pub fn scene_shapes(spec: &ObjectSpec) -> Vec<(Pose, Shape)> {
    body_parts(&spec.geometry)
}

/// The fixed table top of `env`: its top surface at z = `table_height_m`, centred at
/// [`TABLE_CENTER_XY`], sized [`TABLE_SIZE_M`], with the environment's friction.
pub fn spawn_table(
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    env: &EnvironmentSpec,
) -> ColliderHandle {
    let [sx, sy, sz] = TABLE_SIZE_M;
    let centre = Vector::new(
        TABLE_CENTER_XY[0],
        TABLE_CENTER_XY[1],
        env.table_height_m - 0.5 * sz,
    );
    let body = bodies.insert(RigidBodyBuilder::fixed().translation(centre));
    let collider = ColliderBuilder::cuboid(0.5 * sx, 0.5 * sy, 0.5 * sz)
        .friction(env.table_friction)
        .collision_groups(table_groups());
    colliders.insert_with_parent(collider, body, bodies)
}

/// Pose of a rapier body as a file pose.
pub fn body_pose(bodies: &RigidBodySet, body: RigidBodyHandle) -> Option<Pose> {
    bodies.get(body).map(|b| from_rapier_pose(b.position()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::Catalog;

    #[test]
    fn container_compound_has_walls_and_bottom() {
        let cat = Catalog::bundled().unwrap();
        let cup = cat.seed_object(dexfly_core::Task::Pour);
        let shapes = scene_shapes(cup);
        assert_eq!(
            shapes.len(),
            cup.geometry.container().unwrap().segments as usize + 1
        );
        let (_, shape) = collider_shape(&cup.geometry).unwrap();
        assert_eq!(shape.as_compound().unwrap().shapes().len(), shapes.len());
        assert_eq!(resting_height(cup), 0.0);
    }

    #[test]
    fn mass_follows_the_catalog() {
        let cat = Catalog::bundled().unwrap();
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        for o in cat.objects() {
            let h = spawn_object(
                &mut bodies,
                &mut colliders,
                o,
                &Pose::from_pos([0.0, 0.0, 1.0]),
            )
            .unwrap();
            let m = bodies[h.body].mass();
            assert!(
                (m - o.mass_kg()).abs() <= 1e-3 * o.mass_kg(),
                "{}: body {m} kg, catalog {} kg",
                o.id,
                o.mass_kg()
            );
        }
    }

    #[test]
    fn hulls_must_stand_on_a_face_of_at_most_four_vertices() {
        let prism = |n: usize, r: f32, h: f32| {
            let ring = move |z: f32| {
                (0..n).map(move |k| {
                    let a = std::f32::consts::TAU * k as f32 / n as f32;
                    [r * a.cos(), r * a.sin(), z]
                })
            };
            ring(-0.5 * h).chain(ring(0.5 * h)).collect::<Vec<_>>()
        };
        assert_eq!(check_hull_support(&prism(4, 0.03, 0.1)), Ok(()));
        let err = check_hull_support(&prism(16, 0.03, 0.1)).unwrap_err();
        assert!(err.contains("16 vertices"), "{err}");
        let err = check_hull_support(&prism(4, 0.01, 0.3)).unwrap_err();
        assert!(err.contains("needs"), "a thin tower tips: {err}");
    }

    #[test]
    fn cylinders_stand_along_z() {
        let g = Geometry::Cylinder {
            radius: 0.03,
            half_height: 0.1,
        };
        let (local, shape) = collider_shape(&g).unwrap();
        let aabb = shape.compute_aabb(&local);
        assert!(
            (aabb.maxs.z - 0.1).abs() < 1e-5 && (aabb.maxs.x - 0.03).abs() < 1e-5,
            "{aabb:?}"
        );
        let round = from_rapier_pose(&to_rapier_pose(&Pose {
            pos: [1.0, 2.0, 3.0],
            quat: [0.0, 0.0, 0.6, 0.8],
        }));
        assert_eq!(round.pos, [1.0, 2.0, 3.0]);
        assert!((round.quat[2] - 0.6).abs() < 1e-6);
    }
}
