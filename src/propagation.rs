//! Uncertainty propagation: linear (GUM, JCGM 100:2008 §5) and Monte Carlo (GUM
//! Supplement 1, JCGM 101:2008).
//!
//! A measurement model is a function y = f(x) of an input vector x with covariance
//! Σ_x. Linear propagation: Σ_y = J Σ_x Jᵀ with J = ∂f/∂x by central differences.
//! Monte Carlo: draw x ~ N(x̄, Σ_x), evaluate f, and summarise the draws.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

/// Result of linear propagation.
#[derive(Debug, Clone, PartialEq)]
pub struct Linear {
    /// y = f(x̄).
    pub value: DVector<f64>,
    /// Jacobian ∂f/∂x at x̄ (m × n).
    pub jacobian: DMatrix<f64>,
    /// Σ_y = J Σ_x Jᵀ.
    pub covariance: DMatrix<f64>,
}

impl Linear {
    /// Standard uncertainties √diag(Σ_y).
    pub fn u(&self) -> Vec<f64> {
        (0..self.covariance.nrows())
            .map(|i| self.covariance[(i, i)].max(0.0).sqrt())
            .collect()
    }
}

/// Central-difference Jacobian of `f` at `x`; input j is stepped by `steps[j]`.
///
/// NOTE: callers pass steps of 1e-3 standard uncertainties (or a relative 1e-7 where
/// u = 0): small enough that the models here (rational in the periods) are linear
/// over the step to ~1e-7 relative, large enough that round-off stays below 1e-9.
pub fn jacobian(f: &dyn Fn(&DVector<f64>) -> DVector<f64>, x: &DVector<f64>, steps: &[f64]) -> DMatrix<f64> {
    let y0 = f(x);
    let mut j = DMatrix::zeros(y0.len(), x.len());
    for k in 0..x.len() {
        let h = steps[k];
        if h == 0.0 {
            continue;
        }
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[k] += h;
        xm[k] -= h;
        let d = (f(&xp) - f(&xm)) / (2.0 * h);
        j.set_column(k, &d);
    }
    j
}

/// Linear (GUM) propagation of Σ_x through f.
pub fn propagate_linear(f: &dyn Fn(&DVector<f64>) -> DVector<f64>, x: &DVector<f64>, cov_x: &DMatrix<f64>) -> Linear {
    let steps: Vec<f64> = (0..x.len())
        .map(|k| {
            let u = cov_x[(k, k)].max(0.0).sqrt();
            if u > 0.0 {
                1e-3 * u
            } else {
                1e-7 * x[k].abs().max(1e-12)
            }
        })
        .collect();
    let jac = jacobian(f, x, &steps);
    let covariance = &jac * cov_x * jac.transpose();
    Linear {
        value: f(x),
        jacobian: jac,
        covariance,
    }
}

/// A factor F with F Fᵀ = Σ (eigen-decomposition; works for semi-definite Σ).
pub fn covariance_factor(cov: &DMatrix<f64>) -> DMatrix<f64> {
    let sym = 0.5 * (cov + cov.transpose());
    let eig = sym.symmetric_eigen();
    let d = DVector::from_iterator(eig.eigenvalues.len(), eig.eigenvalues.iter().map(|l| l.max(0.0).sqrt()));
    &eig.eigenvectors * DMatrix::from_diagonal(&d)
}

/// Summary of a Monte Carlo propagation.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarlo {
    /// Number of draws.
    pub draws: usize,
    /// Mean of each output.
    pub mean: Vec<f64>,
    /// Standard deviation of each output.
    pub std: Vec<f64>,
    /// Probabilistically symmetric 95 % coverage interval (2.5 %, 97.5 % quantiles).
    pub interval95: Vec<(f64, f64)>,
    /// Sample covariance of the outputs.
    pub covariance: DMatrix<f64>,
    /// The draws of the outputs (draw-major), kept for derived quantities.
    pub samples: Vec<DVector<f64>>,
}

