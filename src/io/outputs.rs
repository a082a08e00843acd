//! Checks of a command's outputs before any work starts: each output's kind (file or
//! folder) and format (by extension, where the extension chooses the format), its parent
//! folder, and that no output is the same file as one of the command's inputs or another
//! of its outputs (same path after resolving links, or the same inode). An input that is
//! a folder stands for the images and videos in it, the files the command reads
//! ([`crate::io::media::folder_media`]). A clash is an error naming both flags and the
//! file, so `track --out run.mp4 run.mp4` never turns the video into a CSV, and
//! `calibrate --out shots/view_00.png shots/` never writes YAML over an image.

use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

/// What an output must be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutKind {
    /// A file of any name (the command writes one format).
    File,
    /// A file whose extension chooses the format: one of these (lower case, no dot).
    FileAs(&'static [&'static str]),
    /// A folder (created when missing).
    Dir,
}

/// Plot and printable formats written by the drawing canvas.
pub const DRAWING_FORMATS: &[&str] = &["svg", "png", "pdf"];

/// One output of a command: the flag that names it, its path, what it must be.
#[derive(Debug, Clone, Copy)]
pub struct Output<'a> {
    /// Command-line flag, e.g. `--out`.
    pub flag: &'a str,
    /// The path given.
    pub path: &'a Path,
    /// What it must be.
    pub kind: OutKind,
}

/// One input of a command: the flag (or "input") and its path.
pub type Input<'a> = (&'a str, &'a Path);

/// Checks every output against its kind and format, and against every input (a
/// folder: every image and video in it) and every other output; the error names the
/// flags and the file.
pub fn check_outputs(inputs: &[Input], outputs: &[Output]) -> Result<()> {
    for o in outputs {
        check_kind(o)?;
    }
    let read: Vec<(&str, &Path, Vec<PathBuf>)> = inputs
        .iter()
        .map(|(flag, p)| (*flag, *p, files_read(p)))
        .collect();
    for (i, o) in outputs.iter().enumerate() {
        for (flag, p, files) in &read {
            if same_file(o.path, p) {
                bail!(
                    "{} {}: is also the input {}; refusing to overwrite an input",
                    o.flag,
                    o.path.display(),
                    input_named(flag, p)
                );
            }
            if let Some(f) = files.iter().find(|f| same_file(o.path, f)) {
                bail!(
                    "{} {}: is also the input {}, read from the folder {}; refusing to overwrite an input",
                    o.flag,
                    o.path.display(),
                    f.display(),
                    input_named(flag, p)
                );
            }
        }
        for other in &outputs[..i] {
            if same_file(o.path, other.path) {
                bail!(
                    "{} {} and {} {} are the same file; give each output its own path",
                    other.flag,
                    other.path.display(),
                    o.flag,
                    o.path.display()
                );
            }
        }
    }
    Ok(())
}

/// An input as a message names it: its flag and path (`--camera camera.yaml`), or the
/// path alone for a positional input (flag "input").
fn input_named(flag: &str, p: &Path) -> String {
    if flag == "input" {
        p.display().to_string()
    } else {
        format!("{flag} {}", p.display())
    }
}

/// The files read of an input that is a folder (its images and videos), none of a file.
fn files_read(p: &Path) -> Vec<PathBuf> {
    if p.is_dir() {
        crate::io::media::folder_media(p).unwrap_or_default()
    } else {
        Vec::new()
    }
}

/// The output's kind, format and parent folder.
fn check_kind(o: &Output) -> Result<()> {
    let shown = o.path.display();
    match o.kind {
        OutKind::Dir => {
            if o.path.exists() && !o.path.is_dir() {
                bail!("{} {shown}: is a file, not a folder", o.flag);
            }
            return writable_dir(o);
        }
        OutKind::File | OutKind::FileAs(_) if o.path.is_dir() => {
            bail!("{} {shown}: is a folder; give a file name", o.flag);
        }
        OutKind::FileAs(exts) => {
            let ext = o
                .path
                .extension()
                .map(|e| e.to_string_lossy().to_lowercase())
                .unwrap_or_default();
            if !exts.contains(&ext.as_str()) {
                bail!(
                    "{} {shown}: unknown format `.{ext}`; use one of: {}",
                    o.flag,
                    exts.iter()
                        .map(|e| format!(".{e}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
        }
        OutKind::File => {}
    }
    if let Some(parent) = o.path.parent().filter(|p| !p.as_os_str().is_empty()) {
        let mut a = Some(parent);
        while let Some(p) = a {
            if p.exists() {
                if !p.is_dir() {
                    bail!(
                        "{} {shown}: {} is a file, not a folder",
                        o.flag,
                        p.display()
                    );
                }
                break;
            }
            a = p.parent();
        }
    }
    Ok(())
}

/// An output folder, or the nearest folder above it that exists (where it will be
/// created), must be writable: checked before the work, so that the first error is the
/// permission, naming the folder, and not what the work then fails at.
fn writable_dir(o: &Output) -> Result<()> {
    let here = |p: &'_ Path| -> PathBuf {
        if p.as_os_str().is_empty() {
            PathBuf::from(".")
        } else {
            p.to_path_buf()
        }
    };
    let Some(existing) = o.path.ancestors().map(here).find(|p| p.exists()) else {
        return Ok(());
    };
    let existing = existing.as_path();
    if !existing.is_dir() {
        bail!(
            "{} {}: {} is a file, not a folder",
            o.flag,
            o.path.display(),
            existing.display()
        );
    }
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let Ok(c) = std::ffi::CString::new(existing.as_os_str().as_bytes()) else {
            return Ok(());
        };
        // SAFETY: access(2) on a NUL-terminated path; no memory is handed over.
        if unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) } != 0 {
            let e = std::io::Error::last_os_error();
            let which = if existing == o.path {
                String::new()
            } else {
                format!(" (it would be created in {})", existing.display())
            };
            bail!(
                "{} {}: cannot write into the folder{which}: {e}",
                o.flag,
                o.path.display()
            );
        }
    }
    Ok(())
}

