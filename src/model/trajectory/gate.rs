//! The speed gate: a step of P faster than the robot can drive is impossible
//! ([`impossible_step`], used by the tracker frame by frame), and a run read from a file is
//! cleaned by it ([`drop_impossible`]: wild rows dropped by name, a run with too many or
//! with a jump that stays left out).
//!
//! # What it owns and may use
//! The gate's rule and its messages; it uses only [`super::PoseSample`].

use super::PoseSample;
use std::path::Path;

/// Measurement slack of the speed gate (m): a step may exceed the fastest plausible speed
/// times its time by this much (two measurements' errors add up; at the tracker's
/// hundredths of a millimetre it is ample, and a mis-read marker is metres off).
pub const SPEED_GATE_SLACK_M: f64 = 0.005;

/// The speed gate, for tracking (a frame's measurement left out and flagged) and for
/// cleaning trajectories (a row dropped as an outlier): P cannot have gone from `from` to
/// `to` when the step between them is longer than `max_speed_m_s` times the time between
/// them plus [`SPEED_GATE_SLACK_M`] of measurement slack:
/// |P_to - P_from| > max_speed_m_s (t_to - t_from) + slack.
pub fn impossible_step(from: &PoseSample, to: &PoseSample, max_speed_m_s: f64) -> bool {
    let step_m = (to.x_p - from.x_p).hypot(to.y_p - from.y_p);
    step_m > max_speed_m_s * (to.time_s - from.time_s) + SPEED_GATE_SLACK_M
}

/// How many of the samples after it a sample must reach ([`impossible_step`] false) to
/// anchor the speed gate ([`impossible_steps`]).
const ANCHOR_AGREEMENT: usize = 2;

/// The first sample that the next [`ANCHOR_AGREEMENT`] samples are reachable from: where
/// the gate starts, so that a wild first row is judged by the rows after it instead of
/// judging them. 0 when none is (the gate then flags most rows).
fn gate_anchor(samples: &[PoseSample], max_speed_m_s: f64) -> usize {
    (0..samples.len())
        .find(|&i| {
            samples[i + 1..]
                .iter()
                .take(ANCHOR_AGREEMENT)
                .all(|n| !impossible_step(&samples[i], n, max_speed_m_s))
        })
        .unwrap_or(0)
}

/// Indices of the samples that no robot could have reached, in order: from the anchor
/// (`gate_anchor`) forwards, a sample is flagged when the step from the last plausible
/// sample before it fails the speed gate ([`impossible_step`]), and backwards likewise
/// for the samples before the anchor. One wild row is flagged alone, the first one too;
/// the rows after it are measured against the row before.
pub fn impossible_steps(samples: &[PoseSample], max_speed_m_s: f64) -> Vec<usize> {
    if samples.is_empty() {
        return Vec::new();
    }
    let a = gate_anchor(samples, max_speed_m_s);
    let mut flagged = Vec::new();
    let mut last = &samples[a];
    for i in (0..a).rev() {
        if impossible_step(&samples[i], last, max_speed_m_s) {
            flagged.push(i);
        } else {
            last = &samples[i];
        }
    }
    flagged.reverse();
    let mut last = &samples[a];
    for (i, s) in samples.iter().enumerate().skip(a + 1) {
        if impossible_step(last, s, max_speed_m_s) {
            flagged.push(i);
        } else {
            last = s;
        }
    }
    flagged
}

/// Where P jumps and stays: a flagged row (`flagged`, from [`impossible_steps`]) next to a
/// kept row that it can reach. The gate caught up with the jump after enough time had
/// passed, so the rows on one side of it follow the flagged ones, not the rows on the
/// other side: two inconsistent parts (a marker read elsewhere for a while, a floor frame
/// changed within the file), not wild rows. The flagged and the kept row's indices.
pub fn lasting_jump(
    samples: &[PoseSample],
    flagged: &[usize],
    max_speed_m_s: f64,
) -> Option<(usize, usize)> {
    let kept = |j: usize| j < samples.len() && flagged.binary_search(&j).is_err();
    flagged.iter().find_map(|&i| {
        [i.wrapping_sub(1), i + 1]
            .into_iter()
            .filter(|&j| kept(j))
            .find(|&j| {
                let (a, b) = if j < i { (j, i) } else { (i, j) };
                !impossible_step(&samples[a], &samples[b], max_speed_m_s)
            })
            .map(|j| (i, j))
    })
}

/// The reason a run with a lasting jump ([`lasting_jump`]: the flagged row `i` next to the
/// kept row `j` it can reach) is not used: the lines on both sides of the jump and its size.
fn jump_reason(
    samples: &[PoseSample],
    flagged: &[usize],
    lines: &[u64],
    (i, j): (usize, usize),
    max_speed_m_s: f64,
) -> String {
    // The block of consecutive flagged rows holding i; the kept row across it from j.
    let is_flagged = |n: usize| flagged.binary_search(&n).is_ok();
    let (mut first, mut last) = (i, i);
    while first > 0 && is_flagged(first - 1) {
        first -= 1;
    }
    while is_flagged(last + 1) {
        last += 1;
    }
    // The jump: into the block from the kept row before it when j follows the block, out
    // of the block into the kept row after it when j precedes it.
    let (a, b) = if j > i {
        (first.checked_sub(1).unwrap_or(j), first)
    } else {
        (last, (last + 1).min(samples.len() - 1))
    };
    let (p, q) = (&samples[a], &samples[b]);
    format!(
        "P jumps by {:.3} m (faster than {max_speed_m_s} m/s) between lines {} and {}, and line {} follows the jump: two inconsistent parts (a marker read elsewhere for a while?), not wild rows; check the run",
        (p.x_p - q.x_p).hypot(p.y_p - q.y_p),
        lines[a.min(b)],
        lines[a.max(b)],
        lines[j]
    )
}

