//! The lens models: the simulator's own lens inversion against OpenCV's point
//! undistortion (the measurement's) to 1e-6 px on the three lens models over the whole 4K
//! image; the fisheye and rational models calibrated back from rendered views, and
//! undistortion against rendered ground truth; and a fisheye lens end to end on the
//! simulated stand (1080p): the floor frame from the sheet, the sheet check with and
//! without the floor frame, and tracking a run, all through the fisheye model (OpenCV's
//! fisheye point undistortion; the floor frame solved on normalized coordinates).

mod common {
    pub mod figure;
    pub mod render;
    pub mod ride;
    pub mod stand;
    pub mod truth;
}
use common::figure::figure;
use common::render::{renderer, Scene};
use common::ride::ride;
use common::stand::robot;
use common::truth::errors_against;
use nalgebra::Point3;
use omnitrack::calib::{self, CalibOptions, View};
use omnitrack::check::check_images;
use omnitrack::detect::rays::undistort_to_normalized;
use omnitrack::model::camera::{Camera, LensModel};
use omnitrack::model::stand::{Field, Stand};
use omnitrack::model::targets::board::Board;
use omnitrack::model::targets::sheet::SheetSpec;
use omnitrack::sim::dataset::{render_sheets, sheet_placements, SheetPlacement};
use omnitrack::sim::lens::pixel_to_normalized;
use omnitrack::sim::render::RayMap;
use omnitrack::sim::run_video::exposure_span;
use omnitrack::sim::stand::{render_board_view, StandConfig};
use omnitrack::sim::video::{VideoSettings, VideoWriter};
use omnitrack::track::{track, FrameSource, TrackOptions};
use opencv::core::Point2d;
use std::path::Path;
use std::sync::Arc;

fn cam(model: LensModel, dist: Vec<f64>) -> Camera {
    Camera {
        width: 3840,
        height: 2160,
        fx: 2900.0,
        fy: 2903.0,
        cx: 1915.0,
        cy: 1082.0,
        dist,
        model,
        rms_px: 0.0,
        intrinsics_cov: None,
        readout_s: 0.0,
    }
}

#[test]
fn sim_inversion_matches_opencv_to_1e6_px() {
    for c in [
        cam(
            LensModel::Standard,
            vec![-0.32, 0.11, 0.0006, -0.0004, -0.02],
        ),
        cam(
            LensModel::Rational,
            vec![-0.3, 0.09, 0.0005, -0.0003, -0.01, 0.01, 0.002, 0.0],
        ),
        cam(LensModel::Fisheye, vec![-0.05, 0.012, -0.002, 0.0003]),
    ] {
        let mut px = Vec::new();
        for j in 0..=18 {
            for i in 0..=32 {
                let u = i as f64 / 32.0 * (c.width as f64 - 1.0);
                let v = j as f64 / 18.0 * (c.height as f64 - 1.0);
                px.push(Point2d::new(u, v));
            }
        }
        let mut cv = Vec::new();
        undistort_to_normalized(&c, &px, &mut cv).unwrap();
        let mut worst: f64 = 0.0;
        for (p, o) in px.iter().zip(&cv) {
            let (x, y) = pixel_to_normalized(&c, p.x, p.y).expect("converges");
            // Compare in pixels of the undistorted image (normalized * focal length).
            worst = worst.max(((x - o.x) * c.fx).hypot((y - o.y) * c.fy));
        }
        assert!(worst < 1e-6, "{:?}: {worst:e} px", c.model);
    }
}

fn views(stand: &StandConfig, n: usize) -> (Board, Vec<View>) {
    let map = RayMap::new(&stand.camera()).unwrap();
    let board = Board::load(Path::new("calib/board.toml")).unwrap();
    let v = stand
        .calibration_poses(board.spec.size_m(), n, 17)
        .iter()
        .enumerate()
        .map(|(k, p)| {
            calib::detect_view(
                &board,
                &render_board_view(stand, &map, &board.layout, p, k as u64).unwrap(),
                &format!("v{k}"),
            )
            .unwrap()
        })
        .filter(|v| v.ids.len() >= 8)
        .collect();
    (board, v)
}

