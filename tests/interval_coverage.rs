//! Coverage of Table 4's 95 % intervals at the group sizes omnitrack is used with (3 kept
//! of 5 runs, 8 kept of 10, trim 1), by Monte Carlo on crafted groups whose true values
//! are known: drift rates mu + s e (e standard normal, or Student t with 3 degrees of
//! freedom: heavy tails), paths of 1.98 to 2.02 m, delta_final = drift x path. The
//! intervals are those of `group_stats`, the code Table 4 uses.
//!
//! True values: the mean drift mu (the distributions are symmetric, so every trimmed mean
//! estimates mu); the trimmed variance theta = E[sigma^2], the mean over 200 000 other
//! groups of the variance of the kept runs' delta_final (the value the sigma^2 interval is
//! for). Each coverage is over 3000 groups (Monte Carlo standard error 0.4 %) and is
//! asserted within 3 points of what the code achieves today.

mod common {
    pub mod figure;
}
use common::figure::figure;

use omnitrack::stats::intervals::{self, CONFIDENCE};
use omnitrack::stats::{group_stats, RunStats};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal, StudentT};
use rayon::prelude::*;

const MU: f64 = 2.6;
const SPREAD: f64 = 0.12;
const GROUPS: u64 = 3000;
const TRUTH_GROUPS: u64 = 200_000;

/// How the drift rates scatter about their mean.
#[derive(Clone, Copy, Debug)]
enum Scatter {
    Normal,
    StudentT3,
}

impl Scatter {
    fn draw(self, rng: &mut ChaCha8Rng) -> f64 {
        match self {
            Scatter::Normal => StandardNormal.sample(rng),
            Scatter::StudentT3 => StudentT::new(3.0).unwrap().sample(rng),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Scatter::Normal => "normal drift",
            Scatter::StudentT3 => "drift scattered as Student t, 3 dof (heavy tails)",
        }
    }
}

/// A run with the given drift rate and path length; only the figures the group
/// statistics use matter.
fn run(drift: f64, length_m: f64) -> RunStats {
    RunStats {
        samples: 100,
        start_frames: [0, 5],
        end_frames: [90, 99],
        p_start_m: [0.0, 0.0],
        p_end_m: [length_m, 0.0],
        phi_start_deg: 0.0,
        phi_end_deg: drift * length_m,
        path_length_m: length_m,
        delta_final_deg: drift * length_m,
        drift_deg_per_m: drift,
        drift_slope_deg_per_m: drift,
        obtained_angle_deg: 45.0,
        expected_angle_deg: 45.0,
        angle_error_deg: 0.0,
        duration_s: 20.0,
        mean_speed_m_s: Some(0.1),
        expected_speed_m_s: None,
        phi_start_se_deg: None,
        phi_end_se_deg: None,
        path_length_se_m: None,
        drift_se_deg_per_m: None,
    }
}

fn group(scatter: Scatter, n: usize, rng: &mut ChaCha8Rng) -> Vec<RunStats> {
    (0..n)
        .map(|_| {
            let d = MU + SPREAD * scatter.draw(rng);
            run(d, rng.gen_range(1.98..2.02))
        })
        .collect()
}

/// The variance (n - 1) of the kept runs' delta_final, the runs trimmed 1 at each end by
/// drift rate.
fn kept_variance(runs: &[RunStats]) -> f64 {
    let mut r: Vec<&RunStats> = runs.iter().collect();
    r.sort_by(|a, b| a.drift_deg_per_m.total_cmp(&b.drift_deg_per_m));
    let kept: Vec<f64> = r[1..r.len() - 1]
        .iter()
        .map(|r| r.delta_final_deg)
        .collect();
    intervals::Summary::of(&kept).var
}

