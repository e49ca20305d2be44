//! Statistics of Monte Carlo figures of merit (thesis Eqs 5.1–5.3).
//!
//! For a sample x (κ_max or β_max over the runs, degrees):
//!
//! ```text
//! m = mean, s = sample std (N − 1), v = s²
//! μ = ln( m² / √(v + m²) )                          (5.2)
//! σ = √( ln( v/m² + 1 ) )                           (5.3)
//! x_p = exp( μ + σ Φ⁻¹(p) )   p = 0.95, 0.997       (5.1, inverted)
//! ```
//!
//! Empirical percentiles use linear interpolation between order statistics
//! (Hyndman & Fan type 7, as NumPy and MATLAB's `quantile` default). Confidence
//! intervals: the mean ± t·s/√N (normal quantile), and distribution-free
//! order-statistic intervals for the empirical percentiles — `None` when N is too
//! small for the tail (the interval would run past the largest sample).

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};

/// Φ⁻¹(p) for the standard normal.
pub fn normal_quantile(p: f64) -> f64 {
    // NOTE: statrs' inverse_cdf is accurate to ~1e-15 for p in (0, 1).
    Normal::standard().inverse_cdf(p)
}

/// Log-normal fit by moments (Eqs 5.2–5.3): returns (μ, σ).
pub fn lognormal_fit(mean: f64, std: f64) -> (f64, f64) {
    let m = mean;
    let v = std * std;
    let mu = (m * m / (v + m * m).sqrt()).ln();
    let sigma = (v / (m * m) + 1.0).ln().sqrt();
    (mu, sigma)
}

/// The one-sided p-quantile of the log-normal fitted to (mean, std).
pub fn lognormal_percentile(mean: f64, std: f64, p: f64) -> f64 {
    let (mu, sigma) = lognormal_fit(mean, std);
    (mu + sigma * normal_quantile(p)).exp()
}

/// CDF of the log-normal fitted to (mean, std), at x: ½ + ½ erf((ln x − μ)/(σ√2)).
pub fn lognormal_cdf(mean: f64, std: f64, x: f64) -> f64 {
    let (mu, sigma) = lognormal_fit(mean, std);
    if x <= 0.0 {
        return 0.0;
    }
    if sigma == 0.0 {
        return if x.ln() >= mu { 1.0 } else { 0.0 };
    }
    Normal::standard().cdf((x.ln() - mu) / sigma)
}

/// Empirical p-quantile of an ascending-sorted sample (type 7).
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let h = (n - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// A 95 % confidence interval; bounds are `None` where N cannot support them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Lower bound.
    pub lo: Option<f64>,
    /// Upper bound.
    pub hi: Option<f64>,
}

/// Distribution-free 95 % order-statistic interval for the p-quantile
/// (normal approximation to the binomial rank distribution).
///
/// NOTE: ranks j, k = Np ∓ 1.96√(Np(1−p)) rounded outward; if k exceeds N the
/// upper bound is unknown: the sample is too small to bound that tail.
pub fn quantile_ci_sorted(sorted: &[f64], p: f64) -> Interval {
    let n = sorted.len() as f64;
    if sorted.is_empty() {
        return Interval { lo: None, hi: None };
    }
    let half = 1.959_963_984_540_054 * (n * p * (1.0 - p)).sqrt();
    let j = (n * p - half).floor();
    let k = (n * p + half).ceil() + 1.0;
    let lo = if j >= 1.0 { Some(sorted[j as usize - 1]) } else { None };
    let hi = if k <= n { Some(sorted[k as usize - 1]) } else { None };
    Interval { lo, hi }
}

