//! Media input: command-line paths to images and videos, grey images (videos are read by
//! [`crate::io::video`]).

use anyhow::{anyhow, bail, Context, Result};
use opencv::core::Mat;
use opencv::imgcodecs;
use opencv::prelude::*;
use std::path::{Path, PathBuf};

/// File extensions read as still images.
pub const IMAGE_EXTENSIONS: [&str; 10] = [
    "png", "jpg", "jpeg", "bmp", "tif", "tiff", "webp", "pgm", "ppm", "pnm",
];
/// File extensions read as videos.
pub const VIDEO_EXTENSIONS: [&str; 10] = [
    "mp4", "avi", "mov", "mkv", "webm", "m4v", "mpg", "mpeg", "wmv", "mjpeg",
];

/// One input of the calibration: an image file or a video file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Input {
    /// A still image.
    Image(PathBuf),
    /// A video whose frames are views.
    Video(PathBuf),
}

/// Expands the command-line inputs: files are classified by extension, folders are
/// replaced by the images and videos they contain (sorted by name).
pub fn collect_inputs(paths: &[PathBuf]) -> Result<Vec<Input>> {
    let mut out = Vec::new();
    for p in paths {
        if !p.exists() {
            bail!("{}: no such file or folder", p.display());
        }
        if p.is_dir() {
            let mut entries: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}: cannot list folder", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|e| e.is_file() && classify(e).is_some())
                .collect();
            entries.sort();
            if entries.is_empty() {
                bail!("{}: folder holds no images or videos", p.display());
            }
            out.extend(entries.into_iter().filter_map(|e| classify(&e)));
        } else {
            out.push(classify(p).unwrap_or_else(|| Input::Image(p.clone())));
        }
    }
    Ok(out)
}

fn classify(p: &Path) -> Option<Input> {
    let ext = p.extension()?.to_string_lossy().to_lowercase();
    if IMAGE_EXTENSIONS.contains(&ext.as_str()) {
        Some(Input::Image(p.to_path_buf()))
    } else if VIDEO_EXTENSIONS.contains(&ext.as_str()) {
        Some(Input::Video(p.to_path_buf()))
    } else {
        None
    }
}

/// Reads an image as 8-bit grey, with an error naming the file. PNG is decoded with the
/// `image` crate (several times faster than OpenCV 4.6's libpng path on large images),
/// JPEG with libjpeg-turbo ([`crate::io::jpeg`], the luma only), other formats with
/// OpenCV.
pub fn read_gray(path: &Path) -> Result<Mat> {
    if !path.is_file() {
        bail!("{}: no such file", path.display());
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if matches!(ext.as_str(), "jpg" | "jpeg") {
        // libjpeg-turbo straight to the luma plane (no colour decoding at all), into the
        // matrix's own buffer.
        return crate::io::jpeg::read_gray_mat(path);
    }
    if ext == "png" {
        let img = image::open(path)
            .map_err(|e| anyhow!("{}: cannot read as an image: {e}", path.display()))?;
        let g = img.into_luma8();
        let (w, h) = g.dimensions();
        if w == 0 || h == 0 {
            bail!("{}: empty image", path.display());
        }
        return Ok(Mat::from_slice(g.as_raw())?
            .reshape(1, h as i32)?
            .try_clone()?);
    }
    let m = imgcodecs::imread(
        path.to_string_lossy().to_string(),
        imgcodecs::IMREAD_GRAYSCALE,
    )
    .map_err(|e| anyhow!("{}: cannot read as an image: {}", path.display(), e.message))?;
    if m.empty() {
        bail!(
            "{}: cannot read as an image (unknown format or corrupt file)",
            path.display()
        );
    }
    Ok(m)
}
