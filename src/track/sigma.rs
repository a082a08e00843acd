//! Per-frame standard errors of P and phi (run.csv's `sigma_xy_mm`, `sigma_phi_deg`).
//!
//! The noise of a marker's corners is modelled per side: each of the square's four sides
//! is displaced along its outward normal by an offset (variance sigma_o²) and tilted (its
//! two corners moved oppositely by +-a, variance sigma_a²), all independent. A side's
//! offset moves the plane-constrained fit's translation, its tilt the fitted rotation:
//!
//! ```text
//! var(t_x) = var(t_y) = sigma_o² / 2      var(yaw) = sigma_a² / s²      (s: marker edge)
//! ```
//!
//! The two variances are estimated per run from the fits' residuals split by side
//! ([`crate::track::plane::side_residuals`]): after the fit 2 of the 4 offsets and 3 of the
//! 4 tilts remain, so `sigma_o² = sum(offset²) / 2N` and `sigma_a² = sum(tilt²) / 3N` over
//! the N measured frames, each frame's residuals first divided by its metres per pixel
//! (pooled in pixels, applied per frame at its own scale). One of the 2 offsets left is
//! the sides' common offset c (all four moved out alike: the marker's edges found outside
//! or inside the printed square, as a camera's blur through its tone curve does); it
//! moves neither P nor phi, so only its spread over the run counts as noise: the sum of
//! squares is taken with each frame's c replaced by c minus the run's mean c (one degree
//! of freedom less: `sigma_o² = (sum(offset²) - 4 N mean(c)²) / (2N - 1)`). On the
//! simulated 4K UVC camera the edges lie 0.4 mm (about half a pixel) inside the printed
//! square; counted as noise, it made the side offset noise 0.44 px where the rest is 0.022 px
//! (tests/uvc_own_stand.rs), and the sigmas of P that many times too large. One frame's 5 residual degrees
//! of freedom are too few for a per-frame estimate; the per-run one follows the corner
//! noise where the image noise is uniform over the run. Measured on the simulated stand
//! (1080p, H.264): the side offsets are about half as noisy as the tilts, which is why
//! independent corners (one variance for both) overstate the error of P.
//!
//! The covariance of P follows from P = t + R(phi) o (o: `p_offset_m`); these are the
//! errors of one frame from its image only, not of the camera calibration or the floor
//! frame (`omnitrack uncertainty`).

use crate::model::targets::robot::RobotSpec;
use crate::model::trajectory::PoseSample;
use crate::track::plane::SideResiduals;
use nalgebra::Matrix3;
use serde::Serialize;

/// The corner noise of a run, per side of the marker, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CornerNoise {
    /// Standard deviation of a side's offset along its normal (px).
    pub side_offset_noise_px: f64,
    /// Standard deviation of a side's tilt, as the displacement of its corners (px).
    pub side_tilt_noise_px: f64,
    /// The run's mean common offset of the sides (px, outward positive): where the
    /// marker's edges were found against its printed square (not noise; see the module).
    pub edge_offset_px: f64,
    /// Frames the estimate pools.
    pub frames: usize,
    /// Frames whose fit the noise model does not explain ([`frame_chi2`] beyond
    /// [`INCONSISTENT_CHI2`]: motion blur wider than a cell where the marker is too small
    /// for the blur check, a partly hidden edge): left out of the pooled noise, their
    /// sigmas scaled by sqrt(chi2 / 4).
    pub inconsistent_frames: usize,
}

/// The 0.999 quantile of the chi-square distribution with 4 degrees of freedom: a frame
/// whose [`frame_chi2`] exceeds it is one the corner noise does not explain (1 frame in
/// 1000 of a run the model fits).
pub const INCONSISTENT_CHI2: f64 = 18.4668;

/// A frame's residuals in units of the run's corner noise: the residual tilts' squares
/// over sigma_a² (3 degrees of freedom) plus the offsets' squares less the frame's own
/// common offset's (which moves neither P nor phi) over sigma_o² (1 degree of freedom);
/// chi-square with 4 degrees of freedom where the noise model holds. `None` without a
/// scale or without noise.
pub fn frame_chi2(noise: &CornerNoise, f: &FrameResiduals) -> Option<f64> {
    let (so2, sa2) = (
        noise.side_offset_noise_px.powi(2),
        noise.side_tilt_noise_px.powi(2),
    );
    if !(f.m_per_px.is_finite() && f.m_per_px > 0.0 && so2 > 0.0 && sa2 > 0.0) {
        return None;
    }
    let k = f.m_per_px * f.m_per_px;
    let c_px = f.sides.common_offset / f.m_per_px;
    let offset = (f.sides.offset / k - 4.0 * c_px * c_px).max(0.0);
    Some(offset / so2 + f.sides.tilt / k / sa2)
}

