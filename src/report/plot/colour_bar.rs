//! The error colour scale (green, yellow, red up to a tolerance) and its colour bar beside
//! a map's axes, shared by the field map and the uncertainty map.

use crate::report::canvas::{Anchor, Canvas, Rgb, Stroke};
use crate::report::plot::axes::{Axes, INK, TICK_PX};

/// Error colour for `ratio` = value / tolerance: green at 0, yellow at 0.5, red at 1 and
/// above; grey when unknown (NaN).
pub fn error_colour(ratio: f64) -> Rgb {
    const GREEN: Rgb = Rgb(26, 152, 80);
    const YELLOW: Rgb = Rgb(254, 224, 84);
    const RED: Rgb = Rgb(215, 38, 38);
    if ratio.is_nan() {
        return Rgb::grey(190);
    }
    let r = ratio.max(0.0);
    if r <= 0.5 {
        GREEN.lerp(YELLOW, r / 0.5)
    } else {
        YELLOW.lerp(RED, (r - 0.5) / 0.5)
    }
}

/// The colour bar right of the axes: 0 at the bottom, the tolerance at the top, with
/// `labels` at their fractions of it.
pub(crate) fn draw_colour_bar(c: &mut Canvas, ax: &Axes, labels: Vec<(f64, String)>) {
    let (bx, bw) = (ax.right() + 22.0, 16.0);
    let (bt, bh) = (ax.top + 10.0, (ax.height - 20.0).clamp(60.0, 320.0));
    let steps = 48;
    for k in 0..steps {
        let f0 = k as f64 / steps as f64;
        let y_lo = bt + bh * (1.0 - f0);
        // Each step overlaps the next by a pixel so no background shows between them.
        let y_hi = (bt + bh * (1.0 - (k + 1) as f64 / steps as f64) - 1.0).max(bt);
        c.rect(
            bx,
            y_hi,
            bw,
            y_lo - y_hi,
            Some(error_colour(f0 + 0.5 / steps as f64)),
            None,
        );
    }
    c.rect(bx, bt, bw, bh, None, Some(Stroke::new(Rgb::grey(60), 1.0)));
    for (f, s) in labels {
        let y = bt + bh * (1.0 - f);
        c.line(
            (bx + bw, y),
            (bx + bw + 4.0, y),
            Stroke::new(Rgb::grey(60), 1.0),
        );
        c.text(
            (bx + bw + 7.0, y + 4.0),
            s,
            TICK_PX * 0.92,
            Anchor::Start,
            INK,
        );
    }
}
