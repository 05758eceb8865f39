//! Exclusive ownership of a campaign directory.
//!
//! Every command that writes a campaign directory (`campaign run`, a `--resume`, the target of
//! `campaign merge`) holds an exclusive lock on `DIR/.lock` for as long as it runs; every
//! command that reads one (`compare`, the shards of a `merge`, `rerun` from a directory) holds
//! a shared one. The lock is the operating system's advisory file lock (`flock`), so it dies
//! with its holder: a process killed with SIGKILL, or a node that rebooted, leaves a `.lock`
//! file that the next command simply takes over — no stale-lock heuristics, no PID guessing.
//! The file's content names the holder (PID, host, command, start time) for the error message
//! of a second writer, which is refused at once instead of waiting.

use crate::{io_err, CampaignError};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file of a campaign directory.
pub use flightbench_io::campaign_files::LOCK;

/// A held lock; released when dropped (or when the process ends, however it ends).
#[derive(Debug)]
pub struct DirLock {
    file: File,
    pub path: PathBuf,
    exclusive: bool,
    /// Remove the file on release: it was created by us or claimed by us.
    remove_on_drop: bool,
}

/// Who holds a lock, as its holder wrote it.
fn holder(file: &mut File) -> String {
    let mut s = String::new();
    let _ = file.rewind();
    let _ = file.read_to_string(&mut s);
    let s = s.trim();
    if s.is_empty() {
        "another flightbench process (it has not written its name yet)".into()
    } else {
        s.to_string()
    }
}

/// This process, for the lock file.
fn me() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "unknown host".into());
    let cmd: Vec<String> = std::env::args().collect();
    let since = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!(
        "pid {} on {host}, `{}`, since unix time {since}",
        std::process::id(),
        cmd.join(" ")
    )
}

#[cfg(unix)]
fn same_inode(file: &File, path: &Path) -> bool {
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => flightbench_io::clobber::same_file(&a, &b),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_inode(_: &File, path: &Path) -> bool {
    path.exists()
}

/// The outcome of a lock attempt as this module's error: held by another process (naming it),
/// or an I/O failure.
fn refused(
    attempt: Result<(), TryLockError>,
    dir: &Path,
    path: &Path,
    file: &mut File,
) -> Result<(), CampaignError> {
    match attempt {
        Ok(()) => Ok(()),
        Err(TryLockError::WouldBlock) => Err(CampaignError::Locked {
            dir: dir.display().to_string(),
            holder: holder(file),
        }),
        Err(TryLockError::Error(e)) => Err(crate::io_err_doing(path, "cannot lock", e)),
    }
}

impl DirLock {
    /// Take the exclusive lock of `dir` (which must exist) for writing it. Refused at once,
    /// naming the last recorded holder, while another process holds it. Nothing is written
    /// until [`DirLock::claim`]: a command that then fails its validation leaves the directory
    /// as it found it.
    pub fn exclusive(dir: &Path) -> Result<Self, CampaignError> {
        let path = dir.join(LOCK);
        loop {
            let existed = path.exists();
            let mut file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(|e| io_err(&path, e))?;
            let locked = file.try_lock();
            refused(locked, dir, &path, &mut file)?;
            // The previous holder may have removed the file between our open and our lock:
            // then we hold a lock on an unlinked file, and must lock the file at the path.
            if same_inode(&file, &path) {
                return Ok(Self {
                    file,
                    path,
                    exclusive: true,
                    remove_on_drop: !existed,
                });
            }
        }
    }

    /// Record this process as the holder (after the command's validation passed); the lock
    /// file is removed again when the lock is released normally.
    pub fn claim(&mut self) -> Result<(), CampaignError> {
        let path = self.path.clone();
        let file = &mut self.file;
        (|| {
            file.set_len(0)?;
            file.rewind()?;
            writeln!(file, "{}", me())?;
            file.sync_data()
        })()
        .map_err(|e| io_err(&path, e))?;
        self.remove_on_drop = true;
        Ok(())
    }

    /// Take a shared lock of `dir` for reading it: refused while a writer holds it. A
    /// directory without a lock file has no writer (a writer holds its lock file for its whole
    /// life) and is read without one.
    pub fn shared(dir: &Path) -> Result<Option<Self>, CampaignError> {
        let path = dir.join(LOCK);
        loop {
            let Ok(mut file) = File::open(&path) else {
                return Ok(None);
            };
            let locked = file.try_lock_shared();
            refused(locked, dir, &path, &mut file)?;
            if same_inode(&file, &path) {
                return Ok(Some(Self {
                    file,
                    path,
                    exclusive: false,
                    remove_on_drop: false,
                }));
            }
        }
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // Unlinked while still held, so no second process can lock this file after us while a
        // third creates a new one (both re-check the inode after locking).
        if self.exclusive && self.remove_on_drop {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_naming_the_first_and_a_released_lock_is_taken_over() {
        let dir = std::env::temp_dir().join(format!("flightbench-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut first = DirLock::exclusive(&dir).unwrap();
        first.claim().unwrap();
        let e = DirLock::exclusive(&dir).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        assert!(matches!(e, CampaignError::Locked { .. }));
        assert!(
            DirLock::shared(&dir).is_err(),
            "readers wait for the writer"
        );
        drop(first);
        assert!(
            !dir.join(LOCK).exists(),
            "released normally: no lock file left"
        );
        std::fs::write(dir.join(LOCK), "pid 1 of a killed process\n").unwrap();
        let readers = (
            DirLock::shared(&dir).unwrap(),
            DirLock::shared(&dir).unwrap(),
        );
        assert!(readers.0.is_some() && readers.1.is_some());
        assert!(
            DirLock::exclusive(&dir).is_err(),
            "a writer waits for readers"
        );
        drop(readers);
        // A stale lock file (its holder was killed) is taken over; unclaimed, it is left as
        // found.
        drop(DirLock::exclusive(&dir).unwrap());
        assert!(dir.join(LOCK).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