/// How much a frame's sigmas are scaled: sqrt(chi2 / 4) for a frame beyond
/// [`INCONSISTENT_CHI2`], else 1 (run.csv's sigmas, and the console's live ones).
pub fn sigma_scale(noise: &CornerNoise, f: &FrameResiduals) -> f64 {
    match frame_chi2(noise, f) {
        Some(q) if q > INCONSISTENT_CHI2 => (q / 4.0).sqrt(),
        _ => 1.0,
    }
}

/// One measured frame's scale and split residuals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameResiduals {
    /// Metres on the marker plane per image pixel at the marker (marker edge / its side
    /// in pixels).
    pub m_per_px: f64,
    /// The fit's residuals split by side (m²).
    pub sides: SideResiduals,
}

/// Running sums of the corner noise over a run's frames: [`pooled_corner_noise`]
/// without keeping every frame (the console adds frames as they are measured).
#[derive(Debug, Default, Clone, Copy)]
pub struct NoiseSums {
    /// Sum of the side offsets' squares, each frame's in px².
    offset_px2: f64,
    /// Sum of the side tilts' squares (px²).
    tilt_px2: f64,
    /// Sum of the frames' common offsets (px).
    common_px: f64,
    /// Frames added.
    frames: usize,
}

impl NoiseSums {
    /// Adds one measured frame (none without a usable scale).
    pub fn add(&mut self, f: &FrameResiduals) {
        if !(f.m_per_px.is_finite() && f.m_per_px > 0.0) {
            return;
        }
        let k = f.m_per_px * f.m_per_px;
        self.offset_px2 += f.sides.offset / k;
        self.tilt_px2 += f.sides.tilt / k;
        self.common_px += f.sides.common_offset / f.m_per_px;
        self.frames += 1;
    }

    /// The corner noise of the frames added; `None` before the first.
    pub fn noise(&self) -> Option<CornerNoise> {
        if self.frames == 0 {
            return None;
        }
        let n = self.frames as f64;
        // The common offsets' mean is not noise: 4 N mean(c)² off, one degree of freedom.
        let offset = (self.offset_px2 - 4.0 * self.common_px * self.common_px / n).max(0.0);
        Some(CornerNoise {
            side_offset_noise_px: (offset / (2.0 * n - 1.0)).sqrt(),
            side_tilt_noise_px: (self.tilt_px2 / (3.0 * n)).sqrt(),
            edge_offset_px: self.common_px / n,
            frames: self.frames,
            inconsistent_frames: 0,
        })
    }
}

/// The run's corner noise pooled from its frames' residuals, without the frames it does
/// not explain: pooled over all, then again over the frames within [`INCONSISTENT_CHI2`]
/// of that, their count kept. `None` without frames.
pub fn pooled_corner_noise(frames: &[FrameResiduals]) -> Option<CornerNoise> {
    let pool = |keep: &dyn Fn(&FrameResiduals) -> bool| {
        let mut sums = NoiseSums::default();
        frames.iter().filter(|f| keep(f)).for_each(|f| sums.add(f));
        sums.noise()
    };
    let all = pool(&|_| true)?;
    let within = |n: &CornerNoise, f: &FrameResiduals| sigma_scale(n, f) == 1.0;
    let clean = pool(&|f| within(&all, f)).unwrap_or(all);
    Some(CornerNoise {
        inconsistent_frames: frames.iter().filter(|f| !within(&clean, f)).count(),
        ..clean
    })
}

/// The covariance of (x_p, y_p, phi) (m², rad²) of a frame at scale `m_per_px` with the
/// heading `phi_deg`, from the corner noise.
pub fn pose_covariance(
    noise: &CornerNoise,
    m_per_px: f64,
    robot: &RobotSpec,
    phi_deg: f64,
) -> Matrix3<f64> {
    let var_o = (noise.side_offset_noise_px * m_per_px).powi(2);
    let var_a = (noise.side_tilt_noise_px * m_per_px).powi(2);
    let marker = Matrix3::from_diagonal(&nalgebra::Vector3::new(
        0.5 * var_o,
        0.5 * var_o,
        var_a / robot.marker_size_m.powi(2),
    ));
    body_covariance(&marker, robot.p_offset_m, phi_deg)
}

