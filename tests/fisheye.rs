//! A fisheye lens end to end on the simulated stand (1080p): the floor frame from the
//! sheet, the sheet check with and without the floor frame, and tracking a run, all
//! through the fisheye model (OpenCV's fisheye point undistortion; the floor frame solved
//! on normalized coordinates).

mod common;

use common::{dang, robot, run_poses, spread, stand_renderer_with};
use omnitrack::check::check_images;
use omnitrack::model::camera::{Camera, LensModel};
use omnitrack::model::stand::{Field, Stand};
use omnitrack::model::targets::sheet::SheetSpec;
use omnitrack::sim::dataset::{render_sheets, sheet_placements, SheetPlacement};
use omnitrack::sim::render::RayMap;
use omnitrack::sim::run_video::exposure_span;
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::video::{VideoSettings, VideoWriter};
use omnitrack::track::{track, FrameSource, TrackOptions};
use std::path::Path;
use std::sync::Arc;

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
    let ground =
        omnitrack::calib::floor::ground_from_sheet(&cam, &sheet, &[("ground".into(), img)])
            .unwrap();
    let cc_mm = (ground.camera_centre_m() - stand.true_ground().camera_centre_m()).norm() * 1e3;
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
    let truth = spread(&run_poses(5), 12);
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("run.mp4");
    let mut rr = stand_renderer_with(&stand, map);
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
    let (mut se, mut sa) = (0.0, 0.0);
    for s in &samples {
        let t = &truth[s.frame as usize];
        se += (s.x_p - t.x_p).powi(2) + (s.y_p - t.y_p).powi(2);
        sa += dang(s.phi_deg, t.phi_deg).powi(2);
    }
    let n = samples.len() as f64;
    let (pos_mm, phi_deg) = ((se / n).sqrt() * 1e3, (sa / n).sqrt());
    common::figure(
        "accuracy",
        "fisheye lens end to end: floor frame, check, track",
        "1080p, fisheye k1 = 0.08, floor frame from the sheet",
        &format!(
            "track P {pos_mm:.3} mm, phi {phi_deg:.4} deg RMS (camera centre {cc_mm:.2} mm off)"
        ),
    );
    assert!(pos_mm < 0.3 && phi_deg < 0.04);
}
