//! The one type that flows through the pipeline (`docs/architecture.md`): a payload's
//! mass properties — mass, CoM in G, tensor about the CoM in G with the POI convention
//! Pxy = ∫ x y dm — and their joint covariance with named blocks.
//!
//! `measure` produces an [`Estimate`]; `balance` predicts one per candidate; the Monte
//! Carlo check draws from one; the verdict and the report read every derived quantity
//! (inertia ratios, Ixx − Iyy, residuals) from one through the functions here, so each
//! number and its uncertainty has exactly one home.

use crate::inertia::{ELEMENT_NAMES, elements, tensor_from_elements};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};
use serde::Serialize;

/// A value with its standard uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Uncertain {
    pub value: f64,
    pub u: f64,
}

/// Mass properties: mass (kg), CoM in G (m), tensor about the CoM in G (kg·m²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    pub mass_kg: f64,
    pub com_g_m: Vector3<f64>,
    pub tensor_kg_m2: Matrix3<f64>,
}

/// Number of scalar entries of [`MassProperties`] (6 tensor elements, mass, 3 CoM).
pub const N_ENTRIES: usize = 10;

/// Positions of the entries in the covariance, in the contract order
/// (Ixx, Iyy, Izz, Pxy, Pxz, Pyz, mass, CoM x, y, z). Only this module and the
/// propagation code that flattens a [`MassProperties`] use them.
pub mod entry {
    /// First tensor element (Ixx); the six elements follow in `ELEMENT_NAMES` order.
    pub const TENSOR: usize = 0;
    pub const IXX: usize = 0;
    pub const IYY: usize = 1;
    pub const IZZ: usize = 2;
    pub const MASS: usize = 6;
    /// First CoM coordinate (x); y and z follow.
    pub const COM: usize = 7;
}

/// Human names of the ten entries, for tables and messages.
pub const ENTRY_NAMES: [&str; N_ENTRIES] = [
    "Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz", "mass", "CoM x", "CoM y", "CoM z",
];

impl MassProperties {
    /// The six tensor elements (Ixx, Iyy, Izz, Pxy, Pxz, Pyz), kg·m².
    pub fn elements(&self) -> [f64; 6] {
        elements(&self.tensor_kg_m2)
    }

    /// Flattens to the ten entries in covariance order (see [`entry`]).
    pub fn to_entries(&self) -> SVector<f64, N_ENTRIES> {
        let e = self.elements();
        SVector::from_column_slice(&[
            e[0],
            e[1],
            e[2],
            e[3],
            e[4],
            e[5],
            self.mass_kg,
            self.com_g_m.x,
            self.com_g_m.y,
            self.com_g_m.z,
        ])
    }

    /// The inverse of [`MassProperties::to_entries`] (any slice of at least ten).
    pub fn from_entries(x: &[f64]) -> Self {
        Self {
            tensor_kg_m2: tensor_from_elements(&[x[0], x[1], x[2], x[3], x[4], x[5]]),
            mass_kg: x[entry::MASS],
            com_g_m: Vector3::new(x[entry::COM], x[entry::COM + 1], x[entry::COM + 2]),
        }
    }

    /// Izz/Ixx: the spin-axis inertia ratio about x (≥ the design ratio for a stable
    /// major-axis spin with margin, docs/balancing.md).
    pub fn ratio_zz_xx(&self) -> f64 {
        self.tensor_kg_m2[(2, 2)] / self.tensor_kg_m2[(0, 0)]
    }

    /// Izz/Iyy.
    pub fn ratio_zz_yy(&self) -> f64 {
        self.tensor_kg_m2[(2, 2)] / self.tensor_kg_m2[(1, 1)]
    }

    /// Ixx − Iyy, kg·m² (the transverse asymmetry the balance drives toward zero).
    pub fn ixx_minus_iyy_kg_m2(&self) -> f64 {
        self.tensor_kg_m2[(0, 0)] - self.tensor_kg_m2[(1, 1)]
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.to_entries().iter().all(|v| v.is_finite())
    }
}

/// The 10 × 10 covariance of a [`MassProperties`], in the order of [`entry`], with the
/// blocks named.
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance(pub SMatrix<f64, N_ENTRIES, N_ENTRIES>);