/// The covariance of (x_p, y_p, phi) from that of the marker's (x, y, yaw) `marker_cov`
/// (m², rad²), for P at `p_offset_m` (body frame) from the marker centre and heading
/// `phi_deg`: P = t + R(phi) o, so dP/dyaw = R'(phi) o.
pub fn body_covariance(
    marker_cov: &Matrix3<f64>,
    p_offset_m: [f64; 2],
    phi_deg: f64,
) -> Matrix3<f64> {
    let (s, c) = phi_deg.to_radians().sin_cos();
    let [ox, oy] = p_offset_m;
    let j = Matrix3::new(
        1.0,
        0.0,
        -s * ox - c * oy,
        0.0,
        1.0,
        c * ox - s * oy,
        0.0,
        0.0,
        1.0,
    );
    j * marker_cov * j.transpose()
}

/// (sigma_xy_mm, sigma_phi_deg) of a covariance of (x, y, phi) in m², rad²: the square
/// root of the trace of the position block, and the heading's standard deviation.
pub fn sigmas(cov: &Matrix3<f64>) -> (f64, f64) {
    (
        (cov[(0, 0)] + cov[(1, 1)]).max(0.0).sqrt() * 1000.0,
        cov[(2, 2)].max(0.0).sqrt().to_degrees(),
    )
}

