//! From a runs manifest to the paper's tables: tracks every video of the manifest (in
//! parallel across videos, skipping runs whose trajectory is already up to date), computes
//! the per-run and per-group statistics, and writes Table 4, Table 2 and the plots.
//!
//! A run that cannot be tracked or measured is reported and left out of its group with a
//! warning; it never silently changes the numbers (the warnings are printed and written
//! into the JSON report).

use crate::io::OutputSet;
use crate::model::manifest::{run_kind, ExpectedMotion, Group, Manifest, RunKind};
use crate::model::stand::{Field, Stand};
use crate::model::trajectory::{self, PoseSample};
use crate::report::plot::{results_plots, PlotRun};
use crate::report::tables;
use crate::stats::group_report::{GroupInfo, GroupReport};
use crate::stats::table4::{table4_from_reports, Table4};
use crate::stats::{group_stats, run_stats, RunStats};
use anyhow::{anyhow, bail, Result};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Options of a statistics run.
#[derive(Debug, Clone)]
pub struct ProcessOptions {
    /// Runs dropped at each end of the drift ranking (the paper: 1).
    pub trim: usize,
    /// Delta degrees of freedom of the variance (1 = sample variance).
    pub ddof: usize,
    /// Where tracked trajectories of videos are kept.
    pub tracks_dir: PathBuf,
    /// Re-track videos even when their trajectory is up to date, replacing files in
    /// `tracks_dir` that omnitrack did not write.
    pub force: bool,
    /// Show progress.
    pub progress: bool,
    /// Fastest plausible speed of P (m/s): a step faster than this between two rows of a
    /// trajectory is an outlier, dropped with a warning.
    pub max_speed_m_s: f64,
    /// Refuse to compute anything when a run's video had reading problems (ended early,
    /// damaged frames, dropped frames); without it they are warnings and in the per-run
    /// report.
    pub strict: bool,
}

/// One run of a group after tracking (or reading) it.
pub struct RunData {
    /// The run as named in the manifest.
    pub name: String,
    /// Its trajectory file (the CSV given, or the one tracking wrote).
    pub trajectory: PathBuf,
    /// Measured samples.
    pub samples: Vec<PoseSample>,
    /// Its statistics.
    pub stats: RunStats,
    /// Problems reading its video (empty for a clean read or a trajectory file).
    pub reading_problems: Vec<String>,
}

/// Everything a statistics run produced.
pub struct ProcessOutput {
    /// Per-group reports (groups with too few usable runs are absent, see `warnings`).
    pub groups: Vec<GroupReport>,
    /// Runs per group (same order as `groups`).
    pub runs: Vec<Vec<RunData>>,
    /// Table 4.
    pub table4: Table4,
    /// Runs or groups left out, and why.
    pub warnings: Vec<String>,
    /// Videos tracked in this run (not taken from an up-to-date trajectory).
    pub tracked: usize,
}

/// The trajectory file of a video run.
pub fn track_path(tracks_dir: &Path, video: &Path) -> PathBuf {
    let stem = video
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "run".into());
    tracks_dir.join(format!("{stem}.csv"))
}

/// The manifest with each run file once: a file that is byte-for-byte another run of
/// the manifest (a copy, a hard link; [`crate::io::media::distinct_files`], by content)
/// is dropped where it repeats, with a warning `<file> is the same as <file>; used once`:
/// counted twice it would make the runs' spread look smaller than it is. Image folders
/// are kept as given.
pub fn distinct_runs(m: &Manifest) -> Result<(Manifest, Vec<String>)> {
    // (group, run) of every run file, in manifest order.
    let at: Vec<(usize, usize)> = m
        .groups
        .iter()
        .enumerate()
        .flat_map(|(gi, g)| (0..g.runs.len()).map(move |ri| (gi, ri)))
        .filter(|&(gi, ri)| m.groups[gi].runs[ri].is_file())
        .collect();
    let files: Vec<PathBuf> = at
        .iter()
        .map(|&(gi, ri)| m.groups[gi].runs[ri].clone())
        .collect();
    let firsts = crate::io::media::earlier_copies(&files)?;
    let mut drop = std::collections::HashSet::new();
    let mut warnings = Vec::new();
    for (k, first) in firsts.iter().enumerate() {
        if let Some(j) = first {
            drop.insert(at[k]);
            warnings.push(format!(
                "{} is the same as {}; used once",
                files[k].display(),
                files[*j].display()
            ));
        }
    }
    let mut out = m.clone();
    for (gi, g) in out.groups.iter_mut().enumerate() {
        let mut ri = 0;
        g.runs.retain(|_| {
            ri += 1;
            !drop.contains(&(gi, ri - 1))
        });
    }
    Ok((out, warnings))
}