/// Largest share of a run's rows that may be dropped as impossible before the whole run
/// is left out ([`drop_impossible`]).
pub const MAX_IMPOSSIBLE_SHARE: f64 = 0.05;

/// Cleans a trajectory read from `file` (`lines`: each sample's line in it): the samples
/// without the rows no robot could have reached ([`impossible_steps`]), each dropped row
/// named with its file and line in a warning. The run is not to be used, `Err` with the
/// reason, when more than [`MAX_IMPOSSIBLE_SHARE`] of the rows are impossible, or when P
/// jumps and stays ([`lasting_jump`]).
pub fn drop_impossible(
    file: &Path,
    samples: Vec<PoseSample>,
    lines: &[u64],
    max_speed_m_s: f64,
    warnings: &mut Vec<String>,
) -> std::result::Result<Vec<PoseSample>, String> {
    let bad = impossible_steps(&samples, max_speed_m_s);
    if bad.is_empty() {
        return Ok(samples);
    }
    if let Some((i, j)) = lasting_jump(&samples, &bad, max_speed_m_s) {
        return Err(jump_reason(&samples, &bad, lines, (i, j), max_speed_m_s));
    }
    for &i in &bad {
        warnings.push(format!(
            "{}: line {}: P at ({:.3}, {:.3}) m is reached faster than {max_speed_m_s} m/s: row dropped as an outlier",
            file.display(),
            lines[i],
            samples[i].x_p,
            samples[i].y_p
        ));
    }
    if bad.len() as f64 > MAX_IMPOSSIBLE_SHARE * samples.len() as f64 {
        return Err(format!(
            "more than {:.0} % of its rows are faster than {max_speed_m_s} m/s",
            100.0 * MAX_IMPOSSIBLE_SHARE
        ));
    }
    Ok(samples
        .into_iter()
        .enumerate()
        .filter(|(i, _)| bad.binary_search(i).is_err())
        .map(|(_, s)| s)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight run at 0.1 m/s along x, 30 rows a second for 3 s, with `shift` (m, along
    /// y) added to the rows in `shifted`.
    fn straight_run(shifted: std::ops::Range<usize>, shift: f64) -> Vec<PoseSample> {
        (0..90)
            .map(|i| PoseSample {
                frame: i as u64,
                time_s: i as f64 / 30.0,
                x_p: 0.1 * i as f64 / 30.0,
                y_p: if shifted.contains(&i) { shift } else { 0.0 },
                phi_deg: 0.0,
                residual_mm: 0.0,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            })
            .collect()
    }

    fn cleaned(s: Vec<PoseSample>) -> (std::result::Result<Vec<PoseSample>, String>, Vec<String>) {
        let lines: Vec<u64> = (2..2 + s.len() as u64).collect();
        let mut w = Vec::new();
        let r = drop_impossible(Path::new("r.csv"), s, &lines, 1.5, &mut w);
        (r, w)
    }

    #[test]
    fn a_wild_first_row_is_dropped_alone_and_the_rows_after_it_are_kept() {
        let (r, w) = cleaned(straight_run(0..1, 0.5));
        let kept = r.unwrap();
        assert_eq!(kept.len(), 89);
        assert_eq!(kept[0].frame, 1);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].starts_with("r.csv: line 2: P at (0.000, 0.500) m"),
            "{w:?}"
        );
        // A wild row mid-run, likewise.
        let (r, w) = cleaned(straight_run(40..41, 0.5));
        assert_eq!(r.unwrap().len(), 89);
        assert!(w.len() == 1 && w[0].starts_with("r.csv: line 42:"), "{w:?}");
    }

    #[test]
    fn a_jump_that_stays_leaves_the_run_out_naming_its_lines() {
        // From row 60 on, P is 0.5 m off: the gate flags rows 60 to 69 and then catches
        // up (0.33 s at 1.5 m/s); the rows after follow the jump.
        let (r, w) = cleaned(straight_run(60..90, 0.5));
        let why = r.unwrap_err();
        assert!(
            why.starts_with("P jumps by 0.500 m (faster than 1.5 m/s) between lines 61 and 62, and line 71 follows the jump"),
            "{why}"
        );
        assert!(w.is_empty(), "{w:?}");
        // The same at the start: rows 0 to 29 off, then the true rows.
        let (r, _) = cleaned(straight_run(0..30, 0.5));
        assert!(r.unwrap_err().starts_with("P jumps by 0.500 m"));
        // Two wild rows side by side at one place are still two wild rows.
        let (r, w) = cleaned(straight_run(40..42, 0.5));
        assert_eq!(r.unwrap().len(), 88);
        assert_eq!(w.len(), 2, "{w:?}");
    }
}
