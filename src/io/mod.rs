//! File output that never leaves a half-written file: every writer in omnitrack goes
//! through [`write_atomic`] (temporary file in the same directory, fsync, rename), so a
//! failure keeps the previous version of the output intact. Inside [`as_one_set`] the
//! renames wait until the whole command has succeeded, so a command's outputs appear
//! together or not at all; temporary files are removed on SIGINT and SIGTERM
//! ([`install_cleanup_on_signals`]).

//!
//! The layer above `numeric`: files and media with no domain knowledge (atomic writes, TOML
//! loading, media input in [`media`], video decoding through FFmpeg in [`video`], Motion JPEG
//! writing in [`mkv`], progress
//! bars in [`progress`]); uses nothing of the crate.

pub mod jpeg;
pub mod media;
pub mod mkv;
pub mod outputs;
pub mod progress;
pub mod record;
pub mod video;

mod staging;

pub use staging::{
    as_one_set, install_cleanup_on_signals, stop_gracefully_on_signal, stop_requested, unstaged,
    ChildGuard,
};

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: the data goes to a temporary file beside `path`,
/// which is renamed over `path` only once it is complete. Parent directories are created.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes).map_err(Into::into))
}

/// A new temporary file `.omnitrack-*<suffix>` in `dir` for the output `path`, listed for
/// removal on SIGINT/SIGTERM (see [`staging::Live::create`]).
fn listed_temp_file(
    dir: &Path,
    path: &Path,
    suffix: &str,
) -> Result<(tempfile::NamedTempFile, staging::Live)> {
    staging::Live::create(|| {
        tempfile::Builder::new()
            .prefix(".omnitrack-")
            .suffix(suffix)
            .tempfile_in(dir)
            .with_context(|| format!("{}: cannot create a temporary file", path.display()))
    })
}

/// Like [`write_atomic`], but the content is produced by `fill`, which writes into the
/// temporary file. If `fill` fails, the temporary file is removed and `path` is untouched.
pub fn write_atomic_with<F>(path: &Path, fill: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> Result<()>,
{
    let dir = created_parent_dir(path)?;
    let (mut tmp, _live) = listed_temp_file(&dir, path, ".tmp")?;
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
    staging::finish(tmp.into_temp_path(), path)
}

/// A temporary path beside `path` (same directory, so a rename is atomic) for writers that
/// need a file name rather than a stream, such as OpenCV's FileStorage or an ffmpeg
/// process. The extension of `path` is kept so format detection by extension still works.
/// Call [`commit_temp`] when the file is complete; drop the returned guard to discard it.
pub fn temp_path_for(path: &Path) -> Result<TempOutput> {
    let dir = created_parent_dir(path)?;
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let (tmp, live) = listed_temp_file(&dir, path, &ext)?;
    Ok(TempOutput {
        tmp: Some(tmp.into_temp_path()),
        target: path.to_path_buf(),
        _live: live,
    })
}

/// A temporary output file that becomes `target` on [`TempOutput::commit`] and is deleted
/// if dropped uncommitted.
pub struct TempOutput {
    tmp: Option<tempfile::TempPath>,
    target: PathBuf,
    _live: staging::Live,
}

impl TempOutput {
    /// The temporary file's path, to hand to a writer that wants a file name.
    pub fn path(&self) -> &Path {
        self.tmp.as_deref().unwrap_or(&self.target)
    }

    /// Moves the finished temporary file over the target.
    pub fn commit(mut self) -> Result<()> {
        if let Some(tmp) = self.tmp.take() {
            set_public_mode(&tmp);
            staging::finish(tmp, &self.target)?;
        }
        Ok(())
    }
}

/// Commits a [`TempOutput`]; a free function for use in `?` chains.
pub fn commit_temp(t: TempOutput) -> Result<()> {
    t.commit()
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

/// Reads a TOML file into `T`; errors are one line naming the file (and, from the TOML
/// parser, the line and the field).
pub fn load_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    toml::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}: {}",
            path.display(),
            e.to_string()
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ")
        )
    })
}

/// The directory `path` goes in, created if missing.
fn created_parent_dir(path: &Path) -> Result<PathBuf> {
    let dir = parent_dir(path);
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

    #[test]
    fn failed_write_keeps_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        write_atomic(&p, b"old").unwrap();
        let r = write_atomic_with(&p, |w| {
            w.write_all(b"partial")?;
            anyhow::bail!("boom")
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "temporary file left behind");
    }

    #[test]
    fn temp_output_commits_and_discards() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.yaml");
        let t = temp_path_for(&p).unwrap();
        assert_eq!(t.path().extension().unwrap(), "yaml");
        std::fs::write(t.path(), b"x").unwrap();
        t.commit().unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"x");
        let t = temp_path_for(&p).unwrap();
        std::fs::write(t.path(), b"y").unwrap();
        drop(t);
        assert_eq!(std::fs::read(&p).unwrap(), b"x");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
