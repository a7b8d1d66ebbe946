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
use dexfly_store::{Backend, Store, StoreOptions};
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

/// The bundled grasp seed's bytes.
pub fn grasp_seed() -> Vec<u8> {
    std::fs::read(repo_root().join("assets/seeds/grasp.mcap")).expect("the bundled grasp seed")
}

/// The backend the service runs on in these tests: SQLite, or PostgreSQL with
/// `DEXFLY_E2E_DB=postgres` (`scripts/test.sh` runs the suite once on each).
pub fn test_backend() -> Backend {
    match std::env::var("DEXFLY_E2E_DB").as_deref() {
        Ok("postgres") => Backend::Postgres,
        Ok("sqlite") | Err(_) => Backend::Sqlite,
        Ok(other) => panic!("DEXFLY_E2E_DB={other}: use sqlite or postgres"),
    }
}

/// Starts the server on a free loopback port with a fresh database and data directory (the
/// settings the `dexfly-server` binary defaults to, a 16 MiB upload cap), and a worker on both.
pub async fn spawn_app() -> TestApp {
    spawn_app_with(None).await
}

/// [`spawn_app`] served over TLS with `acceptor` (`dexfly-server --tls-cert --tls-key`); the
/// plain-HTTP helpers ([`TestApp::request`]) do not speak it.
pub async fn spawn_app_tls(acceptor: tokio_rustls::TlsAcceptor) -> TestApp {
    spawn_app_with(Some(acceptor)).await
}

