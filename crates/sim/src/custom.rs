//! Uploaded objects made simulable (issue 25). A mesh in metres (`dexfly_mesh`, checked at the
//! upload) is centred on its bounding box, decomposed into convex hulls by parry's V-HACD
//! (parameters recorded with the result), turned into a catalog [`ObjectSpec`] with the stated
//! mass and surface, and checked on the table: it must rest still as uploaded (the drop test,
//! a gate: a catalog object rests with the identity rotation), and for grasp and lift the
//! task's seed is replayed unchanged on it (information: whether the seed already reaches it).
//! A mesh finer than [`DECOMPOSE_MAX_TRIANGLES`] is decimated before the decomposition; the
//! surface the 3D view draws is cut to [`RENDER_MAX_TRIANGLES`].

use dexfly_core::{ObjectId, Pose, Task, Trajectory};
use dexfly_mesh::Mesh;
use rapier3d::dynamics::{
    CCDSolver, ImpulseJointSet, IntegrationParameters, IslandManager, MultibodyJointSet,
    RigidBodySet, SoftBodySet,
};
use rapier3d::geometry::{ColliderSet, DefaultBroadPhase, NarrowPhase};
use rapier3d::math::Vector;
use rapier3d::parry::transformation::vhacd::{VHACD, VHACDParameters};
use rapier3d::pipeline::PhysicsPipeline;
use serde::{Deserialize, Serialize};

use crate::catalog::{Catalog, Geometry, MAX_HULLS, ObjectProperties, ObjectSpec};
use crate::world::SimConfig;
use crate::{Error, Result, episode, objects};

/// V-HACD's settings (parry's names), recorded with every prepared object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Decomposition {
    /// Voxels along the longest axis.
    pub resolution: u32,
    /// Largest concavity a hull may keep (fraction of the object's size).
    pub concavity: f32,
    pub max_convex_hulls: u32,
    pub plane_downsampling: u32,
    pub convex_hull_downsampling: u32,
    pub alpha: f32,
    pub beta: f32,
}

impl Default for Decomposition {
    /// parry's defaults, at most 24 hulls (every hull is a collider part in every step).
    fn default() -> Self {
        let p = VHACDParameters::default();
        Decomposition {
            resolution: p.resolution,
            concavity: p.concavity,
            max_convex_hulls: 24,
            plane_downsampling: p.plane_downsampling,
            convex_hull_downsampling: p.convex_hull_downsampling,
            alpha: p.alpha,
            beta: p.beta,
        }
    }
}

impl Decomposition {
    /// A coarse decomposition for tests: a fraction of the default's time.
    pub fn smoke() -> Self {
        Decomposition {
            resolution: 32,
            max_convex_hulls: 8,
            ..Decomposition::default()
        }
    }

    fn check(&self) -> Result<()> {
        let ok = (8..=256).contains(&self.resolution)
            && (1..=MAX_HULLS as u32).contains(&self.max_convex_hulls)
            && self.concavity > 0.0
            && self.concavity <= 1.0;
        if ok {
            Ok(())
        } else {
            Err(Error::Object(format!(
                "decomposition settings out of range (resolution 8..=256, 1..={MAX_HULLS} hulls, concavity in (0, 1]): {self:?}"
            )))
        }
    }
}

/// The drop test: placed 2 mm above its resting pose at the table's centre, in a fresh world
/// stepped one second as the tasks step (240 Hz, 2 substeps): how far it moved and turned, and
/// its speed at the end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RestCheck {
    pub rests: bool,
    pub horizontal_m: f32,
    pub vertical_m: f32,
    pub angle_deg: f32,
    pub speed_m_s: f32,
}

/// Limits of [`RestCheck::rests`] (each strictly below): what the catalog's own objects meet on
/// every table (`tests/catalog.rs` holds them to it).
pub const REST_MAX_HORIZONTAL_M: f32 = 0.01;
pub const REST_MAX_VERTICAL_M: f32 = 0.01;
pub const REST_MAX_ANGLE_DEG: f32 = 5.0;
pub const REST_MAX_SPEED_M_S: f32 = 0.01;

/// Most triangles V-HACD is given: a finer mesh is decimated first (its voxelization costs
/// time per triangle and a scan's detail is below the voxels anyway).
pub const DECOMPOSE_MAX_TRIANGLES: usize = 20_000;
/// Most triangles of the surface the 3D view and the cameras draw (it travels in every
/// trajectory's metadata).
pub const RENDER_MAX_TRIANGLES: usize = 2_000;

