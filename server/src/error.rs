//! The HTTP layer's one error type. Each variant maps to a stable snake_case `code` and a status;
//! the body is always `{ "code", "message" }`. 5xx errors are logged here, once, and their
//! details never reach the client.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// The JSON body of every error response.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct ErrorBody {
    /// Stable snake_case code: bad_request, unauthorized, not_found, payload_too_large,
    /// truncated_file, not_mcap, invalid_trajectory, task_mismatch, unknown_task, unsupported_kind,
    /// unknown_preset, unknown_seed, invalid_overrides, job_finished, unsupported_format, internal.
    pub code: String,
    pub message: String,
}

#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    #[error("{0}")]
    BadRequest(String),
    #[error("this request needs `Authorization: Bearer <token>` with a live token")]
    Unauthorized,
    #[error("{0} not found")]
    NotFound(String),
    #[error("{1}")]
    Conflict(&'static str, String),
    #[error("the upload is larger than the cap of {max} bytes")]
    PayloadTooLarge { max: u64 },
    #[error("this token already has {limit} requests in flight; retry when one has finished")]
    TooManyRequests { limit: usize },
    /// Well-formed request, unacceptable content (422).
    #[error("{message}")]
    Unprocessable { code: &'static str, message: String },
    /// The disk (or the process's file size limit) is full: the write was undone (507).
    #[error("{0}: the server is out of disk space; nothing was stored, retry once space is freed")]
    InsufficientStorage(String),
    /// The request was not answered within the server's request timeout (408).
    #[error(
        "the request took longer than the server's timeout of {secs} s and was abandoned; nothing was stored"
    )]
    RequestTimeout { secs: f64 },
    #[error(transparent)]
    Store(#[from] dexfly_store::StoreError),
    #[error("{0}")]
    Internal(String),
}

impl ApiError {
    pub fn unprocessable(code: &'static str, message: impl Into<String>) -> Self {
        ApiError::Unprocessable {
            code,
            message: message.into(),
        }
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
                ApiError::InsufficientStorage(context.to_string())
            }
            _ => ApiError::internal(context, e),
        }
    }

    /// The code table.
    fn code(&self) -> (StatusCode, &'static str) {
        match self {
            ApiError::BadRequest(_) => (StatusCode::BAD_REQUEST, "bad_request"),
            ApiError::Unauthorized => (StatusCode::UNAUTHORIZED, "unauthorized"),
            ApiError::NotFound(_) => (StatusCode::NOT_FOUND, "not_found"),
            ApiError::Conflict(code, _) => (StatusCode::CONFLICT, code),
            ApiError::TooManyRequests { .. } => {
                (StatusCode::TOO_MANY_REQUESTS, "too_many_requests")
            }
            ApiError::PayloadTooLarge { .. } => {
                (StatusCode::PAYLOAD_TOO_LARGE, "payload_too_large")
            }
            ApiError::Unprocessable { code, .. } => (StatusCode::UNPROCESSABLE_ENTITY, code),
            ApiError::InsufficientStorage(_) => {
                (StatusCode::INSUFFICIENT_STORAGE, "insufficient_storage")
            }
            ApiError::RequestTimeout { .. } => (StatusCode::REQUEST_TIMEOUT, "request_timeout"),
            ApiError::Store(_) | ApiError::Internal(_) => {
                (StatusCode::INTERNAL_SERVER_ERROR, "internal")
            }
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let (status, code) = self.code();
        let message = if status.is_server_error() && status != StatusCode::INSUFFICIENT_STORAGE {
            tracing::error!(error = %self, "request failed");
            "internal server error (details are in the server log)".to_string()
        } else {
            self.to_string()
        };
        let mut resp = (
            status,
            Json(ErrorBody {
                code: code.to_string(),
                message,
            }),
        )
            .into_response();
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
