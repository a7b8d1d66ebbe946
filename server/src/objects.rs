//! Objects (issue 25): `GET /objects` lists the built-in catalog (`assets/objects.json`,
//! compiled in, read without `dexfly-sim`) and the uploaded objects in one list; `POST
//! /objects` takes a mesh (OBJ, STL, PLY or GLB: the raw body with its media type, or the first
//! file of a multipart form), checks it at the edge with `dexfly-mesh` (format, caps, units,
//! scale, volume) and the stated properties, stores it and queues its `prepare_object` job
//! (202). Every refusal is a 4xx naming the problem, and leaves nothing stored.

use std::collections::BTreeSet;
use std::str::FromStr;
use std::sync::LazyLock;

use axum::Json;
use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::Response;
use dexfly_core::{Category, Task};
use dexfly_mesh::{Format, Limits, Units};
use dexfly_store::spec::Preset;
use dexfly_store::{Job, NewObject, UserObject, now_ms};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, Code, ErrorBody};
use crate::extract::{ApiPath, ApiQuery};
use crate::files;
use crate::seeds::{Upload, is_multipart, receive};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(upload_object, list_objects))
        .routes(routes!(get_object))
        .routes(routes!(object_mesh))
}

/// `assets/objects.json`, compiled in as the simulator compiles it in.
const OBJECTS_JSON: &str = include_str!("../../assets/objects.json");

/// One entry of the object catalog: built in, or uploaded (then with its upload and its
/// preparation).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct CatalogObject {
    /// The id scenarios and jobs name it by (`tennis_ball`, `u3_mug`).
    pub key: String,
    pub name: String,
    pub category: String,
    pub tasks: Vec<String>,
    /// `builtin` or `uploaded`.
    pub source: String,
    /// `ready` for built-in objects; an upload's preparation status otherwise.
    pub status: String,
    pub version: i64,
    /// The largest extent (m).
    pub size_m: f64,
    /// Stated, or (uploads) once prepared the decomposition's.
    pub mass_kg: Option<f64>,
    /// Uploaded objects: the upload and its preparation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub upload: Option<UserObject>,
}

#[derive(Debug, Deserialize)]
struct ObjectsFile {
    objects: Vec<BuiltinObject>,
}

#[derive(Debug, Deserialize)]
struct BuiltinObject {
    id: String,
    name: String,
    category: String,
    tasks: Vec<String>,
    size_m: f64,
    mass_kg: Option<f64>,
}

static BUILTIN: LazyLock<Vec<CatalogObject>> = LazyLock::new(|| {
    let file: ObjectsFile = match serde_json::from_str(OBJECTS_JSON) {
        Ok(f) => f,
        Err(e) => {
            // Tested at build time (`builtin_catalog_parses`): never in a release.
            tracing::error!(error = %e, "assets/objects.json does not parse");
            return Vec::new();
        }
    };
    file.objects
        .into_iter()
        .map(|o| CatalogObject {
            key: o.id,
            name: o.name,
            category: o.category,
            tasks: o.tasks,
            source: "builtin".into(),
            status: "ready".into(),
            version: 1,
            size_m: o.size_m,
            mass_kg: o.mass_kg,
            upload: None,
        })
        .collect()
});

