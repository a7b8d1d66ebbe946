//! The object and environment catalogs (`assets/objects.json`, `assets/environments.json`) and
//! the spatial configurations: the O, E and P the flywheel varies. Also the similarity order
//! the object curriculum walks (same category first, then similar size, then nearby categories).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt;
use std::path::Path;

use dexfly_core::{EnvId, ObjectId, Pose, PoseId, Task};
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

pub const OBJECTS_FILE: &str = "objects.json";
pub const ENVIRONMENTS_FILE: &str = "environments.json";
/// Version of both catalog files' layout; bump on any schema change.
pub const CATALOG_FORMAT_VERSION: u32 = 1;
/// The seed demonstration's environment.
pub const SEED_ENV: EnvId = EnvId(0);
/// Wall count of a container when the catalog does not give one (DESIGN: a cup of 10 walls).
pub const DEFAULT_CONTAINER_SEGMENTS: u32 = 10;

const BUNDLED_OBJECTS: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/objects.json"
));
const BUNDLED_ENVIRONMENTS: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/environments.json"
));

/// Shape families. Similarity between objects is judged first by family, then by size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    Ball,
    Box,
    Can,
    Bottle,
    /// Elongated fruit and vegetables lying on their side.
    Produce,
    /// Source containers for pour.
    Cup,
    /// Target containers for pour.
    Bowl,
    /// Other convex shapes: wedges, prisms, stones.
    Irregular,
}

impl Category {
    pub const ALL: [Category; 8] = [
        Category::Ball,
        Category::Box,
        Category::Can,
        Category::Bottle,
        Category::Produce,
        Category::Cup,
        Category::Bowl,
        Category::Irregular,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Category::Ball => "ball",
            Category::Box => "box",
            Category::Can => "can",
            Category::Bottle => "bottle",
            Category::Produce => "produce",
            Category::Cup => "cup",
            Category::Bowl => "bowl",
            Category::Irregular => "irregular",
        }
    }

    /// How differently a hand has to hold the two families, 0 (same) ..= 1 (unrelated).
    /// Round cross-sections (ball, can, bottle, cup) are near each other; flat faces (box,
    /// irregular) are near each other; elongated produce sits between balls and cans.
    pub fn distance(self, other: Category) -> f32 {
        use Category::*;
        if self == other {
            return 0.0;
        }
        let (a, b) = if self < other {
            (self, other)
        } else {
            (other, self)
        };
        match (a, b) {
            (Can, Bottle) => 0.3,
            (Box, Irregular) => 0.4,
            (Can, Cup) | (Cup, Bowl) => 0.4,
            (Ball, Produce) => 0.5,
            (Ball, Can) | (Box, Can) | (Bottle, Cup) => 0.6,
            (Can, Irregular) | (Produce, Irregular) => 0.6,
            (Can, Produce) | (Bottle, Produce) => 0.7,
            (Ball, Bottle) | (Ball, Irregular) | (Box, Bottle) | (Bottle, Irregular) => 0.8,
            (Can, Bowl) => 0.8,
            (Box, Produce) | (Ball, Cup) | (Ball, Bowl) | (Box, Cup) => 0.9,
            (Bottle, Bowl) | (Cup, Irregular) | (Bowl, Irregular) => 0.9,
            _ => 1.0,
        }
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A cup or bowl: `segments` vertical wall boxes around a disc bottom, built as ONE compound
/// collider. The body origin is the centre of the outside bottom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Container {
    /// Outer radius to the middle of each flat wall face (m).
    pub radius: f32,
    /// Outer height including the bottom (m).
    pub height: f32,
    /// Wall and bottom thickness (m).
    pub wall: f32,
    #[serde(default = "default_segments")]
    pub segments: u32,
}

fn default_segments() -> u32 {
    DEFAULT_CONTAINER_SEGMENTS
}

impl Container {
    /// Angle (rad, about body z) of the flat wall face `i`.
    pub fn wall_angle(&self, i: u32) -> f32 {
        std::f32::consts::TAU * i as f32 / self.segments as f32
    }

