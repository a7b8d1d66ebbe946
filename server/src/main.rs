//! `dexfly-server`'s command line: serve the library's router (`dexfly_server::app`) on a
//! store and a data directory, manage tokens, or load-test a running server.

mod bench;
mod bench_claims;
mod bench_store;

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use dexfly_server::app;
use dexfly_store::{Store, StoreOptions, now_ms};
use tokio::sync::watch;

/// DexFlyWheel dataset service: HTTP API and dashboard
#[derive(Parser, Debug)]
#[command(name = "dexfly-server", version)]
struct Cli {
    /// Database URL: `sqlite://PATH` (created if missing; the default) or
    /// `postgres://USER[:PASSWORD]@HOST[:PORT]/DB` (an existing database; the migrations make
    /// its tables).
    #[arg(
        long,
        global = true,
        env = "DEXFLY_DB",
        default_value = "sqlite://dexfly.db"
    )]
    db: String,
    #[command(subcommand)]
    cmd: Option<Cmd>,
    #[command(flatten)]
    serve: ServeArgs,
}

#[derive(Args, Debug)]
struct ServeArgs {
    /// Data directory (seeds/, jobs/, tmp/); shared with the workers.
    #[arg(long, env = "DEXFLY_DATA", default_value = "data")]
    data: PathBuf,
    /// Address to listen on (port 0 picks a free one; the URL is printed on stdout).
    #[arg(long, env = "DEXFLY_BIND", default_value = "127.0.0.1:8080")]
    bind: SocketAddr,
    /// Static files served at `/` (the dashboard).
    #[arg(long, env = "DEXFLY_WEB", default_value = "web")]
    web: PathBuf,
    /// Largest seed upload accepted, bytes.
    #[arg(long, env = "DEXFLY_MAX_UPLOAD_BYTES", default_value_t = 256 * 1024 * 1024)]
    max_upload_bytes: u64,
    /// Require a token for reads too (writes always need one).
    #[arg(long, env = "DEXFLY_AUTH_READS")]
    auth_reads: bool,
    /// Authenticated requests one token may have in flight at once (429 past it).
    #[arg(long, env = "DEXFLY_MAX_INFLIGHT_PER_TOKEN", default_value_t = 8)]
    max_inflight_per_token: usize,
    /// An API request must be answered within this many ms (uploads included: a stalled client
    /// gets a 408 and its partial upload is dropped). Downloads and SSE streams are not cut.
    #[arg(long, env = "DEXFLY_REQUEST_TIMEOUT_MS", default_value_t = 300_000)]
    request_timeout_ms: u64,
    /// How often SSE streams poll the job event log, ms.
    #[arg(long, env = "DEXFLY_SSE_POLL_MS", default_value_t = 200)]
    sse_poll_ms: u64,
    /// How often expired leases are returned to the queue, ms.
    #[arg(long, env = "DEXFLY_REAP_MS", default_value_t = 5000)]
    reap_ms: u64,
    /// Job callbacks: how often due deliveries are looked for, ms.
    #[arg(long, env = "DEXFLY_CALLBACK_POLL_MS", default_value_t = 1000)]
    callback_poll_ms: u64,
    /// Job callbacks: the wait after the first failed try, ms (doubled after each, at most 5 min).
    #[arg(long, env = "DEXFLY_CALLBACK_BACKOFF_MS", default_value_t = 1000)]
    callback_backoff_ms: u64,
    /// Job callbacks: tries in all before a delivery is marked failed.
    #[arg(long, env = "DEXFLY_CALLBACK_ATTEMPTS", default_value_t = 8)]
    callback_attempts: i64,
    /// Job callbacks to `https://` trust the system's CA bundle and these PEM files.
    #[arg(
        long = "callback-ca",
        env = "DEXFLY_CALLBACK_CA",
        value_delimiter = ','
    )]
    callback_ca: Vec<PathBuf>,
    /// Serve over TLS with this certificate chain (PEM, leaf first): headsets on a LAN need
    /// HTTPS for WebXR. Workers dial `https://…` with `--server-ca` (docs/teleop.md).
    #[arg(long, env = "DEXFLY_TLS_CERT", requires = "tls_key")]
    tls_cert: Option<PathBuf>,
    /// The certificate's private key (PEM).
    #[arg(long, env = "DEXFLY_TLS_KEY", requires = "tls_cert")]
    tls_key: Option<PathBuf>,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Manage API tokens (the token is printed once, on stdout).
    Token {
        #[command(subcommand)]
        cmd: TokenCmd,
    },
    /// Derive, inspect and delete datasets (the API's `POST /datasets` and `DELETE
    /// /datasets/{id}`, on the database and data directory directly; JSON on stdout).
    Dataset {
        #[command(subcommand)]
        cmd: DatasetCmd,
    },
    /// Print the OpenAPI document the server serves at /api/v1/openapi.json (the Python
    /// client is generated from it: scripts/gen-client.sh).
    Openapi,
    /// Load generator against a running server (figures for BENCHMARKS.md).
    Bench(bench::BenchArgs),
    /// Queue throughput on `--db` (a scratch database: it claims every queued job): jobs
    /// claimed and finished per second with 1, 4, 16 claimers (figures for BENCHMARKS.md).
    BenchClaims(bench_claims::ClaimBenchArgs),
    /// Object-store throughput: upload and download MB/s of one large artifact and ranged
    /// reads/s (figures for BENCHMARKS.md; scripts/bench-store.sh runs it on a folder and S3).
    BenchStore(bench_store::StoreBenchArgs),
}

