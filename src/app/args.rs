//! What several commands' arguments share: the stand's three files, a live camera's
//! options, and the value parsers that check numbers and sizes as they are parsed, so a
//! value out of range is one line naming its flag before any file is opened.

use crate::io::outputs::{OutKind, Output};
use crate::model::stand::StandFiles;
use clap::builder::TypedValueParser;
use clap::Args;
use std::path::{Path, PathBuf};

/// `--camera`, `--ground`, `--robot`: the stand's files.
#[derive(Debug, Clone, Args)]
pub struct StandArgs {
    /// Camera file from `calibrate`.
    #[arg(long)]
    pub camera: PathBuf,
    /// Floor frame from `ground`.
    #[arg(long)]
    pub ground: PathBuf,
    /// Robot file (robot.toml): the marker's id, size and height, P's offset.
    #[arg(long)]
    pub robot: PathBuf,
}

impl StandArgs {
    /// The three files.
    pub fn files(&self) -> StandFiles {
        StandFiles {
            camera: self.camera.clone(),
            ground: self.ground.clone(),
            robot: self.robot.clone(),
        }
    }

    /// The three files with their flags, as a command's inputs.
    pub fn inputs(&self) -> Vec<(&'static str, &Path)> {
        vec![
            ("--camera", self.camera.as_path()),
            ("--ground", self.ground.as_path()),
            ("--robot", self.robot.as_path()),
        ]
    }
}

/// A live camera through libavdevice: the device and how to open it.
#[derive(Debug, Clone, Args)]
pub struct DeviceArgs {
    /// Track a live camera (e.g. /dev/video0) through libavdevice instead of a file.
    #[arg(long)]
    pub device: Option<String>,
    /// The camera's frame size (with --device): WIDTHxHEIGHT in pixels, each 1 to 16384
    /// ('' = the device's own).
    #[arg(long, default_value = "3840x2160", requires = "device", value_parser = parse_video_size)]
    pub video_size: String,
    /// The camera's frame rate (with --device): frames/s above 0 and up to 10000, as a
    /// number or a fraction such as 30000/1001 ('' = the device's own).
    #[arg(long, default_value = "30", requires = "device", allow_negative_numbers = true, value_parser = parse_framerate)]
    pub framerate: String,
    /// The camera's pixel format (with --device): mjpeg, yuyv422, h264...
    #[arg(long, default_value = "mjpeg", requires = "device")]
    pub input_format: String,
    /// libavdevice's input for --device (v4l2 on Linux).
    #[arg(long, default_value = "v4l2", requires = "device")]
    pub device_format: String,
}

impl DeviceArgs {
    /// The device to open, if one was given.
    pub fn spec(&self) -> Option<crate::io::video::DeviceSpec> {
        self.device.as_ref().map(|d| crate::io::video::DeviceSpec {
            path: d.clone(),
            format: self.device_format.clone(),
            options: vec![
                ("video_size".into(), self.video_size.clone()),
                ("framerate".into(), self.framerate.clone()),
                ("input_format".into(), self.input_format.clone()),
            ],
        })
    }
}

/// A camera's `--video-size`: `WIDTHxHEIGHT` in pixels, each 1 to 16384, or empty (the
/// device's own size); checked here so that a mistake names the flag rather than coming
/// back from the camera as "Invalid argument".
pub fn parse_video_size(s: &str) -> std::result::Result<String, String> {
    if s.is_empty() {
        return Ok(String::new());
    }
    let size = |v: &str| v.parse::<u32>().ok().filter(|n| (1..=16384).contains(n));
    match s.split_once('x') {
        Some((w, h)) if size(w).is_some() && size(h).is_some() => Ok(s.to_string()),
        _ => Err(
            "expected WIDTHxHEIGHT in pixels, each 1 to 16384 (e.g. 3840x2160), or '' for the device's own"
                .to_string(),
        ),
    }
}

