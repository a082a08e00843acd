//! The plots of a statistics run (`omnitrack process`), shaped from its results: per group,
//! the trajectories of P and the heading against the distance travelled along the measured
//! path, with their file names; over all groups, the drift plot's bars. Only data shaping
//! (copying, the cumulative distance along a path, grouping by angle): every statistic
//! comes from `stats`.

use crate::model::trajectory::PoseSample;
use crate::report::canvas::Canvas;
use crate::report::plot::{drift_plot, heading_plot, trajectory_plot, DriftBar, TrajectorySeries};
use crate::stats::group_report::GroupReport;
use std::path::Path;

/// One run of a group for the plots: its name as given in the manifest and its measured
/// samples, in frame order.
pub type PlotRun<'a> = (&'a str, &'a [PoseSample]);

/// The drift plot's bars: per trajectory angle (groups within 0.01 deg share one), the
/// mean drift rate of each correction setting with its error bar, the standard deviation
/// of the drift rate (deg/m, NaN when unknown: no error bar), ascending angle.
pub fn drift_bars(groups: &[GroupReport]) -> Vec<DriftBar> {
    let mut bars: Vec<DriftBar> = Vec::new();
    for g in groups {
        let i = match bars
            .iter()
            .position(|b| (b.trajectory_angle_deg - g.trajectory_angle_deg).abs() < 0.01)
        {
            Some(i) => i,
            None => {
                bars.push(DriftBar {
                    trajectory_angle_deg: g.trajectory_angle_deg,
                    no_correction: None,
                    with_correction: None,
                });
                bars.len() - 1
            }
        };
        let v = Some((
            g.drift_mean_deg_per_m,
            g.drift_std_deg_per_m.unwrap_or(f64::NAN),
        ));
        if g.correction {
            bars[i].with_correction = v;
        } else {
            bars[i].no_correction = v;
        }
    }
    bars.sort_by(|a, b| a.trajectory_angle_deg.total_cmp(&b.trajectory_angle_deg));
    bars
}

/// A run's name for legends: its file stem.
pub fn run_label(name: &str) -> String {
    Path::new(name)
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default()
}

/// The heading (deg) against the distance travelled (m) along the measured path: one
/// point per sample after the first, at the summed length of the steps up to it.
pub fn heading_against_distance(samples: &[PoseSample]) -> Vec<(f64, f64)> {
    let mut d = 0.0;
    let mut pts = Vec::with_capacity(samples.len());
    for w in samples.windows(2) {
        d += (w[1].x_p - w[0].x_p).hypot(w[1].y_p - w[0].y_p);
        pts.push((d, w[1].phi_deg));
    }
    pts
}

/// A group's trajectory plot (the paths of P with heading ticks) and heading plot (phi
/// against the distance travelled), one series per run labelled by [`run_label`].
pub fn group_plots(g: &GroupReport, runs: &[PlotRun]) -> (Canvas, Canvas) {
    let series: Vec<TrajectorySeries> = runs
        .iter()
        .map(|(name, samples)| TrajectorySeries {
            label: run_label(name),
            points: samples.iter().map(|s| (s.x_p, s.y_p, s.phi_deg)).collect(),
        })
        .collect();
    let trajectories = trajectory_plot(&series, &format!("Point P, {}", g.label));
    let heading: Vec<(String, Vec<(f64, f64)>)> = runs
        .iter()
        .map(|(name, samples)| (run_label(name), heading_against_distance(samples)))
        .collect();
    let heading = heading_plot(&heading, &format!("Heading against distance, {}", g.label));
    (trajectories, heading)
}

/// A file-name stem a person would type: the ASCII letters, digits, `-` and `_` of
/// `text`, every run of other characters one `_`, none at either end; "group" when
/// nothing is left.
fn file_stem(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
            s.push(c);
        } else if !s.ends_with('_') {
            s.push('_');
        }
    }
    let s = s.trim_matches('_');
    if s.is_empty() {
        "group".to_string()
    } else {
        s.to_string()
    }
}

/// The file-name stem of each group's plots (`trajectories_<stem>.svg`,
/// `heading_<stem>.svg`): the group's manifest name when given ("a18_nc"), else its label
/// ("18_44_deg_no_correction"), made typable (ASCII letters, digits, `-` and `_` kept,
/// every run of other characters one `_`); a stem that an earlier group already has gets
/// `_2`, `_3`... so no plot overwrites another.
pub fn plot_file_stems(groups: &[GroupReport]) -> Vec<String> {
    let mut stems: Vec<String> = Vec::with_capacity(groups.len());
    for g in groups {
        let base = file_stem(g.name.as_deref().unwrap_or(&g.label));
        let mut stem = base.clone();
        let mut k = 1;
        while stems.contains(&stem) {
            k += 1;
            stem = format!("{base}_{k}");
        }
        stems.push(stem);
    }
    stems
}

