//! Tables for papers and for checking: the paper's Table 4 (orientation drift with and
//! without the dynamic correction) as markdown, CSV, LaTeX (booktabs) and JSON, a
//! measured-versus-truth comparison of two Table 4s, and Table 2 (expected versus
//! obtained trajectory angle). The [`Table4`] model is independent of how the numbers
//! were obtained (the paper's printed values, measured runs, ground truth); the JSON
//! writer takes the full [`GroupReport`]s, per-run figures included. All writers return
//! the text; write it with [`crate::io::write_atomic`].
//!
//! Markdown and LaTeX print 2 decimals, as the paper; CSV and JSON print every value in
//! full (shortest representation that reads back exactly), so they round-trip unchanged.

use crate::model::kinematics::{forward, DriveSpeeds, TABLE2};
use crate::model::manifest::{fmt_angle_deg, Group};
use crate::stats::intervals::{welch, Trimmed, CONFIDENCE};
use crate::stats::{GroupStats, RunStats};
use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Groups whose trajectory angles differ by at most this much share a Table 4 row.
pub const ANGLE_MERGE_DEG: f64 = 0.01;

/// One group's figures in Table 4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Table4Cell {
    /// Average orientation error: mean drift rate of the kept runs (deg/m).
    pub drift_mean_deg_per_m: f64,
    /// Standard deviation of the drift rate over the kept runs (deg/m); None where it
    /// is not known (the paper does not print it).
    pub drift_std_deg_per_m: Option<f64>,
    /// Variance of the final orientation error over the kept runs (deg^2).
    pub final_err_var_deg2: f64,
    /// Standard deviation of the final orientation error over the kept runs (deg).
    pub final_err_std_deg: f64,
    /// Runs in the group.
    pub runs: usize,
    /// Runs kept after trimming.
    pub kept: usize,
    /// 95 % Student t interval of the mean drift rate (deg/m); None where unknown or
    /// with fewer than 2 kept runs.
    pub drift_mean_ci95_deg_per_m: Option<[f64; 2]>,
    /// 95 % bootstrap percentile interval of the mean drift rate (deg/m).
    pub drift_mean_boot_ci95_deg_per_m: Option<[f64; 2]>,
    /// 95 % chi-square interval of the final orientation error's variance (deg^2).
    pub final_err_var_ci95_deg2: Option<[f64; 2]>,
}

impl Table4Cell {
    /// The Table 4 figures of a group's statistics.
    pub fn from_stats(g: &GroupStats) -> Self {
        Table4Cell {
            drift_mean_deg_per_m: g.drift_mean_deg_per_m,
            drift_std_deg_per_m: Some(g.drift_std_deg_per_m),
            final_err_var_deg2: g.final_err_var_deg2,
            final_err_std_deg: g.final_err_std_deg,
            runs: g.runs,
            kept: g.kept,
            drift_mean_ci95_deg_per_m: g.drift_mean_ci95_deg_per_m,
            drift_mean_boot_ci95_deg_per_m: g.drift_mean_boot_ci95_deg_per_m,
            final_err_var_ci95_deg2: g.final_err_var_ci95_deg2,
        }
    }

    /// A cell of printed figures only (no intervals).
    fn printed(d: f64, v: f64, s: f64, runs: usize, kept: usize) -> Self {
        Table4Cell {
            drift_mean_deg_per_m: d,
            drift_std_deg_per_m: None,
            final_err_var_deg2: v,
            final_err_std_deg: s,
            runs,
            kept,
            drift_mean_ci95_deg_per_m: None,
            drift_mean_boot_ci95_deg_per_m: None,
            final_err_var_ci95_deg2: None,
        }
    }
}

/// The effect of the dynamic correction at one trajectory angle: the difference of mean
/// drift rate without minus with correction, and Welch's t-test of it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CorrectionEffect {
    /// Trajectory angle of the row (deg).
    pub trajectory_angle_deg: f64,
    /// Mean drift rate without minus with correction (deg/m).
    pub drift_diff_deg_per_m: f64,
    /// 95 % Welch–Satterthwaite interval of that difference (deg/m); None where the
    /// drift rates' spreads are unknown (printed tables) or a group keeps < 2 runs.
    pub drift_diff_ci95_deg_per_m: Option<[f64; 2]>,
    /// Two-sided p-value of Welch's t-test of equal mean drift rates.
    pub p_value: Option<f64>,
    /// Welch–Satterthwaite degrees of freedom.
    pub welch_df: Option<f64>,
}

/// One row of Table 4: a trajectory angle, without and with correction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Table4Row {
    /// Trajectory angle of the row (deg, body frame).
    pub trajectory_angle_deg: f64,
    /// The group without the dynamic correction, if any.
    pub no_correction: Option<Table4Cell>,
    /// The group with the dynamic correction, if any.
    pub with_correction: Option<Table4Cell>,
    /// Without minus with correction, when the row has both groups.
    pub correction_effect: Option<CorrectionEffect>,
}

impl Table4Row {
    /// Improvement factor |drift without correction| / |drift with correction|; None when
    /// a cell is missing or the drift with correction is 0.
    pub fn improvement_factor(&self) -> Option<f64> {
        let (nc, wc) = (self.no_correction?, self.with_correction?);
        let f = nc.drift_mean_deg_per_m.abs() / wc.drift_mean_deg_per_m.abs();
        f.is_finite().then_some(f)
    }

    /// The row's numbers in table order, each formatted by `style` or `style.missing`
    /// where there is no value: trajectory angle, drift (no corr., with corr.) with the
    /// half-width of its t interval, variance (both) with its chi-square interval,
    /// standard deviation (both), improvement factor.
    fn value_cells(&self, style: &CellStyle) -> [String; 8] {
        let (nc, wc) = (self.no_correction, self.with_correction);
        let f = |c: Option<Table4Cell>, g: fn(&Table4Cell) -> f64| {
            c.map(|c| (style.num)(g(&c)))
                .unwrap_or_else(|| style.missing.into())
        };
        let drift = |c: Option<Table4Cell>| match c {
            None => style.missing.to_string(),
            Some(c) => style.plus_minus(
                c.drift_mean_deg_per_m,
                c.drift_mean_ci95_deg_per_m,
                c.drift_std_deg_per_m.is_some(),
            ),
        };
        let var = |c: Option<Table4Cell>| match c {
            None => style.missing.to_string(),
            Some(c) => style.bracketed(
                c.final_err_var_deg2,
                c.final_err_var_ci95_deg2,
                c.drift_std_deg_per_m.is_some(),
            ),
        };
        [
            fmt_angle_deg(self.trajectory_angle_deg),
            drift(nc),
            drift(wc),
            var(nc),
            var(wc),
            f(nc, |c| c.final_err_std_deg),
            f(wc, |c| c.final_err_std_deg),
            self.improvement_factor()
                .map(style.num)
                .unwrap_or_else(|| style.missing.into()),
        ]
    }

    /// The correction-effect cells: the difference of mean drift rate (without minus
    /// with) ± the half-width of its Welch interval, and the p-value.
    fn effect_cells(&self, style: &CellStyle) -> [String; 2] {
        match self.correction_effect {
            None => [style.missing.into(), style.missing.into()],
            Some(e) => [
                style.plus_minus(e.drift_diff_deg_per_m, e.drift_diff_ci95_deg_per_m, true),
                e.p_value
                    .map(style.p)
                    .unwrap_or_else(|| NOT_AVAILABLE.into()),
            ],
        }
    }
}

/// How the Markdown and LaTeX tables write their cells.
struct CellStyle {
    /// A number (2 decimals).
    num: fn(f64) -> String,
    /// A p-value.
    p: fn(f64) -> String,
    /// The ± sign between a value and its half-width.
    pm: &'static str,
    /// A cell without a value.
    missing: &'static str,
}

/// An interval that cannot be computed (fewer than 2 kept runs).
const NOT_AVAILABLE: &str = "n/a";

impl CellStyle {
    /// `v ± h` with h the half-width of `ci`; `v ± n/a` when `measured` but without an
    /// interval; `v` alone for printed figures.
    fn plus_minus(&self, v: f64, ci: Option<[f64; 2]>, measured: bool) -> String {
        match ci {
            Some([lo, hi]) => format!(
                "{}{}{}",
                (self.num)(v),
                self.pm,
                (self.num)(0.5 * (hi - lo))
            ),
            None if measured => format!("{}{}{NOT_AVAILABLE}", (self.num)(v), self.pm),
            None => (self.num)(v),
        }
    }

    /// `v [lo, hi]`; `v [n/a]` when `measured` but without an interval; `v` alone for
    /// printed figures.
    fn bracketed(&self, v: f64, ci: Option<[f64; 2]>, measured: bool) -> String {
        match ci {
            Some([lo, hi]) => format!("{} [{}, {}]", (self.num)(v), (self.num)(lo), (self.num)(hi)),
            None if measured => format!("{} [{NOT_AVAILABLE}]", (self.num)(v)),
            None => (self.num)(v),
        }
    }
}

impl Table4 {
    /// Whether the table has measured groups (figures with intervals, or with too few
    /// runs for one), as opposed to printed figures only.
    fn is_measured(&self) -> bool {
        self.rows.iter().any(|r| {
            [r.no_correction, r.with_correction]
                .iter()
                .flatten()
                .any(|c| c.drift_std_deg_per_m.is_some())
        })
    }
}

/// Table 4: rows sorted by trajectory angle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table4 {
    /// The rows, ascending angle.
    pub rows: Vec<Table4Row>,
}

/// One group of a Table 4 being built: its row angle, correction setting, figures and,
/// when known, the summary of its kept runs' drift rates (for Welch's test).
type Entry = (f64, bool, Table4Cell, Option<Trimmed>);

