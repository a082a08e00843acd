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
//!   bootstrap interval of the mean drift rate (a trimmed mean), the chi-square interval
//!   of the final error's variance over the kept runs (all in [`GroupStats`]), and
//!   Welch's test (Yuen's form) of two groups' mean drift.
//! - Per run: standard errors of phi_start and phi_end (the segments' heading scatter,
//!   corrected for lag-1 autocorrelation), of L, and so of the drift rate
//!   ([`RunStats::drift_se_deg_per_m`]).
//!
//! May use `io` and `model` only: no image processing, so detection and calibration may
//! use it (calibration takes its median).

pub mod compare;
pub mod intervals;

use crate::model::manifest::ExpectedMotion;
use crate::model::trajectory::{unwrap_deg, wrap_deg, PoseSample};
use anyhow::{bail, Result};
use intervals::{Summary, Trimmed, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, CONFIDENCE};
use serde::{Deserialize, Serialize};

/// P must move this far (m) from the first / final position to leave the segment.
pub const SEGMENT_MOVE_M: f64 = 0.005;
/// Resampling step (m of motion) for the path length L.
pub const RESAMPLE_STEP_M: f64 = 0.010;

/// The definitions above as plain text, for `omnitrack stats --help`.
pub const DEFINITIONS_HELP: &str = "\
Statistics (as in the paper's Table 4; the full definitions are in docs/conventions.md):
Per run, from the frames where the marker was measured:
  Start segment: the frames until P first moves 5 mm from its first measured position.
  End segment: the frames after P last moves 5 mm from its final measured position.
  phi_start, P_start, phi_end, P_end: medians over those segments.
  delta_final = phi_end - phi_start [deg]: the final orientation error.
  L: distance travelled by P between the segments, arc length over positions resampled
     every 10 mm of motion (each node averages the frames of its 10 mm, so measurement
     noise does not inflate L).
  Drift rate = delta_final / L [deg/m]; also the least-squares slope of phi against
     distance travelled (one point per 10 mm node).
  Obtained trajectory angle: direction of P_end - P_start in the body frame at phi_start,
     wrap(atan2(dy, dx) - phi_start): 0 = sideways (body x), 90 = along the main axis.
  Mean speed = L / time between the segments, beside the expected speed.
Per group (same trajectory angle and correction setting):
  Sort the runs by drift rate (stable: of equal rates the run listed first is the lower),
  drop the `trim` highest and `trim` lowest (--trim, 1 in the paper), keep the rest.
  Average orientation error [deg/m] = mean drift rate of the kept runs; its spread is
  the standard deviation of the drift rate over the kept runs (same ddof) [deg/m].
  Final orientation error variance and standard deviation = variance (sample, n - 1, or
  n - ddof with --ddof) and its square root of delta_final over the kept runs.
  Obtained trajectory angle: mean and standard deviation over the kept runs.
Uncertainty (95 % intervals; n runs, h kept):
  delta: trimmed mean +- t(0.975, h - 1) s_w sqrt(n) / h, s_w the winsorized standard
     deviation (the dropped runs set to the nearest kept drift rate; Tukey-McLaughlin);
     also a bootstrap percentile interval (10 000 resamples of the n runs, each trimmed
     alike, seed 14) in the JSON and CSV.
  sigma^2: [(h - 1) s^2 / chi2(0.975, h - 1), (h - 1) s^2 / chi2(0.025, h - 1)] over the
     kept runs (s^2 with h - 1 whatever --ddof).
  Per trajectory angle: delta(no correction) - delta(with correction) with its
     Welch-Satterthwaite interval and the two-sided p-value of Welch's t-test (Yuen's
     form for trimmed means: d = (n - 1) s_w^2 / (h (h - 1)) per group).
  Per run (--per-run, JSON drift_se_deg_per_m): the drift rate's standard error from
     the heading scatter over the start and end segments and the path length's error.
  Fewer than 2 kept runs: no interval (n/a, null).
";

/// Statistics of one run; floor frame, metres, degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunStats {
    /// Number of measured samples in the run.
    pub samples: usize,
    /// First and last frame of the start segment.
    pub start_frames: [u64; 2],
    /// First and last frame of the end segment.
    pub end_frames: [u64; 2],
    /// Median position of P over the start segment, [x_p, y_p] (m).
    pub p_start_m: [f64; 2],
    /// Median position of P over the end segment, [x_p, y_p] (m).
    pub p_end_m: [f64; 2],
    /// Median heading over the start segment (deg, unwrapped).
    pub phi_start_deg: f64,
    /// Median heading over the end segment (deg, unwrapped).
    pub phi_end_deg: f64,
    /// Path length L of P between the segments (m), resampled every 10 mm.
    pub path_length_m: f64,
    /// Final orientation error delta_final = phi_end - phi_start (deg).
    pub delta_final_deg: f64,
    /// Drift rate delta_final / L (deg/m).
    pub drift_deg_per_m: f64,
    /// Least-squares slope of phi against distance travelled (deg/m).
    pub drift_slope_deg_per_m: f64,
    /// Obtained trajectory angle in the body frame at phi_start (deg, (-180, 180]).
    pub obtained_angle_deg: f64,
    /// Expected trajectory angle (deg).
    pub expected_angle_deg: f64,
    /// obtained - expected, wrapped into (-180, 180] (deg).
    pub angle_error_deg: f64,
    /// Time between the segments (s).
    pub duration_s: f64,
    /// Mean speed L / duration (m/s); none when time does not advance.
    pub mean_speed_m_s: Option<f64>,
    /// Expected speed (m/s), when known.
    pub expected_speed_m_s: Option<f64>,
    /// Standard error of phi_start (deg) from the heading's scatter over the start
    /// segment; None for a segment of one frame.
    #[serde(default)]
    pub phi_start_se_deg: Option<f64>,
    /// Standard error of phi_end (deg), likewise over the end segment.
    #[serde(default)]
    pub phi_end_se_deg: Option<f64>,
    /// Standard error of the path length L (m) from the scatter of P over both segments.
    #[serde(default)]
    pub path_length_se_m: Option<f64>,
    /// Standard error of this run's drift rate (deg/m) from the three above: how
    /// precisely the stand measured it (not the run-to-run spread).
    #[serde(default)]
    pub drift_se_deg_per_m: Option<f64>,
}

