//! The runs folder: the folder of runs.toml, where the console records its takes
//! (`<group>_<nn>.mkv`), keeps their trajectories (`tracks/`) and moves discarded takes
//! (`discarded/`, never deleted). Keeping a take adds it to runs.toml, written whole
//! into a temporary file and renamed, so the manifest is never half-written; a name is
//! never reused, so an existing run is never overwritten.
//!
//! Names from the page are looked up among the runs the folder knows, never joined to a
//! path: no request can reach a file outside the folder.

use crate::model::manifest::{Group, Manifest};
use crate::model::stand::StandFiles;
use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A group as the page shows it.
#[derive(Debug, Clone, Serialize)]
pub struct GroupView {
    /// Its id (what the page sends back; it does not change while the console runs).
    pub id: u64,
    /// The manifest's label (angle and correction).
    pub label: String,
    /// The file name prefix of its takes.
    pub prefix: String,
    /// Commanded trajectory angle (deg).
    pub trajectory_angle_deg: Option<f64>,
    /// Dynamic direction correction on.
    pub correction: bool,
    /// Runs listed in the manifest.
    pub runs: Vec<String>,
    /// Added on the page; written to runs.toml with its first kept take.
    pub pending: bool,
}

/// A take recorded but neither kept nor discarded (the console stopped before the
/// operator decided).
#[derive(Debug, Clone, Serialize)]
pub struct Undecided {
    /// The file name.
    pub name: String,
    /// The group whose prefix it has (its id).
    pub group: u64,
}

/// The runs folder and its manifest.
pub struct RunsFolder {
    /// runs.toml.
    pub manifest_path: PathBuf,
    /// Its folder: recordings, `tracks/`, `discarded/`.
    pub dir: PathBuf,
    /// The manifest as written (groups with at least one run).
    pub manifest: Manifest,
    /// Groups added on the page, not yet in runs.toml.
    pub new_groups: Vec<Group>,
    /// The stand's files, the manifest's defaults.
    pub stand_files: StandFiles,
    /// The ids of the manifest's groups, then of the new ones.
    ids: Vec<u64>,
    new_ids: Vec<u64>,
}

