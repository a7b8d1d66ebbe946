//! The service's artifacts in an object store (issue 23): trajectories, seeds, checkpoints,
//! reports and exports under keys that are the paths the database records (relative to the data
//! directory, `jobs/12/attempt-1/trajectories/ab12.mcap`). A local folder by default, any store
//! the `object_store` crate speaks by URL:
//!
//! | URL | store |
//! |---|---|
//! | `PATH` or `file:///PATH` | a folder (created if missing) |
//! | `s3://BUCKET[/PREFIX]` | S3 or an S3-compatible server; credentials, region and endpoint from the usual `AWS_*` variables, or `?endpoint=http://HOST:PORT&region=R` in the URL (`allow_http` follows an `http://` endpoint) |
//! | `memory://` | in memory (tests) |
//!
//! Files are uploaded in parts of [`PART_BYTES`] (one request below that), so a large trajectory
//! or checkpoint is never held in memory whole, and an upload that fails or is dropped half-way
//! is aborted: no object appears under its key (the store's own multipart semantics; a folder
//! writes a temp file and renames it). Downloads land in a temp file renamed into place.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use bytes::Bytes;
use futures_util::{StreamExt, TryStreamExt};
use object_store::path::Path as Key;
use object_store::{ObjectStore, PutPayload, WriteMultipart};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// Upload part size: S3 needs ≥ 5 MiB per part but the last.
pub const PART_BYTES: usize = 8 << 20;

/// Parts uploaded at once per file.
const PARTS_IN_FLIGHT: usize = 4;

#[derive(Debug, thiserror::Error)]
pub enum BlobsError {
    #[error("object store URL `{url}`: {reason}")]
    Url { url: String, reason: String },
    #[error("`{0}` is not an artifact key (relative, no `..`, no empty or `.` segments)")]
    Key(String),
    #[error("no object `{0}` in the store")]
    NotFound(String),
    #[error("object store: {0}")]
    Store(#[from] object_store::Error),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

pub type Result<T, E = BlobsError> = std::result::Result<T, E>;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BlobsError + '_ {
    move |source| BlobsError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What the store says about one object.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Meta {
    pub key: String,
    pub size: u64,
    /// The store's entity tag (S3: the upload's ETag; a folder: size and modification time).
    pub e_tag: Option<String>,
    /// Unix milliseconds.
    pub modified_ms: i64,
}

impl Meta {
    fn of(m: object_store::ObjectMeta) -> Meta {
        Meta {
            key: m.location.to_string(),
            size: m.size,
            e_tag: m.e_tag,
            modified_ms: m.last_modified.timestamp_millis(),
        }
    }
}

/// What an upload stored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stored {
    /// Bytes sent.
    pub size: u64,
    /// The store's entity tag, when it gives one.
    pub e_tag: Option<String>,
}

/// Which kind of store a URL named.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Backing {
    /// A folder on this host: the server may serve its files directly.
    Folder(PathBuf),
    S3 {
        bucket: String,
        prefix: String,
    },
    Memory,
}

/// An object store holding artifacts under their keys.
#[derive(Debug, Clone)]
pub struct Blobs {
    store: Arc<dyn ObjectStore>,
    backing: Backing,
}

impl Blobs {
    /// Opens the store a URL names (see the module's table).
    pub fn open(url: &str) -> Result<Blobs> {
        let bad = |reason: &str| BlobsError::Url {
            url: url.to_string(),
            reason: reason.to_string(),
        };
        if url.starts_with("memory://") {
            return Ok(Blobs {
                store: Arc::new(object_store::memory::InMemory::new()),
                backing: Backing::Memory,
            });
        }
        if url.starts_with("s3://") {
            let parsed = url::Url::parse(url).map_err(|e| bad(&e.to_string()))?;
            let bucket = parsed
                .host_str()
                .ok_or_else(|| bad("no bucket"))?
                .to_string();
            let prefix = parsed.path().trim_matches('/').to_string();
            let mut b = object_store::aws::AmazonS3Builder::from_env().with_bucket_name(&bucket);
            for (k, v) in parsed.query_pairs() {
                b = match k.as_ref() {
                    "endpoint" => {
                        let http = v.starts_with("http://");
                        b.with_endpoint(v.as_ref()).with_allow_http(http)
                    }
                    "region" => b.with_region(v.as_ref()),
                    other => {
                        return Err(bad(&format!("unknown option `{other}` (endpoint, region)")));
                    }
                };
            }
            let s3 = b.build().map_err(|e| bad(&e.to_string()))?;
            let store: Arc<dyn ObjectStore> = if prefix.is_empty() {
                Arc::new(s3)
            } else {
                Arc::new(object_store::prefix::PrefixStore::new(s3, prefix.as_str()))
            };
            return Ok(Blobs {
                store,
                backing: Backing::S3 { bucket, prefix },
            });
        }
        let dir = match url.strip_prefix("file://") {
            Some(p) => PathBuf::from(p),
            None if url.contains("://") => {
                return Err(bad(
                    "use a folder, file:///PATH, s3://BUCKET[/PREFIX] or memory://",
                ));
            }
            None => PathBuf::from(url),
        };
        if dir.as_os_str().is_empty() {
            return Err(bad("an empty folder name"));
        }
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let dir = dir.canonicalize().map_err(io(&dir))?;
        let local = object_store::local::LocalFileSystem::new_with_prefix(&dir)?;
        Ok(Blobs {
            store: Arc::new(local),
            backing: Backing::Folder(dir),
        })
    }

