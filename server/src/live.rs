//! Live teleop sessions (issue 21): `POST /teleop/sessions` opens one as a `teleop` job when a
//! worker's live lane has a free slot (a 503 `no_live_worker` at once otherwise); the browser
//! and the worker each open a WebSocket here and this module bridges them: the worker dials
//! out (`/teleop/sessions/{id}/worker?key=…`, the key stored with the session), the browser
//! comes with its token (`/teleop/sessions/{id}/ws?token=…`, or the Authorization header). The
//! server checks every browser message with `dexfly_teleop::live::ClientMsg::parse` before the
//! worker sees it, tells the worker when a browser comes and goes (a reconnect within 10 s
//! keeps the episode), and adds its own `status` messages; it never simulates anything.

use std::collections::HashMap;
use std::str::FromStr;
use std::sync::Mutex;
use std::time::Duration;

use axum::Json;
use axum::extract::State;
use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::Response;
use dexfly_core::Task;
use dexfly_store::spec::{JobKind, JobPayload, Preset, TELEOP_IDLE_S, TeleopOverrides};
use dexfly_store::{Job, JobStatus, now_ms};
use dexfly_teleop::live::ClientMsg;
use futures_util::{SinkExt, StreamExt};
use rand::RngCore;
use serde::{Deserialize, Serialize};
use serde_json::json;
use tokio::sync::mpsc;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, Code, ErrorBody};
use crate::extract::{ApiJson, ApiPath, ApiQuery};

pub fn router() -> OpenApiRouter<AppState> {
    // The two sockets are not REST operations and stay out of the OpenAPI document; their
    // protocol is `docs/teleop.md`'s.
    OpenApiRouter::new()
        .routes(routes!(open_session))
        .routes(routes!(get_session))
        .route(
            "/teleop/sessions/{id}/ws",
            axum::routing::get(browser_socket),
        )
        .route(
            "/teleop/sessions/{id}/worker",
            axum::routing::get(worker_socket),
        )
}

/// The sockets of each session in progress.
#[derive(Debug, Default)]
pub struct Bridges {
    inner: Mutex<HashMap<i64, Bridge>>,
}

#[derive(Debug, Default)]
struct Bridge {
    worker: Option<mpsc::UnboundedSender<String>>,
    /// The attached browser (a generation number, so a replaced socket does not detach its
    /// successor when it closes).
    browser: Option<(u64, mpsc::UnboundedSender<String>)>,
    generation: u64,
}

impl Bridges {
    fn with<R>(&self, id: i64, f: impl FnOnce(&mut Bridge) -> R) -> R {
        let mut map = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let r = f(map.entry(id).or_default());
        if map
            .get(&id)
            .is_some_and(|b| b.worker.is_none() && b.browser.is_none())
        {
            map.remove(&id);
        }
        r
    }

    fn to_worker(&self, id: i64, text: String) -> bool {
        self.with(id, |b| {
            b.worker.as_ref().is_some_and(|w| w.send(text).is_ok())
        })
    }

    fn to_browser(&self, id: i64, text: String) {
        self.with(id, |b| {
            if let Some((_, tx)) = &b.browser {
                let _ = tx.send(text);
            }
        });
    }

    /// Whether a worker and a browser are attached to session `id`.
    pub fn attached(&self, id: i64) -> (bool, bool) {
        let map = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        map.get(&id).map_or((false, false), |b| {
            (b.worker.is_some(), b.browser.is_some())
        })
    }
}

fn status_msg(state: &str, message: &str) -> String {
    json!({ "type": "status", "state": state, "message": message }).to_string()
}

/// What a live session is opened for.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionRequest {
    /// grasp, pour, lift or handover.
    pub task: String,
    /// The scenario's object: a built-in id or an upload's key (default: the task's seed
    /// object).
    #[serde(default)]
    pub object: Option<String>,
    /// The scenario's environment (default 0).
    #[serde(default, deserialize_with = "crate::jobs::int64_opt")]
    pub env: Option<i64>,
    /// The scenario's pose (default 0).
    #[serde(default, deserialize_with = "crate::jobs::int64_opt")]
    pub pose: Option<i64>,
    /// Seconds without operator activity before the session ends (5–3600, default 120).
    #[serde(default, deserialize_with = "crate::jobs::int64_opt")]
    pub idle_s: Option<i64>,
}

