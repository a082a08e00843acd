//! Simulated omni-tracked vehicle: the exact ground-truth motion of point P for every
//! simulated run (the renderer draws the robot at these poses).
//!
//! A run is: the robot stands still for `hold_before_s`, the drives follow the paper's
//! Fig. 5 STEP5 profile up to the cruise speed and back to 0 so that P travels
//! `distance_m` along the commanded trajectory angle alpha (body frame), then it stands
//! still for `hold_after_s`. Drive speeds come from [`crate::model::kinematics::inverse`]; an
//! unwanted yaw disturbance (a drift in deg/m of travel with run-to-run spread, plus
//! band-limited noise, also in deg/m) turns the body while it moves.
//!
//! With `correction = true` the paper's dynamic direction correction (Fig. 11, 12) acts:
//! phi_S is the IMU yaw stored at take-off, delta = phi_meas - phi_S, and a discrete PID
//! controller (saturated, with anti-windup) turns delta into the correction speed v_k,
//! which is added with opposite signs to the left (1, 2) and right (3, 4) track pairs.
//! The IMU measures the true yaw plus white noise plus a slow bias drift. Each drive has
//! a first-order lag, and each chain a backlash (`chain_slack_mm`) between sprocket and
//! track. The backlash is invisible on a track that keeps running one way, but at
//! alpha = 45 deg tracks 2 and 4 have no nominal speed (v24 = v_x - v_y = 0), so the
//! small correction speed on them must first take up the chain's play: half the yaw
//! authority is missing for most of the run, which is why the 45 deg ride type gains
//! least from the correction (the paper blames chain slack for exactly this). Whatever
//! drift is left in a corrected run comes out of these dynamics (bias drift, sampling and
//! motor lag, slack, saturation, finite gains), never from a scaled-down disturbance.
//!
//! # Conventions
//! Floor frame as in docs/conventions.md; phi is the yaw of body x from floor x, CCW, in
//! degrees, unwrapped. Track speeds use the sign convention of [`crate::model::kinematics`]
//! (positive = belt towards body -y). Tracks 1, 2 form the left pair (body x < 0), tracks
//! 3, 4 the right pair. The correction adds -v_k to the left pair and +v_k to the right
//! pair, which (by [`crate::model::kinematics::four_track_twist`]) turns the body
//! clockwise at 2 v_k / B rad/s, so a positive v_k counters a positive
//! (counter-clockwise) delta. The correction is pure yaw: it does not change the velocity
//! of P, because cot(135 deg) + cot(45 deg) = 0.
//!
//! Everything is deterministic from the seeds ([`rand_chacha::ChaCha8Rng`]): the
//! disturbance noise and the IMU use separate streams, so a corrected and an uncorrected
//! run with the same seed meet exactly the same disturbance.

//!
//! Files: the run's parameters, profile and validation here; the vehicle's dynamics
//! during a run (drives, chains, controller, IMU) in `dynamics.rs`; the paper's ride types
//! and the runs of a group in `rides.rs`.

mod dynamics;
mod rides;

pub use rides::{group_run_specs, paper_ride_types, GroupOptions, RideType};

use crate::model::kinematics::inverse;
use anyhow::{bail, Result};
use dynamics::RunState;
use serde::{Deserialize, Serialize};

/// Length of the measurement field along floor x (m): the paper's field.
pub const FIELD_X_M: f64 = crate::model::stand::Field::PAPER.width_m;
/// Length of the measurement field along floor y (m).
pub const FIELD_Y_M: f64 = crate::model::stand::Field::PAPER.height_m;

/// Upper bound on internal integration steps per run (guards against absurd specs).
const MAX_STEPS: f64 = 5.0e7;

