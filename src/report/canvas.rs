//! A small vector drawing layer with three back-ends (SVG, PNG, PDF), used both for plots
//! and for printable documents at exact physical scale.
//!
//! A [`Canvas`] holds items in user units with the origin at the top-left corner and y
//! pointing down, as on a page. For printables the user unit is the millimetre: the SVG
//! gets `width="...mm"` and a `viewBox` in millimetres, the PDF page a MediaBox of
//! `mm * 72 / 25.4` points, and the PNG a pHYs chunk with the print resolution, so every
//! output prints at 1:1. For plots the user unit is the CSS pixel.
//!
//! Seams: filled areas are even-odd multi-ring paths ([`Item::Polygon`]). A marker is drawn
//! as ONE path whose rings are the outline of the union of its black cells (see
//! `crate::report::print`), never as abutting squares, so no viewer or rasteriser can show a
//! hairline seam between adjacent black cells (anti-aliasing two abutting edges separately
//! leaves a light line; one outline has no interior edges). No `shape-rendering` hints are
//! needed, so rotated markers stay anti-aliased on screen.
//!
//! PNG rasterisation uses OpenCV imgproc (anti-aliased fill_poly / polylines / circle with
//! 8 sub-pixel bits, Hershey text) and the `png` crate for encoding. A canvas whose colours
//! are all grey is rasterised single-channel (an A0 sheet at 300 dpi is ~140 MB, not 420).
//! Note that OpenCV's anti-aliased fill spreads about 0.7 px outside the true outline
//! (measured; 0.06 mm at 300 dpi, below printer accuracy): SVG and PDF are exact, use a
//! high `px_per_unit` when a raster must be geometrically precise.

use crate::io::write_atomic_with;
use anyhow::{bail, Context, Result};
use opencv::core::{self, Mat, Point, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// A point in user units (x right, y down).
pub type Pt = (f64, f64);

/// An opaque RGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Pure black.
    pub const BLACK: Rgb = Rgb(0, 0, 0);
    /// Pure white.
    pub const WHITE: Rgb = Rgb(255, 255, 255);

    /// A neutral grey of level `v` (0 black, 255 white).
    pub const fn grey(v: u8) -> Rgb {
        Rgb(v, v, v)
    }

    /// `#rrggbb`.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }

    /// True when red, green and blue are equal.
    pub fn is_grey(self) -> bool {
        self.0 == self.1 && self.1 == self.2
    }

    /// Linear interpolation from `self` (t = 0) to `other` (t = 1); t is clamped to [0, 1].
    pub fn lerp(self, other: Rgb, t: f64) -> Rgb {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let f = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * t).round() as u8;
        Rgb(f(self.0, other.0), f(self.1, other.1), f(self.2, other.2))
    }
}

/// A stroke: colour and line width in user units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stroke {
    /// Line colour.
    pub colour: Rgb,
    /// Line width in user units.
    pub width: f64,
}

impl Stroke {
    /// A stroke of `width` user units in `colour`.
    pub fn new(colour: Rgb, width: f64) -> Stroke {
        Stroke { colour, width }
    }
}

/// Horizontal alignment of a text relative to its position (which lies on the baseline).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Anchor {
    /// The text starts at the position.
    #[default]
    Start,
    /// The text is centred on the position.
    Middle,
    /// The text ends at the position.
    End,
}

/// A single-line text item.
#[derive(Clone, Debug, PartialEq)]
pub struct Text {
    /// Anchor point on the baseline, user units.
    pub pos: Pt,
    /// The text (one line; SVG and PDF use Helvetica, PNG a Hershey font, which has only
    /// ASCII: `°`, `±`, `µ`, `×` and Greek phi are spelled out there).
    pub text: String,
    /// Font size (em height) in user units; capital letters are ~0.72 of it.
    pub size: f64,
    /// Horizontal alignment.
    pub anchor: Anchor,
    /// Fill colour.
    pub colour: Rgb,
    /// Rotation about `pos`, counter-clockwise as viewed, degrees.
    pub rotation_deg: f64,
}

impl Text {
    /// Black, start-anchored, unrotated text of `size` user units at `pos`.
    pub fn new(pos: Pt, text: impl Into<String>, size: f64) -> Text {
        Text {
            pos,
            text: text.into(),
            size,
            anchor: Anchor::Start,
            colour: Rgb::BLACK,
            rotation_deg: 0.0,
        }
    }

    /// Sets the anchor.
    pub fn anchor(mut self, anchor: Anchor) -> Text {
        self.anchor = anchor;
        self
    }

    /// Sets the colour.
    pub fn colour(mut self, colour: Rgb) -> Text {
        self.colour = colour;
        self
    }

    /// Sets the rotation (counter-clockwise as viewed, degrees).
    pub fn rotation_deg(mut self, rotation_deg: f64) -> Text {
        self.rotation_deg = rotation_deg;
        self
    }
}

/// One drawing item, in user units.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// A filled (and/or stroked) area bounded by one or more closed rings, filled with the
    /// even-odd rule (a ring inside another is a hole). Rings need not repeat their first
    /// point.
    Polygon {
        /// Closed rings.
        rings: Vec<Vec<Pt>>,
        /// Fill colour, or none.
        fill: Option<Rgb>,
        /// Outline, or none.
        stroke: Option<Stroke>,
    },
    /// An open polyline.
    Polyline {
        /// Vertices in order.
        points: Vec<Pt>,
        /// Line style.
        stroke: Stroke,
    },
    /// A circle.
    Circle {
        /// Centre.
        centre: Pt,
        /// Radius in user units.
        radius: f64,
        /// Fill colour, or none.
        fill: Option<Rgb>,
        /// Outline, or none.
        stroke: Option<Stroke>,
    },
    /// A text line.
    Text(Text),
}

impl From<Text> for Item {
    fn from(t: Text) -> Item {
        Item::Text(t)
    }
}

