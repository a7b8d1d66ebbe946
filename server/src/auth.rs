//! Bearer-token authentication: every write (any method but GET/HEAD/OPTIONS) needs
//! `Authorization: Bearer <token>` naming a live token; reads too with `--auth-reads`. A token
//! has at most `max_inflight_per_token` authenticated requests in flight (429 past that).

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
    // A WebSocket upgrade authenticates in its handler: browsers cannot set headers on one, so
    // the teleop socket takes `?token=`, and a worker presents its session's key.
    let upgrade = req
        .headers()
        .get(header::UPGRADE)
        .is_some_and(|v| v.as_bytes().eq_ignore_ascii_case(b"websocket"));
    if read && (upgrade || !st.settings.auth_reads) {
        return Ok(next.run(req).await);
    }
    let token = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .ok_or(ApiError::unauthorized())?;
    let Some(tok) = st.store.tokens().verify(token).await? else {
        return Err(ApiError::unauthorized());
    };
    let _slot = Slot::take(&st, tok.id)?;
    Ok(next.run(req).await)
}

/// One in-flight request of a token, given back on drop (also when the handler fails).
struct Slot<'a> {
    st: &'a AppState,
    token: i64,
}

impl<'a> Slot<'a> {
    fn take(st: &'a AppState, token: i64) -> Result<Self, ApiError> {
        let limit = st.settings.max_inflight_per_token.max(1);
        let mut map = st.inflight.lock().unwrap_or_else(|e| e.into_inner());
        let n = map.entry(token).or_insert(0);
        if *n >= limit {
            return Err(ApiError::too_many_requests(limit));
        }
        *n += 1;
        Ok(Slot { st, token })
    }
}

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        let mut map = self.st.inflight.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = map.get_mut(&self.token) {
            *n = n.saturating_sub(1);
            if *n == 0 {
                map.remove(&self.token);
            }
        }
    }
}
