//! `dexfly-worker`: claims jobs from the store and runs them through the same library code as the
//! offline `dexfly` CLI, with heartbeats and persisted progress. Any number of workers may share
//! one database and data directory. The loop's step and the job kinds are the library
//! (`src/lib.rs`); this file parses the command line and loops.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use dexfly_store::{Store, StoreOptions};

use dexfly_worker::{LiveLane, Outcome, Worker};

/// DexFlyWheel worker: runs queued jobs
#[derive(Parser, Debug)]
#[command(name = "dexfly-worker", version)]
struct Cli {
    /// Database URL (the server's): `sqlite://PATH` or `postgres://USER@HOST:PORT/DB`.
    #[arg(long, env = "DEXFLY_DB", default_value = "sqlite://dexfly.db")]
    db: String,
    /// Data directory (the server's), or with `--store` this worker's own working folder.
    #[arg(long, env = "DEXFLY_DATA", default_value = "data")]
    data: PathBuf,
    /// Where artifacts live when --data is this worker's own working folder: the server's data
    /// folder (a path or file:///PATH, as this host mounts it). Inputs are fetched into --data
    /// before a job, outputs stored there before the job is registered.
    #[arg(long, env = "DEXFLY_STORE")]
    store: Option<String>,
    /// Worker id, the lease owner (default: host-pid).
    #[arg(long, env = "DEXFLY_WORKER_ID")]
    id: Option<String>,
    /// Run at most one job, then exit.
    #[arg(long)]
    once: bool,
    /// Exit when the queue is empty instead of polling.
    #[arg(long)]
    exit_when_empty: bool,
    /// Poll interval while the queue is empty, ms.
    #[arg(long, env = "DEXFLY_POLL_MS", default_value_t = 500)]
    poll_ms: u64,
    /// Lease length, ms: a worker silent this long loses its job to another.
    #[arg(long, env = "DEXFLY_LEASE_MS", default_value_t = 30_000)]
    lease_ms: i64,
    /// Heartbeat interval, ms (also how soon a cancel reaches a running job).
    #[arg(long, env = "DEXFLY_HEARTBEAT_MS", default_value_t = 2_000)]
    heartbeat_ms: u64,
    /// Simulation threads per job (0 = every core).
    #[arg(long, env = "DEXFLY_THREADS", default_value_t = 0)]
    threads: usize,
    /// The server's URL, which the live lane dials for teleop sessions (outbound only).
    #[arg(long, env = "DEXFLY_SERVER", default_value = "http://127.0.0.1:8080")]
    server: String,
    /// With an `https://` server: the certificate it serves (or the CA that signed it), PEM.
    #[arg(long, env = "DEXFLY_SERVER_CA")]
    server_ca: Option<PathBuf>,
    /// Live teleop sessions this worker runs beside its batch job (0: none).
    #[arg(long, env = "DEXFLY_LIVE_SLOTS", default_value_t = 1)]
    live_slots: u8,
}

fn default_id() -> String {
    let host = std::env::var("HOSTNAME")
        .ok()
        .or_else(|| std::fs::read_to_string("/etc/hostname").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "worker".into());
    format!("{host}-{}", std::process::id())
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    dexfly_infra::init_tracing("info");
    let rt = tokio::runtime::Runtime::new().context("starting the tokio runtime")?;
    rt.block_on(run(cli))
}

async fn run(cli: Cli) -> Result<()> {
    let store = Store::open(&StoreOptions::new(&cli.db))
        .await
        .with_context(|| format!("opening the database {}", dexfly_store::redact_url(&cli.db)))?;
    let worker = Worker {
        store: store.clone(),
        id: cli.id.unwrap_or_else(default_id),
        data_dir: cli.data,
        lease_ms: cli.lease_ms.max(1000),
        heartbeat: Duration::from_millis(cli.heartbeat_ms.max(50)),
        threads: cli.threads,
        blobs: match &cli.store {
            Some(url) => Some(dexfly_worker::staging::open_store(url)?),
            None => None,
        },
    };
    tracing::info!(worker = %worker.id, "dexfly-worker started");
    let poll = Duration::from_millis(cli.poll_ms.max(10));
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    // One-shot runs (`--once`, `--exit-when-empty`) take no live sessions.
    let live_on = cli.live_slots > 0 && !cli.once && !cli.exit_when_empty;
    let live = live_on.then(|| LiveLane {
        worker: worker.clone(),
        server: cli.server.clone(),
        slots: i64::from(cli.live_slots),
        server_ca: cli.server_ca.clone(),
    });
    // The live lane: its own loop, so a session starts while a batch job runs.
    let live_task = live.clone().map(|lane| {
        let mut stop = stop_rx.clone();
        tokio::spawn(async move {
            tracing::info!(server = %lane.server, "live lane up");
            loop {
                match lane.step().await {
                    Ok(Outcome::Completed) => continue,
                    Ok(Outcome::EmptyQueue) => {}
                    Err(e) => tracing::warn!(error = %format!("{e:#}"), "live lane"),
                }
                tokio::select! {
                    _ = tokio::time::sleep(poll.max(Duration::from_millis(200))) => {}
                    _ = stop.changed() => break,
                }
            }
        })
    });
    let mut ctrl_c = std::pin::pin!(tokio::signal::ctrl_c());
    loop {
        // A job in progress finishes before a signal is honoured (its lease would expire anyway).
        match worker.step().await? {
            Outcome::Completed if cli.once => break,
            Outcome::Completed => continue,
            Outcome::EmptyQueue if cli.exit_when_empty || cli.once => break,
            Outcome::EmptyQueue => {
                tokio::select! {
                    _ = tokio::time::sleep(poll) => {}
                    _ = &mut ctrl_c => break,
                }
            }
        }
    }
    let _ = stop_tx.send(true);
    if let Some(lane) = &live
        && let Err(e) = lane.retire().await
    {
        tracing::warn!(error = %e, "retiring the live lane");
    }
    if let Some(t) = live_task {
        // A session in progress ends with its lease; the lane's loop stops here.
        t.abort();
    }
    store.close().await;
    tracing::info!(worker = %worker.id, "dexfly-worker stopped");
    Ok(())
}