impl Item {
    /// True when every coordinate and size is finite; the back-ends skip other items.
    fn is_finite(&self) -> bool {
        let pts_ok = |p: &[Pt]| p.iter().all(|q| q.0.is_finite() && q.1.is_finite());
        let stroke_ok = |s: &Option<Stroke>| s.map_or(true, |s| s.width.is_finite());
        match self {
            Item::Polygon { rings, stroke, .. } => {
                rings.iter().all(|r| pts_ok(r)) && stroke_ok(stroke)
            }
            Item::Polyline { points, stroke } => pts_ok(points) && stroke.width.is_finite(),
            Item::Circle {
                centre,
                radius,
                stroke,
                ..
            } => {
                centre.0.is_finite()
                    && centre.1.is_finite()
                    && radius.is_finite()
                    && stroke_ok(stroke)
            }
            Item::Text(t) => {
                t.pos.0.is_finite()
                    && t.pos.1.is_finite()
                    && t.size.is_finite()
                    && t.rotation_deg.is_finite()
            }
        }
    }
}

/// Output settings for [`Canvas::write`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WriteOptions {
    /// Unit written on the SVG's width and height ("mm" or "px").
    pub svg_unit: &'static str,
    /// PNG pixels per user unit.
    pub px_per_unit: f64,
    /// PNG print resolution recorded in the pHYs chunk, or none.
    pub dpi: Option<f64>,
    /// PDF points per user unit.
    pub pt_per_unit: f64,
}

impl WriteOptions {
    /// For printables in millimetres: SVG in mm, PNG at `dpi` with the DPI recorded, PDF at
    /// 72 / 25.4 points per millimetre.
    pub fn print(dpi: f64) -> WriteOptions {
        WriteOptions {
            svg_unit: "mm",
            px_per_unit: dpi / 25.4,
            dpi: Some(dpi),
            pt_per_unit: 72.0 / 25.4,
        }
    }

    /// For plots in CSS pixels: SVG in px, PNG at `px_per_unit` (2 for a sharp image),
    /// PDF at 0.75 pt per px (96 px per inch).
    pub fn screen(px_per_unit: f64) -> WriteOptions {
        WriteOptions {
            svg_unit: "px",
            px_per_unit,
            dpi: None,
            pt_per_unit: 0.75,
        }
    }
}

/// A drawing: size and items in user units, origin top-left, y down.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Canvas {
    /// Width in user units.
    pub width: f64,
    /// Height in user units.
    pub height: f64,
    /// Background fill; none leaves the page blank (white in PNG).
    pub background: Option<Rgb>,
    /// Items, drawn in order (later items on top).
    pub items: Vec<Item>,
}

/// Largest PNG raster accepted, bytes (an A0 sheet at 600 dpi grey is ~0.56 GB).
const MAX_RASTER_BYTES: f64 = 1.2e9;
/// Sub-pixel bits used for OpenCV drawing.
const SHIFT: i32 = 8;
/// Hershey font used in PNG output.
const FONT: i32 = imgproc::FONT_HERSHEY_SIMPLEX;
/// Cap height of Helvetica as a fraction of the em size.
const CAP_HEIGHT_EM: f64 = 0.718;

impl Canvas {
    /// An empty canvas of `width` x `height` user units with no background.
    pub fn new(width: f64, height: f64) -> Canvas {
        Canvas {
            width,
            height,
            background: None,
            items: Vec::new(),
        }
    }

    /// Adds any item.
    pub fn push(&mut self, item: impl Into<Item>) {
        self.items.push(item.into());
    }

    /// Adds a single-ring polygon.
    pub fn polygon(&mut self, points: Vec<Pt>, fill: Option<Rgb>, stroke: Option<Stroke>) {
        self.items.push(Item::Polygon {
            rings: vec![points],
            fill,
            stroke,
        });
    }

    /// Adds a multi-ring even-odd polygon.
    pub fn rings(&mut self, rings: Vec<Vec<Pt>>, fill: Option<Rgb>, stroke: Option<Stroke>) {
        self.items.push(Item::Polygon {
            rings,
            fill,
            stroke,
        });
    }

    /// Adds an axis-aligned rectangle with top-left corner (x, y).
    pub fn rect(
        &mut self,
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Option<Rgb>,
        stroke: Option<Stroke>,
    ) {
        self.polygon(
            vec![(x, y), (x + w, y), (x + w, y + h), (x, y + h)],
            fill,
            stroke,
        );
    }

    /// Adds an open polyline.
    pub fn polyline(&mut self, points: Vec<Pt>, stroke: Stroke) {
        self.items.push(Item::Polyline { points, stroke });
    }

    /// Adds a straight line from `a` to `b`.
    pub fn line(&mut self, a: Pt, b: Pt, stroke: Stroke) {
        self.polyline(vec![a, b], stroke);
    }

    /// Adds a circle.
    pub fn circle(&mut self, centre: Pt, radius: f64, fill: Option<Rgb>, stroke: Option<Stroke>) {
        self.items.push(Item::Circle {
            centre,
            radius,
            fill,
            stroke,
        });
    }

    /// Adds an unrotated text line.
    pub fn text(
        &mut self,
        pos: Pt,
        text: impl Into<String>,
        size: f64,
        anchor: Anchor,
        colour: Rgb,
    ) {
        self.push(Text::new(pos, text, size).anchor(anchor).colour(colour));
    }

    /// True when every colour on the canvas is grey (the PNG is then single-channel).
    pub fn is_greyscale(&self) -> bool {
        let s_ok = |s: &Option<Stroke>| s.map_or(true, |s| s.colour.is_grey());
        let f_ok = |f: &Option<Rgb>| f.map_or(true, |f| f.is_grey());
        f_ok(&self.background)
            && self.items.iter().all(|it| match it {
                Item::Polygon { fill, stroke, .. } => f_ok(fill) && s_ok(stroke),
                Item::Polyline { stroke, .. } => stroke.colour.is_grey(),
                Item::Circle { fill, stroke, .. } => f_ok(fill) && s_ok(stroke),
                Item::Text(t) => t.colour.is_grey(),
            })
    }

    fn check_size(&self) -> Result<()> {
        if !(self.width.is_finite()
            && self.height.is_finite()
            && self.width > 0.0
            && self.height > 0.0)
        {
            bail!(
                "canvas size {} x {} is not positive",
                self.width,
                self.height
            );
        }
        Ok(())
    }