/// Physical parameters of the simulated vehicle (Table 3 and the drive/IMU models).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleParams {
    /// Frame length along body y (m), Table 3: 1.050.
    pub frame_length_m: f64,
    /// Frame width along body x (m), Table 3: 0.960.
    pub frame_width_m: f64,
    /// Lateral spacing B of the left (1, 2) and right (3, 4) track pairs, centre to
    /// centre (mm): four tracks side by side across the 960 mm frame, pair centres at
    /// x = -+240 mm.
    pub track_spacing_mm: f64,
    /// Speed limit of a single track (mm/s); commands beyond it are clamped.
    pub track_speed_limit_mm_s: f64,
    /// First-order time constant of a drive (command to track speed), s.
    pub motor_time_constant_s: f64,
    /// Chain slack: total play between a drive sprocket and its track (chain, sprocket
    /// and belt engagement lumped), measured along the track (mm). A track whose drive
    /// reverses (or starts from an unloaded chain) stands still until its drive has moved
    /// through the play.
    pub chain_slack_mm: f64,
    /// Standard deviation of the IMU yaw white noise per sample (deg).
    pub imu_yaw_noise_deg: f64,
    /// Standard deviation of the IMU yaw bias drift rate (deg/s), drawn once per run.
    pub imu_bias_drift_deg_s: f64,
    /// Rate of the IMU samples and of the correction controller (Hz).
    pub control_rate_hz: f64,
    /// Largest internal integration step (s); the step actually used divides the frame
    /// interval evenly.
    pub max_step_s: f64,
}

impl Default for VehicleParams {
    /// The prototype as simulated: Table 3 frame, 480 mm pair spacing, 400 mm/s tracks,
    /// 80 ms drives, 40 mm of lumped chain play, a 50 Hz IMU/controller loop with 0.1 deg
    /// yaw noise and a bias drift of 0.05 deg/s (1 sigma; a magnetometer-fused heading
    /// beside four motors). The IMU error is what spreads the corrected runs' final
    /// errors to the paper's 0.3 - 0.5 deg.
    fn default() -> Self {
        Self {
            frame_length_m: 1.050,
            frame_width_m: 0.960,
            track_spacing_mm: 480.0,
            track_speed_limit_mm_s: 400.0,
            motor_time_constant_s: 0.08,
            chain_slack_mm: 40.0,
            imu_yaw_noise_deg: 0.1,
            imu_bias_drift_deg_s: 0.05,
            control_rate_hz: 50.0,
            max_step_s: 0.001,
        }
    }
}

/// Gains of the dynamic direction correction (discrete PID on delta, deg).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerGains {
    /// Proportional gain (mm/s of correction speed per deg of delta).
    pub kp_mm_s_per_deg: f64,
    /// Integral gain (mm/s per deg*s).
    pub ki_mm_s_per_deg_s: f64,
    /// Derivative gain (mm/s per deg/s), on the measured delta.
    pub kd_mm_s_per_deg_per_s: f64,
    /// Saturation of the correction speed v_k (mm/s).
    pub max_correction_mm_s: f64,
}

impl Default for ControllerGains {
    /// A soft, proportional-dominant loop (the paper "converts" delta into v_k): about
    /// 3.5 s time constant with all four tracks effective, leaving a fifth of the drift of
    /// a 10 s run; the small integral term trims the rest of the cruise error.
    fn default() -> Self {
        Self {
            kp_mm_s_per_deg: 1.2,
            ki_mm_s_per_deg_s: 0.06,
            kd_mm_s_per_deg_per_s: 0.0,
            max_correction_mm_s: 40.0,
        }
    }
}

/// Unwanted yaw of one run: yaw rate = (drift + noise(t)) * speed of P.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YawDisturbance {
    /// Mean drift of this run (deg per m travelled, CCW positive).
    pub drift_deg_per_m: f64,
    /// Standard deviation of the band-limited drift noise (deg/m).
    pub noise_deg_per_m: f64,
    /// Correlation time of the noise (first-order Gauss-Markov process), s.
    pub noise_corr_s: f64,
}

impl YawDisturbance {
    /// No disturbance at all.
    pub const NONE: YawDisturbance = YawDisturbance {
        drift_deg_per_m: 0.0,
        noise_deg_per_m: 0.0,
        noise_corr_s: 0.5,
    };
}

