//! Dispersion models: how one Monte Carlo run's inputs are drawn (docs/scenarios.md).
//!
//! Two mass-property models share the rate, pointing and velocity groups:
//!
//! * **thesis** — `inertia_variability`: each tensor element scaled by
//!   (1 + error·rc_std·N), the mass by (1 + mass_error·rc_std·N);
//! * **measured** — the six tensor elements and the mass drawn from a multivariate
//!   normal with the measured mean and covariance; non-physical draws rejected and
//!   counted.
//!
//! Draws follow the MATLAB driver's order (inertia, mass, `ang_rate_pert`, velocity,
//! `pointing_error`), and every number is drawn whether or not its group is switched
//! on, so switching a group off leaves every other draw of the run unchanged.

use super::scenario::{PointingDispersion, RatesDispersion, Scenario, VelocityDispersion};
use crate::dynamics::EjectionInit;
use crate::inertia::{check_physical, tensor_from_elements, tensor_from_thesis_elements};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use thiserror::Error;

/// psi → Pa (MATLAB `ang_rate_pert`).
pub const PSI_TO_PA: f64 = 6894.75729;

/// Errors building a measured dispersion model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DispersionError {
    /// The covariance is not symmetric positive semi-definite.
    #[error("mass-property covariance is not positive semi-definite (eigenvalue {eigenvalue:.3e})")]
    NotPsd { eigenvalue: f64 },
    /// The mean tensor itself is not physical.
    #[error("mean inertia tensor is not physical: {0}")]
    Mean(String),
}

/// Thesis mass-property dispersion (`inertia_variability`).
#[derive(Debug, Clone, PartialEq)]
pub struct ThesisMassProperties {
    /// Nominal tensor elements (Ixx, Iyy, Izz, Ixy, Ixz, Iyz), thesis convention.
    pub thesis_elements: [f64; 6],
    /// Nominal mass (kg).
    pub mass_kg: f64,
    /// Relative 3-σ MOI error.
    pub moi_error: f64,
    /// Relative 3-σ POI error factor.
    pub poi_error: f64,
    /// Relative 3-σ mass error.
    pub mass_error: f64,
    /// Group switch: off → nominal values (draws still consumed).
    pub enabled: bool,
}

/// Measured mass properties: mean and covariance of (Ixx, Iyy, Izz, Pxy, Pxz, Pyz, m).
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredMassProperties {
    /// Mean: six tensor elements (kg·m², POIs as ∫xy dm) then mass (kg).
    pub mean: SVector<f64, 7>,
    /// Covariance of `mean`'s entries.
    pub covariance: SMatrix<f64, 7, 7>,
    // Factor F with F Fᵀ = covariance: the symmetric square root (from the eigen-
    // decomposition, so a singular covariance, e.g. a zero mass variance, is fine).
    factor: SMatrix<f64, 7, 7>,
}

impl MeasuredMassProperties {
    /// Builds the model from the 6-element tensor mean and 6×6 covariance (contract order
    /// Ixx, Iyy, Izz, Pxy, Pxz, Pyz) plus mass and its standard uncertainty.
    ///
    /// NOTE: the covariance is factored through its eigen-decomposition (not Cholesky)
    /// so positive *semi*-definite inputs work; eigenvalues down to −1e-12·max are
    /// treated as round-off and clipped to zero. The factor is the symmetric square
    /// root V √Λ Vᵀ, which is unique and continuous in the covariance (V √Λ alone is
    /// not: the eigenvectors' signs and order, and any basis of a repeated eigenvalue,
    /// are arbitrary), so two studies with nearly the same covariance turn the same
    /// normal draws into nearly the same deviations (common random numbers,
    /// docs/balancing.md "The check and the ranking").
    pub fn new(
        tensor_mean: [f64; 6],
        tensor_cov: [[f64; 6]; 6],
        mass_kg: f64,
        mass_u_kg: f64,
    ) -> Result<Self, DispersionError> {
        let mut mean = SVector::<f64, 7>::zeros();
        let mut cov = SMatrix::<f64, 7, 7>::zeros();
        for i in 0..6 {
            mean[i] = tensor_mean[i];
            for j in 0..6 {
                cov[(i, j)] = 0.5 * (tensor_cov[i][j] + tensor_cov[j][i]);
            }
        }
        mean[6] = mass_kg;
        cov[(6, 6)] = mass_u_kg * mass_u_kg;
        Self::from_full(mean, cov)
    }

