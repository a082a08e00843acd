//! The read-out estimate as `omnitrack readout` makes it: the runs tracked (as a global
//! shutter), [`crate::track::rolling::estimate_readout`] on their corners, and for small
//! markers a second analysis of the same runs whose spread joins the sigma.
//!
//! Small markers (cells under about 7.5 px: the stand's marker at 960x540) have edge
//! profiles too short to hold the whole blurred edge ramp of a colour camera, and what the
//! profiles cut off moves the corners by a shape that depends on the marker's heading
//! against the pixel grid; the read-out estimate picks it up by one to three of its own
//! sigmas, at one heading or another depending on how far the profiles reach
//! (docs/conventions.md, "Rolling shutter"). So for such markers the runs are tracked a
//! second time with profiles reaching further beyond the sides, into the white margin;
//! the estimate is the mean of the two analyses and half their difference, the edge
//! model's own uncertainty, is added to the sigma. Larger markers are analysed once.
//!
//! May use `model`, `detect` and the rest of `track`.

use crate::detect::edges::profiles_are_short;
use crate::model::targets::robot::RobotSpec;
use crate::track::plane::PlaneProjector;
use crate::track::rolling::{estimate_readout, MovingRun, ReadoutEstimate};
use anyhow::{Context, Result};
use opencv::prelude::*;

/// How far the second analysis's profiles reach beyond a small marker's sides (cells):
/// into its white margin, past the ramp the 0.4-cell profiles cut, short of the margin's
/// own edge.
pub const SECOND_OUTER_REACH_CELLS: f64 = 0.7;

/// Estimates `readout_s` from the runs `track` gives: called with None (the tracker's
/// own profiles), and, when the marker's profiles are short, again with
/// `Some(SECOND_OUTER_REACH_CELLS)` (see the module doc). `period_s` of the search is the
/// longest frame period of the runs.
pub fn estimate_readout_of_runs(
    projector: &mut PlaneProjector,
    robot: &RobotSpec,
    height_px: u32,
    mut track: impl FnMut(Option<f64>) -> Result<Vec<MovingRun>>,
) -> Result<ReadoutEstimate> {
    let runs = track(None)?;
    let period_s = runs.iter().map(|r| r.period_s).fold(0.0, f64::max);
    let first = estimate_readout(projector, robot, &runs, height_px, period_s)?;
    let dict = crate::model::targets::dictionary::dictionary_by_name(&robot.dictionary)?;
    let cells = (dict.marker_size() + 2) as usize;
    let Some(side_px) = mean_side_px(&runs) else {
        return Ok(first);
    };
    if !profiles_are_short(side_px, cells) {
        return Ok(first);
    }
    let runs = track(Some(SECOND_OUTER_REACH_CELLS))?;
    let second = estimate_readout(projector, robot, &runs, height_px, period_s).with_context(|| {
        format!(
            "the second analysis of the marker's edges (profiles reaching {SECOND_OUTER_REACH_CELLS} of a cell beyond its {side_px:.0}-px sides)"
        )
    })?;
    Ok(combine(&first, &second))
}

/// The mean side (px) of the markers of `runs`; None without a frame.
fn mean_side_px(runs: &[MovingRun]) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for c in runs.iter().flat_map(|r| &r.corners) {
        sum += crate::detect::mean_side_px(c);
        n += 1;
    }
    (n > 0).then(|| sum / n as f64)
}

/// Two analyses of the same runs as one estimate: their mean; the quadratic mean of their
/// jackknife sigmas (the noise of one analysis: the two see the same frames) with half
/// their difference (the edge model's uncertainty) added in quadrature; the frame counts
/// both had.
fn combine(a: &ReadoutEstimate, b: &ReadoutEstimate) -> ReadoutEstimate {
    let edge_model_std_s = 0.5 * (a.readout_s - b.readout_s).abs();
    let noise_s = (0.5 * (a.readout_std_s.powi(2) + b.readout_std_s.powi(2))).sqrt();
    ReadoutEstimate {
        readout_s: 0.5 * (a.readout_s + b.readout_s),
        readout_std_s: noise_s.hypot(edge_model_std_s),
        edge_model_std_s,
        frames: a.frames.min(b.frames),
        paired_frames: a.paired_frames.min(b.paired_frames),
        paired_places: a.paired_places.min(b.paired_places),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn estimate(readout_s: f64, readout_std_s: f64, frames: usize) -> ReadoutEstimate {
        ReadoutEstimate {
            readout_s,
            readout_std_s,
            edge_model_std_s: 0.0,
            frames,
            paired_frames: frames - 10,
            paired_places: 8,
        }
    }

    #[test]
    fn two_analyses_give_their_mean_and_half_their_difference_in_the_sigma() {
        let c = combine(&estimate(0.032, 0.0008, 110), &estimate(0.030, 0.0006, 108));
        assert!((c.readout_s - 0.031).abs() < 1e-15);
        assert!((c.edge_model_std_s - 0.001).abs() < 1e-15);
        // sqrt((0.8² + 0.6²) / 2 + 1²) ms = sqrt(1.5) ms.
        assert!((c.readout_std_s - 1.5e-6f64.sqrt()).abs() < 1e-15);
        assert_eq!((c.frames, c.paired_frames, c.paired_places), (108, 98, 8));
        // Agreeing analyses leave the sigma as they had it.
        let same = combine(&estimate(0.03, 0.0005, 50), &estimate(0.03, 0.0005, 50));
        assert_eq!(same.edge_model_std_s, 0.0);
        assert!((same.readout_std_s - 0.0005).abs() < 1e-15);
    }

    #[test]
    fn the_mean_side_is_over_every_side_of_every_frame() {
        let square = |s: f64| [(0.0, 0.0), (s, 0.0), (s, s), (0.0, s)];
        let runs = [MovingRun {
            stamps_s: vec![0.0, 0.1],
            corners: vec![square(30.0), square(34.0)],
            period_s: 0.1,
        }];
        assert!((mean_side_px(&runs).unwrap() - 32.0).abs() < 1e-12);
        assert_eq!(mean_side_px(&[]), None);
    }
}
