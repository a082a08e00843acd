//! A small vector drawing layer with ONE drawing path, used both for plots and for
//! printable documents at exact physical scale: a [`Canvas`] is written as SVG by the
//! writer in this module, and PNG and PDF are made from that same SVG by maintained
//! libraries (usvg parses it; resvg on tiny-skia rasterises it; svg2pdf converts it), so
//! the three formats cannot disagree about geometry or text.
//!
//! A [`Canvas`] holds items in user units with the origin at the top-left corner and y
//! pointing down, as on a page. For printables the user unit is the millimetre: the SVG
//! gets `width="...mm"` and a `viewBox` in millimetres, the PDF page a MediaBox of exactly
//! width x height x [`WriteOptions::pt_per_unit`] points (`mm * 72 / 25.4`), and the PNG a
//! pHYs chunk with the print resolution, so every output prints at 1:1. For plots the user
//! unit is the CSS pixel.
//!
//! Text is set in DejaVu Sans (Debian package `fonts-dejavu-core`, installed by
//! `make deps`), read once from its font file into a font database that holds only that
//! font. The SVG names it in `font-family`, resvg fills its glyph outlines in the PNG and
//! svg2pdf embeds a subset of it in the PDF, so everything the font covers (`°`, `±`, `µ`,
//! `×`, Greek) appears as written. [`text_width`] shapes with the same font (rustybuzz, as
//! usvg does) for layout. Without the font file, PNG and PDF output fail with an error
//! naming the file; SVG output still works and [`text_width`] falls back to 0.6 em per
//! character.
//!
//! PNG: the SVG is parsed once and rendered in horizontal strips of at most
//! [`STRIP_PIXELS`] pixels (32 MB of tiny-skia RGBA), each streamed into the `png` encoder,
//! so memory stays bounded (writing an A0 sheet at 300 dpi, 9933 x 14043 px, peaks at
//! ~115 MB for the whole command).
//! The background is the strip's paper colour rather than a rectangle painted over it. The
//! `png` crate writes the pHYs chunk (tiny-skia's own encoder does not). A canvas whose
//! colours are all grey is written single-channel. tiny-skia anti-aliases by pixel
//! coverage (4 sub-rows per pixel), so an edge located by its grey levels lies on the true
//! outline to about 1/8 px: 0.012 mm at most at 300 dpi in the tests, rotated markers
//! included. PDF: svg2pdf keeps the geometry in user units under one scale to points.
//!
//! Seams: filled areas are even-odd multi-ring paths ([`Item::Polygon`]). A marker is drawn
//! as ONE path whose rings are the outline of the union of its black cells (see
//! `crate::report::print`), never as abutting squares, so no viewer or rasteriser can show a
//! hairline seam between adjacent black cells (anti-aliasing two abutting edges separately
//! leaves a light line; one outline has no interior edges). No `shape-rendering` hints are
//! needed, so rotated markers stay anti-aliased on screen.

use crate::io::write_atomic_with;
use anyhow::{anyhow, bail, Context, Result};
use resvg::tiny_skia;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::sync::{Arc, OnceLock};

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
    /// The text (one line, set in [`FONT_FAMILY`] in every format; any character the font
    /// covers, `°`, `±`, `µ`, `×` and Greek included). Runs of white space collapse to one
    /// space, as SVG does.
    pub text: String,
    /// Font size (em height) in user units; capital letters are ~0.73 of it.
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
        let stroke_ok = |s: &Option<Stroke>| s.is_none_or(|s| s.width.is_finite());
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

/// Largest PNG raster accepted, bytes of image data (an A0 sheet at 600 dpi grey is
/// ~0.56 GB). The raster is streamed in strips, so this bounds the file and the time, not
/// the memory.
const MAX_RASTER_BYTES: f64 = 1.2e9;
/// Largest strip rasterised at once, pixels (tiny-skia's pixmap holds 4 bytes per pixel).
pub const STRIP_PIXELS: usize = 1 << 23;
/// The font family every text is set in, in every format.
pub const FONT_FAMILY: &str = "DejaVu Sans";
/// The font file read for [`FONT_FAMILY`] (Debian package `fonts-dejavu-core`).
pub const FONT_FILE: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
/// `font-family` written into the SVG: the font, then a generic family for other viewers.
const SVG_FONT_FAMILY: &str = "'DejaVu Sans', sans-serif";
/// Advance per character assumed by [`text_width`] when the font cannot be loaded, em
/// (typical of DejaVu Sans: digits are 0.636 em, lower case 0.28 to 0.98 em).
const FALLBACK_ADVANCE_EM: f64 = 0.6;

