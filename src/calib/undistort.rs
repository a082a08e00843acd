//! Whole-image undistortion for users (viewing, figures like the paper's Fig. 16). The
//! measurement path never undistorts frames: it undistorts only detected corner points.

use crate::io::media::Input;
use crate::io::video::VideoReader;
use crate::model::camera::{Camera, LensModel};
use anyhow::{anyhow, bail, Result};
use opencv::core::{self, Mat, Size};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};
use std::path::{Path, PathBuf};

/// Pixel maps that undistort a whole frame of `camera` into an image of the same size.
pub struct UndistortMaps {
    map1: Mat,
    map2: Mat,
    /// The camera matrix of the undistorted image.
    pub new_camera_matrix: Mat,
}

impl UndistortMaps {
    /// Builds the maps. `alpha` as in OpenCV's getOptimalNewCameraMatrix: 0 keeps only
    /// valid pixels (zoomed in), 1 keeps every source pixel (black borders). For the
    /// fisheye model it is the `balance` of estimateNewCameraMatrixForUndistortRectify.
    pub fn new(cam: &Camera, alpha: f64) -> Result<UndistortMaps> {
        if !(0.0..=1.0).contains(&alpha) {
            bail!("--alpha must be between 0 and 1, got {alpha}");
        }
        let k = cam.camera_matrix()?;
        let d = cam.dist_coeffs()?;
        let size = Size::new(cam.width as i32, cam.height as i32);
        let mut map1 = Mat::default();
        let mut map2 = Mat::default();
        let eye = Mat::eye(3, 3, core::CV_64F)?.to_mat()?;
        let new_k = if cam.model == LensModel::Fisheye {
            let mut nk = Mat::default();
            calib3d::estimate_new_camera_matrix_for_undistort_rectify(
                &k, &d, size, &eye, &mut nk, alpha, size, 1.0,
            )?;
            calib3d::fisheye_init_undistort_rectify_map(
                &k,
                &d,
                &eye,
                &nk,
                size,
                core::CV_16SC2,
                &mut map1,
                &mut map2,
            )?;
            nk
        } else {
            let mut roi = core::Rect::default();
            let nk = calib3d::get_optimal_new_camera_matrix(
                &k,
                &d,
                size,
                alpha,
                size,
                Some(&mut roi),
                false,
            )?;
            calib3d::init_undistort_rectify_map(
                &k,
                &d,
                &eye,
                &nk,
                size,
                core::CV_16SC2,
                &mut map1,
                &mut map2,
            )?;
            nk
        };
        Ok(UndistortMaps {
            map1,
            map2,
            new_camera_matrix: new_k,
        })
    }

    /// Undistorts one frame.
    pub fn apply(&self, src: &Mat, dst: &mut Mat) -> Result<()> {
        imgproc::remap(
            src,
            dst,
            &self.map1,
            &self.map2,
            imgproc::INTER_LINEAR,
            core::BORDER_CONSTANT,
            core::Scalar::all(0.0),
        )?;
        Ok(())
    }
}

/// Undistorts every input (images and videos) into `out_dir` through the output set,
/// keeping file names; returns the written paths. Images keep their format (8 bits a
/// channel); videos are written as colour Motion JPEG in Matroska (quality 95) with the
/// source's time stamps.
///
/// Damaged input (a JPEG libjpeg-turbo warns about, a video with decoding errors or
/// damaged frames, or one that ends before its announced length) is a warning on stderr
/// naming the file, and its copy is made as read; under `strict` it is an error (and the
/// set, never committed, writes nothing).
pub fn undistort_inputs(
    set: &crate::io::OutputSet,
    cam: &Camera,
    inputs: &[Input],
    out_dir: &Path,
    alpha: f64,
    strict: bool,
) -> Result<Vec<PathBuf>> {
    let maps = UndistortMaps::new(cam, alpha)?;
    let mut written = Vec::new();
    for inp in inputs {
        match inp {
            Input::Image(p) => {
                announce_damage(p, &image_problems(p)?, strict)?;
                let src = crate::io::media::read_image(p)?;
                check_size(cam, (src.cols() as usize, src.rows() as usize), p)?;
                let mut dst = Mat::default();
                maps.apply(&src, &mut dst)?;
                let out = output_path(inp, out_dir)?;
                crate::io::media::write_image_noted(set, &out, &dst, 95, Some(COPY_NOTE))?;
                written.push(out);
            }
            Input::Video(p) => {
                let out = output_path(inp, out_dir)?;
                let problems = undistort_video(set, cam, &maps, p, &out)?;
                announce_damage(p, &problems, strict)?;
                written.push(out);
            }
        }
    }
    Ok(written)
}

/// The note every undistorted copy carries (a PNG text chunk, a JPEG comment, a
/// Matroska tag): how `undistort` tells a copy it wrote, which it may replace, from a file
/// it did not write.
pub const COPY_NOTE: &str = "omnitrack undistort: an undistorted copy";

/// Whether `p` is an undistorted copy omnitrack wrote (it carries [`COPY_NOTE`]).
pub fn is_undistorted_copy(p: &Path) -> bool {
    let mkv = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("mkv"));
    let note = if mkv {
        crate::io::mkv::note_of(p)
    } else {
        crate::io::media::image_note(p)
    };
    note.as_deref() == Some(COPY_NOTE)
}

