//! `omnitrack uncertainty`: the stand's uncertainty map from camera.yaml's and
//! ground.yaml's covariances ([`crate::track::field`]).

use crate::app::args::{f64_in, given, parse_field, Outcome, StandArgs, PAPER_FIELD_ARG};
use crate::io::outputs::{check_outputs, OutKind, DRAWING_FORMATS};
use crate::model::camera::Camera;
use crate::model::floor_frame::FloorFrame;
use crate::model::stand::{Field, Stand};
use crate::model::targets::robot::RobotSpec;
use crate::report::canvas::WriteOptions;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

/// `omnitrack uncertainty`: the standard uncertainty of a measured position and heading
/// over the field.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  omnitrack uncertainty --camera camera.yaml --ground ground.yaml --robot data/robot.toml --out map.svg\n  omnitrack uncertainty --camera camera.yaml --ground ground.yaml --robot data/robot.toml --out map.png --json map.json --step-m 0.05\n\nLinear propagation: at each grid point the robot's marker (P at the point, heading = yaw_offset_deg) is projected into the image, and its pixels are measured back with each intrinsic of camera.yaml's `intrinsics_covariance` and each floor-pose parameter of ground.yaml's `pose_covariance` moved by one standard deviation (central differences); the floor frame follows the intrinsics through ground.yaml's `pose_intrinsics_sensitivity` (it is solved with them). sigma_xy_mm is sqrt of the trace of P's 2x2 covariance, sigma_phi_deg the heading's standard deviation. Not included: the per-frame corner noise (run.csv's sigmas). See docs/conventions.md, section 7."
)]
pub struct UncertaintyArgs {
    /// Camera file (with `intrinsics_covariance`), floor frame (with `pose_covariance`)
    /// and robot file.
    #[command(flatten)]
    pub stand: StandArgs,
    /// The map (.svg, .png, .pdf).
    #[arg(long)]
    pub out: PathBuf,
    /// The grid as JSON: `points` (x_m, y_m, sigma_xy_mm, sigma_phi_deg),
    /// `max_sigma_xy_mm`, `max_sigma_phi_deg`.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Size of the field, WIDTHxHEIGHT in metres (floor frame, from its origin).
    #[arg(long, value_parser = parse_field, default_value = PAPER_FIELD_ARG)]
    pub field_m: (f64, f64),
    /// Grid step (m).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true, value_parser = f64_in(0.005, 10.0, "m"))]
    pub step_m: f64,
}

/// Writes the uncertainty map (and JSON) and prints the largest and the centre's figures.
pub fn run(a: &UncertaintyArgs) -> Result<Outcome> {
    let inputs = a.stand.inputs();
    let out = Some(a.out.clone());
    check_outputs(
        &inputs,
        &given(&[
            ("--out", &out, OutKind::FileAs(DRAWING_FORMATS)),
            ("--json", &a.json, OutKind::File),
        ]),
    )?;
    crate::track::field::check_grid(a.field_m, a.step_m).with_context(|| {
        format!(
            "--step-m {} over --field-m {}x{}",
            a.step_m, a.field_m.0, a.field_m.1
        )
    })?;
    let stand = Stand::load(&a.stand.files(), Field::new(a.field_m)?)?;
    let (cam, ground, robot) = (&stand.camera, &stand.floor, &stand.robot);
    if cam.intrinsics_cov.is_none() {
        anyhow::bail!(
            "{}: no `intrinsics_covariance` (written by omnitrack calibrate since it computes it; not for fisheye cameras): calibrate again to map the uncertainty",
            a.stand.camera.display()
        );
    }
    if ground.pose_cov.is_none() {
        anyhow::bail!(
            "{}: no `pose_covariance` (written by omnitrack ground since it computes it; not for fisheye cameras): run ground again to map the uncertainty",
            a.stand.ground.display()
        );
    }
    let u = crate::track::field::field_uncertainty(cam, ground, robot, a.field_m, a.step_m)
        .with_context(|| {
            format!(
                "{} with {}",
                a.stand.camera.display(),
                a.stand.ground.display()
            )
        })?;
    match &u.centre {
        Some(c) => println!(
            "centre ({:.2}, {:.2}) m: {:.3} mm, {:.4} deg; largest over the field: {:.3} mm, {:.4} deg ({} x {} grid, {})",
            c.x_m, c.y_m, c.sigma_xy_mm, c.sigma_phi_deg, u.max_sigma_xy_mm, u.max_sigma_phi_deg, u.grid.0, u.grid.1, u.method
        ),
        None => println!(
            "the camera does not see the marker at the field's centre; largest over the field: {:.3} mm, {:.4} deg ({} x {} grid, {})",
            u.max_sigma_xy_mm, u.max_sigma_phi_deg, u.grid.0, u.grid.1, u.method
        ),
    }
    if u.unseen_points > 0 {
        eprintln!(
            "omnitrack: warning: {} of {} grid points left out of the map: the camera does not see the whole marker there",
            u.unseen_points,
            u.grid.0 * u.grid.1
        );
    }
    let set = crate::io::OutputSet::new();
    if let Some(j) = &a.json {
        set.write(j, serde_json::to_string_pretty(&u)?.as_bytes())?;
    }
    crate::report::uncertainty_map::uncertainty_map(&u).write(
        &set,
        &a.out,
        &WriteOptions::screen(2.0),
    )?;
    set.commit()?;
    Ok(Outcome::Ok)
}

