//! The drift plot: the drift rate per trajectory angle, a bar without and one with the
//! correction, with error bars of the drift rate's standard deviation.

use crate::report::canvas::{Anchor, Canvas, Rgb, Stroke};
use crate::report::plot::axes::{
    add_legend, axes, format_sig, legend_width_px, no_data, Axes, AxesSpec, LegendEntry,
    LegendKind, INK, TICK_PX,
};

/// One trajectory angle of the drift plot.
#[derive(Clone, Debug, PartialEq)]
pub struct DriftBar {
    /// Trajectory angle, degrees (the category label).
    pub trajectory_angle_deg: f64,
    /// (mean, standard deviation) of the drift rate without correction over the kept runs,
    /// both deg/m, if measured; a NaN standard deviation (unknown) draws no error bar.
    pub no_correction: Option<(f64, f64)>,
    /// (mean, standard deviation) of the drift rate with correction, deg/m, if measured.
    pub with_correction: Option<(f64, f64)>,
}

/// Colour of "without correction" bars.
pub const NO_CORRECTION_COLOUR: Rgb = Rgb(221, 132, 82);
/// Colour of "with correction" bars.
pub const WITH_CORRECTION_COLOUR: Rgb = Rgb(76, 114, 176);

/// Drift rate (deg/m) per trajectory angle: for each angle, a bar without and one with
/// correction side by side, error bars of ± the drift rate's standard deviation (deg/m,
/// [`DriftBar`]), the mean printed at the bar's end.
pub fn drift_plot(groups: &[DriftBar]) -> Canvas {
    let n = groups.len().max(1) as f64;
    let ticks: Vec<(f64, String)> = groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            (
                k as f64 + 0.5,
                format!("{}°", format_sig(g.trajectory_angle_deg, 4)),
            )
        })
        .collect();
    let entries = vec![
        LegendEntry {
            label: "without correction".into(),
            colour: NO_CORRECTION_COLOUR,
            kind: LegendKind::Swatch,
        },
        LegendEntry {
            label: "with correction".into(),
            colour: WITH_CORRECTION_COLOUR,
            kind: LegendKind::Swatch,
        },
        LegendEntry {
            label: "error bar: ± std".into(),
            colour: Rgb::grey(40),
            kind: LegendKind::Line,
        },
    ];
    let mut spec = AxesSpec::new(
        "Orientation drift rate per trajectory angle",
        "trajectory angle",
        "drift rate [°/m]",
        (0.0, n),
        drift_range(groups),
    );
    spec.frame_w_px = (140.0 * n).clamp(360.0, 900.0);
    spec.x_ticks = Some(ticks);
    spec.right_extra_px = legend_width_px(&entries);
    let (mut c, ax) = axes(&spec);
    if groups.is_empty() {
        no_data(&mut c, &ax);
    }
    let (_, zero_y) = ax.map(0.0, 0.0);
    c.line(
        (ax.left, zero_y),
        (ax.right(), zero_y),
        Stroke::new(Rgb::grey(60), 1.2),
    );
    for (k, g) in groups.iter().enumerate() {
        for (side, stat, colour) in [
            (-1.0, g.no_correction, NO_CORRECTION_COLOUR),
            (1.0, g.with_correction, WITH_CORRECTION_COLOUR),
        ] {
            let Some((mean, std)) = stat else { continue };
            if !mean.is_finite() {
                continue;
            }
            let xc = k as f64 + 0.5 + side * (DRIFT_BAR_W / 2.0 + 0.02);
            draw_drift_bar(&mut c, &ax, xc, mean, error_bar_ends(mean, std), colour);
        }
    }
    add_legend(&mut c, &ax, &entries);
    c
}

/// Width of a drift bar (x units: one trajectory angle is 1 wide).
const DRIFT_BAR_W: f64 = 0.32;

/// The ends (low, high) of a drift bar's error bar, deg/m: `mean` ± `std`; None when the
/// standard deviation is unknown (not finite) or 0.
pub fn error_bar_ends(mean: f64, std: f64) -> Option<(f64, f64)> {
    (std.is_finite() && std != 0.0).then(|| (mean - std.abs(), mean + std.abs()))
}

/// The drift plot's y range: every mean and error bar end (finite means) and 0, padded.
fn drift_range(groups: &[DriftBar]) -> (f64, f64) {
    let vals = || {
        groups.iter().flat_map(|g| {
            [g.no_correction, g.with_correction]
                .into_iter()
                .flatten()
                .filter(|(m, _)| m.is_finite())
                .flat_map(|(m, s)| {
                    let (lo, hi) = error_bar_ends(m, s).unwrap_or((m, m));
                    [lo, hi]
                })
        })
    };
    let lo = vals().fold(0.0, f64::min);
    let hi = vals().fold(0.0, f64::max);
    let span = (hi - lo).max(0.5);
    let y0 = if lo < 0.0 { lo - 0.12 * span } else { 0.0 };
    (y0, hi + 0.12 * span)
}

