//! The exclusive lock of a run directory: `run.lock`, holding the pid of the process that
//! writes the directory, locked with the operating system's advisory file lock for as long
//! as that process holds it.
//!
//! The OS drops the lock when the process ends in any way (even SIGKILL), so a lock file
//! left behind by a process that died is simply taken over by the next one; a process that
//! ends normally (or with an error, or a panic) also removes the file. A second process
//! finds the lock held and stops at once with a message naming the holder's pid.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// File name of the lock inside a run directory.
pub const LOCK: &str = "run.lock";

/// A held lock; released (and its file removed) on drop.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
    file: File,
}

impl RunLock {
    /// Take the lock of directory `dir`, or fail naming the pid that holds it.
    pub fn acquire(dir: &Path) -> Result<Self> {
        Self::take(&dir.join(LOCK), &dir.display().to_string(), None)
    }

    /// Take the lock file `path` that guards `what` (named in the error), or fail naming
    /// the pid that holds it.
    pub fn acquire_file(path: &Path, what: &str) -> Result<Self> {
        Self::take(path, what, None)
    }

    /// Take the lock file `path`, waiting for as long as another process holds it;
    /// `waiting` is told the holder's pid once, when this process starts to wait.
    pub fn wait_file(path: &Path, waiting: &mut dyn FnMut(&str)) -> Result<Self> {
        Self::take(path, &path.display().to_string(), Some(waiting))
    }

    fn take(path: &Path, what: &str, mut wait: Option<&mut dyn FnMut(&str)>) -> Result<Self> {
        let path = path.to_path_buf();
        let mut told = false;
        // A holder that is just finishing removes the file after we opened it: retry then
        // (a waiting process may see every other waiter come and go).
        let tries = if wait.is_some() { 100_000 } else { 16 };
        for _ in 0..tries {
            if std::fs::symlink_metadata(&path).is_ok_and(|m| !m.file_type().is_file()) {
                bail!(
                    "the lock file {} is not a regular file (a symbolic link?); qgail never \
                     writes through it: remove it and run again",
                    path.display()
                );
            }
            let mut opts = OpenOptions::new();
            opts.read(true).write(true).create(true).truncate(false);
            no_follow(&mut opts);
            let mut file = opts
                .open(&path)
                .with_context(|| format!("cannot open the lock file {}", path.display()))?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut text = String::new();
                    let _ = file.read_to_string(&mut text);
                    let pid = text.trim();
                    let pid = if pid.is_empty() { "unknown" } else { pid };
                    let Some(waiting) = wait.as_mut() else {
                        bail!(
                            "{what} is in use: another qgail process (pid {pid}) is writing it \
                             (lock {}); wait for it to end, or stop it",
                            path.display()
                        );
                    };
                    if !told {
                        waiting(pid);
                        told = true;
                    }
                    file.lock()
                        .with_context(|| format!("cannot lock {}", path.display()))?;
                }
                Err(std::fs::TryLockError::Error(e)) => {
                    return Err(e).with_context(|| format!("cannot lock {}", path.display()))
                }
            }
            if !names_this_file(&path, &file) {
                continue;
            }
            file.set_len(0)?;
            file.rewind()?;
            writeln!(file, "{}", std::process::id())?;
            file.flush()?;
            return Ok(Self { path, file });
        }
        bail!(
            "cannot take the lock {} (it keeps changing)",
            path.display()
        )
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Open without following a symbolic link at the last component (`O_NOFOLLOW`): a link
/// planted as `run.lock` makes the open fail instead of writing the pid into its target.
#[cfg(unix)]
fn no_follow(opts: &mut OpenOptions) {
    use std::os::unix::fs::OpenOptionsExt;
    opts.custom_flags(libc::O_NOFOLLOW);
}

#[cfg(not(unix))]
fn no_follow(_opts: &mut OpenOptions) {}

/// Whether `path` still names the open `file` (not a file removed or replaced meanwhile,
/// nor a link to it).
#[cfg(unix)]
fn names_this_file(path: &Path, file: &File) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::symlink_metadata(path), file.metadata()) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn names_this_file(path: &Path, _file: &File) -> bool {
    path.is_file()
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Remove the file while still holding the lock; closing the file then releases it.
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.unlock();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_holder_is_refused_until_the_first_drops() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let a = RunLock::acquire(dir.path())?;
        let text = std::fs::read_to_string(a.path())?;
        assert_eq!(text.trim(), std::process::id().to_string());
        let e = RunLock::acquire(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains(&format!(
                "another qgail process (pid {})",
                std::process::id()
            )),
            "{e}"
        );
        drop(a);
        assert!(!dir.path().join(LOCK).exists());
        // A lock file left by a process that died (no OS lock on it) is taken over.
        std::fs::write(dir.path().join(LOCK), "999999999\n")?;
        let b = RunLock::acquire(dir.path())?;
        assert_eq!(
            std::fs::read_to_string(b.path())?.trim(),
            std::process::id().to_string()
        );
        Ok(())
    }

    #[test]
    fn a_waiting_holder_is_told_the_pid_once_and_takes_the_lock_when_it_is_free() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("expert.npz.lock");
        let first = RunLock::acquire_file(&path, "the expert")?;
        let e = RunLock::acquire_file(&path, "the expert")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("the expert is in use"), "{e}");
        let waiter = {
            let path = path.clone();
            std::thread::spawn(move || {
                let mut told = Vec::new();
                let lock = RunLock::wait_file(&path, &mut |pid| told.push(pid.to_string()));
                (
                    lock.map(|l| std::fs::read_to_string(l.path()).unwrap()),
                    told,
                )
            })
        };
        std::thread::sleep(std::time::Duration::from_millis(300));
        assert!(!waiter.is_finished(), "it waits while the lock is held");
        drop(first);
        let (text, told) = waiter.join().unwrap();
        assert_eq!(text?.trim(), std::process::id().to_string());
        assert_eq!(told, [std::process::id().to_string()]);
        assert!(!path.exists(), "released and removed");
        Ok(())
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_as_the_lock_is_refused_and_its_target_left_alone() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, "precious\n")?;
        let run = dir.path().join("run");
        std::fs::create_dir(&run)?;
        std::os::unix::fs::symlink(&victim, run.join(LOCK))?;
        let e = RunLock::acquire(&run).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        assert_eq!(std::fs::read_to_string(&victim)?, "precious\n");
        assert!(std::fs::symlink_metadata(run.join(LOCK))?
            .file_type()
            .is_symlink());
        // A dangling link is refused too, and creates nothing.
        let gone = dir.path().join("gone.txt");
        let run2 = dir.path().join("run2");
        std::fs::create_dir(&run2)?;
        std::os::unix::fs::symlink(&gone, run2.join(LOCK))?;
        assert!(RunLock::acquire(&run2).is_err());
        assert!(!gone.exists());
        Ok(())
    }
}
