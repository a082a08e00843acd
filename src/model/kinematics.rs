//! Kinematics of the omni-tracked vehicle (paper, eq. 2.1-2.6): drive speeds of a pair of
//! omni-tracks with free rollers at beta = 135 deg (tracks 1, 3) and 45 deg (tracks 2, 4)
//! to the body-frame velocity and trajectory angle, and back.
//!
//! # Sign convention
//! The paper's Table 2 drives "forward" with v^1 = -100 mm/s and prints positive angles.
//! Taken literally, eq. 2.2 (v_y^n = v_tr^n) would give alpha = -18.43 deg for
//! (v^1, v^2) = (-100, 50). omnitrack therefore counts a track speed as positive when the
//! track belt moves towards the body's -y (a negative track speed drives the body towards
//! +y), so that
//!
//! ```text
//! v_y^n = -v_tr^n,   v_x^n = cot(beta^n) v_tr^n,
//! v_x^t = (v_x^1 + v_x^2) / 2,   v_y^t = (v_y^1 + v_y^2) / 2,
//! v^t = sqrt(v_x^t^2 + v_y^t^2),   alpha = atan2(v_y^t, v_x^t)
//! ```
//!
//! which reproduces Table 2's magnitudes and signs. alpha is measured in the body frame:
//! 0 = sideways (+x, transverse), 90 = along the main axis (+y).
//!
//! # Table 2 rounding
//! The exact angles are 0, 18.435, 45 and 71.565 deg. The paper prints 18.44 and 71.56:
//! rounded half-up these would be 18.43 / 18.44 and 71.57 / 71.56, so one of the two is off
//! in the last digit. omnitrack computes the exact values and prints them to 2 decimals
//! (18.43, 71.57) beside the paper's column.

use serde::{Deserialize, Serialize};

/// Roller angle of tracks 1 and 3 (deg).
pub const BETA_13_DEG: f64 = 135.0;
/// Roller angle of tracks 2 and 4 (deg).
pub const BETA_24_DEG: f64 = 45.0;

/// Linear speeds of the tracks (mm/s): tracks 1 and 3 run at `v13_mm_s`, tracks 2 and 4
/// at `v24_mm_s`, as in Table 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DriveSpeeds {
    /// Speed of tracks 1 and 3 (mm/s).
    pub v13_mm_s: f64,
    /// Speed of tracks 2 and 4 (mm/s).
    pub v24_mm_s: f64,
}

/// Velocity of the body in the body frame produced by a pair of omni-tracks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyVelocity {
    /// Transverse component (body x), mm/s.
    pub v_x_mm_s: f64,
    /// Main-axis component (body y), mm/s.
    pub v_y_mm_s: f64,
    /// Magnitude v^t (mm/s).
    pub speed_mm_s: f64,
    /// Trajectory angle alpha = atan2(v_y, v_x) in the body frame (deg).
    pub alpha_deg: f64,
}

/// Body-frame velocity contributed by one track of speed `v_tr_mm_s` whose rollers sit at
/// `beta_deg` (eq. 2.2, 2.3 with omnitrack's sign convention): (v_x^n, v_y^n) in mm/s.
pub fn track_velocity(v_tr_mm_s: f64, beta_deg: f64) -> (f64, f64) {
    let cot = 1.0 / beta_deg.to_radians().tan();
    (cot * v_tr_mm_s, -v_tr_mm_s)
}

/// Forward kinematics (eq. 2.1-2.6): drive speeds to body velocity and trajectory angle.
pub fn forward(d: DriveSpeeds) -> BodyVelocity {
    let (vx1, vy1) = track_velocity(d.v13_mm_s, BETA_13_DEG);
    let (vx2, vy2) = track_velocity(d.v24_mm_s, BETA_24_DEG);
    let v_x = 0.5 * (vx1 + vx2);
    let v_y = 0.5 * (vy1 + vy2);
    BodyVelocity {
        v_x_mm_s: v_x,
        v_y_mm_s: v_y,
        speed_mm_s: v_x.hypot(v_y),
        alpha_deg: v_y.atan2(v_x).to_degrees(),
    }
}

/// Inverse kinematics: the drive speeds that move the body at `speed_mm_s` along the
/// trajectory angle `alpha_deg` (body frame). Exact inverse of [`forward`].
pub fn inverse(alpha_deg: f64, speed_mm_s: f64) -> DriveSpeeds {
    let a = alpha_deg.to_radians();
    let (v_x, v_y) = (speed_mm_s * a.cos(), speed_mm_s * a.sin());
    // v_x = (c13 v13 + c24 v24) / 2, v_y = -(v13 + v24) / 2, with c = cot(beta).
    let c13 = 1.0 / BETA_13_DEG.to_radians().tan();
    let c24 = 1.0 / BETA_24_DEG.to_radians().tan();
    // Solve [c13 c24; -1 -1] [v13 v24]^T = 2 [v_x v_y]^T.
    let det = -c13 + c24;
    let v13 = (-2.0 * v_x - c24 * 2.0 * v_y) / det;
    let v24 = (c13 * 2.0 * v_y + 2.0 * v_x) / det;
    DriveSpeeds {
        v13_mm_s: v13,
        v24_mm_s: v24,
    }
}

