//! The rolling shutter: a camera that reads its rows one after another, row y at the
//! frame's time stamp plus `readout_s * y / (height - 1)`. A moving marker's corners are
//! then read at different times: its square is sheared (motion along the rows) and
//! stretched (along the columns), and the measurement belongs to a time after the stamp.
//!
//! This module owns the correction of a run's measured frames and the estimate of
//! `readout_s` from moving runs. It uses the plane projection and fits of
//! [`crate::track::plane`] and nothing of detection; the run loop
//! ([`crate::track::run`]) hands it the corners it measured.
//!
//! # The correction
//! For a measured frame with stamp t and corners c_i at rows y_i: the marker's centre row
//! y_c is the mean of the corners' rows, read at t_c = t + readout_s y_c / (H - 1). Each
//! corner's image velocity v_i comes from the same corner in the neighbouring measured
//! frames (central difference of their positions over their centre times; one-sided at
//! the ends of a stretch; none when neither neighbour is within 2.5 frame periods). Each
//! corner moves to the common time, c_i + v_i (t_c - t_i) with t_i its own row's time,
//! before the plane fit; the sample's time_s becomes t_c.
//!
//! # The estimate
//! The read-out shows in the shear of motion along the image rows; but a marker's own
//! detection at a place (its heading against the pixel grid, the lens) changes its shape
//! too, by as much at low resolution, and the same whichever way it moves. So the runs
//! must cross the same ground both ways along the rows with the same heading (a run
//! there and the same run back), and the estimate compares the two ways place by place.
//! The runs are grouped by the marker's heading in the image (within 2 deg) and each
//! group's path is cut into 10 places (bins along the main axis of the marker's
//! positions). A frame's shape is what is left of its corners, moved to a common time
//! and projected on the marker's plane, after a fit of the square with its own position,
//! rotation and scale (so neither an error in the marker's size or height nor motion blur
//! growing the square through the camera's tone curve is taken for a read-out).
//! `readout_s` is the value whose correction leaves the least scatter of the frames'
//! shapes about their place's mean shape (the place's own shape, a nuisance). Its
//! standard uncertainty is a delete-one-place jackknife. Runs that cross fewer than 5
//! places both ways (at least 2 frames each way, 20 frames in all) are refused, saying
//! what to record.

use crate::model::targets::robot::RobotSpec;
use crate::model::trajectory::{unwrap_deg, wrap_deg, PoseSample};
use crate::track::plane::{marker_model, planar_marker_pose, PlaneProjector, SideResiduals};
use crate::track::sigma::FrameResiduals;
use anyhow::{bail, Result};

/// Four corner pixels of a marker, in the detector's order.
pub type Corners = [(f64, f64); 4];

/// Neighbouring frames further apart than this many nominal periods give no velocity.
const MAX_NEIGHBOUR_PERIODS: f64 = 2.5;

/// The rolling shutter of a camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollingShutter {
    /// First row to last row (s).
    pub readout_s: f64,
    /// Image height (px).
    pub height_px: u32,
}

impl RollingShutter {
    /// The time row `y` (px) of the frame stamped `stamp_s` is read.
    pub fn row_time_s(&self, stamp_s: f64, y: f64) -> f64 {
        stamp_s + self.readout_s * y / self.rows_span()
    }

    /// Rows from the first to the last (height - 1, at least 1).
    pub fn rows_span(&self) -> f64 {
        (self.height_px as f64 - 1.0).max(1.0)
    }

    /// The read-out time of the marker's centre row (the mean of its corners' rows).
    pub fn centre_time_s(&self, stamp_s: f64, c: &Corners) -> f64 {
        self.row_time_s(stamp_s, c.iter().map(|p| p.1).sum::<f64>() / 4.0)
    }

    /// The corners moved to the marker centre's read-out time with velocities `v`
    /// (px/s each).
    pub fn to_common_time(&self, stamp_s: f64, c: &Corners, v: &Corners) -> Corners {
        let tc = self.centre_time_s(stamp_s, c);
        let mut out = *c;
        for (o, (p, vi)) in out.iter_mut().zip(c.iter().zip(v)) {
            let dt = tc - self.row_time_s(stamp_s, p.1);
            *o = (p.0 + vi.0 * dt, p.1 + vi.1 * dt);
        }
        out
    }
}