/// A camera's `--framerate`: frames/s above 0 and at most 10000, as a number (30, 29.97)
/// or a fraction (30000/1001), or empty (the device's own rate).
pub fn parse_framerate(s: &str) -> std::result::Result<String, String> {
    if s.is_empty() {
        return Ok(String::new());
    }
    let num = |v: &str| v.trim().parse::<f64>().ok().filter(|x| x.is_finite());
    let rate = match s.split_once('/') {
        Some((n, d)) => num(n)
            .zip(num(d))
            .filter(|(_, d)| *d > 0.0)
            .map(|(n, d)| n / d),
        None => num(s),
    };
    match rate {
        Some(r) if r > 0.0 && r <= 10_000.0 => Ok(s.to_string()),
        _ => Err(
            "expected frames/s above 0 and at most 10000, as a number (30) or a fraction (30000/1001), or '' for the device's own"
                .to_string(),
        ),
    }
}

/// `--trim`, `--ddof`, `--max-speed`, `--strict`: how `stats` and `process` turn a
/// manifest's runs into Table 4.
#[derive(Debug, Clone, Args)]
pub struct GroupStatsArgs {
    /// Runs dropped at each end of the drift ranking (the paper: 1).
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=1000))]
    pub trim: usize,
    /// Delta degrees of freedom of the variance (1 = sample variance).
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=1000))]
    pub ddof: usize,
    /// Fastest plausible speed of P (m/s): faster steps between rows are outliers.
    #[arg(long, default_value_t = crate::model::targets::robot::DEFAULT_MAX_SPEED_M_S, allow_negative_numbers = true, value_parser = f64_in(1e-3, 100.0, "m/s"))]
    pub max_speed: f64,
    /// Refuse (write nothing) when a run's video had reading problems: it ended early,
    /// the decoder flagged damaged frames, or frames were dropped. Without it they are
    /// warnings and listed per run in the JSON report.
    #[arg(long)]
    pub strict: bool,
}

impl GroupStatsArgs {
    /// The options of [`crate::app::process::process`], keeping trajectories in
    /// `tracks_dir` (re-tracked when `force`).
    pub fn options(&self, tracks_dir: PathBuf, force: bool) -> crate::app::process::ProcessOptions {
        crate::app::process::ProcessOptions {
            trim: self.trim,
            ddof: self.ddof,
            tracks_dir,
            force,
            progress: true,
            max_speed_m_s: self.max_speed,
            strict: self.strict,
        }
    }
}

/// Every file a manifest reads, as a command's inputs: its own file, the camera, ground
/// and robot files and the runs.
pub fn manifest_inputs(m: &crate::model::manifest::Manifest) -> Vec<(&'static str, &Path)> {
    let d = &m.defaults;
    let mut v: Vec<(&'static str, &Path)> = vec![("--runs", m.source.as_path())];
    let files = [&d.camera, &d.ground, &d.robot].into_iter().chain(
        m.groups
            .iter()
            .flat_map(|g| [&g.camera, &g.ground, &g.robot]),
    );
    v.extend(
        files
            .flatten()
            .map(|p| ("a file of the manifest", p.as_path())),
    );
    for g in &m.groups {
        v.extend(
            g.runs
                .iter()
                .map(|r| ("a run of the manifest", r.as_path())),
        );
    }
    v
}

/// What a command's run amounts to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Done, and (where there is a verdict) it is "yes".
    Ok,
    /// Ran fine but the verdict is "no" (exit code 1).
    Fail,
}

/// A parser of a finite number within [min, max]: `--flag must be between min and max
/// unit, got v` otherwise (also for values that do not parse as numbers).
#[derive(Debug, Clone, Copy)]
pub struct F64In {
    min: f64,
    max: f64,
    unit: &'static str,
}

/// A finite number within [min, max], in `unit` (for the message).
pub fn f64_in(min: f64, max: f64, unit: &'static str) -> F64In {
    F64In { min, max, unit }
}

