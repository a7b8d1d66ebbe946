//! Shared by the server's unit tests, fuzz targets and `tests/e2e`: an `AppState` on a temp
//! directory, a throw-away TLS certificate.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use axum::body::Body;
use axum::http::{HeaderMap, Request, StatusCode};
use dexfly_core::Trajectory;
use dexfly_store::{NewSeed, Store, StoreOptions};
use tower::ServiceExt;

use crate::app::{self, AppState, Settings};

/// A store in `dir/t.db`, data in `dir/data`, a `dir/web` holding an `index.html`, and one
/// request in flight per token.
pub async fn state(dir: &Path) -> AppState {
    let store = Store::open(&StoreOptions::new(format!(
        "sqlite://{}",
        dir.join("t.db").display()
    )))
    .await
    .unwrap();
    let (_tx, shutdown) = tokio::sync::watch::channel(false);
    for d in ["tmp", "seeds", "jobs"] {
        std::fs::create_dir_all(dir.join("data").join(d)).unwrap();
    }
    let web = dir.join("web");
    std::fs::create_dir_all(&web).unwrap();
    std::fs::write(web.join("index.html"), "<!doctype html><title>t</title>").unwrap();
    AppState {
        store,
        settings: Arc::new(Settings {
            data_dir: dir.join("data"),
            web_dir: web,
            max_upload_bytes: 1 << 20,
            auth_reads: false,
            sse_poll: Duration::from_millis(50),
            max_inflight_per_token: 1,
            request_timeout: Duration::from_secs(60),
        }),
        shutdown,
        inflight: Default::default(),
        frames: Default::default(),
        live: Default::default(),
    }
}

/// A router answer read whole.
#[derive(Debug)]
pub struct Reply {
    pub status: StatusCode,
    pub headers: HeaderMap,
    pub body: Vec<u8>,
}

impl Reply {
    /// The body as JSON (panics, showing the body, when it is not).
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!(
                "{}: not JSON ({e}): {}",
                self.status,
                String::from_utf8_lossy(&self.body)
            )
        })
    }
}

/// `req` through the whole router.
pub async fn send(st: &AppState, req: Request<Body>) -> Reply {
    let resp = app::router(st.clone()).oneshot(req).await.unwrap();
    let status = resp.status();
    let headers = resp.headers().clone();
    let body = axum::body::to_bytes(resp.into_body(), usize::MAX)
        .await
        .unwrap()
        .to_vec();
    Reply {
        status,
        headers,
        body,
    }
}

/// Writes `traj` to `rel` under the data directory: (`rel`, size in bytes, sha256).
pub fn write_trajectory(st: &AppState, rel: &str, traj: &Trajectory) -> (String, i64, String) {
    let path = st.settings.data_dir.join(rel);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let w = dexfly_dataset::write_trajectory(&path, traj).unwrap();
    (rel.to_owned(), w.size_bytes as i64, w.sha256)
}

/// Writes `traj` to `rel` under the data directory and registers it as a seed, as an upload
/// does; the seed's id.
pub async fn store_seed(st: &AppState, rel: &str, traj: &Trajectory) -> i64 {
    let (path, size_bytes, sha256) = write_trajectory(st, rel, traj);
    let (seed, _) = st
        .store
        .seeds()
        .create(
            &NewSeed {
                task: traj.meta.task.as_str().into(),
                robot: traj.meta.robot.as_str().into(),
                object_id: traj.meta.scenario.object_id.to_string(),
                env_id: i64::from(traj.meta.scenario.env_id.0),
                pose_id: i64::from(traj.meta.scenario.pose_id.0),
                steps: traj.steps.len() as i64,
                recorded_success: traj.meta.success,
                source: traj.meta.source.as_str().into(),
                path,
                size_bytes,
                sha256,
            },
            0,
        )
        .await
        .unwrap();
    seed.id
}

/// A self-signed leaf certificate for `localhost` and 127.0.0.1 (two days), made by `openssl`
/// in `dir`: `(cert.pem, key.pem)`, or `None` where `openssl` is missing.
pub fn self_signed_cert(dir: &Path) -> Option<(std::path::PathBuf, std::path::PathBuf)> {
    let (cert, key) = (dir.join("cert.pem"), dir.join("key.pem"));
    let ok = std::process::Command::new("openssl")
        .args([
            "req",
            "-x509",
            "-newkey",
            "ec",
            "-pkeyopt",
            "ec_paramgen_curve:prime256v1",
        ])
        .args(["-nodes", "-days", "2", "-subj", "/CN=localhost"])
        .args(["-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1"])
        // A leaf, not a CA (webpki refuses a CA certificate as the server's).
        .args(["-addext", "basicConstraints=critical,CA:FALSE"])
        .arg("-keyout")
        .arg(&key)
        .arg("-out")
        .arg(&cert)
        .output()
        .is_ok_and(|o| o.status.success());
    ok.then_some((cert, key))
}

/// A rustls client configuration that trusts exactly the certificates in `pem`.
pub fn client_trusting(pem: &Path) -> rustls::ClientConfig {
    use rustls::pki_types::pem::PemObject;
    let mut roots = rustls::RootCertStore::empty();
    for c in rustls::pki_types::CertificateDer::pem_file_iter(pem).unwrap() {
        roots.add(c.unwrap()).unwrap();
    }
    rustls::ClientConfig::builder_with_provider(crate::tls::crypto())
        .with_safe_default_protocol_versions()
        .unwrap()
        .with_root_certificates(roots)
        .with_no_client_auth()
}