/// Summary statistics of one figure of merit over a study.
///
/// The first eight fields are the `--json` contract (the `--json` contract in the README).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (N − 1).
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Empirical 95th percentile.
    pub p95: f64,
    /// Empirical 99.7th percentile.
    pub p997: f64,
    /// Log-normal-fit 95th percentile (Eqs 5.1–5.3).
    pub p95_lognormal: f64,
    /// Log-normal-fit 99.7th percentile.
    pub p997_lognormal: f64,
    /// Number of samples.
    pub n: usize,
    /// 95 % confidence interval of the mean.
    pub mean_ci95: Interval,
    /// 95 % order-statistic confidence interval of the empirical p95.
    pub p95_ci95: Interval,
    /// 95 % order-statistic confidence interval of the empirical p99.7 (`hi` is null
    /// when N < about 2000: too few runs for a 99.7 % claim).
    pub p997_ci95: Interval,
}

impl Summary {
    /// Computes the summary of `values` (any order; sorted internally).
    pub fn from_values(values: &[f64]) -> Self {
        let mut s: Vec<f64> = values.to_vec();
        s.sort_by(f64::total_cmp);
        Self::from_sorted(&s)
    }

    /// Computes the summary of an ascending-sorted sample.
    pub fn from_sorted(s: &[f64]) -> Self {
        let n = s.len();
        // NOTE: two-pass mean/variance (exact enough and order-independent for a sorted
        // input, so results do not depend on thread count).
        let mean = s.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            s.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        let std = var.sqrt();
        let half = 1.959_963_984_540_054 * std / (n as f64).sqrt();
        Self {
            mean,
            std,
            min: s.first().copied().unwrap_or(f64::NAN),
            max: s.last().copied().unwrap_or(f64::NAN),
            p95: quantile_sorted(s, 0.95),
            p997: quantile_sorted(s, 0.997),
            p95_lognormal: lognormal_percentile(mean, std, 0.95),
            p997_lognormal: lognormal_percentile(mean, std, 0.997),
            n,
            mean_ci95: Interval {
                lo: Some(mean - half),
                hi: Some(mean + half),
            },
            p95_ci95: quantile_ci_sorted(s, 0.95),
            p997_ci95: quantile_ci_sorted(s, 0.997),
        }
    }

    /// The value at a requirement level.
    pub fn at(&self, level: Level) -> f64 {
        match level {
            Level::Mean => self.mean,
            Level::P95 => self.p95,
            Level::P997 => self.p997,
            Level::P95Lognormal => self.p95_lognormal,
            Level::P997Lognormal => self.p997_lognormal,
        }
    }
}

/// A statistic at a requirement level with its 95 % confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimated {
    /// The statistic on the whole sample.
    pub value: f64,
    /// 95 % confidence interval (bounds `None` where the sample cannot support them).
    pub ci95: Interval,
}

/// Two studies compared at one level on common random numbers: run i of `a` and run
/// i of `b` saw the same dispersed conditions, so the scatter they share cancels in
/// the difference (docs/balancing.md, "The check and the ranking").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Paired {
    /// The level both are judged at.
    pub level: Level,
    /// Runs used: those whose values are finite in both studies.
    pub runs: usize,
    pub a: Estimated,
    pub b: Estimated,
    /// b − a at the level, with the interval of the paired runs.
    pub difference: Estimated,
}

impl Paired {
    /// Whether the paired interval of b − a contains zero (the two agree within the
    /// Monte Carlo noise); `true` when the interval is unknown.
    pub fn agree(&self) -> bool {
        let ci = self.difference.ci95;
        ci.lo.is_none_or(|lo| lo <= 0.0) && ci.hi.is_none_or(|hi| hi >= 0.0)
    }
}

