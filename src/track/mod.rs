//! Tracking the robot: the plane-constrained pose of its marker ([`plane`]), the per-frame
//! tracker with its search region and jump gate, and whole runs (decoding thread, gaps,
//! report) ([`tracker`]). May use `io`, `model`, `detect` and `calib`.

pub mod plane;
pub mod tracker;

pub use tracker::*;
