//! A command's outputs, written as one set.
//!
//! Every writer of omnitrack takes an [`OutputSet`] and writes through it: each file goes
//! to a temporary file `.omnitrack-*` beside its target (fsync, mode 0644), and the set
//! decides when it is renamed into place. A staged set ([`OutputSet::new`]) keeps every
//! finished temporary file, from any thread, until the command calls
//! [`OutputSet::commit`], which renames them all in the order they were written; a set
//! dropped without a commit (an error, a panic) deletes them, so every previous output
//! stays as it was. An at-once set ([`OutputSet::at_once`]) renames each file as soon as
//! it is complete: for the simulator, the demo and the benchmarks, which read back what
//! they write, for caches that must survive a later failure of the command, and for the
//! console, which runs for hours.
//!
//! A target that is a symbolic link is written through: the temporary file is made
//! beside the link's final target and renamed over it, so the link stays a link.
//!
//! An existing target that is read-only (no write permission bit) is refused, before
//! anything is written and again before the rename: a rename would replace it with a
//! writable file, whoever runs the command (root included).

use super::staging::Live;
use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A finished temporary file waiting for its rename (deleted, and unlisted, when dropped).
struct Staged {
    tmp: tempfile::TempPath,
    target: PathBuf,
    /// Shown in errors: the path as the command named it.
    shown: PathBuf,
    _live: Live,
}

/// The outputs of one command (see the module doc). Thread-safe: workers of a parallel
/// loop write into the same set.
pub struct OutputSet {
    /// `None` for an at-once set.
    staged: Option<Mutex<Vec<Staged>>>,
}

impl std::fmt::Debug for OutputSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OutputSet")
            .field("staged", &self.is_staged())
            .field("waiting", &self.waiting().len())
            .finish()
    }
}

impl Default for OutputSet {
    fn default() -> Self {
        OutputSet::new()
    }
}

impl OutputSet {
    /// A staged set: nothing is renamed into place before [`OutputSet::commit`].
    pub fn new() -> OutputSet {
        OutputSet {
            staged: Some(Mutex::new(Vec::new())),
        }
    }

    /// A set whose files are renamed into place as soon as each is complete.
    pub fn at_once() -> OutputSet {
        OutputSet { staged: None }
    }

    /// Whether files wait for [`OutputSet::commit`] (false for an at-once set).
    pub fn is_staged(&self) -> bool {
        self.staged.is_some()
    }

    /// The targets of the files waiting for the commit, in the order written.
    pub fn waiting(&self) -> Vec<PathBuf> {
        match &self.staged {
            Some(m) => lock(m).iter().map(|s| s.target.clone()).collect(),
            None => Vec::new(),
        }
    }

    /// Writes `bytes` to `path` (see the module doc). Parent folders are created.
    pub fn write(&self, path: &Path, bytes: &[u8]) -> Result<()> {
        self.write_with(path, |w| w.write_all(bytes).map_err(Into::into))
    }

    /// Like [`OutputSet::write`], the content produced by `fill` writing into the
    /// temporary file. If `fill` fails, the temporary file is removed and `path` is
    /// untouched.
    pub fn write_with<F>(&self, path: &Path, fill: F) -> Result<()>
    where
        F: FnOnce(&mut dyn Write) -> Result<()>,
    {
        let target = write_target(path);
        refuse_read_only(path, &target)?;
        let dir = created_parent_dir(path, &target)?;
        let (mut tmp, live) = listed_temp_file(&dir, path, ".tmp")?;
        {
            let mut buf = std::io::BufWriter::new(tmp.as_file_mut());
            fill(&mut buf).with_context(|| format!("{}: writing failed", path.display()))?;
            buf.flush()
                .with_context(|| format!("{}: writing failed", path.display()))?;
        }
        tmp.as_file()
            .sync_all()
            .with_context(|| format!("{}: cannot sync", path.display()))?;
        set_public_mode(tmp.path());
        self.finish(Staged {
            tmp: tmp.into_temp_path(),
            target,
            shown: path.to_path_buf(),
            _live: live,
        })
    }

