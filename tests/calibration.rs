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
    // Regression guards at about 2x today's figures (fx 0.017 %, fy 0.014 %, cx 0.40 px,
    // cy 0.05 px, 0.219 px, RMS 0.050 px).
    assert!(
        efx < 0.0004 && efy < 0.0004,
        "focal lengths off by {efx}, {efy}"
    );
    assert!((c.cx - truth.cx).abs() < 0.8 && (c.cy - truth.cy).abs() < 0.8);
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
            .any(|w| w.contains("cam_0.mp4: given more than once")),
        "{:?}",
        twice.report.warnings
    );
}
