//! The rolling shutter on the simulated stand: runs rendered row by row over a 30 ms
//! read-out, tracked with and without the correction, and the read-out time estimated
//! from them by `omnitrack readout`.

mod common;
use common::*;
use omnitrack::model::trajectory::PoseSample;
use omnitrack::sim::render::RayMap;
use omnitrack::sim::run_video::{BodyPose, RobotLook, RunRenderer};
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::vehicle::TruePose;
use std::path::Path;
use std::sync::Arc;

const READOUT_S: f64 = 0.030;

/// The 1080p stand with a 30 ms rolling shutter.
fn rolling_stand() -> StandConfig {
    let mut stand = StandConfig::default().at_resolution(1920, 1080);
    stand.sensor.readout_s = READOUT_S;
    stand
}

/// For each frame, the time the camera reads the marker's centre and the pose then.
fn truth_at_readout(stand: &StandConfig, poses: &[TruePose]) -> Vec<(f64, BodyPose)> {
    let cam = stand.camera();
    let rr = RunRenderer::new(
        &cam,
        Arc::new(RayMap::new(&cam).unwrap()),
        stand.floor_to_camera(),
        vec![],
        &robot(),
        &RobotLook::default(),
        &stand.sensor,
        1,
    )
    .unwrap();
    poses
        .iter()
        .map(|p| rr.marker_readout(poses, p.time_s))
        .collect()
}

/// RMS errors of P (mm), phi (deg) and time_s (ms) against `truth` (time, pose) per frame.
fn errors(samples: &[PoseSample], truth: &[(f64, BodyPose)]) -> (f64, f64, f64) {
    let (mut sp, mut sa, mut st) = (0.0, 0.0, 0.0);
    for s in samples {
        let (t, (x, y, phi)) = truth[s.frame as usize];
        sp += (s.x_p - x).powi(2) + (s.y_p - y).powi(2);
        sa += dang(s.phi_deg, phi).powi(2);
        st += (s.time_s - t).powi(2);
    }
    let n = samples.len() as f64;
    (
        1000.0 * (sp / n).sqrt(),
        (sa / n).sqrt(),
        1000.0 * (st / n).sqrt(),
    )
}

#[test]
fn the_correction_removes_the_shear_and_times_each_pose_at_its_read_out() {
    let stand = rolling_stand();
    let dir = tempfile::tempdir().unwrap();
    // Along floor x (along the image rows: shear) and along floor y (along the columns:
    // stretch), 40 frames each.
    let mut measured = Vec::new();
    for (name, dir_deg) in [("rows", 0.0), ("columns", 90.0)] {
        let n = 40;
        // At 0.25 m/s, heading 20 deg.
        let poses = drive((1.2, 0.9), dir_deg, n, 20.0, 0.0);
        let video = dir.path().join(format!("{name}.mp4"));
        render_video(&stand, &poses, &|_, _| vec![], &video);
        let truth = truth_at_readout(&stand, &poses);
        let stamps: Vec<(f64, BodyPose)> = poses
            .iter()
            .map(|p| (p.time_s, (p.x_p, p.y_p, p.phi_deg)))
            .collect();
        let (fixed, report) = tracked_with_readout(&stand, &video, None);
        let (plain, _) = tracked_with_readout(&stand, &video, Some(0.0));
        assert_eq!(report.measured, n, "{name}: gaps {:?}", report.gaps);
        assert_eq!(report.readout_s, READOUT_S);
        assert_eq!(report.rolling_shutter_corrected, n);
        let with = errors(&fixed, &truth);
        let without = errors(&plain, &stamps);
        let without_at_readout = errors(&plain, &truth);
        figure(
            "rolling shutter",
            &format!("driving along the image {name} at 0.25 m/s, 30 ms read-out"),
            "1080p, corrected (readout_s known)",
            &format!(
                "P {:.3} mm, phi {:.4} deg, time {:.3} ms RMS",
                with.0, with.1, with.2
            ),
        );
        figure(
            "rolling shutter",
            &format!("driving along the image {name} at 0.25 m/s, 30 ms read-out"),
            "1080p, not corrected (global-shutter setting)",
            &format!(
                "P {:.3} mm, phi {:.4} deg RMS against the stamp's pose (against the read-out's: P {:.3} mm, phi {:.4} deg)",
                without.0, without.1, without_at_readout.0, without_at_readout.1
            ),
        );
        measured.push((name, with, without, without_at_readout));
    }
    for (name, with, without, at_readout) in &measured {
        // Corrected: the 1080p noise floor (about 2x today's 0.056 / 0.043 mm,
        // 0.027 / 0.022 deg); each time within 0.01 ms of the marker's read-out.
        assert!(with.0 < 0.12 && with.1 < 0.05, "{name}: corrected {with:?}");
        assert!(with.2 < 0.01, "{name}: time error {} ms", with.2);
        // Not corrected: labelled with the stamp, P is where it was 15 ms later (3.8 mm at
        // 0.25 m/s), and its position is right only at the read-out time.
        assert!(without.0 > 3.0, "{name}: {without:?}");
        assert!(
            (at_readout.0 - with.0).abs() < 0.05,
            "{name}: {at_readout:?}"
        );
    }
    // Along the rows the shear turns the square: 0.09 deg uncorrected, a third of that
    // corrected. Along the columns the stretch leaves the heading alone.
    let (rows, columns) = (&measured[0], &measured[1]);
    assert!(rows.2 .1 > 0.06 && rows.2 .1 > 2.5 * rows.1 .1, "{rows:?}");
    assert!(columns.2 .1 < 0.05, "{columns:?}");
    estimate_from_the_two_runs(&stand, dir.path());
}

/// `omnitrack readout` on the two runs: an estimate, its uncertainty, and `--write`
/// putting it into camera.yaml.
fn estimate_from_the_two_runs(stand: &StandConfig, dir: &Path) {
    let (camera, ground) = write_truth(stand, dir);
    // The camera file as calibrate writes it: no read-out time.
    let mut cam = stand.camera();
    cam.readout_s = 0.0;
    cam.save(&camera).unwrap();
    let videos = [dir.join("rows.mp4"), dir.join("columns.mp4")];
    let setting = "1080p, two runs of 40 frames at 0.25 m/s (rows, columns), true 30 ms";
    let out = run_readout(
        &camera,
        &ground,
        &["--write"],
        &videos,
        ("rolling shutter", setting, READOUT_S),
    );
    let (r, sd, frames, v) = (out.readout_s, out.readout_std_s, out.frames, &out.json);
    assert!(out.stdout.contains("readout_s = 0.0"), "{}", out.stdout);
    // At 1080p, 38 moving frames along the rows (the columns run carries no information:
    // its stretch is fitted as motion blur's) pin the read-out down only to several ms;
    // the 5 % target is the 4K test's (tests/uvc_camera.rs). Here: the command's output.
    assert!(r > 0.010 && r < 0.050, "{r} +- {sd}");
    assert!(sd > 0.0 && v["motion_stretch_s"].is_f64(), "{v}");
    // Both runs' 40 frames less their first and last (no velocity from two sides).
    assert_eq!(frames, 76);
    let written = omnitrack::model::camera::Camera::load(&camera).unwrap();
    assert!(
        (written.readout_s - r).abs() < 1e-12,
        "{}",
        written.readout_s
    );
}