#[derive(Subcommand, Debug)]
enum DatasetCmd {
    /// Datasets, newest first, one JSON line each.
    List,
    /// One dataset: counts, scenarios, lineage (one JSON line).
    Show { id: i64 },
    /// The trajectories of ID that match every option given (a list option: any of its values).
    Filter {
        id: i64,
        #[command(flatten)]
        select: SelectArgs,
    },
    /// Every trajectory of two or more datasets of one task.
    Merge {
        #[arg(num_args = 2.., required = true)]
        ids: Vec<i64>,
    },
    /// ID's scenarios into a train and a validation dataset (no scenario in both).
    Split {
        id: i64,
        /// The validation share of scenarios, 0 < v < 1.
        #[arg(long, default_value_t = dexfly_server::derive::DEFAULT_VALIDATION)]
        validation: f64,
        #[arg(long, default_value_t = 0)]
        seed: i64,
    },
    /// At most N trajectories of each of ID's scenarios.
    Sample {
        id: i64,
        #[arg(long)]
        per_scenario: i64,
        #[arg(long, default_value_t = 0)]
        seed: i64,
    },
    /// Delete ID: its rows, the trajectory files no other dataset references, its exports
    /// (refused while a queued or running job uses it).
    Delete {
        id: i64,
        /// The server's data directory.
        #[arg(long, env = "DEXFLY_DATA", default_value = "data")]
        data: PathBuf,
    },
}

#[derive(Args, Debug)]
struct SelectArgs {
    #[arg(long)]
    task: Option<String>,
    /// Object ids (repeat or comma-separate).
    #[arg(long = "object", value_delimiter = ',')]
    objects: Vec<String>,
    #[arg(long = "category", value_delimiter = ',')]
    categories: Vec<String>,
    #[arg(long = "env", value_delimiter = ',')]
    envs: Vec<i64>,
    #[arg(long = "pose", value_delimiter = ',')]
    poses: Vec<i64>,
    #[arg(long = "iteration", value_delimiter = ',')]
    iterations: Vec<i64>,
    #[arg(long = "source", value_delimiter = ',')]
    sources: Vec<String>,
    /// true (successes only) or false (failures only).
    #[arg(long)]
    success: Option<bool>,
    #[arg(long)]
    min_length: Option<i64>,
    #[arg(long)]
    max_length: Option<i64>,
}

impl SelectArgs {
    fn selection(self) -> dexfly_server::derive::Selection {
        let some = |v: Vec<String>| (!v.is_empty()).then_some(v);
        let ints = |v: Vec<i64>| (!v.is_empty()).then_some(v);
        dexfly_server::derive::Selection {
            task: self.task,
            objects: some(self.objects),
            categories: some(self.categories),
            envs: ints(self.envs),
            poses: ints(self.poses),
            iterations: ints(self.iterations),
            sources: some(self.sources),
            success: self.success,
            min_length: self.min_length,
            max_length: self.max_length,
        }
    }
}

