//! The live lane: beside its batch loop, a worker announces a live slot, claims `teleop` jobs
//! (and only those, so a session never waits behind a flywheel), dials the server's bridge
//! (`/api/v1/teleop/sessions/{id}/worker`, outbound: the worker needs no open port) and runs
//! the session's simulator in real time on a thread of its own (`drive`). A saved take
//! becomes a seed MCAP (the operator's input on `/teleop/input`), registered with its
//! `replay_seed` job in the job's finishing transaction.
//!
//! Pacing: the browser samples its input once per control period and sends it; the world steps
//! as soon as a sample arrives, but never sooner than 0.9 period after the last step, and steps
//! with the last sample when none came within 1.5 periods (after such a step a fresh sample may
//! step half a period later). The control rate stays ≈ 20 Hz, and a sample's effect is on the
//! operator's screen one round trip plus one step later.

use std::str::FromStr;
use std::sync::mpsc as std_mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use dexfly_core::{ArmId, EnvId, ObjectId, PoseId};
use dexfly_dataset::JsonStream;
use dexfly_sim::live::{INPUT_SCHEMA_NAME, INPUT_TOPIC, LiveSession, input_schema};
use dexfly_sim::world::SimConfig;
use dexfly_store::spec::{JobPayload, Stage, TeleopOverrides};
use dexfly_store::{
    Claimed, Finish, Heartbeat, Job, Lane, MadeReplay, NewSeed, Progress, SeedMade, now_ms,
};
use dexfly_teleop::live::{ArmInput, ClientMsg, EndReason, RECONNECT_S, WorkerMsg};
use futures_util::{SinkExt, StreamExt};
use serde_json::json;
use tokio::sync::mpsc;
use tokio_tungstenite::tungstenite::Message;

use crate::runner::{Outcome, Worker};

/// A worker's live lane.
#[derive(Debug, Clone)]
pub struct LiveLane {
    pub worker: Worker,
    /// The server's base URL (`http://host:port`), which the lane dials.
    pub server: String,
    /// Sessions this lane runs at once (one: a session wants a core of its own).
    pub slots: i64,
    /// The certificate (or CA) to trust when the server is `https://` (PEM).
    pub server_ca: Option<std::path::PathBuf>,
}

/// The socket a lane talks over: plain TCP or TLS.
trait Io: tokio::io::AsyncRead + tokio::io::AsyncWrite + Unpin + Send {}
impl<T: tokio::io::AsyncRead + tokio::io::AsyncWrite + Unpin + Send> Io for T {}

/// Dials `url` (`ws://` or `wss://`, trusting `ca` for the latter) and opens the WebSocket.
async fn dial(
    url: &str,
    ca: Option<&std::path::Path>,
) -> Result<tokio_tungstenite::WebSocketStream<Box<dyn Io>>> {
    let (tls, rest) = if let Some(r) = url.strip_prefix("wss://") {
        (true, r)
    } else if let Some(r) = url.strip_prefix("ws://") {
        (false, r)
    } else {
        return Err(anyhow!("not a ws:// or wss:// URL: {url}"));
    };
    let authority = rest.split('/').next().unwrap_or(rest);
    let (host, port) = match authority.rsplit_once(':') {
        Some((h, p)) if !h.ends_with(']') || h.starts_with('[') => (
            h.trim_matches(|c| c == '[' || c == ']').to_string(),
            p.parse::<u16>()
                .with_context(|| format!("the port of {url}"))?,
        ),
        _ => (authority.to_string(), if tls { 443 } else { 80 }),
    };
    let tcp = tokio::net::TcpStream::connect((host.as_str(), port)).await?;
    tcp.set_nodelay(true)?;
    let io: Box<dyn Io> = if tls {
        let ca = ca.context(
            "the server is https: give the worker --server-ca PEM (the certificate the server \
             was started with, or the CA that signed it)",
        )?;
        let mut roots = rustls::RootCertStore::empty();
        use rustls::pki_types::pem::PemObject;
        for c in rustls::pki_types::CertificateDer::pem_file_iter(ca)
            .with_context(|| format!("reading {}", ca.display()))?
        {
            roots
                .add(c.with_context(|| format!("parsing {}", ca.display()))?)
                .with_context(|| format!("trusting {}", ca.display()))?;
        }
        #[allow(deprecated)] // ring, as the server (see dexfly_server::tls::crypto)
        let provider = std::sync::Arc::new(rustls::crypto::ring::default_provider());
        let cfg = rustls::ClientConfig::builder_with_provider(provider)
            .with_safe_default_protocol_versions()?
            .with_root_certificates(roots)
            .with_no_client_auth();
        let name = rustls::pki_types::ServerName::try_from(host.clone())
            .with_context(|| format!("the server name {host}"))?;
        let stream = tokio_rustls::TlsConnector::from(std::sync::Arc::new(cfg))
            .connect(name, tcp)
            .await
            .with_context(|| format!("TLS with {host}:{port}"))?;
        Box::new(stream)
    } else {
        Box::new(tcp)
    };
    let (ws, _) = tokio_tungstenite::client_async(url, io).await?;
    Ok(ws)
}

