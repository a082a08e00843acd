//! The stand's uncertainty map (`omnitrack uncertainty --out`): the field coloured by the
//! standard uncertainty of a measured position, contour lines at a quarter, half and three
//! quarters of its largest value (marching squares over the grid), the field's outline, a
//! colour bar in mm and the position and heading uncertainties printed at the centre and
//! the corners.

use crate::report::canvas::{Anchor, Canvas, Rgb, Stroke};
use crate::report::plot::{axes, draw_colour_bar, error_colour, format_sig, AxesSpec};
use crate::track::field::FieldUncertainty;

/// The map: each grid point's cell filled by [`error_colour`] of sigma_xy_mm over the
/// largest one (green to red), the field outlined, the colour bar labelled 0, half and
/// the largest sigma (mm), and "sigma_xy mm / sigma_phi deg" printed at the grid points
/// nearest to the field's centre and corners.
pub fn uncertainty_map(u: &FieldUncertainty) -> Canvas {
    let (fw, fh) = u.field_m;
    let max = u.max_sigma_xy_mm;
    let title = format!(
        "Standard uncertainty of a measured position (mm; heading up to {} deg)",
        format_sig(u.max_sigma_phi_deg, 2)
    );
    let labels: Vec<(f64, String)> = [0.0, 0.5, 1.0]
        .iter()
        .map(|&f| (f, format!("{} mm", format_sig(f * max, 2))))
        .collect();
    let mut spec = AxesSpec::new(
        &title,
        "x [m] (floor frame)",
        "y [m]",
        (-0.05 * fw, 1.05 * fw),
        (-0.05 * fh, 1.05 * fh),
    );
    spec.equal_aspect = true;
    spec.frame_w_px = 680.0;
    spec.frame_h_px = 560.0;
    spec.right_extra_px = 110.0;
    let (mut c, ax) = axes(&spec);
    let (nx, ny) = u.grid;
    let (dx, dy) = (fw / (nx.max(2) - 1) as f64, fh / (ny.max(2) - 1) as f64);
    for p in &u.points {
        let (x0, x1) = ((p.x_m - 0.5 * dx).max(0.0), (p.x_m + 0.5 * dx).min(fw));
        let (y0, y1) = ((p.y_m - 0.5 * dy).max(0.0), (p.y_m + 0.5 * dy).min(fh));
        let (a, b) = (ax.map(x0, y1), ax.map(x1, y0));
        let ratio = if max > 0.0 { p.sigma_xy_mm / max } else { 0.0 };
        // A cell overlaps its neighbours by a pixel so no background shows between them.
        c.rect(
            a.0,
            a.1,
            b.0 - a.0 + 1.0,
            b.1 - a.1 + 1.0,
            Some(error_colour(ratio)),
            None,
        );
    }
    let sigmas: Vec<f64> = u.points.iter().map(|p| p.sigma_xy_mm).collect();
    if sigmas.len() == nx * ny && nx >= 2 && ny >= 2 {
        for frac in [0.25, 0.5, 0.75] {
            for (a, b) in contour_segments(&sigmas, nx, ny, frac * max) {
                let m = |g: (f64, f64)| ax.map(g.0 * dx, g.1 * dy);
                c.line(m(a), m(b), Stroke::new(Rgb::grey(40), 1.0));
            }
        }
    }
    let (o0, o1) = (ax.map(0.0, fh), ax.map(fw, 0.0));
    c.rect(
        o0.0,
        o0.1,
        o1.0 - o0.0,
        o1.1 - o0.1,
        None,
        Some(Stroke::new(Rgb::grey(30), 2.0)),
    );
    for (x, y) in [(0.5, 0.5), (0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
        let Some(p) = nearest(u, (x * fw, y * fh)) else {
            continue;
        };
        let (px, py) = ax.map(p.x_m, p.y_m);
        // Labels kept inside the field: shifted towards its centre at the edges.
        let shift = |f: f64, span: f64| (0.5 - f) * span;
        let pos = (px + shift(x, 90.0), py - shift(y, 36.0) - 10.0);
        c.circle((px, py), 3.0, Some(Rgb::grey(20)), None);
        c.text(
            pos,
            format!(
                "{} mm / {} deg",
                format_sig(p.sigma_xy_mm, 2),
                format_sig(p.sigma_phi_deg, 2)
            ),
            12.0,
            Anchor::Middle,
            Rgb::grey(10),
        );
    }
    draw_colour_bar(&mut c, &ax, labels);
    c
}

/// The line segments where a field sampled on an `nx` x `ny` grid (row by row) crosses
/// `level`, by marching squares with linear interpolation along the cell edges; points in
/// grid units (column, row). A saddle cell joins its crossings in edge order.
pub fn contour_segments(
    v: &[f64],
    nx: usize,
    ny: usize,
    level: f64,
) -> Vec<((f64, f64), (f64, f64))> {
    let at = |i: usize, j: usize| v[j * nx + i];
    let mut out = Vec::new();
    for j in 0..ny.saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            // Corners counter-clockwise from (i, j); edge k runs from corner k to k + 1.
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let mut cross = Vec::with_capacity(4);
            for k in 0..4 {
                let (p, q) = (c[k], c[(k + 1) % 4]);
                let (a, b) = (at(p.0, p.1), at(q.0, q.1));
                if (a < level) != (b < level) {
                    let t = (level - a) / (b - a);
                    cross.push((
                        p.0 as f64 + t * (q.0 as f64 - p.0 as f64),
                        p.1 as f64 + t * (q.1 as f64 - p.1 as f64),
                    ));
                }
            }
            for pair in cross.chunks_exact(2) {
                out.push((pair[0], pair[1]));
            }
        }
    }
    out
}