/// Median of a non-empty slice (average of the two middle values for an even count);
/// sorts the slice.
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Per-coordinate medians (x, y, phi) over `rows`.
fn segment_median(rows: &[(f64, f64, f64)]) -> (f64, f64, f64) {
    let mut xs: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let mut ys: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let mut ps: Vec<f64> = rows.iter().map(|r| r.2).collect();
    (median(&mut xs), median(&mut ys), median(&mut ps))
}

/// Least-squares slope of `y` against `x`; None when all x are equal.
fn ls_slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Resampled path nodes (x, y, phi) from P_start over `between` to P_end (see the module
/// doc): each node averages the frames of 10 mm of motion.
fn resample(
    start: (f64, f64, f64),
    between: &[(f64, f64, f64)],
    end: (f64, f64, f64),
) -> Vec<(f64, f64, f64)> {
    let mut nodes = vec![start];
    let mut anchor = (start.0, start.1);
    let (mut sx, mut sy, mut sp, mut count) = (0.0, 0.0, 0.0, 0usize);
    for &(x, y, phi) in between {
        sx += x;
        sy += y;
        sp += phi;
        count += 1;
        if (x - anchor.0).hypot(y - anchor.1) >= RESAMPLE_STEP_M {
            let c = count as f64;
            nodes.push((sx / c, sy / c, sp / c));
            anchor = (x, y);
            (sx, sy, sp, count) = (0.0, 0.0, 0.0, 0);
        }
    }
    nodes.push(end);
    nodes
}

/// Standard errors of one run's figures (see [`RunStats`]).
struct RunSe {
    phi_start_deg: Option<f64>,
    phi_end_deg: Option<f64>,
    path_length_m: Option<f64>,
    drift_deg_per_m: Option<f64>,
}

/// Standard error of each coordinate's segment median (x, y, phi), by
/// [`intervals::median_se`].
fn segment_se(rows: &[(f64, f64, f64)]) -> Option<(f64, f64, f64)> {
    let col = |f: fn(&(f64, f64, f64)) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    Some((
        intervals::median_se(&col(|r| r.0))?,
        intervals::median_se(&col(|r| r.1))?,
        intervals::median_se(&col(|r| r.2))?,
    ))
}

/// The standard errors of phi_start, phi_end, L and the drift rate from the start and
/// end segments' rows and the resampled nodes (docs/conventions.md, section 5): L moves
/// with the segment medians' errors along the first and last polyline steps, and
/// `var(drift) = (se_start^2 + se_end^2) / L^2 + (drift / L)^2 se_L^2`.
fn run_se(
    start_rows: &[(f64, f64, f64)],
    end_rows: &[(f64, f64, f64)],
    nodes: &[(f64, f64, f64)],
    path_length_m: f64,
    drift_deg_per_m: f64,
) -> RunSe {
    let (ss, se) = (segment_se(start_rows), segment_se(end_rows));
    let unit = |a: (f64, f64, f64), b: (f64, f64, f64)| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let d = dx.hypot(dy);
        if d > 0.0 {
            (dx / d, dy / d)
        } else {
            (0.0, 0.0)
        }
    };
    let k = nodes.len();
    let path_length_se_m = match (ss, se) {
        (Some(s), Some(e)) if k >= 2 => {
            let (us, ue) = (unit(nodes[0], nodes[1]), unit(nodes[k - 2], nodes[k - 1]));
            Some(
                ((us.0 * s.0).powi(2)
                    + (us.1 * s.1).powi(2)
                    + (ue.0 * e.0).powi(2)
                    + (ue.1 * e.1).powi(2))
                .sqrt(),
            )
        }
        _ => None,
    };
    let drift = match (ss, se, path_length_se_m) {
        (Some(s), Some(e), Some(sl)) => Some(
            ((s.2 * s.2 + e.2 * e.2) / path_length_m.powi(2)
                + (drift_deg_per_m / path_length_m * sl).powi(2))
            .sqrt(),
        ),
        _ => None,
    };
    RunSe {
        phi_start_deg: ss.map(|s| s.2),
        phi_end_deg: se.map(|e| e.2),
        path_length_m: path_length_se_m,
        drift_deg_per_m: drift,
    }
}

