//! Calibration against ground truth (rendered views through a known camera) and on the
//! real caliscope webcam videos.

mod common {
    pub mod figure;
}
use common::figure::figure;
use omnitrack::calib::{self, CalibOptions, View};
use omnitrack::model::camera::Camera;
use omnitrack::model::targets::board::{Board, BoardSpec};
use omnitrack::sim::render::RayMap;
use omnitrack::sim::stand::{render_board_view, StandConfig};
use std::path::Path;

/// Largest distance (px) between the projections of the true and the estimated camera
/// over rays through a grid covering the whole image, after the small rotation between
/// the two camera frames that best aligns them (as mrcal's projection difference: a
/// principal point shift and a rotation of the camera cannot be told apart, so the
/// calibration is free to trade one for the other).
fn max_projection_difference(truth: &Camera, est: &Camera) -> f64 {
    use nalgebra::{Matrix3, Rotation3, Vector3};
    let mut pts = Vec::new();
    for j in 0..=18 {
        for i in 0..=32 {
            let u = i as f64 / 32.0 * (truth.width - 1) as f64;
            let v = j as f64 / 18.0 * (truth.height - 1) as f64;
            pts.push(opencv::core::Point2d::new(u, v));
        }
    }
    let mut rays = Vec::new();
    omnitrack::detect::rays::undistort_to_normalized(truth, &pts, &mut rays).unwrap();
    let diffs = |w: &Vector3<f64>| -> Vec<f64> {
        let r: Matrix3<f64> = *Rotation3::from_scaled_axis(*w).matrix();
        pts.iter()
            .zip(&rays)
            .flat_map(|(p, ray)| {
                let q = r * Vector3::new(ray.x, ray.y, 1.0);
                let (u, v) = est.project_normalized(q.x / q.z, q.y / q.z);
                [u - p.x, v - p.y]
            })
            .collect()
    };
    // Gauss-Newton on the rotation vector with numeric derivatives.
    let mut w = Vector3::zeros();
    for _ in 0..10 {
        let r0 = diffs(&w);
        let h = 1e-7;
        let cols: Vec<Vec<f64>> = (0..3)
            .map(|k| {
                let mut wk = w;
                wk[k] += h;
                diffs(&wk)
                    .iter()
                    .zip(&r0)
                    .map(|(a, b)| (a - b) / h)
                    .collect()
            })
            .collect();
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for i in 0..r0.len() {
            let g = Vector3::new(cols[0][i], cols[1][i], cols[2][i]);
            jtj += g * g.transpose();
            jtr += g * r0[i];
        }
        w -= jtj.try_inverse().unwrap() * jtr;
    }
    let d: Vec<f64> = diffs(&w).chunks(2).map(|d| d[0].hypot(d[1])).collect();
    d.into_iter().fold(0.0, f64::max)
}

