//! Uncertainty against the simulated stand's ground truth: the per-frame standard errors
//! of P and phi in run.csv.

mod common;
use common::*;
use omnitrack::sim::stand::StandConfig;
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
        truth.extend(spread(&run_poses(seed), 30));
    }
    for (k, p) in truth.iter_mut().enumerate() {
        p.time_s = k as f64 / 30.0;
    }
    render_video(&stand, &truth, &|_, _| vec![], &video);
    // The poses are far apart: no jump gate.
    let mut robot = robot();
    robot.max_speed_m_s = 1e3;
    let (samples, report) = track(
        &FrameSource::Video(video),
        &stand.camera(),
        &stand.true_ground(),
        &robot,
        &TrackOptions::default(),
    )
    .unwrap();
    assert_eq!(samples.len(), truth.len(), "gaps: {:?}", report.gaps);
    let noise = report.corner_noise.unwrap();
    let (mut zp, mut za, mut sp2, mut sa2, mut ep2, mut ea2) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for s in &samples {
        let t = &truth[s.frame as usize];
        let e_mm = (s.x_p - t.x_p).hypot(s.y_p - t.y_p) * 1000.0;
        let e_deg = dang(s.phi_deg, t.phi_deg);
        let (sp, sa) = (s.sigma_xy_mm.unwrap(), s.sigma_phi_deg.unwrap());
        zp += (e_mm / sp).powi(2);
        za += (e_deg / sa).powi(2);
        sp2 += sp * sp;
        sa2 += sa * sa;
        ep2 += e_mm * e_mm;
        ea2 += e_deg * e_deg;
    }
    let r = |v: f64| (v / samples.len() as f64).sqrt();
    let (zp, za) = (r(zp), r(za));
    figure(
        "uncertainty",
        "per-frame sigmas against the errors (RMS of error / sigma; 1 = right)",
        "1080p, true camera and floor frame, 60 frames",
        &format!(
            "P {zp:.2} (sigma {:.4} mm, error {:.4} mm RMS), phi {za:.2} (sigma {:.4} deg, error {:.4} deg RMS); side offset noise {:.3} px, tilt {:.3} px",
            r(sp2),
            r(ep2),
            r(sa2),
            r(ea2),
            noise.side_offset_noise_px,
            noise.side_tilt_noise_px
        ),
    );
    assert!((0.7..=1.4).contains(&zp), "P: RMS error / sigma {zp}");
    assert!((0.7..=1.4).contains(&za), "phi: RMS error / sigma {za}");
}
