//! Whether a take is usable, said at once after Stop: the run's drift, path length and
//! final orientation error (the figures `stats` computes per run), its reading problems,
//! and a verdict: good, or each reason it is not (the marker lost for a share of the
//! frames, the robot outside the field, frames dropped by the camera, frames that did
//! not decode, tracking that failed, a start or end not at rest: the check `process`
//! makes, [`crate::app::process::short_rest`], so a take cut off while the robot still
//! moved is not "good" here and then warned about in Table 4).

use crate::model::stand::Field;
use crate::model::trajectory::PoseSample;
use crate::track::TrackReport;
use serde::Serialize;

/// Share of frames without a measurement above which a take is "marker lost".
pub const MAX_UNMEASURED_SHARE: f64 = 0.05;

/// A take's summary.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TakeSummary {
    /// Frames read.
    pub frames: usize,
    /// Frames measured.
    pub measured: usize,
    /// Share of the frames without a measurement (%).
    pub unmeasured_percent: f64,
    /// Frames the camera dropped (gaps in its time stamps).
    pub dropped_frames: usize,
    /// Measured samples with P outside the field.
    pub outside_field: usize,
    /// Drift rate delta_final / L (deg/m), when the run could be measured.
    pub drift_deg_per_m: Option<f64>,
    /// Path length of P (m).
    pub path_length_m: Option<f64>,
    /// Final orientation error (deg).
    pub delta_final_deg: Option<f64>,
    /// Obtained trajectory angle (deg).
    pub obtained_angle_deg: Option<f64>,
    /// Why the run's statistics could not be computed.
    pub stats_error: Option<String>,
    /// The tracking run's reading problems.
    pub reading_problems: Vec<String>,
    /// "good", or the reasons the take is not usable.
    pub verdict: Vec<String>,
}

impl TakeSummary {
    /// Whether the verdict is "good".
    pub fn is_good(&self) -> bool {
        self.verdict.len() == 1 && self.verdict[0] == "good"
    }
}

/// The summary of a tracked take: `stats` is the run's statistics against the group's
/// expected motion (or why there are none).
pub fn summarise(
    report: &TrackReport,
    samples: &[PoseSample],
    stats: Result<crate::stats::RunStats, String>,
    field: Field,
    extra_problems: &[String],
) -> TakeSummary {
    let unmeasured = report.frames.saturating_sub(report.measured);
    let share = if report.frames > 0 {
        100.0 * unmeasured as f64 / report.frames as f64
    } else {
        100.0
    };
    let outside = samples
        .iter()
        .filter(|s| !field.contains(s.x_p, s.y_p, 0.0))
        .count();
    let mut problems = report.reading_problems();
    problems.extend(extra_problems.iter().cloned());
    let mut verdict = Vec::new();
    if share > 100.0 * MAX_UNMEASURED_SHARE {
        verdict.push(format!("marker lost for {share:.1} % of the frames"));
    }
    if outside > 0 {
        verdict.push(format!("robot left the field ({outside} frames)"));
    }
    if report.dropped_frames > 0 {
        verdict.push(format!("{} frames dropped", report.dropped_frames));
    }
    if report.decode_errors > 0 || !report.damaged_frames.is_empty() {
        verdict.push(format!(
            "{} frames damaged",
            report.damaged_frames.len().max(report.decode_errors)
        ));
    }
    if let Some(s) = &report.stopped_early {
        verdict.push(s.clone());
    }
    verdict.extend(extra_problems.iter().cloned());
    match &stats {
        Err(e) => verdict.push(format!("not measurable: {e}")),
        Ok(s) => verdict.extend(
            crate::app::process::short_rest(samples, s)
                .into_iter()
                .map(|w| format!("not at rest: {w}")),
        ),
    }
    if verdict.is_empty() {
        verdict.push("good".to_string());
    }
    let s = stats.as_ref().ok();
    TakeSummary {
        frames: report.frames,
        measured: report.measured,
        unmeasured_percent: share,
        dropped_frames: report.dropped_frames,
        outside_field: outside,
        drift_deg_per_m: s.map(|s| s.drift_deg_per_m),
        path_length_m: s.map(|s| s.path_length_m),
        delta_final_deg: s.map(|s| s.delta_final_deg),
        obtained_angle_deg: s.map(|s| s.obtained_angle_deg),
        stats_error: stats.err(),
        reading_problems: problems,
        verdict,
    }
}

