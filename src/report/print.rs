//! Printable documents as [`Canvas`] pages in millimetres (origin top-left, y down, as on
//! the page): ArUco marker grids at exact size and orientation, a ruler-checkable scale
//! bar and captions. The board and sheet commands compose their pages from these helpers.
//!
//! Markers are drawn as one even-odd path per colour whose rings are the outline of the
//! union of the cells, so adjacent cells never show seams (see `crate::report::canvas`). All cell
//! corners come from one shared lattice of points, so cells tile exactly.

use crate::model::targets::board::BoardLayout;
use crate::model::targets::sheet::SheetSpec;
use crate::report::canvas::{text_width, Anchor, Canvas, Pt, Rgb, Stroke, Text};
use anyhow::{bail, Result};
use std::collections::BTreeMap;

/// Height of the scale bar drawn by [`add_scale_bar`], mm (labels extend below it).
pub const SCALE_BAR_HEIGHT_MM: f64 = 4.0;
/// Length of one alternating segment of the scale bar, mm.
pub const SCALE_BAR_SEGMENT_MM: f64 = 10.0;

/// Converts a point of a sheet frame (origin bottom-left, y up, metres) into page
/// millimetres (origin top-left, y down) for a sheet `sheet_height_m` tall.
pub fn sheet_to_page_mm(p_m: (f64, f64), sheet_height_m: f64) -> Pt {
    (p_m.0 * 1000.0, (sheet_height_m - p_m.1) * 1000.0)
}

/// The four outer corners of a marker's black square on the page, in OpenCV order as
/// printed (0 top-left, 1 top-right, 2 bottom-right, 3 bottom-left of the marker image),
/// for a marker of `size_mm` centred at `centre_mm`, rotated counter-clockwise on the page
/// (as viewed) by `rotation_deg`.
pub fn marker_corners(centre_mm: Pt, size_mm: f64, rotation_deg: f64) -> [Pt; 4] {
    let h = size_mm / 2.0;
    let f = placement(centre_mm, rotation_deg);
    [f(-h, -h), f(h, -h), f(h, h), f(-h, h)]
}

/// The cells of a marker that are printed black, one 4-corner polygon per cell (corners
/// clockwise as viewed), for a marker of `size_mm` (outer edge of the black border)
/// centred at `centre_mm` and rotated counter-clockwise on the page by `rotation_deg`.
///
/// `bits` is the FULL marker grid including the black border (true = black), row 0 the
/// marker image's top row, column 0 its left column; it must be square. With `inverted`
/// the printed colours are swapped: the cells returned are those whose bit is false.
/// Adjacent cells share bit-identical corner coordinates, so they tile without gaps.
/// For drawing, prefer [`add_marker`], which merges the cells into one seamless outline.
pub fn marker_cells(
    bits: &[Vec<bool>],
    centre_mm: Pt,
    size_mm: f64,
    rotation_deg: f64,
    inverted: bool,
) -> Result<Vec<Vec<Pt>>> {
    let n = check_grid(bits, size_mm, centre_mm, rotation_deg)?;
    let lat = lattice(n, centre_mm, size_mm, rotation_deg);
    let at = |i: usize, j: usize| lat[j * (n + 1) + i];
    let mut cells = Vec::new();
    for (r, row) in bits.iter().enumerate() {
        for (c, &b) in row.iter().enumerate() {
            if b != inverted {
                cells.push(vec![at(c, r), at(c + 1, r), at(c + 1, r + 1), at(c, r + 1)]);
            }
        }
    }
    Ok(cells)
}

/// The outline of the union of the cells whose bit equals `value`, as closed rings for an
/// even-odd fill (outer boundaries clockwise as viewed, holes counter-clockwise; collinear
/// vertices removed). Same grid and placement conventions as [`marker_cells`].
pub fn marker_outline(
    bits: &[Vec<bool>],
    centre_mm: Pt,
    size_mm: f64,
    rotation_deg: f64,
    value: bool,
) -> Result<Vec<Vec<Pt>>> {
    let n = check_grid(bits, size_mm, centre_mm, rotation_deg)?;
    let lat = lattice(n, centre_mm, size_mm, rotation_deg);
    let rings = grid_outline(bits, value);
    Ok(rings
        .into_iter()
        .map(|ring| {
            ring.into_iter()
                .map(|(i, j)| lat[j * (n + 1) + i])
                .collect()
        })
        .collect())
}