/// Corner velocities (px/s) of frame `k` of a run's measured frames (stamps and corners
/// in order), from its neighbours within `max_gap_s`; `None` when neither is.
pub fn corner_velocities(
    shutter: &RollingShutter,
    stamps_s: &[f64],
    corners: &[Corners],
    k: usize,
    max_gap_s: f64,
) -> Option<Corners> {
    let t = |j: usize| shutter.centre_time_s(stamps_s[j], &corners[j]);
    let near = |j: usize| (stamps_s[j] - stamps_s[k]).abs() <= max_gap_s;
    let prev = (k > 0 && near(k - 1)).then(|| k - 1);
    let next = (k + 1 < stamps_s.len() && near(k + 1)).then_some(k + 1);
    let (a, b) = match (prev, next) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => (a, k),
        (None, Some(b)) => (k, b),
        (None, None) => return None,
    };
    let dt = t(b) - t(a);
    if dt.abs() < 1e-9 {
        return None;
    }
    let mut v = [(0.0, 0.0); 4];
    for (i, vi) in v.iter_mut().enumerate() {
        let (p, q) = (corners[a][i], corners[b][i]);
        *vi = ((q.0 - p.0) / dt, (q.1 - p.1) / dt);
    }
    Some(v)
}

/// What the correction did to a run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Correction {
    /// Frames whose corners were moved to a common time (they had a velocity).
    pub corrected: usize,
    /// Frames without a measured neighbour: time moved to the centre row, shear left.
    pub without_velocity: usize,
}

/// Corrects a run's samples for the rolling shutter in place: each sample's corners moved
/// to the marker centre's read-out time and refitted, its time_s set to that time.
/// `samples[k].time_s` must still be the frame's stamp; `corners` and `residuals` run
/// alongside `samples`.
pub fn correct_run(
    shutter: &RollingShutter,
    projector: &mut PlaneProjector,
    robot: &RobotSpec,
    period_s: f64,
    samples: &mut [PoseSample],
    corners: &[Corners],
    residuals: &mut [FrameResiduals],
) -> Result<Correction> {
    let stamps: Vec<f64> = samples.iter().map(|s| s.time_s).collect();
    let max_gap_s = max_neighbour_gap_s(period_s);
    let mut out = Correction::default();
    let mut buf = Vec::with_capacity(4);
    for k in 0..samples.len() {
        let window = Window {
            stamps_s: &stamps,
            corners,
            k,
        };
        let sides = correct_sample(
            shutter,
            projector,
            robot,
            max_gap_s,
            window,
            &mut samples[k],
            &mut buf,
        )?;
        match sides {
            Some(sides) => {
                residuals[k].sides = sides;
                out.corrected += 1;
            }
            None => out.without_velocity += 1,
        }
    }
    Ok(out)
}

/// Measured frames around the one to correct: stamps and corners in order (a whole run,
/// or the few frames a live run has so far), and the frame's index among them.
#[derive(Debug, Clone, Copy)]
pub struct Window<'a> {
    /// Frame time stamps (s).
    pub stamps_s: &'a [f64],
    /// Corners (px).
    pub corners: &'a [Corners],
    /// The frame to correct.
    pub k: usize,
}

