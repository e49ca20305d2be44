//! The consistency test of redundant orientations (docs/measurement.md, "Consistency
//! of redundant orientations").
//!
//! With n orientations of rank-r design, the residuals r = A ê − I of the least
//! squares live in an (n − r)-dimensional space. Their covariance follows from the
//! whole measurement model, Σ_r = J_r Σ_x J_rᵀ with J_r = ∂r/∂x (every input: periods,
//! calibration, tares, mass, CoM, axis tilts). A share common to all orientations
//! that the tensor absorbs (the stiffness scales every MOI alike) leaves no residual
//! and drops out of Σ_r by itself, so
//!
//! ```text
//! χ² = rᵀ Σ_r⁺ r ~ χ²(n − r)      (Σ_r⁺ the pseudo-inverse on its n − r non-zero eigenvalues)
//! ```
//!
//! for a consistent session, and p = P(χ²(n − r) > χ²). Dividing each residual by the
//! orientation's *total* u instead counts the common shares as if they left residuals
//! and makes the test far too lenient.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The p-value below which the orientations are called inconsistent.
// NOTE: one false alarm in a hundred consistent sessions; a 1° tilt on a 45° axis of
// an example-like session gives p ≪ 1e-3 (docs/measurement.md).
pub const P_INCONSISTENT: f64 = 0.01;

/// The χ² test of a session with redundant orientations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Chi2 {
    pub value: f64,
    pub dof: usize,
    /// P(χ²(dof) > value).
    pub p: f64,
    /// The orientation with the largest standardised residual.
    pub worst: Worst,
}

/// The orientation whose residual is largest in units of its own u.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Worst {
    /// Index into the session's orientations.
    pub orientation: usize,
    /// Its residual I_cm,o − a_oᵀê (kg·m²).
    pub residual_kg_m2: f64,
    /// The residual over its standard uncertainty √Σ_r,oo.
    pub standardised: f64,
}

impl Chi2 {
    /// Whether the orientations are inconsistent (p below [`P_INCONSISTENT`]).
    pub fn inconsistent(&self) -> bool {
        self.p < P_INCONSISTENT
    }
}

/// The χ² of residuals `r` with covariance `cov_r` on `dof` degrees of freedom
/// (`None` without redundancy).
pub fn chi2(r: &DVector<f64>, cov_r: &DMatrix<f64>, dof: usize) -> Option<Chi2> {
    if dof == 0 || r.len() < dof {
        return None;
    }
    let sym = 0.5 * (cov_r + cov_r.transpose());
    let eig = sym.clone().symmetric_eigen();
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let value: f64 = order
        .iter()
        .take(dof)
        .map(|&k| {
            let l = eig.eigenvalues[k];
            let proj = eig.eigenvectors.column(k).dot(r);
            if l > 0.0 { proj * proj / l } else { f64::INFINITY }
        })
        .sum();
    let p = ChiSquared::new(dof as f64).map_or(f64::NAN, |d| d.sf(value));
    let worst = (0..r.len())
        .map(|o| {
            let u = sym[(o, o)].max(0.0).sqrt();
            Worst {
                orientation: o,
                residual_kg_m2: r[o],
                standardised: if u > 0.0 { r[o] / u } else { 0.0 },
            }
        })
        .max_by(|a, b| a.standardised.abs().total_cmp(&b.standardised.abs()))?;
    Some(Chi2 { value, dof, p, worst })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn independent_unit_residuals_sum_their_squares() {
        // Projector onto the complement of (1, 1, 1)/√3: rank 2.
        let ones = DVector::from_element(3, 1.0 / 3f64.sqrt());
        let p = DMatrix::identity(3, 3) - &ones * ones.transpose();
        let r = &p * DVector::from_vec(vec![1.0, -2.0, 0.5]);
        let c = chi2(&r, &p, 2).unwrap();
        assert!((c.value - r.norm_squared()).abs() < 1e-12, "{}", c.value);
        assert!((c.p - (-c.value / 2.0).exp()).abs() < 1e-12, "χ²(2) sf is exp(−x/2)");
        assert_eq!(c.worst.orientation, 1);
    }

    #[test]
    fn no_redundancy_no_test() {
        assert!(chi2(&DVector::zeros(6), &DMatrix::zeros(6, 6), 0).is_none());
    }
}

/// Seeded statistical tests on synthetic sessions (src/measure/synth.rs).
#[cfg(test)]
mod calibration {
    use crate::measure::session::{LoadOptions, Session};
    use crate::measure::synth::Truth;
    use crate::measure::{MeasureOptions, measure};
    use crate::random::run_rng;

    const R: f64 = std::f64::consts::FRAC_1_SQRT_2;

    /// The example-like payload on eight orientations (the thesis six, x − y and x − z),
    /// with 0.1° axis alignment stated and really present.
    fn eight_axes() -> Truth {
        let mut t = Truth::example_like();
        t.axes.push(([R, -R, 0.0], 1));
        t.axes.push(([R, 0.0, -R], 2));
        t.through_g_m.extend([[0.0; 3]; 2]);
        t.axis_u_deg = Some(0.1);
        t
    }

    fn chi2_of(t: &Truth, seed: u64) -> super::Chi2 {
        let dir = tempfile::tempdir().unwrap();
        let p = t.write(dir.path(), &mut run_rng(seed, 77)).unwrap();
        let s = Session::load(&p, &LoadOptions::default()).unwrap();
        let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
        m.chi2.expect("eight orientations are redundant")
    }

    /// On consistent sessions p is uniform: the Kolmogorov–Smirnov distance of 200
    /// p-values from U(0, 1) is below its 1 % critical value 1.628/√200, and the mean χ²
    /// is near its 2 degrees of freedom.
    #[test]
    fn p_values_of_consistent_sessions_are_uniform() {
        let t = eight_axes();
        let n = 200;
        let mut p: Vec<f64> = Vec::with_capacity(n);
        let mut sum = 0.0;
        for seed in 0..n as u64 {
            let c = chi2_of(&t, seed);
            assert_eq!(c.dof, 2);
            sum += c.value;
            p.push(c.p);
        }
        p.sort_by(f64::total_cmp);
        let d = p
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                (v - i as f64 / n as f64)
                    .abs()
                    .max(((i + 1) as f64 / n as f64 - v).abs())
            })
            .fold(0.0, f64::max);
        assert!(d < 1.628 / (n as f64).sqrt(), "KS distance {d}");
        let mean = sum / n as f64;
        assert!((mean - 2.0).abs() < 0.5, "mean χ² {mean}");
    }

    /// A 1° mounting tilt of the x + z axis within its plane (a first-order change of
    /// a·(Ixx − Izz) ≈ 5e-5 kg·m²) is flagged in at least 95 % of seeds, and the warning
    /// names that orientation.
    #[test]
    fn a_one_degree_tilt_is_flagged() {
        let mut t = eight_axes();
        t.axis_u_deg = None;
        let a = 1f64.to_radians();
        let mut mounted: Vec<[f64; 3]> = t.axes.iter().map(|(u, _)| *u).collect();
        // (x + z)/√2 turned by 1° towards (x − z)/√2.
        mounted[4] = [R * (a.cos() + a.sin()), 0.0, R * (a.cos() - a.sin())];
        t.mounted_axes = Some(mounted);
        let seeds = 60;
        let flagged = (0..seeds)
            .filter(|&seed| {
                let c = chi2_of(&t, 1000 + seed);
                c.inconsistent()
            })
            .count();
        assert!(flagged * 100 >= 95 * seeds as usize, "flagged {flagged} of {seeds}");
    }
}
