//! Job callbacks (issue 24): when a job that carries a `callback_url` ends, the server POSTs a
//! signed JSON summary to it, retrying with exponential backoff until a 2xx or the last attempt.
//! Deliveries live in the store (`job_callbacks`), so a restarted server (or another replica)
//! picks up what is due; each try leases its row first, so no two servers send the same try.
//!
//! The signature is `X-Dexfly-Signature: t=<unix ms>,v1=<hex HMAC-SHA256(secret, "<t>.<body>")>`
//! over the exact body bytes (docs/callbacks.md shows how to check it).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::http::Uri;
use dexfly_store::{DueCallback, Job, Store, now_ms};
use hmac::{Hmac, Mac};
use serde_json::json;
use sha2::Sha256;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::watch;

use crate::error::{ApiError, ApiResult, Code};

/// The longest callback URL accepted.
pub const MAX_URL_BYTES: usize = 2048;
/// A caller's own secret: at least this long (a made one is 32 random bytes in hex).
pub const MIN_SECRET_CHARS: usize = 16;
pub const MAX_SECRET_CHARS: usize = 256;

/// How deliveries are made.
#[derive(Debug, Clone)]
pub struct Delivery {
    /// How often due deliveries are looked for.
    pub poll: Duration,
    /// The wait after the first failed try; doubled after each, at most `max_backoff`.
    pub backoff: Duration,
    pub max_backoff: Duration,
    /// Tries in all before a delivery is `failed`.
    pub max_attempts: i64,
    /// Connect + send + read-the-status limit of one try.
    pub timeout: Duration,
    /// Roots trusted for `https://` callbacks.
    pub tls: Arc<rustls::ClientConfig>,
}

impl Delivery {
    /// Defaults: poll each second, back off 1 s → 2 s → … → 5 min, 8 tries (≈ 4 min of retries),
    /// 10 s per try; `https://` trusts the system's CA bundle and the PEM files in `extra_ca`.
    pub fn new(extra_ca: &[PathBuf]) -> anyhow::Result<Delivery> {
        Ok(Delivery {
            poll: Duration::from_secs(1),
            backoff: Duration::from_secs(1),
            max_backoff: Duration::from_secs(300),
            max_attempts: 8,
            timeout: Duration::from_secs(10),
            tls: Arc::new(client_config(extra_ca)?),
        })
    }

    /// The wait before try `attempts + 1` after `attempts` failed ones.
    pub fn backoff_after(&self, attempts: i64) -> Duration {
        let factor = 1u32 << attempts.clamp(1, 20).saturating_sub(1);
        self.backoff.saturating_mul(factor).min(self.max_backoff)
    }
}

/// A TLS client trusting the system bundle (Debian's `/etc/ssl/certs/ca-certificates.crt`, or
/// `SSL_CERT_FILE`) plus `extra_ca`.
fn client_config(extra_ca: &[PathBuf]) -> anyhow::Result<rustls::ClientConfig> {
    use anyhow::Context;
    use rustls::pki_types::CertificateDer;
    use rustls::pki_types::pem::PemObject;
    let mut roots = rustls::RootCertStore::empty();
    let system = std::env::var_os("SSL_CERT_FILE")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/etc/ssl/certs/ca-certificates.crt"));
    if let Ok(iter) = CertificateDer::pem_file_iter(&system) {
        let (ok, _bad) = roots.add_parsable_certificates(iter.flatten());
        tracing::debug!(roots = ok, bundle = %system.display(), "callback TLS roots");
    }
    for f in extra_ca {
        for c in CertificateDer::pem_file_iter(f)
            .with_context(|| format!("reading the callback CA {}", f.display()))?
        {
            let c = c.with_context(|| format!("a certificate in {}", f.display()))?;
            roots
                .add(c)
                .with_context(|| format!("a certificate in {}", f.display()))?;
        }
    }
    Ok(
        rustls::ClientConfig::builder_with_provider(crate::tls::crypto())
            .with_safe_default_protocol_versions()
            .context("TLS protocol versions")?
            .with_root_certificates(roots)
            .with_no_client_auth(),
    )
}

/// A callback URL checked at the edge: `http://` or `https://`, a host, no user info, within
/// [`MAX_URL_BYTES`].
pub fn check_url(url: &str) -> ApiResult<Uri> {
    let bad = |why: &str| ApiError::new(Code::InvalidCallback, format!("callback_url: {why}"));
    if url.len() > MAX_URL_BYTES {
        return Err(bad(&format!("longer than {MAX_URL_BYTES} bytes")));
    }
    let uri: Uri = url
        .parse()
        .map_err(|e| bad(&format!("`{url}` is not a URL ({e})")))?;
    match uri.scheme_str() {
        Some("http" | "https") => {}
        _ => return Err(bad("the scheme must be http or https")),
    }
    let Some(auth) = uri.authority() else {
        return Err(bad("no host"));
    };
    if auth.as_str().contains('@') {
        return Err(bad(
            "user info in the URL is not sent; put a secret in callback_secret",
        ));
    }
    if auth.host().is_empty() {
        return Err(bad("no host"));
    }
    Ok(uri)
}