/// Pose of point P in the floor frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPose {
    /// x of P (m, floor frame).
    pub x_p: f64,
    /// y of P (m, floor frame).
    pub y_p: f64,
    /// Yaw of body x from floor x (deg, CCW).
    pub phi_deg: f64,
}

/// Everything that defines one simulated run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Commanded trajectory angle alpha (deg, body frame; 90 = along the main axis).
    pub alpha_deg: f64,
    /// Cruise speed of P (mm/s).
    pub cruise_speed_mm_s: f64,
    /// Distance P travels under the commanded profile (m).
    pub distance_m: f64,
    /// Duration of each STEP5 ramp (up and down), s; shortened if the run is too short.
    pub ramp_s: f64,
    /// Whether the dynamic direction correction is active.
    pub correction: bool,
    /// Pose of P at the start (floor frame).
    pub start: StartPose,
    /// Stationary time before take-off (s).
    pub hold_before_s: f64,
    /// Stationary time after the profile has ended (s).
    pub hold_after_s: f64,
    /// The yaw disturbance of this run.
    pub disturbance: YawDisturbance,
    /// Controller gains (used when `correction` is true).
    pub gains: ControllerGains,
    /// Frame rate of the output poses (frames per second).
    pub fps: f64,
    /// Seed of the run's random streams (disturbance noise, IMU).
    pub seed: u64,
}

/// True pose of P at one video frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruePose {
    /// Frame time (s), k / fps.
    pub time_s: f64,
    /// x of P (m, floor frame).
    pub x_p: f64,
    /// y of P (m, floor frame).
    pub y_p: f64,
    /// Yaw of body x from floor x (deg, CCW, unwrapped).
    pub phi_deg: f64,
}

/// Adams STEP5 function (paper, Fig. 5): h0 for x <= x0, h1 for x >= x1 and
/// h0 + (h1 - h0) d^3 (10 - 15 d + 6 d^2) with d = (x - x0) / (x1 - x0) between, which
/// has zero first and second derivatives at both ends. With x1 <= x0 it is a plain step
/// at x0.
pub fn step5(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> f64 {
    if x1 <= x0 {
        return if x < x0 { h0 } else { h1 };
    }
    if x <= x0 {
        h0
    } else if x >= x1 {
        h1
    } else {
        let d = (x - x0) / (x1 - x0);
        h0 + (h1 - h0) * d * d * d * (10.0 - 15.0 * d + 6.0 * d * d)
    }
}

/// Commanded speed profile of P: STEP5 up to the cruise speed, cruise, STEP5 down to 0.
/// The area under a STEP5 ramp is half its duration times the cruise speed, so the
/// travelled distance is cruise * (ramp + cruise time).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotionProfile {
    /// Take-off time (s from the start of the run).
    pub takeoff_s: f64,
    /// Duration of each ramp (s).
    pub ramp_s: f64,
    /// Duration of the constant-speed part (s).
    pub cruise_s: f64,
    /// Cruise speed (mm/s).
    pub cruise_speed_mm_s: f64,
}

impl MotionProfile {
    /// The profile of `spec`: the ramps are shortened to distance / speed if the run is
    /// too short for two full ramps.
    pub fn of(spec: &RunSpec) -> Self {
        let total_s = spec.distance_m * 1000.0 / spec.cruise_speed_mm_s;
        let ramp_s = spec.ramp_s.min(total_s);
        Self {
            takeoff_s: spec.hold_before_s,
            ramp_s,
            cruise_s: total_s - ramp_s,
            cruise_speed_mm_s: spec.cruise_speed_mm_s,
        }
    }

    /// Time from take-off to standstill of the command (s).
    pub fn motion_s(&self) -> f64 {
        2.0 * self.ramp_s + self.cruise_s
    }

    /// Time at which the commanded motion ends (s from the start of the run).
    pub fn stop_s(&self) -> f64 {
        self.takeoff_s + self.motion_s()
    }

