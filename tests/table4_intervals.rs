//! Table 4's uncertainty (issue 14): the intervals and Welch's test against scipy on
//! crafted groups, the coverage of the 95 % t intervals of the mean drift on simulated
//! groups (vehicle model only, no rendering), and the per-run drift standard error
//! against the error that measurement noise really makes.

mod common {
    pub mod figure;
}
use common::figure::figure;

use omnitrack::model::manifest::ExpectedMotion;
use omnitrack::model::trajectory::PoseSample;
use omnitrack::sim::vehicle::{self, GroupOptions, RideType, TruePose, VehicleParams};
use omnitrack::stats::intervals::{self, CONFIDENCE};
use omnitrack::stats::table4::table4_from_groups;
use omnitrack::stats::{group_stats, run_stats, GroupStats, RunStats};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// A 2 m run with the given drift rate and final orientation error; only the figures
/// the group statistics use matter.
fn run(drift: f64, delta: f64) -> RunStats {
    RunStats {
        samples: 100,
        start_frames: [0, 5],
        end_frames: [90, 99],
        p_start_m: [0.0, 0.0],
        p_end_m: [2.0, 0.0],
        phi_start_deg: 0.0,
        phi_end_deg: delta,
        path_length_m: 2.0,
        delta_final_deg: delta,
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

fn runs(drift: &[f64], delta: &[f64]) -> Vec<RunStats> {
    drift.iter().zip(delta).map(|(&d, &e)| run(d, e)).collect()
}

/// The runs `g` was computed from: `a` or `b` (by their mean drift).
fn a_or_b<'a>(g: &GroupStats, a: &'a [RunStats], b: &'a [RunStats]) -> &'a [RunStats] {
    if g.drift_mean_deg_per_m > 2.0 {
        a
    } else {
        b
    }
}

/// E[W] and the 2.5 % and 97.5 % quantiles of W = V / sigma^2, V the variance (h - 1) of
/// the h middle values of n standard normal ones, by 100 000 samples (another generator
/// and seed than omnitrack's).
fn simulated_pivot(n: usize, g: usize) -> (f64, f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let normal = Normal::new(0.0, 1.0).unwrap();
    let mut w: Vec<f64> = (0..100_000)
        .map(|_| {
            let mut x: Vec<f64> = (0..n).map(|_| normal.sample(&mut rng)).collect();
            x.sort_by(f64::total_cmp);
            intervals::Summary::of(&x[g..n - g]).var
        })
        .collect();
    let m = w.iter().sum::<f64>() / w.len() as f64;
    w.sort_by(f64::total_cmp);
    let q = |p: f64| w[(p * (w.len() - 1) as f64).round() as usize];
    (m, q(0.025), q(0.975))
}

fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs().max(1e-300)
}

/// The reference values below were computed with scipy 1.17.1 (numpy 2) on all ten
/// drift rates of each group (trim 1 of 10 = scipy's proportion 0.1) and on the kept
/// runs' final errors for the variance:
///
/// ```text
/// a = np.array([2.5, 2.7, 2.6, 3.4, 2.4, 2.8, 1.1, 2.6, 2.5, 2.9])    (drift, group A)
/// b = np.array([0.9, 0.7, 1.1, 0.4, -0.5, 0.8, 1.3, 0.6, 0.75, 2.0])  (drift, group B)
/// mstats.trimmed_mean_ci(a, limits=(0.1, 0.1), alpha=0.05)    (Tukey–McLaughlin)
/// x = kept delta_final; v = x.var(ddof=1)
/// (7*v/stats.chi2.ppf(0.975, 7), 7*v/stats.chi2.ppf(0.025, 7))
/// r = stats.ttest_ind(a, b, equal_var=False, trim=0.1)           (Yuen–Welch)
/// r.pvalue, r.df, r.confidence_interval(0.95)
/// stats.bootstrap((a,), lambda v, axis: stats.trim_mean(v, 0.1, axis=axis),
///                 n_resamples=10000, method='percentile', random_state=1)
/// ```
#[test]
fn intervals_and_welch_match_scipy() {
    let a = runs(
        &[2.5, 2.7, 2.6, 3.4, 2.4, 2.8, 1.1, 2.6, 2.5, 2.9],
        &[5.0, 5.4, 5.2, 6.8, 4.8, 5.6, 2.2, 5.2, 5.0, 5.8],
    );
    let b = runs(
        &[0.9, 0.7, 1.1, 0.4, -0.5, 0.8, 1.3, 0.6, 0.75, 2.0],
        &[1.9, 1.3, 2.3, 0.7, -1.1, 1.7, 2.5, 1.2, 1.6, 4.1],
    );
    let rel = 1e-9;
    for ddof in [1, 0] {
        // The intervals do not depend on the table's ddof.
        let (ga, gb) = (
            group_stats(&a, 1, ddof).unwrap(),
            group_stats(&b, 1, ddof).unwrap(),
        );
        let t = ga.drift_mean_ci95_deg_per_m.unwrap();
        assert!(close(t[0], 2.448476140647035, rel), "{t:?}");
        assert!(close(t[1], 2.801523859352965, rel), "{t:?}");
        let t = gb.drift_mean_ci95_deg_per_m.unwrap();
        assert!(close(t[0], 0.5124862110178516, rel), "{t:?}");
        assert!(close(t[1], 1.1250137889821485, rel), "{t:?}");
        // The chi-square interval of the kept runs' variance against scipy; the group's
        // own interval of the trimmed variance is that variance over the pivot of 8 kept
        // of 10 normal values, checked against an independent simulation here.
        for (g, want) in [
            (&ga, [0.04871113985208876, 0.4615741910195381]),
            (&gb, [0.15237843748602126, 1.4438987513944526]),
        ] {
            let kept: Vec<f64> = g
                .kept_indices
                .iter()
                .map(|&i| a_or_b(g, &a, &b)[i].delta_final_deg)
                .collect();
            let s = intervals::Summary::of(&kept);
            let v = intervals::chi2_variance_interval(&s, CONFIDENCE).unwrap();
            assert!(
                close(v[0], want[0], rel) && close(v[1], want[1], rel),
                "{v:?}"
            );
            let (m, lo, hi) = simulated_pivot(10, 1);
            let got = g.final_err_var_ci95_deg2.unwrap();
            assert!(close(got[0], m * s.var / hi, 0.02), "{got:?}");
            assert!(close(got[1], m * s.var / lo, 0.03), "{got:?}");
            assert_eq!(g.no_intervals.final_err_var, None);
        }
        // Another generator than scipy's: the percentile bounds agree to the resample
        // means' grid (1/80 deg/m) and the Monte Carlo noise of 10 000 resamples.
        let near = |got: [f64; 2], want: [f64; 2]| {
            (got[0] - want[0]).abs() <= 0.02 && (got[1] - want[1]).abs() <= 0.02
        };
        let boot = ga.drift_mean_boot_ci95_deg_per_m.unwrap();
        assert!(near(boot, [2.2, 2.8625]), "{boot:?}");
        let boot = gb.drift_mean_boot_ci95_deg_per_m.unwrap();
        assert!(near(boot, [0.42484375, 1.19375]), "{boot:?}");
        assert_eq!(ga.bootstrap_seed, 14);
        assert_eq!(ga.bootstrap_resamples, 10_000);

        let t4 = table4_from_groups(&[(45.0, false, &ga), (45.0, true, &gb)]).unwrap();
        let e = t4.rows[0].correction_effect.unwrap();
        assert!(close(e.drift_diff_deg_per_m, 2.625 - 0.81875, 1e-12));
        assert!(
            close(e.p_value.unwrap(), 1.0596697044103945e-07, 1e-7),
            "{e:?}"
        );
        assert!(close(e.welch_df.unwrap(), 11.18868622738657, rel), "{e:?}");
        let ci = e.drift_diff_ci95_deg_per_m.unwrap();
        assert!(close(ci[0], 1.4732365793286346, rel), "{ci:?}");
        assert!(close(ci[1], 2.1392634206713654, rel), "{ci:?}");
    }
}

/// The poses of a simulated run as measured samples, with independent Gaussian noise
/// (`xy_m` on x and y, AR(1) noise of standard deviation `phi_deg` and lag-1
/// correlation `rho` on phi).
fn measured(poses: &[TruePose], xy_m: f64, phi_deg: f64, rho: f64, seed: u64) -> Vec<PoseSample> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = Normal::new(0.0, 1.0).unwrap();
    let mut e_phi = phi_deg * n.sample(&mut rng);
    poses
        .iter()
        .enumerate()
        .map(|(k, p)| {
            if k > 0 {
                e_phi = rho * e_phi + (1.0 - rho * rho).sqrt() * phi_deg * n.sample(&mut rng);
            }
            PoseSample {
                frame: k as u64,
                time_s: p.time_s,
                x_p: p.x_p + xy_m * n.sample(&mut rng),
                y_p: p.y_p + xy_m * n.sample(&mut rng),
                phi_deg: p.phi_deg + e_phi,
                residual_mm: 0.0,
                sigma_xy_mm: None,
                sigma_phi_deg: None,
            }
        })
        .collect()
}

