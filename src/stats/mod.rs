//! The paper's run statistics (Table 4, and the obtained angle of Table 2), computed from
//! measured trajectories exactly as docs/conventions.md defines them.
//!
//! # Per run (from the frames where the marker was measured)
//! - Start segment: the frames until P first moves 5 mm from its first measured position.
//!   End segment: the frames after P last moves 5 mm from its final measured position.
//!   phi_start, P_start, phi_end, P_end: medians over those segments.
//! - delta_final = phi_end - phi_start (degrees): the final orientation error (the heading
//!   should not change).
//! - L: distance travelled by P between the segments, as arc length over positions
//!   resampled every 10 mm of motion (noise must not inflate it).
//! - Drift rate = delta_final / L (deg/m). Also the least-squares slope of phi against
//!   distance travelled.
//! - Obtained trajectory angle: direction of P_end - P_start in the body frame at
//!   phi_start.
//!
//! # Per group (same trajectory angle and correction setting, 10 runs in the paper)
//! - Sort the runs by drift rate, drop the `trim` highest and `trim` lowest (trim = 1 in
//!   the paper), keep the rest.
//! - Average orientation error [deg/m] = mean drift rate of the kept runs; its spread is
//!   the standard deviation of the drift rate over the kept runs (same ddof as below).
//! - Final orientation error variance and standard deviation = variance (sample, n - 1,
//!   unless told otherwise) and its square root of delta_final over the kept runs.
//!
//! # How omnitrack makes these precise
//! - "Moves 5 mm" means a distance of 5 mm or more. The start segment is the frames before
//!   the first frame at >= 5 mm from the first position; the end segment is the frames
//!   after the last frame at >= 5 mm from the final position. Medians are taken per
//!   coordinate (x_p, y_p, phi); an even count averages the two middle values.
//! - phi is unwrapped again frame to frame (a no-op for an already unwrapped series), so a
//!   file with wrapped headings gives the same numbers.
//! - Resampling: the path is P_start, the frames between the segments, P_end. Walking
//!   along it, a node is emitted each time P has moved 10 mm or more from where the
//!   previous node's frames ended; the node is the mean position (and mean phi) of the
//!   frames since then. L is the length of the polyline P_start, nodes..., P_end.
//!   Averaging the frames of each 10 mm keeps measurement jitter from adding length.
//! - The slope is the least-squares fit of phi against the distance along that polyline,
//!   one point per node (P_start at 0 with phi_start, P_end at L with phi_end), so each
//!   10 mm of travel weighs the same whatever the speed.
//! - Obtained angle: body x is at angle phi from floor x, so
//!   alpha_obtained = wrap(atan2(dy, dx) - phi_start) with (dx, dy) = P_end - P_start,
//!   in (-180, 180]; 0 = sideways (body x), 90 = along the main axis (body y).
//! - Mean speed = L / (time of the first end-segment frame - time of the last
//!   start-segment frame); none when time does not advance.
//! - Trimming sorts stably by drift rate: among equal drift rates the run listed first
//!   counts as lower. So with ties at the bottom the earliest listed of them is dropped,
//!   with ties at the top the latest listed of them is dropped.
//! - The group's obtained angle is the mean (and spread, same ddof) over the kept runs,
//!   each angle first taken within +-180 of the first kept run's so that angles near
//!   +-180 average correctly.
//!
//! # Uncertainty
//! - [`intervals`]: the 95 % Student t interval (Tukey–McLaughlin) and a seeded
//!   bootstrap interval (5 or more runs) of the mean drift rate (a trimmed mean), the
//!   interval of the final error's trimmed variance over the kept runs (normal-theory
//!   pivot of the inner order statistics; chi-square with nothing trimmed), all in
//!   [`GroupStats`] with the reason where one is not given, and Welch's test (Yuen's
//!   form) of two groups' mean drift.
//! - Per run: standard errors of phi_start and phi_end (the segments' heading scatter,
//!   corrected for lag-1 autocorrelation), of L, and so of the drift rate
//!   ([`RunStats::drift_se_deg_per_m`]).
//!
//! # Files
//! - `run.rs`: [`RunStats`] and [`run_stats`], the figures of one run;
//! - `group.rs`: [`GroupStats`] and [`group_stats`], trimming and the group's figures;
//! - [`intervals`]: the confidence intervals and Welch's test, on plain numbers;
//! - [`table4`]: the Table 4 model (rows, cells, the correction's effect by Welch's test)
//!   from group statistics, and the paper's printed table;
//! - [`group_report`]: everything reported about a group (its figures, per-run figures,
//!   manifest information), the model the report writers format;
//! - `definitions.rs`: [`DEFINITIONS_HELP`], the definitions above as plain text.
//!
//! Every statistic omnitrack reports is computed here; `report` only formats and draws
//! these results. May use `numeric`, `io` and `model` only (no image processing, no
//! drawing; checked by tests/architecture.rs).

pub mod compare;
mod definitions;
mod group;
pub mod group_report;
pub mod intervals;
mod run;
pub mod table4;

pub use definitions::DEFINITIONS_HELP;
pub use group::{group_stats, GroupStats};
pub use run::{run_stats, RunStats, RESAMPLE_STEP_M, SEGMENT_MOVE_M};