    /// Commanded speed of P at run time `t_s` (mm/s).
    pub fn speed_mm_s(&self, t_s: f64) -> f64 {
        let tau = t_s - self.takeoff_s;
        let v = self.cruise_speed_mm_s;
        let down = self.ramp_s + self.cruise_s;
        step5(tau, 0.0, 0.0, self.ramp_s, v) - step5(tau, down, 0.0, down + self.ramp_s, v)
    }
}

/// Start pose for a run of `distance_m` at trajectory angle `alpha_deg` that keeps P
/// inside the field: phi0 = -alpha, so the body direction alpha points along floor +x,
/// and the straight path is centred on the field (x from 1.5 - L/2 to 1.5 + L/2,
/// y = 1.2). A drift of 4 deg/m bends a 2 m path by about 0.14 m, so the path of P stays
/// within about [0.4, 2.6] x [0.5, 1.9] m.
pub fn field_start_pose(alpha_deg: f64, distance_m: f64) -> StartPose {
    StartPose {
        x_p: 0.5 * (FIELD_X_M - distance_m),
        y_p: 0.5 * FIELD_Y_M,
        phi_deg: -alpha_deg,
    }
}

/// Drive speeds (tracks 1..4) per mm/s of P speed along alpha.
fn unit_drives(alpha_deg: f64) -> (f64, f64) {
    let d = inverse(alpha_deg, 1.0);
    (d.v13_mm_s, d.v24_mm_s)
}

fn check_finite_positive(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        bail!("run spec: field `{name}` must be a positive number (got {v})");
    }
    Ok(())
}

fn check_finite_non_negative(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        bail!("run spec: field `{name}` must be zero or positive (got {v})");
    }
    Ok(())
}

fn validate(params: &VehicleParams, spec: &RunSpec) -> Result<()> {
    check_finite_positive("track_spacing_mm", params.track_spacing_mm)?;
    check_finite_positive("track_speed_limit_mm_s", params.track_speed_limit_mm_s)?;
    check_finite_non_negative("motor_time_constant_s", params.motor_time_constant_s)?;
    check_finite_non_negative("chain_slack_mm", params.chain_slack_mm)?;
    check_finite_non_negative("imu_yaw_noise_deg", params.imu_yaw_noise_deg)?;
    check_finite_non_negative("imu_bias_drift_deg_s", params.imu_bias_drift_deg_s)?;
    check_finite_positive("control_rate_hz", params.control_rate_hz)?;
    check_finite_positive("max_step_s", params.max_step_s)?;
    if !spec.alpha_deg.is_finite() {
        bail!(
            "run spec: field `alpha_deg` must be a number (got {})",
            spec.alpha_deg
        );
    }
    check_finite_positive("cruise_speed_mm_s", spec.cruise_speed_mm_s)?;
    check_finite_positive("distance_m", spec.distance_m)?;
    check_finite_non_negative("ramp_s", spec.ramp_s)?;
    check_finite_non_negative("hold_before_s", spec.hold_before_s)?;
    check_finite_non_negative("hold_after_s", spec.hold_after_s)?;
    check_finite_positive("fps", spec.fps)?;
    for (name, v) in [("start.x_p", spec.start.x_p), ("start.y_p", spec.start.y_p)] {
        if !v.is_finite() {
            bail!("run spec: field `{name}` must be a number (got {v})");
        }
    }
    if !spec.start.phi_deg.is_finite() {
        bail!(
            "run spec: field `start.phi_deg` must be a number (got {})",
            spec.start.phi_deg
        );
    }
    if !spec.disturbance.drift_deg_per_m.is_finite() {
        bail!(
            "run spec: field `disturbance.drift_deg_per_m` must be a number (got {})",
            spec.disturbance.drift_deg_per_m
        );
    }
    check_finite_non_negative(
        "disturbance.noise_deg_per_m",
        spec.disturbance.noise_deg_per_m,
    )?;
    check_finite_positive("disturbance.noise_corr_s", spec.disturbance.noise_corr_s)?;
    let g = &spec.gains;
    for (name, v) in [
        ("gains.kp_mm_s_per_deg", g.kp_mm_s_per_deg),
        ("gains.ki_mm_s_per_deg_s", g.ki_mm_s_per_deg_s),
        ("gains.kd_mm_s_per_deg_per_s", g.kd_mm_s_per_deg_per_s),
        ("gains.max_correction_mm_s", g.max_correction_mm_s),
    ] {
        check_finite_non_negative(name, v)?;
    }
    let (u13, u24) = unit_drives(spec.alpha_deg);
    let track_mm_s = spec.cruise_speed_mm_s * u13.abs().max(u24.abs());
    if track_mm_s > params.track_speed_limit_mm_s {
        bail!(
            "run spec: field `cruise_speed_mm_s` = {} needs a track speed of {:.1} mm/s at \
             alpha = {} deg, above the vehicle's limit of {} mm/s",
            spec.cruise_speed_mm_s,
            track_mm_s,
            spec.alpha_deg,
            params.track_speed_limit_mm_s
        );
    }
    let profile = MotionProfile::of(spec);
    let total_s = profile.stop_s() + spec.hold_after_s;
    let steps = total_s / params.max_step_s.min(1.0 / spec.fps);
    if steps > MAX_STEPS {
        bail!(
            "run spec: the run lasts {total_s:.1} s, which needs {steps:.0} integration steps \
             (limit {MAX_STEPS:.0}); shorten the run or raise `max_step_s`"
        );
    }
    Ok(())
}

