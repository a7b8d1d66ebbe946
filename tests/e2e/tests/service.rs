//! The service end to end in Rust (one binary, like every crate's integration tests): uploads,
//! the in-process worker's jobs, and what the records show afterwards, all over HTTP.

use std::time::Duration;

use dexfly_e2e::browser::{self, percentile};
use dexfly_e2e::{TestApp, grasp_seed, repo_root, spawn_app};
use serde_json::json;

/// A job runs to its end once claimed: generous for a loaded machine, never slept on.
const DEADLINE: Duration = Duration::from_secs(600);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_uploaded_seed_is_replayed_by_the_worker() {
    let app = spawn_app().await;
    let r = app.upload_seed("grasp", &grasp_seed()).await;
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let seed = r.json();
    assert_eq!(seed["task"], "grasp");
    assert_eq!(seed["source"], "seed");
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

/// A multipart form of one file field.
/// POSTs `body` to `path` and checks the refusal: its status, its code and a word of its
/// message.
async fn assert_refused(
    app: &TestApp,
    path: &str,
    content_type: &str,
    body: &[u8],
    status: u16,
    code: &str,
    word: &str,
) {
    let r = app
        .request("POST", path, Some((content_type, body)), true)
        .await
        .unwrap();
    let text = String::from_utf8_lossy(&r.body);
    assert_eq!(r.status, status, "{path}: {text}");
    let e = r.json();
    assert_eq!(e["code"], code, "{path}: {e}");
    assert!(
        e["message"].as_str().unwrap().contains(word),
        "{path}: {e} should mention {word:?}"
    );
}

fn multipart(file_name: &str, bytes: &[u8]) -> (String, Vec<u8>) {
    let boundary = "dexflyboundary7MA4YWxk";
    let mut body = format!(
        "--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"{file_name}\"\r\nContent-Type: application/octet-stream\r\n\r\n"
    )
    .into_bytes();
    body.extend_from_slice(bytes);
    body.extend_from_slice(format!("\r\n--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

const MUG_QUERY: &str = "name=Lab%20mug&category=cup&tasks=grasp,lift&mass_kg=0.3&preset=smoke";

/// The viewer's replay of the first trajectory on `object` in the dataset job `done` made.
async fn first_replay_on(
    app: &dexfly_e2e::TestApp,
    done: &serde_json::Value,
    object: &str,
) -> serde_json::Value {
    let trajs = app
        .get(&format!(
            "/api/v1/datasets/{}/trajectories?object={object}",
            done["result"]["dataset_id"]
        ))
        .await
        .json();
    let t = trajs
        .as_array()
        .unwrap()
        .first()
        .unwrap_or_else(|| panic!("the dataset holds nothing on {object}: {done}"));
    app.get(&format!("/api/v1/trajectories/{}/replay", t["id"]))
        .await
        .json()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_uploaded_mug_is_prepared_into_a_catalog_object() {
    let app = spawn_app().await;
    let builtin = app.get("/api/v1/objects").await.json();
    let n_builtin = builtin.as_array().unwrap().len();
    assert!(n_builtin > 100);
    assert!(
        builtin
            .as_array()
            .unwrap()
            .iter()
            .all(|o| o["source"] == "builtin")
    );

    // The mug as OBJ text in the body, then as binary glTF in a multipart form: an espresso
    // mug (the fixture at 65 %: 5.2 cm across), a size the hand's top-down grasp can take.
    let mug = dexfly_mesh::fixtures::mug().scaled(0.65);
    let obj = mug.to_obj();
    let r = app
        .request(
            "POST",
            &format!("/api/v1/objects?{MUG_QUERY}"),
            Some(("model/obj", obj.as_bytes())),
            true,
        )
        .await
        .unwrap();
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let accepted = r.json();
    let key = accepted["object"]["key"].as_str().unwrap().to_owned();
    assert_eq!(key, "u1_lab_mug");
    assert_eq!(accepted["object"]["status"], "pending");
    assert_eq!(accepted["object"]["source"], "uploaded");
    assert_eq!(accepted["job"]["kind"], "prepare_object");
    assert_eq!(
        accepted["object"]["upload"]["triangles"],
        mug.triangles.len()
    );
    assert_eq!(accepted["object"]["upload"]["closed"], true);
    let (ct, form) = multipart("mug.glb", &mug.to_glb());
    let r = app
        .request(
            "POST",
            &format!("/api/v1/objects?{MUG_QUERY}"),
            Some((&ct, &form)),
            true,
        )
        .await
        .unwrap();
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["object"]["upload"]["format"], "glb");
    assert_eq!(r.json()["object"]["upload"]["closed"], true);

    // A cone on its tip: stored, then rejected by the drop test with the reason in words.
    let cone = dexfly_mesh::fixtures::lathe(&[(0.0, 0.0), (0.04, 0.1), (0.0, 0.1)], 24);
    let r = app
        .request(
            "POST",
            "/api/v1/objects?name=cone&category=irregular&tasks=grasp&density_kg_m3=600&preset=smoke",
            Some(("model/ply", cone.to_ply().as_bytes())),
            true,
        )
        .await
        .unwrap();
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let cone_key = r.json()["object"]["key"].as_str().unwrap().to_owned();

    // A 5 cm cube, for A_EP and the flywheel below.
    let cube = dexfly_mesh::fixtures::cuboid([0.05; 3]);
    let r = app
        .request(
            "POST",
            "/api/v1/objects?name=cube&category=box&tasks=grasp&mass_kg=0.1&preset=smoke",
            Some(("model/stl", &cube.to_stl())),
            true,
        )
        .await
        .unwrap();
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let cube_key = r.json()["object"]["key"].as_str().unwrap().to_owned();

    assert_eq!(app.drain_queue(DEADLINE).await.unwrap(), 4);
    let o = app.get(&format!("/api/v1/objects/{key}")).await.json();
    assert_eq!(o["status"], "ready", "{o}");
    assert!(o["upload"]["hull_count"].as_i64().unwrap() >= 3, "{o}");
    assert!((o["mass_kg"].as_f64().unwrap() - 0.3).abs() < 1e-6, "{o}");
    let job = app
        .get(&format!("/api/v1/jobs/{}", accepted["job"]["id"]))
        .await
        .json();
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["result"]["rest"]["rests"], true, "{job}");
    let seeds = job["result"]["seeds"].as_array().unwrap();
    assert_eq!(seeds.len(), 2, "grasp and lift seeds replayed: {job}");
    let entry = app.data_dir.join(format!(
        "objects/{}/v1/prepared.json",
        accepted["object"]["upload"]["id"]
    ));
    let prepared: serde_json::Value =
        serde_json::from_slice(&std::fs::read(entry).unwrap()).unwrap();
    assert_eq!(prepared["object"]["id"], key.as_str());
    assert_eq!(prepared["object"]["geometry"]["type"], "hulls");

    let cone = app.get(&format!("/api/v1/objects/{cone_key}")).await.json();
    assert_eq!(cone["status"], "rejected", "{cone}");
    assert!(
        cone["upload"]["reason"]
            .as_str()
            .unwrap()
            .contains("does not rest"),
        "{cone}"
    );

    // One list: the built-in catalog, then the uploads.
    let all = app.get("/api/v1/objects").await.json();
    let all = all.as_array().unwrap();
    assert_eq!(all.len(), n_builtin + 4);
    assert_eq!(all[n_builtin]["key"], key.as_str());
    // The mesh downloads as uploaded, with its SHA-256 as the ETag.
    let m = app.get(&format!("/api/v1/objects/{key}/mesh")).await;
    assert_eq!(m.status, 200);
    assert_eq!(m.body, obj.as_bytes());
    assert!(m.header("etag").is_some());
    assert_eq!(
        app.get("/api/v1/objects/tennis_ball/mesh").await.status,
        404
    );
    assert_eq!(app.get("/api/v1/objects/no_such").await.status, 404);

    // A_EP on uploads: an augment job names them like built-in objects; every scenario it tried
    // is on the named object, and their kept trajectories draw it in the viewer's replay. A job
    // naming the rejected cone fails with the cone's status.
    let seed = app.upload_seed("grasp", &grasp_seed()).await.json();
    let augment = |object: &str| {
        json!({"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]], "preset": "smoke",
               "overrides": {"objects": [object], "scenarios": 4, "threads": 1}})
    };
    let mut jobs = Vec::new();
    for k in [&key, &cube_key, &cone_key] {
        let r = app.post_json("/api/v1/jobs", &augment(k)).await;
        assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
        jobs.push(r.json()["id"].clone());
    }
    app.drain_queue(DEADLINE).await.unwrap();
    for (k, job) in [&key, &cube_key].into_iter().zip(&jobs) {
        let done = app.get(&format!("/api/v1/jobs/{job}")).await.json();
        assert_eq!(done["status"], "succeeded", "{done}");
        let r = &done["result"];
        eprintln!(
            "A_EP on {k}: {} of {} attempts kept",
            r["successes"], r["attempts"]
        );
        let ds = app
            .get(&format!(
                "/api/v1/datasets/{}",
                done["result"]["dataset_id"]
            ))
            .await
            .json();
        let scenarios = ds["scenarios"].as_array().unwrap();
        assert_eq!(scenarios.len(), 4, "{ds}");
        assert!(
            scenarios.iter().all(|s| s["object_id"] == k.as_str()),
            "{ds}"
        );
        assert!(
            scenarios.iter().all(|s| s["attempts"].as_i64() > Some(0)),
            "{ds}"
        );
    }
    // The viewer draws each uploaded surface itself (one mesh: the mug's 832 triangles, the
    // cube's 12), not the hulls it collides with; the trajectory names the upload and its
    // preparation.
    for (k, job, mesh) in [(&key, &jobs[0], &mug), (&cube_key, &jobs[1], &cube)] {
        let done = app.get(&format!("/api/v1/jobs/{job}")).await.json();
        let obj = app.get(&format!("/api/v1/objects/{k}")).await.json();
        let replay = first_replay_on(&app, &done, k).await;
        let drawn: Vec<&serde_json::Value> = replay["shapes"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["frame"] == "object")
            .collect();
        assert_eq!(drawn.len(), 1, "{k}: {replay}");
        assert_eq!(drawn[0]["shape"]["type"], "mesh", "{k}: {replay}");
        assert_eq!(
            drawn[0]["shape"]["triangles"].as_array().unwrap().len(),
            mesh.triangles.len(),
            "{k}"
        );
        assert_eq!(replay["object_source"]["upload_id"], obj["upload"]["id"]);
        assert_eq!(replay["object_source"]["version"], 1);
        assert_eq!(
            replay["object_source"]["mesh_sha256"],
            obj["upload"]["sha256"]
        );
    }
    let cube_obj = app.get(&format!("/api/v1/objects/{cube_key}")).await.json();
    let failed = app.get(&format!("/api/v1/jobs/{}", jobs[2])).await.json();
    assert_eq!(failed["status"], "failed", "{failed}");
    assert!(
        failed["error"].as_str().unwrap().contains("is rejected"),
        "{failed}"
    );

    // A smoke flywheel that introduces the cube and the mug, one per iteration as the smoke
    // schedule brings objects in: T_O(1) is the cube (iteration 1's rollouts try it, and with
    // `introduced` A_EP, D_2 edits the seed's demos onto it), T_O(2) the mug (iteration 2's
    // residual trains on it), and both T_OEPs draw from them. A flywheel naming a built-in
    // object instead fails saying so.
    let flywheel = |objects: serde_json::Value| {
        json!({"kind": "flywheel", "task": "grasp", "seed_ids": [seed["id"]], "preset": "smoke",
               "overrides": {"iterations": 2, "aep_objects": "introduced", "objects": objects}})
    };
    let r = app
        .post_json("/api/v1/jobs", &flywheel(json!([cube_key, key])))
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let fly = r.json()["id"].clone();
    let r = app
        .post_json("/api/v1/jobs", &flywheel(json!(["tennis_ball"])))
        .await;
    let builtin_fly = r.json()["id"].clone();
    app.drain_queue(DEADLINE).await.unwrap();
    let done = app.get(&format!("/api/v1/jobs/{fly}")).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");
    let run: serde_json::Value = serde_json::from_slice(
        &std::fs::read(app.data_dir.join(format!("jobs/{fly}/run/run.json"))).unwrap(),
    )
    .unwrap();
    let plan = &run["plan"];
    assert_eq!(plan["objects"][1], cube_key.as_str(), "{plan}");
    assert_eq!(plan["objects"][2], key.as_str(), "{plan}");
    assert_eq!(plan["iterations"][0]["new_objects"], json!([cube_key]));
    assert_eq!(plan["iterations"][1]["new_objects"], json!([key]));
    let introduced = run["config"]["introduce"].as_array().unwrap();
    assert_eq!(introduced.len(), 2);
    assert_eq!(
        introduced[0]["source"]["upload_id"],
        cube_obj["upload"]["id"]
    );
    let stage = |name: &str| -> serde_json::Value {
        let p = app
            .data_dir
            .join(format!("jobs/{fly}/run/stages/{name}.json"));
        serde_json::from_slice(&std::fs::read(&p).unwrap_or_else(|e| panic!("{name}: {e}")))
            .unwrap()
    };
    // The residual of iteration 2 was trained on the mug, and T_O(2) measured on it.
    stage("iter-2-train_residual");
    let to2 = stage("iter-2-eval_objects");
    assert!(to2.to_string().contains(key.as_str()), "{to2}");
    let oep_objects: Vec<&str> = run["oep"]
        .as_array()
        .unwrap()
        .iter()
        .chain(run["oep_dev"].as_array().unwrap())
        .map(|s| s["object"].as_str().unwrap())
        .collect();
    assert!(oep_objects.contains(&key.as_str()), "{oep_objects:?}");
    let rollout = stage("iter-1-rollout");
    assert!(
        rollout["per_object"][&cube_key][0].as_u64() >= Some(1),
        "{rollout}"
    );
    let replay = first_replay_on(&app, &done, &cube_key).await;
    assert_eq!(replay["object_id"], cube_key.as_str());
    assert_eq!(
        replay["object_source"]["upload_id"],
        cube_obj["upload"]["id"]
    );
    // The run's policies re-evaluated from its directory alone (the objects are in run.json).
    let r = app
        .post_json(
            "/api/v1/jobs",
            &json!({"kind": "evaluate", "task": "grasp", "preset": "smoke",
                    "overrides": {"run_job": fly, "runs": 1}}),
        )
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let eval = r.json()["id"].clone();
    // A baseline introduces the same uploads, so it is scored on the same objects.
    let r = app
        .post_json(
            "/api/v1/jobs",
            &json!({"kind": "baseline", "task": "grasp", "seed_ids": [seed["id"]],
                    "preset": "smoke", "overrides": {"kind": "replay_only_default",
                    "objects": [cube_key, key]}}),
        )
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let baseline = r.json()["id"].clone();
    app.drain_queue(DEADLINE).await.unwrap();
    let done = app.get(&format!("/api/v1/jobs/{eval}")).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");
    let done = app.get(&format!("/api/v1/jobs/{baseline}")).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");
    let brun: serde_json::Value = serde_json::from_slice(
        &std::fs::read(app.data_dir.join(format!("jobs/{baseline}/run/run.json"))).unwrap(),
    )
    .unwrap();
    let objects = |r: &serde_json::Value| r["plan"]["objects"].as_array().unwrap()[1..3].to_vec();
    assert_eq!(objects(&brun), objects(&run));
    assert_eq!(objects(&brun), [json!(cube_key), json!(key)]);
    let failed = app.get(&format!("/api/v1/jobs/{builtin_fly}")).await.json();
    assert_eq!(failed["status"], "failed", "{failed}");
    assert!(
        failed["error"]
            .as_str()
            .unwrap()
            .contains("is not an uploaded object"),
        "{failed}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_object_uploads_get_a_4xx_and_leave_nothing() {
    let app = spawn_app().await;
    let cube = dexfly_mesh::fixtures::cuboid([0.05; 3]);
    let ten_km = dexfly_mesh::fixtures::cuboid([10_000.0, 10.0, 10.0]);
    let flat = dexfly_mesh::fixtures::flat();
    let q = "name=x&category=box&tasks=grasp&mass_kg=0.1";
    // (query, content type, body, status, code, a word the message must hold)
    type Case = (
        String,
        &'static str,
        Vec<u8>,
        u16,
        &'static str,
        &'static str,
    );
    let cases: Vec<Case> = vec![
        (
            q.into(),
            "model/obj",
            b"v 0 0 0\nv 1 x 0\n".to_vec(),
            422,
            "invalid_mesh",
            "line 2",
        ),
        (
            q.into(),
            "model/obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n".to_vec(),
            422,
            "invalid_mesh",
            "out of range",
        ),
        (
            q.into(),
            "model/obj",
            vec![],
            422,
            "invalid_mesh",
            "no triangles",
        ),
        (
            q.into(),
            "model/stl",
            cube.to_stl()[..100].to_vec(),
            422,
            "invalid_mesh",
            "counts 12",
        ),
        (
            q.into(),
            "model/gltf-binary",
            cube.to_glb()[..200].to_vec(),
            422,
            "invalid_mesh",
            "the container",
        ),
        (
            q.into(),
            "model/obj",
            ten_km.to_obj().into_bytes(),
            422,
            "object_out_of_scale",
            "10000.000 m",
        ),
        (
            q.into(),
            "model/obj",
            flat.to_obj().into_bytes(),
            422,
            "zero_volume",
            "flat",
        ),
        (
            q.into(),
            "application/octet-stream",
            cube.to_obj().into_bytes(),
            415,
            "unsupported_media_type",
            "model/obj",
        ),
        (
            "name=x&category=bowl&tasks=grasp&mass_kg=0.1".into(),
            "model/obj",
            cube.to_obj().into_bytes(),
            422,
            "invalid_object",
            "bowl",
        ),
        (
            "name=x&category=box&tasks=pour&mass_kg=0.1".into(),
            "model/obj",
            cube.to_obj().into_bytes(),
            422,
            "invalid_object",
            "pour",
        ),
        (
            "name=x&category=box&tasks=fly&mass_kg=0.1".into(),
            "model/obj",
            cube.to_obj().into_bytes(),
            422,
            "unknown_task",
            "fly",
        ),
        (
            "name=x&category=box&tasks=grasp".into(),
            "model/obj",
            cube.to_obj().into_bytes(),
            422,
            "invalid_object",
            "exactly one",
        ),
        (
            "name=x&category=box&tasks=grasp&mass_kg=50".into(),
            "model/obj",
            cube.to_obj().into_bytes(),
            422,
            "invalid_object",
            "mass_kg",
        ),
        // 100 kg in a 5 cm cube: a density no object has.
        (
            "name=x&category=box&tasks=grasp&mass_kg=4".into(),
            "model/obj",
            cube.to_obj().into_bytes(),
            422,
            "invalid_object",
            "kg/m³",
        ),
        (
            "name=x&category=box&tasks=grasp&mass_kg=0.1&units=furlong".into(),
            "model/obj",
            cube.to_obj().into_bytes(),
            422,
            "invalid_object",
            "units",
        ),
        (
            "category=box&tasks=grasp&mass_kg=0.1".into(),
            "model/obj",
            cube.to_obj().into_bytes(),
            422,
            "invalid_object",
            "name",
        ),
    ];
    for (query, ct, body, status, code, needle) in cases {
        let path = format!("/api/v1/objects?{query}");
        assert_refused(&app, &path, ct, &body, status, code, needle).await;
    }
    // A job request cannot queue a preparation itself.
    let r = app
        .post_json(
            "/api/v1/jobs",
            &json!({"kind": "prepare_object", "task": "grasp", "overrides": {"object_id": 1}}),
        )
        .await;
    assert_eq!(r.status, 422);
    assert_eq!(r.json()["code"], "unsupported_kind");
    // Nothing stored: no rows, no mesh files, no temp files, no jobs.
    let all = app.get("/api/v1/objects").await.json();
    assert!(
        all.as_array()
            .unwrap()
            .iter()
            .all(|o| o["source"] == "builtin")
    );
    assert_eq!(app.files_in("objects/meshes"), 0);
    assert_eq!(app.files_in("tmp"), 0);
    assert_eq!(app.get("/api/v1/jobs").await.json(), json!([]));
}

/// A hand-tracking recording of the grasp seed (60 Hz, WebXR axes), as a headset would send.
fn grasp_recording() -> dexfly_teleop::Recording {
    use dexfly_core::{EnvId, PoseId, Task};
    use dexfly_sim::catalog::Catalog;
    let cat = Catalog::bundled().unwrap();
    let obj = cat.seed_object(Task::Grasp).id.clone();
    let sc = dexfly_sim::tasks::scenario(&cat, Task::Grasp, &obj, EnvId(0), PoseId(0)).unwrap();
    dexfly_sim::teleop::scripted_recording(&cat, &sc, 0, Default::default(), 60.0).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hand_tracking_recording_becomes_a_seed_that_a_flywheel_runs_from() {
    let app = spawn_app().await;
    let rec = grasp_recording().to_json();
    let upload = |query: &'static str, body: Vec<u8>| {
        let app = &app;
        async move {
            app.request(
                "POST",
                &format!("/api/v1/seeds/hand-tracking?{query}"),
                Some(("application/json", &body[..])),
                true,
            )
            .await
            .unwrap()
        }
    };
    let r = upload("task=grasp", rec.clone().into_bytes()).await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let job = r.json();
    assert_eq!(job["kind"], "retarget_seed");
    assert_eq!(app.files_in("hand_tracking"), 1);
    assert_eq!(app.drain_queue(DEADLINE).await.unwrap(), 1);
    let done = app.get(&format!("/api/v1/jobs/{}", job["id"])).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["result"]["success"], true, "{done}");
    assert!(
        done["result"]["retarget"]["solves"].as_u64().unwrap() > 100,
        "{done}"
    );
    let id = done["result"]["seed_id"].as_i64().expect("the seed's id");
    let seed = app.get(&format!("/api/v1/seeds/{id}")).await.json();
    assert_eq!(seed["task"], "grasp");
    assert_eq!(seed["replay_status"], "succeeded", "{seed}");
    assert_eq!(seed["replay_success"], true, "{seed}");
    assert_eq!(seed["replay_job_id"], job["id"]);
    assert_eq!(seed["source"], "teleop", "{seed}");
    // Its file is a teleop trajectory carrying the operator's subtask markers.
    let file = app.get(&format!("/api/v1/seeds/{id}/file")).await;
    assert_eq!(file.status, 200);
    let tmp = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(tmp.path(), &file.body).unwrap();
    let traj = dexfly_dataset::read_trajectory(tmp.path()).unwrap();
    assert_eq!(traj.meta.source, dexfly_core::Source::Teleop);
    assert!(traj.meta.config_hash.starts_with("teleop-hand-tracking-v1"));
    assert_eq!(traj.meta.subtasks.len(), 3, "{:?}", traj.meta.subtasks);

    // The same flywheel a scripted seed goes through.
    let r = app
        .post_json(
            "/api/v1/jobs",
            &json!({"kind": "flywheel", "task": "grasp", "seed_ids": [id], "preset": "smoke",
                    "overrides": {"iterations": 1}}),
        )
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let fly = r.json()["id"].clone();
    app.drain_queue(DEADLINE).await.unwrap();
    let fly = app.get(&format!("/api/v1/jobs/{fly}")).await.json();
    assert_eq!(fly["status"], "succeeded", "{fly}");
    let ds = fly["result"]["dataset_id"].as_i64().expect("a dataset");
    let ds = app.get(&format!("/api/v1/datasets/{ds}")).await.json();
    assert!(ds["trajectories"].as_i64().unwrap_or(0) > 0, "{ds}");

    // A recording the arm cannot follow is stored and queued, and its job fails saying why;
    // no seed is registered for it.
    let mut far = grasp_recording();
    far.origin = Some(nalgebra::Isometry3::translation(0.0, 2.5, 0.0));
    let r = upload("task=grasp", far.to_json().into_bytes()).await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let far_job = r.json()["id"].clone();
    app.drain_queue(DEADLINE).await.unwrap();
    let failed = app.get(&format!("/api/v1/jobs/{far_job}")).await.json();
    assert_eq!(failed["status"], "failed", "{failed}");
    assert!(
        failed["error"]
            .as_str()
            .unwrap()
            .contains("the arm spans at most"),
        "{failed}"
    );
    assert_eq!(
        app.get("/api/v1/seeds")
            .await
            .json()
            .as_array()
            .unwrap()
            .len(),
        1
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_hand_tracking_uploads_get_a_4xx_and_store_nothing() {
    let app = spawn_app().await;
    let rec = grasp_recording();
    let good = rec.to_json();
    let mut mm: serde_json::Value = serde_json::from_str(&good).unwrap();
    mm["units"] = json!("mm");
    let mut short: serde_json::Value = serde_json::from_str(&good).unwrap();
    short["frames"] = json!(short["frames"].as_array().unwrap()[..30].to_vec());
    let cases: Vec<(&str, String, u16, &str, &str)> = vec![
        ("", good.clone(), 422, "unknown_task", "say which task"),
        ("task=stack", good.clone(), 422, "unknown_task", "stack"),
        (
            "task=grasp&format=bvh",
            good.clone(),
            422,
            "unsupported_format",
            "bvh",
        ),
        (
            "task=grasp&scale=7",
            good.clone(),
            422,
            "invalid_overrides",
            "scale 7",
        ),
        (
            "task=grasp",
            String::new(),
            422,
            "invalid_recording",
            "empty",
        ),
        (
            "task=grasp",
            "{}".into(),
            422,
            "invalid_recording",
            "missing field",
        ),
        (
            "task=grasp",
            mm.to_string(),
            422,
            "invalid_recording",
            "units",
        ),
        (
            "task=grasp",
            short.to_string(),
            422,
            "invalid_recording",
            "0.48 s",
        ),
        (
            "task=lift",
            good.clone(),
            422,
            "invalid_recording",
            "left hand",
        ),
        (
            "task=grasp&format=vuer",
            good.clone(),
            422,
            "invalid_recording",
            "HAND_MOVE",
        ),
    ];
    for (query, body, status, code, word) in cases {
        let path = format!("/api/v1/seeds/hand-tracking?{query}");
        let json = "application/json";
        assert_refused(&app, &path, json, body.as_bytes(), status, code, word).await;
    }
    // Queued only by uploads, never by a request.
    let r = app
        .post_json(
            "/api/v1/jobs",
            &json!({"kind": "retarget_seed", "task": "grasp"}),
        )
        .await;
    assert_eq!(r.json()["code"], "unsupported_kind");
    assert_eq!(app.get("/api/v1/jobs").await.json(), json!([]));
    assert_eq!(app.files_in("hand_tracking"), 0);
    assert_eq!(app.files_in("tmp"), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_live_keyboard_session_survives_a_reconnect_and_records_a_seed_that_replays() {
    let app = spawn_app().await;
    let open = |body: serde_json::Value| {
        let app = &app;
        async move { app.post_json("/api/v1/teleop/sessions", &body).await }
    };
    // No worker has a live lane: a 503 at once, nothing queued.
    let r = open(json!({ "task": "grasp" })).await;
    assert_eq!(r.status, 503, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["code"], "no_live_worker");
    assert!(r.json()["message"].as_str().unwrap().contains("--server"));
    let lane = app.spawn_live_lane().await;
    for (body, code) in [
        (json!({ "task": "fly" }), "unknown_task"),
        (json!({ "task": "grasp", "env": 99 }), "invalid_overrides"),
        (json!({ "task": "grasp", "pose": 500 }), "invalid_overrides"),
        (json!({ "task": "grasp", "idle_s": 1 }), "invalid_overrides"),
        (
            json!({ "task": "grasp", "object": "no_such" }),
            "invalid_overrides",
        ),
    ] {
        let r = open(body.clone()).await;
        assert_eq!(r.json()["code"], code, "{body}: {}", r.json());
    }
    let jobs = app.get("/api/v1/jobs").await.json();
    assert_eq!(
        jobs.as_array().map_or(0, Vec::len),
        0,
        "refusals queue nothing: {jobs}"
    );

    let r = open(json!({ "task": "grasp" })).await;
    assert_eq!(r.status, 201, "{}", r.json());
    let id = r.json()["id"].as_i64().unwrap();
    let socket = r.json()["socket"].as_str().unwrap().to_string();
    // The one live slot is taken.
    let r = open(json!({ "task": "grasp" })).await;
    assert_eq!(r.status, 503);
    assert!(
        r.json()["message"]
            .as_str()
            .unwrap()
            .contains("every live slot is taken")
    );

    let base = format!("ws://{}{socket}", app.addr);
    assert!(
        tokio_tungstenite::connect_async(base.as_str())
            .await
            .is_err(),
        "no token, no socket"
    );
    let worker_url = format!(
        "ws://{}/api/v1/teleop/sessions/{id}/worker?key=not-the-key",
        app.addr
    );
    assert!(
        tokio_tungstenite::connect_async(worker_url.as_str())
            .await
            .is_err()
    );
    let url = format!("{base}?token={}", app.token);
    let mut ws = browser::connect(&url).await;
    let hello = browser::until(&mut ws, "hello", |m| m["type"] == "hello").await;
    assert_eq!(hello["task"], "grasp");
    assert_eq!(hello["arms"], json!(["right"]));
    let frames = hello["frames"].as_array().unwrap().len();
    assert!(frames > 10 && hello["shapes"].as_array().unwrap().len() >= frames);
    // A malformed message is refused by the bridge; the session goes on.
    browser::send(
        &mut ws,
        json!({ "type": "input", "seq": 1, "source": "keyboard", "arms": [] }),
    )
    .await;
    let e = browser::until(&mut ws, "the refusal", |m| m["type"] == "error").await;
    assert!(e["message"].as_str().unwrap().contains("1 or 2"), "{e}");

    browser::send(&mut ws, json!({ "type": "record" })).await;
    browser::until(&mut ws, "the recording's start", |m| {
        m["type"] == "state" && m["recording"] == true && m["step"] == 0
    })
    .await;
    // As the page does: an input sample every control period; the socket dropped once at step 20.
    let drive = browser::drive_grasp(&mut ws, &url, Some(20)).await;
    let (last, mut latency_ms, reconnected) = (drive.last, drive.latency_ms, drive.reconnected);
    assert!(reconnected);
    assert_eq!(last["success"], true, "the keyboard plan grasps: {last}");
    assert_eq!(last["held"], true);
    let steps = last["step"].as_u64().unwrap();
    browser::send(&mut ws, json!({ "type": "stop", "save": true })).await;
    let ended = browser::until(&mut ws, "the end", |m| m["type"] == "ended").await;
    assert_eq!(ended["reason"], "saved", "{ended}");
    let seed_id = ended["seed_id"].as_i64().expect("a seed id");
    let p50 = percentile(&mut latency_ms, 0.5);
    let p95 = percentile(&mut latency_ms, 0.95);
    eprintln!("live grasp: {steps} steps, input → state p50 {p50:.1} ms, p95 {p95:.1} ms");

    let job = app.get(&format!("/api/v1/jobs/{id}")).await.json();
    assert_eq!(job["kind"], "teleop");
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["result"]["seed_id"], seed_id);
    let seed = app.get(&format!("/api/v1/seeds/{seed_id}")).await.json();
    assert_eq!(seed["source"], "teleop");
    assert_eq!(seed["steps"].as_u64(), Some(steps));
    assert_eq!(
        seed["replay_status"], "pending",
        "its replay check is queued"
    );
    assert_eq!(app.drain_queue(DEADLINE).await.unwrap(), 1);
    let seed = app.get(&format!("/api/v1/seeds/{seed_id}")).await.json();
    assert_eq!(seed["replay_status"], "succeeded", "{seed}");
    assert_eq!(
        seed["replay_success"], true,
        "the stored take replays to success"
    );
    let file = app.get(&format!("/api/v1/seeds/{seed_id}/file")).await;
    assert_eq!(file.status, 200);
    let traj = dexfly_dataset::read_bytes(&file.body).unwrap();
    let names: Vec<_> = traj.meta.subtasks.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["approach", "grasp", "lift"]);
    let inputs = dexfly_dataset::json_messages(&file.body, "/teleop/input").unwrap();
    assert_eq!(
        inputs.len() as u64,
        steps,
        "one input record per control step"
    );
    assert_eq!(inputs[1].1["source"], "keyboard");
    lane.abort();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_discarded_or_idle_session_stores_nothing_and_frees_its_slot() {
    let app = spawn_app().await;
    let lane = app.spawn_live_lane().await;
    // Opens a session and connects its browser socket: (session id, socket).
    let open = |body: serde_json::Value| {
        let app = &app;
        async move {
            let r = app.post_json("/api/v1/teleop/sessions", &body).await;
            assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
            let s = r.json();
            let socket = s["socket"].as_str().unwrap();
            let url = format!("ws://{}{socket}?token={}", app.addr, app.token);
            (s["id"].as_i64().unwrap(), browser::connect(&url).await, url)
        }
    };
    // Polls until session `id`'s job is no longer running.
    let ended_job = |id: i64| {
        let app = &app;
        async move {
            app.poll("the session's end", DEADLINE, || async {
                let j = app.get(&format!("/api/v1/jobs/{id}")).await.json();
                (j["status"] != "running").then_some(j)
            })
            .await
        }
    };
    let (id, mut ws, _) = open(json!({ "task": "lift", "idle_s": 30 })).await;
    let hello = browser::until(&mut ws, "hello", |m| m["type"] == "hello").await;
    assert_eq!(hello["arms"], json!(["right", "left"]));
    browser::send(&mut ws, json!({ "type": "record" })).await;
    browser::send(&mut ws, json!({ "type": "stop", "save": false })).await;
    let ended = browser::until(&mut ws, "the end", |m| m["type"] == "ended").await;
    assert_eq!(ended["reason"], "discarded");
    let job = ended_job(id).await;
    assert_eq!(job["status"], "canceled", "{job}");
    // The slot is free again; a session nobody touches times out and fails with the reason.
    let (id, mut ws, url) = open(json!({ "task": "grasp", "idle_s": 5 })).await;
    let ended = browser::until(&mut ws, "the idle end", |m| m["type"] == "ended").await;
    assert_eq!(ended["reason"], "idle", "{ended}");
    let job = ended_job(id).await;
    assert_eq!(job["status"], "failed");
    assert!(
        job["error"]
            .as_str()
            .unwrap()
            .contains("no operator activity"),
        "{job}"
    );
    let seeds = app.get("/api/v1/seeds").await.json();
    assert_eq!(
        seeds.as_array().map_or(0, Vec::len),
        0,
        "nothing stored: {seeds}"
    );
    // A socket to an ended session is refused with its status.
    assert!(
        tokio_tungstenite::connect_async(url.as_str())
            .await
            .is_err()
    );
    lane.abort();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_live_session_runs_over_tls_with_the_worker_dialing_wss() {
    let dir = tempfile::tempdir().unwrap();
    let Some((cert, key)) = dexfly_server::test_support::self_signed_cert(dir.path()) else {
        eprintln!("openssl is missing: skipped");
        return;
    };
    let app = dexfly_e2e::spawn_app_tls(dexfly_server::tls::acceptor(&cert, &key).unwrap()).await;
    let base = format!("https://{}", app.addr);
    // Without the certificate to trust, the worker cannot dial: the session fails saying so.
    let mut lane = app.live_lane();
    lane.server = base.clone();
    let open = |key: &'static str| {
        let store = app.store.clone();
        async move {
            let payload = json!({ "task": "grasp", "overrides": {} });
            let now = dexfly_store::now_ms();
            store
                .teleop()
                .open_session("grasp", &payload, key, now)
                .await
                .unwrap()
                .unwrap()
        }
    };
    let lane_task = app.spawn_lane(lane.clone()).await;
    let job = open("k").await;
    let failed = app
        .poll("the session without a CA", DEADLINE, || async {
            let j = app.store.jobs().get(job.id).await.unwrap().unwrap();
            (j.status.as_str() == "failed").then_some(j)
        })
        .await;
    assert!(failed.error.unwrap().contains("--server-ca"));
    lane_task.abort();
    // With it, a browser over wss gets the scene and can end the session.
    lane.server_ca = Some(cert.clone());
    let lane_task = app.spawn_lane(lane).await;
    let job = open("k2").await;
    let cfg = dexfly_server::test_support::client_trusting(&cert);
    let tcp = tokio::net::TcpStream::connect(app.addr).await.unwrap();
    let tls = tokio_rustls::TlsConnector::from(std::sync::Arc::new(cfg))
        .connect(
            rustls::pki_types::ServerName::try_from("127.0.0.1").unwrap(),
            tcp,
        )
        .await
        .unwrap();
    let url = format!(
        "wss://{}/api/v1/teleop/sessions/{}/ws?token={}",
        app.addr, job.id, app.token
    );
    let (mut ws, _) = tokio_tungstenite::client_async(url.as_str(), tls)
        .await
        .unwrap();
    use futures_util::{SinkExt, StreamExt};
    let hello = loop {
        let m = ws.next().await.expect("a message").expect("a frame");
        let v: serde_json::Value = serde_json::from_str(m.to_text().unwrap()).unwrap();
        if v["type"] == "hello" {
            break v;
        }
    };
    assert_eq!(hello["task"], "grasp");
    ws.send(tokio_tungstenite::tungstenite::Message::text(
        json!({ "type": "stop", "save": false }).to_string(),
    ))
    .await
    .unwrap();
    let ended = loop {
        let m = ws.next().await.expect("a message").expect("a frame");
        let v: serde_json::Value =
            serde_json::from_str(m.to_text().unwrap_or("{}")).unwrap_or_default();
        if v["type"] == "ended" {
            break v;
        }
    };
    assert_eq!(ended["reason"], "discarded");
    lane_task.abort();
}

/// The scenarios (object, environment, pose) of a dataset's trajectories.
async fn scenarios_of(app: &TestApp, ds: i64) -> std::collections::BTreeSet<(String, i64, i64)> {
    let rows = app
        .get(&format!("/api/v1/datasets/{ds}/trajectories"))
        .await
        .json();
    rows.as_array()
        .unwrap()
        .iter()
        .map(|t| {
            (
                t["object_id"].as_str().unwrap().to_owned(),
                t["env_id"].as_i64().unwrap(),
                t["pose_id"].as_i64().unwrap(),
            )
        })
        .collect()
}

/// Issue 24's derived datasets on a smoke flywheel's dataset: a filter to the successes of two
/// objects, its split by scenario, the train split exported; the parent refused deletion while
/// its export job is queued, then deleted with its children's files kept, and the last reference
/// taking the files with it.
#[tokio::test]
async fn a_flywheel_dataset_is_filtered_split_exported_and_deleted_by_reference() {
    let app = spawn_app().await;
    let seed = app.upload_seed("grasp", &grasp_seed()).await.json();
    // `introduced` A_EP edits the seed's demos onto the objects iteration 1 brings in, so the
    // final dataset holds more than the seed's object.
    let r = app
        .post_json(
            "/api/v1/jobs",
            &json!({"kind": "flywheel", "task": "grasp", "seed_ids": [seed["id"]],
                    "preset": "smoke", "overrides": {"aep_objects": "introduced"}}),
        )
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let fly = r.json()["id"].as_i64().unwrap();
    app.drain_queue(DEADLINE).await.unwrap();
    let done = app.get(&format!("/api/v1/jobs/{fly}")).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");
    let parent_id = done["result"]["dataset_id"].as_i64().unwrap();
    let parent = app
        .get(&format!("/api/v1/datasets/{parent_id}"))
        .await
        .json();
    let rows = app
        .get(&format!("/api/v1/datasets/{parent_id}/trajectories"))
        .await
        .json();
    let rows = rows.as_array().unwrap();
    let objects: std::collections::BTreeSet<&str> = rows
        .iter()
        .map(|t| t["object_id"].as_str().unwrap())
        .collect();
    assert!(objects.len() >= 2, "{parent}");
    let two: Vec<&str> = objects.iter().take(2).copied().collect();
    let expected = rows
        .iter()
        .filter(|t| two.contains(&t["object_id"].as_str().unwrap()) && t["success"] == true)
        .count();

    // Filter: the successes of two objects.
    let r = app
        .post_json(
            "/api/v1/datasets",
            &json!({"op": "filter", "parents": [parent_id],
                    "select": {"objects": two, "success": true}}),
        )
        .await;
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let made = r.json();
    let child = &made[0];
    let child_id = child["id"].as_i64().unwrap();
    assert_eq!(child["trajectories"], expected);
    assert_eq!(child["source"], "derived");
    assert_eq!(child["job_id"], serde_json::Value::Null);
    assert_eq!(child["operation"]["op"], "filter");
    assert_eq!(
        child["lineage"]["parents"],
        json!([{"id": parent_id, "exists": true}])
    );
    let parent = app
        .get(&format!("/api/v1/datasets/{parent_id}"))
        .await
        .json();
    assert_eq!(parent["lineage"]["children"], json!([child_id]));
    // No file was copied: the child's rows point at the parent's files (same SHA-256).
    let child_rows = app
        .get(&format!("/api/v1/datasets/{child_id}/trajectories"))
        .await
        .json();
    for t in child_rows.as_array().unwrap() {
        assert!(rows.iter().any(|p| p["sha256"] == t["sha256"]), "{t}");
    }

    // Split by scenario: none in both, together the child's.
    let r = app
        .post_json(
            "/api/v1/datasets",
            &json!({"op": "split", "parents": [child_id], "validation": 0.5}),
        )
        .await;
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let parts = r.json();
    let (train, val) = (
        parts[0]["id"].as_i64().unwrap(),
        parts[1]["id"].as_i64().unwrap(),
    );
    assert_eq!(parts[0]["operation"]["part"], "train");
    assert_eq!(parts[1]["operation"]["part"], "validation");
    let (st, sv) = (
        scenarios_of(&app, train).await,
        scenarios_of(&app, val).await,
    );
    assert!(st.is_disjoint(&sv), "{st:?} {sv:?}");
    let all: std::collections::BTreeSet<_> = st.union(&sv).cloned().collect();
    assert_eq!(all, scenarios_of(&app, child_id).await);

    // Merged back, the halves are the child again; a sample keeps one trajectory a scenario.
    // Both only reference files, so deleting them removes none.
    let r = app
        .post_json(
            "/api/v1/datasets",
            &json!({"op": "merge", "parents": [train, val]}),
        )
        .await;
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let merged = r.json()[0].clone();
    let merged_id = merged["id"].as_i64().unwrap();
    assert_eq!(merged["trajectories"], expected);
    assert_eq!(scenarios_of(&app, merged_id).await, all);
    let r = app
        .post_json(
            "/api/v1/datasets",
            &json!({"op": "sample", "parents": [merged_id], "per_scenario": 1, "seed": 7}),
        )
        .await;
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let sampled = r.json()[0].clone();
    assert_eq!(sampled["trajectories"], all.len());
    assert_eq!(
        sampled["lineage"]["parents"],
        json!([{"id": merged_id, "exists": true}])
    );
    for id in [sampled["id"].as_i64().unwrap(), merged_id] {
        let r = app.delete(&format!("/api/v1/datasets/{id}")).await;
        assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
        assert_eq!(r.json()["files_removed"], 0, "{}", r.json());
    }

    // Refusals name what is wrong and store nothing.
    let before = app
        .get("/api/v1/datasets")
        .await
        .json()
        .as_array()
        .unwrap()
        .len();
    for (body, status, code, word) in [
        (
            json!({"op": "filter", "parents": [parent_id], "select": {"objects": ["mgu"]}}),
            422,
            "invalid_derivation",
            "`mgu`",
        ),
        (
            json!({"op": "filter", "parents": [parent_id], "select": {"success": false}}),
            422,
            "empty_selection",
            "matches",
        ),
        (
            json!({"op": "merge", "parents": [parent_id]}),
            422,
            "invalid_derivation",
            "2 to 16",
        ),
        (
            json!({"op": "sample", "parents": [424242], "per_scenario": 1}),
            422,
            "unknown_dataset",
            "424242",
        ),
        (
            json!({"op": "filter", "parents": [parent_id], "where": {}}),
            400,
            "bad_request",
            "where",
        ),
    ] {
        let bytes = serde_json::to_vec(&body).unwrap();
        assert_refused(
            &app,
            "/api/v1/datasets",
            "application/json",
            &bytes,
            status,
            code,
            word,
        )
        .await;
    }
    let after = app
        .get("/api/v1/datasets")
        .await
        .json()
        .as_array()
        .unwrap()
        .len();
    assert_eq!(before, after);

    // The train split exports like any dataset (its own export folder).
    let url = format!("/api/v1/datasets/{train}/archive?format=lerobot");
    assert_eq!(app.get(&url).await.status, 202);
    // An export of the parent holds it: deleting it is refused while that job is queued.
    let r = app
        .get(&format!("/api/v1/datasets/{parent_id}/archive?format=hdf5"))
        .await;
    assert_eq!(r.status, 202);
    let holder = r.json()["id"].as_i64().unwrap();
    let r = app.delete(&format!("/api/v1/datasets/{parent_id}")).await;
    assert_eq!(r.status, 409, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["code"], "dataset_in_use");
    assert!(
        r.json()["message"]
            .as_str()
            .unwrap()
            .contains(&format!("job {holder}")),
        "{}",
        r.json()
    );
    assert_eq!(app.drain_queue(DEADLINE).await.unwrap(), 2);
    let tar = app.get(&url).await;
    assert_eq!(tar.status, 200);
    let member = format!("dataset-{train}-lerobot/");
    assert_eq!(&tar.body[..member.len()], member.as_bytes());

    // Now the parent goes, with its export; the files its children use stay.
    let mcaps = mcap_files(&app.data_dir.join(format!("jobs/{fly}")));
    let r = app.delete(&format!("/api/v1/datasets/{parent_id}")).await;
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let gone = r.json();
    assert_eq!(gone["trajectories"], rows.len());
    assert_eq!(gone["files_kept"], expected);
    assert_eq!(gone["files_removed"], rows.len() - expected);
    assert_eq!(
        gone["exports_removed"],
        json!([format!("exports/dataset-{parent_id}-hdf5")])
    );
    assert_eq!(
        mcap_files(&app.data_dir.join(format!("jobs/{fly}"))),
        mcaps - (rows.len() - expected)
    );
    assert_eq!(
        app.get(&format!("/api/v1/datasets/{parent_id}"))
            .await
            .status,
        404
    );
    let child = app
        .get(&format!("/api/v1/datasets/{child_id}"))
        .await
        .json();
    assert_eq!(
        child["lineage"]["parents"],
        json!([{"id": parent_id, "exists": false}])
    );
    // The child's files still download whole; so does the train split's export.
    let t = &child_rows[0];
    let file = app
        .get(&format!("/api/v1/trajectories/{}/file", t["id"]))
        .await;
    assert_eq!(file.status, 200);
    assert_eq!(file.body.len() as i64, t["size_bytes"].as_i64().unwrap());
    assert_eq!(app.get(&url).await.status, 200);

    // The child and its halves reference the same files: each file goes with the last row
    // that references it (the halves' scenarios are disjoint).
    let r = app
        .delete(&format!("/api/v1/datasets/{child_id}"))
        .await
        .json();
    assert_eq!(
        (&r["files_removed"], &r["files_kept"]),
        (&json!(0), &json!(expected)),
        "{r}"
    );
    let r = app
        .delete(&format!("/api/v1/datasets/{train}"))
        .await
        .json();
    assert_eq!(r["files_removed"], parts[0]["trajectories"], "{r}");
    assert_eq!(
        r["exports_removed"],
        json!([format!("exports/dataset-{train}-lerobot")])
    );
    let r = app.delete(&format!("/api/v1/datasets/{val}")).await.json();
    assert_eq!(r["files_removed"], parts[1]["trajectories"], "{r}");
    assert_eq!(
        app.delete(&format!("/api/v1/datasets/{val}")).await.status,
        404
    );
    assert_eq!(
        mcap_files(&app.data_dir.join(format!("jobs/{fly}"))),
        mcaps - rows.len()
    );
    let file = app
        .get(&format!("/api/v1/trajectories/{}/file", t["id"]))
        .await;
    assert_eq!(file.status, 404);
}

/// `.mcap` files under `dir`, recursively.
fn mcap_files(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |entries| {
        entries
            .flatten()
            .map(|e| {
                let p = e.path();
                if p.is_dir() {
                    mcap_files(&p)
                } else {
                    usize::from(p.extension().is_some_and(|x| x == "mcap"))
                }
            })
            .sum()
    })
}

/// What a callback receiver got: the request head's lines and the body.
type Received = (Vec<String>, Vec<u8>);

/// A loopback callback receiver (plain, or TLS with `acceptor`) answering the `statuses` in turn
/// (the last one from then on), sending every request it got down the channel.
async fn callback_receiver(
    statuses: Vec<u16>,
    acceptor: Option<tokio_rustls::TlsAcceptor>,
) -> (u16, tokio::sync::mpsc::UnboundedReceiver<Received>) {
    use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
    async fn serve<S: AsyncRead + AsyncWrite + Unpin>(mut s: S, status: u16) -> Option<Received> {
        let mut buf = Vec::new();
        let mut chunk = [0u8; 4096];
        let head_end = loop {
            if let Some(p) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
                break p;
            }
            let n = s.read(&mut chunk).await.ok()?;
            if n == 0 {
                return None;
            }
            buf.extend_from_slice(&chunk[..n]);
        };
        let head: Vec<String> = String::from_utf8_lossy(&buf[..head_end])
            .split("\r\n")
            .map(str::to_owned)
            .collect();
        let len: usize = head
            .iter()
            .find_map(|l| {
                l.to_ascii_lowercase()
                    .strip_prefix("content-length: ")
                    .map(|v| v.trim().parse().unwrap())
            })
            .unwrap_or(0);
        let mut body = buf[head_end + 4..].to_vec();
        while body.len() < len {
            let n = s.read(&mut chunk).await.ok()?;
            if n == 0 {
                break;
            }
            body.extend_from_slice(&chunk[..n]);
        }
        let reply =
            format!("HTTP/1.1 {status} X\r\nContent-Length: 0\r\nConnection: close\r\n\r\n");
        s.write_all(reply.as_bytes()).await.ok()?;
        let _ = s.shutdown().await;
        Some((head, body))
    }
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let port = listener.local_addr().unwrap().port();
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    tokio::spawn(async move {
        for k in 0.. {
            let Ok((tcp, _)) = listener.accept().await else {
                return;
            };
            let status = statuses[k.min(statuses.len() - 1)];
            let got = match &acceptor {
                Some(a) => match a.accept(tcp).await {
                    Ok(tls) => serve(tls, status).await,
                    Err(_) => None,
                },
                None => serve(tcp, status).await,
            };
            if let Some(got) = got {
                let _ = tx.send(got);
            }
        }
    });
    (port, rx)
}

fn header<'a>(head: &'a [String], name: &str) -> Option<&'a str> {
    head.iter().find_map(|l| {
        let (k, v) = l.split_once(": ")?;
        k.eq_ignore_ascii_case(name).then_some(v)
    })
}

/// Issue 24's `callback_url`: a job's end POSTed, signed, to a loopback receiver that fails the
/// first try (retried after the backoff) and takes the second; a delivery to a closed port
/// spends its tries and is marked failed; an `https://` receiver with its own CA; refusals at the
/// edge. Deliveries are driven by hand (`deliver_due`), not by a clock.
#[tokio::test]
async fn a_job_end_is_posted_signed_to_its_callback_with_retries() {
    use hmac::Mac;
    let app = spawn_app().await;
    let seed = app.upload_seed("grasp", &grasp_seed()).await.json();
    app.drain_queue(DEADLINE).await.unwrap(); // the seed's replay
    let mut delivery = dexfly_server::callbacks::Delivery::new(&[]).unwrap();
    delivery.backoff = Duration::from_millis(1);
    delivery.max_attempts = 3;
    let augment = |callback: serde_json::Value| {
        let mut job = json!({"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]],
                             "preset": "smoke", "overrides": {"scenarios": 1, "threads": 1}});
        job.as_object_mut()
            .unwrap()
            .extend(callback.as_object().unwrap().clone());
        job
    };

    // Refused at the edge, nothing queued.
    for (cb, word) in [
        (json!({"callback_url": "ftp://127.0.0.1/x"}), "scheme"),
        (
            json!({"callback_url": "http://user:pw@127.0.0.1/x"}),
            "user info",
        ),
        (
            json!({"callback_url": "http://127.0.0.1:9/x", "callback_secret": "short"}),
            "callback_secret",
        ),
        (
            json!({"callback_secret": "0123456789abcdef"}),
            "without a callback_url",
        ),
    ] {
        let r = app.post_json("/api/v1/jobs", &augment(cb.clone())).await;
        assert_eq!(r.status, 422, "{cb}: {}", String::from_utf8_lossy(&r.body));
        assert_eq!(r.json()["code"], "invalid_callback");
        assert!(
            r.json()["message"].as_str().unwrap().contains(word),
            "{}",
            r.json()
        );
    }
    assert!(
        app.get("/api/v1/jobs?status=queued")
            .await
            .json()
            .as_array()
            .unwrap()
            .is_empty()
    );

    // A receiver that answers 503 once, then 204.
    let (port, mut got) = callback_receiver(vec![503, 204], None).await;
    let secret = "0123456789abcdef-secret";
    let url = format!("http://127.0.0.1:{port}/hooks/dexfly?run=7");
    let r = app
        .post_json(
            "/api/v1/jobs",
            &augment(json!({"callback_url": url, "callback_secret": secret})),
        )
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let queued = r.json();
    let job = queued["id"].as_i64().unwrap();
    assert_eq!(queued["callback"]["secret"], secret);
    assert_eq!(queued["callback"]["state"], "pending");
    // Nothing is sent while the job runs.
    assert_eq!(
        dexfly_server::callbacks::deliver_due(&app.store, &delivery)
            .await
            .unwrap(),
        0
    );
    app.drain_queue(DEADLINE).await.unwrap();
    assert_eq!(
        dexfly_server::callbacks::deliver_due(&app.store, &delivery)
            .await
            .unwrap(),
        1
    );
    let cbs = app
        .get(&format!("/api/v1/jobs/{job}/callbacks"))
        .await
        .json();
    assert_eq!(
        (
            &cbs[0]["state"],
            &cbs[0]["attempts"],
            &cbs[0]["last_status"]
        ),
        (&json!("pending"), &json!(1), &json!(503))
    );
    assert!(
        cbs[0].get("secret").is_none(),
        "the secret is shown only once: {cbs}"
    );
    let cbs = app
        .poll("the retried delivery", DEADLINE, || async {
            dexfly_server::callbacks::deliver_due(&app.store, &delivery)
                .await
                .unwrap();
            let cbs = app
                .get(&format!("/api/v1/jobs/{job}/callbacks"))
                .await
                .json();
            (cbs[0]["state"] == "delivered").then_some(cbs)
        })
        .await;
    assert_eq!(
        (&cbs[0]["attempts"], &cbs[0]["last_status"]),
        (&json!(2), &json!(204))
    );
    let (first, _) = got.recv().await.unwrap();
    let (head, body) = got.recv().await.unwrap();
    assert_eq!(head[0], "POST /hooks/dexfly?run=7 HTTP/1.1");
    assert_eq!(
        header(&first, "x-dexfly-delivery"),
        Some(format!("{}-1", cbs[0]["id"]).as_str())
    );
    assert_eq!(
        header(&head, "x-dexfly-delivery"),
        Some(format!("{}-2", cbs[0]["id"]).as_str())
    );
    // The signature: HMAC-SHA256 of "<t>.<body>" under the secret, checked here independently.
    let sig = header(&head, "x-dexfly-signature").unwrap();
    let (t, v1) = sig.split_once(",v1=").unwrap();
    let t = t.strip_prefix("t=").unwrap();
    let mut mac = hmac::Hmac::<sha2::Sha256>::new_from_slice(secret.as_bytes()).unwrap();
    mac.update(format!("{t}.").as_bytes());
    mac.update(&body);
    mac.verify_slice(&hex::decode(v1).unwrap())
        .expect("the signature verifies");
    let summary: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(summary["event"], "job.ended");
    assert_eq!(summary["sent_at"].to_string(), t);
    assert_eq!(summary["attempt"], 2);
    assert_eq!(summary["job"]["id"], job);
    assert_eq!(summary["job"]["status"], "succeeded");
    let ds = summary["job"]["result"]["dataset_id"].as_i64().unwrap();
    assert_eq!(
        summary["links"]["dataset"],
        format!("/api/v1/datasets/{ds}")
    );

    // A canceled job, a receiver that is gone, no secret given (one is made): every try fails,
    // then the delivery is failed with the reason.
    let closed = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let gone = format!("http://127.0.0.1:{}/x", closed.local_addr().unwrap().port());
    drop(closed);
    let r = app
        .post_json("/api/v1/jobs", &augment(json!({"callback_url": gone})))
        .await;
    let queued = r.json();
    assert_eq!(queued["callback"]["secret"].as_str().unwrap().len(), 64);
    let job = queued["id"].as_i64().unwrap();
    let r = app
        .request("POST", &format!("/api/v1/jobs/{job}/cancel"), None, true)
        .await
        .unwrap();
    assert_eq!(
        r.json()["status"],
        "canceled",
        "{}",
        String::from_utf8_lossy(&r.body)
    );
    let cbs = app
        .poll("the failed delivery", DEADLINE, || async {
            dexfly_server::callbacks::deliver_due(&app.store, &delivery)
                .await
                .unwrap();
            let cbs = app
                .get(&format!("/api/v1/jobs/{job}/callbacks"))
                .await
                .json();
            (cbs[0]["state"] != "pending").then_some(cbs)
        })
        .await;
    assert_eq!(
        (&cbs[0]["state"], &cbs[0]["attempts"]),
        (&json!("failed"), &json!(3))
    );
    assert!(
        cbs[0]["last_error"]
            .as_str()
            .unwrap()
            .contains("connecting"),
        "{cbs}"
    );

    // https: the receiver's certificate is trusted through the server's extra CA files.
    let dir = tempfile::tempdir().unwrap();
    let Some((cert, key)) = dexfly_server::test_support::self_signed_cert(dir.path()) else {
        eprintln!("openssl is missing: https part skipped");
        return;
    };
    let (port, mut got) = callback_receiver(
        vec![200],
        Some(dexfly_server::tls::acceptor(&cert, &key).unwrap()),
    )
    .await;
    let mut tls_delivery = dexfly_server::callbacks::Delivery::new(&[cert]).unwrap();
    tls_delivery.backoff = Duration::from_millis(1);
    let r = app
        .post_json(
            "/api/v1/jobs",
            &augment(json!({"callback_url": format!("https://localhost:{port}/tls")})),
        )
        .await;
    let job = r.json()["id"].as_i64().unwrap();
    app.drain_queue(DEADLINE).await.unwrap();
    // Without the CA, the handshake fails and the try is counted.
    dexfly_server::callbacks::deliver_due(&app.store, &delivery)
        .await
        .unwrap();
    let cbs = app
        .get(&format!("/api/v1/jobs/{job}/callbacks"))
        .await
        .json();
    assert!(
        cbs[0]["last_error"].as_str().unwrap().contains("TLS"),
        "{cbs}"
    );
    app.poll("the https delivery", DEADLINE, || async {
        dexfly_server::callbacks::deliver_due(&app.store, &tls_delivery)
            .await
            .unwrap();
        let cbs = app
            .get(&format!("/api/v1/jobs/{job}/callbacks"))
            .await
            .json();
        (cbs[0]["state"] == "delivered").then_some(())
    })
    .await;
    let (head, _) = got.recv().await.unwrap();
    assert_eq!(head[0], "POST /tls HTTP/1.1");
}

/// Queues the job `request` describes, runs the queue and returns the job, which succeeded.
async fn finished_job(app: &TestApp, request: serde_json::Value) -> serde_json::Value {
    let r = app.post_json("/api/v1/jobs", &request).await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let id = r.json()["id"].as_i64().unwrap();
    app.drain_queue(DEADLINE).await.unwrap();
    let done = app.get(&format!("/api/v1/jobs/{id}")).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");
    done
}

/// The failure browser end to end: a smoke pour flywheel's failed A_EP attempt is listed with
/// the success test's reason, scenario and seed and counted per object and scenario; its replay
/// is a `replay_failure` job that simulates the attempt again (the same steps and reason as the
/// run recorded), after which the viewer's replay and camera image are served; a failed rollout
/// is played again with the iteration's policies, the same episode. An augment job with
/// `keep_failed` has its failures replayable at once.
#[tokio::test]
async fn failed_attempts_are_listed_with_reasons_and_replay_in_the_viewer() {
    let app = spawn_app().await;
    let pour = std::fs::read(repo_root().join("assets/seeds/pour.mcap")).unwrap();
    let seed = app.upload_seed("pour", &pour).await.json();
    let done = finished_job(
        &app,
        json!({"kind": "flywheel", "task": "pour", "seed_ids": [seed["id"]], "preset": "smoke"}),
    )
    .await;
    let fly = done["id"].as_i64().unwrap();

    let page = app.get(&format!("/api/v1/jobs/{fly}/failures")).await;
    assert_eq!(page.status, 200);
    let page = page.json();
    let items = page["items"].as_array().unwrap();
    assert_eq!(page["total"].as_i64().unwrap() as usize, items.len());
    let aep: Vec<&serde_json::Value> = items.iter().filter(|f| f["stage"] == "augment").collect();
    assert!(
        !aep.is_empty(),
        "a smoke pour flywheel has a failed A_EP attempt: {page}"
    );
    for f in items {
        assert!(!f["reason"].as_str().unwrap().is_empty(), "{f}");
        assert_ne!(f["kind"], "unknown", "{f}");
        assert!(
            f["sim_seed"].as_str().unwrap().parse::<u64>().is_ok(),
            "{f}"
        );
    }
    let f = aep[0];
    assert!(
        f["reason"]
            .as_str()
            .unwrap()
            .starts_with("no ball in the bowl"),
        "{f}"
    );
    assert_eq!(f["replayable"], false);
    // Counts of every failure, per object and per scenario.
    let by_object: i64 = page["by_object"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["count"].as_i64().unwrap())
        .sum();
    assert_eq!(by_object, page["total"].as_i64().unwrap());
    assert!(page["by_scenario"][0]["env_id"].is_i64(), "{page}");
    // Filters narrow the list; a job that does not exist is a 404.
    let only = app
        .get(&format!("/api/v1/jobs/{fly}/failures?stage=augment"))
        .await
        .json();
    assert_eq!(only["total"].as_i64().unwrap() as usize, aep.len());
    assert_eq!(app.get("/api/v1/jobs/999999/failures").await.status, 404);

    // Not replayable yet: the viewer's replay is a 404 naming how to make it.
    let id = f["id"].as_i64().unwrap();
    let r = app.get(&format!("/api/v1/failures/{id}/replay")).await;
    assert_eq!(r.status, 404);
    assert!(r.json()["message"].as_str().unwrap().contains("POST"));
    let r = app
        .post_json(&format!("/api/v1/failures/{id}/replay"), &json!({}))
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let job = r.json()["job"]["id"].as_i64().unwrap();
    // Asked again while it is queued: the same job.
    let again = app
        .post_json(&format!("/api/v1/failures/{id}/replay"), &json!({}))
        .await;
    assert_eq!(again.status, 202);
    assert_eq!(again.json()["job"]["id"].as_i64().unwrap(), job);
    app.drain_queue(DEADLINE).await.unwrap();
    let j = app.get(&format!("/api/v1/jobs/{job}")).await.json();
    assert_eq!(j["status"], "succeeded", "{j}");
    assert_eq!(j["result"]["matches_record"], true, "{j}");
    assert_eq!(j["result"]["success"], false, "{j}");
    assert_eq!(j["result"]["steps"], f["steps"], "{j}");
    assert_eq!(j["result"]["reason"], f["reason"], "{j}");
    let r = app
        .post_json(&format!("/api/v1/failures/{id}/replay"), &json!({}))
        .await;
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let replay = app.get(&format!("/api/v1/failures/{id}/replay")).await;
    assert_eq!(replay.status, 200);
    let replay = replay.json();
    assert_eq!(replay["success"], false);
    assert_eq!(replay["steps"], f["steps"]);
    assert!(!replay["poses"].as_array().unwrap().is_empty());
    let png = app
        .get(&format!("/api/v1/failures/{id}/frame?step=10&size=64"))
        .await;
    assert_eq!(png.status, 200);
    assert_eq!(png.header("content-type"), Some("image/png"));

    // A rollout is played again with the iteration's policies: the same episode.
    let rollout = items
        .iter()
        .find(|f| f["stage"] == "rollout")
        .expect("the smoke policy's rollout fails");
    let r = app
        .post_json(
            &format!("/api/v1/failures/{}/replay", rollout["id"]),
            &json!({}),
        )
        .await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let job = r.json()["job"]["id"].as_i64().unwrap();
    app.drain_queue(DEADLINE).await.unwrap();
    let j = app.get(&format!("/api/v1/jobs/{job}")).await.json();
    assert_eq!(j["status"], "succeeded", "{j}");
    assert_eq!(j["result"]["matches_record"], true, "{j}");
    assert_eq!(j["result"]["steps"], rollout["steps"], "{j}");
    assert_eq!(j["result"]["reason"], rollout["reason"], "{j}");
    let rp = app
        .get(&format!("/api/v1/failures/{}/replay", rollout["id"]))
        .await;
    assert_eq!(rp.status, 200);
    assert_eq!(rp.json()["source"], "rollout");
    assert_eq!(app.get("/api/v1/failures/999999").await.status, 404);

    // keep_failed: an augment job wrecked by noise has every failure replayable at once.
    let grasp = app.upload_seed("grasp", &grasp_seed()).await.json();
    let aug = finished_job(
        &app,
        json!({"kind": "augment", "task": "grasp", "seed_ids": [grasp["id"]], "preset": "smoke",
               "overrides": {"keep_failed": true, "noise_pos_m": 0.1, "noise_rot_rad": 0.5}}),
    )
    .await["id"]
        .as_i64()
        .unwrap();
    let page = app
        .get(&format!("/api/v1/jobs/{aug}/failures"))
        .await
        .json();
    let items = page["items"].as_array().unwrap();
    assert!(!items.is_empty(), "{page}");
    for f in items {
        assert_eq!(f["replayable"], true, "{f}");
        let r = app
            .post_json(&format!("/api/v1/failures/{}/replay", f["id"]), &json!({}))
            .await;
        assert_eq!(r.status, 200);
        let rp = app
            .get(&format!("/api/v1/failures/{}/replay", f["id"]))
            .await
            .json();
        assert_eq!(rp["steps"], f["steps"]);
    }
}

/// A dataset's export as the archive the server streams (queued, drained, then fetched).
async fn archive(app: &TestApp, ds: i64, format: &str) -> Vec<u8> {
    let url = format!("/api/v1/datasets/{ds}/archive?format={format}");
    let first = app.get(&url).await;
    if first.status == 202 {
        app.drain_queue(DEADLINE).await.unwrap();
    }
    let tar = app.get(&url).await;
    assert_eq!(tar.status, 200, "{}", String::from_utf8_lossy(&tar.body));
    tar.body
}

/// The files of a tar unpacked with the system's `tar`, keyed by their path below the archive's
/// top folder (whose name holds the dataset id).
fn untarred(bytes: &[u8]) -> std::collections::BTreeMap<String, Vec<u8>> {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a.tar");
    std::fs::write(&file, bytes).unwrap();
    let ok = std::process::Command::new("tar")
        .arg("xf")
        .arg(&file)
        .arg("-C")
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(ok.success());
    std::fs::remove_file(&file).unwrap();
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.path().to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p
                    .strip_prefix(dir.path())
                    .unwrap()
                    .to_string_lossy()
                    .into_owned();
                let below = rel
                    .split_once('/')
                    .map_or(rel.clone(), |(_, r)| r.to_string());
                out.insert(below, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// POSTs an import and returns the reply.
async fn post_import(app: &TestApp, query: &str, body: &[u8]) -> dexfly_e2e::Reply {
    app.request(
        "POST",
        &format!("/api/v1/imports{query}"),
        Some(("application/octet-stream", body)),
        true,
    )
    .await
    .unwrap()
}

/// Issue 24's imports: a dataset's LeRobot and HDF5 exports import back as datasets (checked at
/// the edge, read by an `import` job) whose exports are byte-identical to the first ones; one
/// episode imports as a seed that replays; a feature that does not fit the layout is a 422
/// naming it, and a file of neither format a 422, both storing nothing.
#[tokio::test]
async fn exports_import_back_identically_and_mismatches_are_refused() {
    let app = spawn_app().await;
    let seed = app.upload_seed("grasp", &grasp_seed()).await.json();
    let ds = finished_job(
        &app,
        json!({"kind": "augment", "task": "grasp", "seed_ids": [seed["id"]], "preset": "smoke",
               "overrides": {"scenarios": 2, "threads": 1}}),
    )
    .await["result"]["dataset_id"]
        .as_i64()
        .unwrap();
    let n = app.get(&format!("/api/v1/datasets/{ds}")).await.json()["trajectories"].clone();

    for format in ["lerobot", "hdf5"] {
        let first = archive(&app, ds, format).await;
        let r = post_import(&app, "", &first).await;
        assert_eq!(
            r.status,
            202,
            "{format}: {}",
            String::from_utf8_lossy(&r.body)
        );
        let accepted = r.json();
        assert_eq!(accepted["format"], format);
        assert_eq!(accepted["task"], "grasp");
        assert_eq!(accepted["episodes"], n);
        assert_eq!(accepted["dexfly_meta"], true);
        let job = accepted["job"]["id"].as_i64().unwrap();
        app.drain_queue(DEADLINE).await.unwrap();
        let done = app.get(&format!("/api/v1/jobs/{job}")).await.json();
        assert_eq!(done["status"], "succeeded", "{done}");
        let imported = done["result"]["dataset_id"].as_i64().unwrap();
        let d = app
            .get(&format!("/api/v1/datasets/{imported}"))
            .await
            .json();
        assert_eq!(d["source"], "imported");
        assert_eq!(d["trajectories"], n);
        // The 3D view neither format carries, restored by simulating the actions again: the
        // viewer's poses and a camera image.
        assert_eq!(done["result"]["views_restored"], n, "{done}");
        let rows = app
            .get(&format!("/api/v1/datasets/{imported}/trajectories"))
            .await
            .json();
        let t = rows[0]["id"].as_i64().unwrap();
        let rp = app
            .get(&format!("/api/v1/trajectories/{t}/replay"))
            .await
            .json();
        assert!(!rp["poses"].as_array().unwrap().is_empty(), "{format}");
        let png = app
            .get(&format!("/api/v1/trajectories/{t}/frame?step=5&size=64"))
            .await;
        assert_eq!(png.status, 200, "{format}");
        assert_eq!(
            scenarios_of(&app, imported).await,
            scenarios_of(&app, ds).await
        );
        // Export → import → export: the same files, byte for byte.
        let again = archive(&app, imported, format).await;
        let (a, b) = (untarred(&first), untarred(&again));
        assert_eq!(
            a.keys().collect::<Vec<_>>(),
            b.keys().collect::<Vec<_>>(),
            "{format}"
        );
        for (k, v) in &a {
            assert!(
                b[k] == *v,
                "{format}: {k} differs after export → import → export:\n{}\n{}",
                String::from_utf8_lossy(&v[..v.len().min(1500)]),
                String::from_utf8_lossy(&b[k][..b[k].len().min(1500)])
            );
        }
    }

    // One episode as a seed: stored with its replay queued, and the replay succeeds.
    let lerobot = archive(&app, ds, "lerobot").await;
    let last = n.as_i64().unwrap() - 1;
    let r = post_import(&app, &format!("?as=seed&episode={last}"), &lerobot).await;
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let job = r.json()["job"]["id"].as_i64().unwrap();
    app.drain_queue(DEADLINE).await.unwrap();
    let done = app.get(&format!("/api/v1/jobs/{job}")).await.json();
    assert_eq!(done["status"], "succeeded", "{done}");
    let seed_id = done["result"]["seed_id"].as_i64().unwrap();
    let s = app.get(&format!("/api/v1/seeds/{seed_id}")).await.json();
    assert_eq!(s["replay_status"], "succeeded", "{s}");
    assert_eq!(s["replay_success"], true, "{s}");
    assert_eq!(done["result"]["view_restored"], true, "{done}");
    let r = post_import(&app, "?as=seed&episode=99", &lerobot).await;
    assert_eq!(r.status, 422);
    assert_eq!(r.json()["code"], "invalid_import");

    // A renamed feature: 422 naming it, nothing stored.
    let stored = app.files_in("imports");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.tar"), &lerobot).unwrap();
    assert!(
        std::process::Command::new("tar")
            .args(["xf", "a.tar"])
            .current_dir(dir.path())
            .status()
            .unwrap()
            .success()
    );
    let top = format!("dataset-{ds}-lerobot");
    let info = dir.path().join(&top).join("meta/info.json");
    let text = std::fs::read_to_string(&info).unwrap();
    assert!(text.contains("\"observation.state\""));
    std::fs::write(
        &info,
        text.replace("\"observation.state\"", "\"observation.joints\""),
    )
    .unwrap();
    assert!(
        std::process::Command::new("tar")
            .args(["cf", "b.tar", &top])
            .current_dir(dir.path())
            .status()
            .unwrap()
            .success()
    );
    let bad = std::fs::read(dir.path().join("b.tar")).unwrap();
    let r = post_import(&app, "", &bad).await;
    assert_eq!(r.status, 422, "{}", String::from_utf8_lossy(&r.body));
    let body = r.json();
    assert_eq!(body["code"], "import_mismatch");
    assert!(
        body["message"]
            .as_str()
            .unwrap()
            .starts_with("observation.state"),
        "{body}"
    );
    assert!(
        !body["message"].as_str().unwrap().contains("/tmp"),
        "{body}"
    );
    // Neither format; an unknown task.
    let r = post_import(&app, "", b"this is not a dataset").await;
    assert_eq!(r.status, 422);
    assert_eq!(r.json()["code"], "invalid_import");
    let r = post_import(&app, "?task=juggle", &lerobot).await;
    assert_eq!(r.status, 422);
    assert_eq!(r.json()["code"], "unknown_task");
    // Checked against another task's layout: the first feature that does not fit.
    let r = post_import(&app, "?task=lift", &lerobot).await;
    assert_eq!(r.status, 422);
    assert_eq!(r.json()["code"], "import_mismatch");
    assert_eq!(
        app.files_in("imports"),
        stored,
        "a refused import stored something"
    );
}
