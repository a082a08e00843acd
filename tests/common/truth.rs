//! Tracked samples against the simulator's true poses, through
//! [`omnitrack::stats::compare`].

use omnitrack::model::trajectory::PoseSample;
use omnitrack::sim::vehicle::TruePose;
use omnitrack::stats::compare::{errors_by_frame, TimedPose, TrajectoryErrors};

/// The true poses as the comparison takes them (plain time-stamped poses).
pub fn timed(poses: &[TruePose]) -> Vec<TimedPose> {
    poses
        .iter()
        .map(|p| TimedPose {
            time_s: p.time_s,
            x_p: p.x_p,
            y_p: p.y_p,
            phi_deg: p.phi_deg,
        })
        .collect()
}

/// The errors of tracked `samples` against the true poses of their frames.
pub fn errors_against(samples: &[PoseSample], truth: &[TruePose]) -> TrajectoryErrors {
    errors_by_frame(samples, &timed(truth))
}
