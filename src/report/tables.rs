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
        }
    }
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
}

impl Table4Row {
    /// Improvement factor |drift without correction| / |drift with correction|; None when
    /// a cell is missing or the drift with correction is 0.
    pub fn improvement_factor(&self) -> Option<f64> {
        let (nc, wc) = (self.no_correction?, self.with_correction?);
        let f = nc.drift_mean_deg_per_m.abs() / wc.drift_mean_deg_per_m.abs();
        f.is_finite().then_some(f)
    }

    /// The row's numbers in table order, each formatted by `fmt` or `missing` where there
    /// is no value: trajectory angle, drift (no corr., with corr.), variance (both),
    /// standard deviation (both), improvement factor.
    fn value_cells(&self, fmt: fn(f64) -> String, missing: &str) -> [String; 8] {
        let (nc, wc) = (self.no_correction, self.with_correction);
        let f = |c: Option<Table4Cell>, g: fn(&Table4Cell) -> f64| {
            c.map(|c| fmt(g(&c))).unwrap_or_else(|| missing.into())
        };
        [
            fmt_angle_deg(self.trajectory_angle_deg),
            f(nc, |c| c.drift_mean_deg_per_m),
            f(wc, |c| c.drift_mean_deg_per_m),
            f(nc, |c| c.final_err_var_deg2),
            f(wc, |c| c.final_err_var_deg2),
            f(nc, |c| c.final_err_std_deg),
            f(wc, |c| c.final_err_std_deg),
            self.improvement_factor()
                .map(fmt)
                .unwrap_or_else(|| missing.into()),
        ]
    }
}

/// Table 4: rows sorted by trajectory angle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table4 {
    /// The rows, ascending angle.
    pub rows: Vec<Table4Row>,
}