/// Monte Carlo propagation (JCGM 101): `draws` evaluations of f at x ~ N(x̄, Σ_x).
///
/// NOTE: Gaussian inputs for every quantity, including Type A means (JCGM 101 §6.4.9
/// would use a scaled t with n − 1 degrees of freedom; the timer floor on u(T̄) keeps
/// the Gaussian honest at the thesis' n = 10, see docs/measurement.md).
pub fn propagate_mc<R: Rng>(
    f: &dyn Fn(&DVector<f64>) -> DVector<f64>,
    x: &DVector<f64>,
    cov_x: &DMatrix<f64>,
    draws: usize,
    rng: &mut R,
) -> MonteCarlo {
    let factor = covariance_factor(cov_x);
    let n = x.len();
    let mut samples = Vec::with_capacity(draws);
    for _ in 0..draws {
        let z = DVector::from_iterator(n, (0..n).map(|_| rng.sample::<f64, _>(StandardNormal)));
        samples.push(f(&(x + &factor * z)));
    }
    summarize(samples)
}

/// Mean, std, 95 % intervals and covariance of a set of output draws.
pub fn summarize(samples: Vec<DVector<f64>>) -> MonteCarlo {
    let draws = samples.len();
    let m = samples.first().map_or(0, |s| s.len());
    let mut mean = DVector::zeros(m);
    for s in &samples {
        mean += s;
    }
    mean /= draws.max(1) as f64;
    let mut cov = DMatrix::zeros(m, m);
    for s in &samples {
        let d = s - &mean;
        cov += &d * d.transpose();
    }
    cov /= (draws.max(2) - 1) as f64;
    let mut interval95 = Vec::with_capacity(m);
    for i in 0..m {
        let mut v: Vec<f64> = samples.iter().map(|s| s[i]).collect();
        v.sort_by(f64::total_cmp);
        interval95.push((
            crate::stats::quantile_sorted(&v, 0.025),
            crate::stats::quantile_sorted(&v, 0.975),
        ));
    }
    MonteCarlo {
        draws,
        mean: mean.iter().copied().collect(),
        std: (0..m).map(|i| cov[(i, i)].max(0.0).sqrt()).collect(),
        interval95,
        covariance: cov,
        samples,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::run_rng;

    #[test]
    fn linear_propagation_of_a_product_matches_gum_formula() {
        // y = x0·x1: u²(y) = x1²u0² + x0²u1² + 2 x0 x1 cov01.
        let f = |x: &DVector<f64>| DVector::from_vec(vec![x[0] * x[1]]);
        let x = DVector::from_vec(vec![2.0, 3.0]);
        let cov = DMatrix::from_row_slice(2, 2, &[0.01, 0.002, 0.002, 0.04]);
        let l = propagate_linear(&f, &x, &cov);
        let expect = 9.0 * 0.01 + 4.0 * 0.04 + 2.0 * 6.0 * 0.002;
        assert!((l.covariance[(0, 0)] - expect).abs() < 1e-12);
    }

    #[test]
    fn monte_carlo_agrees_with_linear_for_a_linear_model() {
        let f = |x: &DVector<f64>| DVector::from_vec(vec![x[0] + 2.0 * x[1], x[0] - x[1]]);
        let x = DVector::from_vec(vec![1.0, -1.0]);
        let cov = DMatrix::from_row_slice(2, 2, &[1.0, 0.3, 0.3, 0.5]);
        let l = propagate_linear(&f, &x, &cov);
        let mc = propagate_mc(&f, &x, &cov, 100_000, &mut run_rng(1, 0));
        for i in 0..2 {
            assert!((mc.std[i] / l.u()[i] - 1.0).abs() < 0.01, "{i}");
            assert!((mc.mean[i] - l.value[i]).abs() < 0.02);
        }
        assert!((mc.covariance[(0, 1)] - l.covariance[(0, 1)]).abs() < 0.02);
    }
}
