//! `track --overlay`: the run's video with what the tracker saw drawn on every frame
//! ([`crate::report::overlay`]: the field, the marker's outline, P, the heading, P's
//! trail; a frame without a measurement says why), written as colour Motion JPEG in
//! Matroska ([`crate::io::mkv`]) with each frame's own time stamp, for checking a run
//! after the fact. Frames wider than 1920 px are halved (a 4K run's overlay at 1920 x
//! 1080).

use crate::io::mkv::MjpegWriter;
use crate::model::stand::Stand;
use crate::report::overlay::{mark_of, FrameImager, Overlay};
use crate::track::{FrameObserver, FrameOutcome, ObservedFrame};
use anyhow::{anyhow, Result};
use opencv::prelude::*;
use std::path::{Path, PathBuf};

/// Widest overlay frame (px).
const MAX_WIDTH_PX: u32 = 1920;

/// JPEG quality of the overlay video.
const QUALITY: i32 = 90;

/// Writes the overlay video of a run as its frames are measured.
pub struct OverlayVideo<'s> {
    set: &'s crate::io::OutputSet,
    path: PathBuf,
    /// The source's nominal frame rate once it is open (0: unknown).
    nominal: std::sync::Arc<std::sync::OnceLock<f64>>,
    fps: f64,
    overlay: Overlay,
    imager: FrameImager,
    writer: Option<MjpegWriter<'s>>,
    last_ms: Option<i64>,
    frames: usize,
    error: Option<String>,
}

impl<'s> OverlayVideo<'s> {
    /// The overlay video of `stand`'s run into `path` (.mkv) of the output set,
    /// nominally at the source's frame rate (put into [`OverlayVideo::nominal_fps_cell`]
    /// when it is open), else `fps`.
    pub fn new(
        set: &'s crate::io::OutputSet,
        path: &Path,
        stand: &Stand,
        fps: f64,
    ) -> OverlayVideo<'s> {
        OverlayVideo {
            set,
            path: path.to_path_buf(),
            nominal: Default::default(),
            fps,
            overlay: Overlay::new(stand, 100_000),
            imager: FrameImager::new(MAX_WIDTH_PX),
            writer: None,
            last_ms: None,
            frames: 0,
            error: None,
        }
    }

    /// Where the source's nominal frame rate goes once it is open.
    pub fn nominal_fps_cell(&self) -> std::sync::Arc<std::sync::OnceLock<f64>> {
        self.nominal.clone()
    }

    /// One frame drawn and written.
    fn write(&mut self, f: &ObservedFrame) -> Result<()> {
        let Some(px) = f.pixels else {
            return Ok(());
        };
        if let FrameOutcome::Measured {
            measurement: m,
            accepted: true,
        } = f.outcome
        {
            self.overlay.follow(m.x_p, m.y_p);
        }
        let mut img = self.imager.bgr(f.size.0, px)?;
        let label = format!("frame {}  t {:.3} s", f.index, f.time_s);
        self.overlay.draw(&mut img, &mark_of(&f.outcome), &label)?;
        let (w, h) = (img.cols() as usize, img.rows() as usize);
        if self.writer.is_none() {
            let fps = match self.nominal.get() {
                Some(&f) if f > 0.0 => f,
                _ if self.fps > 0.0 => self.fps,
                _ => 30.0,
            };
            self.writer = Some(MjpegWriter::create(
                self.set,
                &self.path,
                (w, h),
                fps,
                QUALITY,
                false,
            )?);
        }
        let ms = (f.time_s * 1000.0).round() as i64;
        let ms = match self.last_ms {
            Some(l) if ms <= l => l + 1,
            _ => ms,
        };
        let w = self.writer.as_mut().expect("created above");
        w.write_frame(img.data_bytes()?, ms)?;
        self.last_ms = Some(ms);
        self.frames += 1;
        Ok(())
    }

    /// Finishes the video (handed to its output set, renamed into place with the
    /// command's other outputs); the frames written.
    pub fn finish(self) -> Result<usize> {
        if let Some(e) = self.error {
            return Err(anyhow!("{}: {e}", self.path.display()));
        }
        let w = self
            .writer
            .ok_or_else(|| anyhow!("{}: no frame to write", self.path.display()))?;
        w.finish()?;
        Ok(self.frames)
    }
}

impl FrameObserver for OverlayVideo<'_> {
    fn wants_pixels(&mut self, _index: usize) -> bool {
        self.error.is_none()
    }

    fn frame(&mut self, f: &ObservedFrame<'_>) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.write(f) {
            self.error = Some(format!("{e:#}"));
        }
    }
}
