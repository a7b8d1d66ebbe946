//! Files on disk: atomic persist (fsync + rename + directory fsync), single-file downloads with
//! Range and ETag (tower-http `ServeFile` does ranges; the ETag is the stored SHA-256), and
//! dataset archives streamed as tar through a bounded channel (never built in memory).

use std::io;
use std::path::{Path, PathBuf};

use axum::body::{Body, Bytes};
use axum::http::{HeaderMap, HeaderValue, Request, Response, StatusCode, header};
use tokio::io::AsyncReadExt;
use tokio::sync::mpsc;
use tower::ServiceExt;
use tower_http::services::ServeFile;

use crate::error::{ApiError, ApiResult};

/// Moves a fully written and synced temp file to `dest` and syncs the directory.
pub async fn persist(tmp: tempfile::NamedTempFile, dest: &Path) -> ApiResult<()> {
    let dest = dest.to_owned();
    tokio::task::spawn_blocking(move || -> io::Result<()> {
        let dir = dest.parent().unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir)?;
        tmp.persist(&dest).map_err(|e| e.error)?;
        std::fs::File::open(dir)?.sync_all()
    })
    .await
    .map_err(|e| ApiError::internal("persisting a file", e))?
    .map_err(|e| ApiError::io("persisting a file", e))
}

/// Whether `If-None-Match` names `etag` (quoted) or `*`: the client already has it.
pub fn if_none_match(headers: &HeaderMap, etag: &str) -> bool {
    headers
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|inm| inm.split(',').any(|t| t.trim() == etag || t.trim() == "*"))
}

/// Serves `path` with its SHA-256 as the strong ETag: `If-None-Match` → 304, `Range` → 206
/// (unless `If-Range` names another version), `Content-Disposition: attachment`.
pub async fn serve(
    path: PathBuf,
    sha256: &str,
    filename: &str,
    headers: &HeaderMap,
) -> ApiResult<Response<Body>> {
    let etag = format!("\"{sha256}\"");
    let etag_value =
        HeaderValue::from_str(&etag).map_err(|e| ApiError::internal("building the ETag", e))?;
    if if_none_match(headers, &etag) {
        return Response::builder()
            .status(StatusCode::NOT_MODIFIED)
            .header(header::ETAG, etag_value)
            .body(Body::empty())
            .map_err(|e| ApiError::internal("building a response", e));
    }
    if !tokio::fs::try_exists(&path).await.unwrap_or(false) {
        return Err(ApiError::Internal(format!(
            "stored file {} is missing",
            path.display()
        )));
    }
    let mut req = Request::builder().uri("/");
    let range_ok = headers
        .get(header::IF_RANGE)
        .and_then(|v| v.to_str().ok())
        .is_none_or(|v| v.trim() == etag);
    if range_ok && let Some(r) = headers.get(header::RANGE) {
        req = req.header(header::RANGE, r);
    }
    let req = req
        .body(Body::empty())
        .map_err(|e| ApiError::internal("building a request", e))?;
    let resp = match ServeFile::new(&path).oneshot(req).await {
        Ok(r) => r,
        Err(e) => match e {},
    };
    let mut resp = resp.map(Body::new);
    let h = resp.headers_mut();
    h.insert(header::ETAG, etag_value);
    h.insert(header::ACCEPT_RANGES, HeaderValue::from_static("bytes"));
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(mime_of(&path)),
    );
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{filename}\"")) {
        h.insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(resp)
}

fn mime_of(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()) {
        Some("json") => "application/json",
        Some("html") => "text/html; charset=utf-8",
        _ => "application/octet-stream",
    }
}

/// Serves a report file inline (no attachment) with its content type.
pub async fn serve_inline(path: PathBuf) -> ApiResult<Response<Body>> {
    let bytes = tokio::fs::read(&path)
        .await
        .map_err(|e| ApiError::internal("reading a report", e))?;
    Response::builder()
        .header(header::CONTENT_TYPE, mime_of(&path))
        .body(Body::from(bytes))
        .map_err(|e| ApiError::internal("building a response", e))
}

/// One member of a tar archive.
#[derive(Debug, Clone)]
pub enum TarMember {
    File {
        name: String,
        path: PathBuf,
        size: u64,
    },
    Bytes {
        name: String,
        data: Vec<u8>,
    },
}

impl TarMember {
    pub fn name(&self) -> &str {
        match self {
            TarMember::File { name, .. } | TarMember::Bytes { name, .. } => name,
        }
    }

    fn size(&self) -> u64 {
        match self {
            TarMember::File { size, .. } => *size,
            TarMember::Bytes { data, .. } => data.len() as u64,
        }
    }
}

const BLOCK: u64 = 512;

