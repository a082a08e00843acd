//! ChArUco camera calibration: gathering views from images, folders and videos, corner
//! detection (in parallel), view rejection, OpenCV calibration with iterative outlier
//! rejection, k-fold held-out error, coverage and the warnings an expert would give.
//!
//! # Pipeline
//! 1. Every view: ArUco markers of the board's dictionary (restricted to the board's ids,
//!    inverted markers allowed when the board is; searched at half resolution in images
//!    over 2000 px, corners refined on the full image), then interpolateCornersCharuco for
//!    the set of visible corners. Each ChArUco corner is then started at the midpoint of
//!    the two marker corners flanking it (OpenCV 4.6's homography interpolation misses by
//!    pixels where the lens distorts, and its own refinement stops at 0.1 px) and refined
//!    with cornerSubPix to 0.001 px, in a window that stays inside the white margin
//!    between square corner and marker.
//! 2. Views with too few corners, or collinear ones, are rejected with the reason.
//! 3. Calibration (OpenCV calibrateCamera, or fisheye::calibrate). Then, repeatedly, the
//!    view with the largest per-view RMS is dropped if it exceeds
//!    max(`outlier_factor` x median per-view RMS, median + 0.1 px), and the camera is
//!    recalibrated, so one bad detection cannot ruin the result.
//! 4. k-fold cross-validation: the camera is recalibrated without each fold, and the
//!    held-out views are posed (solvePnP) with those intrinsics; the RMS of their
//!    residuals is the held-out error, the honest estimate of the reprojection error.

//!
//! Also owns the floor frame from a sheet or board ([`floor`]) and undistortion of images
//! and videos ([`undistort`]). May use `io`, `model` and `detect`.

pub mod floor;
pub mod undistort;

