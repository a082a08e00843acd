//! The covariances of what a calibration and a floor frame estimate, from their fits'
//! Jacobians (OpenCV's projectPoints gives d(image points)/d(extrinsics, intrinsics)).
//!
//! - The intrinsics [fx, fy, cx, cy, distortion coefficients...] of a calibration: the
//!   normal matrix J^T J of all views' corners over the intrinsics and every view's 6
//!   extrinsics, the intrinsics' marginal block of its inverse (the Schur complement of
//!   the extrinsics), times sigma² = sum of squared residuals / (2 N - parameters). Fixed
//!   parameters (k3 = 0) have zero rows and columns.
//! - The floor frame's pose (a small rotation in the camera frame, R' = exp(\[d\]x) R, and
//!   the translation of floor -> camera) from the
//!   sheet's corners: sigma² (J_p^T J_p)^-1, sigma² the same residual variance; and its
//!   sensitivity to the intrinsics, d(pose)/d(intrinsics) = -(J_p^T J_p)^-1 J_p^T J_i
//!   (the floor frame re-solved from the same corners with other intrinsics), which the
//!   uncertainty of a floor position needs: an error of the intrinsics is partly
//!   compensated by the floor frame solved with them.
//!
//! Pinhole models (standard, rational) only: OpenCV 4.6 gives no such Jacobian for the
//! fisheye model, whose covariances are absent.

use crate::model::camera::{mat_to_vec, Camera, LensModel};
use anyhow::Result;
use nalgebra::{DMatrix, SMatrix};
use opencv::core::{Mat, Point2f, Point3f, Vector};
use opencv::prelude::*;

/// Jacobian of the projections of `obj` (posed by `rvec`, `tvec`) through `cam`: rows
/// 2 per point (u, v), columns [rvec 3, tvec 3, fx, fy, cx, cy, dist...]; and the
/// residuals projection - `img` (px), interleaved.
pub fn projection_jacobian(
    cam: &Camera,
    obj: &Vector<Point3f>,
    img: &Vector<Point2f>,
    rvec: &Mat,
    tvec: &Mat,
) -> Result<(DMatrix<f64>, Vec<f64>)> {
    let mut proj = Vector::<Point2f>::new();
    let mut jac = Mat::default();
    opencv::calib3d::project_points(
        obj,
        rvec,
        tvec,
        &cam.camera_matrix()?,
        &cam.dist_coeffs()?,
        &mut proj,
        &mut jac,
        0.0,
    )?;
    let (rows, cols) = (jac.rows() as usize, jac.cols() as usize);
    let v = mat_to_vec(&jac);
    let j = DMatrix::from_row_slice(rows, cols, &v);
    let mut res = Vec::with_capacity(rows);
    for (p, q) in proj.iter().zip(img.iter()) {
        res.push((p.x - q.x) as f64);
        res.push((p.y - q.y) as f64);
    }
    // Only the distortion coefficients the camera has (OpenCV may add columns for more).
    let keep = 10 + cam.dist.len();
    Ok((j.columns(0, keep.min(cols)).into_owned(), res))
}

/// Which intrinsics [fx, fy, cx, cy, dist...] a calibration fitted: all but k3 when it
/// was fixed at 0.
pub fn free_intrinsics(cam: &Camera, fix_k3: bool) -> Vec<bool> {
    (0..4 + cam.dist.len())
        .map(|i| !(fix_k3 && i == 8 && cam.model != LensModel::Fisheye))
        .collect()
}

/// The covariance of the intrinsics [fx, fy, cx, cy, dist...] of a calibration from its
/// views (`views`: object points, image points, rvec, tvec of each, with the final
/// intrinsics `cam`), `free` the fitted parameters. `None` for the fisheye model or a
/// singular normal matrix.
pub fn intrinsics_covariance(
    cam: &Camera,
    views: &[(Vector<Point3f>, Vector<Point2f>, Mat, Mat)],
    free: &[bool],
) -> Result<Option<DMatrix<f64>>> {
    if cam.model == LensModel::Fisheye {
        return Ok(None);
    }
    let idx: Vec<usize> = (0..free.len()).filter(|&i| free[i]).collect();
    let p = idx.len();
    let mut schur = DMatrix::<f64>::zeros(p, p);
    let (mut ss, mut n_obs) = (0.0, 0usize);
    for (obj, img, rvec, tvec) in views {
        let (j, res) = projection_jacobian(cam, obj, img, rvec, tvec)?;
        let je = j.columns(0, 6).into_owned();
        let ji = DMatrix::from_fn(j.nrows(), p, |r, c| j[(r, 6 + idx[c])]);
        let a = ji.transpose() * &ji;
        let b = ji.transpose() * &je;
        let c: SMatrix<f64, 6, 6> = (je.transpose() * &je).fixed_view::<6, 6>(0, 0).into_owned();
        let Some(ci) = c.try_inverse() else {
            return Ok(None);
        };
        let ci = DMatrix::from_column_slice(6, 6, ci.as_slice());
        schur += a - &b * ci * b.transpose();
        ss += res.iter().map(|r| r * r).sum::<f64>();
        n_obs += res.len();
    }
    let dof = n_obs as f64 - (p + 6 * views.len()) as f64;
    if dof <= 0.0 {
        return Ok(None);
    }
    let Some(inv) = schur.try_inverse() else {
        return Ok(None);
    };
    let var = ss / dof;
    let n = free.len();
    let mut cov = DMatrix::<f64>::zeros(n, n);
    for (a, &ia) in idx.iter().enumerate() {
        for (b, &ib) in idx.iter().enumerate() {
            cov[(ia, ib)] = var * inv[(a, b)];
        }
    }
    Ok(Some(cov))
}

