//! The vehicle's tests: profiles, kinematics, the disturbance and the correction, and
//! the ride types against the paper's Table 4.

use super::*;

fn quiet_params() -> VehicleParams {
    VehicleParams {
        imu_yaw_noise_deg: 0.0,
        imu_bias_drift_deg_s: 0.0,
        ..VehicleParams::default()
    }
}

fn base_spec(alpha_deg: f64, correction: bool) -> RunSpec {
    RunSpec {
        alpha_deg,
        cruise_speed_mm_s: 200.0,
        distance_m: 2.0,
        ramp_s: 1.0,
        correction,
        start: field_start_pose(alpha_deg, 2.0),
        hold_before_s: 0.7,
        hold_after_s: 0.7,
        disturbance: YawDisturbance::NONE,
        gains: ControllerGains::default(),
        fps: 30.0,
        seed: 7,
    }
}

/// Path length of P over the frames (m).
fn arc_length_m(poses: &[TruePose]) -> f64 {
    poses
        .windows(2)
        .map(|w| (w[1].x_p - w[0].x_p).hypot(w[1].y_p - w[0].y_p))
        .sum()
}

/// delta_final / L (deg/m) from the first and last pose.
fn drift_deg_per_m(poses: &[TruePose]) -> f64 {
    let first = poses.first().unwrap();
    let last = poses.last().unwrap();
    (last.phi_deg - first.phi_deg) / arc_length_m(poses)
}

#[test]
fn step5_ends_and_smoothness() {
    assert_eq!(step5(-1.0, 0.0, 2.0, 1.0, 5.0), 2.0);
    assert_eq!(step5(0.0, 0.0, 2.0, 1.0, 5.0), 2.0);
    assert_eq!(step5(1.0, 0.0, 2.0, 1.0, 5.0), 5.0);
    assert_eq!(step5(3.0, 0.0, 2.0, 1.0, 5.0), 5.0);
    // Midpoint: d = 0.5 gives 0.125 * (10 - 7.5 + 1.5) = 0.5 of the rise.
    assert!((step5(0.5, 0.0, 2.0, 1.0, 5.0) - 3.5).abs() < 1e-12);
    // d = 0.25: 0.015625 * (10 - 3.75 + 0.375) = 0.103515625.
    assert!((step5(1.5, 1.0, 0.0, 3.0, 1.0) - 0.103_515_625).abs() < 1e-12);
    // First and second derivatives vanish at both ends (finite differences), and the
    // slope peaks at 1.875 (h1 - h0) / (x1 - x0) in the middle.
    let f = |x: f64| step5(x, 0.0, 0.0, 2.0, 4.0);
    let h = 1e-4;
    for x in [0.0, 2.0] {
        let d1 = (f(x + h) - f(x - h)) / (2.0 * h);
        let d2 = (f(x + h) - 2.0 * f(x) + f(x - h)) / (h * h);
        assert!(d1.abs() < 1e-6, "slope at {x}: {d1}");
        assert!(d2.abs() < 1e-2, "curvature at {x}: {d2}");
    }
    let mid = (f(1.0 + h) - f(1.0 - h)) / (2.0 * h);
    assert!((mid - 1.875 * 4.0 / 2.0).abs() < 1e-6, "{mid}");
    // Monotonic rise.
    let mut prev = f(0.0);
    for i in 1..=200 {
        let v = f(i as f64 * 0.01);
        assert!(v >= prev);
        prev = v;
    }
}