    /// Half-length of one wall box along the rim, chosen so neighbouring walls meet at the
    /// outer corners and leave no gap for a ball.
    pub fn wall_half_length(&self) -> f32 {
        self.radius * (std::f32::consts::PI / self.segments as f32).tan()
    }

    /// Radius of the outer corners of the wall polygon.
    pub fn corner_radius(&self) -> f32 {
        self.radius / (std::f32::consts::PI / self.segments as f32).cos()
    }
}

/// Object geometry in the body frame, in the orientation the object rests on the table with an
/// identity rotation. Primitives mirror `dexfly_core::Shape` (a cylinder's axis is body z, so it
/// stands upright); elongated objects are convex hulls lying along x. There is no capsule: it
/// cannot rest still in any orientation (upright it stands on a point, lying it rolls).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Geometry {
    Cuboid { half_extents: [f32; 3] },
    Sphere { radius: f32 },
    Cylinder { radius: f32, half_height: f32 },
    ConvexHull { points: Vec<[f32; 3]> },
    Cup(Container),
    Bowl(Container),
}

impl Geometry {
    /// Axis-aligned bounding box of the geometry in the body frame: (min, max).
    pub fn aabb(&self) -> ([f32; 3], [f32; 3]) {
        match self {
            Geometry::Cuboid { half_extents: h } => ([-h[0], -h[1], -h[2]], *h),
            Geometry::Sphere { radius: r } => ([-r; 3], [*r; 3]),
            Geometry::Cylinder {
                radius: r,
                half_height: h,
            } => ([-r, -r, -h], [*r, *r, *h]),
            Geometry::ConvexHull { points } => {
                let mut lo = [f32::INFINITY; 3];
                let mut hi = [f32::NEG_INFINITY; 3];
                for p in points {
                    for k in 0..3 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                (lo, hi)
            }
            Geometry::Cup(c) | Geometry::Bowl(c) => {
                // Corners sit between the flat faces, at half-segment angles.
                let n = c.segments;
                let (mut lo, mut hi) = (
                    [f32::INFINITY, f32::INFINITY, 0.0],
                    [f32::NEG_INFINITY, f32::NEG_INFINITY, c.height],
                );
                for i in 0..n {
                    let a = c.wall_angle(i) + std::f32::consts::PI / n as f32;
                    let (x, y) = (c.corner_radius() * a.cos(), c.corner_radius() * a.sin());
                    lo[0] = lo[0].min(x);
                    lo[1] = lo[1].min(y);
                    hi[0] = hi[0].max(x);
                    hi[1] = hi[1].max(y);
                }
                (lo, hi)
            }
        }
    }

    /// Full extents (m) of the bounding box along body x, y, z.
    pub fn extents(&self) -> [f32; 3] {
        let (lo, hi) = self.aabb();
        [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]
    }

    /// Volume of solid material (m³); for containers the walls and bottom only.
    pub fn volume_m3(&self) -> f32 {
        use std::f32::consts::PI;
        match self {
            Geometry::Cuboid { half_extents: h } => 8.0 * h[0] * h[1] * h[2],
            Geometry::Sphere { radius: r } => 4.0 / 3.0 * PI * r.powi(3),
            Geometry::Cylinder {
                radius: r,
                half_height: h,
            } => PI * r * r * 2.0 * h,
            Geometry::ConvexHull { .. } | Geometry::Cup(_) | Geometry::Bowl(_) => {
                crate::objects::collider_shape(self)
                    .map_or(0.0, |(_, s)| s.mass_properties(1.0).mass())
            }
        }
    }

    pub fn container(&self) -> Option<&Container> {
        match self {
            Geometry::Cup(c) | Geometry::Bowl(c) => Some(c),
            _ => None,
        }
    }
}

/// One catalog object. Mass is given either as a density or as a total mass; the other is
/// derived from the geometry's volume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    pub id: ObjectId,
    pub name: String,
    pub category: Category,
    pub geometry: Geometry,
    /// Characteristic size (m): the largest outer dimension. With `category`, the similarity key.
    pub size_m: f32,
    /// Exactly one of these two is given (validated); read them through `mass_kg()` and
    /// `density_kg_m3()`.
    #[serde(
        rename = "density_kg_m3",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    given_density_kg_m3: Option<f32>,
    #[serde(rename = "mass_kg", default, skip_serializing_if = "Option::is_none")]
    given_mass_kg: Option<f32>,
    /// Coulomb friction coefficient; rapier averages it with the table's.
    pub friction: f32,
    pub restitution: f32,
    /// RGBA in 0..1.
    pub color: [f32; 4],
    /// Tasks that manipulate this object (for bowls: pour, as the target).
    pub tasks: Vec<Task>,
    /// Solid volume, filled in once at load: a hull's volume costs a hull construction.
    #[serde(skip)]
    volume_m3: f32,
}

