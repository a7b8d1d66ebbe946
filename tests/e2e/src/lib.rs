//! `spawn_app()`: the service end to end inside one test process. The server's own router
//! (`dexfly_server::app::router`) listens on a random loopback port over a fresh SQLite database
//! and data directory; the worker is the `dexfly-worker` library's `Worker`, driven by
//! [`TestApp::drain_queue`] instead of a polling loop, so tests wait on outcomes, never on sleeps.
//! Requests go over real TCP with a minimal HTTP/1.1 client (one connection per request).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use dexfly_server::app::{AppState, Settings};
use dexfly_store::{Store, StoreOptions};
use dexfly_worker::{LiveLane, Outcome, Worker};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::watch;
use tokio::task::JoinHandle;

/// The repository's root (for `assets/` and `web/`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A running service: server on `addr`, a worker on the same store and data directory, and a
/// live token. Dropping it stops the server and removes the temp directory.
#[derive(Debug)]
pub struct TestApp {
    pub addr: SocketAddr,
    pub store: Store,
    pub data_dir: PathBuf,
    /// A live bearer token ([`TestApp::request`] sends it when asked to).
    pub token: String,
    pub worker: Worker,
    shutdown: watch::Sender<bool>,
    server: Option<JoinHandle<()>>,
    _dir: tempfile::TempDir,
}

/// An HTTP response: status, headers (names lower-cased) and the whole body.
#[derive(Debug)]
pub struct Reply {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Reply {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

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

/// Starts the server on a free loopback port with a fresh database and data directory (the
/// settings the `dexfly-server` binary defaults to, a 16 MiB upload cap), and a worker on both.
pub async fn spawn_app() -> TestApp {
    let dir = tempfile::tempdir().expect("a temp directory");
    let data_dir = dir.path().join("data");
    for d in ["tmp", "seeds", "jobs"] {
        std::fs::create_dir_all(data_dir.join(d)).expect("creating the data directory");
    }
    let db = format!("sqlite://{}", dir.path().join("service.db").display());
    let store = Store::open(&StoreOptions::new(&db))
        .await
        .expect("opening the store");
    let (_, token) = store.tokens().create("e2e").await.expect("a token");
    let (shutdown, shutdown_rx) = watch::channel(false);
    let state = AppState {
        store: store.clone(),
        settings: Arc::new(Settings {
            data_dir: data_dir.clone(),
            web_dir: repo_root().join("web"),
            max_upload_bytes: 16 << 20,
            auth_reads: false,
            sse_poll: Duration::from_millis(20),
            max_inflight_per_token: 8,
            request_timeout: Duration::from_secs(120),
        }),
        shutdown: shutdown_rx.clone(),
        inflight: Default::default(),
        frames: Default::default(),
        live: Default::default(),
    };
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("binding a free port");
    let addr = listener.local_addr().expect("the bound address");
    let mut stop = shutdown_rx;
    let server = tokio::spawn(async move {
        let serve = axum::serve(listener, dexfly_server::app::router(state))
            .with_graceful_shutdown(async move {
                let _ = stop.changed().await;
            });
        if let Err(e) = serve.await {
            eprintln!("test server stopped: {e}");
        }
    });
    let worker = Worker {
        store: store.clone(),
        id: "e2e-worker".into(),
        data_dir: data_dir.clone(),
        lease_ms: 30_000,
        heartbeat: Duration::from_millis(200),
        threads: 1,
    };
    TestApp {
        addr,
        store,
        data_dir,
        token,
        worker,
        shutdown,
        server: Some(server),
        _dir: dir,
    }
}

impl TestApp {
    /// One request over a fresh connection; `body` is `(content type, bytes)`; with `auth` the
    /// app's token goes along.
    pub async fn request(
        &self,
        method: &str,
        path: &str,
        body: Option<(&str, &[u8])>,
        auth: bool,
    ) -> Result<Reply> {
        let mut head = format!(
            "{method} {path} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n",
            self.addr
        );
        if auth {
            head.push_str(&format!("Authorization: Bearer {}\r\n", self.token));
        }
        let bytes: &[u8] = match body {
            Some((content_type, bytes)) => {
                head.push_str(&format!("Content-Type: {content_type}\r\n"));
                bytes
            }
            None => &[],
        };
        head.push_str(&format!("Content-Length: {}\r\n\r\n", bytes.len()));
        let mut conn = TcpStream::connect(self.addr).await?;
        conn.write_all(head.as_bytes()).await?;
        conn.write_all(bytes).await?;
        let mut raw = Vec::new();
        conn.read_to_end(&mut raw).await?;
        parse_reply(&raw)
    }

    pub async fn get(&self, path: &str) -> Reply {
        self.request("GET", path, None, false)
            .await
            .unwrap_or_else(|e| panic!("GET {path}: {e:#}"))
    }