/// Where the undistorted copy of `input` goes in `out_dir`: a PNG or JPEG image under
/// its own name, another image as `<stem>.png`, a video as `<stem>.mkv`.
pub fn output_path(input: &Input, out_dir: &Path) -> Result<PathBuf> {
    let (p, video) = match input {
        Input::Image(p) => (p, false),
        Input::Video(p) => (p, true),
    };
    let out = out_dir.join(file_name(p)?);
    let ext = out
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    Ok(match (video, ext.as_str()) {
        (true, _) => out.with_extension("mkv"),
        (false, "png" | "jpg" | "jpeg") => out,
        (false, _) => out.with_extension("png"),
    })
}

/// A damaged input's problems: under `strict` an error naming the file, else one warning
/// line on stderr.
fn announce_damage(p: &Path, problems: &[String], strict: bool) -> Result<()> {
    if problems.is_empty() {
        return Ok(());
    }
    if strict {
        bail!(
            "{}: {} (--strict: nothing written)",
            p.display(),
            problems.join("; ")
        );
    }
    eprintln!(
        "omnitrack: warning: {}: {}; its undistorted copy shows the damage as read",
        p.display(),
        problems.join("; ")
    );
    Ok(())
}

/// What is wrong with an image file: for a JPEG, what libjpeg-turbo reports decoding it
/// ([`crate::io::jpeg::damage_of`]: a truncated file, corrupt entropy-coded data).
fn image_problems(p: &Path) -> Result<Vec<String>> {
    let jpeg = p
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("jpg") || e.eq_ignore_ascii_case("jpeg"));
    if !jpeg {
        return Ok(Vec::new());
    }
    let data = std::fs::read(p).map_err(|e| anyhow!("{}: cannot read: {e}", p.display()))?;
    Ok(crate::io::jpeg::damage_of(&data)
        .map(|d| format!("damaged image ({d})"))
        .into_iter()
        .collect())
}

/// A video's reading problems after reading `frames` frames (`damaged` of them flagged by
/// the decoder), the last at `last_s` after the first: reading stopped, decoding errors or
/// damaged frames, fewer frames or a shorter length than the container announced.
fn video_problems(r: &VideoReader, frames: usize, damaged: usize, last_s: f64) -> Vec<String> {
    let mut v = Vec::new();
    let announced = r.frames_announced();
    let duration = r.duration_s();
    if let Some(s) = r.stop_reason() {
        v.push(format!("reading stopped at frame {frames}: {s}"));
    } else if announced > 0 && frames + 1 < announced {
        v.push(format!(
            "video ended at frame {frames} of {announced} announced (truncated or corrupt)"
        ));
    } else if announced == 0
        && duration > 0.0
        && r.nominal_fps().is_some_and(|f| last_s + 2.5 / f < duration)
    {
        v.push(format!(
            "video ended at {last_s:.3} s of {duration:.3} s announced (truncated or corrupt)"
        ));
    }
    if r.decode_errors() > 0 || damaged > 0 {
        v.push(format!(
            "{} decoding errors, {damaged} damaged frames",
            r.decode_errors()
        ));
    }
    v
}

/// One video undistorted into `out` (see [`undistort_inputs`]); returns its reading
/// problems ([`video_problems`]).
fn undistort_video(
    set: &crate::io::OutputSet,
    cam: &Camera,
    maps: &UndistortMaps,
    p: &Path,
    out: &Path,
) -> Result<Vec<String>> {
    let mut reader = VideoReader::open(p)?;
    let fps = reader.nominal_fps().unwrap_or(30.0);
    let (w, h) = reader.size();
    check_size(cam, (w, h), p)?;
    let mut writer =
        crate::io::mkv::MjpegWriter::create_noted(set, out, (w, h), fps, 95, false, COPY_NOTE)?;
    let mut frame =
        Mat::new_rows_cols_with_default(h as i32, w as i32, core::CV_8UC3, core::Scalar::all(0.0))?;
    let mut dst = Mat::default();
    let mut last_ms = None;
    let mut first_s = None;
    let (mut frames, mut damaged) = (0, 0);
    while let Some(info) = reader.next_frame()? {
        frames += 1;
        damaged += usize::from(info.damaged);
        // Colour output: this is the one place frames are converted to BGR.
        let bgr = reader.bgr()?;
        let rows = frame.data_bytes_mut()?;
        for (r, row) in rows.chunks_exact_mut(w * 3).enumerate() {
            let s = r * bgr.stride;
            row.copy_from_slice(&bgr.data[s..s + w * 3]);
        }
        maps.apply(&frame, &mut dst)?;
        let nominal_ms = (info.index as f64 * 1000.0 / fps).round() as i64;
        let stamp_ms = info.pts_s.map_or(nominal_ms, |t| {
            let t0 = *first_s.get_or_insert(t);
            ((t - t0) * 1000.0).round() as i64
        });
        // Stamps strictly increase in the file; a repeated millisecond moves on by one.
        let stamp_ms = last_ms.map_or(stamp_ms, |l: i64| stamp_ms.max(l + 1));
        writer.write_frame(dst.data_bytes()?, stamp_ms)?;
        last_ms = Some(stamp_ms);
    }
    let Some(last_ms) = last_ms else {
        bail!("{}: no frame could be decoded", p.display());
    };
    writer.finish()?;
    Ok(video_problems(
        &reader,
        frames,
        damaged,
        last_ms as f64 / 1000.0,
    ))
}

/// Errors when an image of `(w, h)` px from `p` is not the size `cam` was calibrated at.
fn check_size(cam: &Camera, (w, h): (usize, usize), p: &Path) -> Result<()> {
    let dims = (w as u32, h as u32);
    crate::model::stand::check_size(cam, &p.display().to_string(), "image", dims)
}

fn file_name(p: &Path) -> Result<&std::ffi::OsStr> {
    p.file_name()
        .ok_or_else(|| anyhow!("{}: not a file name", p.display()))
}
