//! The HTTP layer's one error type. Every error a client can see carries a [`Code`], and
//! [`Code::status`] is the one table from code to HTTP status; the body is always
//! `{ "code", "message" }` ([`ErrorBody`], whose schema in the OpenAPI document lists every code).
//! 5xx errors are logged here, once, and their details never reach the client.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// The stable `code` of an error response. The variant fixes the HTTP status ([`Code::status`]);
/// it serialises as its snake_case name (`Code::NotMcap` is `"not_mcap"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Code {
    /// 400: the request does not parse (JSON, query, path id, multipart form).
    BadRequest,
    /// 401: no `Authorization: Bearer <token>` naming a live token.
    Unauthorized,
    /// 404: no such record or route.
    NotFound,
    /// 408: the request was not answered within the server's request timeout.
    RequestTimeout,
    /// 409: the job has already ended (cancel).
    JobFinished,
    /// 409: the run an evaluate job names has not succeeded (yet).
    RunNotFinished,
    /// 409: a socket asked of a teleop session that has ended.
    SessionEnded,
    /// 409: a dataset that a queued or running job uses cannot be deleted (the message names
    /// the jobs).
    DatasetInUse,
    /// 413: the upload is larger than the server's cap.
    PayloadTooLarge,
    /// 415: a JSON body sent without `Content-Type: application/json`.
    UnsupportedMediaType,
    /// 422: the upload ends before the MCAP file does.
    TruncatedFile,
    /// 422: the upload is empty or not an MCAP file.
    NotMcap,
    /// 422: an MCAP file that is not a valid trajectory.
    InvalidTrajectory,
    /// 422: a seed (or run) of another task than the one asked for.
    TaskMismatch,
    /// 422: not one of the tasks (grasp, pour, lift, handover).
    UnknownTask,
    /// 422: a job kind that requests may not queue (replay_seed).
    UnsupportedKind,
    /// 422: not one of the presets.
    UnknownPreset,
    /// 422: no seed with that id, or no seed named where one is needed.
    UnknownSeed,
    /// 422: an evaluate job's `run_job` is not a flywheel or baseline job.
    UnknownJob,
    /// 422: an export job's `dataset_id` names no dataset.
    UnknownDataset,
    /// 422: the kind's overrides (or its number of seeds) do not validate.
    InvalidOverrides,
    /// 422: not one of the archive formats.
    UnsupportedFormat,
    /// 422: an export (or a contact sheet) of a dataset without trajectories.
    EmptyDataset,
    /// 422: not one of the cameras the trajectory's task may render.
    UnknownCamera,
    /// 422: a camera frame past the trajectory's last step.
    StepOutOfRange,
    /// 422: a stored file that cannot be drawn: no frame poses recorded, or an environment
    /// without a look in the catalog.
    NotRenderable,
    /// 422: a mesh upload that does not parse, holds no triangles, a non-finite coordinate or
    /// more triangles than the cap (`POST /objects`).
    InvalidMesh,
    /// 422: an object too large or too small for the hand and the table (check the units).
    ObjectOutOfScale,
    /// 422: a flat mesh, or a closed one enclosing (almost) no volume.
    ZeroVolume,
    /// 422: an object's stated properties (name, category, tasks, mass, friction) do not fit.
    InvalidObject,
    /// 422: a hand-tracking recording that does not parse or that the task cannot use: the
    /// message names the frame, hand, joint or field (wrong units, too short, a hand missing).
    InvalidRecording,
    /// 422: a job's `callback_url` that is not an http(s) URL with a host, or a
    /// `callback_secret` of the wrong length or characters.
    InvalidCallback,
    /// 422: a derived dataset request whose fields do not fit its operation, or a selection
    /// naming a value its parent does not have.
    InvalidDerivation,
    /// 422: a derivation that would make an empty dataset (nothing matches the selection; a
    /// split of fewer than two scenarios).
    EmptySelection,
    /// 422: an import whose features do not fit this project's layout: the message names the
    /// first mismatching feature (`observation.state: 57 dimensions, …`).
    ImportMismatch,
    /// 422: an import upload that is neither an HDF5 file nor a tar of a LeRobot dataset, a
    /// damaged tar, a task the layouts cannot tell apart, or an episode out of range.
    InvalidImport,
    /// 429: the token already has its maximum of requests in flight.
    TooManyRequests,
    /// 500: anything else; the details are in the server log only.
    Internal,
    /// 503: no worker's live lane has a free slot for a teleop session now.
    NoLiveWorker,
    /// 507: out of disk space; nothing was stored.
    InsufficientStorage,
}

