//! Output files, written the way Unix tools write them, by one helper ([`write`]) that every
//! writer of the library and the command line uses:
//!
//! - a regular file, or a path where nothing is yet, is replaced atomically: the bytes go to
//!   a temporary file in the same directory (created exclusively, never through a link),
//!   which is flushed to disk and renamed over the target. A reader, a run killed mid-write
//!   or a full disk never leaves half a file; on any failure the temporary file is removed
//!   and the target is as it was;
//! - a FIFO, a character or block device (`/dev/null`, a terminal), a socket, and a
//!   process's descriptor (`/dev/stdout`, `/dev/fd/N`, `/proc/…/fd/N`, whatever they point
//!   to) receive the bytes straight through, as `>` writes them (opened for appending, never
//!   replaced);
//! - a symbolic link is written through to its target, by the two rules above (a link to a
//!   regular file has that file replaced atomically; the link itself stays);
//! - a directory is refused.
//!
//! [`check`] tells, before any work, whether a path can take an output, so that a bad
//! `--out` never costs a computation.

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::Context as _;

use crate::failure::BadInput;

/// Symbolic links followed before giving up (the kernel's own limit).
const MAX_LINKS: usize = 40;

/// Where the bytes for a path go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Target {
    /// Replace this regular file (or create it) atomically: the path itself, or the final
    /// target of the links it names.
    File(PathBuf),
    /// Write straight through this special file or descriptor.
    Special(PathBuf),
}

/// A process's descriptors: `/dev/stdout` links here, and a link such as
/// `/proc/self/fd/1 → pipe:[…]` names no file that could be replaced.
fn is_descriptor(p: &Path) -> bool {
    p.starts_with("/proc") || p.starts_with("/dev/fd")
}

/// What writing `path` does (see the module docs); a directory is an `IsADirectory` error.
pub fn resolve(path: &Path) -> io::Result<Target> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        if is_descriptor(&p) {
            return Ok(Target::Special(path.to_path_buf()));
        }
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = std::fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if to.is_relative() => dir.join(to),
                    _ => to,
                };
            }
            Ok(m) if m.is_dir() => {
                return Err(io::Error::new(
                    io::ErrorKind::IsADirectory,
                    "is a directory",
                ))
            }
            Ok(m) if m.is_file() => return Ok(Target::File(p)),
            Ok(_) => return Ok(Target::Special(p)),
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Target::File(p)),
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::other(format!(
        "more than {MAX_LINKS} levels of symbolic links"
    )))
}

/// Write `bytes` to `path` (see the module docs). A regular file's missing parent
/// directories are created. The error is the operating system's (callers name the file).
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    match resolve(path)? {
        Target::Special(p) => write_through(&p, bytes),
        Target::File(p) => replace(&p, &mut |f| f.write_all(bytes)),
    }
}

/// [`write`] with the error naming the file: `cannot write PATH: …`.
pub fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

fn write_through(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = OpenOptions::new().append(true).open(path)?;
    f.write_all(bytes)?;
    f.flush()
}