/// Fills `sigma_xy_mm` and `sigma_phi_deg` of a run's samples (`frames[i]` belongs to
/// `samples[i]`) from the run's pooled corner noise, which it returns; a frame the noise
/// does not explain gets its sigmas scaled by sqrt(chi2 / 4) ([`frame_chi2`]).
pub fn fill_sigmas(
    samples: &mut [PoseSample],
    frames: &[FrameResiduals],
    robot: &RobotSpec,
) -> Option<CornerNoise> {
    let noise = pooled_corner_noise(frames)?;
    for (s, f) in samples.iter_mut().zip(frames) {
        let (sxy, sphi) = sigmas(&pose_covariance(&noise, f.m_per_px, robot, s.phi_deg));
        let scale = sigma_scale(&noise, f);
        s.sigma_xy_mm = Some(scale * sxy);
        s.sigma_phi_deg = Some(scale * sphi);
    }
    Some(noise)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::plane::{marker_model, side_residuals};

    #[test]
    fn offset_moves_p_with_the_marker_and_yaw_through_the_lever_arm() {
        // sigma_o 0.2 px, sigma_a 0.1 px at 0.5 mm/px: var(t_x) = (0.1 mm)² / 2 each, var(yaw)
        // = (0.05 mm)² / (150 mm)².
        let noise = CornerNoise {
            side_offset_noise_px: 0.2,
            side_tilt_noise_px: 0.1,
            edge_offset_px: 0.0,
            frames: 10,
            inconsistent_frames: 0,
        };
        let mut robot = RobotSpec {
            dictionary: "DICT_4X4_50".into(),
            marker_id: 7,
            marker_size_m: 0.15,
            marker_height_m: 0.35,
            p_offset_m: [0.0, 0.0],
            yaw_offset_deg: 0.0,
            max_speed_m_s: 1.5,
        };
        let (sxy, sphi) = sigmas(&pose_covariance(&noise, 0.0005, &robot, 30.0));
        assert!((sxy - 0.1).abs() < 1e-12, "{sxy}");
        assert!(
            (sphi - (0.05f64 / 150.0).to_degrees()).abs() < 1e-12,
            "{sphi}"
        );
        // P 0.3 m from the marker: the yaw's error adds (0.3 m * sigma_yaw)² to the trace.
        robot.p_offset_m = [0.0, 0.3];
        let (sxy2, _) = sigmas(&pose_covariance(&noise, 0.0005, &robot, 30.0));
        let lever_mm = 300.0 * 0.05 / 150.0;
        assert!((sxy2 - (0.01f64 + lever_mm * lever_mm).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn pooling_divides_by_the_residual_degrees_of_freedom() {
        // No common offset: sum(offset²) / (2N - 1), sum(tilt²) / 3N, in pixels.
        let f = |k: f64| FrameResiduals {
            m_per_px: 0.001 * k,
            sides: SideResiduals {
                offset: 1.5 * (0.001 * k * 0.3f64).powi(2),
                tilt: 3.0 * (0.001 * k * 0.5f64).powi(2),
                common_offset: 0.0,
            },
        };
        let n = pooled_corner_noise(&[f(1.0), f(2.0)]).unwrap();
        assert!((n.side_offset_noise_px - 0.3).abs() < 1e-12, "{n:?}");
        assert!((n.side_tilt_noise_px - 0.5).abs() < 1e-12);
        assert_eq!(n.edge_offset_px, 0.0);
        assert!(pooled_corner_noise(&[]).is_none());
    }

    /// Frames at 0.5 mm a pixel with side noise 0.3 px (offsets) and 0.5 px (tilts), and
    /// `blurred` more whose two opposite sides are found `blur_px` outside the square (a
    /// smear along the motion), from a seeded generator.
    fn noisy_frames(n: usize, blurred: usize, blur_px: f64) -> Vec<FrameResiduals> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut normal = move || -> f64 { rng.sample(rand_distr::StandardNormal) };
        let m = 0.0005;
        (0..n + blurred)
            .map(|i| {
                // The 2 offsets left after the fit: the common one (a / 2 on each side) and
                // one more (b); the 3 tilts left.
                let (a, mut b) = (0.3 * normal(), 0.3 * normal());
                if i >= n {
                    b += blur_px;
                }
                let tilt: f64 = (0..3).map(|_| (0.5 * normal()).powi(2)).sum();
                FrameResiduals {
                    m_per_px: m,
                    sides: SideResiduals {
                        offset: (a * a + b * b) * m * m,
                        tilt: tilt * m * m,
                        common_offset: 0.5 * a * m,
                    },
                }
            })
            .collect()
    }

    #[test]
    fn frames_the_noise_does_not_explain_are_left_out_of_it_and_their_sigmas_scaled() {
        let robot: RobotSpec = toml::from_str(
            "dictionary = \"DICT_4X4_50\"\nmarker_id = 7\nmarker_size_m = 0.15\nmarker_height_m = 0.35\n",
        )
        .unwrap();
        let sample = PoseSample {
            frame: 0,
            time_s: 0.0,
            x_p: 1.0,
            y_p: 1.0,
            phi_deg: 10.0,
            residual_mm: 0.1,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        };
        // 300 frames the model fits: at most 1 in 1000 beyond the limit, the noise as set.
        let clean = noisy_frames(300, 0, 0.0);
        let n = pooled_corner_noise(&clean).unwrap();
        assert!(n.inconsistent_frames <= 2, "{n:?}");
        assert!((n.side_offset_noise_px / 0.3 - 1.0).abs() < 0.1, "{n:?}");
        assert!((n.side_tilt_noise_px / 0.5 - 1.0).abs() < 0.1, "{n:?}");
        // 6 frames smeared 4 px more: found, the noise still as set (pooled over all it
        // would be 0.3 px * sqrt(1 + 6 * 16 / 0.09 / 600) = 0.41 px), their sigmas scaled.
        let frames = noisy_frames(300, 6, 4.0);
        let n = pooled_corner_noise(&frames).unwrap();
        assert!((6..=8).contains(&n.inconsistent_frames), "{n:?}");
        assert!((n.side_offset_noise_px / 0.3 - 1.0).abs() < 0.1, "{n:?}");
        let mut samples = vec![sample; frames.len()];
        fill_sigmas(&mut samples, &frames, &robot).unwrap();
        let (plain, _) = sigmas(&pose_covariance(&n, 0.0005, &robot, 10.0));
        for (i, s) in samples.iter().enumerate() {
            let k = s.sigma_xy_mm.unwrap() / plain;
            if i >= 300 {
                // (4 / 0.3)² / 4 = 44: scaled about 6.7 times.
                assert!(k > 4.0, "frame {i}: {k}");
            } else {
                assert!(k < 2.0, "frame {i}: {k}");
            }
        }
    }

    #[test]
    fn a_common_edge_offset_is_not_counted_as_noise() {
        // The marker's corners as found with every side 0.2 mm inside the printed 150 mm
        // square (a smaller square, same centre and heading), at 0.5 mm a pixel.
        let model = marker_model(0.15);
        let fit = nalgebra::Isometry2::identity();
        let frame = |e_m: f64| {
            let k = (0.075 + e_m) / 0.075;
            let seen: Vec<(f64, f64)> = model.iter().map(|c| (c.0 * k, c.1 * k)).collect();
            FrameResiduals {
                m_per_px: 0.0005,
                sides: side_residuals(&model, &seen, &fit),
            }
        };
        let f = frame(-0.0002);
        assert!((f.sides.common_offset + 0.0002).abs() < 1e-15, "{f:?}");
        assert!((f.sides.offset - 4.0 * 0.0002f64.powi(2)).abs() < 1e-15);
        // The same offset on every frame: no noise, and where the edges lie (-0.4 px).
        let n = pooled_corner_noise(&[f, f, f]).unwrap();
        assert!(n.side_offset_noise_px < 1e-9, "{n:?}");
        assert!((n.edge_offset_px + 0.4).abs() < 1e-9);
        // Offsets of +-0.2 mm about a mean of 0: their spread is noise, 4 (0.4 px)² on
        // each of 2 frames over 3 degrees of freedom.
        let n = pooled_corner_noise(&[frame(0.0002), frame(-0.0002)]).unwrap();
        let want = (8.0 * 0.16f64 / 3.0).sqrt();
        assert!((n.side_offset_noise_px - want).abs() < 1e-9, "{n:?}");
    }
}