/// Corrects one sample (see [`correct_run`]): time_s becomes the marker centre's
/// read-out time, and with a velocity from the window's neighbours the pose is refitted
/// to the corners moved to that time. Returns the refit's side residuals (m², for the
/// sample's sigmas), or `None` when the frame had no neighbour within `max_gap_s`.
/// `buf` is the plane fit's scratch space, kept by the caller from call to call.
pub fn correct_sample(
    shutter: &RollingShutter,
    projector: &mut PlaneProjector,
    robot: &RobotSpec,
    max_gap_s: f64,
    w: Window,
    s: &mut PoseSample,
    buf: &mut Vec<(f64, f64)>,
) -> Result<Option<SideResiduals>> {
    let (stamp, c) = (w.stamps_s[w.k], &w.corners[w.k]);
    s.time_s = shutter.centre_time_s(stamp, c);
    let Some(v) = corner_velocities(shutter, w.stamps_s, w.corners, w.k, max_gap_s) else {
        return Ok(None);
    };
    let moved = shutter.to_common_time(stamp, c, &v);
    let pose = planar_marker_pose(
        projector,
        &moved,
        robot.marker_size_m,
        robot.marker_height_m,
        buf,
    )?;
    let (x_p, y_p, phi) = robot.body_pose(pose.x_m, pose.y_m, pose.yaw_deg);
    // phi_deg is unwrapped along the run: keep its branch.
    s.phi_deg = unwrap_deg(s.phi_deg, wrap_deg(phi));
    s.x_p = x_p;
    s.y_p = y_p;
    s.residual_mm = pose.residual_mm;
    Ok(Some(pose.side_residual_ss_m2))
}

/// Neighbouring frames further apart than this many nominal periods give no velocity
/// (the `max_gap_s` of [`correct_sample`] is this times the period).
pub fn max_neighbour_gap_s(period_s: f64) -> f64 {
    MAX_NEIGHBOUR_PERIODS * period_s
}

/// One video's moving frames for the read-out estimate: stamps and corners of its measured
/// frames in order, and its nominal frame period.
#[derive(Debug, Clone)]
pub struct MovingRun {
    /// Frame time stamps (s) of the measured frames.
    pub stamps_s: Vec<f64>,
    /// Their corners (px).
    pub corners: Vec<Corners>,
    /// Nominal frame period (s).
    pub period_s: f64,
}

/// The read-out estimate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReadoutEstimate {
    /// The estimated first-row-to-last-row time (s).
    pub readout_s: f64,
    /// Its standard uncertainty (s): the delete-one-place jackknife, with
    /// `edge_model_std_s` added in quadrature.
    pub readout_std_s: f64,
    /// The part of the uncertainty (s) that comes from the edge model: half the
    /// difference of two analyses of a small marker's edges
    /// ([`crate::track::readout`]); 0 for a marker analysed once.
    pub edge_model_std_s: f64,
    /// Moving frames used.
    pub frames: usize,
    /// Of them, frames at places crossed both ways along the rows (what carries the
    /// information).
    pub paired_frames: usize,
    /// Places crossed both ways along the rows (the jackknife's units that count).
    pub paired_places: usize,
}

/// Image speed (px/s) below which a frame carries no information about the read-out.
const MIN_MOVING_PX_S: f64 = 20.0;

/// Places (bins of the marker's position along its path) per marker heading.
const PLACE_BINS: usize = 10;

/// Fewest frames each way along the rows for a place to count as crossed both ways.
const MIN_FRAMES_EACH_WAY: usize = 2;

/// Fewest places crossed both ways, and fewest frames at them, for an estimate.
const MIN_PAIRED: (usize, usize) = (5, 20);

/// Runs whose markers' headings in the image differ by no more than this share places.
const SAME_HEADING_DEG: f64 = 2.0;

/// A moving frame: its run, stamp, corners and corner velocities (px/s, taken once from
/// the stamps: they barely depend on the read-out time).
struct Moving {
    run: usize,
    stamp_s: f64,
    corners: Corners,
    v: Corners,
}

