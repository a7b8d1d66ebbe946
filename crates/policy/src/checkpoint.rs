//! Crash-safe file layout helpers. A model or checkpoint directory is filled under a temporary
//! name and renamed into place, so a killed job leaves either the old state or the new one, never
//! a half-written directory that `load`/`resume` would trust.

use std::fs;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::{Error, Result, io_err};

pub(crate) const LATEST: &str = "LATEST";

fn sibling(target: &Path, tag: &str) -> Result<PathBuf> {
    let name = target
        .file_name()
        .ok_or_else(|| Error::Invalid(format!("{} has no file name", target.display())))?;
    let mut s = std::ffi::OsString::from(".");
    s.push(name);
    s.push(format!(".{tag}-{}", std::process::id()));
    Ok(target.with_file_name(s))
}

fn sync_dir(dir: &Path) {
    // Best effort: directory fsync is what makes the rename durable on ext4/xfs, but some file
    // systems refuse it, and the data files themselves were already synced.
    if let Ok(f) = fs::File::open(dir) {
        let _ = f.sync_all();
    }
}

/// Creates `target` (replacing an existing one) from what `fill` writes into a fresh directory.
pub(crate) fn write_dir_atomically(
    target: &Path,
    fill: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&parent).map_err(io_err(&parent))?;
    let tmp = sibling(target, "tmp")?;
    if tmp.exists() {
        fs::remove_dir_all(&tmp).map_err(io_err(&tmp))?;
    }
    fs::create_dir_all(&tmp).map_err(io_err(&tmp))?;
    if let Err(e) = fill(&tmp) {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    for entry in fs::read_dir(&tmp).map_err(io_err(&tmp))? {
        let p = entry.map_err(io_err(&tmp))?.path();
        if p.is_file() {
            fs::File::open(&p)
                .and_then(|f| f.sync_all())
                .map_err(io_err(&p))?;
        }
    }
    sync_dir(&tmp);
    if target.exists() {
        // rename(2) cannot replace a non-empty directory: move the old one aside first. A crash
        // between the two renames leaves the old copy under `.name.old-pid`, not a broken target.
        let old = sibling(target, "old")?;
        if old.exists() {
            fs::remove_dir_all(&old).map_err(io_err(&old))?;
        }
        fs::rename(target, &old).map_err(io_err(target))?;
        fs::rename(&tmp, target).map_err(io_err(target))?;
        let _ = fs::remove_dir_all(&old);
    } else {
        fs::rename(&tmp, target).map_err(io_err(target))?;
    }
    sync_dir(&parent);
    Ok(())
}

/// Writes a small file via a temporary sibling and a rename.
pub(crate) fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = sibling(path, "tmp")?;
    fs::write(&tmp, bytes).map_err(io_err(&tmp))?;
    fs::File::open(&tmp)
        .and_then(|f| f.sync_all())
        .map_err(io_err(&tmp))?;
    fs::rename(&tmp, path).map_err(io_err(path))?;
    if let Some(parent) = path.parent() {
        sync_dir(parent);
    }
    Ok(())
}

pub(crate) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let s = serde_json::to_vec_pretty(value).map_err(|source| Error::Json {
        path: path.display().to_string(),
        source,
    })?;
    fs::write(path, s).map_err(io_err(path))
}

pub(crate) fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = fs::read(path).map_err(io_err(path))?;
    serde_json::from_slice(&bytes).map_err(|source| Error::Json {
        path: path.display().to_string(),
        source,
    })
}

/// The checkpoint directory `LATEST` in `root` points at, if any.
pub(crate) fn latest(root: &Path) -> Result<Option<PathBuf>> {
    let p = root.join(LATEST);
    match fs::read_to_string(&p) {
        Ok(name) => {
            let name = name.trim();
            if name.is_empty() || name.contains('/') || name.starts_with('.') {
                return Err(Error::Checkpoint {
                    path: p.display().to_string(),
                    reason: format!("bad entry `{name}`"),
                });
            }
            Ok(Some(root.join(name)))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::Io {
            path: p.display().to_string(),
            source: e,
        }),
    }
}

/// Publishes `name` (a finished directory inside `root`) as the latest checkpoint and removes
/// older `ckpt-*` directories.
pub(crate) fn publish(root: &Path, name: &str) -> Result<()> {
    write_file_atomically(&root.join(LATEST), name.as_bytes())?;
    if let Ok(entries) = fs::read_dir(root) {
        for e in entries.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n.starts_with("ckpt-") && n != name {
                let _ = fs::remove_dir_all(e.path());
            }
        }
    }
    Ok(())
}

/// A ChaCha stream position: seed, stream and word position restore it exactly.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct RngState {
    seed: Vec<u8>,
    stream: u64,
    word_pos: String,
}

impl RngState {
    pub(crate) fn of(rng: &ChaCha8Rng) -> Self {
        RngState {
            seed: rng.get_seed().to_vec(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    pub(crate) fn restore(&self) -> Result<ChaCha8Rng> {
        let bad = |r: &str| Error::Checkpoint {
            path: "rng state".into(),
            reason: r.into(),
        };
        let seed: [u8; 32] = self
            .seed
            .as_slice()
            .try_into()
            .map_err(|_| bad("rng seed is not 32 bytes"))?;
        let pos: u128 = self
            .word_pos
            .parse()
            .map_err(|_| bad("bad rng word position"))?;
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(pos);
        Ok(rng)
    }
}
