//! The inverted torsion pendulum (thesis §4.3.1, Eqs 4.21–4.24).
//!
//! ```text
//! T = 2π √(I_total / k)                      (4.21–4.23)
//! I_body = k T² / (2π)² − I_setup            (4.24)
//! k = 4π² I_c / (T_c² − T_0²)                (calibration body of certified MOI I_c)
//! I_setup,f = k T_f² / (4π²)                 (fixture tare)
//! ```
//!
//! A *period set* is n readings of one configuration. Its mean is used; its standard
//! uncertainty is u(T̄) = max(s, timer_u)/√n (Type A scatter with the timer's
//! per-reading uncertainty as a floor, docs/measurement.md).

use serde::Serialize;
use std::f64::consts::PI;

/// 4π², the factor between k T² and I.
pub const FOUR_PI2: f64 = 4.0 * PI * PI;

/// MOI (kg·m²) of whatever oscillates with period `period_s` on stiffness `k`.
#[inline]
pub fn inertia_from_period(k_nm_per_rad: f64, period_s: f64) -> f64 {
    k_nm_per_rad * period_s * period_s / FOUR_PI2
}

/// Period (s) of an oscillator of MOI `inertia` on stiffness `k` (Eq 4.21).
#[inline]
pub fn period_from_inertia(k_nm_per_rad: f64, inertia_kg_m2: f64) -> f64 {
    2.0 * PI * (inertia_kg_m2 / k_nm_per_rad).sqrt()
}

/// Stiffness from a calibration body: k = 4π² I_c/(T_c² − T_0²) (N·m/rad).
#[inline]
pub fn stiffness_from_calibration(inertia_c_kg_m2: f64, t_empty_s: f64, t_loaded_s: f64) -> f64 {
    FOUR_PI2 * inertia_c_kg_m2 / (t_loaded_s * t_loaded_s - t_empty_s * t_empty_s)
}

/// One reading of a set, with where it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reading {
    /// Period (s).
    pub period_s: f64,
    /// Line in the CSV file (1-based, header = line 1).
    pub line: u64,
    /// The user excluded it (`--exclude SET:LINE`).
    pub excluded: bool,
}

/// Statistics of a period set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetStats {
    /// Set name.
    pub name: String,
    /// Readings used (excluded ones not counted).
    pub n: usize,
    /// Mean period (s).
    pub mean_s: f64,
    /// Sample standard deviation of one reading (s).
    pub std_s: f64,
    /// Standard uncertainty of the mean: max(s, timer_u)/√n (s).
    pub u_mean_s: f64,
    /// CSV lines flagged as outliers (modified z-score > 3.5), kept unless excluded.
    pub outlier_lines: Vec<u64>,
    /// CSV lines excluded by the user.
    pub excluded_lines: Vec<u64>,
    /// The mean came from a timestamp fit over many cycles rather than single periods.
    pub from_timestamps: bool,
    /// Damping ratio ζ from the amplitude decay, when amplitudes were given.
    pub damping_ratio: Option<f64>,
}

/// Threshold of the modified z-score (Iglewicz & Hoaglin 1993).
pub const OUTLIER_Z: f64 = 3.5;

/// Median and robust scale (MAD/0.6745, a normal-consistent σ) of a sample, the
/// centre and unit of the modified z-score; `None` for fewer than 3 values or a zero scale.
///
/// NOTE: when more than half the readings are identical (MAD = 0) the MAD is replaced
/// by 1.253314·(mean absolute deviation) (the same normal-consistent scale); when
/// that is 0 too, there is no scale and nothing is an outlier.
pub fn robust_center_scale(values: &[f64]) -> Option<(f64, f64)> {
    if values.len() < 3 {
        return None;
    }
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    let med = median_sorted(&v);
    let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let mad = median_sorted(&dev);
    let scale = if mad > 0.0 {
        mad / 0.6745
    } else {
        1.253314 * dev.iter().sum::<f64>() / dev.len() as f64
    };
    (scale > 0.0 && scale.is_finite()).then_some((med, scale))
}

/// Median of a sample (`NaN` when empty).
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    median_sorted(&v)
}