#[derive(Subcommand, Debug)]
enum TokenCmd {
    Create {
        /// Who or what the token is for.
        #[arg(long, default_value = "default")]
        name: String,
    },
    Revoke {
        id: i64,
    },
    List,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    dexfly_infra::init_tracing("info,tower_http=info");
    let rt = tokio::runtime::Runtime::new().context("starting the tokio runtime")?;
    rt.block_on(async move {
        match cli.cmd {
            None => serve(&cli.db, cli.serve).await,
            Some(Cmd::Token { cmd }) => token(&cli.db, cmd).await,
            Some(Cmd::Dataset { cmd }) => dataset(&cli.db, cmd).await,
            Some(Cmd::Openapi) => openapi(cli.serve).await,
            Some(Cmd::Bench(args)) => bench::run(args).await,
            Some(Cmd::BenchClaims(args)) => bench_claims::run(&cli.db, args).await,
            Some(Cmd::BenchStore(args)) => bench_store::run(args).await,
        }
    })
}

async fn open(db: &str) -> Result<Store> {
    Store::open(&StoreOptions::new(db))
        .await
        .with_context(|| format!("opening the database {}", dexfly_store::redact_url(db)))
}

async fn token(db: &str, cmd: TokenCmd) -> Result<()> {
    let store = open(db).await?;
    match cmd {
        TokenCmd::Create { name } => {
            let (rec, token) = store.tokens().create(&name).await?;
            eprintln!(
                "created token {} ({}); it is shown only now",
                rec.id, rec.name
            );
            println!("{token}");
        }
        TokenCmd::Revoke { id } => {
            if !store.tokens().revoke(id).await? {
                anyhow::bail!("no live token with id {id}");
            }
            eprintln!("revoked token {id}");
        }
        TokenCmd::List => {
            for t in store.tokens().list().await? {
                println!("{}", serde_json::to_string(&t)?);
            }
        }
    }
    store.close().await;
    Ok(())
}

/// The handlers' state from the command line's settings.
fn app_state(store: Store, args: &ServeArgs, shutdown: watch::Receiver<bool>) -> app::AppState {
    app::AppState {
        store,
        settings: Arc::new(app::Settings {
            data_dir: args.data.clone(),
            web_dir: args.web.clone(),
            max_upload_bytes: args.max_upload_bytes,
            auth_reads: args.auth_reads,
            sse_poll: Duration::from_millis(args.sse_poll_ms.max(10)),
            max_inflight_per_token: args.max_inflight_per_token.max(1),
            request_timeout: Duration::from_millis(args.request_timeout_ms.max(1)),
        }),
        shutdown,
        inflight: Default::default(),
        frames: Default::default(),
        live: Default::default(),
    }
}

/// The document as served with these settings (on a throw-away in-memory database: the
/// document does not depend on what is stored).
async fn openapi(args: ServeArgs) -> Result<()> {
    let store = open("sqlite::memory:").await?;
    let (_shutdown, shutdown_rx) = watch::channel(false);
    let (_, doc) = app::api(&app_state(store, &args, shutdown_rx));
    let mut out = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, &doc)?;
    writeln!(out)?;
    Ok(())
}

async fn dataset(db: &str, cmd: DatasetCmd) -> Result<()> {
    let store = open(db).await?;
    let done = dataset_cmd(&store, cmd).await;
    store.close().await;
    done
}

async fn dataset_cmd(store: &Store, cmd: DatasetCmd) -> Result<()> {
    use dexfly_server::derive::{self, DeriveOp, DeriveRequest};
    let request = |op, parents| DeriveRequest {
        op,
        parents,
        select: None,
        validation: None,
        per_scenario: None,
        seed: None,
    };
    let refused =
        |e: dexfly_server::error::ApiError| anyhow::anyhow!("{} ({})", e, e.code().name());
    let req = match cmd {
        DatasetCmd::List => {
            for d in store.datasets().list(i64::MAX, 0).await? {
                println!("{}", serde_json::to_string(&d)?);
            }
            return Ok(());
        }
        DatasetCmd::Show { id } => {
            let d = store
                .datasets()
                .summary(id)
                .await?
                .with_context(|| format!("no dataset {id}"))?;
            println!("{}", serde_json::to_string(&d)?);
            return Ok(());
        }
        DatasetCmd::Delete { id, data } => {
            let d = derive::delete(store, &data, id).await.map_err(refused)?;
            eprintln!(
                "deleted dataset {id}: {} trajectories, {} files removed ({} bytes), {} kept for other datasets",
                d.trajectories, d.files_removed, d.bytes_freed, d.files_kept
            );
            println!("{}", serde_json::to_string(&d)?);
            return Ok(());
        }
        DatasetCmd::Filter { id, select } => DeriveRequest {
            select: Some(select.selection()),
            ..request(DeriveOp::Filter, vec![id])
        },
        DatasetCmd::Merge { ids } => request(DeriveOp::Merge, ids),
        DatasetCmd::Split {
            id,
            validation,
            seed,
        } => DeriveRequest {
            validation: Some(validation),
            seed: Some(seed),
            ..request(DeriveOp::Split, vec![id])
        },
        DatasetCmd::Sample {
            id,
            per_scenario,
            seed,
        } => DeriveRequest {
            per_scenario: Some(per_scenario),
            seed: Some(seed),
            ..request(DeriveOp::Sample, vec![id])
        },
    };
    for d in derive::derive(store, &req).await.map_err(refused)? {
        eprintln!(
            "made dataset {}: {} trajectories, O/E/P {}/{}/{}, {} configurations",
            d.dataset.id,
            d.trajectories,
            d.dataset.objects,
            d.dataset.envs,
            d.dataset.poses,
            d.dataset.configs
        );
        println!("{}", serde_json::to_string(&d)?);
    }
    Ok(())
}

