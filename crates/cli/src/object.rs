//! `dexfly object add`: what `POST /objects` and its `prepare_object` job do, offline: the mesh
//! checked (format, caps, units, scale, volume), decomposed into convex hulls, drop-tested and
//! replayed under the grasp and lift seeds; the catalog entry goes to `--out` as
//! `<id>.json` (the `prepared.json` a worker writes), the figures to stdout.

use std::path::PathBuf;
use std::str::FromStr;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use dexfly_core::{Category, ObjectId, Task};
use dexfly_mesh::{Format, Limits, Units};
use dexfly_sim::catalog::{Catalog, Mass, ObjectProperties, ObjectSpec};
use dexfly_sim::custom::{Decomposition, Prepared, prepare};
use dexfly_sim::seed::record_seed;
use dexfly_sim::world::SimConfig;
use serde_json::json;
use sha2::Digest;

#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Check, decompose and drop-test a mesh; write its catalog entry.
    Add(AddArgs),
}

#[derive(Parser, Debug)]
pub struct AddArgs {
    /// The mesh file: .obj, .stl or .ply.
    file: PathBuf,
    /// A name for people; the id is made from it unless `--id` is given.
    #[arg(long)]
    name: String,
    /// The catalog id ([a-z0-9_], at most 64).
    #[arg(long)]
    id: Option<String>,
    /// ball, box, can, bottle, produce, cup or irregular.
    #[arg(long)]
    category: String,
    /// Comma-separated: grasp, lift, handover.
    #[arg(long, value_delimiter = ',', required = true)]
    tasks: Vec<Task>,
    /// Total mass (kg); or `--density-kg-m3`.
    #[arg(
        long,
        conflicts_with = "density_kg_m3",
        required_unless_present = "density_kg_m3"
    )]
    mass_kg: Option<f32>,
    #[arg(long)]
    density_kg_m3: Option<f32>,
    #[arg(long, default_value_t = 0.8)]
    friction: f32,
    #[arg(long, default_value_t = 0.1)]
    restitution: f32,
    /// The file's length unit: m, cm, mm, in.
    #[arg(long, default_value = "m")]
    units: String,
    /// obj, stl, ply or glb (default: from the file name).
    #[arg(long)]
    format: Option<String>,
    /// `smoke` decomposes coarsely (seconds); `paper` (default) with the default settings.
    #[arg(long, default_value = "paper")]
    preset: String,
    /// Where the entry goes (`<id>.json`).
    #[arg(long, default_value = "objects")]
    out: PathBuf,
    #[arg(long)]
    json: bool,
}

/// The catalog entries `dexfly object add` wrote (`<id>.json`, a prepared object), as given to
/// `--object-file`.
pub fn entries(files: &[PathBuf]) -> Result<Vec<ObjectSpec>> {
    files
        .iter()
        .map(|f| {
            let bytes = std::fs::read(f).with_context(|| format!("reading {}", f.display()))?;
            let p: Prepared = serde_json::from_slice(&bytes).with_context(|| {
                format!(
                    "{} is not an object entry of `dexfly object add`",
                    f.display()
                )
            })?;
            Ok(p.object)
        })
        .collect()
}

pub fn run(cmd: Cmd) -> Result<()> {
    match cmd {
        Cmd::Add(a) => add(a),
    }
}