fn expected(ride: &RideType) -> ExpectedMotion {
    ExpectedMotion {
        trajectory_angle_deg: ride.alpha_deg,
        speed_m_s: Some(ride.cruise_speed_mm_s / 1000.0),
    }
}

/// The measured drift rates of `count` runs of a group configuration (ride type,
/// correction), drawn from `seed`; measurement noise 0.2 mm and 0.03 deg per frame.
fn drift_rates(ride: &RideType, correction: bool, count: usize, seed: u64) -> Vec<RunStats> {
    let specs = vehicle::group_run_specs(ride, correction, count, seed, &GroupOptions::default());
    specs
        .par_iter()
        .map(|spec| {
            let poses = vehicle::simulate_run(&VehicleParams::default(), spec).unwrap();
            let samples = measured(&poses, 0.0002, 0.03, 0.0, spec.seed ^ 0x5EED);
            run_stats(&samples, &expected(ride)).unwrap()
        })
        .collect()
}

/// Over many simulated groups of 10 runs (the paper's design, 8 kept), the 95 % t
/// interval of the mean drift contains the configuration's true mean drift in 90 to 99 %
/// of cases. The truth is the plain mean over 1000 further runs of the same configuration
/// (other seeds), not computed by the interval code. Also printed: the coverage of the
/// bootstrap interval, and of a plain t interval over the kept runs alone
/// (mean ± t(0.975, 7) s_kept / sqrt(8)), which omnitrack does not use because their
/// spread understates the runs'.
#[test]
fn t_intervals_cover_the_true_group_mean() {
    let rides = vehicle::paper_ride_types();
    let groups_per_config = 40;
    let (mut covered, mut total) = (0usize, 0usize);
    let (mut boot_covered, mut plain_covered) = (0usize, 0usize);
    let t7 = StudentsT::new(0.0, 1.0, 7.0).unwrap().inverse_cdf(0.975);
    for ride in &rides {
        for correction in [false, true] {
            let truth_runs = drift_rates(ride, correction, 1000, 1_000_003);
            let truth =
                truth_runs.iter().map(|r| r.drift_deg_per_m).sum::<f64>() / truth_runs.len() as f64;
            let hits: Vec<(bool, bool, bool)> = (0..groups_per_config as u64)
                .map(|seed| {
                    let g =
                        group_stats(&drift_rates(ride, correction, 10, seed + 1), 1, 1).unwrap();
                    let t = g.drift_mean_ci95_deg_per_m.unwrap();
                    let b = g.drift_mean_boot_ci95_deg_per_m.unwrap();
                    let plain = t7 * g.drift_std_deg_per_m / (g.kept as f64).sqrt();
                    (
                        t[0] <= truth && truth <= t[1],
                        b[0] <= truth && truth <= b[1],
                        (g.drift_mean_deg_per_m - truth).abs() <= plain,
                    )
                })
                .collect();
            let c = hits.iter().filter(|h| h.0).count();
            eprintln!(
                "{} deg, correction {correction}: true mean drift {truth:.3} deg/m, t interval covers it in {c}/{groups_per_config}",
                ride.alpha_deg
            );
            covered += c;
            boot_covered += hits.iter().filter(|h| h.1).count();
            plain_covered += hits.iter().filter(|h| h.2).count();
            total += groups_per_config;
        }
    }
    let pct = 100.0 * covered as f64 / total as f64;
    let boot_pct = 100.0 * boot_covered as f64 / total as f64;
    let plain_pct = 100.0 * plain_covered as f64 / total as f64;
    figure(
        "statistics",
        "coverage of the 95 % Student t interval of the mean drift (8 of 10 runs kept)",
        &format!("{total} simulated groups, 4 ride types x with/without correction"),
        &format!("{pct:.1} %"),
    );
    figure(
        "statistics",
        "coverage of the 95 % bootstrap percentile interval of the mean drift",
        &format!("{total} simulated groups"),
        &format!("{boot_pct:.1} %"),
    );
    figure(
        "statistics",
        "coverage of a plain t interval over the 8 kept runs alone (not used)",
        &format!("{total} simulated groups"),
        &format!("{plain_pct:.1} %"),
    );
    assert!((90.0..=99.0).contains(&pct), "t coverage {pct:.1} %");
}