impl RunsFolder {
    /// Opens the manifest at `path` (a new one when the file does not exist yet, with the
    /// stand's files as its defaults). A manifest whose groups track with other camera,
    /// ground or robot files than the console's is refused: its numbers would not be the
    /// console's.
    pub fn open(path: &Path, stand_files: &StandFiles) -> Result<RunsFolder> {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("{}: cannot create the runs folder", dir.display()))?;
        let manifest = if path.exists() {
            crate::model::manifest::load_manifest(path)?
        } else {
            Manifest {
                source: path.to_path_buf(),
                ..Manifest::default()
            }
        };
        let ids = (1..=manifest.groups.len() as u64).collect();
        let folder = RunsFolder {
            manifest_path: path.to_path_buf(),
            dir,
            manifest,
            new_groups: Vec::new(),
            stand_files: stand_files.clone(),
            ids,
            new_ids: Vec::new(),
        };
        for gi in 0..folder.manifest.groups.len() {
            folder.check_stand(gi)?;
        }
        Ok(folder)
    }

    /// Errors when group `gi` of the manifest tracks with files other than the stand's.
    fn check_stand(&self, gi: usize) -> Result<()> {
        let m = &self.manifest;
        let g = &m.groups[gi];
        let want = &self.stand_files;
        let pick = |own: &Option<PathBuf>, def: &Option<PathBuf>| own.clone().or(def.clone());
        for (what, given, console) in [
            ("camera", pick(&g.camera, &m.defaults.camera), &want.camera),
            ("ground", pick(&g.ground, &m.defaults.ground), &want.ground),
            ("robot", pick(&g.robot, &m.defaults.robot), &want.robot),
        ] {
            if let Some(p) = given {
                if !crate::io::outputs::same_file(&p, console) {
                    bail!(
                        "{}: group {} ({}) tracks with the {what} file {}, the console with {}: give the console the same files",
                        self.manifest_path.display(),
                        gi + 1,
                        g.label(),
                        p.display(),
                        console.display()
                    );
                }
            }
        }
        Ok(())
    }

    /// Every group, the manifest's then the page's.
    pub fn all_groups(&self) -> impl Iterator<Item = &Group> {
        self.manifest.groups.iter().chain(&self.new_groups)
    }

    /// Every group's id, in the order of [`RunsFolder::all_groups`].
    fn all_ids(&self) -> impl Iterator<Item = u64> + '_ {
        self.ids.iter().chain(&self.new_ids).copied()
    }

    /// The position of group `id` among all groups.
    fn position(&self, id: u64) -> Result<usize> {
        self.all_ids()
            .position(|i| i == id)
            .ok_or_else(|| anyhow!("there is no group {id}"))
    }

    /// The groups as the page shows them.
    pub fn groups(&self) -> Vec<GroupView> {
        let n = self.manifest.groups.len();
        self.all_groups()
            .zip(self.all_ids())
            .enumerate()
            .map(|(i, (g, id))| GroupView {
                id,
                label: g.label(),
                prefix: prefix(g),
                trajectory_angle_deg: g.trajectory_angle_deg,
                correction: g.correction,
                runs: g.runs.iter().map(|r| file_name(r)).collect(),
                pending: i >= n,
            })
            .collect()
    }

    /// Group `id`.
    pub fn group(&self, id: u64) -> Result<&Group> {
        let i = self.position(id)?;
        self.all_groups()
            .nth(i)
            .ok_or_else(|| anyhow!("there is no group {id}"))
    }

    /// Adds a group (on the page; into runs.toml with its first kept take); its id.
    /// The same angle and correction as an existing group is that group.
    pub fn add_group(&mut self, angle_deg: f64, correction: bool) -> Result<u64> {
        if !(angle_deg.is_finite() && (-180.0..=180.0).contains(&angle_deg)) {
            bail!("the trajectory angle must be between -180 and 180 deg, got {angle_deg}");
        }
        if let Some(i) = self.all_groups().position(|g| {
            g.correction == correction
                && g.trajectory_angle_deg.is_some_and(|a| {
                    (a - angle_deg).abs() < crate::model::manifest::ANGLE_TOLERANCE_DEG
                })
        }) {
            return Ok(self.all_ids().nth(i).expect("same length"));
        }
        let mut g = Group {
            trajectory_angle_deg: Some(angle_deg),
            correction,
            ..Group::default()
        };
        let mut name = prefix(&g);
        let mut k = 2;
        while self.all_groups().any(|o| prefix(o) == name) {
            name = format!("{}_{k}", prefix(&g));
            k += 1;
        }
        g.name = Some(name);
        g.expected_motion()?;
        let id = self.all_ids().max().unwrap_or(0) + 1;
        self.new_groups.push(g);
        self.new_ids.push(id);
        Ok(id)
    }

    /// Whether a take of this file name is known: in the folder, discarded, or a run of
    /// the manifest.
    fn name_taken(&self, name: &str) -> bool {
        self.dir.join(name).exists()
            || self.dir.join("discarded").join(name).exists()
            || self
                .all_groups()
                .flat_map(|g| &g.runs)
                .any(|r| file_name(r) == name)
    }

    /// The next free take name of group `id`: `<prefix>_<nn>.mkv`.
    pub fn next_take_name(&self, id: u64) -> Result<String> {
        let p = prefix(self.group(id)?);
        (1..10_000)
            .map(|n| format!("{p}_{n:02}.mkv"))
            .find(|name| !self.name_taken(name))
            .ok_or_else(|| anyhow!("group {p}: no free take name"))
    }

    /// The path of a take in the folder.
    pub fn take_path(&self, name: &str) -> Result<PathBuf> {
        check_name(name)?;
        Ok(self.dir.join(name))
    }

    /// Adds the take `name` to group `id` and writes runs.toml (atomically; a group
    /// added on the page goes into the file with it).
    pub fn keep(&mut self, id: u64, name: &str) -> Result<()> {
        let index = self.position(id)?;
        let path = self.take_path(name)?;
        if !path.is_file() {
            bail!("{}: the take is not in the runs folder", path.display());
        }
        let mut m = self.manifest.clone();
        let n = m.groups.len();
        let mut moved = None;
        if index >= n {
            let k = index - n;
            let g = self
                .new_groups
                .get(k)
                .ok_or_else(|| anyhow!("there is no group {index}"))?
                .clone();
            m.groups.push(g);
            moved = Some(k);
        }
        let g = m
            .groups
            .get_mut(index.min(n))
            .ok_or_else(|| anyhow!("there is no group {index}"))?;
        g.runs.push(path);
        if m.defaults.camera.is_none() && m.defaults.ground.is_none() && m.defaults.robot.is_none()
        {
            m.defaults.camera = Some(self.stand_files.camera.clone());
            m.defaults.ground = Some(self.stand_files.ground.clone());
            m.defaults.robot = Some(self.stand_files.robot.clone());
        }
        // The console writes as it goes: the manifest is in place at once.
        let set = crate::io::OutputSet::at_once();
        crate::model::manifest::write_manifest(&set, &self.manifest_path, &m)?;
        self.manifest = m;
        if let Some(k) = moved {
            self.new_groups.remove(k);
            let id = self.new_ids.remove(k);
            self.ids.push(id);
        }
        Ok(())
    }

    /// Moves the take `name` into `discarded/` (never deleted, never over another file);
    /// its new path.
    pub fn discard(&self, name: &str) -> Result<PathBuf> {
        let from = self.take_path(name)?;
        let dir = self.dir.join("discarded");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
        let to = dir.join(name);
        if to.exists() {
            bail!(
                "{}: already exists; the take stays where it is",
                to.display()
            );
        }
        std::fs::rename(&from, &to)
            .with_context(|| format!("{}: cannot move into {}", from.display(), dir.display()))?;
        Ok(to)
    }

    /// Takes in the folder that look like a group's (`<prefix>_<nn>.mkv`) but are not in
    /// the manifest: recorded, then neither kept nor discarded.
    pub fn undecided(&self) -> Vec<Undecided> {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        let listed: std::collections::BTreeSet<String> = self
            .all_groups()
            .flat_map(|g| &g.runs)
            .map(|r| file_name(r))
            .collect();
        let mut v: Vec<Undecided> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| e.file_name().to_str().map(str::to_string))
            .filter(|n| !listed.contains(n))
            .filter_map(|n| {
                let (_, group) = self
                    .all_groups()
                    .zip(self.all_ids())
                    .find(|(g, _)| is_take_of(&n, &prefix(g)))?;
                Some(Undecided { name: n, group })
            })
            .collect();
        v.sort_by(|a, b| a.name.cmp(&b.name));
        v
    }

    /// The run of the manifest with this file name (for its plot): its trajectory file
    /// in `tracks_dir` for a video, the CSV itself for a trajectory.
    pub fn run_trajectory(&self, name: &str, tracks_dir: &Path) -> Option<PathBuf> {
        let r = self
            .manifest
            .groups
            .iter()
            .flat_map(|g| &g.runs)
            .find(|r| file_name(r) == name)?;
        Some(match crate::model::manifest::run_kind(r) {
            crate::model::manifest::RunKind::Trajectory => r.clone(),
            crate::model::manifest::RunKind::Video => {
                crate::app::process::track_path(tracks_dir, r)
            }
        })
    }
}

