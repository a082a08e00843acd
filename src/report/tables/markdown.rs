//! The Markdown tables: Table 4 in the paper's layout (with the intervals and the
//! correction's test for a measured table), the comparison of a measured Table 4 with the
//! ground truth, and the per-run table of `omnitrack stats --per-run`.

use crate::model::manifest::fmt_angle_deg;
use crate::report::tables::cells::{
    effect_cells, fmt2, fmt_p, fmt_signed, value_cells, CellStyle, DASH, NOT_AVAILABLE,
};
use crate::stats::group_report::GroupReport;
use crate::stats::table4::{Table4, Table4Cell, Table4Comparison};
use std::fmt::Write as _;

/// The footnote of a measured Table 4: what the intervals are.
const INTERVALS_NOTE: &str = "±: half-width of the 95 % confidence interval of δ, the trimmed mean of the n runs: \
Student t with h − 1 degrees of freedom over the h kept runs, standard error s_w √n / h from the winsorized standard deviation s_w \
(Tukey–McLaughlin; a plain t interval over the kept runs alone would be too narrow). \
[a, b] after σ²: 95 % confidence interval of the trimmed variance, the variance of the kept runs expected for groups of n runs \
(σ² · m / q(0.975), σ² · m / q(0.025), with m and q the mean and quantiles of σ²'s distribution for normal runs trimmed alike, by simulation; \
chi-square with h − 1 degrees of freedom when nothing is trimmed). Δδ: δ without minus with correction \
± the half-width of its 95 % Welch–Satterthwaite interval; p: two-sided p-value of Welch's t-test of equal δ (Yuen's form for trimmed means). \
n/a (reason): no interval, and why. Bootstrap intervals of δ (groups of 5 or more runs) are in table4.json and table4.csv.";

/// Markdown Table 4 in the paper's layout: one row per trajectory angle, each quantity
/// without and with correction side by side, then the improvement factor and the run
/// counts; 2 decimals; a legend below. A measured table (not printed figures) shows δ as
/// `mean ± half-width` of its t interval and σ² with its interval, adds the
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
        let mut cells = value_cells(r, &style).to_vec();
        cells.extend([runs(r.no_correction), runs(r.with_correction)]);
        if measured {
            cells.extend(effect_cells(r, &style));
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

/// Markdown comparison of a measured Table 4 with a ground-truth one (the simulated
/// stand, compared by [`crate::stats::table4::compare_table4`]): one row per trajectory
/// angle, each value as "measured / truth / difference" with 3 decimals, then the
/// largest absolute differences per quantity.
pub fn table4_comparison_markdown(c: &Table4Comparison) -> String {
    let mut s = String::new();
    s.push_str("Each cell: measured / truth / difference (measured - truth).\n\n");
    s.push_str("| Trajectory angle [°] | δ [°/m] no correction | δ [°/m] with correction | σ² [°²] no correction | σ² [°²] with correction | σ [°] no correction | σ [°] with correction |\n");
    s.push_str("|---:|---:|---:|---:|---:|---:|---:|\n");
    let show = |v: Option<f64>| v.map(|v| format!("{v:.3}")).unwrap_or_else(|| DASH.into());
    for r in &c.rows {
        let mut cells = vec![fmt_angle_deg(r.trajectory_angle_deg)];
        for f in r.figures.iter().flatten() {
            let diff = f
                .diff
                .map(|d| fmt_signed(d, 3))
                .unwrap_or_else(|| DASH.into());
            cells.push(format!(
                "{} / {} / {}",
                show(f.measured),
                show(f.truth),
                diff
            ));
        }
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    let _ = writeln!(
        s,
        "\nLargest |difference|: δ {} °/m, σ² {} °², σ {} °.",
        show(c.max_abs_diff[0]),
        show(c.max_abs_diff[1]),
        show(c.max_abs_diff[2])
    );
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tables::test_data::{md_rows, measured, report, stats, PRINTED};
    use crate::stats::intervals::{NoInterval, NoIntervals};
    use crate::stats::table4::{compare_table4, paper_table4, table4_from_groups};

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
    fn measured_markdown_shows_intervals_and_the_test() {
        let md = table4_markdown(&measured());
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
        g.no_intervals = NoIntervals::all(NoInterval::FewerThanTwoKept);
        let t = table4_from_groups(&[(45.0, false, &g), (45.0, true, &stats(0.5, 0.04))]).unwrap();
        let rows = md_rows(&table4_markdown(&t));
        assert_eq!(rows[0][1], "1.00 ± n/a (fewer than 2 kept runs)");
        assert_eq!(rows[0][3], "0.10 [n/a (fewer than 2 kept runs)]");
        // ddof 1 with one kept run: no sample variance, so no Welch test either.
        assert_eq!(rows[0][10], "0.50 ± n/a (fewer than 2 kept runs)");
        assert_eq!(rows[0][11], "n/a (fewer than 2 kept runs)");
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
        let md = table4_comparison_markdown(&compare_table4(&measured, &truth));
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
}