/// Estimates `readout_s` from runs in which the marker moves; `period_s` (the frame
/// period) sets the scale of the search's first steps. See the module doc: the runs
/// must cross the same places both ways along the image rows with the same heading.
pub fn estimate_readout(
    projector: &mut PlaneProjector,
    robot: &RobotSpec,
    runs: &[MovingRun],
    height_px: u32,
    period_s: f64,
) -> Result<ReadoutEstimate> {
    let frames = moving_frames(runs, height_px);
    let all: Vec<&Moving> = frames.iter().collect();
    let places = frame_places(&all);
    let units = places.iter().max().map_or(0, |m| m + 1);
    let (paired_places, paired_frames) = paired(&all, &places, units)?;
    let model = marker_model(robot.marker_size_m);
    let mut fit = |left_out: Option<usize>| -> Result<f64> {
        let mut cost = |r: f64| {
            let shutter = RollingShutter {
                readout_s: r,
                height_px,
            };
            let frames = PlacedFrames {
                frames: &all,
                places: &places,
                units,
                left_out,
            };
            place_cost(projector, robot, &shutter, &frames, &model)
        };
        minimise(&mut cost, period_s)
    };
    let r_hat = fit(None)?;
    let mut leave_out = Vec::with_capacity(units);
    for u in (0..units).filter(|u| places.contains(u)) {
        leave_out.push(fit(Some(u))?);
    }
    let n = leave_out.len() as f64;
    let mean = leave_out.iter().sum::<f64>() / n;
    let var = (n - 1.0) / n * leave_out.iter().map(|r| (r - mean).powi(2)).sum::<f64>();
    Ok(ReadoutEstimate {
        readout_s: r_hat,
        readout_std_s: var.sqrt(),
        edge_model_std_s: 0.0,
        frames: frames.len(),
        paired_frames,
        paired_places,
    })
}

/// The places crossed both ways along the rows and their frames; an error saying what to
/// record when there are too few. The read-out shows in the shear of motion along the
/// rows, and a marker's own detection at a place (its heading against the pixel grid, the
/// lens) shears it too, the same whichever way it moves: only the difference between the
/// two ways at one place tells them apart.
fn paired(frames: &[&Moving], places: &[usize], units: usize) -> Result<(usize, usize)> {
    if frames.len() < MIN_PAIRED.1 {
        bail!(
            "only {} frames with the marker moving at {MIN_MOVING_PX_S} px/s or more (at least {} needed): record runs in which the robot drives",
            frames.len(),
            MIN_PAIRED.1
        );
    }
    let mut ways = vec![(0usize, 0usize); units];
    for (f, &u) in frames.iter().zip(places) {
        let vx = f.v.iter().map(|p| p.0).sum::<f64>() / 4.0;
        if vx >= MIN_MOVING_PX_S {
            ways[u].0 += 1;
        } else if vx <= -MIN_MOVING_PX_S {
            ways[u].1 += 1;
        }
    }
    let both: Vec<&(usize, usize)> = ways
        .iter()
        .filter(|w| w.0.min(w.1) >= MIN_FRAMES_EACH_WAY)
        .collect();
    let paired_frames: usize = both.iter().map(|w| w.0 + w.1).sum();
    if both.len() < MIN_PAIRED.0 || paired_frames < MIN_PAIRED.1 {
        bail!(
            "the runs cross only {} places both ways along the image rows with the same heading ({paired_frames} frames; at least {} places and {} frames needed): the read-out shows in the shear of motion along the rows, which the marker's own detection at a place mimics unless the place is crossed both ways; record, with the robot's heading unchanged, a run across the image left to right and one back right to left over the same ground",
            both.len(),
            MIN_PAIRED.0,
            MIN_PAIRED.1
        );
    }
    Ok((both.len(), paired_frames))
}

/// The frames of `runs` with a velocity from both neighbours and the marker moving.
fn moving_frames(runs: &[MovingRun], height_px: u32) -> Vec<Moving> {
    let unit = RollingShutter {
        readout_s: 0.0,
        height_px,
    };
    let mut out = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        let max_gap = MAX_NEIGHBOUR_PERIODS * run.period_s;
        for k in 1..run.stamps_s.len().saturating_sub(1) {
            let near = |j: usize| (run.stamps_s[j] - run.stamps_s[k]).abs() <= max_gap;
            if !(near(k - 1) && near(k + 1)) {
                continue;
            }
            let Some(v) = corner_velocities(&unit, &run.stamps_s, &run.corners, k, max_gap) else {
                continue;
            };
            let speed = v.iter().map(|p| p.0.hypot(p.1)).sum::<f64>() / 4.0;
            if speed >= MIN_MOVING_PX_S {
                out.push(Moving {
                    run: i,
                    stamp_s: run.stamps_s[k],
                    corners: run.corners[k],
                    v,
                });
            }
        }
    }
    out
}

