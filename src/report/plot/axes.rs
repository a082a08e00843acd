//! Axes for every plot: the placed frame with its data ranges ([`Axes`], made by
//! [`axes`] from an [`AxesSpec`]), round-number ticks and their labels, the series
//! palette, legends, and the helpers the plots share (padded data ranges, lines broken at
//! NaN, the "no data" note).

use crate::report::canvas::{text_width, Anchor, Canvas, Pt, Rgb, Stroke, Text};

/// Distinct series colours (Tableau 10).
pub const PALETTE: [Rgb; 10] = [
    Rgb(31, 119, 180),
    Rgb(255, 127, 14),
    Rgb(44, 160, 44),
    Rgb(214, 39, 40),
    Rgb(148, 103, 189),
    Rgb(140, 86, 75),
    Rgb(227, 119, 194),
    Rgb(127, 127, 127),
    Rgb(188, 189, 34),
    Rgb(23, 190, 207),
];

/// The colour of series `i` (the palette repeats after 10).
pub fn series_colour(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

const TITLE_PX: f64 = 16.0;
const LABEL_PX: f64 = 14.0;
pub(super) const TICK_PX: f64 = 12.0;
const MARGIN_LEFT: f64 = 72.0;
const MARGIN_RIGHT: f64 = 24.0;
const MARGIN_TOP: f64 = 42.0;
const MARGIN_BOTTOM: f64 = 56.0;
const GRID: Rgb = Rgb::grey(225);
const FRAME: Rgb = Rgb::grey(90);
pub(super) const INK: Rgb = Rgb::grey(40);

/// What a set of axes should show. Ranges are data ranges (they are widened when empty or
/// degenerate, and for `equal_aspect`).
#[derive(Clone, Debug, PartialEq)]
pub struct AxesSpec {
    /// Title above the plot.
    pub title: String,
    /// Label under the x axis.
    pub x_label: String,
    /// Label left of the y axis (rotated).
    pub y_label: String,
    /// Data range on x.
    pub x_range: (f64, f64),
    /// Data range on y.
    pub y_range: (f64, f64),
    /// One data unit is as long on x as on y; the plot frame takes the data's shape
    /// within `frame_w_px` x `frame_h_px`.
    pub equal_aspect: bool,
    /// Plot frame width (maximum when equal_aspect), px.
    pub frame_w_px: f64,
    /// Plot frame height (maximum when equal_aspect), px.
    pub frame_h_px: f64,
    /// Extra room right of the frame (legend, colour bar), px.
    pub right_extra_px: f64,
    /// Custom x ticks (value, label) instead of automatic ones; no vertical grid then.
    pub x_ticks: Option<Vec<(f64, String)>>,
}

impl AxesSpec {
    /// A 640 x 440 px frame with automatic ticks.
    pub fn new(
        title: &str,
        x_label: &str,
        y_label: &str,
        x_range: (f64, f64),
        y_range: (f64, f64),
    ) -> AxesSpec {
        AxesSpec {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            x_range,
            y_range,
            equal_aspect: false,
            frame_w_px: 640.0,
            frame_h_px: 440.0,
            right_extra_px: 0.0,
            x_ticks: None,
        }
    }
}

/// The placed axes: frame position on the canvas and the data ranges shown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axes {
    /// Frame left edge, px.
    pub left: f64,
    /// Frame top edge, px.
    pub top: f64,
    /// Frame width, px.
    pub width: f64,
    /// Frame height, px.
    pub height: f64,
    /// Data x at the frame's left and right edges.
    pub x_range: (f64, f64),
    /// Data y at the frame's bottom and top edges.
    pub y_range: (f64, f64),
}

impl Axes {
    /// Data (x, y up) to canvas (px, y down).
    pub fn map(&self, x: f64, y: f64) -> Pt {
        let fx = (x - self.x_range.0) / (self.x_range.1 - self.x_range.0);
        let fy = (y - self.y_range.0) / (self.y_range.1 - self.y_range.0);
        (
            self.left + fx * self.width,
            self.top + (1.0 - fy) * self.height,
        )
    }

    /// Canvas px per data unit on x.
    pub fn px_per_x(&self) -> f64 {
        self.width / (self.x_range.1 - self.x_range.0)
    }

    /// Canvas px per data unit on y.
    pub fn px_per_y(&self) -> f64 {
        self.height / (self.y_range.1 - self.y_range.0)
    }

    /// The frame's right edge, px.
    pub fn right(&self) -> f64 {
        self.left + self.width
    }
}

