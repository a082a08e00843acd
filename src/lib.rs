//! omnitrack: a vision-based trajectory measurement stand for mobile robots.
//!
//! One overhead camera, calibrated with a ChArUco board, measures the floor-frame pose
//! (x_p, y_p, phi) of an ArUco marker on a robot in every video frame; an A0 sheet of six
//! markers checks the stand's accuracy; run statistics reproduce the paper's Table 4.
//! Every module owns one concern; `main.rs` only parses arguments and calls in here.

pub mod io;
pub mod kinematics;
pub mod camera;
pub mod board;
pub mod detect;
pub mod sim;
pub mod calibrate;
pub mod progress;
pub mod manifest;
pub mod report;
pub mod stats;
pub mod trajectory;
pub mod draw;
pub mod print;
pub mod undistort;
pub mod cli;