/// Lines whose modified z-score M = 0.6745 (x − median)/MAD exceeds 3.5
/// (centre and scale from [`robust_center_scale`]).
pub fn outliers(readings: &[(f64, u64)]) -> Vec<u64> {
    let v: Vec<f64> = readings.iter().map(|r| r.0).collect();
    let Some((med, scale)) = robust_center_scale(&v) else {
        return Vec::new();
    };
    readings
        .iter()
        .filter(|(x, _)| ((x - med) / scale).abs() > OUTLIER_Z)
        .map(|(_, l)| *l)
        .collect()
}

fn median_sorted(v: &[f64]) -> f64 {
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Statistics of a set of single-period readings.
pub fn set_stats(name: &str, readings: &[Reading], timer_u_s: f64) -> SetStats {
    let used: Vec<(f64, u64)> = readings
        .iter()
        .filter(|r| !r.excluded)
        .map(|r| (r.period_s, r.line))
        .collect();
    let n = used.len();
    let mean = used.iter().map(|r| r.0).sum::<f64>() / n.max(1) as f64;
    let std = if n > 1 {
        (used.iter().map(|r| (r.0 - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    SetStats {
        name: name.to_string(),
        n,
        mean_s: mean,
        std_s: std,
        u_mean_s: std.max(timer_u_s) / (n.max(1) as f64).sqrt(),
        outlier_lines: outliers(&used),
        excluded_lines: readings.iter().filter(|r| r.excluded).map(|r| r.line).collect(),
        from_timestamps: false,
        damping_ratio: None,
    }
}

/// One beam-crossing timestamp of a long oscillation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Time of the crossing (s).
    pub t_s: f64,
    /// Oscillation amplitude at that cycle (any unit), if the sensor reports it.
    pub amplitude: Option<f64>,
    /// Cycle number k of the crossing (a `cycle` column, written by `capture` so that a
    /// missed crossing leaves a gap, not a shift); `None`: its position in the run.
    pub cycle: Option<u64>,
}

impl Crossing {
    /// The cycle number k of the i-th crossing of a run.
    fn k(&self, i: usize) -> f64 {
        self.cycle.map_or(i as f64, |c| c as f64)
    }
}

/// Fits the period to same-direction crossing times t_k = t0 + k·T by least squares
/// over all cycles (k the crossing's cycle number, else its position).
///
/// u(T) = σ·√(12 / (N(N² − 1))) with σ = max(residual std, timer_u): the slope error of
/// N equally spaced points, far smaller than a single period's. With amplitudes, the
/// logarithmic decrement δ = −d ln A/dk gives ζ = δ/√(4π² + δ²), and the damped period
/// is corrected to the undamped one by T₀ = T_d·√(1 − ζ²) (docs/measurement.md).
///
/// Returns `None` for fewer than 3 crossings.
pub fn fit_timestamps(name: &str, crossings: &[Crossing], timer_u_s: f64) -> Option<SetStats> {
    let n = crossings.len();
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let line = CrossingLine::fit(crossings);
    let (kbar, skk, period_d) = (line.kbar, line.skk, line.period_s);
    let resid: f64 = line.residuals(crossings).iter().map(|r| r * r).sum();
    let sigma = (resid / (nf - 2.0)).sqrt().max(timer_u_s);
    let u = sigma / skk.sqrt();
    let zeta = if crossings.iter().all(|c| c.amplitude.is_some_and(|a| a > 0.0)) {
        let la: Vec<f64> = crossings.iter().map(|c| c.amplitude.unwrap_or(1.0).ln()).collect();
        let lbar = la.iter().sum::<f64>() / nf;
        let skl: f64 = crossings
            .iter()
            .zip(&la)
            .enumerate()
            .map(|(i, (c, l))| (c.k(i) - kbar) * (l - lbar))
            .sum();
        let delta = -skl / skk;
        Some((delta / (FOUR_PI2 + delta * delta).sqrt()).max(0.0))
    } else {
        None
    };
    let period = period_d * zeta.map_or(1.0, |z| (1.0 - z * z).sqrt());
    Some(SetStats {
        name: name.to_string(),
        n,
        mean_s: period,
        std_s: sigma,
        u_mean_s: u,
        outlier_lines: Vec::new(),
        excluded_lines: Vec::new(),
        from_timestamps: true,
        damping_ratio: zeta,
    })
}

/// Residuals (s) of each crossing from the least-squares line t_k = t0 + k·T of
/// [`fit_timestamps`]: a missed or extra beam crossing leaves a step that no timer
/// noise explains.
pub fn timestamp_residuals(crossings: &[Crossing]) -> Vec<f64> {
    if crossings.len() < 2 {
        return vec![0.0; crossings.len()];
    }
    CrossingLine::fit(crossings).residuals(crossings)
}

/// The least-squares line t_k = t̄ + T·(k − k̄) through crossing times.
struct CrossingLine {
    kbar: f64,
    tbar_s: f64,
    /// Σ (k − k̄)².
    skk: f64,
    period_s: f64,
}

impl CrossingLine {
    fn fit(crossings: &[Crossing]) -> Self {
        let nf = crossings.len() as f64;
        let kbar = crossings.iter().enumerate().map(|(i, c)| c.k(i)).sum::<f64>() / nf;
        let tbar_s = crossings.iter().map(|c| c.t_s).sum::<f64>() / nf;
        let skk: f64 = crossings.iter().enumerate().map(|(i, c)| (c.k(i) - kbar).powi(2)).sum();
        let skt: f64 = crossings
            .iter()
            .enumerate()
            .map(|(i, c)| (c.k(i) - kbar) * (c.t_s - tbar_s))
            .sum();
        Self {
            kbar,
            tbar_s,
            skk,
            period_s: skt / skk,
        }
    }

    fn residuals(&self, crossings: &[Crossing]) -> Vec<f64> {
        crossings
            .iter()
            .enumerate()
            .map(|(i, c)| c.t_s - self.tbar_s - self.period_s * (c.k(i) - self.kbar))
            .collect()
    }
}

/// The crossing farthest from the least-squares line, as (index, residual s), when it
/// is beyond [`TIMESTAMP_RESIDUAL_K`] timer u: the one rule for a missed or extra beam
/// crossing, which `measure` refuses in a file and `capture` leaves out of the fit.
/// `None` when every residual is within the limit (or there are fewer than 3 crossings,
/// or no timer u to scale by).
pub fn off_line_crossing(crossings: &[Crossing], timer_u_s: f64) -> Option<(usize, f64)> {
    if timer_u_s <= 0.0 || crossings.len() < 3 {
        return None;
    }
    timestamp_residuals(crossings)
        .into_iter()
        .enumerate()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .filter(|(_, r)| r.abs() > TIMESTAMP_RESIDUAL_K * timer_u_s)
}

/// Indices of the crossings [`off_line_crossing`] takes out one at a time, the worst
/// first, until the rest lie on a line (so `measure` accepts them as they are).
pub fn off_line_crossings(crossings: &[Crossing], timer_u_s: f64) -> Vec<usize> {
    let mut index: Vec<usize> = (0..crossings.len()).collect();
    let mut kept: Vec<Crossing> = crossings.to_vec();
    let mut out = Vec::new();
    while let Some((i, _)) = off_line_crossing(&kept, timer_u_s) {
        out.push(index.remove(i));
        kept.remove(i);
    }
    out.sort_unstable();
    out
}

/// The largest |residual| a timestamp fit may leave, in timer standard uncertainties.
// NOTE: 6 u is beyond any plausible Gaussian timer reading in a few hundred crossings
// (P ≈ 2e-9 each), while one missed crossing leaves a residual of about T/2 — hundreds
// of u for a 0.3 ms timer.
pub const TIMESTAMP_RESIDUAL_K: f64 = 6.0;

/// Repeats needed for u(T̄) ≤ `target_u_s` at per-reading scatter `sigma_s`.
pub fn repeats_needed(sigma_s: f64, target_u_s: f64) -> u64 {
    ((sigma_s / target_u_s).powi(2)).ceil().max(1.0) as u64
}

/// Cycles N of a timestamp run for u(T) = σ√(12/(N(N²−1))) ≤ `target_u_s`.
pub fn cycles_needed(sigma_s: f64, target_u_s: f64) -> u64 {
    let mut n = 3u64;
    while n < 10_000_000 {
        let nf = n as f64;
        if sigma_s * (12.0 / (nf * (nf * nf - 1.0))).sqrt() <= target_u_s {
            return n;
        }
        n = (n as f64 * 1.1).ceil() as u64;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn period_and_inertia_are_inverse() {
        let k = 0.31;
        let i = 0.0133;
        let t = period_from_inertia(k, i);
        assert!((inertia_from_period(k, t) - i).abs() < 1e-16);
        // Calibration recovers k from two synthetic periods.
        let (t0, tc) = (period_from_inertia(k, 0.004), period_from_inertia(k, 0.004 + 0.00612));
        assert!((stiffness_from_calibration(0.00612, t0, tc) - k).abs() < 1e-14);
    }

    #[test]
    fn outlier_is_flagged_and_timer_floor_applies() {
        let vals = [
            1.6238, 1.6235, 1.6234, 1.6233, 1.6232, 1.6240, 1.6290, 1.6239, 1.6244, 1.6232,
        ];
        let r: Vec<Reading> = vals
            .iter()
            .enumerate()
            .map(|(k, &p)| Reading {
                period_s: p,
                line: k as u64 + 2,
                excluded: false,
            })
            .collect();
        let s = set_stats("Ixx", &r, 3e-4);
        assert_eq!(s.outlier_lines, vec![8]);
        // A set whose readings agree to 0.1 ms still has u = timer_u/√n.
        let tight: Vec<Reading> = (0..10)
            .map(|k| Reading {
                period_s: 1.0 + 1e-6 * k as f64,
                line: k + 2,
                excluded: false,
            })
            .collect();
        let s = set_stats("t", &tight, 3e-4);
        assert!((s.u_mean_s - 3e-4 / 10f64.sqrt()).abs() < 1e-15);
        // Identical readings: no outlier, no division by zero.
        let same: Vec<(f64, u64)> = (0..5).map(|k| (1.0, k)).collect();
        assert!(outliers(&same).is_empty());
    }

    #[test]
    fn timestamp_fit_recovers_period_and_damping() {
        let (t, zeta) = (1.62, 0.002);
        let td = t / (1.0f64 - zeta * zeta).sqrt();
        let delta = 2.0 * PI * zeta / (1.0f64 - zeta * zeta).sqrt();
        let c: Vec<Crossing> = (0..200)
            .map(|k| Crossing {
                t_s: 0.3 + k as f64 * td + 1e-4 * ((k * 7919) % 13) as f64 / 13.0,
                amplitude: Some((-delta * k as f64).exp()),
                cycle: None,
            })
            .collect();
        let s = fit_timestamps("Izz", &c, 1e-4).unwrap();
        assert!((s.damping_ratio.unwrap() - zeta).abs() < 1e-9);
        assert!(
            (s.mean_s - t).abs() < 5.0 * s.u_mean_s,
            "{} vs {t} ± {}",
            s.mean_s,
            s.u_mean_s
        );
        // 200 cycles: u(T) ≈ σ·√12/N^1.5, ~1000× better than one reading.
        assert!(s.u_mean_s < 1e-4 / 500.0);
        assert!(fit_timestamps("x", &c[..2], 1e-4).is_none());
        // Cycle numbers: a run with crossing 57 missing fits the same line, and without
        // them the gap is the off-line crossing.
        let mut gap: Vec<Crossing> = c
            .iter()
            .enumerate()
            .map(|(k, x)| Crossing {
                cycle: Some(k as u64),
                ..*x
            })
            .collect();
        gap.remove(57);
        let g = fit_timestamps("Izz", &gap, 1e-4).unwrap();
        assert!((g.mean_s - s.mean_s).abs() < 2.0 * s.u_mean_s);
        assert!((g.damping_ratio.unwrap() - zeta).abs() < 1e-9);
        assert_eq!(off_line_crossing(&gap, 1e-4), None);
        let shifted: Vec<Crossing> = gap.iter().map(|x| Crossing { cycle: None, ..*x }).collect();
        assert!(off_line_crossing(&shifted, 1e-4).is_some());
        // One extra crossing half a period off: taken out, and only it.
        let mut extra = gap.clone();
        extra[120].t_s += td / 2.0;
        assert_eq!(off_line_crossings(&extra, 1e-4), vec![120]);
    }

    #[test]
    fn planning_formulas() {
        assert_eq!(repeats_needed(3e-4, 3e-4 / 10.0), 100);
        let n = cycles_needed(3e-4, 1e-6);
        let nf = n as f64;
        assert!(3e-4 * (12.0 / (nf * (nf * nf - 1.0))).sqrt() <= 1e-6);
    }
}
