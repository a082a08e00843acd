//! Tests of the run renderer: exposure spans, the rolling shutter, the smear of an
//! accelerating robot along its integrated path.

use super::*;
use crate::sim::render::RayMap;

fn pose(t: f64, x: f64, phi: f64) -> TruePose {
    TruePose {
        time_s: t,
        x_p: x,
        y_p: 2.0 * x,
        phi_deg: phi,
    }
}

#[test]
fn exposure_is_centred_on_the_frame_and_extrapolated_at_the_ends() {
    // 10 fps, 1 m/s along x, 20 deg/s.
    let run: Vec<TruePose> = (0..5)
        .map(|k| pose(0.1 * k as f64, 0.1 * k as f64, 2.0 * k as f64))
        .collect();
    let still = exposure_span(&run, 2, 0.0);
    assert_eq!(still, ((0.2, 0.4, 4.0), (0.2, 0.4, 4.0)));
    for k in [0, 2, 4] {
        let (open, close) = exposure_span(&run, k, 0.05);
        let p = &run[k];
        // Half the exposure either side: 25 mm and 0.5 deg.
        assert!((open.0 - (p.x_p - 0.025)).abs() < 1e-12, "{k}: {open:?}");
        assert!((close.0 - (p.x_p + 0.025)).abs() < 1e-12, "{k}: {close:?}");
        assert!((open.1 - 2.0 * open.0).abs() < 1e-12);
        assert!((close.2 - (p.phi_deg + 0.5)).abs() < 1e-12);
        assert!((0.5 * (open.2 + close.2) - p.phi_deg).abs() < 1e-12);
    }
}

/// A renderer of the default stand at 640 x 360 without blur or noise.
fn small_renderer(readout_s: f64) -> RunRenderer {
    exposed_renderer(readout_s, 0.0)
}

/// Like [`small_renderer`], each row exposed for `exposure_s`.
fn exposed_renderer(readout_s: f64, exposure_s: f64) -> RunRenderer {
    let mut stand = crate::sim::stand::StandConfig::default().at_resolution(640, 360);
    stand.sensor = Sensor {
        readout_s,
        exposure_s,
        ..Sensor::ideal()
    };
    let cam = stand.camera();
    let robot: RobotSpec = toml::from_str(crate::sim::dataset::DEFAULT_ROBOT_TOML).unwrap();
    RunRenderer::new(
        &cam,
        Arc::new(RayMap::new(&cam).unwrap()),
        stand.floor_to_camera(),
        vec![stand.floor()],
        &robot,
        &RobotLook::default(),
        &stand.sensor,
        4,
    )
    .unwrap()
}

#[test]
fn a_rolling_shutter_exposes_each_row_at_its_own_time() {
    // 2 m/s along floor x: 60 mm over the 30 ms read-out, about 6 px at 640 x 360.
    let run: Vec<TruePose> = (0..4)
        .map(|k| {
            let t = k as f64 / 30.0;
            TruePose {
                time_s: t,
                x_p: 1.2 + 2.0 * t,
                y_p: 1.2,
                phi_deg: 10.0,
            }
        })
        .collect();
    let stamp = 1.0 / 30.0;
    let mut rolling = small_renderer(0.030);
    let frame = rolling.frame_at(&run, stamp, &[], 1).unwrap().to_vec();
    let mut global = small_renderer(0.0);
    let at_stamp = global.frame_at(&run, stamp, &[], 1).unwrap().to_vec();
    let w = 640;
    let (mut worst_own, mut worst_stamp) = (0i32, 0i32);
    for y in (120..240).step_by(7) {
        let t = rolling.row_time_s(stamp, y as f64);
        let (x, yy, phi) = pose_at(&run, t);
        let still = global.frame(x, yy, phi, 1).unwrap();
        let row = |img: &[u8], k: usize| img[y * w + k] as i32;
        for k in 0..w {
            worst_own = worst_own.max((row(&frame, k) - row(still, k)).abs());
            worst_stamp = worst_stamp.max((row(&frame, k) - row(&at_stamp, k)).abs());
        }
    }
    // Bands of rows share one time (here single rows: the image moves 6 px over the
    // read-out), so each row is its own time's still render to the level.
    assert!(worst_own <= 2, "row vs its own time: {worst_own} levels");
    assert!(
        worst_stamp > 100,
        "row vs the stamp's time: {worst_stamp} levels"
    );
    // The marker's centre row is read 30 ms * row / 359 after the stamp.
    let (t, pose) = rolling.marker_readout(&run, stamp);
    assert!(t > stamp + 0.005 && t < stamp + 0.030, "{t}");
    assert!((pose.0 - (1.2 + 2.0 * t)).abs() < 1e-12);
    assert_eq!(global.marker_readout(&run, stamp).0, stamp);
}

/// The reviewer's fast run: 1.5 m/s along the body's main axis (floor x), STEP5 ramps
/// of 1 s (up to 2.8 m/s^2 of command), 10 fps (the dataset's), no yaw disturbance.
fn accelerating_run() -> crate::sim::vehicle::RunTruth {
    use crate::sim::vehicle::{self, RunSpec, VehicleParams, YawDisturbance};
    let params = VehicleParams {
        track_speed_limit_mm_s: 3000.0,
        ..VehicleParams::default()
    };
    let spec = RunSpec {
        alpha_deg: 90.0,
        cruise_speed_mm_s: 1500.0,
        distance_m: 2.0,
        ramp_s: 1.0,
        correction: false,
        start: vehicle::field_start_pose(90.0, 2.0),
        hold_before_s: 0.1,
        hold_after_s: 0.1,
        disturbance: YawDisturbance::NONE,
        gains: Default::default(),
        fps: 10.0,
        seed: 3,
    };
    vehicle::simulate_run_path(&params, &spec).unwrap()
}