/// Every plot of a statistics run with its file name, in writing order: per group (with
/// its runs, same order as `groups`) `trajectories_<stem>.svg` and `heading_<stem>.svg`
/// (stems by [`plot_file_stems`]), then `drift.svg` of [`drift_bars`].
pub fn results_plots(groups: &[GroupReport], runs: &[Vec<PlotRun>]) -> Vec<(String, Canvas)> {
    let mut out = Vec::with_capacity(2 * groups.len() + 1);
    for ((g, runs), stem) in groups.iter().zip(runs).zip(plot_file_stems(groups)) {
        let (trajectories, heading) = group_plots(g, runs);
        out.push((format!("trajectories_{stem}.svg"), trajectories));
        out.push((format!("heading_{stem}.svg"), heading));
    }
    out.push(("drift.svg".to_string(), drift_plot(&drift_bars(groups))));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::canvas::Item;
    use crate::report::plot::{error_bar_lengths, NO_CORRECTION_COLOUR, WITH_CORRECTION_COLOUR};
    use crate::stats::group_report::GroupInfo;
    use crate::stats::{group_stats, RunStats};

    /// A 2 m run with drift rate `drift` (deg/m): delta_final = 2 x drift.
    fn run(drift: f64) -> RunStats {
        RunStats {
            samples: 100,
            start_frames: [0, 5],
            end_frames: [90, 99],
            p_start_m: [0.0, 0.0],
            p_end_m: [2.0, 0.0],
            phi_start_deg: 0.0,
            phi_end_deg: 2.0 * drift,
            path_length_m: 2.0,
            delta_final_deg: 2.0 * drift,
            drift_deg_per_m: drift,
            drift_slope_deg_per_m: drift,
            obtained_angle_deg: 45.0,
            expected_angle_deg: 45.0,
            angle_error_deg: 0.0,
            duration_s: 20.0,
            mean_speed_m_s: Some(0.1),
            expected_speed_m_s: None,
            phi_start_se_deg: None,
            phi_end_se_deg: None,
            path_length_se_m: None,
            drift_se_deg_per_m: None,
        }
    }

    fn group(correction: bool, drifts: &[f64]) -> GroupReport {
        let runs: Vec<RunStats> = drifts.iter().map(|&d| run(d)).collect();
        let stats = group_stats(&runs, 1, 1).unwrap();
        let info = GroupInfo {
            label: format!("45 deg, {correction}"),
            name: None,
            trajectory_angle_deg: 45.0,
            expected_angle_deg: 45.0,
            expected_speed_m_s: None,
            correction,
            drives: None,
        };
        let named = runs
            .into_iter()
            .enumerate()
            .map(|(i, r)| (format!("r{i}.csv"), r))
            .collect();
        GroupReport::new(info, named, &stats)
    }

    /// drift.svg's error bars are the drift rate's standard deviation (deg/m) on its deg/m
    /// axis, not the final orientation error's (deg), which on 2 m runs is twice as long.
    #[test]
    fn drift_plot_error_bars_are_the_drift_rate_std() {
        let groups = [
            group(false, &[1.0, 1.2, 1.4, 1.1, 1.6, 1.3]),
            group(true, &[0.5, 0.55, 0.7, 0.6, 0.8, 0.65]),
        ];
        let bars = drift_bars(&groups);
        assert_eq!(bars.len(), 1);
        let c = drift_plot(&bars);
        let heights: Vec<f64> = c
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Polygon {
                    rings,
                    fill: Some(f),
                    ..
                } if *f == NO_CORRECTION_COLOUR || *f == WITH_CORRECTION_COLOUR => {
                    Some(rings[0][2].1 - rings[0][0].1)
                }
                _ => None,
            })
            .collect();
        let err = error_bar_lengths(&c);
        assert_eq!(err.len(), 2, "{err:?}");
        for (k, g) in groups.iter().enumerate() {
            let px_per_unit = heights[k] / g.drift_mean_deg_per_m;
            let len = err[k] / px_per_unit;
            let std = g.drift_std_deg_per_m.unwrap();
            assert!(
                (len - 2.0 * std).abs() < 1e-9,
                "bar {len} for drift std {std}"
            );
            // The runs are 2 m long: the final error's std is twice the drift rate's.
            assert!((g.final_err_std_deg - 2.0 * std).abs() < 1e-12);
        }
    }

    fn named(name: Option<&str>, correction: bool) -> GroupReport {
        let mut g = group(correction, &[1.0, 1.2, 1.4, 1.1]);
        g.name = name.map(str::to_string);
        g.label = match name {
            Some(n) => format!("{n} (18.44 deg, no correction)"),
            None => "18.44 deg, no correction".to_string(),
        };
        g
    }

    #[test]
    fn plot_file_names_are_short_and_unique() {
        let groups = [
            named(Some("a18_nc"), false),
            named(None, false),
            named(Some("a18_nc"), true),
            named(Some("../x y"), true),
            named(Some("°"), true),
        ];
        assert_eq!(
            plot_file_stems(&groups),
            [
                "a18_nc",
                "18_44_deg_no_correction",
                "a18_nc_2",
                "x_y",
                "group"
            ]
        );
        let runs: Vec<Vec<PlotRun>> = groups.iter().map(|_| Vec::new()).collect();
        let names: Vec<String> = results_plots(&groups[..1], &runs[..1])
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        assert_eq!(
            names,
            ["trajectories_a18_nc.svg", "heading_a18_nc.svg", "drift.svg"]
        );
    }

    #[test]
    fn heading_is_plotted_against_the_distance_along_the_path() {
        let s = |x: f64, y: f64, phi: f64| PoseSample {
            frame: 0,
            time_s: 0.0,
            x_p: x,
            y_p: y,
            phi_deg: phi,
            residual_mm: 0.0,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        };
        let pts = heading_against_distance(&[s(0.0, 0.0, 1.0), s(0.3, 0.4, 2.0), s(0.3, 1.4, 3.0)]);
        assert_eq!(pts, [(0.5, 2.0), (1.5, 3.0)]);
        assert!(heading_against_distance(&[s(0.0, 0.0, 1.0)]).is_empty());
        assert_eq!(run_label("runs/a18_nc_01.csv"), "a18_nc_01");
    }
}
