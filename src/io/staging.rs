//! Outputs written as one set, and no temporary file left behind.
//!
//! Every temporary file of [`super::write_atomic`] and [`super::temp_path_for`] is listed
//! while it exists ([`Live`]), so a SIGINT or SIGTERM handler can remove them before the
//! process exits. Within [`as_one_set`], a finished temporary file is not renamed into
//! place at once but kept, and all of them are renamed after the command succeeded; if it
//! fails, they are deleted and every previous output stays as it was.

use anyhow::{Context, Result};
use std::cell::RefCell;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporary files that exist now (removed on a signal).
static LIVE: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

/// Whether a signal ends the current run cleanly instead of aborting (live tracking).
static GRACEFUL: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Set by the first SIGINT/SIGTERM while [`GRACEFUL`]: the run stops after the frame in hand.
static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Makes the first SIGINT/SIGTERM a request to finish (see [`stop_requested`]) rather
/// than an abort; a second one aborts as usual. For live runs, whose data so far is the
/// result.
pub fn stop_gracefully_on_signal() {
    GRACEFUL.store(true, std::sync::atomic::Ordering::SeqCst);
}

/// Whether a graceful stop was requested (always false unless
/// [`stop_gracefully_on_signal`] was called).
pub fn stop_requested() -> bool {
    STOP.load(std::sync::atomic::Ordering::SeqCst)
}

/// Child processes writing into temporary files (killed on a signal before the files are
/// removed, so none of them recreates one).
static CHILDREN: Mutex<BTreeSet<u32>> = Mutex::new(BTreeSet::new());

/// A child process (by pid) killed on SIGINT/SIGTERM while this guard lives.
#[derive(Debug)]
pub struct ChildGuard(u32);

impl ChildGuard {
    /// Lists the child with this pid.
    pub fn new(pid: u32) -> ChildGuard {
        if let Ok(mut c) = CHILDREN.lock() {
            c.insert(pid);
        }
        ChildGuard(pid)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Ok(mut c) = CHILDREN.lock() {
            c.remove(&self.0);
        }
    }
}

/// Kills and reaps the listed children.
fn kill_children() {
    let pids: Vec<u32> = CHILDREN
        .lock()
        .map(|c| c.iter().copied().collect())
        .unwrap_or_default();
    #[cfg(unix)]
    for pid in pids {
        // SAFETY: plain system calls on a pid this process spawned and has not reaped.
        unsafe {
            libc::kill(pid as libc::pid_t, libc::SIGKILL);
            libc::waitpid(pid as libc::pid_t, std::ptr::null_mut(), 0);
        }
    }
    #[cfg(not(unix))]
    let _ = pids;
}

thread_local! {
    /// Finished temporary files waiting for their rename, when a set is open on this thread.
    static STAGED: RefCell<Option<Vec<(tempfile::TempPath, PathBuf)>>> = const { RefCell::new(None) };
}

/// A temporary file listed for removal on a signal while this guard lives.
#[derive(Debug)]
pub(crate) struct Live(PathBuf);

impl Live {
    /// Creates a temporary file with `make` and lists it, both under the list's lock: the
    /// signal handler, which holds that lock from listing the files until the process
    /// exits, never misses a file created just before it runs, and no file is created
    /// after it.
    pub(crate) fn create<T: AsRef<Path>>(make: impl FnOnce() -> Result<T>) -> Result<(T, Live)> {
        let mut list = LIVE.lock().unwrap_or_else(|e| e.into_inner());
        let made = make()?;
        let p = made.as_ref().to_path_buf();
        list.insert(p.clone());
        Ok((made, Live(p)))
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        // A staged file stays listed until it is renamed or deleted.
        let staged = STAGED.with(|s| {
            s.borrow().as_ref().is_some_and(|v| {
                v.iter()
                    .any(|(t, _)| AsRef::<Path>::as_ref(t) == self.0.as_path())
            })
        });
        if !staged {
            if let Ok(mut l) = LIVE.lock() {
                l.remove(&self.0);
            }
        }
    }
}

fn unlist(p: &Path) {
    if let Ok(mut l) = LIVE.lock() {
        l.remove(p);
    }
}

/// Moves a finished temporary file over `target`, or keeps it for the open set's rename.
pub(crate) fn finish(tmp: tempfile::TempPath, target: &Path) -> Result<()> {
    let tmp = STAGED.with(|s| match s.borrow_mut().as_mut() {
        Some(v) => {
            v.push((tmp, target.to_path_buf()));
            None
        }
        None => Some(tmp),
    });
    match tmp {
        Some(tmp) => rename_into_place(tmp, target),
        None => Ok(()),
    }
}