fn uploaded_entry(o: UserObject) -> CatalogObject {
    CatalogObject {
        key: o.object_key.clone(),
        name: o.name.clone(),
        category: o.category.clone(),
        tasks: o.tasks.clone(),
        source: "uploaded".into(),
        status: o.status.clone(),
        version: o.version,
        size_m: o.extents_m.iter().copied().fold(0.0, f64::max),
        mass_kg: o.prepared_mass_kg.or(o.mass_kg),
        upload: Some(o),
    }
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct UploadQuery {
    /// A name for people (1–80 characters); the catalog key is `u<id>_<name>`.
    name: Option<String>,
    /// ball, box, can, bottle, produce, cup or irregular (bowls are pour targets only).
    category: Option<String>,
    /// Comma-separated: grasp, lift, handover (pour needs the catalog's containers).
    tasks: Option<String>,
    /// Total mass (kg, 0.005–5); or give `density_kg_m3`.
    mass_kg: Option<f64>,
    /// Density (kg/m³, 5–12 000); or give `mass_kg`.
    density_kg_m3: Option<f64>,
    /// Coulomb friction, 0.05–2 (default 0.8).
    friction: Option<f64>,
    /// 0–0.5 (default 0.1).
    restitution: Option<f64>,
    /// The file's length unit: m (default), cm, mm, in.
    units: Option<String>,
    /// obj, stl, ply or glb, when neither the media type nor the file name says.
    format: Option<String>,
    /// `smoke` prepares coarsely (tests); anything else with the default decomposition.
    preset: Option<String>,
}

/// The multipart form of an upload (the schema only: the handler reads the form as a stream).
#[derive(Debug, ToSchema)]
#[allow(dead_code)]
pub struct MeshForm {
    /// The mesh file (`.obj`, `.stl`, `.ply` or `.glb`).
    #[schema(value_type = String, format = Binary)]
    file: Vec<u8>,
}

/// An accepted upload: the object (status `pending`) and its preparation job.
#[derive(Debug, Serialize, ToSchema)]
pub struct ObjectAccepted {
    pub object: CatalogObject,
    pub job: Job,
}

/// What the query states, checked.
struct Stated {
    name: String,
    category: Category,
    tasks: Vec<Task>,
    mass_kg: Option<f64>,
    density_kg_m3: Option<f64>,
    friction: f64,
    restitution: f64,
    units: Units,
    preset: Preset,
}

fn invalid(message: impl Into<String>) -> ApiError {
    ApiError::new(Code::InvalidObject, message)
}

fn in_range(v: f64, lo: f64, hi: f64, what: &str, unit: &str) -> ApiResult<f64> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(invalid(format!(
            "{what} {v}{unit} is outside {lo}–{hi}{unit}"
        )))
    }
}

fn stated(q: &UploadQuery) -> ApiResult<Stated> {
    let name = q.name.as_deref().map(str::trim).unwrap_or_default();
    if name.is_empty() || name.chars().count() > 80 || name.chars().any(char::is_control) {
        return Err(invalid("`name` is required: 1–80 printable characters"));
    }
    let category = q
        .category
        .as_deref()
        .ok_or_else(|| invalid("`category` is required"))?;
    let category = Category::from_str(category).map_err(|e| invalid(e.to_string()))?;
    if category == Category::Bowl {
        return Err(invalid(
            "a bowl is only a pour target, and pour uses the catalog's containers: choose another category",
        ));
    }
    let mut tasks = Vec::new();
    let mut seen = BTreeSet::new();
    for t in q
        .tasks
        .as_deref()
        .unwrap_or_default()
        .split(',')
        .map(str::trim)
    {
        if t.is_empty() {
            continue;
        }
        let task =
            Task::from_str(t).map_err(|e| ApiError::new(Code::UnknownTask, e.to_string()))?;
        if task == Task::Pour {
            return Err(invalid(
                "pour needs a container the balls stay in (the catalog's cups and bowls); an uploaded mesh may be used for grasp, lift and handover",
            ));
        }
        if seen.insert(task) {
            tasks.push(task);
        }
    }
    if tasks.is_empty() {
        return Err(invalid(
            "`tasks` is required: a comma-separated list of grasp, lift, handover",
        ));
    }
    let (mass_kg, density_kg_m3) = match (q.mass_kg, q.density_kg_m3) {
        (Some(m), None) => (Some(in_range(m, 0.005, 5.0, "mass_kg", " kg")?), None),
        (None, Some(d)) => (
            None,
            Some(in_range(d, 5.0, 12_000.0, "density_kg_m3", " kg/m³")?),
        ),
        _ => return Err(invalid("give exactly one of `mass_kg` and `density_kg_m3`")),
    };
    let units = match q.units.as_deref() {
        None => Units::M,
        Some(u) => Units::from_str(u).map_err(|e| invalid(e.to_string()))?,
    };
    let preset = match q.preset.as_deref() {
        None => Preset::Paper,
        Some(p) => p
            .parse::<Preset>()
            .map_err(|e| ApiError::new(Code::UnknownPreset, e.to_string()))?,
    };
    Ok(Stated {
        name: name.to_owned(),
        category,
        tasks,
        mass_kg,
        density_kg_m3,
        friction: in_range(q.friction.unwrap_or(0.8), 0.05, 2.0, "friction", "")?,
        restitution: in_range(q.restitution.unwrap_or(0.1), 0.0, 0.5, "restitution", "")?,
        units,
        preset,
    })
}

