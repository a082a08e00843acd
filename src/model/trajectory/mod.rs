//! Measured (and true) trajectories of point P and their plain file formats: run.csv
//! (`frame,time_s,x_p,y_p,phi_deg,residual_mm`) read and written here, and the TUM export
//! for evo; the speed gate ([`impossible_step`]) and the cleaning of trajectories by it
//! ([`drop_impossible`]). All positions are in the floor frame in metres; phi is the yaw of the body
//! frame (angle from floor x to body x, counter-clockwise seen from above) in degrees,
//! unwrapped over a run (no jumps at +-180).

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

mod gate;
pub use gate::{
    drop_impossible, impossible_step, impossible_steps, lasting_jump, MAX_IMPOSSIBLE_SHARE,
    SPEED_GATE_SLACK_M,
};

/// One measured pose of the robot: point P and heading phi in the floor frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseSample {
    /// 0-based index of the frame in the video.
    pub frame: u64,
    /// Timestamp of the frame (s).
    pub time_s: f64,
    /// Floor-frame x of point P (m).
    pub x_p: f64,
    /// Floor-frame y of point P (m).
    pub y_p: f64,
    /// Yaw of the body frame, floor x to body x, counter-clockwise, unwrapped (deg).
    pub phi_deg: f64,
    /// RMS residual of the marker fit (mm); 0 when unknown.
    pub residual_mm: f64,
    /// Radial standard error of P (mm): the square root of the trace of its 2x2
    /// covariance; `None` when unknown (older files, corners not from the edges).
    #[serde(default)]
    pub sigma_xy_mm: Option<f64>,
    /// Standard error of phi (deg); `None` when unknown.
    #[serde(default)]
    pub sigma_phi_deg: Option<f64>,
}

/// The header written by [`write_run_csv`].
pub const RUN_CSV_HEADER: &str =
    "frame,time_s,x_p,y_p,phi_deg,residual_mm,sigma_xy_mm,sigma_phi_deg";

/// Columns [`read_run_csv`] requires (any order; `residual_mm`, `sigma_xy_mm`,
/// `sigma_phi_deg` and extra columns optional).
pub const RUN_CSV_REQUIRED: [&str; 5] = ["frame", "time_s", "x_p", "y_p", "phi_deg"];

/// Reads a run.csv trajectory. The header line is required and must name at least
/// `frame,time_s,x_p,y_p,phi_deg` (any order); `residual_mm` is optional (0.0 when
/// absent), `sigma_xy_mm` and `sigma_phi_deg` too (unknown when absent or empty, as in
/// files written before they existed); other columns are ignored; lines starting with `#` are comments. Every value
/// must be a finite number, frames non-negative integers increasing strictly from row to
/// row. Errors are one line naming the file, the line and the field, e.g.
/// "runs/a.csv: line 17: field `phi_deg`: `abc` is not a number".
pub fn read_run_csv(path: &Path) -> Result<Vec<PoseSample>> {
    Ok(read_run_csv_lines(path)?.0)
}

/// [`read_run_csv`], with the file's line number of every sample (for messages).
pub fn read_run_csv_lines(path: &Path) -> Result<(Vec<PoseSample>, Vec<u64>)> {
    let text = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    parse_run_csv_lines(&text, &path.display().to_string())
}

/// Parses run.csv content; `name` is the file name used in error messages.
/// See [`read_run_csv`] for the format and the checks.
pub fn parse_run_csv(bytes: &[u8], name: &str) -> Result<Vec<PoseSample>> {
    Ok(parse_run_csv_lines(bytes, name)?.0)
}

/// Where a run CSV's columns are, from its header.
struct RunCsvColumns {
    /// frame, time_s, x_p, y_p, phi_deg.
    idx: [usize; 5],
    residual_idx: Option<usize>,
    /// sigma_xy_mm, sigma_phi_deg.
    sigma_idx: [Option<usize>; 2],
    ncols: usize,
}