/// A live session: its job and the socket the browser opens.
#[derive(Debug, Serialize, ToSchema)]
pub struct Session {
    pub id: i64,
    pub job: Job,
    /// The browser's WebSocket (add `?token=…`).
    pub socket: String,
    pub worker_attached: bool,
    pub browser_attached: bool,
}

fn session_of(st: &AppState, job: Job) -> Session {
    let (w, b) = st.live.attached(job.id);
    Session {
        id: job.id,
        socket: format!("/api/v1/teleop/sessions/{}/ws", job.id),
        job,
        worker_attached: w,
        browser_attached: b,
    }
}

/// The pose catalog (`assets/poses.json`), parsed once.
static POSES: std::sync::LazyLock<serde_json::Value> = std::sync::LazyLock::new(|| {
    serde_json::from_str(include_str!("../../assets/poses.json")).unwrap_or_default()
});

/// Poses of `task` in the catalog.
fn pose_count(task: Task) -> usize {
    POSES["pose_sets"][task.as_str()]
        .as_array()
        .map_or(0, Vec::len)
}

fn invalid(message: impl Into<String>) -> ApiError {
    ApiError::new(Code::InvalidOverrides, message)
}

/// Open a live teleop session; a worker's live lane takes it at once.
#[utoipa::path(post, path = "/teleop/sessions", tag = "teleop", request_body = SessionRequest,
    responses(
        (status = 201, description = "Opened; connect the browser to `socket`", body = Session),
        (status = 422, description = "`unknown_task`, `invalid_overrides` (object, env, pose, idle_s)", body = ErrorBody),
        (status = 503, description = "`no_live_worker`: no worker has a free live slot now", body = ErrorBody),
    ),
    security(("bearer" = [])))]
async fn open_session(
    State(st): State<AppState>,
    ApiJson(req): ApiJson<SessionRequest>,
) -> ApiResult<(StatusCode, Json<Session>)> {
    let task =
        Task::from_str(&req.task).map_err(|e| ApiError::new(Code::UnknownTask, e.to_string()))?;
    let envs = crate::environments::all().len() as i64;
    let env = req.env.unwrap_or(0);
    if !(0..envs).contains(&env) {
        return Err(invalid(format!(
            "env {env}: the catalog has environments 0–{}",
            envs - 1
        )));
    }
    let poses = pose_count(task) as i64;
    let pose = req.pose.unwrap_or(0);
    if !(0..poses).contains(&pose) {
        return Err(invalid(format!(
            "pose {pose}: {task} has poses 0–{}",
            poses.saturating_sub(1)
        )));
    }
    let idle_s = req.idle_s.unwrap_or(i64::from(TELEOP_IDLE_S));
    if !(5..=3600).contains(&idle_s) {
        return Err(invalid(format!("idle_s {idle_s} is outside 5–3600")));
    }
    if let Some(key) = &req.object {
        let o = crate::objects::find(&st, key).await.map_err(|_| {
            invalid(format!(
                "object {key:?} is neither a built-in id nor an upload"
            ))
        })?;
        if !o.tasks.iter().any(|t| t == task.as_str()) {
            return Err(invalid(format!(
                "object {key:?} is not used for {task} (its tasks: {})",
                o.tasks.join(", ")
            )));
        }
    }
    let payload = JobPayload {
        task,
        seed_ids: Vec::new(),
        preset: Preset::default(),
        // In range (checked above), so the casts are exact.
        overrides: serde_json::to_value(TeleopOverrides {
            object: req.object,
            env: env as u32,
            pose: pose as u32,
            idle_s: idle_s as u32,
        })
        .map_err(|e| ApiError::internal("encoding a payload", e))?,
    };
    let mut key = [0u8; 24];
    rand::rng().fill_bytes(&mut key);
    let key = hex::encode(key);
    let payload =
        serde_json::to_value(&payload).map_err(|e| ApiError::internal("encoding a payload", e))?;
    match st
        .store
        .teleop()
        .open_session(task.as_str(), &payload, &key, now_ms())
        .await?
    {
        Ok(job) => {
            tracing::info!(job = job.id, %task, "live session opened");
            Ok((StatusCode::CREATED, Json(session_of(&st, job))))
        }
        Err(c) => Err(ApiError::new(
            Code::NoLiveWorker,
            if c.workers == 0 {
                "no worker with a live lane is running: start one (dexfly-worker --server URL; \
                 it takes sessions unless --live-slots 0) and try again"
                    .to_string()
            } else {
                format!(
                    "every live slot is taken: {} worker(s) up with {} slot(s), {} session(s) \
                     open; try again when one ends",
                    c.workers, c.slots, c.sessions
                )
            },
        )),
    }
}