/// Runs the statistics of a manifest, tracking its videos where needed. A run given twice
/// (the same file under two names) is used once, with a warning ([`distinct_runs`]).
pub fn process(m: &Manifest, opts: &ProcessOptions) -> Result<ProcessOutput> {
    let (m, mut warnings) = distinct_runs(m)?;
    let m = &m;
    let jobs = tracking_jobs(m, opts, &mut warnings)?;
    let failed = track_jobs(m, &jobs, opts)?;
    if opts.strict {
        refuse_reading_problems(m, opts, jobs.len() - failed.len(), &failed)?;
    }
    let mut groups = Vec::new();
    let mut all_runs = Vec::new();
    for g in &m.groups {
        let info = GroupInfo::from_manifest(g)?;
        let expected = g
            .expected_motion()
            .map_err(|e| anyhow!("{}: {}: {e}", m.source.display(), g.label()))?;
        let runs = group_runs(g, &expected, &failed, opts, &mut warnings)?;
        let stats: Vec<RunStats> = runs.iter().map(|r| r.stats.clone()).collect();
        match group_stats(&stats, opts.trim, opts.ddof) {
            Ok(gs) => {
                let named = runs
                    .iter()
                    .map(|r| (r.name.clone(), r.stats.clone()))
                    .collect();
                let mut report = GroupReport::new(info, named, &gs);
                for (pr, r) in report.per_run.iter_mut().zip(&runs) {
                    pr.reading_problems = r.reading_problems.clone();
                }
                groups.push(report);
                all_runs.push(runs);
            }
            Err(e) => warnings.push(format!("group `{}` left out: {e:#}", g.label())),
        }
    }
    if groups.is_empty() {
        bail!(
            "{}: no group has enough usable runs: {}",
            m.source.display(),
            warnings.join("; ")
        );
    }
    let table4 = table4_from_reports(&groups)?;
    Ok(ProcessOutput {
        groups,
        runs: all_runs,
        table4,
        warnings,
        tracked: jobs.len(),
    })
}

/// A video to track: its group, the video, the trajectory file to write, and what the
/// trajectory is made from.
struct Job {
    group: usize,
    video: PathBuf,
    out: PathBuf,
    made_from: crate::app::track_cache::MadeFrom,
}

/// Tracking jobs: every video without a current cached trajectory (all with `force`; see
/// [`crate::app::track_cache`]); a damaged cache is a warning. Errors when two videos
/// would share a trajectory file, and (without `force`) when a file in the tracks folder
/// was not written by omnitrack.
fn tracking_jobs(
    m: &Manifest,
    opts: &ProcessOptions,
    warnings: &mut Vec<String>,
) -> Result<Vec<Job>> {
    let mut jobs = Vec::new();
    let mut seen = std::collections::BTreeMap::new();
    let inputs = crate::app::args::manifest_inputs(m);
    for (gi, g) in m.groups.iter().enumerate() {
        let mut inputs_key = None;
        for r in &g.runs {
            if run_kind(r) == RunKind::Video {
                let out = track_path(&opts.tracks_dir, r);
                if let Some(prev) = seen.insert(out.clone(), r.clone()) {
                    bail!(
                        "{}: videos {} and {} would share the trajectory file {}; rename one",
                        m.source.display(),
                        prev.display(),
                        r.display(),
                        out.display()
                    );
                }
                not_over_an_input(&out, r, &inputs)?;
                if inputs_key.is_none() {
                    let inputs = m.tracking_inputs(gi)?;
                    inputs_key = Some(crate::app::track_cache::inputs_key(
                        &inputs.camera,
                        &inputs.ground,
                        &inputs.robot,
                        &crate::track::TrackOptions::default(),
                    )?);
                }
                let key = inputs_key.as_ref().expect("set above");
                let made_from = crate::app::track_cache::made_from(r, key)?;
                use crate::app::track_cache::CacheState;
                let state = crate::app::track_cache::cache_state(&out, r, &made_from);
                match &state {
                    CacheState::Foreign(why) if !opts.force => bail!(
                        "{why}; refusing to replace it: move it away, choose another tracks folder, or give --force"
                    ),
                    CacheState::Damaged(why) => {
                        warnings.push(format!("{why}: tracking {} again", r.display()))
                    }
                    _ => {}
                }
                if state == CacheState::Current && !opts.force {
                    crate::app::track_cache::refresh_video_time(&out, r)?;
                }
                if opts.force || state != CacheState::Current {
                    jobs.push(Job {
                        group: gi,
                        video: r.clone(),
                        out,
                        made_from,
                    });
                }
            }
        }
    }
    Ok(jobs)
}

