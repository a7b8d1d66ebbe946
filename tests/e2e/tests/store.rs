//! A worker that shares no disk with the server (issue 23): its own empty working folder, the
//! server's data folder as its object store (`dexfly-worker --data SCRATCH --store URL`). What it
//! reads comes down through the store, what it writes goes up before the job is registered, and
//! the server serves it as if the worker had written beside it.

use std::time::Duration;

use dexfly_blobs::Blobs;
use dexfly_e2e::{grasp_seed, spawn_app};
use serde_json::json;

const DEADLINE: Duration = Duration::from_secs(600);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_worker_with_its_own_folder_works_through_the_object_store() {
    let mut app = spawn_app().await;
    let scratch = tempfile::tempdir().unwrap();
    app.worker.data_dir = scratch.path().to_path_buf();
    app.worker.blobs = Some(Blobs::open(app.data_dir.to_str().unwrap()).unwrap());

    let seed = app.upload_seed("grasp", &grasp_seed()).await.json();
    let r = app
        .post_json(
            "/api/v1/jobs",
            &json!({"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]], "preset": "smoke",
                    "overrides": {"scenarios": 3, "threads": 1}}),
        )
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let job = r.json()["id"].as_i64().unwrap();
    // The seed's replay and the augment job, both run in the scratch folder.
    assert_eq!(app.drain_queue(DEADLINE).await.unwrap(), 2);
    let s = app
        .get(&format!("/api/v1/seeds/{}", seed["id"]))
        .await
        .json();
    assert_eq!(s["replay_status"], "succeeded", "{s}");
    let done = app.get(&format!("/api/v1/jobs/{job}")).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");

    // The seed came down into the scratch folder under its own key.
    let seed_key = format!("seeds/{}.mcap", s["sha256"].as_str().unwrap());
    assert_eq!(
        std::fs::read(scratch.path().join(&seed_key)).unwrap(),
        grasp_seed(),
        "the seed fetched from the store"
    );
    // Every trajectory the job registered is in the server's folder and served from there,
    // byte for byte what the worker wrote in its own.
    let ds = done["result"]["dataset_id"].as_i64().unwrap();
    let trajs = app
        .get(&format!("/api/v1/datasets/{ds}/trajectories"))
        .await
        .json();
    let trajs = trajs.as_array().unwrap();
    assert!(!trajs.is_empty(), "the smoke augment kept trajectories");
    for t in trajs {
        let served = app
            .get(&format!("/api/v1/trajectories/{}/file", t["id"]))
            .await;
        assert_eq!(served.status, 200);
        let rows = app
            .store
            .datasets()
            .trajectory(t["id"].as_i64().unwrap())
            .await
            .unwrap()
            .unwrap();
        assert_eq!(
            served.body,
            std::fs::read(scratch.path().join(&rows.meta.path)).unwrap(),
            "{}",
            rows.meta.path
        );
    }
    // The job's report went up with its folder.
    let report = app.get(&format!("/api/v1/jobs/{job}/report")).await;
    assert_eq!(
        report.status,
        200,
        "{}",
        String::from_utf8_lossy(&report.body)
    );

    // An export built in the worker's folder is published whole into the server's, then served.
    let archive = format!("/api/v1/datasets/{ds}/archive?format=lerobot");
    assert_eq!(
        app.get(&archive).await.status,
        202,
        "the first request queues the export"
    );
    assert_eq!(app.drain_queue(DEADLINE).await.unwrap(), 1);
    let names: Vec<String> = std::fs::read_dir(app.data_dir.join("exports"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [format!("dataset-{ds}-lerobot")],
        "no staging folder left beside it"
    );
    let served = app.get(&archive).await;
    assert_eq!(served.status, 200);
    assert!(!served.body.is_empty());
    assert!(
        scratch.path().join("exports").join(&names[0]).is_dir(),
        "it was built in the worker's own folder"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_made_on_one_worker_host_is_evaluated_on_another() {
    let mut app = spawn_app().await;
    let store = Blobs::open(app.data_dir.to_str().unwrap()).unwrap();
    let host_a = tempfile::tempdir().unwrap();
    app.worker.data_dir = host_a.path().to_path_buf();
    app.worker.blobs = Some(store.clone());
    let seed = app.upload_seed("grasp", &grasp_seed()).await.json();
    let done = app
        .run_job(
            &json!({"kind": "flywheel", "task": "grasp", "seed_ids": [seed["id"]], "preset": "smoke",
                    "overrides": {"iterations": 1}}),
            DEADLINE,
        )
        .await;
    assert_eq!(done["status"], "succeeded", "{done}");
    let fly = done["id"].as_i64().unwrap();
    // The run folder went up whole: its policies are in the server's folder.
    let run = format!("jobs/{fly}/run");
    let keys: Vec<String> = store
        .list(&run)
        .await
        .unwrap()
        .into_iter()
        .map(|m| m.key)
        .collect();
    assert!(keys.contains(&format!("{run}/run.json")), "{keys:?}");
    assert!(
        keys.iter()
            .any(|k| k.starts_with(&format!("{run}/iter-1/base/"))),
        "{keys:?}"
    );

    // Another host with an empty folder evaluates it from the store alone.
    let host_b = tempfile::tempdir().unwrap();
    app.worker.data_dir = host_b.path().to_path_buf();
    app.worker.id = "e2e-worker-b".into();
    let done = app
        .run_job(
            &json!({"kind": "evaluate", "task": "grasp", "preset": "smoke",
                    "overrides": {"run_job": fly, "runs": 1}}),
            DEADLINE,
        )
        .await;
    assert_eq!(done["status"], "succeeded", "{done}");
    assert!(
        host_b.path().join(&run).join("run.json").is_file(),
        "the run came down to the second host"
    );
}