/// Draws a marker on `canvas` (see [`marker_cells`] for the arguments). Not inverted: the
/// black cells as one black path. Inverted: a black square of `size_mm` with the cells
/// whose bit is true painted white on it as one path (as on an inverted ChArUco board,
/// where the marker sits on a black square).
pub fn add_marker(
    canvas: &mut Canvas,
    bits: &[Vec<bool>],
    centre_mm: Pt,
    size_mm: f64,
    rotation_deg: f64,
    inverted: bool,
) -> Result<()> {
    let rings = marker_outline(bits, centre_mm, size_mm, rotation_deg, true)?;
    if inverted {
        let sq = marker_corners(centre_mm, size_mm, rotation_deg).to_vec();
        canvas.polygon(sq, Some(Rgb::BLACK), None);
        if !rings.is_empty() {
            canvas.rings(rings, Some(Rgb::WHITE), None);
        }
    } else if !rings.is_empty() {
        canvas.rings(rings, Some(Rgb::BLACK), None);
    }
    Ok(())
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

/// Validates the grid and placement; returns the grid size.
fn check_grid(bits: &[Vec<bool>], size_mm: f64, centre_mm: Pt, rotation_deg: f64) -> Result<usize> {
    let n = bits.len();
    if n == 0 {
        bail!("marker grid is empty");
    }
    if let Some((r, row)) = bits.iter().enumerate().find(|(_, row)| row.len() != n) {
        bail!(
            "marker grid is not square: {n} rows but row {r} has {} cells",
            row.len()
        );
    }
    if !(size_mm.is_finite() && size_mm > 0.0) {
        bail!("marker size must be positive, got {size_mm} mm");
    }
    if !(centre_mm.0.is_finite() && centre_mm.1.is_finite() && rotation_deg.is_finite()) {
        bail!("marker centre and rotation must be finite");
    }
    Ok(n)
}

/// Maps marker-image coordinates (u right, v down from the centre, mm) to the page.
fn placement(centre_mm: Pt, rotation_deg: f64) -> impl Fn(f64, f64) -> Pt {
    // Exact quarter turns avoid 6e-17 noise in the cosine.
    let q = rotation_deg / 90.0;
    let (c, s) = if (q - q.round()).abs() < 1e-12 {
        match (q.round() as i64).rem_euclid(4) {
            0 => (1.0, 0.0),
            1 => (0.0, 1.0),
            2 => (-1.0, 0.0),
            _ => (0.0, -1.0),
        }
    } else {
        let a = rotation_deg.to_radians();
        (a.cos(), a.sin())
    };
    // y-down page: counter-clockwise as viewed is [[c, s], [-s, c]].
    move |u: f64, v: f64| (centre_mm.0 + c * u + s * v, centre_mm.1 - s * u + c * v)
}

/// The (n + 1)^2 cell corner points, index j * (n + 1) + i for column line i, row line j.
fn lattice(n: usize, centre_mm: Pt, size_mm: f64, rotation_deg: f64) -> Vec<Pt> {
    let f = placement(centre_mm, rotation_deg);
    let cell = size_mm / n as f64;
    let h = size_mm / 2.0;
    let mut pts = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            pts.push(f(-h + i as f64 * cell, -h + j as f64 * cell));
        }
    }
    pts
}

/// Boundary rings (lattice indices (i = column line, j = row line)) of the cells equal to
/// `value`, each directed with the region on its right as viewed on a y-down page.
fn grid_outline(bits: &[Vec<bool>], value: bool) -> Vec<Vec<(usize, usize)>> {
    let n = bits.len();
    let inside = |r: isize, c: isize| {
        r >= 0
            && c >= 0
            && (r as usize) < n
            && (c as usize) < n
            && bits[r as usize][c as usize] == value
    };
    let mut out: BTreeMap<(usize, usize), Vec<(usize, usize)>> = BTreeMap::new();
    let mut add = |a: (usize, usize), b: (usize, usize)| out.entry(a).or_default().push(b);
    for r in 0..n {
        for c in 0..n {
            if !inside(r as isize, c as isize) {
                continue;
            }
            let (ri, ci) = (r as isize, c as isize);
            if !inside(ri - 1, ci) {
                add((c, r), (c + 1, r));
            }
            if !inside(ri, ci + 1) {
                add((c + 1, r), (c + 1, r + 1));
            }
            if !inside(ri + 1, ci) {
                add((c + 1, r + 1), (c, r + 1));
            }
            if !inside(ri, ci - 1) {
                add((c, r + 1), (c, r));
            }
        }
    }
    let mut rings = Vec::new();
    while let Some((&start, _)) = out.iter().find(|(_, v)| !v.is_empty()) {
        let mut ring = vec![start];
        let mut cur = start;
        // In-degree equals out-degree at every vertex, so the walk returns to `start`.
        while let Some(next) = out.get_mut(&cur).and_then(|v| v.pop()) {
            if next == start {
                break;
            }
            ring.push(next);
            cur = next;
        }
        rings.push(simplify(ring));
    }
    rings
}