/// What reaches the session's thread.
#[derive(Debug)]
enum Inbound {
    Client(ClientMsg),
    BrowserConnected,
    BrowserGone,
    Cancel,
    ServerGone,
}

/// What the session's thread sends out.
#[derive(Debug)]
enum Outbound {
    Text(String),
    Progress(u32, u32),
}

/// How the session's thread ended.
#[derive(Debug)]
struct End {
    reason: EndReason,
    message: String,
    take: Option<(dexfly_core::Trajectory, Vec<(f32, serde_json::Value)>)>,
    steps: u32,
}

impl End {
    fn now(reason: EndReason, message: impl Into<String>) -> End {
        End {
            reason,
            message: message.into(),
            take: None,
            steps: 0,
        }
    }
}

fn ws_url(server: &str, job: i64, key: &str) -> String {
    let base = server.trim_end_matches('/');
    let base = if let Some(rest) = base.strip_prefix("https://") {
        format!("wss://{rest}")
    } else if let Some(rest) = base.strip_prefix("http://") {
        format!("ws://{rest}")
    } else {
        base.to_string()
    };
    format!("{base}/api/v1/teleop/sessions/{job}/worker?key={key}")
}

impl LiveLane {
    /// The lease owner of this lane's sessions.
    pub fn owner(&self) -> String {
        format!("{}:live", self.worker.id)
    }

    /// Tells the store this lane is up (the server's 503 check reads it).
    pub async fn announce(&self) -> Result<()> {
        self.worker
            .store
            .teleop()
            .announce(&self.owner(), self.slots, now_ms())
            .await?;
        Ok(())
    }

    /// Takes the lane off the list (clean shutdown).
    pub async fn retire(&self) -> Result<()> {
        self.worker.store.teleop().retire(&self.owner()).await?;
        Ok(())
    }

    /// One turn: announce, claim a `teleop` job, run it to its end.
    pub async fn step(&self) -> Result<Outcome> {
        self.announce().await?;
        let owner = self.owner();
        let jobs = self.worker.store.jobs();
        let job = match jobs
            .claim_in(Lane::Live, &owner, now_ms(), self.worker.lease_ms)
            .await?
        {
            Claimed::EmptyQueue => return Ok(Outcome::EmptyQueue),
            Claimed::Job(j) => *j,
        };
        tracing::info!(job = job.id, "live session claimed");
        let id = job.id;
        if let Err(e) = self.run_session(job).await {
            tracing::warn!(job = id, error = %format!("{e:#}"), "live session failed");
            jobs.finish(
                id,
                &owner,
                now_ms(),
                Finish::Failed {
                    error: format!("{e:#}"),
                },
            )
            .await?;
        }
        Ok(Outcome::Completed)
    }

