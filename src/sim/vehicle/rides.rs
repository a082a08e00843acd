//! The paper's four ride types (the commanded angles of Table 4, each with the yaw
//! disturbance that reproduces its no-correction row) and the run specifications of a
//! group of runs.

use super::{field_start_pose, ControllerGains, RunSpec, StartPose, YawDisturbance};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// One of the paper's ride types with the disturbance model that reproduces its
/// no-correction row of Table 4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RideType {
    /// Short name, e.g. "alpha18.44".
    pub name: String,
    /// Commanded trajectory angle (deg, body frame).
    pub alpha_deg: f64,
    /// Cruise speed of P (mm/s).
    pub cruise_speed_mm_s: f64,
    /// Run distance (m).
    pub distance_m: f64,
    /// Mean drift of the disturbance over runs (deg/m).
    pub drift_mean_deg_per_m: f64,
    /// Run-to-run standard deviation of the drift (deg/m).
    pub drift_spread_deg_per_m: f64,
    /// Standard deviation of the band-limited drift noise within a run (deg/m).
    pub noise_deg_per_m: f64,
    /// Correlation time of that noise (s).
    pub noise_corr_s: f64,
    /// Paper, Table 4: average orientation error without / with correction (deg/m).
    pub paper_drift_deg_per_m: [f64; 2],
    /// Paper, Table 4: standard deviation of the final orientation error without / with
    /// correction (deg).
    pub paper_final_std_deg: [f64; 2],
}

/// The paper's four measured ride types (Table 4): trajectory angles 18.44, 45, 71.56
/// and 90 deg, 2 m runs at 200 mm/s. The disturbance means and spreads are chosen so
/// uncorrected runs land near the no-correction column; the corrected column is left to
/// the controller.
pub fn paper_ride_types() -> Vec<RideType> {
    let ride = |alpha_deg: f64, mean: f64, spread: f64, drift: [f64; 2], std: [f64; 2]| RideType {
        name: format!("alpha{alpha_deg}"),
        alpha_deg,
        cruise_speed_mm_s: 200.0,
        distance_m: 2.0,
        drift_mean_deg_per_m: mean,
        drift_spread_deg_per_m: spread,
        noise_deg_per_m: 0.3,
        noise_corr_s: 0.5,
        paper_drift_deg_per_m: drift,
        paper_final_std_deg: std,
    };
    // The spreads reproduce the paper's final-error standard deviations after trimming
    // (about 0.2, 0.54, 0.8, 0.72 deg over 2 m together with the in-run noise).
    vec![
        ride(18.44, 2.60, 0.16, [2.60, 0.81], [0.22, 0.47]),
        ride(45.0, 1.30, 0.42, [1.30, 0.65], [0.54, 0.43]),
        ride(71.56, 3.02, 0.64, [3.02, 0.04], [0.82, 0.50]),
        ride(90.0, 3.79, 0.58, [3.79, -0.50], [0.74, 0.28]),
    ]
}

/// Settings shared by all runs of a group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroupOptions {
    /// Frame rate of the output poses.
    pub fps: f64,
    /// Stationary time before take-off (s).
    pub hold_before_s: f64,
    /// Stationary time after the motion (s).
    pub hold_after_s: f64,
    /// Duration of each STEP5 ramp (s).
    pub ramp_s: f64,
    /// Controller gains of the corrected runs.
    pub gains: ControllerGains,
    /// Run-to-run jitter (standard deviation) of the start position, m.
    pub start_jitter_m: f64,
    /// Run-to-run jitter (standard deviation) of the start heading, deg.
    pub start_jitter_deg: f64,
}

impl Default for GroupOptions {
    fn default() -> Self {
        Self {
            fps: 30.0,
            hold_before_s: 0.7,
            hold_after_s: 0.7,
            ramp_s: 1.0,
            gains: ControllerGains::default(),
            start_jitter_m: 0.02,
            start_jitter_deg: 1.0,
        }
    }
}

/// The `runs` run specs of one group (ride type + correction setting). Deterministic from
/// `seed` and the ride type's angle; the correction flag does not enter the draws, so the
/// corrected and uncorrected groups of a ride type built with the same seed meet the same
/// disturbances (drift, noise seed) from the same start poses.
pub fn group_run_specs(
    ride: &RideType,
    correction: bool,
    runs: usize,
    seed: u64,
    options: &GroupOptions,
) -> Vec<RunSpec> {
    let angle_key = (ride.alpha_deg * 1000.0).round() as i64 as u64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ angle_key.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let base = field_start_pose(ride.alpha_deg, ride.distance_m);
    (0..runs)
        .map(|_| {
            let mut normal = || rng.sample::<f64, _>(StandardNormal);
            let drift = ride.drift_mean_deg_per_m + ride.drift_spread_deg_per_m * normal();
            let start = StartPose {
                x_p: base.x_p + options.start_jitter_m * normal(),
                y_p: base.y_p + options.start_jitter_m * normal(),
                phi_deg: base.phi_deg + options.start_jitter_deg * normal(),
            };
            let run_seed = rng.gen::<u64>();
            RunSpec {
                alpha_deg: ride.alpha_deg,
                cruise_speed_mm_s: ride.cruise_speed_mm_s,
                distance_m: ride.distance_m,
                ramp_s: options.ramp_s,
                correction,
                start,
                hold_before_s: options.hold_before_s,
                hold_after_s: options.hold_after_s,
                disturbance: YawDisturbance {
                    drift_deg_per_m: drift,
                    noise_deg_per_m: ride.noise_deg_per_m,
                    noise_corr_s: ride.noise_corr_s,
                },
                gains: options.gains.clone(),
                fps: options.fps,
                seed: run_seed,
            }
        })
        .collect()
}
