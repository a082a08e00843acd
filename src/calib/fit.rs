//! The calibration fit: OpenCV's calibrateCamera (or fisheye::calibrate) on the detected
//! views, iterative rejection of outlier views, the choice of k3 = 0 when the views do
//! not constrain it, and the camera with its report from the final fit.

use crate::calib::report::calib_report;
use crate::calib::validate::{coverage, expert_warnings, holdout_rms, k3_unconstrained};
use crate::calib::views::{detect_all, RejectedView, View};
use crate::calib::{CalibOptions, CalibReport, Calibration};
use crate::io::media::collect_inputs;
use crate::model::camera::{mat_to_vec, Camera, LensModel};
use crate::model::targets::board::BoardSpec;
use crate::numeric::median;
use anyhow::{anyhow, Result};
use opencv::calib3d;
use opencv::core::{self, Mat, Point2f, Point3f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use std::path::PathBuf;

/// The fewest views a calibration accepts.
pub const MIN_VIEWS: usize = 4;

/// What a fit computes besides the intrinsics and the view poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FitOutputs {
    /// The intrinsics and poses only (a fit that starts another, a held-out fold's fit):
    /// no per-view RMS, no standard deviations, whose inversion of the whole normal matrix
    /// (an SVD over all the views' parameters) costs as much as the rest of a fit.
    Intrinsics,
    /// The per-view RMS and (not for the fisheye model) the standard deviations of the
    /// intrinsics too.
    Full,
}

/// One OpenCV calibration: intrinsics, per-view (empty for [`FitOutputs::Intrinsics`])
/// and overall RMS (px), and (only for [`FitOutputs::Full`], not for the fisheye model)
/// the standard deviations of the intrinsics.
pub(crate) struct Fit {
    pub(crate) k: Mat,
    pub(crate) d: Mat,
    pub(crate) per_view_rms: Vec<f64>,
    pub(crate) rms: f64,
    pub(crate) std_int: Option<Vec<f64>>,
    /// Each view's pose (rotation vector, translation of board -> camera).
    pub(crate) poses: Vec<(Mat, Mat)>,
}

/// The board positions (m) of a view's corners.
pub(crate) fn object_points(spec: &BoardSpec, v: &View) -> Vector<Point3f> {
    v.ids
        .iter()
        .map(|&id| {
            let (x, y) = spec.corner_m(id as usize);
            Point3f::new(x as f32, y as f32, 0.0)
        })
        .collect()
}

/// A view's corner pixels.
pub(crate) fn image_points(v: &View) -> Vector<Point2f> {
    v.corners_px
        .iter()
        .map(|&(x, y)| Point2f::new(x, y))
        .collect()
}

/// Termination of OpenCV's iterations: 30 steps or a change below 1e-9.
pub(crate) fn criteria() -> Result<TermCriteria> {
    Ok(TermCriteria::new(
        core::TermCriteria_Type::COUNT as i32 + core::TermCriteria_Type::EPS as i32,
        30,
        1e-9,
    )?)
}

/// OpenCV runs one fit may take (see [`fit`]).
pub(crate) const MAX_RUNS: usize = 12;

/// A run started from the previous run's result that lowers the RMS by less than this
/// share has found nothing more: the fit has converged.
const CONVERGED_REL: f64 = 1e-5;