/// Refuses a trajectory file `out` of `video` (or its record) that is one of the
/// manifest's `inputs`, even with --force: a run kept in the tracks folder under the
/// video's trajectory name would be tracked over, and, listed beside its video, counted
/// twice.
fn not_over_an_input(out: &Path, video: &Path, inputs: &[crate::io::outputs::Input]) -> Result<()> {
    let record = crate::app::track_cache::record_path(out);
    for p in [out, record.as_path()] {
        if let Some((what, _)) = inputs
            .iter()
            .find(|(_, i)| crate::io::outputs::same_file(p, i))
        {
            bail!(
                "{}: where the trajectory of {} goes, and also {what}: it would be tracked over, and counted twice beside its video; list the video or its trajectory, not both, or choose another tracks folder",
                p.display(),
                video.display()
            );
        }
    }
    Ok(())
}

/// Tracks the jobs' videos in parallel and writes their trajectories; returns the videos
/// that failed, with the error.
fn track_jobs(
    m: &Manifest,
    jobs: &[Job],
    opts: &ProcessOptions,
) -> Result<std::collections::BTreeMap<PathBuf, String>> {
    let bar = crate::io::progress::bar(jobs.len() as u64, "tracking runs", opts.progress);
    // Caches: each in place as soon as it is written, so they stay when the command fails
    // later (written by the workers, in parallel).
    let caches = OutputSet::at_once();
    // OpenCV's thread count is set once, here, before the videos are tracked in parallel.
    let _single = crate::track::SingleThreadedOpenCv::new()?;
    let failures: Vec<(PathBuf, String)> = jobs
        .par_iter()
        .with_max_len(1)
        .filter_map(|j| {
            let r = (|| -> Result<()> {
                let stand = Stand::load(&m.tracking_inputs(j.group)?, Field::default())?;
                // Before tracking: a video changed while it is tracked then reads as
                // changed.
                let video_check = crate::app::track_cache::video_check(&j.video)?;
                let (samples, report) = crate::track::track(
                    &crate::track::FrameSource::Video(j.video.clone()),
                    &stand,
                    &crate::track::TrackOptions::default(),
                )?;
                let record = crate::app::track_cache::TrackRecord {
                    made_from: j.made_from.clone(),
                    video: j.video.clone(),
                    frames: report.frames,
                    measured: report.measured,
                    reading_problems: report.reading_problems(),
                    trajectory: None,
                    video_check: Some(video_check),
                };
                crate::app::track_cache::write_cached(&caches, &j.out, &samples, &record)
            })();
            bar.inc(1);
            r.err().map(|e| (j.video.clone(), format!("{e:#}")))
        })
        .collect();
    bar.finish_and_clear();
    Ok(failures.into_iter().collect())
}

