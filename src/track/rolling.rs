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
//! `readout_s` is the value whose correction leaves the moving frames' corners, projected
//! on the marker's plane, closest to a square: the least squares over all moving frames
//! of the residuals of rigid fits of the square, its size fitted once per run (so an
//! error in the marker's size or height, the same in every frame, does not bias the
//! estimate) and, per run, a stretch along the motion (motion blur through a camera's
//! non-linear tone curve moves the edges across the motion apart or together: a global
//! shutter's UVC recordings gave 2 ms of apparent read-out without it, 1 ms with it). Only
//! the shear of motion along the rows is then left to measure the read-out. Its standard uncertainty is a delete-one-block jackknife over 10 blocks of
//! consecutive frames; on the simulated stand it matches the spread of the estimate over
//! repeated runs (formal least squares would claim 3x less: the corner errors of one
//! frame are not independent, a side's tilt moves two corners as a shear would).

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
    /// Its standard uncertainty (s), delete-one-block jackknife.
    pub readout_std_s: f64,
    /// The nuisance fitted with it (s): the marker's image stretched along its motion by
    /// this time times its image speed over the image's height - 1, as a rolling shutter
    /// reading along the motion would (motion blur through a camera's non-linear tone
    /// curve and sharpening moves the edges across the motion apart or together).
    pub motion_stretch_s: f64,
    /// Moving frames used.
    pub frames: usize,
}

/// Image speed (px/s) below which a frame carries no information about the read-out.
const MIN_MOVING_PX_S: f64 = 20.0;

/// Blocks of consecutive frames of the jackknife.
const JACKKNIFE_BLOCKS: usize = 10;

/// A moving frame: stamp, corners and corner velocities at readout 1 s (the velocities
/// barely depend on the read-out time; they are taken once, at the search's centre).
struct Moving {
    run: usize,
    stamp_s: f64,
    corners: Corners,
    v: Corners,
}

/// Estimates `readout_s` from runs in which the marker moves, searching within
/// +-`max_readout_s` (a frame period: the read-out cannot take longer).
pub fn estimate_readout(
    projector: &mut PlaneProjector,
    robot: &RobotSpec,
    runs: &[MovingRun],
    height_px: u32,
    max_readout_s: f64,
) -> Result<ReadoutEstimate> {
    let frames = moving_frames(runs, height_px);
    if frames.len() < 2 * JACKKNIFE_BLOCKS {
        bail!(
            "only {} frames with the marker moving at {MIN_MOVING_PX_S} px/s or more (at least {} needed): record runs in which the robot drives",
            frames.len(),
            2 * JACKKNIFE_BLOCKS
        );
    }
    refuse_without_motion_along_rows(&frames)?;
    let all: Vec<&Moving> = frames.iter().collect();
    let mut fit = |fr: &[&Moving]| -> Result<(f64, f64)> {
        let mut cost =
            |r: f64| Ok(stretch_fitted(projector, robot, height_px, fr, r, max_readout_s)?.0);
        let r = minimise(&mut cost, max_readout_s)?;
        let stretch = stretch_fitted(projector, robot, height_px, fr, r, max_readout_s)?.1;
        Ok((r, stretch))
    };
    let (r_hat, stretch_s) = fit(&all)?;
    let block = frames.len().div_ceil(JACKKNIFE_BLOCKS);
    let mut leave_out = Vec::with_capacity(JACKKNIFE_BLOCKS);
    for b in 0..JACKKNIFE_BLOCKS {
        let kept: Vec<&Moving> = all
            .iter()
            .enumerate()
            .filter(|(i, _)| i / block != b)
            .map(|(_, m)| *m)
            .collect();
        leave_out.push(fit(&kept)?.0);
    }
    let n = leave_out.len() as f64;
    let mean = leave_out.iter().sum::<f64>() / n;
    let var = (n - 1.0) / n * leave_out.iter().map(|r| (r - mean).powi(2)).sum::<f64>();
    Ok(ReadoutEstimate {
        readout_s: r_hat,
        readout_std_s: var.sqrt(),
        motion_stretch_s: stretch_s,
        frames: frames.len(),
    })
}