impl F64In {
    /// The message for a value outside the range.
    fn message(&self, flag: &str, got: &str) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "{flag} must be between {} and {}{unit}, got {got}",
            self.min, self.max
        )
    }
}

/// The flag's name as the user typed it (`--dpi`), for messages.
fn flag_name(arg: Option<&clap::Arg>) -> String {
    match arg {
        Some(a) => match a.get_long() {
            Some(l) => format!("--{l}"),
            None => a.get_id().to_string(),
        },
        None => "a value".to_string(),
    }
}

impl TypedValueParser for F64In {
    type Value = f64;

    fn parse_ref(
        &self,
        _cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<f64, clap::Error> {
        let text = value.to_string_lossy();
        let v: Option<f64> = text.trim().parse().ok();
        match v {
            Some(v) if v.is_finite() && v >= self.min && v <= self.max => Ok(v),
            _ => Err(clap::Error::raw(
                clap::error::ErrorKind::ValueValidation,
                self.message(&flag_name(arg), &text),
            )),
        }
    }
}

/// The paper's field as a `--field-m` default (3 x 2.4 m, [`crate::model::stand::Field::PAPER`]).
pub const PAPER_FIELD_ARG: &str = "3.0x2.4";

/// Smallest and largest side of a field (m) that `--field-m` takes.
pub const FIELD_SIDE_RANGE_M: (f64, f64) = (1e-3, 1e3);

/// A field size `WIDTHxHEIGHT` in metres, both sides within [`FIELD_SIDE_RANGE_M`]
/// (e.g. 3.0x2.4).
pub fn parse_field(s: &str) -> std::result::Result<(f64, f64), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("`{s}`: expected WIDTHxHEIGHT in metres, e.g. 3.0x2.4"))?;
    let w: f64 = w.trim().parse().map_err(|_| format!("`{s}`: bad width"))?;
    let h: f64 = h.trim().parse().map_err(|_| format!("`{s}`: bad height"))?;
    let (lo, hi) = FIELD_SIDE_RANGE_M;
    if !(w >= lo && h >= lo && w <= hi && h <= hi) {
        return Err(format!(
            "`{s}`: each side of the field must be between {lo} and {hi} m"
        ));
    }
    Ok((w, h))
}