/// The columns of a run CSV's header; errors name the file and the missing or repeated
/// column.
fn run_csv_columns(header: &csv::StringRecord, name: &str) -> Result<RunCsvColumns> {
    if header.iter().all(|h| h.is_empty()) {
        bail!(
            "{name}: no header line (expected at least `{}`)",
            RUN_CSV_REQUIRED.join(",")
        );
    }
    let find = |col: &str| -> Result<Option<usize>> {
        let mut hits = header.iter().enumerate().filter(|(_, h)| *h == col);
        let first = hits.next().map(|(i, _)| i);
        if hits.next().is_some() {
            bail!("{name}: column `{col}` appears more than once in the header");
        }
        Ok(first)
    };
    let mut idx = [0usize; 5];
    for (slot, col) in idx.iter_mut().zip(RUN_CSV_REQUIRED) {
        *slot = find(col)?.ok_or_else(|| {
            anyhow::anyhow!(
                "{name}: missing column `{col}` (header: `{}`; needs at least `{}`)",
                header.iter().collect::<Vec<_>>().join(","),
                RUN_CSV_REQUIRED.join(",")
            )
        })?;
    }
    Ok(RunCsvColumns {
        idx,
        residual_idx: find("residual_mm")?,
        sigma_idx: [find("sigma_xy_mm")?, find("sigma_phi_deg")?],
        ncols: header.len(),
    })
}

/// [`parse_run_csv`], with the line number of every sample.
pub fn parse_run_csv_lines(bytes: &[u8], name: &str) -> Result<(Vec<PoseSample>, Vec<u64>)> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .flexible(true)
        .comment(Some(b'#'))
        .from_reader(bytes);
    let header = rdr
        .headers()
        .map_err(|e| anyhow::anyhow!("{name}: cannot read the header line: {e}"))?
        .clone();
    let RunCsvColumns {
        idx,
        residual_idx,
        sigma_idx,
        ncols,
    } = run_csv_columns(&header, name)?;

    let mut out: Vec<PoseSample> = Vec::new();
    let mut lines: Vec<u64> = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line()).unwrap_or(0);
            anyhow::anyhow!("{name}: line {line}: cannot read the row: {e}")
        })?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        if rec.len() > ncols {
            bail!(
                "{name}: line {line}: the row has {} columns, the header {ncols}",
                rec.len()
            );
        }
        let cell = |i: usize, col: &str| -> Result<&str> {
            match rec.get(i) {
                Some(s) if !s.is_empty() => Ok(s),
                Some(_) => bail!("{name}: line {line}: field `{col}` is empty"),
                None => bail!(
                    "{name}: line {line}: field `{col}` is missing (the row has {} of {ncols} columns)",
                    rec.len()
                ),
            }
        };
        let number = |i: usize, col: &str| -> Result<f64> {
            let s = cell(i, col)?;
            let v: f64 = s.parse().map_err(|_| {
                anyhow::anyhow!("{name}: line {line}: field `{col}`: `{s}` is not a number")
            })?;
            if !v.is_finite() {
                bail!("{name}: line {line}: field `{col}`: `{s}` is not a finite number");
            }
            Ok(v)
        };
        // An optional column: empty or absent is unknown; a value must be a number >= 0.
        let optional = |i: Option<usize>, col: &str| -> Result<Option<f64>> {
            match i.and_then(|i| rec.get(i)) {
                None | Some("") => Ok(None),
                Some(_) => {
                    let v = number(i.unwrap_or(0), col)?;
                    if v < 0.0 {
                        bail!("{name}: line {line}: field `{col}`: {v} is negative");
                    }
                    Ok(Some(v))
                }
            }
        };
        let frame_s = cell(idx[0], "frame")?;
        let frame: u64 = frame_s.parse().map_err(|_| {
            anyhow::anyhow!(
                "{name}: line {line}: field `frame`: `{frame_s}` is not a frame index (a non-negative integer)"
            )
        })?;
        let sample = PoseSample {
            frame,
            time_s: number(idx[1], "time_s")?,
            x_p: number(idx[2], "x_p")?,
            y_p: number(idx[3], "y_p")?,
            phi_deg: number(idx[4], "phi_deg")?,
            residual_mm: match residual_idx {
                Some(i) => number(i, "residual_mm")?,
                None => 0.0,
            },
            sigma_xy_mm: optional(sigma_idx[0], "sigma_xy_mm")?,
            sigma_phi_deg: optional(sigma_idx[1], "sigma_phi_deg")?,
        };
        check_limits(name, line, &sample)?;
        check_order(name, line, &sample, out.last().zip(lines.last().copied()))?;
        out.push(sample);
        lines.push(line);
    }
    Ok((out, lines))
}

