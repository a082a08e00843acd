//! The error of a measured trajectory against a truth, for the demo, the benchmarks and
//! the tests: each measured sample matched with its true pose (by frame, by frame number,
//! or by time), and over the matched pairs the position error of P (RMS and largest, mm),
//! the heading error (each difference wrapped into (-180, 180]: two unwrapped headings may
//! differ by whole turns; RMS, deg) and the time error (RMS and largest, ms: the truth may
//! date a pose differently, e.g. at a rolling shutter's read-out).
//!
//! The truth is plain time-stamped poses ([`TimedPose`]), not the simulator's types: this
//! module uses the model's trajectories only, and the simulator's truth is converted by
//! whoever holds it.

use crate::model::trajectory::{wrap_deg, PoseSample};

/// A pose of point P at a time: a true pose, or a measured one without its frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedPose {
    /// Time (s).
    pub time_s: f64,
    /// Floor-frame x of P (m).
    pub x_p: f64,
    /// Floor-frame y of P (m).
    pub y_p: f64,
    /// Heading (deg), wrapped or unwrapped.
    pub phi_deg: f64,
}

impl From<&PoseSample> for TimedPose {
    fn from(s: &PoseSample) -> TimedPose {
        TimedPose {
            time_s: s.time_s,
            x_p: s.x_p,
            y_p: s.y_p,
            phi_deg: s.phi_deg,
        }
    }
}

/// The error of one measured pose against its true pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseError {
    /// Distance between the measured and the true P (m).
    pub position_m: f64,
    /// Measured minus true heading, wrapped into (-180, 180] (deg).
    pub heading_deg: f64,
    /// Measured minus true time (s).
    pub time_s: f64,
}

/// The error of `measured` against `truth`.
pub fn pose_error(measured: &TimedPose, truth: &TimedPose) -> PoseError {
    PoseError {
        position_m: (measured.x_p - truth.x_p).hypot(measured.y_p - truth.y_p),
        heading_deg: wrap_deg(measured.phi_deg - truth.phi_deg),
        time_s: measured.time_s - truth.time_s,
    }
}

/// The errors of matched (measured, true) pose pairs, summed as they are added; every
/// figure is `None` when no pair was compared.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrajectoryErrors {
    /// Pairs compared.
    pub compared: usize,
    /// Sum of the squared position errors (m^2).
    sum_sq_position_m2: f64,
    /// Largest position error (m).
    max_position_m: f64,
    /// Sum of the squared heading errors (deg^2).
    sum_sq_heading_deg2: f64,
    /// Sum of the squared time errors (s^2).
    sum_sq_time_s2: f64,
    /// Largest time error (s).
    max_time_s: f64,
}

/// Each sample of `measured` with the true sample of the same frame number (`truth`
/// sorted by frame, e.g. a true run.csv); samples of frames without one are left out.
pub fn same_frames<'a>(
    measured: &'a [PoseSample],
    truth: &'a [PoseSample],
) -> impl Iterator<Item = (&'a PoseSample, &'a PoseSample)> {
    measured.iter().filter_map(|s| {
        truth
            .binary_search_by_key(&s.frame, |t| t.frame)
            .ok()
            .map(|k| (s, &truth[k]))
    })
}

impl TrajectoryErrors {
    /// Adds the pair (`measured`, `truth`).
    pub fn add(&mut self, measured: &TimedPose, truth: &TimedPose) {
        let e = pose_error(measured, truth);
        self.compared += 1;
        self.sum_sq_position_m2 +=
            (measured.x_p - truth.x_p).powi(2) + (measured.y_p - truth.y_p).powi(2);
        self.max_position_m = self.max_position_m.max(e.position_m);
        self.sum_sq_heading_deg2 += e.heading_deg.powi(2);
        self.sum_sq_time_s2 += e.time_s.powi(2);
        self.max_time_s = self.max_time_s.max(e.time_s.abs());
    }

    /// Adds each sample of `measured` against `truth[frame]`, the true pose of its frame
    /// (samples of frames beyond the truth are skipped).
    pub fn add_by_frame(&mut self, measured: &[PoseSample], truth: &[TimedPose]) {
        for s in measured {
            if let Some(t) = usize::try_from(s.frame).ok().and_then(|k| truth.get(k)) {
                self.add(&s.into(), t);
            }
        }
    }

    /// Adds each sample of `measured` against the true sample of the same frame number
    /// (`truth` sorted by frame, e.g. a true run.csv; frames without one are skipped).
    pub fn add_by_frame_number(&mut self, measured: &[PoseSample], truth: &[PoseSample]) {
        for (s, t) in same_frames(measured, truth) {
            self.add(&s.into(), &t.into());
        }
    }

    /// Adds each sample of `measured` against the true pose nearest its time (`truth`
    /// sorted by time), when that is within `tolerance_s` (else the sample is skipped).
    pub fn add_by_time(&mut self, measured: &[PoseSample], truth: &[TimedPose], tolerance_s: f64) {
        for s in measured {
            let k = truth.partition_point(|t| t.time_s < s.time_s);
            let nearest = [k.checked_sub(1), Some(k)]
                .into_iter()
                .flatten()
                .filter_map(|i| truth.get(i))
                .min_by(|a, b| {
                    (a.time_s - s.time_s)
                        .abs()
                        .total_cmp(&(b.time_s - s.time_s).abs())
                });
            if let Some(t) = nearest.filter(|t| (t.time_s - s.time_s).abs() <= tolerance_s) {
                self.add(&s.into(), t);
            }
        }
    }