/// Mean floor position of the plate over `poses` (m).
fn mean_xy(poses: &[Pose]) -> (f64, f64) {
    let n = poses.len() as f64;
    let sum = poses.iter().fold((0.0, 0.0), |(x, y), p| {
        (x + p.translation.vector.x, y + p.translation.vector.y)
    });
    (sum.0 / n, sum.1 / n)
}

/// The exact time-average of the piecewise linear `path`'s position from `a_s` to
/// `b_s` (m), by the trapezoid rule on its poses and the two ends.
fn path_mean_xy(path: &[TruePose], a_s: f64, b_s: f64) -> (f64, f64) {
    let mut knots = vec![a_s];
    knots.extend(
        path.iter()
            .map(|p| p.time_s)
            .filter(|&t| t > a_s && t < b_s),
    );
    knots.push(b_s);
    let (mut sx, mut sy) = (0.0, 0.0);
    for w in knots.windows(2) {
        let (p, q) = (pose_at(path, w[0]), pose_at(path, w[1]));
        sx += 0.5 * (p.0 + q.0) * (w[1] - w[0]);
        sy += 0.5 * (p.1 + q.1) * (w[1] - w[0]);
    }
    (sx / (b_s - a_s), sy / (b_s - a_s))
}

#[test]
fn an_accelerating_robot_is_smeared_along_its_integrated_path() {
    let truth = accelerating_run();
    let exposure = 0.030;
    let h = 0.5 * exposure;
    let rr = exposed_renderer(0.0, exposure);
    let mm = |a: (f64, f64), b: (f64, f64)| 1000.0 * (a.0 - b.0).hypot(a.1 - b.1);
    let (mut old, mut new, mut physical, mut midpoint) = (0f64, 0f64, 0f64, 0f64);
    for (k, p) in truth.frames.iter().enumerate() {
        let t = p.time_s;
        // The frame's time is on the path: its pose there is the frame's exactly.
        assert_eq!(pose_at(&truth.path, t), (p.x_p, p.y_p, p.phi_deg), "{k}");
        let at_frame = (p.x_p, p.y_p);
        // Before: a constant velocity from the opening's pose to the closing's, both
        // interpolated between the frames' poses.
        let (open, close) = exposure_span(&truth.frames, k, exposure);
        old = old.max(mm(mean_xy(&rr.exposure_poses(open, close)), at_frame));
        let smear = mean_xy(&rr.path_poses(&truth.path, t - h, t + h));
        new = new.max(mm(smear, at_frame));
        let exact = path_mean_xy(&truth.path, t - h, t + h);
        physical = physical.max(mm(exact, at_frame));
        midpoint = midpoint.max(mm(smear, exact));
    }
    eprintln!(
        "smear centre - pose at the frame's time, worst over {} frames: {old:.3} mm \
         interpolated between the frames, {new:.3} mm along the path (its exact \
         time-average {physical:.3} mm; renders vs that {midpoint:.4} mm)",
        truth.frames.len()
    );
    // Measured: 1.987 mm before (the reviewer's 1.98 mm at frame 13 of this run),
    // 0.099 mm now: the path's own time-average over the 30 ms lies 0.101 mm from the
    // pose at the frame's time (a T^2 / 24 at 2.8 m/s^2), the renders' equal time
    // slices (two per pixel of motion) up to 0.023 mm from that average (one render
    // below half a pixel of motion).
    assert!(old > 1.5, "the old smear's offset: {old} mm");
    assert!(new < 0.2, "the smear's centre along the path: {new} mm");
    assert!(midpoint < 0.05, "renders vs the path's mean: {midpoint} mm");
    // A rolling shutter's row, read 20 ms after the stamp, along the same path.
    let rolling = exposed_renderer(0.030, exposure);
    let mut row_worst = 0f64;
    for p in &truth.frames {
        let t = rolling.row_time_s(p.time_s, 239.3);
        let smear = mean_xy(&rolling.path_poses(&truth.path, t - h, t + h));
        let row_pose = pose_at(&truth.path, t);
        row_worst = row_worst.max(mm(smear, (row_pose.0, row_pose.1)));
    }
    eprintln!("a row's smear centre - the path's pose at its time: {row_worst:.3} mm");
    assert!(row_worst < 0.2, "a row's smear centre: {row_worst} mm");
}

#[test]
fn exposure_is_read_from_sim_toml() {
    let cfg: crate::sim::dataset::SimConfig =
        toml::from_str("[stand.sensor]\nexposure_s = 0.0167\n").unwrap();
    assert_eq!(cfg.stand.sensor.exposure_s, 0.0167);
    assert_eq!(cfg.stand.sensor.noise_sigma, Sensor::default().noise_sigma);
    assert_eq!(cfg.stand().sensor.exposure_s, 0.0167);
}