/// Statistics of one run from its measured samples (in frame order) and the commanded
/// motion; see the module doc for the definitions. Errors: fewer than 2 samples,
/// non-finite values, P never moving 5 mm, start and end segments overlapping, L == 0.
pub fn run_stats(samples: &[PoseSample], expected: &ExpectedMotion) -> Result<RunStats> {
    let n = samples.len();
    if n < 2 {
        bail!("too few samples: {n} measured frame(s), the statistics need at least 2");
    }
    if let Some(s) = samples.iter().find(|s| {
        !(s.x_p.is_finite() && s.y_p.is_finite() && s.phi_deg.is_finite() && s.time_s.is_finite())
    }) {
        bail!("frame {}: non-finite x_p, y_p, phi_deg or time_s", s.frame);
    }
    let mut rows: Vec<(f64, f64, f64)> = Vec::with_capacity(n);
    for s in samples {
        let phi = match rows.last() {
            Some(&(_, _, prev)) => unwrap_deg(prev, s.phi_deg),
            None => s.phi_deg,
        };
        rows.push((s.x_p, s.y_p, phi));
    }
    let dist = |a: (f64, f64, f64), b: (f64, f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    let (first, last) = (rows[0], rows[n - 1]);
    let Some(k) = rows.iter().position(|&r| dist(r, first) >= SEGMENT_MOVE_M) else {
        let max_mm = rows.iter().map(|&r| dist(r, first)).fold(0.0, f64::max) * 1e3;
        bail!(
            "P never moves 5 mm from its first measured position (at most {max_mm:.2} mm over {n} frames)"
        );
    };
    let Some(m) = rows.iter().rposition(|&r| dist(r, last) >= SEGMENT_MOVE_M) else {
        let max_mm = rows.iter().map(|&r| dist(r, last)).fold(0.0, f64::max) * 1e3;
        bail!(
            "P never moves 5 mm from its final measured position (at most {max_mm:.2} mm over {n} frames)"
        );
    };
    if k > m + 1 {
        bail!(
            "the start segment (frames {}-{}) and the end segment (frames {}-{}) overlap: P moves too little",
            samples[0].frame,
            samples[k - 1].frame,
            samples[m + 1].frame,
            samples[n - 1].frame
        );
    }
    let start = segment_median(&rows[..k]);
    let end = segment_median(&rows[m + 1..]);
    let nodes = resample(start, &rows[k..=m], end);
    let mut s_m = 0.0;
    let mut phi_vs_s = vec![(0.0, nodes[0].2)];
    for w in nodes.windows(2) {
        s_m += dist(w[0], w[1]);
        phi_vs_s.push((s_m, w[1].2));
    }
    let path_length_m = s_m;
    if path_length_m <= 0.0 || !path_length_m.is_finite() {
        bail!("the path length L between the start and end segments is 0");
    }
    let delta_final_deg = end.2 - start.2;
    let drift_slope_deg_per_m = ls_slope(&phi_vs_s).unwrap_or(delta_final_deg / path_length_m);
    let (dx, dy) = (end.0 - start.0, end.1 - start.1);
    let obtained_angle_deg = wrap_deg(dy.atan2(dx).to_degrees() - start.2);
    let duration_s = samples[m + 1].time_s - samples[k - 1].time_s;
    let drift_deg_per_m = delta_final_deg / path_length_m;
    let se = run_se(
        &rows[..k],
        &rows[m + 1..],
        &nodes,
        path_length_m,
        drift_deg_per_m,
    );
    Ok(RunStats {
        samples: n,
        start_frames: [samples[0].frame, samples[k - 1].frame],
        end_frames: [samples[m + 1].frame, samples[n - 1].frame],
        p_start_m: [start.0, start.1],
        p_end_m: [end.0, end.1],
        phi_start_deg: start.2,
        phi_end_deg: end.2,
        path_length_m,
        delta_final_deg,
        drift_deg_per_m,
        drift_slope_deg_per_m,
        obtained_angle_deg,
        expected_angle_deg: expected.trajectory_angle_deg,
        angle_error_deg: wrap_deg(obtained_angle_deg - expected.trajectory_angle_deg),
        duration_s,
        mean_speed_m_s: (duration_s > 0.0).then(|| path_length_m / duration_s),
        expected_speed_m_s: expected.speed_m_s,
        phi_start_se_deg: se.phi_start_deg,
        phi_end_se_deg: se.phi_end_deg,
        path_length_se_m: se.path_length_m,
        drift_se_deg_per_m: se.drift_deg_per_m,
    })
}

/// Statistics of a group of runs after trimming.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupStats {
    /// Number of runs in the group.
    pub runs: usize,
    /// Number of runs kept after trimming.
    pub kept: usize,
    /// Runs dropped at each end (highest and lowest drift rate).
    pub trim: usize,
    /// Delta degrees of freedom of the variances (1 = sample variance).
    pub ddof: usize,
    /// Indices (into the input) of the kept runs, ascending.
    pub kept_indices: Vec<usize>,
    /// Indices of the runs dropped for the lowest drift rates, lowest first.
    pub dropped_low: Vec<usize>,
    /// Indices of the runs dropped for the highest drift rates, highest first.
    pub dropped_high: Vec<usize>,
    /// Average orientation error: mean drift rate of the kept runs (deg/m).
    pub drift_mean_deg_per_m: f64,
    /// Standard deviation of the drift rate over the kept runs (deg/m, n - ddof): the
    /// spread of the average orientation error's runs, in its own unit.
    pub drift_std_deg_per_m: f64,
    /// Mean regression slope of the kept runs (deg/m).
    pub drift_slope_mean_deg_per_m: f64,
    /// Mean delta_final of the kept runs (deg).
    pub final_err_mean_deg: f64,
    /// Variance of delta_final over the kept runs (deg^2, n - ddof).
    pub final_err_var_deg2: f64,
    /// Standard deviation of delta_final over the kept runs (deg).
    pub final_err_std_deg: f64,
    /// Mean obtained trajectory angle of the kept runs (deg).
    pub obtained_angle_mean_deg: f64,
    /// Standard deviation of the obtained angle over the kept runs (deg, n - ddof).
    pub obtained_angle_std_deg: f64,
    /// Mean path length of the kept runs (m).
    pub path_length_mean_m: f64,
    /// Mean of the kept runs' mean speeds (m/s), if all of them have one.
    pub mean_speed_m_s: Option<f64>,
    /// Winsorized standard deviation of the drift rate over all the group's runs (n - 1;
    /// the dropped runs set to the nearest kept drift rate), deg/m.
    pub drift_winsor_std_deg_per_m: f64,
    /// Standard error of the mean drift rate (the trimmed mean), Tukey–McLaughlin:
    /// winsorized std * sqrt(runs) / kept (deg/m); None with fewer than 2 kept runs.
    pub drift_mean_se_deg_per_m: Option<f64>,
    /// 95 % Student t interval of the mean drift rate (kept - 1 degrees of freedom, the
    /// standard error above), deg/m; None with fewer than 2 kept runs.
    pub drift_mean_ci95_deg_per_m: Option<[f64; 2]>,
    /// 95 % bootstrap percentile interval of the mean drift rate (deg/m): resamples of
    /// all the group's runs, each trimmed as the group ([`BOOTSTRAP_RESAMPLES`]
    /// resamples, seed [`BOOTSTRAP_SEED`]).
    pub drift_mean_boot_ci95_deg_per_m: Option<[f64; 2]>,
    /// 95 % chi-square interval of the variance of delta_final (deg^2).
    pub final_err_var_ci95_deg2: Option<[f64; 2]>,
    /// Seed of the bootstrap resampling.
    pub bootstrap_seed: u64,
    /// Number of bootstrap resamples.
    pub bootstrap_resamples: usize,
}

