//! What a run gathers from its frames ([`RunSamples`]): the accepted samples with their
//! fits' residuals and corners, the jumps left out by the speed gate, the damaged frames,
//! how decoding ended; then the checks that something was measured, the rolling
//! shutter's correction and the report.

use crate::model::stand::Stand;
use crate::model::trajectory::{impossible_step, unwrap_deg, PoseSample};
use crate::track::run::live::LiveRows;
use crate::track::run::{FrameSource, NeverMeasured, TrackReport};
use crate::track::tracker::{Measurement, Tracker};
use anyhow::{bail, Result};

/// What a run gathered from its frames: the accepted samples, the flagged jumps, and how
/// decoding ended.
pub(super) struct RunSamples {
    pub(super) samples: Vec<PoseSample>,
    /// The residuals of each sample's fit (for the per-frame standard errors).
    pub(super) residuals: Vec<crate::track::sigma::FrameResiduals>,
    /// The corners of each sample's marker (for the rolling shutter's correction).
    pub(super) corners: Vec<crate::track::rolling::Corners>,
    pub(super) flagged: Vec<u64>,
    /// Frames received.
    pub(super) frames: usize,
    /// Frames the decoder read.
    pub(super) read: usize,
    /// Why decoding stopped, if not at the end.
    pub(super) end_error: Option<String>,
    /// Frames flagged damaged (not measured).
    pub(super) damaged: Vec<u64>,
    /// Decoding errors the reader counted.
    pub(super) decode_errors: usize,
    /// Motion-JPEG frames that failed to decode in the tracker.
    pub(super) jpeg_errors: usize,
    /// The user ended the run (live).
    pub(super) interrupted: bool,
    /// Rows written as they are measured (live runs).
    pub(super) live: Option<LiveRows>,
    /// Time of the last frame received (s).
    pub(super) last_time_s: f64,
    /// The duration the container states (s; 0 when unknown).
    pub(super) announced_duration_s: f64,
    /// The nominal frame period (s), when known.
    pub(super) period_s: Option<f64>,
}

impl RunSamples {
    /// Room for `expected` frames.
    pub(super) fn new(expected: usize) -> Self {
        RunSamples {
            samples: Vec::with_capacity(expected.max(16)),
            residuals: Vec::with_capacity(expected.max(16)),
            corners: Vec::with_capacity(expected.max(16)),
            flagged: Vec::new(),
            frames: 0,
            read: 0,
            end_error: None,
            damaged: Vec::new(),
            jpeg_errors: 0,
            interrupted: false,
            live: None,
            last_time_s: 0.0,
            announced_duration_s: 0.0,
            period_s: None,
            decode_errors: 0,
        }
    }

    /// Adds the measurement of frame `idx` at time `t` (s), unless it fails the speed gate
    /// from the last accepted sample ([`crate::model::trajectory::impossible_step`]: then it
    /// is flagged); the heading is unwrapped.
    /// Whether it was accepted (false: it jumped faster than the robot can move).
    pub(super) fn add(&mut self, idx: usize, t: f64, m: &Measurement, max_speed_m_s: f64) -> bool {
        let last = self.samples.last();
        let sample = PoseSample {
            frame: idx as u64,
            time_s: t,
            x_p: m.x_p,
            y_p: m.y_p,
            phi_deg: last.map_or(m.phi_deg, |l| unwrap_deg(l.phi_deg, m.phi_deg)),
            residual_mm: m.residual_mm,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        };
        if let Some(l) = last {
            if impossible_step(l, &sample, max_speed_m_s) {
                self.flagged.push(idx as u64);
                return false;
            }
        }
        self.samples.push(sample);
        self.residuals.push(m.residuals);
        self.corners.push(m.corners_px);
        if let Some(live) = self.live.as_mut() {
            let ready = live.ready(self.samples.len());
            live.write(&self.samples, &self.corners, ready);
        }
        true
    }

    /// Writes the live rows not yet written (at the end of the run: all of them).
    pub(super) fn write_live(&mut self) {
        if let Some(live) = self.live.as_mut() {
            live.write(&self.samples, &self.corners, self.samples.len());
        }
    }

    /// Corrects the run for the rolling shutter (nothing for a global shutter,
    /// readout_s = 0); see [`crate::track::rolling::correct_run`].
    pub(super) fn correct_rolling(
        &mut self,
        shutter: &crate::track::rolling::RollingShutter,
        stand: &Stand,
        period_s: f64,
    ) -> Result<crate::track::rolling::Correction> {
        if shutter.readout_s <= 0.0 {
            return Ok(crate::track::rolling::Correction::default());
        }
        crate::track::rolling::correct_run(
            shutter,
            &mut crate::track::plane::PlaneProjector::new(&stand.camera, &stand.floor)?,
            &stand.robot,
            period_s,
            &mut self.samples,
            &self.corners,
            &mut self.residuals,
        )
    }