fn add(a: AddArgs) -> Result<()> {
    let t0 = Instant::now();
    let format = match &a.format {
        Some(f) => Format::from_str(f)?,
        None => a
            .file
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(Format::from_file_name)
            .with_context(|| {
                format!(
                    "{}: cannot tell the format from the name; give --format obj|stl|ply|glb",
                    a.file.display()
                )
            })?,
    };
    let units = Units::from_str(&a.units)?;
    let category = Category::from_str(&a.category)?;
    if a.tasks.contains(&Task::Pour) {
        bail!(
            "pour needs a container the balls stay in (the catalog's cups and bowls); use grasp, lift or handover"
        );
    }
    let bytes = std::fs::read(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    let (mesh, report) = dexfly_mesh::load(&bytes, format, units, &Limits::default())
        .with_context(|| format!("{} refused", a.file.display()))?;
    let id = match &a.id {
        Some(id) => ObjectId::parse(id)?,
        None => ObjectId::parse(key_from_name(&a.name).as_str())
            .with_context(|| format!("no id can be made from the name {:?}; give --id", a.name))?,
    };
    let props = ObjectProperties {
        name: a.name.clone(),
        category,
        mass: match (a.mass_kg, a.density_kg_m3) {
            (Some(m), _) => Mass::Kg(m),
            (None, Some(d)) => Mass::DensityKgM3(d),
            (None, None) => bail!("give --mass-kg or --density-kg-m3"),
        },
        friction: a.friction,
        restitution: a.restitution,
        color: [0.85, 0.35, 0.25, 1.0],
        tasks: a.tasks.clone(),
    };
    let decomposition = match a.preset.as_str() {
        "smoke" => Decomposition::smoke(),
        "paper" | "quick" => Decomposition::default(),
        other => bail!("unknown preset {other:?} (smoke or paper)"),
    };
    let cat = Catalog::bundled()?;
    let seeds = [Task::Grasp, Task::Lift]
        .into_iter()
        .filter(|t| props.tasks.contains(t))
        .map(|t| record_seed(&cat, t, 0, SimConfig::default()))
        .collect::<Result<Vec<_>, _>>()?;
    let refs: Vec<_> = seeds.iter().collect();
    let mut prepared = prepare(&cat, id.clone(), &mesh, &props, &decomposition, &refs)?;
    prepared.object.source = Some(dexfly_core::ObjectSource {
        upload_id: None,
        version: 1,
        mesh_sha256: hex::encode(sha2::Sha256::digest(&bytes)),
    });
    let path = a.out.join(format!("{id}.json"));
    if prepared.rest.rests {
        dexfly_infra::fs::write_json(&path, &prepared)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let wall_s = t0.elapsed().as_secs_f64();
    let r = &prepared.rest;
    println!(
        "{id}: {} triangles, {:.1} × {:.1} × {:.1} cm, {} → {} convex hulls ({} points), {:.1} cm³, {:.3} kg ({:.0} kg/m³)",
        report.triangles,
        report.extents_m[0] * 100.0,
        report.extents_m[1] * 100.0,
        report.extents_m[2] * 100.0,
        if report.closed {
            "closed"
        } else {
            "open surface"
        },
        prepared.hull_count,
        prepared.hull_points,
        prepared.volume_m3 * 1e6,
        prepared.mass_kg,
        prepared.density_kg_m3
    );
    println!(
        "drop test: {} (moved {:.2} cm, turned {:.1}°, {:.3} m/s after 1 s)",
        if r.rests { "rests" } else { "DOES NOT REST" },
        r.horizontal_m * 100.0,
        r.angle_deg,
        r.speed_m_s
    );
    for s in &prepared.seeds {
        println!(
            "{} seed replayed on it: {} in {} steps",
            s.task,
            if s.success { "success" } else { "failure" },
            s.steps
        );
    }
    if prepared.rest.rests {
        println!("catalog entry: {} ({wall_s:.1} s)", path.display());
    }
    if a.json {
        println!("{}", {
            let mut f = prepared.figures();
            if let Some(m) = f.as_object_mut() {
                m.insert("path".into(), json!(path));
                m.insert("mesh".into(), json!(report));
                m.insert("wall_s".into(), json!(wall_s));
            }
            f
        });
    }
    if !r.rests {
        bail!(
            "{id} does not rest as given on the table (nothing written): turn the mesh to an orientation it rests in"
        );
    }
    Ok(())
}

/// The name as an id: lowercase letters and digits, anything else as one `_`.
fn key_from_name(name: &str) -> String {
    let mut key = String::new();
    for c in name.chars().flat_map(char::to_lowercase) {
        if c.is_ascii_lowercase() || c.is_ascii_digit() {
            key.push(c);
        } else if !key.ends_with('_') && !key.is_empty() {
            key.push('_');
        }
    }
    key.trim_end_matches('_').chars().take(64).collect()
}