/// Builds Table 4 from (trajectory angle, correction, cell) entries: sorted by angle,
/// angles within [`ANGLE_MERGE_DEG`] of a row's first (smallest) angle share that row.
/// Two groups for the same row and correction setting are an error.
fn build_table4(mut entries: Vec<(f64, bool, Table4Cell)>) -> Result<Table4> {
    if let Some(e) = entries.iter().find(|e| !e.0.is_finite()) {
        bail!("Table 4: trajectory angle {} is not a finite number", e.0);
    }
    entries.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut rows: Vec<Table4Row> = Vec::new();
    for (angle, correction, cell) in entries {
        let row = match rows.last_mut() {
            Some(r) if (angle - r.trajectory_angle_deg).abs() <= ANGLE_MERGE_DEG => r,
            _ => {
                rows.push(Table4Row {
                    trajectory_angle_deg: angle,
                    no_correction: None,
                    with_correction: None,
                });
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
    }
    Ok(Table4 { rows })
}

/// Table 4 from (trajectory angle deg, correction, group statistics) triples.
pub fn table4_from_groups(groups: &[(f64, bool, &GroupStats)]) -> Result<Table4> {
    build_table4(
        groups
            .iter()
            .map(|(a, c, g)| (*a, *c, Table4Cell::from_stats(g)))
            .collect(),
    )
}

/// Table 4 from full group reports.
pub fn table4_from_reports(groups: &[GroupReport]) -> Result<Table4> {
    build_table4(
        groups
            .iter()
            .map(|g| (g.trajectory_angle_deg, g.correction, g.cell()))
            .collect(),
    )
}

/// The paper's Table 4 as printed (10 runs per group, highest and lowest dropped).
pub fn paper_table4() -> Table4 {
    let cell = |d: f64, v: f64, s: f64| {
        Some(Table4Cell {
            drift_mean_deg_per_m: d,
            drift_std_deg_per_m: None,
            final_err_var_deg2: v,
            final_err_std_deg: s,
            runs: 10,
            kept: 8,
        })
    };
    let row = |a: f64, nc, wc| Table4Row {
        trajectory_angle_deg: a,
        no_correction: nc,
        with_correction: wc,
    };
    Table4 {
        rows: vec![
            row(18.44, cell(2.60, 0.05, 0.22), cell(0.81, 0.22, 0.47)),
            row(45.0, cell(1.30, 0.29, 0.54), cell(0.65, 0.19, 0.43)),
            row(71.56, cell(3.02, 0.67, 0.82), cell(0.04, 0.25, 0.50)),
            row(90.0, cell(3.79, 0.55, 0.74), cell(-0.50, 0.08, 0.28)),
        ],
    }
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
        }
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

/// Markdown Table 4 in the paper's layout: one row per trajectory angle, each quantity
/// without and with correction side by side, then the improvement factor and the run
/// counts; 2 decimals; a legend below.
pub fn table4_markdown(t: &Table4) -> String {
    let mut s = String::new();
    s.push_str("| Trajectory angle [°] | δ [°/m] no correction | δ [°/m] with correction | σ² [°²] no correction | σ² [°²] with correction | σ [°] no correction | σ [°] with correction | Improvement factor | Runs kept/total no correction | Runs kept/total with correction |\n");
    s.push_str("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    let runs = |c: Option<Table4Cell>| {
        c.map(|c| format!("{}/{}", c.kept, c.runs))
            .unwrap_or_else(|| DASH.into())
    };
    for r in &t.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            r.value_cells(fmt2, DASH).join(" | "),
            runs(r.no_correction),
            runs(r.with_correction),
        );
    }
    s.push_str(
        "\nδ: average orientation error, the mean drift rate (final orientation error / path length) of the kept runs. \
σ², σ: variance and standard deviation of the final orientation error over the kept runs. \
Improvement factor: |δ no correction| / |δ with correction|.\n",
    );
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

/// CSV Table 4, one row per trajectory angle: `trajectory_angle_deg`, then
/// `no_correction_<field>` and `with_correction_<field>` for drift_mean_deg_per_m,
/// drift_std_deg_per_m, final_err_var_deg2, final_err_std_deg, runs, kept, then
/// `improvement_factor`. Values in full precision; a missing group, factor or drift
/// standard deviation (printed tables) is an empty field.
pub fn table4_csv(t: &Table4) -> String {
    let mut head = vec!["trajectory_angle_deg".to_string()];
    for side in ["no_correction", "with_correction"] {
        head.extend(CSV_COLS.iter().map(|c| format!("{side}_{c}")));
    }
    head.push("improvement_factor".into());
    let mut w = csv::Writer::from_writer(Vec::new());
    // Writing to memory cannot fail; an error here would be a bug in the csv crate.
    w.write_record(&head).expect("CSV to memory");
    for r in &t.rows {
        let mut f = vec![r.trajectory_angle_deg.to_string()];
        for c in [r.no_correction, r.with_correction] {
            match c {
                Some(c) => f.extend([
                    c.drift_mean_deg_per_m.to_string(),
                    c.drift_std_deg_per_m
                        .map(|v| v.to_string())
                        .unwrap_or_default(),
                    c.final_err_var_deg2.to_string(),
                    c.final_err_std_deg.to_string(),
                    c.runs.to_string(),
                    c.kept.to_string(),
                ]),
                None => f.extend(vec![String::new(); CSV_COLS.len()]),
            }
        }
        f.push(
            r.improvement_factor()
                .map(|v| v.to_string())
                .unwrap_or_default(),
        );
        w.write_record(&f).expect("CSV to memory");
    }
    String::from_utf8(w.into_inner().expect("CSV to memory")).expect("CSV of ASCII numbers")
}

/// Reads a Table 4 CSV written by [`table4_csv`]; `name` is used in error messages
/// (which name the line and the column). The improvement factor is recomputed. The
/// `*_drift_std_deg_per_m` columns may be missing (CSVs written before they existed) or
/// empty: the drift standard deviation is then unknown (None).
pub fn parse_table4_csv(text: &str, name: &str) -> Result<Table4> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = rdr
        .headers()
        .map_err(|e| anyhow!("{name}: cannot read the header: {e}"))?
        .clone();
    let col = |c: &str| -> Result<usize> {
        header
            .iter()
            .position(|h| h == c)
            .ok_or_else(|| anyhow!("{name}: missing column `{c}`"))
    };
    let angle_i = col("trajectory_angle_deg")?;
    // Column indices per side, in CSV_COLS order; the drift std (index 1) is optional.
    let mut side_idx = Vec::new();
    for side in ["no_correction", "with_correction"] {
        let mut v = [None; 6];
        for (k, (slot, c)) in v.iter_mut().zip(CSV_COLS).enumerate() {
            let name = format!("{side}_{c}");
            *slot = match col(&name) {
                Ok(i) => Some(i),
                Err(_) if k == 1 => None,
                Err(e) => return Err(e),
            };
        }
        side_idx.push(v);
    }
    let mut entries = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| anyhow!("{name}: {e}"))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let get = |i: usize| rec.get(i).unwrap_or("");
        let num = |i: usize| -> Result<f64> {
            let s = get(i);
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    anyhow!(
                        "{name}: line {line}: field `{}`: `{s}` is not a number",
                        &header[i]
                    )
                })
        };
        let count = |i: usize| -> Result<usize> {
            let s = get(i);
            s.parse::<usize>().map_err(|_| {
                anyhow!(
                    "{name}: line {line}: field `{}`: `{s}` is not a count",
                    &header[i]
                )
            })
        };
        let angle = num(angle_i)?;
        for (correction, idx) in [(false, side_idx[0]), (true, side_idx[1])] {
            if idx.iter().flatten().all(|&i| get(i).is_empty()) {
                continue;
            }
            // Required columns were found above; only the drift std may be None.
            let req = |k: usize| idx[k].expect("required column");
            let drift_std = match idx[1] {
                Some(i) if !get(i).is_empty() => Some(num(i)?),
                _ => None,
            };
            let cell = Table4Cell {
                drift_mean_deg_per_m: num(req(0))?,
                drift_std_deg_per_m: drift_std,
                final_err_var_deg2: num(req(2))?,
                final_err_std_deg: num(req(3))?,
                runs: count(req(4))?,
                kept: count(req(5))?,
            };
            entries.push((angle, correction, cell));
        }
    }
    build_table4(entries).with_context(|| name.to_string())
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