use crate::detect;
use crate::io::media::{collect_inputs, open_video, read_gray, Input};
use crate::model::camera::{Camera, LensModel};
use crate::model::targets::board::{Board, BoardSpec};
use anyhow::{anyhow, bail, Context, Result};
use opencv::core::{self, Mat, Point2f, Point3f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use opencv::{aruco, calib3d, imgproc, videoio};
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Options of a calibration run.
#[derive(Debug, Clone)]
pub struct CalibOptions {
    /// Lens model to fit.
    pub model: LensModel,
    /// Keep k3 at zero (standard model).
    pub fix_k3: bool,
    /// Use every N-th frame of videos.
    pub every: usize,
    /// At most this many frames per video, spread evenly over it.
    pub max_views: usize,
    /// Views with fewer ChArUco corners are rejected.
    pub min_corners: usize,
    /// Outlier views: per-view RMS above this factor times the median are dropped.
    pub outlier_factor: f64,
    /// Folds of the held-out error (0 = skip).
    pub folds: usize,
    /// Standard model: when k3 comes out unconstrained by the views and fixing it at 0
    /// costs (almost) nothing in RMS, refit with k3 = 0 and say so.
    pub auto_fix_k3: bool,
    /// Show progress bars.
    pub progress: bool,
}

impl Default for CalibOptions {
    fn default() -> Self {
        CalibOptions {
            model: LensModel::Standard,
            fix_k3: false,
            every: 1,
            max_views: 80,
            min_corners: 8,
            outlier_factor: 3.0,
            folds: 5,
            auto_fix_k3: true,
            progress: false,
        }
    }
}
/// A view (image or video frame) after detection.
#[derive(Debug, Clone)]
pub struct View {
    /// Where it came from: "path" or "path#frame N".
    pub name: String,
    /// ChArUco corner ids.
    pub ids: Vec<i32>,
    /// Their refined pixel positions.
    pub corners_px: Vec<(f32, f32)>,
    /// Number of board markers detected.
    pub markers: usize,
}

/// A view left out of the calibration, with the reason.
#[derive(Debug, Clone, Serialize)]
pub struct RejectedView {
    /// Input name of the view.
    pub input: String,
    /// Why it was rejected.
    pub reason: String,
}

/// Grey frames selected from a video: `every`-th frames, at most `max_views`, evenly spread.
pub fn read_video_frames(
    path: &Path,
    every: usize,
    max_views: usize,
) -> Result<(Vec<(usize, Mat)>, Size)> {
    let mut cap = open_video(path)?;
    let count = cap
        .get(videoio::CAP_PROP_FRAME_COUNT)
        .unwrap_or(0.0)
        .max(0.0) as usize;
    let every = every.max(1);
    let wanted: Option<std::collections::BTreeSet<usize>> = (count > 0).then(|| {
        let cands: Vec<usize> = (0..count).step_by(every).collect();
        if cands.len() <= max_views {
            cands.into_iter().collect()
        } else {
            (0..max_views)
                .map(|k| cands[k * cands.len() / max_views])
                .collect()
        }
    });
    let mut frames = Vec::new();
    let mut frame = Mat::default();
    let mut idx = 0usize;
    let mut size = Size::new(0, 0);
    loop {
        let take = match &wanted {
            Some(w) => {
                if idx > *w.iter().next_back().unwrap_or(&0) {
                    break;
                }
                w.contains(&idx)
            }
            None => idx % every == 0,
        };
        if take {
            if !cap.read(&mut frame)? || frame.empty() {
                break;
            }
            size = frame.size()?;
            let mut gray = Mat::default();
            if frame.channels() == 1 {
                gray = frame.try_clone()?;
            } else {
                imgproc::cvt_color(&frame, &mut gray, imgproc::COLOR_BGR2GRAY, 0)?;
            }
            frames.push((idx, gray));
        } else if !cap.grab()? {
            break;
        }
        idx += 1;
    }
    if frames.is_empty() {
        bail!(
            "{}: no frame could be decoded (not a video, or a corrupt one)",
            path.display()
        );
    }
    if wanted.is_none() && frames.len() > max_views {
        let n = frames.len();
        let keep: std::collections::BTreeSet<usize> =
            (0..max_views).map(|k| k * n / max_views).collect();
        frames = frames
            .into_iter()
            .enumerate()
            .filter(|(i, _)| keep.contains(i))
            .map(|(_, f)| f)
            .collect();
    }
    Ok((frames, size))
}

/// Detects the board in one grey view and refines its ChArUco corners.
pub fn detect_view(board: &Board, gray: &Mat, name: &str) -> Result<View> {
    let mut det = detect::MarkerDetector::new(
        &board.dictionary,
        detect::DetectorOptions {
            inverted: board.spec.inverted,
            subpixel: true,
            drop_untrusted: false,
            min_perimeter_rate: 0.01,
            half_res_above_px: 2000,
        },
    )?;
    let found = det.detect(gray, (0, 0))?.to_vec();
    let mut corners = Vector::<Vector<Point2f>>::new();
    let mut ids = Vector::<i32>::new();
    for m in &found {
        ids.push(m.id);
        corners.push(
            m.corners_px
                .iter()
                .map(|c| Point2f::new(c.0 as f32, c.1 as f32))
                .collect(),
        );
    }
    if ids.is_empty() {
        return Ok(View {
            name: name.to_string(),
            ids: vec![],
            corners_px: vec![],
            markers: 0,
        });
    }
    let mut cc = Vector::<Point2f>::new();
    let mut ci = Vector::<i32>::new();
    aruco::interpolate_corners_charuco(
        &corners,
        &ids,
        gray,
        &board.cv_board,
        &mut cc,
        &mut ci,
        &core::no_array(),
        &core::no_array(),
        2,
    )?;
    // Start each corner at the midpoint of the two marker corners that flank it (markers
    // sit centred in their squares, so the midpoint is the chessboard corner, also where
    // lens distortion makes OpenCV's homography interpolation miss by pixels), then refine
    // it in a window inside the white margin: half the distance to those marker corners.
    let all_marker_corners: Vec<Point2f> = corners.iter().flat_map(|q| q.to_vec()).collect();
    let marker_corner = |mid: i32, c: usize| -> Option<(f32, f32)> {
        if let Some(m) = found.iter().find(|m| m.id == mid) {
            return Some((m.corners_px[c].0 as f32, m.corners_px[c].1 as f32));
        }
        let k = ids.iter().position(|i| i == mid)?;
        let p = corners.get(k).ok()?.get(c).ok()?;
        Some((p.x, p.y))
    };
    let mut refined = Vec::with_capacity(cc.len());
    for (p, id) in cc.iter().zip(ci.iter()) {
        let flank: Vec<(f32, f32)> = board
            .corner_neighbours
            .get(id as usize)
            .map(|v| {
                v.iter()
                    .filter_map(|&(mid, c)| marker_corner(mid, c))
                    .collect()
            })
            .unwrap_or_default();
        let (start, d) = if flank.len() == 2 {
            let mid = Point2f::new(
                0.5 * (flank[0].0 + flank[1].0),
                0.5 * (flank[0].1 + flank[1].1),
            );
            let d =
                0.5 * ((flank[0].0 - flank[1].0) as f64).hypot((flank[0].1 - flank[1].1) as f64);
            (mid, d)
        } else {
            let d = all_marker_corners
                .iter()
                .map(|m| ((m.x - p.x) as f64).hypot((m.y - p.y) as f64))
                .fold(f64::INFINITY, f64::min);
            (p, d)
        };
        let half = ((0.85 * d / std::f64::consts::SQRT_2).floor() as i32).clamp(2, 20);
        let mut one = Vector::<Point2f>::new();
        one.push(start);
        detect::refine_corners(gray, &mut one, half)?;
        let q = one.get(0)?;
        // cornerSubPix can run away from a wrong start: keep the corner only if it stayed
        // within its window.
        if ((q.x - start.x) as f64).hypot((q.y - start.y) as f64) < (half as f64).max(2.0) {
            refined.push(Some((q.x, q.y)));
        } else {
            refined.push(None);
        }
    }
    let mut out_ids = Vec::new();
    let mut out_px = Vec::new();
    for (id, r) in ci.iter().zip(refined) {
        if let Some(p) = r {
            out_ids.push(id);
            out_px.push(p);
        }
    }
    Ok(View {
        name: name.to_string(),
        ids: out_ids,
        corners_px: out_px,
        markers: ids.len(),
    })
}

/// Reads every input and detects the board in every view, images in parallel.
/// Returns the views, the image size, and the views rejected at detection.
pub fn detect_all(
    spec: &BoardSpec,
    inputs: &[Input],
    opts: &CalibOptions,
) -> Result<(Vec<View>, Size, Vec<RejectedView>)> {
    let mut jobs: Vec<(String, Option<PathBuf>, Option<Mat>)> = Vec::new();
    let mut size: Option<(Size, String)> = None;
    let mut check_size = |s: Size, name: &str| -> Result<()> {
        match &size {
            None => size = Some((s, name.to_string())),
            Some((s0, n0)) if *s0 != s => {
                bail!(
                    "{name}: image size {}x{} differs from {}x{} of {n0}",
                    s.width,
                    s.height,
                    s0.width,
                    s0.height
                )
            }
            _ => {}
        }
        Ok(())
    };
    for inp in inputs {
        match inp {
            Input::Image(p) => jobs.push((p.display().to_string(), Some(p.clone()), None)),
            Input::Video(p) => {
                let (frames, s) = read_video_frames(p, opts.every, opts.max_views)?;
                check_size(s, &p.display().to_string())?;
                for (i, f) in frames {
                    jobs.push((format!("{}#frame {i}", p.display()), None, Some(f)));
                }
            }
        }
    }
    let bar = crate::io::progress::bar(jobs.len() as u64, "detecting board", opts.progress);
    let results: Vec<Result<(View, Size)>> = jobs
        .into_par_iter()
        .map_init(
            || Board::new(spec.clone()),
            |board, (name, path, frame)| {
                let board = board.as_ref().map_err(|e| anyhow!("{e}"))?;
                let gray = match (path, frame) {
                    (Some(p), _) => read_gray(&p)?,
                    (None, Some(f)) => f,
                    _ => unreachable!("a job has a path or a frame"),
                };
                let s = gray.size()?;
                let v = detect_view(board, &gray, &name).with_context(|| name.clone())?;
                bar.inc(1);
                Ok((v, s))
            },
        )
        .collect();
    bar.finish_and_clear();
    let mut views = Vec::new();
    let mut rejected = Vec::new();
    for r in results {
        let (v, s) = r?;
        check_size(s, &v.name)?;
        if v.ids.len() < opts.min_corners.max(4) {
            rejected.push(RejectedView {
                input: v.name.clone(),
                reason: if v.markers == 0 {
                    "no board markers found".to_string()
                } else {
                    format!(
                        "{} ChArUco corners (from {} markers), fewer than {}",
                        v.ids.len(),
                        v.markers,
                        opts.min_corners.max(4)
                    )
                },
            });
            continue;
        }
        if collinear(&v, spec) {
            rejected.push(RejectedView {
                input: v.name.clone(),
                reason: format!("its {} corners lie on one line", v.ids.len()),
            });
            continue;
        }
        views.push(v);
    }
    let size = size.map(|s| s.0).ok_or_else(|| anyhow!("no input views"))?;
    Ok((views, size, rejected))
}

fn collinear(v: &View, spec: &BoardSpec) -> bool {
    let nx = (spec.squares_x - 1) as i32;
    let rows: std::collections::BTreeSet<i32> = v.ids.iter().map(|i| i / nx).collect();
    let cols: std::collections::BTreeSet<i32> = v.ids.iter().map(|i| i % nx).collect();
    rows.len() < 2 || cols.len() < 2
}

/// Per-view figures of a calibration.
#[derive(Debug, Clone, Serialize)]
pub struct ViewReport {
    /// Input name.
    pub input: String,
    /// Corners used.
    pub corners: usize,
    /// RMS reprojection error of this view (px).
    pub rms_px: f64,
}

/// Everything `calibrate` reports (report.json).
#[derive(Debug, Clone, Serialize)]
pub struct CalibReport {
    /// Image width (px).
    pub image_width: u32,
    /// Image height (px).
    pub image_height: u32,
    /// Lens model.
    pub model: LensModel,
    /// Camera matrix, rows.
    pub camera_matrix: [[f64; 3]; 3],
    /// Distortion coefficients (OpenCV order).
    pub dist_coeffs: Vec<f64>,
    /// RMS reprojection error over all used corners (px).
    pub rms_px: f64,
    /// Number of views used.
    pub views_used: usize,
    /// Views left out, with reasons.
    pub views_rejected: Vec<RejectedView>,
    /// Per-view RMS of the used views.
    pub per_view: Vec<ViewReport>,
    /// Standard deviations of fx, fy, cx, cy (px) and of the distortion coefficients, from
    /// OpenCV's covariance estimate (absent for the fisheye model).
    pub std_intrinsics: Option<StdIntrinsics>,
    /// Held-out (k-fold cross-validated) reprojection error (px).
    pub holdout_rms_px: Option<f64>,
    /// Folds used for the held-out error.
    pub holdout_folds: usize,
    /// Share of the cells of an 8 x 6 grid over the image that hold corners (0..1).
    pub coverage: f64,
    /// What a calibration expert would point out.
    pub warnings: Vec<String>,
}

/// Standard deviations of the intrinsics.
#[derive(Debug, Clone, Serialize)]
pub struct StdIntrinsics {
    /// Std of fx (px).
    pub fx: f64,
    /// Std of fy (px).
    pub fy: f64,
    /// Std of cx (px).
    pub cx: f64,
    /// Std of cy (px).
    pub cy: f64,
    /// Std of each distortion coefficient.
    pub dist: Vec<f64>,
}

/// Result of a calibration: the camera and its report.
pub struct Calibration {
    /// The calibrated camera.
    pub camera: Camera,
    /// The report.
    pub report: CalibReport,
}

struct Fit {
    k: Mat,
    d: Mat,
    per_view_rms: Vec<f64>,
    rms: f64,
    std_int: Option<Vec<f64>>,
}

fn object_points(spec: &BoardSpec, v: &View) -> Vector<Point3f> {
    v.ids
        .iter()
        .map(|&id| {
            let (x, y) = spec.corner_m(id as usize);
            Point3f::new(x as f32, y as f32, 0.0)
        })
        .collect()
}

fn image_points(v: &View) -> Vector<Point2f> {
    v.corners_px
        .iter()
        .map(|&(x, y)| Point2f::new(x, y))
        .collect()
}

fn criteria() -> Result<TermCriteria> {
    Ok(TermCriteria::new(
        core::TermCriteria_Type::COUNT as i32 + core::TermCriteria_Type::EPS as i32,
        30,
        1e-9,
    )?)
}

/// One OpenCV calibration of `views`; `guess` (a previous fit on similar views) starts
/// the optimisation from its intrinsics, which saves most iterations.
fn fit(
    spec: &BoardSpec,
    views: &[&View],
    size: Size,
    opts: &CalibOptions,
    guess: Option<&Fit>,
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
    let mut rvecs = Vector::<Mat>::new();
    let mut tvecs = Vector::<Mat>::new();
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
                k = fit(spec, views, size, &pinhole, None)?.k;
                d = Mat::zeros(4, 1, core::CV_64F)?.to_mat()?;
            }
            let flags = calib3d::Fisheye_CALIB_RECOMPUTE_EXTRINSIC
                | calib3d::Fisheye_CALIB_FIX_SKEW
                | calib3d::Fisheye_CALIB_USE_INTRINSIC_GUESS;
            calib3d::calibrate(
                &obj,
                &img,
                size,
                &mut k,
                &mut d,
                &mut rvecs,
                &mut tvecs,
                flags,
                criteria()?,
            )
            .map_err(|e| anyhow!("fisheye calibration failed: {}", e.message))?;
            let mut per = Vec::new();
            let (mut se, mut n) = (0.0, 0usize);
            for i in 0..views.len() {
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
            })
        }
        _ => {
            let mut flags = 0;
            if guess.is_some() {
                flags |= calib3d::CALIB_USE_INTRINSIC_GUESS;
            }
            if opts.model == LensModel::Rational {
                flags |= calib3d::CALIB_RATIONAL_MODEL;
            }
            if opts.fix_k3 {
                flags |= calib3d::CALIB_FIX_K3;
            }
            let mut std_int = Mat::default();
            let mut std_ext = Mat::default();
            let mut per_view = Mat::default();
            let rms = calib3d::calibrate_camera_extended(
                &obj,
                &img,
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
            .map_err(|e| anyhow!("calibration failed: {}", e.message))?;
            let per: Vec<f64> = crate::model::camera::mat_to_vec(&per_view);
            Ok(Fit {
                k,
                d,
                per_view_rms: per,
                rms,
                std_int: Some(crate::model::camera::mat_to_vec(&std_int)),
            })
        }
    }
}

