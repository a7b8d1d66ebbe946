//! `dexfly-server bench`: a small closed-loop HTTP/1.1 load generator (keep-alive connections,
//! one request in flight each) for the figures in BENCHMARKS.md. Not a test: wall-clock numbers.

use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use serde_json::json;
use tokio::io::{AsyncBufReadExt, AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpStream;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Server base URL (http only).
    #[arg(long, default_value = "http://127.0.0.1:8080")]
    url: String,
    /// Path to GET, e.g. /api/v1/jobs or /api/v1/trajectories/1/file.
    #[arg(long, default_value = "/api/v1/jobs")]
    path: String,
    /// Concurrent keep-alive connections.
    #[arg(long, default_value_t = 16)]
    connections: usize,
    /// Measurement time, seconds.
    #[arg(long, default_value_t = 10.0)]
    duration_s: f64,
    /// Print one JSON object (the figures) as the last stdout line.
    #[arg(long)]
    json: bool,
}

struct ConnStats {
    latencies_us: Vec<u64>,
    bytes: u64,
    errors: u64,
}

pub async fn run(a: BenchArgs) -> Result<()> {
    let host = a
        .url
        .strip_prefix("http://")
        .context("--url must start with http://")?
        .trim_end_matches('/')
        .to_string();
    let deadline = Instant::now() + Duration::from_secs_f64(a.duration_s);
    let t0 = Instant::now();
    let mut tasks = Vec::new();
    for _ in 0..a.connections.max(1) {
        let (host, path) = (host.clone(), a.path.clone());
        tasks.push(tokio::spawn(async move {
            connection(&host, &path, deadline).await
        }));
    }
    let mut lat = Vec::new();
    let (mut bytes, mut errors) = (0u64, 0u64);
    for t in tasks {
        let s = t.await??;
        lat.extend(s.latencies_us);
        bytes += s.bytes;
        errors += s.errors;
    }
    let wall = t0.elapsed().as_secs_f64();
    if lat.is_empty() {
        bail!("no request completed");
    }
    lat.sort_unstable();
    let q =
        |p: f64| lat[((lat.len() as f64 * p).ceil() as usize).clamp(1, lat.len()) - 1] as f64 / 1e6;
    let figures = json!({
        "path": a.path,
        "connections": a.connections,
        "requests": lat.len(),
        "errors": errors,
        "wall_s": wall,
        "requests_per_s": lat.len() as f64 / wall,
        "p50_s": q(0.50),
        "p99_s": q(0.99),
        "max_s": q(1.0),
        "bytes": bytes,
        "mib_per_s": bytes as f64 / wall / (1024.0 * 1024.0),
    });
    if a.json {
        println!("{figures}");
    } else {
        println!(
            "GET {}: {} requests in {:.1} s over {} connections = {:.0} req/s, p50 {:.2} ms, p99 {:.2} ms, {:.1} MiB/s, {} errors",
            a.path,
            lat.len(),
            wall,
            a.connections,
            lat.len() as f64 / wall,
            q(0.5) * 1e3,
            q(0.99) * 1e3,
            bytes as f64 / wall / (1024.0 * 1024.0),
            errors
        );
    }
    Ok(())
}

async fn connection(host: &str, path: &str, deadline: Instant) -> Result<ConnStats> {
    let stream = TcpStream::connect(host)
        .await
        .with_context(|| format!("connecting {host}"))?;
    stream.set_nodelay(true)?;
    let (r, mut w) = stream.into_split();
    let mut r = BufReader::with_capacity(256 * 1024, r);
    let req = format!("GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: keep-alive\r\n\r\n");
    let mut stats = ConnStats {
        latencies_us: Vec::new(),
        bytes: 0,
        errors: 0,
    };
    let mut line = String::new();
    let mut sink = vec![0u8; 256 * 1024];
    while Instant::now() < deadline {
        let t = Instant::now();
        w.write_all(req.as_bytes()).await?;
        line.clear();
        r.read_line(&mut line).await?;
        let status: u16 = line
            .split_whitespace()
            .nth(1)
            .and_then(|s| s.parse().ok())
            .context("bad status line")?;
        let mut len: Option<u64> = None;
        loop {
            line.clear();
            if r.read_line(&mut line).await? == 0 {
                bail!("connection closed inside the headers");
            }
            let l = line.trim_end();
            if l.is_empty() {
                break;
            }
            if let Some((k, v)) = l.split_once(':')
                && k.eq_ignore_ascii_case("content-length")
            {
                len = v.trim().parse().ok();
            }
        }
        let mut left = len.context("response without Content-Length (chunked is not supported)")?;
        stats.bytes += left;
        while left > 0 {
            let want = left.min(sink.len() as u64) as usize;
            let n = r.read(&mut sink[..want]).await?;
            if n == 0 {
                bail!("connection closed inside the body");
            }
            left -= n as u64;
        }
        if !(200..300).contains(&status) {
            stats.errors += 1;
        }
        stats.latencies_us.push(t.elapsed().as_micros() as u64);
    }
    Ok(stats)
}
