//! The runs manifest (runs.toml): which recorded runs form which group of the paper's
//! Table 4, with the files needed to track them. Loading validates everything a user can
//! get wrong (unknown keys, empty or missing runs, duplicates, contradicting expected
//! angles) and resolves paths relative to the manifest's directory; writing (used by the
//! simulated stand) produces a readable TOML with paths relative to the written file.
//!
//! ```toml
//! [defaults]
//! camera = "out/camera.yaml"
//! ground = "out/ground.yaml"
//! robot = "data/robot.toml"
//!
//! [[group]]
//! name = "a18"                     # optional
//! trajectory_angle_deg = 18.44     # commanded angle, and/or drive speeds (mm/s):
//! v13 = -100                       #   tracks 1 and 3
//! v24 = 50                         #   tracks 2 and 4
//! speed_mm_s = 79.06               # optional expected speed when no drive speeds are given
//! correction = false
//! runs = ["runs/a18_nc_01.mp4", "runs/a18_nc_02.csv"]   # videos or trajectory CSVs
//! # camera / ground / robot here override [defaults] for this group
//! ```
//!
//! With drive speeds the expected trajectory angle and speed come from
//! [`crate::model::kinematics::forward`]; a commanded angle given as well must agree within
//! [`ANGLE_TOLERANCE_DEG`]. The group's table angle (the row of Table 4) is the commanded
//! angle when given, else the kinematic one.

use crate::model::kinematics::{forward, DriveSpeeds};
use crate::model::stand::StandFiles;
use anyhow::{anyhow, bail, Context, Result};
use serde::Deserialize;
use serde::Serialize;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

/// What a run was commanded to do.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExpectedMotion {
    /// Expected trajectory angle in the body frame (deg), e.g. from
    /// [`crate::model::kinematics::forward`].
    pub trajectory_angle_deg: f64,
    /// Expected speed of P (m/s), when known.
    pub speed_m_s: Option<f64>,
}

/// A commanded angle and the kinematic angle from the drive speeds may differ this much.
pub const ANGLE_TOLERANCE_DEG: f64 = 0.05;
/// `speed_mm_s` and the kinematic speed may differ by this fraction.
pub const SPEED_TOLERANCE_REL: f64 = 0.01;

/// A loaded (or built) runs manifest. Paths are as usable from the current directory
/// (resolved against the manifest's directory when loaded).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Manifest {
    /// The file the manifest was loaded from (empty when built in code); used in messages.
    pub source: PathBuf,
    /// Default camera, ground and robot files.
    pub defaults: Defaults,
    /// The groups, in file order.
    pub groups: Vec<Group>,
}

/// `[defaults]`: files used by every group that does not override them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Defaults {
    /// camera.yaml (intrinsics).
    pub camera: Option<PathBuf>,
    /// ground.yaml (floor frame).
    pub ground: Option<PathBuf>,
    /// robot.toml (marker on the robot).
    pub robot: Option<PathBuf>,
}

/// One `[[group]]`: runs with the same trajectory angle and correction setting.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Group {
    /// Optional name, shown in the label.
    pub name: Option<String>,
    /// Commanded trajectory angle in the body frame (deg).
    pub trajectory_angle_deg: Option<f64>,
    /// Drive speeds (`v13`, `v24`, mm/s).
    pub drives: Option<DriveSpeeds>,
    /// Expected speed of P (mm/s), when no drive speeds are given.
    pub speed_mm_s: Option<f64>,
    /// Whether the dynamic direction correction was on.
    pub correction: bool,
    /// Run files: videos (or image folders) to track, or trajectory CSVs.
    pub runs: Vec<PathBuf>,
    /// Per-group override of the default camera file.
    pub camera: Option<PathBuf>,
    /// Per-group override of the default ground file.
    pub ground: Option<PathBuf>,
    /// Per-group override of the default robot file.
    pub robot: Option<PathBuf>,
}

/// What a run file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunKind {
    /// A trajectory CSV from `omnitrack track` (extension `.csv`).
    Trajectory,
    /// Anything else: a video or an image folder, to be tracked.
    Video,
}

/// The kind of a run file, by its extension (`.csv`, any case, is a trajectory).
pub fn run_kind(path: &Path) -> RunKind {
    match path.extension() {
        Some(e) if e.eq_ignore_ascii_case("csv") => RunKind::Trajectory,
        _ => RunKind::Video,
    }
}