/// The summary of a take that could not be tracked at all.
pub fn failed(frames: usize, error: &str) -> TakeSummary {
    TakeSummary {
        frames,
        measured: 0,
        unmeasured_percent: 100.0,
        dropped_frames: 0,
        outside_field: 0,
        drift_deg_per_m: None,
        path_length_m: None,
        delta_final_deg: None,
        obtained_angle_deg: None,
        stats_error: None,
        reading_problems: Vec::new(),
        verdict: vec![format!("tracking failed: {error}")],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(frames: usize, measured: usize, dropped: usize) -> TrackReport {
        TrackReport {
            source: "t".into(),
            frames,
            measured,
            gaps: Vec::new(),
            flagged_jumps: Vec::new(),
            mean_residual_mm: 0.1,
            max_residual_mm: 0.2,
            fps: 30.0,
            time_source: "stream".into(),
            dropped_frames: dropped,
            time_gaps: Vec::new(),
            decode_errors: 0,
            damaged_frames: Vec::new(),
            frames_expected: 0,
            stopped_early: None,
            interrupted: false,
            full_searches: 1,
            untrusted_frames: 0,
            readout_s: 0.0,
            rolling_shutter_corrected: 0,
            corner_noise: None,
            elapsed_s: 1.0,
            processing_fps: 30.0,
        }
    }

    fn sample(x: f64, y: f64) -> PoseSample {
        PoseSample {
            frame: 0,
            time_s: 0.0,
            x_p: x,
            y_p: y,
            phi_deg: 0.0,
            residual_mm: 0.0,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        }
    }

    /// `rest` frames at rest, `moving` frames moving 20 mm each along x, then `rest_end`
    /// frames at rest.
    fn run(rest: usize, moving: usize, rest_end: usize) -> Vec<PoseSample> {
        let mut x = 1.0;
        (0..rest + moving + rest_end)
            .map(|k| {
                if k >= rest && k < rest + moving {
                    x += 0.02;
                }
                PoseSample {
                    frame: k as u64,
                    time_s: k as f64 * 0.1,
                    ..sample(x, 1.0)
                }
            })
            .collect()
    }

    #[test]
    fn a_take_cut_off_while_moving_is_not_good() {
        let expected = crate::model::manifest::ExpectedMotion {
            trajectory_angle_deg: 0.0,
            speed_m_s: None,
        };
        let judge = |samples: &[PoseSample]| {
            let stats = crate::stats::run_stats(samples, &expected).map_err(|e| format!("{e:#}"));
            let n = samples.len();
            summarise(&report(n, n, 0), samples, stats, Field::PAPER, &[])
        };
        let whole = judge(&run(10, 20, 10));
        assert!(whole.is_good(), "{:?}", whole.verdict);
        let cut = judge(&run(10, 20, 0));
        assert!(!cut.is_good());
        assert_eq!(cut.verdict.len(), 1, "{:?}", cut.verdict);
        assert!(
            cut.verdict[0].starts_with("not at rest: its end segment has 1 frame(s)")
                && cut.verdict[0].contains("still moving when the run ended"),
            "{:?}",
            cut.verdict
        );
        let late = judge(&run(1, 20, 10));
        assert!(
            late.verdict[0].starts_with("not at rest: its start segment has 1 frame(s)"),
            "{:?}",
            late.verdict
        );
        assert!(
            late.drift_deg_per_m.is_some(),
            "the figures are still shown"
        );
    }

    #[test]
    fn each_reason_is_named_and_a_clean_take_is_good() {
        let inside = [sample(1.0, 1.0), sample(1.1, 1.0)];
        let ok = summarise(
            &report(100, 99, 0),
            &inside,
            Err("x".into()),
            Field::PAPER,
            &[],
        );
        assert_eq!(ok.verdict, vec!["not measurable: x"]);
        let s = summarise(
            &report(100, 90, 3),
            &[sample(3.2, 1.0)],
            Err("x".into()),
            Field::PAPER,
            &[],
        );
        assert!(
            s.verdict[0].starts_with("marker lost for 10.0 %"),
            "{:?}",
            s.verdict
        );
        assert!(s.verdict[1].starts_with("robot left the field (1 frames)"));
        assert_eq!(s.verdict[2], "3 frames dropped");
        assert!(!s.is_good());
        assert_eq!(s.unmeasured_percent, 10.0);
    }
}
