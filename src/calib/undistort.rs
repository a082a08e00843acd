//! Whole-image undistortion for users (viewing, figures like the paper's Fig. 16). The
//! measurement path never undistorts frames: it undistorts only detected corner points.

use crate::io::media::Input;
use crate::io::video::VideoReader;
use crate::model::camera::{Camera, LensModel};
use anyhow::{anyhow, bail, Result};
use opencv::core::{self, Mat, Size};
use opencv::prelude::*;
use opencv::{calib3d, imgcodecs, imgproc, videoio};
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

/// Undistorts every input (images and videos) into `out_dir`, keeping file names; returns
/// the written paths. Videos are re-encoded (MPEG-4) at the source frame rate.
pub fn undistort_inputs(
    cam: &Camera,
    inputs: &[Input],
    out_dir: &Path,
    alpha: f64,
) -> Result<Vec<PathBuf>> {
    let maps = UndistortMaps::new(cam, alpha)?;
    let mut written = Vec::new();
    for inp in inputs {
        match inp {
            Input::Image(p) => {
                let src = imgcodecs::imread(
                    p.to_string_lossy().to_string(),
                    imgcodecs::IMREAD_UNCHANGED,
                )?;
                if src.empty() {
                    bail!("{}: cannot read as an image", p.display());
                }
                check_size(cam, &src, p)?;
                let mut dst = Mat::default();
                maps.apply(&src, &mut dst)?;
                let out = out_dir.join(file_name(p)?);
                let tmp = crate::io::temp_path_for(&out)?;
                if !imgcodecs::imwrite(
                    tmp.path().to_string_lossy().to_string(),
                    &dst,
                    &core::Vector::new(),
                )? {
                    bail!("{}: cannot write the image", out.display());
                }
                tmp.commit()?;
                written.push(out);
            }
            Input::Video(p) => {
                let mut reader = VideoReader::open(p)?;
                let fps = reader.nominal_fps().unwrap_or(30.0);
                let out = out_dir.join(file_name(p)?).with_extension("mp4");
                let tmp = crate::io::temp_path_for(&out)?;
                let fourcc = videoio::VideoWriter::fourcc('m', 'p', '4', 'v')?;
                let size = Size::new(cam.width as i32, cam.height as i32);
                let mut writer = videoio::VideoWriter::new(
                    tmp.path().to_string_lossy().to_string(),
                    fourcc,
                    fps,
                    size,
                    true,
                )?;
                if !writer.is_opened()? {
                    bail!("{}: cannot open a video writer", out.display());
                }
                let (w, h) = reader.size();
                let mut frame = Mat::default();
                let mut dst = Mat::default();
                let mut buf = Vec::new();
                let mut n = 0usize;
                while reader.next_frame()?.is_some() {
                    // Colour output: this is the one place frames are converted to BGR.
                    let bgr = reader.bgr()?;
                    buf.resize(w * h * 3, 0);
                    for (r, row) in buf.chunks_exact_mut(w * 3).enumerate() {
                        let s = r * bgr.stride;
                        row.copy_from_slice(&bgr.data[s..s + w * 3]);
                    }
                    let m = Mat::new_rows_cols_with_data(h as i32, (w * 3) as i32, buf.as_slice())?;
                    m.reshape(3, h as i32)?.copy_to(&mut frame)?;
                    check_size(cam, &frame, p)?;
                    maps.apply(&frame, &mut dst)?;
                    writer.write(&dst)?;
                    n += 1;
                }
                writer.release()?;
                if n == 0 {
                    bail!("{}: no frame could be decoded", p.display());
                }
                tmp.commit()?;
                written.push(out);
            }
        }
    }
    Ok(written)
}

fn check_size(cam: &Camera, m: &Mat, p: &Path) -> Result<()> {
    if m.cols() != cam.width as i32 || m.rows() != cam.height as i32 {
        bail!(
            "{}: image is {}x{}, the camera was calibrated at {}x{}",
            p.display(),
            m.cols(),
            m.rows(),
            cam.width,
            cam.height
        );
    }
    Ok(())
}

fn file_name(p: &Path) -> Result<&std::ffi::OsStr> {
    p.file_name()
        .ok_or_else(|| anyhow!("{}: not a file name", p.display()))
}
