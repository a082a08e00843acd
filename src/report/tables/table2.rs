//! Table 2 of the paper: the check of measured groups' obtained trajectory angle against
//! the expected one (Markdown), and the kinematics' exact angles beside the paper's
//! printed ones (`omnitrack kinematics --table2`).

use crate::model::kinematics::{forward, TABLE2};
use crate::report::tables::cells::{fmt2, fmt_signed, DASH};
use crate::stats::group_report::GroupReport;
use std::fmt::Write as _;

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
        let diff = g.angle_difference_deg();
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
    s.push_str("\nThe exact angles, atan(1/3) = 18.43495 and atan(3) = 71.56505 deg, round to 18.43 and 71.57: the paper's 18.44 and 71.56 are each 0.005 off in their last digit.\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tables::test_data::{md_rows, report};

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
