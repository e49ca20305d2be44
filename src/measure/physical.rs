//! Physical consistency of a measured tensor, with its uncertainty
//! (docs/measurement.md, "Physical consistency").
//!
//! A rigid body's principal moments obey the triangle inequalities I_a + I_b ≥ I_c
//! (every moment is ∫(r² − r_c²) dm, so I_a + I_b − I_c = 2∫r_c² dm ≥ 0). Of the
//! three, only the one with the *largest* moment on the right can fail for positive
//! moments, and its margin has a closed form in the elements:
//!
//! ```text
//! M   = I_a + I_b − I_max = tr J − 2 λ_max(J)                       (kg·m²)
//! ∂M/∂e = (1, 1, 1, 0, 0, 0) − 2 (vx², vy², vz², −2vx vy, −2vx vz, −2vy vz)
//! u²(M) = (∂M/∂e) Σ_e (∂M/∂e)ᵀ                                      (GUM Eq 13)
//! ```
//!
//! with v the unit eigenvector of λ_max and e = (Ixx, Iyy, Izz, Pxy, Pxz, Pyz),
//! Pxy = ∫xy dm (the derivative of λ with respect to J is v vᵀ; the second row is the
//! least-squares design row of axis v, `tensor::design_row`). M < −k u(M) is an
//! error; −k u(M) ≤ M < 0 a warning (violated, but within the uncertainty).

use crate::inertia::{principal_frame, tensor_from_elements};
use crate::measure::tensor::design_row;
use nalgebra::DMatrix;
use serde::Serialize;

/// Coverage factor of the physical-consistency test.
// NOTE: k = 3: a physical body is refused with probability ~0.13 % (one-sided,
// Gaussian margin) — the same k as the |E_n| > 3 flag of the CAD prior.
pub const K_PHYSICAL: f64 = 3.0;

/// The binding triangle inequality of a tensor and its margin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TriangleMargin {
    /// The inequality, in the principal-frame names (e.g. "I1 + I2 ≥ I3").
    pub inequality: String,
    /// M = I_a + I_b − I_c, kg·m² (negative: violated).
    pub margin_kg_m2: f64,
    /// u(M) by linear propagation, kg·m².
    pub u_kg_m2: f64,
}

/// How a margin compares with its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Verdict {
    /// M ≥ 0.
    Physical,
    /// −k u ≤ M < 0: violated within the uncertainty.
    WithinUncertainty,
    /// M < −k u: violated beyond it.
    Violated,
}

impl TriangleMargin {
    /// The verdict at [`K_PHYSICAL`].
    pub fn verdict(&self) -> Verdict {
        if self.margin_kg_m2 >= 0.0 {
            Verdict::Physical
        } else if self.margin_kg_m2 >= -K_PHYSICAL * self.u_kg_m2 {
            Verdict::WithinUncertainty
        } else {
            Verdict::Violated
        }
    }

    /// The margin in units of its uncertainty.
    pub fn z(&self) -> f64 {
        self.margin_kg_m2 / self.u_kg_m2
    }
}

/// The binding triangle inequality of `e` (Ixx, Iyy, Izz, Pxy, Pxz, Pyz; kg·m²) with
/// covariance `cov` (the first 6 × 6 block is used). `None` if the tensor is not
/// finite.
pub fn triangle_margin(e: &[f64; 6], cov: &DMatrix<f64>) -> Option<TriangleMargin> {
    let pf = principal_frame(&tensor_from_elements(e)).ok()?;
    let m = pf.moments_kg_m2;
    let c = (0..3).max_by(|&a, &b| m[a].total_cmp(&m[b]))?;
    let (a, b) = match c {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let v = pf.c.column(c).into_owned();
    let row = design_row(&v);
    let g: [f64; 6] = std::array::from_fn(|i| if i < 3 { 1.0 } else { 0.0 } - 2.0 * row[i]);
    let mut var = 0.0;
    for i in 0..6 {
        for k in 0..6 {
            var += g[i] * cov[(i, k)] * g[k];
        }
    }
    Some(TriangleMargin {
        inequality: format!("I{} + I{} ≥ I{}", a + 1, b + 1, c + 1),
        margin_kg_m2: m[a] + m[b] - m[c],
        u_kg_m2: var.max(0.0).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::propagation::propagate_linear;
    use nalgebra::DVector;

    #[test]
    fn margin_and_its_u_match_numerical_propagation() {
        let e = [0.0106, 0.0107, 0.0133, 1e-5, -2.6e-5, 5.5e-5];
        let a = DMatrix::from_fn(6, 6, |r, c| ((r * 5 + c * 3) % 7) as f64 * 1e-6);
        let cov = &a * a.transpose() + DMatrix::identity(6, 6) * 1e-12;
        let t = triangle_margin(&e, &cov).unwrap();
        assert_eq!(t.inequality, "I1 + I2 ≥ I3");
        let f = |x: &DVector<f64>| {
            let pf = principal_frame(&tensor_from_elements(&[x[0], x[1], x[2], x[3], x[4], x[5]])).unwrap();
            let m = pf.moments_kg_m2;
            DVector::from_vec(vec![m.x + m.y - m.z])
        };
        let lin = propagate_linear(&f, &DVector::from_row_slice(&e), &cov);
        assert!((t.margin_kg_m2 - lin.value[0]).abs() < 1e-15);
        assert!(
            (t.u_kg_m2 / lin.u()[0] - 1.0).abs() < 1e-5,
            "{} vs {}",
            t.u_kg_m2,
            lin.u()[0]
        );
        assert_eq!(t.verdict(), Verdict::Physical);
    }

    #[test]
    fn verdict_uses_k_times_u() {
        let cov = DMatrix::identity(6, 6) * 1e-8; // u(M) = 1e-4·√(1+1+1)… for diagonal J
        // Flat disc-like body: Izz slightly above Ixx + Iyy.
        let within = triangle_margin(&[0.005, 0.005, 0.0101, 0.0, 0.0, 0.0], &cov).unwrap();
        assert_eq!(within.verdict(), Verdict::WithinUncertainty);
        let beyond = triangle_margin(&[0.005, 0.005, 0.012, 0.0, 0.0, 0.0], &cov).unwrap();
        assert_eq!(beyond.verdict(), Verdict::Violated);
        assert!((beyond.u_kg_m2 - 3f64.sqrt() * 1e-4).abs() < 1e-12);
        assert!((beyond.margin_kg_m2 + 0.002).abs() < 1e-12);
    }
}
