//! The live rows of a run ([`LiveRows`]): every measured row appended to a CSV as it is
//! measured, flushed at least every quarter second, so that a live run can be followed
//! (and survives a crash up to the last flush); with a rolling shutter each row is
//! corrected as run.csv's will be, as soon as its next measured frame is in.

use crate::model::stand::Stand;
use crate::model::trajectory::PoseSample;
use crate::track::rolling::{Corners, RollingShutter};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The live rows: the CSV, the rolling shutter's correction (a run with a read-out time)
/// and how many rows are written.
pub(super) struct LiveRows {
    csv: LiveCsv,
    shutter: Option<LiveShutter>,
    /// Samples written so far.
    written: usize,
}

impl LiveRows {
    /// Starts the live rows at `path`; with a read-out time in `shutter`, corrected for
    /// the rolling shutter with neighbours up to 2.5 `period_s` apart.
    pub(super) fn start(
        path: &Path,
        shutter: RollingShutter,
        stand: &Stand,
        period_s: f64,
    ) -> Result<LiveRows> {
        let csv = LiveCsv::create(path)?;
        let shutter = if shutter.readout_s > 0.0 {
            Some(LiveShutter {
                shutter,
                projector: crate::track::plane::PlaneProjector::new(&stand.camera, &stand.floor)?,
                robot: stand.robot.clone(),
                max_gap_s: crate::track::rolling::max_neighbour_gap_s(period_s),
                buf: Vec::with_capacity(4),
            })
        } else {
            None
        };
        Ok(LiveRows {
            csv,
            shutter,
            written: 0,
        })
    }

    /// How many of `measured` samples can be written: with a rolling shutter a row waits
    /// for the next measured frame, its neighbour.
    pub(super) fn ready(&self, measured: usize) -> usize {
        measured - usize::from(self.shutter.is_some())
    }

    /// Writes the rows of `samples` (with their `corners`) up to `upto` not yet written,
    /// corrected for the rolling shutter as run.csv's rows will be (from the same
    /// neighbours).
    pub(super) fn write(&mut self, samples: &[PoseSample], corners: &[Corners], upto: usize) {
        while self.written < upto {
            let k = self.written;
            let mut row = samples[k];
            if let Some(ls) = self.shutter.as_mut() {
                let (lo, hi) = (k.saturating_sub(1), (k + 2).min(samples.len()));
                // The row and its neighbours' stamps (time_s is still the stamp here).
                let mut stamps = [0.0; 3];
                for (t, s) in stamps.iter_mut().zip(&samples[lo..hi]) {
                    *t = s.time_s;
                }
                let window = crate::track::rolling::Window {
                    stamps_s: &stamps[..hi - lo],
                    corners: &corners[lo..hi],
                    k: k - lo,
                };
                if let Err(e) = ls.correct(window, &mut row) {
                    self.csv
                        .abandon(&format!("rolling-shutter correction: {e}"));
                }
            }
            self.csv.write(&row);
            self.written += 1;
        }
    }
}

/// A run CSV written row by row as the rows are measured, flushed at least every quarter
/// second, so a live run can be followed (and survives a crash up to the last flush).
struct LiveCsv {
    path: PathBuf,
    w: std::io::BufWriter<std::fs::File>,
    flushed: std::time::Instant,
    failed: bool,
}

impl LiveCsv {
    fn create(path: &Path) -> Result<LiveCsv> {
        use std::io::Write;
        let f = std::fs::File::create(path)
            .with_context(|| format!("{}: cannot create the live CSV", path.display()))?;
        let mut w = std::io::BufWriter::new(f);
        writeln!(w, "{}", crate::model::trajectory::RUN_CSV_HEADER)
            .and_then(|_| w.flush())
            .with_context(|| format!("{}: cannot write", path.display()))?;
        Ok(LiveCsv {
            path: path.to_path_buf(),
            w,
            flushed: std::time::Instant::now(),
            failed: false,
        })
    }

    /// Stops writing rows, saying why once (the final run.csv is still written).
    fn abandon(&mut self, why: &str) {
        if !self.failed {
            eprintln!(
                "omnitrack: warning: {}: live rows no longer written: {why}",
                self.path.display()
            );
            self.failed = true;
        }
    }

    /// Appends a row; a write error is reported once and the live file abandoned (the
    /// final run.csv is still written).
    fn write(&mut self, s: &PoseSample) {
        use std::io::Write;
        if self.failed {
            return;
        }
        let mut r = crate::model::trajectory::write_run_csv_row(&mut self.w, s);
        if r.is_ok() && self.flushed.elapsed().as_secs_f64() >= 0.25 {
            r = self.w.flush();
            self.flushed = std::time::Instant::now();
        }
        if let Err(e) = r {
            self.abandon(&e.to_string());
        }
    }
}

/// The rolling-shutter correction of live rows: the one run.csv's rows get at the end
/// ([`crate::track::rolling::correct_run`]), applied to each row as soon as its next
/// measured frame is in.
struct LiveShutter {
    shutter: RollingShutter,
    projector: crate::track::plane::PlaneProjector,
    robot: crate::model::targets::robot::RobotSpec,
    max_gap_s: f64,
    /// The plane fit's scratch space.
    buf: Vec<(f64, f64)>,
}

impl LiveShutter {
    /// Corrects `row`, the window's frame.
    fn correct(&mut self, w: crate::track::rolling::Window, row: &mut PoseSample) -> Result<()> {
        crate::track::rolling::correct_sample(
            &self.shutter,
            &mut self.projector,
            &self.robot,
            self.max_gap_s,
            w,
            row,
            &mut self.buf,
        )
        .map(|_| ())
    }
}
