//! Benchmarks (`omnitrack bench calib|track`, behind `make bench-calib` and
//! `make bench-track`): each renders its data on the simulated stand, then times
//! omnitrack and its baselines on the same files in the same run (best of `RUNS` runs each, `CALIB_RUNS` for calibration),
//! and prints the figures and their ratios. Speed is measured here, never in tests.
//!
//! - calib: `omnitrack calibrate` (a child process, end to end: reading, detection,
//!   outlier rejection, calibration, held-out error, writing) against
//!   bench/calib_baseline.py, a plain opencv-contrib-python script (detect, interpolate,
//!   calibrate) on the same rendered 4K board images.
//! - track: decoding the 4K 30 fps H.264 run video alone with OpenCV (the same OpenCV
//!   library omnitrack links), `omnitrack track` on it (a child process), and
//!   bench/track_baseline.py, a Python loop running ArucoDetector on every full frame;
//!   both are also scored against the run's true poses (the Python corners go through
//!   omnitrack's plane-constrained fit, so only the corners differ).
//!   It also times libavcodec's H.264 decoder alone (`ffmpeg -f null`, no pixel
//!   conversion) with one thread and with all cores: the ceiling no reader of every
//!   frame can pass on this machine, and so the bound on any ratio against the loop.
//!   Last, the peak memory of `omnitrack track` on the video and on the same video four
//!   times over (stream copy, no re-encoding), to show memory does not grow with length;
//!   the long copy's rate is the headline, against OpenCV's decode-only rate measured
//!   between its runs (the machine's speed drifts over a bench).
//!
//! Files: the shared timing ([`timing`]), the calibration benchmark ([`calib`]), the
//! decoders alone ([`decoders`]), the tracking benchmark's run video ([`run_video`]) and
//! the tracking benchmark itself ([`track`]).

pub mod calib;
pub mod decoders;
pub mod run_video;
pub mod timing;
pub mod track;

pub use calib::bench_calib;
pub use decoders::{decode_only, decode_only_luma, ffmpeg_decode_s};
pub use track::bench_track;

use std::path::PathBuf;

/// Options shared by the benchmarks.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Python interpreter with opencv-contrib-python.
    pub python: PathBuf,
    /// Folder of the baseline scripts.
    pub scripts: PathBuf,
    /// Working folder (data is reused when present).
    pub out: PathBuf,
    /// The omnitrack binary to time.
    pub omnitrack: PathBuf,
    /// Image or video resolution.
    pub resolution: (u32, u32),
    /// Number of images (calib) or frames (track).
    pub count: usize,
}

/// Runs of each contender; the best (fastest) run is reported, as the one least disturbed
/// by the rest of the machine.
pub const RUNS: usize = 3;

/// Runs of each calibration contender, alternating between the two: a run takes
/// seconds, and this machine's wall times move by up to 20 % between runs of seconds
/// (best of 3 gave 1.15-1.41 s for the same calibration).
pub const CALIB_RUNS: usize = 5;