/// The triangle counts along the way: as uploaded, as decomposed, as drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Triangles {
    pub uploaded: usize,
    pub decomposed: usize,
    pub drawn: usize,
}

/// The task's seed replayed, actions unchanged, with the object swapped for this one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedCheck {
    pub task: Task,
    pub success: bool,
    /// Control steps until success, or the horizon.
    pub steps: u32,
}

/// An uploaded mesh made into a catalog object, with what was checked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prepared {
    pub object: ObjectSpec,
    /// Subtracted from the file's coordinates (m, after the units): the body origin is the
    /// bounding box's centre.
    pub offset_m: [f32; 3],
    pub decomposition: Decomposition,
    /// Absent in entries prepared before decimation existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub triangles: Option<Triangles>,
    pub hull_count: usize,
    pub hull_points: usize,
    /// Of the hulls (overlaps counted twice).
    pub volume_m3: f32,
    pub mass_kg: f32,
    pub density_kg_m3: f32,
    pub rest: RestCheck,
    pub seeds: Vec<SeedCheck>,
}

impl Prepared {
    /// The figures a user reads (job results, `dexfly object add --json`): everything but the
    /// hulls themselves.
    pub fn figures(&self) -> serde_json::Value {
        serde_json::json!({
            "id": self.object.id.as_str(),
            "hull_count": self.hull_count,
            "hull_points": self.hull_points,
            "volume_m3": self.volume_m3,
            "mass_kg": self.mass_kg,
            "density_kg_m3": self.density_kg_m3,
            "decomposition": self.decomposition,
            "triangles": self.triangles,
            "rest": self.rest,
            "seeds": self.seeds,
        })
    }
}

/// Centres a mesh on its bounding box; returns the mesh and the offset taken off.
pub fn centred(mesh: &Mesh) -> Result<(Mesh, [f32; 3])> {
    let (lo, hi) = mesh
        .aabb()
        .ok_or_else(|| Error::Object("the mesh has no vertices".into()))?;
    let c = [
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]),
    ];
    let mut m = mesh.clone();
    for v in &mut m.vertices {
        for k in 0..3 {
            v[k] -= c[k];
        }
    }
    Ok((m, c))
}

/// Convex hulls covering the mesh (V-HACD on its voxels), each as its points.
pub fn decompose(mesh: &Mesh, d: &Decomposition) -> Result<Vec<Vec<[f32; 3]>>> {
    d.check()?;
    let params = VHACDParameters {
        resolution: d.resolution,
        concavity: d.concavity,
        max_convex_hulls: d.max_convex_hulls,
        plane_downsampling: d.plane_downsampling,
        convex_hull_downsampling: d.convex_hull_downsampling,
        alpha: d.alpha,
        beta: d.beta,
        ..VHACDParameters::default()
    };
    let points: Vec<Vector> = mesh
        .vertices
        .iter()
        .map(|v| Vector::new(v[0], v[1], v[2]))
        .collect();
    let vhacd = VHACD::decompose(&params, &points, &mesh.triangles, false);
    let hulls: Vec<Vec<[f32; 3]>> = vhacd
        .compute_convex_hulls(d.convex_hull_downsampling)
        .into_iter()
        .map(|(pts, _)| pts.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>())
        .filter(|pts: &Vec<[f32; 3]>| pts.len() >= 4)
        .collect();
    if hulls.is_empty() {
        return Err(Error::Object(
            "the decomposition found no solid part (is the surface closed?)".into(),
        ));
    }
    Ok(hulls)
}

