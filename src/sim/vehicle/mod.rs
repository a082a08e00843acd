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
//! pair, which (by [`four_track_twist`]) turns the body clockwise at 2 v_k / B rad/s, so a
//! positive v_k counters a positive (counter-clockwise) delta. The correction is pure yaw:
//! it does not change the velocity of P, because cot(135 deg) + cot(45 deg) = 0.
//!
//! Everything is deterministic from the seeds ([`ChaCha8Rng`]): the disturbance noise and
//! the IMU use separate streams, so a corrected and an uncorrected run with the same seed
//! meet exactly the same disturbance.

use crate::model::kinematics::{four_track_twist, inverse};
use anyhow::{bail, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Length of the measurement field along floor x (m).
pub const FIELD_X_M: f64 = 3.0;
/// Length of the measurement field along floor y (m).
pub const FIELD_Y_M: f64 = 2.4;

/// Random stream of the yaw disturbance noise.
const STREAM_DISTURBANCE: u64 = 1;
/// Random stream of the IMU (bias drift rate, measurement noise).
const STREAM_IMU: u64 = 2;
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

/// State of the discrete correction controller (Fig. 11).
struct Corrector {
    gains: ControllerGains,
    period_s: f64,
    next_tick_s: f64,
    phi_s_deg: Option<f64>,
    integral_deg_s: f64,
    prev_delta_deg: f64,
}

impl Corrector {
    /// One controller tick with the IMU reading `phi_meas_deg`; returns v_k (mm/s).
    fn tick(&mut self, phi_meas_deg: f64) -> f64 {
        let phi_s = *self.phi_s_deg.get_or_insert(phi_meas_deg);
        let delta = phi_meas_deg - phi_s;
        let g = &self.gains;
        let deriv = (delta - self.prev_delta_deg) / self.period_s;
        self.prev_delta_deg = delta;
        let integral_next = self.integral_deg_s + delta * self.period_s;
        let raw = g.kp_mm_s_per_deg * delta
            + g.ki_mm_s_per_deg_s * integral_next
            + g.kd_mm_s_per_deg_per_s * deriv;
        let limit = g.max_correction_mm_s;
        let command = raw.clamp(-limit, limit);
        // Anti-windup: integrate only while the output is not pushed further into the
        // saturation.
        if raw == command || (raw > limit && delta < 0.0) || (raw < -limit && delta > 0.0) {
            self.integral_deg_s = integral_next;
        }
        command
    }
}

/// Simulates one run and returns the true pose of P at every frame t = k / fps, from
/// t = 0 to the end of the after-hold.
pub fn simulate_run(params: &VehicleParams, spec: &RunSpec) -> Result<Vec<TruePose>> {
    validate(params, spec)?;
    let profile = MotionProfile::of(spec);
    let total_s = profile.stop_s() + spec.hold_after_s;
    let frame_dt = 1.0 / spec.fps;
    let n_frames = (total_s * spec.fps + 1e-9).floor() as usize + 1;
    let substeps = (frame_dt / params.max_step_s).ceil().max(1.0) as usize;
    let dt = frame_dt / substeps as f64;
    let mut run = RunState::new(params, spec, profile, dt);
    let mut poses = Vec::with_capacity(n_frames);
    for k in 0..n_frames {
        poses.push(run.pose(k as f64 / spec.fps));
        if k + 1 == n_frames {
            break;
        }
        for s in 0..substeps {
            run.step((k * substeps + s) as f64 * dt);
        }
    }
    Ok(poses)
}

/// The vehicle during one run (pose, drives, chains, controller, random streams),
/// advanced one integration step at a time.
struct RunState<'a> {
    params: &'a VehicleParams,
    spec: &'a RunSpec,
    profile: MotionProfile,
    /// Drive speed of tracks 1, 3 per mm/s of P speed along alpha.
    u13: f64,
    /// Drive speed of tracks 2, 4 per mm/s of P speed along alpha.
    u24: f64,
    /// Integration step (s).
    dt: f64,
    /// Per-step correlation of the disturbance noise.
    rho: f64,
    /// Per-step innovation gain of the disturbance noise (deg/m).
    noise_gain: f64,
    /// Current disturbance noise (deg/m).
    noise_deg_per_m: f64,
    /// IMU bias drift rate of this run (deg/s).
    bias_rate_deg_s: f64,
    /// Fraction of the command - drive speed difference a drive closes per step.
    lag: f64,
    /// Random stream of the disturbance noise.
    rng_dist: ChaCha8Rng,
    /// Random stream of the IMU.
    rng_imu: ChaCha8Rng,
    /// The correction controller.
    corrector: Corrector,
    /// Current correction speed v_k (mm/s).
    v_k_mm_s: f64,
    /// Drive (sprocket) speeds after the motor lag (mm/s).
    drives: [f64; 4],
    /// Half the chain play (mm).
    half_slack_mm: f64,
    /// Chain play of each track: drive travel - track travel, within +-half_slack_mm.
    gap_mm: [f64; 4],
    /// x of P (m, floor frame).
    x_m: f64,
    /// y of P (m, floor frame).
    y_m: f64,
    /// Heading (rad, unwrapped).
    phi_rad: f64,
}

