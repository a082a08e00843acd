//! The decoders alone, the baselines of the tracking benchmark: OpenCV's VideoCapture (the
//! `omnitrack-opencv-decode` binary), omnitrack's own reader, and libavcodec through the
//! ffmpeg command line (the ceiling no reader of every frame can pass).

use crate::app::bench::timing::run_timed;
use anyhow::{bail, Result};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Decodes a video with OpenCV's VideoCapture (BGR frames) and nothing else; returns
/// (frames, seconds). The baseline omnitrack's own reader is compared with, run as the
/// `omnitrack-opencv-decode` binary beside this one (omnitrack itself reads videos
/// through [`crate::io::video`] and does not link OpenCV's videoio).
pub fn decode_only(video: &Path) -> Result<(usize, f64)> {
    let exe = std::env::current_exe()?.with_file_name("omnitrack-opencv-decode");
    if !exe.is_file() {
        bail!(
            "{}: not found (the OpenCV baseline; `cargo build --release` builds it)",
            exe.display()
        );
    }
    let out = Command::new(&exe).arg(video).output()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut words = text.split_whitespace();
    match (
        out.status.success(),
        words.next().map(str::parse),
        words.next().map(str::parse),
    ) {
        (true, Some(Ok(frames)), Some(Ok(seconds))) => Ok((frames, seconds)),
        _ => bail!(
            "{}: {}",
            exe.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        ),
    }
}

/// Decodes a video with omnitrack's own reader (luma planes, no conversion) and nothing
/// else; returns (frames, seconds).
pub fn decode_only_luma(video: &Path) -> Result<(usize, f64)> {
    let t = Instant::now();
    let mut r = crate::io::video::VideoReader::open(video)?;
    let mut n = 0;
    while r.next_frame()?.is_some() {
        n += 1;
    }
    Ok((n, t.elapsed().as_secs_f64()))
}

/// Decodes a video with the ffmpeg command line and discards the frames (`-f null`: no
/// pixel conversion, no output); `threads` 0 lets libavcodec use every core. Returns the
/// best wall time of [`crate::app::bench::RUNS`] runs, in seconds.
pub fn ffmpeg_decode_s(video: &Path, threads: usize) -> Result<f64> {
    let (secs, _) = run_timed(
        Command::new("ffmpeg")
            .args(["-hide_banner", "-loglevel", "error", "-threads"])
            .arg(threads.to_string())
            .arg("-i")
            .arg(video)
            .args(["-f", "null", "-"]),
        "ffmpeg (decoder ceiling)",
    )?;
    Ok(secs)
}
