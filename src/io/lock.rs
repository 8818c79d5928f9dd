//! One output folder, one writer: an advisory lock on `DIR/.velum.lock`.
//!
//! A command that writes into `DIR` first takes an exclusive advisory lock
//! (`flock(2)` through std's `File::try_lock`) on the file `DIR/.velum.lock`
//! and writes its pid into it. The lock belongs to the open file, so the
//! kernel releases it when the process ends in any way (exit, panic,
//! SIGKILL): a dead holder never leaves a stale lock. A second process on the
//! same folder does not wait: it stops at once with
//! [`VelumError::Busy`] naming the folder and the holder's pid (exit 1).
//!
//! The lock file stays in a folder that holds output (removing it on exit
//! would let a third process lock a fresh file while a second still holds the
//! unlinked one); a folder the command created and left without any output is
//! removed with it. `velum boundary` takes the same exclusive lock on its
//! point store: shards of one boundary run in separate `--out` folders and are
//! merged with `--merge` (docs/reliability.md).

use crate::error::{Result, VelumError};
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Name of the lock file in an output folder.
pub(crate) const LOCK_FILE: &str = ".velum.lock";

/// A held lock on an output folder (released when dropped or when the process ends).
#[derive(Debug)]
pub struct OutLock {
    dir: PathBuf,
    _file: File,
    created: bool,
}

/// Whether `d` holds no output: no file at any depth other than lock files.
pub(crate) fn holds_no_output(d: &Path) -> bool {
    std::fs::read_dir(d)
        .map(|it| {
            it.flatten().all(|e| {
                let p = e.path();
                if p.is_dir() {
                    holds_no_output(&p)
                } else {
                    e.file_name() == LOCK_FILE
                }
            })
        })
        .unwrap_or(false)
}

impl OutLock {
    /// Create `dir` if needed and lock it; [`VelumError::Busy`] at once if
    /// another process holds it.
    pub fn acquire(dir: &Path) -> Result<OutLock> {
        let created = !dir.exists();
        std::fs::create_dir_all(dir).map_err(|e| VelumError::io(dir, e))?;
        let p = dir.join(LOCK_FILE);
        let mut f = OpenOptions::new().read(true).write(true).create(true).truncate(false).open(&p).map_err(|e| VelumError::io(&p, e))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                // the holder writes its pid just after locking: give it a moment
                let mut pid = None;
                for _ in 0..20 {
                    let mut s = String::new();
                    let _ = f.read_to_string(&mut s);
                    pid = s.trim().parse().ok();
                    if pid.is_some() {
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(10));
                    use std::io::Seek;
                    let _ = f.rewind();
                }
                return Err(VelumError::Busy { dir: dir.to_path_buf(), pid });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(VelumError::io(&p, e)),
        }
        f.set_len(0).map_err(|e| VelumError::io(&p, e))?;
        f.write_all(format!("{}\n", std::process::id()).as_bytes()).map_err(|e| VelumError::io(&p, e))?;
        f.flush().map_err(|e| VelumError::io(&p, e))?;
        Ok(OutLock { dir: dir.to_path_buf(), _file: f, created })
    }

    /// The locked folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        if self.created && holds_no_output(&self.dir) {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_a_held_folder_is_refused_with_the_pid() {
        let d = std::env::temp_dir().join(format!("velum-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let a = OutLock::acquire(&d).unwrap();
        // a second open file description of the same lock file conflicts even in one process (flock)
        let e = OutLock::acquire(&d).unwrap_err();
        match &e {
            VelumError::Busy { dir, pid } => {
                assert_eq!(dir, &d);
                assert_eq!(*pid, Some(std::process::id()));
            }
            e => panic!("{e}"),
        }
        assert_eq!(e.exit_code(), 1);
        std::fs::write(d.join("x.csv"), "1\n").unwrap();
        drop(a);
        // the folder holds output: it and the lock file stay, and the lock is free again
        assert!(d.join("x.csv").exists() && d.join(LOCK_FILE).exists());
        let b = OutLock::acquire(&d).unwrap();
        drop(b);
        std::fs::remove_file(d.join("x.csv")).unwrap();
        let _ = std::fs::remove_dir_all(&d);
        // a folder it created and left empty is removed with the lock
        let c = OutLock::acquire(&d.join("sub")).unwrap();
        drop(c);
        assert!(!d.join("sub").exists());
        let _ = std::fs::remove_dir_all(&d);
    }
}