/// The level statistic of a sample in any order (what [`Summary::at`] gives), without
/// the rest of the summary: the inner loop of the bootstrap.
fn level_statistic(values: &mut [f64], level: Level) -> f64 {
    let n = values.len();
    let mean_std = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n.max(2) - 1) as f64;
        (m, var.sqrt())
    };
    let quantile = |v: &mut [f64], p: f64| {
        // Type 7: the order statistics at floor(h) and floor(h) + 1.
        let h = (n - 1) as f64 * p;
        let lo = h.floor() as usize;
        let (_, &mut x_lo, rest) = v.select_nth_unstable_by(lo, f64::total_cmp);
        let x_hi = rest.iter().copied().fold(f64::INFINITY, f64::min);
        if lo + 1 < n {
            x_lo + (h - lo as f64) * (x_hi - x_lo)
        } else {
            x_lo
        }
    };
    match level {
        Level::Mean => mean_std(values).0,
        Level::P95Lognormal => {
            let (m, s) = mean_std(values);
            lognormal_percentile(m, s, 0.95)
        }
        Level::P997Lognormal => {
            let (m, s) = mean_std(values);
            lognormal_percentile(m, s, 0.997)
        }
        Level::P95 => quantile(values, 0.95),
        Level::P997 => quantile(values, 0.997),
    }
}

/// Resamples of every bootstrap interval ([`paired`], [`estimate`]).
const BOOTSTRAP_RESAMPLES: usize = 1000;

/// Compares two studies of the same runs at `level`: each one's statistic and the
/// difference b − a, with 95 % confidence intervals from a paired bootstrap (the same
/// resampled run indices for both, so what the runs share cancels).
///
/// NOTE: 1000 bootstrap resamples (seeded from `seed`, so the result is reproducible)
/// put the 2.5 % and 97.5 % points of the bootstrap distribution within a few per cent
/// of its width; a percentile interval needs no normality of the level statistic.
/// For the empirical levels the intervals are `None` when the sample cannot bound
/// that percentile ([`quantile_ci_sorted`]), as in the statistics tables.
pub fn paired(a: &[f64], b: &[f64], level: Level, seed: u64) -> Paired {
    const RESAMPLES: usize = BOOTSTRAP_RESAMPLES;
    let (a, b): (Vec<f64>, Vec<f64>) = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .unzip();
    let n = a.len();
    let (va, vb) = (Summary::from_values(&a).at(level), Summary::from_values(&b).at(level));
    let (mut ra, mut rb, mut rd) = (Vec::new(), Vec::new(), Vec::new());
    if can_bootstrap(&a, level) {
        use rand::RngExt;
        let mut rng = bootstrap_rng(seed);
        let (mut xa, mut xb) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..RESAMPLES {
            for k in 0..n {
                let i = rng.random_range(0..n);
                xa[k] = a[i];
                xb[k] = b[i];
            }
            let (sa, sb) = (level_statistic(&mut xa, level), level_statistic(&mut xb, level));
            ra.push(sa);
            rb.push(sb);
            rd.push(sb - sa);
        }
    }
    let ci = |v: &mut Vec<f64>| {
        if v.is_empty() {
            Interval { lo: None, hi: None }
        } else {
            central_95(v)
        }
    };
    Paired {
        level,
        runs: n,
        a: Estimated {
            value: va,
            ci95: ci(&mut ra),
        },
        b: Estimated {
            value: vb,
            ci95: ci(&mut rb),
        },
        difference: Estimated {
            value: vb - va,
            ci95: ci(&mut rd),
        },
    }
}

/// One study's statistic at `level` with its 95 % bootstrap interval: the `a` of
/// [`paired`] with itself, so it is the interval the candidate tables show for rank 1
/// with the same seed.
pub fn estimate(values: &[f64], level: Level, seed: u64) -> Estimated {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len();
    let value = Summary::from_values(&v).at(level);
    if !can_bootstrap(&v, level) {
        return Estimated {
            value,
            ci95: Interval { lo: None, hi: None },
        };
    }
    // The resampled indices of [`paired`] with the same seed (one draw per run), so the
    // interval is the one the paired comparison gives this study.
    use rand::RngExt;
    let mut rng = bootstrap_rng(seed);
    let mut x = vec![0.0; n];
    let mut stats = Vec::with_capacity(BOOTSTRAP_RESAMPLES);
    for _ in 0..BOOTSTRAP_RESAMPLES {
        for xk in x.iter_mut() {
            *xk = v[rng.random_range(0..n)];
        }
        stats.push(level_statistic(&mut x, level));
    }
    Estimated {
        value,
        ci95: central_95(&mut stats),
    }
}

