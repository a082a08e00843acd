//! Tests of the printables: marker geometry, rasterised edges, the scale bar, captions.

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
    let board = crate::model::targets::board::Board::load(&root.join("calib/board.toml")).unwrap();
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
    println!("edge error at {dpi} dpi: A0 sheet {sheet_err:.4} mm, board {board_err:.4} mm (max)");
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