async fn serve(db: &str, args: ServeArgs) -> Result<()> {
    for d in ["tmp", "seeds", "jobs"] {
        std::fs::create_dir_all(args.data.join(d))
            .with_context(|| format!("creating {}", args.data.join(d).display()))?;
    }
    // Uploads interrupted by a crash leave temp files; nothing references them.
    if let Ok(entries) = std::fs::read_dir(args.data.join("tmp")) {
        for e in entries.flatten() {
            let _ = std::fs::remove_file(e.path());
        }
    }
    let store = open(db).await?;
    let (shutdown_tx, shutdown_rx) = watch::channel(false);
    let state = app_state(store.clone(), &args, shutdown_rx.clone());
    let reaper = tokio::spawn(reap_loop(
        store.clone(),
        Duration::from_millis(args.reap_ms.max(100)),
        shutdown_rx,
    ));
    let mut delivery = dexfly_server::callbacks::Delivery::new(&args.callback_ca)?;
    delivery.poll = Duration::from_millis(args.callback_poll_ms.max(10));
    delivery.backoff = Duration::from_millis(args.callback_backoff_ms.max(1));
    delivery.max_attempts = args.callback_attempts.clamp(1, 100);
    let deliveries = tokio::spawn(dexfly_server::callbacks::run(
        store.clone(),
        delivery,
        shutdown_tx.subscribe(),
    ));
    // The TLS identity is checked before the port is taken: a bad file fails at once.
    let tls = match (&args.tls_cert, &args.tls_key) {
        (Some(c), Some(k)) => Some(dexfly_server::tls::acceptor(c, k)?),
        _ => None,
    };
    let listener = tokio::net::TcpListener::bind(args.bind)
        .await
        .with_context(|| format!("binding {}", args.bind))?;
    let addr = listener.local_addr()?;
    let scheme = if tls.is_some() { "https" } else { "http" };
    tracing::info!(%addr, db, data = %args.data.display(), scheme, "dexfly-server listening");
    // The first stdout line is the base URL (scripts and tests read it).
    println!("dexfly-server listening on {scheme}://{addr}");
    let _ = std::io::stdout().flush();
    let drain = async move {
        shutdown_signal().await;
        tracing::info!("shutting down: draining requests");
        let _ = shutdown_tx.send(true);
    };
    match tls {
        Some(acceptor) => {
            let listener = dexfly_server::tls::TlsListener::new(listener, acceptor)?;
            axum::serve(listener, app::router(state))
                .with_graceful_shutdown(drain)
                .await
                .context("serving")?;
        }
        None => {
            axum::serve(listener, app::router(state))
                .with_graceful_shutdown(drain)
                .await
                .context("serving")?;
        }
    }
    reaper.abort();
    deliveries.abort();
    store.close().await;
    tracing::info!("stopped");
    Ok(())
}

async fn reap_loop(store: Store, every: Duration, mut shutdown: watch::Receiver<bool>) {
    loop {
        match store.jobs().reap_expired(now_ms()).await {
            Ok(jobs) => {
                for j in jobs {
                    tracing::warn!(job = j.id, status = %j.status, "lease expired");
                }
            }
            Err(e) => tracing::error!(error = %e, "reaping expired leases failed"),
        }
        tokio::select! {
            _ = tokio::time::sleep(every) => {}
            _ = shutdown.changed() => return,
        }
    }
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}
