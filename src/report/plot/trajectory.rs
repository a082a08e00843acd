//! The trajectory plot: paths of point P in the floor frame with heading ticks (the
//! paper's Fig. 6), several runs overlaid.

use crate::report::canvas::{Canvas, Pt, Rgb, Stroke};
use crate::report::plot::axes::{
    add_legend, axes, finite_runs, format_tick, legend_width_px, nice_step, no_data, padded_range,
    series_colour, Axes, AxesSpec, LegendEntry, LegendKind,
};

/// A trajectory of point P: floor-frame positions and headings.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectorySeries {
    /// Legend label.
    pub label: String,
    /// (x_m, y_m, phi_deg) per measured frame, in order.
    pub points: Vec<(f64, f64, f64)>,
}

/// Heading tick length, px.
const HEADING_TICK_PX: f64 = 14.0;
/// Nominal distance between heading ticks, m.
const HEADING_TICK_M: f64 = 0.1;

/// Paths of point P (x_p, y_p in metres, floor frame, equal aspect) with heading ticks:
/// short segments in the body's +y direction (angle phi + 90 deg) every 0.1 m of travel
/// (sparser when the longest run would need more than ~150), a filled dot at the start and an
/// open one at the end; runs overlaid in distinct colours with a legend (the paper's Fig. 6).
pub fn trajectory_plot(runs: &[TrajectorySeries], title: &str) -> Canvas {
    let all = || {
        runs.iter()
            .flat_map(|r| r.points.iter().filter(|p| finite_xy(p)))
    };
    let xr = padded_range(all().map(|p| p.0), 0.06, 0.2).unwrap_or((0.0, 1.0));
    let yr = padded_range(all().map(|p| p.1), 0.06, 0.2).unwrap_or((0.0, 1.0));
    let spacing = heading_tick_spacing(runs);
    let entries = trajectory_legend(runs, spacing);
    let mut spec = AxesSpec::new(title, "x_p [m]", "y_p [m]", xr, yr);
    spec.equal_aspect = true;
    spec.frame_w_px = 680.0;
    spec.frame_h_px = 560.0;
    spec.right_extra_px = legend_width_px(&entries);
    let (mut c, ax) = axes(&spec);
    if all().next().is_none() {
        no_data(&mut c, &ax);
    }
    for (i, run) in runs.iter().enumerate() {
        draw_trajectory(&mut c, &ax, run, series_colour(i), spacing);
    }
    add_legend(&mut c, &ax, &entries);
    c
}

