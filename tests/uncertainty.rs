//! Uncertainty against the simulated stand's ground truth: the per-frame standard errors
//! of P and phi in run.csv.

mod common {
    pub mod cli;
    pub mod figure;
    pub mod render;
    pub mod ride;
    pub mod stand;
    pub mod truth;
    pub mod truth_files;
    pub mod video;
}
use common::cli::omnitrack;
use common::figure::figure;
use common::render::Scene;
use common::ride::ride;
use common::stand::robot;
use common::truth::{errors_against, timed};
use common::truth_files::write_truth;
use common::video::render_video;
use omnitrack::sim::stand::StandConfig;
use omnitrack::stats::compare::pose_error;
use omnitrack::track::{track, FrameSource, TrackOptions};

#[test]
fn per_frame_sigmas_match_the_errors_against_the_truth() {
    // 60 poses from two simulated runs, all over the field, 1080p H.264, the true camera
    // and floor frame: what is left is the image's error, which the sigmas describe.
    let stand = StandConfig::default().at_resolution(1920, 1080);
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("run.mp4");
    let mut truth = Vec::new();
    for seed in [3, 4] {
        truth.extend(ride(seed, 30));
    }
    for (k, p) in truth.iter_mut().enumerate() {
        p.time_s = k as f64 / 30.0;
    }
    render_video(&stand, &Scene::of(&stand), &truth, &|_, _| vec![], &video);
    // The poses are far apart: no jump gate.
    let mut robot = robot();
    robot.max_speed_m_s = 1e3;
    let (samples, report) = track(
        &FrameSource::Video(video),
        &stand.true_stand(&robot),
        &TrackOptions::default(),
    )
    .unwrap();
    assert_eq!(samples.len(), truth.len(), "gaps: {:?}", report.gaps);
    let noise = report.corner_noise.unwrap();
    let (mut zp, mut za, mut sp2, mut sa2) = (0.0, 0.0, 0.0, 0.0);
    let true_poses = timed(&truth);
    for s in &samples {
        let e = pose_error(&s.into(), &true_poses[s.frame as usize]);
        let (e_mm, e_deg) = (e.position_m * 1000.0, e.heading_deg);
        let (sp, sa) = (s.sigma_xy_mm.unwrap(), s.sigma_phi_deg.unwrap());
        zp += (e_mm / sp).powi(2);
        za += (e_deg / sa).powi(2);
        sp2 += sp * sp;
        sa2 += sa * sa;
    }
    let errors = errors_against(&samples, &truth);
    let r = |v: f64| (v / samples.len() as f64).sqrt();
    let (zp, za) = (r(zp), r(za));
    figure(
        "uncertainty",
        "per-frame sigmas against the errors (RMS of error / sigma; 1 = right)",
        "1080p, true camera and floor frame, 60 frames",
        &format!(
            "P {zp:.2} (sigma {:.4} mm, error {:.4} mm RMS), phi {za:.2} (sigma {:.4} deg, error {:.4} deg RMS); side offset noise {:.3} px, tilt {:.3} px",
            r(sp2),
            errors.position_rms_mm().unwrap(),
            r(sa2),
            errors.heading_rms_deg().unwrap(),
            noise.side_offset_noise_px,
            noise.side_tilt_noise_px
        ),
    );
    assert!((0.7..=1.4).contains(&zp), "P: RMS error / sigma {zp}");
    assert!((0.7..=1.4).contains(&za), "phi: RMS error / sigma {za}");
}

mod stand_uncertainty {
    use super::*;
    use nalgebra::{DMatrix, DVector, Vector3};
    use omnitrack::calib::{self, CalibOptions, View};
    use omnitrack::model::camera::Camera;
    use omnitrack::model::floor_frame::FloorFrame;
    use omnitrack::model::targets::board::Board;
    use omnitrack::model::targets::sheet::SheetSpec;
    use omnitrack::sim::render::RayMap;
    use omnitrack::sim::stand::{render_board_view, StandConfig};
    use omnitrack::track::field::{marker_pixels, Propagator};
    use opencv::core::{Point2f, Point3f, Vector};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::path::Path;