#[test]
fn rendered_views_recover_the_true_camera() {
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let truth = stand.camera();
    let map = RayMap::new(&truth).unwrap();
    let board = Board::load(Path::new("calib/board.toml")).unwrap();
    let poses = stand.calibration_poses(board.spec.size_m(), 24, 7);
    let views: Vec<View> = poses
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let img = render_board_view(&stand, &map, &board.layout, p, 100 + k as u64).unwrap();
            calib::detect_view(&board, &img, &format!("view {k}")).unwrap()
        })
        .collect();
    let usable: Vec<View> = views.into_iter().filter(|v| v.ids.len() >= 8).collect();
    assert!(usable.len() >= 20, "only {} usable views", usable.len());
    let size = opencv::core::Size::new(1920, 1080);
    let cal = calib::calibrate_views(&board.spec, usable, size, vec![], &CalibOptions::default())
        .unwrap();
    let c = &cal.camera;
    eprintln!("coverage {}", cal.report.coverage);
    let (efx, efy) = ((c.fx / truth.fx - 1.0).abs(), (c.fy / truth.fy - 1.0).abs());
    eprintln!(
        "rms {:.3} px, held-out {:?}, fx {:.2} ({:.3} %), fy {:.2} ({:.3} %), cx {:.2} (true {:.2}), cy {:.2} (true {:.2}), dist {:?}",
        cal.report.rms_px, cal.report.holdout_rms_px, c.fx, 100.0 * efx, c.fy, 100.0 * efy, c.cx, truth.cx, c.cy, truth.cy, c.dist
    );
    let d = max_projection_difference(&truth, c);
    figure(
        "calibration",
        "24 rendered views of the board",
        "1920 x 1080",
        &format!(
            "fx {:+.3} %, fy {:+.3} %, cx {:+.2} px, cy {:+.2} px, max projection difference {d:.3} px, RMS {:.3} px",
            100.0 * (c.fx / truth.fx - 1.0),
            100.0 * (c.fy / truth.fy - 1.0),
            c.cx - truth.cx,
            c.cy - truth.cy,
            cal.report.rms_px
        ),
    );
    // Regression guards at about 2x today's figures (fx 0.018 %, fy 0.016 %, cx 0.32 px,
    // cy 0.11 px, 0.226 px, RMS 0.050 px).
    assert!(
        efx < 0.0004 && efy < 0.0004,
        "focal lengths off by {efx}, {efy}"
    );
    assert!(
        (c.cx - truth.cx).abs() < 0.65 && (c.cy - truth.cy).abs() < 0.25,
        "principal point off by {}, {} px",
        c.cx - truth.cx,
        c.cy - truth.cy
    );
    assert!(d < 0.3, "max projection difference {d} px");
    assert!(cal.report.rms_px < 0.1, "rms {}", cal.report.rms_px);
}

fn calibrate_caliscope(name: &str) -> calib::Calibration {
    let spec = BoardSpec::load(Path::new("data/caliscope/board.toml")).unwrap();
    let video = format!("data/caliscope/{name}.mp4");
    calib::calibrate_inputs(&spec, &[video.into()], &CalibOptions::default()).unwrap()
}

#[test]
fn real_webcam_cam_0() {
    let cal = calibrate_caliscope("cam_0");
    let r = &cal.report;
    figure(
        "real video",
        "cam_0 (1280 x 720, caliscope)",
        "reference: opencv-contrib-python 5.1, 40 views, RMS 0.242 px, fx 877.0 (k3 = 0)",
        &format!(
            "{} views, RMS {:.3} px, held-out {:.3} px, fx {:.1}",
            r.views_used,
            r.rms_px,
            r.holdout_rms_px.unwrap_or(f64::NAN),
            cal.camera.fx
        ),
    );
    assert!(r.views_used >= 30, "{} views", r.views_used);
    // Regression guard at about 2x today's 0.104 px.
    assert!(r.rms_px < 0.2, "rms {}", r.rms_px);
    // Independent reference: bench/caliscope_reference.py (opencv-contrib-python 5.1.0's
    // CharucoDetector on every frame, calibrateCamera with k3 fixed at 0, the model
    // omnitrack picks here): 40 views, RMS 0.242 px, fx 877.04, fy 880.63 (the default
    // 5-coefficient fit: fx 876.28). omnitrack's fx lies 0.7 % from it today.
    assert!(
        (cal.camera.fx - 877.04).abs() < 13.0,
        "fx {}",
        cal.camera.fx
    );
    assert!((cal.camera.fx / cal.camera.fy - 1.0).abs() < 0.01);
}

