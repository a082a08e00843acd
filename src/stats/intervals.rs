//! Confidence intervals and tests for the Table 4 statistics (docs/conventions.md,
//! section 5, "Uncertainty"): the Student t interval of a trimmed mean (Tukey–McLaughlin:
//! t with h - 1 degrees of freedom over the h kept values, standard error from the
//! winsorized variance), a seeded bootstrap percentile interval of a trimmed mean, the
//! interval of a trimmed variance (the variance of the h kept values; normal-theory pivot,
//! the chi-square interval when nothing is trimmed), and Welch's unequal-variance t-test
//! of two trimmed means (Yuen–Welch) with its Welch–Satterthwaite interval of their
//! difference. With nothing trimmed they are the textbook t interval, bootstrap of the
//! mean, chi-square interval and Welch test. The distributions are statrs' (and rand_distr's
//! normal for the simulated pivot); nothing here knows about runs or drift. Quantiles of
//! simulated values are [`crate::numeric::quantile_sorted`].
//!
//! Why not a plain t interval over the kept values: they are the middle of the sample, so
//! their spread understates the population's: mean ± t(0.975, h - 1) s_kept / sqrt(h)
//! covers the true mean less often than the Tukey–McLaughlin interval (measured by
//! tests/table4_intervals.rs and tests/interval_coverage.rs). Likewise the kept values' variance is not (h - 1)^-1 sigma^2
//! chi-square(h - 1): [`trimmed_var_interval`] uses its own distribution.
//!
//! An interval is given only where it is defined and meaningful; otherwise the functions
//! return the reason ([`NoInterval`]), never a zero-width or NaN interval.

use crate::numeric::{mean_var, quantile_sorted};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF, Normal, StudentsT};
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// Confidence level of every interval omnitrack reports.
pub const CONFIDENCE: f64 = 0.95;
/// Resamples of the bootstrap intervals.
pub const BOOTSTRAP_RESAMPLES: usize = 10_000;
/// Seed of the bootstrap resampling (ChaCha8, `seed_from_u64`); recorded in table4.json.
pub const BOOTSTRAP_SEED: u64 = 14;
/// Fewest values a bootstrap interval is given for: with fewer, the resamples' means
/// hardly leave the values' range (2 values: the interval is their range, covering the
/// mean in 50 % of samples; 3: about 75 %; 4: about 80 %).
pub const MIN_BOOTSTRAP_VALUES: usize = 5;
/// Simulated normal samples behind the distribution of a trimmed variance
/// ([`trimmed_var_pivot`]).
pub const PIVOT_SAMPLES: usize = 200_000;
/// Seed of that simulation (ChaCha8, `seed_from_u64`).
pub const PIVOT_SEED: u64 = 15;

/// Why an interval is not given (JSON: the `..._na_reason` fields; Markdown: after n/a).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NoInterval {
    /// Fewer than 2 kept values: no spread to estimate.
    #[serde(rename = "fewer than 2 kept runs")]
    FewerThanTwoKept,
    /// Fewer than [`MIN_BOOTSTRAP_VALUES`] values: a bootstrap of so few only spans them.
    #[serde(rename = "fewer than 5 runs to resample")]
    TooFewToResample,
    /// Neither sample has any spread (Welch's test has no standard error).
    #[serde(rename = "no spread in either group")]
    NoSpread,
    /// The runs the interval is made from are all equal (drift rates, or final
    /// orientation errors for the variance): an interval of width 0 would claim certainty.
    #[serde(rename = "no spread among the runs")]
    NoRunSpread,
    /// Printed figures (the paper's table): no runs to compute it from.
    #[serde(rename = "printed figures, no runs")]
    Printed,
    /// A value the interval is made from is not a finite number.
    #[serde(rename = "not a finite number")]
    NotFinite,
}

impl NoInterval {
    /// The reason as text, as in JSON.
    pub fn reason(self) -> &'static str {
        match self {
            NoInterval::FewerThanTwoKept => "fewer than 2 kept runs",
            NoInterval::TooFewToResample => "fewer than 5 runs to resample",
            NoInterval::NoSpread => "no spread in either group",
            NoInterval::NoRunSpread => "no spread among the runs",
            NoInterval::Printed => "printed figures, no runs",
            NoInterval::NotFinite => "not a finite number",
        }
    }
}

