//! Reading an uploaded tar (a LeRobot dataset folder, as `/datasets/{id}/archive?format=lerobot`
//! serves it, or what `tar cf` and Python's `tarfile` write): POSIX ustar with its name prefix,
//! pax `path`/`size` records and GNU long names. Only directories and regular files are
//! written; a member naming an absolute path, `..`, a link or a device is refused, so an upload
//! cannot write outside its folder.

use std::io::{self, Read, Write};
use std::path::{Component, Path, PathBuf};

const BLOCK: usize = 512;

/// Why an upload is not a tar this reader takes.
#[derive(Debug, thiserror::Error)]
pub enum UntarError {
    #[error("{0}")]
    Refused(String),
    #[error(transparent)]
    Io(#[from] io::Error),
}

fn refused(msg: impl Into<String>) -> UntarError {
    UntarError::Refused(msg.into())
}

/// Whether `head` (the upload's first 512 bytes) is a ustar header.
pub fn is_tar(head: &[u8]) -> bool {
    head.len() >= 263 && &head[257..262] == b"ustar"
}

fn octal(field: &[u8]) -> Result<u64, UntarError> {
    let s: String = field
        .iter()
        .take_while(|&&b| b != 0)
        .map(|&b| b as char)
        .collect();
    let s = s.trim();
    if s.is_empty() {
        return Ok(0);
    }
    u64::from_str_radix(s, 8).map_err(|_| refused(format!("a tar header field {s:?} is not octal")))
}

fn text(field: &[u8]) -> String {
    let end = field.iter().position(|&b| b == 0).unwrap_or(field.len());
    String::from_utf8_lossy(&field[..end]).into_owned()
}

/// `name` as a path inside the destination, or why not.
fn safe(name: &str) -> Result<PathBuf, UntarError> {
    let p = Path::new(name);
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::Normal(s) => out.push(s),
            Component::CurDir => {}
            _ => {
                return Err(refused(format!(
                    "tar member {name:?} points outside its folder"
                )));
            }
        }
    }
    Ok(out)
}

/// Pax extended header records `"<len> key=value\n"`: the `path` and `size` ones.
fn pax(data: &[u8]) -> (Option<String>, Option<u64>) {
    let (mut path, mut size) = (None, None);
    let mut rest = data;
    while let Some(sp) = rest.iter().position(|&b| b == b' ') {
        let Ok(len) = std::str::from_utf8(&rest[..sp])
            .unwrap_or("")
            .parse::<usize>()
        else {
            break;
        };
        if len <= sp || len > rest.len() {
            break;
        }
        let rec = String::from_utf8_lossy(&rest[sp + 1..len]);
        let rec = rec.trim_end_matches('\n');
        if let Some((k, v)) = rec.split_once('=') {
            match k {
                "path" => path = Some(v.to_string()),
                "size" => size = v.parse().ok(),
                _ => {}
            }
        }
        rest = &rest[len..];
    }
    (path, size)
}

