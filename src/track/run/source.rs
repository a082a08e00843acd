//! Where a run's frames come from ([`FrameSource`]: a video, image files, a live camera)
//! and what is known of it before decoding ([`Probe`]: frame rates, announced frames and
//! duration, the opened reader).

use crate::io::video::VideoReader;
use crate::track::run::TrackOptions;
use anyhow::Result;
use std::path::PathBuf;

/// Where frames come from.
#[derive(Debug, Clone)]
pub enum FrameSource {
    /// A video file.
    Video(PathBuf),
    /// Image files in order, at a given frame rate.
    Images(Vec<PathBuf>, f64),
    /// A live camera through libavdevice (V4L2...), with the driver's time stamps.
    Device(crate::io::video::DeviceSpec),
}

impl FrameSource {
    /// A printable name.
    pub fn name(&self) -> String {
        match self {
            FrameSource::Video(p) => p.display().to_string(),
            FrameSource::Images(v, _) => v
                .first()
                .map(|p| p.parent().unwrap_or(p).display().to_string())
                .unwrap_or_default(),
            FrameSource::Device(d) => d.path.clone(),
        }
    }
}

/// What is known of a source before decoding.
pub(super) struct Probe {
    /// Frame rate for frames without time stamps (`--fps`, else the stream's).
    pub(super) fps: Option<f64>,
    /// The stream's nominal frame rate (time gaps), else `--fps`.
    pub(super) nominal_fps: Option<f64>,
    /// Frames announced (0 when unknown).
    pub(super) expected: usize,
    /// Duration the container states (s; 0 when unknown or when a frame limit was set).
    pub(super) duration_s: f64,
    /// Frames for the progress bar (announced or estimated).
    pub(super) progress_len: usize,
    /// The opened video, which the decoding thread then reads (the file is opened once).
    pub(super) reader: Option<VideoReader>,
}

/// Frame rates, announced frame count, and (for a video) the opened reader.
pub(super) fn probe_source(source: &FrameSource, opts: &TrackOptions) -> Result<Probe> {
    Ok(match source {
        FrameSource::Video(p) => {
            let r = VideoReader::open(p)?;
            let nominal = r.nominal_fps();
            Probe {
                fps: opts.fps.or(nominal),
                nominal_fps: nominal.or(opts.fps),
                // A limit the user set is not a truncation.
                expected: match opts.max_frames {
                    Some(n) => r.frames_announced().min(n),
                    None => r.frames_announced(),
                },
                duration_s: match opts.max_frames {
                    Some(_) => 0.0,
                    None => r.duration_s(),
                },
                progress_len: r.frames_estimated(),
                reader: Some(r),
            }
        }
        FrameSource::Images(v, fps) => {
            let f = opts.fps.unwrap_or(*fps);
            Probe {
                fps: Some(f),
                nominal_fps: Some(f),
                expected: v.len(),
                duration_s: 0.0,
                progress_len: v.len(),
                reader: None,
            }
        }
        FrameSource::Device(d) => {
            let r = VideoReader::open_device(d)?;
            let nominal = r.nominal_fps();
            let n = opts.max_frames.unwrap_or(0);
            Probe {
                fps: opts.fps.or(nominal),
                nominal_fps: nominal.or(opts.fps),
                expected: n,
                duration_s: 0.0,
                progress_len: n,
                reader: Some(r),
            }
        }
    })
}
