//! The real camera's footage on the simulated stand, at 4K: the ELP-like UVC camera with a
//! 30 ms rolling shutter, its colour chain (Bayer mosaic, white balance, demosaicing,
//! sharpening, 100 Hz flicker, uneven light), Motion JPEG at about 1 MB a frame in
//! Matroska with millisecond time stamps, capture jitter and dropped frames; the robot
//! driving at 0.25 m/s. Two runs: along the image rows, and at 135 deg to them.

mod common;
use common::*;
use omnitrack::model::trajectory::PoseSample;
use omnitrack::sim::isp::Isp;
use omnitrack::sim::run_video::BodyPose;
use omnitrack::sim::stand::StandConfig;
use omnitrack::sim::uvc::{
    capture_schedule, CameraSettings, CaptureSchedule, MkvWriter, Recording,
};
use omnitrack::sim::vehicle::TruePose;
use std::path::Path;

const READOUT_S: f64 = 0.030;
const CAPTURES: usize = 120;

/// One stored frame's truth: its stamp, the marker's read-out time, the pose then.
struct FrameTruth {
    stamp_s: f64,
    /// The pose at the stamp.
    stamp_pose: BodyPose,
    marker_time_s: f64,
    /// The pose at the marker's read-out.
    pose: BodyPose,
}

/// The 4K stand seen by the UVC camera: 30 ms read-out, 5 ms exposure.
fn uvc_stand() -> StandConfig {
    let mut stand = StandConfig::default();
    stand.sensor.readout_s = READOUT_S;
    stand.sensor.exposure_s = 0.005;
    stand
}

/// Records `poses` as the UVC camera would (its schedule from `seed`) into `video`.
fn record(
    stand: &StandConfig,
    poses: &[TruePose],
    video: &Path,
    seed: u64,
) -> (CaptureSchedule, Vec<FrameTruth>) {
    let cam = stand.camera();
    let mut rr = stand_renderer(stand);
    let settings = CameraSettings {
        drop_rate: 0.03,
        ..CameraSettings::uvc(Recording::MkvMjpeg)
    };
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mut isp = Isp::new(
        settings.isp.as_ref().unwrap(),
        &stand.sensor,
        w,
        h,
        rr.gain(),
    )
    .unwrap();
    isp.set_flicker_phase(seed as f64);
    let schedule = capture_schedule(poses.len(), 30.0, &settings, seed);
    let mut vw =
        MkvWriter::create(video, (w, h), 30.0, settings.jpeg_quality, false, None).unwrap();
    let mut truth = Vec::new();
    for (&ms, &capture) in schedule.stamps_ms.iter().zip(&schedule.captures) {
        let stamp_s = ms as f64 / 1000.0;
        rr.render_at(poses, stamp_s, &[]).unwrap();
        let bgr = isp
            .process(rr.blurred(), stamp_s, seed ^ capture as u64)
            .unwrap();
        vw.write_frame(bgr, ms).unwrap();
        let (marker_time_s, pose) = rr.marker_readout(poses, stamp_s);
        truth.push(FrameTruth {
            stamp_s,
            stamp_pose: omnitrack::sim::run_video::pose_at(poses, stamp_s),
            marker_time_s,
            pose,
        });
    }
    let stats = vw.finish().unwrap();
    let mb = stats.jpeg_bytes as f64 / stats.frames as f64 / 1e6;
    assert!((0.7..1.5).contains(&mb), "{mb} MB a frame");
    (schedule, truth)
}

/// RMS errors of P (mm) and phi (deg), and the largest time_s error (ms), of `samples`
/// against the truth at `time` of each frame (the stamp, or the marker's read-out).
fn errors(samples: &[PoseSample], truth: &[FrameTruth], at_readout: bool) -> (f64, f64, f64) {
    let (mut sp, mut sa, mut worst_t) = (0.0, 0.0, 0.0f64);
    for s in samples {
        let f = &truth[s.frame as usize];
        let (t, (x, y, phi)) = if at_readout {
            (f.marker_time_s, f.pose)
        } else {
            (f.stamp_s, f.stamp_pose)
        };
        sp += (s.x_p - x).powi(2) + (s.y_p - y).powi(2);
        sa += dang(s.phi_deg, phi).powi(2);
        worst_t = worst_t.max((s.time_s - t).abs());
    }
    let n = samples.len() as f64;
    (1000.0 * (sp / n).sqrt(), (sa / n).sqrt(), 1000.0 * worst_t)
}

