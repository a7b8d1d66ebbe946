//! Hostile input against the whole router (issue 10): malformed JSON, unknown fields, wrong
//! types, huge and negative numbers, unknown ids, path traversal in every encoding we know, and
//! symlinks out of the served directories. Every answer must be a 4xx with a JSON
//! `{code, message}` (or a plain 404 from the static files), never a 5xx, never a file outside.

use std::path::PathBuf;
use std::time::Duration;

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use tower::ServiceExt;

use crate::app;
use crate::test_support::{Reply, send, state};

fn post_json(uri: &str, token: &str, body: &str) -> Request<Body> {
    Request::post(uri)
        .header(header::AUTHORIZATION, format!("Bearer {token}"))
        .header(header::CONTENT_TYPE, "application/json")
        .body(Body::from(body.to_string()))
        .unwrap()
}

fn get(uri: &str) -> Request<Body> {
    Request::get(uri).body(Body::empty()).unwrap()
}

/// A 4xx with a JSON `{code, message}`.
fn assert_api_error(r: &Reply, what: &str) -> String {
    assert!(
        r.status.is_client_error(),
        "{what}: {} {}",
        r.status,
        String::from_utf8_lossy(&r.body)
    );
    let j = r.json();
    let code = j["code"].as_str().unwrap_or_else(|| panic!("{what}: {j}"));
    assert!(
        j["message"].as_str().is_some_and(|m| !m.is_empty()),
        "{what}: {j}"
    );
    code.to_string()
}

