//! Shared by the server's unit tests and fuzz targets: an `AppState` on a temp directory.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use dexfly_store::{Store, StoreOptions};

use crate::app::{AppState, Settings};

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
    }
}