impl ObjectSpec {
    /// Volume of solid material (m³); for containers the walls and bottom only.
    pub fn volume_m3(&self) -> f32 {
        if self.volume_m3 > 0.0 {
            self.volume_m3
        } else {
            self.geometry.volume_m3()
        }
    }

    pub fn mass_kg(&self) -> f32 {
        match (self.given_mass_kg, self.given_density_kg_m3) {
            (Some(m), _) => m,
            (None, Some(d)) => d * self.volume_m3(),
            (None, None) => 0.0,
        }
    }

    pub fn density_kg_m3(&self) -> f32 {
        match (self.given_density_kg_m3, self.given_mass_kg) {
            (Some(d), _) => d,
            (None, Some(m)) => m / self.volume_m3().max(f32::MIN_POSITIVE),
            (None, None) => 0.0,
        }
    }

    /// The mass as the catalog gives it: `Some(kg)` when given directly, `None` when it
    /// follows from a density.
    pub fn given_mass_kg(&self) -> Option<f32> {
        self.given_mass_kg
    }

    pub fn used_for(&self, task: Task) -> bool {
        self.tasks.contains(&task)
    }

    /// Whether this object is where pour's balls go rather than what the hand holds.
    pub fn is_pour_target(&self) -> bool {
        matches!(self.geometry, Geometry::Bowl(_))
    }

    /// Narrowest horizontal extent (m): what a hand closes around.
    pub fn grip_width_m(&self) -> f32 {
        let e = self.geometry.extents();
        e[0].min(e[1])
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// Direction the light travels (world frame, need not be unit length).
    pub direction: [f32; 3],
    pub intensity: f32,
    /// RGB in 0..1.
    pub color: [f32; 3],
}

/// One environment: the table the robot works on and how the scene looks. Physics reads only
/// the table height and friction; colours and lighting are for rendering.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSpec {
    pub id: EnvId,
    pub name: String,
    /// World z of the table's top surface (m).
    pub table_height_m: f32,
    pub table_friction: f32,
    pub table_color: [f32; 4],
    pub background_color: [f32; 4],
    pub lighting: Lighting,
}

/// A spatial configuration: where the task's main object goes relative to the seed's position,
/// in the table plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseOffset {
    pub id: PoseId,
    /// Offset along world x (m).
    pub dx: f32,
    /// Offset along world y (m).
    pub dy: f32,
    /// Rotation about world z (rad).
    pub dyaw: f32,
}

impl PoseOffset {
    /// Distance used to order a pose set near → far: metres plus 5 cm per radian of yaw.
    pub fn distance(&self) -> f32 {
        self.dx.hypot(self.dy) + 0.05 * self.dyaw.abs()
    }