/// The path with its folder resolved (links, `..`), for a file that may not exist yet.
fn resolved(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    match (p.parent(), p.file_name()) {
        (Some(dir), Some(name)) => {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            dir.canonicalize()
                .map(|d| d.join(name))
                .unwrap_or_else(|_| p.to_path_buf())
        }
        _ => p.to_path_buf(),
    }
}

/// Whether two paths name the same file: same inode when both exist, else the same
/// resolved path.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    resolved(a) == resolved(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn out<'a>(flag: &'a str, path: &'a Path, kind: OutKind) -> Output<'a> {
        Output { flag, path, kind }
    }

    #[test]
    fn clashes_formats_and_kinds_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let video = d.path().join("run.mp4");
        std::fs::write(&video, b"v").unwrap();
        let link = d.path().join("link.mp4");
        #[cfg(unix)]
        std::os::unix::fs::symlink(&video, &link).unwrap();
        let inputs = [("input", video.as_path())];
        let e = check_outputs(&inputs, &[out("--out", &video, OutKind::File)]).unwrap_err();
        let want = format!(
            "--out {}: is also the input {}; refusing",
            video.display(),
            video.display()
        );
        assert!(e.to_string().contains(&want), "{e}");
        #[cfg(unix)]
        assert!(check_outputs(&inputs, &[out("--out", &link, OutKind::File)]).is_err());
        let dotted = d.path().join("sub/../run.mp4");
        std::fs::create_dir(d.path().join("sub")).unwrap();
        assert!(check_outputs(&inputs, &[out("--out", &dotted, OutKind::File)]).is_err());
        let a = d.path().join("c.yaml");
        let e = check_outputs(
            &[],
            &[
                out("--out", &a, OutKind::File),
                out("--report", &a, OutKind::File),
            ],
        )
        .unwrap_err();
        assert!(e.to_string().contains("are the same file"), "{e}");
        let gif = d.path().join("p.gif");
        let e = check_outputs(
            &[],
            &[out("--plot", &gif, OutKind::FileAs(DRAWING_FORMATS))],
        )
        .unwrap_err();
        assert!(e.to_string().contains("unknown format `.gif`"), "{e}");
        let e = check_outputs(&[], &[out("--json", d.path(), OutKind::File)]).unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        let e = check_outputs(&[], &[out("--out", &video, OutKind::Dir)]).unwrap_err();
        assert!(e.to_string().contains("is a file, not a folder"), "{e}");
        let under_file = video.join("x.csv");
        assert!(check_outputs(&[], &[out("--out", &under_file, OutKind::File)]).is_err());
        let fine = d.path().join("new/run.csv");
        assert!(check_outputs(&inputs, &[out("--out", &fine, OutKind::File)]).is_ok());
    }

    #[test]
    fn a_folder_input_stands_for_the_images_and_videos_in_it() {
        let d = tempfile::tempdir().unwrap();
        let shots = d.path().join("shots");
        std::fs::create_dir(&shots).unwrap();
        for f in ["view_00.png", "clip.MP4", "notes.txt"] {
            std::fs::write(shots.join(f), b"x").unwrap();
        }
        let inputs = [("input", shots.as_path())];
        for f in ["view_00.png", "clip.MP4"] {
            let o = shots.join(f);
            let e = check_outputs(&inputs, &[out("--report", &o, OutKind::File)]).unwrap_err();
            let e = e.to_string();
            assert!(
                e.starts_with("--report ")
                    && e.contains(f)
                    && e.contains(&format!("read from the folder {}", shots.display())),
                "{e}"
            );
        }
        // Files it does not read, and new files, may go there.
        for f in ["notes.txt", "camera.yaml"] {
            let o = shots.join(f);
            assert!(check_outputs(&inputs, &[out("--out", &o, OutKind::File)]).is_ok());
        }
    }
}
