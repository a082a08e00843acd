//! The physical targets of the stand, as definitions with validation: the ChArUco
//! calibration board, the A0 accuracy sheet, the robot's marker, and the ArUco dictionaries
//! their markers come from. Printing them is `report::print`'s job; finding them in images
//! is `detect`'s and `calib`'s.

pub mod board;
pub mod dictionary;
pub mod robot;
pub mod sheet;
