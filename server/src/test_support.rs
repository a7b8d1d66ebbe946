//! Shared by the server's unit tests and fuzz targets: an `AppState` on a temp directory.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use dexfly_core::Trajectory;
use dexfly_store::{NewSeed, Store, StoreOptions};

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

/// Writes `traj` to `rel` under the data directory and registers it as a seed, as an upload
/// does; the seed's id.
pub async fn store_seed(st: &AppState, rel: &str, traj: &Trajectory) -> i64 {
    let path = st.settings.data_dir.join(rel);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let written = dexfly_dataset::write_trajectory(&path, traj).unwrap();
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
                path: rel.into(),
                size_bytes: written.size_bytes as i64,
                sha256: written.sha256,
            },
            0,
        )
        .await
        .unwrap();
    seed.id
}
