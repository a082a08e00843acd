//! What a run reports: [`TrackReport`] (run.json) and its reading problems, and the error
//! of a marker seen but never measured ([`NeverMeasured`]), which names the stand's files.

use crate::model::stand::StandFiles;
use serde::Serialize;
use std::path::Path;

/// Summary of a tracking run (run.json).
#[derive(Debug, Clone, Serialize)]
pub struct TrackReport {
    /// The source.
    pub source: String,
    /// Frames read.
    pub frames: usize,
    /// Frames with a measurement.
    pub measured: usize,
    /// Frame ranges [first, last] without a measurement.
    pub gaps: Vec<[u64; 2]>,
    /// Frames whose measurement jumped faster than max_speed_m_s (left out).
    pub flagged_jumps: Vec<u64>,
    /// Mean corner-fit residual (mm).
    pub mean_residual_mm: f64,
    /// Largest corner-fit residual (mm).
    pub max_residual_mm: f64,
    /// Nominal frame rate (the stream's, else `--fps`): the period time gaps are
    /// measured in, and time_s = frame / fps where there are no time stamps.
    pub fps: f64,
    /// Where time_s comes from: "stream" (presentation time stamps minus the first) or
    /// "fps" (frame index / fps).
    pub time_source: String,
    /// Frames missing in the time stamps (round(gap / period) - 1 per time gap).
    pub dropped_frames: usize,
    /// Time gaps [start_s, end_s]: consecutive frames more than 1.5 periods apart.
    pub time_gaps: Vec<[f64; 2]>,
    /// Decoding errors: packets that failed to decode and frames flagged corrupt.
    pub decode_errors: usize,
    /// Frames not measured because the decoder flagged them damaged (or they depend on a
    /// damaged frame, until the next intact key frame).
    pub damaged_frames: Vec<u64>,
    /// Frames the container announced (0 when unknown).
    pub frames_expected: usize,
    /// Set when reading stopped before the announced end (truncated or corrupt video).
    pub stopped_early: Option<String>,
    /// The run was ended by the user (SIGINT/SIGTERM during a live run): complete up to
    /// the last frame read, not truncated.
    pub interrupted: bool,
    /// Frames searched in full rather than in the region of interest.
    pub full_searches: usize,
    /// Frames where the marker was found but its edges could not be trusted (motion blur
    /// wider than the marker's border cell, the marker partly hidden): gaps, not guesses.
    pub untrusted_frames: usize,
    /// The rolling shutter's read-out time the run was corrected with (s; 0 = a global
    /// shutter, no correction): time_s is then the read-out time of the marker's centre.
    pub readout_s: f64,
    /// Frames corrected for the rolling shutter (corners moved to a common time).
    pub rolling_shutter_corrected: usize,
    /// The run's corner noise per side of the marker (px), from which run.csv's
    /// `sigma_xy_mm` and `sigma_phi_deg` come ([`crate::track::sigma`]).
    pub corner_noise: Option<crate::track::sigma::CornerNoise>,
    /// Wall time (s) and processing rate (frames per second).
    pub elapsed_s: f64,
    /// Frames processed per second of wall time.
    pub processing_fps: f64,
}

impl TrackReport {
    /// What went wrong while reading the frames, one phrase each (empty for a clean read):
    /// reading stopped early, frames the decoder flagged as damaged, frames dropped by the
    /// camera (gaps in the time stamps).
    pub fn reading_problems(&self) -> Vec<String> {
        let mut v: Vec<String> = self.stopped_early.iter().cloned().collect();
        if self.decode_errors > 0 || !self.damaged_frames.is_empty() {
            v.push(format!(
                "{} decoder errors, {} damaged frames not measured",
                self.decode_errors,
                self.damaged_frames.len()
            ));
        }
        if self.dropped_frames > 0 {
            v.push(format!(
                "{} frames dropped (gaps in the time stamps)",
                self.dropped_frames
            ));
        }
        v
    }
}

/// The robot's marker was seen and fitted but never measured: its corners do not make the
/// robot file's square on the marker's plane. The likely causes, in order: the robot file's
/// marker size or height, the floor frame (ground file), the camera file. The message names
/// the stand's files (or says "the robot file"... for a stand built in memory).
#[derive(Debug, Clone, PartialEq)]
pub struct NeverMeasured {
    /// The robot's marker id.
    pub marker_id: i32,
    /// Frames read.
    pub frames: usize,
    /// The refused fits.
    pub misfit: crate::track::tracker::Misfit,
    /// The robot file's marker size (mm).
    pub marker_size_mm: f64,
    /// The robot file's marker height (m).
    pub marker_height_m: f64,
    /// The stand's files the figures point at.
    pub files: StandFiles,
}

impl std::fmt::Display for NeverMeasured {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // A file without a path (a stand built in memory) is named by what it is.
        let name = |p: &Path, what: &str| {
            if p.as_os_str().is_empty() {
                what.to_string()
            } else {
                p.display().to_string()
            }
        };
        let robot = name(&self.files.robot, "the robot file");
        let ground = name(&self.files.ground, "the ground file");
        let camera = name(&self.files.camera, "the camera file");
        let m = &self.misfit;
        write!(
            f,
            "marker {} seen in {} of {} frames but never measured: its corners fit the {:.1} mm square of {robot} at height {} m only to {:.2} mm RMS at best (limit {:.2} mm), and measure {:.1} mm a side on that plane; check marker_size_m and marker_height_m in {robot}, then that {ground} is this stand's floor frame and {camera} this camera's calibration",
            self.marker_id,
            m.frames,
            self.frames,
            self.marker_size_mm,
            self.marker_height_m,
            m.min_residual_mm,
            m.limit_mm,
            m.mean_side_mm,
        )
    }
}

impl std::error::Error for NeverMeasured {}
