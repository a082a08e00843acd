//! A Motion-JPEG frame as the tracker reads it: still encoded, decoded by libjpeg-turbo
//! only as far as the tracker asks (the rows and columns of its search region, or the
//! whole frame when the marker has to be searched for), always straight to grey. The
//! search region is usually decoded already, on the decoding thread: requests inside it
//! are served from it.

use crate::io::jpeg::{JpegDecoder, PixelRect};
use crate::track::tracker::GrayFrame;
use anyhow::{bail, Result};
use opencv::core::{Mat, Rect, CV_8UC1};
use opencv::prelude::*;

/// One encoded frame with the decoder and scratch buffer it decodes with.
pub struct JpegFrame<'a> {
    /// The JPEG data.
    pub data: &'a [u8],
    /// A rectangle already decoded (on the decoding thread) and its grey pixels, rows of
    /// its width: requests inside it are served from it.
    pub ahead: Option<(PixelRect, &'a [u8])>,
    /// The frame's size (px), as the stream states it.
    pub size: (i32, i32),
    /// The decoder.
    pub decoder: &'a mut JpegDecoder,
    /// Scratch for cropped decodes (reused).
    pub scratch: &'a mut Vec<u8>,
    /// Set when decoding failed (a damaged frame): the error is the decoder's, not the
    /// tracker's.
    pub failed: bool,
}

impl GrayFrame for JpegFrame<'_> {
    fn size(&self) -> (i32, i32) {
        self.size
    }

    fn gray_roi(&mut self, rect: Rect, dst: &mut Mat) -> Result<()> {
        let want = PixelRect {
            x: rect.x as usize,
            y: rect.y as usize,
            width: rect.width as usize,
            height: rect.height as usize,
        };
        let (got, pixels) = match self.ahead {
            Some((a, px)) if contains(&a, &want) => (a, px),
            _ => match self
                .decoder
                .decode_gray(self.data, 1, Some(want), self.scratch)
            {
                Ok(g) => (g, self.scratch.as_slice()),
                Err(e) => {
                    self.failed = true;
                    return Err(e);
                }
            },
        };
        if !contains(&got, &want) {
            bail!("JPEG: cropped {got:?} for {want:?}");
        }
        // SAFETY: create() allocates rows x cols of CV_8UC1 before the bytes are written.
        unsafe { dst.create_rows_cols(rect.height, rect.width, CV_8UC1)? };
        let out = dst.data_bytes_mut()?;
        let (dx, dy) = (want.x - got.x, want.y - got.y);
        for (r, row) in out.chunks_exact_mut(want.width).enumerate() {
            let s = (r + dy) * got.width + dx;
            row.copy_from_slice(&pixels[s..s + want.width]);
        }
        Ok(())
    }

    fn gray_full(&mut self, dst: &mut Mat) -> Result<()> {
        // SAFETY: as above.
        unsafe { dst.create_rows_cols(self.size.1, self.size.0, CV_8UC1)? };
        if let Err(e) = self
            .decoder
            .decode_gray_full_into(self.data, dst.data_bytes_mut()?)
        {
            self.failed = true;
            return Err(e);
        }
        Ok(())
    }
}

/// Whether rectangle `outer` holds all of `inner`.
fn contains(outer: &PixelRect, inner: &PixelRect) -> bool {
    outer.x <= inner.x
        && outer.y <= inner.y
        && outer.x + outer.width >= inner.x + inner.width
        && outer.y + outer.height >= inner.y + inner.height
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grey JPEG with a pattern that differs in every 8 x 8 block.
    fn jpeg(w: u32, h: u32) -> Vec<u8> {
        let img = image::GrayImage::from_fn(w, h, |x, y| {
            image::Luma([((x * 7 + y * 13 + (x / 8) * (y / 8)) % 251) as u8])
        });
        let mut bytes = Vec::new();
        let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90);
        image::DynamicImage::ImageLuma8(img)
            .write_with_encoder(enc)
            .unwrap();
        bytes
    }

    #[test]
    fn a_region_decoded_ahead_serves_requests_inside_it_with_the_same_pixels() {
        let data = jpeg(320, 240);
        let mut decoder = JpegDecoder::new().unwrap();
        let mut grey = Vec::new();
        let ahead_rect = PixelRect {
            x: 40,
            y: 30,
            width: 200,
            height: 150,
        };
        let got = decoder
            .decode_gray(&data, 1, Some(ahead_rect), &mut grey)
            .unwrap();
        let mut scratch = Vec::new();
        let mut read = |ahead: Option<(PixelRect, &[u8])>, rect: Rect| {
            let mut frame = JpegFrame {
                data: &data,
                ahead,
                size: (320, 240),
                decoder: &mut decoder,
                scratch: &mut scratch,
                failed: false,
            };
            let mut m = Mat::default();
            frame.gray_roi(rect, &mut m).unwrap();
            m.data_bytes().unwrap().to_vec()
        };
        let marked = vec![7u8; grey.len()];
        // Inside the region decoded ahead: served from it (the marked copy shows it), with
        // the pixels a direct decode gives.
        let inside = Rect::new(61, 45, 101, 77);
        let direct = read(None, inside);
        assert_eq!(direct.len(), 101 * 77);
        assert_eq!(read(Some((got, grey.as_slice())), inside), direct);
        assert!(read(Some((got, marked.as_slice())), inside)
            .iter()
            .all(|&v| v == 7));
        // Reaching outside it: decoded afresh.
        let outside = Rect::new(200, 100, 100, 100);
        assert_eq!(
            read(Some((got, marked.as_slice())), outside),
            read(None, outside)
        );
        // A region decoded ahead that is never asked for changes nothing: it is the
        // rectangle asked for, or more to the left (aligned to the MCU).
        assert!(
            got.x <= 40 && got.x + got.width >= 240 && got.y == 30,
            "{got:?}"
        );
    }
}
