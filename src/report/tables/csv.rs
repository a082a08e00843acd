//! The CSV Table 4: one row per trajectory angle, every value in full precision (the
//! shortest representation that reads back exactly), missing values as empty fields.

use crate::stats::table4::{Table4, Table4Row};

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tables::test_data::measured;
    use crate::stats::table4::paper_table4;

    #[test]
    fn csv_has_the_documented_columns() {
        let csv = table4_csv(&paper_table4());
        let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let mut want = vec!["trajectory_angle_deg".to_string()];
        for side in ["no_correction", "with_correction"] {
            for c in [
                "drift_mean_deg_per_m",
                "drift_std_deg_per_m",
                "final_err_var_deg2",
                "final_err_std_deg",
                "runs",
                "kept",
            ] {
                want.push(format!("{side}_{c}"));
            }
        }
        want.push("improvement_factor".into());
        for side in ["no_correction", "with_correction"] {
            for c in [
                "drift_mean_ci95_low_deg_per_m",
                "drift_mean_ci95_high_deg_per_m",
                "drift_mean_boot_ci95_low_deg_per_m",
                "drift_mean_boot_ci95_high_deg_per_m",
                "final_err_var_ci95_low_deg2",
                "final_err_var_ci95_high_deg2",
            ] {
                want.push(format!("{side}_{c}"));
            }
        }
        for c in [
            "drift_diff_deg_per_m",
            "drift_diff_ci95_low_deg_per_m",
            "drift_diff_ci95_high_deg_per_m",
            "p_value",
            "welch_df",
        ] {
            want.push(c.into());
        }
        assert_eq!(head, want);
        assert_eq!(csv.lines().count(), 5, "{csv}");
        for line in csv.lines() {
            assert_eq!(line.split(',').count(), want.len(), "{line}");
        }
    }

    #[test]
    fn paper_csv_has_the_printed_values_and_empty_unknowns() {
        let paper = paper_table4();
        let csv = table4_csv(&paper);
        assert!(
            csv.lines()
                .nth(4)
                .unwrap()
                .starts_with("90,3.79,,0.55,0.74,10,8,-0.5,,0.08,0.28,10,8,7.58"),
            "{csv}"
        );
        // The printed table's correction effect: the difference alone.
        assert!(csv.lines().nth(4).unwrap().ends_with(",4.29,,,,"), "{csv}");
        let mut t = paper;
        t.rows[1].with_correction = None;
        t.rows[1].correction_effect = None;
        let csv = table4_csv(&t);
        assert!(csv.lines().nth(2).unwrap().ends_with(",,,,,,,"), "{csv}");
    }

    #[test]
    fn measured_csv_has_the_drift_std_and_the_intervals_in_full() {
        let t = measured();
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
        let e = t.rows[0].correction_effect.unwrap();
        assert_eq!(field("p_value").parse::<f64>().unwrap(), e.p_value.unwrap());
        assert_eq!(
            field("welch_df").parse::<f64>().unwrap(),
            e.welch_df.unwrap()
        );
    }
}