/// Body twist of the four-track vehicle when the two sides run at different speeds:
/// tracks 1, 2 form the left pair and tracks 3, 4 the right pair, `track_spacing_mm` apart
/// (centre to centre, across the body). Returns (v_x mm/s, v_y mm/s, yaw rate deg/s,
/// counter-clockwise seen from above). With equal sides this is [`forward`] and no yaw.
pub fn four_track_twist(
    v1_mm_s: f64,
    v2_mm_s: f64,
    v3_mm_s: f64,
    v4_mm_s: f64,
    track_spacing_mm: f64,
) -> (f64, f64, f64) {
    let left = forward(DriveSpeeds {
        v13_mm_s: v1_mm_s,
        v24_mm_s: v2_mm_s,
    });
    let right = forward(DriveSpeeds {
        v13_mm_s: v3_mm_s,
        v24_mm_s: v4_mm_s,
    });
    let v_x = 0.5 * (left.v_x_mm_s + right.v_x_mm_s);
    let v_y = 0.5 * (left.v_y_mm_s + right.v_y_mm_s);
    // Left side at body x = -B/2, right side at +B/2; a rigid body turning at omega
    // (counter-clockwise) has v_y(x) = v_y + omega x, so omega = (v_y_right - v_y_left) / B.
    let omega_rad_s = (right.v_y_mm_s - left.v_y_mm_s) / track_spacing_mm;
    (v_x, v_y, omega_rad_s.to_degrees())
}

/// One row of the paper's Table 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Table2Row {
    /// Row id as printed (a-d).
    pub id: char,
    /// Drive speeds of the row.
    pub drives: DriveSpeeds,
    /// Expected trajectory angle as printed in the paper (deg).
    pub paper_expected_deg: f64,
    /// Obtained angle of the paper's simulation (deg).
    pub paper_obtained_deg: f64,
}

/// The paper's Table 2 as printed.
pub const TABLE2: [Table2Row; 4] = [
    Table2Row {
        id: 'a',
        drives: DriveSpeeds {
            v13_mm_s: -100.0,
            v24_mm_s: 100.0,
        },
        paper_expected_deg: 0.00,
        paper_obtained_deg: -0.19,
    },
    Table2Row {
        id: 'b',
        drives: DriveSpeeds {
            v13_mm_s: -100.0,
            v24_mm_s: 50.0,
        },
        paper_expected_deg: 18.44,
        paper_obtained_deg: 18.35,
    },
    Table2Row {
        id: 'c',
        drives: DriveSpeeds {
            v13_mm_s: -100.0,
            v24_mm_s: 0.0,
        },
        paper_expected_deg: 45.00,
        paper_obtained_deg: 45.01,
    },
    Table2Row {
        id: 'd',
        drives: DriveSpeeds {
            v13_mm_s: -100.0,
            v24_mm_s: -50.0,
        },
        paper_expected_deg: 71.56,
        paper_obtained_deg: 71.56,
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table2_expected_angles() {
        let exact = [0.0, 18.434_948_822_922_01, 45.0, 71.565_051_177_077_99];
        for (row, want) in TABLE2.iter().zip(exact) {
            let v = forward(row.drives);
            assert!(
                (v.alpha_deg - want).abs() < 1e-9,
                "{}: {}",
                row.id,
                v.alpha_deg
            );
            // The paper's printed value is within one unit of the last digit.
            assert!((v.alpha_deg - row.paper_expected_deg).abs() <= 0.006);
        }
        let b = forward(TABLE2[1].drives);
        assert!((b.v_x_mm_s - 75.0).abs() < 1e-9 && (b.v_y_mm_s - 25.0).abs() < 1e-9);
        assert!((b.speed_mm_s - 79.056_941_504_209_48).abs() < 1e-9);
    }

    #[test]
    fn inverse_of_table2() {
        for row in TABLE2 {
            let v = forward(row.drives);
            let d = inverse(v.alpha_deg, v.speed_mm_s);
            assert!((d.v13_mm_s - row.drives.v13_mm_s).abs() < 1e-9, "{:?}", d);
            assert!((d.v24_mm_s - row.drives.v24_mm_s).abs() < 1e-9, "{:?}", d);
        }
        let d = inverse(90.0, 100.0);
        assert!((d.v13_mm_s + 100.0).abs() < 1e-9 && (d.v24_mm_s + 100.0).abs() < 1e-9);
    }

    #[test]
    fn equal_sides_do_not_turn() {
        let (vx, vy, w) = four_track_twist(-100.0, 50.0, -100.0, 50.0, 500.0);
        assert!((vx - 75.0).abs() < 1e-9 && (vy - 25.0).abs() < 1e-9 && w.abs() < 1e-12);
        // Left side moves the body backwards, right side forwards: a counter-clockwise turn
        // on the spot at (10 + 10) / 500 rad/s.
        let (vx, vy, w) = four_track_twist(10.0, 10.0, -10.0, -10.0, 500.0);
        assert!(vx.abs() < 1e-9 && vy.abs() < 1e-9);
        assert!((w - (20.0f64 / 500.0).to_degrees()).abs() < 1e-9, "{}", w);
    }

    proptest::proptest! {
        #[test]
        fn round_trip(v13 in -500.0f64..500.0, v24 in -500.0f64..500.0) {
            let v = forward(DriveSpeeds { v13_mm_s: v13, v24_mm_s: v24 });
            let d = inverse(v.alpha_deg, v.speed_mm_s);
            proptest::prop_assert!((d.v13_mm_s - v13).abs() < 1e-7);
            proptest::prop_assert!((d.v24_mm_s - v24).abs() < 1e-7);
        }
    }
}
