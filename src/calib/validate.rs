//! How far a calibration can be trusted: the k-fold held-out error (views posed with
//! intrinsics fitted without them), the coverage of the image by corners, whether a
//! high-order coefficient is constrained, and the warnings an expert would give.

use crate::calib::fit::{
    criteria, first_fit, image_points, object_points, sq_err, Fit, FitOutputs,
};
use crate::calib::views::View;
use crate::calib::{CalibOptions, CalibReport};
use crate::model::camera::{Camera, LensModel};
use crate::model::targets::board::BoardSpec;
use anyhow::Result;
use opencv::calib3d;
use opencv::core::{self, Mat, Point2f, Size, Vector};
use opencv::prelude::*;
use rayon::prelude::*;

/// RMS (px) of the held-out views' residuals over `opts.folds` folds (view i is in fold
/// i mod folds): each fold's views posed with the intrinsics fitted without them. Each
/// fold is fitted from scratch from its training views alone, as the full fit is made
/// ([`first_fit`]: a fit of a dozen of them, then all of them from there), never from
/// the fit of all views, which has seen the held-out ones: started there, a capped
/// optimisation stays near it and the held-out error comes out too small. None when no
/// held-out corner was posed.
pub(crate) fn holdout_rms(
    spec: &BoardSpec,
    used: &[&View],
    size: Size,
    opts: &CalibOptions,
) -> Result<Option<f64>> {
    let (mut se, mut n) = (0.0, 0usize);
    for (s, m) in fold_errors(spec, used, size, opts)? {
        se += s;
        n += m;
    }
    Ok((n > 0).then(|| (se / n as f64).sqrt()))
}