    /// Builds the model from a 7-vector mean and 7×7 covariance.
    pub fn from_full(mean: SVector<f64, 7>, covariance: SMatrix<f64, 7, 7>) -> Result<Self, DispersionError> {
        check_physical(&tensor_from_elements(&[
            mean[0], mean[1], mean[2], mean[3], mean[4], mean[5],
        ]))
        .map_err(|e| DispersionError::Mean(e.to_string()))?;
        let sym = 0.5 * (covariance + covariance.transpose());
        let eig = sym.symmetric_eigen();
        let max = eig.eigenvalues.max().max(0.0);
        let mut sq = SVector::<f64, 7>::zeros();
        for k in 0..7 {
            let l = eig.eigenvalues[k];
            if l < -1e-12 * max.max(f64::MIN_POSITIVE) {
                return Err(DispersionError::NotPsd { eigenvalue: l });
            }
            sq[k] = l.max(0.0).sqrt();
        }
        let factor = eig.eigenvectors * SMatrix::<f64, 7, 7>::from_diagonal(&sq) * eig.eigenvectors.transpose();
        Ok(Self {
            mean,
            covariance: sym,
            factor,
        })
    }

    /// Standard uncertainties (square roots of the covariance diagonal).
    pub fn std(&self) -> [f64; 7] {
        std::array::from_fn(|k| self.covariance[(k, k)].max(0.0).sqrt())
    }

    /// Draws a physically valid (tensor, mass) and the number of rejected draws before
    /// it; `None` when [`MAX_REDRAWS`] draws in a row were all non-physical. The first
    /// attempt takes seven normals from `rng`, every redraw after a rejection takes them
    /// from `retry`, so `rng`'s later numbers do not depend on how many draws were
    /// rejected.
    pub fn draw<R: Rng + ?Sized, Q: Rng + ?Sized>(
        &self,
        rng: &mut R,
        retry: &mut Q,
    ) -> (Option<(Matrix3<f64>, f64)>, u32) {
        let mut rejected = 0u32;
        loop {
            let z = if rejected == 0 {
                SVector::<f64, 7>::from_fn(|_, _| rng.sample(StandardNormal))
            } else {
                SVector::<f64, 7>::from_fn(|_, _| retry.sample(StandardNormal))
            };
            let x = self.mean + self.factor * z;
            let j = tensor_from_elements(&[x[0], x[1], x[2], x[3], x[4], x[5]]);
            if x[6] > 0.0 && check_physical(&j).is_ok() {
                return (Some((j, x[6])), rejected);
            }
            rejected += 1;
            if rejected >= MAX_REDRAWS {
                return (None, rejected);
            }
        }
    }
}

/// Most consecutive non-physical mass-property draws of one run before the run is
/// given up (its angles NaN: it fails the verdict, never falls back to the mean).
// NOTE: at a 0.1 % rejection share (the verdict's limit) 1000 rejections in a row have
// probability 1e-3000; a run that reaches it samples a covariance far too wide for the
// tensor, which the `rejected_draws` row already fails.
pub const MAX_REDRAWS: u32 = 1000;

/// Which mass-property model a study uses.
#[derive(Debug, Clone, PartialEq)]
pub enum MassModel {
    /// The thesis' multiplicative error factors.
    Thesis(ThesisMassProperties),
    /// Multivariate normal from a measurement.
    Measured(Box<MeasuredMassProperties>),
}

/// Everything needed to draw one run's inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct DispersionModel {
    /// Mass properties.
    pub mass: MassModel,
    /// Angular-rate group.
    pub rates: RatesDispersion,
    /// Roll and pointing group.
    pub pointing: PointingDispersion,
    /// Ejection-velocity group.
    pub velocity: VelocityDispersion,
    /// 3-σ → σ factor.
    pub rc_std: f64,
    /// Launch-vehicle margin.
    pub uf: f64,
    /// Nominal ω_G0 (rad/s).
    pub omega_g0_rad_s: Vector3<f64>,
    /// Nominal ejection speed along I x (m/s).
    pub speed_m_s: f64,
    /// CoM position in I (m).
    pub position_i_m: Vector3<f64>,
}