    /// Noise of the sheet's corner pixels (px): about what the edge refinement gives.
    const SHEET_NOISE_PX: f64 = 0.05;

    fn stand() -> StandConfig {
        StandConfig::default().at_resolution(960, 540)
    }

    /// Calibrates from `n` board views rendered with `seed` (no held-out folds).
    fn calibrate(stand: &StandConfig, n: usize, seed: u64) -> Camera {
        let truth = stand.camera();
        let map = RayMap::new(&truth).unwrap();
        let board = Board::load(Path::new("calib/board.toml")).unwrap();
        let poses = stand.calibration_poses(board.spec.size_m(), n, seed);
        let views: Vec<View> = poses
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let img = render_board_view(stand, &map, &board.layout, p, 1000 * seed + k as u64)
                    .unwrap();
                calib::detect_view(&board, &img, &format!("view {k}")).unwrap()
            })
            .filter(|v| v.ids.len() >= 8)
            .collect();
        let size = opencv::core::Size::new(stand.width as i32, stand.height as i32);
        let opts = CalibOptions {
            folds: 0,
            ..CalibOptions::default()
        };
        let cal = calib::calibrate_views(&board.spec, views, size, vec![], &opts).unwrap();
        cal.camera
    }

    /// The A0 sheet's marker corners in the middle of the field (floor frame), and their
    /// true pixels.
    fn sheet_points(stand: &StandConfig) -> (Vector<Point3f>, Vec<(f64, f64)>) {
        // Twice the A0 sheet (2.4 x 1.7 m): seen head-on from 4 m, one A0 sheet fixes the
        // floor's tilt so loosely (0.4 deg at 960x540) that noise flips solvePnP between
        // its two mirror solutions, and no linear model holds.
        let sheet = SheetSpec::load(Path::new("calib/a0_sheet.toml"))
            .unwrap()
            .scaled(2.0);
        let off = (
            0.5 * (stand.field_m.0 - sheet.width_m),
            0.5 * (stand.field_m.1 - sheet.height_m),
        );
        let (cam, g) = (stand.camera(), stand.true_floor_frame());
        let mut obj = Vector::new();
        let mut px = Vec::new();
        for m in &sheet.markers {
            for (x, y) in m.corners_m() {
                let f = Vector3::new(x + off.0, y + off.1, 0.0);
                obj.push(Point3f::new(f.x as f32, f.y as f32, 0.0));
                px.push(
                    cam.project_camera_point(&(g.r_floor_to_camera * f + g.t_floor_to_camera_m)),
                );
            }
        }
        (obj, px)
    }

    /// The floor frame solved with `cam` from the sheet pixels `px` plus `noise`.
    fn ground(cam: &Camera, obj: &Vector<Point3f>, px: &[(f64, f64)], noise: &[f64]) -> FloorFrame {
        let img: Vector<Point2f> = px
            .iter()
            .enumerate()
            .map(|(i, p)| {
                Point2f::new((p.0 + noise[2 * i]) as f32, (p.1 + noise[2 * i + 1]) as f32)
            })
            .collect();
        calib::floor_frame::solve_ground(cam, obj, &img, &[obj.len()]).unwrap()
    }

    fn gaussian(n: usize, sd: f64, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<f64> {
        let d = Normal::new(0.0, sd).unwrap();
        (0..n).map(|_| d.sample(rng)).collect()
    }

    /// The field's centre and four points near its corners (m).
    const POINTS: [(f64, f64); 5] = [(1.5, 1.2), (0.2, 0.2), (2.8, 0.2), (2.8, 2.2), (0.2, 2.2)];

    #[test]
    fn linear_propagation_agrees_with_monte_carlo() {
        // One calibration and floor frame; Monte Carlo: intrinsics drawn from their
        // covariance and sheet pixels with their noise, the floor frame re-solved
        // (solvePnP) with them, the fixed marker pixels measured with both.
        let stand = stand();
        let cam = calibrate(&stand, 10, 1);
        let (obj, px) = sheet_points(&stand);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let noise0 = gaussian(2 * px.len(), SHEET_NOISE_PX, &mut rng);
        let observed: Vec<(f64, f64)> = px
            .iter()
            .enumerate()
            .map(|(i, p)| (p.0 + noise0[2 * i], p.1 + noise0[2 * i + 1]))
            .collect();
        let g0 = ground(&cam, &obj, &observed, &vec![0.0; 2 * px.len()]);
        let robot = robot();
        let mut prop = Propagator::new(&cam, &g0, &robot).unwrap();
        let cov = cam.intrinsics_cov.clone().unwrap();
        let eig = cov.clone().symmetric_eigen();
        let root =
            &eig.eigenvectors * DMatrix::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0).sqrt()));
        // The sheet noise the floor frame's covariance assumes: its residual variance.
        let n = px.len() as f64;
        let sd_sheet = g0.reprojection_px * (n / (2.0 * n - 6.0)).sqrt();
        let normal = Normal::new(0.0, 1.0).unwrap();
        let trials = 300;
        for &p in &POINTS {
            let pix = marker_pixels(&stand.camera(), &stand.true_floor_frame(), &robot, p);
            let (sxy_lin, sphi_lin) =
                omnitrack::track::sigma::sigmas(&prop.covariance_at_pixels(&pix).unwrap());
            let m0 = prop.measure(&pix).unwrap();
            let (mut se, mut sa) = (0.0, 0.0);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(77);
            for _ in 0..trials {
                let z = DVector::from_fn(cov.nrows(), |_, _| normal.sample(&mut rng));
                let d = &root * z;
                let mut c = cam.clone();
                c.fx += d[0];
                c.fy += d[1];
                c.cx += d[2];
                c.cy += d[3];
                for (k, v) in c.dist.iter_mut().enumerate() {
                    *v += d[4 + k];
                }
                // Around the observed sheet pixels, with their noise.
                let g = ground(
                    &c,
                    &obj,
                    &observed,
                    &gaussian(2 * px.len(), sd_sheet, &mut rng),
                );
                let mut pr = Propagator::new(&c, &g, &robot).unwrap();
                let m = pr.measure(&pix).unwrap();
                se += (m.x - m0.x).powi(2) + (m.y - m0.y).powi(2);
                sa += omnitrack::model::trajectory::wrap_deg((m.z - m0.z).to_degrees()).powi(2);
            }
            let (sxy_mc, sphi_mc) = (
                (se / trials as f64).sqrt() * 1000.0,
                (sa / trials as f64).sqrt(),
            );
            figure(
                "uncertainty",
                "stand uncertainty: linear propagation vs Monte Carlo (300 draws, floor frame re-solved)",
                &format!("960x540, 10 views, point ({:.1}, {:.1}) m", p.0, p.1),
                &format!(
                    "linear {sxy_lin:.3} mm, {sphi_lin:.4} deg; Monte Carlo {sxy_mc:.3} mm, {sphi_mc:.4} deg"
                ),
            );
            // Within 5.1 % today (phi at (0.2, 2.2) m; P within 3.0 %); 300 draws estimate
            // a deviation to about 4 %, so 10 % is 2.5 of their standard errors.
            assert!(
                (sxy_lin / sxy_mc - 1.0).abs() < 0.10,
                "{sxy_lin} vs {sxy_mc}"
            );
            assert!(
                (sphi_lin / sphi_mc - 1.0).abs() < 0.10,
                "{sphi_lin} vs {sphi_mc}"
            );
        }
    }

    #[test]
    fn predicted_uncertainty_matches_the_spread_of_independent_calibrations() {
        // Ten independent stands: each calibrated from its own 16 rendered views and its
        // floor frame solved from its own noisy sheet pixels; the same true marker
        // pixels measured through each. The spread of the results about the truth
        // against the uncertainty each stand predicts for itself.
        let stand = stand();
        let (obj, px) = sheet_points(&stand);
        let robot = robot();
        let seeds = 10u64;
        let cams: Vec<Camera> = (0..seeds).map(|s| calibrate(&stand, 16, 100 + s)).collect();
        // Every calibration counts: the fit is run to convergence, so none stops short
        // of its minimum (seed 101 used to, at RMS 0.148 px against 0.07 px with fx 8 %
        // off; tests/calibration.rs checks 50 such calibrations).
        let good: Vec<(u64, &Camera)> = (0..seeds).zip(&cams).collect();
        let rms_max = cams.iter().map(|c| c.rms_px).fold(0.0, f64::max);
        assert!(rms_max < 0.12, "a calibration's RMS is {rms_max} px");
        let mut err2 = vec![(0.0, 0.0); POINTS.len()];
        let mut pred2 = vec![(0.0, 0.0); POINTS.len()];
        for &(seed, cam) in &good {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(200 + seed);
            let g = ground(
                cam,
                &obj,
                &px,
                &gaussian(2 * px.len(), SHEET_NOISE_PX, &mut rng),
            );
            let mut prop = Propagator::new(cam, &g, &robot).unwrap();
            for (k, &p) in POINTS.iter().enumerate() {
                let pix = marker_pixels(&stand.camera(), &stand.true_floor_frame(), &robot, p);
                let m = prop.measure(&pix).unwrap();
                let (sxy, sphi) =
                    omnitrack::track::sigma::sigmas(&prop.covariance_at_pixels(&pix).unwrap());
                err2[k].0 += ((m.x - p.0).powi(2) + (m.y - p.1).powi(2)) * 1e6;
                err2[k].1 +=
                    omnitrack::model::trajectory::wrap_deg(m.z.to_degrees() - robot.yaw_offset_deg)
                        .powi(2);
                pred2[k].0 += sxy * sxy;
                pred2[k].1 += sphi * sphi;
            }
        }
        let n_good = good.len();
        let r = |v: f64| (v / n_good as f64).sqrt();
        let (mut all_e, mut all_p) = ((0.0, 0.0), (0.0, 0.0));
        for (k, p) in POINTS.iter().enumerate() {
            figure(
                "uncertainty",
                "stand uncertainty: predicted vs spread of independent calibrations and floor frames",
                &format!("960x540, {n_good} stands of 16 views, point ({:.1}, {:.1}) m", p.0, p.1),
                &format!(
                    "P predicted {:.2} mm, spread {:.2} mm; phi predicted {:.4} deg, spread {:.4} deg",
                    r(pred2[k].0),
                    r(err2[k].0),
                    r(pred2[k].1),
                    r(err2[k].1)
                ),
            );
            all_e = (all_e.0 + err2[k].0, all_e.1 + err2[k].1);
            all_p = (all_p.0 + pred2[k].0, all_p.1 + pred2[k].1);
        }
        let (rp, ra) = ((all_e.0 / all_p.0).sqrt(), (all_e.1 / all_p.1).sqrt());
        figure(
            "uncertainty",
            "stand uncertainty: spread / predicted over the 5 points",
            &format!("960x540, {n_good} stands of 16 views"),
            &format!("P {rp:.2}, phi {ra:.2}"),
        );
        // 1.03 and 0.93 today.
        assert!(
            (1.0 / 1.5..=1.5).contains(&rp),
            "P: spread / predicted {rp}"
        );
        assert!(
            (1.0 / 1.5..=1.5).contains(&ra),
            "phi: spread / predicted {ra}"
        );
    }
}

