//! omnitrack command line: parses arguments and calls the library (see `omnitrack::app::cli`).

use clap::{Parser, Subcommand};
use omnitrack::app::cli;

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
    /// Find the floor frame from the A0 sheet (or a board) lying on the floor.
    Ground(cli::GroundArgs),
    /// Track the robot's marker: x_p, y_p, phi of point P in every frame.
    Track(cli::TrackArgs),
    /// Drive speeds <-> trajectory angle of the omni-tracked vehicle (eq. 2.1-2.6).
    Kinematics(cli::KinematicsArgs),
    /// Write the printable A0 accuracy sheet.
    Sheet(cli::SheetArgs),
    /// Check the stand's accuracy with images of the A0 sheet across the field.
    Check(cli::CheckArgs),
    /// Map the standard uncertainty of a measured position and heading over the field.
    Uncertainty(omnitrack::app::uncertainty::UncertaintyArgs),
    /// Estimate the rolling shutter's read-out time from run videos of a moving robot.
    Readout(omnitrack::app::readout::ReadoutArgs),
    /// Table 4 (drift statistics) and Table 2 from a runs manifest.
    #[command(long_about = omnitrack::stats::DEFINITIONS_HELP)]
    Stats(cli::StatsArgs),
    /// Track every run of a manifest, then write tables and plots.
    Process(cli::ProcessArgs),
    /// Write a simulated stand dataset with exact ground truth.
    Simulate(cli::SimulateArgs),
    /// Run the whole pipeline on a simulated stand and compare with the truth.
    Demo(cli::DemoArgs),
    /// Benchmarks against baselines measured in the same run.
    Bench(cli::BenchArgs),
}

fn main() {
    let args = parse_args();
    omnitrack::quiet_native_logs();
    if let Err(e) = omnitrack::io::install_cleanup_on_signals() {
        eprintln!("omnitrack: warning: {e:#}");
    }
    // A command's outputs appear together once it has succeeded; the simulator, the demo
    // and the benchmarks read back what they wrote, so their files land one by one.
    let result = match &args.command {
        Command::Simulate(a) => cli::run_simulate(a),
        Command::Demo(a) => cli::run_demo(a),
        Command::Bench(a) => cli::run_bench(a),
        c => omnitrack::io::as_one_set(|| run_with_outputs_as_a_set(c)),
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

/// The parsed command line; a bad one is one line on stderr and exit status 2 (help and
/// version are printed as clap gives them).
fn parse_args() -> Cli {
    use clap::error::ErrorKind;
    match Cli::try_parse() {
        Ok(a) => a,
        Err(e)
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) =>
        {
            e.exit()
        }
        Err(e) => {
            let text = e.render().to_string();
            let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
            let first = first.trim_start_matches("error: ");
            eprintln!("omnitrack: error: {first} (see omnitrack --help)");
            std::process::exit(2);
        }
    }
}

/// The commands whose outputs are written as one set.
fn run_with_outputs_as_a_set(c: &Command) -> anyhow::Result<cli::Outcome> {
    match c {
        Command::Board(a) => cli::run_board(a),
        Command::Calibrate(a) => cli::run_calibrate(a),
        Command::Undistort(a) => cli::run_undistort(a),
        Command::Kinematics(a) => cli::run_kinematics(a),
        Command::Ground(a) => cli::run_ground(a),
        Command::Track(a) => cli::run_track(a),
        Command::Sheet(a) => cli::run_sheet(a),
        Command::Check(a) => cli::run_check(a),
        Command::Uncertainty(a) => omnitrack::app::uncertainty::run_uncertainty(a),
        Command::Readout(a) => omnitrack::app::readout::run_readout(a),
        Command::Stats(a) => cli::run_stats(a),
        Command::Process(a) => cli::run_process(a),
        Command::Simulate(a) => cli::run_simulate(a),
        Command::Demo(a) => cli::run_demo(a),
        Command::Bench(a) => cli::run_bench(a),
    }
}