/// A caller's secret, or a fresh one (32 random bytes, hex).
pub fn secret_or_new(given: Option<String>) -> ApiResult<String> {
    match given {
        Some(s) => {
            let n = s.chars().count();
            if !(MIN_SECRET_CHARS..=MAX_SECRET_CHARS).contains(&n)
                || !s.chars().all(|c| c.is_ascii_graphic())
            {
                return Err(ApiError::new(
                    Code::InvalidCallback,
                    format!(
                        "callback_secret: {MIN_SECRET_CHARS}-{MAX_SECRET_CHARS} printable ASCII \
                         characters without spaces ({n} given)"
                    ),
                ));
            }
            Ok(s)
        }
        None => {
            use rand::RngCore;
            let mut bytes = [0u8; 32];
            rand::rng().fill_bytes(&mut bytes);
            Ok(hex::encode(bytes))
        }
    }
}

/// The signature header's value for `body` sent at `t` (unix ms).
pub fn sign(secret: &str, t: i64, body: &[u8]) -> String {
    let mut mac = Hmac::<Sha256>::new_from_slice(secret.as_bytes()).expect("HMAC takes any key");
    mac.update(t.to_string().as_bytes());
    mac.update(b".");
    mac.update(body);
    format!("t={t},v1={}", hex::encode(mac.finalize().into_bytes()))
}

/// The summary a callback carries.
pub fn summary(job: &Job, callback_id: i64, attempt: i64, sent_at: i64) -> serde_json::Value {
    let dataset = job
        .result
        .as_ref()
        .and_then(|r| r.get("dataset_id"))
        .and_then(serde_json::Value::as_i64);
    json!({
        "event": "job.ended",
        "callback_id": callback_id,
        "attempt": attempt,
        "sent_at": sent_at,
        "job": {
            "id": job.id,
            "kind": job.kind,
            "task": job.task,
            "status": job.status,
            "error": job.error,
            "result": job.result,
            "attempts": job.attempts,
            "created_at": job.created_at,
            "started_at": job.started_at,
            "finished_at": job.finished_at,
        },
        "links": {
            "job": format!("/api/v1/jobs/{}", job.id),
            "dataset": dataset.map(|d| format!("/api/v1/datasets/{d}")),
        },
    })
}

/// Tries every due delivery once; returns how many were tried.
pub async fn deliver_due(store: &Store, d: &Delivery) -> dexfly_store::Result<usize> {
    let now = now_ms();
    let lease = (d.timeout.as_millis() as i64).saturating_mul(3);
    let due = store.callbacks().due(now, lease, 16).await?;
    let n = due.len();
    for c in due {
        deliver_one(store, d, c).await?;
    }
    Ok(n)
}

async fn deliver_one(store: &Store, d: &Delivery, c: DueCallback) -> dexfly_store::Result<()> {
    let attempt = c.callback.attempts + 1;
    let sent_at = now_ms();
    let body = summary(&c.job, c.callback.id, attempt, sent_at).to_string();
    let signature = sign(&c.secret, sent_at, body.as_bytes());
    let outcome = tokio::time::timeout(d.timeout, post(d, &c, attempt, &body, &signature))
        .await
        .unwrap_or_else(|_| Err(format!("no answer within {:?}", d.timeout)));
    // A 2xx, or the status (if one came) and why the try failed.
    let delivered = match outcome {
        Ok(s) if (200..300).contains(&s) => Ok(i64::from(s)),
        Ok(s) => Err((Some(i64::from(s)), format!("answered {s}"))),
        Err(e) => Err((None, e)),
    };
    let (cb, id, job) = (store.callbacks(), c.callback.id, c.job.id);
    match delivered {
        Ok(status) => {
            tracing::info!(job, callback = id, attempt, status, "callback delivered");
            cb.delivered(id, status, now_ms()).await
        }
        Err((status, error)) => {
            let last = attempt >= d.max_attempts;
            tracing::info!(
                job,
                callback = id,
                attempt,
                error,
                last,
                "callback try failed"
            );
            if last {
                cb.give_up(id, status, &error).await
            } else {
                let next = now_ms() + d.backoff_after(attempt).as_millis() as i64;
                cb.retry(id, status, &error, next).await
            }
        }
    }
}