/// A "nice" step (1, 2, 2.5 or 5 times a power of ten) near `raw`.
pub fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let nice = if m < 1.5 {
        1.0
    } else if m < 2.25 {
        2.0
    } else if m < 3.5 {
        2.5
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * p
}

/// Tick values: multiples of a nice step inside [lo, hi], about `target` of them.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if !(lo.is_finite() && hi.is_finite()) || hi - lo <= 0.0 {
        return if lo.is_finite() { vec![lo] } else { Vec::new() };
    }
    let step = nice_step((hi - lo) / target.max(1) as f64);
    let eps = step * 1e-9;
    let k0 = ((lo - eps) / step).ceil() as i64;
    let k1 = ((hi + eps) / step).floor() as i64;
    (k0..=k1).map(|k| clean(k as f64 * step)).collect()
}

/// Tick label for `v` on a grid of `step`: just enough decimals for the step.
pub fn format_tick(v: f64, step: f64) -> String {
    let mut decimals = 0usize;
    if step.is_finite() && step > 0.0 {
        while decimals < 10
            && ((step * 10f64.powi(decimals as i32)).round() - step * 10f64.powi(decimals as i32))
                .abs()
                > 1e-6
        {
            decimals += 1;
        }
    }
    let s = format!("{:.*}", decimals, v);
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// `v` with `sig` significant digits (no exponent for |v| in [1e-4, 1e6)).
pub fn format_sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return "n/a".to_string();
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let mag = v.abs().log10().floor() as i32;
    let decimals = (sig as i32 - 1 - mag).max(0) as usize;
    format!("{:.*}", decimals, v)
}