    /// `base` moved by (dx, dy) and turned by dyaw about the world z axis through its position.
    pub fn apply(&self, base: &Pose) -> Pose {
        let iso = base.to_isometry();
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.dyaw);
        let t = iso.translation.vector + Vector3::new(self.dx, self.dy, 0.0);
        Pose::from_isometry(&nalgebra::Isometry3::from_parts(
            Translation3::from(t),
            yaw * iso.rotation,
        ))
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectsFile {
    format_version: u32,
    seed_objects: BTreeMap<Task, ObjectId>,
    seed_bowl: ObjectId,
    objects: Vec<ObjectSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvironmentsFile {
    format_version: u32,
    environments: Vec<EnvironmentSpec>,
}

/// The validated catalogs. Every lookup that takes an id returns a typed error for an unknown one.
#[derive(Debug, Clone)]
pub struct Catalog {
    objects: Vec<ObjectSpec>,
    index: HashMap<ObjectId, usize>,
    environments: Vec<EnvironmentSpec>,
    seed_objects: BTreeMap<Task, usize>,
    seed_bowl: usize,
}

impl Catalog {
    /// Reads `objects.json` and `environments.json` from `dir` (normally `assets/`).
    pub fn load(dir: impl AsRef<Path>) -> Result<Catalog> {
        let dir = dir.as_ref();
        let read = |name: &str| {
            let path = dir.join(name);
            std::fs::read_to_string(&path)
                .map_err(|e| Error::Catalog(format!("cannot read {}: {e}", path.display())))
        };
        Self::from_json(&read(OBJECTS_FILE)?, &read(ENVIRONMENTS_FILE)?)
    }

    /// The catalogs compiled into the binary, so tools work from any directory.
    pub fn bundled() -> Result<Catalog> {
        Self::from_json(BUNDLED_OBJECTS, BUNDLED_ENVIRONMENTS)
    }

    /// Parses and validates the two catalog documents.
    pub fn from_json(objects_json: &str, environments_json: &str) -> Result<Catalog> {
        let mut objects: ObjectsFile = serde_json::from_str(objects_json)
            .map_err(|e| Error::Catalog(format!("{OBJECTS_FILE}: {e}")))?;
        let envs: EnvironmentsFile = serde_json::from_str(environments_json)
            .map_err(|e| Error::Catalog(format!("{ENVIRONMENTS_FILE}: {e}")))?;
        for (file, v) in [
            (OBJECTS_FILE, objects.format_version),
            (ENVIRONMENTS_FILE, envs.format_version),
        ] {
            if v != CATALOG_FORMAT_VERSION {
                return Err(Error::Catalog(format!(
                    "{file}: format_version {v}, this build reads {CATALOG_FORMAT_VERSION}"
                )));
            }
        }

        let mut index = HashMap::with_capacity(objects.objects.len());
        for (i, o) in objects.objects.iter_mut().enumerate() {
            o.volume_m3 = o.geometry.volume_m3();
            validate_object(o)
                .map_err(|m| Error::Catalog(format!("{OBJECTS_FILE}: object `{}`: {m}", o.id)))?;
            if index.insert(o.id.clone(), i).is_some() {
                return Err(Error::Catalog(format!(
                    "{OBJECTS_FILE}: duplicate object id `{}`",
                    o.id
                )));
            }
        }
        for (i, e) in envs.environments.iter().enumerate() {
            if e.id.0 as usize != i {
                return Err(Error::Catalog(format!(
                    "{ENVIRONMENTS_FILE}: environment at position {i} has id {}; ids must be 0, 1, 2, … in order",
                    e.id.0
                )));
            }
            validate_env(e).map_err(|m| {
                Error::Catalog(format!(
                    "{ENVIRONMENTS_FILE}: environment {} `{}`: {m}",
                    e.id.0, e.name
                ))
            })?;
        }
        if envs.environments.is_empty() {
            return Err(Error::Catalog(format!(
                "{ENVIRONMENTS_FILE}: no environments"
            )));
        }

        let lookup = |id: &ObjectId, what: &str| {
            index.get(id).copied().ok_or_else(|| {
                Error::Catalog(format!(
                    "{OBJECTS_FILE}: {what} `{id}` is not in the catalog"
                ))
            })
        };
        let mut seed_objects = BTreeMap::new();
        for task in Task::ALL {
            let id = objects.seed_objects.get(&task).ok_or_else(|| {
                Error::Catalog(format!(
                    "{OBJECTS_FILE}: seed_objects has no entry for {task}"
                ))
            })?;
            let i = lookup(id, &format!("seed object for {task}"))?;
            let o = &objects.objects[i];
            if !o.used_for(task) || o.is_pour_target() {
                return Err(Error::Catalog(format!(
                    "{OBJECTS_FILE}: seed object `{id}` for {task} is not an object {task} manipulates"
                )));
            }
            seed_objects.insert(task, i);
        }
        let seed_bowl = lookup(&objects.seed_bowl, "seed_bowl")?;
        if !objects.objects[seed_bowl].is_pour_target() {
            return Err(Error::Catalog(format!(
                "{OBJECTS_FILE}: seed_bowl `{}` is not a bowl",
                objects.seed_bowl
            )));
        }

        let catalog = Catalog {
            objects: objects.objects,
            index,
            environments: envs.environments,
            seed_objects,
            seed_bowl,
        };
        for task in Task::ALL {
            if catalog.objects_for(task).is_empty() {
                return Err(Error::Catalog(format!(
                    "{OBJECTS_FILE}: no object for task {task}"
                )));
            }
        }
        Ok(catalog)
    }

    pub fn objects(&self) -> &[ObjectSpec] {
        &self.objects
    }

    pub fn object(&self, id: &ObjectId) -> Result<&ObjectSpec> {
        self.index
            .get(id)
            .map(|&i| &self.objects[i])
            .ok_or_else(|| Error::UnknownObject(id.to_string()))
    }

    /// The object, checked to be one that `task` manipulates (or, for pour, its bowl).
    pub fn object_for(&self, id: &ObjectId, task: Task) -> Result<&ObjectSpec> {
        let o = self.object(id)?;
        if o.used_for(task) {
            Ok(o)
        } else {
            Err(Error::ObjectNotForTask(id.to_string(), task))
        }
    }

    pub fn environments(&self) -> &[EnvironmentSpec] {
        &self.environments
    }

    pub fn env(&self, id: EnvId) -> Result<&EnvironmentSpec> {
        self.environments
            .get(id.0 as usize)
            .ok_or(Error::UnknownEnv(id.0))
    }

    /// Objects the task's hand(s) manipulate, in catalog order. For pour: the source cups,
    /// not the bowls (see [`Catalog::pour_targets`]).
    pub fn objects_for(&self, task: Task) -> Vec<&ObjectSpec> {
        self.objects
            .iter()
            .filter(|o| o.used_for(task) && !o.is_pour_target())
            .collect()
    }

    /// Bowls that pour may pour into, in catalog order.
    pub fn pour_targets(&self) -> Vec<&ObjectSpec> {
        self.objects
            .iter()
            .filter(|o| o.used_for(Task::Pour) && o.is_pour_target())
            .collect()
    }

    /// Categories present in the catalog, in `Category` order.
    pub fn categories(&self) -> Vec<Category> {
        self.objects
            .iter()
            .map(|o| o.category)
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect()
    }

    /// The object of the task's seed demonstration.
    pub fn seed_object(&self, task: Task) -> &ObjectSpec {
        // Validated at load: every task has a seed object.
        &self.objects[self.seed_objects[&task]]
    }

    /// The bowl of the pour seed demonstration.
    pub fn seed_bowl(&self) -> &ObjectSpec {
        &self.objects[self.seed_bowl]
    }

    /// The task's objects ordered from most to least similar to `seed` (the seed itself first
    /// when it belongs to the task): its own category first, nearest size first; then the
    /// others by category distance plus |ln size ratio|. From a tennis ball: every other ball,
    /// then produce of similar size, cans of similar size, boxes of similar size, and produce
    /// three times larger only after those boxes. Ties break by id, so the order is stable.
    pub fn objects_by_similarity(&self, task: Task, seed: &ObjectId) -> Result<Vec<&ObjectSpec>> {
        let seed = self.object(seed)?;
        let key = |o: &ObjectSpec| {
            let size = (o.size_m / seed.size_m).ln().abs();
            let rank = if o.id == seed.id {
                0
            } else if o.category == seed.category {
                1
            } else {
                2
            };
            (rank, size + o.category.distance(seed.category))
        };
        let mut out = self.objects_for(task);
        out.sort_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then_with(|| a.id.cmp(&b.id))
        });
        Ok(out)
    }