    pub fn backing(&self) -> &Backing {
        &self.backing
    }

    /// The folder behind a local store: a file's path on this host.
    pub fn local_path(&self, key: &str) -> Option<PathBuf> {
        match &self.backing {
            Backing::Folder(dir) => Some(dir.join(key)),
            _ => None,
        }
    }

    /// Uploads `file` under `key`, in parts past [`PART_BYTES`]; on any error the upload is
    /// aborted and nothing is left under `key`. Returns the bytes sent and the store's tag (no
    /// second request: `upload_dir` calls this once per file).
    pub async fn put_file(&self, key: &str, file: &Path) -> Result<Stored> {
        let k = key_of(key)?;
        let mut f = tokio::fs::File::open(file).await.map_err(io(file))?;
        let len = f.metadata().await.map_err(io(file))?.len();
        if len <= PART_BYTES as u64 {
            let mut buf = Vec::with_capacity(len as usize);
            f.read_to_end(&mut buf).await.map_err(io(file))?;
            let size = buf.len() as u64;
            let put = self.store.put(&k, PutPayload::from(buf)).await?;
            return Ok(Stored {
                size,
                e_tag: put.e_tag,
            });
        }
        let upload = self.store.put_multipart(&k).await?;
        let mut w = WriteMultipart::new_with_chunk_size(upload, PART_BYTES);
        let mut buf = vec![0u8; PART_BYTES];
        let mut size = 0u64;
        let read: Result<()> = async {
            loop {
                let n = f.read(&mut buf).await.map_err(io(file))?;
                if n == 0 {
                    return Ok(());
                }
                w.wait_for_capacity(PARTS_IN_FLIGHT).await?;
                w.write(&buf[..n]);
                size += n as u64;
            }
        }
        .await;
        if let Err(e) = read {
            w.abort().await.ok();
            return Err(e);
        }
        let put = w.finish().await?;
        Ok(Stored {
            size,
            e_tag: put.e_tag,
        })
    }

    /// Stores `bytes` under `key` in one request.
    pub async fn put_bytes(&self, key: &str, bytes: impl Into<Bytes>) -> Result<()> {
        self.store
            .put(&key_of(key)?, PutPayload::from(bytes.into()))
            .await?;
        Ok(())
    }

    /// The object's metadata, `None` when there is none.
    pub async fn head(&self, key: &str) -> Result<Option<Meta>> {
        match self.store.head(&key_of(key)?).await {
            Ok(m) => Ok(Some(Meta::of(m))),
            Err(object_store::Error::NotFound { .. }) => Ok(None),
            Err(e) => Err(e.into()),
        }
    }

    /// The whole object.
    pub async fn get(&self, key: &str) -> Result<Bytes> {
        match self.store.get(&key_of(key)?).await {
            Ok(r) => Ok(r.bytes().await?),
            Err(object_store::Error::NotFound { .. }) => Err(BlobsError::NotFound(key.into())),
            Err(e) => Err(e.into()),
        }
    }

    /// Bytes `range` of the object.
    pub async fn get_range(&self, key: &str, range: Range<u64>) -> Result<Bytes> {
        match self.store.get_range(&key_of(key)?, range).await {
            Ok(b) => Ok(b),
            Err(object_store::Error::NotFound { .. }) => Err(BlobsError::NotFound(key.into())),
            Err(e) => Err(e.into()),
        }
    }

