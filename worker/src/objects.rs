//! `prepare_object`: an uploaded mesh made a catalog object (`dexfly_sim::custom::prepare`:
//! convex decomposition, mass, the drop test, the seeds replayed on it). The entry is written
//! to `objects/<id>/v<version>/prepared.json` and registered on the object row when the job
//! finishes; an object the checks refuse is `rejected` with the reason in words.

use std::str::FromStr;

use anyhow::{Context, Result};
use dexfly_core::{Category, ObjectId, Task};
use dexfly_mesh::{Format, Limits, Units};
use dexfly_sim::catalog::{Catalog, Mass, ObjectProperties, ObjectSpec};
use dexfly_sim::custom::{Decomposition, prepare};
use dexfly_sim::seed::record_seed;
use dexfly_sim::world::SimConfig;
use dexfly_store::spec::{Preset, Stage};
use dexfly_store::{JobPayload, ObjectPrepared, Progress, UserObject};
use serde_json::json;

use crate::jobs::{JobCtx, JobOutput};

/// The bundled catalog with the uploaded objects among `named` appended (in the order named),
/// read from their prepared entries. Only named uploads join: a job that names none sees the
/// built-in catalog unchanged, so its samplers draw what they drew before any upload. A named
/// upload that is not `ready` is refused with its status (and reason).
pub fn catalog_with(ctx: &JobCtx, named: &[String]) -> Result<Catalog> {
    let cat = Catalog::bundled().context("loading the bundled catalogs")?;
    cat.with_objects(uploaded(ctx, named)?)
        .context("adding the uploaded objects")
}

/// The prepared entries of the uploads among `named`, in the order named (built-in ids and
/// unknown names are skipped: the catalog answers for them). A named upload that is not
/// `ready` is refused with its status and reason.
pub fn uploaded(ctx: &JobCtx, named: &[String]) -> Result<Vec<ObjectSpec>> {
    let mut extra = Vec::new();
    for name in named {
        let Some(o) = ctx.uploads.iter().find(|o| o.object_key == name.trim()) else {
            continue; // a built-in id, or unknown: the catalog says which
        };
        if o.status != "ready" {
            anyhow::bail!(
                "object {} is {}{}: only ready objects can be used",
                o.object_key,
                o.status,
                o.reason
                    .as_deref()
                    .map(|r| format!(" ({r})"))
                    .unwrap_or_default()
            );
        }
        let rel = o
            .prepared_path
            .as_deref()
            .with_context(|| format!("object {} has no prepared entry", o.object_key))?;
        let bytes =
            std::fs::read(ctx.data_dir.join(rel)).with_context(|| format!("reading {rel}"))?;
        let p: dexfly_sim::custom::Prepared =
            serde_json::from_slice(&bytes).with_context(|| format!("parsing {rel}"))?;
        extra.push(p.object);
    }
    Ok(extra)
}

/// The tasks whose seed is replayed on a new object (the single-arm pick-ups).
const SEED_CHECK_TASKS: [Task; 2] = [Task::Grasp, Task::Lift];

