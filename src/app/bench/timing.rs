//! The benchmarks' timing: best wall times of child processes (alone, or two commands
//! alternately), peak resident memory, and the JSON line a baseline script prints.

use crate::app::bench::RUNS;
use anyhow::{anyhow, bail, Context, Result};
use std::process::Command;
use std::time::Instant;

/// The best wall time (s) of [`RUNS`] runs of `cmd`, and that run's standard output.
pub fn run_timed(cmd: &mut Command, what: &str) -> Result<(f64, String)> {
    run_timed_n(cmd, what, RUNS)
}

/// The best wall time (s) of `runs` runs of `cmd`, and that run's standard output.
pub fn run_timed_n(cmd: &mut Command, what: &str, runs: usize) -> Result<(f64, String)> {
    let mut best: Option<(f64, String)> = None;
    for _ in 0..runs {
        let run = time_once(cmd, what)?;
        if best.as_ref().is_none_or(|b| run.0 < b.0) {
            best = Some(run);
        }
    }
    best.ok_or_else(|| anyhow!("{what}: no run"))
}

/// The best wall times (s) of two commands run alternately, `runs` times each (a, b,
/// a, b...), so that a slow spell of the machine falls on both; with their best runs'
/// standard outputs.
pub fn run_timed_alternately(
    (a, what_a): (&mut Command, &str),
    (b, what_b): (&mut Command, &str),
    runs: usize,
) -> Result<((f64, String), (f64, String))> {
    let mut best: [Option<(f64, String)>; 2] = [None, None];
    for _ in 0..runs {
        for (k, (cmd, what)) in [(&mut *a, what_a), (&mut *b, what_b)]
            .into_iter()
            .enumerate()
        {
            let run = time_once(cmd, what)?;
            if best[k].as_ref().is_none_or(|b| run.0 < b.0) {
                best[k] = Some(run);
            }
        }
    }
    let [Some(ba), Some(bb)] = best else {
        bail!("{what_a}, {what_b}: no run");
    };
    Ok((ba, bb))
}

/// One run of `cmd`: its wall time (s) and standard output; an error with its standard
/// error when it fails.
pub fn time_once(cmd: &mut Command, what: &str) -> Result<(f64, String)> {
    let t = Instant::now();
    let out = cmd.output().with_context(|| format!("cannot run {what}"))?;
    let secs = t.elapsed().as_secs_f64();
    if !out.status.success() {
        bail!(
            "{what} failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok((secs, String::from_utf8_lossy(&out.stdout).into_owned()))
}

/// GNU time, which [`run_peak_rss`] runs each command under (Debian package `time`).
const GNU_TIME: &str = "/usr/bin/time";

/// Runs a command to completion, its output discarded; returns the wall time in seconds
/// and the peak resident memory of that command in MiB.
///
/// The peak comes from GNU time (`%M`), not from this process's own `wait4`: Linux
/// keeps a process's peak across exec, and a child spawned from here shares (vfork) or
/// copies (fork) this process's memory until it execs, so its `ru_maxrss` is at least
/// this process's own peak (the bench's, after rendering 4K clips: 449 MiB reported for
/// a run whose own peak was 74 MiB). GNU time forks the command from its own small
/// process.
#[cfg(unix)]
pub fn run_peak_rss(cmd: &mut Command, what: &str) -> Result<(f64, f64)> {
    use std::process::Stdio;
    if !std::path::Path::new(GNU_TIME).is_file() {
        bail!("{what}: {GNU_TIME} not found: GNU time measures the peak memory (Debian package time; `make deps` installs it)");
    }
    let report = tempfile::NamedTempFile::new().context("a temporary file for GNU time")?;
    let mut timed = Command::new(GNU_TIME);
    timed
        .args(["-f", "%M", "-o"])
        .arg(report.path())
        .arg("--")
        .arg(cmd.get_program())
        .args(cmd.get_args());
    for (k, v) in cmd.get_envs() {
        match v {
            Some(v) => timed.env(k, v),
            None => timed.env_remove(k),
        };
    }
    if let Some(d) = cmd.get_current_dir() {
        timed.current_dir(d);
    }
    let t = Instant::now();
    let status = timed
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .with_context(|| format!("cannot run {what}"))?;
    let secs = t.elapsed().as_secs_f64();
    if !status.success() {
        bail!("{what} failed ({status})");
    }
    let text = std::fs::read_to_string(report.path())
        .with_context(|| format!("{what}: cannot read GNU time's report"))?;
    // GNU time reports the maximum resident set size in KiB, on the last line.
    let kib: f64 = text
        .lines()
        .last()
        .and_then(|l| l.trim().parse().ok())
        .ok_or_else(|| anyhow!("{what}: GNU time wrote no peak memory ({text:?})"))?;
    Ok((secs, kib / 1024.0))
}

/// The last JSON object line of a baseline script's standard output.
pub fn json_line(stdout: &str, what: &str) -> Result<serde_json::Value> {
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .ok_or_else(|| anyhow!("{what}: no JSON output"))?;
    serde_json::from_str(line).with_context(|| format!("{what}: bad JSON"))
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    #[test]
    fn peak_memory_is_the_commands_own_not_the_benchs() {
        // This process holds 300 MiB, every page touched, while it runs the commands.
        let held = vec![1u8; 300 << 20];
        let (_, small_mib) = run_peak_rss(&mut Command::new("true"), "true").unwrap();
        let mut python = Command::new("python3");
        python.args(["-c", "b = b'x' * (200 << 20)"]);
        let (_, python_mib) = run_peak_rss(&mut python, "python3").unwrap();
        std::hint::black_box(&held);
        assert!(small_mib < 20.0, "{small_mib} MiB");
        assert!(python_mib > 200.0 && python_mib < 260.0, "{python_mib} MiB");
    }
}