    // ------------------------------------------------------------------ SVG

    /// The canvas as an SVG document: `width`/`height` carry `unit` ("mm" for print, "px"
    /// for plots) and the viewBox is in user units, so one user unit is one `unit`.
    /// Items with non-finite coordinates are skipped.
    pub fn to_svg(&self, unit: &str) -> String {
        let mut s = String::with_capacity(256 + 120 * self.items.len());
        let _ = writeln!(
            s,
            r#"<?xml version="1.0" encoding="UTF-8" standalone="no"?>"#
        );
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{w}{unit}" height="{h}{unit}" viewBox="0 0 {w} {h}">"#,
            w = num(self.width),
            h = num(self.height),
        );
        if let Some(bg) = self.background {
            let _ = writeln!(
                s,
                r#"<rect x="0" y="0" width="{}" height="{}" fill="{}"/>"#,
                num(self.width),
                num(self.height),
                bg.hex()
            );
        }
        for item in self.items.iter().filter(|i| i.is_finite()) {
            match item {
                Item::Polygon {
                    rings,
                    fill,
                    stroke,
                } => {
                    let mut d = String::new();
                    for r in rings.iter().filter(|r| r.len() >= 2) {
                        for (i, p) in r.iter().enumerate() {
                            let _ = write!(
                                d,
                                "{}{} {} ",
                                if i == 0 { "M" } else { "L" },
                                num(p.0),
                                num(p.1)
                            );
                        }
                        d.push_str("Z ");
                    }
                    if d.is_empty() {
                        continue;
                    }
                    let _ = writeln!(
                        s,
                        r#"<path d="{}" fill="{}" fill-rule="evenodd"{}/>"#,
                        d.trim_end(),
                        fill.map_or("none".to_string(), |f| f.hex()),
                        svg_stroke(stroke)
                    );
                }
                Item::Polyline { points, stroke } => {
                    if points.len() < 2 {
                        continue;
                    }
                    let pts: Vec<String> = points
                        .iter()
                        .map(|p| format!("{},{}", num(p.0), num(p.1)))
                        .collect();
                    let _ = writeln!(
                        s,
                        r#"<polyline points="{}" fill="none"{}/>"#,
                        pts.join(" "),
                        svg_stroke(&Some(*stroke))
                    );
                }
                Item::Circle {
                    centre,
                    radius,
                    fill,
                    stroke,
                } => {
                    let _ = writeln!(
                        s,
                        r#"<circle cx="{}" cy="{}" r="{}" fill="{}"{}/>"#,
                        num(centre.0),
                        num(centre.1),
                        num(radius.abs()),
                        fill.map_or("none".to_string(), |f| f.hex()),
                        svg_stroke(stroke)
                    );
                }
                Item::Text(t) => {
                    let anchor = match t.anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    let rot = if t.rotation_deg != 0.0 {
                        format!(
                            r#" transform="rotate({} {} {})""#,
                            num(-t.rotation_deg),
                            num(t.pos.0),
                            num(t.pos.1)
                        )
                    } else {
                        String::new()
                    };
                    let _ = writeln!(
                        s,
                        r#"<text x="{}" y="{}" font-family="Helvetica, Arial, sans-serif" font-size="{}" text-anchor="{}" fill="{}"{}>{}</text>"#,
                        num(t.pos.0),
                        num(t.pos.1),
                        num(t.size),
                        anchor,
                        t.colour.hex(),
                        rot,
                        xml_escape(&t.text)
                    );
                }
            }
        }
        s.push_str("</svg>\n");
        s
    }

    /// Writes [`Canvas::to_svg`] to `path` atomically.
    pub fn write_svg(&self, path: &Path, unit: &str) -> Result<()> {
        self.check_size()
            .with_context(|| format!("{}", path.display()))?;
        let svg = self.to_svg(unit);
        write_atomic_with(path, |w| w.write_all(svg.as_bytes()).map_err(Into::into))
    }

    // ------------------------------------------------------------------ PNG

    /// Rasterises the canvas with OpenCV at `px_per_unit` pixels per user unit. The Mat is
    /// CV_8UC1 when [`Canvas::is_greyscale`], else CV_8UC3 in **RGB** order (not BGR).
    /// Size: round(width * px_per_unit) x round(height * px_per_unit), at least 1 x 1.
    /// Pixel (i, j) covers user coordinates [i, i + 1) / px_per_unit.
    pub fn rasterise(&self, px_per_unit: f64) -> Result<Mat> {
        self.check_size()?;
        if !(px_per_unit.is_finite() && px_per_unit > 0.0) {
            bail!("pixels per unit must be positive, got {px_per_unit}");
        }
        let w_px = (self.width * px_per_unit).round().max(1.0);
        let h_px = (self.height * px_per_unit).round().max(1.0);
        let grey = self.is_greyscale();
        let channels = if grey { 1.0 } else { 3.0 };
        if w_px > 100_000.0 || h_px > 100_000.0 || w_px * h_px * channels > MAX_RASTER_BYTES {
            bail!(
                "the image would be {} x {} px ({:.0} MB): lower the resolution",
                w_px,
                h_px,
                w_px * h_px * channels / 1e6
            );
        }
        let typ = if grey { core::CV_8UC1 } else { core::CV_8UC3 };
        let bg = self.background.unwrap_or(Rgb::WHITE);
        let mut img = Mat::new_rows_cols_with_default(h_px as i32, w_px as i32, typ, scalar(bg))?;
        let r = Raster { ppu: px_per_unit };
        for item in self.items.iter().filter(|i| i.is_finite()) {
            r.draw(&mut img, item)?;
        }
        Ok(img)
    }

    /// Rasterises at `px_per_unit` and writes an 8-bit PNG (grey or RGB) atomically; with
    /// `dpi`, a pHYs chunk of round(dpi / 0.0254) pixels per metre so printers print it at
    /// scale (for millimetre canvases use px_per_unit = dpi / 25.4).
    pub fn write_png(&self, path: &Path, px_per_unit: f64, dpi: Option<f64>) -> Result<()> {
        if let Some(d) = dpi {
            if !(d.is_finite() && d > 0.0) {
                bail!("{}: dpi must be positive, got {d}", path.display());
            }
        }
        let img = self
            .rasterise(px_per_unit)
            .with_context(|| format!("{}: cannot rasterise", path.display()))?;
        let (w, h) = (img.cols() as u32, img.rows() as u32);
        let grey = img.channels() == 1;
        let data = img.data_bytes()?;
        write_atomic_with(path, |out| {
            let mut enc = png::Encoder::new(out, w, h);
            enc.set_color(if grey {
                png::ColorType::Grayscale
            } else {
                png::ColorType::Rgb
            });
            enc.set_depth(png::BitDepth::Eight);
            if (w as u64) * (h as u64) > 20_000_000 {
                enc.set_compression(png::Compression::Fast);
            }
            if let Some(d) = dpi {
                let ppm = (d / 0.0254).round() as u32;
                enc.set_pixel_dims(Some(png::PixelDimensions {
                    xppu: ppm,
                    yppu: ppm,
                    unit: png::Unit::Meter,
                }));
            }
            let mut writer = enc.write_header()?;
            writer.write_image_data(data)?;
            writer.finish()?;
            Ok(())
        })
    }

    // ------------------------------------------------------------------ PDF

    /// The canvas as a one-page PDF 1.4 with `pt_per_unit` points per user unit (72 / 25.4
    /// for millimetres). Text uses the base-14 Helvetica font (WinAnsiEncoding; characters
    /// outside Latin-1 become `?`). Items with non-finite coordinates are skipped.
    pub fn to_pdf(&self, pt_per_unit: f64) -> Vec<u8> {
        let k = pt_per_unit;
        let h_pt = self.height * k;
        let tp = |p: &Pt| (p.0 * k, h_pt - p.1 * k);
        let mut c = String::new();
        c.push_str("1 j 1 J\n");
        if let Some(bg) = self.background {
            let _ = writeln!(
                c,
                "{} rg 0 0 {} {} re f",
                pdf_rgb(bg),
                pnum(self.width * k),
                pnum(h_pt)
            );
        }
        for item in self.items.iter().filter(|i| i.is_finite()) {
            match item {
                Item::Polygon {
                    rings,
                    fill,
                    stroke,
                } => {
                    let mut path = String::new();
                    for r in rings.iter().filter(|r| r.len() >= 2) {
                        for (i, p) in r.iter().enumerate() {
                            let (x, y) = tp(p);
                            let _ = write!(
                                path,
                                "{} {} {} ",
                                pnum(x),
                                pnum(y),
                                if i == 0 { "m" } else { "l" }
                            );
                        }
                        path.push_str("h\n");
                    }
                    if path.is_empty() || (fill.is_none() && stroke.is_none()) {
                        continue;
                    }
                    pdf_paint(&mut c, &path, *fill, *stroke, k, true);
                }
                Item::Polyline { points, stroke } => {
                    if points.len() < 2 {
                        continue;
                    }
                    let mut path = String::new();
                    for (i, p) in points.iter().enumerate() {
                        let (x, y) = tp(p);
                        let _ = write!(
                            path,
                            "{} {} {} ",
                            pnum(x),
                            pnum(y),
                            if i == 0 { "m" } else { "l" }
                        );
                    }
                    path.push('\n');
                    pdf_paint(&mut c, &path, None, Some(*stroke), k, false);
                }
                Item::Circle {
                    centre,
                    radius,
                    fill,
                    stroke,
                } => {
                    if fill.is_none() && stroke.is_none() {
                        continue;
                    }
                    let (x, y) = tp(centre);
                    let r = radius.abs() * k;
                    let m = 0.552_284_749_8 * r;
                    let mut path = format!("{} {} m\n", pnum(x + r), pnum(y));
                    let quads = [
                        ((x + r, y + m), (x + m, y + r), (x, y + r)),
                        ((x - m, y + r), (x - r, y + m), (x - r, y)),
                        ((x - r, y - m), (x - m, y - r), (x, y - r)),
                        ((x + m, y - r), (x + r, y - m), (x + r, y)),
                    ];
                    for (a, b, e) in quads {
                        let _ = writeln!(
                            path,
                            "{} {} {} {} {} {} c",
                            pnum(a.0),
                            pnum(a.1),
                            pnum(b.0),
                            pnum(b.1),
                            pnum(e.0),
                            pnum(e.1)
                        );
                    }
                    path.push_str("h\n");
                    pdf_paint(&mut c, &path, *fill, *stroke, k, true);
                }
                Item::Text(t) => {
                    let bytes = win_ansi(&t.text);
                    if bytes.is_empty() {
                        continue;
                    }
                    let size = t.size * k;
                    let width = helvetica_width(&bytes) * size;
                    let off = match t.anchor {
                        Anchor::Start => 0.0,
                        Anchor::Middle => width / 2.0,
                        Anchor::End => width,
                    };
                    let a = t.rotation_deg.to_radians();
                    let (cs, sn) = (a.cos(), a.sin());
                    let (x, y) = tp(&t.pos);
                    let (x, y) = (x - cs * off, y - sn * off);
                    let _ = write!(
                        c,
                        "BT {} rg /F1 {} Tf {} {} {} {} {} {} Tm (",
                        pdf_rgb(t.colour),
                        pnum(size),
                        pnum(cs),
                        pnum(sn),
                        pnum(-sn),
                        pnum(cs),
                        pnum(x),
                        pnum(y)
                    );
                    let mut esc = Vec::with_capacity(bytes.len());
                    for b in bytes {
                        if matches!(b, b'(' | b')' | b'\\') {
                            esc.push(b'\\');
                        }
                        esc.push(b);
                    }
                    // Latin-1 bytes map 1:1 onto chars, so the string stays byte-exact.
                    c.extend(esc.iter().map(|&b| b as char));
                    c.push_str(") Tj ET\n");
                }
            }
        }
        // `c` holds only chars < 256: emit each as one byte.
        let content: Vec<u8> = c.chars().map(|ch| ch as u32 as u8).collect();

        let mut out: Vec<u8> = Vec::with_capacity(content.len() + 1024);
        out.extend_from_slice(b"%PDF-1.4\n%\xE2\xE3\xCF\xD3\n");
        let mut offsets = Vec::new();
        let mut obj = |out: &mut Vec<u8>, body: &[u8]| {
            offsets.push(out.len());
            out.extend_from_slice(format!("{} 0 obj\n", offsets.len()).as_bytes());
            out.extend_from_slice(body);
            out.extend_from_slice(b"\nendobj\n");
        };
        obj(&mut out, b"<< /Type /Catalog /Pages 2 0 R >>");
        obj(&mut out, b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>");
        let page = format!(
            "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {} {}] /Resources << /Font << /F1 4 0 R >> >> /Contents 5 0 R >>",
            pnum(self.width * k),
            pnum(h_pt)
        );
        obj(&mut out, page.as_bytes());
        obj(
            &mut out,
            b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica /Encoding /WinAnsiEncoding >>",
        );
        let mut stream = format!("<< /Length {} >>\nstream\n", content.len()).into_bytes();
        stream.extend_from_slice(&content);
        stream.extend_from_slice(b"\nendstream");
        obj(&mut out, &stream);
        obj(&mut out, b"<< /Producer (omnitrack) >>");
        let xref_at = out.len();
        let n = offsets.len() + 1;
        out.extend_from_slice(format!("xref\n0 {n}\n0000000000 65535 f \n").as_bytes());
        for off in &offsets {
            out.extend_from_slice(format!("{off:010} 00000 n \n").as_bytes());
        }
        out.extend_from_slice(
            format!(
                "trailer\n<< /Size {n} /Root 1 0 R /Info 6 0 R >>\nstartxref\n{xref_at}\n%%EOF\n"
            )
            .as_bytes(),
        );
        out
    }

    /// Writes a PDF of a millimetre canvas (MediaBox = mm * 72 / 25.4 points) atomically.
    pub fn write_pdf(&self, path: &Path) -> Result<()> {
        self.write_pdf_scaled(path, 72.0 / 25.4)
    }

    /// Writes a PDF with `pt_per_unit` points per user unit atomically.
    pub fn write_pdf_scaled(&self, path: &Path, pt_per_unit: f64) -> Result<()> {
        self.check_size()
            .with_context(|| format!("{}", path.display()))?;
        if !(pt_per_unit.is_finite() && pt_per_unit > 0.0) {
            bail!(
                "{}: points per unit must be positive, got {pt_per_unit}",
                path.display()
            );
        }
        let pdf = self.to_pdf(pt_per_unit);
        write_atomic_with(path, |w| w.write_all(&pdf).map_err(Into::into))
    }

    // ------------------------------------------------------------------ dispatch

    /// Writes the canvas in the format given by the extension of `path` (.svg, .png, .pdf,
    /// case-insensitive), atomically.
    pub fn write(&self, path: &Path, opts: &WriteOptions) -> Result<()> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "svg" => self.write_svg(path, opts.svg_unit),
            "png" => self.write_png(path, opts.px_per_unit, opts.dpi),
            "pdf" => self.write_pdf_scaled(path, opts.pt_per_unit),
            "" => bail!(
                "{}: no file extension; use .svg, .png or .pdf",
                path.display()
            ),
            other => bail!(
                "{}: unsupported output format `.{other}`; use .svg, .png or .pdf",
                path.display()
            ),
        }
    }
}