#[test]
fn clean_run_moves_exactly_along_alpha() {
    for alpha in [0.0, 18.44, 45.0, 71.56, 90.0, 137.0] {
        for correction in [false, true] {
            let mut spec = base_spec(alpha, correction);
            spec.start.phi_deg = 12.5;
            let poses = simulate_run(&quiet_params(), &spec).unwrap();
            let first = poses[0];
            let last = *poses.last().unwrap();
            // Floor direction of motion = alpha + phi0.
            let dir = (alpha + 12.5f64).to_radians();
            let (ux, uy) = (dir.cos(), dir.sin());
            for p in &poses {
                assert!((p.phi_deg - 12.5).abs() < 1e-9, "phi {}", p.phi_deg);
                let (dx, dy) = (p.x_p - first.x_p, p.y_p - first.y_p);
                let lateral = -uy * dx + ux * dy;
                assert!(lateral.abs() < 1e-9, "alpha {alpha}: lateral {lateral}");
                assert!(ux * dx + uy * dy > -1e-12, "moves backwards");
            }
            let along = ux * (last.x_p - first.x_p) + uy * (last.y_p - first.y_p);
            assert!(
                (along - 2.0).abs() < 1e-3,
                "alpha {alpha}: distance {along}"
            );
            // Still segments at both ends: nothing moves during the first 0.7 s, and
            // the last 0.5 s moves less than 0.1 mm.
            let start_still = poses
                .iter()
                .filter(|p| p.time_s <= 0.7)
                .all(|p| p.x_p == first.x_p && p.y_p == first.y_p);
            assert!(start_still);
            let tail: Vec<_> = poses
                .iter()
                .filter(|p| p.time_s >= last.time_s - 0.5)
                .collect();
            let moved = (tail[0].x_p - last.x_p).hypot(tail[0].y_p - last.y_p);
            assert!(moved < 1e-4, "tail moved {moved} m");
            // Frame speeds peak at the cruise speed (200 mm/s) and never exceed it.
            let peak_mm_s = poses
                .windows(2)
                .map(|w| (w[1].x_p - w[0].x_p).hypot(w[1].y_p - w[0].y_p) * 1000.0 * 30.0)
                .fold(0.0, f64::max);
            assert!((peak_mm_s - 200.0).abs() < 1e-6, "peak {peak_mm_s}");
        }
    }
}

#[test]
fn profile_timing_and_frames() {
    let spec = base_spec(45.0, false);
    let profile = MotionProfile::of(&spec);
    // 2 m at 200 mm/s = 10 s = ramp (1 s) + cruise (9 s); motion lasts 11 s.
    assert!((profile.cruise_s - 9.0).abs() < 1e-12);
    assert!((profile.stop_s() - 11.7).abs() < 1e-12);
    assert_eq!(profile.speed_mm_s(0.7), 0.0);
    assert!((profile.speed_mm_s(1.2) - 100.0).abs() < 1e-9);
    assert_eq!(profile.speed_mm_s(5.0), 200.0);
    assert!((profile.speed_mm_s(11.2) - 100.0).abs() < 1e-9);
    assert_eq!(profile.speed_mm_s(11.7), 0.0);
    let poses = simulate_run(&quiet_params(), &spec).unwrap();
    // 12.4 s at 30 fps: frames 0..=372.
    assert_eq!(poses.len(), 373);
    assert!((poses[372].time_s - 12.4).abs() < 1e-12);
    assert!((poses[30].time_s - 1.0).abs() < 1e-12);
    // A run too short for two full ramps still reaches its distance.
    let mut short = base_spec(90.0, false);
    short.distance_m = 0.1;
    let poses = simulate_run(&quiet_params(), &short).unwrap();
    let last = poses.last().unwrap();
    assert!(((last.y_p - poses[0].y_p).hypot(last.x_p - poses[0].x_p) - 0.1).abs() < 1e-3);
}

#[test]
fn uncorrected_drift_matches_disturbance() {
    for (alpha, drift) in [(18.44, 2.6), (90.0, 3.79), (45.0, -1.3)] {
        let mut spec = base_spec(alpha, false);
        spec.disturbance = YawDisturbance {
            drift_deg_per_m: drift,
            noise_deg_per_m: 0.0,
            noise_corr_s: 0.5,
        };
        let poses = simulate_run(&VehicleParams::default(), &spec).unwrap();
        let measured = drift_deg_per_m(&poses);
        assert!(
            (measured - drift).abs() < 0.02 * drift.abs(),
            "alpha {alpha}: {measured} vs {drift}"
        );
        // Heading changes by about drift * 2 m.
        let turn = poses.last().unwrap().phi_deg - poses[0].phi_deg;
        assert!((turn - 2.0 * drift).abs() < 0.05 * drift.abs(), "{turn}");
    }
}

