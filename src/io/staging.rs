//! No temporary file left behind: every temporary file of an
//! [`super::OutputSet`] is listed while it exists ([`Live`]), process-wide, so a SIGINT
//! or SIGTERM handler can remove them (and kill the encoders writing them) before the
//! process exits.

use anyhow::{Context, Result};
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

/// Files a command leaves on purpose if it is aborted (a live run's rows so far), with
/// what they are: named in the abort's message when they exist.
static KEPT: Mutex<Vec<(PathBuf, String)>> = Mutex::new(Vec::new());

/// Names `path` (with `what` it holds) in the message of an abort by a signal, when it
/// exists then: it is not a temporary file and is left in place.
pub fn kept_on_abort(path: &Path, what: &str) {
    if let Ok(mut k) = KEPT.lock() {
        k.push((path.to_path_buf(), what.to_string()));
    }
}

/// "; left: <file> (what), ..." for the files of [`KEPT`] that exist, else "".
fn kept_note() -> String {
    let kept = KEPT.lock().map(|k| k.clone()).unwrap_or_default();
    let left: Vec<String> = kept
        .iter()
        .filter(|(p, _)| p.exists())
        .map(|(p, what)| format!("{} ({what})", p.display()))
        .collect();
    if left.is_empty() {
        String::new()
    } else {
        format!("; left in place: {}", left.join(", "))
    }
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
        if let Ok(mut l) = LIVE.lock() {
            l.remove(&self.0);
        }
    }
}

/// The temporary files listed now (for tests).
#[cfg(test)]
pub(crate) fn live_files() -> Vec<PathBuf> {
    LIVE.lock()
        .map(|l| l.iter().cloned().collect())
        .unwrap_or_default()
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
            "omnitrack: interrupted: {} temporary files removed; earlier outputs are unchanged{}",
            list.len(),
            kept_note()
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
