//! The Table 4 model (the paper's orientation drift without and with the dynamic
//! correction): one row per trajectory angle, each with the figures of the group without
//! and with correction and, where it has both, the correction's effect with Welch's test
//! of it ([`crate::stats::intervals::welch`]). Built from group statistics or group
//! reports, or as the paper printed it ([`paper_table4`]); independent of how the numbers
//! were obtained (the paper's printed values, measured runs, ground truth). The table
//! writers of `report` format it.

use crate::model::manifest::fmt_angle_deg;
use crate::stats::group_report::GroupReport;
use crate::stats::intervals::{welch, NoInterval, NoIntervals, Trimmed, CONFIDENCE};
use crate::stats::GroupStats;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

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
    /// 95 % interval of the final orientation error's trimmed variance (deg^2).
    pub final_err_var_ci95_deg2: Option<[f64; 2]>,
    /// Why an interval above is None.
    #[serde(flatten)]
    pub no_intervals: NoIntervals,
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
            no_intervals: g.no_intervals,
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
            no_intervals: NoIntervals::all(NoInterval::Printed),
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
    /// Why that interval (and the test) is None.
    pub drift_diff_ci95_na_reason: Option<NoInterval>,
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

/// A mean drift rate at most this large (deg/m) is 0 for the improvement factor: far below
/// what a stand resolves (the A0 check's heading error is thousandths of a degree, over
/// paths of metres), far above the rounding of a mean of drifts.
pub const ZERO_DRIFT_DEG_PER_M: f64 = 1e-9;

impl Table4Row {
    /// Improvement factor |drift without correction| / |drift with correction|; None when
    /// a cell is missing or the drift with correction is 0 (within [`ZERO_DRIFT_DEG_PER_M`]:
    /// a mean of drifts that cancel comes out as rounding, e.g. -1.9e-10 deg/m, and its
    /// factor would be a meaningless 1.6e10).
    pub fn improvement_factor(&self) -> Option<f64> {
        let (nc, wc) = (self.no_correction?, self.with_correction?);
        if wc.drift_mean_deg_per_m.abs() <= ZERO_DRIFT_DEG_PER_M {
            return None;
        }
        let f = nc.drift_mean_deg_per_m.abs() / wc.drift_mean_deg_per_m.abs();
        f.is_finite().then_some(f)
    }
}

/// Table 4: rows sorted by trajectory angle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table4 {
    /// The rows, ascending angle.
    pub rows: Vec<Table4Row>,
}

