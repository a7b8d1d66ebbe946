//! The seed upload path, `POST /api/v1/seeds`, through the real router (auth, request timeout,
//! body limit, multipart parsing, streaming to a temp file, validation, persisting): any request
//! built from the input must get a 201 or a 4xx with a JSON `{code, message}` — never a panic or
//! a 5xx — and must leave no temp file behind. Whatever is accepted must be stored readable.
//!
//! Input layout: byte 0 picks the body framing (raw / multipart with the input's boundary /
//! the input's own Content-Type), then a query string up to the first NUL, then (for the last
//! two framings) a boundary or Content-Type up to the next NUL, then the body.
#![no_main]

use std::sync::OnceLock;

use axum::body::Body;
use axum::http::{Request, header};
use dexfly_server::app::{self, AppState};
use libfuzzer_sys::fuzz_target;
use tower::ServiceExt;

struct Env {
    rt: tokio::runtime::Runtime,
    st: AppState,
    /// Built once (the OpenAPI document and docs page are the costly part); cloned per request.
    router: axum::Router,
    token: String,
    _dir: tempfile::TempDir,
}

fn env() -> &'static Env {
    static ENV: OnceLock<Env> = OnceLock::new();
    ENV.get_or_init(|| {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let (st, token) = rt.block_on(async {
            let st = dexfly_server::test_support::state(dir.path()).await;
            let (_, token) = st.store.tokens().create("fuzz").await.unwrap();
            (st, token)
        });
        Env {
            rt,
            router: app::router(st.clone()),
            st,
            token,
            _dir: dir,
        }
    })
}

fn split_nul(b: &[u8]) -> (&[u8], &[u8]) {
    match b.iter().position(|&c| c == 0) {
        Some(i) => (&b[..i], &b[i + 1..]),
        None => (b, &[]),
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let (query, rest) = split_nul(rest);
    let query = String::from_utf8_lossy(query);
    let uri = format!("/api/v1/seeds?{}", query.replace(['#', ' '], ""));
    let (content_type, body) = match mode % 3 {
        0 => ("application/octet-stream".to_string(), rest.to_vec()),
        1 => {
            let (boundary, file) = split_nul(rest);
            let boundary = String::from_utf8_lossy(boundary).replace(['\r', '\n', '"'], "");
            let mut b = format!(
                "--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"s.mcap\"\r\n\r\n"
            )
            .into_bytes();
            b.extend_from_slice(file);
            b.extend_from_slice(format!("\r\n--{boundary}--\r\n").as_bytes());
            (format!("multipart/form-data; boundary=\"{boundary}\""), b)
        }
        _ => {
            let (ct, body) = split_nul(rest);
            (String::from_utf8_lossy(ct).into_owned(), body.to_vec())
        }
    };
    let e = env();
    let Ok(req) = Request::post(uri.as_str())
        .header(header::AUTHORIZATION, format!("Bearer {}", e.token))
        .header(header::CONTENT_TYPE, content_type.as_str())
        .body(Body::from(body))
    else {
        return; // not a request a client could send (bad URI or header bytes)
    };
    e.rt.block_on(async {
        let resp = e.router.clone().oneshot(req).await.unwrap();
        let status = resp.status();
        let bytes = axum::body::to_bytes(resp.into_body(), usize::MAX)
            .await
            .unwrap();
        assert!(
            status.is_success() || status.is_client_error(),
            "{status}: {}",
            String::from_utf8_lossy(&bytes)
        );
        let v: serde_json::Value = serde_json::from_slice(&bytes).expect("a JSON body");
        if status.is_client_error() {
            assert!(v["code"].is_string() && v["message"].is_string(), "{v}");
        } else {
            let rec =
                e.st.store
                    .seeds()
                    .get(v["id"].as_i64().unwrap())
                    .await
                    .unwrap()
                    .unwrap();
            let path = e.st.data_path(&rec.path).unwrap();
            dexfly_dataset::read_trajectory(&path).expect("an accepted seed is stored readable");
        }
        let tmp = std::fs::read_dir(e.st.settings.data_dir.join("tmp"))
            .unwrap()
            .count();
        assert_eq!(tmp, 0, "a temp file was left behind");
    });
});