#[test]
fn real_webcam_cam_2_is_not_ruined() {
    let cal = calibrate_caliscope("cam_2");
    let r = &cal.report;
    let c = &cal.camera;
    figure(
        "real video",
        "cam_2 (1280 x 720, caliscope)",
        "reference: opencv-contrib-python 5.1, 33 views, RMS 0.149 px, fx 648.7 (k3 = 0); naive OpenCV 4.6: RMS 2.57 px, fx 582",
        &format!(
            "{} views, RMS {:.3} px, held-out {:.3} px, fx {:.1}, k3 {:.1}",
            r.views_used,
            r.rms_px,
            r.holdout_rms_px.unwrap_or(f64::NAN),
            c.fx,
            c.dist[4]
        ),
    );
    assert!(r.views_used >= 30, "{} views", r.views_used);
    // Regression guard at about 2x today's 0.161 px.
    assert!(r.rms_px < 0.3, "rms {}", r.rms_px);
    // The naive pipeline: RMS 2.57 px, fx 582 / fy 541, k3 = -84.7. Independent
    // reference: bench/caliscope_reference.py (opencv-contrib-python 5.1.0, CharucoDetector,
    // calibrateCamera with k3 fixed at 0): 33 views, RMS 0.149 px, fx 648.70, fy 649.67.
    // (Its default fit overfits k3 = -81 and gets fx 636.4: the focal length of this
    // video is known to about 1 % only.) omnitrack's fx lies 0.7 % from it today.
    assert!((c.fx - 648.70).abs() < 10.0, "fx {}", c.fx);
    assert!((c.fx / c.fy - 1.0).abs() < 0.01, "aspect {}", c.fx / c.fy);
    assert!(c.dist[4].abs() < 5.0, "k3 {}", c.dist[4]);
    // Frame 42, whose corners a naive pipeline gets wrong by pixels, is measured right:
    // no used view is far off.
    let worst = r.per_view.iter().map(|v| v.rms_px).fold(0.0, f64::max);
    assert!(worst < 0.6, "worst per-view RMS {worst}");
    assert!(r.holdout_rms_px.unwrap() < 0.3);
    assert!(
        r.warnings.iter().any(|w| w.contains("poor coverage")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn one_bad_view_does_not_ruin_the_calibration() {
    let stand = StandConfig::default().at_resolution(1280, 720);
    let truth = stand.camera();
    let map = RayMap::new(&truth).unwrap();
    let board = Board::load(Path::new("calib/board.toml")).unwrap();
    let mut views: Vec<View> = stand
        .calibration_poses(board.spec.size_m(), 20, 5)
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let img = render_board_view(&stand, &map, &board.layout, p, k as u64).unwrap();
            calib::detect_view(&board, &img, &format!("view {k}")).unwrap()
        })
        .filter(|v| v.ids.len() >= 8)
        .collect();
    // A wrong detection: one view's corners land 3 px off, in a pattern no camera explains.
    for (i, c) in views[3].corners_px.iter_mut().enumerate() {
        c.0 += if i % 2 == 0 { 3.0 } else { -3.0 };
    }
    let bad = views[3].name.clone();
    let size = opencv::core::Size::new(1280, 720);
    let cal =
        calib::calibrate_views(&board.spec, views, size, vec![], &CalibOptions::default()).unwrap();
    let r = &cal.report;
    let rej = r
        .views_rejected
        .iter()
        .find(|v| v.input == bad)
        .expect("the bad view is rejected");
    assert!(
        rej.reason.starts_with("outlier: per-view RMS"),
        "{}",
        rej.reason
    );
    assert!(
        (cal.camera.fx / truth.fx - 1.0).abs() < 0.002,
        "fx {}",
        cal.camera.fx
    );
    assert!(r.rms_px < 0.2);
}

#[test]
fn an_input_given_twice_is_used_once() {
    let spec = BoardSpec::load(Path::new("data/caliscope/board.toml")).unwrap();
    let once = calib::calibrate_inputs(
        &spec,
        &["data/caliscope/cam_0.mp4".into()],
        &CalibOptions::default(),
    )
    .unwrap();
    let twice = calib::calibrate_inputs(
        &spec,
        &[
            "data/caliscope/cam_0.mp4".into(),
            "data/caliscope/../caliscope/cam_0.mp4".into(),
        ],
        &CalibOptions::default(),
    )
    .unwrap();
    assert_eq!(twice.report.views_used, once.report.views_used);
    assert_eq!(twice.camera, once.camera);
    assert!(
        twice
            .report
            .warnings
            .iter()
            .any(|w| w.contains("cam_0.mp4: the same file as data/caliscope/cam_0.mp4")),
        "{:?}",
        twice.report.warnings
    );
}

/// The RMS (px) of the calibration of `views` started from the true camera (OpenCV's
/// calibrateCamera with the true intrinsics as its guess, restarted from its result until
/// the RMS stops falling): the minimum the views have near the truth.
fn rms_started_at_the_truth(
    spec: &BoardSpec,
    views: &[&View],
    truth: &Camera,
    fix_k3: bool,
) -> f64 {
    use opencv::calib3d;
    use opencv::core::{Mat, Point2f, Point3f, TermCriteria, TermCriteria_Type, Vector};
    use opencv::prelude::*;
    let obj: Vector<Vector<Point3f>> = views
        .iter()
        .map(|v| {
            v.ids
                .iter()
                .map(|&id| {
                    let (x, y) = spec.corner_m(id as usize);
                    Point3f::new(x as f32, y as f32, 0.0)
                })
                .collect()
        })
        .collect();
    let img: Vector<Vector<Point2f>> = views
        .iter()
        .map(|v| {
            v.corners_px
                .iter()
                .map(|&(x, y)| Point2f::new(x, y))
                .collect()
        })
        .collect();
    let mut k = Mat::from_slice_2d(&[
        [truth.fx, 0.0, truth.cx],
        [0.0, truth.fy, truth.cy],
        [0.0, 0.0, 1.0],
    ])
    .unwrap();
    let mut dist = truth.dist.clone();
    if fix_k3 {
        dist[4] = 0.0;
    }
    let mut d = Mat::from_slice(&dist).unwrap().try_clone().unwrap();
    let mut flags = calib3d::CALIB_USE_INTRINSIC_GUESS | calib3d::CALIB_USE_LU;
    if fix_k3 {
        flags |= calib3d::CALIB_FIX_K3;
    }
    let criteria = TermCriteria::new(
        TermCriteria_Type::COUNT as i32 + TermCriteria_Type::EPS as i32,
        300,
        1e-12,
    )
    .unwrap();
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let (mut r, mut t) = (Vector::<Mat>::new(), Vector::<Mat>::new());
        let size = opencv::core::Size::new(truth.width as i32, truth.height as i32);
        let rms = calib3d::calibrate_camera(
            &obj, &img, size, &mut k, &mut d, &mut r, &mut t, flags, criteria,
        )
        .unwrap();
        if rms >= best * (1.0 - 1e-6) {
            return best.min(rms);
        }
        best = rms;
    }
    best
}