/// Formats an angle as the paper prints it: up to 2 decimals, trailing zeros dropped
/// (18.44, 45, 71.56, 90).
pub fn fmt_angle_deg(angle_deg: f64) -> String {
    let s = format!("{angle_deg:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

impl Group {
    /// The angle of the group's Table 4 row (deg): the commanded angle when given, else
    /// the kinematic angle of the drive speeds; None when neither is given.
    pub fn table_angle_deg(&self) -> Option<f64> {
        self.trajectory_angle_deg
            .or_else(|| self.drives.map(|d| forward(d).alpha_deg))
    }

    /// Display label, e.g. "18.44 deg, no correction" (with the name in front when given:
    /// "a18 (18.44 deg, no correction)").
    pub fn label(&self) -> String {
        let angle = self
            .table_angle_deg()
            .map(|a| format!("{} deg", fmt_angle_deg(a)))
            .unwrap_or_else(|| "no angle".to_string());
        let corr = if self.correction {
            "with correction"
        } else {
            "no correction"
        };
        match &self.name {
            Some(n) => format!("{n} ({angle}, {corr})"),
            None => format!("{angle}, {corr}"),
        }
    }

    /// The expected motion: angle and speed from [`crate::model::kinematics::forward`] when drive
    /// speeds are given, else the commanded angle and `speed_mm_s`. Errors when neither
    /// angle nor drive speeds are given, values are not finite, or the commanded angle or
    /// speed contradicts the drive speeds.
    pub fn expected_motion(&self) -> Result<ExpectedMotion> {
        let finite = |name: &str, v: Option<f64>| -> Result<()> {
            match v {
                Some(x) if !x.is_finite() => bail!("field `{name}` = {x} is not a finite number"),
                _ => Ok(()),
            }
        };
        finite("trajectory_angle_deg", self.trajectory_angle_deg)?;
        finite("speed_mm_s", self.speed_mm_s)?;
        finite("v13", self.drives.map(|d| d.v13_mm_s))?;
        finite("v24", self.drives.map(|d| d.v24_mm_s))?;
        if let Some(s) = self.speed_mm_s {
            if s <= 0.0 {
                bail!("field `speed_mm_s` = {s} must be positive");
            }
        }
        if let Some(a) = self.trajectory_angle_deg {
            // A direction of motion in the body frame: one turn at most.
            if !(-180.0..=180.0).contains(&a) {
                bail!("field `trajectory_angle_deg` = {a} must be between -180 and 180 deg");
            }
        }
        match self.drives {
            Some(d) => {
                let v = forward(d);
                if v.speed_mm_s == 0.0 {
                    bail!(
                        "drive speeds v13 = {}, v24 = {} do not move the robot",
                        d.v13_mm_s,
                        d.v24_mm_s
                    );
                }
                if let Some(a) = self.trajectory_angle_deg {
                    let diff = crate::model::trajectory::wrap_deg(a - v.alpha_deg);
                    if diff.abs() > ANGLE_TOLERANCE_DEG {
                        bail!(
                            "trajectory_angle_deg = {a} disagrees with the drive speeds (v13 = {}, v24 = {} give {:.3} deg; tolerance {ANGLE_TOLERANCE_DEG} deg)",
                            d.v13_mm_s,
                            d.v24_mm_s,
                            v.alpha_deg
                        );
                    }
                }
                if let Some(s) = self.speed_mm_s {
                    if (s - v.speed_mm_s).abs() > SPEED_TOLERANCE_REL * v.speed_mm_s {
                        bail!(
                            "speed_mm_s = {s} disagrees with the drive speeds (v13 = {}, v24 = {} give {:.2} mm/s)",
                            d.v13_mm_s,
                            d.v24_mm_s,
                            v.speed_mm_s
                        );
                    }
                }
                Ok(ExpectedMotion {
                    trajectory_angle_deg: v.alpha_deg,
                    speed_m_s: Some(v.speed_mm_s / 1000.0),
                })
            }
            None => match self.trajectory_angle_deg {
                Some(a) => Ok(ExpectedMotion {
                    trajectory_angle_deg: a,
                    speed_m_s: self.speed_mm_s.map(|s| s / 1000.0),
                }),
                None => bail!("give `trajectory_angle_deg` or the drive speeds `v13` and `v24`"),
            },
        }
    }
}

impl Manifest {
    fn name(&self) -> String {
        if self.source.as_os_str().is_empty() {
            "runs manifest".to_string()
        } else {
            self.source.display().to_string()
        }
    }

    /// The camera, ground and robot files for tracking the videos of group `index`
    /// (0-based): the group's overrides, else the defaults. Errors (naming the manifest
    /// and the group) when one is not given or does not exist.
    pub fn tracking_inputs(&self, index: usize) -> Result<StandFiles> {
        let g = self
            .groups
            .get(index)
            .ok_or_else(|| anyhow!("{}: there is no group {}", self.name(), index + 1))?;
        let pick = |field: &str,
                    own: &Option<PathBuf>,
                    default: &Option<PathBuf>|
         -> Result<PathBuf> {
            let p = own.as_ref().or(default.as_ref()).ok_or_else(|| {
                anyhow!(
                    "{}: group {} ({}): no `{field}` file given (in [defaults] or the group), needed to track videos",
                    self.name(),
                    index + 1,
                    g.label()
                )
            })?;
            if !p.exists() {
                bail!(
                    "{}: group {} ({}): {field} file {} not found",
                    self.name(),
                    index + 1,
                    g.label(),
                    p.display()
                );
            }
            Ok(p.clone())
        };
        Ok(StandFiles {
            camera: pick("camera", &g.camera, &self.defaults.camera)?,
            ground: pick("ground", &g.ground, &self.defaults.ground)?,
            robot: pick("robot", &g.robot, &self.defaults.robot)?,
        })
    }
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawDefaults {
    camera: Option<String>,
    ground: Option<String>,
    robot: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGroup {
    name: Option<String>,
    trajectory_angle_deg: Option<f64>,
    v13: Option<f64>,
    v24: Option<f64>,
    speed_mm_s: Option<f64>,
    correction: bool,
    runs: Vec<String>,
    camera: Option<String>,
    ground: Option<String>,
    robot: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    #[serde(default)]
    defaults: RawDefaults,
    #[serde(default)]
    group: Vec<RawGroup>,
}

/// Removes `.` components and resolves `..` against a preceding normal component,
/// without touching the file system.
fn normalize(p: &Path) -> PathBuf {
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir) | Some(Component::Prefix(_)) => {}
                _ => out.push(c),
            },
            _ => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

fn manifest_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Resolves `p` as written in the manifest against the manifest's directory.
fn resolve(dir: &Path, p: &str) -> PathBuf {
    normalize(&dir.join(p))
}

/// The 1-based line of byte `offset` in `text`, and the `[[group]]` it falls in, if any.
fn locate(text: &str, offset: usize) -> (usize, Option<usize>) {
    let offset = offset.min(text.len());
    let line = text[..offset].matches('\n').count() + 1;
    // Up to the end of the offending line, so an error at a `[[group]]` header counts it.
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let groups = text[..line_end]
        .lines()
        .filter(|l| l.trim_start().starts_with("[[group]]"))
        .count();
    (line, (groups > 0).then_some(groups))
}

/// Loads and validates a runs manifest. Paths are resolved relative to the manifest's
/// directory. Errors are one line naming the manifest, the group (1-based, with its
/// label) and the field or file: unknown keys, a group without angle or drive speeds,
/// contradicting angle or speed, an empty `runs` list, a run file that does not exist,
/// a run listed twice, no groups at all.
pub fn load_manifest(path: &Path) -> Result<Manifest> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).with_context(|| format!("{name}: cannot read"))?;
    let raw: RawManifest = toml::from_str(&text).map_err(|e| {
        let msg = e.message().replace('\n', " ");
        match e.span() {
            Some(span) => match locate(&text, span.start) {
                (line, Some(g)) => anyhow!("{name}: line {line} (group {g}): {}", msg.trim()),
                (line, None) => anyhow!("{name}: line {line}: {}", msg.trim()),
            },
            None => anyhow!("{name}: {}", msg.trim()),
        }
    })?;
    let dir = manifest_dir(path);
    let opt = |p: &Option<String>| p.as_deref().map(|p| resolve(&dir, p));
    let mut m = Manifest {
        source: path.to_path_buf(),
        defaults: Defaults {
            camera: opt(&raw.defaults.camera),
            ground: opt(&raw.defaults.ground),
            robot: opt(&raw.defaults.robot),
        },
        groups: Vec::new(),
    };
    if raw.group.is_empty() {
        bail!("{name}: no [[group]] with runs");
    }
    let mut seen: HashMap<PathBuf, (usize, String)> = HashMap::new();
    for (gi, rg) in raw.group.iter().enumerate() {
        let drives = match (rg.v13, rg.v24) {
            (Some(a), Some(b)) => Some(DriveSpeeds {
                v13_mm_s: a,
                v24_mm_s: b,
            }),
            (None, None) => None,
            (Some(_), None) => bail!("{name}: group {}: `v13` is given without `v24`", gi + 1),
            (None, Some(_)) => bail!("{name}: group {}: `v24` is given without `v13`", gi + 1),
        };
        let mut g = Group {
            name: rg.name.clone(),
            trajectory_angle_deg: rg.trajectory_angle_deg,
            drives,
            speed_mm_s: rg.speed_mm_s,
            correction: rg.correction,
            runs: Vec::new(),
            camera: opt(&rg.camera),
            ground: opt(&rg.ground),
            robot: opt(&rg.robot),
        };
        let here = format!("{name}: group {} ({})", gi + 1, g.label());
        g.expected_motion().map_err(|e| anyhow!("{here}: {e}"))?;
        if rg.runs.is_empty() {
            bail!("{here}: field `runs` is empty");
        }
        for r in &rg.runs {
            let p = resolve(&dir, r);
            if !p.exists() {
                bail!(
                    "{here}: run file `{r}` not found (looked for {})",
                    p.display()
                );
            }
            let key = std::fs::canonicalize(&p).unwrap_or_else(|_| p.clone());
            if let Some((other, as_written)) = seen.get(&key) {
                if *other == gi {
                    bail!("{here}: run `{r}` is listed twice");
                }
                bail!(
                    "{here}: run `{r}` is already listed in group {} as `{as_written}`",
                    other + 1
                );
            }
            seen.insert(key, (gi, r.clone()));
            g.runs.push(p);
        }
        m.groups.push(g);
    }
    Ok(m)
}

/// `p` relative to the directory `base` (both made absolute against the current
/// directory and normalised lexically); absolute when they share no root.
fn relative_to(p: &Path, base: &Path) -> Result<PathBuf> {
    let cwd = std::env::current_dir().context("cannot read the current directory")?;
    let p = normalize(&cwd.join(p));
    let base = normalize(&cwd.join(base));
    let pc: Vec<Component> = p.components().collect();
    let bc: Vec<Component> = base.components().collect();
    let common = pc.iter().zip(&bc).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return Ok(p);
    }
    let mut out = PathBuf::new();
    for _ in common..bc.len() {
        out.push("..");
    }
    for c in &pc[common..] {
        out.push(c.as_os_str());
    }
    Ok(if out.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        out
    })
}