/// One run's drawn inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunInputs {
    /// Inertia tensor about the CoM, G axes (kg·m²).
    pub tensor_g_kg_m2: Matrix3<f64>,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Initial conditions.
    pub init: EjectionInit,
    /// Rejected mass-property draws before this one.
    pub rejections: u32,
    /// `false` when no physical mass-property draw was found ([`MAX_REDRAWS`]): the
    /// tensor and mass are then the model's mean, only so that the run can be laid
    /// out, and the run's angles are NaN.
    pub mass_drawn: bool,
}

impl DispersionModel {
    /// The thesis dispersion model of a scenario.
    pub fn from_scenario(s: &Scenario) -> Self {
        let mp = &s.dispersion.mass_properties;
        Self {
            mass: MassModel::Thesis(ThesisMassProperties {
                thesis_elements: s.body.thesis_elements(),
                mass_kg: s.body.mass_kg,
                moi_error: mp.moi_error,
                poi_error: s.poi_error(),
                mass_error: mp.mass_error,
                enabled: mp.enabled,
            }),
            rates: s.dispersion.rates.clone(),
            pointing: s.dispersion.pointing.clone(),
            velocity: s.dispersion.velocity.clone(),
            rc_std: s.dispersion.rc_std,
            uf: s.dispersion.uf,
            omega_g0_rad_s: s.omega_g0(),
            speed_m_s: s.ejection.speed_m_s,
            position_i_m: Vector3::from(s.ejection.position_i_m),
        }
    }

    /// Eq 4.32 (`ejection_imbalance`): w_eject = A_piston·dp·la·dt_eject/I_trans (rad/s).
    pub fn ejection_rate_rad_s(&self, dp_pa: f64) -> f64 {
        let r = &self.rates;
        r.piston_area_m2 * dp_pa * r.lever_arm_m * r.ejection_duration_s / r.main_payload_transverse_moi_kg_m2
    }

