//! How far a calibration can be trusted: the k-fold held-out error (views posed with
//! intrinsics fitted without them), the coverage of the image by corners, whether a
//! high-order coefficient is constrained, and the warnings an expert would give.

use crate::calib::fit::{criteria, fit, image_points, object_points, sq_err, Fit};
use crate::calib::views::View;
use crate::calib::{CalibOptions, CalibReport};
use crate::model::camera::{Camera, LensModel};
use crate::model::targets::board::BoardSpec;
use anyhow::Result;
use opencv::calib3d;
use opencv::core::{self, Mat, Point2f, Size, Vector};
use opencv::prelude::*;

/// RMS (px) of the held-out views' residuals over `opts.folds` folds: each fold posed
/// with the intrinsics fitted (from `full`) without it.
pub(crate) fn holdout_rms(
    spec: &BoardSpec,
    used: &[&View],
    size: Size,
    opts: &CalibOptions,
    full: &Fit,
) -> Result<f64> {
    let k = opts.folds;
    // Sequential: each fit's linear algebra (LAPACK/BLAS) already uses the cores, and two
    // fits side by side would fight over them.
    let results: Vec<Result<(f64, usize)>> = (0..k)
        .map(|fold| {
            let train: Vec<&View> = used
                .iter()
                .enumerate()
                .filter(|(i, _)| i % k != fold)
                .map(|(_, v)| *v)
                .collect();
            let test: Vec<&View> = used
                .iter()
                .enumerate()
                .filter(|(i, _)| i % k == fold)
                .map(|(_, v)| *v)
                .collect();
            let f = fit(spec, &train, size, opts, Some(full))?;
            let (mut se, mut n) = (0.0, 0usize);
            for v in test {
                let (s, m) = pose_residual(spec, v, &f, opts.model)?;
                se += s;
                n += m;
            }
            Ok((se, n))
        })
        .collect();
    let (mut se, mut n) = (0.0, 0usize);
    for r in results {
        let (s, m) = r?;
        se += s;
        n += m;
    }
    Ok((se / n.max(1) as f64).sqrt())
}

/// Squared residual sum of one view posed with fixed intrinsics.
fn pose_residual(spec: &BoardSpec, v: &View, f: &Fit, model: LensModel) -> Result<(f64, usize)> {
    let obj = object_points(spec, v);
    let img = image_points(v);
    let mut rvec = Mat::default();
    let mut tvec = Mat::default();
    let mut proj = Vector::<Point2f>::new();
    if model == LensModel::Fisheye {
        let mut und = Vector::<Point2f>::new();
        let eye = Mat::eye(3, 3, core::CV_64F)?.to_mat()?;
        calib3d::fisheye_undistort_points(
            &img,
            &mut und,
            &f.k,
            &f.d,
            &core::no_array(),
            &eye,
            criteria()?,
        )?;
        calib3d::solve_pnp(
            &obj,
            &und,
            &eye,
            &core::no_array(),
            &mut rvec,
            &mut tvec,
            false,
            calib3d::SOLVEPNP_ITERATIVE,
        )?;
        calib3d::fisheye_project_points_vec(
            &obj,
            &mut proj,
            &rvec,
            &tvec,
            &f.k,
            &f.d,
            0.0,
            &mut core::no_array(),
        )?;
    } else {
        calib3d::solve_pnp(
            &obj,
            &img,
            &f.k,
            &f.d,
            &mut rvec,
            &mut tvec,
            false,
            calib3d::SOLVEPNP_ITERATIVE,
        )?;
        calib3d::project_points(
            &obj,
            &rvec,
            &tvec,
            &f.k,
            &f.d,
            &mut proj,
            &mut core::no_array(),
            0.0,
        )?;
    }
    Ok(sq_err(&proj, &img))
}