/// Builds Table 4 from entries: sorted by angle, angles within [`ANGLE_MERGE_DEG`] of a
/// row's first (smallest) angle share that row. Two groups for the same row and
/// correction setting are an error. Rows with both groups get their
/// [`CorrectionEffect`]: Welch's test where both drift summaries are known, else the
/// difference alone.
fn build_table4(mut entries: Vec<Entry>) -> Result<Table4> {
    if let Some(e) = entries.iter().find(|e| !e.0.is_finite()) {
        bail!("Table 4: trajectory angle {} is not a finite number", e.0);
    }
    entries.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut rows: Vec<Table4Row> = Vec::new();
    let mut summaries: Vec<[Option<Trimmed>; 2]> = Vec::new();
    for (angle, correction, cell, summary) in entries {
        let row = match rows.last_mut() {
            Some(r) if (angle - r.trajectory_angle_deg).abs() <= ANGLE_MERGE_DEG => r,
            _ => {
                rows.push(Table4Row {
                    trajectory_angle_deg: angle,
                    no_correction: None,
                    with_correction: None,
                    correction_effect: None,
                });
                summaries.push([None, None]);
                rows.last_mut().expect("just pushed")
            }
        };
        let slot = if correction {
            &mut row.with_correction
        } else {
            &mut row.no_correction
        };
        if slot.is_some() {
            bail!(
                "Table 4: two groups at {} deg {} correction; give each angle and setting one group",
                fmt_angle_deg(row.trajectory_angle_deg),
                if correction { "with" } else { "without" }
            );
        }
        *slot = Some(cell);
        summaries.last_mut().expect("one per row")[usize::from(correction)] = summary;
    }
    for (row, [nc, wc]) in rows.iter_mut().zip(summaries) {
        row.correction_effect = correction_effect(row, nc, wc);
    }
    Ok(Table4 { rows })
}

/// The correction effect of a row with both groups (Welch's test when both drift
/// summaries are given).
fn correction_effect(
    row: &Table4Row,
    nc: Option<Trimmed>,
    wc: Option<Trimmed>,
) -> Option<CorrectionEffect> {
    let (n, w) = (row.no_correction?, row.with_correction?);
    let test = nc.zip(wc).and_then(|(a, b)| welch(&a, &b, CONFIDENCE));
    Some(CorrectionEffect {
        trajectory_angle_deg: row.trajectory_angle_deg,
        drift_diff_deg_per_m: n.drift_mean_deg_per_m - w.drift_mean_deg_per_m,
        drift_diff_ci95_deg_per_m: test.map(|t| t.ci),
        p_value: test.map(|t| t.p_value),
        welch_df: test.map(|t| t.df),
    })
}

/// Table 4 from (trajectory angle deg, correction, group statistics) triples.
pub fn table4_from_groups(groups: &[(f64, bool, &GroupStats)]) -> Result<Table4> {
    build_table4(
        groups
            .iter()
            .map(|(a, c, g)| (*a, *c, Table4Cell::from_stats(g), Some(g.drift_trimmed())))
            .collect(),
    )
}

/// Table 4 from full group reports.
pub fn table4_from_reports(groups: &[GroupReport]) -> Result<Table4> {
    build_table4(
        groups
            .iter()
            .map(|g| {
                (
                    g.trajectory_angle_deg,
                    g.correction,
                    g.cell(),
                    g.drift_trimmed(),
                )
            })
            .collect(),
    )
}

/// The paper's Table 4 as printed (10 runs per group, highest and lowest dropped).
pub fn paper_table4() -> Table4 {
    let cell = |d: f64, v: f64, s: f64| (Table4Cell::printed(d, v, s, 10, 8), None);
    let rows = [
        (18.44, cell(2.60, 0.05, 0.22), cell(0.81, 0.22, 0.47)),
        (45.0, cell(1.30, 0.29, 0.54), cell(0.65, 0.19, 0.43)),
        (71.56, cell(3.02, 0.67, 0.82), cell(0.04, 0.25, 0.50)),
        (90.0, cell(3.79, 0.55, 0.74), cell(-0.50, 0.08, 0.28)),
    ];
    let entries = rows
        .into_iter()
        .flat_map(|(a, nc, wc)| [(a, false, nc.0, nc.1), (a, true, wc.0, wc.1)])
        .collect();
    build_table4(entries).expect("the paper's table has one group per angle and setting")
}

/// One run's figures in the JSON report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// The run (its file as given in the manifest).
    pub run: String,
    /// Whether the run was kept after trimming.
    pub kept: bool,
    /// The run's statistics.
    #[serde(flatten)]
    pub stats: RunStats,
    /// Problems reading the run's video (ended early, damaged or dropped frames); empty
    /// for a clean read or a trajectory file.
    pub reading_problems: Vec<String>,
}

/// What the reports need to know about a group besides its statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupInfo {
    /// Display label, e.g. "18.44 deg, no correction".
    pub label: String,
    /// The angle of the group's Table 4 row (deg): commanded, or kinematic.
    pub trajectory_angle_deg: f64,
    /// Expected trajectory angle (deg), from the kinematics when drive speeds are known.
    pub expected_angle_deg: f64,
    /// Expected speed (m/s), when known.
    pub expected_speed_m_s: Option<f64>,
    /// Whether the dynamic correction was on.
    pub correction: bool,
    /// Drive speeds, when given.
    pub drives: Option<DriveSpeeds>,
}

impl GroupInfo {
    /// The information of a manifest group (errors as [`Group::expected_motion`]).
    pub fn from_manifest(g: &Group) -> Result<Self> {
        let e = g
            .expected_motion()
            .map_err(|e| anyhow!("{}: {e}", g.label()))?;
        Ok(GroupInfo {
            label: g.label(),
            trajectory_angle_deg: g.table_angle_deg().unwrap_or(e.trajectory_angle_deg),
            expected_angle_deg: e.trajectory_angle_deg,
            expected_speed_m_s: e.speed_m_s,
            correction: g.correction,
            drives: g.drives,
        })
    }
}

/// Everything reported about one group: the JSON report's group object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupReport {
    /// Display label.
    pub label: String,
    /// The angle of the group's Table 4 row (deg).
    pub trajectory_angle_deg: f64,
    /// Whether the dynamic correction was on.
    pub correction: bool,
    /// Runs in the group.
    pub runs: usize,
    /// Runs kept after trimming.
    pub kept: usize,
    /// Runs dropped at each end (None for printed tables).
    pub trim: Option<usize>,
    /// Delta degrees of freedom of the variances (None for printed tables).
    pub ddof: Option<usize>,
    /// Average orientation error: mean drift rate of the kept runs (deg/m).
    pub drift_mean_deg_per_m: f64,
    /// Standard deviation of the drift rate over the kept runs (deg/m, same ddof as the
    /// variance); None (null) for printed tables without it.
    pub drift_std_deg_per_m: Option<f64>,
    /// Mean least-squares slope of phi against distance of the kept runs (deg/m).
    pub drift_slope_mean_deg_per_m: Option<f64>,
    /// Mean final orientation error of the kept runs (deg).
    pub final_err_mean_deg: Option<f64>,
    /// Variance of the final orientation error over the kept runs (deg^2).
    pub final_err_var_deg2: f64,
    /// Standard deviation of the final orientation error over the kept runs (deg).
    pub final_err_std_deg: f64,
    /// Mean obtained trajectory angle of the kept runs (deg).
    pub obtained_angle_mean_deg: Option<f64>,
    /// Standard deviation of the obtained angle over the kept runs (deg).
    pub obtained_angle_std_deg: Option<f64>,
    /// Expected trajectory angle (deg).
    pub expected_angle_deg: f64,
    /// Mean speed of the kept runs (m/s).
    pub mean_speed_m_s: Option<f64>,
    /// Expected speed (m/s).
    pub expected_speed_m_s: Option<f64>,
    /// Speed of tracks 1 and 3 (mm/s), when given.
    pub v13_mm_s: Option<f64>,
    /// Speed of tracks 2 and 4 (mm/s), when given.
    pub v24_mm_s: Option<f64>,
    /// Winsorized standard deviation of the drift rate over the group's runs (deg/m).
    pub drift_winsor_std_deg_per_m: Option<f64>,
    /// Standard error of the mean drift rate (Tukey–McLaughlin), deg/m.
    pub drift_mean_se_deg_per_m: Option<f64>,
    /// 95 % Student t interval of the mean drift rate (deg/m).
    pub drift_mean_ci95_deg_per_m: Option<[f64; 2]>,
    /// 95 % bootstrap percentile interval of the mean drift rate (deg/m).
    pub drift_mean_boot_ci95_deg_per_m: Option<[f64; 2]>,
    /// 95 % chi-square interval of the final orientation error's variance (deg^2).
    pub final_err_var_ci95_deg2: Option<[f64; 2]>,
    /// Seed of the bootstrap resampling (None for printed tables).
    pub bootstrap_seed: Option<u64>,
    /// Bootstrap resamples (None for printed tables).
    pub bootstrap_resamples: Option<usize>,
    /// Indices into `per_run` of the runs dropped for the lowest drift rates.
    pub dropped_low: Vec<usize>,
    /// Indices into `per_run` of the runs dropped for the highest drift rates.
    pub dropped_high: Vec<usize>,
    /// Per-run figures, in manifest order.
    pub per_run: Vec<RunReport>,
}

