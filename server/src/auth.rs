//! Bearer-token authentication: every write (any method but GET/HEAD/OPTIONS) needs
//! `Authorization: Bearer <token>` naming a live token; reads too with `--auth-reads`.

use axum::extract::{Request, State};
use axum::http::{Method, header};
use axum::middleware::Next;
use axum::response::Response;

use crate::app::AppState;
use crate::error::ApiError;

pub async fn require_token(
    State(st): State<AppState>,
    req: Request,
    next: Next,
) -> Result<Response, ApiError> {
    let read = matches!(*req.method(), Method::GET | Method::HEAD | Method::OPTIONS);
    if read && !st.settings.auth_reads {
        return Ok(next.run(req).await);
    }
    let token = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .ok_or(ApiError::Unauthorized)?;
    match st.store.tokens().verify(token).await? {
        Some(_) => Ok(next.run(req).await),
        None => Err(ApiError::Unauthorized),
    }
}