/// Per fold of [`holdout_rms`]: the squared residual sum of its held-out views posed with
/// the intrinsics fitted from scratch on the other views, and the number of residuals.
fn fold_errors(
    spec: &BoardSpec,
    used: &[&View],
    size: Size,
    opts: &CalibOptions,
) -> Result<Vec<(f64, usize)>> {
    let k = opts.folds;
    // In parallel: each fold's fit runs on one core (BLAS single-threaded, see
    // `calibrate_views`), and only its intrinsics are computed.
    let results: Vec<Result<(f64, usize)>> = (0..k)
        .into_par_iter()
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
            let f = first_fit(spec, &train, size, opts, FitOutputs::Intrinsics)?;
            let (mut se, mut n) = (0.0, 0usize);
            for v in test {
                let (s, m) = pose_residual(spec, v, &f, opts.model)?;
                se += s;
                n += m;
            }
            Ok((se, n))
        })
        .collect();
    results.into_iter().collect()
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
            "only {} views used; 40 or more at varied tilts, reaching the image corners, give stable intrinsics",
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::fit::fit;
    use nalgebra::{Rotation3, Vector3};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A view of the board (its corner grid centred) at `t` (m, camera frame), tilted by
    /// `tilt` (roll, pitch, yaw, deg), through a camera with k1 = -0.3, corners with 0.05 px
    /// of Gaussian noise; corners outside the 1280 x 720 image are dropped.
    fn view(spec: &BoardSpec, t: [f64; 3], tilt: [f64; 3], rng: &mut rand::rngs::StdRng) -> View {
        let cam = Camera {
            width: 1280,
            height: 720,
            fx: 900.0,
            fy: 900.0,
            cx: 640.0,
            cy: 360.0,
            dist: vec![-0.30, 0.12, 0.0005, -0.0005, -0.03],
            model: LensModel::Standard,
            rms_px: 0.0,
            intrinsics_cov: None,
            readout_s: 0.0,
        };
        let [a, b, c] = tilt.map(f64::to_radians);
        let r = Rotation3::from_euler_angles(a, b, c);
        let w = (spec.squares_x - 1) as f64 * spec.square_m;
        let h = (spec.squares_y - 1) as f64 * spec.square_m;
        let noise = Normal::new(0.0, 0.05).unwrap();
        let (mut ids, mut corners_px) = (Vec::new(), Vec::new());
        for id in 0..spec.n_corners() {
            let (x, y) = spec.corner_m(id);
            let p = r * Vector3::new(
                x - spec.square_m - w / 2.0,
                y - spec.square_m - h / 2.0,
                0.0,
            ) + Vector3::from(t);
            let (u, v) = cam.project_camera_point(&p);
            let (u, v) = (u + noise.sample(rng), v + noise.sample(rng));
            if u > 2.0 && v > 2.0 && u < 1277.0 && v < 717.0 {
                ids.push(id as i32);
                corners_px.push((u as f32, v as f32));
            }
        }
        View {
            name: format!("{t:?}"),
            ids,
            corners_px,
            markers: 31,
        }
    }

    /// Each fold's held-out error is that of a fit that never saw the fold: the same as a
    /// fold fitted from OpenCV's own initialisation. The set: ten views near the image
    /// centre and one near its corner, unlike the others (fold 0 holds it out), with the
    /// 8-coefficient rational model that the central views leave loose. The old warm start
    /// from the fit of all views (the corner view included) stopped within 30 iterations
    /// near it: fold 0's held-out RMS 13.6 px instead of 19.8 px.
    #[test]
    fn held_out_folds_are_fitted_without_the_views_they_hold_out() {
        let spec = BoardSpec::load(std::path::Path::new("calib/board.toml")).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut views: Vec<View> = (0..10)
            .map(|k| {
                let a = k as f64;
                let t = [
                    0.08 * (a * 1.3).sin(),
                    0.05 * (a * 0.7).cos(),
                    1.6 + 0.1 * (a * 0.9).sin(),
                ];
                let tilt = [25.0 * (a * 1.1).sin(), 25.0 * (a * 0.6).cos(), 10.0 * a];
                view(&spec, t, tilt, &mut rng)
            })
            .collect();
        views.push(view(&spec, [0.42, 0.24, 0.9], [10.0, -20.0, 5.0], &mut rng));
        assert!(views[10].ids.len() >= 40);
        let used: Vec<&View> = views.iter().collect();
        let size = Size::new(1280, 720);
        let opts = CalibOptions {
            model: LensModel::Rational,
            auto_fix_k3: false,
            ..CalibOptions::default()
        };
        let folds = fold_errors(&spec, &used, size, &opts).unwrap();
        assert_eq!(folds.len(), opts.folds);
        for (fold, &(se, n)) in folds.iter().enumerate() {
            let train: Vec<&View> = (0..used.len())
                .filter(|i| i % opts.folds != fold)
                .map(|i| used[i])
                .collect();
            let scratch = fit(&spec, &train, size, &opts, None, FitOutputs::Full).unwrap();
            let (mut se_ref, mut n_ref) = (0.0, 0usize);
            for i in (0..used.len()).filter(|i| i % opts.folds == fold) {
                let (s, m) = pose_residual(&spec, used[i], &scratch, opts.model).unwrap();
                se_ref += s;
                n_ref += m;
            }
            let (held, held_ref) = ((se / n as f64).sqrt(), (se_ref / n_ref as f64).sqrt());
            eprintln!("fold {fold}: held-out {held:.5} px, from scratch {held_ref:.5} px, training {:.5} px", scratch.rms);
            assert_eq!(n, n_ref);
            assert!(
                (held - held_ref).abs() <= 1e-6 * held_ref.max(1.0),
                "fold {fold}: held-out {held} px, a fit from scratch gives {held_ref} px"
            );
            if fold == 0 {
                // The corner view, held out, is far worse than the views the fold fits.
                assert!(held > 10.0 * scratch.rms, "{held} vs {}", scratch.rms);
            }
        }
        let total = holdout_rms(&spec, &used, size, &opts).unwrap().unwrap();
        let (se, n) = folds.iter().fold((0.0, 0), |a, f| (a.0 + f.0, a.1 + f.1));
        assert!((total - (se / n as f64).sqrt()).abs() < 1e-12);
    }
}