#[tokio::test]
async fn malformed_job_requests_get_4xx_json() {
    let dir = tempfile::tempdir().unwrap();
    let st = state(dir.path()).await;
    let (_, token) = st.store.tokens().create("t").await.unwrap();
    // The bodies that must get each code.
    let cases: &[(&str, &[&str])] = &[
        (
            "bad_request",
            &[
                "{not json",
                "",
                "[]",
                "null",
                r#"{"kind":"augment","task":"grasp","bogus":1}"#,
                r#"{"kind":5,"task":"grasp"}"#,
                r#"{"kind":"augment","task":["grasp"]}"#,
                r#"{"kind":"teleport","task":"grasp"}"#,
                r#"{"kind":"augment","task":"grasp","seed_ids":[1e30]}"#,
                r#"{"kind":"augment","task":"grasp","seed_ids":[99999999999999999999]}"#,
                r#"{"kind":"augment","task":"grasp","seed_ids":[1],"max_attempts":1e400}"#,
            ],
        ),
        (
            "unknown_seed",
            &[
                r#"{"kind":"augment","task":"grasp","seed_ids":[-1]}"#,
                r#"{"kind":"augment","task":"grasp","seed_ids":[]}"#,
                r#"{"kind":"augment","task":"grasp","seed_ids":[7]}"#,
            ],
        ),
        (
            "unknown_task",
            &[r#"{"kind":"augment","task":"juggle","seed_ids":[1]}"#],
        ),
        (
            "unknown_job",
            &[r#"{"kind":"evaluate","task":"grasp","overrides":{"run_job":-3}}"#],
        ),
        (
            "invalid_overrides",
            &[
                r#"{"kind":"evaluate","task":"grasp","overrides":{"run_job":1,"runs":-1}}"#,
                r#"{"kind":"evaluate","task":"grasp","overrides":"oep"}"#,
            ],
        ),
        (
            "unknown_preset",
            &[r#"{"kind":"flywheel","task":"grasp","seed_ids":[1],"preset":"../../etc"}"#],
        ),
    ];
    for (want, bodies) in cases {
        for body in *bodies {
            let r = send(&st, post_json("/api/v1/jobs", &token, body)).await;
            let code = assert_api_error(&r, body);
            assert_eq!(&code, want, "{body}");
        }
    }
    // A huge body is refused before it is parsed.
    let huge = format!(
        r#"{{"kind":"augment","task":"grasp","pad":"{}"}}"#,
        "x".repeat(3 << 20)
    );
    let r = send(&st, post_json("/api/v1/jobs", &token, &huge)).await;
    assert_api_error(&r, "3 MiB job request");
    // Nothing was queued by any of it.
    assert!(st.store.jobs().list(None, 10, 0).await.unwrap().is_empty());
}

#[tokio::test]
async fn bad_ids_and_queries_get_4xx_json() {
    let dir = tempfile::tempdir().unwrap();
    let st = state(dir.path()).await;
    for uri in [
        "/api/v1/jobs/999999",
        "/api/v1/jobs/-1",
        "/api/v1/jobs/abc",
        "/api/v1/jobs/99999999999999999999999",
        "/api/v1/jobs/1.5/report",
        "/api/v1/seeds/0/file",
        "/api/v1/datasets/3/archive?format=../../etc/passwd",
        "/api/v1/datasets/1/trajectories?success=maybe",
        "/api/v1/datasets/1/trajectories?env=-1",
        "/api/v1/jobs?status=sideways",
        "/api/v1/jobs?limit=1e9",
        "/api/v1/trajectories/..%2F..%2Fetc%2Fpasswd/file",
        "/api/v1/trajectories/%2e%2e/file",
        "/api/v1/trajectories/1/frame?step=99999999999",
        "/api/v1/seeds/1/frame?camera=../../etc/passwd",
        "/api/v1/datasets/1/contact-sheet?camera=%00",
        "/api/v1/environments/99999999999999999999/thumbnail.png",
        "/api/v1/environments/0/thumbnail.png?size=0",
        "/api/v1/no/such/route",
    ] {
        let r = send(&st, get(uri)).await;
        assert_api_error(&r, uri);
    }
    // Negative and huge paging is clamped, not an error.
    let r = send(&st, get("/api/v1/jobs?limit=-5&offset=-7")).await;
    assert_eq!(r.status, StatusCode::OK);
    let r = send(&st, get("/api/v1/jobs?limit=9223372036854775807")).await;
    assert_eq!(r.status, StatusCode::OK);
}

#[tokio::test]
async fn static_files_never_leave_the_web_dir() {
    let dir = tempfile::tempdir().unwrap();
    let st = state(dir.path()).await;
    let secret = dir.path().join("secret.txt");
    std::fs::write(&secret, "TOP-SECRET").unwrap();
    let web: PathBuf = st.settings.web_dir.clone();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(&secret, web.join("leak.txt")).unwrap();
        std::os::unix::fs::symlink(dir.path(), web.join("up")).unwrap();
    }
    for uri in [
        "/../secret.txt",
        "/..%2fsecret.txt",
        "/%2e%2e/secret.txt",
        "/%2e%2e%2fsecret.txt",
        "/..%5csecret.txt",
        "/web/../../secret.txt",
        "//etc/passwd",
        "/%2fetc%2fpasswd",
        "/....//secret.txt",
        "/%252e%252e/secret.txt",
        "/leak.txt",
        "/up/secret.txt",
        "/up/t.db",
    ] {
        let r = send(&st, get(uri)).await;
        assert!(
            !String::from_utf8_lossy(&r.body).contains("TOP-SECRET")
                && !String::from_utf8_lossy(&r.body).contains("root:")
                && !r.body.starts_with(b"SQLite"),
            "{uri} served a file outside web/: {}",
            r.status
        );
        assert!(r.status.is_client_error(), "{uri}: {}", r.status);
    }
    let r = send(&st, get("/")).await;
    assert_eq!(r.status, StatusCode::OK);
}

#[tokio::test]
async fn a_token_has_a_bounded_number_of_requests_in_flight() {
    let dir = tempfile::tempdir().unwrap();
    let st = state(dir.path()).await; // one request in flight per token
    let (_, token) = st.store.tokens().create("t").await.unwrap();
    let (_, other) = st.store.tokens().create("u").await.unwrap();
    // An upload whose body never ends until we say so holds the token's one slot.
    let (tx, rx) = tokio::sync::mpsc::channel::<Result<Vec<u8>, std::io::Error>>(1);
    let body = Body::from_stream(futures_util::stream::unfold(rx, |mut rx| async move {
        rx.recv().await.map(|item| (item, rx))
    }));
    let upload = Request::post("/api/v1/seeds?task=grasp")
        .header(header::AUTHORIZATION, format!("Bearer {token}"))
        .header(header::CONTENT_TYPE, "application/octet-stream")
        .body(body)
        .unwrap();
    let router = app::router(st.clone());
    let held = tokio::spawn(router.oneshot(upload));
    tx.send(Ok(b"\x89MCAP0\r\n".to_vec())).await.unwrap();
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    loop {
        let r = send(&st, post_json("/api/v1/jobs", &token, "{")).await;
        if r.status == StatusCode::TOO_MANY_REQUESTS {
            assert_eq!(r.json()["code"], "too_many_requests");
            break;
        }
        assert_eq!(r.status, StatusCode::BAD_REQUEST);
        assert!(
            tokio::time::Instant::now() < deadline,
            "the upload never held its slot"
        );
        tokio::task::yield_now().await;
    }
    // Another token is not affected.
    let r = send(&st, post_json("/api/v1/jobs", &other, "{")).await;
    assert_eq!(r.status, StatusCode::BAD_REQUEST);
    // The upload ends (a truncated file: 422), and its slot is free again.
    drop(tx);
    let resp = held.await.unwrap().unwrap();
    assert!(resp.status().is_client_error(), "{}", resp.status());
    let r = send(&st, post_json("/api/v1/jobs", &token, "{")).await;
    assert_eq!(r.status, StatusCode::BAD_REQUEST);
}

/// Seeded mutations of a real seed (truncations, flipped bytes, spliced ranges, inserted
/// garbage), sent raw and inside multipart forms with odd boundaries: every answer is a 201 for
/// a file that still reads as a valid trajectory, or a 4xx with `{code, message}` that stores
/// nothing. A cheap, deterministic stand-in for a fuzzer on the upload path (the trajectory
/// reader itself has a cargo-fuzz target in crates/dataset/fuzz).
#[tokio::test]
async fn mutated_uploads_are_refused_cleanly() {
    use rand::{Rng, SeedableRng};
    let dir = tempfile::tempdir().unwrap();
    let st = state(dir.path()).await;
    let (_, token) = st.store.tokens().create("t").await.unwrap();
    let root =
        std::env::var("CARGO_MANIFEST_DIR").map_or_else(|_| PathBuf::from("."), PathBuf::from);
    let seed = std::fs::read(root.join("../assets/seeds/grasp.mcap")).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut stored = 0;
    for case in 0..400 {
        let mut body = seed.clone();
        match case % 4 {
            0 => body.truncate(rng.random_range(0..body.len())),
            1 => {
                for _ in 0..rng.random_range(1..8) {
                    let i = rng.random_range(0..body.len());
                    body[i] ^= 1 << rng.random_range(0..8);
                }
            }
            2 => {
                let a = rng.random_range(0..body.len());
                let b = rng.random_range(a..body.len());
                let at = rng.random_range(0..body.len());
                let piece = body[a..b].to_vec();
                body.splice(at..at, piece);
            }
            _ => {
                let at = rng.random_range(0..body.len());
                let junk: Vec<u8> = (0..rng.random_range(1..4096))
                    .map(|_| rng.random())
                    .collect();
                body.splice(at..at, junk);
            }
        }
        let multipart = case % 3 == 0;
        let (content_type, bytes) = if multipart {
            let boundary: String = (0..rng.random_range(1..60))
                .map(|_| char::from(rng.random_range(b'!'..=b'~')))
                .filter(|c| *c != '"')
                .collect();
            let mut b = format!(
                "--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"x.mcap\"\r\n\r\n"
            )
            .into_bytes();
            b.extend_from_slice(&body);
            if rng.random_bool(0.7) {
                b.extend_from_slice(format!("\r\n--{boundary}--\r\n").as_bytes());
            }
            (format!("multipart/form-data; boundary=\"{boundary}\""), b)
        } else {
            ("application/octet-stream".to_string(), body)
        };
        let req = Request::post("/api/v1/seeds?task=grasp")
            .header(header::AUTHORIZATION, format!("Bearer {token}"))
            .header(header::CONTENT_TYPE, content_type)
            .body(Body::from(bytes))
            .unwrap();
        let r = send(&st, req).await;
        if r.status == StatusCode::CREATED {
            let id = r.json()["id"].as_i64().unwrap();
            let rec = st.store.seeds().get(id).await.unwrap().unwrap();
            let path = st.settings.data_dir.join(&rec.path);
            dexfly_dataset::read_trajectory(&path)
                .unwrap_or_else(|e| panic!("case {case}: stored a file that does not read: {e}"));
            stored += 1;
        } else {
            assert_api_error(&r, &format!("case {case}"));
        }
    }
    let files = std::fs::read_dir(st.settings.data_dir.join("seeds"))
        .unwrap()
        .count();
    assert!(
        files <= stored,
        "{files} files stored for {stored} accepted uploads"
    );
    let tmp = std::fs::read_dir(st.settings.data_dir.join("tmp"))
        .unwrap()
        .count();
    assert_eq!(tmp, 0, "temp files left behind");
}

#[tokio::test]
async fn a_stalled_upload_times_out_with_408_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut st = state(dir.path()).await;
    let mut settings = (*st.settings).clone();
    settings.request_timeout = Duration::from_millis(300);
    st.settings = std::sync::Arc::new(settings);
    let (_, token) = st.store.tokens().create("t").await.unwrap();
    // A client that sends the magic bytes and then nothing, never ending its body.
    let (tx, rx) = tokio::sync::mpsc::channel::<Result<Vec<u8>, std::io::Error>>(1);
    let body = Body::from_stream(futures_util::stream::unfold(rx, |mut rx| async move {
        rx.recv().await.map(|item| (item, rx))
    }));
    tx.send(Ok(b"\x89MCAP0\r\n".to_vec())).await.unwrap();
    let upload = Request::post("/api/v1/seeds?task=grasp")
        .header(header::AUTHORIZATION, format!("Bearer {token}"))
        .header(header::CONTENT_TYPE, "application/octet-stream")
        .body(body)
        .unwrap();
    let r = send(&st, upload).await;
    assert_eq!(r.status, StatusCode::REQUEST_TIMEOUT);
    assert_eq!(r.json()["code"], "request_timeout");
    drop(tx);
    assert!(st.store.seeds().list(10, 0).await.unwrap().is_empty());
    for d in ["tmp", "seeds"] {
        let left = std::fs::read_dir(st.settings.data_dir.join(d))
            .unwrap()
            .count();
        assert_eq!(left, 0, "{d}/ holds {left} files after a timed-out upload");
    }
    // The token's slot was given back: the next request is served.
    let r = send(&st, get("/api/v1/seeds")).await;
    assert_eq!(r.status, StatusCode::OK);
}

#[test]
fn out_of_space_is_a_507_and_other_io_errors_a_500() {
    use crate::error::ApiError;
    use axum::response::IntoResponse;
    for kind in [
        std::io::ErrorKind::StorageFull,
        std::io::ErrorKind::FileTooLarge,
        std::io::ErrorKind::QuotaExceeded,
    ] {
        let r = ApiError::io("writing the upload", kind.into()).into_response();
        assert_eq!(r.status(), StatusCode::INSUFFICIENT_STORAGE, "{kind:?}");
    }
    let r = ApiError::io(
        "writing the upload",
        std::io::ErrorKind::PermissionDenied.into(),
    )
    .into_response();
    assert_eq!(r.status(), StatusCode::INTERNAL_SERVER_ERROR);
}
