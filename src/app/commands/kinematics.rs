//! `omnitrack kinematics`: drive speeds <-> trajectory angle of the omni-tracked vehicle
//! (paper eq. 2.1-2.6), and the paper's Table 2.

use crate::app::args::{in_range, Outcome};
use crate::model::kinematics;
use anyhow::{bail, Context, Result};
use clap::Args;

/// `omnitrack kinematics`: drive speeds <-> trajectory angle (paper eq. 2.1-2.6).
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack kinematics --v13 -100 --v24 50\n  omnitrack kinematics --angle 18.44 --speed 100 --json\n  omnitrack kinematics --table2\n\nSign convention: a negative track speed drives the body forward (+y), as in the paper's Table 2;\nalpha is the direction of motion in the body frame, 0 = sideways (+x), 90 = along the main axis."
)]
pub struct KinematicsArgs {
    /// Speed of tracks 1 and 3 (mm/s).
    #[arg(long, allow_hyphen_values = true, requires = "v24")]
    pub v13: Option<f64>,
    /// Speed of tracks 2 and 4 (mm/s).
    #[arg(long, allow_hyphen_values = true, requires = "v13")]
    pub v24: Option<f64>,
    /// Inverse: trajectory angle alpha (deg).
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["v13", "v24"])]
    pub angle: Option<f64>,
    /// Inverse: speed of the body (mm/s) [default: 100].
    #[arg(long, requires = "angle", conflicts_with_all = ["v13", "v24"])]
    pub speed: Option<f64>,
    /// Print JSON.
    #[arg(long, conflicts_with = "table2")]
    pub json: bool,
    /// Print the paper's Table 2 expected angles beside the exact values.
    #[arg(long, conflicts_with_all = ["v13", "v24", "angle", "speed"])]
    pub table2: bool,
}

/// The fastest track speed a command may give (mm/s): 100 m/s, beyond any tracked
/// vehicle (and far from the overflow of the equations).
pub const MAX_TRACK_SPEED_MM_S: f64 = 1e5;

/// The top-level entry point of `omnitrack kinematics`: forward or inverse kinematics, or
/// Table 2.
pub fn run(a: &KinematicsArgs) -> Result<Outcome> {
    if a.table2 {
        print!("{}", crate::report::tables::kinematics_table2_text());
        return Ok(Outcome::Ok);
    }
    let (drives, v) = match (a.v13, a.v24, a.angle) {
        (Some(v13), Some(v24), None) => {
            for (name, v) in [("--v13", v13), ("--v24", v24)] {
                if !v.is_finite() {
                    bail!("{name} must be a finite speed in mm/s, got {v}");
                }
                in_range(name, v, -MAX_TRACK_SPEED_MM_S, MAX_TRACK_SPEED_MM_S, "mm/s")?;
            }
            let d = kinematics::DriveSpeeds {
                v13_mm_s: v13,
                v24_mm_s: v24,
            };
            (None, kinematics::forward(d))
        }
        (None, None, Some(angle)) => {
            let speed = a.speed.unwrap_or(100.0);
            if !angle.is_finite() {
                bail!("--angle must be a finite angle in degrees, got {angle}");
            }
            in_range("--angle", angle, -360.0, 360.0, "deg")?;
            in_range("--speed", speed, 1e-3, 1e5, "mm/s")?;
            let d = kinematics::inverse(angle, speed);
            (Some(d), kinematics::forward(d))
        }
        _ => bail!("give --v13 and --v24 (forward), or --angle and --speed (inverse), or --table2"),
    };
    // Standing still has no direction of motion: alpha is undefined, not 0.
    let alpha = (v.speed_mm_s > 0.0).then_some(v.alpha_deg);
    if a.json {
        let mut obj = serde_json::json!({
            "v_x_mm_s": v.v_x_mm_s, "v_y_mm_s": v.v_y_mm_s, "speed_mm_s": v.speed_mm_s, "alpha_deg": alpha,
        });
        if let Some(d) = drives {
            obj["v13_mm_s"] = d.v13_mm_s.into();
            obj["v24_mm_s"] = d.v24_mm_s.into();
        }
        println!("{}", serde_json::to_string_pretty(&obj).context("json")?);
    } else {
        if let Some(d) = drives {
            println!(
                "drive speeds: v13 = {:.3} mm/s, v24 = {:.3} mm/s",
                d.v13_mm_s, d.v24_mm_s
            );
        }
        let alpha = match alpha {
            Some(a) => format!("{a:.3} deg"),
            None => "undefined (the robot does not move)".to_string(),
        };
        println!(
            "v_x = {:.3} mm/s, v_y = {:.3} mm/s, speed = {:.3} mm/s, alpha = {alpha}",
            v.v_x_mm_s + 0.0,
            v.v_y_mm_s + 0.0,
            v.speed_mm_s
        );
    }
    Ok(Outcome::Ok)
}