/// The runs of `frames` grouped by the marker's heading in the image (within
/// [`SAME_HEADING_DEG`]): a group's runs share places.
fn heading_groups(frames: &[&Moving]) -> Vec<Vec<usize>> {
    let runs = frames.iter().map(|f| f.run + 1).max().unwrap_or(0);
    let mut sums = vec![(0.0f64, 0.0f64); runs];
    for f in frames {
        let (a, b) = (f.corners[0], f.corners[1]);
        let ang = (b.1 - a.1).atan2(b.0 - a.0);
        sums[f.run].0 += ang.cos();
        sums[f.run].1 += ang.sin();
    }
    let mut groups: Vec<(f64, Vec<usize>)> = Vec::new();
    for (run, (c, s)) in sums.iter().enumerate() {
        if *c == 0.0 && *s == 0.0 {
            continue;
        }
        let h = s.atan2(*c);
        let near = |g: &f64| {
            let d = (h - g).rem_euclid(std::f64::consts::TAU);
            d.min(std::f64::consts::TAU - d).to_degrees() <= SAME_HEADING_DEG
        };
        match groups.iter_mut().find(|(g, _)| near(g)) {
            Some((_, runs)) => runs.push(run),
            None => groups.push((h, vec![run])),
        }
    }
    groups.into_iter().map(|(_, r)| r).collect()
}

/// Each frame's place: its run's heading group ([`heading_groups`]) and the bin of its
/// marker centre along the group's path (the main axis of the centres, cut into
/// [`PLACE_BINS`] equal lengths), numbered group after group.
fn frame_places(frames: &[&Moving]) -> Vec<usize> {
    let centre = |f: &Moving| {
        let c = &f.corners;
        (
            c.iter().map(|p| p.0).sum::<f64>() / 4.0,
            c.iter().map(|p| p.1).sum::<f64>() / 4.0,
        )
    };
    let mut place = vec![0usize; frames.len()];
    for (g, group) in heading_groups(frames).iter().enumerate() {
        let idx: Vec<usize> = (0..frames.len())
            .filter(|&i| group.contains(&frames[i].run))
            .collect();
        let pts: Vec<(f64, f64)> = idx.iter().map(|&i| centre(frames[i])).collect();
        let n = pts.len().max(1) as f64;
        let (mx, my) = pts
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
        let (sxx, sxy, syy) = pts.iter().fold((0.0, 0.0, 0.0), |a, p| {
            let (x, y) = (p.0 - mx, p.1 - my);
            (a.0 + x * x, a.1 + x * y, a.2 + y * y)
        });
        let (sin, cos) = (0.5 * (2.0 * sxy).atan2(sxx - syy)).sin_cos();
        let along: Vec<f64> = pts
            .iter()
            .map(|p| (p.0 - mx) * cos + (p.1 - my) * sin)
            .collect();
        let lo = along.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = along.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let width = ((hi - lo) / PLACE_BINS as f64).max(f64::MIN_POSITIVE);
        for (&i, a) in idx.iter().zip(&along) {
            place[i] = g * PLACE_BINS + (((a - lo) / width) as usize).min(PLACE_BINS - 1);
        }
    }
    place
}

/// Moving frames with their places, one place possibly left out (the jackknife's).
struct PlacedFrames<'a> {
    frames: &'a [&'a Moving],
    places: &'a [usize],
    units: usize,
    left_out: Option<usize>,
}

