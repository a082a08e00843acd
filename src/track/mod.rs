//! Tracking the robot: the plane-constrained pose of its marker ([`plane`]), the per-frame
//! tracker with its search region and residual limit ([`tracker`]), and whole runs
//! (decoding thread, jump gate, gaps, report) ([`run`]), and the per-frame standard errors of
//! P and phi from the run's corner noise ([`sigma`]); the stand's uncertainty over the field
//! from the calibration's and floor frame's covariances ([`field`]); the rolling shutter's
//! correction and the estimate of its read-out time ([`rolling`]), and that estimate made
//! from tracked runs, twice for small markers ([`readout`]). May use `io`, `model`, `detect`
//! and `calib`.

pub mod field;
pub mod jpeg_frame;
pub mod plane;
pub mod readout;
pub mod rolling;
pub mod run;
pub mod sigma;
pub mod tracker;

pub use run::*;
pub use tracker::*;
