//! One frame's pixels to a measurement: a decoded frame's luma plane borrowed as a Mat (no
//! copy), an image, or a Motion-JPEG frame decoded only as far as the tracker asks
//! ([`crate::track::jpeg_frame`]).

use crate::track::run::decode::{JpegPacket, Pixels};
use crate::track::tracker::{Measurement, Tracker};
use anyhow::Result;
use opencv::core::Mat;

/// What one frame gave.
pub(super) enum Measured {
    /// The robot's pose.
    Pose(Measurement),
    /// No measurement (not found, not trusted).
    Nothing,
    /// The frame did not decode (a damaged Motion-JPEG frame): not measured, counted.
    Damaged,
}

/// Tracks one frame's pixels of a `size` frame.
pub(super) fn measure(
    tracker: &mut Tracker,
    jpeg: &mut JpegState,
    pixels: &Pixels,
    size: (i32, i32),
) -> Result<Measured> {
    let m = match pixels {
        Pixels::Image(mat) => tracker.process(mat)?,
        Pixels::Frame(f) => {
            let p = crate::io::video::luma_of(f);
            if (p.width, p.height) != (size.0 as usize, size.1 as usize)
                || p.data.len() < p.stride * (p.height - 1) + p.width
            {
                anyhow::bail!(
                    "a decoded frame of {}x{} for {}x{}",
                    p.width,
                    p.height,
                    size.0,
                    size.1
                );
            }
            // SAFETY: the Mat borrows the frame's plane (checked above to hold height rows of
            // width bytes, stride apart) only while the frame lives, read-only, in this call.
            let mat = unsafe {
                Mat::new_rows_cols_with_data_unsafe(
                    size.1,
                    size.0,
                    opencv::core::CV_8UC1,
                    p.data.as_ptr() as *mut std::ffi::c_void,
                    p.stride,
                )?
            };
            tracker.process(&mat)?
        }
        Pixels::Luma(buf) => {
            let mat = Mat::new_rows_cols_with_data(size.1, size.0, buf.as_slice())?;
            tracker.process(&mat)?
        }
        Pixels::Jpeg(packet) => match jpeg.process(tracker, packet, size) {
            Ok(m) => m,
            Err(JpegOutcome::Damaged) => return Ok(Measured::Damaged),
            Err(JpegOutcome::Failed(e)) => return Err(e),
        },
    };
    Ok(m.map_or(Measured::Nothing, Measured::Pose))
}

/// The Motion-JPEG decoder of a run and its scratch buffer (created on the first frame).
#[derive(Default)]
pub(super) struct JpegState {
    decoder: Option<crate::io::jpeg::JpegDecoder>,
    scratch: Vec<u8>,
}

/// Why a Motion-JPEG frame gave no measurement and no error of the tracker's.
enum JpegOutcome {
    /// The frame did not decode (damaged): not measured, counted.
    Damaged,
    /// Any other failure.
    Failed(anyhow::Error),
}

impl JpegState {
    /// Tracks one encoded frame, decoding only what the tracker asks for.
    fn process(
        &mut self,
        tracker: &mut Tracker,
        packet: &JpegPacket,
        size: (i32, i32),
    ) -> std::result::Result<Option<Measurement>, JpegOutcome> {
        if self.decoder.is_none() {
            self.decoder = Some(crate::io::jpeg::JpegDecoder::new().map_err(JpegOutcome::Failed)?);
        }
        // The decode stops after the rows it needs: damage below them shows only here.
        if crate::io::jpeg::structure_damage(&packet.data).is_some() {
            return Err(JpegOutcome::Damaged);
        }
        let mut frame = crate::track::jpeg_frame::JpegFrame {
            data: &packet.data,
            ahead: packet.ahead.map(|r| (r, packet.grey.as_slice())),
            size,
            decoder: self.decoder.as_mut().expect("created above"),
            scratch: &mut self.scratch,
            failed: false,
        };
        match tracker.process_frame(&mut frame) {
            Ok(m) => Ok(m),
            Err(_) if frame.failed => Err(JpegOutcome::Damaged),
            Err(e) => Err(JpegOutcome::Failed(e)),
        }
    }
}