/// The sum over places of the scatter (m²) of the frames' shapes about their place's mean
/// shape, with the corners moved to a common time by `shutter`. A frame's shape is what
/// is left of its corners, projected on the marker's plane, after a fit of the square
/// with its own position, rotation and scale ([`similarity_residual`]): so neither an
/// error in the marker's size or height nor motion blur growing the square through the
/// camera's tone curve is taken for a read-out. A place's mean shape is a nuisance: what
/// the detection does to the marker there, whichever way it moves.
fn place_cost(
    projector: &mut PlaneProjector,
    robot: &RobotSpec,
    shutter: &RollingShutter,
    placed: &PlacedFrames,
    model: &[(f64, f64); 4],
) -> Result<f64> {
    let mut buf = Vec::with_capacity(4);
    let mut sums = vec![([0.0f64; 8], 0.0f64, 0usize); placed.units];
    for (f, &u) in placed.frames.iter().zip(placed.places) {
        if placed.left_out == Some(u) {
            continue;
        }
        let moved = shutter.to_common_time(f.stamp_s, &f.corners, &f.v);
        projector.pixels_to_plane(&moved, robot.marker_height_m, &mut buf)?;
        let shape = similarity_residual(model, &buf);
        let acc = &mut sums[u];
        for (a, x) in acc.0.iter_mut().zip(shape) {
            *a += x;
            acc.1 += x * x;
        }
        acc.2 += 1;
    }
    Ok(sums
        .iter()
        .filter(|s| s.2 > 0)
        .map(|(sum, ss, n)| ss - sum.iter().map(|x| x * x).sum::<f64>() / *n as f64)
        .sum())
}

/// The residuals (m, in the model's axes) of the least-squares fit of `model` moved,
/// rotated and scaled onto `measured` (four points in the model's order): each measured
/// point, centred and turned back by the fit's angle, less the scaled model point.
fn similarity_residual(model: &[(f64, f64); 4], measured: &[(f64, f64)]) -> [f64; 8] {
    let mean = |v: &[(f64, f64)]| {
        let (sx, sy) = v.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        (sx / 4.0, sy / 4.0)
    };
    let (mm, pm) = (mean(model), mean(&measured[..4]));
    let (mut a, mut b, mut m2) = (0.0, 0.0, 0.0);
    for (m, p) in model.iter().zip(measured) {
        let (u, v) = (m.0 - mm.0, m.1 - mm.1);
        let (x, y) = (p.0 - pm.0, p.1 - pm.1);
        a += u * x + v * y;
        b += u * y - v * x;
        m2 += u * u + v * v;
    }
    let scale = a.hypot(b) / m2.max(f64::MIN_POSITIVE);
    let (sin, cos) = b.atan2(a).sin_cos();
    let mut out = [0.0; 8];
    for (i, (m, p)) in model.iter().zip(measured).enumerate() {
        let (x, y) = (p.0 - pm.0, p.1 - pm.1);
        out[2 * i] = cos * x + sin * y - scale * (m.0 - mm.0);
        out[2 * i + 1] = -sin * x + cos * y - scale * (m.1 - mm.1);
    }
    out
}