/// What a stand can measure (docs/conventions.md, "Limits of a run"): a row outside
/// these is refused by name, not averaged into a result. P within this distance of the
/// floor frame's origin (m): no stand's camera sees further.
pub const MAX_ABS_POSITION_M: f64 = 100.0;
/// The largest unwrapped heading (deg): a hundred turns.
pub const MAX_ABS_HEADING_DEG: f64 = 36_000.0;
/// The largest time of a row (s): a day.
pub const MAX_TIME_S: f64 = 86_400.0;
/// The largest step between the times of two rows (s): one run is one drive.
pub const MAX_ROW_GAP_S: f64 = 60.0;
/// The largest corner-fit residual or standard error of a row (mm).
pub const MAX_ROW_MM: f64 = 1000.0;

/// A row's values within what a stand can measure ([`MAX_ABS_POSITION_M`] ...).
fn check_limits(name: &str, line: u64, s: &PoseSample) -> Result<()> {
    let over = |field: &str, v: f64, limit: f64, what: &str| -> Result<()> {
        if v.abs() > limit {
            bail!("{name}: line {line}: field `{field}`: {v:e} is beyond what a stand can measure ({what})");
        }
        Ok(())
    };
    over(
        "x_p",
        s.x_p,
        MAX_ABS_POSITION_M,
        "at most 100 m from the origin",
    )?;
    over(
        "y_p",
        s.y_p,
        MAX_ABS_POSITION_M,
        "at most 100 m from the origin",
    )?;
    over(
        "phi_deg",
        s.phi_deg,
        MAX_ABS_HEADING_DEG,
        "at most 100 turns",
    )?;
    over("time_s", s.time_s, MAX_TIME_S, "a run of at most a day")?;
    over("residual_mm", s.residual_mm, MAX_ROW_MM, "at most 1000 mm")?;
    if s.residual_mm < 0.0 {
        bail!(
            "{name}: line {line}: field `residual_mm`: {} is negative (a residual is an RMS distance)",
            s.residual_mm
        );
    }
    for (f, v) in [
        ("sigma_xy_mm", s.sigma_xy_mm),
        ("sigma_phi_deg", s.sigma_phi_deg),
    ] {
        if let Some(v) = v {
            over(f, v, MAX_ROW_MM, "at most 1000")?;
        }
    }
    Ok(())
}

/// Frames and times must increase from row to row (`prev`: the previous sample and its
/// line).
fn check_order(
    name: &str,
    line: u64,
    s: &PoseSample,
    prev: Option<(&PoseSample, u64)>,
) -> Result<()> {
    let Some((p, pl)) = prev else {
        return Ok(());
    };
    if s.frame <= p.frame {
        bail!(
            "{name}: line {line}: field `frame`: {} does not increase (line {pl} has frame {})",
            s.frame,
            p.frame
        );
    }
    if s.time_s <= p.time_s {
        bail!(
            "{name}: line {line}: field `time_s`: {} does not increase (line {pl} has {})",
            s.time_s,
            p.time_s
        );
    }
    if s.time_s - p.time_s > MAX_ROW_GAP_S {
        bail!(
            "{name}: line {line}: field `time_s`: {} s after line {pl}: the rows of one run are at most {MAX_ROW_GAP_S} s apart",
            s.time_s - p.time_s
        );
    }
    Ok(())
}