impl Table4 {
    /// Whether the table has measured groups (figures with intervals, or with too few
    /// runs for one), as opposed to printed figures only: the writers then show the
    /// intervals and the correction's test.
    pub fn is_measured(&self) -> bool {
        self.rows.iter().any(|r| {
            [r.no_correction, r.with_correction]
                .iter()
                .flatten()
                .any(|c| c.drift_std_deg_per_m.is_some())
        })
    }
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
    let test = nc
        .zip(wc)
        .ok_or(NoInterval::Printed)
        .and_then(|(a, b)| welch(&a, &b, CONFIDENCE));
    Some(CorrectionEffect {
        trajectory_angle_deg: row.trajectory_angle_deg,
        drift_diff_deg_per_m: n.drift_mean_deg_per_m - w.drift_mean_deg_per_m,
        drift_diff_ci95_deg_per_m: test.map(|t| t.ci).ok(),
        drift_diff_ci95_na_reason: test.err(),
        p_value: test.map(|t| t.p_value).ok(),
        welch_df: test.map(|t| t.df).ok(),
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

/// One figure of a Table 4 compared with the ground truth's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComparedFigure {
    /// The measured table's figure, if it has the group.
    pub measured: Option<f64>,
    /// The true table's figure, if it has the group.
    pub truth: Option<f64>,
    /// measured - truth, when both are there.
    pub diff: Option<f64>,
}

/// One trajectory angle of a [`Table4Comparison`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComparedRow {
    /// Trajectory angle of the row (deg): the measured table's, else the truth's.
    pub trajectory_angle_deg: f64,
    /// The figures per quantity (δ, σ², σ: [`COMPARED_QUANTITIES`]), each without and with
    /// correction.
    pub figures: [[ComparedFigure; 2]; 3],
}

/// The quantities a [`Table4Comparison`] compares, in order: the mean drift rate
/// (deg/m), the final orientation error's variance (deg^2) and standard deviation (deg).
pub const COMPARED_QUANTITIES: [&str; 3] = [
    "drift_mean_deg_per_m",
    "final_err_var_deg2",
    "final_err_std_deg",
];

/// A measured Table 4 beside a ground-truth one (the simulated stand).
#[derive(Debug, Clone, PartialEq)]
pub struct Table4Comparison {
    /// The rows of both tables, matched by angle, ascending.
    pub rows: Vec<ComparedRow>,
    /// The largest |measured - truth| per quantity over all rows and both settings.
    pub max_abs_diff: [Option<f64>; 3],
}

/// Compares a measured Table 4 with a ground-truth one: rows matched by angle (within
/// [`ANGLE_MERGE_DEG`]; the measured table's angles, then the truth's others), ascending,
/// each figure as measured, truth and difference, and the largest absolute differences
/// per quantity.
pub fn compare_table4(measured: &Table4, truth: &Table4) -> Table4Comparison {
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
    let mut max_abs_diff = [None::<f64>; 3];
    let getters: [fn(&Table4Cell) -> f64; 3] = [
        |c| c.drift_mean_deg_per_m,
        |c| c.final_err_var_deg2,
        |c| c.final_err_std_deg,
    ];
    let mut rows = Vec::with_capacity(angles.len());
    for a in angles {
        let (m, t) = (find(measured, a), find(truth, a));
        let empty = ComparedFigure {
            measured: None,
            truth: None,
            diff: None,
        };
        let mut figures = [[empty; 2]; 3];
        for (q, get) in getters.iter().enumerate() {
            for (k, correction) in [false, true].into_iter().enumerate() {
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
                let diff = mv.zip(tv).map(|(x, y)| x - y);
                if let Some(d) = diff {
                    max_abs_diff[q] =
                        Some(max_abs_diff[q].map_or(d.abs(), |m: f64| m.max(d.abs())));
                }
                figures[q][k] = ComparedFigure {
                    measured: mv,
                    truth: tv,
                    diff,
                };
            }
        }
        rows.push(ComparedRow {
            trajectory_angle_deg: a,
            figures,
        });
    }
    Table4Comparison { rows, max_abs_diff }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Group statistics of 10 runs (8 kept) with the given mean drift rate and final
    /// error variance; the intervals and spreads are set from them by simple rules.
    pub(crate) fn stats(drift: f64, var: f64) -> GroupStats {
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
            no_intervals: NoIntervals::default(),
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
        // Drifts that cancel, whose mean comes out as rounding: undefined too; a small
        // drift that is no rounding keeps its factor.
        let rounding = stats(-1.9e-10, 0.01);
        let t = table4_from_groups(&[(45.0, false, &a), (45.0, true, &rounding)]).unwrap();
        assert_eq!(t.rows[0].improvement_factor(), None);
        let small = stats(-1e-4, 0.01);
        let t = table4_from_groups(&[(45.0, false, &a), (45.0, true, &small)]).unwrap();
        assert!((t.rows[0].improvement_factor().unwrap() - 3e4).abs() < 1e-6);
        let e = table4_from_groups(&[(45.0, false, &a), (45.005, false, &b)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("two groups at 45 deg without correction"), "{e}");
    }

    #[test]
    fn measured_rows_carry_welchs_test_of_the_correction() {
        let (a, b) = (stats(3.0, 0.25), stats(0.5, 0.04));
        let t = table4_from_groups(&[(18.44, false, &a), (18.44, true, &b)]).unwrap();
        assert!(t.is_measured());
        assert_eq!(
            t.rows[0].no_correction.unwrap().drift_std_deg_per_m,
            Some(0.75)
        );
        // Yuen–Welch on (trimmed mean 3, winsorized sd 0.75) against (0.5, 0.125), 8 of
        // 10 kept each: d = 9 sd^2 / (8 * 7) per side; with numpy/scipy 1.17.1:
        // se = sqrt(da + db); df = (da + db)**2 / (da**2 / 7 + db**2 / 7)
        // -> 7.388589051657671; p = 2 * stats.t.sf(2.5 / se, df) -> 5.75099451486225e-05;
        // half-width stats.t.ppf(0.975, df) * se -> 0.713162018671768.
        let e = t.rows[0].correction_effect.unwrap();
        assert_eq!(e.trajectory_angle_deg, 18.44);
        assert!((e.drift_diff_deg_per_m - 2.5).abs() < 1e-12);
        assert!((e.p_value.unwrap() / 5.75099451486225e-05 - 1.0).abs() < 1e-6);
        assert!((e.welch_df.unwrap() - 7.388589051657671).abs() < 1e-9);
        let ci = e.drift_diff_ci95_deg_per_m.unwrap();
        assert!((0.5 * (ci[1] - ci[0]) - 0.713162018671768).abs() < 1e-9);
        // ddof 1 with one kept run: no sample variance, so no Welch test either.
        let mut one = stats(1.0, 0.1);
        one.kept = 1;
        let t = table4_from_groups(&[(45.0, false, &one), (45.0, true, &b)]).unwrap();
        let e = t.rows[0].correction_effect.unwrap();
        assert_eq!((e.drift_diff_deg_per_m, e.p_value), (0.5, None));
        assert_eq!(e.drift_diff_ci95_deg_per_m, None);
    }

    #[test]
    fn the_printed_table_has_differences_but_no_tests() {
        let t = paper_table4();
        assert!(!t.is_measured());
        assert_eq!(t.rows.len(), 4);
        for r in &t.rows {
            let (nc, wc) = (r.no_correction.unwrap(), r.with_correction.unwrap());
            assert_eq!((nc.runs, nc.kept, wc.runs, wc.kept), (10, 8, 10, 8));
            assert_eq!(nc.drift_std_deg_per_m, None);
            assert_eq!(nc.drift_mean_ci95_deg_per_m, None);
            let e = r.correction_effect.unwrap();
            assert_eq!(
                e.drift_diff_deg_per_m,
                nc.drift_mean_deg_per_m - wc.drift_mean_deg_per_m
            );
            assert_eq!(
                (e.p_value, e.drift_diff_ci95_deg_per_m, e.welch_df),
                (None, None, None)
            );
        }
        assert_eq!(t.rows[3].trajectory_angle_deg, 90.0);
        assert_eq!(
            t.rows[3].with_correction.unwrap().drift_mean_deg_per_m,
            -0.5
        );
    }

    #[test]
    fn comparison_matches_rows_by_angle_and_finds_the_largest_differences() {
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
        let c = compare_table4(&measured, &truth);
        assert_eq!(c.rows.len(), 4);
        let f = c.rows[0].figures[0][0];
        assert_eq!((f.measured, f.truth), (Some(2.65), Some(2.60)));
        assert!((f.diff.unwrap() - 0.05).abs() < 1e-12);
        // 71.56 deg only in the truth.
        let f = c.rows[2].figures[0][0];
        assert_eq!((f.measured, f.truth, f.diff), (None, Some(3.02), None));
        assert_eq!(c.rows[2].trajectory_angle_deg, 71.56);
        assert!((c.max_abs_diff[0].unwrap() - 0.05).abs() < 1e-12);
        assert_eq!(c.max_abs_diff[1], Some(0.0));
        assert!((c.max_abs_diff[2].unwrap() - 0.03).abs() < 1e-12);
        let none = compare_table4(&Table4 { rows: vec![] }, &Table4 { rows: vec![] });
        assert_eq!(none.max_abs_diff, [None; 3]);
    }
}