    /// POSTs `body` as JSON with the token.
    pub async fn post_json(&self, path: &str, body: &serde_json::Value) -> Reply {
        let bytes = serde_json::to_vec(body).expect("JSON encodes");
        self.request("POST", path, Some(("application/json", &bytes)), true)
            .await
            .unwrap_or_else(|e| panic!("POST {path}: {e:#}"))
    }

    /// Uploads `mcap` as a raw body with the token (`POST /seeds?task=`).
    pub async fn upload_seed(&self, task: &str, mcap: &[u8]) -> Reply {
        let path = format!("/api/v1/seeds?task={task}");
        self.request(
            "POST",
            &path,
            Some(("application/octet-stream", mcap)),
            true,
        )
        .await
        .unwrap_or_else(|e| panic!("POST {path}: {e:#}"))
    }

    /// Runs queued jobs in the in-process worker until the queue is empty; returns how many
    /// ended. Fails past `deadline` (a job runs to its end once started, so the deadline is
    /// checked between jobs).
    pub async fn drain_queue(&self, deadline: Duration) -> Result<usize> {
        let end = tokio::time::Instant::now() + deadline;
        let mut ended = 0;
        loop {
            match self.worker.step().await? {
                Outcome::EmptyQueue => return Ok(ended),
                Outcome::Completed => ended += 1,
            }
            if tokio::time::Instant::now() > end {
                bail!("the queue was not empty after {deadline:?} ({ended} jobs ended)");
            }
        }
    }

    /// Calls `check` until it returns `Some`, yielding between calls; fails past `deadline`.
    pub async fn poll<T, F, Fut>(&self, what: &str, deadline: Duration, mut check: F) -> T
    where
        F: FnMut() -> Fut,
        Fut: Future<Output = Option<T>>,
    {
        let end = tokio::time::Instant::now() + deadline;
        loop {
            if let Some(v) = check().await {
                return v;
            }
            assert!(
                tokio::time::Instant::now() < end,
                "timed out after {deadline:?} waiting for {what}"
            );
            tokio::task::yield_now().await;
        }
    }

    /// The worker's live lane, dialing this app's server.
    pub fn live_lane(&self) -> LiveLane {
        LiveLane {
            worker: self.worker.clone(),
            server: format!("http://{}", self.addr),
            slots: 1,
        }
    }

    /// Runs the live lane in the background (as `dexfly-worker` does beside its batch loop)
    /// until the handle is aborted; returns once the lane has announced itself.
    pub async fn spawn_live_lane(&self) -> JoinHandle<()> {
        let lane = self.live_lane();
        lane.announce().await.expect("announcing the live lane");
        tokio::spawn(async move {
            loop {
                match lane.step().await {
                    Ok(Outcome::Completed) => continue,
                    Ok(Outcome::EmptyQueue) => {}
                    Err(e) => eprintln!("live lane: {e:#}"),
                }
                // The lane's poll interval, as the binary's.
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        })
    }

    /// Files directly in `data/<sub>/`.
    pub fn files_in(&self, sub: &str) -> usize {
        std::fs::read_dir(self.data_dir.join(sub)).map_or(0, |d| d.count())
    }
}

impl Drop for TestApp {
    fn drop(&mut self) {
        let _ = self.shutdown.send(true);
        if let Some(server) = self.server.take() {
            server.abort();
        }
    }
}

fn parse_reply(raw: &[u8]) -> Result<Reply> {
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .context("no end of the response head")?;
    let head = std::str::from_utf8(&raw[..split]).context("a non-UTF-8 response head")?;
    let mut lines = head.split("\r\n");
    let status = lines
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|s| s.parse().ok())
        .context("no status line")?;
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let mut body = raw[split + 4..].to_vec();
    let chunked = headers
        .iter()
        .any(|(k, v)| k == "transfer-encoding" && v.eq_ignore_ascii_case("chunked"));
    if chunked {
        body = dechunk(&body)?;
    }
    Ok(Reply {
        status,
        headers,
        body,
    })
}

fn dechunk(mut b: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    loop {
        let eol = b
            .windows(2)
            .position(|w| w == b"\r\n")
            .context("a chunk size without its line end")?;
        let size = std::str::from_utf8(&b[..eol])?
            .split(';')
            .next()
            .map(str::trim)
            .unwrap_or("");
        let n = usize::from_str_radix(size, 16).context("a chunk size")?;
        b = &b[eol + 2..];
        if n == 0 {
            return Ok(out);
        }
        if b.len() < n + 2 {
            bail!("a chunk shorter than its size");
        }
        out.extend_from_slice(&b[..n]);
        b = &b[n + 2..];
    }
}