/// OpenCV rasteriser state.
struct Raster {
    ppu: f64,
}

impl Raster {
    /// User point to a shifted OpenCV point (pixel centres at integer coordinates).
    fn pt(&self, p: Pt) -> Point {
        let f = |v: f64| {
            ((v * self.ppu - 0.5).clamp(-4.0e6, 4.0e6) * (1 << SHIFT) as f64).round() as i32
        };
        Point::new(f(p.0), f(p.1))
    }

    fn thickness(&self, width: f64) -> i32 {
        ((width * self.ppu).round() as i32).clamp(1, 10_000)
    }

    fn draw(&self, img: &mut Mat, item: &Item) -> Result<()> {
        match item {
            Item::Polygon {
                rings,
                fill,
                stroke,
            } => {
                let mut pts: Vector<Vector<Point>> = Vector::new();
                for r in rings.iter().filter(|r| r.len() >= 2) {
                    pts.push(r.iter().map(|p| self.pt(*p)).collect());
                }
                if pts.is_empty() {
                    return Ok(());
                }
                if let Some(f) = fill {
                    imgproc::fill_poly(
                        img,
                        &pts,
                        scalar(*f),
                        imgproc::LINE_AA,
                        SHIFT,
                        Point::new(0, 0),
                    )?;
                }
                if let Some(s) = stroke {
                    let t = self.thickness(s.width);
                    imgproc::polylines(
                        img,
                        &pts,
                        true,
                        scalar(s.colour),
                        t,
                        imgproc::LINE_AA,
                        SHIFT,
                    )?;
                }
            }
            Item::Polyline { points, stroke } => {
                if points.len() < 2 {
                    return Ok(());
                }
                let mut pts: Vector<Vector<Point>> = Vector::new();
                pts.push(points.iter().map(|p| self.pt(*p)).collect());
                let t = self.thickness(stroke.width);
                imgproc::polylines(
                    img,
                    &pts,
                    false,
                    scalar(stroke.colour),
                    t,
                    imgproc::LINE_AA,
                    SHIFT,
                )?;
            }
            Item::Circle {
                centre,
                radius,
                fill,
                stroke,
            } => {
                let c = self.pt(*centre);
                let r = ((radius.abs() * self.ppu).min(4.0e6) * (1 << SHIFT) as f64).round() as i32;
                if let Some(f) = fill {
                    imgproc::circle(img, c, r, scalar(*f), -1, imgproc::LINE_AA, SHIFT)?;
                }
                if let Some(s) = stroke {
                    let t = self.thickness(s.width);
                    imgproc::circle(img, c, r, scalar(s.colour), t, imgproc::LINE_AA, SHIFT)?;
                }
            }
            Item::Text(t) => self.text(img, t)?,
        }
        Ok(())
    }