/// One calibration of `views`, run to convergence; `guess` (a previous fit on similar
/// views) starts the optimisation from its intrinsics, which saves most iterations;
/// `outputs` says what else it computes.
///
/// OpenCV's Levenberg–Marquardt stops after 30 iterations, or earlier when its damping
/// has grown so large that a step falls below 1e-9 (a stall far from the minimum). From
/// its own start (distortion 0, the principal point at the image centre) a lens as
/// strongly distorted as the stand's (k1 = -0.30) is sometimes left there: of 50
/// calibrations of 16 rendered 960x540 views, 6 ended at 1.2 to 2.3 times the RMS with fx
/// up to 50 % off (tests/calibration.rs). So each run is
/// followed by another from its result (fresh damping, the views re-posed), until one
/// lowers the RMS by less than 1e-5 of it; a fit still improving after [`MAX_RUNS`]
/// runs is refused.
pub(crate) fn fit(
    spec: &BoardSpec,
    views: &[&View],
    size: Size,
    opts: &CalibOptions,
    guess: Option<&Fit>,
    outputs: FitOutputs,
) -> Result<Fit> {
    let mut f = fit_once(spec, views, size, opts, guess, FitOutputs::Intrinsics)?;
    let mut history = vec![f.rms];
    for _ in 1..MAX_RUNS {
        let next = fit_once(spec, views, size, opts, Some(&f), outputs)?;
        history.push(next.rms);
        let converged = next.rms >= f.rms * (1.0 - CONVERGED_REL);
        if next.rms <= f.rms || outputs == FitOutputs::Full {
            f = next;
        }
        if converged {
            return Ok(f);
        }
    }
    let rms: Vec<String> = history.iter().map(|r| format!("{r:.4}")).collect();
    let best = history
        .iter()
        .copied()
        .filter(|r| r.is_finite())
        .fold(f64::INFINITY, f64::min);
    if best > NO_CAMERA_RMS_PX {
        return Err(anyhow!(
            "the calibration did not converge, at an RMS no lens gives ({} px): the views' corners fit no camera; check that the board file's squares_x, squares_y, square and marker sizes and dictionary are the printed board's",
            rms.join(", ")
        ));
    }
    Err(anyhow!(
        "the calibration did not converge: its RMS was still falling after {MAX_RUNS} runs of the optimiser ({} px); the views may not constrain this lens model (more views, or views nearer the image corners)",
        rms.join(", ")
    ))
}

/// One OpenCV calibration of `views` from `guess` (or OpenCV's own start).
fn fit_once(
    spec: &BoardSpec,
    views: &[&View],
    size: Size,
    opts: &CalibOptions,
    guess: Option<&Fit>,
    outputs: FitOutputs,
) -> Result<Fit> {
    let obj: Vector<Vector<Point3f>> = views.iter().map(|v| object_points(spec, v)).collect();
    let img: Vector<Vector<Point2f>> = views.iter().map(|v| image_points(v)).collect();
    let (mut k, mut d) = match guess {
        Some(g) => (g.k.try_clone()?, g.d.try_clone()?),
        None => (Mat::default(), Mat::default()),
    };
    if opts.fix_k3 && opts.model == LensModel::Standard && d.total() >= 5 {
        *d.at_mut::<f64>(4)? = 0.0;
    }
    match opts.model {
        LensModel::Fisheye => {
            if guess.is_none() {
                // OpenCV's own fisheye initialisation fails on good data ("norm_u1 > 0",
                // opencv#23962): start from a pinhole fit of the same views instead.
                let pinhole = CalibOptions {
                    model: LensModel::Standard,
                    fix_k3: true,
                    ..opts.clone()
                };
                k = fit(spec, views, size, &pinhole, None, FitOutputs::Intrinsics)?.k;
                d = Mat::zeros(4, 1, core::CV_64F)?.to_mat()?;
            }
            fit_fisheye(&obj, &img, size, k, d)
        }
        _ => fit_pinhole(&obj, &img, size, opts, (guess.is_some(), outputs), k, d),
    }
}

