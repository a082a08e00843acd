//! Confidence intervals and tests for the Table 4 statistics (docs/conventions.md,
//! section 5, "Uncertainty"): the Student t interval of a mean, a seeded bootstrap
//! percentile interval of a mean, the chi-square interval of a variance, and Welch's
//! unequal-variance t-test with its Welch–Satterthwaite interval of a difference of
//! means. The distributions are statrs'; nothing here knows about runs or drift.
//!
//! Every interval needs at least 2 values (one degree of freedom): with fewer they are
//! `None`, never a zero-width interval.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use statrs::distribution::{ChiSquared, ContinuousCDF, StudentsT};

/// Confidence level of every interval omnitrack reports.
pub const CONFIDENCE: f64 = 0.95;
/// Resamples of the bootstrap intervals.
pub const BOOTSTRAP_RESAMPLES: usize = 10_000;
/// Seed of the bootstrap resampling (ChaCha8, `seed_from_u64`); recorded in table4.json.
pub const BOOTSTRAP_SEED: u64 = 14;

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
        let mean = values.iter().sum::<f64>() / n as f64;
        let ss: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
        Summary {
            n,
            mean,
            var: if n >= 2 {
                ss / (n - 1) as f64
            } else {
                f64::NAN
            },
        }
    }

    /// The summary from a variance computed with `ddof` (sum of squares / (n - ddof)),
    /// turned into the sample variance (n - 1).
    pub fn from_ddof(n: usize, mean: f64, var_ddof: f64, ddof: usize) -> Summary {
        let var = if n >= 2 && n > ddof {
            var_ddof * (n - ddof) as f64 / (n - 1) as f64
        } else {
            f64::NAN
        };
        Summary { n, mean, var }
    }

    /// Standard error of the mean, sqrt(var / n); None for n < 2.
    pub fn se_mean(&self) -> Option<f64> {
        (self.n >= 2 && self.var.is_finite()).then(|| (self.var / self.n as f64).sqrt())
    }
}

/// Two-sided quantile t_{(1 + level) / 2, df} of Student's t distribution.
fn t_quantile(level: f64, df: f64) -> f64 {
    let t = StudentsT::new(0.0, 1.0, df).expect("df > 0 and finite checked by the callers");
    t.inverse_cdf(0.5 + 0.5 * level)
}

/// Student t interval of the mean: mean ± t_{(1+level)/2, n-1} sqrt(var / n).
pub fn t_interval_mean(s: &Summary, level: f64) -> Option<[f64; 2]> {
    let se = s.se_mean()?;
    let h = t_quantile(level, (s.n - 1) as f64) * se;
    Some([s.mean - h, s.mean + h])
}

/// Chi-square interval of the variance of a normal population:
/// [(n-1) var / chi2_{(1+level)/2, n-1}, (n-1) var / chi2_{(1-level)/2, n-1}].
pub fn chi2_variance_interval(s: &Summary, level: f64) -> Option<[f64; 2]> {
    if s.n < 2 || !s.var.is_finite() {
        return None;
    }
    let df = (s.n - 1) as f64;
    let chi2 = ChiSquared::new(df).expect("df >= 1");
    let ss = df * s.var;
    Some([
        ss / chi2.inverse_cdf(0.5 + 0.5 * level),
        ss / chi2.inverse_cdf(0.5 - 0.5 * level),
    ])
}

/// Quantile of sorted values, linear between order statistics (numpy's default, "type
/// 7"): position p (n - 1) from 0.
fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let pos = p * (sorted.len() - 1) as f64;
    let i = pos.floor() as usize;
    let frac = pos - i as f64;
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + frac * (next - sorted[i]),
        None => sorted[i],
    }
}