    fn text(&self, img: &mut Mat, t: &Text) -> Result<()> {
        let s = ascii_for_raster(&t.text);
        let size_px = t.size * self.ppu;
        if s.trim().is_empty() || !(1.0..=5000.0).contains(&size_px) {
            return Ok(());
        }
        let mut base = 0;
        let h1 = imgproc::get_text_size("H", FONT, 1.0, 1, &mut base)?
            .height
            .max(1) as f64;
        let scale = CAP_HEIGHT_EM * size_px / h1;
        let thick = ((size_px / 14.0).round() as i32).max(1);
        let sz = imgproc::get_text_size(&s, FONT, scale, thick, &mut base)?;
        let ax = match t.anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => sz.width as f64 / 2.0,
            Anchor::End => sz.width as f64,
        };
        let (x, y) = (t.pos.0 * self.ppu, t.pos.1 * self.ppu);
        let colour = scalar(t.colour);
        if t.rotation_deg == 0.0 {
            let org = Point::new((x - ax).round() as i32, y.round() as i32);
            imgproc::put_text(
                img,
                &s,
                org,
                FONT,
                scale,
                colour,
                thick,
                imgproc::LINE_AA,
                false,
            )?;
            return Ok(());
        }
        // Rotated text: draw it into a mask, rotate the mask into place, blend.
        let m = thick + 2;
        let mut mask = Mat::new_rows_cols_with_default(
            sz.height + base + 2 * m + thick,
            sz.width + 2 * m,
            core::CV_8UC1,
            Scalar::all(0.0),
        )?;
        imgproc::put_text(
            &mut mask,
            &s,
            Point::new(m, m + sz.height),
            FONT,
            scale,
            Scalar::all(255.0),
            thick,
            imgproc::LINE_AA,
            false,
        )?;
        let (am_x, am_y) = (m as f64 + ax, (m + sz.height) as f64);
        let a = t.rotation_deg.to_radians();
        let (cs, sn) = (a.cos(), a.sin());
        // y-down page: counter-clockwise as viewed is [[c, s], [-s, c]].
        let map = |u: f64, v: f64| {
            let (du, dv) = (u - am_x, v - am_y);
            (x + cs * du + sn * dv, y - sn * du + cs * dv)
        };
        let (mw, mh) = (mask.cols() as f64, mask.rows() as f64);
        let corners = [map(0.0, 0.0), map(mw, 0.0), map(mw, mh), map(0.0, mh)];
        let (mut x0, mut y0) = (f64::INFINITY, f64::INFINITY);
        let (mut x1, mut y1) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for &(cx, cy) in &corners {
            (x0, y0, x1, y1) = (x0.min(cx), y0.min(cy), x1.max(cx), y1.max(cy));
        }
        let (x0, y0) = (x0.floor().max(0.0), y0.floor().max(0.0));
        let (x1, y1) = (
            x1.ceil().min(img.cols() as f64),
            y1.ceil().min(img.rows() as f64),
        );
        if x1 <= x0 || y1 <= y0 {
            return Ok(());
        }
        let (rw, rh) = ((x1 - x0) as i32, (y1 - y0) as i32);
        let tx = x - cs * am_x - sn * am_y - x0;
        let ty = y + sn * am_x - cs * am_y - y0;
        let affine = Mat::from_slice_2d(&[[cs, sn, tx], [-sn, cs, ty]])?;
        let mut warped = Mat::default();
        imgproc::warp_affine(
            &mask,
            &mut warped,
            &affine,
            Size::new(rw, rh),
            imgproc::INTER_LINEAR,
            core::BORDER_CONSTANT,
            Scalar::all(0.0),
        )?;
        let ch = img.channels() as usize;
        let cols = img.cols() as usize;
        let col = [t.colour.0 as f64, t.colour.1 as f64, t.colour.2 as f64];
        let wdata = warped.data_bytes()?.to_vec();
        let data = img.data_bytes_mut()?;
        for j in 0..rh as usize {
            for i in 0..rw as usize {
                let alpha = wdata[j * rw as usize + i] as f64 / 255.0;
                if alpha <= 0.0 {
                    continue;
                }
                let idx = ((y0 as usize + j) * cols + x0 as usize + i) * ch;
                for (k, c) in col.iter().enumerate().take(ch) {
                    let d = data[idx + k] as f64;
                    data[idx + k] = (d + (c - d) * alpha).round() as u8;
                }
            }
        }
        Ok(())
    }
}

