//! The heading plot: phi against the distance travelled, one line per run.

use crate::report::canvas::{Canvas, Pt, Stroke};
use crate::report::plot::axes::{
    add_legend, axes, finite_runs, legend_width_px, no_data, padded_range, series_colour, AxesSpec,
    LegendEntry, LegendKind,
};

/// Heading phi (deg) against distance travelled (m), one line per series with a legend.
pub fn heading_plot(series: &[(String, Vec<(f64, f64)>)], title: &str) -> Canvas {
    let all = || {
        series
            .iter()
            .flat_map(|s| s.1.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let xr = padded_range(all().map(|p| p.0).chain([0.0]), 0.02, 0.1).unwrap_or((0.0, 1.0));
    let yr = padded_range(all().map(|p| p.1), 0.08, 1.0).unwrap_or((-1.0, 1.0));
    let entries: Vec<LegendEntry> = series
        .iter()
        .enumerate()
        .map(|(i, s)| LegendEntry {
            label: s.0.clone(),
            colour: series_colour(i),
            kind: LegendKind::Line,
        })
        .collect();
    let mut spec = AxesSpec::new(title, "distance travelled [m]", "phi [°]", xr, yr);
    spec.right_extra_px = legend_width_px(&entries);
    let (mut c, ax) = axes(&spec);
    if all().next().is_none() {
        no_data(&mut c, &ax);
    }
    for (i, (_, pts)) in series.iter().enumerate() {
        let mapped: Vec<Pt> = pts
            .iter()
            .map(|p| {
                if p.0.is_finite() && p.1.is_finite() {
                    ax.map(p.0, p.1)
                } else {
                    (f64::NAN, f64::NAN)
                }
            })
            .collect();
        for seg in finite_runs(&mapped) {
            c.polyline(seg, Stroke::new(series_colour(i), 1.8));
        }
    }
    add_legend(&mut c, &ax, &entries);
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::texts;
    #[test]
    fn empty_input_says_no_data() {
        let h = heading_plot(&[("a".into(), vec![])], "h");
        assert!(texts(&h).contains(&"no data".to_string()));
    }
}