/// Refuses frames that cannot pin the read-out down: it shows only in the shear of motion
/// along the image rows (motion along the columns only stretches the marker, which the
/// per-run stretch takes up), so at least as many frames as the jackknife needs must move
/// along the rows.
fn refuse_without_motion_along_rows(frames: &[Moving]) -> Result<()> {
    let along_rows = frames
        .iter()
        .filter(|m| (m.v.iter().map(|p| p.0).sum::<f64>() / 4.0).abs() >= MIN_MOVING_PX_S)
        .count();
    if along_rows < 2 * JACKKNIFE_BLOCKS {
        bail!(
            "only {along_rows} of the {} moving frames move along the image rows at {MIN_MOVING_PX_S} px/s or more (at least {} needed): the read-out shows only in the shear of motion along the rows; record runs in which the robot drives across the image, left to right",
            frames.len(),
            2 * JACKKNIFE_BLOCKS
        );
    }
    Ok(())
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

/// The sum of squares of [`sum_of_squares`] at read-out `readout_s` with each run's
/// motion stretch fitted, and the frames' mean stretch (s). The stretch is a nuisance
/// of each run: how motion blur through the camera's tone curve moves the edges depends on
/// the run's direction and the light.
fn stretch_fitted(
    projector: &mut PlaneProjector,
    robot: &RobotSpec,
    height_px: u32,
    frames: &[&Moving],
    readout_s: f64,
    max_s: f64,
) -> Result<(f64, f64)> {
    let runs = frames.iter().map(|f| f.run + 1).max().unwrap_or(0);
    let (mut total, mut stretch_sum) = (0.0, 0.0);
    for run in 0..runs {
        let mine: Vec<&Moving> = frames.iter().copied().filter(|f| f.run == run).collect();
        if mine.is_empty() {
            continue;
        }
        let mut cost = |k: f64| sum_of_squares(projector, robot, height_px, &mine, readout_s, k);
        let (k, ss) = minimise_quadratic(&mut cost, max_s / 20.0)?;
        total += ss;
        stretch_sum += k * mine.len() as f64;
    }
    Ok((total, stretch_sum / frames.len().max(1) as f64))
}

/// Sum over `frames` of the squared residuals (m²) of rigid fits of the marker's square
/// to its corners, moved to a common time with read-out `readout_s`, the square's size
/// fitted once per run (so an error in the marker's size or height, the same in every
/// frame of a run, does not bias the estimate; a stretch that changes with the motion
/// does).
fn sum_of_squares(
    projector: &mut PlaneProjector,
    robot: &RobotSpec,
    height_px: u32,
    frames: &[&Moving],
    readout_s: f64,
    motion_stretch_s: f64,
) -> Result<f64> {
    let shutter = RollingShutter {
        readout_s,
        height_px,
    };
    let model = marker_model(robot.marker_size_m);
    let mut buf = Vec::with_capacity(4);
    // Per run: sum of |p|², sum of the fits' |a + ib| and frames (see `ScaledFit`).
    let mut per_run: Vec<ScaledFit> = Vec::new();
    for f in frames {
        let mut moved = shutter.to_common_time(f.stamp_s, &f.corners, &f.v);
        unstretch(&mut moved, &f.v, motion_stretch_s / shutter.rows_span());
        projector.pixels_to_plane(&moved, robot.marker_height_m, &mut buf)?;
        if per_run.len() <= f.run {
            per_run.resize(f.run + 1, ScaledFit::default());
        }
        per_run[f.run].add(&model, &buf);
    }
    Ok(per_run.iter().map(ScaledFit::residual_ss).sum())
}

/// Removes a stretch of the corners along their mean image velocity v: each corner's
/// offset from their centre, along v's direction, shrinks by `stretch_s` |v|.
fn unstretch(c: &mut Corners, v: &Corners, stretch_s: f64) {
    let (vx, vy) = v
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / 4.0, a.1 + p.1 / 4.0));
    let speed = vx.hypot(vy);
    if stretch_s == 0.0 || speed == 0.0 {
        return;
    }
    let (ux, uy) = (vx / speed, vy / speed);
    let (cx, cy) = c
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / 4.0, a.1 + p.1 / 4.0));
    for p in c.iter_mut() {
        let along = (p.0 - cx) * ux + (p.1 - cy) * uy;
        let shift = stretch_s * speed * along / (1.0 + stretch_s * speed);
        *p = (p.0 - shift * ux, p.1 - shift * uy);
    }
}

/// Rigid fits of a square scaled by one factor s to many frames' points, in closed form:
/// with centred coordinates, frame k's residual is P_k + s² M - 2 s |a_k + i b_k| (P_k the
/// points' sum of squares, M the model's, a_k + i b_k the cross sum as a complex number),
/// least at s = sum |a_k + i b_k| / (n M).
#[derive(Debug, Clone, Copy, Default)]
struct ScaledFit {
    points_ss: f64,
    cross: f64,
    model_ss: f64,
    frames: usize,
}

impl ScaledFit {
    fn add(&mut self, model: &[(f64, f64)], measured: &[(f64, f64)]) {
        let (p2, cross, m2) = centred_sums(model, measured);
        self.points_ss += p2;
        self.cross += cross;
        self.model_ss = m2;
        self.frames += 1;
    }

