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

/// Runs a command to completion, its output discarded; returns the wall time in seconds
/// and the peak resident memory of that process in MiB (from `wait4`).
#[cfg(unix)]
pub fn run_peak_rss(cmd: &mut Command, what: &str) -> Result<(f64, f64)> {
    use std::process::Stdio;
    let t = Instant::now();
    let child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .with_context(|| format!("cannot run {what}"))?;
    let pid = libc::pid_t::try_from(child.id()).context("process id out of range")?;
    let mut status: libc::c_int = 0;
    // SAFETY: rusage is plain old data, filled by the kernel; `pid` is our own child, not
    // yet waited for (std's Child is only dropped, which neither waits nor kills).
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    let secs = t.elapsed().as_secs_f64();
    if r != pid {
        bail!("{what}: wait4 failed: {}", std::io::Error::last_os_error());
    }
    if !(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0) {
        bail!("{what} failed (wait status {status})");
    }
    // Linux reports ru_maxrss in KiB.
    Ok((secs, usage.ru_maxrss as f64 / 1024.0))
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