/// The grid point nearest to `q` (m).
fn nearest(u: &FieldUncertainty, q: (f64, f64)) -> Option<&crate::track::field::FieldPoint> {
    u.points.iter().min_by(|a, b| {
        let d = |p: &crate::track::field::FieldPoint| (p.x_m - q.0).hypot(p.y_m - q.1);
        d(a).total_cmp(&d(b))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::canvas::Item;
    use crate::track::field::FieldPoint;

    #[test]
    fn contours_of_a_linear_field_are_straight_at_the_level() {
        // v = column + 0.5 row on a 5 x 4 grid: the level 2 line runs from (2, 0) to (0.5, 3).
        let (nx, ny) = (5, 4);
        let v: Vec<f64> = (0..ny)
            .flat_map(|j| (0..nx).map(move |i| i as f64 + 0.5 * j as f64))
            .collect();
        let segs = contour_segments(&v, nx, ny, 2.0);
        assert!(!segs.is_empty());
        for (a, b) in &segs {
            for p in [a, b] {
                assert!(
                    (p.0 + 0.5 * p.1 - 2.0).abs() < 1e-12,
                    "{p:?} not on the level"
                );
            }
        }
        let ends: Vec<f64> = segs.iter().flat_map(|(a, b)| [a.1, b.1]).collect();
        assert!(ends.contains(&0.0) && ends.contains(&3.0));
        assert!(contour_segments(&v, nx, ny, 100.0).is_empty());
    }

    #[test]
    fn map_has_outline_colour_bar_and_labels_in_mm_and_deg() {
        let points: Vec<FieldPoint> = (0..3)
            .flat_map(|j| {
                (0..4).map(move |i| FieldPoint {
                    x_m: i as f64,
                    y_m: 1.2 * j as f64,
                    sigma_xy_mm: 0.5 + 0.1 * (i + j) as f64,
                    sigma_phi_deg: 0.01,
                })
            })
            .collect();
        let u = FieldUncertainty {
            method: "linear".into(),
            field_m: (3.0, 2.4),
            grid: (4, 3),
            max_sigma_xy_mm: 1.0,
            max_sigma_phi_deg: 0.01,
            points,
            unseen_points: 0,
            centre: None,
        };
        let c = uncertainty_map(&u);
        let texts: Vec<String> = c
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Text(t) => Some(t.text.clone()),
                _ => None,
            })
            .collect();
        // The colour bar: 0, half and the largest sigma.
        for l in ["0 mm", "0.50 mm", "1.0 mm"] {
            assert!(texts.iter().any(|t| t == l), "{l}: {texts:?}");
        }
        // Centre (nearest grid point (1, 1.2)): 0.5 + 0.2 mm; the far corner 1 mm.
        assert!(
            texts.iter().any(|t| t == "0.70 mm / 0.010 deg"),
            "{texts:?}"
        );
        assert!(texts.iter().any(|t| t == "1.0 mm / 0.010 deg"), "{texts:?}");
        assert!(texts.iter().any(|t| t.contains("heading up to 0.010 deg")));
        let svg = c.to_svg("px");
        assert!(svg.contains("<svg"));
    }
}