/// Share of the cells of a `nx` x `ny` grid over the image that hold at least one corner.
pub fn coverage(views: &[&View], size: Size, nx: usize, ny: usize) -> f64 {
    let mut cells = vec![false; nx * ny];
    for v in views {
        for &(x, y) in &v.corners_px {
            let i = ((x as f64 / size.width as f64 * nx as f64) as usize).min(nx - 1);
            let j = ((y as f64 / size.height as f64 * ny as f64) as usize).min(ny - 1);
            cells[j * nx + i] = true;
        }
    }
    cells.iter().filter(|c| **c).count() as f64 / cells.len() as f64
}

/// A high-order coefficient is unconstrained when its standard deviation is large
/// against its value, or when it is implausibly large.
pub(crate) fn k3_unconstrained(v: f64, sd: Option<f64>) -> bool {
    match sd {
        Some(sd) => sd > 0.5 * v.abs().max(0.05) || v.abs() > 5.0,
        None => v.abs() > 5.0,
    }
}

/// What a calibration expert would point out about the camera and its report: coverage,
/// too few views, aspect ratio, principal point, unconstrained high-order coefficients,
/// over-fitting, a high RMS.
pub(crate) fn expert_warnings(cam: &Camera, r: &CalibReport, opts: &CalibOptions) -> Vec<String> {
    let mut w = Vec::new();
    if r.coverage < 0.6 {
        w.push(format!(
            "poor coverage: corners reach only {:.0} % of the image; add views with the board near the image edges and corners",
            100.0 * r.coverage
        ));
    }
    if r.views_used < 12 {
        w.push(format!(
            "only {} views used; 20 or more at varied tilts give stable intrinsics",
            r.views_used
        ));
    }
    let aspect = cam.fx / cam.fy;
    if (aspect - 1.0).abs() > 0.02 {
        w.push(format!("aspect ratio fx/fy = {aspect:.3} is far from 1 (square pixels expected): the calibration is probably wrong"));
    }
    if (cam.cx - cam.width as f64 / 2.0).abs() > 0.1 * cam.width as f64
        || (cam.cy - cam.height as f64 / 2.0).abs() > 0.1 * cam.height as f64
    {
        w.push(format!(
            "principal point ({:.1}, {:.1}) is far from the image centre",
            cam.cx, cam.cy
        ));
    }
    w.extend(high_order_warnings(cam, r, opts));
    if let Some(h) = r.holdout_rms_px {
        if h > 1.5 * r.rms_px && h > r.rms_px + 0.1 {
            w.push(format!(
                "held-out error {h:.3} px is much larger than the fit's {:.3} px: the model over-fits these views",
                r.rms_px
            ));
        }
    }
    if r.rms_px > 1.0 {
        w.push(format!(
            "RMS {:.2} px is high for a ChArUco calibration (0.1-0.5 px is typical)",
            r.rms_px
        ));
    }
    w
}

/// A warning for each high-order distortion coefficient the views do not constrain
/// (k3 of the standard model only when it was free).
fn high_order_warnings(cam: &Camera, r: &CalibReport, opts: &CalibOptions) -> Vec<String> {
    let names: &[&str] = match cam.model {
        LensModel::Fisheye => &["k1", "k2", "k3", "k4"],
        _ => &["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"],
    };
    let high_order: &[usize] = match cam.model {
        LensModel::Fisheye => &[2, 3],
        LensModel::Standard => &[1, 4],
        LensModel::Rational => &[1, 4, 5, 6, 7],
    };
    let mut w = Vec::new();
    for &i in high_order {
        let Some(&v) = cam.dist.get(i) else { continue };
        if cam.model == LensModel::Standard && i == 4 && opts.fix_k3 {
            continue;
        }
        let sd = r
            .std_intrinsics
            .as_ref()
            .and_then(|s| s.dist.get(i).copied());
        if k3_unconstrained(v, sd) {
            let sd_txt = sd.map(|s| format!(" +- {s:.3}")).unwrap_or_default();
            let hint = if cam.model == LensModel::Standard && i == 4 {
                "; refit with --fix-k3"
            } else {
                "; use a simpler model"
            };
            w.push(format!(
                "{} = {v:.3}{sd_txt} is not constrained by these views (it trades off against the lower orders at the image edge){hint}, or add views near the image corners",
                names[i]
            ));
        }
    }
    w
}
