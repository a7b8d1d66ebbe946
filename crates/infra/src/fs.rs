//! Durable, atomic replacement of a file: a temp file in the same directory, written, fsynced,
//! renamed over the target, then the directory fsynced, so a crash leaves the old file or the new
//! one, never a torn one, and a rename that returned survives a power cut.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Component, Path, PathBuf};

use serde::Serialize;

/// An I/O error with the operation and the path it was about.
fn context(op: &str, path: &Path, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("{op} {}: {e}", path.display()))
}

/// `rel` joined onto `root` when it is a plain relative path (only normal components: no
/// `..`, no root, no `.`), so a path read from a record cannot leave `root`; `None` otherwise.
pub fn under(root: &Path, rel: &str) -> Option<PathBuf> {
    let p = Path::new(rel);
    p.components()
        .all(|c| matches!(c, Component::Normal(_)))
        .then(|| root.join(p))
}

/// fsync a directory, so the renames and creations inside it are durable.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| context("fsync directory", dir, e))
}

/// Replaces `path` with `bytes` atomically and durably; creates the parent directory if needed.
/// The temp file is `.<name>.*.tmp` beside the target and is removed if anything fails.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| context("create directory", dir, e))?;
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("file");
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| context("create temp file in", dir, e))?;
    tmp.write_all(bytes)
        .map_err(|e| context("write", tmp.path(), e))?;
    tmp.as_file()
        .sync_all()
        .map_err(|e| context("fsync", tmp.path(), e))?;
    tmp.persist(path)
        .map_err(|e| context("rename temp file to", path, e.error))?;
    sync_dir(dir)
}

/// [`write_atomic`] of `value` as pretty JSON with a final newline.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> io::Result<()> {
    let mut buf = serde_json::to_vec_pretty(value)
        .map_err(|e| context("encode JSON for", path, io::Error::other(e)))?;
    buf.push(b'\n');
    write_atomic(path, &buf)
}

/// [`write_atomic`] of `rows` as JSON lines (one compact object per line).
pub fn write_jsonl<T: Serialize>(path: &Path, rows: &[T]) -> io::Result<()> {
    let mut buf = Vec::new();
    for r in rows {
        serde_json::to_writer(&mut buf, r)
            .map_err(|e| context("encode JSON for", path, io::Error::other(e)))?;
        buf.push(b'\n');
    }
    write_atomic(path, &buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_plain_relative_paths_stay_under_the_root() {
        let root = Path::new("/data");
        assert_eq!(
            under(root, "jobs/1/a.mcap"),
            Some(PathBuf::from("/data/jobs/1/a.mcap"))
        );
        for bad in ["../etc/passwd", "/etc/passwd", "jobs/../../x", "./a"] {
            assert_eq!(under(root, bad), None, "{bad}");
        }
    }

    #[test]
    fn replaces_whole_files_and_leaves_no_temp_behind() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/a.json");
        write_json(&p, &serde_json::json!({"a": 1})).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "{\n  \"a\": 1\n}\n");
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        write_jsonl(&dir.path().join("r.jsonl"), &[1, 2]).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.path().join("r.jsonl")).unwrap(),
            "1\n2\n"
        );
        let names: Vec<_> = std::fs::read_dir(dir.path().join("sub"))
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, ["a.json"]);
    }

    #[test]
    fn a_missing_directory_that_cannot_be_made_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("plain");
        std::fs::write(&file, b"x").unwrap();
        let e = write_atomic(&file.join("below"), b"y").unwrap_err();
        assert!(e.to_string().contains("plain"), "{e}");
    }
}
