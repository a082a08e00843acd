//! The statistics of one run (docs/conventions.md, section 5; the definitions are in the
//! [`crate::stats`] module doc): start and end segments, their medians, the resampled path
//! length L, the final orientation error, the drift rate and its least-squares slope, the
//! obtained trajectory angle, the mean speed, and the standard errors of phi_start, phi_end,
//! L and the drift rate.

use crate::model::manifest::ExpectedMotion;
use crate::model::trajectory::{unwrap_deg, wrap_deg, PoseSample};
use crate::numeric::{ls_slope, median};
use crate::stats::intervals;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// P must move this far (m) from the first / final position to leave the segment.
pub const SEGMENT_MOVE_M: f64 = 0.005;
/// Resampling step (m of motion) for the path length L.
pub const RESAMPLE_STEP_M: f64 = 0.010;

/// Statistics of one run; floor frame, metres, degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunStats {
    /// Number of measured samples in the run.
    pub samples: usize,
    /// First and last frame of the start segment.
    pub start_frames: [u64; 2],
    /// First and last frame of the end segment.
    pub end_frames: [u64; 2],
    /// Median position of P over the start segment, [x_p, y_p] (m).
    pub p_start_m: [f64; 2],
    /// Median position of P over the end segment, [x_p, y_p] (m).
    pub p_end_m: [f64; 2],
    /// Median heading over the start segment (deg, unwrapped).
    pub phi_start_deg: f64,
    /// Median heading over the end segment (deg, unwrapped).
    pub phi_end_deg: f64,
    /// Path length L of P between the segments (m), resampled every 10 mm.
    pub path_length_m: f64,
    /// Final orientation error delta_final = phi_end - phi_start (deg).
    pub delta_final_deg: f64,
    /// Drift rate delta_final / L (deg/m).
    pub drift_deg_per_m: f64,
    /// Least-squares slope of phi against distance travelled (deg/m).
    pub drift_slope_deg_per_m: f64,
    /// Obtained trajectory angle in the body frame at phi_start (deg, (-180, 180]).
    pub obtained_angle_deg: f64,
    /// Expected trajectory angle (deg).
    pub expected_angle_deg: f64,
    /// obtained - expected, wrapped into (-180, 180] (deg).
    pub angle_error_deg: f64,
    /// Time between the segments (s).
    pub duration_s: f64,
    /// Mean speed L / duration (m/s); none when time does not advance.
    pub mean_speed_m_s: Option<f64>,
    /// Expected speed (m/s), when known.
    pub expected_speed_m_s: Option<f64>,
    /// Standard error of phi_start (deg) from the heading's scatter over the start
    /// segment; None for a segment of one frame.
    #[serde(default)]
    pub phi_start_se_deg: Option<f64>,
    /// Standard error of phi_end (deg), likewise over the end segment.
    #[serde(default)]
    pub phi_end_se_deg: Option<f64>,
    /// Standard error of the path length L (m) from the scatter of P over both segments.
    #[serde(default)]
    pub path_length_se_m: Option<f64>,
    /// Standard error of this run's drift rate (deg/m) from the three above: how
    /// precisely the stand measured it (not the run-to-run spread).
    #[serde(default)]
    pub drift_se_deg_per_m: Option<f64>,
}

/// Per-coordinate medians (x, y, phi) over `rows`.
fn segment_median(rows: &[(f64, f64, f64)]) -> (f64, f64, f64) {
    let mut xs: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let mut ys: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let mut ps: Vec<f64> = rows.iter().map(|r| r.2).collect();
    (median(&mut xs), median(&mut ys), median(&mut ps))
}