/// How one calibration of [`no_calibration_stops_silently_in_a_wrong_minimum`] ended:
/// its RMS over that of the fit started at the truth, the largest |z| of fx, fy, cx, cy
/// against the truth, fx's relative error, and the seconds spent calibrating; or the
/// error it was refused with.
type Ending = Result<(f64, f64, f64, f64), String>;

/// Renders 16 board views of `seed` on `stand`, calibrates them (no folds) and judges the
/// result against the true camera.
fn calibrate_and_judge(stand: &StandConfig, map: &RayMap, seed: u64) -> Ending {
    let truth = stand.camera();
    let board = Board::load(Path::new("calib/board.toml")).unwrap();
    let poses = stand.calibration_poses(board.spec.size_m(), 16, seed);
    let views: Vec<View> = poses
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let img =
                render_board_view(stand, map, &board.layout, p, 1000 * seed + k as u64).unwrap();
            calib::detect_view(&board, &img, &format!("view {k}")).unwrap()
        })
        .filter(|v| v.ids.len() >= 8)
        .collect();
    let size = opencv::core::Size::new(stand.width as i32, stand.height as i32);
    let opts = CalibOptions {
        folds: 0,
        ..CalibOptions::default()
    };
    let t = std::time::Instant::now();
    let cal = calib::calibrate_views(&board.spec, views.clone(), size, vec![], &opts)
        .map_err(|e| e.to_string())?;
    let secs = t.elapsed().as_secs_f64();
    let c = &cal.camera;
    let used: Vec<&View> = cal
        .report
        .per_view
        .iter()
        .map(|p| views.iter().find(|v| v.name == p.input).unwrap())
        .collect();
    let best = rms_started_at_the_truth(&board.spec, &used, &truth, c.dist[4] == 0.0);
    let cov = c.intrinsics_cov.as_ref().unwrap();
    let z = [
        (c.fx - truth.fx) / cov[(0, 0)].sqrt(),
        (c.fy - truth.fy) / cov[(1, 1)].sqrt(),
        (c.cx - truth.cx) / cov[(2, 2)].sqrt(),
        (c.cy - truth.cy) / cov[(3, 3)].sqrt(),
    ];
    let zmax = z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    eprintln!(
        "seed {seed}: {} of {} views, RMS {:.4} px (from the truth {best:.4}), fx {:+.3} %, largest |z| {zmax:.1}",
        used.len(),
        views.len(),
        c.rms_px,
        100.0 * (c.fx / truth.fx - 1.0)
    );
    Ok((c.rms_px / best, zmax, c.fx / truth.fx - 1.0, secs))
}