    /// The task's spatial configurations, near → far; pose 0 is the seed's own placement.
    pub fn pose_set(&self, task: Task) -> Vec<PoseOffset> {
        pose_set(task)
    }

    pub fn pose(&self, task: Task, id: PoseId) -> Result<PoseOffset> {
        pose_set(task)
            .get(id.0 as usize)
            .copied()
            .ok_or(Error::UnknownPose(id.0, task))
    }
}

/// Rings of (radius m, count, angle offset rad, yaw magnitude rad); yaw alternates in sign
/// around a ring so both turning directions are covered.
type Ring = (f32, u32, f32, f32);

fn pose_set(task: Task) -> Vec<PoseOffset> {
    use std::f32::consts::PI;
    // Dual-arm tasks hold the object between two hands: keep yaw small and the set smaller,
    // since both arms must reach every configuration.
    let (centre_yaw, rings): (f32, &[Ring]) = match task.robot() {
        dexfly_core::RobotKind::PandaInspire => (
            PI / 12.0,
            &[
                (0.03, 6, 0.0, 0.0),
                (0.06, 6, PI / 6.0, PI / 12.0),
                (0.09, 8, 0.0, PI / 8.0),
                (0.12, 8, PI / 8.0, PI / 6.0),
            ],
        ),
        dexfly_core::RobotKind::DualArm => (
            PI / 18.0,
            &[
                (0.03, 4, 0.0, 0.0),
                (0.06, 4, PI / 4.0, PI / 18.0),
                (0.09, 4, 0.0, PI / 18.0),
                (0.12, 4, PI / 4.0, PI / 12.0),
            ],
        ),
    };
    let mut poses = vec![
        PoseOffset {
            id: PoseId(0),
            dx: 0.0,
            dy: 0.0,
            dyaw: 0.0,
        },
        PoseOffset {
            id: PoseId(0),
            dx: 0.0,
            dy: 0.0,
            dyaw: centre_yaw,
        },
        PoseOffset {
            id: PoseId(0),
            dx: 0.0,
            dy: 0.0,
            dyaw: -centre_yaw,
        },
    ];
    for &(r, n, phase, yaw) in rings {
        for k in 0..n {
            let a = phase + 2.0 * PI * k as f32 / n as f32;
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            poses.push(PoseOffset {
                id: PoseId(0),
                dx: r * a.cos(),
                dy: r * a.sin(),
                dyaw: sign * yaw,
            });
        }
    }
    // Stable sort: equal distances keep generation order, so ids never depend on float noise.
    poses.sort_by(|a, b| a.distance().total_cmp(&b.distance()));
    for (i, p) in poses.iter_mut().enumerate() {
        p.id = PoseId(i as u32);
    }
    poses
}

