//! The PNG writer and rasteriser: the canvas's SVG rendered by resvg on tiny-skia in
//! horizontal strips of at most [`STRIP_PIXELS`] pixels, grey or RGB, streamed into the
//! `png` encoder with the print resolution in its pHYs chunk.

use super::{Canvas, Rgb};
use crate::io::OutputSet;
use anyhow::{anyhow, bail, Context, Result};
use resvg::tiny_skia;
use std::io::Write as _;
use std::path::Path;

/// Largest PNG raster accepted, bytes of image data (an A0 sheet at 600 dpi grey is
/// ~0.56 GB). The raster is streamed in strips, so this bounds the file and the time, not
/// the memory.
const MAX_RASTER_BYTES: f64 = 1.2e9;
/// Largest strip rasterised at once, pixels (tiny-skia's pixmap holds 4 bytes per pixel).
pub const STRIP_PIXELS: usize = 1 << 23;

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
    pub(super) fn raster_job(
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
    /// (grey or RGB) into the output set, strip by strip, so memory stays bounded; with `dpi`, a
    /// pHYs chunk of round(dpi / 0.0254) pixels per metre so printers print it at scale
    /// (for millimetre canvases use px_per_unit = dpi / 25.4).
    pub fn write_png(
        &self,
        set: &OutputSet,
        path: &Path,
        px_per_unit: f64,
        dpi: Option<f64>,
    ) -> Result<()> {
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
        set.write_with(path, |out| {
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
pub(super) struct RasterJob {
    pub(super) tree: usvg::Tree,
    pub(super) px_per_unit: f64,
    pub(super) origin: (i64, i64),
    pub(super) size: (u32, u32),
    /// Every colour is grey: one byte per pixel (red is the level), else RGB.
    pub(super) grey: bool,
    pub(super) paper: Rgb,
    /// Largest strip rendered at once, pixels.
    pub(super) strip_pixels: usize,
}

impl RasterJob {
    /// Renders top to bottom in strips of at most `strip_pixels`, handing each strip's rows
    /// to `sink` as grey or RGB bytes. Everything is opaque, so tiny-skia's premultiplied
    /// RGBA is the plain colour.
    pub(super) fn run(&self, mut sink: impl FnMut(&[u8]) -> Result<()>) -> Result<()> {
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
