//! The vehicle's dynamics during one run: the drives' first-order lag, each chain's
//! backlash, the yaw disturbance (drift and band-limited noise), the IMU (noise, bias
//! drift) and the discrete PID correction (saturated, with anti-windup), integrated one
//! step at a time ([`RunState`]).

use super::{unit_drives, ControllerGains, MotionProfile, RunSpec, TruePose, VehicleParams};
use crate::model::kinematics::four_track_twist;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Random stream of the yaw disturbance noise.
const STREAM_DISTURBANCE: u64 = 1;
/// Random stream of the IMU (bias drift rate, measurement noise).
const STREAM_IMU: u64 = 2;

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

/// The vehicle during one run (pose, drives, chains, controller, random streams),
/// advanced one integration step at a time.
pub(super) struct RunState<'a> {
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
    pub(super) fn new(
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
    pub(super) fn pose(&self, time_s: f64) -> TruePose {
        TruePose {
            time_s,
            x_p: self.x_m,
            y_p: self.y_m,
            phi_deg: self.phi_rad.to_degrees(),
        }
    }

    /// One integration step starting at run time `t`: controller, drives and chains,
    /// then the motion of the body.
    pub(super) fn step(&mut self, t: f64) {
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
