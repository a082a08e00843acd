//! The stand's robot as the tests track it.

use omnitrack::model::targets::robot::RobotSpec;
use std::path::Path;

/// The robot of data/robot.toml.
pub fn robot() -> RobotSpec {
    RobotSpec::load(Path::new("data/robot.toml")).unwrap()
}