/// Resampled path nodes (x, y, phi) from P_start over `between` to P_end (see the module
/// doc): each node averages the frames of 10 mm of motion.
fn resample(
    start: (f64, f64, f64),
    between: &[(f64, f64, f64)],
    end: (f64, f64, f64),
) -> Vec<(f64, f64, f64)> {
    let mut nodes = vec![start];
    let mut anchor = (start.0, start.1);
    let (mut sx, mut sy, mut sp, mut count) = (0.0, 0.0, 0.0, 0usize);
    for &(x, y, phi) in between {
        sx += x;
        sy += y;
        sp += phi;
        count += 1;
        if (x - anchor.0).hypot(y - anchor.1) >= RESAMPLE_STEP_M {
            let c = count as f64;
            nodes.push((sx / c, sy / c, sp / c));
            anchor = (x, y);
            (sx, sy, sp, count) = (0.0, 0.0, 0.0, 0);
        }
    }
    nodes.push(end);
    nodes
}

/// Standard errors of one run's figures (see [`RunStats`]).
struct RunSe {
    phi_start_deg: Option<f64>,
    phi_end_deg: Option<f64>,
    path_length_m: Option<f64>,
    drift_deg_per_m: Option<f64>,
}

/// Standard error of each coordinate's segment median (x, y, phi), by
/// [`intervals::median_se`].
fn segment_se(rows: &[(f64, f64, f64)]) -> Option<(f64, f64, f64)> {
    let col = |f: fn(&(f64, f64, f64)) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    Some((
        intervals::median_se(&col(|r| r.0))?,
        intervals::median_se(&col(|r| r.1))?,
        intervals::median_se(&col(|r| r.2))?,
    ))
}

/// The standard errors of phi_start, phi_end, L and the drift rate from the start and
/// end segments' rows and the resampled nodes (docs/conventions.md, section 5): L moves
/// with the segment medians' errors along the first and last polyline steps, and
/// `var(drift) = (se_start^2 + se_end^2) / L^2 + (drift / L)^2 se_L^2`.
fn run_se(
    start_rows: &[(f64, f64, f64)],
    end_rows: &[(f64, f64, f64)],
    nodes: &[(f64, f64, f64)],
    path_length_m: f64,
    drift_deg_per_m: f64,
) -> RunSe {
    let (ss, se) = (segment_se(start_rows), segment_se(end_rows));
    let unit = |a: (f64, f64, f64), b: (f64, f64, f64)| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let d = dx.hypot(dy);
        if d > 0.0 {
            (dx / d, dy / d)
        } else {
            (0.0, 0.0)
        }
    };
    let k = nodes.len();
    let path_length_se_m = match (ss, se) {
        (Some(s), Some(e)) if k >= 2 => {
            let (us, ue) = (unit(nodes[0], nodes[1]), unit(nodes[k - 2], nodes[k - 1]));
            Some(
                ((us.0 * s.0).powi(2)
                    + (us.1 * s.1).powi(2)
                    + (ue.0 * e.0).powi(2)
                    + (ue.1 * e.1).powi(2))
                .sqrt(),
            )
        }
        _ => None,
    };
    let drift = match (ss, se, path_length_se_m) {
        (Some(s), Some(e), Some(sl)) => Some(
            ((s.2 * s.2 + e.2 * e.2) / path_length_m.powi(2)
                + (drift_deg_per_m / path_length_m * sl).powi(2))
            .sqrt(),
        ),
        _ => None,
    };
    RunSe {
        phi_start_deg: ss.map(|s| s.2),
        phi_end_deg: se.map(|e| e.2),
        path_length_m: path_length_se_m,
        drift_deg_per_m: drift,
    }
}