impl Code {
    /// Every code, for the tests and the document's checks.
    pub const ALL: [Code; 40] = [
        Code::BadRequest,
        Code::Unauthorized,
        Code::NotFound,
        Code::RequestTimeout,
        Code::JobFinished,
        Code::RunNotFinished,
        Code::SessionEnded,
        Code::DatasetInUse,
        Code::PayloadTooLarge,
        Code::UnsupportedMediaType,
        Code::TruncatedFile,
        Code::NotMcap,
        Code::InvalidTrajectory,
        Code::TaskMismatch,
        Code::UnknownTask,
        Code::UnsupportedKind,
        Code::UnknownPreset,
        Code::UnknownSeed,
        Code::UnknownJob,
        Code::UnknownDataset,
        Code::InvalidOverrides,
        Code::UnsupportedFormat,
        Code::EmptyDataset,
        Code::UnknownCamera,
        Code::StepOutOfRange,
        Code::NotRenderable,
        Code::InvalidMesh,
        Code::ObjectOutOfScale,
        Code::ZeroVolume,
        Code::InvalidObject,
        Code::InvalidRecording,
        Code::InvalidCallback,
        Code::InvalidDerivation,
        Code::EmptySelection,
        Code::ImportMismatch,
        Code::InvalidImport,
        Code::TooManyRequests,
        Code::Internal,
        Code::NoLiveWorker,
        Code::InsufficientStorage,
    ];

    /// The code table: the HTTP status of each code.
    pub const fn status(self) -> StatusCode {
        use Code::*;
        match self {
            BadRequest => StatusCode::BAD_REQUEST,
            Unauthorized => StatusCode::UNAUTHORIZED,
            NotFound => StatusCode::NOT_FOUND,
            RequestTimeout => StatusCode::REQUEST_TIMEOUT,
            JobFinished | RunNotFinished | SessionEnded | DatasetInUse => StatusCode::CONFLICT,
            PayloadTooLarge => StatusCode::PAYLOAD_TOO_LARGE,
            UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            TruncatedFile | NotMcap | InvalidTrajectory | TaskMismatch | UnknownTask
            | UnsupportedKind | UnknownPreset | UnknownSeed | UnknownJob | UnknownDataset
            | InvalidOverrides | UnsupportedFormat | EmptyDataset | UnknownCamera
            | StepOutOfRange | NotRenderable | InvalidMesh | ObjectOutOfScale | ZeroVolume
            | InvalidObject | InvalidRecording | InvalidCallback | InvalidDerivation
            | EmptySelection | ImportMismatch | InvalidImport => StatusCode::UNPROCESSABLE_ENTITY,
            TooManyRequests => StatusCode::TOO_MANY_REQUESTS,
            Internal => StatusCode::INTERNAL_SERVER_ERROR,
            NoLiveWorker => StatusCode::SERVICE_UNAVAILABLE,
            InsufficientStorage => StatusCode::INSUFFICIENT_STORAGE,
        }
    }

    /// The snake_case name (what the body's `code` holds).
    pub fn name(self) -> String {
        match serde_json::to_value(self) {
            Ok(serde_json::Value::String(s)) => s,
            _ => format!("{self:?}"),
        }
    }
}

/// The JSON body of every error response.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct ErrorBody {
    pub code: Code,
    pub message: String,
}

#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// An error the client is told about: its code fixes the status, the message is sent as is.
    #[error("{message}")]
    Client { code: Code, message: String },
    #[error(transparent)]
    Store(#[from] dexfly_store::StoreError),
    /// A 500 whose text goes to the log only.
    #[error("{0}")]
    Internal(String),
}