fn mesh_error(e: dexfly_mesh::Error) -> ApiError {
    use dexfly_mesh::Error as E;
    let code = match &e {
        E::UnknownFormat(_) => Code::UnsupportedMediaType,
        E::UnknownUnits(_) => Code::InvalidObject,
        E::TooManyBytes { .. } => Code::PayloadTooLarge,
        E::Empty | E::TooMany { .. } | E::Malformed { .. } | E::NonFinite { .. } => {
            Code::InvalidMesh
        }
        E::OutOfScale { .. } => Code::ObjectOutOfScale,
        E::ZeroVolume(_) => Code::ZeroVolume,
    };
    ApiError::new(code, e.to_string())
}

/// The mesh's format: `?format=`, else the media type, else the file name's extension. When
/// none says, `unknown` is the code: 415 for a raw body, 422 (`invalid_mesh`) for a multipart
/// file (the form itself is a supported media type).
fn format_of(
    explicit: Option<&str>,
    media: Option<&str>,
    file_name: Option<&str>,
    unknown: Code,
) -> ApiResult<Format> {
    if let Some(f) = explicit {
        return Format::from_str(f).map_err(mesh_error);
    }
    media
        .and_then(Format::from_media_type)
        .or_else(|| file_name.and_then(Format::from_file_name))
        .ok_or_else(|| {
            ApiError::new(
                unknown,
                "cannot tell the mesh's format: send it as model/obj, model/stl, model/ply or model/gltf-binary, as a multipart file named .obj, .stl, .ply or .glb, or give ?format=",
            )
        })
}

/// Upload an object's mesh; its preparation job makes it a catalog entry.
#[utoipa::path(
    post,
    path = "/objects",
    tag = "objects",
    params(UploadQuery),
    request_body(
        description = "The mesh: the raw body with its media type, or the first file field of a multipart form",
        content(
            (Vec<u8> = "model/obj"),
            (Vec<u8> = "model/stl"),
            (Vec<u8> = "model/ply"),
            (Vec<u8> = "model/gltf-binary"),
            (MeshForm = "multipart/form-data"),
        )
    ),
    responses(
        (status = 202, description = "Stored (status `pending`); its `prepare_object` job is queued", body = ObjectAccepted),
        (status = 400, description = "`bad_request`: a malformed multipart form, or one without a file field", body = ErrorBody),
        (status = 413, description = "`payload_too_large`: larger than `--max-upload-bytes`", body = ErrorBody),
        (status = 415, description = "`unsupported_media_type`: not OBJ, STL, PLY or GLB", body = ErrorBody),
        (status = 422, description = "`invalid_mesh`, `object_out_of_scale`, `zero_volume`, `invalid_object`, `unknown_task`, `unknown_preset`", body = ErrorBody),
        (status = 507, description = "`insufficient_storage`: the disk is full; nothing was stored", body = ErrorBody),
    ),
    security(("bearer" = []))
)]
async fn upload_object(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<UploadQuery>,
    req: Request,
) -> ApiResult<(StatusCode, Json<ObjectAccepted>)> {
    let s = stated(&q)?;
    let cap = st.settings.max_upload_bytes;
    // A raw body names its format by its media type: refused before it is read.
    let raw_format = if is_multipart(req.headers()) {
        None
    } else {
        let media = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok());
        Some(format_of(
            q.format.as_deref(),
            media,
            None,
            Code::UnsupportedMediaType,
        )?)
    };
    let Upload {
        tmp,
        size,
        sha256,
        content_type,
        file_name,
    } = receive(&st, req, ".mesh").await?;
    let format = match raw_format {
        Some(f) => f,
        None => format_of(
            q.format.as_deref(),
            content_type.as_deref(),
            file_name.as_deref(),
            Code::InvalidMesh,
        )?,
    };

    // Parse at the edge: a mesh in metres that the simulator can take, or a typed refusal.
    let path = tmp.path().to_owned();
    let units = s.units;
    let limits = Limits {
        max_bytes: cap,
        ..Limits::default()
    };
    let (_, report) = tokio::task::spawn_blocking(move || {
        let bytes = std::fs::read(&path)?;
        Ok::<_, std::io::Error>(dexfly_mesh::load(&bytes, format, units, &limits))
    })
    .await
    .map_err(|e| ApiError::internal("checking the upload", e))?
    .map_err(|e| ApiError::io("reading the upload back", e))?
    .map_err(mesh_error)?;
    if let (Some(m), Some(v)) = (s.mass_kg, report.volume_m3) {
        let density = m / v;
        if !(5.0..=12_000.0).contains(&density) {
            return Err(invalid(format!(
                "{m} kg in the mesh's {:.1} cm³ is {density:.0} kg/m³, outside 5–12 000 kg/m³ (check the units and the mass)",
                v * 1e6
            )));
        }
    }
    let rel = format!("objects/meshes/{sha256}.{format}");
    files::persist(tmp, &st.settings.data_dir.join(&rel)).await?;
    let (object, job) = st
        .store
        .objects()
        .create(
            &NewObject {
                name: s.name,
                category: s.category.as_str().into(),
                tasks: s.tasks.iter().map(|t| t.as_str().to_owned()).collect(),
                mass_kg: s.mass_kg,
                density_kg_m3: s.density_kg_m3,
                friction: s.friction,
                restitution: s.restitution,
                format: format.as_str().into(),
                units: units.as_str().into(),
                mesh_path: rel,
                size_bytes: size as i64,
                sha256,
                vertices: report.vertices as i64,
                triangles: report.triangles as i64,
                extents_m: report.extents_m.map(f64::from),
                closed: report.closed,
                mesh_volume_m3: report.volume_m3,
            },
            s.preset,
            now_ms(),
        )
        .await?;
    tracing::info!(object = object.id, key = %object.object_key, triangles = report.triangles, "object stored");
    Ok((
        StatusCode::ACCEPTED,
        Json(ObjectAccepted {
            object: uploaded_entry(object),
            job,
        }),
    ))
}

