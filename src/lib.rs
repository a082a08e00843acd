//! omnitrack: a vision-based trajectory measurement stand for mobile robots.
//!
//! One overhead camera, calibrated with a ChArUco board, measures the floor-frame pose
//! (x_p, y_p, phi) of an ArUco marker on a robot in every video frame; an A0 sheet of six
//! markers checks the stand's accuracy; run statistics reproduce the paper's Table 4.
//! Frames, signs and the statistics' definitions: docs/conventions.md.
//!
//! One folder per pipeline stage; each may use only the folders before it in this list
//! (checked by tests/architecture.rs), except `sim`, which may use `numeric`, `io` and
//! `model` only.

#![warn(missing_docs)]

// The folders in layer order (each line its own group, so rustfmt keeps the order).
pub mod numeric; // generic numeric helpers (median, mean and variance, slope, quantile)

pub mod io; // atomic writes, TOML, media input, progress

pub mod model; // camera, floor frame, targets, kinematics, trajectories, manifests

pub mod stats; // per-run and per-group statistics, Table 4 and its tests

pub mod detect; // ArUco detection, edge-based corners, pixels to rays

pub mod calib; // camera calibration, floor frame from a sheet or board, undistortion

pub mod track; // plane-constrained pose, per-frame tracker, runs

pub mod check; // the A0 sheet accuracy check

pub mod report; // table writers, plots, field map, printables, canvas: formats and draws

pub mod app; // the commands, process, demo, benchmarks

pub mod sim; // the simulated stand with exact ground truth (uses numeric, io, model only)

/// Silences OpenCV's and FFmpeg's own console logging (warnings about a corrupt file
/// would otherwise precede omnitrack's one-line error). Call once at start-up, before
/// any video is opened; an existing `OPENCV_FFMPEG_LOGLEVEL` is respected.
pub fn quiet_native_logs() {
    if std::env::var_os("OPENCV_FFMPEG_LOGLEVEL").is_none() {
        // AV_LOG_QUIET
        std::env::set_var("OPENCV_FFMPEG_LOGLEVEL", "-8");
    }
    let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
}