fn scalar(c: Rgb) -> Scalar {
    Scalar::new(c.0 as f64, c.1 as f64, c.2 as f64, 0.0)
}

/// A number for SVG: at most 4 decimals, no trailing zeros.
fn num(v: f64) -> String {
    trim_num(format!("{v:.4}"))
}

/// A number for PDF: at most 3 decimals, no trailing zeros.
fn pnum(v: f64) -> String {
    trim_num(format!("{v:.3}"))
}

fn trim_num(s: String) -> String {
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".to_string()
    } else {
        s
    }
}

fn svg_stroke(stroke: &Option<Stroke>) -> String {
    match stroke {
        None => r#" stroke="none""#.to_string(),
        Some(s) => format!(
            r#" stroke="{}" stroke-width="{}" stroke-linejoin="round" stroke-linecap="round""#,
            s.colour.hex(),
            num(s.width)
        ),
    }
}

fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' => o.push(' '),
            c => o.push(c),
        }
    }
    o
}

fn pdf_rgb(c: Rgb) -> String {
    format!(
        "{} {} {}",
        pnum(c.0 as f64 / 255.0),
        pnum(c.1 as f64 / 255.0),
        pnum(c.2 as f64 / 255.0)
    )
}

/// Appends a path with its paint operator; `closed` paths may be filled.
fn pdf_paint(
    c: &mut String,
    path: &str,
    fill: Option<Rgb>,
    stroke: Option<Stroke>,
    k: f64,
    closed: bool,
) {
    if let Some(f) = fill {
        let _ = write!(c, "{} rg ", pdf_rgb(f));
    }
    if let Some(s) = stroke {
        let _ = write!(c, "{} RG {} w ", pdf_rgb(s.colour), pnum(s.width * k));
    }
    c.push('\n');
    c.push_str(path);
    let op = match (fill.is_some() && closed, stroke.is_some()) {
        (true, true) => "B*",
        (true, false) => "f*",
        (false, true) => "S",
        (false, false) => "n",
    };
    c.push_str(op);
    c.push('\n');
}