/// fisheye::calibrate from the intrinsics `k`, `d`; the per-view RMS from reprojecting
/// every view.
fn fit_fisheye(
    obj: &Vector<Vector<Point3f>>,
    img: &Vector<Vector<Point2f>>,
    size: Size,
    mut k: Mat,
    mut d: Mat,
) -> Result<Fit> {
    let mut rvecs = Vector::<Mat>::new();
    let mut tvecs = Vector::<Mat>::new();
    let flags = calib3d::Fisheye_CALIB_RECOMPUTE_EXTRINSIC
        | calib3d::Fisheye_CALIB_FIX_SKEW
        | calib3d::Fisheye_CALIB_USE_INTRINSIC_GUESS;
    calib3d::calibrate(
        obj,
        img,
        size,
        &mut k,
        &mut d,
        &mut rvecs,
        &mut tvecs,
        flags,
        criteria()?,
    )
    .map_err(|e| anyhow!("fisheye calibration failed: {}", e.message.trim()))?;
    let mut per = Vec::new();
    let (mut se, mut n) = (0.0, 0usize);
    for i in 0..obj.len() {
        let mut proj = Vector::<Point2f>::new();
        calib3d::fisheye_project_points_vec(
            &obj.get(i)?,
            &mut proj,
            &rvecs.get(i)?,
            &tvecs.get(i)?,
            &k,
            &d,
            0.0,
            &mut core::no_array(),
        )?;
        let (s, m) = sq_err(&proj, &img.get(i)?);
        per.push((s / m as f64).sqrt());
        se += s;
        n += m;
    }
    Ok(Fit {
        k,
        d,
        per_view_rms: per,
        rms: (se / n as f64).sqrt(),
        std_int: None,
        poses: Vec::new(),
    })
}

/// calibrateCamera (standard or rational model), from `k`, `d` when `use_guess`.
///
/// Its Levenberg-Marquardt steps are solved by LU decomposition instead of OpenCV's
/// default SVD: the damped normal matrix is symmetric positive definite, so both give the
/// same step (the intrinsics agree to 12 digits on the benchmark's views), and LU is many
/// times faster on the few hundred parameters of tens of views.
fn fit_pinhole(
    obj: &Vector<Vector<Point3f>>,
    img: &Vector<Vector<Point2f>>,
    size: Size,
    opts: &CalibOptions,
    (use_guess, outputs): (bool, FitOutputs),
    mut k: Mat,
    mut d: Mat,
) -> Result<Fit> {
    let mut flags = calib3d::CALIB_USE_LU;
    if use_guess {
        flags |= calib3d::CALIB_USE_INTRINSIC_GUESS;
    }
    if opts.model == LensModel::Rational {
        flags |= calib3d::CALIB_RATIONAL_MODEL;
    }
    if opts.fix_k3 {
        flags |= calib3d::CALIB_FIX_K3;
    }
    let mut rvecs = Vector::<Mat>::new();
    let mut tvecs = Vector::<Mat>::new();
    if outputs == FitOutputs::Intrinsics {
        let rms = calib3d::calibrate_camera(
            obj,
            img,
            size,
            &mut k,
            &mut d,
            &mut rvecs,
            &mut tvecs,
            flags,
            criteria()?,
        )
        .map_err(calibration_failed)?;
        return Ok(Fit {
            k,
            d,
            per_view_rms: Vec::new(),
            rms,
            std_int: None,
            poses: rvecs.iter().zip(tvecs.iter()).collect(),
        });
    }
    let mut std_int = Mat::default();
    let mut std_ext = Mat::default();
    let mut per_view = Mat::default();
    let rms = calib3d::calibrate_camera_extended(
        obj,
        img,
        size,
        &mut k,
        &mut d,
        &mut rvecs,
        &mut tvecs,
        &mut std_int,
        &mut std_ext,
        &mut per_view,
        flags,
        criteria()?,
    )
    .map_err(calibration_failed)?;
    Ok(Fit {
        k,
        d,
        per_view_rms: mat_to_vec(&per_view),
        rms,
        std_int: Some(mat_to_vec(&std_int)),
        poses: rvecs.iter().zip(tvecs.iter()).collect(),
    })
}

/// An RMS reprojection error (px) above which the corners fit no camera: a wrong board
/// file, not a lens model the views cannot pin down (a calibration's is under a pixel).
const NO_CAMERA_RMS_PX: f64 = 20.0;

/// OpenCV's refusal of a calibration, with what usually causes one: corners that do not
/// fit one board (a board file whose squares, sizes or dictionary are not the printed
/// board's puts the corners where no lens can).
fn calibration_failed(e: opencv::Error) -> anyhow::Error {
    anyhow!(
        "calibration failed: {} (the usual cause: corners that fit no camera, from a board file that is not the printed board's: check its squares_x, squares_y, square and marker sizes and dictionary)",
        e.message.trim()
    )
}