/// The truth of one simulated run: the pose of P at every frame and its whole path.
#[derive(Debug, Clone, PartialEq)]
pub struct RunTruth {
    /// The true pose of P at every frame t = k / fps, from t = 0 to the end of the
    /// after-hold (what [`simulate_run`] returns).
    pub frames: Vec<TruePose>,
    /// The true pose of P after every integration step (`max_step_s` apart at most, a
    /// whole number of steps per frame interval, the frames' poses among them with the
    /// same times): the path the robot follows between frames, which a renderer samples
    /// during an exposure (linear between steps, exact to the integration's own step).
    pub path: Vec<TruePose>,
}

/// Simulates one run and returns the true pose of P at every frame t = k / fps, from
/// t = 0 to the end of the after-hold.
pub fn simulate_run(params: &VehicleParams, spec: &RunSpec) -> Result<Vec<TruePose>> {
    Ok(simulate_run_path(params, spec)?.frames)
}

/// Simulates one run and returns its truth: the poses at the frames (the same as
/// [`simulate_run`]'s) and at every integration step between them.
pub fn simulate_run_path(params: &VehicleParams, spec: &RunSpec) -> Result<RunTruth> {
    validate(params, spec)?;
    let profile = MotionProfile::of(spec);
    let total_s = profile.stop_s() + spec.hold_after_s;
    let frame_dt = 1.0 / spec.fps;
    let n_frames = (total_s * spec.fps + 1e-9).floor() as usize + 1;
    let substeps = (frame_dt / params.max_step_s).ceil().max(1.0) as usize;
    let dt = frame_dt / substeps as f64;
    let mut run = RunState::new(params, spec, profile, dt);
    let mut frames = Vec::with_capacity(n_frames);
    let mut path = Vec::with_capacity((n_frames - 1) * substeps + 1);
    for k in 0..n_frames {
        let frame_s = k as f64 / spec.fps;
        frames.push(run.pose(frame_s));
        path.push(run.pose(frame_s));
        if k + 1 == n_frames {
            break;
        }
        for s in 0..substeps {
            run.step((k * substeps + s) as f64 * dt);
            if s + 1 < substeps {
                path.push(run.pose(frame_s + (s + 1) as f64 * dt));
            }
        }
    }
    Ok(RunTruth { frames, path })
}

#[cfg(test)]
mod tests;