/// Whether `values` (finite) can bound the statistic at `level` by resampling: at
/// least two runs, and for an empirical percentile enough runs for its order-statistic
/// interval to close.
fn can_bootstrap(values: &[f64], level: Level) -> bool {
    let tail = match level {
        Level::P95 => Some(0.95),
        Level::P997 => Some(0.997),
        _ => None,
    };
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    values.len() >= 2 && tail.is_none_or(|p| quantile_ci_sorted(&sorted, p).hi.is_some())
}

/// The bootstrap's random stream for `seed`: [`paired`] and [`estimate`] draw the same
/// resampled indices, so a study's interval is the same in both.
fn bootstrap_rng(seed: u64) -> rand_pcg::Pcg64 {
    crate::random::run_rng(seed, 0x7061_6972_6564)
}

/// The central 95 % of resampled statistics, as an interval (sorts them).
fn central_95(stats: &mut [f64]) -> Interval {
    stats.sort_by(f64::total_cmp);
    Interval {
        lo: Some(quantile_sorted(stats, 0.025)),
        hi: Some(quantile_sorted(stats, 0.975)),
    }
}

/// The statistic a requirement is judged at (docs/scenarios.md, "Requirements check").
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    /// The sample mean.
    Mean,
    /// Empirical 95 %.
    P95,
    /// Empirical 99.7 %.
    P997,
    /// Log-normal 95 %.
    #[serde(rename = "p95_lognormal")]
    P95Lognormal,
    /// Log-normal 99.7 % (default, thesis Chapter 6).
    #[default]
    #[serde(rename = "p997_lognormal")]
    P997Lognormal,
}

