//! What a caller may add to a run without changing what is measured: its own stop, a
//! look at the opened video before decoding starts (to record it), and an observer of
//! every frame with its pixels and what the tracker made of it (the console's live view,
//! `track --overlay`).

use super::decode::Pixels;
use crate::io::video::VideoReader;
use crate::track::tracker::Measurement;
use anyhow::Result;
use opencv::prelude::*;

/// What a caller may add to a run beyond its options: a stop it controls, a look at the
/// opened video before decoding starts (to record it), and an observer of every frame
/// (a live view). None of these changes what is measured.
#[derive(Default)]
pub struct RunHooks<'a> {
    /// Ends the run after the frame in hand when set (as a graceful stop does).
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Called once with the opened video or camera, before its first frame is read.
    #[allow(clippy::type_complexity)]
    pub on_open: Option<Box<dyn FnOnce(&mut VideoReader) -> Result<()> + 'a>>,
    /// Sees every frame after it was measured.
    pub observer: Option<&'a mut dyn FrameObserver>,
}

/// A frame's pixels as an observer sees them.
#[derive(Debug, Clone, Copy)]
pub enum FramePixels<'a> {
    /// A Motion-JPEG frame, still encoded.
    Jpeg(&'a [u8]),
    /// The decoded luma plane.
    Luma(crate::io::video::Plane<'a>),
}

/// What the tracker made of a frame.
#[derive(Debug, Clone, Copy)]
pub enum FrameOutcome<'a> {
    /// Measured; `accepted` is false when the jump gate left it out.
    Measured {
        /// The measurement (P, phi, corners, residuals).
        measurement: &'a Measurement,
        /// Whether it became a sample (false: it jumped faster than the robot can move).
        accepted: bool,
    },
    /// The marker was not found.
    NotFound,
    /// The marker was seen, but its edges could not be trusted (motion blur, partly
    /// hidden).
    Untrusted,
    /// The frame was damaged (the decoder flagged it, or it did not decode).
    Damaged,
}

impl FrameOutcome<'_> {
    /// Why the frame gave no sample, in a few words; `None` for an accepted measurement.
    pub fn reason(&self) -> Option<&'static str> {
        match self {
            FrameOutcome::Measured { accepted: true, .. } => None,
            FrameOutcome::Measured {
                accepted: false, ..
            } => Some("jump faster than the robot"),
            FrameOutcome::NotFound => Some("marker not found"),
            FrameOutcome::Untrusted => Some("marker edges not trusted"),
            FrameOutcome::Damaged => Some("damaged frame"),
        }
    }
}

/// One frame as an observer sees it.
#[derive(Debug, Clone, Copy)]
pub struct ObservedFrame<'a> {
    /// 0-based index among the frames read.
    pub index: usize,
    /// Its time (s), as run.csv's time_s before a rolling shutter's correction.
    pub time_s: f64,
    /// The frame's size (px).
    pub size: (u32, u32),
    /// Its pixels, when [`FrameObserver::wants_pixels`] asked for them.
    pub pixels: Option<FramePixels<'a>>,
    /// What the tracker made of it.
    pub outcome: FrameOutcome<'a>,
    /// When the frame was delivered to the tracker (read off the camera, after real-time
    /// pacing): the observer's now minus this is the frame's latency.
    pub delivered: std::time::Instant,
}

/// Sees the frames of a run as they are measured (on the tracking thread: keep it short).
pub trait FrameObserver {
    /// Whether the next frame's pixels are wanted (handing them is free; looking at them
    /// is the observer's cost).
    fn wants_pixels(&mut self, index: usize) -> bool;
    /// One frame, after it was measured.
    fn frame(&mut self, frame: &ObservedFrame<'_>);
}

/// Shows a frame to the hooks' observer, with its pixels when it wants them.
pub(super) fn observe(
    hooks: &mut RunHooks,
    (index, time_s, (w, h)): (usize, f64, (i32, i32)),
    delivered: std::time::Instant,
    pixels: &Pixels,
    outcome: FrameOutcome,
) {
    let Some(o) = hooks.observer.as_deref_mut() else {
        return;
    };
    let px = if o.wants_pixels(index) {
        pixels_of(pixels, (w as usize, h as usize))
    } else {
        None
    };
    o.frame(&ObservedFrame {
        index,
        time_s,
        size: (w as u32, h as u32),
        pixels: px,
        outcome,
        delivered,
    });
}

/// A frame's pixels as an observer sees them.
fn pixels_of(pixels: &Pixels, (w, h): (usize, usize)) -> Option<FramePixels<'_>> {
    Some(match pixels {
        Pixels::Jpeg(p) => FramePixels::Jpeg(&p.data),
        Pixels::Frame(f) => FramePixels::Luma(crate::io::video::luma_of(f)),
        Pixels::Luma(buf) => FramePixels::Luma(crate::io::video::Plane {
            data: buf,
            stride: w,
            width: w,
            height: h,
        }),
        Pixels::Image(m) => FramePixels::Luma(crate::io::video::Plane {
            data: m.data_bytes().ok()?,
            stride: m.step1(0).ok()?,
            width: w,
            height: h,
        }),
    })
}