/// Sum of squared distances between corresponding points, and their number.
pub(crate) fn sq_err(a: &Vector<Point2f>, b: &Vector<Point2f>) -> (f64, usize) {
    let mut s = 0.0;
    for (p, q) in a.iter().zip(b.iter()) {
        let (dx, dy) = ((p.x - q.x) as f64, (p.y - q.y) as f64);
        s += dx * dx + dy * dy;
    }
    (s, a.len())
}

/// Calibrates from detected views, rejecting outliers, and builds the report.
///
/// The held-out folds need the views and the k3 setting the outlier rejection and the
/// k3 choice end with, and cost as much CPU as that chain: they are started beside it on
/// what the first fit predicts (the same rules on its per-view RMS and its k3), and
/// recomputed after it only when the prediction missed. The result is the same either
/// way; a hit puts the second core to work during the chain.
pub fn calibrate_views(
    spec: &BoardSpec,
    views: Vec<View>,
    size: Size,
    rejected: Vec<RejectedView>,
    opts: &CalibOptions,
) -> Result<Calibration> {
    if views.len() < MIN_VIEWS {
        return Err(too_few_views(views.len(), &rejected));
    }
    crate::numeric::single_threaded_blas();
    let all: Vec<&View> = views.iter().collect();
    let first = first_fit(spec, &all, size, opts, FitOutputs::Full)?;
    let guess_used: Vec<&View> = predicted_kept(&first.per_view_rms, opts)
        .into_iter()
        .map(|i| all[i])
        .collect();
    let guess_opts = CalibOptions {
        fix_k3: opts.fix_k3 || k3_to_fix(&first, opts).is_some(),
        ..opts.clone()
    };
    let (chain, guessed) = rayon::join(
        || final_fit(spec, all.clone(), size, opts, first, rejected),
        || holdout_of(spec, &guess_used, size, &guess_opts),
    );
    let FinalFit {
        used,
        f,
        opts,
        notes,
        rejected,
        camera,
    } = chain?;
    let hit = opts.fix_k3 == guess_opts.fix_k3
        && used.len() == guess_used.len()
        && used
            .iter()
            .zip(&guess_used)
            .all(|(a, b)| std::ptr::eq(*a, *b));
    let holdout = if hit {
        guessed?
    } else {
        holdout_of(spec, &used, size, &opts)?
    };
    let coverage = coverage(&used, size, 8, 6);
    let report = calib_report(&camera, &f, &used, rejected, holdout, coverage, &opts);
    let mut warnings = notes;
    warnings.extend(expert_warnings(&camera, &report, &opts));
    Ok(Calibration {
        camera,
        report: CalibReport { warnings, ..report },
    })
}

/// The chain after the first fit: outliers dropped, k3's choice, the camera with the
/// covariance of its intrinsics.
struct FinalFit<'a> {
    used: Vec<&'a View>,
    f: Fit,
    opts: CalibOptions,
    notes: Vec<String>,
    rejected: Vec<RejectedView>,
    camera: Camera,
}

/// Runs the chain of [`FinalFit`] from the fit `first` of all `used` views.
fn final_fit<'a>(
    spec: &BoardSpec,
    mut used: Vec<&'a View>,
    size: Size,
    opts: &CalibOptions,
    first: Fit,
    mut rejected: Vec<RejectedView>,
) -> Result<FinalFit<'a>> {
    let f = drop_outliers(spec, &mut used, size, opts, first, &mut rejected)?;
    let (f, opts, notes) = prefer_k3_zero(spec, &used, size, opts, f)?;
    let mut camera = camera_of(&f, size, opts.model);
    camera.intrinsics_cov = fit_covariance(spec, &used, &f, &camera, opts.fix_k3)?;
    Ok(FinalFit {
        used,
        f,
        opts,
        notes,
        rejected,
        camera,
    })
}