/// Makes `mesh` (metres) a catalog object named `id` and checks it ([`Prepared`]). `seeds` are
/// the tasks' seed demonstrations to replay on it (for the tasks it is used in).
pub fn prepare(
    catalog: &Catalog,
    id: ObjectId,
    mesh: &Mesh,
    props: &ObjectProperties,
    d: &Decomposition,
    seeds: &[&Trajectory],
) -> Result<Prepared> {
    if props.tasks.contains(&Task::Pour) {
        return Err(Error::Object(
            "pour needs a container with walls the balls stay in (the catalog's cups and bowls); an uploaded mesh may be used for grasp, lift and handover".into(),
        ));
    }
    let (mesh, offset_m) = centred(mesh)?;
    let (coarse, _) = mesh.decimated(DECOMPOSE_MAX_TRIANGLES);
    let hulls = decompose(&coarse, d)?;
    let (drawn, _) = coarse.decimated(RENDER_MAX_TRIANGLES);
    let triangles = Triangles {
        uploaded: mesh.triangles.len(),
        decomposed: coarse.triangles.len(),
        drawn: drawn.triangles.len(),
    };
    let (hull_count, hull_points) = (hulls.len(), hulls.iter().map(Vec::len).sum());
    let mut object = ObjectSpec::new(id.clone(), Geometry::Hulls { hulls }, props)
        .map_err(|m| Error::Object(format!("object `{id}`: {m}")))?;
    object.render_mesh = Some(drawn);
    let env = catalog
        .environments()
        .first()
        .ok_or_else(|| Error::Catalog("no environments".into()))?;
    let rest = rest_check(&object, env)?;
    let with = catalog.clone().with_objects([object.clone()])?;
    let mut checks = Vec::new();
    for seed in seeds {
        let task = seed.meta.task;
        if !object.used_for(task) {
            continue;
        }
        let mut scenario = seed.meta.scenario.clone();
        scenario.object_id = id.clone();
        let r = episode::replay_in(
            &with,
            &scenario,
            seed.meta.sim_seed,
            seed,
            SimConfig::default(),
        )?;
        checks.push(SeedCheck {
            task,
            success: r.success,
            steps: r.steps,
        });
    }
    Ok(Prepared {
        volume_m3: object.volume_m3(),
        mass_kg: object.mass_kg(),
        density_kg_m3: object.density_kg_m3(),
        object,
        offset_m,
        decomposition: *d,
        triangles: Some(triangles),
        hull_count,
        hull_points,
        rest,
        seeds: checks,
    })
}

/// The drop test of [`RestCheck`] on `env`'s table.
pub fn rest_check(spec: &ObjectSpec, env: &crate::catalog::EnvironmentSpec) -> Result<RestCheck> {
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    objects::spawn_table(&mut bodies, &mut colliders, env);
    let mut start = objects::resting_pose(spec, env, objects::TABLE_CENTER_XY, 0.0);
    start.pos[2] += 0.002;
    let body = objects::spawn_object(&mut bodies, &mut colliders, spec, &start)?.body;
    let cfg = SimConfig::default();
    let params = IntegrationParameters {
        dt: 1.0 / cfg.physics_hz,
        num_solver_iterations: cfg.substeps,
        ..Default::default()
    };
    let mut pipeline = PhysicsPipeline::new();
    let (mut islands, mut broad, mut narrow) = (
        IslandManager::new(),
        DefaultBroadPhase::default(),
        NarrowPhase::new(),
    );
    let (mut impulse, mut multibody, mut soft, mut ccd) = (
        ImpulseJointSet::new(),
        MultibodyJointSet::new(),
        SoftBodySet::new(),
        CCDSolver::new(),
    );
    for _ in 0..cfg.physics_hz.round() as usize {
        pipeline.step(
            Vector::new(0.0, 0.0, -9.81),
            &params,
            &mut islands,
            &mut broad,
            &mut narrow,
            &mut bodies,
            &mut colliders,
            &mut impulse,
            &mut multibody,
            &mut soft,
            &mut ccd,
            &(),
            &(),
        );
    }
    let end: Pose = objects::body_pose(&bodies, body)
        .ok_or_else(|| Error::Object("the object left the world".into()))?;
    let (dx, dy) = (end.pos[0] - start.pos[0], end.pos[1] - start.pos[1]);
    let horizontal_m = dx.hypot(dy);
    let vertical_m = (end.pos[2] - start.pos[2]).abs();
    let angle_deg = end.distance(&start).1.to_degrees();
    let speed_m_s = bodies[body].linvel().length();
    Ok(RestCheck {
        rests: horizontal_m < REST_MAX_HORIZONTAL_M
            && vertical_m < REST_MAX_VERTICAL_M
            && angle_deg < REST_MAX_ANGLE_DEG
            && speed_m_s < REST_MAX_SPEED_M_S,
        horizontal_m,
        vertical_m,
        angle_deg,
        speed_m_s,
    })
}
