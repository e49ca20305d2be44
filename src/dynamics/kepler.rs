//! Analytic two-body (Kepler) propagation: the truth for the orbit validation cases
//! (thesis §4.2, Tables 4.1–4.3).
//!
//! The thesis used Shepperd's universal-variable method; any exact method is
//! equivalent for an elliptic orbit. Here: mean anomaly M = n t, Kepler's equation
//! E − e sin E = M solved by Newton iteration to machine precision, perifocal
//! position/velocity rotated to inertial by R3(−Ω) R1(−i) R3(−ω).

use nalgebra::{Matrix3, Vector3};

/// Classical orbital elements of an elliptic orbit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitalElements {
    /// Semi-major axis a (m).
    pub semi_major_axis_m: f64,
    /// Eccentricity e (0 ≤ e < 1).
    pub eccentricity: f64,
    /// Inclination i (rad).
    pub inclination_rad: f64,
    /// Right ascension of the ascending node Ω (rad).
    pub raan_rad: f64,
    /// Argument of perigee ω (rad).
    pub arg_perigee_rad: f64,
    /// Mean anomaly at t = 0 (rad); 0 = start at perigee.
    pub mean_anomaly0_rad: f64,
}

impl OrbitalElements {
    /// Table 4.1: a = 10 000 km, e = 0.2, Ω = 60°, i = 45°, ω = 30°, at perigee.
    pub fn thesis_table_4_1() -> Self {
        Self {
            semi_major_axis_m: 10_000e3,
            eccentricity: 0.2,
            inclination_rad: 45f64.to_radians(),
            raan_rad: 60f64.to_radians(),
            arg_perigee_rad: 30f64.to_radians(),
            mean_anomaly0_rad: 0.0,
        }
    }

    /// Orbital period 2π√(a³/μ) (s).
    pub fn period_s(&self, mu_m3_s2: f64) -> f64 {
        2.0 * std::f64::consts::PI * (self.semi_major_axis_m.powi(3) / mu_m3_s2).sqrt()
    }

    /// Inertial position (m) and velocity (m/s) at time `t_s` after epoch.
    pub fn state_at(&self, mu_m3_s2: f64, t_s: f64) -> (Vector3<f64>, Vector3<f64>) {
        let a = self.semi_major_axis_m;
        let e = self.eccentricity;
        let n = (mu_m3_s2 / a.powi(3)).sqrt();
        let m = self.mean_anomaly0_rad + n * t_s;
        let ecc_anom = solve_kepler(m, e);
        let (se, ce) = ecc_anom.sin_cos();
        let b = a * (1.0 - e * e).sqrt();
        // Perifocal frame: x toward perigee.
        let r_pf = Vector3::new(a * (ce - e), b * se, 0.0);
        let edot = n / (1.0 - e * ce);
        let v_pf = Vector3::new(-a * se * edot, b * ce * edot, 0.0);
        let q = self.perifocal_to_inertial();
        (q * r_pf, q * v_pf)
    }

    /// Rotation from the perifocal frame to inertial: R3(−Ω)·R1(−i)·R3(−ω).
    pub fn perifocal_to_inertial(&self) -> Matrix3<f64> {
        let rz = |a: f64| {
            let (s, c) = a.sin_cos();
            Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
        };
        let (si, ci) = self.inclination_rad.sin_cos();
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, ci, -si, 0.0, si, ci);
        rz(self.raan_rad) * rx * rz(self.arg_perigee_rad)
    }
}

/// Solves Kepler's equation E − e sin E = M for E (rad), elliptic case.
///
/// NOTE: Newton from E0 = M + e sin M (or π for e > 0.8) converges quadratically; we
/// stop when the update is below 1e-15 rad or after 50 iterations.
pub fn solve_kepler(mean_anomaly_rad: f64, e: f64) -> f64 {
    let m = mean_anomaly_rad;
    let mut ecc = if e > 0.8 { std::f64::consts::PI } else { m + e * m.sin() };
    for _ in 0..50 {
        let f = ecc - e * ecc.sin() - m;
        let d = f / (1.0 - e * ecc.cos());
        ecc -= d;
        if d.abs() < 1e-15 * (1.0 + ecc.abs()) {
            break;
        }
    }
    ecc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::MU_EARTH_M3_S2;

    #[test]
    fn kepler_equation_is_solved() {
        for &e in &[0.0, 0.2, 0.7, 0.95] {
            for k in 0..20 {
                let m = k as f64 * 0.37;
                let ecc = solve_kepler(m, e);
                assert!((ecc - e * ecc.sin() - m).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn orbit_conserves_energy_and_closes() {
        let el = OrbitalElements::thesis_table_4_1();
        let (r0, v0) = el.state_at(MU_EARTH_M3_S2, 0.0);
        // Perigee radius a(1 − e) and vis-viva speed.
        assert!((r0.norm() - 8_000e3).abs() < 1e-6);
        let vis_viva = (MU_EARTH_M3_S2 * (2.0 / r0.norm() - 1.0 / el.semi_major_axis_m)).sqrt();
        assert!((v0.norm() - vis_viva).abs() < 1e-9);
        let t = el.period_s(MU_EARTH_M3_S2);
        let (r1, v1) = el.state_at(MU_EARTH_M3_S2, t);
        assert!((r1 - r0).norm() < 1e-6);
        assert!((v1 - v0).norm() < 1e-9);
        // r ⟂ v at perigee.
        assert!(r0.dot(&v0).abs() / (r0.norm() * v0.norm()) < 1e-14);
    }
}
