//! omnitrack command line: parses arguments and calls the library (see `omnitrack::cli`).

use clap::{Parser, Subcommand};
use omnitrack::cli;

/// Vision-based trajectory measurement stand: calibrate an overhead camera with a ChArUco
/// board, track the ArUco marker on a robot, check accuracy with an A0 marker sheet, and
/// compute the drift statistics of the paper's Table 4.
#[derive(Debug, Parser)]
#[command(name = "omnitrack", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Write a printable ChArUco board (SVG in mm, PNG with DPI, PDF).
    Board(cli::BoardArgs),
    /// Calibrate the camera from ChArUco images, folders and videos.
    Calibrate(cli::CalibrateArgs),
    /// Write undistorted copies of images and videos.
    Undistort(cli::UndistortArgs),
    /// Drive speeds <-> trajectory angle of the omni-tracked vehicle (eq. 2.1-2.6).
    Kinematics(cli::KinematicsArgs),
}

fn main() {
    let args = Cli::parse();
    omnitrack::quiet_native_logs();
    let result = match &args.command {
        Command::Board(a) => cli::run_board(a),
        Command::Calibrate(a) => cli::run_calibrate(a),
        Command::Undistort(a) => cli::run_undistort(a),
        Command::Kinematics(a) => cli::run_kinematics(a),
    };
    match result {
        Ok(cli::Outcome::Ok) => {}
        Ok(cli::Outcome::Fail) => std::process::exit(1),
        Err(e) => {
            eprintln!("omnitrack: error: {e:#}");
            std::process::exit(2);
        }
    }
}