fn clean(v: f64) -> f64 {
    let r = (v * 1e9).round() / 1e9;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// Widens a degenerate or non-finite range.
fn sane_range(r: (f64, f64)) -> (f64, f64) {
    let (a, b) = if r.0 <= r.1 { r } else { (r.1, r.0) };
    if !(a.is_finite() && b.is_finite()) {
        return (0.0, 1.0);
    }
    if b - a <= 1e-12 * a.abs().max(1.0) {
        let d = (a.abs() * 0.05).max(0.5);
        return (a - d, b + d);
    }
    (a, b)
}

/// Creates a white canvas with the axes drawn (grid, frame, ticks, tick labels, axis
/// labels, title) and returns it with the placed [`Axes`] for drawing the data.
pub fn axes(spec: &AxesSpec) -> (Canvas, Axes) {
    let ax = place_axes(spec);
    let (fw, fh) = (ax.width, ax.height);
    let width = MARGIN_LEFT + fw + MARGIN_RIGHT + spec.right_extra_px.max(0.0);
    let height = MARGIN_TOP + fh + MARGIN_BOTTOM;
    let mut c = Canvas::new(width, height);
    c.background = Some(Rgb::WHITE);
    draw_x_ticks(&mut c, &ax, spec);
    draw_y_ticks(&mut c, &ax);
    c.rect(ax.left, ax.top, fw, fh, None, Some(Stroke::new(FRAME, 1.0)));
    // labels and title
    let bottom = ax.top + fh;
    c.text(
        (
            ax.left + fw / 2.0,
            bottom + 8.0 + TICK_PX + 8.0 + LABEL_PX * 0.75,
        ),
        spec.x_label.clone(),
        LABEL_PX,
        Anchor::Middle,
        INK,
    );
    c.push(
        Text::new((20.0, ax.top + fh / 2.0), spec.y_label.clone(), LABEL_PX)
            .anchor(Anchor::Middle)
            .colour(INK)
            .rotation_deg(90.0),
    );
    c.text(
        (ax.left + fw / 2.0, MARGIN_TOP - 16.0),
        spec.title.clone(),
        TITLE_PX,
        Anchor::Middle,
        Rgb::BLACK,
    );
    (c, ax)
}

/// The frame and data ranges of `spec`'s axes: ranges made usable, and with
/// `equal_aspect` widened to one scale on both axes (the frame kept within 1:3).
fn place_axes(spec: &AxesSpec) -> Axes {
    let mut xr = sane_range(spec.x_range);
    let mut yr = sane_range(spec.y_range);
    let (mut fw, mut fh) = (spec.frame_w_px.max(50.0), spec.frame_h_px.max(50.0));
    if spec.equal_aspect {
        // Keep the frame within 1:3 so a straight run still gets a readable plot.
        let (cx, cy) = ((xr.0 + xr.1) / 2.0, (yr.0 + yr.1) / 2.0);
        let (mut sx, mut sy) = (xr.1 - xr.0, yr.1 - yr.0);
        sx = sx.max(sy / 3.0);
        sy = sy.max(sx / 3.0);
        let s = (fw / sx).min(fh / sy);
        fw = sx * s;
        fh = sy * s;
        xr = (cx - sx / 2.0, cx + sx / 2.0);
        yr = (cy - sy / 2.0, cy + sy / 2.0);
    }
    Axes {
        left: MARGIN_LEFT,
        top: MARGIN_TOP,
        width: fw,
        height: fh,
        x_range: xr,
        y_range: yr,
    }
}

/// The x ticks with their labels below the frame (`spec.x_ticks`, or round numbers with
/// vertical grid lines).
fn draw_x_ticks(c: &mut Canvas, ax: &Axes, spec: &AxesSpec) {
    let (xr, yr) = (ax.x_range, ax.y_range);
    let grid = Stroke::new(GRID, 1.0);
    let tick = Stroke::new(FRAME, 1.0);
    let (bottom, right) = (ax.top + ax.height, ax.right());
    let x_ticks: Vec<(f64, String)> = match &spec.x_ticks {
        Some(t) => t.clone(),
        None => {
            let v = nice_ticks(xr.0, xr.1, (ax.width / 90.0).round().max(2.0) as usize);
            let step = if v.len() > 1 { v[1] - v[0] } else { 1.0 };
            v.into_iter().map(|x| (x, format_tick(x, step))).collect()
        }
    };
    for (x, label) in &x_ticks {
        let (px, _) = ax.map(*x, yr.0);
        if !(px >= ax.left - 0.5 && px <= right + 0.5) {
            continue;
        }
        if spec.x_ticks.is_none() {
            c.line((px, ax.top), (px, bottom), grid);
        }
        c.line((px, bottom), (px, bottom + 5.0), tick);
        c.text(
            (px, bottom + 8.0 + TICK_PX * 0.75),
            label.clone(),
            TICK_PX,
            Anchor::Middle,
            INK,
        );
    }
}

/// Round-number y ticks with horizontal grid lines and labels left of the frame.
fn draw_y_ticks(c: &mut Canvas, ax: &Axes) {
    let (xr, yr) = (ax.x_range, ax.y_range);
    let grid = Stroke::new(GRID, 1.0);
    let tick = Stroke::new(FRAME, 1.0);
    let right = ax.right();
    let yv = nice_ticks(yr.0, yr.1, (ax.height / 60.0).round().max(2.0) as usize);
    let ystep = if yv.len() > 1 { yv[1] - yv[0] } else { 1.0 };
    for y in yv {
        let (_, py) = ax.map(xr.0, y);
        c.line((ax.left, py), (right, py), grid);
        c.line((ax.left - 5.0, py), (ax.left, py), tick);
        c.text(
            (ax.left - 8.0, py + TICK_PX * 0.36),
            format_tick(y, ystep),
            TICK_PX,
            Anchor::End,
            INK,
        );
    }
}

/// How a legend entry is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LegendKind {
    /// A short line (for lines).
    Line,
    /// A filled square (for bars and areas).
    Swatch,
    /// No symbol: a grey note line.
    Note,
}

/// One legend entry.
#[derive(Clone, Debug, PartialEq)]
pub struct LegendEntry {
    /// Text.
    pub label: String,
    /// Colour.
    pub colour: Rgb,
    /// Symbol.
    pub kind: LegendKind,
}

const LEGEND_ROW: f64 = 20.0;
const LEGEND_SYMBOL: f64 = 24.0;

/// Width needed right of the frame for a legend of `entries`, px (0 when empty).
pub fn legend_width_px(entries: &[LegendEntry]) -> f64 {
    if entries.is_empty() {
        return 0.0;
    }
    let w = entries
        .iter()
        .map(|e| match e.kind {
            LegendKind::Note => text_width(&e.label, TICK_PX * 0.9) - LEGEND_SYMBOL - 6.0,
            _ => text_width(&e.label, TICK_PX),
        })
        .fold(0.0, f64::max);
    // text_width is the drawn width in every format (the font's own advances).
    16.0 + LEGEND_SYMBOL + 6.0 + w.min(300.0) + 8.0
}