fn check(ok: bool, msg: impl FnOnce() -> String) -> Result<(), String> {
    if ok { Ok(()) } else { Err(msg()) }
}

fn positive(v: f32, what: &str) -> Result<(), String> {
    check(v.is_finite() && v > 0.0, || {
        format!("{what} must be positive and finite, got {v}")
    })
}

fn unit_interval(v: &[f32], what: &str) -> Result<(), String> {
    check(v.iter().all(|c| (0.0..=1.0).contains(c)), || {
        format!("{what} components must be in 0..=1, got {v:?}")
    })
}

fn validate_object(o: &ObjectSpec) -> Result<(), String> {
    match &o.geometry {
        Geometry::Cuboid { half_extents } => {
            for h in half_extents {
                positive(*h, "half_extents")?;
            }
        }
        Geometry::Sphere { radius } => positive(*radius, "radius")?,
        Geometry::Cylinder {
            radius,
            half_height,
        } => {
            positive(*radius, "radius")?;
            positive(*half_height, "half_height")?;
        }
        Geometry::ConvexHull { points } => {
            check(points.len() >= 4, || {
                format!(
                    "a convex hull needs at least 4 points, got {}",
                    points.len()
                )
            })?;
            check(points.iter().flatten().all(|v| v.is_finite()), || {
                "hull points must be finite".into()
            })?;
            let volume = o.volume_m3();
            check(volume > 1e-9, || {
                format!("hull points span no volume ({volume} m³)")
            })?;
            crate::objects::check_hull_support(points)?;
        }
        Geometry::Cup(c) | Geometry::Bowl(c) => {
            positive(c.radius, "radius")?;
            positive(c.height, "height")?;
            positive(c.wall, "wall")?;
            check(c.wall < 0.5 * c.radius && c.wall < 0.5 * c.height, || {
                format!(
                    "wall {} too thick for radius {} and height {}",
                    c.wall, c.radius, c.height
                )
            })?;
            check((6..=32).contains(&c.segments), || {
                format!("segments must be 6..=32, got {}", c.segments)
            })?;
        }
    }
    let category_fits = match &o.geometry {
        Geometry::Cup(_) => o.category == Category::Cup,
        Geometry::Bowl(_) => o.category == Category::Bowl,
        _ => !matches!(o.category, Category::Cup | Category::Bowl),
    };
    check(category_fits, || {
        format!("category {} does not fit its geometry", o.category)
    })?;

    positive(o.size_m, "size_m")?;
    let largest = o.geometry.extents().into_iter().fold(0.0, f32::max);
    check((o.size_m - largest).abs() <= 0.1 * largest, || {
        format!(
            "size_m {} is not the largest extent of the geometry ({largest:.4} m)",
            o.size_m
        )
    })?;

    match (o.given_mass_kg, o.given_density_kg_m3) {
        (Some(m), None) => positive(m, "mass_kg")?,
        (None, Some(d)) => positive(d, "density_kg_m3")?,
        _ => return Err("give exactly one of mass_kg and density_kg_m3".into()),
    }
    // Hollow boxes and foam are light, a lead-filled box is not denser than steel.
    let density = o.density_kg_m3();
    check((5.0..=12_000.0).contains(&density), || {
        format!("implied density {density:.1} kg/m³ is outside 5..=12000")
    })?;
    check((0.05..=2.0).contains(&o.friction), || {
        format!("friction {} outside 0.05..=2.0", o.friction)
    })?;
    check((0.0..=0.5).contains(&o.restitution), || {
        format!("restitution {} outside 0..=0.5", o.restitution)
    })?;
    unit_interval(&o.color, "color")?;
    check(!o.tasks.is_empty(), || "tasks is empty".into())?;
    check(!o.is_pour_target() || o.tasks == [Task::Pour], || {
        "a bowl is only a pour target".into()
    })?;
    check(
        !o.used_for(Task::Pour) || o.geometry.container().is_some(),
        || "pour uses only cups and bowls".into(),
    )?;
    Ok(())
}

