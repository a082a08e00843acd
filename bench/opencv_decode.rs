//! `omnitrack-opencv-decode VIDEO`: decodes a video with OpenCV's VideoCapture (FFmpeg
//! backend, BGR frames) and nothing else, and prints `<frames> <seconds>` (the time from
//! opening to the last frame). The OpenCV baseline of `omnitrack bench track`.
//!
//! A binary of its own so that omnitrack itself never loads libopencv_videoio: that
//! library and the ~70 it links (GStreamer...) would cost every omnitrack command
//! tens of milliseconds at start-up.

use opencv::prelude::*;
use std::time::Instant;

fn main() {
    let Some(video) = std::env::args().nth(1) else {
        eprintln!("usage: omnitrack-opencv-decode VIDEO");
        std::process::exit(2);
    };
    match decode(&video) {
        Ok((frames, seconds)) => println!("{frames} {seconds}"),
        Err(e) => {
            eprintln!("{video}: {e}");
            std::process::exit(1);
        }
    }
}

/// (frames, seconds) of decoding `video` with VideoCapture.
fn decode(video: &str) -> Result<(usize, f64), String> {
    let t = Instant::now();
    let mut cap = opencv::videoio::VideoCapture::from_file(video, opencv::videoio::CAP_FFMPEG)
        .map_err(|e| e.to_string())?;
    if !cap.is_opened().map_err(|e| e.to_string())? {
        return Err("OpenCV cannot open the video".into());
    }
    let mut m = opencv::core::Mat::default();
    let mut n = 0;
    while cap.read(&mut m).map_err(|e| e.to_string())? && !m.empty() {
        n += 1;
    }
    Ok((n, t.elapsed().as_secs_f64()))
}
