//! Files on disk: atomic persist (fsync + rename + directory fsync), single-file downloads with
//! Range and ETag (tower-http `ServeFile` does ranges; the ETag is the stored SHA-256), and
//! dataset archives streamed as tar through a bounded channel (never built in memory).

use std::io;
use std::path::{Path, PathBuf};

use axum::body::{Body, Bytes};
use axum::http::{HeaderMap, HeaderValue, Request, Response, StatusCode, header};
use tokio::io::{AsyncReadExt, AsyncSeekExt};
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
    /// A file on disk; `mtime` (unix s) goes into its header, so the archive's bytes are the
    /// same on every request and a download can resume.
    File {
        name: String,
        path: PathBuf,
        size: u64,
        mtime: u64,
    },
    /// Bytes made for the archive (`dataset.json`): dated like its newest file.
    Bytes { name: String, data: Vec<u8> },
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

/// A file's modification time in whole seconds (0 where the platform has none).
pub fn mtime_s(meta: &std::fs::Metadata) -> u64 {
    meta.modified()
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_secs())
}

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

/// The ETag of the archive of `members`: a hash of every header field and of each member's
/// identity (a file's path, size and mtime; made bytes themselves). The files behind an archive
/// never change in place (trajectories are immutable, exports are published by one rename), so
/// equal ETags mean equal bytes.
pub fn tar_etag(members: &[TarMember]) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for m in members {
        h.update(m.name().as_bytes());
        h.update([0]);
        h.update(m.size().to_le_bytes());
        match m {
            TarMember::File { path, mtime, .. } => {
                h.update(path.to_string_lossy().as_bytes());
                h.update(mtime.to_le_bytes());
            }
            TarMember::Bytes { data, .. } => h.update(Sha256::digest(data)),
        }
    }
    format!("\"tar-{}\"", hex::encode(&h.finalize()[..16]))
}

/// A byte range `[start, end)` of the archive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Window {
    start: u64,
    end: u64,
}

/// The one `bytes=` range of `Range` within `len`: `Ok(None)` for none (or one this server does
/// not serve: several ranges, other units — answered whole, as RFC 9110 allows), `Err(())` for
/// one that lies outside (416).
fn parse_range(v: &str, len: u64) -> Result<Option<Window>, ()> {
    let Some(spec) = v.trim().strip_prefix("bytes=") else {
        return Ok(None);
    };
    if spec.contains(',') {
        return Ok(None);
    }
    let Some((a, b)) = spec.trim().split_once('-') else {
        return Ok(None);
    };
    let (a, b) = (a.trim(), b.trim());
    let w = if a.is_empty() {
        let n: u64 = b.parse().map_err(|_| ())?;
        if n == 0 {
            return Err(());
        }
        Window {
            start: len.saturating_sub(n),
            end: len,
        }
    } else {
        let start: u64 = a.parse().map_err(|_| ())?;
        let end = if b.is_empty() {
            len
        } else {
            b.parse::<u64>().map_err(|_| ())?.saturating_add(1).min(len)
        };
        if start >= len || end <= start {
            return Err(());
        }
        Window { start, end }
    };
    Ok(Some(w))
}

