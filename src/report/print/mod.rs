//! Printable documents as [`Canvas`] pages in millimetres (origin top-left, y down, as on
//! the page): ArUco marker grids at exact size and orientation, a ruler-checkable scale
//! bar and captions. The board and sheet commands compose their pages from these helpers.
//!
//! Markers are drawn as one even-odd path per colour whose rings are the outline of the
//! union of the cells, so adjacent cells never show seams (see `crate::report::canvas`). All cell
//! corners come from one shared lattice of points, so cells tile exactly.
//!
//! Files: this one composes the pages ([`board_page`], [`sheet_page`]) with the scale bar
//! and captions; `marker.rs` holds the marker geometry (corners, cells, the outline of
//! their union). May use `model` (the board and sheet layouts).

mod marker;
#[cfg(test)]
mod tests;

pub use marker::{add_marker, marker_cells, marker_corners, marker_outline};

use crate::model::targets::board::BoardLayout;
use crate::model::targets::sheet::SheetSpec;
use crate::report::canvas::{text_width, Anchor, Canvas, Pt, Rgb, Stroke, Text};
use anyhow::{bail, Result};

/// Height of the scale bar drawn by [`add_scale_bar`], mm (labels extend below it).
pub const SCALE_BAR_HEIGHT_MM: f64 = 4.0;
/// Length of one alternating segment of the scale bar, mm.
pub const SCALE_BAR_SEGMENT_MM: f64 = 10.0;

/// Converts a point of a sheet frame (origin bottom-left, y up, metres) into page
/// millimetres (origin top-left, y down) for a sheet `sheet_height_m` tall.
pub fn sheet_to_page_mm(p_m: (f64, f64), sheet_height_m: f64) -> Pt {
    (p_m.0 * 1000.0, (sheet_height_m - p_m.1) * 1000.0)
}

/// Adds a scale bar whose zero mark is at `origin_mm` (left end, top edge of the bar):
/// alternating black and white [`SCALE_BAR_SEGMENT_MM`] segments over `length_mm`, a
/// 1 mm ruler over the first segment, tick marks with labels in mm below every segment
/// boundary, and "mm" at the right end. Returns the page y (mm) of the lowest drawn part.
pub fn add_scale_bar(canvas: &mut Canvas, origin_mm: Pt, length_mm: f64) -> Result<f64> {
    if !(length_mm.is_finite() && length_mm > 0.0) {
        bail!("scale bar length must be positive, got {length_mm} mm");
    }
    if !(origin_mm.0.is_finite() && origin_mm.1.is_finite()) {
        bail!("scale bar origin must be finite");
    }
    let (x0, y0) = origin_mm;
    let h = SCALE_BAR_HEIGHT_MM;
    let thin = Stroke::new(Rgb::BLACK, 0.15);
    // Black segments first, then the outline, so the outline is never covered.
    let nseg = (length_mm / SCALE_BAR_SEGMENT_MM - 1e-9).ceil().max(1.0) as usize;
    for k in (0..nseg).step_by(2) {
        let a = k as f64 * SCALE_BAR_SEGMENT_MM;
        let b = ((k + 1) as f64 * SCALE_BAR_SEGMENT_MM).min(length_mm);
        canvas.rect(x0 + a, y0, b - a, h, Some(Rgb::BLACK), None);
    }
    canvas.rect(x0, y0, length_mm, h, None, Some(thin));
    // 1 mm ruler above the first segment (5 mm tick longer).
    let ruler_end = SCALE_BAR_SEGMENT_MM.min(length_mm);
    let mut mm = 0.0;
    while mm <= ruler_end + 1e-9 {
        let len = if (mm as i64) % 5 == 0 { 1.5 } else { 0.8 };
        canvas.line((x0 + mm, y0 - len), (x0 + mm, y0), thin);
        mm += 1.0;
    }
    // Ticks and labels below.
    let label_size = 2.5;
    let tick = 1.5;
    let mut marks: Vec<f64> = (0..=nseg)
        .map(|k| k as f64 * SCALE_BAR_SEGMENT_MM)
        .filter(|&m| m < length_mm - 1e-9)
        .collect();
    marks.push(length_mm);
    for &m in &marks {
        canvas.line((x0 + m, y0 + h), (x0 + m, y0 + h + tick), thin);
        canvas.text(
            (x0 + m, y0 + h + tick + label_size),
            fmt_mm(m),
            label_size,
            Anchor::Middle,
            Rgb::BLACK,
        );
    }
    canvas.text(
        (
            x0 + length_mm + 1.0 + text_width(&fmt_mm(length_mm), label_size) / 2.0,
            y0 + h + tick + label_size,
        ),
        "mm",
        label_size,
        Anchor::Start,
        Rgb::BLACK,
    );
    Ok(y0 + h + tick + label_size * 1.25)
}