    /// Errors when no frame was read, or the marker was never measured (saying whether it
    /// was seen but untrusted, or which ids were seen).
    pub(super) fn check_measured(
        &self,
        source: &FrameSource,
        stand: &Stand,
        tracker: &Tracker,
    ) -> Result<()> {
        let robot = &stand.robot;
        let frames = self.frames;
        if let Some(e) = &self.end_error {
            if frames == 0 {
                bail!("{}: {e}", source.name());
            }
        }
        if frames == 0 {
            bail!("{}: no frame could be read", source.name());
        }
        if self.samples.is_empty() {
            let misfit = tracker.misfit;
            if misfit.frames > 0 && misfit.frames >= tracker.untrusted_frames {
                return Err(NeverMeasured {
                    marker_id: robot.marker_id,
                    frames,
                    misfit,
                    marker_size_mm: 1000.0 * robot.marker_size_m,
                    marker_height_m: robot.marker_height_m,
                    files: stand.files.clone(),
                }
                .into());
            }
            if tracker.untrusted_frames > 0 {
                bail!(
                    "marker {} seen in {} of {frames} frames but never measured: its edges could not be trusted (motion blur wider than the marker's border cell, or the marker partly hidden or cut by the image border); shorten the exposure or drive slower",
                    robot.marker_id,
                    tracker.untrusted_frames
                );
            }
            bail!(
                "marker {} not found in any of {frames} frames; ids seen: {:?}",
                robot.marker_id,
                tracker.ids_seen()
            );
        }
        Ok(())
    }

    /// Why reading stopped before the end: a decoding error, or a video shorter than the
    /// `expected` frames its container announced.
    fn stopped_early(&self, source: &FrameSource, expected: usize) -> Option<String> {
        if self.interrupted {
            return None;
        }
        let read_total = self.read;
        match &self.end_error {
            Some(e) => Some(format!("reading stopped at frame {read_total}: {e}")),
            None if expected > 0
                && read_total + 1 < expected
                && matches!(source, FrameSource::Video(_)) =>
            {
                Some(format!(
                    "video ended at frame {read_total} of {expected} announced (truncated or corrupt)"
                ))
            }
            // No frame count, but a duration: the last frame more than 1.5 periods before
            // its announced end (a frame lasts one period).
            None if expected == 0
                && matches!(source, FrameSource::Video(_))
                && self.announced_duration_s > 0.0
                && self
                    .period_s
                    .is_some_and(|p| self.last_time_s + 2.5 * p < self.announced_duration_s) =>
            {
                Some(format!(
                    "video ended at {:.3} s of {:.3} s announced (truncated or corrupt)",
                    self.last_time_s, self.announced_duration_s
                ))
            }
            None => None,
        }
    }

    /// The run's report (at least one sample); the wall time counts from `start`.
    pub(super) fn report(
        &self,
        source: &FrameSource,
        tracker: &Tracker,
        fps: f64,
        expected: usize,
        start: std::time::Instant,
    ) -> TrackReport {
        let frames = self.frames;
        let stopped_early = self.stopped_early(source, expected);
        let gaps = gaps_of(&self.samples, frames as u64);
        let res: Vec<f64> = self.samples.iter().map(|s| s.residual_mm).collect();
        let elapsed = start.elapsed().as_secs_f64();
        TrackReport {
            source: source.name(),
            frames,
            measured: self.samples.len(),
            gaps,
            flagged_jumps: self.flagged.clone(),
            mean_residual_mm: res.iter().sum::<f64>() / res.len() as f64,
            max_residual_mm: res.iter().cloned().fold(0.0, f64::max),
            fps,
            time_source: String::new(),
            dropped_frames: 0,
            time_gaps: Vec::new(),
            decode_errors: self.decode_errors,
            damaged_frames: self.damaged.clone(),
            frames_expected: expected,
            stopped_early,
            interrupted: self.interrupted,
            full_searches: tracker.full_searches,
            untrusted_frames: tracker.untrusted_frames,
            corner_noise: None,
            readout_s: 0.0,
            rolling_shutter_corrected: 0,
            elapsed_s: elapsed,
            processing_fps: frames as f64 / elapsed.max(1e-9),
        }
    }
}

/// Frame ranges without a measurement in 0..frames.
fn gaps_of(samples: &[PoseSample], frames: u64) -> Vec<[u64; 2]> {
    let mut gaps = Vec::new();
    let mut next = 0u64;
    for s in samples {
        if s.frame > next {
            gaps.push([next, s.frame - 1]);
        }
        next = s.frame + 1;
    }
    if next < frames {
        gaps.push([next, frames - 1]);
    }
    gaps
}