/// Drifts (deg/m) of the uncorrected and the corrected group of `ride`.
fn group_drifts_with(
    ride: &RideType,
    runs: usize,
    seed: u64,
    params: &VehicleParams,
    opts: &GroupOptions,
) -> (Vec<f64>, Vec<f64>) {
    let mut out = (Vec::new(), Vec::new());
    for correction in [false, true] {
        let specs = group_run_specs(ride, correction, runs, seed, opts);
        let drifts: Vec<f64> = specs
            .iter()
            .map(|s| drift_deg_per_m(&simulate_run(params, s).unwrap()))
            .collect();
        if correction {
            out.1 = drifts;
        } else {
            out.0 = drifts;
        }
    }
    out
}

fn group_drifts(ride: &RideType, runs: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let (params, opts) = (VehicleParams::default(), GroupOptions::default());
    group_drifts_with(ride, runs, seed, &params, &opts)
}

fn mean_abs(v: &[f64]) -> f64 {
    v.iter().map(|d| d.abs()).sum::<f64>() / v.len() as f64
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn controller_reduces_drift_at_least_threefold() {
    let mut ratios = Vec::new();
    for ride in paper_ride_types() {
        let (off, on) = group_drifts(&ride, 10, 2024);
        let ratio = mean_abs(&off) / mean_abs(&on);
        eprintln!(
            "{}: uncorrected {:.3} deg/m, corrected {:.3} deg/m, ratio {:.2}",
            ride.name,
            mean(&off),
            mean(&on),
            ratio
        );
        // Uncorrected groups land near the paper's no-correction column: within three
        // standard errors of a 10-run mean (run-to-run spread plus the in-run noise,
        // whose drift std over a 10 s run is about noise * sqrt(2 * 0.5 s / 10 s)).
        let per_run = ride
            .drift_spread_deg_per_m
            .hypot(ride.noise_deg_per_m * 0.1f64.sqrt());
        let tolerance = 3.0 * per_run / 10f64.sqrt() + 0.05;
        assert!(
            (mean(&off) - ride.paper_drift_deg_per_m[0]).abs() < tolerance,
            "{}: {} (tolerance {tolerance})",
            ride.name,
            mean(&off)
        );
        ratios.push((ride.alpha_deg, ratio));
    }
    for &(alpha, ratio) in &ratios {
        if alpha == 45.0 {
            // The paper's weakest case (about 2x): chain slack hinders the correction.
            assert!(ratio > 1.5, "45 deg ratio {ratio}");
        } else {
            assert!(ratio >= 3.0, "alpha {alpha}: ratio {ratio}");
        }
    }
    let weakest = ratios
        .iter()
        .cloned()
        .fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    assert_eq!(weakest.0, 45.0, "{ratios:?}");
}

#[test]
fn residual_comes_from_the_controller() {
    let rides = paper_ride_types();
    let (params, opts) = (VehicleParams::default(), GroupOptions::default());
    // Without chain slack the 45 deg correction is as strong as the others (> 3.5x);
    // with it, it stays below 3x.
    let ride45 = &rides[1];
    let no_slack = VehicleParams {
        chain_slack_mm: 0.0,
        ..params.clone()
    };
    let (off, on) = group_drifts_with(ride45, 8, 99, &no_slack, &opts);
    let ratio_free = mean_abs(&off) / mean_abs(&on);
    let (off, on) = group_drifts_with(ride45, 8, 99, &params, &opts);
    let ratio_slack = mean_abs(&off) / mean_abs(&on);
    assert!(
        ratio_free > 3.5 && ratio_slack < 3.0,
        "{ratio_free} {ratio_slack}"
    );
    // Four times the gains leave much less drift at 90 deg (same disturbances).
    let mut stiff = opts.clone();
    stiff.gains.kp_mm_s_per_deg *= 4.0;
    stiff.gains.ki_mm_s_per_deg_s *= 4.0;
    let (_, soft_on) = group_drifts_with(&rides[3], 8, 99, &params, &opts);
    let (_, stiff_on) = group_drifts_with(&rides[3], 8, 99, &params, &stiff);
    assert!(
        mean(&stiff_on).abs() < 0.5 * mean(&soft_on).abs(),
        "{} vs {}",
        mean(&stiff_on),
        mean(&soft_on)
    );
    // Saturation: a correction limited to 1 mm/s cannot hold a 3.79 deg/m drift at
    // 200 mm/s (it needs about 3.2 mm/s), so most of the drift remains.
    let mut weak = opts.clone();
    weak.gains.max_correction_mm_s = 1.0;
    let (off, on) = group_drifts_with(&rides[3], 4, 99, &params, &weak);
    assert!(
        mean(&on) > 0.5 * mean(&off),
        "{} vs {}",
        mean(&on),
        mean(&off)
    );
}

#[test]
fn same_seed_same_output_different_seed_differs() {
    let ride = &paper_ride_types()[3];
    let opts = GroupOptions::default();
    let a = group_run_specs(ride, true, 3, 11, &opts);
    let b = group_run_specs(ride, true, 3, 11, &opts);
    let c = group_run_specs(ride, true, 3, 12, &opts);
    assert_eq!(a, b);
    assert_ne!(a, c);
    let params = VehicleParams::default();
    let pa = simulate_run(&params, &a[0]).unwrap();
    let pb = simulate_run(&params, &b[0]).unwrap();
    let pc = simulate_run(&params, &c[0]).unwrap();
    assert_eq!(pa, pb);
    assert_ne!(pa.last(), pc.last());
    // Only the run seed changed: the IMU and disturbance noise differ too.
    let mut d = a[0].clone();
    d.seed ^= 1;
    let pd = simulate_run(&params, &d).unwrap();
    assert_ne!(pa.last().unwrap().phi_deg, pd.last().unwrap().phi_deg);
    // Corrected and uncorrected groups share the disturbance draws and start poses.
    let off = group_run_specs(ride, false, 3, 11, &opts);
    for (x, y) in off.iter().zip(&a) {
        assert_eq!(x.disturbance, y.disturbance);
        assert_eq!(x.start, y.start);
        assert_eq!(x.seed, y.seed);
        assert!(!x.correction && y.correction);
    }
    // Different ride types get different draws from the same seed.
    let other = group_run_specs(&paper_ride_types()[0], false, 3, 11, &opts);
    assert_ne!(
        other[0].disturbance.drift_deg_per_m,
        off[0].disturbance.drift_deg_per_m
    );
}

#[test]
fn paths_stay_inside_the_field() {
    let params = VehicleParams::default();
    for ride in paper_ride_types() {
        for spec in group_run_specs(&ride, false, 10, 5, &GroupOptions::default()) {
            for p in simulate_run(&params, &spec).unwrap() {
                assert!((0.4..=2.6).contains(&p.x_p), "{}: x {}", ride.name, p.x_p);
                assert!((0.5..=1.9).contains(&p.y_p), "{}: y {}", ride.name, p.y_p);
            }
        }
    }
}

#[test]
fn bad_specs_give_one_line_errors() {
    let mut spec = base_spec(90.0, false);
    spec.fps = 0.0;
    let e = simulate_run(&VehicleParams::default(), &spec)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`fps`") && !e.contains('\n'), "{e}");
    let mut spec = base_spec(18.44, false);
    spec.cruise_speed_mm_s = 400.0; // needs 506 mm/s on tracks 1, 3
    let e = simulate_run(&VehicleParams::default(), &spec)
        .unwrap_err()
        .to_string();
    assert!(e.contains("cruise_speed_mm_s") && e.contains("506"), "{e}");
    let mut spec = base_spec(18.44, false);
    spec.disturbance.noise_corr_s = f64::NAN;
    assert!(simulate_run(&VehicleParams::default(), &spec).is_err());
}
