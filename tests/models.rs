//! The other lens models and undistortion, against rendered ground truth.

mod common;
use nalgebra::Point3;
use omnitrack::calib::{self, CalibOptions, View};
use omnitrack::model::camera::{Camera, LensModel};
use omnitrack::model::targets::board::Board;
use omnitrack::sim::render::RayMap;
use omnitrack::sim::stand::{render_board_view, StandConfig};
use std::path::Path;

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
    common::figure(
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
    common::figure(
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
    common::figure(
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
    common::figure(
        "calibration",
        "undistorted video (MJPEG out) against the undistorted image, mean |difference|",
        "1280 x 720, 4 frames",
        &format!("{worst:.2} grey levels"),
    );
    assert!(worst < 1.8, "{worst}");
}