/// Statistics of one run from its measured samples (in frame order) and the commanded
/// motion; see the module doc for the definitions. Errors: fewer than 2 samples,
/// non-finite values, P never moving 5 mm, start and end segments overlapping, L == 0, P
/// ending less than 5 mm from where it started (no trajectory angle).
pub fn run_stats(samples: &[PoseSample], expected: &ExpectedMotion) -> Result<RunStats> {
    let n = samples.len();
    if n < 2 {
        bail!("too few samples: {n} measured frame(s), the statistics need at least 2");
    }
    if let Some(s) = samples.iter().find(|s| {
        !(s.x_p.is_finite() && s.y_p.is_finite() && s.phi_deg.is_finite() && s.time_s.is_finite())
    }) {
        bail!("frame {}: non-finite x_p, y_p, phi_deg or time_s", s.frame);
    }
    let mut rows: Vec<(f64, f64, f64)> = Vec::with_capacity(n);
    for s in samples {
        let phi = match rows.last() {
            Some(&(_, _, prev)) => unwrap_deg(prev, s.phi_deg),
            None => s.phi_deg,
        };
        rows.push((s.x_p, s.y_p, phi));
    }
    let dist = |a: (f64, f64, f64), b: (f64, f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    let (first, last) = (rows[0], rows[n - 1]);
    let Some(k) = rows.iter().position(|&r| dist(r, first) >= SEGMENT_MOVE_M) else {
        let max_mm = rows.iter().map(|&r| dist(r, first)).fold(0.0, f64::max) * 1e3;
        bail!(
            "P never moves 5 mm from its first measured position (at most {max_mm:.2} mm over {n} frames)"
        );
    };
    let Some(m) = rows.iter().rposition(|&r| dist(r, last) >= SEGMENT_MOVE_M) else {
        let max_mm = rows.iter().map(|&r| dist(r, last)).fold(0.0, f64::max) * 1e3;
        bail!(
            "P never moves 5 mm from its final measured position (at most {max_mm:.2} mm over {n} frames)"
        );
    };
    if k > m + 1 {
        bail!(
            "the start segment (frames {}-{}) and the end segment (frames {}-{}) overlap: P moves too little",
            samples[0].frame,
            samples[k - 1].frame,
            samples[m + 1].frame,
            samples[n - 1].frame
        );
    }
    let start = segment_median(&rows[..k]);
    let end = segment_median(&rows[m + 1..]);
    let nodes = resample(start, &rows[k..=m], end);
    let mut s_m = 0.0;
    let mut phi_vs_s = vec![(0.0, nodes[0].2)];
    for w in nodes.windows(2) {
        s_m += dist(w[0], w[1]);
        phi_vs_s.push((s_m, w[1].2));
    }
    let path_length_m = s_m;
    if path_length_m <= 0.0 || !path_length_m.is_finite() {
        bail!("the path length L between the start and end segments is 0");
    }
    let delta_final_deg = end.2 - start.2;
    let drift_slope_deg_per_m = ls_slope(&phi_vs_s).unwrap_or(delta_final_deg / path_length_m);
    let (dx, dy) = (end.0 - start.0, end.1 - start.1);
    if dx.hypot(dy) < SEGMENT_MOVE_M {
        bail!(
            "P ends {:.2} mm from where it started (the end segment's median against the start segment's) after {:.3} m of path: the obtained trajectory angle, the direction from start to end, is undefined (a run drives one straight line)",
            1e3 * dx.hypot(dy),
            path_length_m
        );
    }
    let obtained_angle_deg = wrap_deg(dy.atan2(dx).to_degrees() - start.2);
    let duration_s = samples[m + 1].time_s - samples[k - 1].time_s;
    let drift_deg_per_m = delta_final_deg / path_length_m;
    let se = run_se(
        &rows[..k],
        &rows[m + 1..],
        &nodes,
        path_length_m,
        drift_deg_per_m,
    );
    Ok(RunStats {
        samples: n,
        start_frames: [samples[0].frame, samples[k - 1].frame],
        end_frames: [samples[m + 1].frame, samples[n - 1].frame],
        p_start_m: [start.0, start.1],
        p_end_m: [end.0, end.1],
        phi_start_deg: start.2,
        phi_end_deg: end.2,
        path_length_m,
        delta_final_deg,
        drift_deg_per_m,
        drift_slope_deg_per_m,
        obtained_angle_deg,
        expected_angle_deg: expected.trajectory_angle_deg,
        angle_error_deg: wrap_deg(obtained_angle_deg - expected.trajectory_angle_deg),
        duration_s,
        mean_speed_m_s: (duration_s > 0.0).then(|| path_length_m / duration_s),
        expected_speed_m_s: expected.speed_m_s,
        phi_start_se_deg: se.phi_start_deg,
        phi_end_se_deg: se.phi_end_deg,
        path_length_se_m: se.path_length_m,
        drift_se_deg_per_m: se.drift_deg_per_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    const FPS: f64 = 30.0;

    /// A straight run: `still` frames at rest, then along floor direction `dir_deg` at
    /// `speed_m_s` for `length_m`, then `still` frames at rest; phi = phi0 + rate * s.
    fn line_run(
        dir_deg: f64,
        length_m: f64,
        speed_m_s: f64,
        phi0: f64,
        rate_deg_per_m: f64,
        still: usize,
    ) -> Vec<PoseSample> {
        let step = speed_m_s / FPS;
        let moving = (length_m / step).round() as usize;
        let (c, s) = (dir_deg.to_radians().cos(), dir_deg.to_radians().sin());
        let mut out = Vec::new();
        let mut push = |d: f64| {
            let i = out.len();
            out.push(PoseSample {
                frame: i as u64,
                time_s: i as f64 / FPS,
                x_p: 0.3 + c * d,
                y_p: 0.2 + s * d,
                phi_deg: phi0 + rate_deg_per_m * d,
                residual_mm: 0.1,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            });
        };
        for _ in 0..still {
            push(0.0);
        }
        for j in 1..=moving {
            push(j as f64 * step);
        }
        for _ in 0..still {
            push(length_m);
        }
        out
    }

    const EXP: ExpectedMotion = ExpectedMotion {
        trajectory_angle_deg: 0.0,
        speed_m_s: Some(0.1),
    };

    #[test]
    fn straight_line_known_drift() {
        let run = line_run(0.0, 2.0, 0.1, 0.0, 2.0, 30);
        let r = run_stats(&run, &EXP).unwrap();
        assert!((r.path_length_m - 2.0).abs() < 1e-9, "{}", r.path_length_m);
        assert!((r.delta_final_deg - 4.0).abs() < 1e-9);
        assert!(
            (r.drift_deg_per_m - 2.0).abs() < 1e-3,
            "{}",
            r.drift_deg_per_m
        );
        assert!(
            (r.drift_slope_deg_per_m - 2.0).abs() < 1e-3,
            "{}",
            r.drift_slope_deg_per_m
        );
        assert_eq!(r.start_frames, [0, 30]);
        // Moving frames j = 1..600 are rows 30..629 at j * 3.333 mm; the last one at
        // >= 5 mm from the end is j = 598 (row 627), so the end segment starts at row 628.
        assert_eq!(r.end_frames, [628, 659]);
        // Heading starts at 0 and ends at 4 deg, so P_end - P_start = (2, 0) is at
        // -phi_start = 0 deg in the body frame.
        assert!(r.obtained_angle_deg.abs() < 1e-9);
        // Time between the segments: rows 30 .. 628 = 598 frames.
        let v = r.mean_speed_m_s.unwrap();
        assert!((v - 2.0 / (598.0 / 30.0)).abs() < 1e-9, "{v}");
        assert!((v - 0.1).abs() < 0.001);
        assert_eq!(r.expected_speed_m_s, Some(0.1));
        // Without resting frames the segments are the first / last frames within 5 mm.
        let run = line_run(0.0, 2.0, 0.1, 10.0, 2.0, 0);
        let r = run_stats(&run, &EXP).unwrap();
        assert!(
            (r.drift_deg_per_m - 2.0).abs() < 1e-3,
            "{}",
            r.drift_deg_per_m
        );
        // Rows 0 and 1 (3.33 and 6.67 mm) form the start segment: median 5 mm.
        assert!(
            (r.phi_start_deg - 10.01).abs() < 1e-9,
            "{}",
            r.phi_start_deg
        );
    }

    #[test]
    fn jitter_does_not_inflate_path_length() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 0.0005).unwrap();
        let clean = line_run(30.0, 2.0, 0.1, 5.0, 0.0, 30);
        let noisy: Vec<PoseSample> = clean
            .iter()
            .map(|s| PoseSample {
                x_p: s.x_p + noise.sample(&mut rng),
                y_p: s.y_p + noise.sample(&mut rng),
                ..*s
            })
            .collect();
        let l0 = run_stats(&clean, &EXP).unwrap().path_length_m;
        let l1 = run_stats(&noisy, &EXP).unwrap().path_length_m;
        assert!((l0 - 2.0).abs() < 1e-9);
        assert!(((l1 - l0) / l0).abs() < 0.002, "L {l1} vs {l0}");
        // The raw polyline of the same noisy frames would be inflated by about 2 %.
        let raw: f64 = noisy
            .windows(2)
            .map(|w| (w[1].x_p - w[0].x_p).hypot(w[1].y_p - w[0].y_p))
            .sum();
        assert!(raw / l0 - 1.0 > 0.01, "raw {raw}");
    }

    #[test]
    fn quarter_circle_length_and_angle() {
        // Radius 1 m, centre (0, 0), from (1, 0) to (0, 1), heading constant 30 deg.
        let n = 700;
        let run: Vec<PoseSample> = (0..=n)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_2 * i as f64 / n as f64;
                PoseSample {
                    frame: i as u64,
                    time_s: i as f64 / FPS,
                    x_p: a.cos(),
                    y_p: a.sin(),
                    phi_deg: 30.0,
                    residual_mm: 0.0,
                    sigma_xy_mm: None,
                    sigma_phi_deg: None,
                }
            })
            .collect();
        let r = run_stats(&run, &EXP).unwrap();
        // Start segment rows 0-2 (row 3 is 6.7 mm away): medians give row 1's point, and
        // symmetrically at the end, so L is the arc over 698 of the 700 steps (the 10 mm
        // chords of the averaged nodes lose only ~1e-5 of it).
        let want = std::f64::consts::FRAC_PI_2 * 698.0 / 700.0;
        assert!(
            (r.path_length_m - want).abs() < 1e-4,
            "{} vs {want}",
            r.path_length_m
        );
        // P_end - P_start points at 135 deg in the floor frame: 105 deg in the body frame.
        assert!(
            (r.obtained_angle_deg - 105.0).abs() < 0.05,
            "{}",
            r.obtained_angle_deg
        );
        assert!(r.drift_deg_per_m.abs() < 1e-9);
    }

    #[test]
    fn obtained_angle_in_body_frame_and_wrapped() {
        // Floor direction 60 deg, heading 30 deg -> 30 deg in the body frame.
        let r = run_stats(&line_run(60.0, 1.0, 0.2, 30.0, 0.0, 5), &EXP).unwrap();
        assert!(
            (r.obtained_angle_deg - 30.0).abs() < 1e-9,
            "{}",
            r.obtained_angle_deg
        );
        // Floor direction -170 deg, heading 100 deg -> -270 = 90 deg (along the main axis).
        let e = ExpectedMotion {
            trajectory_angle_deg: 89.5,
            speed_m_s: None,
        };
        let r = run_stats(&line_run(-170.0, 1.0, 0.2, 100.0, 0.0, 5), &e).unwrap();
        assert!(
            (r.obtained_angle_deg - 90.0).abs() < 1e-9,
            "{}",
            r.obtained_angle_deg
        );
        assert!((r.angle_error_deg - 0.5).abs() < 1e-9);
        assert_eq!(r.expected_speed_m_s, None);
    }

    #[test]
    fn wrapped_headings_give_the_same_drift() {
        // Heading 178 deg rising 3 deg/m over 2 m crosses +180; written wrapped.
        let run = line_run(90.0, 2.0, 0.1, 178.0, 3.0, 10);
        let wrapped: Vec<PoseSample> = run
            .iter()
            .map(|s| PoseSample {
                phi_deg: wrap_deg(s.phi_deg),
                ..*s
            })
            .collect();
        assert!(wrapped.iter().any(|s| s.phi_deg < 0.0));
        let r = run_stats(&wrapped, &EXP).unwrap();
        assert!(
            (r.delta_final_deg - 6.0).abs() < 1e-9,
            "{}",
            r.delta_final_deg
        );
        assert!((r.drift_deg_per_m - 3.0).abs() < 1e-6);
    }

    #[test]
    fn segment_medians() {
        // Five resting frames (noisy, within 5 mm), three moving, four resting at the end.
        let pts: [(f64, f64, f64); 12] = [
            (0.000, 0.000, 1.0),
            (0.001, -0.002, 3.0),
            (0.004, 0.001, 2.0),
            (-0.001, 0.003, 10.0),
            (0.002, 0.000, 2.5),
            (0.100, 0.000, 4.0),
            (0.200, 0.000, 4.0),
            (0.300, 0.000, 4.0),
            (0.402, 0.001, 5.0),
            (0.398, -0.001, 6.0),
            (0.400, 0.004, 7.5),
            (0.401, 0.000, 8.0),
        ];
        let run: Vec<PoseSample> = pts
            .iter()
            .enumerate()
            .map(|(i, &(x, y, p))| PoseSample {
                frame: 10 + i as u64,
                time_s: i as f64,
                x_p: x,
                y_p: y,
                phi_deg: p,
                residual_mm: 0.0,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            })
            .collect();
        let r = run_stats(&run, &EXP).unwrap();
        assert_eq!(r.start_frames, [10, 14]);
        assert_eq!(r.end_frames, [18, 21]);
        // Start: x median of {0, .001, .004, -.001, .002} = .001; y of {0,-.002,.001,.003,0}
        // = 0; phi of {1, 3, 2, 10, 2.5} = 2.5.
        assert!((r.p_start_m[0] - 0.001).abs() < 1e-12 && r.p_start_m[1].abs() < 1e-12);
        assert_eq!(r.phi_start_deg, 2.5);
        // End (even count): x of {.402,.398,.400,.401} = .4005; y of {.001,-.001,.004,0} =
        // .0005; phi of {5, 6, 7.5, 8} = 6.75.
        assert!((r.p_end_m[0] - 0.4005).abs() < 1e-12 && (r.p_end_m[1] - 0.0005).abs() < 1e-12);
        assert_eq!(r.phi_end_deg, 6.75);
        assert!((r.delta_final_deg - 4.25).abs() < 1e-12);
        // Nodes: P_start, 0.1, 0.2, 0.3 (each its own 10 mm), P_end.
        let l = 0.299 + (0.1005f64).hypot(0.0005);
        assert!((r.path_length_m - l).abs() < 1e-12, "{}", r.path_length_m);
        // Time between the segments: frame 14 (t = 4) to frame 18 (t = 8).
        assert_eq!(r.duration_s, 4.0);
    }

    #[test]
    fn run_errors() {
        let s = |frame: u64, x: f64| PoseSample {
            frame,
            time_s: frame as f64,
            x_p: x,
            y_p: 0.0,
            phi_deg: 0.0,
            residual_mm: 0.0,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        };
        let e = run_stats(&[s(0, 0.0)], &EXP).unwrap_err().to_string();
        assert!(e.contains("too few samples: 1"), "{e}");
        let e = run_stats(&[s(0, 0.0), s(1, 0.003), s(2, 0.0049)], &EXP)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("P never moves 5 mm") && e.contains("4.90 mm"),
            "{e}"
        );
        // 0, 4, 8 mm: the start segment is frames 0-1, the end segment frames 1-2.
        let e = run_stats(&[s(0, 0.0), s(1, 0.004), s(2, 0.008)], &EXP)
            .unwrap_err()
            .to_string();
        assert!(e.contains("overlap"), "{e}");
        // Out 8 mm and back to 4 mm: never 5 mm from the final position.
        let e = run_stats(&[s(0, 0.0), s(1, 0.008), s(2, 0.004)], &EXP)
            .unwrap_err()
            .to_string();
        assert!(e.contains("final measured position"), "{e}");
        let mut bad = line_run(0.0, 1.0, 0.1, 0.0, 0.0, 0);
        bad[3].phi_deg = f64::NAN;
        let e = run_stats(&bad, &EXP).unwrap_err().to_string();
        assert!(e.contains("frame 3: non-finite"), "{e}");
        // Out 0.3 m and back: a path, but no direction from start to end.
        let mut there_and_back: Vec<PoseSample> = (0..61)
            .map(|i| s(i, 0.3 - (0.3 - 0.01 * i as f64).abs()))
            .collect();
        there_and_back.extend((61..66).map(|i| s(i, 0.0)));
        let e = run_stats(&there_and_back, &EXP).unwrap_err().to_string();
        assert!(
            e.starts_with("P ends 0.00 mm from where it started") && e.contains("m of path"),
            "{e}"
        );
        // Two frames 10 mm apart are the smallest valid run.
        let r = run_stats(&[s(0, 0.0), s(1, 0.010)], &EXP).unwrap();
        assert!((r.path_length_m - 0.010).abs() < 1e-12);
    }

    #[test]
    fn per_run_standard_errors_from_the_segments() {
        // 10 resting frames at each end with x and phi alternating +-e and +-a (negative
        // lag-1 correlation: n_eff = 10; medians unchanged), moving 10 mm per frame
        // along x in between: L = 2 m, delta_final = 4 deg, drift 2 deg/m.
        let (e, a) = (0.001, 0.02);
        let alt = |i: usize, v: f64| if i.is_multiple_of(2) { v } else { -v };
        let mut rows: Vec<(f64, f64)> = (0..10).map(|i| (0.5 + alt(i, e), alt(i, a))).collect();
        rows.extend((1..200).map(|k| (0.5 + 0.01 * k as f64, 0.02 * k as f64)));
        rows.extend((0..10).map(|i| (2.5 + alt(i, e), 4.0 + alt(i, a))));
        let run: Vec<PoseSample> = rows
            .iter()
            .enumerate()
            .map(|(f, &(x, phi))| PoseSample {
                frame: f as u64,
                time_s: f as f64 / FPS,
                x_p: x,
                y_p: 1.0,
                phi_deg: phi,
                residual_mm: 0.0,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            })
            .collect();
        let r = run_stats(&run, &EXP).unwrap();
        assert_eq!((r.start_frames, r.end_frames), ([0, 9], [209, 218]));
        assert!((r.path_length_m - 2.0).abs() < 1e-12 && (r.drift_deg_per_m - 2.0).abs() < 1e-12);
        // Each segment: s^2 = 10 v^2 / 9, SE of the median sqrt(pi/2 s^2 / 10) = v sqrt(pi/18).
        let k = (std::f64::consts::PI / 18.0).sqrt();
        assert!((r.phi_start_se_deg.unwrap() - a * k).abs() < 1e-12);
        assert!((r.phi_end_se_deg.unwrap() - a * k).abs() < 1e-12);
        // Both segments move L along x: se_L = sqrt(2) e sqrt(pi/18).
        let se_l = 2f64.sqrt() * e * k;
        assert!((r.path_length_se_m.unwrap() - se_l).abs() < 1e-12);
        // se_drift^2 = 2 (a k)^2 / L^2 + (drift / L)^2 se_L^2.
        let want = (2.0 * (a * k).powi(2) / 4.0 + (2.0f64 / 2.0 * se_l).powi(2)).sqrt();
        assert!((r.drift_se_deg_per_m.unwrap() - want).abs() < 1e-12);
        // A one-frame segment has no scatter: no standard errors.
        // (10 mm per frame: each segment is one frame.)
        let r = run_stats(&line_run(0.0, 1.0, 0.3, 0.0, 1.0, 0), &EXP).unwrap();
        assert_eq!(r.end_frames[0], r.end_frames[1]);
        assert_eq!((r.phi_end_se_deg, r.drift_se_deg_per_m), (None, None));
    }
}