    /// A temporary file beside `path` (same folder, so the rename is atomic) for writers
    /// that need a file name rather than a stream (OpenCV's FileStorage, FFmpeg, an
    /// encoder process). The extension of `path` is kept, so format detection by
    /// extension still works. [`TempOutput::commit`] hands it to this set; dropped
    /// uncommitted, it is deleted.
    pub fn temp_file(&self, path: &Path) -> Result<TempOutput<'_>> {
        let target = write_target(path);
        refuse_read_only(path, &target)?;
        let dir = created_parent_dir(path, &target)?;
        let ext = path
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy()))
            .unwrap_or_default();
        let (tmp, live) = listed_temp_file(&dir, path, &ext)?;
        Ok(TempOutput {
            set: self,
            tmp: Some(tmp.into_temp_path()),
            target,
            shown: path.to_path_buf(),
            live: Some(live),
        })
    }

    /// Renames every waiting file into place, in the order written. If a rename fails,
    /// the files not yet renamed are deleted and the error names the file.
    pub fn commit(mut self) -> Result<()> {
        let staged = match self.staged.take() {
            Some(m) => m.into_inner().unwrap_or_else(|e| e.into_inner()),
            None => return Ok(()),
        };
        for s in staged {
            rename_into_place(s)?;
        }
        Ok(())
    }

    /// A finished temporary file: renamed at once, or kept for the commit.
    fn finish(&self, s: Staged) -> Result<()> {
        match &self.staged {
            Some(m) => {
                lock(m).push(s);
                Ok(())
            }
            None => rename_into_place(s),
        }
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        // The waiting files are deleted (and unlisted) with their entries.
        if let Some(m) = self.staged.take() {
            drop(m.into_inner().unwrap_or_else(|e| e.into_inner()));
        }
    }
}

fn lock(m: &Mutex<Vec<Staged>>) -> std::sync::MutexGuard<'_, Vec<Staged>> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn rename_into_place(s: Staged) -> Result<()> {
    let Staged {
        tmp,
        target,
        shown,
        _live,
    } = s;
    refuse_read_only(&shown, &target)?;
    tmp.persist(&target).map_err(|e| e.error).with_context(|| {
        format!(
            "{}: cannot move the finished file into place",
            shown.display()
        )
    })?;
    Ok(())
}

/// Errors when `target` (what `shown` names) exists and is read-only.
fn refuse_read_only(shown: &Path, target: &Path) -> Result<()> {
    if std::fs::metadata(target).is_ok_and(|m| m.is_file() && m.permissions().readonly()) {
        anyhow::bail!("{}: the file is read-only: not replaced", shown.display());
    }
    Ok(())
}

/// A temporary output file of an [`OutputSet`] that becomes its target on
/// [`TempOutput::commit`] and is deleted if dropped uncommitted.
pub struct TempOutput<'s> {
    set: &'s OutputSet,
    tmp: Option<tempfile::TempPath>,
    target: PathBuf,
    shown: PathBuf,
    live: Option<Live>,
}

impl TempOutput<'_> {
    /// The temporary file's path, to hand to a writer that wants a file name.
    pub fn path(&self) -> &Path {
        self.tmp.as_deref().unwrap_or(&self.target)
    }

    /// Hands the finished temporary file to its set (renamed at once, or with the set's
    /// commit).
    pub fn commit(mut self) -> Result<()> {
        match (self.tmp.take(), self.live.take()) {
            (Some(tmp), Some(live)) => {
                set_public_mode(&tmp);
                self.set.finish(Staged {
                    tmp,
                    target: std::mem::take(&mut self.target),
                    shown: std::mem::take(&mut self.shown),
                    _live: live,
                })
            }
            _ => Ok(()),
        }
    }
}

impl Drop for TempOutput<'_> {
    fn drop(&mut self) {
        // The file goes before it is unlisted.
        drop(self.tmp.take());
        drop(self.live.take());
    }
}