#[test]
fn the_uvc_camera_at_4k_every_frame_measured_to_tenths_of_a_millimetre_and_hundredths_of_a_degree()
{
    let stand = uvc_stand();
    let dir = tempfile::tempdir().unwrap();
    let runs = [
        ("rows", 0.8, 1.0, 0.0, 11u64),
        ("diagonal", 2.2, 0.6, 135.0, 12),
    ];
    let (mut videos, mut measured) = (Vec::new(), Vec::new());
    for (name, x0, y0, dir_deg, seed) in runs {
        // At 0.25 m/s, heading 30 deg turning at 3 deg/s.
        let poses = drive((x0, y0), dir_deg, CAPTURES, 30.0, 3.0);
        let video = dir.path().join(format!("{name}.mkv"));
        let (schedule, truth) = record(&stand, &poses, &video, seed);
        let (fixed, report) = tracked_with_readout(&stand, &video, None);
        let (plain, _) = tracked_with_readout(&stand, &video, Some(0.0));
        // Every stored frame measured; the drops found where the camera made them.
        assert_eq!(report.frames, truth.len(), "{name}");
        assert_eq!(
            report.measured,
            truth.len(),
            "{name}: gaps {:?}",
            report.gaps
        );
        assert!(
            !schedule.dropped.is_empty(),
            "{name}: no drops in this schedule"
        );
        assert_eq!(report.dropped_frames, schedule.dropped.len(), "{name}");
        let gaps = schedule.time_gaps_s();
        assert_eq!(report.time_gaps.len(), gaps.len(), "{name}");
        for (a, b) in report.time_gaps.iter().zip(&gaps) {
            assert!(
                (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
                "{a:?} {b:?}"
            );
        }
        let with = errors(&fixed, &truth, true);
        let without = errors(&plain, &truth, false);
        let at_readout = errors(&plain, &truth, true);
        let setting = format!("4K UVC camera, 30 ms read-out, driving along {name} at 0.25 m/s, {} frames ({} dropped)", truth.len(), schedule.dropped.len());
        figure(
            "UVC camera",
            "P, phi and time_s with readout_s known (corrected)",
            &setting,
            &format!(
                "P {:.3} mm, phi {:.4} deg RMS; time_s within {:.4} ms of the marker's read-out",
                with.0, with.1, with.2
            ),
        );
        figure(
            "UVC camera",
            "P, phi and time_s as a global shutter (not corrected)",
            &setting,
            &format!(
                "time_s within {:.4} ms of the stream's stamps; against the stamp's pose P {:.2} mm, phi {:.4} deg RMS; against the read-out's P {:.3} mm, phi {:.4} deg",
                without.2, without.0, without.1, at_readout.0, at_readout.1
            ),
        );
        // The targets: P within 0.3 mm, heading within 0.03 deg, time_s within
        // 1 ms; the bounds guard today's figures (rows: 0.022 mm, 0.0186 deg, 0.002 ms;
        // diagonal: 0.026 mm, 0.0206 deg, 0.003 ms) at about 2x.
        assert!(
            with.0 < 0.05 && with.1 < 0.04 && with.2 < 0.01,
            "{name}: {with:?}"
        );
        // As a global shutter, time_s is the stream's stamp to the microsecond...
        assert!(without.2 < 1e-3, "{name}: {without:?}");
        // ... where the marker is not: it was read 15-22 ms later, 4.4-4.6 mm on.
        assert!(without.0 > 3.0, "{name}: {without:?}");
        measured.push((name, with, at_readout));
        videos.push(video);
    }
    // The shear along the rows turns the uncorrected heading by 0.084 deg, 0.061 deg on
    // the diagonal; corrected, what is left is the 4K noise floor.
    let (rows, diagonal) = (&measured[0], &measured[1]);
    assert!(rows.2 .1 > 0.06 && rows.2 .1 > 3.0 * rows.1 .1, "{rows:?}");
    assert!(
        diagonal.2 .1 > 0.04 && diagonal.2 .1 > 2.0 * diagonal.1 .1,
        "{diagonal:?}"
    );
    readout_from_the_two_runs(&stand, dir.path(), &videos);
}

/// `omnitrack readout` on the two recordings: within 5 % of the true 30 ms.
fn readout_from_the_two_runs(stand: &StandConfig, dir: &Path, videos: &[std::path::PathBuf]) {
    let (camera, ground) = write_truth(stand, dir);
    let setting = "4K UVC camera, the two runs (rows, diagonal), true 30 ms";
    let out = run_readout(
        &camera,
        &ground,
        &[],
        videos,
        ("UVC camera", setting, READOUT_S),
    );
    let (r, sd, frames) = (out.readout_s, out.readout_std_s, out.frames);
    // The target: within 5 % (today +0.84 ms, 2.8 %; the jackknife says 0.47 ms).
    // Part of that error is not noise: with a global shutter the same runs give 1.1 ms,
    // from motion blur through the camera's tone curve (README, "What was not tested").
    assert!((r - READOUT_S).abs() < 0.05 * READOUT_S, "{r} +- {sd}");
    assert!(sd > 0.1e-3 && sd < 1.5e-3, "{sd}");
    assert_eq!(frames, 203);
}