impl Level {
    /// A label for people: "99.7 % (log-normal)".
    pub fn label(self) -> &'static str {
        match self {
            Level::Mean => "mean",
            Level::P95 => "95 % (empirical)",
            Level::P997 => "99.7 % (empirical)",
            Level::P95Lognormal => "95 % (log-normal)",
            Level::P997Lognormal => "99.7 % (log-normal)",
        }
    }

    /// The quantile a log-normal fit is read at for this level (a plot's legend): the
    /// level's own for a percentile, the default 99.7 % for the mean.
    pub fn quantile(self) -> f64 {
        match self {
            Level::P95 | Level::P95Lognormal => 0.95,
            Level::Mean | Level::P997 | Level::P997Lognormal => 0.997,
        }
    }

    /// A point of a log-normal fit, not of the runs themselves.
    pub fn is_lognormal(self) -> bool {
        matches!(self, Level::P95Lognormal | Level::P997Lognormal)
    }

    /// The key as written in files and JSON.
    pub fn key(self) -> &'static str {
        match self {
            Level::Mean => "mean",
            Level::P95 => "p95",
            Level::P997 => "p997",
            Level::P95Lognormal => "p95_lognormal",
            Level::P997Lognormal => "p997_lognormal",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_estimate_is_the_paired_comparison_s_own() {
        let a: Vec<f64> = (0..500).map(|i| 1.0 + ((i * 37) % 101) as f64 / 50.0).collect();
        for level in [Level::Mean, Level::P95, Level::P997Lognormal] {
            assert_eq!(estimate(&a, level, 7), paired(&a, &a, level, 7).a, "{level:?}");
        }
    }

    #[test]
    fn lognormal_percentiles_reproduce_tables_5_1_and_5_3() {
        assert!((lognormal_percentile(10.67, 5.91, 0.95) - 21.90).abs() < 0.1);
        assert!((lognormal_percentile(10.67, 5.91, 0.997) - 38.70).abs() < 0.1);
        assert!((lognormal_percentile(4.00, 1.94, 0.95) - 7.70).abs() < 0.1);
        assert!((lognormal_percentile(4.00, 1.94, 0.997) - 12.70).abs() < 0.1);
    }

    #[test]
    fn lognormal_fit_recovers_moments() {
        let (mu, s) = lognormal_fit(3.0, 1.2);
        let mean = (mu + 0.5 * s * s).exp();
        let var = ((s * s).exp() - 1.0) * (2.0 * mu + s * s).exp();
        assert!((mean - 3.0).abs() < 1e-12 && (var.sqrt() - 1.2).abs() < 1e-12);
        assert!((lognormal_cdf(3.0, 1.2, lognormal_percentile(3.0, 1.2, 0.95)) - 0.95).abs() < 1e-9);
    }

    #[test]
    fn summary_of_hand_computed_sample() {
        let s = Summary::from_values(&[4.0, 1.0, 3.0, 2.0, 5.0]);
        assert_eq!(s.mean, 3.0);
        assert!((s.std - 2.5f64.sqrt()).abs() < 1e-15);
        assert_eq!((s.min, s.max), (1.0, 5.0));
        assert!((s.p95 - 4.8).abs() < 1e-12); // h = 4·0.95 = 3.8 → 4 + 0.8·1
        // Too few samples to bound the 99.7 % tail.
        assert_eq!(s.p997_ci95.hi, None);
    }

    #[test]
    fn order_statistic_interval_covers_the_quantile() {
        // Uniform grid 1..=1000: the 95 % quantile ≈ 950.05; the interval brackets it.
        let v: Vec<f64> = (1..=1000).map(|k| k as f64).collect();
        let ci = quantile_ci_sorted(&v, 0.95);
        let (lo, hi) = (ci.lo.unwrap(), ci.hi.unwrap());
        assert!(lo < 950.0 && hi > 951.0 && hi - lo < 40.0, "{lo} {hi}");
        assert_eq!(quantile_ci_sorted(&v, 0.997).hi, None);
    }

    #[test]
    fn level_statistic_agrees_with_the_summary() {
        let v: Vec<f64> = (0..997).map(|k| ((k * 7919) % 1000) as f64 / 100.0 + 0.5).collect();
        let s = Summary::from_values(&v);
        for level in [
            Level::Mean,
            Level::P95,
            Level::P997,
            Level::P95Lognormal,
            Level::P997Lognormal,
        ] {
            let got = level_statistic(&mut v.clone(), level);
            assert!(
                (got - s.at(level)).abs() < 1e-12 * s.at(level),
                "{level:?}: {got} vs {}",
                s.at(level)
            );
        }
    }

    #[test]
    fn paired_difference_cancels_what_the_runs_share() {
        // b = a + 0.1 run by run: the paired difference is 0.1 exactly at the mean, and
        // its interval is far narrower than either study's own.
        let a: Vec<f64> = (0..2000).map(|k| 1.0 + ((k * 7919) % 2000) as f64 / 1000.0).collect();
        let b: Vec<f64> = a.iter().map(|x| x + 0.1).collect();
        let p = paired(&a, &b, Level::Mean, 1);
        assert!((p.difference.value - 0.1).abs() < 1e-12);
        let (lo, hi) = (p.difference.ci95.lo.unwrap(), p.difference.ci95.hi.unwrap());
        assert!((lo - 0.1).abs() < 1e-9 && (hi - 0.1).abs() < 1e-9, "{lo} {hi}");
        let w = p.a.ci95.hi.unwrap() - p.a.ci95.lo.unwrap();
        assert!(w > 0.02, "{w}");
        assert!(!p.agree());
        // Identical studies: difference 0 with a zero-width interval, in agreement.
        let p = paired(&a, &a, Level::P997Lognormal, 1);
        assert_eq!(p.difference.value, 0.0);
        assert_eq!(
            p.difference.ci95,
            Interval {
                lo: Some(0.0),
                hi: Some(0.0)
            }
        );
        assert!(p.agree());
        // Too few runs to bound an empirical 99.7 %: no interval.
        let p = paired(&a[..500], &b[..500], Level::P997, 1);
        assert_eq!(p.difference.ci95.hi, None);
    }
}
