//! Store and queue tests, each on both backends: a temp-file SQLite database (WAL, like
//! production) and a fresh database in the PostgreSQL cluster `DEXFLY_TEST_POSTGRES` names
//! (`scripts/pg.sh`; without it, outside CI, the PostgreSQL half prints a note and passes).
//! Queue methods take `now` explicitly, so lease expiry is tested without sleeping.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use dexfly_store::Backend;
use dexfly_store::{
    CancelOutcome, Claimed, Deletion, Derived, Finish, Heartbeat, JobKind, JobStatus, NewDataset,
    NewDerived, NewJob, NewScenario, NewSeed, NewTrajectory, ParentRef, Store, StoreOptions,
    TrajectoryFilter,
};
use serde_json::json;

/// An empty database of one backend for one test.
struct Db {
    url: String,
    _dir: tempfile::TempDir,
}

/// A fresh database, or `None` (the test passes with a note) for PostgreSQL without a cluster.
async fn fresh(backend: Backend) -> Option<Db> {
    let dir = tempfile::tempdir().unwrap();
    let url = match backend {
        Backend::Sqlite => format!("sqlite://{}", dir.path().join("store.db").display()),
        Backend::Postgres => {
            let Some(admin) = dexfly_store::testing::postgres_admin_url() else {
                eprintln!("skipped on PostgreSQL: DEXFLY_TEST_POSTGRES is not set");
                return None;
            };
            dexfly_store::testing::fresh_postgres_database(&admin)
                .await
                .unwrap()
        }
    };
    Some(Db { url, _dir: dir })
}

async fn open(db: &Db) -> Store {
    Store::open(&StoreOptions::new(&db.url)).await.unwrap()
}

