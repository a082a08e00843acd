//! The live view of a take, kept up to date from the tracking thread as frames are
//! measured: the figures the operator watches (frames seen and measured, drops, gaps,
//! speed, P and phi with their standard errors, whether the robot is on the field), P's
//! trajectory so far, and the preview: the camera image downscaled, with what the tracker
//! saw drawn on it, a few times a second, made on its own thread ([`super::preview`]).
//!
//! The per-frame standard errors shown live come from the corner noise pooled over the
//! frames measured so far (the same model as run.csv's, [`crate::track::sigma`], which
//! pools over the whole run); `stand_sigma_xy_mm` is the stand's own uncertainty at P
//! (calibration and floor frame, `omnitrack uncertainty`), when camera.yaml and
//! ground.yaml carry their covariances.

use crate::model::stand::Stand;
use crate::track::{FrameObserver, FrameOutcome, ObservedFrame};
use serde::Serialize;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The figures of a take so far (what the page shows while the robot drives).
#[derive(Debug, Clone, Default, Serialize)]
pub struct LiveFigures {
    /// Frames seen (read from the camera).
    pub frames: usize,
    /// Frames with an accepted measurement.
    pub measured: usize,
    /// Frames missing in the camera's time stamps (dropped by the camera or the driver).
    pub dropped: usize,
    /// Stretches of frames without a measurement.
    pub gaps: usize,
    /// Frames in the current stretch without a measurement (0 while measuring).
    pub unmeasured_now: usize,
    /// Time of the last frame (s since the first).
    pub time_s: f64,
    /// P's speed over the last half second of measurements (m/s).
    pub speed_m_s: Option<f64>,
    /// The last accepted P (m) and heading (deg).
    pub x_p: Option<f64>,
    /// P y (m).
    pub y_p: Option<f64>,
    /// Heading (deg, unwrapped as in run.csv).
    pub phi_deg: Option<f64>,
    /// Standard error of P from the corner noise so far (mm).
    pub sigma_xy_mm: Option<f64>,
    /// Standard error of phi from the corner noise so far (deg).
    pub sigma_phi_deg: Option<f64>,
    /// The stand's uncertainty at P (calibration and floor frame, mm), when known.
    pub stand_sigma_xy_mm: Option<f64>,
    /// Why the last frame gave no measurement.
    pub last_reason: Option<&'static str>,
    /// Accepted measurements with P outside the field.
    pub outside_field: usize,
    /// Wall time since the take started (s).
    pub elapsed_s: f64,
    /// How far the tracker is behind the camera (s): the larger of the last frame's
    /// latency (from its delivery to its measurement) and the wall time since the first
    /// frame minus the stream time since it (frames queueing up before delivery).
    pub lag_s: f64,
    /// The largest lag so far (s).
    pub max_lag_s: f64,
    /// Frames measured more than three frame periods (or 0.1 s) after they were due.
    pub late_frames: usize,
}

/// A preview image: a JPEG of the downscaled camera image with the overlay.
#[derive(Debug, Clone)]
pub struct Preview {
    /// Increases with every new preview.
    pub seq: u64,
    /// The frame it shows.
    pub frame: usize,
    /// JPEG bytes.
    pub jpeg: Vec<u8>,
    /// Its size (px).
    pub size: (u32, u32),
}

/// The live view shared between the tracking thread (writer) and the page's connections
/// (readers).
#[derive(Default)]
pub struct LiveView {
    figures: Mutex<LiveFigures>,
    /// P's accepted positions so far (m), in order.
    trajectory: Mutex<Vec<[f64; 2]>>,
    pub(super) preview: Mutex<Option<Arc<Preview>>>,
    pub(super) seq: AtomicU64,
    /// CPU time spent on previews (ns), for the benchmark.
    pub(super) preview_ns: AtomicU64,
    pub(super) previews: AtomicU64,
    /// The thread time of the latest preview (ns).
    pub(super) last_preview_ns: AtomicU64,
}

impl LiveView {
    /// The figures now.
    pub fn figures(&self) -> LiveFigures {
        lock(&self.figures).clone()
    }

    /// P's positions from index `from` on, and the total count.
    pub fn trajectory_from(&self, from: usize) -> (Vec<[f64; 2]>, usize) {
        let t = lock(&self.trajectory);
        let from = from.min(t.len());
        (t[from..].to_vec(), t.len())
    }