/// Fifty calibrations of the kind tests/uncertainty.rs makes (960x540, 16 rendered views
/// each, no held-out folds; rendered with 2 samples per pixel to save time): none is
/// silently wrong. OpenCV's optimiser, started at its own guess, used to stop before the
/// minimum (its 30 iterations, or a stalled damping) in 6 of them, at 1.2 to 2.3 times
/// the RMS with fx up to 50 % off, and nothing said so. A calibration is wrong when its
/// RMS exceeds that of the fit started at the true camera on the same views by more than
/// 1 %, or when fx, fy, cx or cy is off the truth by more than 5 of its own standard
/// deviations (camera.yaml's covariance); refused ones (an error with the reason) are not
/// silent.
#[test]
fn no_calibration_stops_silently_in_a_wrong_minimum() {
    use rayon::prelude::*;
    let mut stand = StandConfig::default().at_resolution(960, 540);
    stand.samples = 2;
    let map = RayMap::new(&stand.camera()).unwrap();
    let start = std::time::Instant::now();
    let results: Vec<(u64, Ending)> = (0..50u64)
        .into_par_iter()
        .map(|seed| (seed, calibrate_and_judge(&stand, &map, seed)))
        .collect();
    let secs = start.elapsed().as_secs_f64();
    let refused: Vec<String> = results
        .iter()
        .filter_map(|(s, r)| r.as_ref().err().map(|e| format!("seed {s}: {e}")))
        .collect();
    let wrong: Vec<String> = results
        .iter()
        .filter_map(|(s, r)| match r {
            Ok((ratio, z, _, _)) if *ratio > 1.01 || *z > 5.0 => Some(format!(
                "seed {s}: RMS {ratio:.3} x the minimum near the truth, |z| {z:.1}"
            )),
            _ => None,
        })
        .collect();
    let ok: Vec<&(f64, f64, f64, f64)> = results
        .iter()
        .filter_map(|(_, r)| r.as_ref().ok())
        .collect();
    let worst = |f: fn(&(f64, f64, f64, f64)) -> f64| ok.iter().map(|r| f(r)).fold(0.0, f64::max);
    figure(
        "calibration",
        "calibrations that end away from the minimum without a word",
        "50 calibrations, 960x540, 16 rendered views each, no folds",
        &format!(
            "{} wrong, {} refused; worst RMS {:.4} x the minimum near the truth, worst |z| of fx, fy, cx, cy {:.1}, worst fx {:.2} %; {secs:.0} s ({:.1} s of it calibrating)",
            wrong.len(),
            refused.len(),
            worst(|r| r.0),
            worst(|r| r.1),
            100.0 * worst(|r| r.2.abs()),
            ok.iter().map(|r| r.3).sum::<f64>()
        ),
    );
    // 6 of 50 before the fit was run to convergence; 0 today (worst |z| 2.3).
    assert!(wrong.is_empty(), "silently wrong: {wrong:?}");
    // Refusing is allowed but should stay rare: none today.
    assert!(refused.len() <= 2, "refused: {refused:?}");
}