/// The value minimising `cost`, which is nearly quadratic: from 0, parabolas through the
/// best value and its neighbours at `step_s`, the step shrinking once the parabola's
/// vertex is within reach. Not bounded, so that the estimate's scatter is not cut off at
/// a physical limit; a cost without curvature (no information) is an error.
fn minimise(cost: &mut impl FnMut(f64) -> Result<f64>, step_s: f64) -> Result<f64> {
    let (mut r, mut c0, mut step) = (0.0, cost(0.0)?, step_s);
    for i in 0..12 {
        let (cm, cp) = (cost(r - step)?, cost(r + step)?);
        let curvature = cm + cp - 2.0 * c0;
        if curvature.is_nan() || curvature <= 0.0 {
            if i == 0 {
                bail!("the moving frames' corners do not depend on the read-out time: the runs carry no information about it; record runs in which the robot drives across the image, left to right and back");
            }
            break;
        }
        let vertex = 0.5 * step * (cm - cp) / curvature;
        let shift = vertex.clamp(-8.0 * step, 8.0 * step);
        let cn = cost(r + shift)?;
        if cn < c0 {
            r += shift;
            c0 = cn;
        }
        if vertex.abs() <= 8.0 * step {
            step *= 0.25;
        }
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shutter() -> RollingShutter {
        RollingShutter {
            readout_s: 0.030,
            height_px: 2161,
        }
    }

    #[test]
    fn rows_are_read_in_order_over_the_readout() {
        let s = shutter();
        assert_eq!(s.row_time_s(1.0, 0.0), 1.0);
        assert!((s.row_time_s(1.0, 2160.0) - 1.030).abs() < 1e-15);
        assert!((s.row_time_s(1.0, 1080.0) - 1.015).abs() < 1e-15);
    }

    #[test]
    fn corners_sheared_by_a_constant_motion_are_moved_back_to_one_square() {
        // A square of 100 px side moving at (300, -120) px/s; each corner is seen where
        // it was at its own row's read-out time.
        let s = shutter();
        let v = (300.0, -120.0);
        let square = [
            (1000.0, 1000.0),
            (1100.0, 1000.0),
            (1100.0, 1100.0),
            (1000.0, 1100.0),
        ];
        let stamp = 2.0;
        // Where the corners are at the centre row's time (the truth), row 1050.
        let tc = s.row_time_s(stamp, 1050.0);
        let seen: Corners = square.map(|p| {
            // Solve y' = p.1 + v.1 (t(y') - tc) for the row y' the corner is read at.
            let k = v.1 * s.readout_s / 2160.0;
            let y = (p.1 + v.1 * (stamp - tc)) / (1.0 - k);
            let t = s.row_time_s(stamp, y);
            (p.0 + v.0 * (t - tc), p.1 + v.1 * (t - tc))
        });
        let sheared = (seen[1].1 - seen[0].1, seen[3].0 - seen[0].0);
        // 100 rows read 1.39 ms apart: the left side leans by 300 px/s * 1.39 ms.
        assert!(
            (sheared.1 - 0.416).abs() < 0.002,
            "shear of the left side: {sheared:?} px"
        );
        let back = s.to_common_time(stamp, &seen, &[v; 4]);
        // The centre row moved a little: compare shapes at the back-moved centre time.
        let dt = s.centre_time_s(stamp, &seen) - tc;
        for (b, p) in back.iter().zip(square) {
            let want = (p.0 + v.0 * dt, p.1 + v.1 * dt);
            assert!(
                (b.0 - want.0).abs() < 1e-9 && (b.1 - want.1).abs() < 1e-9,
                "{b:?} {want:?}"
            );
        }
    }

    #[test]
    fn velocities_come_from_the_neighbours_within_reach() {
        let s = RollingShutter {
            readout_s: 0.0,
            height_px: 100,
        };
        let c = |x: f64| [(x, 0.0), (x + 1.0, 0.0), (x + 1.0, 1.0), (x, 1.0)];
        let stamps = [0.0, 0.1, 0.2, 0.6];
        let corners = [c(0.0), c(1.0), c(3.0), c(4.0)];
        let v = |k| corner_velocities(&s, &stamps, &corners, k, 0.25).map(|v| v[0].0);
        assert!((v(1).unwrap() - 15.0).abs() < 1e-9);
        assert!((v(0).unwrap() - 10.0).abs() < 1e-9);
        assert!((v(2).unwrap() - 20.0).abs() < 1e-9);
        assert_eq!(v(3), None);
    }

    #[test]
    fn a_square_moved_turned_and_scaled_leaves_no_shape_and_a_shear_does() {
        let model = marker_model(0.1);
        let (s, c) = 0.7f64.sin_cos();
        let placed: Vec<(f64, f64)> = model
            .iter()
            .map(|m| {
                (
                    1.3 * (c * m.0 - s * m.1) + 2.0,
                    1.3 * (s * m.0 + c * m.1) - 1.0,
                )
            })
            .collect();
        let r = similarity_residual(&model, &placed);
        assert!(r.iter().all(|x| x.abs() < 1e-12), "{r:?}");
        // A shear k of the square (side 0.1 m) leaves k² sum y² / 2 after the best
        // rotation: 0.1² x 4 x 0.05² / 2 = 5e-5 m².
        let sheared: Vec<(f64, f64)> = model.iter().map(|m| (m.0 + 0.1 * m.1, m.1)).collect();
        let ss: f64 = similarity_residual(&model, &sheared)
            .iter()
            .map(|x| x * x)
            .sum();
        assert!((ss - 5e-5).abs() < 1e-9, "{ss}");
    }
}