/// Every object: the built-in catalog, then the uploads (oldest first).
#[utoipa::path(get, path = "/objects", tag = "objects",
    responses((status = 200, body = Vec<CatalogObject>)))]
async fn list_objects(State(st): State<AppState>) -> ApiResult<Json<Vec<CatalogObject>>> {
    Ok(Json(all(&st.store).await?))
}

/// The built-in catalog, then the uploads (oldest first).
async fn all(store: &dexfly_store::Store) -> ApiResult<Vec<CatalogObject>> {
    let mut all = BUILTIN.clone();
    all.extend(
        store
            .objects()
            .list(i64::MAX, 0)
            .await?
            .into_iter()
            .map(uploaded_entry),
    );
    Ok(all)
}

/// Every object's category by key: the built-in catalog and the uploads.
pub(crate) async fn categories(
    store: &dexfly_store::Store,
) -> ApiResult<std::collections::HashMap<String, String>> {
    Ok(all(store)
        .await?
        .into_iter()
        .map(|o| (o.key, o.category))
        .collect())
}

pub(crate) async fn find(st: &AppState, key: &str) -> ApiResult<CatalogObject> {
    if let Some(o) = BUILTIN.iter().find(|o| o.key == key) {
        return Ok(o.clone());
    }
    st.store
        .objects()
        .by_key(key)
        .await?
        .map(uploaded_entry)
        .ok_or_else(|| ApiError::not_found(format!("object {key:?}")))
}

/// One object by its key.
#[utoipa::path(get, path = "/objects/{key}", tag = "objects", params(("key" = String, Path)),
    responses((status = 200, body = CatalogObject), (status = 404, description = "`not_found`", body = ErrorBody)))]
async fn get_object(
    State(st): State<AppState>,
    ApiPath(key): ApiPath<String>,
) -> ApiResult<Json<CatalogObject>> {
    Ok(Json(find(&st, &key).await?))
}

/// An uploaded object's mesh as uploaded (Range and ETag supported).
#[utoipa::path(get, path = "/objects/{key}/mesh", tag = "objects", params(("key" = String, Path)),
    responses((status = 200, content_type = "application/octet-stream", body = Vec<u8>),
              (status = 206, description = "The `Range` asked for"),
              (status = 304, description = "`If-None-Match` names the file's ETag (its SHA-256)"),
              (status = 404, description = "`not_found`: no such object, or a built-in one (no file)", body = ErrorBody)))]
async fn object_mesh(
    State(st): State<AppState>,
    ApiPath(key): ApiPath<String>,
    headers: HeaderMap,
) -> ApiResult<Response<Body>> {
    let o = find(&st, &key).await?;
    let up = o
        .upload
        .ok_or_else(|| ApiError::not_found(format!("a mesh file of built-in object {key:?}")))?;
    let path = st.data_path(&up.mesh_path)?;
    files::serve(path, &up.sha256, &format!("{key}.{}", up.format), &headers).await
}

#[cfg(test)]
mod tests {
    #[test]
    fn builtin_catalog_parses() {
        assert!(super::BUILTIN.len() > 100, "{}", super::BUILTIN.len());
        assert!(super::BUILTIN.iter().any(|o| o.key == "tennis_ball"));
    }
}
