//! Fixtures of the table writers' tests: tables and group reports with known figures.

use crate::model::kinematics::DriveSpeeds;
use crate::stats::group_report::{GroupInfo, GroupReport};
use crate::stats::table4::{table4_from_groups, Table4};
use crate::stats::RunStats;

pub(super) use crate::stats::table4::tests::stats;

/// Cells of the markdown table's data rows.
pub(super) fn md_rows(md: &str) -> Vec<Vec<String>> {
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

/// The paper's Table 4 as printed: angle, δ (no, with), σ² (no, with), σ (no, with).
pub(super) const PRINTED: [[&str; 7]; 4] = [
    ["18.44", "2.60", "0.81", "0.05", "0.22", "0.22", "0.47"],
    ["45", "1.30", "0.65", "0.29", "0.19", "0.54", "0.43"],
    ["71.56", "3.02", "0.04", "0.67", "0.25", "0.82", "0.50"],
    ["90", "3.79", "-0.50", "0.55", "0.08", "0.74", "0.28"],
];

/// A measured Table 4 of one row (18.44 deg): drift 3 deg/m without, 0.5 with correction.
pub(super) fn measured() -> Table4 {
    let (a, b) = (stats(3.0, 0.25), stats(0.5, 0.04));
    table4_from_groups(&[(18.44, false, &a), (18.44, true, &b)]).unwrap()
}

/// A group's information at 18.44 deg without drive speeds.
pub(super) fn info(label: &str, correction: bool) -> GroupInfo {
    GroupInfo {
        label: label.into(),
        name: None,
        trajectory_angle_deg: 18.44,
        expected_angle_deg: 18.44,
        expected_speed_m_s: None,
        correction,
        drives: None,
    }
}

/// A group of 10 identical runs (runs/r0.csv ... runs/r9.csv) with drive speeds; runs 0
/// and 9 dropped.
pub(super) fn report() -> GroupReport {
    let info = GroupInfo {
        label: "18.44 deg, no correction".into(),
        name: None,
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