/// Writes `m` as a readable runs.toml at `path` into the output set, every path relative to
/// the directory of `path` (so [`load_manifest`] of the written file finds the same files).
pub fn write_manifest(set: &crate::io::OutputSet, path: &Path, m: &Manifest) -> Result<()> {
    set.write(path, manifest_text(path, m)?.as_bytes())
}

/// The text [`write_manifest`] writes to `path` for `m` (paths relative to `path`'s
/// folder).
pub fn manifest_text(path: &Path, m: &Manifest) -> Result<String> {
    let dir = manifest_dir(path);
    let q = |s: &str| toml::Value::String(s.to_string()).to_string();
    let rel = |p: &Path| -> Result<String> {
        let r = relative_to(p, &dir)?;
        r.to_str().map(|s| q(&s.replace('\\', "/"))).ok_or_else(|| {
            anyhow!(
                "{}: path {} is not valid UTF-8",
                path.display(),
                p.display()
            )
        })
    };
    let num = |v: f64| toml::Value::Float(v).to_string();
    let mut s = String::new();
    s.push_str("# omnitrack runs manifest; paths are relative to this file's directory.\n");
    s.push_str("# Each [[group]]: runs with one trajectory angle and correction setting.\n\n");
    let defaults = [
        ("camera", &m.defaults.camera),
        ("ground", &m.defaults.ground),
        ("robot", &m.defaults.robot),
    ];
    if defaults.iter().any(|(_, v)| v.is_some()) {
        s.push_str("[defaults]\n");
        for (k, v) in defaults {
            if let Some(p) = v {
                writeln!(s, "{k} = {}", rel(p)?)?;
            }
        }
    }
    for g in &m.groups {
        writeln!(s, "\n[[group]]  # {}", g.label())?;
        if let Some(n) = &g.name {
            writeln!(s, "name = {}", q(n))?;
        }
        if let Some(a) = g.trajectory_angle_deg {
            writeln!(s, "trajectory_angle_deg = {}", num(a))?;
        }
        if let Some(d) = g.drives {
            writeln!(s, "v13 = {}  # mm/s, tracks 1 and 3", num(d.v13_mm_s))?;
            writeln!(s, "v24 = {}  # mm/s, tracks 2 and 4", num(d.v24_mm_s))?;
        }
        if let Some(v) = g.speed_mm_s {
            writeln!(s, "speed_mm_s = {}", num(v))?;
        }
        writeln!(s, "correction = {}", g.correction)?;
        for (k, v) in [
            ("camera", &g.camera),
            ("ground", &g.ground),
            ("robot", &g.robot),
        ] {
            if let Some(p) = v {
                writeln!(s, "{k} = {}", rel(p)?)?;
            }
        }
        s.push_str("runs = [\n");
        for r in &g.runs {
            writeln!(s, "    {},", rel(r)?)?;
        }
        s.push_str("]\n");
    }
    Ok(s)
}

#[cfg(test)]
mod tests;