/// Each test once per backend: `sqlite::NAME` and `postgres::NAME`.
macro_rules! on_both_backends {
    ($($(#[$attr:meta])* $name:ident),* $(,)?) => {
        mod sqlite {
            $( $(#[$attr])* async fn $name() { super::$name(dexfly_store::Backend::Sqlite).await } )*
        }
        mod postgres {
            $( $(#[$attr])* async fn $name() { super::$name(dexfly_store::Backend::Postgres).await } )*
        }
    };
}

fn job(n: i64) -> NewJob {
    NewJob {
        kind: JobKind::Augment,
        task: Some("grasp".into()),
        payload: json!({ "task": "grasp", "seed_ids": [], "n": n }),
        max_attempts: 3,
    }
}

fn succeeded() -> Finish {
    Finish::succeeded(json!({}))
}

async fn racing_claimers_run_every_job_exactly_once(b: Backend) {
    const JOBS: i64 = 60;
    const CLAIMERS: usize = 6;
    let Some(db) = fresh(b).await else { return };
    let store = open(&db).await;
    for n in 0..JOBS {
        store
            .jobs()
            .enqueue(job(n), dexfly_store::now_ms())
            .await
            .unwrap();
    }
    let runs: Arc<Mutex<HashMap<i64, Vec<String>>>> = Arc::default();
    let mut tasks = Vec::new();
    for c in 0..CLAIMERS {
        // A separate pool per claimer, as separate worker processes would have.
        let url = db.url.clone();
        let runs = runs.clone();
        tasks.push(tokio::spawn(async move {
            let s = Store::open(&StoreOptions::new(url)).await.unwrap();
            let owner = format!("claimer-{c}");
            loop {
                let now = dexfly_store::now_ms();
                match s.jobs().claim(&owner, now, 60_000).await.unwrap() {
                    Claimed::EmptyQueue => break,
                    Claimed::Job(j) => {
                        runs.lock()
                            .unwrap()
                            .entry(j.id)
                            .or_default()
                            .push(owner.clone());
                        let done = s
                            .jobs()
                            .finish(j.id, &owner, now, succeeded())
                            .await
                            .unwrap();
                        assert!(done.is_some(), "the claimer holds the lease");
                    }
                }
            }
        }));
    }
    for t in tasks {
        t.await.unwrap();
    }
    let runs = runs.lock().unwrap().clone();
    assert_eq!(runs.len() as i64, JOBS, "every job ran");
    for (id, owners) in runs.iter() {
        assert_eq!(owners.len(), 1, "job {id} ran {owners:?}");
    }
    let jobs = store.jobs().list(None, 1000, 0).await.unwrap();
    assert!(
        jobs.iter()
            .all(|j| j.status == JobStatus::Succeeded && j.attempts == 1)
    );
}

async fn a_silent_worker_loses_its_job_to_another(b: Backend) {
    let Some(db) = fresh(b).await else { return };
    let store = open(&db).await;
    let q = store.jobs();
    let t0 = 1_000_000;
    let id = q.enqueue(job(0), t0).await.unwrap().id;
    let Claimed::Job(a) = q.claim("a", t0, 1_000).await.unwrap() else {
        panic!("a claims")
    };
    assert_eq!((a.id, a.attempts, a.status), (id, 1, JobStatus::Running));
    // Within the lease, nothing is reaped and there is nothing else to claim.
    assert!(q.reap_expired(t0 + 500).await.unwrap().is_empty());
    assert_eq!(
        q.claim("b", t0 + 500, 1_000).await.unwrap(),
        Claimed::EmptyQueue
    );
    assert_eq!(
        q.heartbeat(id, "a", t0 + 600, 1_000).await.unwrap(),
        Heartbeat::Alive
    );
    // a stops heartbeating: its lease (renewed to t0 + 1600) runs out.
    assert!(q.reap_expired(t0 + 1_500).await.unwrap().is_empty());
    let reaped = q.reap_expired(t0 + 1_700).await.unwrap();
    assert_eq!(reaped.len(), 1);
    assert_eq!(reaped[0].status, JobStatus::Queued);
    let Claimed::Job(b) = q.claim("b", t0 + 1_700, 1_000).await.unwrap() else {
        panic!("b claims")
    };
    assert_eq!(
        (b.id, b.attempts, b.lease_owner.as_deref()),
        (id, 2, Some("b"))
    );
    // a wakes up: it can neither heartbeat, report progress nor finish.
    assert_eq!(
        q.heartbeat(id, "a", t0 + 1_800, 1_000).await.unwrap(),
        Heartbeat::Lost
    );
    let p = dexfly_store::Progress {
        stage: dexfly_store::spec::Stage::Augment,
        iteration: None,
        done: 1,
        total: 2,
        detail: json!({}),
    };
    assert!(!q.progress(id, "a", t0 + 1_800, &p).await.unwrap());
    assert!(
        q.finish(id, "a", t0 + 1_800, succeeded())
            .await
            .unwrap()
            .is_none()
    );
    let done = q
        .finish(id, "b", t0 + 1_900, succeeded())
        .await
        .unwrap()
        .unwrap();
    assert_eq!(done.status, JobStatus::Succeeded);
    let kinds: Vec<String> = store
        .events()
        .after(id, 0, 100)
        .await
        .unwrap()
        .into_iter()
        .map(|e| e.kind)
        .collect();
    assert_eq!(
        kinds,
        ["queued", "started", "lease_expired", "started", "succeeded"]
    );
}

async fn attempts_are_capped(b: Backend) {
    let Some(db) = fresh(b).await else { return };
    let store = open(&db).await;
    let q = store.jobs();
    let id = q
        .enqueue(
            NewJob {
                max_attempts: 2,
                ..job(0)
            },
            0,
        )
        .await
        .unwrap()
        .id;
    for (i, now) in [0, 10_000].into_iter().enumerate() {
        let Claimed::Job(j) = q.claim("w", now, 1_000).await.unwrap() else {
            panic!("claim {i}")
        };
        assert_eq!(j.attempts, i as i64 + 1);
        q.reap_expired(now + 2_000).await.unwrap();
    }
    let j = q.get(id).await.unwrap().unwrap();
    assert_eq!(j.status, JobStatus::Failed);
    assert_eq!(j.error.as_deref(), Some("lease expired on attempt 2 of 2"));
    assert_eq!(
        q.claim("w", 20_000, 1_000).await.unwrap(),
        Claimed::EmptyQueue
    );
}

async fn an_active_export_is_found_by_dataset_format_and_cameras_only_while_it_runs(b: Backend) {
    use dexfly_store::spec::{ExportFormat, ExportOverrides};
    let hdf5 = |dataset_id: i64, cameras: &[&str]| ExportOverrides {
        dataset_id,
        format: ExportFormat::Hdf5,
        cameras: cameras.iter().map(|c| c.to_string()).collect(),
        image_size: None,
    };
    let Some(db) = fresh(b).await else { return };
    let store = open(&db).await;
    let q = store.jobs();
    let export = |dataset: i64, format: &str| NewJob {
        kind: JobKind::Export,
        task: Some("grasp".into()),
        payload: json!({ "task": "grasp", "overrides": { "dataset_id": dataset, "format": format } }),
        max_attempts: 3,
    };
    // An augment job whose payload happens to look alike is not an export.
    let mut lookalike = job(0);
    lookalike.payload = export(4, "hdf5").payload;
    q.enqueue(lookalike, 0).await.unwrap();
    assert_eq!(q.active_export(&hdf5(4, &[])).await.unwrap(), None);
    let a = q.enqueue(export(4, "hdf5"), 1).await.unwrap();
    q.enqueue(export(4, "lerobot"), 2).await.unwrap();
    q.enqueue(export(5, "hdf5"), 3).await.unwrap();
    // An export with cameras is another export of the same dataset and format.
    assert_eq!(q.active_export(&hdf5(4, &["front"])).await.unwrap(), None);
    let mut with_cameras = export(4, "hdf5");
    with_cameras.payload["overrides"]["cameras"] = json!(["front"]);
    let c = q.enqueue(with_cameras, 4).await.unwrap();
    let found = q.active_export(&hdf5(4, &["front"])).await.unwrap();
    assert_eq!(found.map(|j| j.id), Some(c.id));
    let found = q.active_export(&hdf5(4, &[])).await.unwrap();
    assert_eq!(found.map(|j| j.id), Some(a.id));
    // Claimed (running) still counts; finished does not.
    loop {
        let Claimed::Job(j) = q.claim("w", 10, 60_000).await.unwrap() else {
            panic!("the queue ran dry before job {}", a.id)
        };
        if j.id == a.id {
            break;
        }
    }
    assert!(q.active_export(&hdf5(4, &[])).await.unwrap().is_some());
    q.finish(a.id, "w", 20, succeeded()).await.unwrap().unwrap();
    assert_eq!(q.active_export(&hdf5(4, &[])).await.unwrap(), None);
}

async fn cancel_queued_now_and_running_at_the_next_heartbeat(b: Backend) {
    let Some(db) = fresh(b).await else { return };
    let store = open(&db).await;
    let q = store.jobs();
    let running = q.enqueue(job(0), 0).await.unwrap().id;
    let queued = q.enqueue(job(1), 0).await.unwrap().id;
    let Claimed::Job(_) = q.claim("w", 0, 10_000).await.unwrap() else {
        panic!()
    };
    assert!(
        matches!(q.cancel(queued, 1).await.unwrap(), CancelOutcome::Canceled(j) if j.status == JobStatus::Canceled)
    );
    assert!(
        matches!(q.cancel(running, 1).await.unwrap(), CancelOutcome::Requested(j) if j.status == JobStatus::Running)
    );
    assert_eq!(
        q.heartbeat(running, "w", 2, 10_000).await.unwrap(),
        Heartbeat::CancelRequested
    );
    let j = q
        .finish(running, "w", 3, Finish::Canceled)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(j.status, JobStatus::Canceled);
    assert!(matches!(
        q.cancel(running, 4).await.unwrap(),
        CancelOutcome::AlreadyFinished(_)
    ));
    assert_eq!(q.cancel(999, 4).await.unwrap(), CancelOutcome::NotFound);
}

fn seed() -> NewSeed {
    NewSeed {
        task: "grasp".into(),
        robot: "panda_inspire".into(),
        object_id: "box_small".into(),
        env_id: 0,
        pose_id: 0,
        steps: 10,
        recorded_success: true,
        source: "seed".into(),
        path: "seeds/x.mcap".into(),
        size_bytes: 5,
        sha256: "00".into(),
    }
}

/// A trajectory row of a grasp dataset at `jobs/1/<name>.mcap`.
fn trajectory(name: &str, success: bool) -> NewTrajectory {
    NewTrajectory {
        name: name.into(),
        task: "grasp".into(),
        source: "augmented".into(),
        object_id: "box_small".into(),
        env_id: 1,
        pose_id: 2,
        iteration: 1,
        sim_seed: u64::MAX.to_string(),
        success,
        length: 100,
        config_hash: "h".into(),
        parent: None,
        path: format!("jobs/1/{name}.mcap"),
        size_bytes: 10,
        sha256: "ab".into(),
    }
}

async fn artifacts_register_with_the_finish_and_only_then(b: Backend) {
    let Some(db) = fresh(b).await else { return };
    let store = open(&db).await;
    let (s, replay) = store.seeds().create(&seed(), 0).await.unwrap();
    assert_eq!(
        (s.replay_status.as_str(), s.replay_job_id),
        ("pending", Some(replay.id))
    );
    assert_eq!(replay.kind, JobKind::ReplaySeed);
    let q = store.jobs();
    let Claimed::Job(j) = q.claim("w", 1, 10_000).await.unwrap() else {
        panic!()
    };
    assert_eq!(j.id, replay.id);
    let fin = Finish::Succeeded {
        result: json!({ "ok": true }),
        dataset: None,
        seed_replay: Some(dexfly_store::SeedReplay {
            seed_id: s.id,
            success: true,
            steps: 10,
        }),
        object_prepared: None,
        seed_made: None,
        failures: Vec::new(),
        failure_file: None,
    };
    q.finish(j.id, "w", 2, fin).await.unwrap().unwrap();
    let s = store.seeds().get(s.id).await.unwrap().unwrap();
    assert_eq!(
        (s.replay_status.as_str(), s.replay_success),
        ("succeeded", Some(true))
    );

    let aug = q.enqueue(job(0), 3).await.unwrap().id;
    let Claimed::Job(_) = q.claim("w", 3, 10_000).await.unwrap() else {
        panic!()
    };
    let traj = trajectory;
    let ds = NewDataset {
        task: "grasp".into(),
        source: "augmented".into(),
        dir: "jobs/1".into(),
        config_hash: "h".into(),
        objects: 1,
        envs: 1,
        poses: 1,
        configs: 1,
        attempts: 3,
        successes: 2,
    };
    let sc = NewScenario {
        scenario_index: 0,
        object_id: "box_small".into(),
        env_id: 1,
        pose_id: 2,
        attempts: 3,
        successes: 2,
    };
    let fin = |owner_ok: bool| Finish::Succeeded {
        result: json!({ "owner_ok": owner_ok }),
        dataset: Some(Box::new((
            ds.clone(),
            vec![sc.clone()],
            vec![traj("a", true), traj("b", false)],
        ))),
        seed_replay: None,
        object_prepared: None,
        seed_made: None,
        failures: Vec::new(),
        failure_file: None,
    };
    assert!(
        q.finish(aug, "intruder", 4, fin(false))
            .await
            .unwrap()
            .is_none()
    );
    assert!(
        store.datasets().list(10, 0).await.unwrap().is_empty(),
        "nothing registered without the lease"
    );
    let done = q.finish(aug, "w", 4, fin(true)).await.unwrap().unwrap();
    let ds_id = done.result.unwrap()["dataset_id"].as_i64().unwrap();
    let sum = store.datasets().summary(ds_id).await.unwrap().unwrap();
    assert_eq!(
        (
            sum.trajectories,
            sum.successful_trajectories,
            sum.scenarios.len()
        ),
        (2, 1, 1)
    );
    let only_ok = TrajectoryFilter {
        success: Some(true),
        limit: 10,
        ..Default::default()
    };
    let ok = store
        .datasets()
        .trajectories(ds_id, &only_ok)
        .await
        .unwrap();
    assert_eq!(ok.len(), 1);
    assert_eq!(ok[0].sim_seed, u64::MAX.to_string());
    let env9 = TrajectoryFilter {
        env: Some(9),
        limit: 10,
        ..Default::default()
    };
    assert!(
        store
            .datasets()
            .trajectories(ds_id, &env9)
            .await
            .unwrap()
            .is_empty()
    );
}

async fn tokens_are_stored_hashed_and_revocable(b: Backend) {
    let Some(db) = fresh(b).await else { return };
    let store = open(&db).await;
    let (rec, token) = store.tokens().create("ci").await.unwrap();
    assert!(token.starts_with("dfw_"));
    let stored: String = sqlx::query_scalar("SELECT token_sha256 FROM api_tokens")
        .fetch_one(store.pool())
        .await
        .unwrap();
    assert_ne!(stored, token);
    assert_eq!(
        store.tokens().verify(&token).await.unwrap().map(|t| t.id),
        Some(rec.id)
    );
    assert!(store.tokens().verify("dfw_nope").await.unwrap().is_none());
    assert!(store.tokens().revoke(rec.id).await.unwrap());
    assert!(!store.tokens().revoke(rec.id).await.unwrap());
    assert!(store.tokens().verify(&token).await.unwrap().is_none());
}

async fn live_sessions_need_a_fresh_free_slot_and_have_their_own_lane(b: Backend) {
    use dexfly_store::{Lane, MadeReplay, SeedMade};
    let Some(db) = fresh(b).await else { return };
    let store = open(&db).await;
    let t = store.teleop();
    let payload = json!({ "task": "grasp", "overrides": {} });
    // No live lane: refused, nothing stored.
    let full = t
        .open_session("grasp", &payload, "k0", 1_000)
        .await
        .unwrap();
    let cap = full.unwrap_err();
    assert_eq!((cap.workers, cap.slots, cap.sessions), (0, 0, 0));
    assert!(store.jobs().list(None, 10, 0).await.unwrap().is_empty());
    // One slot: one session, then refused until it ends.
    t.announce("w1:live", 1, 10_000).await.unwrap();
    let s = t
        .open_session("grasp", &payload, "k1", 10_001)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(s.kind, JobKind::Teleop);
    assert_eq!(s.max_attempts, 1, "a live session is never retried");
    assert_eq!(t.worker_key(s.id).await.unwrap().as_deref(), Some("k1"));
    let cap = t
        .open_session("grasp", &payload, "k2", 10_002)
        .await
        .unwrap()
        .unwrap_err();
    assert_eq!((cap.workers, cap.slots, cap.sessions), (1, 1, 1));
    // A stale announcement does not count.
    t.announce("w2:live", 1, 0).await.unwrap();
    assert!(
        t.open_session("grasp", &payload, "k3", 10_003)
            .await
            .unwrap()
            .is_err()
    );
    // Lanes: the batch claimer never takes the session, the live one only it.
    let batch = store.jobs().enqueue(job(1), 10_004).await.unwrap();
    match store.jobs().claim("w1", 10_005, 30_000).await.unwrap() {
        Claimed::Job(j) => assert_eq!(j.id, batch.id),
        Claimed::EmptyQueue => panic!("the batch job"),
    }
    assert!(matches!(
        store.jobs().claim("w1", 10_006, 30_000).await.unwrap(),
        Claimed::EmptyQueue
    ));
    match store
        .jobs()
        .claim_in(Lane::Live, "w1:live", 10_007, 30_000)
        .await
        .unwrap()
    {
        Claimed::Job(j) => assert_eq!(j.id, s.id),
        Claimed::EmptyQueue => panic!("the live session"),
    }
    // A saved take: the seed and its queued replay appear with the finish.
    let seed = NewSeed {
        source: "teleop".into(),
        ..seed()
    };
    let done = store
        .jobs()
        .finish(
            s.id,
            "w1:live",
            10_008,
            Finish::Succeeded {
                result: json!({}),
                dataset: None,
                seed_replay: None,
                object_prepared: None,
                seed_made: Some(Box::new(SeedMade {
                    seed,
                    replay: MadeReplay::Queue,
                })),
                failures: Vec::new(),
                failure_file: None,
            },
        )
        .await
        .unwrap()
        .unwrap();
    let r = done.result.unwrap();
    let seed = store
        .seeds()
        .get(r["seed_id"].as_i64().unwrap())
        .await
        .unwrap()
        .unwrap();
    assert_eq!(seed.replay_status, "pending");
    assert_eq!(seed.replay_job_id, r["replay_job_id"].as_i64());
    assert!(
        t.open_session("grasp", &payload, "k4", 10_009)
            .await
            .unwrap()
            .is_ok(),
        "the slot is free again"
    );
    t.retire("w1:live").await.unwrap();
    assert_eq!(t.capacity(10_010).await.unwrap().workers, 0);
}

async fn derived_datasets_reference_their_parents_files_and_a_file_goes_with_its_last_row(
    b: Backend,
) {
    let Some(db) = fresh(b).await else { return };
    let store = open(&db).await;
    let ds = store.datasets();
    let derived = |parents: Vec<i64>, names: &[&str]| NewDerived {
        meta: NewDataset {
            task: "grasp".into(),
            source: "derived".into(),
            dir: String::new(),
            config_hash: "h".into(),
            objects: 1,
            envs: 1,
            poses: 1,
            configs: 1,
            attempts: 0,
            successes: 0,
        },
        operation: json!({ "op": "filter", "parents": parents }),
        parents,
        scenarios: vec![],
        trajectories: names.iter().map(|n| trajectory(n, true)).collect(),
    };
    let Derived::Made(root) = ds
        .insert_derived(&[derived(vec![], &["a", "b"])], 1)
        .await
        .unwrap()
    else {
        panic!()
    };
    let root = root[0];
    // A parent that is gone registers nothing, not even the request's other datasets.
    let r = ds
        .insert_derived(
            &[derived(vec![root], &["a"]), derived(vec![999], &["b"])],
            2,
        )
        .await
        .unwrap();
    assert_eq!(r, Derived::ParentGone(999));
    assert_eq!(ds.list(10, 0).await.unwrap().len(), 1);
    let Derived::Made(child) = ds
        .insert_derived(&[derived(vec![root], &["a"])], 3)
        .await
        .unwrap()
    else {
        panic!()
    };
    let child = child[0];
    let got = ds.get(child).await.unwrap().unwrap();
    assert!(got.is_derived() && got.job_id.is_none());
    assert_eq!(got.operation.0.as_ref().unwrap()["parents"], json!([root]));
    assert_eq!(
        ds.lineage(child).await.unwrap().parents,
        [ParentRef {
            id: root,
            exists: true
        }]
    );
    assert_eq!(ds.lineage(root).await.unwrap().children, [child]);

    // A queued job naming the dataset holds it; once it ended, the delete goes through.
    let export = store
        .jobs()
        .enqueue(
            NewJob {
                kind: JobKind::Export,
                task: Some("grasp".into()),
                payload: json!({ "task": "grasp", "overrides": { "dataset_id": root, "format": "hdf5" } }),
                max_attempts: 3,
            },
            4,
        )
        .await
        .unwrap();
    assert_eq!(
        ds.delete(root).await.unwrap(),
        Deletion::InUse(vec![export.id])
    );
    assert_eq!(
        ds.all_trajectories(root).await.unwrap().len(),
        2,
        "nothing deleted"
    );
    store.jobs().cancel(export.id, 5).await.unwrap();
    let Deletion::Deleted(d) = ds.delete(root).await.unwrap() else {
        panic!()
    };
    // `a` is the child's too: kept. `b` was only the root's.
    assert_eq!(
        (d.trajectories, d.unreferenced, d.shared),
        (2, vec![("jobs/1/b.mcap".to_string(), 10)], 1)
    );
    assert_eq!(
        ds.lineage(child).await.unwrap().parents,
        [ParentRef {
            id: root,
            exists: false
        }]
    );
    let Deletion::Deleted(d) = ds.delete(child).await.unwrap() else {
        panic!()
    };
    assert_eq!(d.unreferenced, vec![("jobs/1/a.mcap".to_string(), 10)]);
    assert_eq!(ds.delete(child).await.unwrap(), Deletion::NotFound);
}

on_both_backends! {
    #[tokio::test(flavor = "multi_thread", worker_threads = 4)]
    racing_claimers_run_every_job_exactly_once,
    #[tokio::test]
    a_silent_worker_loses_its_job_to_another,
    #[tokio::test]
    attempts_are_capped,
    #[tokio::test]
    an_active_export_is_found_by_dataset_format_and_cameras_only_while_it_runs,
    #[tokio::test]
    cancel_queued_now_and_running_at_the_next_heartbeat,
    #[tokio::test]
    artifacts_register_with_the_finish_and_only_then,
    #[tokio::test]
    tokens_are_stored_hashed_and_revocable,
    #[tokio::test]
    live_sessions_need_a_fresh_free_slot_and_have_their_own_lane,
    #[tokio::test]
    derived_datasets_reference_their_parents_files_and_a_file_goes_with_its_last_row,
}

/// Every table's columns with their type and nullability, as one backend describes them.
async fn schema(store: &Store) -> Vec<(String, String, String, bool)> {
    let sql = match store.backend() {
        Backend::Sqlite => {
            "SELECT m.name, p.name, p.type, p.\"notnull\" FROM sqlite_master m \
             JOIN pragma_table_info(m.name) p \
             WHERE m.type = 'table' AND m.name NOT LIKE 'sqlite_%' AND m.name <> '_sqlx_migrations'"
        }
        Backend::Postgres => {
            "SELECT CAST(table_name AS TEXT), CAST(column_name AS TEXT), CAST(data_type AS TEXT), \
               CAST(CASE WHEN is_nullable = 'NO' THEN 1 ELSE 0 END AS BIGINT) \
             FROM information_schema.columns \
             WHERE table_schema = 'public' AND table_name <> '_sqlx_migrations'"
        }
    };
    let rows: Vec<(String, String, String, i64)> =
        sqlx::query_as(sql).fetch_all(store.pool()).await.unwrap();
    let mut out: Vec<_> = rows
        .into_iter()
        .map(|(table, column, ty, not_null)| {
            // SQLite's declared types in PostgreSQL's words (the migrations' mapping).
            let ty = match ty.to_ascii_uppercase().as_str() {
                "INTEGER" | "BIGINT" => "integer".to_string(),
                "REAL" | "DOUBLE PRECISION" => "float".to_string(),
                "TEXT" => "text".to_string(),
                other => other.to_lowercase(),
            };
            // A primary key is NOT NULL in PostgreSQL; SQLite reports its rowid alias nullable.
            let not_null = not_null != 0
                || column == "id"
                || (table == "teleop_sessions" && column == "job_id");
            (table, column, ty, not_null)
        })
        .collect();
    out.sort();
    out
}

#[tokio::test]
async fn the_two_schemas_have_the_same_tables_columns_types_and_nullability() {
    let (Some(lite), Some(pg)) = (fresh(Backend::Sqlite).await, fresh(Backend::Postgres).await)
    else {
        return;
    };
    let lite = schema(&open(&lite).await).await;
    let pg = schema(&open(&pg).await).await;
    assert!(
        lite.len() > 100,
        "the SQLite schema was read: {} columns",
        lite.len()
    );
    let only = |a: &[(String, String, String, bool)], b: &[(String, String, String, bool)]| {
        a.iter()
            .filter(|c| !b.contains(c))
            .cloned()
            .collect::<Vec<_>>()
    };
    assert_eq!(only(&lite, &pg), vec![], "in SQLite's schema only");
    assert_eq!(only(&pg, &lite), vec![], "in PostgreSQL's schema only");
}

#[tokio::test]
async fn an_unknown_database_url_is_refused_by_name() {
    let err = Store::open(&StoreOptions::new("mysql://localhost/dexfly"))
        .await
        .unwrap_err();
    assert!(
        err.to_string().contains("mysql://localhost/dexfly"),
        "{err}"
    );
    assert!(err.to_string().contains("postgres://"), "{err}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_in_memory_store_is_one_database_across_calls() {
    let store = Store::open(&StoreOptions::new("sqlite::memory:"))
        .await
        .unwrap();
    let mut ids = Vec::new();
    for n in 0..5 {
        ids.push(store.jobs().enqueue(job(n), 1).await.unwrap().id);
    }
    let listed: Vec<i64> = store
        .jobs()
        .list(None, 10, 0)
        .await
        .unwrap()
        .into_iter()
        .map(|j| j.id)
        .collect();
    assert_eq!(listed, ids.into_iter().rev().collect::<Vec<_>>());
}