    /// The latest preview.
    pub fn preview(&self) -> Option<Arc<Preview>> {
        lock(&self.preview).clone()
    }

    /// Previews made and the thread time they took (s).
    pub fn preview_cost(&self) -> (u64, f64) {
        (
            self.previews.load(Ordering::Relaxed),
            self.preview_ns.load(Ordering::Relaxed) as f64 / 1e9,
        )
    }
}

/// A mutex's contents, also after a panic elsewhere (the data is plain figures).
pub fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// How the preview is made.
#[derive(Debug, Clone, Copy)]
pub struct PreviewSettings {
    /// Previews per second (0: none).
    pub fps: f64,
    /// Widest preview (px): the camera image is scaled down by 1, 2, 4 or 8 to fit.
    pub max_width: u32,
    /// JPEG quality (1-100).
    pub quality: i32,
    /// The largest share of one core the preview may take: previews are spaced so that
    /// the last one's cost, repeated, stays within it (a 4K frame's decoding alone is
    /// tens of milliseconds).
    pub max_core_share: f64,
}

impl Default for PreviewSettings {
    fn default() -> Self {
        PreviewSettings {
            fps: 4.0,
            max_width: 1000,
            quality: 80,
            max_core_share: 0.08,
        }
    }
}

/// The tracking thread's side: updates a [`LiveView`] from every observed frame.
pub struct LiveObserver {
    view: Arc<LiveView>,
    stand: Stand,
    /// The preview's worker (none when previews are off).
    preview: Option<super::preview::PreviewFeed>,
    settings: PreviewSettings,
    /// The camera's nominal frame rate, set when it is opened (0: unknown).
    nominal: Arc<std::sync::OnceLock<f64>>,
    last_time_s: Option<f64>,
    /// When the first frame was seen, and its time (s).
    first: Option<(Instant, f64)>,
    was_measuring: bool,
    noise: crate::track::sigma::NoiseSums,
    recent: std::collections::VecDeque<(f64, f64, f64)>,
    started: Instant,
    last_preview: Option<Instant>,
    propagator: Option<crate::track::field::Propagator>,
}

impl LiveObserver {
    /// An observer of `stand`'s frames writing into `view`.
    pub fn new(view: Arc<LiveView>, stand: &Stand, settings: PreviewSettings) -> LiveObserver {
        let propagator = (stand.camera.intrinsics_cov.is_some() && stand.floor.pose_cov.is_some())
            .then(|| {
                crate::track::field::Propagator::new(&stand.camera, &stand.floor, &stand.robot).ok()
            })
            .flatten();
        let preview = (settings.fps > 0.0)
            .then(|| super::preview::PreviewFeed::start(view.clone(), stand, settings));
        LiveObserver {
            view,
            stand: stand.clone(),
            preview,
            settings,
            nominal: Arc::default(),
            last_time_s: None,
            first: None,
            was_measuring: false,
            noise: crate::track::sigma::NoiseSums::default(),
            recent: std::collections::VecDeque::new(),
            started: Instant::now(),
            last_preview: None,
            propagator,
        }
    }

    /// Where the camera's nominal frame rate (frames/s; 0 when unknown) is put once the
    /// camera is open, for counting dropped frames.
    pub fn nominal_fps_cell(&self) -> Arc<std::sync::OnceLock<f64>> {
        self.nominal.clone()
    }

    /// Updates the figures with one frame.
    fn count(&mut self, f: &ObservedFrame, fig: &mut LiveFigures) {
        fig.frames += 1;
        fig.time_s = f.time_s;
        fig.elapsed_s = self.started.elapsed().as_secs_f64();
        let period = self.nominal.get().filter(|f| **f > 0.0).map(|f| 1.0 / f);
        if let (Some(p), Some(last)) = (period, self.last_time_s) {
            let dt = f.time_s - last;
            if dt > 1.5 * p {
                fig.dropped += ((dt / p).round() as usize).saturating_sub(1);
            }
        }
        self.last_time_s = Some(f.time_s);
        let (t0, s0) = *self.first.get_or_insert((f.delivered, f.time_s));
        let behind_stream_s = t0.elapsed().as_secs_f64() - (f.time_s - s0);
        fig.lag_s = behind_stream_s.max(f.delivered.elapsed().as_secs_f64());
        fig.max_lag_s = fig.max_lag_s.max(fig.lag_s);
        if fig.lag_s > period.map_or(0.1, |p| (3.0 * p).max(0.1)) {
            fig.late_frames += 1;
        }
        match f.outcome {
            FrameOutcome::Measured {
                measurement: m,
                accepted: true,
            } => {
                fig.measured += 1;
                fig.unmeasured_now = 0;
                fig.last_reason = None;
                self.was_measuring = true;
                self.add_sample(f.time_s, m, fig);
            }
            other => {
                if self.was_measuring || fig.frames == 1 {
                    fig.gaps += 1;
                }
                self.was_measuring = false;
                fig.unmeasured_now += 1;
                fig.last_reason = other.reason();
            }
        }
    }

