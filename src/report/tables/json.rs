//! The JSON report of a statistics run: every group's figures with its per-run figures,
//! and the correction's effect per trajectory angle, every value in full precision.

use crate::stats::group_report::GroupReport;
use crate::stats::table4::{CorrectionEffect, Table4};
use anyhow::{Context, Result};
use serde::Serialize;

#[derive(Serialize)]
struct JsonOut<'a> {
    groups: &'a [GroupReport],
    corrections: Vec<CorrectionEffect>,
}

/// JSON report: `{"groups": [...], "corrections": [...]}` with one object per group (see
/// [`GroupReport`]: `trajectory_angle_deg`, `correction`, `runs`, `kept`,
/// `drift_mean_deg_per_m`, `drift_std_deg_per_m`, `final_err_var_deg2`,
/// `final_err_std_deg`, the intervals `drift_mean_ci95_deg_per_m`,
/// `drift_mean_boot_ci95_deg_per_m`, `final_err_var_ci95_deg2` ([low, high] or null, each
/// with its `<interval>_na_reason`: why it is null, or null), `bootstrap_seed`, `obtained_angle_mean_deg`, `expected_angle_deg`, ..., and `per_run`,
/// the per-run figures) and one per trajectory angle with both correction settings (see
/// [`CorrectionEffect`]: `trajectory_angle_deg`, `drift_diff_deg_per_m`,
/// `drift_diff_ci95_deg_per_m`, `drift_diff_ci95_na_reason`, `p_value`, `welch_df`), the correction effects of
/// `table4`'s rows (the Table 4 of the same groups,
/// [`crate::stats::table4::table4_from_reports`]). Pretty-printed.
pub fn groups_json(groups: &[GroupReport], table4: &Table4) -> Result<String> {
    let corrections = table4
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tables::test_data::{info, measured, report, stats};
    use crate::stats::intervals::NoInterval;
    use crate::stats::table4::table4_from_reports;

    /// The JSON of `groups` with the corrections of their Table 4.
    fn json_of(groups: &[GroupReport]) -> serde_json::Value {
        let t = table4_from_reports(groups).unwrap();
        serde_json::from_str(&groups_json(groups, &t).unwrap()).unwrap()
    }

    #[test]
    fn json_report_has_the_issue_fields() {
        let v = json_of(&[report()]);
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
            assert!(!g[k].is_null(), "{k} missing in {v}");
        }
        assert!(g.get("name").is_none(), "the name is in the label");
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
        // One group: no correction effect.
        assert_eq!(v["corrections"], serde_json::json!([]));
    }

    #[test]
    fn json_has_the_intervals_and_the_corrections() {
        let (a, b) = (stats(3.0, 0.25), stats(0.5, 0.04));
        let reps = [
            GroupReport::new(info("g", false), vec![], &a),
            GroupReport::new(info("g", true), vec![], &b),
        ];
        let v = json_of(&reps);
        assert_eq!(v["groups"][0]["drift_std_deg_per_m"], 0.75);
        assert_eq!(
            v["groups"][0]["drift_mean_ci95_deg_per_m"],
            serde_json::json!([2.75, 3.25])
        );
        assert_eq!(
            v["groups"][1]["final_err_var_ci95_deg2"],
            serde_json::json!([0.02, 0.16])
        );
        assert_eq!(v["groups"][0]["bootstrap_seed"], 14);
        // Beside an interval, its reason field is there and null.
        let g0 = v["groups"][0].as_object().unwrap();
        assert!(g0["final_err_var_ci95_na_reason"].is_null());
        assert!(g0.contains_key("drift_mean_boot_ci95_na_reason"));
        assert!(v["corrections"][0]["drift_diff_ci95_na_reason"].is_null());
        let e = measured().rows[0].correction_effect.unwrap();
        let ci = e.drift_diff_ci95_deg_per_m.unwrap();
        let c = &v["corrections"][0];
        assert_eq!(v["corrections"].as_array().unwrap().len(), 1);
        assert_eq!(c["trajectory_angle_deg"], 18.44);
        assert_eq!(c["drift_diff_deg_per_m"], 2.5);
        assert_eq!(c["p_value"].as_f64(), e.p_value);
        assert_eq!(c["welch_df"].as_f64(), e.welch_df);
        assert_eq!(c["drift_diff_ci95_deg_per_m"][1].as_f64(), Some(ci[1]));
    }

    #[test]
    fn unknown_figures_are_null_not_zero() {
        let mut g = GroupReport::new(info("g", true), vec![], &stats(-0.5, 0.08));
        g.drift_std_deg_per_m = None;
        g.drift_mean_ci95_deg_per_m = None;
        g.drift_mean_boot_ci95_deg_per_m = None;
        g.no_intervals.drift_mean = Some(NoInterval::FewerThanTwoKept);
        g.no_intervals.drift_mean_boot = Some(NoInterval::TooFewToResample);
        let v = json_of(&[g]);
        let g = v["groups"][0].as_object().unwrap();
        assert_eq!(g["drift_mean_deg_per_m"], serde_json::json!(-0.5));
        assert_eq!(g["correction"], serde_json::json!(true));
        assert!(g.contains_key("drift_std_deg_per_m") && g["drift_std_deg_per_m"].is_null());
        assert!(g["drift_mean_ci95_deg_per_m"].is_null());
        assert_eq!(g["drift_mean_ci95_na_reason"], "fewer than 2 kept runs");
        assert_eq!(
            g["drift_mean_boot_ci95_na_reason"],
            "fewer than 5 runs to resample"
        );
        assert!(g["per_run"].as_array().unwrap().is_empty());
    }
}
