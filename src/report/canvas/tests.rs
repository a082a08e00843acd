//! Tests of the canvas: the SVG, PNG and PDF writers and the font.

use super::font::{font, load_font};
use super::svg::num;
use super::*;

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// The four numbers of the PDF's `/MediaBox [...]` (svg2pdf writes the page dictionary
/// uncompressed; only content streams are compressed).
pub(crate) fn media_box(pdf: &[u8]) -> [f64; 4] {
    let at = find(pdf, b"/MediaBox [").expect("no MediaBox") + 11;
    let end = at + pdf[at..].iter().position(|&b| b == b']').unwrap();
    let v: Vec<f64> = std::str::from_utf8(&pdf[at..end])
        .unwrap()
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    [v[0], v[1], v[2], v[3]]
}

/// Dark pixels (grey or red level below 128) of a raster inside the pixel box
/// [x0, x1) x [y0, y1).
fn dark_in(img: &RasterImage, (x0, y0): (u32, u32), (x1, y1): (u32, u32)) -> usize {
    let mut n = 0;
    for y in y0..y1.min(img.height) {
        for x in x0..x1.min(img.width) {
            n += (img.pixel(x, y)[0] < 128) as usize;
        }
    }
    n
}

/// The bounding box (x0, y0, x1, y1), inclusive, of the dark pixels.
fn ink_box(img: &RasterImage) -> Option<(u32, u32, u32, u32)> {
    let mut b: Option<(u32, u32, u32, u32)> = None;
    for y in 0..img.height {
        for x in 0..img.width {
            if img.pixel(x, y)[0] < 128 {
                b = Some(match b {
                    None => (x, y, x, y),
                    Some((a, c, d, e)) => (a.min(x), c.min(y), d.max(x), e.max(y)),
                });
            }
        }
    }
    b
}

fn sample_canvas() -> Canvas {
    let mut c = Canvas::new(210.0, 297.0);
    c.rect(10.0, 10.0, 20.0, 30.0, Some(Rgb::BLACK), None);
    c.line((0.0, 0.0), (210.0, 297.0), Stroke::new(Rgb(200, 0, 0), 0.5));
    c.circle(
        (100.0, 100.0),
        10.0,
        Some(Rgb(0, 0, 255)),
        Some(Stroke::new(Rgb::BLACK, 0.3)),
    );
    c.text(
        (105.0, 280.0),
        "A (test) 18.44°",
        5.0,
        Anchor::Middle,
        Rgb::BLACK,
    );
    c.push(Text::new((20.0, 200.0), "rotated", 5.0).rotation_deg(90.0));
    c
}

#[test]
fn pdf_page_is_the_canvas_size_in_points_with_the_font_embedded() {
    let c = sample_canvas();
    let pdf = c.to_pdf(72.0 / 25.4).unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    // A4: 210 mm = 595.2756 pt, 297 mm = 841.8898 pt.
    let mb = media_box(&pdf);
    let want = [0.0, 0.0, 210.0 * 72.0 / 25.4, 297.0 * 72.0 / 25.4];
    for k in 0..4 {
        assert!(
            (mb[k] - want[k]).abs() < 1e-3,
            "MediaBox {mb:?}, want {want:?}"
        );
    }
    // Text is real text in an embedded (subset) TrueType DejaVu Sans.
    assert!(find(&pdf, b"/FontFile2").is_some(), "no embedded font");
    assert!(find(&pdf, b"DejaVuSans").is_some(), "not DejaVu Sans");
    // Plots: 0.75 pt per px.
    let pdf = Canvas::new(800.0, 600.0).to_pdf(0.75).unwrap();
    let mb = media_box(&pdf);
    assert!(
        (mb[2] - 600.0).abs() < 1e-3 && (mb[3] - 450.0).abs() < 1e-3,
        "{mb:?}"
    );
    assert!(c.to_pdf(0.0).is_err());
}