impl GroupReport {
    /// The report of a group: its information, its runs (name, statistics) in the order
    /// given to [`crate::stats::group_stats`], and the resulting statistics.
    pub fn new(info: GroupInfo, runs: Vec<(String, RunStats)>, stats: &GroupStats) -> Self {
        let per_run = runs
            .into_iter()
            .enumerate()
            .map(|(i, (run, s))| RunReport {
                run,
                kept: stats.kept_indices.contains(&i),
                stats: s,
                reading_problems: Vec::new(),
            })
            .collect();
        GroupReport {
            label: info.label,
            trajectory_angle_deg: info.trajectory_angle_deg,
            correction: info.correction,
            runs: stats.runs,
            kept: stats.kept,
            trim: Some(stats.trim),
            ddof: Some(stats.ddof),
            drift_mean_deg_per_m: stats.drift_mean_deg_per_m,
            drift_std_deg_per_m: Some(stats.drift_std_deg_per_m),
            drift_slope_mean_deg_per_m: Some(stats.drift_slope_mean_deg_per_m),
            final_err_mean_deg: Some(stats.final_err_mean_deg),
            final_err_var_deg2: stats.final_err_var_deg2,
            final_err_std_deg: stats.final_err_std_deg,
            obtained_angle_mean_deg: Some(stats.obtained_angle_mean_deg),
            obtained_angle_std_deg: Some(stats.obtained_angle_std_deg),
            expected_angle_deg: info.expected_angle_deg,
            mean_speed_m_s: stats.mean_speed_m_s,
            expected_speed_m_s: info.expected_speed_m_s,
            v13_mm_s: info.drives.map(|d| d.v13_mm_s),
            v24_mm_s: info.drives.map(|d| d.v24_mm_s),
            drift_winsor_std_deg_per_m: Some(stats.drift_winsor_std_deg_per_m),
            drift_mean_se_deg_per_m: stats.drift_mean_se_deg_per_m,
            drift_mean_ci95_deg_per_m: stats.drift_mean_ci95_deg_per_m,
            drift_mean_boot_ci95_deg_per_m: stats.drift_mean_boot_ci95_deg_per_m,
            final_err_var_ci95_deg2: stats.final_err_var_ci95_deg2,
            bootstrap_seed: Some(stats.bootstrap_seed),
            bootstrap_resamples: Some(stats.bootstrap_resamples),
            dropped_low: stats.dropped_low.clone(),
            dropped_high: stats.dropped_high.clone(),
            per_run,
        }
    }

    /// Group reports holding only a Table 4's figures (e.g. the paper's printed table,
    /// to write it as JSON): no per-run data, expected angle = the row's angle.
    pub fn from_table4(t: &Table4) -> Vec<GroupReport> {
        let mut out = Vec::new();
        for r in &t.rows {
            for (correction, cell) in [(false, r.no_correction), (true, r.with_correction)] {
                let Some(c) = cell else { continue };
                out.push(GroupReport {
                    label: format!(
                        "{} deg, {} correction",
                        fmt_angle_deg(r.trajectory_angle_deg),
                        if correction { "with" } else { "no" }
                    ),
                    trajectory_angle_deg: r.trajectory_angle_deg,
                    correction,
                    runs: c.runs,
                    kept: c.kept,
                    trim: None,
                    ddof: None,
                    drift_mean_deg_per_m: c.drift_mean_deg_per_m,
                    drift_std_deg_per_m: c.drift_std_deg_per_m,
                    drift_slope_mean_deg_per_m: None,
                    final_err_mean_deg: None,
                    final_err_var_deg2: c.final_err_var_deg2,
                    final_err_std_deg: c.final_err_std_deg,
                    obtained_angle_mean_deg: None,
                    obtained_angle_std_deg: None,
                    expected_angle_deg: r.trajectory_angle_deg,
                    mean_speed_m_s: None,
                    expected_speed_m_s: None,
                    v13_mm_s: None,
                    v24_mm_s: None,
                    drift_winsor_std_deg_per_m: None,
                    drift_mean_se_deg_per_m: None,
                    drift_mean_ci95_deg_per_m: c.drift_mean_ci95_deg_per_m,
                    drift_mean_boot_ci95_deg_per_m: c.drift_mean_boot_ci95_deg_per_m,
                    final_err_var_ci95_deg2: c.final_err_var_ci95_deg2,
                    bootstrap_seed: None,
                    bootstrap_resamples: None,
                    dropped_low: Vec::new(),
                    dropped_high: Vec::new(),
                    per_run: Vec::new(),
                });
            }
        }
        out
    }

    /// The group's Table 4 figures.
    pub fn cell(&self) -> Table4Cell {
        Table4Cell {
            drift_mean_deg_per_m: self.drift_mean_deg_per_m,
            drift_std_deg_per_m: self.drift_std_deg_per_m,
            final_err_var_deg2: self.final_err_var_deg2,
            final_err_std_deg: self.final_err_std_deg,
            runs: self.runs,
            kept: self.kept,
            drift_mean_ci95_deg_per_m: self.drift_mean_ci95_deg_per_m,
            drift_mean_boot_ci95_deg_per_m: self.drift_mean_boot_ci95_deg_per_m,
            final_err_var_ci95_deg2: self.final_err_var_ci95_deg2,
        }
    }

    /// The trimmed sample of the group's drift rates, when its winsorized spread is
    /// known (measured groups).
    pub fn drift_trimmed(&self) -> Option<Trimmed> {
        let sw = self.drift_winsor_std_deg_per_m?;
        Some(Trimmed {
            n: self.runs,
            kept: self.kept,
            mean: self.drift_mean_deg_per_m,
            winsor_var: sw * sw,
        })
    }
}

/// 2 decimals, as the paper prints; never "-0.00".
fn fmt2(v: f64) -> String {
    let s = format!("{v:.2}");
    if s == "-0.00" {
        "0.00".into()
    } else {
        s
    }
}

/// `n` decimals with an explicit sign (for differences).
fn fmt_signed(v: f64, n: usize) -> String {
    let s = format!("{v:+.n$}");
    if s.trim_start_matches(['+', '-'])
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.replacen('-', "+", 1)
    } else {
        s
    }
}

const DASH: &str = "—";

/// A p-value with 3 decimals, "<0.001" below that.
fn fmt_p(p: f64) -> String {
    if p < 0.001 {
        "<0.001".into()
    } else {
        format!("{p:.3}")
    }
}

/// The footnote of a measured Table 4: what the intervals are.
const INTERVALS_NOTE: &str = "±: half-width of the 95 % confidence interval of δ, the trimmed mean of the n runs: \
Student t with h − 1 degrees of freedom over the h kept runs, standard error s_w √n / h from the winsorized standard deviation s_w \
(Tukey–McLaughlin; a plain t interval over the kept runs alone would be too narrow). \
[a, b] after σ²: 95 % chi-square confidence interval of the variance over the kept runs \
((h − 1) s² / χ²(0.975, h − 1), (h − 1) s² / χ²(0.025, h − 1)). Δδ: δ without minus with correction \
± the half-width of its 95 % Welch–Satterthwaite interval; p: two-sided p-value of Welch's t-test of equal δ (Yuen's form for trimmed means). \
n/a: not available (fewer than 2 kept runs, or not in the file read). Bootstrap intervals of δ are in table4.json and table4.csv.";