/// The held-out RMS of `used` (see [`holdout_rms`]), `None` when the views are too few
/// for `opts.folds` folds or the folds are off.
fn holdout_of(
    spec: &BoardSpec,
    used: &[&View],
    size: Size,
    opts: &CalibOptions,
) -> Result<Option<f64>> {
    if opts.folds >= 2 && used.len() >= opts.folds.max(MIN_VIEWS + 1) {
        holdout_rms(spec, used, size, opts)
    } else {
        Ok(None)
    }
}

/// The covariance of the intrinsics of the fit `f` of the `used` views (see
/// [`crate::calib::covariance`]); `None` without view poses (fisheye).
fn fit_covariance(
    spec: &BoardSpec,
    used: &[&View],
    f: &Fit,
    camera: &Camera,
    fix_k3: bool,
) -> Result<Option<nalgebra::DMatrix<f64>>> {
    if f.poses.len() != used.len() {
        return Ok(None);
    }
    let views: Vec<_> = used
        .iter()
        .zip(&f.poses)
        .map(|(v, (r, t))| {
            (
                object_points(spec, v),
                image_points(v),
                r.clone(),
                t.clone(),
            )
        })
        .collect();
    crate::calib::covariance::intrinsics_covariance(
        camera,
        &views,
        &crate::calib::covariance::free_intrinsics(camera, fix_k3),
    )
}

/// The error of a calibration with only `usable` views, with the reasons views were
/// rejected, counted.
fn too_few_views(usable: usize, rejected: &[RejectedView]) -> anyhow::Error {
    let mut why = String::new();
    let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
    for r in rejected {
        let key = if r.reason.contains("fewer than") {
            "too few corners".to_string()
        } else {
            r.reason.clone()
        };
        *counts.entry(key).or_default() += 1;
    }
    for (k, n) in counts {
        why.push_str(&format!("; {n} rejected: {k}"));
    }
    anyhow!("only {usable} usable views, at least {MIN_VIEWS} are needed{why}")
}

/// The fit of all views (computing `outputs`). It starts from a fit of a dozen views
/// spread over the set: OpenCV 4.6's solver costs grow with the cube of the number of
/// views per iteration, and from a close start the full fit needs only a few iterations.
/// Uses `used` only (the held-out folds fit their training views this way).
pub(crate) fn first_fit(
    spec: &BoardSpec,
    used: &[&View],
    size: Size,
    opts: &CalibOptions,
    outputs: FitOutputs,
) -> Result<Fit> {
    if used.len() > 16 {
        let subset: Vec<&View> = (0..12).map(|k| used[k * used.len() / 12]).collect();
        match fit(spec, &subset, size, opts, None, FitOutputs::Intrinsics) {
            Ok(first) => fit(spec, used, size, opts, Some(&first), outputs),
            Err(_) => fit(spec, used, size, opts, None, outputs),
        }
    } else {
        fit(spec, used, size, opts, None, outputs)
    }
}

/// The outlier among views with these per-view RMS (px), if any: the worst view while
/// its RMS exceeds max(`outlier_factor` x median, median + 0.1 px). Its index, RMS, the
/// threshold and the median.
fn outlier(per_view_rms: &[f64], opts: &CalibOptions) -> Option<(usize, f64, f64, f64)> {
    let med = median(&mut per_view_rms.to_vec());
    let thr = (opts.outlier_factor * med).max(med + 0.1);
    let (worst, &r) = per_view_rms
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    (r > thr).then_some((worst, r, thr, med))
}

/// Whether [`drop_outliers`] may drop another view: at most a third of the `n` views it
/// started with, never below [`MIN_VIEWS`].
fn may_drop(dropped: usize, n: usize, left: usize) -> bool {
    dropped < n / 3 && left > MIN_VIEWS
}