fn sq_err(a: &Vector<Point2f>, b: &Vector<Point2f>) -> (f64, usize) {
    let mut s = 0.0;
    for (p, q) in a.iter().zip(b.iter()) {
        let (dx, dy) = ((p.x - q.x) as f64, (p.y - q.y) as f64);
        s += dx * dx + dy * dy;
    }
    (s, a.len())
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    crate::stats::median(&mut v.to_vec())
}

/// The fewest views a calibration accepts.
pub const MIN_VIEWS: usize = 4;

/// Calibrates from detected views, rejecting outliers, and builds the report.
pub fn calibrate_views(
    spec: &BoardSpec,
    views: Vec<View>,
    size: Size,
    mut rejected: Vec<RejectedView>,
    opts: &CalibOptions,
) -> Result<Calibration> {
    if views.len() < MIN_VIEWS {
        let mut why = String::new();
        let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
        for r in &rejected {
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
        bail!(
            "only {} usable views, at least {MIN_VIEWS} are needed{why}",
            views.len()
        );
    }
    let mut used: Vec<&View> = views.iter().collect();
    // Start from a fit of a dozen views spread over the set: OpenCV 4.6's solver costs
    // grow with the cube of the number of views per iteration, and from a close start the
    // full fit needs only a few iterations.
    let mut f = if used.len() > 16 {
        let subset: Vec<&View> = (0..12).map(|k| used[k * used.len() / 12]).collect();
        match fit(spec, &subset, size, opts, None) {
            Ok(first) => fit(spec, &used, size, opts, Some(&first))?,
            Err(_) => fit(spec, &used, size, opts, None)?,
        }
    } else {
        fit(spec, &used, size, opts, None)?
    };
    // Iterative outlier rejection, worst view first.
    let max_drop = used.len() / 3;
    let mut dropped = 0;
    loop {
        let med = median(&f.per_view_rms);
        let thr = (opts.outlier_factor * med).max(med + 0.1);
        let (worst, &r) = f
            .per_view_rms
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .ok_or_else(|| anyhow!("no views"))?;
        if r <= thr || dropped >= max_drop || used.len() <= MIN_VIEWS {
            break;
        }
        rejected.push(RejectedView {
            input: used[worst].name.clone(),
            reason: format!(
                "outlier: per-view RMS {r:.3} px > {thr:.3} px ({}x the median {med:.3} px)",
                opts.outlier_factor
            ),
        });
        used.remove(worst);
        dropped += 1;
        f = fit(spec, &used, size, opts, Some(&f))?;
    }
    // An unconstrained k3 (the naive OpenCV result on poorly covering views) bends the
    // model far outside the corners; if k3 = 0 explains the views as well, prefer it.
    let mut opts = opts.clone();
    let mut notes = Vec::new();
    if opts.model == LensModel::Standard && !opts.fix_k3 && opts.auto_fix_k3 {
        let k3 = crate::model::camera::mat_to_vec(&f.d)
            .get(4)
            .copied()
            .unwrap_or(0.0);
        let sd = f
            .std_int
            .as_ref()
            .and_then(|s| s.get(8).copied())
            .unwrap_or(0.0);
        if k3_unconstrained(k3, Some(sd)) {
            let mut fixed_opts = opts.clone();
            fixed_opts.fix_k3 = true;
            let fixed = fit(spec, &used, size, &fixed_opts, Some(&f))?;
            if fixed.rms <= 1.05 * f.rms + 0.005 {
                notes.push(format!(
                    "k3 = {k3:.3} +- {sd:.3} was not constrained by these views; refitted with k3 = 0 (RMS {:.3} px instead of {:.3} px); --free-k3 keeps it",
                    fixed.rms, f.rms
                ));
                f = fixed;
                opts = fixed_opts;
            }
        }
    }
    let opts = &opts;
    let kv = crate::model::camera::mat_to_vec(&f.k);
    let dist = crate::model::camera::mat_to_vec(&f.d);
    let n_coeffs = opts.model.n_coeffs();
    let dist: Vec<f64> = dist.into_iter().take(n_coeffs).collect();
    let camera = Camera {
        width: size.width as u32,
        height: size.height as u32,
        fx: kv[0],
        fy: kv[4],
        cx: kv[2],
        cy: kv[5],
        dist: dist.clone(),
        model: opts.model,
        rms_px: f.rms,
    };
    let holdout = if opts.folds >= 2 && used.len() >= opts.folds.max(MIN_VIEWS + 1) {
        Some(holdout_rms(spec, &used, size, opts, &f)?)
    } else {
        None
    };
    let coverage = coverage(&used, size, 8, 6);
    let std_intrinsics = f.std_int.as_ref().map(|s| StdIntrinsics {
        fx: s[0],
        fy: s[1],
        cx: s[2],
        cy: s[3],
        dist: s[4..4 + n_coeffs.min(s.len().saturating_sub(4))].to_vec(),
    });
    let report = CalibReport {
        image_width: camera.width,
        image_height: camera.height,
        model: opts.model,
        camera_matrix: [
            [kv[0], kv[1], kv[2]],
            [kv[3], kv[4], kv[5]],
            [kv[6], kv[7], kv[8]],
        ],
        dist_coeffs: dist,
        rms_px: f.rms,
        views_used: used.len(),
        views_rejected: rejected,
        per_view: used
            .iter()
            .zip(&f.per_view_rms)
            .map(|(v, &r)| ViewReport {
                input: v.name.clone(),
                corners: v.ids.len(),
                rms_px: r,
            })
            .collect(),
        std_intrinsics,
        holdout_rms_px: holdout,
        holdout_folds: if holdout.is_some() { opts.folds } else { 0 },
        coverage,
        warnings: vec![],
    };
    let mut warnings = notes;
    warnings.extend(expert_warnings(&camera, &report, opts));
    Ok(Calibration {
        camera,
        report: CalibReport { warnings, ..report },
    })
}

/// Calibrates from inputs (images, folders, videos) end to end.
pub fn calibrate_inputs(
    spec: &BoardSpec,
    inputs: &[PathBuf],
    opts: &CalibOptions,
) -> Result<Calibration> {
    let items = collect_inputs(inputs)?;
    let (views, size, rejected) = detect_all(spec, &items, opts)?;
    calibrate_views(spec, views, size, rejected, opts)
}

fn holdout_rms(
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
fn k3_unconstrained(v: f64, sd: Option<f64>) -> bool {
    match sd {
        Some(sd) => sd > 0.5 * v.abs().max(0.05) || v.abs() > 5.0,
        None => v.abs() > 5.0,
    }
}

fn expert_warnings(cam: &Camera, r: &CalibReport, opts: &CalibOptions) -> Vec<String> {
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
    let names: &[&str] = match cam.model {
        LensModel::Fisheye => &["k1", "k2", "k3", "k4"],
        _ => &["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"],
    };
    let high_order: &[usize] = match cam.model {
        LensModel::Fisheye => &[2, 3],
        LensModel::Standard => &[1, 4],
        LensModel::Rational => &[1, 4, 5, 6, 7],
    };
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

impl CalibReport {
    /// Writes report.json atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)?;
        crate::io::write_atomic(path, text.as_bytes())
    }
}