/// Markdown Table 4 in the paper's layout: one row per trajectory angle, each quantity
/// without and with correction side by side, then the improvement factor and the run
/// counts; 2 decimals; a legend below. A measured table (not printed figures) shows δ as
/// `mean ± half-width` of its t interval and σ² with its chi-square interval, adds the
/// columns Δδ (no − with, ± Welch half-width) and p (Welch), and a footnote saying so.
pub fn table4_markdown(t: &Table4) -> String {
    let measured = t.is_measured();
    let style = CellStyle {
        num: fmt2,
        p: fmt_p,
        pm: " ± ",
        missing: DASH,
    };
    let mut s = String::new();
    s.push_str("| Trajectory angle [°] | δ [°/m] no correction | δ [°/m] with correction | σ² [°²] no correction | σ² [°²] with correction | σ [°] no correction | σ [°] with correction | Improvement factor | Runs kept/total no correction | Runs kept/total with correction |");
    s.push_str(if measured {
        " Δδ [°/m] no − with correction | p (Welch) |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    } else {
        "\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    });
    let runs = |c: Option<Table4Cell>| {
        c.map(|c| format!("{}/{}", c.kept, c.runs))
            .unwrap_or_else(|| DASH.into())
    };
    for r in &t.rows {
        let mut cells = r.value_cells(&style).to_vec();
        cells.extend([runs(r.no_correction), runs(r.with_correction)]);
        if measured {
            cells.extend(r.effect_cells(&style));
        }
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    s.push_str(
        "\nδ: average orientation error, the mean drift rate (final orientation error / path length) of the kept runs. \
σ², σ: variance and standard deviation of the final orientation error over the kept runs. \
Improvement factor: |δ no correction| / |δ with correction|.\n",
    );
    if measured {
        let _ = writeln!(s, "\n{INTERVALS_NOTE}");
    }
    s
}

const CSV_COLS: [&str; 6] = [
    "drift_mean_deg_per_m",
    "drift_std_deg_per_m",
    "final_err_var_deg2",
    "final_err_std_deg",
    "runs",
    "kept",
];

/// The interval columns of each side (after `improvement_factor`), as (low, high) pairs.
const CSV_CI_COLS: [[&str; 2]; 3] = [
    [
        "drift_mean_ci95_low_deg_per_m",
        "drift_mean_ci95_high_deg_per_m",
    ],
    [
        "drift_mean_boot_ci95_low_deg_per_m",
        "drift_mean_boot_ci95_high_deg_per_m",
    ],
    [
        "final_err_var_ci95_low_deg2",
        "final_err_var_ci95_high_deg2",
    ],
];

/// The correction-effect columns of a row, last.
const CSV_EFFECT_COLS: [&str; 5] = [
    "drift_diff_deg_per_m",
    "drift_diff_ci95_low_deg_per_m",
    "drift_diff_ci95_high_deg_per_m",
    "p_value",
    "welch_df",
];

/// A value in full precision, or an empty field.
fn csv_opt(v: Option<f64>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// The fields of one CSV row of Table 4 (see [`table4_csv`]).
fn csv_row(r: &Table4Row) -> Vec<String> {
    let mut f = vec![r.trajectory_angle_deg.to_string()];
    for c in [r.no_correction, r.with_correction] {
        match c {
            Some(c) => f.extend([
                c.drift_mean_deg_per_m.to_string(),
                csv_opt(c.drift_std_deg_per_m),
                c.final_err_var_deg2.to_string(),
                c.final_err_std_deg.to_string(),
                c.runs.to_string(),
                c.kept.to_string(),
            ]),
            None => f.extend(vec![String::new(); CSV_COLS.len()]),
        }
    }
    f.push(csv_opt(r.improvement_factor()));
    for c in [r.no_correction, r.with_correction] {
        let cis = c.map(|c| {
            [
                c.drift_mean_ci95_deg_per_m,
                c.drift_mean_boot_ci95_deg_per_m,
                c.final_err_var_ci95_deg2,
            ]
        });
        for ci in cis.unwrap_or([None; 3]) {
            f.extend([csv_opt(ci.map(|c| c[0])), csv_opt(ci.map(|c| c[1]))]);
        }
    }
    let e = r.correction_effect;
    let ci = e.and_then(|e| e.drift_diff_ci95_deg_per_m);
    f.extend([
        csv_opt(e.map(|e| e.drift_diff_deg_per_m)),
        csv_opt(ci.map(|c| c[0])),
        csv_opt(ci.map(|c| c[1])),
        csv_opt(e.and_then(|e| e.p_value)),
        csv_opt(e.and_then(|e| e.welch_df)),
    ]);
    f
}

/// CSV Table 4, one row per trajectory angle: `trajectory_angle_deg`, then
/// `no_correction_<field>` and `with_correction_<field>` for drift_mean_deg_per_m,
/// drift_std_deg_per_m, final_err_var_deg2, final_err_std_deg, runs, kept, then
/// `improvement_factor`; then each side's interval bounds
/// (`<side>_drift_mean_ci95_low_deg_per_m`, `..._high_...`, the bootstrap's
/// `<side>_drift_mean_boot_ci95_{low,high}_deg_per_m`, `<side>_final_err_var_ci95_{low,high}_deg2`)
/// and the correction effect (`drift_diff_deg_per_m`, `drift_diff_ci95_{low,high}_deg_per_m`,
/// `p_value`, `welch_df`). Values in full precision; a missing group, factor, drift
/// standard deviation or interval (printed tables, fewer than 2 kept runs) is an empty
/// field.
pub fn table4_csv(t: &Table4) -> String {
    let mut head = vec!["trajectory_angle_deg".to_string()];
    for side in ["no_correction", "with_correction"] {
        head.extend(CSV_COLS.iter().map(|c| format!("{side}_{c}")));
    }
    head.push("improvement_factor".into());
    for side in ["no_correction", "with_correction"] {
        head.extend(CSV_CI_COLS.iter().flatten().map(|c| format!("{side}_{c}")));
    }
    head.extend(CSV_EFFECT_COLS.iter().map(|c| c.to_string()));
    let mut w = csv::Writer::from_writer(Vec::new());
    // Writing to memory cannot fail; an error here would be a bug in the csv crate.
    w.write_record(&head).expect("CSV to memory");
    for r in &t.rows {
        w.write_record(csv_row(r)).expect("CSV to memory");
    }
    String::from_utf8(w.into_inner().expect("CSV to memory")).expect("CSV of ASCII numbers")
}

/// One record of a Table 4 CSV being read, for error messages naming file, line and
/// column.
struct CsvRecord<'a> {
    name: &'a str,
    header: &'a csv::StringRecord,
    rec: csv::StringRecord,
    line: u64,
}

impl CsvRecord<'_> {
    fn get(&self, i: usize) -> &str {
        self.rec.get(i).unwrap_or("")
    }

    fn num(&self, i: usize) -> Result<f64> {
        let s = self.get(i);
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                anyhow!(
                    "{}: line {}: field `{}`: `{s}` is not a number",
                    self.name,
                    self.line,
                    &self.header[i]
                )
            })
    }

    fn count(&self, i: usize) -> Result<usize> {
        let s = self.get(i);
        s.parse::<usize>().map_err(|_| {
            anyhow!(
                "{}: line {}: field `{}`: `{s}` is not a count",
                self.name,
                self.line,
                &self.header[i]
            )
        })
    }

    /// A number of an optional column: None when the column is absent or the field empty.
    fn opt(&self, i: Option<usize>) -> Result<Option<f64>> {
        match i {
            Some(i) if !self.get(i).is_empty() => Ok(Some(self.num(i)?)),
            _ => Ok(None),
        }
    }

    /// An interval from optional (low, high) columns: both given, or neither.
    fn pair(&self, cols: [Option<usize>; 2]) -> Result<Option<[f64; 2]>> {
        match (self.opt(cols[0])?, self.opt(cols[1])?) {
            (Some(lo), Some(hi)) => Ok(Some([lo, hi])),
            (None, None) => Ok(None),
            _ => {
                let i = cols.into_iter().flatten().next().expect("one is given");
                bail!(
                    "{}: line {}: field `{}`: an interval needs both its low and high bound",
                    self.name,
                    self.line,
                    &self.header[i]
                )
            }
        }
    }
}

/// Column indices of one side of a Table 4 CSV: the CSV_COLS (the drift std optional)
/// and the interval pairs (optional).
struct SideCols {
    base: [Option<usize>; 6],
    ci: [[Option<usize>; 2]; 3],
}

/// Reads a Table 4 CSV written by [`table4_csv`]; `name` is used in error messages
/// (which name the line and the column). The improvement factor and the drift
/// difference are recomputed. The `*_drift_std_deg_per_m` columns, the interval columns
/// and the correction-effect columns may be missing (CSVs written before they existed)
/// or empty: those figures are then unknown (None).
pub fn parse_table4_csv(text: &str, name: &str) -> Result<Table4> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = rdr
        .headers()
        .map_err(|e| anyhow!("{name}: cannot read the header: {e}"))?
        .clone();
    let find = |c: &str| header.iter().position(|h| h == c);
    let col = |c: &str| -> Result<usize> {
        find(c).ok_or_else(|| anyhow!("{name}: missing column `{c}`"))
    };
    let angle_i = col("trajectory_angle_deg")?;
    let mut sides = Vec::new();
    for side in ["no_correction", "with_correction"] {
        let mut base = [None; 6];
        for (k, (slot, c)) in base.iter_mut().zip(CSV_COLS).enumerate() {
            let c = format!("{side}_{c}");
            *slot = if k == 1 { find(&c) } else { Some(col(&c)?) };
        }
        let ci = CSV_CI_COLS.map(|p| p.map(|c| find(&format!("{side}_{c}"))));
        sides.push(SideCols { base, ci });
    }
    let effect_cols = CSV_EFFECT_COLS.map(find);
    let mut entries = Vec::new();
    let mut effects = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| anyhow!("{name}: {e}"))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let r = CsvRecord {
            name,
            header: &header,
            rec,
            line,
        };
        let angle = r.num(angle_i)?;
        for (correction, side) in [(false, &sides[0]), (true, &sides[1])] {
            if side.base.iter().flatten().all(|&i| r.get(i).is_empty()) {
                continue;
            }
            // Required columns were found above; only the drift std may be None.
            let req = |k: usize| side.base[k].expect("required column");
            let cell = Table4Cell {
                drift_mean_deg_per_m: r.num(req(0))?,
                drift_std_deg_per_m: r.opt(side.base[1])?,
                final_err_var_deg2: r.num(req(2))?,
                final_err_std_deg: r.num(req(3))?,
                runs: r.count(req(4))?,
                kept: r.count(req(5))?,
                drift_mean_ci95_deg_per_m: r.pair(side.ci[0])?,
                drift_mean_boot_ci95_deg_per_m: r.pair(side.ci[1])?,
                final_err_var_ci95_deg2: r.pair(side.ci[2])?,
            };
            entries.push((angle, correction, cell, None));
        }
        effects.push((
            angle,
            r.pair([effect_cols[1], effect_cols[2]])?,
            r.opt(effect_cols[3])?,
            r.opt(effect_cols[4])?,
        ));
    }
    let mut t = build_table4(entries).with_context(|| name.to_string())?;
    for (angle, ci, p, df) in effects {
        set_effect_test(&mut t, angle, ci, p, df);
    }
    Ok(t)
}

/// Sets the Welch interval, p-value and degrees of freedom of the row at `angle` (read
/// from a file) where the row has a correction effect.
fn set_effect_test(
    t: &mut Table4,
    angle: f64,
    ci: Option<[f64; 2]>,
    p: Option<f64>,
    df: Option<f64>,
) {
    let row = t
        .rows
        .iter_mut()
        .find(|r| (r.trajectory_angle_deg - angle).abs() <= ANGLE_MERGE_DEG);
    if let Some(e) = row.and_then(|r| r.correction_effect.as_mut()) {
        e.drift_diff_ci95_deg_per_m = ci;
        e.p_value = p;
        e.welch_df = df;
    }
}

/// A LaTeX number: 2 decimals, negatives in math mode for a proper minus sign.
fn tex2(v: f64) -> String {
    let s = fmt2(v);
    if s.starts_with('-') {
        format!("${s}$")
    } else {
        s
    }
}

/// A LaTeX p-value: 3 decimals, `$<0.001$` below that.
fn tex_p(p: f64) -> String {
    if p < 0.001 {
        "$<0.001$".into()
    } else {
        format!("{p:.3}")
    }
}

