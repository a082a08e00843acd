//! The printables through the binary: `omnitrack board` and `omnitrack sheet` write PDF
//! pages of exactly the printed size, PNGs that record their print resolution, and PNG
//! edges where the print geometry puts them.

use omnitrack::model::targets::board::Board;
use omnitrack::report::print::board_page;
use std::path::Path;
use std::process::Command;

const PT_PER_MM: f64 = 72.0 / 25.4;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn omnitrack(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_omnitrack"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "omnitrack {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The numbers of the PDF's `/MediaBox [...]` (the page dictionary is not compressed).
fn media_box(pdf: &[u8]) -> Vec<f64> {
    let key = b"/MediaBox [";
    let at = pdf
        .windows(key.len())
        .position(|w| w == key)
        .expect("no MediaBox")
        + key.len();
    let end = at + pdf[at..].iter().position(|&b| b == b']').unwrap();
    std::str::from_utf8(&pdf[at..end])
        .unwrap()
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

struct Png {
    width: u32,
    height: u32,
    colour: png::ColorType,
    ppm: Option<(u32, u32, png::Unit)>,
    data: Vec<u8>,
}

fn read_png(path: &Path) -> Png {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut data = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut data).unwrap();
    let info = reader.info();
    Png {
        width: frame.width,
        height: frame.height,
        colour: frame.color_type,
        ppm: info.pixel_dims.map(|d| (d.xppu, d.yppu, d.unit)),
        data,
    }
}

#[test]
fn pdf_pages_are_the_printed_size_in_points() {
    let dir = tempfile::tempdir().unwrap();
    // The board page: 9 x 7 squares of 60 mm, 10 mm margins, a 24 mm caption strip.
    let board_pdf = dir.path().join("board.pdf");
    omnitrack(&[
        "board",
        "--board",
        "calib/board.toml",
        "--out",
        board_pdf.to_str().unwrap(),
    ]);
    let board = Board::load(&root().join("calib/board.toml")).unwrap();
    let page = board_page(&board.layout, 10.0).unwrap();
    assert_eq!((page.width, page.height), (560.0, 464.0));
    // The A0 sheet: 841 x 1189 mm.
    let sheet_pdf = dir.path().join("sheet.pdf");
    omnitrack(&[
        "sheet",
        "--sheet",
        "calib/a0_sheet.toml",
        "--out",
        sheet_pdf.to_str().unwrap(),
    ]);
    for (pdf, (w_mm, h_mm)) in [(&board_pdf, (560.0, 464.0)), (&sheet_pdf, (841.0, 1189.0))] {
        let bytes = std::fs::read(pdf).unwrap();
        assert!(bytes.starts_with(b"%PDF-"));
        let mb = media_box(&bytes);
        let want = [0.0, 0.0, w_mm * PT_PER_MM, h_mm * PT_PER_MM];
        println!("{}: MediaBox {mb:?}, want {want:?}", pdf.display());
        assert_eq!(mb.len(), 4);
        for k in 0..4 {
            assert!(
                (mb[k] - want[k]).abs() < 1e-3,
                "{}: MediaBox {mb:?}, want {want:?}",
                pdf.display()
            );
        }
        // The captions are real text in the embedded font.
        assert!(bytes.windows(10).any(|w| w == b"/FontFile2"));
    }
}

/// The position (pixels from the left of `row`'s pixel `from`) of the edge between white
/// pixels at `from` and black pixels at `to` (either order along the row): the white
/// area between them, which for a coverage anti-aliased edge is its sub-pixel position.
fn edge_px(row: &[u8], from: usize, to: usize) -> f64 {
    assert!(row[from] == 255 && row[to] == 0, "not a white-to-black run");
    if from < to {
        from as f64 + row[from..to].iter().map(|&v| v as f64 / 255.0).sum::<f64>()
    } else {
        (from + 1) as f64
            - row[to + 1..=from]
                .iter()
                .map(|&v| v as f64 / 255.0)
                .sum::<f64>()
    }
}

#[test]
fn pngs_record_their_dpi_and_board_edges_lie_on_the_print_geometry() {
    let dir = tempfile::tempdir().unwrap();
    // The board at its default 300 dpi.
    let p = dir.path().join("board.png");
    omnitrack(&[
        "board",
        "--board",
        "calib/board.toml",
        "--out",
        p.to_str().unwrap(),
    ]);
    let img = read_png(&p);
    let dpi = 300.0;
    let px_per_mm = dpi / 25.4;
    assert_eq!((img.width, img.height), (6614, 5480)); // 560 x 464 mm
    assert_eq!(img.colour, png::ColorType::Grayscale);
    let ppm = (dpi / 0.0254_f64).round() as u32;
    assert_eq!(ppm, 11811);
    assert_eq!(img.ppm, Some((ppm, ppm, png::Unit::Meter)));
    println!("board.png: pHYs {:?} ({dpi} dpi)", img.ppm);

    // Edges along rows and columns through the black squares and the markers' black
    // borders, against the layout (10 mm margin).
    let board = Board::load(&root().join("calib/board.toml")).unwrap();
    let s = &board.layout.spec;
    let (sq, m, margin) = (s.square_m * 1000.0, s.marker_m * 1000.0, 10.0);
    let w = img.width as usize;
    let row = |y_mm: f64| {
        let y = (y_mm * px_per_mm) as usize;
        img.data[y * w..(y + 1) * w].to_vec()
    };
    let col = |x_mm: f64| {
        let x = (x_mm * px_per_mm) as usize;
        (0..img.height as usize)
            .map(|y| img.data[y * w + x])
            .collect::<Vec<u8>>()
    };
    // (lo, hi) mm of a black run along a line, measured from the image.
    let run = |line: &[u8], lo_mm: f64, hi_mm: f64| {
        let probe = |mm: f64| (mm * px_per_mm).round() as usize;
        let lo = edge_px(line, probe(lo_mm - 1.5), probe(lo_mm + 1.5)) / px_per_mm;
        let hi = edge_px(line, probe(hi_mm + 1.5), probe(hi_mm - 1.5)) / px_per_mm;
        (lo, hi)
    };
    let mut worst: f64 = 0.0;
    let mut check = |got: (f64, f64), want: (f64, f64)| {
        worst = worst
            .max((got.0 - want.0).abs())
            .max((got.1 - want.1).abs());
    };
    for j in 0..s.squares_y {
        for i in 0..s.squares_x {
            let (x0, y0) = (margin + i as f64 * sq, margin + j as f64 * sq);
            let k = board.layout.square_marker[(j * s.squares_x + i) as usize];
            let (lo, size) = if k < 0 {
                (0.0, sq) // a black square
            } else {
                ((sq - m) / 2.0, m) // a marker's black border, centred in its square
            };
            let (a, b) = (x0 + lo, y0 + lo);
            // Through the middle of the first border cell (a 7 x 7 grid), clear of the
            // pattern and of the diagonal neighbours.
            let through = size / 14.0;
            check(run(&row(b + through), a, a + size), (a, a + size));
            check(run(&col(a + through), b, b + size), (b, b + size));
        }
    }
    println!("board.png at {dpi} dpi: largest edge error {worst:.4} mm");
    assert!(worst < 0.1, "an edge is {worst} mm off");

    // The sheet at its default 150 dpi, and at 72 dpi.
    for (dpi, args) in [(150.0_f64, vec![]), (72.0, vec!["--dpi", "72"])] {
        let p = dir.path().join(format!("sheet{dpi}.png"));
        let mut a = vec![
            "sheet",
            "--sheet",
            "calib/a0_sheet.toml",
            "--out",
            p.to_str().unwrap(),
        ];
        a.extend(args);
        omnitrack(&a);
        let img = read_png(&p);
        let k = dpi / 25.4;
        assert_eq!(
            (img.width, img.height),
            ((841.0 * k).round() as u32, (1189.0 * k).round() as u32)
        );
        let ppm = (dpi / 0.0254).round() as u32;
        assert_eq!(img.ppm, Some((ppm, ppm, png::Unit::Meter)), "{dpi} dpi");
        println!("sheet.png at {dpi} dpi: pHYs {:?}", img.ppm);
    }
}