#[test]
fn svg_has_physical_size_and_viewbox() {
    let c = sample_canvas();
    let svg = c.to_svg("mm");
    assert!(
        svg.contains(r#"width="210mm" height="297mm" viewBox="0 0 210 297""#),
        "{svg}"
    );
    assert!(svg.contains(
        r##"<path d="M10 10 L30 10 L30 40 L10 40 Z" fill="#000000" fill-rule="evenodd" stroke="none"/>"##
    ));
    assert!(svg.contains("A (test) 18.44°</text>"));
    assert!(svg.contains(r#"font-family="'DejaVu Sans', sans-serif""#));
    assert!(svg.contains(r#"transform="rotate(-90 20 200)""#));
    let mut c = Canvas::new(10.0, 10.0);
    c.text((1.0, 1.0), "a<b & \"c\"", 2.0, Anchor::Start, Rgb::BLACK);
    c.line((f64::NAN, 0.0), (1.0, 1.0), Stroke::new(Rgb::BLACK, 1.0));
    let svg = c.to_svg("px");
    assert!(svg.contains("a&lt;b &amp; &quot;c&quot;</text>"));
    assert!(!svg.contains("NaN") && !svg.contains("polyline"));
}

#[test]
fn raster_rectangle_covers_the_right_pixels() {
    // 10 px per unit: the square [2, 5) x [1, 3) covers columns 20..49, rows 10..29;
    // its edges lie on pixel boundaries, so no pixel is partly covered.
    let mut c = Canvas::new(8.0, 4.0);
    c.rect(2.0, 1.0, 3.0, 2.0, Some(Rgb::BLACK), None);
    let img = c.rasterise(10.0).unwrap();
    assert_eq!((img.width, img.height, img.channels), (80, 40, 1));
    for y in 0..40 {
        for x in 0..80 {
            let inside = (20..50).contains(&x) && (10..30).contains(&y);
            assert_eq!(
                img.pixel(x, y)[0],
                if inside { 0 } else { 255 },
                "({x}, {y})"
            );
        }
    }
    // A window of the raster is the same pixels.
    let win = c.rasterise_window(10.0, (15, 5), (10, 10)).unwrap();
    for y in 0..10 {
        for x in 0..10 {
            assert_eq!(win.pixel(x, y), img.pixel(x + 15, y + 5));
        }
    }
    // Beyond the canvas: white.
    let out = c.rasterise_window(10.0, (-5, -5), (5, 5)).unwrap();
    assert!(out.data.iter().all(|&v| v == 255));
    assert!(c.rasterise(0.0).is_err());
}

#[test]
fn strips_join_seamlessly() {
    // Rendered in strips of 7 rows (and a last, shorter strip), a raster matches the one
    // rendered in one piece: straight fills exactly, curves and strokes to the
    // renderer's own accuracy (clipping at a strip edge may flatten a curve a little
    // differently: a few levels, never a seam), in grey and in colour.
    let mut c = Canvas::new(40.0, 30.0);
    c.rect(1.0, 1.3, 10.0, 27.1, Some(Rgb::BLACK), None);
    c.circle((25.0, 15.0), 11.3, Some(Rgb::grey(40)), None);
    c.line((0.0, 0.0), (40.0, 30.0), Stroke::new(Rgb::BLACK, 1.3));
    c.push(Text::new((2.0, 28.0), "Ag ±φ", 6.0).rotation_deg(10.0));
    for colour in [false, true] {
        if colour {
            c.rect(30.0, 3.3, 9.0, 9.0, Some(Rgb(200, 30, 0)), None);
        }
        let mut job = c.raster_job(3.0, (0, 0), (120, 90)).unwrap();
        let ch = if job.grey { 1 } else { 3 };
        let mut render = |strip: usize| {
            let (mut pieces, mut data) = (Vec::new(), Vec::new());
            job.strip_pixels = strip;
            job.run(|rows| {
                pieces.push(rows.len());
                data.extend_from_slice(rows);
                Ok(())
            })
            .unwrap();
            (pieces, data)
        };
        let (pieces, striped) = render(120 * 7);
        assert_eq!(pieces.len(), 13);
        assert_eq!(*pieces.last().unwrap(), 120 * 6 * ch);
        let (one, whole) = render(STRIP_PIXELS);
        assert_eq!(one, [120 * 90 * ch]);
        assert_eq!(whole, c.rasterise(3.0).unwrap().data);
        let at = |d: &[u8], x: usize, y: usize| d[(y * 120 + x) * ch];
        // The rectangle's pixels (columns 0..36, rows above the text, clear of the
        // line y = 0.75 x) are identical; elsewhere within a quarter of full coverage.
        let mut worst = 0;
        for y in 0..90 {
            for x in 0..120 {
                let (a, b) = (at(&striped, x, y), at(&whole, x, y));
                if x < 36 && y < 60 && (y as f64 - 0.75 * x as f64).abs() > 6.0 {
                    assert_eq!(a, b, "({x}, {y})");
                }
                worst = worst.max((a as i32 - b as i32).abs());
            }
        }
        assert!(
            worst <= 64,
            "colour {colour}: a pixel differs by {worst} levels"
        );
        let ink = |d: &[u8]| d.iter().map(|&v| 255.0 - v as f64).sum::<f64>();
        let rel = (ink(&striped) - ink(&whole)).abs() / ink(&whole);
        assert!(rel < 1e-3, "colour {colour}: ink differs by {rel}");
    }
}

#[test]
fn colour_canvas_rasterises_rgb_in_rgb_order() {
    let mut c = Canvas::new(10.0, 10.0);
    c.rect(0.0, 0.0, 10.0, 5.0, Some(Rgb(255, 0, 0)), None);
    let img = c.rasterise(4.0).unwrap();
    assert_eq!(img.channels, 3);
    assert_eq!(img.pixel(20, 5), [255, 0, 0]);
    assert_eq!(img.pixel(20, 35), [255, 255, 255]);
    // The background is the paper under the items.
    c.background = Some(Rgb(10, 20, 30));
    let img = c.rasterise(4.0).unwrap();
    assert_eq!(img.pixel(20, 5), [255, 0, 0]);
    assert_eq!(img.pixel(20, 35), [10, 20, 30]);
    c.background = Some(Rgb::grey(200));
    c.items.clear();
    let img = c.rasterise(4.0).unwrap();
    assert_eq!(img.channels, 1);
    assert!(img.data.iter().all(|&v| v == 200));
}

#[test]
fn rotated_text_is_drawn_vertically() {
    // Text rotated 90 deg CCW runs upwards from its anchor: ink above the anchor, in a
    // narrow column, none to the right of it.
    let mut c = Canvas::new(100.0, 100.0);
    c.push(Text::new((50.0, 90.0), "HHHHHH", 8.0).rotation_deg(90.0));
    let img = c.rasterise(2.0).unwrap();
    let (xmin, ymin, xmax, ymax) = ink_box(&img).unwrap();
    assert!(ymax <= 181 && ymin < 140, "y {ymin}..{ymax}");
    assert!(xmax <= 101 && xmin >= 80, "x {xmin}..{xmax}");
    assert!(ymax - ymin > 3 * (xmax - xmin), "not vertical");
    // Its length is the font's advance width (less the side bearings).
    let len = (ymax - ymin + 1) as f64 / 2.0;
    let w = text_width("HHHHHH", 8.0);
    assert!(len < w && len > w - 2.0, "ink {len} units, advance {w}");
}

#[test]
fn text_is_drawn_in_the_real_font_with_non_ascii() {
    // Plot-like canvas in px at 2 px per px: a label, a centred non-ASCII axis title.
    let mut c = Canvas::new(300.0, 120.0);
    c.background = Some(Rgb::WHITE);
    let size = 20.0;
    c.text((20.0, 40.0), "drift 0.25", size, Anchor::Start, Rgb::BLACK);
    let label = "φ (°) ± 0.5 µm × 2";
    c.text((150.0, 90.0), label, size, Anchor::Middle, Rgb::BLACK);
    let img = c.rasterise(2.0).unwrap();
    // The first text: ink inside its box (baseline 40, cap height ~0.73 em above it),
    // and none left of its start or right of its advance.
    let w = text_width("drift 0.25", size);
    let bx = |x: f64| (x * 2.0) as u32;
    let by = |y: f64| (y * 2.0) as u32;
    let inside = dark_in(
        &img,
        (bx(20.0), by(40.0 - size)),
        (bx(20.0 + w), by(40.0 + 1.0)),
    );
    assert!(inside > 500, "only {inside} dark pixels in the text box");
    assert_eq!(dark_in(&img, (0, 0), (bx(19.0), by(60.0))), 0);
    assert_eq!(dark_in(&img, (bx(21.0 + w), 0), (bx(300.0), by(60.0))), 0);
    // Every character of the non-ASCII label is in the font (no .notdef box) ...
    let face = &font().unwrap().face;
    for ch in label.chars() {
        assert!(
            face.glyph_index(ch).is_some(),
            "{ch:?} not in {FONT_FAMILY}"
        );
    }
    // ... and it is drawn centred on its anchor with its shaped width.
    let w = text_width(label, size);
    let lower = RasterImage {
        height: img.height - by(60.0),
        data: img.data[by(60.0) as usize * img.width as usize..].to_vec(),
        ..img.clone()
    };
    let (x0, _, x1, _) = ink_box(&lower).expect("the label left no ink");
    let (l, r) = (x0 as f64 / 2.0, (x1 + 1) as f64 / 2.0);
    assert!(
        (l + r - 300.0).abs() < 2.0,
        "label ink {l}..{r} not centred on 150"
    );
    assert!(
        r - l < w && r - l > w - 4.0,
        "ink {} wide, advance {w}",
        r - l
    );
    // The SVG, PNG and PDF all accept it.
    let dir = tempfile::tempdir().unwrap();
    for ext in ["svg", "png", "pdf"] {
        c.write(
            &crate::io::OutputSet::at_once(),
            &dir.path().join(format!("t.{ext}")),
            &WriteOptions::screen(2.0),
        )
        .unwrap();
    }
}

#[test]
fn text_width_uses_the_font_advances() {
    // DejaVu Sans: "H" advances 1540 / 2048 em, a space 651 / 2048 em.
    let h = text_width("H", 2048.0);
    assert!((h - 1540.0).abs() < 1e-9, "H = {h}");
    assert!((text_width("H H", 2048.0) - (2.0 * 1540.0 + 651.0)).abs() < 1e-9);
    // White space collapses as SVG does.
    assert_eq!(text_width("  H \t\n  H ", 10.0), text_width("H H", 10.0));
    assert_eq!(text_width("", 10.0), 0.0);
    // Wider than Helvetica's 0.722 em for H, and proportional to size.
    assert!((text_width("100 mm", 5.0) * 2.0 - text_width("100 mm", 10.0)).abs() < 1e-12);
}

#[test]
fn missing_font_is_a_clear_error() {
    let e = format!(
        "{:#}",
        load_font(Path::new("/nonexistent/DejaVuSans.ttf"))
            .err()
            .unwrap()
    );
    assert!(
        e.contains("/nonexistent/DejaVuSans.ttf") && e.contains("fonts-dejavu-core"),
        "{e}"
    );
}

#[test]
fn png_records_dpi_and_size() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.png");
    let mut c = Canvas::new(25.4, 50.8); // 1 x 2 inches
    c.rect(0.0, 0.0, 12.7, 12.7, Some(Rgb::BLACK), None);
    for (dpi, ppm) in [(300.0, 11811), (150.0, 5906), (72.0, 2835), (600.0, 23622)] {
        c.write(
            &crate::io::OutputSet::at_once(),
            &p,
            &WriteOptions::print(dpi),
        )
        .unwrap();
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&p).unwrap()));
        let mut reader = dec.read_info().unwrap();
        let info = reader.info();
        let px = (dpi / 25.4 * 25.4).round() as u32;
        assert_eq!((info.width, info.height), (px, 2 * px));
        assert_eq!(info.color_type, png::ColorType::Grayscale);
        let dims = info.pixel_dims.unwrap();
        assert_eq!((dpi / 0.0254).round() as u32, ppm);
        assert_eq!(
            (dims.xppu, dims.yppu, dims.unit),
            (ppm, ppm, png::Unit::Meter),
            "{dpi} dpi"
        );
        // The pixels decode: black top-left quarter, white elsewhere.
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).unwrap();
        let w = px as usize;
        assert_eq!(buf[(w / 4) * w + w / 4], 0);
        assert_eq!(buf[(w / 4) * w + 3 * w / 4], 255);
        assert_eq!(buf[(3 * w / 2) * w + w / 4], 255);
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // Colour canvases are RGB; plots carry no pHYs.
    c.rect(0.0, 20.0, 5.0, 5.0, Some(Rgb(0, 90, 200)), None);
    c.write(
        &crate::io::OutputSet::at_once(),
        &p,
        &WriteOptions::screen(2.0),
    )
    .unwrap();
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&p).unwrap()));
    let reader = dec.read_info().unwrap();
    assert_eq!(reader.info().color_type, png::ColorType::Rgb);
    assert!(reader.info().pixel_dims.is_none());
}