/// LaTeX Table 4 (booktabs: \toprule, \midrule, \bottomrule; \multicolumn headers for
/// the no / with correction pairs), 2 decimals, as a `table` float with the paper's
/// caption. A measured table shows the intervals as [`table4_markdown`] does (δ ± t
/// half-width, σ² [chi-square interval], Δδ and p columns) with the footnote below the
/// tabular.
pub fn table4_latex(t: &Table4) -> String {
    let measured = t.is_measured();
    let style = CellStyle {
        num: tex2,
        p: tex_p,
        pm: " $\\pm$ ",
        missing: "--",
    };
    let (cols, extra_head, extra_unit) = if measured {
        (
            "rrrrrrrrrr",
            " & $\\Delta\\delta$ [$^\\circ$/m] & $p$",
            " & no $-$ with & (Welch)",
        )
    } else {
        ("rrrrrrrr", "", "")
    };
    let mut s = String::new();
    s.push_str("% Requires \\usepackage{booktabs}\n");
    s.push_str("\\begin{table}[htbp]\n\\centering\n");
    s.push_str("\\caption{Average angular orientation errors with respect to distance traveled, without and with the dynamic direction correction. The highest and lowest scores were discarded.}\n");
    s.push_str("\\label{tab:orientation-drift}\n");
    let _ = writeln!(s, "\\begin{{tabular}}{{{cols}}}\n\\toprule");
    let _ = writeln!(s, "Trajectory & \\multicolumn{{2}}{{c}}{{Average orientation}} & \\multicolumn{{2}}{{c}}{{Final orientation error}} & \\multicolumn{{2}}{{c}}{{Std.\\ deviation of final}} & Improvement{extra_head} \\\\");
    let _ = writeln!(s, "angle & \\multicolumn{{2}}{{c}}{{error $\\delta$ [$^\\circ$/m]}} & \\multicolumn{{2}}{{c}}{{variance $\\sigma^2$ [$^\\circ{{}}^2$]}} & \\multicolumn{{2}}{{c}}{{orientation error $\\sigma$ [$^\\circ$]}} & factor{extra_unit} \\\\");
    s.push_str("\\cmidrule(lr){2-3} \\cmidrule(lr){4-5} \\cmidrule(lr){6-7}\n");
    let extra = if measured { " & &" } else { "" };
    let _ = writeln!(s, "$\\alpha$ [$^\\circ$] & no corr. & with corr. & no corr. & with corr. & no corr. & with corr. &{extra} \\\\\n\\midrule");
    for r in &t.rows {
        let mut cells = r.value_cells(&style).to_vec();
        if measured {
            cells.extend(r.effect_cells(&style));
        }
        let _ = writeln!(s, "{} \\\\", cells.join(" & "));
    }
    s.push_str("\\bottomrule\n\\end{tabular}\n");
    if measured {
        s.push_str("\\par\\smallskip\\footnotesize $\\pm$: half-width of the 95\\,\\% confidence interval of the trimmed mean $\\delta$, $t_{0.975,h-1}\\,s_w\\sqrt{n}/h$ ($h$ of $n$ runs kept, $s_w$ the winsorized standard deviation; Tukey--McLaughlin). $[a, b]$ after $\\sigma^2$: 95\\,\\% $\\chi^2$ confidence interval of the variance. $\\Delta\\delta$: mean drift rate without minus with correction, $\\pm$ the half-width of its 95\\,\\% Welch--Satterthwaite interval; $p$: two-sided $p$-value of Welch's $t$-test (Yuen's form for trimmed means). n/a: not available (fewer than 2 kept runs, or not in the file read).\n");
    }
    s.push_str("\\end{table}\n");
    s
}

#[derive(Serialize)]
struct JsonOut<'a> {
    groups: &'a [GroupReport],
    corrections: Vec<CorrectionEffect>,
}

/// JSON report: `{"groups": [...], "corrections": [...]}` with one object per group (see
/// [`GroupReport`]: `trajectory_angle_deg`, `correction`, `runs`, `kept`,
/// `drift_mean_deg_per_m`, `drift_std_deg_per_m`, `final_err_var_deg2`,
/// `final_err_std_deg`, the intervals `drift_mean_ci95_deg_per_m`,
/// `drift_mean_boot_ci95_deg_per_m`, `final_err_var_ci95_deg2` ([low, high] or null),
/// `bootstrap_seed`, `obtained_angle_mean_deg`, `expected_angle_deg`, ..., and `per_run`,
/// the per-run figures) and one per trajectory angle with both correction settings (see
/// [`CorrectionEffect`]: `trajectory_angle_deg`, `drift_diff_deg_per_m`,
/// `drift_diff_ci95_deg_per_m`, `p_value`, `welch_df`). Pretty-printed. Errors as
/// [`table4_from_reports`].
pub fn groups_json(groups: &[GroupReport]) -> Result<String> {
    let corrections = table4_from_reports(groups)?
        .rows
        .iter()
        .filter_map(|r| r.correction_effect)
        .collect();
    let mut s = serde_json::to_string_pretty(&JsonOut {
        groups,
        corrections,
    })
    .context("cannot format the JSON report")?;
    s.push('\n');
    Ok(s)
}

#[derive(Deserialize)]
struct JsonGroup {
    trajectory_angle_deg: f64,
    correction: bool,
    runs: usize,
    kept: usize,
    drift_mean_deg_per_m: f64,
    #[serde(default)]
    drift_std_deg_per_m: Option<f64>,
    final_err_var_deg2: f64,
    final_err_std_deg: f64,
    #[serde(default)]
    drift_mean_ci95_deg_per_m: Option<[f64; 2]>,
    #[serde(default)]
    drift_mean_boot_ci95_deg_per_m: Option<[f64; 2]>,
    #[serde(default)]
    final_err_var_ci95_deg2: Option<[f64; 2]>,
}

#[derive(Deserialize)]
struct JsonIn {
    groups: Vec<JsonGroup>,
    #[serde(default)]
    corrections: Vec<CorrectionEffect>,
}

/// Reads the Table 4 figures back from a JSON report written by [`groups_json`]; `name`
/// is used in error messages. Reports written before the intervals existed read with
/// them unknown (None); the drift difference is recomputed, its interval, p-value and
/// degrees of freedom are taken from `corrections`.
pub fn parse_table4_json(text: &str, name: &str) -> Result<Table4> {
    let j: JsonIn = serde_json::from_str(text).map_err(|e| anyhow!("{name}: {e}"))?;
    let mut t = build_table4(
        j.groups
            .iter()
            .map(|g| {
                (
                    g.trajectory_angle_deg,
                    g.correction,
                    Table4Cell {
                        drift_mean_deg_per_m: g.drift_mean_deg_per_m,
                        drift_std_deg_per_m: g.drift_std_deg_per_m,
                        final_err_var_deg2: g.final_err_var_deg2,
                        final_err_std_deg: g.final_err_std_deg,
                        runs: g.runs,
                        kept: g.kept,
                        drift_mean_ci95_deg_per_m: g.drift_mean_ci95_deg_per_m,
                        drift_mean_boot_ci95_deg_per_m: g.drift_mean_boot_ci95_deg_per_m,
                        final_err_var_ci95_deg2: g.final_err_var_ci95_deg2,
                    },
                    None,
                )
            })
            .collect(),
    )
    .with_context(|| name.to_string())?;
    for c in j.corrections {
        set_effect_test(
            &mut t,
            c.trajectory_angle_deg,
            c.drift_diff_ci95_deg_per_m,
            c.p_value,
            c.welch_df,
        );
    }
    Ok(t)
}

