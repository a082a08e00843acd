//! The measurement stand as one value: the calibrated camera, its floor frame, the robot's
//! marker and the field the robot drives on, loaded from camera.yaml, ground.yaml and
//! robot.toml and checked against each other once. Tracking, the accuracy check, the
//! read-out estimate, the uncertainty map, `process` and the console all take a [`Stand`].

use crate::model::camera::Camera;
use crate::model::floor_frame::FloorFrame;
use crate::model::targets::robot::RobotSpec;
use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

/// The measurement field on the floor, from the floor frame's origin along +x and +y (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// Extent along floor x (m).
    pub width_m: f64,
    /// Extent along floor y (m).
    pub height_m: f64,
}

impl Field {
    /// The paper's field: 3 x 2.4 m.
    pub const PAPER: Field = Field {
        width_m: 3.0,
        height_m: 2.4,
    };

    /// The field as (width, height) in metres.
    pub fn size_m(self) -> (f64, f64) {
        (self.width_m, self.height_m)
    }

    /// A field of `(width, height)` metres, both finite and positive.
    pub fn new((width_m, height_m): (f64, f64)) -> Result<Field> {
        if !(width_m.is_finite() && height_m.is_finite() && width_m > 0.0 && height_m > 0.0) {
            bail!("the field must have a finite positive size, got {width_m} x {height_m} m");
        }
        Ok(Field { width_m, height_m })
    }

    /// Whether floor point (x, y) (m) lies on the field, `margin_m` inside its edges
    /// (a negative margin: outside by at most that much).
    pub fn contains(self, x_m: f64, y_m: f64, margin_m: f64) -> bool {
        x_m >= margin_m
            && y_m >= margin_m
            && x_m <= self.width_m - margin_m
            && y_m <= self.height_m - margin_m
    }
}

impl Default for Field {
    fn default() -> Self {
        Field::PAPER
    }
}

/// Where a stand's files are: named in every error about them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StandFiles {
    /// camera.yaml.
    pub camera: PathBuf,
    /// ground.yaml.
    pub ground: PathBuf,
    /// robot.toml.
    pub robot: PathBuf,
}

impl StandFiles {
    /// The three files with the flag that names each (`--camera`, `--ground`, `--robot`),
    /// as a command's inputs.
    pub fn as_inputs(&self) -> [(&'static str, &Path); 3] {
        [
            ("--camera", self.camera.as_path()),
            ("--ground", self.ground.as_path()),
            ("--robot", self.robot.as_path()),
        ]
    }
}

/// The camera, its floor frame, the robot and the field.
#[derive(Debug, Clone)]
pub struct Stand {
    /// The calibrated camera.
    pub camera: Camera,
    /// The floor frame as the camera sees it.
    pub floor: FloorFrame,
    /// The robot's marker and body geometry.
    pub robot: RobotSpec,
    /// The field the robot drives on.
    pub field: Field,
    /// The files it was loaded from (empty paths for a stand built in memory).
    pub files: StandFiles,
}

impl Stand {
    /// A stand built in memory (the simulator's truth, tests).
    pub fn new(camera: Camera, floor: FloorFrame, robot: RobotSpec, field: Field) -> Stand {
        Stand {
            camera,
            floor,
            robot,
            field,
            files: StandFiles::default(),
        }
    }

    /// Loads and checks the three files; each error names its file and field.
    pub fn load(files: &StandFiles, field: Field) -> Result<Stand> {
        let stand = Stand {
            camera: Camera::load(&files.camera)?,
            floor: FloorFrame::load(&files.ground)?,
            robot: RobotSpec::load(&files.robot)?,
            field,
            files: files.clone(),
        };
        stand
            .floor
            .check_camera(&stand.camera, &files.ground, &files.camera)?;
        let camera_height_m = stand.floor.camera_centre_m().z;
        if stand.robot.marker_height_m >= camera_height_m {
            bail!(
                "{}: field `marker_height_m`: the marker at {} m is not below the camera, {camera_height_m:.3} m above the floor by {}",
                files.robot.display(),
                stand.robot.marker_height_m,
                files.ground.display()
            );
        }
        Ok(stand)
    }
}

/// Why an image of `dims` (width, height) px cannot be used with `camera`, naming it
/// `"{name}: {noun} is WxH, the camera was calibrated at WxH"`; `None` when the sizes
/// agree.
pub fn size_mismatch(camera: &Camera, name: &str, noun: &str, dims: (u32, u32)) -> Option<String> {
    (dims != (camera.width, camera.height)).then(|| {
        format!(
            "{name}: {noun} is {}x{}, the camera was calibrated at {}x{}",
            dims.0, dims.1, camera.width, camera.height
        )
    })
}

/// [`size_mismatch`] as an error.
pub fn check_size(camera: &Camera, name: &str, noun: &str, dims: (u32, u32)) -> Result<()> {
    match size_mismatch(camera, name, noun, dims) {
        Some(e) => bail!("{e}"),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_contains_and_rejects_bad_sizes() {
        let f = Field::PAPER;
        assert!(f.contains(1.5, 1.2, 0.1));
        assert!(!f.contains(2.95, 1.2, 0.1));
        assert!(f.contains(3.05, 1.2, -0.1));
        assert!(!f.contains(-0.2, 1.2, -0.1));
        assert!(Field::new((0.0, 1.0)).is_err());
        assert!(Field::new((f64::NAN, 1.0)).is_err());
        assert_eq!(Field::new((3.0, 2.4)).unwrap(), Field::PAPER);
    }
}