/// An interval [low, high], or why there is none.
pub type Interval = Result<[f64; 2], NoInterval>;

/// Why a group's intervals are not given, each None where the interval is (flattened
/// into the JSON group objects as `<interval>_na_reason`, null beside an interval).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct NoIntervals {
    /// Why there is no Student t interval of the mean drift rate.
    #[serde(rename = "drift_mean_ci95_na_reason")]
    pub drift_mean: Option<NoInterval>,
    /// Why there is no bootstrap interval of the mean drift rate.
    #[serde(rename = "drift_mean_boot_ci95_na_reason")]
    pub drift_mean_boot: Option<NoInterval>,
    /// Why there is no interval of the final orientation error's variance.
    #[serde(rename = "final_err_var_ci95_na_reason")]
    pub final_err_var: Option<NoInterval>,
}

impl NoIntervals {
    /// Every interval absent for the same reason.
    pub fn all(why: NoInterval) -> Self {
        NoIntervals {
            drift_mean: Some(why),
            drift_mean_boot: Some(why),
            final_err_var: Some(why),
        }
    }
}

/// The interval if both bounds are finite, else [`NoInterval::NotFinite`].
fn finite(ci: [f64; 2]) -> Interval {
    if ci.iter().all(|b| b.is_finite()) {
        Ok(ci)
    } else {
        Err(NoInterval::NotFinite)
    }
}

/// Count, mean and sample variance (n - 1) of a set of values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// Their sample variance, sum of squared deviations / (n - 1); NaN for n < 2.
    pub var: f64,
}

impl Summary {
    /// The summary of `values`.
    pub fn of(values: &[f64]) -> Summary {
        let n = values.len();
        let (mean, var) = mean_var(values, 1);
        Summary {
            n,
            mean,
            var: if n >= 2 { var } else { f64::NAN },
        }
    }
}

/// A trimmed sample: `n` values, the `(n - kept) / 2` lowest and highest of them dropped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trimmed {
    /// Number of values before trimming.
    pub n: usize,
    /// Number kept (h).
    pub kept: usize,
    /// The trimmed mean: the mean of the kept values.
    pub mean: f64,
    /// The winsorized variance (n - 1): the variance of all n values after the dropped
    /// ones are set to the nearest kept value.
    pub winsor_var: f64,
}