impl ApiError {
    /// An error with `code` and a message for the client. `Code::Internal` is logged, not sent.
    pub fn new(code: Code, message: impl Into<String>) -> Self {
        match code {
            Code::Internal => ApiError::Internal(message.into()),
            code => ApiError::Client {
                code,
                message: message.into(),
            },
        }
    }

    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new(Code::BadRequest, message)
    }

    pub fn unauthorized() -> Self {
        Self::new(
            Code::Unauthorized,
            "this request needs `Authorization: Bearer <token>` with a live token",
        )
    }

    /// `what` not found (`"seed 3"`).
    pub fn not_found(what: impl std::fmt::Display) -> Self {
        Self::new(Code::NotFound, format!("{what} not found"))
    }

    pub fn payload_too_large(max: u64) -> Self {
        Self::new(
            Code::PayloadTooLarge,
            format!("the upload is larger than the cap of {max} bytes"),
        )
    }

    pub fn too_many_requests(limit: usize) -> Self {
        Self::new(
            Code::TooManyRequests,
            format!(
                "this token already has {limit} requests in flight; retry when one has finished"
            ),
        )
    }

    pub fn request_timeout(secs: f64) -> Self {
        Self::new(
            Code::RequestTimeout,
            format!(
                "the request took longer than the server's timeout of {secs} s and was \
                 abandoned; nothing was stored"
            ),
        )
    }

    pub fn internal(context: &str, e: impl std::fmt::Display) -> Self {
        ApiError::Internal(format!("{context}: {e}"))
    }

    /// A failed file operation: out of space (ENOSPC, EDQUOT, or EFBIG past the process's file
    /// size limit) is the client's 507 to retry later, anything else a 500.
    pub fn io(context: &str, e: std::io::Error) -> Self {
        use std::io::ErrorKind::{FileTooLarge, QuotaExceeded, StorageFull};
        match e.kind() {
            StorageFull | QuotaExceeded | FileTooLarge => {
                tracing::warn!(error = %e, "{context}: out of space");
                Self::new(
                    Code::InsufficientStorage,
                    format!(
                        "{context}: the server is out of disk space; nothing was stored, retry \
                         once space is freed"
                    ),
                )
            }
            _ => ApiError::internal(context, e),
        }
    }

    pub fn code(&self) -> Code {
        match self {
            ApiError::Client { code, .. } => *code,
            ApiError::Store(_) | ApiError::Internal(_) => Code::Internal,
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let code = self.code();
        let status = code.status();
        let message = if code == Code::Internal {
            tracing::error!(error = %self, "request failed");
            "internal server error (details are in the server log)".to_string()
        } else {
            self.to_string()
        };
        let mut resp = (status, Json(ErrorBody { code, message })).into_response();
        if status == StatusCode::UNAUTHORIZED {
            resp.headers_mut().insert(
                axum::http::header::WWW_AUTHENTICATE,
                axum::http::HeaderValue::from_static("Bearer"),
            );
        }
        resp
    }
}

pub type ApiResult<T> = Result<T, ApiError>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_has_its_name_and_a_status_of_its_class() {
        let mut names = std::collections::HashSet::new();
        for code in Code::ALL {
            let name = code.name();
            assert!(
                name.chars().all(|c| c.is_ascii_lowercase() || c == '_'),
                "{name}"
            );
            assert!(names.insert(name.clone()), "{name} twice");
            let s = code.status();
            assert!(s.is_client_error() || s.is_server_error(), "{name}: {s}");
        }
        assert_eq!(Code::NotMcap.name(), "not_mcap");
        assert_eq!(Code::InsufficientStorage.status().as_u16(), 507);
    }

    #[tokio::test]
    async fn a_500_sends_no_details() {
        for e in [
            ApiError::internal("opening /secret/path", "EACCES"),
            ApiError::new(Code::Internal, "/secret/path"),
        ] {
            let resp = e.into_response();
            assert_eq!(resp.status(), StatusCode::INTERNAL_SERVER_ERROR);
            let body = axum::body::to_bytes(resp.into_body(), usize::MAX)
                .await
                .unwrap();
            let body: serde_json::Value = serde_json::from_slice(&body).unwrap();
            assert_eq!(body["code"], "internal");
            assert!(!body["message"].as_str().unwrap().contains("secret"));
        }
    }
}