/// The per-run drift standard error predicts the drift error that measurement noise
/// makes: the errors (noisy minus noise-free drift) divided by their standard errors have
/// an RMS between 0.7 and 1.4, with independent and with correlated (AR(1), rho 0.6)
/// heading noise.
#[test]
fn per_run_drift_se_matches_the_noise() {
    let ride = &vehicle::paper_ride_types()[1];
    let specs = vehicle::group_run_specs(ride, false, 300, 77, &GroupOptions::default());
    for rho in [0.0, 0.6] {
        let z: Vec<f64> = specs
            .par_iter()
            .map(|spec| {
                let poses = vehicle::simulate_run(&VehicleParams::default(), spec).unwrap();
                let clean =
                    run_stats(&measured(&poses, 0.0, 0.0, 0.0, 0), &expected(ride)).unwrap();
                let noisy = run_stats(
                    &measured(&poses, 0.0003, 0.05, rho, spec.seed),
                    &expected(ride),
                )
                .unwrap();
                (noisy.drift_deg_per_m - clean.drift_deg_per_m) / noisy.drift_se_deg_per_m.unwrap()
            })
            .collect();
        let rms = (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
        figure(
            "statistics",
            "RMS of (drift error / per-run drift SE)",
            &format!("300 simulated runs, phi noise 0.05 deg, lag-1 correlation {rho}"),
            &format!("{rms:.2}"),
        );
        assert!((0.7..=1.4).contains(&rms), "rho {rho}: RMS {rms:.3}");
    }
}