/// The file a write to `path` replaces: `path` itself, or, when it is a symbolic link,
/// the file the link (and any link it points to) finally names. Up to 40 links.
pub fn write_target(path: &Path) -> PathBuf {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        let is_link = std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_symlink());
        if !is_link {
            break;
        }
        match std::fs::read_link(&p) {
            Ok(t) if t.is_absolute() => p = t,
            Ok(t) => p = parent_dir(&p).join(t),
            Err(_) => break,
        }
    }
    p
}

/// A new temporary file `.omnitrack-*<suffix>` in `dir` for the output `path`, listed for
/// removal on SIGINT/SIGTERM (see [`Live::create`]).
fn listed_temp_file(
    dir: &Path,
    path: &Path,
    suffix: &str,
) -> Result<(tempfile::NamedTempFile, Live)> {
    Live::create(|| {
        tempfile::Builder::new()
            .prefix(".omnitrack-")
            .suffix(suffix)
            .tempfile_in(dir)
            .with_context(|| format!("{}: cannot create a temporary file", path.display()))
    })
}

/// Temporary files are created private (0600); outputs are ordinary files (0644).
fn set_public_mode(p: &Path) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o644));
    }
    #[cfg(not(unix))]
    let _ = p;
}

/// The folder `target` (what `path` names) goes in, created if missing.
fn created_parent_dir(path: &Path, target: &Path) -> Result<PathBuf> {
    let dir = parent_dir(target);
    std::fs::create_dir_all(&dir).with_context(|| {
        format!(
            "{}: cannot create directory {}",
            path.display(),
            dir.display()
        )
    })?;
    Ok(dir)
}

fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn failed_write_keeps_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        let set = OutputSet::at_once();
        set.write(&p, b"old").unwrap();
        let r = set.write_with(&p, |w| {
            w.write_all(b"partial")?;
            anyhow::bail!("boom")
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(names(dir.path()), ["out.txt"], "temporary file left behind");
    }

    #[test]
    fn temp_output_commits_and_discards() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.yaml");
        let set = OutputSet::at_once();
        let t = set.temp_file(&p).unwrap();
        assert_eq!(t.path().extension().unwrap(), "yaml");
        std::fs::write(t.path(), b"x").unwrap();
        t.commit().unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"x");
        let t = set.temp_file(&p).unwrap();
        std::fs::write(t.path(), b"y").unwrap();
        drop(t);
        assert_eq!(std::fs::read(&p).unwrap(), b"x");
        assert_eq!(names(dir.path()), ["a.yaml"]);
    }

    #[test]
    fn a_set_appears_only_when_committed() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.txt"), dir.path().join("b.txt"));
        OutputSet::at_once().write(&a, b"old a").unwrap();
        {
            let set = OutputSet::new();
            set.write(&a, b"new a").unwrap();
            assert_eq!(
                std::fs::read(&a).unwrap(),
                b"old a",
                "renamed before commit"
            );
            set.write(&b, b"new b").unwrap();
            assert_eq!(set.waiting(), [a.clone(), b.clone()]);
            // Dropped without a commit: the command failed.
        }
        assert_eq!(std::fs::read(&a).unwrap(), b"old a");
        assert_eq!(names(dir.path()), ["a.txt"], "leftovers");
        let set = OutputSet::new();
        set.write(&a, b"new a").unwrap();
        let t = set.temp_file(&b).unwrap();
        std::fs::write(t.path(), b"new b").unwrap();
        t.commit().unwrap();
        assert!(!b.exists());
        set.commit().unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
        assert_eq!(names(dir.path()), ["a.txt", "b.txt"]);
        let live = super::super::staging::live_files();
        assert!(live.iter().all(|p| !p.starts_with(dir.path())), "{live:?}");
    }

    /// What process' parallel tracking does: worker threads write into the command's set
    /// (held back) and into an at-once set (caches, in place at once).
    #[test]
    fn worker_threads_write_into_the_set_and_caches_land_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let (results, tracks) = (dir.path().join("results"), dir.path().join("tracks"));
        let set = OutputSet::new();
        let caches = OutputSet::at_once();
        let main = std::thread::current().id();
        let on_workers: Vec<bool> = (0..8)
            .into_par_iter()
            .with_max_len(1)
            .map(|k| {
                caches
                    .write(&tracks.join(format!("{k}.csv")), b"cache")
                    .unwrap();
                set.write(&results.join(format!("{k}.txt")), b"result")
                    .unwrap();
                std::thread::current().id() != main
            })
            .collect();
        assert!(on_workers.iter().any(|w| *w), "no write on a worker thread");
        assert_eq!(set.waiting().len(), 8, "a worker's file escaped the set");
        assert_eq!(names(&tracks).len(), 8);
        let in_place = names(&results)
            .into_iter()
            .filter(|n| !n.starts_with(".omnitrack-"))
            .count();
        assert_eq!(in_place, 0, "renamed before the set ended");
        // The command fails: nothing of the set is renamed, its temporary files go.
        drop(set);
        assert!(names(&results).is_empty(), "{:?}", names(&results));
        assert_eq!(names(&tracks).len(), 8, "the caches stay");
    }

    #[test]
    fn a_read_only_target_is_refused_and_left_as_it_is() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("runs.toml");
        std::fs::write(&p, b"old").unwrap();
        let mut perm = std::fs::metadata(&p).unwrap().permissions();
        perm.set_readonly(true);
        std::fs::set_permissions(&p, perm).unwrap();
        for set in [OutputSet::at_once(), OutputSet::new()] {
            let e = set.write(&p, b"new").unwrap_err().to_string();
            assert!(
                e.ends_with("runs.toml: the file is read-only: not replaced"),
                "{e}"
            );
            assert!(set.temp_file(&p).is_err());
            set.commit().unwrap();
        }
        // Made read-only after the write: the rename is refused too.
        let q = dir.path().join("later.csv");
        let set = OutputSet::new();
        set.write(&q, b"rows").unwrap();
        std::fs::write(&q, b"mine").unwrap();
        let mut perm = std::fs::metadata(&q).unwrap().permissions();
        perm.set_readonly(true);
        std::fs::set_permissions(&q, perm).unwrap();
        assert!(set.commit().is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read(&q).unwrap(), b"mine");
        assert!(std::fs::metadata(&p).unwrap().permissions().readonly());
        assert_eq!(names(dir.path()), ["later.csv", "runs.toml"], "leftovers");
    }

    #[cfg(unix)]
    #[test]
    fn a_write_through_a_link_replaces_its_target_and_keeps_the_link() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("sub/cam_target.yaml");
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        std::fs::write(&target, b"old").unwrap();
        let link = dir.path().join("cam_link.yaml");
        std::os::unix::fs::symlink("sub/cam_target.yaml", &link).unwrap();
        let chained = dir.path().join("chained.yaml");
        std::os::unix::fs::symlink(&link, &chained).unwrap();
        assert_eq!(
            write_target(&chained),
            dir.path().join("sub/cam_target.yaml")
        );
        let set = OutputSet::new();
        set.write(&chained, b"new").unwrap();
        let t = set.temp_file(&link).unwrap();
        assert_eq!(t.path().parent(), target.parent());
        drop(t);
        set.commit().unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        for l in [&link, &chained] {
            assert!(std::fs::symlink_metadata(l)
                .unwrap()
                .file_type()
                .is_symlink());
        }
        // A link to a file that does not exist yet: the file is created, the link stays.
        let dangling = dir.path().join("new_link.csv");
        std::os::unix::fs::symlink("sub/new.csv", &dangling).unwrap();
        OutputSet::at_once().write(&dangling, b"rows").unwrap();
        assert_eq!(
            std::fs::read(dir.path().join("sub/new.csv")).unwrap(),
            b"rows"
        );
        assert!(std::fs::symlink_metadata(&dangling)
            .unwrap()
            .file_type()
            .is_symlink());
    }
}