/// The file name prefix of a group's takes: its name when it has a safe one, else
/// `a<angle>_<nc|wc>` (a18_nc for 18.44 deg without correction).
pub fn prefix(g: &Group) -> String {
    if let Some(n) = &g.name {
        if check_name(n).is_ok() && !n.contains('.') {
            return n.clone();
        }
    }
    let a = g.trajectory_angle_deg.unwrap_or(0.0).round() as i64;
    let c = if g.correction { "wc" } else { "nc" };
    if a < 0 {
        format!("am{}_{c}", -a)
    } else {
        format!("a{a}_{c}")
    }
}

/// Whether `name` is `<prefix>_<nn>.mkv`.
fn is_take_of(name: &str, prefix: &str) -> bool {
    name.strip_prefix(prefix)
        .and_then(|r| r.strip_prefix('_'))
        .and_then(|r| r.strip_suffix(".mkv"))
        .is_some_and(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()))
}

/// A file name the console may create or move: letters, digits, `_`, `-`, `.`, not
/// starting with a dot, no separators.
pub fn check_name(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name.len() <= 128
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if !ok {
        bail!("`{name}` is not a take name");
    }
    Ok(())
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder(dir: &Path) -> RunsFolder {
        for f in ["camera.yaml", "ground.yaml", "robot.toml"] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        let files = StandFiles {
            camera: dir.join("camera.yaml"),
            ground: dir.join("ground.yaml"),
            robot: dir.join("robot.toml"),
        };
        RunsFolder::open(&dir.join("runs.toml"), &files).unwrap()
    }

    #[test]
    fn names_are_never_reused_and_keeping_writes_the_manifest() {
        let d = tempfile::tempdir().unwrap();
        let mut f = folder(d.path());
        let g = f.add_group(18.44, false).unwrap();
        assert_eq!(f.add_group(18.44, false).unwrap(), g, "the same group");
        let w = f.add_group(18.44, true).unwrap();
        assert_eq!(f.next_take_name(g).unwrap(), "a18_nc_01.mkv");
        std::fs::write(d.path().join("a18_nc_01.mkv"), b"take 1").unwrap();
        assert_eq!(f.next_take_name(g).unwrap(), "a18_nc_02.mkv");
        assert_eq!(f.undecided().len(), 1);
        f.keep(g, "a18_nc_01.mkv").unwrap();
        assert!(f.undecided().is_empty());
        let m = crate::model::manifest::load_manifest(&d.path().join("runs.toml")).unwrap();
        assert_eq!(m.groups.len(), 1);
        assert_eq!(m.groups[0].runs, vec![d.path().join("a18_nc_01.mkv")]);
        // The page's other group keeps its index after the first one was written.
        assert_eq!(f.groups()[1].prefix, "a18_wc");
        assert!(f.groups()[1].pending);
        std::fs::write(d.path().join("a18_wc_01.mkv"), b"take 2").unwrap();
        let to = f.discard("a18_wc_01.mkv").unwrap();
        assert_eq!(std::fs::read(to).unwrap(), b"take 2");
        assert_eq!(
            f.next_take_name(w).unwrap(),
            "a18_wc_02.mkv",
            "discarded names stay taken"
        );
        assert!(f.discard("../runs.toml").is_err());
        assert!(f.keep(g, "a18_nc_09.mkv").is_err(), "no such take");
    }
}