impl<'a> RunState<'a> {
    /// The vehicle at the start pose of `spec`, standing still, integrated with step `dt`.
    fn new(
        params: &'a VehicleParams,
        spec: &'a RunSpec,
        profile: MotionProfile,
        dt: f64,
    ) -> RunState<'a> {
        let (u13, u24) = unit_drives(spec.alpha_deg);
        let mut rng_dist = ChaCha8Rng::seed_from_u64(spec.seed);
        rng_dist.set_stream(STREAM_DISTURBANCE);
        let mut rng_imu = ChaCha8Rng::seed_from_u64(spec.seed);
        rng_imu.set_stream(STREAM_IMU);
        let dist = spec.disturbance;
        let rho = (-dt / dist.noise_corr_s).exp();
        let noise_gain = dist.noise_deg_per_m * (1.0 - rho * rho).sqrt();
        let noise_deg_per_m = dist.noise_deg_per_m * rng_dist.sample::<f64, _>(StandardNormal);
        let bias_rate_deg_s =
            params.imu_bias_drift_deg_s * rng_imu.sample::<f64, _>(StandardNormal);
        let lag = if params.motor_time_constant_s > 0.0 {
            1.0 - (-dt / params.motor_time_constant_s).exp()
        } else {
            1.0
        };
        let corrector = Corrector {
            gains: spec.gains.clone(),
            period_s: 1.0 / params.control_rate_hz,
            next_tick_s: profile.takeoff_s,
            phi_s_deg: None,
            integral_deg_s: 0.0,
            prev_delta_deg: 0.0,
        };
        // The robot was driven to its start in the commanded direction, so a track that
        // will move starts with its chain loaded that way; a track with no nominal speed
        // (tracks 2, 4 at alpha = 45 deg) starts unloaded, its chain hanging in the
        // middle of the play.
        let half_slack_mm = 0.5 * params.chain_slack_mm;
        let gap_mm = [u13, u24, u13, u24].map(|u| {
            if u.abs() < 1e-9 {
                0.0
            } else {
                half_slack_mm * u.signum()
            }
        });
        RunState {
            params,
            spec,
            profile,
            u13,
            u24,
            dt,
            rho,
            noise_gain,
            noise_deg_per_m,
            bias_rate_deg_s,
            lag,
            rng_dist,
            rng_imu,
            corrector,
            v_k_mm_s: 0.0,
            drives: [0.0; 4],
            half_slack_mm,
            gap_mm,
            x_m: spec.start.x_p,
            y_m: spec.start.y_p,
            phi_rad: spec.start.phi_deg.to_radians(),
        }
    }

    /// The true pose of P now, stamped `time_s`.
    fn pose(&self, time_s: f64) -> TruePose {
        TruePose {
            time_s,
            x_p: self.x_m,
            y_p: self.y_m,
            phi_deg: self.phi_rad.to_degrees(),
        }
    }

    /// One integration step starting at run time `t`: controller, drives and chains,
    /// then the motion of the body.
    fn step(&mut self, t: f64) {
        self.update_correction(t);
        let command = self.commands(t);
        let track_mm_s = self.drive_tracks(&command);
        self.move_body(track_mm_s);
    }

    /// Correction controller, sampled at the control rate while the robot moves (v_k
    /// drops to 0 once the commanded motion has ended); nothing without correction.
    fn update_correction(&mut self, t: f64) {
        if !self.spec.correction {
            return;
        }
        let mid = t + 0.5 * self.dt;
        if mid >= self.profile.stop_s() {
            self.v_k_mm_s = 0.0;
        } else if mid >= self.corrector.next_tick_s {
            let noise_deg =
                self.params.imu_yaw_noise_deg * self.rng_imu.sample::<f64, _>(StandardNormal);
            let phi_meas = self.phi_rad.to_degrees() + self.bias_rate_deg_s * t + noise_deg;
            self.v_k_mm_s = self.corrector.tick(phi_meas);
            self.corrector.next_tick_s += self.corrector.period_s;
        }
    }

    /// Commanded drive speeds of tracks 1..4 at mid-step (profile plus correction,
    /// clamped to the track speed limit), mm/s.
    fn commands(&self, t: f64) -> [f64; 4] {
        let limit = self.params.track_speed_limit_mm_s;
        let v = self.profile.speed_mm_s(t + 0.5 * self.dt);
        let (u13, u24, v_k) = (self.u13, self.u24, self.v_k_mm_s);
        [
            (v * u13 - v_k).clamp(-limit, limit),
            (v * u24 - v_k).clamp(-limit, limit),
            (v * u13 + v_k).clamp(-limit, limit),
            (v * u24 + v_k).clamp(-limit, limit),
        ]
    }

    /// Moves the drives towards `command` through the motor lag and the tracks through
    /// the chain play; returns the tracks' mean speeds over the step (mm/s).
    fn drive_tracks(&mut self, command: &[f64; 4]) -> [f64; 4] {
        let (dt, half_slack_mm) = (self.dt, self.half_slack_mm);
        let mut track_mm_s = [0.0f64; 4];
        for i in 0..4 {
            let next = self.drives[i] + (command[i] - self.drives[i]) * self.lag;
            let drive_mm = 0.5 * (self.drives[i] + next) * dt;
            self.drives[i] = next;
            // Chain slack: the track follows only once the play is taken up.
            let g = self.gap_mm[i] + drive_mm;
            let track_mm = if g > half_slack_mm {
                g - half_slack_mm
            } else if g < -half_slack_mm {
                g + half_slack_mm
            } else {
                0.0
            };
            self.gap_mm[i] = g - track_mm;
            track_mm_s[i] = track_mm / dt;
        }
        track_mm_s
    }

    /// Moves the body one step with the twist of the track speeds plus the yaw
    /// disturbance, and advances the disturbance noise.
    fn move_body(&mut self, track_mm_s: [f64; 4]) {
        let dt = self.dt;
        let [v1, v2, v3, v4] = track_mm_s;
        let (vx_mm_s, vy_mm_s, yaw_deg_s) =
            four_track_twist(v1, v2, v3, v4, self.params.track_spacing_mm);
        let speed_m_s = vx_mm_s.hypot(vy_mm_s) / 1000.0;
        let disturbance_deg_s =
            (self.spec.disturbance.drift_deg_per_m + self.noise_deg_per_m) * speed_m_s;
        self.noise_deg_per_m = self.noise_deg_per_m * self.rho
            + self.noise_gain * self.rng_dist.sample::<f64, _>(StandardNormal);
        // Exact step for a constant twist: the floor-frame displacement is the body
        // velocity rotated to the mid-step heading, shortened by sinc(theta / 2).
        let theta = (yaw_deg_s + disturbance_deg_s).to_radians() * dt;
        let half = 0.5 * theta;
        let shrink = if half.abs() < 1e-12 {
            1.0
        } else {
            half.sin() / half
        };
        let (sin_m, cos_m) = (self.phi_rad + half).sin_cos();
        let (bx, by) = (
            vx_mm_s / 1000.0 * dt * shrink,
            vy_mm_s / 1000.0 * dt * shrink,
        );
        self.x_m += cos_m * bx - sin_m * by;
        self.y_m += sin_m * bx + cos_m * by;
        self.phi_rad += theta;
    }
}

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

#[cfg(test)]
mod tests {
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
        let weakest =
            ratios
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
}