fn validate_env(e: &EnvironmentSpec) -> Result<(), String> {
    check((0.5..=1.1).contains(&e.table_height_m), || {
        format!("table_height_m {} outside 0.5..=1.1", e.table_height_m)
    })?;
    check((0.1..=2.0).contains(&e.table_friction), || {
        format!("table_friction {} outside 0.1..=2.0", e.table_friction)
    })?;
    unit_interval(&e.table_color, "table_color")?;
    unit_interval(&e.background_color, "background_color")?;
    unit_interval(&e.lighting.color, "lighting.color")?;
    check(
        e.lighting.intensity.is_finite() && e.lighting.intensity >= 0.0,
        || format!("lighting.intensity {} must be ≥ 0", e.lighting.intensity),
    )?;
    let d = e.lighting.direction;
    check(
        d.iter().all(|v| v.is_finite()) && d.iter().any(|v| *v != 0.0),
        || format!("lighting.direction {d:?} must be a finite non-zero vector"),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bundled_json() -> (String, String) {
        (BUNDLED_OBJECTS.to_owned(), BUNDLED_ENVIRONMENTS.to_owned())
    }

    #[test]
    fn bundled_catalog_validates() {
        let c = Catalog::bundled().unwrap();
        assert_eq!(c.env(SEED_ENV).unwrap().id, SEED_ENV);
        assert!(matches!(c.env(EnvId(999)), Err(Error::UnknownEnv(999))));
        let missing = ObjectId::parse("no_such_object").unwrap();
        assert!(matches!(c.object(&missing), Err(Error::UnknownObject(_))));
        let cube = ObjectId::parse("cube").unwrap();
        assert!(matches!(
            c.object_for(&cube, Task::Pour),
            Err(Error::ObjectNotForTask(_, Task::Pour))
        ));
    }

    #[test]
    fn bad_data_is_a_catalog_error_naming_the_object() {
        let (objects, envs) = bundled_json();
        let cases = [
            (
                objects.replacen("\"friction\": 0.9", "\"friction\": 7.0", 1),
                "friction 7",
            ),
            (
                objects.replacen("\"radius\": 0.0335", "\"radius\": -0.0335", 1),
                "radius must be positive",
            ),
            (
                objects.replacen("\"id\": \"bowling_ball\"", "\"id\": \"tennis_ball\"", 1),
                "duplicate object id",
            ),
            (
                objects.replacen("\"grasp\": \"cube\"", "\"grasp\": \"cube_9cm\"", 1),
                "cube_9cm",
            ),
            (
                objects.replacen("\"size_m\": 0.067", "\"size_m\": 0.5", 1),
                "size_m 0.5",
            ),
            (
                objects.replacen(
                    "\"mass_kg\": 0.058",
                    "\"mass_kg\": 0.058, \"density_kg_m3\": 3",
                    1,
                ),
                "exactly one",
            ),
            (
                objects.replacen("\"restitution\": 0.1", "\"restitutoin\": 0.1", 1),
                "restitutoin",
            ),
            (
                objects.replacen("\"handover\": \"coke_can\"", "\"handover\": \"bowl\"", 1),
                "not an object handover",
            ),
        ];
        for (text, needle) in cases {
            assert_ne!(text, objects, "case {needle} did not change the file");
            let err = Catalog::from_json(&text, &envs).unwrap_err().to_string();
            assert!(err.contains(needle), "{err:?} does not mention {needle:?}");
            assert!(err.starts_with("catalog: "), "{err}");
        }
        let bad_env = envs.replacen("\"id\": 1,", "\"id\": 5,", 1);
        let err = Catalog::from_json(&objects, &bad_env)
            .unwrap_err()
            .to_string();
        assert!(err.contains("position 1 has id 5"), "{err}");
        let bad_env = envs.replacen("\"table_friction\": 1.0", "\"table_friction\": 9.0", 1);
        let err = Catalog::from_json(&objects, &bad_env)
            .unwrap_err()
            .to_string();
        assert!(err.contains("table_friction 9"), "{err}");
        let err = Catalog::from_json("{", &envs).unwrap_err().to_string();
        assert!(err.contains(OBJECTS_FILE), "{err}");
    }

    #[test]
    fn pose_offset_apply_translates_and_turns_about_world_z() {
        let p = PoseOffset {
            id: PoseId(1),
            dx: 0.1,
            dy: -0.05,
            dyaw: std::f32::consts::FRAC_PI_2,
        };
        let base = Pose::from_pos([0.5, 0.0, 0.8]);
        let out = p.apply(&base);
        assert!((out.pos[0] - 0.6).abs() < 1e-6 && (out.pos[1] + 0.05).abs() < 1e-6);
        assert!((out.pos[2] - 0.8).abs() < 1e-6);
        let expected = Pose {
            pos: out.pos,
            quat: [
                0.0,
                0.0,
                (0.25f32 * std::f32::consts::PI).sin(),
                (0.25f32 * std::f32::consts::PI).cos(),
            ],
        };
        assert!(out.distance(&expected).1 < 1e-4);
    }
}