/// The tar of `members` as a download named `<name>.tar`, with its exact length, a strong ETag
/// (`If-None-Match` → 304) and byte ranges (`Range` → 206 unless `If-Range` names another
/// version; outside the archive → 416), so an interrupted download resumes.
pub fn tar_response(members: Vec<TarMember>, name: &str, headers: &HeaderMap) -> Response<Body> {
    let len = tar_len(&members);
    let etag = tar_etag(&members);
    let mut builder = Response::builder()
        .header(header::CONTENT_TYPE, "application/x-tar")
        .header(header::ACCEPT_RANGES, "bytes")
        .header(header::ETAG, &etag);
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}.tar\"")) {
        builder = builder.header(header::CONTENT_DISPOSITION, v);
    }
    if if_none_match(headers, &etag) {
        return builder
            .status(StatusCode::NOT_MODIFIED)
            .body(Body::empty())
            .unwrap_or_default();
    }
    let same_version = headers
        .get(header::IF_RANGE)
        .is_none_or(|v| v.to_str().is_ok_and(|v| v.trim() == etag));
    let range = match headers.get(header::RANGE).and_then(|v| v.to_str().ok()) {
        Some(v) if same_version => parse_range(v, len),
        _ => Ok(None),
    };
    match range {
        Err(()) => builder
            .status(StatusCode::RANGE_NOT_SATISFIABLE)
            .header(header::CONTENT_RANGE, format!("bytes */{len}"))
            .body(Body::empty())
            .unwrap_or_default(),
        Ok(Some(w)) => builder
            .status(StatusCode::PARTIAL_CONTENT)
            .header(
                header::CONTENT_RANGE,
                format!("bytes {}-{}/{len}", w.start, w.end - 1),
            )
            .header(header::CONTENT_LENGTH, w.end - w.start)
            .body(tar_body(members, w))
            .unwrap_or_default(),
        Ok(None) => builder
            .header(header::CONTENT_LENGTH, len)
            .body(tar_body(members, Window { start: 0, end: len }))
            .unwrap_or_default(),
    }
}

/// Streams bytes `w` of the tar of `members`. A producer task reads the files in 256 KiB pieces
/// into a channel of depth 4, so memory stays bounded whatever the dataset's size; a range
/// seeks into the files it starts in instead of reading what it skips.
fn tar_body(members: Vec<TarMember>, w: Window) -> Body {
    let (tx, rx) = mpsc::channel::<io::Result<Bytes>>(4);
    tokio::spawn(async move {
        if let Err(e) = write_tar(&members, w, &tx).await {
            if e.kind() != io::ErrorKind::BrokenPipe {
                tracing::error!(error = %e, "archive stream failed");
            }
            let _ = tx.send(Err(e)).await;
        }
    });
    let stream = futures_util::stream::unfold(rx, |mut rx| async move {
        rx.recv().await.map(|item| (item, rx))
    });
    Body::from_stream(stream)
}

/// `[lo, hi)` ∩ `w`, as offsets from `lo` (empty when they do not meet).
fn overlap(lo: u64, hi: u64, w: Window) -> (u64, u64) {
    let (a, b) = (lo.max(w.start), hi.min(w.end));
    if a < b { (a - lo, b - lo) } else { (0, 0) }
}