/// Extracts `input` into `dest` (created). Returns the bytes of file data written; more than
/// `cap` in all is refused.
pub fn extract(input: &Path, dest: &Path, cap: u64) -> Result<u64, UntarError> {
    let mut r = io::BufReader::new(std::fs::File::open(input)?);
    std::fs::create_dir_all(dest)?;
    let mut total = 0u64;
    let (mut next_name, mut next_size): (Option<String>, Option<u64>) = (None, None);
    let mut h = [0u8; BLOCK];
    let mut files = 0usize;
    loop {
        if let Err(e) = r.read_exact(&mut h) {
            if e.kind() == io::ErrorKind::UnexpectedEof {
                return Err(refused("the tar ends inside a header"));
            }
            return Err(e.into());
        }
        if h.iter().all(|&b| b == 0) {
            break; // the end-of-archive blocks
        }
        let stored: u32 = h[148..156]
            .iter()
            .filter(|b| b.is_ascii_digit())
            .fold(0, |a, &b| a * 8 + u32::from(b - b'0'));
        let mut sum: u32 = h.iter().map(|&b| u32::from(b)).sum();
        sum = sum - h[148..156].iter().map(|&b| u32::from(b)).sum::<u32>() + 8 * u32::from(b' ');
        if sum != stored {
            return Err(refused(
                "a tar header's checksum does not match: not a tar, or damaged",
            ));
        }
        let size = next_size.take().map_or_else(|| octal(&h[124..136]), Ok)?;
        let name = match next_name.take() {
            Some(n) => n,
            None => {
                let prefix = text(&h[345..500]);
                let base = text(&h[..100]);
                if prefix.is_empty() {
                    base
                } else {
                    format!("{prefix}/{base}")
                }
            }
        };
        let padded = size.div_ceil(BLOCK as u64) * BLOCK as u64;
        let read_data = |r: &mut io::BufReader<std::fs::File>| -> Result<Vec<u8>, UntarError> {
            if size > 1 << 20 {
                return Err(refused("a tar extended header larger than 1 MiB"));
            }
            let mut buf = vec![0u8; padded as usize];
            r.read_exact(&mut buf)
                .map_err(|_| refused("the tar ends inside a member"))?;
            buf.truncate(size as usize);
            Ok(buf)
        };
        match h[156] {
            b'x' => {
                let (p, s) = pax(&read_data(&mut r)?);
                next_name = p;
                next_size = s;
            }
            b'g' => {
                read_data(&mut r)?;
            }
            b'L' => {
                let data = read_data(&mut r)?;
                next_name = Some(text(&data));
            }
            b'5' => {
                std::fs::create_dir_all(dest.join(safe(&name)?))?;
            }
            b'0' | 0 => {
                let rel = safe(&name)?;
                if rel.as_os_str().is_empty() {
                    return Err(refused("a tar member without a name"));
                }
                total += size;
                files += 1;
                if total > cap || files > 100_000 {
                    return Err(refused(format!(
                        "the tar unpacks to more than the server's cap of {cap} bytes"
                    )));
                }
                let path = dest.join(&rel);
                if let Some(parent) = path.parent() {
                    std::fs::create_dir_all(parent)?;
                }
                let mut out = std::fs::File::create(&path)?;
                let mut left = size;
                let mut buf = [0u8; 64 * 1024];
                while left > 0 {
                    let n = (left as usize).min(buf.len());
                    r.read_exact(&mut buf[..n])
                        .map_err(|_| refused(format!("the tar ends inside {name:?}")))?;
                    out.write_all(&buf[..n])?;
                    left -= n as u64;
                }
                out.sync_all()?;
                let pad = (padded - size) as usize;
                r.read_exact(&mut buf[..pad])
                    .map_err(|_| refused("the tar ends inside a member's padding"))?;
            }
            t => {
                return Err(refused(format!(
                    "tar member {name:?} is not a file or folder (type {:?}): links and devices are not accepted",
                    t as char
                )));
            }
        }
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ustar header as `crate::files` writes them, for a member of `kind`.
    fn header(name: &str, size: u64, kind: u8) -> Vec<u8> {
        let mut h = vec![0u8; BLOCK];
        h[..name.len()].copy_from_slice(name.as_bytes());
        let oct = |h: &mut [u8], v: u64, w: usize| {
            h[..w].copy_from_slice(format!("{v:0x$o}\0", x = w - 1).as_bytes());
        };
        oct(&mut h[100..108], 0o644, 8);
        oct(&mut h[124..136], size, 12);
        h[148..156].fill(b' ');
        h[156] = kind;
        h[257..263].copy_from_slice(b"ustar\0");
        let sum: u32 = h.iter().map(|&b| u32::from(b)).sum();
        h[148..156].copy_from_slice(format!("{sum:06o}\0 ").as_bytes());
        h
    }

    fn tar(members: &[(&str, &[u8], u8)]) -> Vec<u8> {
        let mut out = Vec::new();
        for (name, data, kind) in members {
            out.extend(header(name, data.len() as u64, *kind));
            out.extend_from_slice(data);
            out.resize(out.len().div_ceil(BLOCK) * BLOCK, 0);
        }
        out.extend([0u8; 2 * BLOCK]);
        out
    }

    fn run(bytes: &[u8], cap: u64) -> (tempfile::TempDir, Result<u64, UntarError>) {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.tar");
        std::fs::write(&input, bytes).unwrap();
        let r = extract(&input, &dir.path().join("out"), cap);
        (dir, r)
    }

    #[test]
    fn files_folders_and_pax_names_extract() {
        let long = format!("ds/{}/x.json", "d".repeat(120));
        // A pax record's length counts its own digits.
        let body = format!(" path={long}\n");
        let mut n = body.len() + 1;
        while n.to_string().len() + body.len() != n {
            n += 1;
        }
        let pax_rec = format!("{n}{body}");
        assert_eq!(pax_rec.len(), n);
        let bytes = tar(&[
            ("ds", b"", b'5'),
            ("ds/meta/info.json", b"{}", b'0'),
            ("pax", pax_rec.as_bytes(), b'x'),
            ("ignored-name", b"[1]", b'0'),
        ]);
        assert!(is_tar(&bytes[..BLOCK]));
        let (dir, r) = run(&bytes, 1 << 20);
        assert_eq!(r.unwrap(), 5);
        let out = dir.path().join("out");
        assert_eq!(std::fs::read(out.join("ds/meta/info.json")).unwrap(), b"{}");
        assert_eq!(std::fs::read(out.join(&long)).unwrap(), b"[1]");
    }

    #[test]
    fn escapes_links_truncation_and_the_cap_are_refused() {
        let refused_with = |bytes: Vec<u8>, cap: u64, word: &str| {
            let (_d, r) = run(&bytes, cap);
            match r {
                Err(UntarError::Refused(m)) => assert!(m.contains(word), "{m}"),
                other => panic!("{other:?}"),
            }
        };
        refused_with(tar(&[("../evil", b"x", b'0')]), 1 << 20, "outside");
        refused_with(tar(&[("/etc/evil", b"x", b'0')]), 1 << 20, "outside");
        refused_with(tar(&[("link", b"", b'2')]), 1 << 20, "links");
        refused_with(tar(&[("big", &[7u8; 100], b'0')]), 10, "cap");
        let mut cut = tar(&[("f", &[1u8; 600], b'0')]);
        cut.truncate(BLOCK + 100);
        refused_with(cut, 1 << 20, "ends inside");
        let mut bad = tar(&[("f", b"x", b'0')]);
        bad[0] ^= 1;
        refused_with(bad, 1 << 20, "checksum");
    }
}