impl Covariance {
    /// From any square matrix of size ten.
    pub fn from_dmatrix(c: &DMatrix<f64>) -> Self {
        Self(SMatrix::from_fn(|i, j| c[(i, j)]))
    }

    /// As a dynamic matrix, for the propagation routines.
    pub fn to_dmatrix(&self) -> DMatrix<f64> {
        DMatrix::from_fn(N_ENTRIES, N_ENTRIES, |i, j| self.0[(i, j)])
    }

    /// The 6 × 6 block of the tensor elements.
    pub fn tensor(&self) -> SMatrix<f64, 6, 6> {
        self.0.fixed_view::<6, 6>(entry::TENSOR, entry::TENSOR).into_owned()
    }

    /// The variance of the mass, kg².
    pub fn mass(&self) -> f64 {
        self.0[(entry::MASS, entry::MASS)]
    }

    /// The 3 × 3 block of the CoM, m².
    pub fn com(&self) -> Matrix3<f64> {
        self.0.fixed_view::<3, 3>(entry::COM, entry::COM).into_owned()
    }

    /// Standard uncertainties of the ten entries.
    pub fn u(&self) -> [f64; N_ENTRIES] {
        std::array::from_fn(|i| self.0[(i, i)].max(0.0).sqrt())
    }

    /// Whether every element is finite (an overflowed propagation is not).
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }

    /// The variance of the linear function gᵀx of the entries: gᵀ Σ g.
    pub fn variance_of(&self, g: &SVector<f64, N_ENTRIES>) -> f64 {
        (g.transpose() * self.0 * g)[(0, 0)]
    }
}

/// Mass properties with their covariance: what a measurement or a prediction knows.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    pub value: MassProperties,
    pub covariance: Covariance,
}

impl Estimate {
    /// From the flattened mean and covariance (the propagation routines' form).
    pub fn from_entries(mean: &DVector<f64>, cov: &DMatrix<f64>) -> Self {
        Self {
            value: MassProperties::from_entries(mean.as_slice()),
            covariance: Covariance::from_dmatrix(cov),
        }
    }

    /// The flattened mean, for the propagation routines.
    pub fn mean_entries(&self) -> DVector<f64> {
        DVector::from_column_slice(self.value.to_entries().as_slice())
    }

    /// Standard uncertainties of the six tensor elements, kg·m².
    pub fn tensor_u(&self) -> [f64; 6] {
        let u = self.covariance.u();
        std::array::from_fn(|i| u[entry::TENSOR + i])
    }