impl Trimmed {
    /// The trimmed sample of `values` with `trim` dropped at each end; None when fewer
    /// than 2 trim + 1 values.
    pub fn of(values: &[f64], trim: usize) -> Option<Trimmed> {
        let n = values.len();
        if n < 2 * trim + 1 {
            return None;
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let kept = &sorted[trim..n - trim];
        Some(Trimmed {
            n,
            kept: kept.len(),
            mean: kept.iter().sum::<f64>() / kept.len() as f64,
            winsor_var: winsorized_var(&sorted, trim),
        })
    }

    /// Standard error of the trimmed mean (Tukey–McLaughlin): s_w / ((1 - 2 g / n)
    /// sqrt(n)) = s_w sqrt(n) / h, s_w the winsorized standard deviation; None for fewer
    /// than 2 kept values.
    pub fn se_mean(&self) -> Option<f64> {
        (self.kept >= 2 && self.winsor_var.is_finite())
            .then(|| self.winsor_var.sqrt() * (self.n as f64).sqrt() / self.kept as f64)
    }

    /// Yuen's squared standard error of the trimmed mean, (n - 1) s_w^2 / (h (h - 1)),
    /// used by [`welch`]; None for fewer than 2 kept values.
    fn yuen_d(&self) -> Option<f64> {
        (self.kept >= 2 && self.winsor_var.is_finite())
            .then(|| (self.n - 1) as f64 * self.winsor_var / (self.kept * (self.kept - 1)) as f64)
    }
}

/// Winsorized variance (n - 1) of `sorted` (ascending): the `trim` lowest set to
/// `sorted[trim]`, the `trim` highest to `sorted[n - 1 - trim]`. NaN for fewer than 2 values.
pub fn winsorized_var(sorted: &[f64], trim: usize) -> f64 {
    let n = sorted.len();
    if n < 2 || n < 2 * trim + 1 {
        return f64::NAN;
    }
    let w: Vec<f64> = sorted
        .iter()
        .map(|&v| v.clamp(sorted[trim], sorted[n - 1 - trim]))
        .collect();
    Summary::of(&w).var
}

/// Two-sided quantile t_{(1 + level) / 2, df} of Student's t distribution.
fn t_quantile(level: f64, df: f64) -> f64 {
    let t = StudentsT::new(0.0, 1.0, df).expect("df > 0 and finite checked by the callers");
    t.inverse_cdf(0.5 + 0.5 * level)
}

/// Student t interval of the trimmed mean (Tukey–McLaughlin): mean ± t_{(1+level)/2,
/// h-1} se, se from [`Trimmed::se_mean`]; with nothing trimmed the textbook
/// mean ± t_{(1+level)/2, n-1} s / sqrt(n).
pub fn t_interval_trimmed_mean(s: &Trimmed, level: f64) -> Interval {
    if s.kept < 2 {
        return Err(NoInterval::FewerThanTwoKept);
    }
    let se = s.se_mean().ok_or(NoInterval::NotFinite)?;
    if se == 0.0 {
        return Err(NoInterval::NoRunSpread);
    }
    let h = t_quantile(level, (s.kept - 1) as f64) * se;
    finite([s.mean - h, s.mean + h])
}

/// Quantile p of the chi-square distribution with `df` degrees of freedom. With 1 degree
/// of freedom it is z^2, z the normal quantile (1 + p) / 2, because statrs' chi-square
/// quantile of 1 degree of freedom is NaN for small p.
fn chi2_quantile(df: f64, p: f64) -> f64 {
    if df == 1.0 {
        let z = Normal::new(0.0, 1.0)
            .expect("standard normal")
            .inverse_cdf(0.5 + 0.5 * p);
        z * z
    } else {
        ChiSquared::new(df).expect("df >= 1").inverse_cdf(p)
    }
}

/// Chi-square interval of the variance of a normal population:
/// [(n-1) var / chi2_{(1+level)/2, n-1}, (n-1) var / chi2_{(1-level)/2, n-1}].
pub fn chi2_variance_interval(s: &Summary, level: f64) -> Interval {
    if s.n < 2 {
        return Err(NoInterval::FewerThanTwoKept);
    }
    if !s.var.is_finite() {
        return Err(NoInterval::NotFinite);
    }
    let df = (s.n - 1) as f64;
    let ss = df * s.var;
    finite([
        ss / chi2_quantile(df, 0.5 + 0.5 * level),
        ss / chi2_quantile(df, 0.5 - 0.5 * level),
    ])
}

/// The distribution of W = V / sigma^2, V the sample variance (h - 1) of the h values kept
/// when the `trim` lowest and highest of n independent N(mu, sigma^2) values are dropped:
/// its mean and its (1 - level) / 2 and (1 + level) / 2 quantiles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimmedVarPivot {
    /// E[W]: the kept values' variance is on average this fraction of sigma^2.
    pub mean: f64,
    /// The lower quantile of W.
    pub lower: f64,
    /// The upper quantile of W.
    pub upper: f64,
}