/// LaTeX Table 4 (booktabs: \toprule, \midrule, \bottomrule; \multicolumn headers for
/// the no / with correction pairs), 2 decimals, as a `table` float with the paper's
/// caption.
pub fn table4_latex(t: &Table4) -> String {
    let mut s = String::new();
    s.push_str("% Requires \\usepackage{booktabs}\n");
    s.push_str("\\begin{table}[htbp]\n\\centering\n");
    s.push_str("\\caption{Average angular orientation errors with respect to distance traveled, without and with the dynamic direction correction. The highest and lowest scores were discarded.}\n");
    s.push_str("\\label{tab:orientation-drift}\n");
    s.push_str("\\begin{tabular}{rrrrrrrr}\n\\toprule\n");
    s.push_str("Trajectory & \\multicolumn{2}{c}{Average orientation} & \\multicolumn{2}{c}{Final orientation error} & \\multicolumn{2}{c}{Std.\\ deviation of final} & Improvement \\\\\n");
    s.push_str("angle & \\multicolumn{2}{c}{error $\\delta$ [$^\\circ$/m]} & \\multicolumn{2}{c}{variance $\\sigma^2$ [$^\\circ{}^2$]} & \\multicolumn{2}{c}{orientation error $\\sigma$ [$^\\circ$]} & factor \\\\\n");
    s.push_str("\\cmidrule(lr){2-3} \\cmidrule(lr){4-5} \\cmidrule(lr){6-7}\n");
    s.push_str("$\\alpha$ [$^\\circ$] & no corr. & with corr. & no corr. & with corr. & no corr. & with corr. & \\\\\n\\midrule\n");
    for r in &t.rows {
        let _ = writeln!(s, "{} \\\\", r.value_cells(tex2, "--").join(" & "));
    }
    s.push_str("\\bottomrule\n\\end{tabular}\n\\end{table}\n");
    s
}

#[derive(Serialize)]
struct JsonOut<'a> {
    groups: &'a [GroupReport],
}

/// JSON report: `{"groups": [...]}` with one object per group (see [`GroupReport`]:
/// `trajectory_angle_deg`, `correction`, `runs`, `kept`, `drift_mean_deg_per_m`,
/// `drift_std_deg_per_m`, `final_err_var_deg2`, `final_err_std_deg`, `obtained_angle_mean_deg`,
/// `expected_angle_deg`, ..., and `per_run`, the per-run figures). Pretty-printed.
pub fn groups_json(groups: &[GroupReport]) -> Result<String> {
    let mut s = serde_json::to_string_pretty(&JsonOut { groups })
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
}

#[derive(Deserialize)]
struct JsonIn {
    groups: Vec<JsonGroup>,
}

/// Reads the Table 4 figures back from a JSON report written by [`groups_json`]; `name`
/// is used in error messages.
pub fn parse_table4_json(text: &str, name: &str) -> Result<Table4> {
    let j: JsonIn = serde_json::from_str(text).map_err(|e| anyhow!("{name}: {e}"))?;
    build_table4(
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
                    },
                )
            })
            .collect(),
    )
    .with_context(|| name.to_string())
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
