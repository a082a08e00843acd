//! The check's field map: the field with each sheet placement drawn as its outline,
//! filled by the colour of its error ([`field_map_plot`], from plain placements), and the
//! map of a [`CheckReport`] ([`field_map`]: each measured placement coloured by its largest
//! position error).

use crate::check::CheckReport;
use crate::model::targets::sheet::SheetSpec;
use crate::report::canvas::{text_width, Anchor, Canvas, Pt, Rgb, Stroke};
use crate::report::plot::axes::{axes, format_sig, no_data, padded_range, Axes, AxesSpec, TICK_PX};
use crate::report::plot::colour_bar::{draw_colour_bar, error_colour};
use crate::track::plane::apply_2d;
use nalgebra::{Isometry2, Vector2};

/// One sheet placement of the field map.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// Label printed in the outline (e.g. the image name).
    pub label: String,
    /// The sheet's 4 corners in floor metres.
    pub corners_m: [(f64, f64); 4],
    /// The error value coloured and printed (same unit as the tolerance); NaN = unknown.
    pub value: f64,
}

/// The field (0..field_w_m x 0..field_h_m, floor frame, equal aspect) with each sheet
/// placement drawn as its outline, filled by [`error_colour`]`(value / tol)` with its label
/// and value printed, and a colour bar from 0 to `tol`.
pub fn field_map_plot(
    field_w_m: f64,
    field_h_m: f64,
    placements: &[Placement],
    tol: f64,
    title: &str,
) -> Canvas {
    let corners = || {
        placements
            .iter()
            .flat_map(|p| p.corners_m.iter())
            .filter(|c| c.0.is_finite() && c.1.is_finite())
    };
    let fw = positive_or_one(field_w_m);
    let fh = positive_or_one(field_h_m);
    let xr = padded_range(corners().map(|c| c.0).chain([0.0, fw]), 0.04, 0.1).unwrap_or((0.0, fw));
    let yr = padded_range(corners().map(|c| c.1).chain([0.0, fh]), 0.04, 0.1).unwrap_or((0.0, fh));
    let bar_labels = colour_bar_labels(tol);
    let label_w = bar_labels
        .iter()
        .map(|l| text_width(&l.1, TICK_PX * 0.92))
        .fold(0.0, f64::max);
    let mut spec = AxesSpec::new(title, "x [m] (floor frame)", "y [m]", xr, yr);
    spec.equal_aspect = true;
    spec.frame_w_px = 680.0;
    spec.frame_h_px = 560.0;
    spec.right_extra_px = 22.0 + 16.0 + 7.0 + 1.15 * label_w + 8.0;
    let (mut c, ax) = axes(&spec);
    let (fx0, fy0) = ax.map(0.0, fh);
    let (fx1, fy1) = ax.map(fw, 0.0);
    c.rect(
        fx0,
        fy0,
        fx1 - fx0,
        fy1 - fy0,
        Some(Rgb::grey(246)),
        Some(Stroke::new(Rgb::grey(110), 1.5)),
    );
    draw_placements(&mut c, &ax, placements, tol);
    if placements.is_empty() {
        no_data(&mut c, &ax);
    }
    draw_colour_bar(&mut c, &ax, bar_labels);
    c
}

/// A field dimension, 1 m when it is not a positive number.
fn positive_or_one(v: f64) -> f64 {
    if v.is_finite() && v > 0.0 {
        v
    } else {
        1.0
    }
}

/// The colour bar's labels at 0, half and all of `tol` (two significant digits of the
/// tolerance); none when `tol` is not a positive number.
fn colour_bar_labels(tol: f64) -> Vec<(f64, String)> {
    if !(tol.is_finite() && tol > 0.0) {
        return Vec::new();
    }
    let decimals = (1 - tol.log10().floor() as i32).max(0) as usize;
    vec![
        (0.0, format!("{:.*}", decimals, 0.0)),
        (0.5, format!("{:.*}", decimals, tol / 2.0)),
        (1.0, format!(">= {:.*} (tol)", decimals, tol)),
    ]
}

