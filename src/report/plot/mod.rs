//! Plots, as [`Canvas`](crate::report::canvas::Canvas)es (user unit = CSS pixel; write with `WriteOptions::screen(2.0)`
//! for a sharp PNG). The builders take plain data and draw it; the adapters shape
//! omnitrack's results into that data and compute no statistic.
//!
//! Builders, one plot a file:
//! - `axes.rs`: the axes every plot draws on ([`axes`], [`AxesSpec`], [`Axes`],
//!   [`nice_ticks`], [`add_legend`]), public for other plots;
//! - `trajectory.rs`: [`trajectory_plot`], paths of point P in the floor frame with
//!   heading ticks (the paper's Fig. 6), several runs overlaid;
//! - `heading.rs`: [`heading_plot`], phi against distance travelled;
//! - `drift.rs`: [`drift_plot`], drift rate per trajectory angle without and with
//!   correction;
//! - `field_map.rs`: [`field_map_plot`], sheet placements on the field coloured by their
//!   error, and [`field_map`], that map of the check's report;
//! - `colour_bar.rs`: [`error_colour`] and the colour bar of the maps.
//!
//! Adapters: `results.rs` ([`results_plots`]: the plots `omnitrack process` writes, with
//! their file names, from the group reports and the runs' samples) and [`field_map`].
//!
//! Plot coordinates are x right, y up; the canvas' y points down and [`Axes::map`] flips.
//! May use `model`, `stats` (its result types), `track` (plane geometry) and `check`.

mod axes;
mod colour_bar;
mod drift;
mod field_map;
mod heading;
mod results;
mod trajectory;

pub use axes::{
    add_legend, axes, format_sig, format_tick, legend_width_px, nice_step, nice_ticks,
    series_colour, Axes, AxesSpec, LegendEntry, LegendKind, PALETTE,
};
pub(crate) use colour_bar::draw_colour_bar;
pub use colour_bar::error_colour;
#[cfg(test)]
pub(crate) use drift::error_bar_lengths;
pub use drift::{
    drift_plot, error_bar_ends, DriftBar, NO_CORRECTION_COLOUR, WITH_CORRECTION_COLOUR,
};
pub use field_map::{field_map, field_map_plot, Placement};
pub use heading::heading_plot;
pub use results::{
    drift_bars, group_plots, heading_against_distance, plot_file_stems, results_plots, run_label,
    PlotRun,
};
pub use trajectory::{trajectory_plot, TrajectorySeries};

#[cfg(test)]
use crate::report::canvas::Canvas;

/// The texts drawn on a canvas, in drawing order.
#[cfg(test)]
fn texts(c: &Canvas) -> Vec<String> {
    c.items
        .iter()
        .filter_map(|i| match i {
            crate::report::canvas::Item::Text(t) => Some(t.text.clone()),
            _ => None,
        })
        .collect()
}
