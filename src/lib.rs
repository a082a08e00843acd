//! omnitrack: a vision-based trajectory measurement stand for mobile robots.
//!
//! One overhead camera, calibrated with a ChArUco board, measures the floor-frame pose
//! (x_p, y_p, phi) of an ArUco marker on a robot in every video frame; an A0 sheet of six
//! markers checks the stand's accuracy; run statistics reproduce the paper's Table 4.
//! Every module owns one concern; `main.rs` only parses arguments and calls in here.
//!
//! - Camera and calibration: [`camera`], [`board`], [`calibrate`], [`undistort`].
//! - Markers and geometry: [`detect`], [`edges`], [`floor`], [`robot`], [`sheet`].
//! - Measurement: [`track`], [`check`], [`trajectory`].
//! - Statistics and reports: [`kinematics`], [`stats`], [`manifest`], [`process`],
//!   [`report`], [`draw`], [`mod@print`].
//! - The simulated stand: [`sim`], [`demo`], [`mod@bench`].
//! - Plumbing: [`cli`], [`io`], [`progress`].

#![warn(missing_docs)]

pub mod bench;
pub mod board;
pub mod calibrate;
pub mod camera;
pub mod check;
pub mod cli;
pub mod demo;
pub mod detect;
pub mod draw;
pub mod edges;
pub mod floor;
pub mod io;
pub mod kinematics;
pub mod manifest;
pub mod print;
pub mod process;
pub mod progress;
pub mod report;
pub mod robot;
pub mod sheet;
pub mod sim;
pub mod stats;
pub mod track;
pub mod trajectory;
pub mod undistort;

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
