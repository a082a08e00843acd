//! `omnitrack undistort`: undistorted copies of images and videos.

use crate::app::args::{f64_in, out, Outcome};
use crate::io::outputs::{check_outputs, OutKind};
use crate::model::camera::Camera;
use anyhow::{bail, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// `omnitrack undistort`: undistorted copies of images and videos.
#[derive(Debug, Args)]
#[command(
    after_help = "Example:\n  omnitrack undistort --camera camera.yaml --out undistorted/ field.png run.mp4\n\nPNG and JPEG images keep their names (other image formats become <name>.png); videos become\n<name>.mkv, colour Motion JPEG (quality 95) with the source's time stamps. Every copy carries the
note `omnitrack undistort: an undistorted copy` (PNG text, JPEG comment, Matroska tag): an earlier
copy is replaced, any other file in --out with a copy's name is refused unless --force."
)]
pub struct UndistortArgs {
    /// Camera file from `calibrate`.
    #[arg(long)]
    pub camera: PathBuf,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace files in --out that omnitrack did not write (without it, only earlier
    /// undistorted copies are replaced).
    #[arg(long)]
    pub force: bool,
    /// 0 = only valid pixels (zoomed), 1 = all source pixels (black borders).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = f64_in(0.0, 1.0, ""))]
    pub alpha: f64,
    /// Refuse (write nothing) when an input is damaged: a JPEG that does not decode
    /// cleanly (truncated, corrupt data), a video with decoding errors or damaged frames,
    /// or one that ends before its announced length. Without it they are warnings and the
    /// copies are made as read.
    #[arg(long)]
    pub strict: bool,
    /// Images, folders, videos.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
}

/// The top-level entry point of `omnitrack undistort`: writes undistorted copies of
/// images and videos into the output folder.
pub fn run(a: &UndistortArgs) -> Result<Outcome> {
    check_outputs(
        &[("--camera", &a.camera)],
        &[out("--out", &a.out, OutKind::Dir)],
    )?;
    let cam = Camera::load(&a.camera)?;
    let inputs = crate::io::media::collect_inputs(&a.inputs)?;
    undistort_targets_are_new(&inputs, &a.out, a.force)?;
    let existed = a.out.exists();
    let written = write_copies(a, &cam, &inputs).inspect_err(|_| {
        // A refusal (--strict) or failure leaves no new, empty --out folder behind.
        if !existed {
            let _ = std::fs::remove_dir(&a.out);
        }
    })?;
    for w in &written {
        println!("wrote {}", w.display());
    }
    Ok(Outcome::Ok)
}

/// Writes the undistorted copies as one set; nothing is renamed into place on an error.
fn write_copies(
    a: &UndistortArgs,
    cam: &Camera,
    inputs: &[crate::io::media::Input],
) -> Result<Vec<PathBuf>> {
    let set = crate::io::OutputSet::new();
    let written =
        crate::calib::undistort::undistort_inputs(&set, cam, inputs, &a.out, a.alpha, a.strict)?;
    set.commit()?;
    Ok(written)
}

/// Each undistorted copy is written to [`crate::calib::undistort::output_path`]: none may
/// be an input, no two inputs may have the same copy (the second would replace the
/// first), and an existing file there must be an earlier undistorted copy (unless
/// `force`).
fn undistort_targets_are_new(
    inputs: &[crate::io::media::Input],
    out_dir: &Path,
    force: bool,
) -> Result<()> {
    let paths: Vec<&Path> = inputs
        .iter()
        .map(|i| match i {
            crate::io::media::Input::Image(p) | crate::io::media::Input::Video(p) => p.as_path(),
        })
        .collect();
    let mut targets: Vec<(PathBuf, &Path)> = Vec::new();
    for (inp, p) in inputs.iter().zip(&paths) {
        let t = crate::calib::undistort::output_path(inp, out_dir)?;
        if let Some(q) = paths.iter().find(|q| crate::io::outputs::same_file(&t, q)) {
            bail!("--out {}: the undistorted copy of {} would replace the input {}; choose another folder", out_dir.display(), p.display(), q.display());
        }
        if let Some((_, first)) = targets.iter().find(|(u, _)| *u == t) {
            bail!(
                "{} and {} would have the same undistorted copy {}",
                first.display(),
                p.display(),
                t.display()
            );
        }
        if !force && t.exists() && !crate::calib::undistort::is_undistorted_copy(&t) {
            bail!(
                "--out {}: {} exists and is not an undistorted copy omnitrack wrote; the copy of {} would replace it: move it away, choose another folder, or give --force",
                out_dir.display(),
                t.display(),
                p.display()
            );
        }
        targets.push((t, p));
    }
    Ok(())
}