/// Bootstrap percentile interval of the mean: `resamples` resamples of `values` with
/// replacement (indices drawn uniformly by a ChaCha8 generator seeded with `seed`), the
/// mean of each, and the (1-level)/2 and (1+level)/2 quantiles of those means. None for
/// fewer than 2 values or no resamples.
pub fn bootstrap_mean_interval(
    values: &[f64],
    resamples: usize,
    seed: u64,
    level: f64,
) -> Option<[f64; 2]> {
    let n = values.len();
    if n < 2 || resamples == 0 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| (0..n).map(|_| values[rng.gen_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    Some([
        quantile_sorted(&means, 0.5 - 0.5 * level),
        quantile_sorted(&means, 0.5 + 0.5 * level),
    ])
}

/// Welch's unequal-variance comparison of two means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Welch {
    /// mean(a) - mean(b).
    pub diff: f64,
    /// Its interval: diff ± t_{(1+level)/2, df} se.
    pub ci: [f64; 2],
    /// Standard error of the difference, sqrt(var_a / n_a + var_b / n_b).
    pub se: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: f64,
    /// The t statistic diff / se.
    pub t: f64,
    /// Two-sided p-value of Welch's t-test, 2 P(T_df > |t|).
    pub p_value: f64,
}

/// Welch's t-test of mean(a) = mean(b) and the interval of mean(a) - mean(b); None when a
/// side has fewer than 2 values or both variances are 0 (no standard error).
pub fn welch(a: &Summary, b: &Summary, level: f64) -> Option<Welch> {
    if a.n < 2 || b.n < 2 || !(a.var.is_finite() && b.var.is_finite()) {
        return None;
    }
    let (va, vb) = (a.var / a.n as f64, b.var / b.n as f64);
    let se2 = va + vb;
    if se2 <= 0.0 {
        return None;
    }
    let df = se2 * se2 / (va * va / (a.n - 1) as f64 + vb * vb / (b.n - 1) as f64);
    let se = se2.sqrt();
    let diff = a.mean - b.mean;
    let t = diff / se;
    let dist = StudentsT::new(0.0, 1.0, df).expect("df > 0");
    let h = t_quantile(level, df) * se;
    Some(Welch {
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
        assert_eq!(t_interval_mean(&one, CONFIDENCE), None);
        assert_eq!(chi2_variance_interval(&one, CONFIDENCE), None);
        assert_eq!(bootstrap_mean_interval(&[2.0], 100, 1, CONFIDENCE), None);
        let two = Summary::of(&[1.0, 3.0]);
        assert_eq!(welch(&one, &two, CONFIDENCE), None);
        assert_eq!(median_se(&[1.0]), None);
        // Both variances 0: no standard error, no test.
        let c = Summary::of(&[1.0, 1.0]);
        assert_eq!(welch(&c, &c, CONFIDENCE), None);
    }

    #[test]
    fn ddof_conversion_and_quantiles() {
        // Values 1, 2, 3, 6: sum of squares 14; ddof 0 variance 3.5 -> sample 14/3.
        let s = Summary::from_ddof(4, 3.0, 3.5, 0);
        assert!((s.var - 14.0 / 3.0).abs() < 1e-12);
        assert_eq!(Summary::of(&[1.0, 2.0, 3.0, 6.0]).var, s.var);
        assert!(Summary::from_ddof(1, 3.0, 0.0, 0).var.is_nan());
        // Type-7 quantiles of 1..5: 0.25 -> 2, 0.1 -> 1.4.
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert!((quantile_sorted(&v, 0.25) - 2.0).abs() < 1e-12);
        assert!((quantile_sorted(&v, 0.1) - 1.4).abs() < 1e-12);
        assert_eq!(quantile_sorted(&v, 1.0), 5.0);
    }

    #[test]
    fn bootstrap_is_seeded_and_brackets_the_mean() {
        let v = [2.4, 2.5, 2.5, 2.6, 2.6, 2.7, 2.8, 2.9];
        let a = bootstrap_mean_interval(&v, 2000, 3, CONFIDENCE).unwrap();
        assert_eq!(a, bootstrap_mean_interval(&v, 2000, 3, CONFIDENCE).unwrap());
        assert_ne!(a, bootstrap_mean_interval(&v, 2000, 4, CONFIDENCE).unwrap());
        assert!(a[0] < 2.625 && 2.625 < a[1], "{a:?}");
        // Resample means lie within the values' range.
        assert!(a[0] >= 2.4 && a[1] <= 2.9);
        // Constant values: every resample mean is the value.
        assert_eq!(
            bootstrap_mean_interval(&[1.5; 4], 100, 1, CONFIDENCE),
            Some([1.5, 1.5])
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
