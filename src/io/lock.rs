//! An exclusive lock on an output folder, so that two processes never write
//! the same folder at once (two `run`s with the same `--out`, two workers of
//! a scan on the same task), and a shared one for reading a folder (a
//! `resume` reading the rows beside its checkpoint): readers exclude
//! writers, not each other, so several continuations may start from one
//! checkpoint at once.
//!
//! The lock is an OS file lock (`flock` on Unix, through `std::fs::File`)
//! on `DIR/.cellagg.lock`, held as long as the [`FolderLock`] lives; the
//! operating system releases it when the process ends, however it ends, so a
//! killed run never leaves a stale lock behind. The file itself stays (it is
//! empty) and is not part of the outputs.

use std::fs::{File, OpenOptions, TryLockError};
use std::io;
use std::path::{Path, PathBuf};

/// Name of the lock file inside a locked folder.
pub const LOCK_FILE: &str = ".cellagg.lock";

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the lock.
    #[error(
        "{} is in use by another cellagg process (it holds {}); wait for it to finish \
         or choose another output folder",
        dir.display(),
        LOCK_FILE
    )]
    Busy {
        /// The folder.
        dir: PathBuf,
    },
    /// A writer holds the lock of a folder to be read.
    #[error(
        "{} is being written by another cellagg process (it holds {}); wait for it to \
         finish before reading it",
        dir.display(),
        LOCK_FILE
    )]
    Writing {
        /// The folder.
        dir: PathBuf,
    },
    /// The lock file could not be created or locked.
    #[error("cannot lock {}: {source}", path.display())]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The OS error.
        source: io::Error,
    },
}

/// A lock on a folder (exclusive or shared), released when dropped.
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
    dir: PathBuf,
}

impl FolderLock {
    /// Locks `dir` (which must exist) for writing, or fails at once with
    /// [`LockError::Busy`] when another process holds it (to write or to
    /// read).
    pub fn acquire(dir: &Path) -> Result<FolderLock, LockError> {
        Self::acquire_as(dir, false)
    }

    /// Locks `dir` (which must exist) for reading, shared with other
    /// readers, or fails at once with [`LockError::Writing`] while a writer
    /// holds it.
    pub fn acquire_shared(dir: &Path) -> Result<FolderLock, LockError> {
        Self::acquire_as(dir, true)
    }

    fn acquire_as(dir: &Path, shared: bool) -> Result<FolderLock, LockError> {
        let path = dir.join(LOCK_FILE);
        let io_error = |source| LockError::Io {
            path: path.clone(),
            source,
        };
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(io_error)?;
        let locked = if shared {
            file.try_lock_shared()
        } else {
            file.try_lock()
        };
        let dir = dir.to_path_buf();
        match locked {
            Ok(()) => Ok(FolderLock { _file: file, dir }),
            Err(TryLockError::WouldBlock) if shared => Err(LockError::Writing { dir }),
            Err(TryLockError::WouldBlock) => Err(LockError::Busy { dir }),
            Err(TryLockError::Error(e)) => Err(io_error(e)),
        }
    }

    /// The locked folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_until_the_first_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let first = FolderLock::acquire(dir.path()).unwrap();
        let e = FolderLock::acquire(dir.path()).unwrap_err();
        assert!(matches!(e, LockError::Busy { .. }), "{e}");
        assert!(e.to_string().contains("in use by another cellagg process"));
        drop(first);
        FolderLock::acquire(dir.path()).unwrap();
    }

    #[test]
    fn readers_share_a_folder_and_exclude_a_writer() {
        let dir = tempfile::tempdir().unwrap();
        let one = FolderLock::acquire_shared(dir.path()).unwrap();
        let two = FolderLock::acquire_shared(dir.path()).unwrap();
        let e = FolderLock::acquire(dir.path()).unwrap_err();
        assert!(matches!(e, LockError::Busy { .. }), "{e}");
        drop(one);
        assert!(FolderLock::acquire(dir.path()).is_err(), "one reader left");
        drop(two);
        let writer = FolderLock::acquire(dir.path()).unwrap();
        let e = FolderLock::acquire_shared(dir.path()).unwrap_err();
        assert!(matches!(e, LockError::Writing { .. }), "{e}");
        assert!(
            e.to_string()
                .contains("is being written by another cellagg process")
        );
        drop(writer);
        FolderLock::acquire_shared(dir.path()).unwrap();
    }
}