/// The Jacobian (2 per point, 6 columns) of the projections of `obj` over the pose's
/// local parameters: a small rotation d applied in the camera frame, R' = exp(\[d\]x) R, and
/// the translation t of floor -> camera. Unlike the rotation vector, this has no branch
/// where the camera looks straight down (rotation angle near 180 deg). Central
/// differences of 1e-6 rad and m.
pub fn local_pose_jacobian(
    cam: &Camera,
    obj: &Vector<Point3f>,
    rvec: &Mat,
    tvec: &Mat,
) -> Result<DMatrix<f64>> {
    let mut rm = Mat::default();
    opencv::calib3d::rodrigues(rvec, &mut rm, &mut opencv::core::no_array())?;
    let r = nalgebra::Matrix3::from_row_slice(&mat_to_vec(&rm));
    let tv = mat_to_vec(tvec);
    let t = nalgebra::Vector3::new(tv[0], tv[1], tv[2]);
    let project = |r: &nalgebra::Matrix3<f64>, t: &nalgebra::Vector3<f64>| -> Vec<f64> {
        obj.iter()
            .flat_map(|o| {
                let p = r * nalgebra::Vector3::new(o.x as f64, o.y as f64, o.z as f64) + t;
                let (u, v) = cam.project_camera_point(&p);
                [u, v]
            })
            .collect()
    };
    let h = 1e-6;
    let mut j = DMatrix::<f64>::zeros(2 * obj.len(), 6);
    for k in 0..6 {
        let moved = |s: f64| {
            let mut d = nalgebra::Vector3::zeros();
            if k < 3 {
                d[k] = s;
                let rr = nalgebra::Rotation3::from_scaled_axis(d).into_inner() * r;
                project(&rr, &t)
            } else {
                d[k - 3] = s;
                project(&r, &(t + d))
            }
        };
        let (a, b) = (moved(h), moved(-h));
        for i in 0..a.len() {
            j[(i, k)] = (a[i] - b[i]) / (2.0 * h);
        }
    }
    Ok(j)
}

/// The floor frame's pose covariance (6 x 6 over the local rotation and the translation
/// of floor -> camera, see [`local_pose_jacobian`]) and its
/// sensitivity to the intrinsics (6 x (4 + dist)), from the sheet's points `obj`, `img`
/// at the solved pose, with the pixel noise `noise_px` (per coordinate), or, when `None`,
/// the residuals' (sum of squares / (2 N - 6)). `None` for the fisheye model or a
/// degenerate set of points.
pub fn floor_pose_covariance(
    cam: &Camera,
    obj: &Vector<Point3f>,
    img: &Vector<Point2f>,
    pose: (&Mat, &Mat),
    noise_px: Option<f64>,
) -> Result<Option<(SMatrix<f64, 6, 6>, DMatrix<f64>)>> {
    let (rvec, tvec) = pose;
    if cam.model == LensModel::Fisheye {
        return Ok(None);
    }
    let (j, res) = projection_jacobian(cam, obj, img, rvec, tvec)?;
    let dof = res.len() as f64 - 6.0;
    if dof <= 0.0 {
        return Ok(None);
    }
    let je = local_pose_jacobian(cam, obj, rvec, tvec)?;
    let ji = j.columns(6, j.ncols() - 6).into_owned();
    let n: SMatrix<f64, 6, 6> = (je.transpose() * &je).fixed_view::<6, 6>(0, 0).into_owned();
    let Some(ni) = n.try_inverse() else {
        return Ok(None);
    };
    let var = match noise_px {
        Some(s) => s * s,
        None => res.iter().map(|r| r * r).sum::<f64>() / dof,
    };
    let nid = DMatrix::from_column_slice(6, 6, ni.as_slice());
    let sens = -(nid * je.transpose() * ji);
    Ok(Some((ni * var, sens)))
}