/// Checks that `samples` can be written and read back: finite values, frames increasing.
fn check_writable(path: &Path, samples: &[PoseSample]) -> Result<()> {
    for (i, s) in samples.iter().enumerate() {
        let vals = [
            ("time_s", s.time_s),
            ("x_p", s.x_p),
            ("y_p", s.y_p),
            ("phi_deg", s.phi_deg),
            ("residual_mm", s.residual_mm),
            ("sigma_xy_mm", s.sigma_xy_mm.unwrap_or(0.0)),
            ("sigma_phi_deg", s.sigma_phi_deg.unwrap_or(0.0)),
        ];
        if let Some((col, v)) = vals.iter().find(|(_, v)| !v.is_finite()) {
            bail!(
                "{}: frame {}: field `{col}` is {v}, not a finite number; nothing written",
                path.display(),
                s.frame
            );
        }
        if i > 0 && s.frame <= samples[i - 1].frame {
            bail!(
                "{}: frame {} follows frame {}: frames must increase; nothing written",
                path.display(),
                s.frame,
                samples[i - 1].frame
            );
        }
    }
    Ok(())
}

/// Writes a run.csv into the output set with the header [`RUN_CSV_HEADER`]: time 6 decimals (s),
/// x_p and y_p 6 decimals (m, i.e. micrometres), phi_deg and residual_mm 4 decimals,
/// sigma_xy_mm 4 and sigma_phi_deg 5 decimals (empty when unknown). Non-finite values or non-increasing frames are an error and nothing is written.
pub fn write_run_csv(
    set: &crate::io::OutputSet,
    path: &Path,
    samples: &[PoseSample],
) -> Result<()> {
    set.write(path, &run_csv_bytes(path, samples)?)
}

/// The bytes [`write_run_csv`] writes to `path` (which errors name), with the same
/// checks.
pub fn run_csv_bytes(path: &Path, samples: &[PoseSample]) -> Result<Vec<u8>> {
    use std::io::Write as _;
    check_writable(path, samples)?;
    let mut w = Vec::with_capacity(64 * (samples.len() + 1));
    writeln!(w, "{RUN_CSV_HEADER}")?;
    for s in samples {
        write_run_csv_row(&mut w, s)?;
    }
    Ok(w)
}

/// Writes one row of a run CSV (the format of [`write_run_csv`], after its header
/// [`RUN_CSV_HEADER`]).
pub fn write_run_csv_row(w: &mut dyn std::io::Write, s: &PoseSample) -> std::io::Result<()> {
    writeln!(
        w,
        "{},{:.6},{:.6},{:.6},{:.4},{:.4},{},{}",
        s.frame,
        s.time_s,
        s.x_p,
        s.y_p,
        s.phi_deg,
        s.residual_mm,
        s.sigma_xy_mm.map_or(String::new(), |v| format!("{v:.4}")),
        s.sigma_phi_deg.map_or(String::new(), |v| format!("{v:.5}"))
    )
}

/// Unit quaternion (qx, qy, qz, qw) of a rotation by `yaw_deg` about the floor's z axis.
pub fn yaw_quaternion(yaw_deg: f64) -> [f64; 4] {
    let half = 0.5 * yaw_deg.to_radians();
    [0.0, 0.0, half.sin(), half.cos()]
}

/// Writes the trajectory in TUM format (for evo) into the output set: a `#` header line, then one
/// line `timestamp tx ty tz qx qy qz qw` per sample: time_s, P in the floor frame (m) with
/// tz = `z_m` (e.g. 0 for the floor, or the marker height), and the body orientation as
/// a rotation by phi about the floor's z axis.
pub fn write_tum(
    set: &crate::io::OutputSet,
    path: &Path,
    samples: &[PoseSample],
    z_m: f64,
) -> Result<()> {
    check_writable(path, samples)?;
    if !z_m.is_finite() {
        bail!(
            "{}: z = {z_m} is not a finite number; nothing written",
            path.display()
        );
    }
    set.write_with(path, |w| {
        writeln!(
            w,
            "# timestamp tx ty tz qx qy qz qw (omnitrack: point P in the floor frame, m; yaw phi about z)"
        )?;
        for s in samples {
            let [qx, qy, qz, qw] = yaw_quaternion(s.phi_deg);
            writeln!(
                w,
                "{:.6} {:.6} {:.6} {:.6} {:.9} {:.9} {:.9} {:.9}",
                s.time_s, s.x_p, s.y_p, z_m, qx, qy, qz, qw
            )?;
        }
        Ok(())
    })
}