    async fn run_session(&self, job: Job) -> Result<()> {
        let id = job.id;
        let store = &self.worker.store;
        let owner = self.owner();
        let payload: JobPayload =
            serde_json::from_value(job.payload.clone()).context("reading the job payload")?;
        let o = TeleopOverrides::parse(&payload.overrides).map_err(|e| anyhow!("{e}"))?;
        let key = store
            .teleop()
            .worker_key(id)
            .await?
            .context("the session has no worker key")?;
        let ctx = self.worker.prepare(job).await?;
        if let Some(blobs) = &self.worker.blobs {
            let inputs = crate::staging::inputs(&ctx, store).await?;
            crate::staging::download(blobs, &ctx, &inputs)
                .await
                .context("fetching the session's inputs from the store")?;
        }
        let task = payload.task;
        let named: Vec<String> = o.object.iter().cloned().collect();
        let cat = crate::objects::catalog_with(&ctx, &named)?;
        let object = match &o.object {
            Some(k) => ObjectId::parse(k).map_err(|e| anyhow!("object: {e}"))?,
            None => cat.seed_object(task).id.clone(),
        };
        let scenario =
            dexfly_sim::tasks::scenario(&cat, task, &object, EnvId(o.env), PoseId(o.pose))?;
        let session = LiveSession::new(cat, scenario, 0, SimConfig::default())?;
        let url = ws_url(&self.server, id, &key);
        let mut tries = 0;
        let ws = loop {
            match dial(&url, self.server_ca.as_deref()).await {
                Ok(ws) => break ws,
                Err(e) if tries < 4 => {
                    tries += 1;
                    tracing::warn!(job = id, error = %format!("{e:#}"), "dialing the server's bridge");
                    tokio::time::sleep(Duration::from_millis(250 * tries)).await;
                }
                Err(e) => {
                    return Err(anyhow!(
                        "could not reach the server's teleop bridge at {}: {e:#}",
                        self.server
                    ));
                }
            }
        };
        let (mut sink, mut stream) = ws.split();
        let (in_tx, in_rx) = std_mpsc::channel::<Inbound>();
        let (out_tx, mut out_rx) = mpsc::unbounded_channel::<Outbound>();
        let idle_s = o.idle_s.max(1);
        let thread = std::thread::Builder::new()
            .name(format!("teleop-{id}"))
            .spawn(move || drive(session, id, idle_s, in_rx, out_tx))
            .context("starting the session's thread")?;
        let jobs = store.jobs();
        let mut beat = tokio::time::interval(self.worker.heartbeat);
        beat.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut lost = false;
        loop {
            tokio::select! {
                m = stream.next() => match m {
                    Some(Ok(Message::Text(t))) => {
                        let inbound = match serde_json::from_str::<serde_json::Value>(&t)
                            .ok()
                            .and_then(|v| v.get("type").and_then(|t| t.as_str()).map(str::to_owned))
                            .as_deref()
                        {
                            Some("browser_connected") => Some(Inbound::BrowserConnected),
                            Some("browser_gone") => Some(Inbound::BrowserGone),
                            // The server checked it; a message that still fails is dropped.
                            _ => ClientMsg::parse(&t).ok().map(Inbound::Client),
                        };
                        if let Some(i) = inbound {
                            let _ = in_tx.send(i);
                        }
                    }
                    Some(Ok(Message::Close(_))) | None | Some(Err(_)) => {
                        let _ = in_tx.send(Inbound::ServerGone);
                    }
                    Some(Ok(_)) => {}
                },
                out = out_rx.recv() => match out {
                    Some(Outbound::Text(s)) => {
                        if sink.send(Message::text(s)).await.is_err() {
                            let _ = in_tx.send(Inbound::ServerGone);
                        }
                    }
                    Some(Outbound::Progress(done, total)) => {
                        let p = Progress {
                            stage: Stage::Teleop,
                            iteration: None,
                            done: i64::from(done),
                            total: i64::from(total),
                            detail: json!({}),
                        };
                        if let Ok(false) = jobs.progress(id, &owner, now_ms(), &p).await {
                            lost = true;
                            let _ = in_tx.send(Inbound::Cancel);
                        }
                    }
                    None => break,
                },
                _ = beat.tick() => match jobs.heartbeat(id, &owner, now_ms(), self.worker.lease_ms).await {
                    Ok(Heartbeat::Alive) => {}
                    Ok(Heartbeat::CancelRequested) => { let _ = in_tx.send(Inbound::Cancel); }
                    Ok(Heartbeat::Lost) => { lost = true; let _ = in_tx.send(Inbound::Cancel); }
                    Err(e) => tracing::warn!(job = id, error = %e, "heartbeat failed"),
                },
            }
        }
        let end = tokio::task::spawn_blocking(move || thread.join())
            .await?
            .map_err(|_| anyhow!("the session's thread panicked"))?;
        if lost {
            tracing::warn!(job = id, "lease lost; nothing registered");
            return Ok(());
        }
        let (mut finish, reason, message) = self.finish_of(&ctx, id, end)?;
        // The take in the store before its seed row names it.
        if let (Some(blobs), Finish::Succeeded { .. }) = (&self.worker.blobs, &finish) {
            let out = ctx.out_rel();
            if let Err(e) = crate::staging::upload(blobs, &ctx, Some(&out)).await {
                finish = Finish::Failed {
                    error: format!("storing the recorded seed: {e:#}"),
                };
            }
        }
        let done = jobs.finish(id, &owner, now_ms(), finish).await?;
        let seed_id = done
            .as_ref()
            .and_then(|j| j.result.as_ref())
            .and_then(|r| r.get("seed_id"))
            .and_then(|v| v.as_i64());
        let msg = WorkerMsg::Ended {
            reason,
            message: match seed_id {
                Some(s) => format!("saved as seed #{s}; its replay check is queued"),
                None => message,
            },
            seed_id,
        };
        let _ = sink.send(Message::text(serde_json::to_string(&msg)?)).await;
        let _ = sink.close().await;
        tracing::info!(job = id, ?seed_id, "live session ended");
        Ok(())
    }