/// Exact byte length of the archive of `members`.
pub fn tar_len(members: &[TarMember]) -> u64 {
    members
        .iter()
        .map(|m| BLOCK + m.size().div_ceil(BLOCK) * BLOCK)
        .sum::<u64>()
        + 2 * BLOCK
}

/// A POSIX ustar header for a regular file (names up to 100 bytes).
fn tar_header(name: &str, size: u64, mtime: u64) -> io::Result<[u8; 512]> {
    let mut h = [0u8; 512];
    let n = name.as_bytes();
    if n.len() > 100 {
        return Err(io::Error::other(format!(
            "tar member name too long: {name}"
        )));
    }
    let octal = |h: &mut [u8], v: u64, width: usize| {
        let s = format!("{v:0w$o}\0", w = width - 1);
        h[..width].copy_from_slice(s.as_bytes());
    };
    h[..n.len()].copy_from_slice(n);
    octal(&mut h[100..108], 0o644, 8);
    octal(&mut h[108..116], 0, 8);
    octal(&mut h[116..124], 0, 8);
    octal(&mut h[124..136], size, 12);
    octal(&mut h[136..148], mtime, 12);
    h[148..156].fill(b' ');
    h[156] = b'0';
    h[257..263].copy_from_slice(b"ustar\0");
    h[263..265].copy_from_slice(b"00");
    let sum: u32 = h.iter().map(|&b| u32::from(b)).sum();
    let s = format!("{sum:06o}\0 ");
    h[148..156].copy_from_slice(s.as_bytes());
    Ok(h)
}

/// The tar of `members` as a download named `<name>.tar`, with its exact length.
pub fn tar_response(members: Vec<TarMember>, name: &str) -> Response<Body> {
    let len = tar_len(&members);
    let mut resp = Response::new(tar_body(members));
    let h = resp.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/x-tar"),
    );
    h.insert(header::CONTENT_LENGTH, HeaderValue::from(len));
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}.tar\"")) {
        h.insert(header::CONTENT_DISPOSITION, v);
    }
    resp
}

/// Streams the tar of `members` as a response body. A producer task reads the files in 256 KiB
/// pieces into a channel of depth 4, so memory stays bounded whatever the dataset's size.
pub fn tar_body(members: Vec<TarMember>) -> Body {
    let (tx, rx) = mpsc::channel::<io::Result<Bytes>>(4);
    tokio::spawn(async move {
        if let Err(e) = write_tar(&members, &tx).await {
            tracing::error!(error = %e, "archive stream failed");
            let _ = tx.send(Err(e)).await;
        }
    });
    let stream = futures_util::stream::unfold(rx, |mut rx| async move {
        rx.recv().await.map(|item| (item, rx))
    });
    Body::from_stream(stream)
}

async fn write_tar(members: &[TarMember], tx: &mpsc::Sender<io::Result<Bytes>>) -> io::Result<()> {
    let send = |b: Bytes| async move {
        tx.send(Ok(b))
            .await
            .map_err(|_| io::Error::new(io::ErrorKind::BrokenPipe, "client went away"))
    };
    let mtime = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    for m in members {
        let size = m.size();
        match m {
            TarMember::File { name, path, .. } => {
                send(Bytes::copy_from_slice(&tar_header(name, size, mtime)?)).await?;
                let mut f = tokio::fs::File::open(path).await?;
                let mut left = size;
                while left > 0 {
                    let mut buf = vec![0u8; left.min(256 * 1024) as usize];
                    f.read_exact(&mut buf).await?;
                    left -= buf.len() as u64;
                    send(Bytes::from(buf)).await?;
                }
            }
            TarMember::Bytes { name, data } => {
                send(Bytes::copy_from_slice(&tar_header(name, size, mtime)?)).await?;
                send(Bytes::copy_from_slice(data)).await?;
            }
        }
        let pad = (BLOCK - size % BLOCK) % BLOCK;
        if pad > 0 {
            send(Bytes::from(vec![0u8; pad as usize])).await?;
        }
    }
    send(Bytes::from(vec![0u8; 2 * BLOCK as usize])).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_checksum_and_fields() {
        let h = tar_header("a/b.mcap", 1234, 0).unwrap();
        assert_eq!(&h[..8], b"a/b.mcap");
        assert_eq!(&h[124..136], b"00000002322\0");
        let stored = u32::from_str_radix(std::str::from_utf8(&h[148..154]).unwrap(), 8).unwrap();
        let mut blank = h;
        blank[148..156].fill(b' ');
        assert_eq!(stored, blank.iter().map(|&b| u32::from(b)).sum::<u32>());
    }

    #[test]
    fn length_counts_padding_and_trailer() {
        let m = vec![TarMember::Bytes {
            name: "x".into(),
            data: vec![1; 513],
        }];
        assert_eq!(tar_len(&m), 512 + 1024 + 1024);
    }
}