/// The runs of group `g` with their statistics against the `expected` motion; a run whose
/// tracking `failed`, or whose trajectory cannot be read (a tracked video's) or measured,
/// is left out with a warning. An unreadable trajectory file given in the manifest is an
/// error.
fn group_runs(
    g: &Group,
    expected: &ExpectedMotion,
    failed: &std::collections::BTreeMap<PathBuf, String>,
    opts: &ProcessOptions,
    warnings: &mut Vec<String>,
) -> Result<Vec<RunData>> {
    let mut runs = Vec::new();
    for r in &g.runs {
        let name = r.display().to_string();
        if let Some(e) = failed.get(r) {
            warnings.push(format!(
                "{}: left out of `{}`: tracking failed: {e}",
                name,
                g.label()
            ));
            continue;
        }
        let traj = match run_kind(r) {
            RunKind::Video => track_path(&opts.tracks_dir, r),
            RunKind::Trajectory => r.clone(),
        };
        let samples = match crate::model::trajectory::read_run_csv_lines(&traj) {
            Ok((s, lines)) => {
                match trajectory::drop_impossible(&traj, s, &lines, opts.max_speed_m_s, warnings) {
                    Ok(s) => s,
                    Err(why) => {
                        warnings.push(format!("{name}: left out of `{}`: {why}", g.label()));
                        continue;
                    }
                }
            }
            Err(e) => {
                if run_kind(r) == RunKind::Trajectory {
                    return Err(e);
                }
                warnings.push(format!("{name}: left out of `{}`: {e:#}", g.label()));
                continue;
            }
        };
        let reading_problems = match run_kind(r) {
            RunKind::Video => crate::app::track_cache::read_record(&traj)
                .map(|rec| rec.reading_problems)
                .unwrap_or_default(),
            RunKind::Trajectory => Vec::new(),
        };
        let problems = (!reading_problems.is_empty())
            .then(|| format!("reading problems: {}", reading_problems.join("; ")));
        match run_stats(&samples, expected) {
            Ok(stats) => {
                if let Some(p) = &problems {
                    warnings.push(format!("{name}: kept in `{}` despite {p}", g.label()));
                }
                for w in short_rest(&samples, &stats) {
                    warnings.push(format!("{name}: kept in `{}`, but {w}", g.label()));
                }
                runs.push(RunData {
                    name,
                    trajectory: traj,
                    samples,
                    stats,
                    reading_problems,
                })
            }
            Err(e) => warnings.push(format!(
                "{name}: left out of `{}`: {e:#}{}",
                g.label(),
                problems.map(|p| format!(" ({p})")).unwrap_or_default()
            )),
        }
    }
    Ok(runs)
}

/// Fewest frames of a start or end segment for a run to count as started and ended at
/// rest (docs/conventions.md, section 5).
pub const MIN_REST_FRAMES: usize = 3;

/// Why a run's start or end segment is too short to have been at rest (fewer than
/// [`MIN_REST_FRAMES`] samples: the robot was already moving at the first measured frame,
/// or still moving at the last: a recording started late or cut off), one line each.
pub fn short_rest(samples: &[PoseSample], stats: &RunStats) -> Vec<String> {
    let count = |[a, b]: [u64; 2]| {
        samples
            .iter()
            .filter(|s| (a..=b).contains(&s.frame))
            .count()
    };
    let segments = [
        (
            "start",
            stats.start_frames,
            "already moving at the first measured frame (started late?)",
        ),
        (
            "end",
            stats.end_frames,
            "still moving when the run ended (cut off before it stopped?)",
        ),
    ];
    segments
        .into_iter()
        .filter_map(|(which, frames, why)| {
            let n = count(frames);
            (n < MIN_REST_FRAMES).then(|| {
                format!(
                    "its {which} segment has {n} frame(s) (frames {}-{}, fewer than {MIN_REST_FRAMES}): the robot was {why}; its {which} pose is that of moving frames",
                    frames[0], frames[1]
                )
            })
        })
        .collect()
}

