//! A Motion-JPEG frame as the tracker reads it: still encoded, decoded by libjpeg-turbo
//! only as far as the tracker asks (the rows and columns of its search region, or the
//! whole frame when the marker has to be searched for), always straight to grey.

use crate::io::jpeg::{JpegDecoder, PixelRect};
use crate::track::tracker::GrayFrame;
use anyhow::{bail, Result};
use opencv::core::{Mat, Rect, CV_8UC1};
use opencv::prelude::*;

/// One encoded frame with the decoder and scratch buffer it decodes with.
pub struct JpegFrame<'a> {
    /// The JPEG data.
    pub data: &'a [u8],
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
        let got = match self
            .decoder
            .decode_gray(self.data, 1, Some(want), self.scratch)
        {
            Ok(g) => g,
            Err(e) => {
                self.failed = true;
                return Err(e);
            }
        };
        if got.y != want.y || got.height != want.height || got.x > want.x {
            bail!("JPEG: cropped {got:?} for {want:?}");
        }
        // SAFETY: create() allocates rows x cols of CV_8UC1 before the bytes are written.
        unsafe { dst.create_rows_cols(rect.height, rect.width, CV_8UC1)? };
        let out = dst.data_bytes_mut()?;
        let dx = want.x - got.x;
        for (r, row) in out.chunks_exact_mut(want.width).enumerate() {
            let s = r * got.width + dx;
            row.copy_from_slice(&self.scratch[s..s + want.width]);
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