    /// An accepted measurement: P, phi, speed, the live standard errors.
    fn add_sample(&mut self, t: f64, m: &crate::track::Measurement, fig: &mut LiveFigures) {
        let phi = match fig.phi_deg {
            Some(p) => crate::model::trajectory::unwrap_deg(p, m.phi_deg),
            None => m.phi_deg,
        };
        fig.x_p = Some(m.x_p);
        fig.y_p = Some(m.y_p);
        fig.phi_deg = Some(phi);
        if !self.stand.field.contains(m.x_p, m.y_p, 0.0) {
            fig.outside_field += 1;
        }
        self.recent.push_back((t, m.x_p, m.y_p));
        while self.recent.len() > 2 && t - self.recent[0].0 > 0.5 {
            self.recent.pop_front();
        }
        fig.speed_m_s = match (self.recent.front(), self.recent.back()) {
            (Some(a), Some(b)) if b.0 > a.0 => Some((b.1 - a.1).hypot(b.2 - a.2) / (b.0 - a.0)),
            _ => None,
        };
        let r = &m.residuals;
        self.noise.add(r);
        let usable = r.m_per_px.is_finite() && r.m_per_px > 0.0;
        if let Some(noise) = self.noise.noise().filter(|_| usable) {
            let cov =
                crate::track::sigma::pose_covariance(&noise, r.m_per_px, &self.stand.robot, phi);
            let (sxy, sphi) = crate::track::sigma::sigmas(&cov);
            // A frame the running noise does not explain, scaled as run.csv's will be.
            let k = crate::track::sigma::sigma_scale(&noise, r);
            fig.sigma_xy_mm = Some(k * sxy);
            fig.sigma_phi_deg = Some(k * sphi);
        }
        if let Some(p) = self.preview.as_mut() {
            p.follow(m.x_p, m.y_p);
        }
        lock(&self.view.trajectory).push([m.x_p, m.y_p]);
    }

    /// The stand's uncertainty at the last P (at the preview's rate: it costs a few
    /// projections).
    fn stand_sigma(&mut self, fig: &mut LiveFigures) {
        if let (Some(p), Some(x), Some(y)) = (self.propagator.as_mut(), fig.x_p, fig.y_p) {
            fig.stand_sigma_xy_mm = p.at_point((x, y)).ok().map(|fp| fp.sigma_xy_mm);
        }
    }
}

impl FrameObserver for LiveObserver {
    fn wants_pixels(&mut self, _index: usize) -> bool {
        if self.preview.is_none() {
            return false;
        }
        let cost_s = self.view.last_preview_ns.load(Ordering::Relaxed) as f64 / 1e9;
        let budget = self.settings.max_core_share.max(1e-3);
        let every = Duration::from_secs_f64((1.0 / self.settings.fps).max(cost_s / budget));
        self.last_preview.is_none_or(|t| t.elapsed() >= every)
    }

    fn frame(&mut self, f: &ObservedFrame<'_>) {
        let mut fig = lock(&self.view.figures).clone();
        self.count(f, &mut fig);
        if let Some(px) = f.pixels {
            self.last_preview = Some(Instant::now());
            self.stand_sigma(&mut fig);
            if let Some(p) = self.preview.as_mut() {
                p.offer(f, px);
            }
        }
        *lock(&self.view.figures) = fig;
    }
}

/// This thread's CPU time (ns): what a preview costs, whatever else the machine does.
pub(super) fn thread_time_ns() -> u64 {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: a plain system call filling a local struct.
        unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
    }
    #[cfg(not(unix))]
    {
        0
    }
}
