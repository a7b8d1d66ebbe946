//! What the object catalog (O) holds: shape families, geometry in the body frame, mass,
//! surface and which tasks use an object, each checked when the catalog loads.

pub use dexfly_core::Category;
use dexfly_core::{ObjectId, Task};
use serde::{Deserialize, Serialize};

use super::checks::{check, positive, unit_interval};

/// Most hulls an uploaded object's decomposition may have (each is a collider part).
pub const MAX_HULLS: usize = 64;

/// Wall count of a container when the catalog does not give one (DESIGN: a cup of 10 walls).
pub const DEFAULT_CONTAINER_SEGMENTS: u32 = 10;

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
    Cuboid {
        half_extents: [f32; 3],
    },
    Sphere {
        radius: f32,
    },
    Cylinder {
        radius: f32,
        half_height: f32,
    },
    ConvexHull {
        points: Vec<[f32; 3]>,
    },
    /// An uploaded mesh's convex decomposition (`crate::custom`): the union of these hulls,
    /// one compound collider.
    Hulls {
        hulls: Vec<Vec<[f32; 3]>>,
    },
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
            Geometry::ConvexHull { points } => points_aabb(points.iter()),
            Geometry::Hulls { hulls } => points_aabb(hulls.iter().flatten()),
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
            Geometry::ConvexHull { .. }
            | Geometry::Hulls { .. }
            | Geometry::Cup(_)
            | Geometry::Bowl(_) => crate::objects::collider_shape(self)
                .map_or(0.0, |(_, s)| s.mass_properties(1.0).mass()),
        }
    }

    pub fn container(&self) -> Option<&Container> {
        match self {
            Geometry::Cup(c) | Geometry::Bowl(c) => Some(c),
            _ => None,
        }
    }
}

/// How an object's mass is stated: in total, or as a density over its volume.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mass {
    Kg(f32),
    DensityKgM3(f32),
}

/// What a user states about an object besides its shape (an upload's form).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectProperties {
    pub name: String,
    pub category: Category,
    pub mass: Mass,
    pub friction: f32,
    pub restitution: f32,
    /// RGBA in 0..1.
    pub color: [f32; 4],
    pub tasks: Vec<Task>,
}

fn points_aabb<'a>(points: impl Iterator<Item = &'a [f32; 3]>) -> ([f32; 3], [f32; 3]) {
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
    /// What the 3D view and the cameras draw instead of the colliders (an uploaded object's
    /// own surface, decimated to [`crate::custom::RENDER_MAX_TRIANGLES`], in the body frame).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub render_mesh: Option<dexfly_mesh::Mesh>,
    /// The upload and preparation it came from; absent for the catalog's own objects.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<dexfly_core::ObjectSource>,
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

    /// This object with its friction and its mass (given mass or density, whichever the
    /// catalog states) scaled: an evaluation episode's perturbed copy (`perturb.rs`).
    pub fn scaled(&self, friction_scale: f32, mass_scale: f32) -> ObjectSpec {
        ObjectSpec {
            friction: self.friction * friction_scale,
            given_mass_kg: self.given_mass_kg.map(|m| m * mass_scale),
            given_density_kg_m3: self.given_density_kg_m3.map(|d| d * mass_scale),
            ..self.clone()
        }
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

impl ObjectSpec {
    /// Fills in what is derived at load (the solid volume) and checks the object; the message
    /// names what is wrong.
    /// An object built outside the catalog files (an upload, `crate::custom`): its size is
    /// the geometry's largest extent; checked as the catalog checks its own.
    pub fn new(
        id: ObjectId,
        geometry: Geometry,
        props: &ObjectProperties,
    ) -> Result<ObjectSpec, String> {
        let size_m = geometry.extents().into_iter().fold(0.0, f32::max);
        let (given_mass_kg, given_density_kg_m3) = match props.mass {
            Mass::Kg(m) => (Some(m), None),
            Mass::DensityKgM3(d) => (None, Some(d)),
        };
        let mut o = ObjectSpec {
            id,
            name: props.name.clone(),
            category: props.category,
            geometry,
            size_m,
            given_density_kg_m3,
            given_mass_kg,
            friction: props.friction,
            restitution: props.restitution,
            color: props.color,
            tasks: props.tasks.clone(),
            volume_m3: 0.0,
            render_mesh: None,
            source: None,
        };
        o.prepare()?;
        Ok(o)
    }

    pub(super) fn prepare(&mut self) -> Result<(), String> {
        self.volume_m3 = self.geometry.volume_m3();
        validate(self)
    }
}

fn validate(o: &ObjectSpec) -> Result<(), String> {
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
        Geometry::Hulls { hulls } => {
            check(!hulls.is_empty() && hulls.len() <= MAX_HULLS, || {
                format!(
                    "a decomposition needs 1..={MAX_HULLS} hulls, got {}",
                    hulls.len()
                )
            })?;
            for (k, points) in hulls.iter().enumerate() {
                check(points.len() >= 4, || {
                    format!("hull {k} needs at least 4 points, got {}", points.len())
                })?;
                check(points.iter().flatten().all(|v| v.is_finite()), || {
                    format!("hull {k}: points must be finite")
                })?;
            }
            let volume = o.volume_m3();
            check(volume > 1e-9, || {
                format!("the hulls span no volume ({volume} m³)")
            })?;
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
        // A mug or a scanned cup may be a cup for similarity; pour still needs a container.
        Geometry::Hulls { .. } => o.category != Category::Bowl,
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
