//! omnitrack command line: parses the arguments and runs the command
//! ([`omnitrack::app::commands`]); errors are printed once, as one line.

use clap::Parser;
use omnitrack::app::args::Outcome;
use omnitrack::app::commands::Command;

/// Vision-based trajectory measurement stand: calibrate an overhead camera with a ChArUco
/// board, track the ArUco marker on a robot, check accuracy with an A0 marker sheet, and
/// compute the drift statistics of the paper's Table 4.
#[derive(Debug, Parser)]
#[command(name = "omnitrack", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

fn main() {
    let args = parse_args();
    omnitrack::quiet_native_logs();
    if let Err(e) = omnitrack::io::install_cleanup_on_signals() {
        eprintln!("omnitrack: warning: {e:#}");
    }
    match args.command.run() {
        Ok(Outcome::Ok) => {}
        Ok(Outcome::Fail) => std::process::exit(1),
        Err(e) => {
            // One line, whatever a library's message carries (OpenCV's end in a newline).
            let line = format!("{e:#}").trim().replace('\n', " ");
            eprintln!("omnitrack: error: {line}");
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
            use clap::CommandFactory;
            let sub = std::env::args()
                .nth(1)
                .filter(|a| Cli::command().find_subcommand(a).is_some());
            let line =
                omnitrack::app::args::one_line_usage_error(&e.render().to_string(), sub.as_deref());
            eprintln!("omnitrack: error: {line}");
            std::process::exit(2);
        }
    }
}