async fn teleop_job(st: &AppState, id: i64) -> ApiResult<Job> {
    match st.store.jobs().get(id).await? {
        Some(j) if j.kind == JobKind::Teleop => Ok(j),
        _ => Err(ApiError::not_found(format!("teleop session {id}"))),
    }
}

/// A live session: its job and whether the worker and a browser are attached.
#[utoipa::path(get, path = "/teleop/sessions/{id}", tag = "teleop", params(("id" = i64, Path)),
    responses((status = 200, body = Session), (status = 404, description = "`not_found`", body = ErrorBody)))]
async fn get_session(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<Session>> {
    let job = teleop_job(&st, id).await?;
    Ok(Json(session_of(&st, job)))
}

#[derive(Debug, Deserialize)]
pub struct SocketQuery {
    /// The API token (browsers cannot set headers on a WebSocket).
    token: Option<String>,
}

#[derive(Debug, Deserialize)]
pub struct WorkerQuery {
    /// The session's worker key (the worker reads it from the store).
    key: Option<String>,
}

fn not_a_socket(e: WebSocketUpgradeRejection) -> ApiError {
    ApiError::bad_request(format!(
        "this route is a WebSocket (`Upgrade: websocket`; see docs/teleop.md): {e}"
    ))
}

fn ended(job: &Job) -> bool {
    !matches!(job.status, JobStatus::Queued | JobStatus::Running)
}

/// The browser's socket of a session (JSON text messages, `docs/teleop.md`): 401 without a
/// live token, 404 for no such session, 409 `session_ended` once it has ended.
async fn browser_socket(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<SocketQuery>,
    headers: HeaderMap,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> ApiResult<Response> {
    let ws = ws.map_err(not_a_socket)?;
    let token = q.token.or_else(|| {
        headers
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .map(|t| t.trim().to_string())
    });
    let Some(token) = token.filter(|t| !t.is_empty()) else {
        return Err(ApiError::unauthorized());
    };
    if st.store.tokens().verify(&token).await?.is_none() {
        return Err(ApiError::unauthorized());
    }
    let job = teleop_job(&st, id).await?;
    if ended(&job) {
        return Err(session_ended(&job));
    }
    Ok(ws
        .max_message_size(dexfly_teleop::live::MAX_CLIENT_MSG_BYTES * 2)
        .on_upgrade(move |socket| browser_loop(st, id, socket)))
}

fn session_ended(job: &Job) -> ApiError {
    ApiError::new(
        Code::SessionEnded,
        format!(
            "teleop session {} has ended ({}{})",
            job.id,
            job.status,
            job.error
                .as_deref()
                .map(|e| format!(": {e}"))
                .unwrap_or_default()
        ),
    )
}

/// Sends `out` on `sink`; false when the bridge's channel closed or the socket is gone.
async fn forward(
    sink: &mut futures_util::stream::SplitSink<WebSocket, Message>,
    out: Option<String>,
) -> bool {
    match out {
        Some(text) => sink.send(Message::text(text)).await.is_ok(),
        None => false,
    }
}

async fn browser_loop(st: AppState, id: i64, socket: WebSocket) {
    let (mut sink, mut stream) = socket.split();
    let (tx, mut rx) = mpsc::unbounded_channel::<String>();
    let generation = st.live.with(id, |b| {
        b.generation += 1;
        b.browser = Some((b.generation, tx));
        b.generation
    });
    let notify = json!({ "type": "browser_connected" }).to_string();
    if !st.live.to_worker(id, notify) {
        let _ = sink
            .send(Message::text(status_msg(
                "waiting_for_worker",
                "waiting for the worker to attach",
            )))
            .await;
    }
    let mut poll = tokio::time::interval(Duration::from_millis(500));
    let mut shutdown = st.shutdown.clone();
    loop {
        tokio::select! {
            m = stream.next() => match m {
                Some(Ok(Message::Text(t))) => match ClientMsg::parse(&t) {
                    Ok(_) => {
                        if !st.live.to_worker(id, t.to_string()) {
                            let _ = sink.send(Message::text(status_msg(
                                "waiting_for_worker", "the worker is not attached: input dropped"))).await;
                        }
                    }
                    Err(e) => {
                        let _ = sink.send(Message::text(
                            json!({ "type": "error", "message": format!("message refused: {e}") }).to_string(),
                        )).await;
                    }
                },
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => {}
            },
            // `None`: replaced by a newer socket of the same session.
            out = rx.recv() => if !forward(&mut sink, out).await { break },
            _ = poll.tick() => {
                // A session whose job ended without the worker (it failed before attaching,
                // its lease expired) says so instead of leaving the browser waiting.
                if !st.live.attached(id).0
                    && let Ok(Some(job)) = st.store.jobs().get(id).await
                    && ended(&job)
                {
                    let msg = session_ended(&job).to_string();
                    let _ = sink.send(Message::text(status_msg("ended", &msg))).await;
                    break;
                }
            }
            _ = shutdown.changed() => break,
        }
    }
    let _ = sink.close().await;
    let mine = st.live.with(id, |b| {
        let mine = b.browser.as_ref().is_some_and(|(g, _)| *g == generation);
        if mine {
            b.browser = None;
        }
        mine
    });
    if mine {
        st.live
            .to_worker(id, json!({ "type": "browser_gone" }).to_string());
    }
}

/// The worker's socket of a session (it dials out; the key is the session's).
async fn worker_socket(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<WorkerQuery>,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> ApiResult<Response> {
    let ws = ws.map_err(not_a_socket)?;
    let job = teleop_job(&st, id).await?;
    let stored = st.store.teleop().worker_key(id).await?;
    let given = q.key.unwrap_or_default();
    let same = stored.is_some_and(|k| {
        k.len() == given.len()
            && k.bytes()
                .zip(given.bytes())
                .fold(0, |a, (x, y)| a | (x ^ y))
                == 0
    });
    if !same {
        return Err(ApiError::new(
            Code::Unauthorized,
            "the worker socket needs the session's key",
        ));
    }
    if ended(&job) {
        return Err(session_ended(&job));
    }
    Ok(ws.on_upgrade(move |socket| worker_loop(st, id, socket)))
}

async fn worker_loop(st: AppState, id: i64, socket: WebSocket) {
    let (mut sink, mut stream) = socket.split();
    let (tx, mut rx) = mpsc::unbounded_channel::<String>();
    let browser_there = st.live.with(id, |b| {
        b.worker = Some(tx);
        b.browser.is_some()
    });
    if browser_there {
        st.live
            .to_worker(id, json!({ "type": "browser_connected" }).to_string());
    }
    st.live
        .to_browser(id, status_msg("worker_attached", "the worker is attached"));
    let mut shutdown = st.shutdown.clone();
    loop {
        tokio::select! {
            m = stream.next() => match m {
                Some(Ok(Message::Text(t))) => st.live.to_browser(id, t.to_string()),
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => {}
            },
            out = rx.recv() => if !forward(&mut sink, out).await { break },
            _ = shutdown.changed() => break,
        }
    }
    st.live.with(id, |b| b.worker = None);
    st.live
        .to_browser(id, status_msg("worker_gone", "the worker left the session"));
}