    /// Every object under `prefix` (a folder's keys: `exports/dataset-3-lerobot`), by key.
    pub async fn list(&self, prefix: &str) -> Result<Vec<Meta>> {
        let p = key_of(prefix)?;
        let mut out: Vec<Meta> = self
            .store
            .list(Some(&p))
            .map_ok(Meta::of)
            .try_collect()
            .await?;
        out.sort_by(|a, b| a.key.cmp(&b.key));
        Ok(out)
    }

    /// Removes the object; a missing one is not an error.
    pub async fn delete(&self, key: &str) -> Result<()> {
        match self.store.delete(&key_of(key)?).await {
            Ok(()) | Err(object_store::Error::NotFound { .. }) => Ok(()),
            Err(e) => Err(e.into()),
        }
    }

    /// Removes every object under `prefix`; returns how many.
    pub async fn delete_prefix(&self, prefix: &str) -> Result<usize> {
        let all = self.list(prefix).await?;
        for m in &all {
            self.delete(&m.key).await?;
        }
        Ok(all.len())
    }

    /// Downloads `key` to `file` (a temp file beside it, renamed into place), streaming.
    pub async fn download(&self, key: &str, file: &Path) -> Result<Meta> {
        let k = key_of(key)?;
        let got = match self.store.get(&k).await {
            Ok(r) => r,
            Err(object_store::Error::NotFound { .. }) => {
                return Err(BlobsError::NotFound(key.into()));
            }
            Err(e) => return Err(e.into()),
        };
        let meta = Meta::of(got.meta.clone());
        let dir = file.parent().unwrap_or(Path::new("."));
        tokio::fs::create_dir_all(dir).await.map_err(io(dir))?;
        let tmp = tempfile::Builder::new()
            .prefix(".download-")
            .tempfile_in(dir)
            .map_err(io(dir))?;
        let (std_file, tmp_path) = tmp.into_parts();
        let mut out = tokio::fs::File::from_std(std_file);
        let mut stream = got.into_stream();
        while let Some(chunk) = stream.next().await {
            out.write_all(&chunk?).await.map_err(io(file))?;
        }
        out.sync_all().await.map_err(io(file))?;
        drop(out);
        tmp_path.persist(file).map_err(|e| BlobsError::Io {
            path: file.to_path_buf(),
            source: e.error,
        })?;
        Ok(meta)
    }

    /// Uploads every file under `dir` to `prefix/<its path under dir>`, in path order; returns
    /// the keys. Hidden entries are uploaded too (`.sources/`, `.failed/`).
    pub async fn upload_dir(&self, dir: &Path, prefix: &str) -> Result<Vec<String>> {
        let mut keys = Vec::new();
        for rel in files_under(dir)? {
            let key = join_key(prefix, &rel);
            self.put_file(&key, &dir.join(&rel)).await?;
            keys.push(key);
        }
        Ok(keys)
    }

    /// Downloads every object under `prefix` into `dir` (its key less the prefix); returns how
    /// many.
    pub async fn download_prefix(&self, prefix: &str, dir: &Path) -> Result<usize> {
        let all = self.list(prefix).await?;
        let strip = format!("{}/", prefix.trim_end_matches('/'));
        for m in &all {
            let rel = m.key.strip_prefix(&strip).unwrap_or(&m.key);
            self.download(&m.key, &dir.join(rel)).await?;
        }
        Ok(all.len())
    }
}

/// `prefix/rel` with `/` separators.
fn join_key(prefix: &str, rel: &Path) -> String {
    let rel = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy())
        .collect::<Vec<_>>()
        .join("/");
    if prefix.is_empty() {
        rel
    } else {
        format!("{}/{rel}", prefix.trim_end_matches('/'))
    }
}

/// Every regular file under `dir`, relative, sorted.
fn files_under(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let here = dir.join(&rel);
        for e in std::fs::read_dir(&here).map_err(io(&here))? {
            let e = e.map_err(io(&here))?;
            let ty = e.file_type().map_err(io(&here))?;
            let r = rel.join(e.file_name());
            if ty.is_dir() {
                stack.push(r);
            } else if ty.is_file() {
                out.push(r);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// A key the database could hold: relative, `/`-separated, no `..`, `.` or empty segments.
fn key_of(key: &str) -> Result<Key> {
    let bad = || BlobsError::Key(key.to_string());
    if key.is_empty() {
        return Ok(Key::from(""));
    }
    if key.starts_with('/')
        || key
            .split('/')
            .any(|s| s.is_empty() || s == "." || s == ".." || s.contains('\\'))
    {
        return Err(bad());
    }
    Key::parse(key).map_err(|_| bad())
}