/// A rendered raster: 8-bit grey (1 channel) or RGB (3 channels), rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RasterImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// 1 (grey) or 3 (RGB).
    pub channels: usize,
    /// Row-major pixel data, `channels` bytes per pixel, no padding.
    pub data: Vec<u8>,
}

impl RasterImage {
    /// The channel values of pixel (x, y) (column, row).
    pub fn pixel(&self, x: u32, y: u32) -> &[u8] {
        let i = (y as usize * self.width as usize + x as usize) * self.channels;
        &self.data[i..i + self.channels]
    }
}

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
        let s_ok = |s: &Option<Stroke>| s.is_none_or(|s| s.colour.is_grey());
        let f_ok = |f: &Option<Rgb>| f.is_none_or(|f| f.is_grey());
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
        self.svg_document(unit, true)
    }

    /// [`Canvas::to_svg`], with or without the background rectangle (rasters paint the
    /// background as their paper instead: one pass fewer over every pixel).
    fn svg_document(&self, unit: &str, with_background: bool) -> String {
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
        if let Some(bg) = self.background.filter(|_| with_background) {
            let _ = writeln!(
                s,
                r#"<rect x="0" y="0" width="{}" height="{}" fill="{}"/>"#,
                num(self.width),
                num(self.height),
                bg.hex()
            );
        }
        for item in self.items.iter().filter(|i| i.is_finite()) {
            svg_item(&mut s, item);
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

    // ------------------------------------------------------------------ PNG and PDF, from the SVG

    /// The canvas's SVG ([`Canvas::to_svg`] with one user unit per SVG pixel, so the tree
    /// needs no unit conversion; the background rectangle only `with_background`) parsed by
    /// usvg, text resolved against [`FONT_FAMILY`].
    fn usvg_tree(&self, with_background: bool) -> Result<usvg::Tree> {
        self.check_size()?;
        let font = font()?;
        let opt = usvg::Options {
            font_family: FONT_FAMILY.to_string(),
            fontdb: Arc::clone(&font.db),
            ..usvg::Options::default()
        };
        usvg::Tree::from_str(&self.svg_document("px", with_background), &opt)
            .context("usvg cannot parse the canvas's own SVG")
    }

    /// Pixel size and channel count of the raster at `px_per_unit`: round(width *
    /// px_per_unit) x round(height * px_per_unit), at least 1 x 1; refused when too large.
    fn raster_size(&self, px_per_unit: f64) -> Result<(u32, u32, usize)> {
        self.check_size()?;
        check_px_per_unit(px_per_unit)?;
        let w_px = (self.width * px_per_unit).round().max(1.0);
        let h_px = (self.height * px_per_unit).round().max(1.0);
        let channels = if self.is_greyscale() { 1 } else { 3 };
        check_raster_bytes(w_px, h_px, channels)?;
        Ok((w_px as u32, h_px as u32, channels))
    }

    /// A job rendering the pixels `origin` + [0, size) of the raster at `px_per_unit`.
    fn raster_job(
        &self,
        px_per_unit: f64,
        origin: (i64, i64),
        size: (u32, u32),
    ) -> Result<RasterJob> {
        Ok(RasterJob {
            tree: self.usvg_tree(false)?,
            px_per_unit,
            origin,
            size,
            grey: self.is_greyscale(),
            paper: self.background.unwrap_or(Rgb::WHITE),
            strip_pixels: STRIP_PIXELS,
        })
    }

    /// Rasterises the canvas at `px_per_unit` pixels per user unit (resvg on tiny-skia,
    /// from [`Canvas::to_svg`], on white): grey when [`Canvas::is_greyscale`], else RGB.
    /// Size as [`Canvas::write_png`]; pixel (i, j) covers user coordinates
    /// [i, i + 1) / px_per_unit x [j, j + 1) / px_per_unit.
    pub fn rasterise(&self, px_per_unit: f64) -> Result<RasterImage> {
        let (w, h, _) = self.raster_size(px_per_unit)?;
        self.rasterise_window(px_per_unit, (0, 0), (w, h))
    }

    /// The pixels [x0, x0 + w) x [y0, y0 + h) of the raster at `px_per_unit`, identical to
    /// those of [`Canvas::rasterise`] (pixels beyond the canvas show the background, else
    /// white): a detail of a large page without rendering all of it.
    pub fn rasterise_window(
        &self,
        px_per_unit: f64,
        (x0, y0): (i64, i64),
        (w, h): (u32, u32),
    ) -> Result<RasterImage> {
        check_px_per_unit(px_per_unit)?;
        let channels = if self.is_greyscale() { 1 } else { 3 };
        if w == 0 || h == 0 {
            bail!("the raster window {w} x {h} px is empty");
        }
        check_raster_bytes(w as f64, h as f64, channels)?;
        let mut data = Vec::with_capacity(w as usize * h as usize * channels);
        self.raster_job(px_per_unit, (x0, y0), (w, h))?
            .run(|rows| {
                data.extend_from_slice(rows);
                Ok(())
            })?;
        Ok(RasterImage {
            width: w,
            height: h,
            channels,
            data,
        })
    }

    /// Rasterises at `px_per_unit` (see [`Canvas::rasterise`]) and writes an 8-bit PNG
    /// (grey or RGB) atomically, strip by strip, so memory stays bounded; with `dpi`, a
    /// pHYs chunk of round(dpi / 0.0254) pixels per metre so printers print it at scale
    /// (for millimetre canvases use px_per_unit = dpi / 25.4).
    pub fn write_png(&self, path: &Path, px_per_unit: f64, dpi: Option<f64>) -> Result<()> {
        if let Some(d) = dpi {
            if !(d.is_finite() && d > 0.0) {
                bail!("{}: dpi must be positive, got {d}", path.display());
            }
        }
        let (job, channels) = self
            .raster_size(px_per_unit)
            .and_then(|(w, h, c)| Ok((self.raster_job(px_per_unit, (0, 0), (w, h))?, c)))
            .with_context(|| format!("{}: cannot rasterise", path.display()))?;
        let (w, h) = job.size;
        write_atomic_with(path, |out| {
            let mut enc = png::Encoder::new(out, w, h);
            enc.set_color(if channels == 1 {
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
            let mut stream = writer.stream_writer()?;
            job.run(|rows| stream.write_all(rows).map_err(Into::into))?;
            stream.finish()?;
            writer.finish()?;
            Ok(())
        })
    }

    /// The canvas as a one-page PDF made by svg2pdf from [`Canvas::to_svg`]: the MediaBox is
    /// width x height x `pt_per_unit` points (72 / 25.4 for millimetres), text is real text
    /// in an embedded subset of [`FONT_FAMILY`], content streams are compressed.
    pub fn to_pdf(&self, pt_per_unit: f64) -> Result<Vec<u8>> {
        if !(pt_per_unit.is_finite() && pt_per_unit > 0.0) {
            bail!("points per unit must be positive, got {pt_per_unit}");
        }
        let tree = self.usvg_tree(true)?;
        // svg2pdf maps one SVG pixel to 72 / dpi points; one SVG pixel is one user unit.
        let page = svg2pdf::PageOptions {
            dpi: (72.0 / pt_per_unit) as f32,
        };
        svg2pdf::to_pdf(&tree, svg2pdf::ConversionOptions::default(), page)
            .map_err(|e| anyhow!("svg2pdf cannot convert the canvas: {e}"))
    }

    /// Writes a PDF of a millimetre canvas (MediaBox = mm * 72 / 25.4 points) atomically.
    pub fn write_pdf(&self, path: &Path) -> Result<()> {
        self.write_pdf_scaled(path, 72.0 / 25.4)
    }

    /// Writes a PDF with `pt_per_unit` points per user unit atomically.
    pub fn write_pdf_scaled(&self, path: &Path, pt_per_unit: f64) -> Result<()> {
        self.check_size()
            .with_context(|| format!("{}", path.display()))?;
        let pdf = self
            .to_pdf(pt_per_unit)
            .with_context(|| format!("{}: cannot make the PDF", path.display()))?;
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

/// Appends one item's SVG element to `s` (empty paths and polylines are left out).
fn svg_item(s: &mut String, item: &Item) {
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
                return;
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
                return;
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
                r#"<text x="{}" y="{}" font-family="{}" font-size="{}" text-anchor="{}" fill="{}"{}>{}</text>"#,
                num(t.pos.0),
                num(t.pos.1),
                SVG_FONT_FAMILY,
                num(t.size),
                anchor,
                t.colour.hex(),
                rot,
                xml_escape(&t.text)
            );
        }
    }
}

/// A number for SVG: at most 4 decimals, no trailing zeros.
fn num(v: f64) -> String {
    trim_num(format!("{v:.4}"))
}

/// A number for PDF: at most 3 decimals, no trailing zeros.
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

fn check_px_per_unit(px_per_unit: f64) -> Result<()> {
    if !(px_per_unit.is_finite() && px_per_unit > 0.0) {
        bail!("pixels per unit must be positive, got {px_per_unit}");
    }
    Ok(())
}

fn check_raster_bytes(w_px: f64, h_px: f64, channels: usize) -> Result<()> {
    let bytes = w_px * h_px * channels as f64;
    if w_px > 100_000.0 || h_px > 100_000.0 || bytes > MAX_RASTER_BYTES {
        bail!(
            "the image would be {} x {} px ({:.0} MB): lower the resolution",
            w_px,
            h_px,
            bytes / 1e6
        );
    }
    Ok(())
}

/// A raster to render: the pixels `origin` + [0, size) of `tree` (SVG pixels = user units,
/// background left out) at `px_per_unit`, on `paper`.
struct RasterJob {
    tree: usvg::Tree,
    px_per_unit: f64,
    origin: (i64, i64),
    size: (u32, u32),
    /// Every colour is grey: one byte per pixel (red is the level), else RGB.
    grey: bool,
    paper: Rgb,
    /// Largest strip rendered at once, pixels.
    strip_pixels: usize,
}

impl RasterJob {
    /// Renders top to bottom in strips of at most `strip_pixels`, handing each strip's rows
    /// to `sink` as grey or RGB bytes. Everything is opaque, so tiny-skia's premultiplied
    /// RGBA is the plain colour.
    fn run(&self, mut sink: impl FnMut(&[u8]) -> Result<()>) -> Result<()> {
        let ((x0, y0), (w, h)) = (self.origin, self.size);
        let rows = (self.strip_pixels / w as usize).clamp(1, h as usize) as u32;
        let mut pixmap = tiny_skia::Pixmap::new(w, rows)
            .ok_or_else(|| anyhow!("cannot allocate a {w} x {rows} px strip"))?;
        let channels = if self.grey { 1 } else { 3 };
        let mut out = Vec::with_capacity(w as usize * rows as usize * channels);
        let paper = tiny_skia::Color::from_rgba8(self.paper.0, self.paper.1, self.paper.2, 255);
        let s = self.px_per_unit as f32;
        let mut done = 0;
        while done < h {
            let n = rows.min(h - done);
            pixmap.fill(paper);
            let top = y0 + done as i64;
            let ts = tiny_skia::Transform::from_row(s, 0.0, 0.0, s, -(x0 as f32), -(top as f32));
            resvg::render(&self.tree, ts, &mut pixmap.as_mut());
            let px = &pixmap.data()[..w as usize * n as usize * 4];
            out.clear();
            if self.grey {
                out.extend(px.chunks_exact(4).map(|p| p[0]));
            } else {
                for p in px.chunks_exact(4) {
                    out.extend_from_slice(&p[..3]);
                }
            }
            sink(&out)?;
            done += n;
        }
        Ok(())
    }
}

/// The loaded font: a font database holding only [`FONT_FAMILY`] (shared by every usvg
/// tree, so resvg and svg2pdf use it) and the same face for shaping in [`text_width`].
struct Font {
    db: Arc<usvg::fontdb::Database>,
    face: rustybuzz::Face<'static>,
}

/// The font, read from [`FONT_FILE`] on first use (the outcome, error included, is kept).
fn font() -> Result<&'static Font> {
    static FONT: OnceLock<std::result::Result<Font, String>> = OnceLock::new();
    FONT.get_or_init(|| load_font(Path::new(FONT_FILE)).map_err(|e| format!("{e:#}")))
        .as_ref()
        .map_err(|e| anyhow!("{e}"))
}

fn load_font(path: &Path) -> Result<Font> {
    let data = std::fs::read(path).with_context(|| {
        format!(
            "cannot read the font file {} ({FONT_FAMILY}, needed for PNG and PDF output): \
             install the Debian package fonts-dejavu-core (`make deps`)",
            path.display()
        )
    })?;
    // Read once and kept for the whole run, so the shaping face may borrow it.
    let data: &'static [u8] = Box::leak(data.into_boxed_slice());
    let face = rustybuzz::Face::from_slice(data, 0)
        .ok_or_else(|| anyhow!("{}: not a readable TrueType font", path.display()))?;
    let mut db = usvg::fontdb::Database::new();
    db.load_font_source(usvg::fontdb::Source::Binary(Arc::new(data)));
    if !db
        .faces()
        .any(|f| f.families.iter().any(|(name, _)| name == FONT_FAMILY))
    {
        bail!("{}: the font is not {FONT_FAMILY}", path.display());
    }
    db.set_sans_serif_family(FONT_FAMILY);
    Ok(Font {
        db: Arc::new(db),
        face,
    })
}

/// The text as SVG lays it out (default `xml:space`): ASCII white space and control
/// characters become spaces, runs of them collapse to one, leading and trailing ones go.
fn collapse_white_space(text: &str) -> String {
    let mut o = String::with_capacity(text.len());
    for word in text
        .split(|c: char| c == ' ' || (c as u32) < 0x20)
        .filter(|w| !w.is_empty())
    {
        if !o.is_empty() {
            o.push(' ');
        }
        o.push_str(word);
    }
    o
}

/// Width of `text` set in [`FONT_FAMILY`] at `size` user units, for layout: the sum of the
/// glyph advances after shaping with the font (rustybuzz, as usvg shapes, kerning
/// included), white space collapsed as SVG does, so it is the width every format draws.
/// When the font cannot be loaded (PNG and PDF output then fail with an error naming the
/// font file; SVG output does not need it), 0.6 em per character.
pub fn text_width(text: &str, size: f64) -> f64 {
    let text = collapse_white_space(text);
    match font() {
        Ok(f) => {
            let mut buf = rustybuzz::UnicodeBuffer::new();
            buf.push_str(&text);
            buf.guess_segment_properties();
            let glyphs = rustybuzz::shape(&f.face, &[], buf);
            let advance: i64 = glyphs
                .glyph_positions()
                .iter()
                .map(|p| p.x_advance as i64)
                .sum();
            advance as f64 / f.face.units_per_em() as f64 * size
        }
        Err(_) => text.chars().count() as f64 * FALLBACK_ADVANCE_EM * size,
    }
}

#[cfg(test)]
mod tests {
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
            c.write(&p, &WriteOptions::print(dpi)).unwrap();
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
        c.write(&p, &WriteOptions::screen(2.0)).unwrap();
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
        c.write(&dir.path().join("x.SVG"), &o).unwrap();
        c.write(&dir.path().join("x.pdf"), &o).unwrap();
        assert!(std::fs::read_to_string(dir.path().join("x.SVG"))
            .unwrap()
            .contains("<svg"));
        assert!(std::fs::read(dir.path().join("x.pdf"))
            .unwrap()
            .starts_with(b"%PDF-"));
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
        assert_eq!(Rgb(255, 16, 0).hex(), "#ff1000");
        assert_eq!(Rgb::BLACK.lerp(Rgb::WHITE, 0.5), Rgb::grey(128));
    }
}