/// Draws a legend right of the frame (reserve [`legend_width_px`] with
/// `AxesSpec::right_extra_px`); grows the canvas height if the legend is taller.
pub fn add_legend(canvas: &mut Canvas, axes: &Axes, entries: &[LegendEntry]) {
    let x0 = axes.right() + 16.0;
    let mut y = axes.top + 6.0;
    for e in entries {
        match e.kind {
            LegendKind::Line => canvas.line(
                (x0, y + 6.0),
                (x0 + LEGEND_SYMBOL, y + 6.0),
                Stroke::new(e.colour, 2.5),
            ),
            LegendKind::Swatch => canvas.rect(
                x0 + 6.0,
                y,
                12.0,
                12.0,
                Some(e.colour),
                Some(Stroke::new(Rgb::grey(60), 0.8)),
            ),
            LegendKind::Note => {
                canvas.text(
                    (x0, y + 10.0),
                    e.label.clone(),
                    TICK_PX * 0.9,
                    Anchor::Start,
                    Rgb::grey(100),
                );
                y += LEGEND_ROW * 0.8;
                continue;
            }
        }
        canvas.text(
            (x0 + LEGEND_SYMBOL + 6.0, y + 10.0),
            e.label.clone(),
            TICK_PX,
            Anchor::Start,
            INK,
        );
        y += LEGEND_ROW;
    }
    canvas.height = canvas.height.max(y + 10.0);
}

/// Range of finite values, padded by `pad` of the span (and at least `min_span`).
pub(super) fn padded_range(
    values: impl Iterator<Item = f64>,
    pad: f64,
    min_span: f64,
) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    let mut span = hi - lo;
    if span < min_span {
        let c = (lo + hi) / 2.0;
        lo = c - min_span / 2.0;
        hi = c + min_span / 2.0;
        span = min_span;
    }
    Some((lo - pad * span, hi + pad * span))
}

/// Splits points into runs of finite values (a NaN breaks the line).
pub(super) fn finite_runs(points: &[Pt]) -> Vec<Vec<Pt>> {
    let mut out = vec![Vec::new()];
    for &p in points {
        if p.0.is_finite() && p.1.is_finite() {
            if let Some(v) = out.last_mut() {
                v.push(p);
            }
        } else if !out.last().is_some_and(|v| v.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|v| v.len() >= 2);
    out
}

pub(super) fn no_data(c: &mut Canvas, ax: &Axes) {
    c.text(
        (ax.left + ax.width / 2.0, ax.top + ax.height / 2.0),
        "no data",
        LABEL_PX,
        Anchor::Middle,
        Rgb::grey(120),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_ticks_are_round_numbers() {
        assert_eq!(nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(nice_ticks(-0.13, 0.52, 3), vec![0.0, 0.2, 0.4]);
        assert_eq!(nice_ticks(-0.13, 0.77, 3), vec![0.0, 0.25, 0.5, 0.75]);
        assert_eq!(nice_ticks(3.0, 47.0, 4), vec![10.0, 20.0, 30.0, 40.0]);
        assert_eq!(nice_ticks(1.0, 1.0, 4), vec![1.0]);
        assert_eq!(format_tick(0.25, 0.25), "0.25");
        assert_eq!(format_tick(0.5, 0.25), "0.50");
        assert_eq!(format_tick(-0.0000001, 0.1), "0.0");
        assert_eq!(format_tick(20.0, 10.0), "20");
        assert_eq!(format_sig(0.012345, 3), "0.0123");
        assert_eq!(format_sig(18.4356, 4), "18.44");
        assert_eq!(format_sig(-1234.4, 2), "-1234");
        assert_eq!(format_sig(f64::NAN, 3), "n/a");
    }
    #[test]
    fn axes_map_flips_y_and_equal_aspect_holds() {
        let mut spec = AxesSpec::new("t", "x", "y", (0.0, 3.0), (0.0, 2.4));
        spec.equal_aspect = true;
        let (_, ax) = axes(&spec);
        assert!((ax.px_per_x() - ax.px_per_y()).abs() < 1e-9);
        let (x0, y0) = ax.map(0.0, 0.0);
        let (x1, y1) = ax.map(3.0, 2.4);
        assert!((x0 - ax.left).abs() < 1e-9 && (y0 - (ax.top + ax.height)).abs() < 1e-9);
        assert!((x1 - ax.right()).abs() < 1e-9 && (y1 - ax.top).abs() < 1e-9);
        // 3 x 2.4 in a 640 x 440 frame: width-limited? 640/3 = 213 > 440/2.4 = 183 px/m.
        assert!((ax.px_per_x() - 440.0 / 2.4).abs() < 1e-9);
        // A very flat range is widened to 1:3.
        let mut spec = AxesSpec::new("t", "x", "y", (0.0, 3.0), (0.0, 0.1));
        spec.equal_aspect = true;
        let (_, ax) = axes(&spec);
        assert!((ax.y_range.1 - ax.y_range.0 - 1.0).abs() < 1e-9);
    }
}