/// Removes vertices where the ring goes straight on.
fn simplify(ring: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    let m = ring.len();
    if m < 4 {
        return ring;
    }
    let dir = |a: (usize, usize), b: (usize, usize)| {
        (
            (b.0 as isize - a.0 as isize).signum(),
            (b.1 as isize - a.1 as isize).signum(),
        )
    };
    (0..m)
        .filter(|&k| {
            let prev = ring[(k + m - 1) % m];
            let next = ring[(k + 1) % m];
            dir(prev, ring[k]) != dir(ring[k], next)
        })
        .map(|k| ring[k])
        .collect()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::canvas::Item;
    use std::path::Path;

    /// Signed shoelace area on a y-down page: positive for clockwise as viewed.
    fn signed_area(ring: &[Pt]) -> f64 {
        let m = ring.len();
        (0..m)
            .map(|k| {
                let (a, b) = (ring[k], ring[(k + 1) % m]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum::<f64>()
            / 2.0
    }

    /// A 6 x 6 grid: black border, 4 x 4 inner pattern with 6 white cells (so 30 black),
    /// several of them touching only diagonally (a pinch vertex in the outline).
    fn grid6() -> Vec<Vec<bool>> {
        let inner = [
            [false, true, true, true],
            [true, false, true, false],
            [true, true, false, true],
            [false, true, false, true],
        ];
        let mut g = vec![vec![true; 6]; 6];
        for r in 0..4 {
            for c in 0..4 {
                g[r + 1][c + 1] = inner[r][c];
            }
        }
        g
    }

    fn black_count(g: &[Vec<bool>]) -> usize {
        g.iter().flatten().filter(|&&b| b).count()
    }

    #[test]
    fn cells_and_outline_areas_match_black_count() {
        let g = grid6();
        assert_eq!(black_count(&g), 30);
        let size = 60.0; // 10 mm cells
        for rot in [0.0, 90.0, 30.0, -135.0] {
            let cells = marker_cells(&g, (100.0, 80.0), size, rot, false).unwrap();
            assert_eq!(cells.len(), 30);
            let sum: f64 = cells.iter().map(|c| signed_area(c)).sum();
            assert!((sum - 3000.0).abs() < 1e-6, "rot {rot}: cell area {sum}");
            let rings = marker_outline(&g, (100.0, 80.0), size, rot, true).unwrap();
            let union: f64 = rings.iter().map(|r| signed_area(r)).sum();
            assert!(
                (union - 3000.0).abs() < 1e-6,
                "rot {rot}: union area {union}"
            );
            // Outer border ring plus the white holes: more than one ring, one of area 3600.
            assert!(rings.iter().any(|r| (signed_area(r) - 3600.0).abs() < 1e-6));
            // Inverted: the 6 white cells are printed black.
            let inv = marker_cells(&g, (100.0, 80.0), size, rot, true).unwrap();
            assert_eq!(inv.len(), 6);
            let white = marker_outline(&g, (100.0, 80.0), size, rot, false).unwrap();
            let a: f64 = white.iter().map(|r| signed_area(r)).sum();
            assert!((a - 600.0).abs() < 1e-6, "rot {rot}: white area {a}");
        }
    }

    #[test]
    fn cells_share_exact_corners() {
        let g = vec![vec![true; 6]; 6];
        let cells = marker_cells(&g, (12.345, 67.89), 33.3, 17.0, false).unwrap();
        // Cell (0,0)'s right edge is cell (0,1)'s left edge, bit for bit.
        assert_eq!(cells[0][1], cells[1][0]);
        assert_eq!(cells[0][2], cells[1][3]);
        // Cell (0,0)'s bottom edge is cell (1,0)'s top edge.
        assert_eq!(cells[0][3], cells[6][0]);
        assert_eq!(cells[0][2], cells[6][1]);
        // A full grid merges into one square ring of 4 vertices.
        let rings = marker_outline(&g, (0.0, 0.0), 60.0, 0.0, true).unwrap();
        assert_eq!(rings.len(), 1);
        assert_eq!(rings[0].len(), 4);
    }

    #[test]
    fn rotation_is_counter_clockwise_on_the_page() {
        // Corner 0 (marker top-left) rotated 90 deg CCW goes to the page's bottom-left.
        let c = marker_corners((100.0, 100.0), 20.0, 90.0);
        assert_eq!(c[0], (90.0, 110.0));
        assert_eq!(c[1], (90.0, 90.0)); // top-right -> top-left
        let c = marker_corners((100.0, 100.0), 20.0, 0.0);
        assert_eq!(
            c,
            [(90.0, 90.0), (110.0, 90.0), (110.0, 110.0), (90.0, 110.0)]
        );
        // Sheet frame to page: bottom-left origin, y up.
        assert_eq!(sheet_to_page_mm((0.22, 0.25), 1.189), (220.0, 939.0));
    }

    #[test]
    fn rasterised_marker_matches_bits_after_rotation() {
        let g = grid6();
        let n = 6;
        for (rot, inverted) in [(0.0, false), (90.0, false), (90.0, true), (180.0, false)] {
            let mut canvas = Canvas::new(80.0, 80.0);
            add_marker(&mut canvas, &g, (40.0, 40.0), 60.0, rot, inverted).unwrap();
            let img = canvas.rasterise(2.0).unwrap();
            assert_eq!(img.channels, 1);
            let px = |x: u32, y: u32| img.pixel(x, y)[0];
            for pr in 0..n {
                for pc in 0..n {
                    // Page cell (pr, pc) centre, 10 mm cells from (10, 10) mm.
                    let x = ((10.0 + 10.0 * pc as f64 + 5.0) * 2.0) as u32;
                    let y = ((10.0 + 10.0 * pr as f64 + 5.0) * 2.0) as u32;
                    // Which image cell lands here for a CCW rotation.
                    let (r, c) = match rot as i32 {
                        0 => (pr, pc),
                        90 => (pc, n - 1 - pr),
                        _ => (n - 1 - pr, n - 1 - pc),
                    };
                    let want_black = g[r][c] != inverted;
                    assert_eq!(
                        px(x, y),
                        if want_black { 0 } else { 255 },
                        "rot {rot} inv {inverted} cell {pr},{pc}"
                    );
                }
            }
            // No seams: the whole border row of the page (cell centres' line) is solid black
            // for the non-inverted marker, and outside the marker is white.
            if !inverted {
                for x in 21..139 {
                    assert_eq!(px(x, 30), 0, "seam at x {x}");
                }
            }
            assert_eq!(px(5, 5), 255);
        }
    }

    /// Where a straight edge crosses the segment from `outside` (white) to `inside` (black)
    /// of page `c` rasterised at `dpi`, as the distance from `outside`, mm: the white area
    /// along the segment (the integral of the grey level / 255, sampled bilinearly between
    /// pixel centres every 1/20 px), which for a pixel-coverage anti-aliased edge is the
    /// sub-pixel edge position. Rasterises only a window around the segment.
    fn edge_distance_mm(c: &Canvas, dpi: f64, outside: Pt, inside: Pt) -> f64 {
        let k = dpi / 25.4;
        let x0 = (outside.0.min(inside.0) * k).floor() as i64 - 3;
        let y0 = (outside.1.min(inside.1) * k).floor() as i64 - 3;
        let x1 = (outside.0.max(inside.0) * k).ceil() as i64 + 3;
        let y1 = (outside.1.max(inside.1) * k).ceil() as i64 + 3;
        let img = c
            .rasterise_window(k, (x0, y0), ((x1 - x0) as u32, (y1 - y0) as u32))
            .unwrap();
        let level = |p: Pt| {
            let (fx, fy) = (p.0 * k - 0.5 - x0 as f64, p.1 * k - 0.5 - y0 as f64);
            let (ix, iy) = (fx.floor(), fy.floor());
            let (tx, ty) = (fx - ix, fy - iy);
            let g = |dx: f64, dy: f64| img.pixel((ix + dx) as u32, (iy + dy) as u32)[0] as f64;
            (g(0.0, 0.0) * (1.0 - tx) + g(1.0, 0.0) * tx) * (1.0 - ty)
                + (g(0.0, 1.0) * (1.0 - tx) + g(1.0, 1.0) * tx) * ty
        };
        let len = ((inside.0 - outside.0).powi(2) + (inside.1 - outside.1).powi(2)).sqrt();
        let n = (len * k * 20.0).ceil() as usize;
        let at = |i: usize| {
            let t = i as f64 / n as f64;
            level((
                outside.0 + t * (inside.0 - outside.0),
                outside.1 + t * (inside.1 - outside.1),
            )) / 255.0
        };
        // The segment must run from white to black for the area to be the edge position.
        assert!(
            at(0) > 0.999 && at(n) < 0.001,
            "segment does not cross one edge"
        );
        let trapezoid: f64 = (0..n).map(|i| 0.5 * (at(i) + at(i + 1))).sum();
        trapezoid * len / n as f64
    }

    /// Largest distance (mm) between the printed and the true outer edges of the black
    /// squares `squares` (four corners, as [`marker_corners`]) on page `c` at `dpi`, measured
    /// at a quarter, half and three quarters along each edge across +-1.5 mm.
    fn max_edge_error_mm(c: &Canvas, dpi: f64, squares: &[[Pt; 4]]) -> f64 {
        let probe = 1.5;
        let mut worst: f64 = 0.0;
        for sq in squares {
            let centre = (
                sq.iter().map(|p| p.0).sum::<f64>() / 4.0,
                sq.iter().map(|p| p.1).sum::<f64>() / 4.0,
            );
            for e in 0..4 {
                let (a, b) = (sq[e], sq[(e + 1) % 4]);
                let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
                // Unit normal pointing away from the square's centre.
                let (mut nx, mut ny) = ((b.1 - a.1) / len, -(b.0 - a.0) / len);
                let mid = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
                if (mid.0 - centre.0) * nx + (mid.1 - centre.1) * ny < 0.0 {
                    (nx, ny) = (-nx, -ny);
                }
                for f in [0.25, 0.5, 0.75] {
                    let q = (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1));
                    let out = (q.0 + probe * nx, q.1 + probe * ny);
                    let ins = (q.0 - probe * nx, q.1 - probe * ny);
                    let d = edge_distance_mm(c, dpi, out, ins);
                    worst = worst.max((d - probe).abs());
                }
            }
        }
        worst
    }

    #[test]
    fn printed_edges_at_300_dpi_lie_on_the_print_geometry() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let dpi = 300.0;
        // The A0 sheet: every marker's black square, rotated ones included.
        let sheet = SheetSpec::load(&root.join("calib/a0_sheet.toml")).unwrap();
        let page = sheet_page(&sheet).unwrap();
        let squares: Vec<[Pt; 4]> = sheet
            .markers
            .iter()
            .map(|m| {
                let centre = sheet_to_page_mm((m.x_m, m.y_m), sheet.height_m);
                marker_corners(centre, m.size_m * 1000.0, m.yaw_deg)
            })
            .collect();
        let sheet_err = max_edge_error_mm(&page, dpi, &squares);
        // The board: every marker's black square and every black chessboard square.
        let board =
            crate::model::targets::board::Board::load(&root.join("calib/board.toml")).unwrap();
        let margin = 10.0;
        let page = board_page(&board.layout, margin).unwrap();
        let s = &board.layout.spec;
        let m = s.marker_m * 1000.0;
        let sq = s.square_m * 1000.0;
        let mut squares: Vec<[Pt; 4]> = board
            .layout
            .markers
            .iter()
            .map(|mk| {
                let centre = (
                    margin + mk.top_left_m.0 * 1000.0 + 0.5 * m,
                    margin + mk.top_left_m.1 * 1000.0 + 0.5 * m,
                );
                marker_corners(centre, m, 0.0)
            })
            .collect();
        assert_eq!(squares.len(), 31);
        for j in 0..s.squares_y {
            for i in 0..s.squares_x {
                if board.layout.square_marker[(j * s.squares_x + i) as usize] < 0 {
                    let centre = (
                        margin + (i as f64 + 0.5) * sq,
                        margin + (j as f64 + 0.5) * sq,
                    );
                    squares.push(marker_corners(centre, sq, 0.0));
                }
            }
        }
        let board_err = max_edge_error_mm(&page, dpi, &squares);
        println!(
            "edge error at {dpi} dpi: A0 sheet {sheet_err:.4} mm, board {board_err:.4} mm (max)"
        );
        assert!(sheet_err < 0.1, "A0 sheet: an edge is {sheet_err} mm off");
        assert!(board_err < 0.1, "board: an edge is {board_err} mm off");
    }

    #[test]
    fn marker_is_one_path_and_svg_is_in_mm() {
        let g = grid6();
        let mut canvas = Canvas::new(210.0, 297.0);
        add_marker(&mut canvas, &g, (105.0, 100.0), 60.0, 90.0, false).unwrap();
        assert_eq!(canvas.items.len(), 1);
        assert!(matches!(&canvas.items[0], Item::Polygon { rings, .. } if rings.len() > 1));
        let svg = canvas.to_svg("mm");
        assert!(svg.contains(r#"width="210mm" height="297mm" viewBox="0 0 210 297""#));
        assert_eq!(svg.matches("<path").count(), 1);
        let mut inv = Canvas::new(210.0, 297.0);
        add_marker(&mut inv, &g, (105.0, 100.0), 60.0, 0.0, true).unwrap();
        assert_eq!(inv.items.len(), 2);
    }

    #[test]
    fn bad_grids_are_rejected() {
        let e = marker_cells(&[], (0.0, 0.0), 10.0, 0.0, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("empty"), "{e}");
        let ragged = vec![
            vec![true; 6],
            vec![true; 5],
            vec![true; 6],
            vec![true; 6],
            vec![true; 6],
            vec![true; 6],
        ];
        let e = marker_cells(&ragged, (0.0, 0.0), 10.0, 0.0, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("row 1 has 5 cells"), "{e}");
        let e = marker_outline(&grid6(), (0.0, 0.0), -1.0, 0.0, true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("size must be positive"), "{e}");
    }

    #[test]
    fn scale_bar_has_alternating_10mm_segments_and_labels() {
        let mut canvas = Canvas::new(200.0, 50.0);
        let bottom = add_scale_bar(&mut canvas, (20.0, 20.0), 100.0).unwrap();
        let black: Vec<(f64, f64)> = canvas
            .items
            .iter()
            .filter_map(|it| match it {
                Item::Polygon {
                    rings,
                    fill: Some(Rgb::BLACK),
                    ..
                } => Some((rings[0][0].0, rings[0][1].0)),
                _ => None,
            })
            .collect();
        assert_eq!(
            black,
            vec![
                (20.0, 30.0),
                (40.0, 50.0),
                (60.0, 70.0),
                (80.0, 90.0),
                (100.0, 110.0)
            ]
        );
        let labels: Vec<String> = canvas
            .items
            .iter()
            .filter_map(|it| match it {
                Item::Text(t) => Some(t.text.clone()),
                _ => None,
            })
            .collect();
        assert_eq!(
            labels,
            ["0", "10", "20", "30", "40", "50", "60", "70", "80", "90", "100", "mm"]
        );
        assert!(
            bottom > 20.0 + SCALE_BAR_HEIGHT_MM && bottom < 35.0,
            "{bottom}"
        );
        // A 25 mm bar: segments 0-10 black, 10-20 white, 20-25 black; labels 0, 10, 20, 25.
        let mut c = Canvas::new(100.0, 50.0);
        add_scale_bar(&mut c, (0.0, 10.0), 25.0).unwrap();
        let texts: Vec<String> = c
            .items
            .iter()
            .filter_map(|it| match it {
                Item::Text(t) => Some(t.text.clone()),
                _ => None,
            })
            .collect();
        assert_eq!(texts, ["0", "10", "20", "25", "mm"]);
        assert!(add_scale_bar(&mut c, (0.0, 0.0), 0.0).is_err());
    }

    #[test]
    fn caption_lines_advance() {
        let mut c = Canvas::new(100.0, 100.0);
        let y = add_caption(
            &mut c,
            (10.0, 20.0),
            "A0 accuracy sheet\nDICT_4X4_50",
            4.0,
            Anchor::Start,
        );
        assert_eq!(c.items.len(), 2);
        assert!((y - (20.0 + 5.0 + 1.0)).abs() < 1e-12);
    }
}