async fn spawn_app_with(tls: Option<tokio_rustls::TlsAcceptor>) -> TestApp {
    let dir = tempfile::tempdir().expect("a temp directory");
    let data_dir = dir.path().join("data");
    for d in ["tmp", "seeds", "jobs"] {
        std::fs::create_dir_all(data_dir.join(d)).expect("creating the data directory");
    }
    let db = match test_backend() {
        Backend::Sqlite => format!("sqlite://{}", dir.path().join("service.db").display()),
        Backend::Postgres => {
            let admin = dexfly_store::testing::postgres_admin_url()
                .expect("DEXFLY_E2E_DB=postgres needs DEXFLY_TEST_POSTGRES (scripts/pg.sh)");
            dexfly_store::testing::fresh_postgres_database(&admin)
                .await
                .expect("a fresh PostgreSQL database")
        }
    };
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
        let app = dexfly_server::app::router(state);
        let stopped = async move {
            let _ = stop.changed().await;
        };
        let served = match tls {
            None => {
                axum::serve(listener, app)
                    .with_graceful_shutdown(stopped)
                    .await
            }
            Some(acceptor) => {
                let tls = dexfly_server::tls::TlsListener::new(listener, acceptor)
                    .expect("the TLS listener");
                axum::serve(tls, app).with_graceful_shutdown(stopped).await
            }
        };
        if let Err(e) = served {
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
        blobs: None,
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

    /// DELETE with the token.
    pub async fn delete(&self, path: &str) -> Reply {
        self.request("DELETE", path, None, true)
            .await
            .unwrap_or_else(|e| panic!("DELETE {path}: {e:#}"))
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
    /// Queues the job `body` (a 202 is asserted), runs the queue dry and returns the job as it
    /// ended.
    pub async fn run_job(&self, body: &serde_json::Value, deadline: Duration) -> serde_json::Value {
        let r = self.post_json("/api/v1/jobs", body).await;
        assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
        let id = r.json()["id"].as_i64().expect("the queued job's id");
        self.drain_queue(deadline).await.expect("running the queue");
        self.get(&format!("/api/v1/jobs/{id}")).await.json()
    }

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
            server_ca: None,
        }
    }

    /// Runs `lane` in the background until the handle is aborted (see [`Self::spawn_live_lane`]).
    pub async fn spawn_lane(&self, lane: LiveLane) -> JoinHandle<()> {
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

    /// Runs the live lane in the background (as `dexfly-worker` does beside its batch loop)
    /// until the handle is aborted; returns once the lane has announced itself.
    pub async fn spawn_live_lane(&self) -> JoinHandle<()> {
        self.spawn_lane(self.live_lane()).await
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

/// A browser's side of a live session: the socket, and reading until a message matches.
pub mod browser {
    use std::time::Duration;

    use futures_util::{SinkExt, StreamExt};
    use serde_json::Value;
    use tokio_tungstenite::tungstenite::Message;

    pub type Socket = tokio_tungstenite::WebSocketStream<
        tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>,
    >;

    pub async fn connect(url: &str) -> Socket {
        tokio_tungstenite::connect_async(url)
            .await
            .unwrap_or_else(|e| panic!("connecting {url}: {e}"))
            .0
    }

    pub async fn send(ws: &mut Socket, v: Value) {
        ws.send(Message::text(v.to_string()))
            .await
            .expect("sending");
    }

    /// Reads messages until `pred` holds for one (a stuck session fails after 60 s).
    pub async fn until(ws: &mut Socket, what: &str, pred: impl Fn(&Value) -> bool) -> Value {
        let read = async {
            loop {
                match ws.next().await {
                    Some(Ok(Message::Text(t))) => {
                        let v: Value = serde_json::from_str(&t).expect("JSON from the bridge");
                        if pred(&v) {
                            return v;
                        }
                    }
                    Some(Ok(_)) => {}
                    other => panic!("the socket ended waiting for {what}: {other:?}"),
                }
            }
        };
        tokio::time::timeout(Duration::from_secs(60), read)
            .await
            .unwrap_or_else(|_| panic!("no {what} within 60 s"))
    }

    /// The keyboard plan of `crates/sim/tests/live.rs` (0.1 m/s: forward 7 steps, down 31, close
    /// over 20, up) at recorded step `k`: the palm velocity, the closure and the marker (1:
    /// approach, 2: grasp, 3: lift) in force.
    pub fn grasp_keys_at(k: u32) -> ([f32; 3], f32, usize) {
        match k {
            0..7 => ([0.1, 0.0, 0.0], 0.0, 1),
            7..38 => ([0.0, 0.0, -0.1], 0.0, 1),
            38..58 => ([0.0; 3], (0.05 * (k - 37) as f32).min(1.0), 2),
            _ => ([0.0, 0.0, 0.1], 1.0, 3),
        }
    }

    /// What [`drive_grasp`] saw.
    #[derive(Debug)]
    pub struct Drive {
        /// The last state (held: solved or at the horizon).
        pub last: Value,
        /// Per acknowledged sample: sent → its state received, ms.
        pub latency_ms: Vec<f64>,
        pub reconnected: bool,
        /// Wall time from the first sample to the held state, s.
        pub wall_s: f64,
    }

    /// Drives a recording grasp session as the page does: an input sample every 50 ms on its
    /// own clock (not the states'), the keys held chosen by the step the last state showed
    /// ([`grasp_keys_at`], markers included), until the take holds. With `reconnect_at`, the
    /// socket is dropped once at that step and `url` dialed again; the new hello must show the
    /// episode where it was.
    pub async fn drive_grasp(ws: &mut Socket, url: &str, reconnect_at: Option<u64>) -> Drive {
        let t0 = std::time::Instant::now();
        let mut seq = 1u64;
        let mut latency_ms = Vec::new();
        let mut sent = std::collections::BTreeMap::new();
        let mut reconnected = false;
        let mut last = serde_json::json!({ "step": 0 });
        let mut marked = 0;
        let mut tick = tokio::time::interval(Duration::from_millis(50));
        loop {
            tokio::select! {
                _ = tick.tick() => {
                    let k = last["step"].as_u64().unwrap_or(0) as u32;
                    let (vel, closure, mark) = grasp_keys_at(k);
                    if mark > marked {
                        marked = mark;
                        let name = ["approach", "grasp", "lift"][mark - 1];
                        send(ws, serde_json::json!({ "type": "marker", "name": name })).await;
                    }
                    seq += 1;
                    sent.insert(seq, std::time::Instant::now());
                    let arm = serde_json::json!({ "mode": "rate", "vel": vel, "ang": [0, 0, 0], "closure": closure });
                    send(ws, serde_json::json!({ "type": "input", "seq": seq, "source": "keyboard", "arms": [arm] })).await;
                }
                m = until(ws, "a state", |m| m["type"] == "state") => {
                    let ack = m["ack"].as_u64().unwrap_or(0);
                    if let Some(t) = sent.get(&ack) {
                        latency_ms.push(t.elapsed().as_secs_f64() * 1e3);
                    }
                    sent.retain(|k, _| *k > ack);
                    last = m;
                    if last["held"] == true {
                        break;
                    }
                    if !reconnected && reconnect_at.is_some_and(|at| last["step"].as_u64() >= Some(at)) {
                        reconnected = true;
                        let at = last["step"].clone();
                        ws.close(None).await.expect("closing the socket");
                        *ws = connect(url).await;
                        let again = until(ws, "hello again", |m| m["type"] == "hello").await;
                        assert_eq!(again["state"]["recording"], true, "{again}");
                        assert_eq!(again["state"]["step"], at, "the episode was kept");
                    }
                }
            }
        }
        Drive {
            last,
            latency_ms,
            reconnected,
            wall_s: t0.elapsed().as_secs_f64(),
        }
    }

    pub fn percentile(v: &mut [f64], p: f64) -> f64 {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * p).round() as usize]
    }
}