impl GroupStats {
    /// The trimmed sample of the group's drift rates (runs, kept, trimmed mean,
    /// winsorized variance): the input of the t interval and of Welch's test.
    pub fn drift_trimmed(&self) -> Trimmed {
        Trimmed {
            n: self.runs,
            kept: self.kept,
            mean: self.drift_mean_deg_per_m,
            winsor_var: self.drift_winsor_std_deg_per_m.powi(2),
        }
    }
}

/// Mean and variance (n - ddof) of `v`; the caller guarantees `v.len() > ddof`.
fn mean_var(v: &[f64], ddof: usize) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let ss: f64 = v.iter().map(|x| (x - mean).powi(2)).sum();
    (mean, ss / (n - ddof as f64))
}

/// Group statistics: sort by drift rate (stable, ties keep input order), drop the `trim`
/// lowest and `trim` highest, then the mean drift rate and its standard deviation, the
/// variance (n - `ddof`) and standard deviation of delta_final over the kept runs, and the mean obtained angle with
/// its standard deviation. Errors: fewer than 2 * trim + 1 runs, fewer than ddof + 1 kept,
/// non-finite drift rates.
pub fn group_stats(runs: &[RunStats], trim: usize, ddof: usize) -> Result<GroupStats> {
    let n = runs.len();
    let need = 2 * trim + 1;
    if n < need {
        bail!(
            "the group has {n} run(s); dropping the {trim} highest and {trim} lowest drift rate(s) needs at least {need}"
        );
    }
    let kept = n - 2 * trim;
    if kept < ddof + 1 {
        bail!(
            "the group keeps {kept} of {n} run(s) after trimming {trim} at each end; a variance with ddof = {ddof} needs at least {}",
            ddof + 1
        );
    }
    if let Some(i) = runs.iter().position(|r| !r.drift_deg_per_m.is_finite()) {
        bail!("run {}: drift rate is not a finite number", i + 1);
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| runs[a].drift_deg_per_m.total_cmp(&runs[b].drift_deg_per_m));
    let dropped_low = order[..trim].to_vec();
    let dropped_high: Vec<usize> = order[n - trim..].iter().rev().copied().collect();
    let mut kept_indices = order[trim..n - trim].to_vec();
    kept_indices.sort_unstable();
    let pick = |f: &dyn Fn(&RunStats) -> f64| -> Vec<f64> {
        kept_indices.iter().map(|&i| f(&runs[i])).collect()
    };
    let drifts = pick(&|r| r.drift_deg_per_m);
    let (drift_mean, drift_var) = mean_var(&drifts, ddof);
    let all_drifts: Vec<f64> = runs.iter().map(|r| r.drift_deg_per_m).collect();
    let sorted: Vec<f64> = order.iter().map(|&i| all_drifts[i]).collect();
    let trimmed = Trimmed {
        n,
        kept,
        mean: drift_mean,
        winsor_var: intervals::winsorized_var(&sorted, trim),
    };
    let err_summary = Summary::of(&pick(&|r| r.delta_final_deg));
    let (slope_mean, _) = mean_var(&pick(&|r| r.drift_slope_deg_per_m), ddof);
    let (err_mean, err_var) = mean_var(&pick(&|r| r.delta_final_deg), ddof);
    let (len_mean, _) = mean_var(&pick(&|r| r.path_length_m), ddof);
    let ref_angle = runs[kept_indices[0]].obtained_angle_deg;
    let angles = pick(&|r| unwrap_deg(ref_angle, r.obtained_angle_deg));
    let (angle_mean, angle_var) = mean_var(&angles, ddof);
    let speeds: Option<Vec<f64>> = kept_indices
        .iter()
        .map(|&i| runs[i].mean_speed_m_s)
        .collect();
    Ok(GroupStats {
        runs: n,
        kept,
        trim,
        ddof,
        kept_indices,
        dropped_low,
        dropped_high,
        drift_mean_deg_per_m: drift_mean,
        drift_std_deg_per_m: drift_var.sqrt(),
        drift_slope_mean_deg_per_m: slope_mean,
        final_err_mean_deg: err_mean,
        final_err_var_deg2: err_var,
        final_err_std_deg: err_var.sqrt(),
        obtained_angle_mean_deg: wrap_deg(angle_mean),
        obtained_angle_std_deg: angle_var.sqrt(),
        path_length_mean_m: len_mean,
        mean_speed_m_s: speeds.map(|s| s.iter().sum::<f64>() / s.len() as f64),
        drift_winsor_std_deg_per_m: trimmed.winsor_var.sqrt(),
        drift_mean_se_deg_per_m: trimmed.se_mean(),
        drift_mean_ci95_deg_per_m: intervals::t_interval_trimmed_mean(&trimmed, CONFIDENCE),
        drift_mean_boot_ci95_deg_per_m: intervals::bootstrap_trimmed_mean_interval(
            &all_drifts,
            trim,
            BOOTSTRAP_RESAMPLES,
            BOOTSTRAP_SEED,
            CONFIDENCE,
        ),
        final_err_var_ci95_deg2: intervals::chi2_variance_interval(&err_summary, CONFIDENCE),
        bootstrap_seed: BOOTSTRAP_SEED,
        bootstrap_resamples: BOOTSTRAP_RESAMPLES,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    const FPS: f64 = 30.0;

    /// A straight run: `still` frames at rest, then along floor direction `dir_deg` at
    /// `speed_m_s` for `length_m`, then `still` frames at rest; phi = phi0 + rate * s.
    fn line_run(
        dir_deg: f64,
        length_m: f64,
        speed_m_s: f64,
        phi0: f64,
        rate_deg_per_m: f64,
        still: usize,
    ) -> Vec<PoseSample> {
        let step = speed_m_s / FPS;
        let moving = (length_m / step).round() as usize;
        let (c, s) = (dir_deg.to_radians().cos(), dir_deg.to_radians().sin());
        let mut out = Vec::new();
        let mut push = |d: f64| {
            let i = out.len();
            out.push(PoseSample {
                frame: i as u64,
                time_s: i as f64 / FPS,
                x_p: 0.3 + c * d,
                y_p: 0.2 + s * d,
                phi_deg: phi0 + rate_deg_per_m * d,
                residual_mm: 0.1,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            });
        };
        for _ in 0..still {
            push(0.0);
        }
        for j in 1..=moving {
            push(j as f64 * step);
        }
        for _ in 0..still {
            push(length_m);
        }
        out
    }

    const EXP: ExpectedMotion = ExpectedMotion {
        trajectory_angle_deg: 0.0,
        speed_m_s: Some(0.1),
    };

    #[test]
    fn straight_line_known_drift() {
        let run = line_run(0.0, 2.0, 0.1, 0.0, 2.0, 30);
        let r = run_stats(&run, &EXP).unwrap();
        assert!((r.path_length_m - 2.0).abs() < 1e-9, "{}", r.path_length_m);
        assert!((r.delta_final_deg - 4.0).abs() < 1e-9);
        assert!(
            (r.drift_deg_per_m - 2.0).abs() < 1e-3,
            "{}",
            r.drift_deg_per_m
        );
        assert!(
            (r.drift_slope_deg_per_m - 2.0).abs() < 1e-3,
            "{}",
            r.drift_slope_deg_per_m
        );
        assert_eq!(r.start_frames, [0, 30]);
        // Moving frames j = 1..600 are rows 30..629 at j * 3.333 mm; the last one at
        // >= 5 mm from the end is j = 598 (row 627), so the end segment starts at row 628.
        assert_eq!(r.end_frames, [628, 659]);
        // Heading starts at 0 and ends at 4 deg, so P_end - P_start = (2, 0) is at
        // -phi_start = 0 deg in the body frame.
        assert!(r.obtained_angle_deg.abs() < 1e-9);
        // Time between the segments: rows 30 .. 628 = 598 frames.
        let v = r.mean_speed_m_s.unwrap();
        assert!((v - 2.0 / (598.0 / 30.0)).abs() < 1e-9, "{v}");
        assert!((v - 0.1).abs() < 0.001);
        assert_eq!(r.expected_speed_m_s, Some(0.1));
        // Without resting frames the segments are the first / last frames within 5 mm.
        let run = line_run(0.0, 2.0, 0.1, 10.0, 2.0, 0);
        let r = run_stats(&run, &EXP).unwrap();
        assert!(
            (r.drift_deg_per_m - 2.0).abs() < 1e-3,
            "{}",
            r.drift_deg_per_m
        );
        // Rows 0 and 1 (3.33 and 6.67 mm) form the start segment: median 5 mm.
        assert!(
            (r.phi_start_deg - 10.01).abs() < 1e-9,
            "{}",
            r.phi_start_deg
        );
    }

    #[test]
    fn jitter_does_not_inflate_path_length() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 0.0005).unwrap();
        let clean = line_run(30.0, 2.0, 0.1, 5.0, 0.0, 30);
        let noisy: Vec<PoseSample> = clean
            .iter()
            .map(|s| PoseSample {
                x_p: s.x_p + noise.sample(&mut rng),
                y_p: s.y_p + noise.sample(&mut rng),
                ..*s
            })
            .collect();
        let l0 = run_stats(&clean, &EXP).unwrap().path_length_m;
        let l1 = run_stats(&noisy, &EXP).unwrap().path_length_m;
        assert!((l0 - 2.0).abs() < 1e-9);
        assert!(((l1 - l0) / l0).abs() < 0.002, "L {l1} vs {l0}");
        // The raw polyline of the same noisy frames would be inflated by about 2 %.
        let raw: f64 = noisy
            .windows(2)
            .map(|w| (w[1].x_p - w[0].x_p).hypot(w[1].y_p - w[0].y_p))
            .sum();
        assert!(raw / l0 - 1.0 > 0.01, "raw {raw}");
    }

    #[test]
    fn quarter_circle_length_and_angle() {
        // Radius 1 m, centre (0, 0), from (1, 0) to (0, 1), heading constant 30 deg.
        let n = 700;
        let run: Vec<PoseSample> = (0..=n)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_2 * i as f64 / n as f64;
                PoseSample {
                    frame: i as u64,
                    time_s: i as f64 / FPS,
                    x_p: a.cos(),
                    y_p: a.sin(),
                    phi_deg: 30.0,
                    residual_mm: 0.0,
                    sigma_xy_mm: None,
                    sigma_phi_deg: None,
                }
            })
            .collect();
        let r = run_stats(&run, &EXP).unwrap();
        // Start segment rows 0-2 (row 3 is 6.7 mm away): medians give row 1's point, and
        // symmetrically at the end, so L is the arc over 698 of the 700 steps (the 10 mm
        // chords of the averaged nodes lose only ~1e-5 of it).
        let want = std::f64::consts::FRAC_PI_2 * 698.0 / 700.0;
        assert!(
            (r.path_length_m - want).abs() < 1e-4,
            "{} vs {want}",
            r.path_length_m
        );
        // P_end - P_start points at 135 deg in the floor frame: 105 deg in the body frame.
        assert!(
            (r.obtained_angle_deg - 105.0).abs() < 0.05,
            "{}",
            r.obtained_angle_deg
        );
        assert!(r.drift_deg_per_m.abs() < 1e-9);
    }

    #[test]
    fn obtained_angle_in_body_frame_and_wrapped() {
        // Floor direction 60 deg, heading 30 deg -> 30 deg in the body frame.
        let r = run_stats(&line_run(60.0, 1.0, 0.2, 30.0, 0.0, 5), &EXP).unwrap();
        assert!(
            (r.obtained_angle_deg - 30.0).abs() < 1e-9,
            "{}",
            r.obtained_angle_deg
        );
        // Floor direction -170 deg, heading 100 deg -> -270 = 90 deg (along the main axis).
        let e = ExpectedMotion {
            trajectory_angle_deg: 89.5,
            speed_m_s: None,
        };
        let r = run_stats(&line_run(-170.0, 1.0, 0.2, 100.0, 0.0, 5), &e).unwrap();
        assert!(
            (r.obtained_angle_deg - 90.0).abs() < 1e-9,
            "{}",
            r.obtained_angle_deg
        );
        assert!((r.angle_error_deg - 0.5).abs() < 1e-9);
        assert_eq!(r.expected_speed_m_s, None);
    }

    #[test]
    fn wrapped_headings_give_the_same_drift() {
        // Heading 178 deg rising 3 deg/m over 2 m crosses +180; written wrapped.
        let run = line_run(90.0, 2.0, 0.1, 178.0, 3.0, 10);
        let wrapped: Vec<PoseSample> = run
            .iter()
            .map(|s| PoseSample {
                phi_deg: wrap_deg(s.phi_deg),
                ..*s
            })
            .collect();
        assert!(wrapped.iter().any(|s| s.phi_deg < 0.0));
        let r = run_stats(&wrapped, &EXP).unwrap();
        assert!(
            (r.delta_final_deg - 6.0).abs() < 1e-9,
            "{}",
            r.delta_final_deg
        );
        assert!((r.drift_deg_per_m - 3.0).abs() < 1e-6);
    }

    #[test]
    fn segment_medians() {
        // Five resting frames (noisy, within 5 mm), three moving, four resting at the end.
        let pts: [(f64, f64, f64); 12] = [
            (0.000, 0.000, 1.0),
            (0.001, -0.002, 3.0),
            (0.004, 0.001, 2.0),
            (-0.001, 0.003, 10.0),
            (0.002, 0.000, 2.5),
            (0.100, 0.000, 4.0),
            (0.200, 0.000, 4.0),
            (0.300, 0.000, 4.0),
            (0.402, 0.001, 5.0),
            (0.398, -0.001, 6.0),
            (0.400, 0.004, 7.5),
            (0.401, 0.000, 8.0),
        ];
        let run: Vec<PoseSample> = pts
            .iter()
            .enumerate()
            .map(|(i, &(x, y, p))| PoseSample {
                frame: 10 + i as u64,
                time_s: i as f64,
                x_p: x,
                y_p: y,
                phi_deg: p,
                residual_mm: 0.0,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            })
            .collect();
        let r = run_stats(&run, &EXP).unwrap();
        assert_eq!(r.start_frames, [10, 14]);
        assert_eq!(r.end_frames, [18, 21]);
        // Start: x median of {0, .001, .004, -.001, .002} = .001; y of {0,-.002,.001,.003,0}
        // = 0; phi of {1, 3, 2, 10, 2.5} = 2.5.
        assert!((r.p_start_m[0] - 0.001).abs() < 1e-12 && r.p_start_m[1].abs() < 1e-12);
        assert_eq!(r.phi_start_deg, 2.5);
        // End (even count): x of {.402,.398,.400,.401} = .4005; y of {.001,-.001,.004,0} =
        // .0005; phi of {5, 6, 7.5, 8} = 6.75.
        assert!((r.p_end_m[0] - 0.4005).abs() < 1e-12 && (r.p_end_m[1] - 0.0005).abs() < 1e-12);
        assert_eq!(r.phi_end_deg, 6.75);
        assert!((r.delta_final_deg - 4.25).abs() < 1e-12);
        // Nodes: P_start, 0.1, 0.2, 0.3 (each its own 10 mm), P_end.
        let l = 0.299 + (0.1005f64).hypot(0.0005);
        assert!((r.path_length_m - l).abs() < 1e-12, "{}", r.path_length_m);
        // Time between the segments: frame 14 (t = 4) to frame 18 (t = 8).
        assert_eq!(r.duration_s, 4.0);
    }

    #[test]
    fn run_errors() {
        let s = |frame: u64, x: f64| PoseSample {
            frame,
            time_s: frame as f64,
            x_p: x,
            y_p: 0.0,
            phi_deg: 0.0,
            residual_mm: 0.0,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        };
        let e = run_stats(&[s(0, 0.0)], &EXP).unwrap_err().to_string();
        assert!(e.contains("too few samples: 1"), "{e}");
        let e = run_stats(&[s(0, 0.0), s(1, 0.003), s(2, 0.0049)], &EXP)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("P never moves 5 mm") && e.contains("4.90 mm"),
            "{e}"
        );
        // 0, 4, 8 mm: the start segment is frames 0-1, the end segment frames 1-2.
        let e = run_stats(&[s(0, 0.0), s(1, 0.004), s(2, 0.008)], &EXP)
            .unwrap_err()
            .to_string();
        assert!(e.contains("overlap"), "{e}");
        // Out 8 mm and back to 4 mm: never 5 mm from the final position.
        let e = run_stats(&[s(0, 0.0), s(1, 0.008), s(2, 0.004)], &EXP)
            .unwrap_err()
            .to_string();
        assert!(e.contains("final measured position"), "{e}");
        let mut bad = line_run(0.0, 1.0, 0.1, 0.0, 0.0, 0);
        bad[3].phi_deg = f64::NAN;
        let e = run_stats(&bad, &EXP).unwrap_err().to_string();
        assert!(e.contains("frame 3: non-finite"), "{e}");
        // Two frames 10 mm apart are the smallest valid run.
        let r = run_stats(&[s(0, 0.0), s(1, 0.010)], &EXP).unwrap();
        assert!((r.path_length_m - 0.010).abs() < 1e-12);
    }

    #[test]
    fn per_run_standard_errors_from_the_segments() {
        // 10 resting frames at each end with x and phi alternating +-e and +-a (negative
        // lag-1 correlation: n_eff = 10; medians unchanged), moving 10 mm per frame
        // along x in between: L = 2 m, delta_final = 4 deg, drift 2 deg/m.
        let (e, a) = (0.001, 0.02);
        let alt = |i: usize, v: f64| if i.is_multiple_of(2) { v } else { -v };
        let mut rows: Vec<(f64, f64)> = (0..10).map(|i| (0.5 + alt(i, e), alt(i, a))).collect();
        rows.extend((1..200).map(|k| (0.5 + 0.01 * k as f64, 0.02 * k as f64)));
        rows.extend((0..10).map(|i| (2.5 + alt(i, e), 4.0 + alt(i, a))));
        let run: Vec<PoseSample> = rows
            .iter()
            .enumerate()
            .map(|(f, &(x, phi))| PoseSample {
                frame: f as u64,
                time_s: f as f64 / FPS,
                x_p: x,
                y_p: 1.0,
                phi_deg: phi,
                residual_mm: 0.0,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            })
            .collect();
        let r = run_stats(&run, &EXP).unwrap();
        assert_eq!((r.start_frames, r.end_frames), ([0, 9], [209, 218]));
        assert!((r.path_length_m - 2.0).abs() < 1e-12 && (r.drift_deg_per_m - 2.0).abs() < 1e-12);
        // Each segment: s^2 = 10 v^2 / 9, SE of the median sqrt(pi/2 s^2 / 10) = v sqrt(pi/18).
        let k = (std::f64::consts::PI / 18.0).sqrt();
        assert!((r.phi_start_se_deg.unwrap() - a * k).abs() < 1e-12);
        assert!((r.phi_end_se_deg.unwrap() - a * k).abs() < 1e-12);
        // Both segments move L along x: se_L = sqrt(2) e sqrt(pi/18).
        let se_l = 2f64.sqrt() * e * k;
        assert!((r.path_length_se_m.unwrap() - se_l).abs() < 1e-12);
        // se_drift^2 = 2 (a k)^2 / L^2 + (drift / L)^2 se_L^2.
        let want = (2.0 * (a * k).powi(2) / 4.0 + (2.0f64 / 2.0 * se_l).powi(2)).sqrt();
        assert!((r.drift_se_deg_per_m.unwrap() - want).abs() < 1e-12);
        // A one-frame segment has no scatter: no standard errors.
        // (10 mm per frame: each segment is one frame.)
        let r = run_stats(&line_run(0.0, 1.0, 0.3, 0.0, 1.0, 0), &EXP).unwrap();
        assert_eq!(r.end_frames[0], r.end_frames[1]);
        assert_eq!((r.phi_end_se_deg, r.drift_se_deg_per_m), (None, None));
    }

    /// A run with only the figures the group statistics use set.
    fn fake(drift: f64, delta: f64, angle: f64) -> RunStats {
        RunStats {
            samples: 100,
            start_frames: [0, 5],
            end_frames: [90, 99],
            p_start_m: [0.0, 0.0],
            p_end_m: [2.0, 0.0],
            phi_start_deg: 0.0,
            phi_end_deg: delta,
            path_length_m: 2.0,
            delta_final_deg: delta,
            drift_deg_per_m: drift,
            drift_slope_deg_per_m: drift + 0.1,
            obtained_angle_deg: angle,
            expected_angle_deg: 18.44,
            angle_error_deg: angle - 18.44,
            duration_s: 20.0,
            mean_speed_m_s: Some(0.1),
            expected_speed_m_s: None,
            phi_start_se_deg: None,
            phi_end_se_deg: None,
            path_length_se_m: None,
            drift_se_deg_per_m: None,
        }
    }

    #[test]
    fn trimming_hand_computed() {
        let drift = [2.5, 2.7, 2.6, 3.4, 2.4, 2.8, 1.1, 2.6, 2.5, 2.9];
        let delta = [5.0, 5.4, 5.2, 6.8, 4.8, 5.6, 2.2, 5.2, 5.0, 5.8];
        let angle = [18.1, 18.3, 18.5, 30.0, 18.2, 18.6, 5.0, 18.4, 18.0, 18.4];
        let runs: Vec<RunStats> = (0..10)
            .map(|i| fake(drift[i], delta[i], angle[i]))
            .collect();
        let g = group_stats(&runs, 1, 1).unwrap();
        assert_eq!((g.runs, g.kept), (10, 8));
        assert_eq!(g.dropped_low, vec![6]);
        assert_eq!(g.dropped_high, vec![3]);
        assert_eq!(g.kept_indices, vec![0, 1, 2, 4, 5, 7, 8, 9]);
        // Kept drift rates sum to 21.0 over 8 runs.
        assert!((g.drift_mean_deg_per_m - 2.625).abs() < 1e-12);
        assert!((g.drift_slope_mean_deg_per_m - 2.725).abs() < 1e-12);
        // Kept drift rates: squared deviations from 2.625 sum to 0.195, / 7. These runs
        // are 2 m long (delta_final = 2 x drift), so the drift rate's spread is half the
        // final error's (deg), not equal to it.
        assert!((g.drift_std_deg_per_m - (0.195f64 / 7.0).sqrt()).abs() < 1e-12);
        assert!((2.0 * g.drift_std_deg_per_m - g.final_err_std_deg).abs() < 1e-12);
        // Kept delta_final: mean 5.25, squared deviations sum to 0.78.
        assert!((g.final_err_mean_deg - 5.25).abs() < 1e-12);
        assert!((g.final_err_var_deg2 - 0.78 / 7.0).abs() < 1e-12);
        assert!((g.final_err_std_deg - 0.333_809_184_158_512).abs() < 1e-12);
        assert!((g.obtained_angle_mean_deg - 18.3125).abs() < 1e-12);
        assert!((g.obtained_angle_std_deg - 0.203_100_960_115_899).abs() < 1e-12);
        assert!((g.mean_speed_m_s.unwrap() - 0.1).abs() < 1e-12);
        // Population variance with ddof = 0.
        let g0 = group_stats(&runs, 1, 0).unwrap();
        assert!((g0.final_err_var_deg2 - 0.0975).abs() < 1e-12);
        assert!((g0.final_err_std_deg - 0.312_249_899_919_920).abs() < 1e-12);
        assert!((g0.drift_std_deg_per_m - (0.195f64 / 8.0).sqrt()).abs() < 1e-12);
        // No trimming keeps all ten: drift sum 25.5.
        let g = group_stats(&runs, 0, 1).unwrap();
        assert_eq!(g.kept, 10);
        assert!((g.drift_mean_deg_per_m - 2.55).abs() < 1e-12);
        // trim 2 also drops runs 4 (2.4) and 9 (2.9).
        let g = group_stats(&runs, 2, 1).unwrap();
        assert_eq!(g.dropped_low, vec![6, 4]);
        assert_eq!(g.dropped_high, vec![3, 9]);
        assert!((g.drift_mean_deg_per_m - 15.7 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn ties_keep_input_order() {
        let runs: Vec<RunStats> = [1.0, 1.0, 1.0, 2.0, 2.0]
            .iter()
            .map(|&d| fake(d, 2.0 * d, 45.0))
            .collect();
        let g = group_stats(&runs, 1, 1).unwrap();
        // Lowest: the first listed of the tied 1.0s; highest: the last listed of the 2.0s.
        assert_eq!(g.dropped_low, vec![0]);
        assert_eq!(g.dropped_high, vec![4]);
        assert_eq!(g.kept_indices, vec![1, 2, 3]);
        assert!((g.drift_mean_deg_per_m - 4.0 / 3.0).abs() < 1e-12);
        // Kept deltas 2, 2, 4: mean 8/3, squared deviations 4/9 + 4/9 + 16/9 = 8/3, / 2.
        assert!((g.final_err_var_deg2 - 4.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn angles_near_180_average_correctly() {
        let runs: Vec<RunStats> = [179.0, -179.0, 178.0]
            .iter()
            .map(|&a| fake(1.0, 1.0, a))
            .collect();
        let g = group_stats(&runs, 0, 1).unwrap();
        assert!(
            (g.obtained_angle_mean_deg - 179.333_333_333_333).abs() < 1e-9,
            "{}",
            g.obtained_angle_mean_deg
        );
        assert!((g.obtained_angle_std_deg - 1.527_525_231_651_947).abs() < 1e-9);
    }

    #[test]
    fn groups_too_small() {
        let runs: Vec<RunStats> = (0..2).map(|i| fake(i as f64, 1.0, 0.0)).collect();
        let e = group_stats(&runs, 1, 1).unwrap_err().to_string();
        assert!(
            e.contains("has 2 run(s)") && e.contains("at least 3"),
            "{e}"
        );
        let runs: Vec<RunStats> = (0..3).map(|i| fake(i as f64, 1.0, 0.0)).collect();
        let e = group_stats(&runs, 1, 1).unwrap_err().to_string();
        assert!(
            e.contains("keeps 1 of 3") && e.contains("at least 2"),
            "{e}"
        );
        // ddof 0 with a single kept run is allowed: variance 0.
        let g = group_stats(&runs, 1, 0).unwrap();
        assert_eq!(
            (g.kept_indices.clone(), g.final_err_var_deg2),
            (vec![1], 0.0)
        );
        let e = group_stats(&[], 0, 1).unwrap_err().to_string();
        assert!(e.contains("has 0 run(s)"), "{e}");
    }
}
