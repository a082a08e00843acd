//! The frame clock of a run: each frame's time_s from the stream's time stamps (minus the
//! first frame's) or, without them, frame index / fps; time gaps (consecutive frames more
//! than 1.5 nominal periods apart) and the frames dropped in them.

use crate::track::run::TrackReport;

/// Frame times of a run: from the time stamps where there are any, else index / fps;
/// time gaps and dropped frames against the nominal period.
pub(super) struct Clock {
    /// Frame rate for frames without time stamps.
    fps: Option<f64>,
    /// Nominal period (s) time gaps are measured in.
    pub(super) period: Option<f64>,
    first_pts: Option<f64>,
    last: Option<f64>,
    from_stream: bool,
    dropped: usize,
    gaps: Vec<[f64; 2]>,
}

impl Clock {
    /// A clock counting frames without time stamps at `fps`, and measuring time gaps in
    /// periods of the `nominal` frame rate (else `fps`).
    pub(super) fn new(fps: Option<f64>, nominal: Option<f64>) -> Self {
        Clock {
            fps,
            period: nominal.or(fps).map(|f| 1.0 / f),
            first_pts: None,
            last: None,
            from_stream: false,
            dropped: 0,
            gaps: Vec::new(),
        }
    }

    /// The report's time source, dropped frames and time gaps.
    pub(super) fn fill(self, report: &mut TrackReport) {
        report.time_source = if self.from_stream { "stream" } else { "fps" }.to_string();
        report.dropped_frames = self.dropped;
        report.time_gaps = self.gaps;
    }

    /// time_s of frame `idx` with time stamp `pts_s`; `None` when it has neither a time
    /// stamp nor a frame rate to count with.
    pub(super) fn time(&mut self, idx: usize, pts_s: Option<f64>) -> Option<f64> {
        let t = match (pts_s, self.first_pts) {
            (Some(p), Some(f)) => p - f,
            (Some(p), None) => {
                self.first_pts = Some(p);
                self.from_stream = true;
                0.0
            }
            (None, Some(_)) => self.last? + self.period?,
            (None, None) => idx as f64 / self.fps?,
        };
        if let (Some(l), Some(p)) = (self.last, self.period) {
            let step = t - l;
            if step > 1.5 * p {
                self.dropped += ((step / p).round() as usize).saturating_sub(1);
                self.gaps.push([l, t]);
            }
        }
        self.last = Some(t);
        Some(t)
    }
}