    /// The job's finish for how the session ended (the seed written first when saved).
    fn finish_of(
        &self,
        ctx: &crate::jobs::JobCtx,
        id: i64,
        end: End,
    ) -> Result<(Finish, EndReason, String)> {
        let End {
            reason,
            message,
            take,
            steps,
        } = end;
        let finish = match (reason, take) {
            (EndReason::Saved, Some((traj, inputs))) => {
                let mut sources = std::collections::BTreeMap::<String, u32>::new();
                for (_, m) in &inputs {
                    if let Some(src) = m["source"].as_str() {
                        *sources.entry(src.to_string()).or_default() += 1;
                    }
                }
                let rel = format!("{}/seed.mcap", ctx.out_rel());
                let path = ctx.data_dir.join(&rel);
                if let Some(dir) = path.parent() {
                    std::fs::create_dir_all(dir)
                        .with_context(|| format!("creating {}", dir.display()))?;
                }
                let stream = JsonStream {
                    topic: INPUT_TOPIC.into(),
                    schema_name: INPUT_SCHEMA_NAME.into(),
                    schema: input_schema(),
                    messages: inputs,
                };
                let written = dexfly_dataset::write_trajectory_with(&path, &traj, &[], &[stream])
                    .context("writing the seed")?;
                // Read back through the reader an uploaded seed goes through.
                let back = dexfly_dataset::read_trajectory(&path)
                    .context("the written seed does not read back as a trajectory")?;
                anyhow::ensure!(
                    back.steps.len() == traj.steps.len(),
                    "the written seed reads back with {} steps, not {}",
                    back.steps.len(),
                    traj.steps.len()
                );
                let meta = &traj.meta;
                let n = traj.steps.len() as i64;
                let result = json!({
                    "kind": "teleop",
                    "task": meta.task.as_str(),
                    "object": meta.scenario.object_id.as_str(),
                    "env": meta.scenario.env_id.0,
                    "pose": meta.scenario.pose_id.0,
                    "steps": n,
                    "success": meta.success,
                    "subtasks": meta.subtasks.len(),
                    "session": id,
                    // Control steps per input device (keyboard, gamepad, webxr, script).
                    "input_sources": sources,
                });
                let seed = NewSeed::of(&traj, rel, written.size_bytes, written.sha256);
                let finish = Finish::Succeeded {
                    result,
                    dataset: None,
                    seed_replay: None,
                    object_prepared: None,
                    seed_made: Some(Box::new(SeedMade {
                        seed,
                        replay: MadeReplay::Queue,
                    })),
                    failures: Vec::new(),
                    failure_file: None,
                };
                return Ok((finish, EndReason::Saved, message));
            }
            (EndReason::Discarded | EndReason::Canceled, _) => Finish::Canceled,
            (_, _) => Finish::Failed {
                error: format!("{message} ({steps} steps recorded, not stored)"),
            },
        };
        Ok((finish, reason, message))
    }
}

/// Activity, for the idle timeout: an input that moves something or differs from the last.
fn active(arms: &[ArmInput], prev: Option<&Vec<ArmInput>>) -> bool {
    let moving = arms.iter().any(|a| match a {
        ArmInput::Rate { vel, ang, .. } => vel.iter().chain(ang).any(|x| *x != 0.0),
        ArmInput::Target { .. } | ArmInput::Hand { .. } => false,
    });
    moving || prev.is_none_or(|p| p.as_slice() != arms)
}