/// Under `--strict`: an error listing every video of the manifest that could not be
/// tracked (`failed`) or whose tracking had reading problems, saying what was kept: the
/// `tracked` trajectories written into the tracks folder by this run (caches, with their
/// records), and nothing else.
fn refuse_reading_problems(
    m: &Manifest,
    opts: &ProcessOptions,
    tracked: usize,
    failed: &std::collections::BTreeMap<PathBuf, String>,
) -> Result<()> {
    let mut bad: Vec<String> = failed
        .iter()
        .map(|(v, e)| format!("{}: tracking failed: {e}", v.display()))
        .collect();
    for r in m.groups.iter().flat_map(|g| &g.runs) {
        if run_kind(r) != RunKind::Video || failed.contains_key(r) {
            continue;
        }
        let rec = crate::app::track_cache::read_record(&track_path(&opts.tracks_dir, r));
        if let Some(rec) = rec.filter(|rec| !rec.reading_problems.is_empty()) {
            bad.push(format!(
                "{}: {}",
                r.display(),
                rec.reading_problems.join(", ")
            ));
        }
    }
    if !bad.is_empty() {
        let written = match tracked {
            0 => "nothing written".to_string(),
            n => format!(
                "no table written; kept: the {n} trajectories tracked now, in {} with their records",
                opts.tracks_dir.display()
            ),
        };
        bail!(
            "--strict: {} runs could not be tracked or had reading problems, {written}: {}",
            bad.len(),
            bad.join("; ")
        );
    }
    Ok(())
}

/// The JSON report of a statistics run: the groups with their per-run figures, and the
/// warnings (runs left out, rows dropped, reading problems).
pub fn report_json(out: &ProcessOutput) -> Result<String> {
    let mut json: serde_json::Value =
        serde_json::from_str(&tables::groups_json(&out.groups, &out.table4)?)?;
    json["warnings"] = serde_json::json!(out.warnings);
    Ok(serde_json::to_string_pretty(&json)? + "\n")
}

/// What `stats --out` and `process` write under Table 4's Markdown: when runs were left
/// out or kept with problems, the warnings (which the JSON report has too), so that the
/// table's file says what it is missing; empty without warnings.
pub fn warnings_markdown(warnings: &[String]) -> String {
    if warnings.is_empty() {
        return String::new();
    }
    let mut md = String::from("\nWarnings (runs left out, rows dropped, reading problems):\n\n");
    for w in warnings {
        md.push_str(&format!("- {w}\n"));
    }
    md
}

/// The tables [`write_outputs`] writes into its folder, besides the plots.
pub const TABLE_FILES: [&str; 5] = [
    "table4.md",
    "table4.csv",
    "table4.tex",
    "table4.json",
    "table2.md",
];

/// Writes the tables (Markdown, CSV, LaTeX, JSON, Table 2) and the plots into `dir`
/// through the output set; returns the files written. A file to write that is one of
/// `inputs` (a run or the manifest saved under one of these names) is refused before
/// anything is written.
pub fn write_outputs(
    set: &OutputSet,
    out: &ProcessOutput,
    dir: &Path,
    inputs: &[crate::io::outputs::Input],
) -> Result<Vec<PathBuf>> {
    use crate::report::canvas::WriteOptions;
    let not_an_input = |p: &Path| {
        let o = crate::io::outputs::Output {
            flag: "the output",
            path: p,
            kind: crate::io::outputs::OutKind::File,
        };
        crate::io::outputs::check_outputs(inputs, &[o])
    };
    let mut written = Vec::new();
    let mut put = |name: &str, text: String| -> Result<()> {
        let p = dir.join(name);
        not_an_input(&p)?;
        set.write(&p, text.as_bytes())?;
        written.push(p);
        Ok(())
    };
    let [md, csv, tex, json, table2] = TABLE_FILES;
    let table4 = tables::table4_markdown(&out.table4) + &warnings_markdown(&out.warnings);
    put(md, table4)?;
    put(csv, tables::table4_csv(&out.table4))?;
    put(tex, tables::table4_latex(&out.table4))?;
    put(json, report_json(out)?)?;
    put(table2, tables::table2_markdown(&out.groups))?;
    let screen = WriteOptions::screen(2.0);
    let runs: Vec<Vec<PlotRun>> = out
        .runs
        .iter()
        .map(|runs| {
            runs.iter()
                .map(|r| (r.name.as_str(), r.samples.as_slice()))
                .collect()
        })
        .collect();
    for (name, canvas) in results_plots(&out.groups, &runs) {
        let p = dir.join(name);
        not_an_input(&p)?;
        canvas.write(set, &p, &screen)?;
        written.push(p);
    }
    Ok(written)
}