#[test]
fn write_dispatches_by_extension_and_rejects_others() {
    let dir = tempfile::tempdir().unwrap();
    let c = sample_canvas();
    let o = WriteOptions::print(72.0);
    c.write(
        &crate::io::OutputSet::at_once(),
        &dir.path().join("x.SVG"),
        &o,
    )
    .unwrap();
    c.write(
        &crate::io::OutputSet::at_once(),
        &dir.path().join("x.pdf"),
        &o,
    )
    .unwrap();
    assert!(std::fs::read_to_string(dir.path().join("x.SVG"))
        .unwrap()
        .contains("<svg"));
    assert!(std::fs::read(dir.path().join("x.pdf"))
        .unwrap()
        .starts_with(b"%PDF-"));
    let e = c
        .write(
            &crate::io::OutputSet::at_once(),
            &dir.path().join("x.jpg"),
            &o,
        )
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("x.jpg") && e.contains(".jpg") && e.contains(".svg, .png or .pdf"),
        "{e}"
    );
    let e = c
        .write(
            &crate::io::OutputSet::at_once(),
            &dir.path().join("noext"),
            &o,
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("no file extension"), "{e}");
    // Too large a raster is refused with a clear error and no file.
    let big = Canvas::new(841.0, 1189.0);
    let e = format!(
        "{:#}",
        big.write(
            &crate::io::OutputSet::at_once(),
            &dir.path().join("big.png"),
            &WriteOptions::print(2400.0)
        )
        .unwrap_err()
    );
    assert!(e.contains("lower the resolution"), "{e}");
    assert!(!dir.path().join("big.png").exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn numbers_are_trimmed() {
    assert_eq!(num(10.0), "10");
    assert_eq!(num(0.12345), "0.1235");
    assert_eq!(num(-0.00001), "0");
    assert_eq!(Rgb(255, 16, 0).hex(), "#ff1000");
    assert_eq!(Rgb::BLACK.lerp(Rgb::WHITE, 0.5), Rgb::grey(128));
}
