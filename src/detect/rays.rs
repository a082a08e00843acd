//! Pixels to normalised rays through OpenCV's iterative point undistortion: the
//! measurement side of the lens model (the simulator inverts the lens model on its own).

use crate::model::camera::{Camera, LensModel};
use anyhow::Result;
use opencv::core::{self, Mat, Point2d, TermCriteria};
use opencv::prelude::*;

/// Undistorts pixel points into normalized coordinates (x = X/Z, y = Y/Z) with OpenCV's
/// iterative point undistortion, run until the reprojection error is below 1e-9 px.
/// For repeated use (every frame) keep a [`PointUndistorter`] instead.
pub fn undistort_to_normalized(
    camera: &Camera,
    pixels: &[Point2d],
    out: &mut Vec<Point2d>,
) -> Result<()> {
    PointUndistorter::new(camera)?.undistort(pixels, out)
}

/// Point undistortion for one camera with its OpenCV matrices built once: the per-frame
/// form of [`undistort_to_normalized`].
pub struct PointUndistorter {
    camera: Camera,
    k: Mat,
    d: Mat,
}

impl PointUndistorter {
    /// An undistorter for `camera`.
    pub fn new(camera: &Camera) -> Result<PointUndistorter> {
        Ok(PointUndistorter {
            camera: camera.clone(),
            k: camera.camera_matrix()?,
            d: camera.dist_coeffs()?,
        })
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Undistorts pixel points into normalized coordinates (converged to 1e-9 px); `out`
    /// is cleared and refilled (no allocation once it has the capacity).
    pub fn undistort(&self, pixels: &[Point2d], out: &mut Vec<Point2d>) -> Result<()> {
        let src = Mat::from_slice(pixels)?;
        let mut dst = Mat::default();
        undistort_points_raw(self.camera.model, &src, &mut dst, &self.k, &self.d)?;
        out.clear();
        out.extend_from_slice(dst.data_typed::<Point2d>()?);
        Ok(())
    }
}

/// Undistorts points (any Point2f/Point2d Mat) into normalized coordinates with OpenCV,
/// iterating to convergence (the default of 5 iterations leaves errors of a tenth of a
/// pixel at the corners of a strongly distorted 4K image).
pub fn undistort_points_raw(
    model: LensModel,
    src: &impl core::ToInputArray,
    dst: &mut Mat,
    k: &Mat,
    d: &Mat,
) -> Result<()> {
    let crit = TermCriteria::new(
        core::TermCriteria_Type::COUNT as i32 + core::TermCriteria_Type::EPS as i32,
        200,
        1e-10,
    )?;
    let none = Mat::default();
    match model {
        LensModel::Fisheye => {
            opencv::calib3d::fisheye_undistort_points(src, dst, k, d, &none, &none, crit)?;
        }
        _ => {
            opencv::calib3d::undistort_points_iter(src, dst, k, d, &none, &none, crit)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::camera::{test_camera_4k as cam, LensModel};

    #[test]
    fn undistortion_inverts_projection_to_1e6_px() {
        for c in [
            cam(
                LensModel::Standard,
                vec![-0.3, 0.09, 0.0005, -0.0003, -0.01],
            ),
            cam(
                LensModel::Rational,
                vec![-0.3, 0.09, 0.0005, -0.0003, -0.01, 0.01, 0.0, 0.0],
            ),
            cam(LensModel::Fisheye, vec![-0.05, 0.01, 0.0, 0.0]),
        ] {
            let mut pts = Vec::new();
            for i in 0..=8 {
                for j in 0..=6 {
                    let (x, y) = (-0.9 + 0.225 * i as f64, -0.5 + 1.0 / 6.0 * j as f64);
                    let (u, v) = c.project_normalized(x, y);
                    pts.push((x, y, Point2d::new(u, v)));
                }
            }
            let px: Vec<Point2d> = pts.iter().map(|p| p.2).collect();
            let mut out = Vec::new();
            undistort_to_normalized(&c, &px, &mut out).unwrap();
            for ((x, y, _), n) in pts.iter().zip(&out) {
                let err_px = ((n.x - x) * c.fx).hypot((n.y - y) * c.fy);
                assert!(err_px < 1e-6, "{:?} at ({x}, {y}): {err_px} px", c.model);
            }
        }
    }
}