/// An image size `WIDTHxHEIGHT` in pixels, at least 64 x 64 (e.g. 1920x1080).
pub fn parse_resolution(s: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("`{s}`: expected WIDTHxHEIGHT, e.g. 1920x1080"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("`{s}`: bad width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("`{s}`: bad height"))?;
    if w < 64 || h < 64 {
        return Err(format!("`{s}`: too small"));
    }
    Ok((w, h))
}

/// `v` as the value of `flag` if it is finite and within [min, max], else a one-line
/// error (for values checked after parsing, such as a field's two sides).
pub fn in_range(flag: &str, v: f64, min: f64, max: f64, unit: &str) -> anyhow::Result<f64> {
    if !(v.is_finite() && v >= min && v <= max) {
        anyhow::bail!(
            "{flag} must be between {min} and {max} {unit}, got {}",
            short(v)
        );
    }
    Ok(v)
}

/// A number as a person reads it: 1e308, not its 309 digits.
fn short(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// An output for [`crate::io::outputs::check_outputs`].
pub fn out<'a>(flag: &'a str, path: &'a Path, kind: OutKind) -> Output<'a> {
    Output { flag, path, kind }
}

/// The optional outputs that were given.
pub fn given<'a>(list: &[(&'a str, &'a Option<PathBuf>, OutKind)]) -> Vec<Output<'a>> {
    list.iter()
        .filter_map(|(flag, p, kind)| p.as_deref().map(|p| out(flag, p, *kind)))
        .collect()
}

/// Prints each warning as `omnitrack: warning: ...` on stderr.
pub fn print_warnings(w: &[String]) {
    for w in w {
        eprintln!("omnitrack: warning: {w}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct T {
        #[arg(long, allow_negative_numbers = true, value_parser = f64_in(1.0, 2400.0, "dots per inch"))]
        dpi: f64,
    }

    #[test]
    fn ranges_are_checked_while_parsing_and_name_the_flag() {
        assert_eq!(T::try_parse_from(["t", "--dpi", "300"]).unwrap().dpi, 300.0);
        for bad in ["0", "-3", "nan", "inf", "abc", "1e9"] {
            let e = T::try_parse_from(["t", "--dpi", bad])
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!(
                    "--dpi must be between 1 and 2400 dots per inch, got {bad}"
                )),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn sizes_parse_or_say_why() {
        assert_eq!(parse_field("3.0x2.4").unwrap(), (3.0, 2.4));
        assert!(parse_field("3x0").is_err());
        assert!(parse_field("3").is_err());
        assert_eq!(parse_resolution("1920x1080").unwrap(), (1920, 1080));
        assert!(parse_resolution("32x32").is_err());
    }
}

/// A command-line error as clap renders it (several lines: the problem, the arguments it
/// names indented below it, a usage line) as one line: the problem with the arguments it
/// names, and which help to read (`omnitrack track --help` for `omnitrack track`'s
/// usage; without a usage line, that of `subcommand`, the one the command line named).
pub fn one_line_usage_error(rendered: &str, subcommand: Option<&str>) -> String {
    let mut lines = rendered.lines().skip_while(|l| l.trim().is_empty());
    let first = lines
        .next()
        .unwrap_or("")
        .trim_start_matches("error: ")
        .trim();
    let named: Vec<&str> = lines
        .clone()
        .take_while(|l| l.starts_with(char::is_whitespace) && !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let command: Vec<&str> = rendered
        .lines()
        .find_map(|l| l.trim().strip_prefix("Usage: "))
        .map(|u| {
            u.split_whitespace()
                .take_while(|w| !w.starts_with(['[', '<', '-']))
                .collect()
        })
        .unwrap_or_default();
    let command = match (command.is_empty(), subcommand) {
        (false, _) => command.join(" "),
        (true, Some(sub)) => format!("omnitrack {sub}"),
        (true, None) => "omnitrack".to_string(),
    };
    let problem = if named.is_empty() {
        first.to_string()
    } else {
        format!("{} {}", first, named.join(", "))
    };
    format!("{problem} (see {command} --help)")
}

#[cfg(test)]
mod usage_error_tests {
    use super::one_line_usage_error;

    #[test]
    fn missing_arguments_are_named_with_the_subcommand_help() {
        let clap = "error: the following required arguments were not provided:\n  --out <OUT>\n  <SOURCE>\n\nUsage: omnitrack track --camera <CAMERA> --out <OUT> <SOURCE>\n\nFor more information, try '--help'.\n";
        assert_eq!(
            one_line_usage_error(clap, None),
            "the following required arguments were not provided: --out <OUT>, <SOURCE> (see omnitrack track --help)"
        );
    }

    #[test]
    fn a_one_line_problem_keeps_its_line() {
        let clap = "error: unexpected argument '--bogus' found\n\n  tip: to pass '--bogus' as a value, use '-- --bogus'\n\nUsage: omnitrack stats [OPTIONS] --runs <RUNS>\n";
        assert_eq!(
            one_line_usage_error(clap, Some("track")),
            "unexpected argument '--bogus' found (see omnitrack stats --help)"
        );
        assert_eq!(
            one_line_usage_error("error: invalid value 'x'\n", None),
            "invalid value 'x' (see omnitrack --help)"
        );
        assert_eq!(
            one_line_usage_error("error: invalid value 'x'\n", Some("track")),
            "invalid value 'x' (see omnitrack track --help)"
        );
    }
}