/// The placements with finite corners: outlines filled by their error colour first, then
/// all labels and values, so overlapping placements keep their labels visible.
fn draw_placements(c: &mut Canvas, ax: &Axes, placements: &[Placement], tol: f64) {
    let tol_ok = tol.is_finite() && tol > 0.0;
    let mut labels = Vec::new();
    for p in placements {
        if !p
            .corners_m
            .iter()
            .all(|c| c.0.is_finite() && c.1.is_finite())
        {
            continue;
        }
        let ratio = if tol_ok { p.value / tol } else { f64::NAN };
        let poly: Vec<Pt> = p.corners_m.iter().map(|q| ax.map(q.0, q.1)).collect();
        let cx = poly.iter().map(|q| q.0).sum::<f64>() / 4.0;
        let cy = poly.iter().map(|q| q.1).sum::<f64>() / 4.0;
        c.polygon(
            poly,
            Some(error_colour(ratio)),
            Some(Stroke::new(Rgb::grey(50), 1.2)),
        );
        labels.push((cx, cy, p));
    }
    for (cx, cy, p) in labels {
        if !p.label.is_empty() {
            c.text(
                (cx, cy - 6.0),
                p.label.clone(),
                11.0,
                Anchor::Middle,
                Rgb::grey(20),
            );
        }
        c.text(
            (cx, cy + 12.0),
            format_sig(p.value, 3),
            13.0,
            Anchor::Middle,
            Rgb::BLACK,
        );
    }
}

/// The field map: each measured placement's sheet outline (floor frame) coloured by its
/// largest position error.
pub fn field_map(report: &CheckReport, sheet: &SheetSpec, field_m: (f64, f64)) -> Canvas {
    let placements: Vec<Placement> = report
        .images
        .iter()
        .filter_map(|i| {
            let [x, y, yaw] = i.sheet_pose?;
            let t = Isometry2::new(Vector2::new(x, y), yaw.to_radians());
            let (w, h) = (sheet.width_m, sheet.height_m);
            let label = std::path::Path::new(&i.image)
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            Some(Placement {
                label,
                corners_m: [
                    apply_2d(&t, (0.0, 0.0)),
                    apply_2d(&t, (w, 0.0)),
                    apply_2d(&t, (w, h)),
                    apply_2d(&t, (0.0, h)),
                ],
                value: i.errors.as_ref()?.pos_err_max_m * 1000.0,
            })
        })
        .collect();
    field_map_plot(
        field_m.0,
        field_m.1,
        &placements,
        report.overall.tol_m * 1000.0,
        "Largest marker position error per sheet placement (mm)",
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::canvas::Item;
    use crate::report::plot::texts;
    #[test]
    fn field_map_colours_by_error() {
        assert_eq!(error_colour(0.0), Rgb(26, 152, 80));
        assert_eq!(error_colour(0.5), Rgb(254, 224, 84));
        assert_eq!(error_colour(1.0), Rgb(215, 38, 38));
        assert_eq!(error_colour(3.0), Rgb(215, 38, 38));
        let sheet = |x: f64, v: f64, l: &str| Placement {
            label: l.into(),
            corners_m: [(x, 0.2), (x + 0.841, 0.2), (x + 0.841, 1.389), (x, 1.389)],
            value: v,
        };
        let c = field_map_plot(
            3.0,
            2.4,
            &[sheet(0.1, 0.001, "a.png"), sheet(2.0, 0.05, "b.png")],
            0.04,
            "map",
        );
        let fills: Vec<Rgb> = c
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Polygon {
                    fill: Some(f),
                    stroke: Some(s),
                    ..
                } if s.colour == Rgb::grey(50) => Some(*f),
                _ => None,
            })
            .collect();
        assert_eq!(fills, vec![error_colour(0.025), Rgb(215, 38, 38)]);
        let t = texts(&c);
        assert!(
            t.contains(&"0.00100".to_string())
                && t.contains(&"0.0500".to_string())
                && t.contains(&"b.png".to_string())
        );
        assert!(
            t.contains(&">= 0.040 (tol)".to_string()) && t.contains(&"0.020".to_string()),
            "{t:?}"
        );
    }

    #[test]
    fn empty_input_says_no_data() {
        let f = field_map_plot(3.0, 2.4, &[], 0.04, "f");
        assert!(texts(&f).contains(&"no data".to_string()));
    }
}