/// The [`TrimmedVarPivot`] of n values trimmed `trim` at each end. Nothing trimmed: W is
/// chi2(n - 1) / (n - 1) (statrs). Trimmed: the mean and quantiles of W over
/// [`PIVOT_SAMPLES`] simulated samples of n standard normal values (ChaCha8 seeded with
/// [`PIVOT_SEED`]; remembered per n, trim and level). None for fewer than 2 kept values.
pub fn trimmed_var_pivot(n: usize, trim: usize, level: f64) -> Option<TrimmedVarPivot> {
    if n < 2 * trim + 2 || !(0.0..1.0).contains(&level) {
        return None;
    }
    if trim == 0 {
        let df = (n - 1) as f64;
        return Some(TrimmedVarPivot {
            mean: 1.0,
            lower: chi2_quantile(df, 0.5 - 0.5 * level) / df,
            upper: chi2_quantile(df, 0.5 + 0.5 * level) / df,
        });
    }
    type Cache = Mutex<HashMap<(usize, usize, u64), TrimmedVarPivot>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = (n, trim, level.to_bits());
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(p) = cache.lock().ok().and_then(|c| c.get(&key).copied()) {
        return Some(p);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(PIVOT_SEED);
    let mut sample = vec![0.0; n];
    let mut w: Vec<f64> = (0..PIVOT_SAMPLES)
        .map(|_| {
            for v in sample.iter_mut() {
                *v = StandardNormal.sample(&mut rng);
            }
            sample.sort_by(f64::total_cmp);
            Summary::of(&sample[trim..n - trim]).var
        })
        .collect();
    let mean = w.iter().sum::<f64>() / w.len() as f64;
    w.sort_by(f64::total_cmp);
    let p = TrimmedVarPivot {
        mean,
        lower: quantile_sorted(&w, 0.5 - 0.5 * level),
        upper: quantile_sorted(&w, 0.5 + 0.5 * level),
    };
    if let Ok(mut c) = cache.lock() {
        c.insert(key, p);
    }
    Some(p)
}

/// Interval of the trimmed variance theta = E[V] (V the sample variance, h - 1, of the
/// values kept of n, `trim` dropped at each end; theta its mean over such samples, the
/// value V estimates without bias): with the [`TrimmedVarPivot`] of normal values,
/// [mean V / upper, mean V / lower]. Exact for normal values; nothing trimmed, the
/// chi-square interval. Needs at least 2 kept values.
pub fn trimmed_var_interval(n: usize, trim: usize, var: f64, level: f64) -> Interval {
    if n < 2 * trim + 2 {
        return Err(NoInterval::FewerThanTwoKept);
    }
    if !var.is_finite() {
        return Err(NoInterval::NotFinite);
    }
    if var == 0.0 {
        return Err(NoInterval::NoRunSpread);
    }
    let p = trimmed_var_pivot(n, trim, level).ok_or(NoInterval::NotFinite)?;
    finite([p.mean * var / p.upper, p.mean * var / p.lower])
}

/// Bootstrap percentile interval of the trimmed mean: `resamples` resamples of all the
/// `values` with replacement (indices drawn uniformly by a ChaCha8 generator seeded with
/// `seed`), the trimmed mean of each (`trim` dropped at each end, as the estimate), and
/// the (1-level)/2 and (1+level)/2 quantiles of those means. No interval for fewer than 2
/// kept values, fewer than [`MIN_BOOTSTRAP_VALUES`] values, or no resamples.
pub fn bootstrap_trimmed_mean_interval(
    values: &[f64],
    trim: usize,
    resamples: usize,
    seed: u64,
    level: f64,
) -> Interval {
    let n = values.len();
    if n < 2 * trim + 2 {
        return Err(NoInterval::FewerThanTwoKept);
    }
    if n < MIN_BOOTSTRAP_VALUES || resamples == 0 {
        return Err(NoInterval::TooFewToResample);
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(NoInterval::NotFinite);
    }
    if values.iter().all(|v| *v == values[0]) {
        return Err(NoInterval::NoRunSpread);
    }
    let kept = (n - 2 * trim) as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut resample = vec![0.0; n];
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| {
            for v in resample.iter_mut() {
                *v = values[rng.gen_range(0..n)];
            }
            resample.sort_by(f64::total_cmp);
            resample[trim..n - trim].iter().sum::<f64>() / kept
        })
        .collect();
    means.sort_by(f64::total_cmp);
    finite([
        quantile_sorted(&means, 0.5 - 0.5 * level),
        quantile_sorted(&means, 0.5 + 0.5 * level),
    ])
}

/// Welch's unequal-variance comparison of two (trimmed) means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Welch {
    /// mean(a) - mean(b).
    pub diff: f64,
    /// Its interval: diff ± t_{(1+level)/2, df} se.
    pub ci: [f64; 2],
    /// Standard error of the difference, sqrt(d_a + d_b) with Yuen's d of each side
    /// (var / n with nothing trimmed).
    pub se: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: f64,
    /// The t statistic diff / se.
    pub t: f64,
    /// Two-sided p-value of Welch's t-test, 2 P(T_df > |t|).
    pub p_value: f64,
}