fn rename_into_place(tmp: tempfile::TempPath, target: &Path) -> Result<()> {
    let p = tmp.to_path_buf();
    let r = tmp.persist(target).map_err(|e| e.error).with_context(|| {
        format!(
            "{}: cannot move the finished file into place",
            target.display()
        )
    });
    unlist(&p);
    r
}

/// Runs `work` with this thread's outputs held back: each written file waits under its
/// temporary name, and all are renamed into place, in the order written, once `work`
/// returned Ok. On an error nothing is renamed and the temporary files are deleted. Files
/// written by other threads (parallel workers' caches) are not held back.
pub fn as_one_set<T>(work: impl FnOnce() -> Result<T>) -> Result<T> {
    let outer = STAGED.with(|s| s.borrow_mut().replace(Vec::new()));
    let r = work();
    let staged = STAGED.with(|s| std::mem::replace(&mut *s.borrow_mut(), outer));
    let staged = staged.unwrap_or_default();
    match r {
        Ok(v) => {
            for (tmp, target) in staged {
                rename_into_place(tmp, &target)?;
            }
            Ok(v)
        }
        Err(e) => {
            for (tmp, _) in staged {
                let p = tmp.to_path_buf();
                drop(tmp);
                unlist(&p);
            }
            Err(e)
        }
    }
}

/// Runs `work` with its writes on this thread renamed into place at once, even inside a
/// set (for caches that must survive a later failure of the command).
pub fn unstaged<T>(work: impl FnOnce() -> T) -> T {
    let outer = STAGED.with(|s| s.borrow_mut().take());
    let r = work();
    STAGED.with(|s| *s.borrow_mut() = outer);
    r
}

/// Installs a SIGINT/SIGTERM handler that kills the child processes writing outputs,
/// deletes every temporary file omnitrack has open and exits with status 130. Call once, early in `main`.
pub fn install_cleanup_on_signals() -> Result<()> {
    ctrlc::set_handler(|| {
        use std::sync::atomic::Ordering::SeqCst;
        if GRACEFUL.load(SeqCst) && !STOP.swap(true, SeqCst) {
            eprintln!(
                "omnitrack: stopping: finishing the run with the frames so far (again to abort)"
            );
            return;
        }
        kill_children();
        // Held until the exit: no temporary file is created, renamed or unlisted meanwhile.
        let list = LIVE.lock().unwrap_or_else(|e| e.into_inner());
        eprintln!(
            "omnitrack: interrupted: {} temporary files removed; earlier outputs are unchanged",
            list.len()
        );
        // Another thread may be opening a listed file again by its name (an encoder that
        // writes to a path): remove twice, then end at once, without running the exit
        // handlers and library destructors, which would leave it time to.
        for _ in 0..2 {
            for f in list.iter() {
                let _ = std::fs::remove_file(f);
            }
        }
        // SAFETY: _exit ends the process immediately; nothing is used after it.
        unsafe { libc::_exit(130) };
    })
    .context("cannot install the SIGINT/SIGTERM handler")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_appears_only_when_the_work_succeeded() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.txt"), dir.path().join("b.txt"));
        crate::io::write_atomic(&a, b"old a").unwrap();
        let r: Result<()> = as_one_set(|| {
            crate::io::write_atomic(&a, b"new a")?;
            assert_eq!(std::fs::read(&a)?, b"old a", "renamed before the set ended");
            crate::io::write_atomic(&b, b"new b")?;
            anyhow::bail!("the last step failed")
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&a).unwrap(), b"old a");
        assert!(!b.exists());
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "leftovers"
        );
        as_one_set(|| {
            crate::io::write_atomic(&a, b"new a")?;
            let t = crate::io::temp_path_for(&b)?;
            std::fs::write(t.path(), b"new b")?;
            t.commit()
        })
        .unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
        assert!(LIVE
            .lock()
            .unwrap()
            .iter()
            .all(|p| !p.starts_with(dir.path())));
    }

    #[test]
    fn unstaged_writes_land_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("cache.csv");
        let _: Result<()> = as_one_set(|| {
            unstaged(|| crate::io::write_atomic(&a, b"cache"))?;
            assert_eq!(std::fs::read(&a)?, b"cache");
            anyhow::bail!("later failure")
        });
        assert_eq!(std::fs::read(&a).unwrap(), b"cache");
    }
}
