//! The simulator's own inversion of the lens model: pixel -> undistorted normalized
//! coordinates by Newton's method on the forward model ([`Camera::distort_normalized`]).
//!
//! The measurement path undistorts points with OpenCV (`detect::rays`); the renderer must
//! not share that code, or a bug in it would cancel out in every test that compares a
//! measurement with the rendered truth. This inversion shares only the forward lens
//! formula (the definition of the model) and is checked against OpenCV to 1e-6 px by
//! `tests/sim.rs`.

use crate::model::camera::Camera;

/// Largest Newton steps per point; a converged point needs 2-4 from a neighbour's start.
const MAX_ITERATIONS: usize = 50;
/// Convergence: distorted-coordinate residual (normalized units, ~1e-11 px at 4K).
const TOLERANCE: f64 = 1e-14;
/// Finite-difference step for the Jacobian (normalized units).
const STEP: f64 = 1e-7;

/// Undistorts the distorted normalized point (x_d, y_d), starting Newton's method at
/// `start` (x, y). Returns `None` where it does not converge (outside the lens model's
/// invertible region).
pub fn undistort_from(cam: &Camera, xd: f64, yd: f64, start: (f64, f64)) -> Option<(f64, f64)> {
    let (mut x, mut y) = start;
    for _ in 0..MAX_ITERATIONS {
        let (fx, fy) = cam.distort_normalized(x, y);
        let (ex, ey) = (fx - xd, fy - yd);
        if ex.hypot(ey) < TOLERANCE {
            return Some((x, y));
        }
        let (ax, ay) = cam.distort_normalized(x + STEP, y);
        let (bx, by) = cam.distort_normalized(x, y + STEP);
        let (j11, j21) = ((ax - fx) / STEP, (ay - fy) / STEP);
        let (j12, j22) = ((bx - fx) / STEP, (by - fy) / STEP);
        let det = j11 * j22 - j12 * j21;
        if !det.is_finite() || det.abs() < 1e-12 {
            return None;
        }
        x -= (j22 * ex - j12 * ey) / det;
        y -= (-j21 * ex + j11 * ey) / det;
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
    }
    None
}

/// Undistorts pixel (u, v) into normalized coordinates (x = X/Z, y = Y/Z), starting from
/// the distorted point itself.
pub fn pixel_to_normalized(cam: &Camera, u: f64, v: f64) -> Option<(f64, f64)> {
    let (xd, yd) = ((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy);
    undistort_from(cam, xd, yd, (xd, yd))
}

/// Undistorts one row of pixels (u = u0, u0 + 1, ...; fixed v), each point started from
/// its left neighbour's solution. Points that do not converge are NaN.
pub fn undistort_row(cam: &Camera, u0: f64, v: f64, n: usize, out: &mut Vec<[f64; 2]>) {
    let yd = (v - cam.cy) / cam.fy;
    let mut prev: Option<(f64, f64)> = None;
    for i in 0..n {
        let xd = (u0 + i as f64 - cam.cx) / cam.fx;
        let start = prev.unwrap_or((xd, yd));
        let p = undistort_from(cam, xd, yd, start).or_else(|| {
            // A neighbour's start can fail where the model folds; retry from the point.
            undistort_from(cam, xd, yd, (xd, yd))
        });
        prev = p;
        let (x, y) = p.unwrap_or((f64::NAN, f64::NAN));
        out.push([x, y]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::camera::LensModel;

    #[test]
    fn inverts_the_forward_model() {
        let cam = crate::model::camera::test_camera_4k(
            LensModel::Standard,
            vec![-0.3, 0.09, 0.0005, -0.0003, -0.01],
        );
        for (x, y) in [(0.0, 0.0), (0.6, -0.3), (-0.55, 0.33)] {
            let (u, v) = cam.project_normalized(x, y);
            let (a, b) = pixel_to_normalized(&cam, u, v).unwrap();
            assert!(((a - x) * cam.fx).hypot((b - y) * cam.fy) < 1e-9);
        }
    }
}