/// theta = E[variance of the kept runs' delta_final] for groups of n.
fn true_trimmed_variance(scatter: Scatter, n: usize) -> f64 {
    let sum: f64 = (0..TRUTH_GROUPS)
        .into_par_iter()
        .map(|k| {
            let mut rng = ChaCha8Rng::seed_from_u64(7_000_000 + k);
            kept_variance(&group(scatter, n, &mut rng))
        })
        .sum();
    sum / TRUTH_GROUPS as f64
}

/// Coverage (%) of the t interval of delta, the bootstrap interval of delta, the interval
/// of sigma^2 and (for comparison) the chi-square interval over the kept runs alone.
fn coverage(scatter: Scatter, n: usize) -> [f64; 4] {
    let theta = true_trimmed_variance(scatter, n);
    let inside = |ci: Option<[f64; 2]>, v: f64| ci.is_some_and(|c| c[0] <= v && v <= c[1]);
    let hits: Vec<[bool; 4]> = (0..GROUPS)
        .into_par_iter()
        .map(|k| {
            let mut rng = ChaCha8Rng::seed_from_u64(k);
            let runs = group(scatter, n, &mut rng);
            let g = group_stats(&runs, 1, 1).unwrap();
            let kept: Vec<f64> = g
                .kept_indices
                .iter()
                .map(|&i| runs[i].delta_final_deg)
                .collect();
            let chi2 =
                intervals::chi2_variance_interval(&intervals::Summary::of(&kept), CONFIDENCE);
            [
                inside(g.drift_mean_ci95_deg_per_m, MU),
                inside(g.drift_mean_boot_ci95_deg_per_m, MU),
                inside(g.final_err_var_ci95_deg2, theta),
                inside(chi2.ok(), theta),
            ]
        })
        .collect();
    let pct = |j: usize| 100.0 * hits.iter().filter(|h| h[j]).count() as f64 / GROUPS as f64;
    [pct(0), pct(1), pct(2), pct(3)]
}

/// A coverage as printed: with a plain word where it is off the nominal 95 % by more than
/// the Monte Carlo error allows.
fn measured(pct: f64) -> String {
    if pct < 93.5 {
        format!("{pct:.1} % (below 95 %: too narrow here)")
    } else if pct > 96.0 {
        format!("{pct:.1} % (above 95 %: a little wide here)")
    } else {
        format!("{pct:.1} %")
    }
}

/// Measures, prints as figures and asserts the coverage at n runs (trim 1) against
/// today's values `want` ([t, bootstrap, sigma^2, chi-square] per scatter), +- 3 points.
fn check(n: usize, want: [(Scatter, [f64; 4]); 2]) {
    let what = [
        "Student t (Tukey–McLaughlin) interval of δ",
        "bootstrap percentile interval of δ",
        "interval of σ² (trimmed variance, normal-theory pivot)",
        "chi-square interval over the kept runs alone (replaced, not used)",
    ];
    for (scatter, want) in want {
        let got = coverage(scatter, n);
        for j in 0..4 {
            figure(
                "statistics",
                &format!("coverage of the 95 % {}", what[j]),
                &format!(
                    "{} kept of {n} runs, {}, {GROUPS} crafted groups",
                    n - 2,
                    scatter.name()
                ),
                &measured(got[j]),
            );
        }
        for j in 0..4 {
            assert!(
                (got[j] - want[j]).abs() <= 3.0,
                "{} at {n} runs, {scatter:?}: coverage {:.1} %, expected {:.1} +- 3",
                what[j],
                got[j],
                want[j]
            );
        }
    }
}

#[test]
fn coverage_at_3_of_5_runs() {
    check(
        5,
        [
            (Scatter::Normal, [92.7, 90.0, 96.2, 94.3]),
            (Scatter::StudentT3, [93.9, 91.2, 94.1, 92.2]),
        ],
    );
}

#[test]
fn coverage_at_8_of_10_runs() {
    check(
        10,
        [
            (Scatter::Normal, [94.2, 92.9, 94.8, 93.0]),
            (Scatter::StudentT3, [95.9, 93.8, 91.0, 88.9]),
        ],
    );
}