/// Adds a caption in black of `size_mm` (in the canvas font, DejaVu Sans), one page line
/// per `\n`-separated line (line spacing 1.25 x size), the first baseline at `pos_mm`.
/// Returns the page y (mm) of the last line's descender.
pub fn add_caption(
    canvas: &mut Canvas,
    pos_mm: Pt,
    text: &str,
    size_mm: f64,
    anchor: Anchor,
) -> f64 {
    let mut y = pos_mm.1;
    for (i, line) in text.lines().enumerate() {
        if i > 0 {
            y += 1.25 * size_mm;
        }
        if !line.trim().is_empty() {
            canvas.push(Text::new((pos_mm.0, y), line, size_mm).anchor(anchor));
        }
    }
    y + 0.25 * size_mm
}

fn fmt_mm(v: f64) -> String {
    if (v - v.round()).abs() < 1e-6 {
        format!("{}", v.round() as i64)
    } else {
        format!("{v:.1}")
    }
}

/// The printable board at 1:1 in millimetres: squares and markers exactly as detected,
/// a paper margin, a caption naming the board and a scale bar to check the print.
pub fn board_page(layout: &BoardLayout, margin_mm: f64) -> Result<Canvas> {
    let s = &layout.spec;
    let (w_m, h_m) = s.size_m();
    let (w, h) = (w_m * 1000.0, h_m * 1000.0);
    let caption_h = 24.0;
    let mut c = Canvas::new(w + 2.0 * margin_mm, h + 2.0 * margin_mm + caption_h);
    c.background = Some(Rgb::WHITE);
    let (ox, oy) = (margin_mm, margin_mm);
    let sq = s.square_m * 1000.0;
    let ink = if s.inverted { Rgb::WHITE } else { Rgb::BLACK };
    if s.inverted {
        c.rect(ox, oy, w, h, Some(Rgb::BLACK), None);
    }
    for j in 0..s.squares_y {
        for i in 0..s.squares_x {
            if layout.square_marker[(j * s.squares_x + i) as usize] < 0 {
                c.rect(
                    ox + i as f64 * sq,
                    oy + j as f64 * sq,
                    sq,
                    sq,
                    Some(ink),
                    None,
                );
            }
        }
    }
    let m = s.marker_m * 1000.0;
    for mk in &layout.markers {
        let centre = (
            ox + mk.top_left_m.0 * 1000.0 + 0.5 * m,
            oy + mk.top_left_m.1 * 1000.0 + 0.5 * m,
        );
        add_marker(&mut c, &mk.bits, centre, m, 0.0, s.inverted)?;
    }
    let text = format!(
        "omnitrack ChArUco board: {}, {} x {} squares of {:.1} mm, markers {:.1} mm{}{}\nprint at 100 % (no scaling); check the scale bar with a ruler",
        s.dictionary,
        s.squares_x,
        s.squares_y,
        sq,
        m,
        if s.inverted { ", inverted" } else { "" },
        if s.legacy_pattern { ", legacy pattern" } else { "" }
    );
    let y = oy + h + 6.0;
    add_caption(&mut c, (ox, y), &text, 3.5, Anchor::Start);
    add_scale_bar(&mut c, (ox, y + 9.0), 100.0_f64.min(w))?;
    Ok(c)
}

/// The printable sheet at 1:1 in millimetres, with the sheet name, the dictionary and
/// a scale bar, and each marker's id and size printed beside it.
pub fn sheet_page(sheet: &SheetSpec) -> Result<Canvas> {
    let dict = crate::model::targets::dictionary::dictionary_by_name(&sheet.dictionary)?;
    let (w, h) = (sheet.width_m * 1000.0, sheet.height_m * 1000.0);
    let mut c = Canvas::new(w, h);
    c.background = Some(Rgb::WHITE);
    c.rect(
        0.5,
        0.5,
        w - 1.0,
        h - 1.0,
        None,
        Some(Stroke::new(crate::report::canvas::Rgb::grey(180), 0.3)),
    );
    for m in &sheet.markers {
        let bits = crate::model::targets::dictionary::marker_bits(&dict, m.id)?;
        let centre = sheet_to_page_mm((m.x_m, m.y_m), sheet.height_m);
        add_marker(&mut c, &bits, centre, m.size_m * 1000.0, m.yaw_deg, false)?;
        let label = format!(
            "id {}  {:.0} mm  {:+.1}°",
            m.id,
            m.size_m * 1000.0,
            m.yaw_deg
        );
        c.text(
            (centre.0, centre.1 + 0.5 * m.size_m * 1000.0 * 1.42 + 8.0),
            &label,
            6.0,
            Anchor::Middle,
            Rgb::grey(90),
        );
    }
    let top = 20.0;
    let text = format!(
        "{} ({}, {:.0} x {:.0} mm)\nprint at 100 % (no scaling); check the scale bar with a ruler; origin = bottom-left corner",
        sheet.name, sheet.dictionary, w, h
    );
    add_caption(&mut c, (20.0, top), &text, 7.0, Anchor::Start);
    add_scale_bar(&mut c, (20.0, top + 16.0), 200.0_f64.min(w - 40.0))?;
    Ok(c)
}