/// One drift bar centred at `xc`, from 0 to `mean`, with its error bar from `ends.0` to
/// `ends.1` (when given) and the mean printed beyond its end.
fn draw_drift_bar(
    c: &mut Canvas,
    ax: &Axes,
    xc: f64,
    mean: f64,
    ends: Option<(f64, f64)>,
    colour: Rgb,
) {
    let (x0, y0) = ax.map(xc - DRIFT_BAR_W / 2.0, 0.0_f64.max(mean));
    let (x1, y1) = ax.map(xc + DRIFT_BAR_W / 2.0, 0.0_f64.min(mean));
    c.rect(
        x0,
        y0,
        x1 - x0,
        y1 - y0,
        Some(colour),
        Some(Stroke::new(Rgb::grey(60), 0.8)),
    );
    let (px, _) = ax.map(xc, 0.0);
    let mut label_y = ax.map(xc, mean).1;
    if let Some((lo, hi)) = ends {
        let (_, ya) = ax.map(xc, lo);
        let (_, yb) = ax.map(xc, hi);
        let st = Stroke::new(Rgb::grey(40), 1.4);
        c.line((px, ya), (px, yb), st);
        c.line((px - 6.0, ya), (px + 6.0, ya), st);
        c.line((px - 6.0, yb), (px + 6.0, yb), st);
        label_y = if mean >= 0.0 { yb } else { ya };
    }
    let ty = if mean >= 0.0 {
        label_y - 5.0
    } else {
        label_y + 5.0 + TICK_PX * 0.72
    };
    c.text(
        (px, ty),
        format!("{mean:.2}"),
        TICK_PX * 0.92,
        Anchor::Middle,
        INK,
    );
}

/// Lengths (px) of the drift plot's vertical error-bar lines, in drawing order.
#[cfg(test)]
pub(crate) fn error_bar_lengths(c: &Canvas) -> Vec<f64> {
    c.items
        .iter()
        .filter_map(|i| match i {
            crate::report::canvas::Item::Polyline { points, stroke }
                if stroke.colour == Rgb::grey(40)
                    && (stroke.width - 1.4).abs() < 1e-9
                    && points.len() == 2
                    && (points[0].0 - points[1].0).abs() < 1e-9 =>
            {
                Some((points[1].1 - points[0].1).abs())
            }
            _ => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::canvas::Item;
    use crate::report::plot::texts;
    #[test]
    fn drift_bars_have_the_right_heights() {
        let groups = [
            DriftBar {
                trajectory_angle_deg: 18.44,
                no_correction: Some((2.60, 0.22)),
                with_correction: Some((0.81, 0.47)),
            },
            DriftBar {
                trajectory_angle_deg: 90.0,
                no_correction: Some((3.79, 0.74)),
                with_correction: Some((-0.50, 0.28)),
            },
        ];
        let c = drift_plot(&groups);
        let t = texts(&c);
        for want in [
            "2.60",
            "0.81",
            "3.79",
            "-0.50",
            "18.44°",
            "90.00°",
            "drift rate [°/m]",
            "error bar: ± std",
            "with correction",
        ] {
            assert!(t.contains(&want.to_string()), "missing {want} in {t:?}");
        }
        // Bar rectangles: heights proportional to |mean|; 3.79 / 2.60.
        let bars: Vec<f64> = c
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
        assert_eq!(bars.len(), 6, "4 bars and 2 legend swatches");
        assert!((bars[2] / bars[0] - 3.79 / 2.60).abs() < 1e-9);
        assert!((bars[3] / bars[0] - 0.50 / 2.60).abs() < 1e-9);
        // Error bars: 2 std long in the axis' unit (deg/m), the px per deg/m from the first bar.
        let px_per_unit = bars[0] / 2.60;
        let err = error_bar_lengths(&c);
        assert_eq!(err.len(), 4, "{err:?}");
        for (len, std) in err.iter().zip([0.22, 0.47, 0.74, 0.28]) {
            assert!(
                (len / px_per_unit - 2.0 * std).abs() < 1e-9,
                "{len} px for std {std}"
            );
        }
        assert_eq!(error_bar_ends(1.0, 0.25), Some((0.75, 1.25)));
        assert_eq!(error_bar_ends(-1.0, -0.25), Some((-1.25, -0.75)));
        assert_eq!(error_bar_ends(1.0, f64::NAN), None);
        assert_eq!(error_bar_ends(1.0, 0.0), None);
        // An unknown std draws no error bar.
        let c = drift_plot(&[DriftBar {
            trajectory_angle_deg: 45.0,
            no_correction: Some((1.3, f64::NAN)),
            with_correction: None,
        }]);
        assert!(error_bar_lengths(&c).is_empty());
    }

    #[test]
    fn empty_input_says_no_data() {
        let d = drift_plot(&[]);
        assert!(texts(&d).contains(&"no data".to_string()));
    }
}