/// Markdown comparison of a measured Table 4 with a ground-truth one (the simulated
/// stand): rows matched by angle (within [`ANGLE_MERGE_DEG`]), each value as
/// "measured / truth / difference" with 3 decimals, then the largest absolute
/// differences per quantity.
pub fn table4_comparison_markdown(measured: &Table4, truth: &Table4) -> String {
    let mut s = String::new();
    s.push_str("Each cell: measured / truth / difference (measured - truth).\n\n");
    s.push_str("| Trajectory angle [°] | δ [°/m] no correction | δ [°/m] with correction | σ² [°²] no correction | σ² [°²] with correction | σ [°] no correction | σ [°] with correction |\n");
    s.push_str("|---:|---:|---:|---:|---:|---:|---:|\n");
    let mut angles: Vec<f64> = measured
        .rows
        .iter()
        .map(|r| r.trajectory_angle_deg)
        .collect();
    for r in &truth.rows {
        if !angles
            .iter()
            .any(|a| (a - r.trajectory_angle_deg).abs() <= ANGLE_MERGE_DEG)
        {
            angles.push(r.trajectory_angle_deg);
        }
    }
    angles.sort_by(f64::total_cmp);
    let find = |t: &Table4, a: f64| {
        t.rows
            .iter()
            .find(|r| (r.trajectory_angle_deg - a).abs() <= ANGLE_MERGE_DEG)
            .copied()
    };
    let mut max_diff = [None::<f64>; 3];
    let getters: [fn(&Table4Cell) -> f64; 3] = [
        |c| c.drift_mean_deg_per_m,
        |c| c.final_err_var_deg2,
        |c| c.final_err_std_deg,
    ];
    for a in angles {
        let (m, t) = (find(measured, a), find(truth, a));
        let mut cells = vec![fmt_angle_deg(a)];
        for (q, get) in getters.iter().enumerate() {
            for correction in [false, true] {
                let pick = |r: Option<Table4Row>| {
                    r.and_then(|r| {
                        if correction {
                            r.with_correction
                        } else {
                            r.no_correction
                        }
                    })
                    .map(|c| get(&c))
                };
                let (mv, tv) = (pick(m), pick(t));
                let show =
                    |v: Option<f64>| v.map(|v| format!("{v:.3}")).unwrap_or_else(|| DASH.into());
                let diff = match (mv, tv) {
                    (Some(x), Some(y)) => {
                        let d = x - y;
                        max_diff[q] = Some(max_diff[q].map_or(d.abs(), |m: f64| m.max(d.abs())));
                        fmt_signed(d, 3)
                    }
                    _ => DASH.into(),
                };
                cells.push(format!("{} / {} / {}", show(mv), show(tv), diff));
            }
        }
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    let show = |v: Option<f64>| v.map(|v| format!("{v:.3}")).unwrap_or_else(|| DASH.into());
    let _ = writeln!(
        s,
        "\nLargest |difference|: δ {} °/m, σ² {} °², σ {} °.",
        show(max_diff[0]),
        show(max_diff[1]),
        show(max_diff[2])
    );
    s
}

/// Markdown Table 2 check: per group, the drive speeds, the expected trajectory angle
/// (from the kinematics when drive speeds are known) beside the obtained angle of the
/// kept runs (mean ± standard deviation), their difference, and the speeds.
pub fn table2_markdown(groups: &[GroupReport]) -> String {
    let mut s = String::new();
    s.push_str("| Group | v1 = v3 [mm/s] | v2 = v4 [mm/s] | Expected angle [°] | Obtained angle [°] (mean ± std) | Difference [°] | Expected speed [mm/s] | Mean speed [mm/s] | Runs kept/total |\n");
    s.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map(f).unwrap_or_else(|| DASH.into());
    for g in groups {
        let obtained = match (g.obtained_angle_mean_deg, g.obtained_angle_std_deg) {
            (Some(m), Some(sd)) => format!("{} ± {}", fmt2(m), fmt2(sd)),
            (Some(m), None) => fmt2(m),
            _ => DASH.into(),
        };
        let diff = g
            .obtained_angle_mean_deg
            .map(|m| crate::model::trajectory::wrap_deg(m - g.expected_angle_deg));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {}/{} |",
            g.label,
            opt(g.v13_mm_s, &|v| format!("{v}")),
            opt(g.v24_mm_s, &|v| format!("{v}")),
            fmt2(g.expected_angle_deg),
            obtained,
            opt(diff, &|d| fmt_signed(d, 2)),
            opt(g.expected_speed_m_s, &|v| format!("{:.1}", v * 1000.0)),
            opt(g.mean_speed_m_s, &|v| format!("{:.1}", v * 1000.0)),
            g.kept,
            g.runs,
        );
    }
    s
}

/// Markdown per-run table (`omnitrack stats --per-run`): per group and run, whether it
/// was kept, the drift rate ± its standard error (from the heading noise of the start and
/// end segments and the path length's error; "n/a" for a one-frame segment), the final
/// orientation error, the path length and the number of samples; 3 decimals.
pub fn per_run_markdown(groups: &[GroupReport]) -> String {
    let mut s = String::new();
    s.push_str("| Group | Run | Kept | Drift [°/m] ± SE | Final orientation error [°] | Path length [m] | Samples | Reading problems |\n");
    s.push_str("|---|---|:-:|---:|---:|---:|---:|---|\n");
    for g in groups {
        for r in &g.per_run {
            let st = &r.stats;
            let se = st
                .drift_se_deg_per_m
                .map(|v| format!("{v:.3}"))
                .unwrap_or_else(|| NOT_AVAILABLE.into());
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.3} ± {se} | {:.3} | {:.3} | {} | {} |",
                g.label,
                r.run,
                if r.kept { "yes" } else { "no" },
                st.drift_deg_per_m,
                st.delta_final_deg,
                st.path_length_m,
                st.samples,
                if r.reading_problems.is_empty() {
                    "none".to_string()
                } else {
                    r.reading_problems.join("; ")
                },
            );
        }
    }
    s.push_str("\nSE: standard error of the run's drift rate from the measurement noise: the scatter of phi over the start and end segments (per segment sqrt(pi/2) s / sqrt(n_eff), n_eff the lag-1 autocorrelation-corrected count) and the path length's error; not the run-to-run spread.\n");
    s
}