/// Width of `text` set in Helvetica at `size` user units (the PDF and, closely, the SVG
/// width; the PNG's Hershey font is within ~10 %), for layout.
pub fn text_width(text: &str, size: f64) -> f64 {
    helvetica_width(&win_ansi(text)) * size
}

/// Text as WinAnsi bytes: ASCII and Latin-1 kept, other characters become `?`.
fn win_ansi(s: &str) -> Vec<u8> {
    s.chars()
        .map(|ch| match ch as u32 {
            0x20..=0x7e | 0xa0..=0xff => ch as u32 as u8,
            _ => b'?',
        })
        .collect()
}

/// Width of WinAnsi `bytes` in Helvetica, in em (AFM widths / 1000).
fn helvetica_width(bytes: &[u8]) -> f64 {
    #[rustfmt::skip]
    const W: [u16; 95] = [
        278, 278, 355, 556, 556, 889, 667, 191, 333, 333, 389, 584, 278, 333, 278, 278, // 32..47
        556, 556, 556, 556, 556, 556, 556, 556, 556, 556, 278, 278, 584, 584, 584, 556, // 48..63
        1015, 667, 667, 722, 722, 667, 611, 778, 722, 278, 500, 667, 556, 833, 722, 778, // 64..79
        667, 778, 722, 667, 611, 722, 667, 944, 667, 667, 611, 278, 278, 278, 469, 556, // 80..95
        333, 556, 556, 500, 556, 556, 278, 556, 556, 222, 222, 500, 222, 833, 556, 556, // 96..111
        556, 556, 333, 500, 278, 556, 500, 722, 500, 500, 500, 334, 260, 334, 584,      // 112..126
    ];
    bytes
        .iter()
        .map(|&b| match b {
            32..=126 => W[(b - 32) as usize] as f64,
            0xb0 => 400.0,               // degree
            0xb1 | 0xd7 | 0xf7 => 584.0, // plus-minus, multiply, divide
            0xb2 | 0xb3 | 0xb9 => 333.0, // superscripts
            0xb7 => 278.0,               // middle dot
            _ => 556.0,
        })
        .sum::<f64>()
        / 1000.0
}