/// Iterative outlier rejection, worst view first: drops the [`outlier`] from `used` (into
/// `rejected`, with the reason) and refits, while [`may_drop`] allows.
fn drop_outliers(
    spec: &BoardSpec,
    used: &mut Vec<&View>,
    size: Size,
    opts: &CalibOptions,
    mut f: Fit,
    rejected: &mut Vec<RejectedView>,
) -> Result<Fit> {
    let n = used.len();
    let mut dropped = 0;
    if f.per_view_rms.is_empty() {
        return Err(anyhow!("no views"));
    }
    while may_drop(dropped, n, used.len()) {
        let Some((worst, r, thr, med)) = outlier(&f.per_view_rms, opts) else {
            break;
        };
        rejected.push(RejectedView {
            input: used[worst].name.clone(),
            reason: format!(
                "outlier: per-view RMS {r:.3} px > {thr:.3} px ({}x the median {med:.3} px)",
                opts.outlier_factor
            ),
        });
        used.remove(worst);
        dropped += 1;
        f = fit(spec, used, size, opts, Some(&f), FitOutputs::Full)?;
    }
    Ok(f)
}

/// The views [`drop_outliers`] is predicted to keep (indices into `per_view_rms`): its
/// rules applied to the first fit's per-view RMS without refitting.
fn predicted_kept(per_view_rms: &[f64], opts: &CalibOptions) -> Vec<usize> {
    let n = per_view_rms.len();
    let mut kept: Vec<usize> = (0..n).collect();
    while may_drop(n - kept.len(), n, kept.len()) {
        let rms: Vec<f64> = kept.iter().map(|&i| per_view_rms[i]).collect();
        let Some((worst, ..)) = outlier(&rms, opts) else {
            break;
        };
        kept.remove(worst);
    }
    kept
}

/// An unconstrained k3 (the naive OpenCV result on poorly covering views) bends the
/// model far outside the corners; if k3 = 0 explains the views as well (standard model,
/// k3 free, `auto_fix_k3`), the fit with k3 = 0 is preferred. Returns the fit, the
/// options it was made with, and a note when k3 was fixed.
fn prefer_k3_zero(
    spec: &BoardSpec,
    used: &[&View],
    size: Size,
    opts: &CalibOptions,
    f: Fit,
) -> Result<(Fit, CalibOptions, Vec<String>)> {
    let mut notes = Vec::new();
    if let Some((k3, sd)) = k3_to_fix(&f, opts) {
        let mut fixed_opts = opts.clone();
        fixed_opts.fix_k3 = true;
        let fixed = fit(spec, used, size, &fixed_opts, Some(&f), FitOutputs::Full)?;
        if fixed.rms <= 1.05 * f.rms + 0.005 {
            notes.push(format!(
                "k3 = {k3:.3} +- {sd:.3} was not constrained by these views; refitted with k3 = 0 (RMS {:.3} px instead of {:.3} px); --free-k3 keeps it",
                fixed.rms, f.rms
            ));
            return Ok((fixed, fixed_opts, notes));
        }
    }
    Ok((f, opts.clone(), notes))
}

/// k3 and its standard deviation when [`prefer_k3_zero`] tries k3 = 0 after the fit `f`:
/// the standard model with k3 free and `auto_fix_k3`, and k3 not constrained by the views.
fn k3_to_fix(f: &Fit, opts: &CalibOptions) -> Option<(f64, f64)> {
    if opts.model != LensModel::Standard || opts.fix_k3 || !opts.auto_fix_k3 {
        return None;
    }
    let k3 = mat_to_vec(&f.d).get(4).copied().unwrap_or(0.0);
    let sd = f
        .std_int
        .as_ref()
        .and_then(|s| s.get(8).copied())
        .unwrap_or(0.0);
    k3_unconstrained(k3, Some(sd)).then_some((k3, sd))
}

/// The camera of a fit (image `size`, the model's distortion coefficients).
fn camera_of(f: &Fit, size: Size, model: LensModel) -> Camera {
    let kv = mat_to_vec(&f.k);
    let dist: Vec<f64> = mat_to_vec(&f.d)
        .into_iter()
        .take(model.n_coeffs())
        .collect();
    Camera {
        width: size.width as u32,
        height: size.height as u32,
        fx: kv[0],
        fy: kv[4],
        cx: kv[2],
        cy: kv[5],
        dist,
        model,
        rms_px: f.rms,
        intrinsics_cov: None,
        readout_s: 0.0,
    }
}

