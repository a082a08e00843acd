//! The runs folder: the folder of runs.toml, where the console records its takes
//! (`<group>_<nn>.mkv`), keeps their trajectories (`tracks/`) and moves discarded takes
//! (`discarded/`, never deleted). Keeping a take adds it to runs.toml, written whole
//! into a temporary file and renamed, so the manifest is never half-written; a name is
//! never reused, so an existing run is never overwritten.
//!
//! Names from the page are looked up among the runs the folder knows, never joined to a
//! path: no request can reach a file outside the folder.
//!
//! A take's name is never the stem of anything the folder knows (a file of the folder or
//! of `discarded/`, a run of the manifest, a trajectory in `tracks/`): trajectories are
//! named by the video's stem alone, so `a18_nc_01.mkv` would otherwise take the
//! trajectory of a run `a18_nc_01.mp4`. Each group names its takes with a prefix of its
//! own; groups whose prefixes coincide (two unnamed groups of 18.44 and 18.2 deg are both
//! `a18_nc`) get `<prefix>_1`, `<prefix>_2`..., and a take named with the shared prefix
//! (recorded before) is of no known group: it can be discarded, not kept.
//!
//! runs.toml is written only over the bytes the console last read or wrote: a file edited
//! by hand while the console runs is left as it is and the take is not kept (a deleted
//! one is written anew).