/// One POST of try `attempt` of `c`; the answer's status, or why none came.
async fn post(
    d: &Delivery,
    c: &DueCallback,
    attempt: i64,
    body: &str,
    signature: &str,
) -> Result<u16, String> {
    let uri = check_url(&c.callback.url).map_err(|e| e.to_string())?;
    let https = uri.scheme_str() == Some("https");
    let auth = uri.authority().expect("checked: a host");
    let host = auth.host().trim_start_matches('[').trim_end_matches(']');
    let port = auth.port_u16().unwrap_or(if https { 443 } else { 80 });
    let path = uri.path_and_query().map_or("/", |p| p.as_str());
    let head = format!(
        "POST {path} HTTP/1.1\r\nHost: {auth}\r\nUser-Agent: dexfly-server/{}\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\
         X-Dexfly-Event: job.ended\r\nX-Dexfly-Job: {}\r\nX-Dexfly-Delivery: {}-{attempt}\r\n\
         X-Dexfly-Signature: {signature}\r\n\r\n",
        env!("CARGO_PKG_VERSION"),
        body.len(),
        c.job.id,
        c.callback.id,
    );
    let tcp = TcpStream::connect((host, port))
        .await
        .map_err(|e| format!("connecting to {host}:{port}: {e}"))?;
    if https {
        let name = rustls::pki_types::ServerName::try_from(host.to_string())
            .map_err(|e| format!("`{host}` as a TLS name: {e}"))?;
        let tls = tokio_rustls::TlsConnector::from(d.tls.clone())
            .connect(name, tcp)
            .await
            .map_err(|e| format!("TLS with {host}: {e}"))?;
        exchange(tls, &head, body).await
    } else {
        exchange(tcp, &head, body).await
    }
}

async fn exchange<S: AsyncRead + AsyncWrite + Unpin>(
    mut s: S,
    head: &str,
    body: &str,
) -> Result<u16, String> {
    s.write_all(head.as_bytes())
        .await
        .and(s.write_all(body.as_bytes()).await)
        .and(s.flush().await)
        .map_err(|e| format!("sending: {e}"))?;
    // The status line is all that is read: a receiver's body is not ours to keep.
    let mut buf = Vec::with_capacity(256);
    let mut chunk = [0u8; 256];
    while !buf.windows(2).any(|w| w == b"\r\n") {
        let n = s
            .read(&mut chunk)
            .await
            .map_err(|e| format!("reading the answer: {e}"))?;
        if n == 0 || buf.len() > 8192 {
            break;
        }
        buf.extend_from_slice(&chunk[..n]);
    }
    let line = String::from_utf8_lossy(&buf);
    let line = line.lines().next().unwrap_or("");
    line.split_whitespace()
        .nth(1)
        .and_then(|s| s.parse::<u16>().ok())
        .filter(|_| line.starts_with("HTTP/1."))
        .ok_or_else(|| {
            format!(
                "not an HTTP answer: {:?}",
                line.chars().take(80).collect::<String>()
            )
        })
}

/// Delivers due callbacks until shutdown.
pub async fn run(store: Store, d: Delivery, mut shutdown: watch::Receiver<bool>) {
    loop {
        match deliver_due(&store, &d).await {
            Ok(n) if n > 0 => continue,
            Ok(_) => {}
            Err(e) => tracing::error!(error = %e, "delivering callbacks"),
        }
        tokio::select! {
            _ = tokio::time::sleep(d.poll) => {}
            _ = shutdown.changed() => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_and_secrets_are_checked_at_the_edge() {
        for ok in [
            "http://127.0.0.1:9000/hook",
            "https://example.org/x?y=1",
            "http://[::1]:8080/",
        ] {
            check_url(ok).unwrap();
        }
        for bad in [
            "ftp://x/",
            "example.org/hook",
            "http:///x",
            "https://user:pw@host/",
            "not a url",
        ] {
            let e = check_url(bad).unwrap_err();
            assert_eq!(e.code(), Code::InvalidCallback, "{bad}");
        }
        assert!(check_url(&format!("http://h/{}", "a".repeat(MAX_URL_BYTES))).is_err());
        assert_eq!(secret_or_new(None).unwrap().len(), 64);
        assert_ne!(secret_or_new(None).unwrap(), secret_or_new(None).unwrap());
        assert!(secret_or_new(Some("short".into())).is_err());
        assert!(secret_or_new(Some("has a space in it!".into())).is_err());
        assert_eq!(
            secret_or_new(Some("0123456789abcdef".into())).unwrap(),
            "0123456789abcdef"
        );
    }

    #[test]
    fn the_signature_is_hmac_sha256_of_time_dot_body() {
        // Against a value computed independently: Python's
        // hmac.new(b"key", b"1.{}", hashlib.sha256).hexdigest().
        assert_eq!(
            sign("key", 1, b"{}"),
            "t=1,v1=1ba6b8171186efc613e8bcc0cbdab2748f24984d7c5a84faa2637afa0e40d224"
        );
    }

    #[test]
    fn backoff_doubles_up_to_its_cap() {
        // The defaults: 1 s doubling, at most 5 min.
        let d = Delivery::new(&[]).unwrap();
        let waits: Vec<u64> = (1..=10).map(|a| d.backoff_after(a).as_secs()).collect();
        assert_eq!(waits, [1, 2, 4, 8, 16, 32, 64, 128, 256, 300]);
    }
}
