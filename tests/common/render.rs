//! Rendering the robot on the simulated stand: what is rendered ([`Scene`]: the camera's
//! real pose and the robot as it really is, which may differ from what the tracker is
//! told) and the renderer of a scene.

use super::stand::robot;
use omnitrack::model::targets::robot::RobotSpec;
use omnitrack::sim::render::{Pose, RayMap};
use omnitrack::sim::run_video::{RobotLook, RunRenderer};
use omnitrack::sim::stand::StandConfig;
use std::sync::Arc;

/// What a run is rendered as.
pub struct Scene {
    /// Where the camera really is (a camera bumped after the ground image...).
    pub floor_to_camera: Pose,
    /// The robot as rendered (its real marker height...).
    pub robot: RobotSpec,
    /// How it looks (a tilted plate...).
    pub look: RobotLook,
}

impl Scene {
    /// The stand as the tracker is told it is: its camera pose, data/robot.toml's robot,
    /// the default look.
    pub fn of(stand: &StandConfig) -> Scene {
        Scene {
            floor_to_camera: stand.floor_to_camera(),
            robot: robot(),
            look: RobotLook::default(),
        }
    }
}

/// The renderer of `scene` on the stand's floor, seen by the stand's camera (its ray map
/// `map`) and sensor.
pub fn renderer(stand: &StandConfig, scene: &Scene, map: Arc<RayMap>) -> RunRenderer {
    RunRenderer::new(
        &stand.camera(),
        map,
        scene.floor_to_camera,
        vec![stand.floor()],
        &scene.robot,
        &scene.look,
        &stand.sensor,
        stand.samples,
    )
    .unwrap()
}
