//! Everything drawn or tabulated for a person, formatted from the results of the layers
//! below: the table writers (Table 4, Table 2, per-run; Markdown, CSV, LaTeX, JSON), the
//! plots (trajectories, heading, drift, the check's field map) with the shaping of results
//! into plot data, the stand's uncertainty map, printables (board, sheet) and the drawing
//! canvas behind them. It computes no statistic: figures, intervals and tests come from
//! `stats`, and report names from `stats` only its types and constants (checked by
//! tests/architecture.rs). May use every measurement layer (`numeric`, `io`, `model`,
//! `stats`, `detect`, `calib`, `track`, `check`); nothing below it draws.
//!
//! - [`canvas`]: the drawing model and its SVG, PNG and PDF writers;
//! - [`plot`]: plots and the shaping of results into their data;
//! - [`overlay`]: what the tracker saw, drawn on the camera's image (the console's
//!   preview), and [`overlay_video`]: the run's video with it (`track --overlay`);
//! - [`print`](mod@print): printable pages at exact physical scale;
//! - [`tables`]: the table writers, one output format a file;
//! - [`uncertainty_map`]: the stand's uncertainty map.

pub mod canvas;
pub mod overlay;
pub mod overlay_video;
pub mod plot;
pub mod print;
pub mod tables;
pub mod uncertainty_map;