#[test]
fn uncertainty_command_writes_the_map_and_json_and_names_a_file_without_covariance() {
    let dir = tempfile::tempdir().unwrap();
    let stand = StandConfig::default();
    let (cam_path, ground_path) = write_truth(&stand, dir.path());
    let out = dir.path().join("map.svg");
    let json = dir.path().join("map.json");
    let args = |c: &std::path::Path, g: &std::path::Path| {
        vec![
            "uncertainty".to_string(),
            "--camera".into(),
            c.display().to_string(),
            "--ground".into(),
            g.display().to_string(),
            "--robot".into(),
            "data/robot.toml".into(),
            "--out".into(),
            out.display().to_string(),
            "--json".into(),
            json.display().to_string(),
        ]
    };
    // The simulator's true camera has no covariance: one line naming the file.
    let a = args(&cam_path, &ground_path);
    let (code, _, err) = omnitrack(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains(&format!(
            "{}: no `intrinsics_covariance`",
            cam_path.display()
        )),
        "{err}"
    );
    // With covariances: fx, fy, cx, cy known to 1 px, the floor frame from a nominal sheet.
    let mut cam = stand.camera();
    let mut cov = nalgebra::DMatrix::zeros(9, 9);
    for i in 0..4 {
        cov[(i, i)] = 1.0;
    }
    cam.intrinsics_cov = Some(cov);
    cam.save(&omnitrack::io::OutputSet::at_once(), &cam_path)
        .unwrap();
    let a = args(&cam_path, &ground_path);
    let (code, _, err) = omnitrack(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!("{}: no `pose_covariance`", ground_path.display())),
        "{err}"
    );
    let g =
        omnitrack::calib::floor_frame::nominal_floor_frame(&cam, (3.0, 2.4), 4.07, 0.1).unwrap();
    g.save(&omnitrack::io::OutputSet::at_once(), &ground_path)
        .unwrap();
    let (code, stdout, err) = omnitrack(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("centre (1.50, 1.20) m"), "{stdout}");
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.contains("<svg") && svg.contains(" mm"), "map");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let points = j["points"].as_array().unwrap();
    assert_eq!(points.len(), 31 * 25);
    let max_xy = j["max_sigma_xy_mm"].as_f64().unwrap();
    let max_phi = j["max_sigma_phi_deg"].as_f64().unwrap();
    for p in points {
        for k in ["x_m", "y_m", "sigma_xy_mm", "sigma_phi_deg"] {
            assert!(p[k].as_f64().unwrap().is_finite(), "{p}");
        }
        assert!(p["sigma_xy_mm"].as_f64().unwrap() <= max_xy);
        assert!(p["sigma_phi_deg"].as_f64().unwrap() <= max_phi);
    }
    // A pinhole-scale check: about (4.07 - 0.35) m / 3010 px per px of error, a little
    // less where the floor frame, re-solved with the intrinsics, compensates.
    let c = &points[12 * 31 + 15];
    assert_eq!(
        (c["x_m"].as_f64().unwrap(), c["y_m"].as_f64().unwrap()),
        (1.5, 1.2)
    );
    let s = c["sigma_xy_mm"].as_f64().unwrap();
    assert!(
        s > 0.0 && s < 2.0 * 1000.0 * 3.72 / 3010.0 * 2f64.sqrt(),
        "{s}"
    );
    assert_eq!(j["unseen_points"].as_u64(), Some(0));
    // A field larger than the camera sees: only the points where the whole marker is in
    // the image are mapped (said with a warning), none beyond the image.
    let mut big = a.clone();
    big.extend([
        "--field-m".into(),
        "8x8".into(),
        "--step-m".into(),
        "0.2".into(),
    ]);
    let (code, _, err) = omnitrack(&big.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("grid points left out of the map"), "{err}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let (seen, unseen) = (
        j["points"].as_array().unwrap(),
        j["unseen_points"].as_u64().unwrap(),
    );
    assert_eq!(seen.len() as u64 + unseen, 41 * 41);
    assert!(unseen > 0 && !seen.is_empty());
    let robot =
        omnitrack::model::targets::robot::RobotSpec::load(std::path::Path::new("data/robot.toml"))
            .unwrap();
    for p in seen {
        let at = (p["x_m"].as_f64().unwrap(), p["y_m"].as_f64().unwrap());
        for (u, v) in omnitrack::track::field::marker_pixels(&cam, &g, &robot, at) {
            assert!(
                u >= 0.0 && v >= 0.0 && u < 3840.0 && v < 2160.0,
                "{at:?}: ({u}, {v})"
            );
        }
    }
    // A grid step larger than the field, and an impossible covariance, are refused.
    let mut coarse = a.clone();
    coarse.extend(["--step-m".into(), "5".into()]);
    let (code, _, err) = omnitrack(&coarse.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("grid step of 5 m does not fit"), "{err}");
    let mut bad = cam.clone();
    let mut cov = bad.intrinsics_cov.clone().unwrap();
    cov[(0, 0)] = -1.0;
    bad.intrinsics_cov = Some(cov);
    bad.save(&omnitrack::io::OutputSet::at_once(), &cam_path)
        .unwrap();
    let (code, _, err) = omnitrack(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("field `intrinsics_covariance`: variance (0, 0) = -1 is negative"),
        "{err}"
    );
}