    /// The mean of a sum of squares over the pairs, rooted; `None` without pairs.
    fn rms(&self, sum_sq: f64) -> Option<f64> {
        (self.compared > 0).then(|| (sum_sq / self.compared as f64).sqrt())
    }

    /// RMS position error of P (mm).
    pub fn position_rms_mm(&self) -> Option<f64> {
        self.rms(self.sum_sq_position_m2).map(|e| e * 1000.0)
    }

    /// Largest position error of P (mm).
    pub fn position_max_mm(&self) -> Option<f64> {
        (self.compared > 0).then_some(self.max_position_m * 1000.0)
    }

    /// RMS heading error (deg).
    pub fn heading_rms_deg(&self) -> Option<f64> {
        self.rms(self.sum_sq_heading_deg2)
    }

    /// RMS time error (ms).
    pub fn time_rms_ms(&self) -> Option<f64> {
        self.rms(self.sum_sq_time_s2).map(|e| e * 1000.0)
    }

    /// Largest time error (ms).
    pub fn time_max_ms(&self) -> Option<f64> {
        (self.compared > 0).then_some(self.max_time_s * 1000.0)
    }
}

/// The errors of `measured` against `truth[frame]`, the true pose of each sample's frame
/// ([`TrajectoryErrors::add_by_frame`]).
pub fn errors_by_frame(measured: &[PoseSample], truth: &[TimedPose]) -> TrajectoryErrors {
    let mut e = TrajectoryErrors::default();
    e.add_by_frame(measured, truth);
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(frame: u64, x: f64, phi: f64) -> PoseSample {
        PoseSample {
            frame,
            time_s: frame as f64 / 10.0,
            x_p: x,
            y_p: 0.5,
            phi_deg: phi,
            residual_mm: 0.1,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        }
    }

    fn timed(s: &[PoseSample]) -> Vec<TimedPose> {
        s.iter().map(TimedPose::from).collect()
    }

    #[test]
    fn frames_are_matched_by_number_headings_wrapped_and_nothing_compared_is_no_figure() {
        // Nothing to compare: no figure, not 0.
        let none = TrajectoryErrors::default();
        assert_eq!(
            (
                none.position_rms_mm(),
                none.heading_rms_deg(),
                none.compared
            ),
            (None, None, 0)
        );
        let truth = vec![
            sample(0, 1.0, 179.0),
            sample(2, 1.0, 10.0),
            sample(3, 1.0, 0.0),
        ];
        let mut e = TrajectoryErrors::default();
        e.add_by_frame_number(&[sample(1, 1.0, 0.0)], &truth);
        assert_eq!((e.position_rms_mm(), e.heading_rms_deg()), (None, None));
        // Frame 0: heading 180.5 - 720 (unwrapped two turns away) vs 179: 1.5 deg, not
        // 718.5. Frame 2 is matched by its number (index 1 of the truth): 3 mm, 0.5 deg.
        let meas = vec![sample(0, 1.0, 180.5 - 720.0), sample(2, 1.003, 10.5)];
        let mut e = TrajectoryErrors::default();
        e.add_by_frame_number(&meas, &truth);
        assert_eq!(e.compared, 2);
        let p = e.position_rms_mm().unwrap();
        assert!((p - (9.0f64 / 2.0).sqrt()).abs() < 1e-9, "{p}");
        let a = e.heading_rms_deg().unwrap();
        assert!(
            (a - ((1.5f64.powi(2) + 0.25) / 2.0).sqrt()).abs() < 1e-9,
            "{a}"
        );
        assert!((e.position_max_mm().unwrap() - 3.0).abs() < 1e-9);
    }

    #[test]
    fn by_frame_index_and_by_time() {
        // truth[k] is frame k's; frame 5 has none and is skipped.
        let truth = timed(&[sample(0, 1.0, 0.0), sample(1, 1.0, 0.0)]);
        let mut late = sample(1, 1.002, 0.2);
        late.time_s += 0.004;
        let e = errors_by_frame(&[sample(0, 1.001, -0.1), late, sample(5, 9.0, 0.0)], &truth);
        assert_eq!(e.compared, 2);
        assert!((e.position_max_mm().unwrap() - 2.0).abs() < 1e-9);
        assert!((e.time_max_ms().unwrap() - 4.0).abs() < 1e-9);
        assert!((e.time_rms_ms().unwrap() - 8.0f64.sqrt()).abs() < 1e-9);
        // By time: the nearest true pose within the tolerance.
        let mut e = TrajectoryErrors::default();
        e.add_by_time(&[late, sample(7, 1.0, 0.0)], &truth, 0.01);
        assert_eq!(e.compared, 1);
        assert!((e.position_max_mm().unwrap() - 2.0).abs() < 1e-9);
        let err = pose_error(
            &(&sample(0, 1.0, 179.0)).into(),
            &(&sample(0, 1.0, -179.0)).into(),
        );
        assert!((err.heading_deg + 2.0).abs() < 1e-9, "{err:?}");
    }
}