async fn write_tar(
    members: &[TarMember],
    w: Window,
    tx: &mpsc::Sender<io::Result<Bytes>>,
) -> io::Result<()> {
    let send = |b: Bytes| async move {
        tx.send(Ok(b))
            .await
            .map_err(|_| io::Error::new(io::ErrorKind::BrokenPipe, "client went away"))
    };
    let newest = members
        .iter()
        .filter_map(|m| match m {
            TarMember::File { mtime, .. } => Some(*mtime),
            TarMember::Bytes { .. } => None,
        })
        .max()
        .unwrap_or(0);
    let zeros = |n: u64| Bytes::from(vec![0u8; n as usize]);
    let mut pos = 0u64;
    for m in members {
        if pos >= w.end {
            return Ok(());
        }
        let size = m.size();
        let mtime = match m {
            TarMember::File { mtime, .. } => *mtime,
            TarMember::Bytes { .. } => newest,
        };
        let (a, b) = overlap(pos, pos + BLOCK, w);
        if a < b {
            let h = tar_header(m.name(), size, mtime)?;
            send(Bytes::copy_from_slice(&h[a as usize..b as usize])).await?;
        }
        pos += BLOCK;
        let (a, b) = overlap(pos, pos + size, w);
        if a < b {
            match m {
                TarMember::File { path, .. } => {
                    let mut f = tokio::fs::File::open(path).await?;
                    f.seek(io::SeekFrom::Start(a)).await?;
                    let mut left = b - a;
                    while left > 0 {
                        let mut buf = vec![0u8; left.min(256 * 1024) as usize];
                        f.read_exact(&mut buf).await?;
                        left -= buf.len() as u64;
                        send(Bytes::from(buf)).await?;
                    }
                }
                TarMember::Bytes { data, .. } => {
                    send(Bytes::copy_from_slice(&data[a as usize..b as usize])).await?;
                }
            }
        }
        pos += size;
        let pad = (BLOCK - size % BLOCK) % BLOCK;
        let (a, b) = overlap(pos, pos + pad, w);
        if a < b {
            send(zeros(b - a)).await?;
        }
        pos += pad;
    }
    let (a, b) = overlap(pos, pos + 2 * BLOCK, w);
    if a < b {
        send(zeros(b - a)).await?;
    }
    Ok(())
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

    async fn body_of(r: Response<Body>) -> Vec<u8> {
        axum::body::to_bytes(r.into_body(), usize::MAX)
            .await
            .unwrap()
            .to_vec()
    }

    #[tokio::test]
    async fn an_archive_serves_any_range_of_the_same_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a.mcap");
        std::fs::write(&file, (0..1500u32).map(|i| i as u8).collect::<Vec<_>>()).unwrap();
        let members = vec![
            TarMember::Bytes {
                name: "d/dataset.json".into(),
                data: b"{\"x\": 1}".to_vec(),
            },
            TarMember::File {
                name: "d/a.mcap".into(),
                path: file,
                size: 1500,
                mtime: 1_700_000_000,
            },
        ];
        let none = HeaderMap::new();
        let full = tar_response(members.clone(), "d", &none);
        assert_eq!(full.status(), StatusCode::OK);
        let etag = full.headers()[header::ETAG].to_str().unwrap().to_owned();
        let whole = body_of(full).await;
        assert_eq!(whole.len() as u64, tar_len(&members));
        // The same bytes on every request (dates from the files, not the clock).
        assert_eq!(
            body_of(tar_response(members.clone(), "d", &none)).await,
            whole
        );
        let ranged = |range: &str, if_range: Option<&str>| {
            let mut h = HeaderMap::new();
            h.insert(header::RANGE, range.parse().unwrap());
            if let Some(v) = if_range {
                h.insert(header::IF_RANGE, v.parse().unwrap());
            }
            tar_response(members.clone(), "d", &h)
        };
        let len = whole.len();
        for (range, lo, hi) in [
            ("bytes=0-", 0, len),
            ("bytes=100-700", 100, 701),
            ("bytes=511-1600", 511, 1601),
            ("bytes=2000-", 2000, len),
            (&*format!("bytes={}-", len - 1), len - 1, len),
            ("bytes=-700", len - 700, len),
            ("bytes=900-99999", 900, len),
        ] {
            let r = ranged(range, Some(&etag));
            assert_eq!(r.status(), StatusCode::PARTIAL_CONTENT, "{range}");
            assert_eq!(
                r.headers()[header::CONTENT_RANGE],
                format!("bytes {lo}-{}/{len}", hi - 1),
                "{range}"
            );
            assert_eq!(body_of(r).await, whole[lo..hi], "{range}");
        }
        // Another version's If-Range gets the whole archive; outside it is a 416.
        assert_eq!(
            ranged("bytes=10-", Some("\"tar-other\"")).status(),
            StatusCode::OK
        );
        let r = ranged(&format!("bytes={len}-"), None);
        assert_eq!(r.status(), StatusCode::RANGE_NOT_SATISFIABLE);
        assert_eq!(r.headers()[header::CONTENT_RANGE], format!("bytes */{len}"));
        let mut h = HeaderMap::new();
        h.insert(header::IF_NONE_MATCH, etag.parse().unwrap());
        assert_eq!(
            tar_response(members.clone(), "d", &h).status(),
            StatusCode::NOT_MODIFIED
        );
        // A changed member changes the ETag.
        let mut other = members.clone();
        if let TarMember::File { mtime, .. } = &mut other[1] {
            *mtime += 1;
        }
        assert_ne!(tar_etag(&other), etag);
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