pub fn run(ctx: &JobCtx) -> Result<JobOutput> {
    let obj = ctx
        .object
        .as_ref()
        .context("a prepare_object job without its object")?;
    let payload: JobPayload =
        serde_json::from_value(ctx.job.payload.clone()).context("reading the job payload")?;
    let t0 = std::time::Instant::now();
    let step = |done: i64, what: &str| {
        ctx.report(Progress {
            stage: Stage::PrepareObject,
            iteration: None,
            done,
            total: 2,
            detail: json!({ "object_id": obj.id, "step": what }),
        });
    };
    step(0, "decomposition, drop test and seed replays");
    let bytes = std::fs::read(ctx.data_dir.join(&obj.mesh_path))
        .with_context(|| format!("reading the mesh of object {}", obj.id))?;
    let format = Format::from_str(&obj.format).map_err(anyhow::Error::msg)?;
    let units = Units::from_str(&obj.units).map_err(anyhow::Error::msg)?;
    // Checked at the upload already; read the same way again.
    let (mesh, _) = dexfly_mesh::load(&bytes, format, units, &Limits::default())
        .context("reading the stored mesh")?;
    let props = properties(obj)?;
    let id = ObjectId::parse(&obj.object_key).map_err(anyhow::Error::msg)?;
    let cat = Catalog::bundled().context("loading the bundled catalogs")?;
    let mut seeds = Vec::new();
    for task in SEED_CHECK_TASKS {
        if props.tasks.contains(&task) {
            seeds.push(
                record_seed(&cat, task, 0, SimConfig::default()).context("recording the seed")?,
            );
        }
    }
    let decomposition = match payload.preset {
        Preset::Smoke => Decomposition::smoke(),
        _ => Decomposition::default(),
    };
    let seed_refs: Vec<_> = seeds.iter().collect();
    let mut prepared = match prepare(&cat, id, &mesh, &props, &decomposition, &seed_refs) {
        Ok(p) => p,
        // The object itself cannot be made (no solid part, implausible density, …): rejected.
        Err(dexfly_sim::Error::Object(reason)) => return Ok(rejected(ctx, obj, reason, t0)),
        Err(e) => return Err(e).context("preparing the object"),
    };
    step(1, "writing the catalog entry");
    // Every trajectory on it records the upload and this preparation's version.
    prepared.object.source = Some(dexfly_core::ObjectSource {
        upload_id: Some(obj.id),
        version: u32::try_from(obj.version).unwrap_or(u32::MAX),
        mesh_sha256: obj.upload.sha256.clone(),
    });
    let reason = (!prepared.rest.rests).then(|| {
        format!(
            "it does not rest as uploaded: on the table it moved {:.1} cm and turned {:.0}° in one second (at most {:.0} cm and {:.0}°); upload it in an orientation it rests in",
            prepared.rest.horizontal_m * 100.0,
            prepared.rest.angle_deg,
            dexfly_sim::custom::REST_MAX_HORIZONTAL_M * 100.0,
            dexfly_sim::custom::REST_MAX_ANGLE_DEG,
        )
    });
    let rel = format!("objects/{}/v{}/prepared.json", obj.id, obj.version);
    dexfly_infra::fs::write_json(&ctx.data_dir.join(&rel), &prepared)
        .with_context(|| format!("writing {rel}"))?;
    let wall_s = t0.elapsed().as_secs_f64();
    tracing::info!(
        object = obj.id,
        hulls = prepared.hull_count,
        ready = reason.is_none(),
        wall_s,
        "object prepared"
    );
    Ok(JobOutput {
        result: {
            let mut r = prepared.figures();
            if let Some(m) = r.as_object_mut() {
                m.insert("kind".into(), json!("prepare_object"));
                m.insert("object_id".into(), json!(obj.id));
                m.insert("object_key".into(), json!(obj.object_key));
                m.insert("ready".into(), json!(reason.is_none()));
                m.insert("reason".into(), json!(reason));
                m.insert("wall_s".into(), json!(wall_s));
            }
            r
        },
        object_prepared: Some(ObjectPrepared {
            object_id: obj.id,
            ready: reason.is_none(),
            reason,
            hull_count: prepared.hull_count as i64,
            volume_m3: f64::from(prepared.volume_m3),
            mass_kg: f64::from(prepared.mass_kg),
            prepared_path: rel,
        }),
        ..Default::default()
    })
}

fn rejected(ctx: &JobCtx, obj: &UserObject, reason: String, t0: std::time::Instant) -> JobOutput {
    tracing::info!(job = ctx.job.id, object = obj.id, %reason, "object rejected");
    JobOutput {
        result: json!({
            "kind": "prepare_object",
            "object_id": obj.id,
            "object_key": obj.object_key,
            "ready": false,
            "reason": reason,
            "wall_s": t0.elapsed().as_secs_f64(),
        }),
        object_prepared: Some(ObjectPrepared {
            object_id: obj.id,
            ready: false,
            reason: Some(reason),
            hull_count: 0,
            volume_m3: 0.0,
            mass_kg: 0.0,
            prepared_path: String::new(),
        }),
        ..Default::default()
    }
}

fn properties(o: &UserObject) -> Result<ObjectProperties> {
    let mass = match (o.mass_kg, o.density_kg_m3) {
        (Some(m), _) => Mass::Kg(m as f32),
        (None, Some(d)) => Mass::DensityKgM3(d as f32),
        (None, None) => anyhow::bail!("object {} states neither mass nor density", o.id),
    };
    let tasks = o
        .tasks
        .iter()
        .map(|t| Task::from_str(t).map_err(anyhow::Error::msg))
        .collect::<Result<Vec<_>>>()?;
    Ok(ObjectProperties {
        name: o.name.clone(),
        category: Category::from_str(&o.category).map_err(anyhow::Error::msg)?,
        mass,
        friction: o.friction as f32,
        restitution: o.restitution as f32,
        color: colour(o.id),
        tasks,
    })
}

/// A colour per object, from a small palette (the viewer tells uploads apart).
fn colour(id: i64) -> [f32; 4] {
    const PALETTE: [[f32; 4]; 6] = [
        [0.85, 0.35, 0.25, 1.0],
        [0.25, 0.55, 0.85, 1.0],
        [0.35, 0.7, 0.35, 1.0],
        [0.85, 0.7, 0.2, 1.0],
        [0.6, 0.4, 0.75, 1.0],
        [0.3, 0.7, 0.7, 1.0],
    ];
    PALETTE[id.rem_euclid(PALETTE.len() as i64) as usize]
}