    fn residual_ss(&self) -> f64 {
        let n = self.frames as f64;
        if n == 0.0 {
            return 0.0;
        }
        // At the best s the residual is sum P_k - (sum |a_k + i b_k|)² / (n M).
        (self.points_ss - self.cross * self.cross / (n * self.model_ss.max(f64::MIN_POSITIVE)))
            .max(0.0)
    }
}

/// Centred sums of a model and its measured points: sum |p|², |sum (m.p) + i sum (m x p)|
/// and sum |m|².
fn centred_sums(model: &[(f64, f64)], measured: &[(f64, f64)]) -> (f64, f64, f64) {
    let n = model.len().min(measured.len()).max(1) as f64;
    let mean = |v: &[(f64, f64)]| {
        let (sx, sy) = v.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        (sx / n, sy / n)
    };
    let (mm, pm) = (mean(model), mean(measured));
    let (mut a, mut b, mut mm2, mut pp2) = (0.0, 0.0, 0.0, 0.0);
    for (m, p) in model.iter().zip(measured) {
        let (u, v) = (m.0 - mm.0, m.1 - mm.1);
        let (x, y) = (p.0 - pm.0, p.1 - pm.1);
        a += u * x + v * y;
        b += u * y - v * x;
        mm2 += u * u + v * v;
        pp2 += x * x + y * y;
    }
    (pp2, a.hypot(b), mm2)
}

/// The value within +-`max_s` minimising `cost`: a grid of 41 values, then parabolas
/// through the best and its neighbours at shrinking steps.
fn minimise(cost: &mut impl FnMut(f64) -> Result<f64>, max_s: f64) -> Result<f64> {
    let mut step = max_s / 20.0;
    let mut best = (0.0, f64::INFINITY);
    for i in -20..=20 {
        let r = i as f64 * step;
        let c = cost(r)?;
        if c < best.1 {
            best = (r, c);
        }
    }
    for _ in 0..6 {
        let (r, c0) = best;
        let (cm, cp) = (cost(r - step)?, cost(r + step)?);
        let curvature = cm + cp - 2.0 * c0;
        let shift = if curvature > 0.0 {
            (0.5 * step * (cm - cp) / curvature).clamp(-step, step)
        } else {
            0.0
        };
        let rn = r + shift;
        let cn = cost(rn)?;
        best = if cn < c0 { (rn, cn) } else { (r, c0) };
        step *= 0.25;
    }
    Ok(best.0)
}

/// The minimum over x of a `cost` quadratic in x near 0 (a motion stretch): parabolas
/// through x and x +- `h`, twice. Returns (x, cost).
fn minimise_quadratic(cost: &mut impl FnMut(f64) -> Result<f64>, h: f64) -> Result<(f64, f64)> {
    let mut best = (0.0, cost(0.0)?);
    for _ in 0..2 {
        let (x, c0) = best;
        let (cm, cp) = (cost(x - h)?, cost(x + h)?);
        let curvature = cm + cp - 2.0 * c0;
        if curvature <= 0.0 {
            break;
        }
        let xn = x + (0.5 * h * (cm - cp) / curvature).clamp(-20.0 * h, 20.0 * h);
        let cn = cost(xn)?;
        if cn < c0 {
            best = (xn, cn);
        }
    }
    Ok(best)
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
    fn one_scale_per_run_absorbs_a_size_error_but_not_a_shear() {
        let model = marker_model(1.0);
        let mut fit = ScaledFit::default();
        for k in 0..3 {
            let a = 0.3 * k as f64;
            let (s, c) = a.sin_cos();
            let p: Vec<(f64, f64)> = model
                .iter()
                .map(|m| {
                    (
                        1.1 * (c * m.0 - s * m.1) + k as f64,
                        1.1 * (s * m.0 + c * m.1),
                    )
                })
                .collect();
            fit.add(&model, &p);
        }
        assert!(fit.residual_ss() < 1e-20, "{}", fit.residual_ss());
        // A shear s of the unit square leaves s^2 / 2 after the best rotation.
        let mut sheared = ScaledFit::default();
        let p: Vec<(f64, f64)> = model.iter().map(|m| (m.0 + 0.1 * m.1, m.1)).collect();
        sheared.add(&model, &p);
        let ss = sheared.residual_ss();
        assert!((ss - 0.005).abs() < 1e-12, "{ss}");
        // Sizes that differ between frames of a run are not absorbed.
        let mut two = ScaledFit::default();
        for f in [1.0, 1.02] {
            let p: Vec<(f64, f64)> = model.iter().map(|m| (f * m.0, f * m.1)).collect();
            two.add(&model, &p);
        }
        // Each frame 0.01 off in scale: 2 frames x 0.01^2 x sum |m|^2 (= 2).
        assert!(
            (two.residual_ss() - 4e-4).abs() < 1e-12,
            "{}",
            two.residual_ss()
        );
    }
}
