//! The application: shared state, the `/api/v1` router with its OpenAPI document, the docs page,
//! `/healthz` and the dashboard's static files.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::{DefaultBodyLimit, State};
use axum::middleware;
use axum::response::IntoResponse;
use dexfly_store::Store;
use tokio::sync::watch;
use tower_http::services::ServeDir;
use tower_http::trace::TraceLayer;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_swagger_ui::SwaggerUi;

use crate::error::ApiError;
use crate::{
    auth, datasets, environments, failures, frames, imports, jobs, live, objects, openapi, replay,
    seeds, teleop,
};

/// Settings the handlers need.
#[derive(Debug, Clone)]
pub struct Settings {
    pub data_dir: PathBuf,
    pub web_dir: PathBuf,
    pub max_upload_bytes: u64,
    /// Also require a token for reads.
    pub auth_reads: bool,
    /// How often an SSE stream polls the event log.
    pub sse_poll: Duration,
    /// Requests one token may have in flight at once (429 past it).
    pub max_inflight_per_token: usize,
    /// An API request not answered (response headers sent) by then is dropped with a 408:
    /// a stalled upload's temp file goes with it. Streamed bodies (downloads, SSE) are not cut.
    pub request_timeout: Duration,
}

/// State shared by every handler (cheap to clone).
#[derive(Debug, Clone)]
pub struct AppState {
    pub store: Store,
    pub settings: Arc<Settings>,
    /// Flips to true on shutdown so long-lived SSE streams end and the server can drain.
    pub shutdown: watch::Receiver<bool>,
    /// Requests in flight per token id (see `auth::require_token`).
    pub inflight: Arc<std::sync::Mutex<std::collections::HashMap<i64, usize>>>,
    /// Rendered camera images and recently parsed files (`frames.rs`).
    pub frames: Arc<frames::FrameCache>,
    /// The live teleop sessions' sockets (`live.rs`).
    pub live: Arc<live::Bridges>,
}

impl AppState {
    /// Resolves a path stored relative to the data directory, refusing anything that escapes it.
    pub fn data_path(&self, rel: &str) -> Result<PathBuf, ApiError> {
        dexfly_infra::fs::under(&self.settings.data_dir, rel)
            .ok_or_else(|| ApiError::Internal(format!("stored path {rel:?} is not relative")))
    }
}

/// The `/api/v1` routes and their OpenAPI document (paths prefixed with `/api/v1`), completed by
/// [`openapi::complete`].
pub fn api(state: &AppState) -> (Router<AppState>, utoipa::openapi::OpenApi) {
    let api = OpenApiRouter::<AppState>::new()
        .merge(seeds::router())
        .merge(teleop::router())
        .merge(live::router())
        .merge(jobs::router())
        .merge(datasets::router())
        .merge(failures::router())
        .merge(imports::router())
        .merge(replay::router())
        .merge(frames::router())
        .merge(environments::router())
        .merge(objects::router())
        .fallback(api_not_found)
        .layer(middleware::from_fn_with_state(
            state.clone(),
            auth::require_token,
        ))
        // Our own cap (streamed, counted) governs uploads; this only bounds buffered bodies.
        .layer(DefaultBodyLimit::max(
            usize::try_from(state.settings.max_upload_bytes).unwrap_or(usize::MAX),
        ))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            request_timeout,
        ));
    let (router, doc) = OpenApiRouter::with_openapi(openapi::ApiDoc::openapi())
        .nest("/api/v1", api)
        .split_for_parts();
    (router, openapi::complete(doc, state.settings.auth_reads))
}

/// The whole service.
pub fn router(state: AppState) -> Router {
    let (api, openapi) = api(&state);
    let web_root = Arc::new(
        std::fs::canonicalize(&state.settings.web_dir)
            .unwrap_or_else(|_| state.settings.web_dir.clone()),
    );
    let web = tower::ServiceBuilder::new()
        .layer(middleware::from_fn_with_state(web_root, confine_to_web_dir))
        .service(ServeDir::new(&state.settings.web_dir).append_index_html_on_directories(true));
    Router::new()
        .route("/healthz", axum::routing::get(healthz))
        .merge(api)
        .merge(SwaggerUi::new("/api/v1/docs").url("/api/v1/openapi.json", openapi))
        .fallback_service(web)
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}

/// Bounds the time to a response: the handler (and the upload it is reading) is dropped past
/// `Settings::request_timeout`, and the client gets a JSON 408.
async fn request_timeout(
    State(st): State<AppState>,
    req: axum::extract::Request,
    next: middleware::Next,
) -> axum::response::Response {
    let limit = st.settings.request_timeout;
    let (method, uri) = (req.method().clone(), req.uri().path().to_owned());
    match tokio::time::timeout(limit, next.run(req)).await {
        Ok(resp) => resp,
        Err(_) => {
            tracing::warn!(%method, path = %uri, limit_s = limit.as_secs_f64(), "request timed out");
            ApiError::request_timeout(limit.as_secs_f64()).into_response()
        }
    }
}

/// ServeDir refuses `..` but follows symlinks: a link inside web/ must not serve what it points
/// at outside. The decoded request path is resolved the way the file system will; anything that
/// lands outside the (canonical) web directory is a 404.
async fn confine_to_web_dir(
    State(root): State<Arc<PathBuf>>,
    req: axum::extract::Request,
    next: middleware::Next,
) -> axum::response::Response {
    let decoded = percent_encoding::percent_decode_str(req.uri().path()).decode_utf8_lossy();
    let rel = decoded.trim_start_matches('/');
    if !rel.is_empty()
        && let Ok(real) = tokio::fs::canonicalize(root.join(rel)).await
        && !real.starts_with(root.as_path())
    {
        return axum::http::StatusCode::NOT_FOUND.into_response();
    }
    next.run(req).await
}

async fn api_not_found(uri: axum::http::Uri) -> ApiError {
    ApiError::not_found(format!("route {}", uri.path()))
}

async fn healthz(State(st): State<AppState>) -> Result<impl IntoResponse, ApiError> {
    st.store.ping().await?;
    Ok(axum::Json(serde_json::json!({ "status": "ok" })))
}