/// The session's thread: real-time stepping, the operator's commands, the end conditions.
fn drive(
    mut s: LiveSession,
    session: i64,
    idle_s: u32,
    rx: std_mpsc::Receiver<Inbound>,
    tx: mpsc::UnboundedSender<Outbound>,
) -> End {
    let hz = SimConfig::default().control_hz;
    let period = Duration::from_secs_f32(1.0 / hz);
    let idle = Duration::from_secs(u64::from(idle_s));
    let reconnect = Duration::from_secs_f32(RECONNECT_S);
    let horizon = s.scenario.task.max_steps();
    let send = |m: &WorkerMsg| {
        if let Ok(t) = serde_json::to_string(m) {
            let _ = tx.send(Outbound::Text(t));
        }
    };
    let mut connected = false;
    let mut had_browser = false;
    let mut gone_since = Instant::now();
    let mut last_step = Instant::now();
    let mut last_activity = Instant::now();
    let mut pending = false;
    let mut reused = false;
    let mut prev: Option<Vec<ArmInput>> = None;
    loop {
        let now = Instant::now();
        if now.duration_since(last_activity) > idle {
            return End::now(
                EndReason::Idle,
                format!("no operator activity for {idle_s} s: the session timed out"),
            )
            .with_steps(s.recorded_steps());
        }
        if !connected && had_browser && now.duration_since(gone_since) > reconnect {
            return End::now(
                EndReason::Disconnected,
                format!("the browser stayed away more than {RECONNECT_S} s"),
            )
            .with_steps(s.recorded_steps());
        }
        // After a step that had to reuse a sample (none came in time), a fresh one may step
        // after half a period: the two steps still take two periods, and a late browser's
        // sample is not held back a whole period.
        let gap = if reused { period / 2 } else { period * 9 / 10 };
        let wake = if connected && !s.held() {
            last_step + if pending { gap } else { period * 3 / 2 }
        } else {
            now + Duration::from_millis(100)
        };
        match rx.recv_timeout(wake.saturating_duration_since(now)) {
            Ok(Inbound::Client(m)) => match m {
                ClientMsg::Input { seq, source, arms } => {
                    if active(&arms, prev.as_ref()) {
                        last_activity = Instant::now();
                    }
                    prev = Some(arms.clone());
                    match s.set_input(seq, source, arms) {
                        Ok(()) => pending = true,
                        Err(e) => send(&WorkerMsg::Error {
                            message: e.to_string(),
                        }),
                    }
                }
                ClientMsg::Record | ClientMsg::Reset => {
                    last_activity = Instant::now();
                    let r = if matches!(m, ClientMsg::Record) {
                        s.record()
                    } else {
                        s.reset()
                    };
                    if let Err(e) = r {
                        return End::now(EndReason::Failed, format!("resetting the world: {e}"));
                    }
                    let _ = tx.send(Outbound::Progress(0, horizon));
                    send(&WorkerMsg::State(s.state()));
                }
                ClientMsg::Marker { name, arm } => {
                    last_activity = Instant::now();
                    let arm = arm.as_deref().and_then(|a| ArmId::from_str(a).ok());
                    s.marker(&name, arm);
                    send(&WorkerMsg::State(s.state()));
                }
                ClientMsg::Stop { save: false } => {
                    return End::now(EndReason::Discarded, "discarded by the operator")
                        .with_steps(s.recorded_steps());
                }
                ClientMsg::Stop { save: true } => {
                    let steps = s.recorded_steps();
                    let hash = format!("teleop-live-v1 session={session} control_hz={hz}");
                    match s.finish(hash) {
                        Some(take) => {
                            return End {
                                reason: EndReason::Saved,
                                message: "saved".into(),
                                take: Some(take),
                                steps,
                            };
                        }
                        None => send(&WorkerMsg::Error {
                            message: "nothing is recorded yet: press Record first".into(),
                        }),
                    }
                }
            },
            Ok(Inbound::BrowserConnected) => {
                connected = true;
                had_browser = true;
                last_step = Instant::now();
                send(&WorkerMsg::Hello(Box::new(s.hello(session, idle_s))));
            }
            Ok(Inbound::BrowserGone) => {
                connected = false;
                gone_since = Instant::now();
            }
            Ok(Inbound::Cancel) => {
                return End::now(EndReason::Canceled, "the session's job was canceled")
                    .with_steps(s.recorded_steps());
            }
            Ok(Inbound::ServerGone) | Err(std_mpsc::RecvTimeoutError::Disconnected) => {
                return End::now(EndReason::Failed, "lost the connection to the server")
                    .with_steps(s.recorded_steps());
            }
            Err(std_mpsc::RecvTimeoutError::Timeout) => {}
        }
        let now = Instant::now();
        let since = now.duration_since(last_step);
        if connected && !s.held() && ((pending && since >= gap) || since >= period * 3 / 2) {
            reused = !pending;
            match s.step() {
                Ok(_) => {}
                Err(e) => return End::now(EndReason::Failed, format!("simulation: {e}")),
            }
            last_step = now;
            pending = false;
            send(&WorkerMsg::State(s.state()));
            let n = s.recorded_steps();
            if s.recording() && (n.is_multiple_of(20) || s.held()) {
                let _ = tx.send(Outbound::Progress(n, horizon));
            }
        }
    }
}

impl End {
    fn with_steps(mut self, steps: u32) -> End {
        self.steps = steps;
        self
    }
}