/// Text for `omnitrack kinematics --table2`: the paper's Table 2 (drive speeds, expected
/// angle as printed, the simulation's obtained angle) beside the exact angle and speed
/// computed by [`crate::model::kinematics::forward`].
pub fn kinematics_table2_text() -> String {
    let mut s = String::new();
    s.push_str(
        "Table 2 of the paper: expected trajectory angle for v1 = v3, v2 = v4 (mm/s), body frame\n",
    );
    s.push_str("(0 = sideways, 90 = along the main axis; a negative track speed drives the body towards +y,\n");
    s.push_str("so the angles are positive as printed; see the kinematics module).\n\n");
    let _ = writeln!(
        s,
        "{:<3} {:>6} {:>6} {:>15} {:>12} {:>11} {:>14} {:>13} {:>15}",
        "id",
        "v1=v3",
        "v2=v4",
        "paper expected",
        "exact [deg]",
        "exact 2 dp",
        "paper - exact",
        "speed [mm/s]",
        "paper obtained"
    );
    for r in TABLE2 {
        let v = forward(r.drives);
        let alpha_deg = v.alpha_deg + 0.0; // no "-0.000000"
        let _ = writeln!(
            s,
            "{:<3} {:>6} {:>6} {:>15.2} {:>12.6} {:>11} {:>14} {:>13.3} {:>15.2}",
            r.id,
            r.drives.v13_mm_s,
            r.drives.v24_mm_s,
            r.paper_expected_deg,
            alpha_deg,
            fmt2(alpha_deg),
            fmt_signed(r.paper_expected_deg - alpha_deg, 4),
            v.speed_mm_s,
            r.paper_obtained_deg,
        );
    }
    s.push_str("\nThe exact 18.435 and 71.565 round to 18.43 / 18.44 and 71.56 / 71.57: the paper's last digit is off in one of them.\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cells of the markdown table's data rows.
    fn md_rows(md: &str) -> Vec<Vec<String>> {
        let lines: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
        assert!(lines.len() >= 2 && lines[1].starts_with("|---"), "{md}");
        lines[2..]
            .iter()
            .map(|l| {
                l.trim_matches('|')
                    .split('|')
                    .map(|c| c.trim().to_string())
                    .collect()
            })
            .collect()
    }

    const PRINTED: [[&str; 7]; 4] = [
        ["18.44", "2.60", "0.81", "0.05", "0.22", "0.22", "0.47"],
        ["45", "1.30", "0.65", "0.29", "0.19", "0.54", "0.43"],
        ["71.56", "3.02", "0.04", "0.67", "0.25", "0.82", "0.50"],
        ["90", "3.79", "-0.50", "0.55", "0.08", "0.74", "0.28"],
    ];

    #[test]
    fn paper_markdown_shows_printed_values() {
        let md = table4_markdown(&paper_table4());
        let rows = md_rows(&md);
        assert_eq!(rows.len(), 4, "{md}");
        for (row, printed) in rows.iter().zip(PRINTED) {
            assert_eq!(&row[..7], &printed[..], "{md}");
            assert_eq!(row[8], "8/10");
        }
        // Improvement factors 2.60/0.81, 1.30/0.65, 3.02/0.04, 3.79/0.50.
        let factors: Vec<&str> = rows.iter().map(|r| r[7].as_str()).collect();
        assert_eq!(factors, ["3.21", "2.00", "75.50", "7.58"]);
    }

    #[test]
    fn paper_latex_has_booktabs_and_printed_values() {
        let tex = table4_latex(&paper_table4());
        for rule in [
            "\\toprule",
            "\\midrule",
            "\\bottomrule",
            "\\multicolumn{2}{c}",
            "\\cmidrule(lr){2-3}",
        ] {
            assert!(tex.contains(rule), "{rule} missing:\n{tex}");
        }
        let body: Vec<&str> = tex
            .lines()
            .filter(|l| l.ends_with("\\\\") && l.contains(" & "))
            .skip(3)
            .collect();
        assert_eq!(body.len(), 4, "{tex}");
        for (line, printed) in body.iter().zip(PRINTED) {
            let cells: Vec<&str> = line
                .trim_end_matches("\\\\")
                .split('&')
                .map(str::trim)
                .collect();
            for (c, p) in cells.iter().zip(printed) {
                assert_eq!(c.trim_matches('$'), p, "{line}");
            }
        }
        assert!(tex.contains("$-0.50$"));
        // Table rows must precede \bottomrule and follow \midrule.
        let (mid, bottom) = (
            tex.find("\\midrule").unwrap(),
            tex.find("\\bottomrule").unwrap(),
        );
        let row = tex.find("18.44 & 2.60").unwrap();
        assert!(mid < row && row < bottom);
    }

    #[test]
    fn paper_round_trips_through_csv_and_json() {
        let paper = paper_table4();
        let csv = table4_csv(&paper);
        assert!(
            csv.lines()
                .nth(4)
                .unwrap()
                .starts_with("90,3.79,,0.55,0.74,10,8,-0.5,,0.08,0.28,10,8,7.58"),
            "{csv}"
        );
        assert_eq!(parse_table4_csv(&csv, "t.csv").unwrap(), paper);
        let json = groups_json(&GroupReport::from_table4(&paper)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["groups"].as_array().unwrap().len(), 8);
        assert_eq!(
            v["groups"][7]["drift_mean_deg_per_m"],
            serde_json::json!(-0.5)
        );
        assert_eq!(v["groups"][7]["correction"], serde_json::json!(true));
        // The paper prints no spread of the drift rate: null, not 0.
        assert!(v["groups"][7]["drift_std_deg_per_m"].is_null());
        assert!(v["groups"][7]
            .as_object()
            .unwrap()
            .contains_key("drift_std_deg_per_m"));
        assert!(v["groups"][0]["per_run"].as_array().unwrap().is_empty());
        assert_eq!(parse_table4_json(&json, "t.json").unwrap(), paper);
    }

    #[test]
    fn csv_with_missing_cells_and_bad_values() {
        let mut t = paper_table4();
        t.rows[1].with_correction = None;
        t.rows[1].correction_effect = None;
        let csv = table4_csv(&t);
        assert!(csv.lines().nth(2).unwrap().ends_with(",,,,,,,"), "{csv}");
        assert_eq!(parse_table4_csv(&csv, "t.csv").unwrap(), t);
        let bad = csv.replace("3.02", "x3");
        let e = parse_table4_csv(&bad, "t.csv").unwrap_err().to_string();
        assert_eq!(
            e,
            "t.csv: line 4: field `no_correction_drift_mean_deg_per_m`: `x3` is not a number"
        );
        let e = parse_table4_csv("a,b\n", "t.csv").unwrap_err().to_string();
        assert_eq!(e, "t.csv: missing column `trajectory_angle_deg`");
    }

    #[test]
    fn drift_std_round_trips_and_old_csvs_still_parse() {
        let (a, b) = (stats(3.0, 0.25), stats(0.5, 0.04));
        let t = table4_from_groups(&[(18.44, false, &a), (18.44, true, &b)]).unwrap();
        assert_eq!(
            t.rows[0].no_correction.unwrap().drift_std_deg_per_m,
            Some(0.75)
        );
        let csv = table4_csv(&t);
        let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        assert_eq!(head[2], "no_correction_drift_std_deg_per_m");
        assert_eq!(head[8], "with_correction_drift_std_deg_per_m");
        assert!(
            csv.lines()
                .nth(1)
                .unwrap()
                .starts_with("18.44,3,0.75,0.25,0.5,10,8,0.5,0.125,"),
            "{csv}"
        );
        assert_eq!(parse_table4_csv(&csv, "t.csv").unwrap(), t);
        // A CSV from before the column existed: same figures, drift std unknown.
        let old: String = csv
            .lines()
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                let keep: Vec<&str> = f
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != 2 && *i != 8)
                    .map(|(_, v)| *v)
                    .collect();
                keep.join(",") + "\n"
            })
            .collect();
        let mut want = t.clone();
        for r in &mut want.rows {
            r.no_correction.as_mut().unwrap().drift_std_deg_per_m = None;
            r.with_correction.as_mut().unwrap().drift_std_deg_per_m = None;
        }
        assert_eq!(parse_table4_csv(&old, "old.csv").unwrap(), want);
        // The JSON carries it too, and reads back.
        let rep = GroupReport::new(
            GroupInfo {
                label: "a".into(),
                trajectory_angle_deg: 18.44,
                expected_angle_deg: 18.44,
                expected_speed_m_s: None,
                correction: false,
                drives: None,
            },
            vec![],
            &a,
        );
        let json = groups_json(&[rep]).unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["groups"][0]["drift_std_deg_per_m"], 0.75);
        let back = parse_table4_json(&json, "t.json").unwrap();
        assert_eq!(
            back.rows[0].no_correction.unwrap().drift_std_deg_per_m,
            Some(0.75)
        );
    }

    #[test]
    fn measured_tables_show_intervals_and_round_trip() {
        let (a, b) = (stats(3.0, 0.25), stats(0.5, 0.04));
        let t = table4_from_groups(&[(18.44, false, &a), (18.44, true, &b)]).unwrap();
        // Yuen–Welch on (trimmed mean 3, winsorized sd 0.75) against (0.5, 0.125), 8 of
        // 10 kept each: d = 9 sd^2 / (8 * 7) per side; with numpy/scipy 1.17.1:
        // se = sqrt(da + db); df = (da + db)**2 / (da**2 / 7 + db**2 / 7)
        // -> 7.388589051657671; p = 2 * stats.t.sf(2.5 / se, df) -> 5.75099451486225e-05;
        // half-width stats.t.ppf(0.975, df) * se -> 0.713162018671768.
        let e = t.rows[0].correction_effect.unwrap();
        assert!((e.drift_diff_deg_per_m - 2.5).abs() < 1e-12);
        assert!((e.p_value.unwrap() / 5.75099451486225e-05 - 1.0).abs() < 1e-6);
        assert!((e.welch_df.unwrap() - 7.388589051657671).abs() < 1e-9);
        let ci = e.drift_diff_ci95_deg_per_m.unwrap();
        assert!((0.5 * (ci[1] - ci[0]) - 0.713162018671768).abs() < 1e-9);
        let md = table4_markdown(&t);
        let rows = md_rows(&md);
        assert_eq!(
            rows[0],
            [
                "18.44",
                "3.00 ± 0.25",
                "0.50 ± 0.25",
                "0.25 [0.12, 1.00]",
                "0.04 [0.02, 0.16]",
                "0.50",
                "0.20",
                "6.00",
                "8/10",
                "8/10",
                "2.50 ± 0.71",
                "<0.001"
            ],
            "{md}"
        );
        assert!(md.contains("95 % confidence interval of δ, the trimmed mean of the n runs"));
        let tex = table4_latex(&t);
        assert!(
            tex.contains("18.44 & 3.00 $\\pm$ 0.25 & 0.50 $\\pm$ 0.25 & 0.25 [0.12, 1.00]"),
            "{tex}"
        );
        assert!(tex.contains("& 2.50 $\\pm$ 0.71 & $<0.001$ \\\\"), "{tex}");
        assert!(tex.contains("{rrrrrrrrrr}") && tex.contains("Welch--Satterthwaite"));
        // CSV: the bounds as numbers, and back.
        let csv = table4_csv(&t);
        let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
        let field = |name: &str| row[head.iter().position(|h| *h == name).unwrap()];
        assert_eq!(field("no_correction_drift_mean_ci95_low_deg_per_m"), "2.75");
        assert_eq!(
            field("with_correction_drift_mean_boot_ci95_high_deg_per_m"),
            "0.625"
        );
        assert_eq!(
            field("with_correction_final_err_var_ci95_high_deg2"),
            "0.16"
        );
        assert_eq!(field("drift_diff_deg_per_m"), "2.5");
        assert_eq!(field("p_value").parse::<f64>().unwrap(), e.p_value.unwrap());
        assert_eq!(parse_table4_csv(&csv, "t.csv").unwrap(), t);
        // One bound without the other is an error naming the field.
        let bad = csv.replacen(",2.75,", ",,", 1);
        let err = parse_table4_csv(&bad, "t.csv").unwrap_err().to_string();
        assert!(
            err.contains("line 2: field `no_correction_drift_mean_ci95_low_deg_per_m`")
                && err.contains("both its low and high bound"),
            "{err}"
        );
        // JSON: the group intervals and the top-level corrections list, and back.
        let info = |correction| GroupInfo {
            label: "g".into(),
            trajectory_angle_deg: 18.44,
            expected_angle_deg: 18.44,
            expected_speed_m_s: None,
            correction,
            drives: None,
        };
        let reps = [
            GroupReport::new(info(false), vec![], &a),
            GroupReport::new(info(true), vec![], &b),
        ];
        let json = groups_json(&reps).unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(
            v["groups"][0]["drift_mean_ci95_deg_per_m"],
            serde_json::json!([2.75, 3.25])
        );
        assert_eq!(
            v["groups"][1]["final_err_var_ci95_deg2"],
            serde_json::json!([0.02, 0.16])
        );
        assert_eq!(v["groups"][0]["bootstrap_seed"], 14);
        let c = &v["corrections"][0];
        assert_eq!(c["trajectory_angle_deg"], 18.44);
        assert_eq!(c["drift_diff_deg_per_m"], 2.5);
        assert_eq!(c["p_value"].as_f64(), e.p_value);
        assert_eq!(c["drift_diff_ci95_deg_per_m"][1].as_f64(), Some(ci[1]));
        assert_eq!(
            parse_table4_json(&json, "t.json").unwrap(),
            table4_from_reports(&reps).unwrap()
        );
        // A report written before the intervals existed still reads, intervals unknown.
        let mut old: serde_json::Value = serde_json::from_str(&json).unwrap();
        old.as_object_mut().unwrap().remove("corrections");
        for g in old["groups"].as_array_mut().unwrap() {
            for k in [
                "drift_mean_ci95_deg_per_m",
                "drift_mean_boot_ci95_deg_per_m",
                "final_err_var_ci95_deg2",
            ] {
                g.as_object_mut().unwrap().remove(k);
            }
        }
        let back = parse_table4_json(&old.to_string(), "old.json").unwrap();
        let (nc, e) = (
            back.rows[0].no_correction.unwrap(),
            back.rows[0].correction_effect.unwrap(),
        );
        assert_eq!(nc.drift_mean_ci95_deg_per_m, None);
        assert_eq!(nc.final_err_var_ci95_deg2, None);
        assert_eq!((e.drift_diff_deg_per_m, e.p_value), (2.5, None));
        // The paper's printed table has no spreads: the difference alone, null test.
        let paper = groups_json(&GroupReport::from_table4(&paper_table4())).unwrap();
        let v: serde_json::Value = serde_json::from_str(&paper).unwrap();
        assert_eq!(v["corrections"].as_array().unwrap().len(), 4);
        assert!(v["corrections"][0]["p_value"].is_null());
        assert!(v["corrections"][0]["drift_diff_ci95_deg_per_m"].is_null());
        assert!(v["groups"][0]["drift_mean_ci95_deg_per_m"].is_null());
    }

    #[test]
    fn per_run_table_shows_drift_and_its_standard_error() {
        let md = per_run_markdown(&[report()]);
        let rows = md_rows(&md);
        assert_eq!(rows.len(), 10);
        assert_eq!(
            rows[1],
            [
                "18.44 deg, no correction",
                "runs/r1.csv",
                "yes",
                "2.600 ± 0.011",
                "5.200",
                "2.000",
                "600",
                "none"
            ]
        );
        assert_eq!(rows[0][2], "no");
    }

    #[test]
    fn too_few_kept_runs_show_not_available() {
        let mut g = stats(1.0, 0.1);
        g.kept = 1;
        g.drift_mean_ci95_deg_per_m = None;
        g.final_err_var_ci95_deg2 = None;
        g.drift_mean_boot_ci95_deg_per_m = None;
        let t = table4_from_groups(&[(45.0, false, &g), (45.0, true, &stats(0.5, 0.04))]).unwrap();
        let rows = md_rows(&table4_markdown(&t));
        assert_eq!(rows[0][1], "1.00 ± n/a");
        assert_eq!(rows[0][3], "0.10 [n/a]");
        // ddof 1 with one kept run: no sample variance, so no Welch test either.
        assert_eq!(rows[0][10], "0.50 ± n/a");
        assert_eq!(rows[0][11], "n/a");
        let csv = table4_csv(&t);
        assert_eq!(parse_table4_csv(&csv, "t.csv").unwrap(), t);
    }

    fn stats(drift: f64, var: f64) -> GroupStats {
        GroupStats {
            runs: 10,
            kept: 8,
            trim: 1,
            ddof: 1,
            kept_indices: (1..9).collect(),
            dropped_low: vec![0],
            dropped_high: vec![9],
            drift_mean_deg_per_m: drift,
            drift_std_deg_per_m: drift.abs() / 4.0,
            drift_slope_mean_deg_per_m: drift,
            final_err_mean_deg: 2.0 * drift,
            final_err_var_deg2: var,
            final_err_std_deg: var.sqrt(),
            obtained_angle_mean_deg: 18.3125,
            obtained_angle_std_deg: 0.2031,
            path_length_mean_m: 2.0,
            mean_speed_m_s: Some(0.0791),
            drift_winsor_std_deg_per_m: drift.abs() / 4.0,
            drift_mean_se_deg_per_m: Some(drift.abs() / 16.0),
            drift_mean_ci95_deg_per_m: Some([drift - 0.25, drift + 0.25]),
            drift_mean_boot_ci95_deg_per_m: Some([drift - 0.2, drift + 0.125]),
            final_err_var_ci95_deg2: Some([0.5 * var, 4.0 * var]),
            bootstrap_seed: 14,
            bootstrap_resamples: 10_000,
        }
    }

    #[test]
    fn table4_from_groups_merges_sorts_and_rejects_duplicates() {
        let (a, b, c, d) = (
            stats(3.0, 0.25),
            stats(0.5, 0.04),
            stats(-1.5, 0.09),
            stats(0.0, 0.01),
        );
        let t = table4_from_groups(&[
            (90.0, true, &a),
            (18.44, false, &a),
            (18.435, true, &b),
            (90.0, false, &c),
            (45.0, true, &d),
        ])
        .unwrap();
        assert_eq!(t.rows.len(), 3);
        assert_eq!(t.rows[0].trajectory_angle_deg, 18.435);
        assert_eq!(t.rows[0].no_correction.unwrap().drift_mean_deg_per_m, 3.0);
        assert_eq!(t.rows[0].with_correction.unwrap().final_err_std_deg, 0.2);
        assert_eq!(t.rows[0].improvement_factor(), Some(6.0));
        // 45 deg has only the corrected group: no factor.
        assert_eq!(t.rows[1].no_correction, None);
        assert_eq!(t.rows[1].improvement_factor(), None);
        // 90 deg: |-1.5| / |3.0|.
        assert_eq!(t.rows[2].improvement_factor(), Some(0.5));
        // Drift with correction exactly 0: undefined.
        let t = table4_from_groups(&[(45.0, false, &a), (45.0, true, &d)]).unwrap();
        assert_eq!(t.rows[0].improvement_factor(), None);
        let e = table4_from_groups(&[(45.0, false, &a), (45.005, false, &b)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("two groups at 45 deg without correction"), "{e}");
    }

    fn report() -> GroupReport {
        let info = GroupInfo {
            label: "18.44 deg, no correction".into(),
            trajectory_angle_deg: 18.44,
            expected_angle_deg: 18.434_948_822_922,
            expected_speed_m_s: Some(0.079_056_9),
            correction: false,
            drives: Some(DriveSpeeds {
                v13_mm_s: -100.0,
                v24_mm_s: 50.0,
            }),
        };
        let run = RunStats {
            samples: 600,
            start_frames: [0, 30],
            end_frames: [600, 629],
            p_start_m: [0.5, 0.5],
            p_end_m: [2.4, 1.1],
            phi_start_deg: 0.0,
            phi_end_deg: 5.2,
            path_length_m: 2.0,
            delta_final_deg: 5.2,
            drift_deg_per_m: 2.6,
            drift_slope_deg_per_m: 2.55,
            obtained_angle_deg: 18.3,
            expected_angle_deg: 18.435,
            angle_error_deg: -0.135,
            duration_s: 25.3,
            mean_speed_m_s: Some(0.079),
            expected_speed_m_s: Some(0.0791),
            phi_start_se_deg: Some(0.01),
            phi_end_se_deg: Some(0.02),
            path_length_se_m: Some(0.0001),
            drift_se_deg_per_m: Some(0.011),
        };
        let runs = (0..10)
            .map(|i| (format!("runs/r{i}.csv"), run.clone()))
            .collect();
        GroupReport::new(info, runs, &stats(2.6, 0.05))
    }

    #[test]
    fn json_report_has_the_issue_fields() {
        let json = groups_json(&[report()]).unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let g = &v["groups"][0];
        for k in [
            "trajectory_angle_deg",
            "correction",
            "runs",
            "kept",
            "drift_mean_deg_per_m",
            "drift_std_deg_per_m",
            "final_err_var_deg2",
            "final_err_std_deg",
            "obtained_angle_mean_deg",
            "expected_angle_deg",
            "per_run",
        ] {
            assert!(!g[k].is_null(), "{k} missing in {json}");
        }
        assert_eq!(g["runs"], 10);
        assert_eq!(g["kept"], 8);
        assert_eq!(g["obtained_angle_mean_deg"], 18.3125);
        let per_run = g["per_run"].as_array().unwrap();
        assert_eq!(per_run.len(), 10);
        assert_eq!(per_run[0]["kept"], false);
        assert_eq!(per_run[1]["kept"], true);
        assert_eq!(per_run[9]["kept"], false);
        assert_eq!(per_run[3]["run"], "runs/r3.csv");
        assert_eq!(per_run[3]["drift_deg_per_m"], 2.6);
        assert_eq!(per_run[3]["path_length_m"], 2.0);
        assert_eq!(per_run[3]["p_end_m"], serde_json::json!([2.4, 1.1]));
    }

    #[test]
    fn comparison_shows_measured_truth_difference() {
        let truth = paper_table4();
        let mut measured = paper_table4();
        measured.rows[0]
            .no_correction
            .as_mut()
            .unwrap()
            .drift_mean_deg_per_m = 2.65;
        measured.rows[3]
            .with_correction
            .as_mut()
            .unwrap()
            .final_err_std_deg = 0.25;
        measured.rows.remove(2);
        let md = table4_comparison_markdown(&measured, &truth);
        let rows = md_rows(&md);
        assert_eq!(rows.len(), 4, "{md}");
        assert_eq!(rows[0][1], "2.650 / 2.600 / +0.050");
        assert_eq!(rows[0][2], "0.810 / 0.810 / +0.000");
        assert_eq!(rows[2][0], "71.56");
        assert_eq!(rows[2][1], "— / 3.020 / —");
        assert_eq!(rows[3][6], "0.250 / 0.280 / -0.030");
        assert!(
            md.contains("Largest |difference|: δ 0.050 °/m, σ² 0.000 °², σ 0.030 °."),
            "{md}"
        );
    }

    #[test]
    fn table2_check() {
        let md = table2_markdown(&[report()]);
        let rows = md_rows(&md);
        assert_eq!(rows.len(), 1, "{md}");
        assert_eq!(rows[0][0], "18.44 deg, no correction");
        assert_eq!(&rows[0][1..3], ["-100", "50"]);
        assert_eq!(rows[0][3], "18.43");
        assert_eq!(rows[0][4], "18.31 ± 0.20");
        // 18.3125 - 18.434949 = -0.1224.
        assert_eq!(rows[0][5], "-0.12");
        assert_eq!(&rows[0][6..], ["79.1", "79.1", "8/10"]);
    }

    #[test]
    fn kinematics_table2() {
        let text = kinematics_table2_text();
        let lines: Vec<&str> = text
            .lines()
            .filter(|l| l.len() > 1 && l.as_bytes()[1] == b' ' && "abcd".contains(&l[..1]))
            .collect();
        assert_eq!(lines.len(), 4, "{text}");
        let b: Vec<&str> = lines[1].split_whitespace().collect();
        assert_eq!(
            b,
            [
                "b",
                "-100",
                "50",
                "18.44",
                "18.434949",
                "18.43",
                "+0.0051",
                "79.057",
                "18.35"
            ]
        );
        let d: Vec<&str> = lines[3].split_whitespace().collect();
        assert_eq!(&d[3..7], ["71.56", "71.565051", "71.57", "-0.0051"]);
        let a: Vec<&str> = lines[0].split_whitespace().collect();
        assert_eq!(&a[3..7], ["0.00", "0.000000", "0.00", "+0.0000"]);
    }
}