#[test]
fn fisheye_and_rational_models_recover_their_cameras() {
    // A fisheye lens on the stand.
    let mut stand = StandConfig::default().at_resolution(1280, 720);
    stand.dist = vec![0.08, -0.02, 0.004, 0.0];
    let mut truth = stand.camera();
    truth.model = LensModel::Fisheye;
    let stand_fisheye = FisheyeStand {
        stand: stand.clone(),
        camera: truth.clone(),
    };
    let (board, v) = stand_fisheye.views(24);
    let opts = CalibOptions {
        model: LensModel::Fisheye,
        ..CalibOptions::default()
    };
    let cal = calib::calibrate_views(
        &board.spec,
        v,
        opencv::core::Size::new(1280, 720),
        vec![],
        &opts,
    )
    .unwrap();
    let fx_err_pct = 100.0 * (cal.camera.fx / truth.fx - 1.0);
    figure(
        "calibration",
        "fisheye model, 24 rendered views",
        "1280 x 720",
        &format!(
            "fx {fx_err_pct:+.3} %, k1 {:.4} (true 0.08), RMS {:.3} px",
            cal.camera.dist[0], cal.report.rms_px
        ),
    );
    assert_eq!(cal.camera.model, LensModel::Fisheye);
    // Regression guards at about 2x today's figures (fx 0.044 %, k1 0.0015 off, 0.056 px).
    assert!(
        fx_err_pct.abs() < 0.1 && (cal.camera.fy / truth.fy - 1.0).abs() < 0.001,
        "fx {fx_err_pct} %"
    );
    assert!(
        (cal.camera.dist[0] - 0.08).abs() < 0.004,
        "k1 {}",
        cal.camera.dist[0]
    );
    assert!(cal.report.rms_px < 0.12);

    // The rational model on the standard lens: same camera, 8 coefficients.
    let stand = StandConfig::default().at_resolution(1280, 720);
    let (board, v) = views(&stand, 24);
    let opts = CalibOptions {
        model: LensModel::Rational,
        ..CalibOptions::default()
    };
    let cal = calib::calibrate_views(
        &board.spec,
        v,
        opencv::core::Size::new(1280, 720),
        vec![],
        &opts,
    )
    .unwrap();
    let fx_err_pct = 100.0 * (cal.camera.fx / stand.fx - 1.0);
    figure(
        "calibration",
        "rational model, 24 rendered views",
        "1280 x 720",
        &format!("fx {fx_err_pct:+.3} %, RMS {:.3} px", cal.report.rms_px),
    );
    assert_eq!(cal.camera.dist.len(), 8);
    // Regression guards at about 2x today's figures (fx 0.134 %, 0.064 px).
    assert!(fx_err_pct.abs() < 0.3, "fx {fx_err_pct} %");
    assert!(cal.report.rms_px < 0.13);
}

/// The stand seen through a fisheye camera (rendering takes any camera model).
struct FisheyeStand {
    stand: StandConfig,
    camera: Camera,
}

impl FisheyeStand {
    fn views(&self, n: usize) -> (Board, Vec<View>) {
        use omnitrack::sim::render::{render_still, PlanarObject, StillOptions};
        use omnitrack::sim::surfaces::BoardSurface;
        let map = RayMap::new(&self.camera).unwrap();
        let board = Board::load(Path::new("calib/board.toml")).unwrap();
        let v = self
            .stand
            .calibration_poses(board.spec.size_m(), n, 23)
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let objects = vec![PlanarObject {
                    pose: *p,
                    surface: std::sync::Arc::new(BoardSurface {
                        layout: board.layout.clone(),
                        margin_m: 0.03,
                    }),
                }];
                let opts = StillOptions {
                    samples: 8,
                    sensor: self.stand.sensor,
                    background: 0.3,
                    seed: k as u64,
                };
                let img = render_still(
                    &self.camera,
                    &map,
                    &objects,
                    &omnitrack::sim::render::Pose::identity(),
                    &opts,
                )
                .unwrap();
                calib::detect_view(&board, &img, &format!("f{k}")).unwrap()
            })
            .filter(|v| v.ids.len() >= 8)
            .collect();
        (board, v)
    }
}

