//! The tracked robot's marker and body geometry (robot.toml): which marker, its size and
//! height above the floor, and where point P and the body axes are relative to it.
//!
//! Body frame (docs/conventions.md): y along the main axis (the tracks), x transverse, origin at
//! point P. The marker frame has x towards the marker's right edge, y towards its top edge.
//! `yaw_offset_deg` rotates the body frame from the marker frame (counter-clockwise);
//! `p_offset_m` is P relative to the marker centre, in the body frame. So
//! phi = marker yaw + yaw_offset and P = marker centre + R(phi) p_offset.

use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The robot definition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// OpenCV dictionary of the marker.
    pub dictionary: String,
    /// Marker id.
    pub marker_id: i32,
    /// Edge of the marker's black square (m).
    pub marker_size_m: f64,
    /// Height of the marker plane above the floor (m).
    pub marker_height_m: f64,
    /// Point P relative to the marker centre, body frame (m).
    #[serde(default)]
    pub p_offset_m: [f64; 2],
    /// Rotation of the body frame from the marker frame (deg).
    #[serde(default)]
    pub yaw_offset_deg: f64,
    /// Jumps faster than this are flagged, not trusted (m/s).
    #[serde(default = "default_max_speed")]
    pub max_speed_m_s: f64,
}

/// The default fastest plausible speed of P (m/s), for robot.toml and trajectories
/// without a robot file.
pub const DEFAULT_MAX_SPEED_M_S: f64 = 1.5;

fn default_max_speed() -> f64 {
    DEFAULT_MAX_SPEED_M_S
}

impl RobotSpec {
    /// Reads and validates robot.toml; errors name the file and field.
    pub fn load(path: &Path) -> Result<RobotSpec> {
        let spec: RobotSpec = crate::io::load_toml(path)?;
        spec.validate()
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
        Ok(spec)
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        const MAX_ROBOT_M: f64 = 10.0;
        let d = crate::model::targets::dictionary::dictionary_by_name(&self.dictionary)
            .map_err(|e| anyhow!("field `dictionary`: {e}"))?;
        let n = crate::model::targets::dictionary::dictionary_len(&d) as i32;
        if self.marker_id < 0 || self.marker_id >= n {
            bail!(
                "field `marker_id`: {} has ids 0..{}, found {}",
                self.dictionary,
                n - 1,
                self.marker_id
            );
        }
        let size = self.marker_size_m;
        if !(size.is_finite() && size > 0.0 && size <= MAX_ROBOT_M) {
            bail!("field `marker_size_m`: {size} must be a positive length in metres, at most {MAX_ROBOT_M}");
        }
        let height = self.marker_height_m;
        if !(height.is_finite() && (0.0..=MAX_ROBOT_M).contains(&height)) {
            bail!(
                "field `marker_height_m`: {height} must be a height in metres, 0 to {MAX_ROBOT_M}"
            );
        }
        if !self.p_offset_m.iter().all(|v| v.is_finite()) || !self.yaw_offset_deg.is_finite() {
            bail!("fields `p_offset_m`, `yaw_offset_deg`: must be finite numbers");
        }
        let offset = self.p_offset_m[0].hypot(self.p_offset_m[1]);
        if offset > MAX_ROBOT_M {
            bail!("field `p_offset_m`: P {offset} m from the marker's centre; a robot's point is at most {MAX_ROBOT_M} m from its marker");
        }
        if !(self.max_speed_m_s.is_finite() && self.max_speed_m_s > 0.0) {
            bail!("field `max_speed_m_s`: must be a positive speed");
        }
        Ok(())
    }

    /// Point P and heading phi (deg) from the marker's centre and yaw in the floor frame.
    pub fn body_pose(
        &self,
        marker_x_m: f64,
        marker_y_m: f64,
        marker_yaw_deg: f64,
    ) -> (f64, f64, f64) {
        let phi = marker_yaw_deg + self.yaw_offset_deg;
        let (s, c) = phi.to_radians().sin_cos();
        let [ox, oy] = self.p_offset_m;
        (
            marker_x_m + c * ox - s * oy,
            marker_y_m + s * ox + c * oy,
            phi,
        )
    }

    /// Inverse of [`RobotSpec::body_pose`]: the marker's centre and yaw for a body pose.
    pub fn marker_pose(&self, x_p: f64, y_p: f64, phi_deg: f64) -> (f64, f64, f64) {
        let (s, c) = phi_deg.to_radians().sin_cos();
        let [ox, oy] = self.p_offset_m;
        (
            x_p - (c * ox - s * oy),
            y_p - (s * ox + c * oy),
            phi_deg - self.yaw_offset_deg,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Marker 7 of DICT_4X4_50, 0.15 m at 0.35 m, P at (0.1, -0.2) m turned 90 deg.
    fn robot() -> RobotSpec {
        RobotSpec {
            dictionary: "DICT_4X4_50".into(),
            marker_id: 7,
            marker_size_m: 0.15,
            marker_height_m: 0.35,
            p_offset_m: [0.1, -0.2],
            yaw_offset_deg: 90.0,
            max_speed_m_s: 1.5,
        }
    }

    #[test]
    fn body_and_marker_pose_invert() {
        let r = robot();
        let (x, y, phi) = r.body_pose(1.0, 2.0, 0.0);
        // phi = 90: body x points along floor y; offset (0.1, -0.2) in body -> (0.2, 0.1).
        assert!((phi - 90.0).abs() < 1e-12);
        assert!(
            (x - 1.2).abs() < 1e-12 && (y - 2.1).abs() < 1e-12,
            "{x} {y}"
        );
        let (mx, my, myaw) = r.marker_pose(x, y, phi);
        assert!((mx - 1.0).abs() < 1e-12 && (my - 2.0).abs() < 1e-12 && myaw.abs() < 1e-12);
        let mut bad = r.clone();
        bad.marker_id = 50;
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("field `marker_id`"));
    }

    #[test]
    fn a_robot_no_stand_can_carry_is_refused_by_field() {
        let ok = robot();
        assert!(ok.validate().is_ok());
        let cases = [
            (
                RobotSpec {
                    p_offset_m: [1e9, 0.0],
                    ..ok.clone()
                },
                "field `p_offset_m`",
            ),
            (
                RobotSpec {
                    marker_height_m: 50.0,
                    ..ok.clone()
                },
                "field `marker_height_m`",
            ),
            (
                RobotSpec {
                    marker_size_m: 20.0,
                    ..ok.clone()
                },
                "field `marker_size_m`",
            ),
        ];
        for (r, want) in cases {
            let e = r.validate().unwrap_err().to_string();
            assert!(e.contains(want) && e.contains(" 10"), "{want}: {e}");
        }
    }
}