use crate::model::manifest::{Group, Manifest};
use crate::model::stand::StandFiles;
use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;
use std::collections::BTreeSet;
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
    /// The group whose prefix it has (its id); none when several groups shared it.
    pub group: Option<u64>,
    /// Why it cannot be kept (only discarded): its prefix is that of several groups, or
    /// it has no trajectory record (the console ended before the take was finished: a
    /// double Ctrl-C, a crash; its recording may be cut short).
    pub unkeepable: Option<String>,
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
    /// runs.toml as the console last read or wrote it (none: there was no file).
    on_disk: Option<Vec<u8>>,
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
        // Read before it is parsed: an edit in between makes the next keep refuse.
        let on_disk = read_if_exists(path)?;
        let manifest = if on_disk.is_some() {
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
            on_disk,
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
        let prefixes = self.prefixes();
        self.all_groups()
            .zip(self.all_ids())
            .enumerate()
            .map(|(i, (g, id))| GroupView {
                id,
                label: g.label(),
                prefix: prefixes[i].clone(),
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
        let used = self.prefixes();
        while self.all_groups().any(|o| prefix(o) == name) || used.contains(&name) {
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

    /// Each group's take prefix, in the order of [`RunsFolder::all_groups`]: its own
    /// ([`prefix`]) unless another group has the same, then `<prefix>_<k>` (k = 1, 2...,
    /// the first no other group uses), so that no two groups name their takes alike.
    fn prefixes(&self) -> Vec<String> {
        let bases: Vec<String> = self.all_groups().map(prefix).collect();
        let shared = self.shared_prefixes();
        let mut used: BTreeSet<String> = bases.iter().cloned().collect();
        bases
            .iter()
            .map(|b| {
                if !shared.contains(b) {
                    return b.clone();
                }
                (1..)
                    .map(|k| format!("{b}_{k}"))
                    .find(|p| used.insert(p.clone()))
                    .expect("a free suffix")
            })
            .collect()
    }

    /// The prefixes [`prefix`] gives to more than one group (none of them uses it).
    fn shared_prefixes(&self) -> BTreeSet<String> {
        let bases: Vec<String> = self.all_groups().map(prefix).collect();
        bases
            .iter()
            .filter(|b| bases.iter().filter(|x| x == b).count() > 1)
            .cloned()
            .collect()
    }

    /// The stems a new take must not have: of the files in the folder and in
    /// `discarded/` (any extension), of the manifest's runs, and of the trajectories in
    /// `tracks/` (`<stem>.csv`, `<stem>.track.json`): a take's trajectory is
    /// `tracks/<stem>.csv`, whatever its extension.
    fn used_stems(&self) -> BTreeSet<String> {
        let listed = |dir: PathBuf| -> Vec<String> {
            std::fs::read_dir(dir)
                .map(|es| {
                    es.filter_map(|e| e.ok())
                        .map(|e| e.file_name().to_string_lossy().into_owned())
                        .collect()
                })
                .unwrap_or_default()
        };
        let mut stems: BTreeSet<String> = listed(self.dir.clone())
            .into_iter()
            .chain(listed(self.dir.join("discarded")))
            .map(|n| stem(Path::new(&n)))
            .collect();
        stems.extend(self.all_groups().flat_map(|g| &g.runs).map(|r| stem(r)));
        stems.extend(listed(self.dir.join("tracks")).into_iter().filter_map(|n| {
            n.strip_suffix(".track.json")
                .or_else(|| n.strip_suffix(".csv"))
                .map(str::to_string)
        }));
        stems
    }

    /// The next free take name of group `id`: `<prefix>_<nn>.mkv`, its stem used by
    /// nothing the folder knows ([`RunsFolder::used_stems`]).
    pub fn next_take_name(&self, id: u64) -> Result<String> {
        let p = self.prefixes()[self.position(id)?].clone();
        let used = self.used_stems();
        (1..10_000)
            .map(|n| format!("{p}_{n:02}"))
            .find(|stem| !used.contains(stem))
            .map(|stem| format!("{stem}.mkv"))
            .ok_or_else(|| anyhow!("group {p}: no free take name"))
    }

    /// The group of the manifest that lists a run of this file name (its label).
    fn kept_in(&self, name: &str) -> Option<String> {
        self.manifest
            .groups
            .iter()
            .find(|g| g.runs.iter().any(|r| file_name(r) == name))
            .map(|g| g.label())
    }

    /// Errors when `name` is already a run of the manifest.
    pub fn check_not_kept(&self, name: &str) -> Result<()> {
        match self.kept_in(name) {
            Some(label) => bail!(
                "{}: already kept (a run of group {label} in {})",
                shown(name),
                self.manifest_path.display()
            ),
            None => Ok(()),
        }
    }

    /// Errors when runs.toml is no longer what the console last read or wrote (a hand
    /// edit would be lost); a deleted one may be written anew.
    fn check_unchanged_on_disk(&self) -> Result<()> {
        let now = read_if_exists(&self.manifest_path)?;
        if now.is_some() && now != self.on_disk {
            bail!(
                "{}: runs.toml changed on disk since the console read it: the take is not kept and the file is left as it is; restart the console to use the edited file",
                self.manifest_path.display()
            );
        }
        Ok(())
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
        self.check_not_kept(name)?;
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
        let text = crate::model::manifest::manifest_text(&self.manifest_path, &m)?;
        self.check_unchanged_on_disk()?;
        // The console writes as it goes: the manifest is in place at once.
        let set = crate::io::OutputSet::at_once();
        set.write(&self.manifest_path, text.as_bytes())?;
        self.on_disk = Some(text.into_bytes());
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
        self.check_not_kept(name)?;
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
    /// the manifest: recorded, then neither kept nor discarded. A take named with a
    /// prefix several groups share has no group (see the module doc).
    pub fn undecided(&self) -> Vec<Undecided> {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        let listed: BTreeSet<String> = self
            .all_groups()
            .flat_map(|g| &g.runs)
            .map(|r| file_name(r))
            .collect();
        let prefixes = self.prefixes();
        let shared = self.shared_prefixes();
        let mut v: Vec<Undecided> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| e.file_name().to_str().map(str::to_string))
            .filter(|n| !listed.contains(n))
            .filter_map(|n| {
                if let Some(p) = shared.iter().find(|p| is_take_of(&n, p)) {
                    let unkeepable = Some(format!(
                        "several groups of {} name their takes {p}_<nn>: which one {n} belongs to is not known; discard it, or add it to runs.toml by hand",
                        self.manifest_path.display()
                    ));
                    return Some(Undecided { name: n, group: None, unkeepable });
                }
                let i = prefixes.iter().position(|p| is_take_of(&n, p))?;
                let group = self.all_ids().nth(i);
                let unkeepable = self.unfinished(&n);
                Some(Undecided { name: n, group, unkeepable })
            })
            .collect();
        v.sort_by(|a, b| a.name.cmp(&b.name));
        v
    }

    /// Why the take `name` looks unfinished: it has no trajectory record in `tracks/`
    /// (written when a take ends, so a console killed during the take left none).
    fn unfinished(&self, name: &str) -> Option<String> {
        let t = crate::app::process::track_path(&self.dir.join("tracks"), Path::new(name));
        let record = crate::app::track_cache::record_path(&t);
        (!record.exists()).then(|| {
            format!(
                "the take was not finished (no {}: the console was stopped during it?), its recording may be cut short; discard it",
                record.display()
            )
        })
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
        bail!("`{}` is not a take name", shown(name));
    }
    Ok(())
}

/// A name from the page as a message shows it: cut to 200 characters.
pub fn shown(name: &str) -> String {
    const MAX: usize = 200;
    match name.char_indices().nth(MAX) {
        Some((i, _)) => format!("{}…", &name[..i]),
        None => name.to_string(),
    }
}

/// The bytes of `path`, or none when there is no such file.
fn read_if_exists(path: &Path) -> Result<Option<Vec<u8>>> {
    match std::fs::read(path) {
        Ok(b) => Ok(Some(b)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(anyhow!("{}: cannot read: {e}", path.display())),
    }
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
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

    /// A runs folder whose runs.toml has these groups (TOML `[[group]]` tables; the run
    /// files they list are created).
    fn folder_with(dir: &Path, groups: &str, runs: &[&str]) -> RunsFolder {
        for r in runs {
            std::fs::write(dir.join(r), b"a run").unwrap();
        }
        let toml = format!(
            "[defaults]\ncamera = \"camera.yaml\"\nground = \"ground.yaml\"\nrobot = \"robot.toml\"\n\n{groups}"
        );
        std::fs::write(dir.join("runs.toml"), toml).unwrap();
        folder(dir)
    }

    fn runs_on_disk(dir: &Path) -> Vec<Vec<PathBuf>> {
        let m = crate::model::manifest::load_manifest(&dir.join("runs.toml")).unwrap();
        m.groups.into_iter().map(|g| g.runs).collect()
    }

    #[test]
    fn a_take_is_kept_once_and_a_kept_take_is_not_discarded() {
        let d = tempfile::tempdir().unwrap();
        let mut f = folder(d.path());
        let g = f.add_group(18.44, false).unwrap();
        std::fs::write(d.path().join("a18_nc_01.mkv"), b"take").unwrap();
        f.keep(g, "a18_nc_01.mkv").unwrap();
        let e = f.keep(g, "a18_nc_01.mkv").unwrap_err().to_string();
        assert!(
            e.starts_with("a18_nc_01.mkv: already kept (a run of group"),
            "{e}"
        );
        assert_eq!(runs_on_disk(d.path()), [[d.path().join("a18_nc_01.mkv")]]);
        let e = f.discard("a18_nc_01.mkv").unwrap_err().to_string();
        assert!(e.contains("already kept"), "{e}");
        assert!(d.path().join("a18_nc_01.mkv").is_file(), "moved");
        assert!(!d.path().join("discarded").exists());
        let long = "x".repeat(5000);
        let e = f.keep(g, &long).unwrap_err().to_string();
        assert!(e.len() < 260, "the name is cut: {} chars", e.len());
    }

    #[test]
    fn a_runs_toml_edited_by_hand_is_not_written_over() {
        let d = tempfile::tempdir().unwrap();
        let toml = d.path().join("runs.toml");
        let mut f = folder(d.path());
        let g = f.add_group(18.44, false).unwrap();
        for n in ["a18_nc_01.mkv", "a18_nc_02.mkv", "a18_nc_03.mkv"] {
            std::fs::write(d.path().join(n), b"take").unwrap();
        }
        f.keep(g, "a18_nc_01.mkv").unwrap();
        let edited = format!(
            "{}# a note by hand\n",
            std::fs::read_to_string(&toml).unwrap()
        );
        std::fs::write(&toml, &edited).unwrap();
        let e = f.keep(g, "a18_nc_02.mkv").unwrap_err().to_string();
        assert!(
            e.contains("runs.toml changed on disk since the console read it")
                && e.contains("restart the console"),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&toml).unwrap(), edited);
        assert!(f.undecided().iter().any(|u| u.name == "a18_nc_02.mkv"));
        // Deleted: written anew, with everything kept so far.
        std::fs::remove_file(&toml).unwrap();
        f.keep(g, "a18_nc_02.mkv").unwrap();
        f.keep(g, "a18_nc_03.mkv").unwrap();
        assert_eq!(runs_on_disk(d.path())[0].len(), 3);
        // A runs.toml that appears after the console found none is someone else's.
        let d = tempfile::tempdir().unwrap();
        let mut f = folder(d.path());
        let g = f.add_group(18.44, false).unwrap();
        std::fs::write(d.path().join("a18_nc_01.mkv"), b"take").unwrap();
        std::fs::write(d.path().join("runs.toml"), "# mine\n").unwrap();
        assert!(f.keep(g, "a18_nc_01.mkv").is_err());
        assert_eq!(
            std::fs::read_to_string(d.path().join("runs.toml")).unwrap(),
            "# mine\n"
        );
    }

    #[test]
    fn a_take_name_never_has_the_stem_of_a_run_or_a_trajectory() {
        let d = tempfile::tempdir().unwrap();
        let group = "[[group]]\ntrajectory_angle_deg = 18.44\ncorrection = false\nruns = [\"a18_nc_01.mp4\"]\n";
        let f = folder_with(d.path(), group, &["a18_nc_01.mp4"]);
        assert_eq!(f.next_take_name(1).unwrap(), "a18_nc_02.mkv");
        std::fs::create_dir_all(d.path().join("tracks")).unwrap();
        std::fs::write(d.path().join("tracks/a18_nc_02.csv"), b"rows").unwrap();
        std::fs::write(d.path().join("tracks/a18_nc_03.track.json"), b"{}").unwrap();
        std::fs::create_dir_all(d.path().join("discarded")).unwrap();
        std::fs::write(d.path().join("discarded/a18_nc_04.avi"), b"old").unwrap();
        std::fs::write(d.path().join("a18_nc_05.mp4"), b"a copy").unwrap();
        assert_eq!(f.next_take_name(1).unwrap(), "a18_nc_06.mkv");
    }

    #[test]
    fn groups_with_one_prefix_get_their_own_and_old_takes_are_of_no_group() {
        let d = tempfile::tempdir().unwrap();
        let groups = "[[group]]\ntrajectory_angle_deg = 18.44\ncorrection = false\nruns = [\"r1.mp4\"]\n\n[[group]]\ntrajectory_angle_deg = 18.2\ncorrection = false\nruns = [\"r2.mp4\"]\n";
        let mut f = folder_with(d.path(), groups, &["r1.mp4", "r2.mp4"]);
        let prefixes: Vec<String> = f.groups().into_iter().map(|g| g.prefix).collect();
        assert_eq!(prefixes, ["a18_nc_1", "a18_nc_2"]);
        assert_eq!(f.next_take_name(2).unwrap(), "a18_nc_2_01.mkv");
        // A group added on the page with the same base prefix gets a free one.
        let g3 = f.add_group(17.6, false).unwrap();
        assert_eq!(f.groups()[2].prefix, "a18_nc_3");
        assert_eq!(f.next_take_name(g3).unwrap(), "a18_nc_3_01.mkv");
        for n in ["a18_nc_01.mkv", "a18_nc_2_01.mkv"] {
            std::fs::write(d.path().join(n), b"take").unwrap();
        }
        let u = f.undecided();
        assert_eq!(u.len(), 2);
        assert_eq!((u[0].name.as_str(), u[0].group), ("a18_nc_01.mkv", None));
        assert!(u[0].unkeepable.as_ref().unwrap().contains("a18_nc_<nn>"));
        assert_eq!(
            (u[1].name.as_str(), u[1].group),
            ("a18_nc_2_01.mkv", Some(2))
        );
        let why = u[1].unkeepable.as_ref().unwrap();
        assert!(why.starts_with("the take was not finished"), "{why}");
        // With its trajectory record, it is a finished take.
        std::fs::create_dir_all(d.path().join("tracks")).unwrap();
        std::fs::write(d.path().join("tracks/a18_nc_2_01.track.json"), b"{}").unwrap();
        assert!(f.undecided()[1].unkeepable.is_none());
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