/// The angle equivalent to `wrapped_deg` (modulo 360) nearest to `previous_unwrapped_deg`:
/// applied frame after frame it removes the jumps at +-180 from a heading series.
/// `wrapped_deg` may be in any range.
pub fn unwrap_deg(previous_unwrapped_deg: f64, wrapped_deg: f64) -> f64 {
    wrapped_deg + 360.0 * ((previous_unwrapped_deg - wrapped_deg) / 360.0).round()
}

/// `angle_deg` wrapped into (-180, 180].
pub fn wrap_deg(angle_deg: f64) -> f64 {
    let w = angle_deg.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_err(text: &str) -> String {
        format!(
            "{:#}",
            parse_run_csv(text.as_bytes(), "runs/a.csv").unwrap_err()
        )
    }

    #[test]
    fn round_trip_through_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.csv");
        let samples: Vec<PoseSample> = (0..50u64)
            .map(|i| PoseSample {
                frame: 3 * i + 1,
                time_s: i as f64 / 29.97,
                x_p: 0.123_456_7 + 0.0033 * i as f64,
                y_p: -1.5 + 0.001 * i as f64,
                phi_deg: 179.0 + 0.37 * i as f64,
                residual_mm: 0.12 + 0.001 * i as f64,
                sigma_xy_mm: (i % 2 == 0).then_some(0.0123 * i as f64),
                sigma_phi_deg: (i % 2 == 0).then_some(0.00456 * i as f64),
            })
            .collect();
        write_run_csv(&crate::io::OutputSet::at_once(), &p, &samples).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text
            .starts_with("frame,time_s,x_p,y_p,phi_deg,residual_mm,sigma_xy_mm,sigma_phi_deg\n"));
        assert!(
            text.contains("\n1,0.000000,0.123457,-1.500000,179.0000,0.1200,0.0000,0.00000\n")
                && text.contains("\n4,0.033367,0.126757,-1.499000,179.3700,0.1210,,\n"),
            "{text}"
        );
        let back = read_run_csv(&p).unwrap();
        assert_eq!(back.len(), samples.len());
        for (a, b) in samples.iter().zip(&back) {
            assert_eq!(a.frame, b.frame);
            assert!((a.time_s - b.time_s).abs() <= 5e-7);
            assert!((a.x_p - b.x_p).abs() <= 5e-7 && (a.y_p - b.y_p).abs() <= 5e-7);
            assert!((a.phi_deg - b.phi_deg).abs() <= 5e-5);
            assert!((a.residual_mm - b.residual_mm).abs() <= 5e-5);
            assert_eq!(a.sigma_xy_mm.is_some(), b.sigma_xy_mm.is_some());
            let d = |x: Option<f64>, y: Option<f64>| (x.unwrap_or(0.0) - y.unwrap_or(0.0)).abs();
            assert!(d(a.sigma_xy_mm, b.sigma_xy_mm) <= 5e-5);
            assert!(d(a.sigma_phi_deg, b.sigma_phi_deg) <= 5e-6);
        }
        let bad = "frame,time_s,x_p,y_p,phi_deg,sigma_xy_mm\n0,0,0,0,0,-1\n";
        assert_eq!(
            parse_err(bad),
            "runs/a.csv: line 2: field `sigma_xy_mm`: -1 is negative"
        );
    }

    #[test]
    fn any_column_order_extra_columns_optional_residual() {
        let text = "# comment\nphi_deg,quality,y_p,x_p,time_s,frame\n10.5,good,2.0,1.0,0.5,4\n-3,bad,2.5,1.5,0.6,7\n";
        let s = parse_run_csv(text.as_bytes(), "x.csv").unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(
            s[0],
            PoseSample {
                frame: 4,
                time_s: 0.5,
                x_p: 1.0,
                y_p: 2.0,
                phi_deg: 10.5,
                residual_mm: 0.0,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            }
        );
        assert_eq!(s[1].frame, 7);
        assert_eq!(s[1].phi_deg, -3.0);
        assert_eq!(s[1].x_p, 1.5);
    }

    #[test]
    fn rows_beyond_what_a_stand_measures_are_refused_by_name() {
        let head = "frame,time_s,x_p,y_p,phi_deg,residual_mm\n";
        for (row, want) in [
            ("1,0.1,1,2,1e200,0", "line 3: field `phi_deg`: 1e200 is beyond what a stand can measure"),
            ("1,0.1,150,2,3,0", "line 3: field `x_p`: 1.5e2 is beyond"),
            ("1,1000000,1,2,3,0", "line 3: field `time_s`: 1e6 is beyond"),
            ("1,61,1,2,3,0", "line 3: field `time_s`: 61 s after line 2: the rows of one run are at most 60 s apart"),
            ("1,0.1,1,2,3,5000", "line 3: field `residual_mm`"),
            ("1,0.1,1,2,3,-1", "line 3: field `residual_mm`: -1 is negative"),
            ("1,0.1,1,2,3,0,7", "line 3: the row has 7 columns, the header 6"),
        ] {
            let e = parse_err(&format!("{head}0,0,1,2,3,0\n{row}\n"));
            assert!(e.contains(want), "{row}: {e}");
        }
        // At the limits, still a run.
        let ok = format!("{head}0,0,1,2,3,0\n1,60,-100,2,-36000,999\n");
        assert!(parse_run_csv(ok.as_bytes(), "runs/a.csv").is_ok());
    }

    #[test]
    fn errors_name_file_line_and_field() {
        let head = "frame,time_s,x_p,y_p,phi_deg,residual_mm\n";
        let e = parse_err(&format!("{head}0,0,1,2,3,0\n1,0.1,1,2,abc,0\n"));
        assert_eq!(
            e,
            "runs/a.csv: line 3: field `phi_deg`: `abc` is not a number"
        );
        let e = parse_err("frame,time_s,x_p,phi_deg\n0,0,1,2\n");
        assert!(e.starts_with("runs/a.csv: missing column `y_p`"), "{e}");
        let e = parse_err(&format!("{head}0,0,1,2,3,0\n1,0.1,NaN,2,3,0\n"));
        assert_eq!(
            e,
            "runs/a.csv: line 3: field `x_p`: `NaN` is not a finite number"
        );
        let e = parse_err(&format!("{head}0,0,1,2,3,0\n1,0.1,inf,2,3,0\n"));
        assert!(
            e.contains("line 3: field `x_p`: `inf` is not a finite number"),
            "{e}"
        );
        let e = parse_err(&format!("{head}5,0,1,2,3,0\n5,0.1,1,2,3,0\n"));
        assert_eq!(
            e,
            "runs/a.csv: line 3: field `frame`: 5 does not increase (line 2 has frame 5)"
        );
        let e = parse_err(&format!("{head}0,0,1,2,3,0\n1.5,0.1,1,2,3,0\n"));
        assert!(
            e.contains("line 3: field `frame`: `1.5` is not a frame index"),
            "{e}"
        );
        let e = parse_err(&format!("{head}0,0,1,2,3,0\n1,0.1,1,2\n"));
        assert!(e.contains("line 3: field `phi_deg` is missing"), "{e}");
        let e = parse_err(&format!("{head}0,0,,2,3,0\n"));
        assert_eq!(e, "runs/a.csv: line 2: field `x_p` is empty");
        let e = parse_err("");
        assert!(e.starts_with("runs/a.csv: no header line"), "{e}");
        let e = parse_err("frame,time_s,x_p,y_p,phi_deg,x_p\n");
        assert!(e.contains("column `x_p` appears more than once"), "{e}");
        // Comment lines still count for line numbers.
        let e = parse_err(&format!("# made by hand\n{head}0,0,1,2,3,zz\n"));
        assert_eq!(
            e,
            "runs/a.csv: line 3: field `residual_mm`: `zz` is not a number"
        );
    }

    #[test]
    fn missing_file_is_named() {
        let e = format!(
            "{:#}",
            read_run_csv(Path::new("/nonexistent/b.csv")).unwrap_err()
        );
        assert!(e.starts_with("/nonexistent/b.csv: cannot read"), "{e}");
    }

    #[test]
    fn writer_refuses_bad_samples_and_keeps_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.csv");
        let good = PoseSample {
            frame: 0,
            time_s: 0.0,
            x_p: 0.0,
            y_p: 0.0,
            phi_deg: 0.0,
            residual_mm: 0.0,
            sigma_xy_mm: None,
            sigma_phi_deg: None,
        };
        write_run_csv(&crate::io::OutputSet::at_once(), &p, &[good]).unwrap();
        let bad = PoseSample {
            frame: 1,
            phi_deg: f64::NAN,
            ..good
        };
        let e = format!(
            "{:#}",
            write_run_csv(&crate::io::OutputSet::at_once(), &p, &[good, bad]).unwrap_err()
        );
        assert!(e.contains("frame 1: field `phi_deg` is NaN"), "{e}");
        let e = format!(
            "{:#}",
            write_run_csv(&crate::io::OutputSet::at_once(), &p, &[good, good]).unwrap_err()
        );
        assert!(e.contains("frames must increase"), "{e}");
        assert_eq!(read_run_csv(&p).unwrap(), vec![good]);
    }

    #[test]
    fn tum_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.tum");
        let s = [
            PoseSample {
                frame: 0,
                time_s: 0.5,
                x_p: 1.0,
                y_p: 2.0,
                phi_deg: 90.0,
                residual_mm: 0.0,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            },
            PoseSample {
                frame: 1,
                time_s: 0.6,
                x_p: 1.1,
                y_p: 2.0,
                phi_deg: 180.0,
                residual_mm: 0.0,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            },
        ];
        write_tum(&crate::io::OutputSet::at_once(), &p, &s, 0.35).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with('#'));
        let v: Vec<f64> = lines[1].split(' ').map(|t| t.parse().unwrap()).collect();
        let h = 0.5f64.sqrt();
        let want = [0.5, 1.0, 2.0, 0.35, 0.0, 0.0, h, h];
        for (a, b) in v.iter().zip(want) {
            assert!((a - b).abs() < 1e-8, "{}", lines[1]);
        }
        let v: Vec<f64> = lines[2].split(' ').map(|t| t.parse().unwrap()).collect();
        assert!(
            (v[6] - 1.0).abs() < 1e-9 && v[7].abs() < 1e-9,
            "{}",
            lines[2]
        );
    }

    #[test]
    fn unwrap_across_180() {
        assert_eq!(unwrap_deg(179.0, -179.0), 181.0);
        assert_eq!(unwrap_deg(-179.0, 179.0), -181.0);
        assert_eq!(unwrap_deg(541.0, -178.0), 542.0);
        assert_eq!(unwrap_deg(10.0, 12.0), 12.0);
        assert_eq!(unwrap_deg(-721.0, 0.5), -719.5);
        // A heading turning steadily through +-180 several times stays continuous.
        let mut prev = 170.0;
        for i in 1..=400 {
            let truth = 170.0 + 2.5 * i as f64;
            let u = unwrap_deg(prev, wrap_deg(truth));
            assert!((u - truth).abs() < 1e-9, "step {i}: {u} vs {truth}");
            prev = u;
        }
        assert_eq!(wrap_deg(540.0), 180.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(-190.0), 170.0);
    }
}