/// Text for the Hershey font (ASCII only): common symbols spelled out.
fn ascii_for_raster(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            ' '..='~' => o.push(ch),
            '°' => o.push_str("deg"),
            '±' => o.push_str("+/-"),
            'µ' | 'μ' => o.push('u'),
            '×' => o.push('x'),
            'φ' | 'ϕ' => o.push_str("phi"),
            'α' => o.push_str("alpha"),
            '\t' => o.push(' '),
            _ => o.push('?'),
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses the xref table and checks every in-use entry points at "N 0 obj"; returns
    /// the object count.
    fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
        hay.windows(needle.len()).position(|w| w == needle)
    }

    fn rfind(hay: &[u8], needle: &[u8]) -> Option<usize> {
        hay.windows(needle.len()).rposition(|w| w == needle)
    }

    /// The ASCII number starting at `at`.
    fn number_at(pdf: &[u8], at: usize) -> usize {
        let end = pdf[at..].iter().position(|b| !b.is_ascii_digit()).unwrap() + at;
        std::str::from_utf8(&pdf[at..end]).unwrap().parse().unwrap()
    }

    /// Parses the xref table and checks every in-use entry points at "N 0 obj"; returns
    /// the object count. Works on bytes: the file holds non-UTF-8 bytes.
    fn check_pdf_structure(pdf: &[u8]) -> usize {
        assert!(pdf.starts_with(b"%PDF-1.4\n"));
        assert!(pdf.ends_with(b"%%EOF\n"));
        let sx = rfind(pdf, b"startxref\n").expect("startxref");
        let xref_at = number_at(pdf, sx + 10);
        assert!(
            pdf[xref_at..].starts_with(b"xref\n0 "),
            "startxref does not point at xref"
        );
        let n = number_at(pdf, xref_at + 7);
        let entries_at = xref_at + 7 + n.to_string().len() + 1;
        for i in 0..n {
            let e =
                std::str::from_utf8(&pdf[entries_at + i * 20..entries_at + (i + 1) * 20]).unwrap();
            assert!(e.ends_with(" \n"), "xref entry {i} is not 20 bytes: {e:?}");
            if i == 0 {
                assert_eq!(e, "0000000000 65535 f \n");
                continue;
            }
            assert!(e.ends_with(" 00000 n \n"), "{e:?}");
            let off: usize = e[..10].parse().unwrap();
            let want = format!("{i} 0 obj\n");
            assert!(
                pdf[off..].starts_with(want.as_bytes()),
                "xref entry {i} points at the wrong place"
            );
        }
        assert!(
            pdf[entries_at + n * 20..].starts_with(format!("trailer\n<< /Size {n} ").as_bytes())
        );
        // The content stream's /Length matches the bytes between stream and endstream.
        let len = number_at(pdf, find(pdf, b"/Length ").unwrap() + 8);
        let s0 = find(pdf, b"stream\n").unwrap() + 7;
        assert_eq!(&pdf[s0 + len..s0 + len + 10], b"\nendstream");
        n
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
    fn pdf_xref_offsets_point_at_objects() {
        let c = sample_canvas();
        let pdf = c.to_pdf(72.0 / 25.4);
        assert_eq!(check_pdf_structure(&pdf), 7);
        // The checker is not vacuous: one byte inserted before the objects breaks it.
        let mut bad = pdf.clone();
        bad.insert(16, b' ');
        assert!(std::panic::catch_unwind(|| check_pdf_structure(&bad)).is_err());
        let text = String::from_utf8_lossy(&pdf);
        // A4: 210 mm = 595.276 pt, 297 mm = 841.89 pt.
        assert!(text.contains("/MediaBox [0 0 595.276 841.89]"), "{text}");
        // Parentheses escaped, degree sign as WinAnsi 0xB0.
        assert!(pdf.windows(9).any(|w| w == b"A \\(test\\"));
        assert!(pdf.contains(&0xb0));
        // The rectangle's top-left (10, 10) mm is at (28.346, 813.543) pt, y flipped.
        assert!(text.contains("28.346 813.543 m"), "{text}");
    }

    #[test]
    fn pdf_text_anchor_uses_helvetica_widths() {
        // "H" is 0.722 em wide: centred 10-pt text at x = 100 starts at 96.39.
        let mut c = Canvas::new(200.0, 100.0);
        c.text((100.0, 50.0), "H", 10.0, Anchor::Middle, Rgb::BLACK);
        let text = String::from_utf8_lossy(&c.to_pdf(1.0)).to_string();
        assert!(text.contains("1 0 0 1 96.39 50 Tm"), "{text}");
        let mut c = Canvas::new(200.0, 100.0);
        c.text((100.0, 50.0), "Ab", 10.0, Anchor::End, Rgb::BLACK);
        let text = String::from_utf8_lossy(&c.to_pdf(1.0)).to_string();
        // A 667 + b 556 = 1.223 em = 12.23 pt.
        assert!(text.contains("1 0 0 1 87.77 50 Tm"), "{text}");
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
        // 10 px per unit: the square [2, 5) x [1, 3) covers columns 20..49, rows 10..29.
        let mut c = Canvas::new(8.0, 4.0);
        c.rect(2.0, 1.0, 3.0, 2.0, Some(Rgb::BLACK), None);
        let img = c.rasterise(10.0).unwrap();
        assert_eq!((img.cols(), img.rows(), img.channels()), (80, 40, 1));
        let px = |x: i32, y: i32| *img.at_2d::<u8>(y, x).unwrap();
        assert_eq!(px(20, 10), 0);
        assert_eq!(px(49, 29), 0);
        assert_eq!(px(35, 20), 0);
        assert_eq!(px(17, 20), 255);
        assert_eq!(px(52, 20), 255);
        assert_eq!(px(35, 7), 255);
        assert_eq!(px(35, 32), 255);
        // Dark-pixel count within one pixel ring of the exact 30 x 20 = 600.
        let dark = img
            .data_bytes()
            .unwrap()
            .iter()
            .filter(|&&v| v < 128)
            .count() as i64;
        assert!((dark - 600).abs() <= 100, "dark pixels {dark}");
    }

    #[test]
    fn colour_canvas_rasterises_rgb_in_rgb_order() {
        let mut c = Canvas::new(10.0, 10.0);
        c.rect(0.0, 0.0, 10.0, 5.0, Some(Rgb(255, 0, 0)), None);
        let img = c.rasterise(4.0).unwrap();
        assert_eq!(img.channels(), 3);
        let p = img.at_2d::<core::Vec3b>(5, 20).unwrap();
        assert_eq!((p[0], p[1], p[2]), (255, 0, 0));
        let p = img.at_2d::<core::Vec3b>(35, 20).unwrap();
        assert_eq!((p[0], p[1], p[2]), (255, 255, 255));
    }

    #[test]
    fn rotated_text_is_drawn_vertically() {
        // Text rotated 90 deg CCW runs upwards from its anchor: ink above the anchor, in a
        // narrow column, none to the right of it.
        let mut c = Canvas::new(100.0, 100.0);
        c.push(Text::new((50.0, 90.0), "HHHHHH", 8.0).rotation_deg(90.0));
        let img = c.rasterise(2.0).unwrap();
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (i32::MAX, 0, i32::MAX, 0);
        for y in 0..img.rows() {
            for x in 0..img.cols() {
                if *img.at_2d::<u8>(y, x).unwrap() < 128 {
                    xmin = xmin.min(x);
                    xmax = xmax.max(x);
                    ymin = ymin.min(y);
                    ymax = ymax.max(y);
                }
            }
        }
        assert!(ymax <= 181 && ymin < 140, "y {ymin}..{ymax}");
        assert!(xmax <= 101 && xmin >= 80, "x {xmin}..{xmax}");
        assert!(ymax - ymin > 3 * (xmax - xmin), "not vertical");
    }

    #[test]
    fn png_records_dpi_and_size() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        let mut c = Canvas::new(25.4, 50.8); // 1 x 2 inches
        c.rect(0.0, 0.0, 12.7, 12.7, Some(Rgb::BLACK), None);
        c.write(&p, &WriteOptions::print(300.0)).unwrap();
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&p).unwrap()));
        let reader = dec.read_info().unwrap();
        let info = reader.info();
        assert_eq!((info.width, info.height), (300, 600));
        assert_eq!(info.color_type, png::ColorType::Grayscale);
        let dims = info.pixel_dims.unwrap();
        assert_eq!(
            (dims.xppu, dims.yppu, dims.unit),
            (11811, 11811, png::Unit::Meter)
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn write_dispatches_by_extension_and_rejects_others() {
        let dir = tempfile::tempdir().unwrap();
        let c = sample_canvas();
        let o = WriteOptions::print(72.0);
        c.write(&dir.path().join("x.SVG"), &o).unwrap();
        c.write(&dir.path().join("x.pdf"), &o).unwrap();
        assert!(std::fs::read_to_string(dir.path().join("x.SVG"))
            .unwrap()
            .contains("<svg"));
        assert!(std::fs::read(dir.path().join("x.pdf"))
            .unwrap()
            .starts_with(b"%PDF-1.4"));
        let e = c
            .write(&dir.path().join("x.jpg"), &o)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("x.jpg") && e.contains(".jpg") && e.contains(".svg, .png or .pdf"),
            "{e}"
        );
        let e = c
            .write(&dir.path().join("noext"), &o)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no file extension"), "{e}");
        // Too large a raster is refused with a clear error and no file.
        let big = Canvas::new(841.0, 1189.0);
        let e = format!(
            "{:#}",
            big.write(&dir.path().join("big.png"), &WriteOptions::print(2400.0))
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
        assert_eq!(pnum(595.2755905), "595.276");
        assert_eq!(Rgb(255, 16, 0).hex(), "#ff1000");
        assert_eq!(Rgb::BLACK.lerp(Rgb::WHITE, 0.5), Rgb::grey(128));
    }
}
