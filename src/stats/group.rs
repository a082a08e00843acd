//! The statistics of a group of runs (same trajectory angle and correction setting):
//! trimming by drift rate, the kept runs' mean drift rate, final orientation error variance
//! and obtained angle, and the intervals of [`crate::stats::intervals`]
//! (docs/conventions.md, section 5).

use crate::model::trajectory::{unwrap_deg, wrap_deg};
use crate::numeric::mean_var;
use crate::stats::intervals::{
    self, NoIntervals, Trimmed, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, CONFIDENCE,
};
use crate::stats::RunStats;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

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
    /// resamples, seed [`BOOTSTRAP_SEED`]); None with fewer than
    /// [`intervals::MIN_BOOTSTRAP_VALUES`] runs.
    pub drift_mean_boot_ci95_deg_per_m: Option<[f64; 2]>,
    /// 95 % interval of the trimmed variance of delta_final (deg^2): of the variance of
    /// the kept runs' delta_final expected for groups of this size
    /// ([`intervals::trimmed_var_interval`]; the chi-square interval with trim 0).
    pub final_err_var_ci95_deg2: Option<[f64; 2]>,
    /// Why an interval above is None.
    #[serde(flatten)]
    pub no_intervals: NoIntervals,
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
    let (_, err_var_h1) = mean_var(&pick(&|r| r.delta_final_deg), 1);
    let (slope_mean, _) = mean_var(&pick(&|r| r.drift_slope_deg_per_m), ddof);
    let (err_mean, err_var) = mean_var(&pick(&|r| r.delta_final_deg), ddof);
    let (len_mean, _) = mean_var(&pick(&|r| r.path_length_m), ddof);
    let ref_angle = runs[kept_indices[0]].obtained_angle_deg;
    let angles = pick(&|r| unwrap_deg(ref_angle, r.obtained_angle_deg));
    let (angle_mean, angle_var) = mean_var(&angles, ddof);
    let t_ci = intervals::t_interval_trimmed_mean(&trimmed, CONFIDENCE);
    let boot_ci = intervals::bootstrap_trimmed_mean_interval(
        &all_drifts,
        trim,
        BOOTSTRAP_RESAMPLES,
        BOOTSTRAP_SEED,
        CONFIDENCE,
    );
    let var_ci = intervals::trimmed_var_interval(n, trim, err_var_h1, CONFIDENCE);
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
        drift_mean_ci95_deg_per_m: t_ci.ok(),
        drift_mean_boot_ci95_deg_per_m: boot_ci.ok(),
        final_err_var_ci95_deg2: var_ci.ok(),
        no_intervals: NoIntervals {
            drift_mean: t_ci.err(),
            drift_mean_boot: boot_ci.err(),
            final_err_var: var_ci.err(),
        },
        bootstrap_seed: BOOTSTRAP_SEED,
        bootstrap_resamples: BOOTSTRAP_RESAMPLES,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
