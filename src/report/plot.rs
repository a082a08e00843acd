//! Plot builders on top of `crate::report::canvas`: data in, [`Canvas`] out (user unit = CSS pixel;
//! write with `WriteOptions::screen(2.0)` for a sharp PNG). They depend on no other
//! omnitrack module.
//!
//! - [`trajectory_plot`]: paths of point P in the floor frame with heading ticks (the
//!   paper's Fig. 6), several runs overlaid;
//! - [`heading_plot`]: phi against distance travelled;
//! - [`drift_plot`]: drift rate per trajectory angle without and with correction;
//! - [`field_map`]: sheet placements on the field coloured by their error.
//!
//! The axes helper ([`axes`], [`nice_ticks`], [`add_legend`]) is public for other plots.
//! Plot coordinates are x right, y up; the canvas' y points down and [`Axes::map`] flips.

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
const TICK_PX: f64 = 12.0;
const MARGIN_LEFT: f64 = 72.0;
const MARGIN_RIGHT: f64 = 24.0;
const MARGIN_TOP: f64 = 42.0;
const MARGIN_BOTTOM: f64 = 56.0;
const GRID: Rgb = Rgb::grey(225);
const FRAME: Rgb = Rgb::grey(90);
const INK: Rgb = Rgb::grey(40);

/// A trajectory of point P: floor-frame positions and headings.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectorySeries {
    /// Legend label.
    pub label: String,
    /// (x_m, y_m, phi_deg) per measured frame, in order.
    pub points: Vec<(f64, f64, f64)>,
}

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
fn padded_range(values: impl Iterator<Item = f64>, pad: f64, min_span: f64) -> Option<(f64, f64)> {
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
fn finite_runs(points: &[Pt]) -> Vec<Vec<Pt>> {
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

fn no_data(c: &mut Canvas, ax: &Axes) {
    c.text(
        (ax.left + ax.width / 2.0, ax.top + ax.height / 2.0),
        "no data",
        LABEL_PX,
        Anchor::Middle,
        Rgb::grey(120),
    );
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

/// The field (0..field_w_m x 0..field_h_m, floor frame, equal aspect) with each sheet
/// placement drawn as its outline, filled by [`error_colour`]`(value / tol)` with its label
/// and value printed, and a colour bar from 0 to `tol`.
pub fn field_map(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::canvas::Item;

    fn texts(c: &Canvas) -> Vec<String> {
        c.items
            .iter()
            .filter_map(|i| match i {
                Item::Text(t) => Some(t.text.clone()),
                _ => None,
            })
            .collect()
    }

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
        let h = heading_plot(&[("a".into(), vec![])], "h");
        assert!(texts(&h).contains(&"no data".to_string()));
        let d = drift_plot(&[]);
        assert!(texts(&d).contains(&"no data".to_string()));
        let f = field_map(3.0, 2.4, &[], 0.04, "f");
        assert!(texts(&f).contains(&"no data".to_string()));
    }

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
        let c = field_map(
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
}