/// Calibrates from inputs (images, folders, videos) end to end.
pub fn calibrate_inputs(
    spec: &BoardSpec,
    inputs: &[PathBuf],
    opts: &CalibOptions,
) -> Result<Calibration> {
    let (items, repeated) = once_each(collect_inputs(inputs)?)?;
    let (views, size, rejected) = detect_all(spec, &items, opts)?;
    let mut cal = calibrate_views(spec, views, size, rejected, opts)?;
    for (p, first) in repeated {
        cal.report.warnings.push(format!(
            "{}: the same file as {} (given again, through a folder, a link or as a byte-identical copy); used once",
            p.display(),
            first.display()
        ));
    }
    Ok(cal)
}

/// The inputs with each file once (a link to another input or a byte-identical copy of
/// one counts once, [`crate::io::media::earlier_copies`]), and the repeats left out with
/// the input each repeats: a view counted twice would hide a too-few-views warning and
/// sit in both the training and the held-out folds.
#[allow(clippy::type_complexity)]
fn once_each(
    items: Vec<crate::io::media::Input>,
) -> Result<(Vec<crate::io::media::Input>, Vec<(PathBuf, PathBuf)>)> {
    use crate::io::media::Input;
    let paths: Vec<PathBuf> = items
        .iter()
        .map(|i| match i {
            Input::Image(p) | Input::Video(p) => p.clone(),
        })
        .collect();
    let firsts = crate::io::media::earlier_copies(&paths)?;
    let mut kept = Vec::new();
    let mut repeated = Vec::new();
    for ((i, p), first) in items.into_iter().zip(&paths).zip(firsts) {
        match first {
            Some(j) => repeated.push((p.clone(), paths[j].clone())),
            None => kept.push(i),
        }
    }
    Ok((kept, repeated))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_view_given_again_as_a_link_or_a_copy_is_used_once() {
        use crate::io::media::Input;
        let d = tempfile::tempdir().unwrap();
        let p = |n: &str| d.path().join(n);
        std::fs::write(p("a.png"), b"view a").unwrap();
        std::fs::write(p("b.png"), b"view b").unwrap();
        std::fs::copy(p("a.png"), p("a_copy.png")).unwrap();
        std::os::unix::fs::symlink(p("b.png"), p("b_link.png")).unwrap();
        let items = ["a.png", "b.png", "a_copy.png", "b_link.png"].map(|n| Input::Image(p(n)));
        let (kept, repeated) = once_each(items.to_vec()).unwrap();
        assert_eq!(
            kept,
            vec![Input::Image(p("a.png")), Input::Image(p("b.png"))]
        );
        assert_eq!(
            repeated,
            vec![(p("a_copy.png"), p("a.png")), (p("b_link.png"), p("b.png"))]
        );
    }

    #[test]
    fn predicted_outliers_follow_the_rejection_rule_worst_first() {
        let opts = CalibOptions::default();
        // Median 0.05 px: the threshold is max(3 x 0.05, 0.05 + 0.1) = 0.15 px, so the
        // 1.39 px view goes first, then the 0.2 px one; 0.15 px itself is kept.
        let rms = [0.05, 0.05, 1.39, 0.05, 0.05, 0.15, 0.05, 0.2, 0.05];
        assert_eq!(predicted_kept(&rms, &opts), vec![0, 1, 3, 4, 5, 6, 8]);
        // At most a third of the views: of 6, two are dropped, the worst two.
        let rms = [0.05, 3.0, 0.05, 1.0, 2.0, 0.05];
        assert_eq!(predicted_kept(&rms, &opts), vec![0, 2, 3, 5]);
        // Never below MIN_VIEWS (4), whatever a third allows.
        assert_eq!(predicted_kept(&[0.05, 0.05, 0.05, 9.0], &opts).len(), 4);
        assert_eq!(outlier(&[0.1, 0.1, 0.1], &opts), None);
    }
}