    /// Draws one run's inputs from `rng`; rejected mass-property draws are redrawn from
    /// `retry` ([`MeasuredMassProperties::draw`]), so every other draw of the run is the
    /// same whatever the mass-property model rejects.
    pub fn draw<R: Rng + ?Sized, Q: Rng + ?Sized>(&self, rng: &mut R, retry: &mut Q) -> RunInputs {
        let rc = self.rc_std;
        let uf = self.uf;
        let mut n = || -> f64 { rng.sample(StandardNormal) };
        // Mass properties (inertia_variability).
        let (tensor, mass, rejections, mass_drawn) = match &self.mass {
            MassModel::Thesis(t) => {
                let z: [f64; 7] = std::array::from_fn(|_| n());
                let [ixx, iyy, izz, ixy, ixz, iyz] = t.thesis_elements;
                if t.enabled {
                    // MATLAB draw order: Ixx, Iyy, Izz, Ixy, Iyz, Ixz, then mass.
                    let m = t.moi_error * rc;
                    let p = t.poi_error * rc;
                    (
                        tensor_from_thesis_elements(
                            ixx * (1.0 + m * z[0]),
                            iyy * (1.0 + m * z[1]),
                            izz * (1.0 + m * z[2]),
                            ixy * (1.0 + p * z[3]),
                            ixz * (1.0 + p * z[5]),
                            iyz * (1.0 + p * z[4]),
                        ),
                        t.mass_kg * (1.0 + t.mass_error * rc * z[6]),
                        0,
                        true,
                    )
                } else {
                    (
                        tensor_from_thesis_elements(ixx, iyy, izz, ixy, ixz, iyz),
                        t.mass_kg,
                        0,
                        true,
                    )
                }
            }
            MassModel::Measured(m) => match m.draw(rng, retry) {
                (Some((j, mass)), r) => (j, mass, r, true),
                (None, r) => {
                    let x = m.mean;
                    (
                        tensor_from_elements(&[x[0], x[1], x[2], x[3], x[4], x[5]]),
                        x[6],
                        r,
                        false,
                    )
                }
            },
        };
        let mut u = || -> f64 { rng.random::<f64>() };
        // Angular-rate perturbation (ang_rate_pert).
        let r = &self.rates;
        let u_roll = u();
        let u_trans = u();
        let z_dp: f64 = rng.sample(StandardNormal);
        let c: [f64; 7] = std::array::from_fn(|_| rng.random::<f64>()); // c1 c2 c3 c7 c8 c12 c13
        let on = |b: bool| if r.enabled && b { 1.0 } else { 0.0 };
        let w_roll = on(r.residual) * (r.roll_deg_s * uf).to_radians() * (2.0 * u_roll - 1.0);
        let w_trans = on(r.residual) * (r.transverse_deg_s * uf).to_radians() * (2.0 * u_trans - 1.0);
        let dp_pa = r.pressure_imbalance_psi * uf * PSI_TO_PA * rc * z_dp;
        let w_eject = on(r.ejection_imbalance) * self.ejection_rate_rad_s(dp_pa);
        let w_tip = on(r.tipoff) * r.tipoff_deg_s.to_radians();
        let c1 = c[0];
        let (c2, c3) = (c[1], c[2]);
        let c4 = (2.0 / 3.0) * c2;
        let c5 = c3 * (1.0 - c4);
        let c6 = 1.0 - c4 - c5;
        let (c7, c8) = (rc * c[3], rc * c[4]);
        let c9 = (2.0 / 3.0) * c7;
        let c10 = c8 * (1.0 - c9);
        let c11 = 1.0 - c9 - c10;
        let (c12, c13) = (rc * c[5], rc * c[6]);
        let c14 = (2.0 / 3.0) * c12;
        let c15 = c13 * (1.0 - c14);
        let c16 = 1.0 - c14 - c15;
        let w_pert = Vector3::new(
            c1 * w_roll + c4 * w_trans + c9 * w_eject + c14 * w_tip,
            (1.0 - c1) * w_roll + c5 * w_trans + c10 * w_eject + c15 * w_tip,
            c6 * w_trans + c11 * w_eject + c16 * w_tip,
        );
        // Ejection velocity (inertial).
        let zv: [f64; 3] = std::array::from_fn(|_| rng.sample(StandardNormal));
        let v0 = self.speed_m_s;
        let ve = if self.velocity.enabled {
            self.velocity.error * rc
        } else {
            0.0
        };
        let vel = Vector3::new(v0 * (1.0 + ve * zv[0]), v0 * ve * zv[1], v0 * ve * zv[2]);
        // Roll and pointing error (pointing_error).
        let up: [f64; 3] = std::array::from_fn(|_| rng.random::<f64>());
        let p = &self.pointing;
        let (dtheta, dpsi) = if p.enabled {
            let er = (p.roll_deg * uf).to_radians() * (2.0 * up[0] - 1.0);
            let ep = (p.pointing_deg * uf).to_radians() * (2.0 * up[1] - 1.0);
            (er + up[2] * ep, (1.0 - up[2]) * ep)
        } else {
            (0.0, 0.0)
        };
        RunInputs {
            tensor_g_kg_m2: tensor,
            mass_kg: mass,
            init: EjectionInit {
                omega_g0_rad_s: self.omega_g0_rad_s + w_pert,
                attitude_error_313_rad: [0.0, dtheta, dpsi],
                velocity_i_m_s: vel,
                position_i_m: self.position_i_m,
            },
            rejections,
            mass_drawn,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::{retry_rng, run_rng};
    use std::path::Path;

    fn baseline() -> DispersionModel {
        let s = Scenario::from_toml(
            "[body]\nconvention = \"thesis\"\nixx = 0.010601\niyy = 0.010601\nizz = 0.013255\nixy = -1.3e-5\nixz = 2.6e-5\niyz = -5.5e-5\n",
            Path::new("t.toml"),
        )
        .unwrap();
        DispersionModel::from_scenario(&s)
    }

    fn mean_std(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt())
    }

    #[test]
    fn draws_have_the_stated_distributions() {
        let d = baseline();
        let n = 20_000;
        let draws: Vec<RunInputs> = (0..n)
            .map(|i| d.draw(&mut run_rng(7, i), &mut retry_rng(7, i)))
            .collect();
        // Ixx: mean nominal, std = 1 %·(1/3)·Ixx.
        let ixx: Vec<f64> = draws.iter().map(|r| r.tensor_g_kg_m2[(0, 0)]).collect();
        let (m, s) = mean_std(&ixx);
        assert!((m / 0.010601 - 1.0).abs() < 3.0 * 0.01 / 3.0 / (n as f64).sqrt() * 1.5);
        assert!((s / (0.010601 * 0.01 / 3.0) - 1.0).abs() < 0.03, "{s}");
        // Mass: std 5 %/3.
        let mass: Vec<f64> = draws.iter().map(|r| r.mass_kg).collect();
        let (_, s) = mean_std(&mass);
        assert!((s / (3.4 * 0.05 / 3.0) - 1.0).abs() < 0.03);
        // Pointing: δθ bounded by (0.8 + 0.5)·uf degrees, δψ by 0.5·uf, δφ = 0.
        for r in &draws {
            let [phi, th, psi] = r.init.attitude_error_313_rad;
            assert_eq!(phi, 0.0);
            assert!(th.abs() <= (1.3f64 * 1.25).to_radians() + 1e-15);
            assert!(psi.abs() <= (0.5f64 * 1.25).to_radians() + 1e-15);
        }
        // Velocity x: mean 50, std 50·1 %/3.
        let vx: Vec<f64> = draws.iter().map(|r| r.init.velocity_i_m_s.x).collect();
        let (m, s) = mean_std(&vx);
        assert!((m - 50.0).abs() < 0.01 && (s / (50.0 * 0.01 / 3.0) - 1.0).abs() < 0.03);
        // ω_z perturbation: tip-off share c16 ≤ 1, so ω_z ≤ 4π + roll + trans + tip bounds.
        let tip = 60f64.to_radians();
        for r in &draws {
            let w = r.init.omega_g0_rad_s;
            assert!(w.z >= 4.0 * std::f64::consts::PI - 0.1 && w.z <= 4.0 * std::f64::consts::PI + tip + 0.1);
            // The tip-off goes mostly to z: c16 ≥ 1 − 2/9 − 1/3 > 0.
            assert!(w.x.abs() <= tip / 3.0 * (2.0 / 3.0) + 0.05);
        }
    }

    #[test]
    fn switching_a_group_off_leaves_the_other_draws_unchanged() {
        let mut d = baseline();
        let a = d.draw(&mut run_rng(3, 5), &mut retry_rng(3, 5));
        d.pointing.enabled = false;
        let b = d.draw(&mut run_rng(3, 5), &mut retry_rng(3, 5));
        assert_eq!(a.tensor_g_kg_m2, b.tensor_g_kg_m2);
        assert_eq!(a.init.omega_g0_rad_s, b.init.omega_g0_rad_s);
        assert_eq!(b.init.attitude_error_313_rad, [0.0; 3]);
    }

    #[test]
    fn measured_model_reproduces_covariance_and_rejects_nonphysical() {
        let mean = [0.0106, 0.0107, 0.0134, 1e-6, -2e-6, 3e-6];
        let mut cov = [[0.0; 6]; 6];
        let u = [2e-5, 2e-5, 2e-5, 1e-5, 1e-5, 1e-5];
        for k in 0..6 {
            cov[k][k] = u[k] * u[k];
        }
        cov[0][1] = 0.5 * u[0] * u[1];
        cov[1][0] = cov[0][1];
        let m = MeasuredMassProperties::new(mean, cov, 3.4, 0.001).unwrap();
        let n = 20_000;
        let mut x = Vec::new();
        let mut y = Vec::new();
        for i in 0..n {
            let (drawn, rej) = m.draw(&mut run_rng(1, i), &mut retry_rng(1, i));
            let (j, _) = drawn.unwrap();
            assert_eq!(rej, 0);
            x.push(j[(0, 0)]);
            y.push(j[(1, 1)]);
        }
        let (mx, sx) = mean_std(&x);
        let (my, sy) = mean_std(&y);
        let r = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum::<f64>() / ((n - 1) as f64 * sx * sy);
        assert!((sx / u[0] - 1.0).abs() < 0.03 && (r - 0.5).abs() < 0.03, "{sx} {r}");
        // A covariance so wide that many draws violate the triangle inequality.
        let mut wide = [[0.0; 6]; 6];
        wide[2][2] = (0.01f64).powi(2);
        let m = MeasuredMassProperties::new([0.01, 0.01, 0.0195, 0.0, 0.0, 0.0], wide, 3.4, 0.0).unwrap();
        let total: u32 = (0..1000)
            .map(|i| m.draw(&mut run_rng(2, i), &mut retry_rng(2, i)).1)
            .sum();
        assert!(total > 100, "rejections {total}");
        // Not PSD.
        let mut bad = [[0.0; 6]; 6];
        bad[0][0] = -1e-6;
        assert!(matches!(
            MeasuredMassProperties::new(mean, bad, 3.4, 0.0),
            Err(DispersionError::NotPsd { .. })
        ));
    }
}