/// The directory holding `path` (`.` for a bare file name).
fn parent(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A temporary name beside `path`, unique in this process and across processes.
fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    parent(path).join(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

/// Replace the regular file `path` atomically with what `fill` writes into a fresh
/// temporary file beside it; on any failure the temporary file is removed.
fn replace(path: &Path, fill: &mut dyn FnMut(&mut File) -> io::Result<()>) -> io::Result<()> {
    let dir = parent(path);
    std::fs::create_dir_all(&dir)?;
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        if let Ok(m) = std::fs::metadata(path) {
            // Keep the replaced file's permissions.
            let _ = f.set_permissions(m.permissions());
        }
        fill(&mut f)?;
        f.flush()?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)?;
        // Make the rename itself durable (best effort: not every file system can).
        if let Ok(d) = File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Check, before any work, that `path` (the value of flag `flag`) can take an output: it is
/// not a directory; a file (or a link to one) lies in an existing directory this process can
/// write into (a special file needs neither); and with `ext`, its name ends in `.ext`. Each
/// refusal is one line naming the flag and the path.
pub fn check(flag: &str, path: &Path, ext: Option<&str>) -> anyhow::Result<()> {
    let shown = path.display();
    if let Some(ext) = ext {
        let ok = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case(ext));
        if !ok {
            return Err(BadInput(format!(
                "{flag} {shown}: the output is a .{ext} file; give a file name ending in .{ext}"
            ))
            .into());
        }
    }
    let target = match resolve(path) {
        Ok(t) => t,
        Err(e) if e.kind() == io::ErrorKind::IsADirectory => {
            return Err(BadInput(format!(
                "{flag} {shown} is a directory; give a file name inside it"
            ))
            .into())
        }
        Err(e) => return Err(anyhow::Error::new(e).context(format!("{flag} {shown}"))),
    };
    let Target::File(file) = target else {
        return Ok(());
    };
    let dir = parent(&file);
    match std::fs::metadata(&dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => {
            return Err(BadInput(format!(
                "{flag} {shown}: {} is not a directory",
                dir.display()
            ))
            .into())
        }
        Err(_) => {
            return Err(BadInput(format!(
                "{flag} {shown}: the directory {} does not exist",
                dir.display()
            ))
            .into())
        }
    }
    check_writable_dir(&dir).with_context(|| format!("{flag} {shown}"))
}

/// Whether this process can create files in the existing directory `dir` (it creates and
/// removes an empty probe file there).
pub fn check_writable_dir(dir: &Path) -> anyhow::Result<()> {
    let probe = temp_path(&dir.join(".qgail-write-test"));
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .with_context(|| format!("cannot write into {}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_regular_file_is_replaced_and_a_failed_write_leaves_it_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.json");
        write(&p, b"one").unwrap();
        write(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        // A write that fails half-way (a full disk): the old contents stay, and no
        // temporary file is left.
        let full = replace(&p, &mut |f| {
            f.write_all(b"tr")?;
            Err(io::Error::new(
                io::ErrorKind::StorageFull,
                "No space left on device",
            ))
        })
        .unwrap_err();
        assert_eq!(full.kind(), io::ErrorKind::StorageFull);
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(names(dir.path()), ["out.json"]);
        // A new file that fails is not created at all.
        let q = dir.path().join("new.png");
        assert!(replace(&q, &mut |_| Err(io::Error::other("boom"))).is_err());
        assert_eq!(names(dir.path()), ["out.json"]);
    }

    #[cfg(unix)]
    #[test]
    fn links_are_written_through_and_directories_refused() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("target.txt");
        std::fs::write(&target, "old").unwrap();
        let link = dir.path().join("link.txt");
        std::os::unix::fs::symlink("target.txt", &link).unwrap();
        write(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        // A dangling link creates its target.
        let dangling = dir.path().join("dangling");
        std::os::unix::fs::symlink(dir.path().join("made.txt"), &dangling).unwrap();
        write(&dangling, b"x").unwrap();
        assert_eq!(std::fs::read(dir.path().join("made.txt")).unwrap(), b"x");
        let e = write(dir.path(), b"x").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::IsADirectory);
        assert_eq!(
            resolve(Path::new("/dev/stdout")).unwrap(),
            Target::Special("/dev/stdout".into())
        );
        assert_eq!(
            resolve(Path::new("/dev/null")).unwrap(),
            Target::Special("/dev/null".into())
        );
        write(Path::new("/dev/null"), b"gone").unwrap();
        #[cfg(target_os = "linux")]
        {
            let e = write(Path::new("/dev/full"), b"x").unwrap_err();
            assert_eq!(e.kind(), io::ErrorKind::StorageFull);
        }
    }

    #[test]
    fn outputs_are_checked_before_the_work() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let e = check("--out", d, None).unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        let e = check("--out", &d.join("x.jpg"), Some("png"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("--out ") && e.contains("ending in .png"),
            "{e}"
        );
        let e = check("--out", &d.join("no/x.png"), Some("png"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not exist"), "{e}");
        check("--out", &d.join("x.PNG"), Some("png")).unwrap();
        check("--out", Path::new("/dev/null"), None).unwrap();
        assert!(names(d).is_empty(), "{:?}", names(d));
    }
}
