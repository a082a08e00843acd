//! Video output of the simulator: raw 8-bit grey frames piped into ffmpeg (libx264,
//! yuv420p, bit-exact flags so the same frames give the same bytes), written to a
//! temporary file that replaces the target only when the video is complete.

use anyhow::{anyhow, bail, Context, Result};
use std::io::Write;
use std::path::Path;
use std::process::{Child, ChildStdin, Command, Stdio};

/// Encoder settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VideoSettings {
    /// x264 constant rate factor (lower = better quality, larger files).
    pub crf: u32,
    /// x264 preset name index: 0 ultrafast .. 5 medium.
    pub preset: u32,
}

impl Default for VideoSettings {
    fn default() -> Self {
        VideoSettings { crf: 18, preset: 2 }
    }
}

const PRESETS: [&str; 6] = [
    "ultrafast",
    "superfast",
    "veryfast",
    "faster",
    "fast",
    "medium",
];

/// The x264 preset of a [`VideoSettings::preset`] index (the slowest known beyond the end).
pub fn preset_name(index: u32) -> &'static str {
    PRESETS[(index as usize).min(PRESETS.len() - 1)]
}

/// An H.264 video being written by an ffmpeg child process.
pub struct VideoWriter<'s> {
    child: Child,
    stdin: Option<ChildStdin>,
    tmp: Option<crate::io::TempOutput<'s>>,
    _killed_on_signal: crate::io::ChildGuard,
    frame_bytes: usize,
    frames: usize,
}

/// Whether an `ffmpeg` executable is on the PATH.
pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

impl<'s> VideoWriter<'s> {
    /// Starts writing `path` (.mp4) into the output set, with frames of `width` x
    /// `height` at `fps`.
    pub fn create(
        set: &'s crate::io::OutputSet,
        path: &Path,
        width: u32,
        height: u32,
        fps: f64,
        s: &VideoSettings,
    ) -> Result<VideoWriter<'s>> {
        if !ffmpeg_available() {
            bail!("ffmpeg not found: it encodes the simulated videos (apt-get install ffmpeg, or `make deps`)");
        }
        let tmp = set.temp_file(path)?;
        let preset = preset_name(s.preset);
        let mut child = Command::new("ffmpeg")
            .args([
                "-hide_banner",
                "-loglevel",
                "error",
                "-y",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "gray",
            ])
            .args([
                "-s",
                &format!("{width}x{height}"),
                "-r",
                &format!("{fps}"),
                "-i",
                "-",
            ])
            .args([
                "-c:v",
                "libx264",
                "-preset",
                preset,
                "-crf",
                &s.crf.to_string(),
                "-pix_fmt",
                "yuv420p",
            ])
            .args([
                "-fflags",
                "+bitexact",
                "-flags:v",
                "+bitexact",
                "-map_metadata",
                "-1",
            ])
            .args(["-movflags", "+faststart", "-f", "mp4"])
            .arg(tmp.path())
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("{}: cannot start ffmpeg", path.display()))?;
        let stdin = child.stdin.take();
        Ok(VideoWriter {
            _killed_on_signal: crate::io::ChildGuard::new(child.id()),
            child,
            stdin,
            tmp: Some(tmp),
            frame_bytes: (width * height) as usize,
            frames: 0,
        })
    }

    /// Appends one grey frame (row-major, width x height bytes).
    pub fn write_frame(&mut self, gray: &[u8]) -> Result<()> {
        if gray.len() != self.frame_bytes {
            bail!(
                "frame has {} bytes, expected {}",
                gray.len(),
                self.frame_bytes
            );
        }
        let stdin = self
            .stdin
            .as_mut()
            .ok_or_else(|| anyhow!("video already finished"))?;
        stdin
            .write_all(gray)
            .context("ffmpeg stopped accepting frames")?;
        self.frames += 1;
        Ok(())
    }

    /// Finishes the video and hands it to its output set; returns the number of frames.
    pub fn finish(mut self) -> Result<usize> {
        drop(self.stdin.take());
        let out = self.child.wait_with_output_ref()?;
        if !out.0.success() {
            bail!("ffmpeg failed: {}", out.1.trim());
        }
        if let Some(t) = self.tmp.take() {
            t.commit()?;
        }
        Ok(self.frames)
    }
}

trait WaitRef {
    fn wait_with_output_ref(&mut self) -> Result<(std::process::ExitStatus, String)>;
}

impl WaitRef for Child {
    fn wait_with_output_ref(&mut self) -> Result<(std::process::ExitStatus, String)> {
        let mut err = String::new();
        if let Some(mut e) = self.stderr.take() {
            use std::io::Read;
            let _ = e.read_to_string(&mut err);
        }
        Ok((self.wait()?, err))
    }
}

impl Drop for VideoWriter<'_> {
    fn drop(&mut self) {
        if self.tmp.is_some() {
            drop(self.stdin.take());
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}
