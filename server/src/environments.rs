//! The environment catalog (E) as the dashboard shows it: the twelve entries of
//! `assets/environments.json` (compiled in, as the simulator compiles them in) and a thumbnail
//! of each, the bundled grasp seed's first step drawn in that environment's look. The server
//! reads the file itself rather than through `dexfly-sim`, which would link rapier.

use std::sync::LazyLock;

use axum::Json;
use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::Response;
use dexfly_core::{EnvId, Look};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, ErrorBody};
use crate::extract::{ApiPath, ApiQuery};
use crate::frames::{self, Loaded};

/// `assets/environments.json`, compiled in once, by the renderer.
pub use dexfly_render::ENVIRONMENTS_JSON;
/// The reference scene of the thumbnails: the bundled grasp seed.
pub(crate) const REFERENCE_SEED: &[u8] = include_bytes!("../../assets/seeds/grasp.mcap");
/// The layout version of `environments.json` this build reads.
const FORMAT_VERSION: u32 = 1;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_environments))
        .routes(routes!(environment_thumbnail))
}

/// One environment of the catalog (E): table height and friction for physics, the look
/// (lighting, ambient light, table and background colour and texture) for the cameras.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct Environment {
    pub id: u32,
    pub name: String,
    /// World z of the table's top surface (m).
    pub table_height_m: f32,
    pub table_friction: f32,
    /// `{table_color, table_texture, background_color, background_texture, lighting, ambient}`
    /// as in `assets/environments.json`.
    #[schema(value_type = Object)]
    pub look: Look,
}

#[derive(Debug, Deserialize)]
struct EnvironmentsFile {
    format_version: u32,
    environments: Vec<Environment>,
}

/// Parses and checks the catalog; the message names the entry.
fn parse(json: &str) -> Result<Vec<Environment>, String> {
    let file: EnvironmentsFile =
        serde_json::from_str(json).map_err(|e| format!("environments.json: {e}"))?;
    if file.format_version != FORMAT_VERSION {
        return Err(format!(
            "environments.json: format_version {}, this build reads {FORMAT_VERSION}",
            file.format_version
        ));
    }
    for (i, e) in file.environments.iter().enumerate() {
        if e.id as usize != i {
            return Err(format!("environment {i} has id {}", e.id));
        }
        e.look
            .validate()
            .map_err(|m| format!("environment {}: look.{m}", e.id))?;
    }
    Ok(file.environments)
}

static CATALOG: LazyLock<Vec<Environment>> = LazyLock::new(|| {
    parse(ENVIRONMENTS_JSON).expect("assets/environments.json is checked by the tests")
});

/// The catalog, in id order.
pub fn all() -> &'static [Environment] {
    &CATALOG
}

/// The look of environment `env`, if the catalog has it.
pub fn look(env: EnvId) -> Option<&'static Look> {
    CATALOG.get(env.0 as usize).map(|e| &e.look)
}

/// The reference scene, parsed once.
static REFERENCE: LazyLock<Result<std::sync::Arc<Loaded>, String>> = LazyLock::new(|| {
    dexfly_dataset::read_bytes(REFERENCE_SEED)
        .map_err(|e| e.to_string())
        .and_then(|t| Loaded::new(t).map_err(|e| e.to_string()))
        .map(std::sync::Arc::new)
});

/// The twelve environments the flywheel varies (E), with their looks.
#[utoipa::path(get, path = "/environments", tag = "environments",
    responses((status = 200, body = Vec<Environment>)))]
async fn list_environments() -> Json<&'static [Environment]> {
    Json(all())
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ThumbnailQuery {
    /// Width and height in pixels (default 224).
    #[param(minimum = 8, maximum = 1024)]
    size: Option<u32>,
}

/// A thumbnail of the environment: the bundled grasp seed at step 0 from its task's default
/// camera (`front`, with the environment's camera jitter), in the environment's look.
/// Cached; the ETag changes with the catalogs.
#[utoipa::path(get, path = "/environments/{id}/thumbnail.png", tag = "environments",
    params(("id" = i64, Path), ThumbnailQuery),
    responses((status = 200, content_type = "image/png", body = Vec<u8>),
              (status = 304, description = "`If-None-Match` names the image's ETag"),
              (status = 404, body = ErrorBody)))]
async fn environment_thumbnail(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<ThumbnailQuery>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let env = u32::try_from(id)
        .ok()
        .filter(|&i| (i as usize) < all().len())
        .map(EnvId)
        .ok_or_else(|| ApiError::not_found(format!("environment {id}")))?;
    let size = frames::image_size(q.size)?;
    let key = format!("env/{}/{size}", env.0);
    frames::cached_png(&st, &key, &headers, move || {
        let scene = REFERENCE
            .as_ref()
            .map_err(|e| ApiError::internal("reading the bundled grasp seed", e))?;
        let camera = frames::default_camera(scene.traj.meta.task)?;
        frames::render_png(scene, 0, &camera, size, env)
    })
    .await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_catalog_parses_with_twelve_valid_looks() {
        let envs = parse(ENVIRONMENTS_JSON).unwrap();
        assert_eq!(envs.len(), 12);
        assert!(envs.iter().all(|e| !e.name.is_empty()));
        assert!(REFERENCE.is_ok(), "{:?}", REFERENCE.as_ref().err());
        // f32 fields print as written (0.74, not 0.7400000095367432).
        let text = serde_json::to_string(&envs[1]).unwrap();
        assert!(text.contains("\"table_height_m\":0.74"), "{text}");
        assert!(text.contains("\"kind\":\"wood\""), "{text}");
    }

    #[test]
    fn a_bad_catalog_is_refused_with_the_entry_named() {
        let mut v: serde_json::Value = serde_json::from_str(ENVIRONMENTS_JSON).unwrap();
        v["environments"][2]["look"]["ambient"] = serde_json::json!(3.0);
        let e = parse(&v.to_string()).unwrap_err();
        assert!(e.contains("environment 2") && e.contains("ambient"), "{e}");
        v["format_version"] = serde_json::json!(2);
        assert!(
            parse(&v.to_string())
                .unwrap_err()
                .contains("format_version")
        );
    }
}