/// Welch's t-test of equal (trimmed) means and the interval of mean(a) - mean(b), in
/// Yuen's form for trimmed means: d = (n - 1) s_w^2 / (h (h - 1)) per side,
/// t = diff / sqrt(d_a + d_b), df = (d_a + d_b)^2 / (d_a^2 / (h_a - 1) + d_b^2 / (h_b - 1)).
/// With nothing trimmed, d = s^2 / n: Welch's test. No test when a side keeps fewer than 2
/// values or both spreads are 0 (no standard error): the reason.
pub fn welch(a: &Trimmed, b: &Trimmed, level: f64) -> Result<Welch, NoInterval> {
    if a.kept < 2 || b.kept < 2 {
        return Err(NoInterval::FewerThanTwoKept);
    }
    let da = a.yuen_d().ok_or(NoInterval::NotFinite)?;
    let db = b.yuen_d().ok_or(NoInterval::NotFinite)?;
    let se2 = da + db;
    if se2 <= 0.0 {
        return Err(NoInterval::NoSpread);
    }
    if !se2.is_finite() || !(a.mean - b.mean).is_finite() {
        return Err(NoInterval::NotFinite);
    }
    let df = se2 * se2 / (da * da / (a.kept - 1) as f64 + db * db / (b.kept - 1) as f64);
    let se = se2.sqrt();
    let diff = a.mean - b.mean;
    let t = diff / se;
    let dist = StudentsT::new(0.0, 1.0, df).expect("df > 0");
    let h = t_quantile(level, df) * se;
    Ok(Welch {
        diff,
        ci: [diff - h, diff + h],
        se,
        df,
        t,
        p_value: (2.0 * dist.sf(t.abs())).min(1.0),
    })
}