#[test]
fn calibrate_report_gives_the_stand_uncertainty_at_the_centre_and_corners() {
    use omnitrack::model::targets::board::Board;
    use omnitrack::sim::render::RayMap;
    use omnitrack::sim::stand::render_board_view;
    let dir = tempfile::tempdir().unwrap();
    let stand = StandConfig::default().at_resolution(960, 540);
    let map = RayMap::new(&stand.camera()).unwrap();
    let board = Board::load(std::path::Path::new("calib/board.toml")).unwrap();
    let views = dir.path().join("views");
    std::fs::create_dir(&views).unwrap();
    for (k, p) in stand
        .calibration_poses(board.spec.size_m(), 12, 3)
        .iter()
        .enumerate()
    {
        let img = render_board_view(&stand, &map, &board.layout, p, k as u64).unwrap();
        let path = views.join(format!("v{k:02}.png"));
        omnitrack::io::media::write_image(&omnitrack::io::OutputSet::at_once(), &path, &img, 95)
            .unwrap();
    }
    let cam = dir.path().join("camera.yaml");
    let report = dir.path().join("report.json");
    let (code, stdout, err) = omnitrack(&[
        "calibrate",
        "--out",
        cam.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--folds",
        "0",
        "--camera-height-m",
        "4.07",
        views.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("stand uncertainty (nominal"), "{stdout}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let u = &j["stand_uncertainty"];
    assert!(u["floor_frame"].as_str().unwrap().starts_with("nominal"));
    let pts = u["points"].as_array().unwrap();
    assert_eq!(pts.len(), 5);
    let xy: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| (p["x_m"].as_f64().unwrap(), p["y_m"].as_f64().unwrap()))
        .collect();
    assert_eq!(
        xy,
        [(1.5, 1.2), (0.0, 0.0), (3.0, 0.0), (3.0, 2.4), (0.0, 2.4)]
    );
    let s: Vec<f64> = pts
        .iter()
        .map(|p| p["sigma_xy_mm"].as_f64().unwrap())
        .collect();
    // Straight down over the centre: the centre is the best-known point of the field.
    assert!(s.iter().all(|v| v.is_finite() && *v > 0.0), "{s:?}");
    assert!(s[1..].iter().all(|v| *v > s[0]), "{s:?}");
    // The camera file carries the covariance the report was computed from.
    let c = omnitrack::model::camera::Camera::load(&cam).unwrap();
    assert_eq!(c.intrinsics_cov.unwrap().nrows(), 9);
}