/// Whether a trajectory point has a finite position.
fn finite_xy(p: &(f64, f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

/// One heading tick spacing (m) for all runs: 0.1 m, sparser when the longest run would
/// need more than 150 ticks.
fn heading_tick_spacing(runs: &[TrajectorySeries]) -> f64 {
    let longest = runs
        .iter()
        .map(|r| {
            let good: Vec<_> = r.points.iter().filter(|p| finite_xy(p)).collect();
            good.windows(2)
                .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    HEADING_TICK_M.max(nice_step(longest / 150.0))
}

/// The trajectory plot's legend: one line per run, then notes on the dots and ticks.
fn trajectory_legend(runs: &[TrajectorySeries], spacing: f64) -> Vec<LegendEntry> {
    let mut entries: Vec<LegendEntry> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| LegendEntry {
            label: r.label.clone(),
            colour: series_colour(i),
            kind: LegendKind::Line,
        })
        .collect();
    if !runs.is_empty() {
        for note in [
            "filled dot: start, open: end".to_string(),
            format!(
                "ticks: heading (body +y), every {} m",
                format_tick(spacing, spacing)
            ),
        ] {
            entries.push(LegendEntry {
                label: note,
                colour: Rgb::grey(100),
                kind: LegendKind::Note,
            });
        }
    }
    entries
}

/// One run of the trajectory plot: its path (broken where a position is not finite),
/// heading ticks every `spacing` m, a filled dot at the start and an open one at the end.
fn draw_trajectory(c: &mut Canvas, ax: &Axes, run: &TrajectorySeries, colour: Rgb, spacing: f64) {
    let pts: Vec<Pt> = run
        .points
        .iter()
        .map(|p| {
            if finite_xy(p) {
                ax.map(p.0, p.1)
            } else {
                (f64::NAN, f64::NAN)
            }
        })
        .collect();
    for seg in finite_runs(&pts) {
        c.polyline(seg, Stroke::new(colour, 1.8));
    }
    heading_ticks(c, ax, run, colour, spacing);
    let fin: Vec<&(f64, f64, f64)> = run.points.iter().filter(|p| finite_xy(p)).collect();
    if let (Some(a), Some(b)) = (fin.first(), fin.last()) {
        c.circle(ax.map(a.0, a.1), 4.0, Some(colour), None);
        c.circle(
            ax.map(b.0, b.1),
            4.0,
            Some(Rgb::WHITE),
            Some(Stroke::new(colour, 1.8)),
        );
    }
}

/// Heading ticks along the arc length of the run's points with finite position and
/// heading: one at the start, then every `spacing` m, interpolated between points.
fn heading_ticks(c: &mut Canvas, ax: &Axes, run: &TrajectorySeries, colour: Rgb, spacing: f64) {
    let good: Vec<(f64, f64, f64)> = run
        .points
        .iter()
        .filter(|p| finite_xy(p) && p.2.is_finite())
        .copied()
        .collect();
    let Some(first) = good.first() else { return };
    let mut tick_at = |x: f64, y: f64, phi_deg: f64| {
        let a = phi_deg.to_radians();
        // Body +y in the floor frame is (-sin phi, cos phi); canvas y is flipped.
        let (dx, dy) = (-a.sin(), -a.cos());
        let p = ax.map(x, y);
        c.line(
            p,
            (p.0 + dx * HEADING_TICK_PX, p.1 + dy * HEADING_TICK_PX),
            Stroke::new(colour, 1.2),
        );
    };
    tick_at(first.0, first.1, first.2);
    let mut next = spacing;
    let mut s = 0.0;
    for w in good.windows(2) {
        let d = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
        while d > 0.0 && s + d >= next - 1e-9 {
            let f = (next - s) / d;
            tick_at(
                w[0].0 + f * (w[1].0 - w[0].0),
                w[0].1 + f * (w[1].1 - w[0].1),
                w[0].2 + f * (w[1].2 - w[0].2),
            );
            next += spacing;
        }
        s += d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::canvas::Item;
    use crate::report::plot::texts;
    #[test]
    fn trajectory_heading_ticks_point_along_body_y() {
        // A straight 1 m run along floor x with phi = 0: body +y is floor +y, so the ticks
        // point up on the canvas (negative canvas y). Ticks at 0, 0.1, ..., 1.0 m = 11.
        let pts: Vec<(f64, f64, f64)> = (0..=100).map(|k| (k as f64 * 0.01, 0.5, 0.0)).collect();
        let c = trajectory_plot(
            &[TrajectorySeries {
                label: "run 1".into(),
                points: pts,
            }],
            "Fig. 6",
        );
        let colour = series_colour(0);
        let ticks: Vec<(Pt, Pt)> = c
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Polyline { points, stroke }
                    if stroke.colour == colour && points.len() == 2 && stroke.width < 1.5 =>
                {
                    Some((points[0], points[1]))
                }
                _ => None,
            })
            .collect();
        assert_eq!(ticks.len(), 11);
        for (a, b) in &ticks {
            assert!((a.0 - b.0).abs() < 1e-9, "tick not vertical");
            assert!(
                (a.1 - b.1 - HEADING_TICK_PX).abs() < 1e-9,
                "tick not pointing up"
            );
        }
        // Equally spaced along x (0.1 m each).
        let dx = ticks[1].0 .0 - ticks[0].0 .0;
        assert!(dx > 0.0 && (ticks[10].0 .0 - ticks[0].0 .0 - 10.0 * dx).abs() < 1e-6);
        assert!(texts(&c).contains(&"run 1".to_string()));
        // phi = 90: body +y is floor -x, ticks point left.
        let pts: Vec<(f64, f64, f64)> = (0..=20).map(|k| (0.0, k as f64 * 0.01, 90.0)).collect();
        let c = trajectory_plot(
            &[TrajectorySeries {
                label: "a".into(),
                points: pts,
            }],
            "t",
        );
        let t = c
            .items
            .iter()
            .find_map(|i| match i {
                Item::Polyline { points, stroke }
                    if stroke.colour == colour && points.len() == 2 && stroke.width < 1.5 =>
                {
                    Some((points[0], points[1]))
                }
                _ => None,
            })
            .unwrap();
        assert!((t.0 .0 - t.1 .0 - HEADING_TICK_PX).abs() < 1e-9 && (t.0 .1 - t.1 .1).abs() < 1e-9);
    }

    #[test]
    fn empty_and_nan_inputs_do_not_panic() {
        let c = trajectory_plot(&[], "empty");
        assert!(texts(&c).contains(&"no data".to_string()));
        let c = trajectory_plot(
            &[TrajectorySeries {
                label: "nan".into(),
                points: vec![
                    (f64::NAN, 0.0, 0.0),
                    (0.0, 0.0, 0.0),
                    (0.1, 0.0, f64::NAN),
                    (0.2, 0.0, 0.0),
                ],
            }],
            "t",
        );
        assert!(!c.to_svg("px").contains("NaN"));
    }
}
