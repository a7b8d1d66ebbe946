//! `cargo run --profile test -p dexfly-e2e --example teleop_latency [-- --takes N] [--json]`:
//! the live teleop path measured on loopback. The service runs in-process as in the end-to-end
//! tests (the server's router on a free port, a worker's live lane dialing it); a client plays
//! the browser: it opens a grasp session, records, and drives the keyboard plan with one input
//! sample per 50 ms until the take is solved, `--takes` times (default 5). Printed: input sample
//! sent → the state that applied it received (p50, p95, max), the control rate achieved, and
//! the takes' steps and success. Wall-clock figures: a benchmark, not a test.

use std::time::Duration;

use dexfly_e2e::browser::{self, percentile};
use dexfly_e2e::spawn_app;
use serde_json::json;

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let takes: usize = args
        .iter()
        .position(|a| a == "--takes")
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse())
        .transpose()?
        .unwrap_or(5);
    let as_json = args.iter().any(|a| a == "--json");
    let app = spawn_app().await;
    let lane = app.spawn_live_lane().await;
    let mut all = Vec::new();
    let mut rows = Vec::new();
    for take in 0..takes {
        let r = app
            .post_json("/api/v1/teleop/sessions", &json!({ "task": "grasp" }))
            .await;
        anyhow::ensure!(r.status == 201, "opening a session: {}", r.json());
        let url = format!(
            "ws://{}{}?token={}",
            app.addr,
            r.json()["socket"].as_str().unwrap_or_default(),
            app.token
        );
        let mut ws = browser::connect(&url).await;
        browser::until(&mut ws, "hello", |m| m["type"] == "hello").await;
        browser::send(&mut ws, json!({ "type": "record" })).await;
        browser::until(&mut ws, "the recording", |m| {
            m["type"] == "state" && m["recording"] == true
        })
        .await;
        let d = browser::drive_grasp(&mut ws, &url, None).await;
        let steps = d.last["step"].as_u64().unwrap_or(0);
        let mut lat = d.latency_ms.clone();
        rows.push(json!({
            "take": take,
            "steps": steps,
            "success": d.last["success"],
            "control_hz": steps as f64 / d.wall_s,
            "p50_ms": percentile(&mut lat, 0.5),
            "p95_ms": percentile(&mut lat, 0.95),
        }));
        all.extend(d.latency_ms);
        browser::send(&mut ws, json!({ "type": "stop", "save": false })).await;
        browser::until(&mut ws, "the end", |m| m["type"] == "ended").await;
        // Let the lane finish the job and free its slot before the next take.
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    lane.abort();
    let n = all.len();
    let (p50, p95, p99) = (
        percentile(&mut all, 0.5),
        percentile(&mut all, 0.95),
        percentile(&mut all, 0.99),
    );
    let max = all.last().copied().unwrap_or(0.0);
    for r in &rows {
        eprintln!(
            "take {}: {} steps, success {}, {:.1} Hz, p50 {:.1} ms, p95 {:.1} ms",
            r["take"],
            r["steps"],
            r["success"],
            r["control_hz"].as_f64().unwrap_or(0.0),
            r["p50_ms"].as_f64().unwrap_or(0.0),
            r["p95_ms"].as_f64().unwrap_or(0.0)
        );
    }
    eprintln!(
        "all {n} samples: input sample → state received p50 {p50:.1} ms, p95 {p95:.1} ms, p99 {p99:.1} ms, max {max:.1} ms"
    );
    if as_json {
        println!(
            "{}",
            json!({ "samples": n, "p50_ms": p50, "p95_ms": p95, "p99_ms": p99, "max_ms": max, "takes": rows })
        );
    }
    Ok(())
}