#[test]
fn undistorted_image_is_a_pinhole_image() {
    // A board rendered through the distorted camera, undistorted with alpha = 0: its
    // corners must sit where a distortion-free camera with the new matrix puts them.
    let stand = StandConfig::default().at_resolution(1280, 720);
    let cam = stand.camera();
    let map = RayMap::new(&cam).unwrap();
    let board = Board::load(Path::new("calib/board.toml")).unwrap();
    let pose = stand.calibration_poses(board.spec.size_m(), 6, 4)[1];
    let img = render_board_view(&stand, &map, &board.layout, &pose, 1).unwrap();
    let maps = omnitrack::calib::undistort::UndistortMaps::new(&cam, 0.0).unwrap();
    let mut und = opencv::core::Mat::default();
    maps.apply(&img, &mut und).unwrap();
    use opencv::prelude::*;
    assert_eq!((und.cols(), und.rows()), (1280, 720));
    let k = omnitrack::model::camera::mat_to_vec(&maps.new_camera_matrix);
    let view = calib::detect_view(&board, &und, "und").unwrap();
    assert!(view.ids.len() > 20);
    let mut se = 0.0;
    for (id, c) in view.ids.iter().zip(&view.corners_px) {
        let (x, y) = board.spec.corner_m(*id as usize);
        let p = pose * Point3::new(x, y, 0.0);
        let (u, v) = (k[0] * p.x / p.z + k[2], k[4] * p.y / p.z + k[5]);
        se += (c.0 as f64 - u).powi(2) + (c.1 as f64 - v).powi(2);
    }
    let rms = (se / view.ids.len() as f64).sqrt();
    figure(
        "calibration",
        "undistorted image against a pinhole projection (ChArUco corners)",
        "1280 x 720",
        &format!("{rms:.3} px RMS"),
    );
    assert!(rms < 0.15, "{rms}");

    // The command: images and videos, same size out.
    let d = tempfile::tempdir().unwrap();
    cam.save(&d.path().join("camera.yaml")).unwrap();
    omnitrack::io::media::write_image(&d.path().join("board.png"), &img, 95).unwrap();
    // The same view as a grey MJPEG recording with a dropped frame's gap in its stamps.
    let stamps_ms = [0i64, 33, 67, 167];
    let mut w = omnitrack::io::mkv::MjpegWriter::create(
        &d.path().join("board.mkv"),
        (1280, 720),
        30.0,
        95,
        true,
    )
    .unwrap();
    for t in stamps_ms {
        w.write_frame(img.data_bytes().unwrap(), t).unwrap();
    }
    w.finish().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnitrack"))
        .args(["undistort", "--camera"])
        .arg(d.path().join("camera.yaml"))
        .arg("--out")
        .arg(d.path().join("und"))
        .arg(d.path().join("board.png"))
        .arg(d.path().join("board.mkv"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let back = omnitrack::io::media::read_gray(&d.path().join("und/board.png")).unwrap();
    assert_eq!((back.cols(), back.rows()), (1280, 720));
    // The video: colour MJPEG in Matroska, every frame with its stamp, each the
    // undistorted view (up to JPEG's losses).
    let mut r = omnitrack::io::video::VideoReader::open(&d.path().join("und/board.mkv")).unwrap();
    assert_eq!(r.size(), (1280, 720));
    let und_px = und.data_bytes().unwrap();
    let mut worst = 0.0f64;
    for t in stamps_ms {
        let f = r.next_frame().unwrap().expect("a frame per source frame");
        assert!((f.pts_s.unwrap() - t as f64 / 1000.0).abs() < 1e-6, "{f:?}");
        let y = r.luma();
        let mut sad = 0.0;
        for row in 0..720 {
            let a = &y.data[row * y.stride..row * y.stride + 1280];
            let b = &und_px[row * 1280..(row + 1) * 1280];
            sad += a
                .iter()
                .zip(b)
                .map(|(p, q)| (*p as f64 - *q as f64).abs())
                .sum::<f64>();
        }
        worst = worst.max(sad / (1280.0 * 720.0));
    }
    assert!(r.next_frame().unwrap().is_none());
    figure(
        "calibration",
        "undistorted video (MJPEG out) against the undistorted image, mean |difference|",
        "1280 x 720, 4 frames",
        &format!("{worst:.2} grey levels"),
    );
    assert!(worst < 1.8, "{worst}");
}

fn fisheye_stand() -> (StandConfig, Camera) {
    let mut stand = StandConfig::default().at_resolution(1920, 1080);
    stand.dist = vec![0.08, -0.02, 0.004, 0.0];
    let mut cam = stand.camera();
    cam.model = LensModel::Fisheye;
    (stand, cam)
}

#[test]
fn fisheye_ground_check_and_track() {
    let (stand, cam) = fisheye_stand();
    let map = Arc::new(RayMap::new(&cam).unwrap());
    let sheet = SheetSpec::load(Path::new("calib/a0_sheet.toml")).unwrap();
    let origin = SheetPlacement {
        x_m: 0.0,
        y_m: 0.0,
        yaw_deg: 0.0,
    };
    let img = render_sheets(&stand, &map, &[(&sheet, origin)], 1).unwrap();
    let ground = omnitrack::calib::floor_frame::floor_frame_from_sheet(
        &cam,
        &sheet,
        &[("ground".into(), img)],
    )
    .unwrap();
    let cc_mm =
        (ground.camera_centre_m() - stand.true_floor_frame().camera_centre_m()).norm() * 1e3;
    eprintln!(
        "fisheye floor frame: camera centre off by {cc_mm:.2} mm, reprojection {:.3} px",
        ground.reprojection_px
    );
    assert!(cc_mm < 1.5 && ground.reprojection_px < 0.07);

    let imgs: Vec<(String, opencv::core::Mat)> = sheet_placements(&sheet, 3, stand.field_m)
        .iter()
        .enumerate()
        .map(|(k, pl)| {
            let m = render_sheets(&stand, &map, &[(&sheet, *pl)], 10 + k as u64).unwrap();
            (format!("p{k}"), m)
        })
        .collect();
    for g in [Some(&ground), None] {
        let r = check_images(&cam, g, &sheet, &imgs, 0.002, 0.1).unwrap();
        let e = &r.overall.errors;
        eprintln!(
            "fisheye check (floor frame {}): position max {:.3} mm, orientation max {:.4} deg",
            g.is_some(),
            e.pos_err_max_m * 1e3,
            e.ang_err_max_deg
        );
        assert_eq!(r.overall.images_measured, 3);
        assert!(e.pos_err_max_m < 0.00007 && e.ang_err_max_deg < 0.08);
    }

    // A run through the fisheye camera, tracked with the floor frame found above.
    let truth = ride(5, 12);
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("run.mp4");
    let mut rr = renderer(&stand, &Scene::of(&stand), map);
    let fps = (truth.len() - 1) as f64 / (truth[truth.len() - 1].time_s - truth[0].time_s);
    let mut vw = VideoWriter::create(
        &video,
        cam.width,
        cam.height,
        fps,
        &VideoSettings::default(),
    )
    .unwrap();
    for k in 0..truth.len() {
        let (open, close) = exposure_span(&truth, k, stand.sensor.exposure_s);
        vw.write_frame(rr.frame_moving(open, close, &[], 7 + k as u64).unwrap())
            .unwrap();
    }
    vw.finish().unwrap();
    let (samples, report) = track(
        &FrameSource::Video(video),
        &Stand::new(cam.clone(), ground.clone(), robot(), Field::default()),
        &TrackOptions::default(),
    )
    .unwrap();
    assert_eq!(report.measured, truth.len(), "gaps: {:?}", report.gaps);
    let e = errors_against(&samples, &truth);
    let (pos_mm, phi_deg) = (e.position_rms_mm().unwrap(), e.heading_rms_deg().unwrap());
    figure(
        "accuracy",
        "fisheye lens end to end: floor frame, check, track",
        "1080p, fisheye k1 = 0.08, floor frame from the sheet",
        &format!(
            "track P {pos_mm:.3} mm, phi {phi_deg:.4} deg RMS (camera centre {cc_mm:.2} mm off)"
        ),
    );
    assert!(pos_mm < 0.3 && phi_deg < 0.04);
}
