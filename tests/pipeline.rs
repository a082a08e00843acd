//! End to end on the simulated stand, as `omnitrack demo` runs it: simulate, calibrate,
//! find the floor, check, track every run, statistics; the measured Table 4 must match
//! the Table 4 of the true trajectories.

mod common {
    pub mod figure;
}
use common::figure::figure;
use omnitrack::app::demo::{run_demo, DemoOptions};
use omnitrack::sim::dataset::SimConfig;

#[test]
fn measured_table4_matches_the_truth_for_every_group() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = SimConfig {
        resolution: (1280, 720),
        fps: 6.0,
        runs_per_group: 5,
        calib_views: 40,
        sheet_placements: 3,
        cruise_speed_mm_s: Some(250.0),
        ..SimConfig::default()
    };
    cfg.video.preset = 0;
    let r = run_demo(
        &DemoOptions {
            out: dir.path().to_path_buf(),
            full: false,
            seed: 11,
            fresh: true,
            progress: false,
            config: Some(cfg),
        },
        &omnitrack::io::OutputSet::at_once(),
    )
    .unwrap();
    let a = &r.accuracy;
    eprintln!(
        "focal {:?} %, camera centre {:.2} mm, sheet {:?} mm / {:?} deg, track {:?} mm / {:?} deg RMS ({} of {} frames)",
        a.focal_err_pct, a.camera_centre_err_mm, a.sheet_marker_err_max_mm, a.sheet_marker_yaw_err_max_deg, a.track_pos_rms_mm, a.track_phi_rms_deg, a.frames_measured[0], a.frames_measured[1]
    );
    // Every figure measured: the sheet markers and the tracked frames were compared.
    assert!(a.sheet_marker_err_max_mm.is_some() && a.sheet_marker_yaw_err_max_deg.is_some());
    assert_eq!(a.plane_images, 4);
    let (pos_mm, phi_deg) = (a.track_pos_rms_mm.unwrap(), a.track_phi_rms_deg.unwrap());
    figure(
        "accuracy",
        "P and phi, whole pipeline (own calibration and floor frame): the honest figure",
        "1280 x 720, 40 board views, 40 runs, 6 fps; floor frame from the sheet image and 4 plane images",
        &format!(
            "P {pos_mm:.3} mm, phi {phi_deg:.4} deg RMS over {} of {} frames; focal {:+.3} % / {:+.3} %, camera centre {:.2} mm off (sheet image alone {:.2} mm)",
            a.frames_measured[0],
            a.frames_measured[1],
            a.focal_err_pct[0],
            a.focal_err_pct[1],
            a.camera_centre_err_mm,
            a.camera_centre_err_reference_only_mm.unwrap()
        ),
    );
    // Regression guards at about 2x today's figures (focal +0.001 % / +0.004 %, camera
    // centre 0.49 mm, P 0.065 mm, phi 0.022 deg). With 40 board views the camera centre's
    // error is the calibration's, the same with the plane images as without them (0.4917
    // against 0.4926 mm): what the plane images buy with a known camera is asserted in
    // tests/floor_plane.rs. With 20 views it was 2.47 mm (3.02 without the plane images)
    // and P 0.139 mm.
    assert!(
        a.focal_err_pct.iter().all(|e| e.abs() < 0.01),
        "{:?}",
        a.focal_err_pct
    );
    assert!(a.camera_centre_err_mm < 1.0, "{}", a.camera_centre_err_mm);
    assert!(
        pos_mm < 0.13 && phi_deg < 0.045,
        "{pos_mm} mm, {phi_deg} deg"
    );
    assert!(a.frames_measured[0] as f64 >= 0.99 * a.frames_measured[1] as f64);
    // Each frame's own sigma of phi (run.csv's sigma_phi_deg, from the corners' noise)
    // against the heading's error: the noise the frame's heading cannot beat, and what the
    // calibration and floor frame add on top of it.
    let (sig_xy, sig_phi) = (
        a.track_sigma_xy_rms_mm.unwrap(),
        a.track_sigma_phi_rms_deg.unwrap(),
    );
    figure(
        "accuracy",
        "the frames' own sigmas (run.csv) against their errors, whole pipeline",
        "1280 x 720, 40 board views, 40 runs, 6 fps",
        &format!(
            "sigma_xy {sig_xy:.3} mm RMS against P's error {pos_mm:.3} mm; sigma_phi {sig_phi:.4} deg RMS against phi's error {phi_deg:.4} deg (ratio {:.2})",
            phi_deg / sig_phi
        ),
    );
    // The heading's error is its frames' noise, as their sigmas say (ratio 1.01 today):
    // phi per frame cannot get below sigma_phi whatever the calibration. P's error is
    // more than its frames' noise (sigma_xy 0.028 mm against 0.065): the rest is the
    // stand's, which the uncertainty map gives. Guards at about 2x.
    assert!(
        (0.8..1.3).contains(&(phi_deg / sig_phi)),
        "phi error {phi_deg} deg against its sigma {sig_phi} deg"
    );
    assert!(
        (0.014..0.056).contains(&sig_xy) && sig_xy < pos_mm,
        "sigma_xy {sig_xy} mm, P error {pos_mm} mm"
    );
    // The sheet check on the stand's own calibration and floor frame: each marker, and
    // each whole sheet fitted to its markers' centres, against the truth.
    let [m_mm, m_deg, s_mm, s_deg] = [
        a.sheet_marker_err_max_mm,
        a.sheet_marker_yaw_err_max_deg,
        a.sheet_placement_err_max_mm,
        a.sheet_placement_yaw_err_max_deg,
    ]
    .map(|v| v.expect("the check compared every placement with the truth"));
    figure(
        "accuracy",
        "A0 sheet check against the truth, whole pipeline (own calibration and floor frame)",
        "1280 x 720, 40 board views, 3 check placements; floor frame from the sheet image and 4 plane images",
        &format!(
            "markers {m_mm:.3} mm, {m_deg:.4} deg max; whole sheets (fitted to their 6 markers) {s_mm:.3} mm, {s_deg:.4} deg max"
        ),
    );
    // Regression guards at about 2x today's figures (markers 0.100 mm, 0.040 deg; whole
    // sheets 0.085 mm, 0.0017 deg: the sheet's yaw from six centres, not one marker's).
    // With 20 board views the whole sheets were 0.136 mm, 0.0031 deg off.
    assert!(m_mm < 0.2 && m_deg < 0.08, "markers {m_mm} mm, {m_deg} deg");
    assert!(
        s_mm < 0.17 && s_deg < 0.0035,
        "sheets {s_mm} mm, {s_deg} deg"
    );
    assert_eq!(r.measured.rows.len(), 4);
    assert_eq!(r.truth.rows.len(), 4);
    let (mut worst_dd, mut worst_ds) = (0.0f64, 0.0f64);
    for (m, t) in r.measured.rows.iter().zip(&r.truth.rows) {
        assert!((m.trajectory_angle_deg - t.trajectory_angle_deg).abs() < 1e-9);
        for (mc, tc, what) in [
            (&m.no_correction, &t.no_correction, "no correction"),
            (&m.with_correction, &t.with_correction, "with correction"),
        ] {
            let (mc, tc) = (mc.as_ref().unwrap(), tc.as_ref().unwrap());
            let dd = mc.drift_mean_deg_per_m - tc.drift_mean_deg_per_m;
            let ds = mc.final_err_std_deg - tc.final_err_std_deg;
            eprintln!("{:>6.2} deg {what:>15}: drift {:+.3} deg/m (truth {:.3}), std {:+.3} deg (truth {:.3})", m.trajectory_angle_deg, dd, tc.drift_mean_deg_per_m, ds, tc.final_err_std_deg);
            // drift.svg's error bar (the drift rate's std, deg/m) beside what it used to
            // draw there (the final error's std, deg).
            let dstd = mc.drift_std_deg_per_m.unwrap();
            eprintln!(
                "{:.2} deg {what}: drift std {:.4} deg/m (truth {:.4}); old bar {:.4} (final error std, deg), {:.2}x",
                m.trajectory_angle_deg,
                dstd,
                tc.drift_std_deg_per_m.unwrap(),
                mc.final_err_std_deg,
                mc.final_err_std_deg / dstd
            );
            worst_dd = worst_dd.max(dd.abs());
            worst_ds = worst_ds.max(ds.abs());
            // Regression guards at about 2x today's worst (0.009 deg/m, 0.028 deg).
            assert!(
                dd.abs() < 0.02,
                "{} deg {what}: trimmed mean drift off by {dd} deg/m",
                m.trajectory_angle_deg
            );
            assert!(
                ds.abs() < 0.05,
                "{} deg {what}: std off by {ds} deg",
                m.trajectory_angle_deg
            );
            assert_eq!(mc.kept, 3);
        }
    }
    figure(
        "accuracy",
        "Table 4 from measured vs true trajectories",
        "1280 x 720, all 8 groups, 5 runs each",
        &format!("trimmed mean drift within {worst_dd:.3} deg/m, final error std within {worst_ds:.3} deg"),
    );
    // The controller's effect survives the measurement: several-fold less drift except 45 deg.
    for row in &r.measured.rows {
        let f = row.improvement_factor().unwrap();
        assert!(f > 1.5, "{} deg: improvement {f}", row.trajectory_angle_deg);
    }
    for f in [
        "table4.md",
        "table4.csv",
        "table4.tex",
        "table4.json",
        "table2.md",
        "drift.svg",
        "field_map.svg",
        "summary.md",
        "check.json",
    ] {
        assert!(dir.path().join("results").join(f).exists(), "{f} missing");
    }
}