    /// Each tensor element with its standard uncertainty, named.
    pub fn tensor_elements(&self) -> [(&'static str, Uncertain); 6] {
        let (v, u) = (self.value.elements(), self.tensor_u());
        std::array::from_fn(|i| (ELEMENT_NAMES[i], Uncertain { value: v[i], u: u[i] }))
    }

    /// Mass with its standard uncertainty, kg.
    pub fn mass_kg(&self) -> Uncertain {
        Uncertain {
            value: self.value.mass_kg,
            u: self.covariance.mass().max(0.0).sqrt(),
        }
    }

    /// CoM coordinates in G with standard uncertainties, m.
    pub fn com_g_m(&self) -> [Uncertain; 3] {
        let u = self.covariance.u();
        std::array::from_fn(|i| Uncertain {
            value: self.value.com_g_m[i],
            u: u[entry::COM + i],
        })
    }

    /// A linear function of the entries with value `value` and gradient `g`, its
    /// uncertainty propagated through the full covariance (GUM, JCGM 100 Eq 13).
    fn linear(&self, value: f64, g: SVector<f64, N_ENTRIES>) -> Uncertain {
        Uncertain {
            value,
            u: self.covariance.variance_of(&g).max(0.0).sqrt(),
        }
    }

    /// Izz/Ixx with its propagated uncertainty: ∂r/∂Izz = 1/Ixx, ∂r/∂Ixx = −Izz/Ixx²,
    /// so the Ixx–Izz correlation (≈ 0.8 on a pendulum) is kept.
    pub fn ratio_zz_xx(&self) -> Uncertain {
        self.ratio(entry::IXX)
    }

    /// Izz/Iyy with its propagated uncertainty.
    pub fn ratio_zz_yy(&self) -> Uncertain {
        self.ratio(entry::IYY)
    }

    fn ratio(&self, den: usize) -> Uncertain {
        let e = self.value.elements();
        let mut g = SVector::<f64, N_ENTRIES>::zeros();
        g[entry::IZZ] = 1.0 / e[den];
        g[den] = -e[entry::IZZ] / (e[den] * e[den]);
        self.linear(e[entry::IZZ] / e[den], g)
    }

    /// Ixx − Iyy with its propagated uncertainty, kg·m².
    pub fn ixx_minus_iyy_kg_m2(&self) -> Uncertain {
        let mut g = SVector::<f64, N_ENTRIES>::zeros();
        g[entry::IXX] = 1.0;
        g[entry::IYY] = -1.0;
        self.linear(self.value.ixx_minus_iyy_kg_m2(), g)
    }

    /// Whether the value and the covariance are finite: an estimate that is not must
    /// never reach a verdict (docs/errors.md, "impossible numbers").
    pub fn is_finite(&self) -> bool {
        self.value.is_finite() && self.covariance.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::propagation::propagate_linear;
    use approx::assert_relative_eq;

    fn example() -> Estimate {
        let value = MassProperties {
            mass_kg: 3.4,
            com_g_m: Vector3::new(2.7e-4, -3.7e-4, 1.2e-3),
            tensor_kg_m2: tensor_from_elements(&[0.0106, 0.0107, 0.0133, 1.7e-5, -2.8e-5, 5.4e-5]),
        };
        // A correlated covariance: u(I) ≈ 7e-6 with corr(Ixx, Izz) = 0.77.
        let mut c = DMatrix::<f64>::zeros(10, 10);
        let u = [7e-6, 7e-6, 8e-6, 2e-6, 2e-6, 2e-6, 1e-4, 5e-5, 5e-5, 5e-5];
        for i in 0..10 {
            c[(i, i)] = u[i] * u[i];
        }
        c[(0, 2)] = 0.77 * u[0] * u[2];
        c[(2, 0)] = c[(0, 2)];
        c[(1, 2)] = 0.5 * u[1] * u[2];
        c[(2, 1)] = c[(1, 2)];
        Estimate {
            value,
            covariance: Covariance::from_dmatrix(&c),
        }
    }

    #[test]
    fn entries_round_trip() {
        let e = example();
        let back = MassProperties::from_entries(e.value.to_entries().as_slice());
        assert_eq!(back, e.value);
    }

    /// The analytic ratio gradient equals a finite-difference propagation (GUM) and a
    /// seeded Monte Carlo propagation from the same covariance.
    #[test]
    fn ratio_uncertainty_equals_finite_difference_and_monte_carlo() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let e = example();
        let f = |x: &DVector<f64>| DVector::from_vec(vec![x[2] / x[0], x[2] / x[1], x[0] - x[1]]);
        let lin = propagate_linear(&f, &e.mean_entries(), &e.covariance.to_dmatrix());
        let (rx, ry, d) = (e.ratio_zz_xx(), e.ratio_zz_yy(), e.ixx_minus_iyy_kg_m2());
        assert_relative_eq!(rx.u, lin.covariance[(0, 0)].sqrt(), max_relative = 1e-6);
        assert_relative_eq!(ry.u, lin.covariance[(1, 1)].sqrt(), max_relative = 1e-6);
        assert_relative_eq!(d.u, lin.covariance[(2, 2)].sqrt(), max_relative = 1e-6);
        // The naive u(Izz)/Ixx ignores the correlation and overstates it.
        assert!(rx.u < 0.8 * e.tensor_u()[2] / e.value.elements()[0]);
        let factor = crate::propagation::covariance_factor(&e.covariance.to_dmatrix());
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let n = 20_000;
        let draws: Vec<f64> = (0..n)
            .map(|_| {
                let z = DVector::from_fn(10, |_, _| StandardNormal.sample(&mut rng));
                let x = e.mean_entries() + &factor * z;
                x[2] / x[0]
            })
            .collect();
        let mean = draws.iter().sum::<f64>() / n as f64;
        let sd = (draws.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        // NOTE: 20 000 draws give the standard deviation to ≈ 0.5 %; 3 % is safe.
        assert_relative_eq!(sd, rx.u, max_relative = 0.03);
    }

    #[test]
    fn overflowed_covariance_is_not_finite() {
        let mut e = example();
        e.covariance.0[(3, 3)] = f64::INFINITY;
        assert!(!e.is_finite());
    }
}