/// The marker assumed without a robot file: data/robot.toml's (0.15 m at 0.35 m).
fn nominal_robot() -> RobotSpec {
    RobotSpec {
        dictionary: "DICT_4X4_50".into(),
        marker_id: 7,
        marker_size_m: 0.15,
        marker_height_m: 0.35,
        p_offset_m: [0.0, 0.0],
        yaw_offset_deg: 0.0,
        max_speed_m_s: crate::model::targets::robot::DEFAULT_MAX_SPEED_M_S,
    }
}

/// What `calibrate --report` says of the stand: the uncertainty at the field's centre and
/// corners with this camera, for the floor frame of `ground` (its `pose_covariance`
/// required) or, without one, the nominal stand ([`crate::calib::floor_frame::nominal_floor_frame`]:
/// the camera `height_m` above the field's centre looking straight down, an A0 sheet at
/// the centre, pixel noise = the calibration's RMS); the marker of `robot` or 0.15 m at
/// 0.35 m. `None` for a camera without a covariance (fisheye).
pub fn calibration_stand_uncertainty(
    cam: &Camera,
    ground: Option<&std::path::Path>,
    robot: Option<&std::path::Path>,
    height_m: f64,
    field_m: (f64, f64),
) -> Result<Option<crate::calib::report::StandUncertainty>> {
    if cam.intrinsics_cov.is_none() {
        return Ok(None);
    }
    let (g, floor_frame) = match ground {
        Some(p) => {
            let g = FloorFrame::load(p)?;
            if g.pose_cov.is_none() {
                anyhow::bail!(
                    "{}: no `pose_covariance` (written by omnitrack ground since it computes it): run ground again",
                    p.display()
                );
            }
            (g, p.display().to_string())
        }
        None => (
            crate::calib::floor_frame::nominal_floor_frame(cam, field_m, height_m, cam.rms_px)?,
            format!(
                "nominal: camera {height_m} m above the centre of the {} x {} m field looking straight down, floor frame from an A0 sheet at the centre, pixel noise {:.3} px (the calibration's RMS)",
                field_m.0, field_m.1, cam.rms_px
            ),
        ),
    };
    let r = match robot {
        Some(p) => RobotSpec::load(p)?,
        None => nominal_robot(),
    };
    let mut prop = crate::track::field::Propagator::new(cam, &g, &r)?;
    let (w, h) = field_m;
    let points = [(0.5 * w, 0.5 * h), (0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
        .iter()
        .map(|&p| {
            let f = prop.at_point(p)?;
            Ok(crate::calib::report::PointUncertainty {
                x_m: f.x_m,
                y_m: f.y_m,
                sigma_xy_mm: f.sigma_xy_mm,
                sigma_phi_deg: f.sigma_phi_deg,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Some(crate::calib::report::StandUncertainty {
        floor_frame,
        marker: format!(
            "{} m marker {} m above the floor{}",
            r.marker_size_m,
            r.marker_height_m,
            robot.map_or(" (nominal)".to_string(), |p| format!(" ({})", p.display()))
        ),
        points,
    }))
}
