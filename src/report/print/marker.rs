//! The marker geometry of the printables: a marker's corners on the page, its cells and
//! the outline of their union (one even-odd path, no seams), all from one shared lattice
//! of points so cells tile exactly.

use crate::report::canvas::{Canvas, Pt, Rgb};
use anyhow::{bail, Result};
use std::collections::BTreeMap;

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
