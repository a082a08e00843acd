//! One module per command: its arguments (clap), the checks of its inputs and outputs, and
//! its top-level `run` function, which reads the inputs, calls the library, writes the
//! outputs and prints a short summary. Errors bubble up to `main`, which prints them as
//! one line. Exit codes: 0 ok, 1 the command ran but its verdict is "no" (`check` out of
//! tolerance), 2 error.

pub mod bench;
pub mod board;
pub mod calibrate;
pub mod check;
pub mod demo;
pub mod ground;
pub mod kinematics;
pub mod process;
pub mod readout;
pub mod serve;
pub mod sheet;
pub mod simulate;
pub mod stats;
pub mod track;
pub mod uncertainty;
pub mod undistort;

use crate::app::args::Outcome;
use anyhow::Result;
use clap::Subcommand;

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Write a printable ChArUco board (SVG in mm, PNG with DPI, PDF).
    Board(board::BoardArgs),
    /// Calibrate the camera from ChArUco images, folders and videos.
    Calibrate(calibrate::CalibrateArgs),
    /// Write undistorted copies of images and videos.
    Undistort(undistort::UndistortArgs),
    /// Find the floor frame from the A0 sheet (or a board) lying on the floor.
    Ground(ground::GroundArgs),
    /// Track the robot's marker: x_p, y_p, phi of point P in every frame.
    Track(track::TrackArgs),
    /// Drive speeds <-> trajectory angle of the omni-tracked vehicle (eq. 2.1-2.6).
    Kinematics(kinematics::KinematicsArgs),
    /// Write the printable A0 accuracy sheet.
    Sheet(sheet::SheetArgs),
    /// Check the stand's accuracy with images of the A0 sheet across the field.
    Check(check::CheckArgs),
    /// Map the standard uncertainty of a measured position and heading over the field.
    Uncertainty(uncertainty::UncertaintyArgs),
    /// Estimate the rolling shutter's read-out time from run videos of a moving robot.
    Readout(readout::ReadoutArgs),
    /// Table 4 (drift statistics) and Table 2 from a runs manifest.
    #[command(long_about = crate::stats::DEFINITIONS_HELP)]
    Stats(stats::StatsArgs),
    /// Track every run of a manifest, then write tables and plots.
    Process(process::ProcessArgs),
    /// Write a simulated stand dataset with exact ground truth.
    Simulate(simulate::SimulateArgs),
    /// Run the whole pipeline on a simulated stand and compare with the truth.
    Demo(demo::DemoArgs),
    /// Benchmarks against baselines measured in the same run.
    Bench(bench::BenchArgs),
    /// The stand's console in the browser: record, watch and judge every run.
    Serve(serve::ServeArgs),
}

impl Command {
    /// Runs the command. Each command writes through its own [`crate::io::OutputSet`]:
    /// a staged one, committed once the command has succeeded, so its outputs appear
    /// together or not at all; the simulator, the demo and the benchmarks read back what
    /// they wrote, and the console runs for hours, so theirs is an at-once set and their
    /// files land one by one.
    pub fn run(&self) -> Result<Outcome> {
        match self {
            Command::Board(a) => board::run(a),
            Command::Calibrate(a) => calibrate::run(a),
            Command::Undistort(a) => undistort::run(a),
            Command::Kinematics(a) => kinematics::run(a),
            Command::Ground(a) => ground::run(a),
            Command::Track(a) => track::run(a),
            Command::Sheet(a) => sheet::run(a),
            Command::Check(a) => check::run(a),
            Command::Uncertainty(a) => uncertainty::run(a),
            Command::Readout(a) => readout::run(a),
            Command::Stats(a) => stats::run(a),
            Command::Process(a) => process::run(a),
            Command::Simulate(a) => simulate::run(a),
            Command::Demo(a) => demo::run(a),
            Command::Bench(a) => bench::run(a),
            Command::Serve(a) => serve::run(a),
        }
    }
}