/// Effective number of independent samples of a series with lag-1 autocorrelation r1
/// (AR(1) approximation): n (1 - r1) / (1 + r1) for r1 > 0, else n; at least 1. r1 is
/// estimated about the mean; series of fewer than 3 values, or constant ones, count n.
pub fn effective_count(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 3 {
        return n as f64;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let ss: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
    if ss <= 0.0 {
        return n as f64;
    }
    let lag: f64 = values
        .windows(2)
        .map(|w| (w[0] - mean) * (w[1] - mean))
        .sum();
    let r1 = lag / ss;
    if r1 <= 0.0 {
        n as f64
    } else {
        (n as f64 * (1.0 - r1) / (1.0 + r1)).max(1.0)
    }
}

/// Standard error of the median of a segment's values: sqrt(pi / 2) s / sqrt(n_eff),
/// with s the sample standard deviation (n - 1) and n_eff [`effective_count`] (the
/// median of n normal values has about pi / 2 times the variance of their mean). None
/// for fewer than 2 values.
pub fn median_se(values: &[f64]) -> Option<f64> {
    let s = Summary::of(values);
    if s.n < 2 {
        return None;
    }
    Some((std::f64::consts::FRAC_PI_2 * s.var / effective_count(values)).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn too_few_values_give_no_interval() {
        let one = Summary::of(&[2.0]);
        assert_eq!(one.n, 1);
        assert!(one.var.is_nan());
        let few = Err(NoInterval::FewerThanTwoKept);
        assert_eq!(chi2_variance_interval(&one, CONFIDENCE), few);
        // Three values trimmed 1 at each end keep one: no interval.
        let t1 = Trimmed::of(&[1.0, 2.0, 4.0], 1).unwrap();
        assert_eq!((t1.kept, t1.mean), (1, 2.0));
        assert_eq!(t_interval_trimmed_mean(&t1, CONFIDENCE), few);
        assert_eq!(trimmed_var_interval(3, 1, 0.5, CONFIDENCE), few);
        assert_eq!(
            bootstrap_trimmed_mean_interval(&[1.0, 2.0, 4.0], 1, 100, 1, CONFIDENCE),
            few
        );
        // Two, three or four values: the bootstrap would only span them.
        for v in [&[2.0, 3.0][..], &[2.0, 3.0, 5.0], &[1.0, 2.0, 3.0, 5.0]] {
            assert_eq!(
                bootstrap_trimmed_mean_interval(v, 0, 100, 1, CONFIDENCE),
                Err(NoInterval::TooFewToResample)
            );
        }
        let two = Trimmed::of(&[1.0, 3.0], 0).unwrap();
        assert_eq!(
            welch(&t1, &two, CONFIDENCE).unwrap_err(),
            NoInterval::FewerThanTwoKept
        );
        assert_eq!(Trimmed::of(&[1.0, 3.0], 1), None);
        assert_eq!(median_se(&[1.0]), None);
        // Both spreads 0: no standard error, no test.
        let c = Trimmed::of(&[1.0, 1.0], 0).unwrap();
        assert_eq!(welch(&c, &c, CONFIDENCE).unwrap_err(), NoInterval::NoSpread);
        // Runs all alike: no interval of width 0 (it would claim certainty); one kept run
        // apart from the rest, an interval again.
        let same = [1.5; 5];
        let none = Err(NoInterval::NoRunSpread);
        let t = Trimmed::of(&same, 1).unwrap();
        assert_eq!(t_interval_trimmed_mean(&t, CONFIDENCE), none);
        assert_eq!(trimmed_var_interval(5, 1, 0.0, CONFIDENCE), none);
        assert_eq!(
            bootstrap_trimmed_mean_interval(&same, 1, 100, 1, CONFIDENCE),
            none
        );
        assert_eq!(
            serde_json::to_value(NoInterval::NoRunSpread).unwrap(),
            NoInterval::NoRunSpread.reason()
        );
        let apart = Trimmed::of(&[1.3, 1.5, 1.55, 1.5, 1.7], 1).unwrap();
        assert!(t_interval_trimmed_mean(&apart, CONFIDENCE).unwrap()[1] > 1.5);
        assert_eq!(
            trimmed_var_interval(5, 1, f64::NAN, CONFIDENCE),
            Err(NoInterval::NotFinite)
        );
        assert_eq!(
            NoInterval::TooFewToResample.reason(),
            "fewer than 5 runs to resample"
        );
        assert_eq!(
            serde_json::to_value(NoInterval::FewerThanTwoKept).unwrap(),
            "fewer than 2 kept runs"
        );
    }

    #[test]
    fn two_values_have_a_finite_variance_interval() {
        // One degree of freedom: chi2(1) quantiles 0.000982069 and 5.023886 (scipy
        // stats.chi2.ppf(0.025, 1), ppf(0.975, 1)), so [s^2 / 5.0239, s^2 / 0.00098207].
        let s = Summary::of(&[1.0, 1.2]);
        let ci = chi2_variance_interval(&s, CONFIDENCE).unwrap();
        assert!(
            (ci[0] - s.var / 5.023_886_187_314_888).abs() < 1e-12 * s.var,
            "{ci:?}"
        );
        assert!(
            (ci[1] / (s.var / 0.000_982_069_117_175_075) - 1.0).abs() < 1e-6,
            "{ci:?}"
        );
        assert_eq!(trimmed_var_interval(2, 0, s.var, CONFIDENCE), Ok(ci));
        // Two degrees of freedom in closed form: chi2(2) quantile p is -2 ln(1 - p).
        let p = trimmed_var_pivot(3, 0, CONFIDENCE).unwrap();
        assert!((p.lower - -(0.975f64.ln())).abs() < 1e-9, "{p:?}");
        assert!((p.upper - -(0.025f64.ln())).abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn trimmed_variance_pivot_of_normal_values() {
        // 3 kept of 5 normal values: the middle of the sample, their variance is on
        // average about 0.36 sigma^2 (0.360 with 200 000 other samples), 8 of 10: 0.534.
        let p5 = trimmed_var_pivot(5, 1, CONFIDENCE).unwrap();
        assert!((p5.mean - 0.360).abs() < 0.005, "{p5:?}");
        assert!((p5.lower - 0.0065).abs() < 0.0008 && (p5.upper - 1.470).abs() < 0.02);
        let p10 = trimmed_var_pivot(10, 1, CONFIDENCE).unwrap();
        assert!((p10.mean - 0.534).abs() < 0.005, "{p10:?}");
        assert!((p10.lower - 0.1174).abs() < 0.003 && (p10.upper - 1.281).abs() < 0.01);
        // Remembered: the same numbers again.
        assert_eq!(trimmed_var_pivot(5, 1, CONFIDENCE), Some(p5));
        // The interval contains the estimate and scales with it.
        let ci = trimmed_var_interval(5, 1, 0.05, CONFIDENCE).unwrap();
        assert!(ci[0] < 0.05 && 0.05 < ci[1], "{ci:?}");
        assert_eq!(
            trimmed_var_interval(5, 1, 0.1, CONFIDENCE).unwrap(),
            [2.0 * ci[0], 2.0 * ci[1]]
        );
    }

    #[test]
    fn winsorizing() {
        // 1, 2, 3, 6, 10 trimmed 1: kept 2, 3, 6 (mean 11/3); winsorized 2, 2, 3, 6, 6
        // (mean 3.8, squared deviations 3.24 + 3.24 + 0.64 + 4.84 + 4.84 = 16.8, / 4).
        let t = Trimmed::of(&[6.0, 1.0, 10.0, 3.0, 2.0], 1).unwrap();
        assert_eq!((t.n, t.kept), (5, 3));
        assert!((t.mean - 11.0 / 3.0).abs() < 1e-12);
        assert!((t.winsor_var - 4.2).abs() < 1e-12);
        // se = sqrt(4.2) sqrt(5) / 3; Yuen's d = 4 * 4.2 / (3 * 2).
        assert!((t.se_mean().unwrap() - (4.2f64 * 5.0).sqrt() / 3.0).abs() < 1e-12);
        assert!((t.yuen_d().unwrap() - 2.8).abs() < 1e-12);
        // Nothing trimmed: the sample variance, se = s / sqrt(n), d = s^2 / n.
        let t0 = Trimmed::of(&[1.0, 2.0, 3.0, 6.0], 0).unwrap();
        assert!((t0.winsor_var - 14.0 / 3.0).abs() < 1e-12);
        assert!((t0.yuen_d().unwrap() - 14.0 / 12.0).abs() < 1e-12);
        assert!((t0.se_mean().unwrap() - (14.0f64 / 12.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn bootstrap_is_seeded_and_brackets_the_mean() {
        let v = [2.4, 2.5, 2.5, 2.6, 2.6, 2.7, 2.8, 2.9, 1.1, 3.4];
        let a = bootstrap_trimmed_mean_interval(&v, 1, 2000, 3, CONFIDENCE).unwrap();
        assert_eq!(
            a,
            bootstrap_trimmed_mean_interval(&v, 1, 2000, 3, CONFIDENCE).unwrap()
        );
        assert_ne!(
            a,
            bootstrap_trimmed_mean_interval(&v, 1, 2000, 4, CONFIDENCE).unwrap()
        );
        assert!(a[0] < 2.625 && 2.625 < a[1], "{a:?}");
        // Resample trimmed means lie within the values' range.
        assert!(a[0] >= 1.1 && a[1] <= 3.4);
        // Constant values: every resample mean would be the value, an interval of width 0.
        assert_eq!(
            bootstrap_trimmed_mean_interval(&[1.5; 5], 1, 100, 1, CONFIDENCE),
            Err(NoInterval::NoRunSpread)
        );
    }

    #[test]
    fn effective_count_of_correlated_and_alternating_series() {
        // Alternating series: negative lag-1 correlation counts every value.
        assert_eq!(effective_count(&[1.0, -1.0, 1.0, -1.0, 1.0, -1.0]), 6.0);
        // A ramp 1..10: lag-1 products about mean 5.5 sum to 57.75 of 82.5 -> r1 = 0.7,
        // n_eff = 10 * 0.3 / 1.7.
        let ramp: Vec<f64> = (1..=10).map(f64::from).collect();
        assert!((effective_count(&ramp) - 30.0 / 17.0).abs() < 1e-12);
        assert_eq!(effective_count(&[2.0; 5]), 5.0);
        // Median SE of two values: s = |a - b| / sqrt 2, n_eff 2.
        let se = median_se(&[1.0, 3.0]).unwrap();
        assert!((se - (std::f64::consts::FRAC_PI_2 * 2.0 / 2.0).sqrt()).abs() < 1e-12);
    }
}
