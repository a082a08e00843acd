//! Everything reported about a group of runs: its manifest information ([`GroupInfo`]),
//! its statistics and its runs' figures ([`GroupReport`], the JSON report's group object,
//! [`RunReport`] per run). The report writers format it; nothing here is computed beyond
//! copying the statistics of [`crate::stats::group_stats`] and [`crate::stats::run_stats`].

use crate::model::kinematics::DriveSpeeds;
use crate::model::manifest::Group;
use crate::model::trajectory::wrap_deg;
use crate::stats::intervals::{NoIntervals, Trimmed};
use crate::stats::table4::Table4Cell;
use crate::stats::{GroupStats, RunStats};
use anyhow::{anyhow, Result};
use serde::Serialize;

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
    /// The group's name in the manifest, when given (e.g. "a18_nc").
    pub name: Option<String>,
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
            name: g.name.clone(),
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
    /// The group's name in the manifest, when given (not in the JSON report: the label
    /// carries it); result file names are made from it.
    #[serde(skip)]
    pub name: Option<String>,
    /// The angle of the group's Table 4 row (deg).
    pub trajectory_angle_deg: f64,
    /// Whether the dynamic correction was on.
    pub correction: bool,
    /// Runs in the group.
    pub runs: usize,
    /// Runs kept after trimming.
    pub kept: usize,
    /// Runs dropped at each end (None when unknown).
    pub trim: Option<usize>,
    /// Delta degrees of freedom of the variances (None when unknown).
    pub ddof: Option<usize>,
    /// Average orientation error: mean drift rate of the kept runs (deg/m).
    pub drift_mean_deg_per_m: f64,
    /// Standard deviation of the drift rate over the kept runs (deg/m, same ddof as the
    /// variance); None (null) when unknown.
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
    /// 95 % interval of the final orientation error's trimmed variance (deg^2).
    pub final_err_var_ci95_deg2: Option<[f64; 2]>,
    /// Why an interval above is null (`<interval>_na_reason`, null beside an interval).
    #[serde(flatten)]
    pub no_intervals: NoIntervals,
    /// Seed of the bootstrap resampling (None when unknown).
    pub bootstrap_seed: Option<u64>,
    /// Bootstrap resamples (None when unknown).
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
            name: info.name,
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
            no_intervals: stats.no_intervals,
            bootstrap_seed: Some(stats.bootstrap_seed),
            bootstrap_resamples: Some(stats.bootstrap_resamples),
            dropped_low: stats.dropped_low.clone(),
            dropped_high: stats.dropped_high.clone(),
            per_run,
        }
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
            no_intervals: self.no_intervals,
        }
    }

    /// The obtained trajectory angle of the kept runs minus the expected one, wrapped into
    /// (-180, 180] (deg); None when the obtained angle is unknown.
    pub fn angle_difference_deg(&self) -> Option<f64> {
        self.obtained_angle_mean_deg
            .map(|m| wrap_deg(m - self.expected_angle_deg))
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
