//! The service end to end in Rust (one binary, like every crate's integration tests): uploads,
//! the in-process worker's jobs, and what the records show afterwards, all over HTTP.

use std::time::Duration;

use dexfly_e2e::{repo_root, spawn_app};
use serde_json::json;

/// A job runs to its end once claimed: generous for a loaded machine, never slept on.
const DEADLINE: Duration = Duration::from_secs(600);

fn grasp_seed() -> Vec<u8> {
    std::fs::read(repo_root().join("assets/seeds/grasp.mcap")).expect("the bundled grasp seed")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_uploaded_seed_is_replayed_by_the_worker() {
    let app = spawn_app().await;
    let r = app.upload_seed("grasp", &grasp_seed()).await;
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let seed = r.json();
    assert_eq!(seed["task"], "grasp");
    assert_eq!(seed["replay_status"], "pending");
    let job_id = seed["replay_job_id"].as_i64().expect("a replay job");

    assert_eq!(app.drain_queue(DEADLINE).await.unwrap(), 1);
    let job = app.get(&format!("/api/v1/jobs/{job_id}")).await.json();
    assert_eq!(job["kind"], "replay_seed");
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["result"]["seed_id"], seed["id"]);

    let id = seed["id"].as_i64().unwrap();
    let seed = app
        .poll("the seed's replay result", DEADLINE, || async {
            let s = app.get(&format!("/api/v1/seeds/{id}")).await.json();
            (s["replay_status"] != "pending").then_some(s)
        })
        .await;
    assert_eq!(seed["replay_status"], "succeeded", "{seed}");
    assert_eq!(seed["replay_success"], true, "{seed}");
    assert_eq!(seed["replay_steps"], job["result"]["steps"]);
    // The SSE stream of the finished job replays its log and ends with the final event.
    let events = app.get(&format!("/api/v1/jobs/{job_id}/events")).await;
    assert_eq!(events.status, 200);
    let text = String::from_utf8_lossy(&events.body);
    assert!(text.contains("event: succeeded"), "{text}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_upload_is_a_4xx_and_stores_nothing() {
    let app = spawn_app().await;
    let seed = grasp_seed();
    let cases: [(&str, &[u8], u16, &str); 4] = [
        ("grasp", &seed[..seed.len() / 2], 422, "truncated_file"),
        ("grasp", b"not an mcap file at all", 422, "not_mcap"),
        ("grasp", b"", 422, "not_mcap"),
        ("pour", &seed, 422, "task_mismatch"),
    ];
    for (task, body, status, code) in cases {
        let r = app.upload_seed(task, body).await;
        assert_eq!(
            r.status,
            status,
            "{code}: {}",
            String::from_utf8_lossy(&r.body)
        );
        let e = r.json();
        assert_eq!(e["code"], code, "{e}");
        assert!(e["message"].as_str().is_some_and(|m| !m.is_empty()), "{e}");
    }
    // Without a token: 401 with a challenge, for an upload and a cancel alike.
    for (path, body) in [
        (
            "/api/v1/seeds?task=grasp",
            Some(("application/octet-stream", &seed[..])),
        ),
        ("/api/v1/jobs/1/cancel", None),
    ] {
        let r = app.request("POST", path, body, false).await.unwrap();
        assert_eq!(r.status, 401, "{path}");
        assert_eq!(r.json()["code"], "unauthorized");
        assert_eq!(r.header("www-authenticate"), Some("Bearer"));
    }
    assert_eq!(app.get("/api/v1/seeds").await.json(), json!([]));
    assert_eq!(app.get("/api/v1/jobs").await.json(), json!([]));
    assert_eq!(app.files_in("seeds"), 0);
    assert_eq!(app.files_in("tmp"), 0);
    assert_eq!(app.drain_queue(DEADLINE).await.unwrap(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_request_is_checked_before_it_is_queued() {
    let app = spawn_app().await;
    let seed = app.upload_seed("grasp", &grasp_seed()).await.json();
    let id = seed["id"].clone();
    for (body, status, code) in [
        (
            json!({"kind": "augment", "task": "grasp", "seed_ids": [id], "overrides": {"scenarios": 0}}),
            422,
            "invalid_overrides",
        ),
        (
            json!({"kind": "augment", "task": "juggle", "seed_ids": [id]}),
            422,
            "unknown_task",
        ),
        (
            json!({"kind": "evaluate", "task": "grasp", "overrides": {"run_job": seed["replay_job_id"]}}),
            422,
            "unknown_job",
        ),
        (
            json!({"kind": "augment", "task": "grasp", "seed_ids": [id], "extra": 1}),
            400,
            "bad_request",
        ),
    ] {
        let r = app.post_json("/api/v1/jobs", &body).await;
        assert_eq!(
            r.status,
            status,
            "{body}: {}",
            String::from_utf8_lossy(&r.body)
        );
        assert_eq!(r.json()["code"], code, "{body}");
    }
    // A JSON body without its content type is a 415; a path id past int64 a 400.
    let r = app
        .request("POST", "/api/v1/jobs", Some(("text/plain", b"{}")), true)
        .await
        .unwrap();
    assert_eq!(r.status, 415);
    assert_eq!(r.json()["code"], "unsupported_media_type");
    let r = app.get("/api/v1/jobs/99999999999999999999").await;
    assert_eq!(r.status, 400);
    assert_eq!(r.json()["code"], "bad_request");
    // Only the seed's replay job is queued.
    let jobs = app.get("/api/v1/jobs").await.json();
    assert_eq!(jobs.as_array().unwrap().len(), 1, "{jobs}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_export_is_built_by_a_worker_job_and_then_streamed() {
    let app = spawn_app().await;
    let seed = app.upload_seed("grasp", &grasp_seed()).await.json();
    let r = app
        .post_json(
            "/api/v1/jobs",
            &json!({"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]],
                    "overrides": {"scenarios": 2, "threads": 1}}),
        )
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let augment = r.json()["id"].as_i64().unwrap();
    app.drain_queue(DEADLINE).await.unwrap();
    let done = app.get(&format!("/api/v1/jobs/{augment}")).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");
    let ds = done["result"]["dataset_id"].as_i64().unwrap();
    let episodes = app.get(&format!("/api/v1/datasets/{ds}")).await.json()["trajectories"].clone();

    // Nothing is built in the request: 202 with the job, joined by a second request.
    let url = format!("/api/v1/datasets/{ds}/archive?format=hdf5");
    let first = app.get(&url).await;
    assert_eq!(
        first.status,
        202,
        "{}",
        String::from_utf8_lossy(&first.body)
    );
    let job = first.json();
    assert_eq!(job["kind"], "export");
    let location = format!("/api/v1/jobs/{}", job["id"]);
    assert_eq!(first.header("location"), Some(location.as_str()));
    assert_eq!(app.get(&url).await.json()["id"], job["id"]);
    assert_eq!(app.files_in("exports"), 0);

    assert_eq!(app.drain_queue(DEADLINE).await.unwrap(), 1);
    let done = app.get(&location).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["stage"], "export");
    assert_eq!(done["result"]["episodes"], episodes);
    assert_eq!(done["progress_done"], episodes);
    let tar = app.get(&url).await;
    assert_eq!(tar.status, 200);
    assert_eq!(tar.header("content-type"), Some("application/x-tar"));
    assert_eq!(&tar.body[257..262], b"ustar");
    let member = format!("dataset-{ds}-hdf5/dataset.hdf5");
    assert_eq!(&tar.body[..member.len()], member.as_bytes());
    // An unknown dataset is refused before anything is queued.
    let r = app.get("/api/v1/datasets/424242/archive?format=hdf5").await;
    assert_eq!(r.status, 404);
    let jobs = app.get("/api/v1/jobs").await.json();
    let exports = jobs
        .as_array()
        .unwrap()
        .iter()
        .filter(|j| j["kind"] == "export")
        .count();
    assert_eq!(exports, 1, "{jobs}");
}
