//! The continuous balance optimum by sequential QP (clarabel, through [`super::qp`]).
//!
//! r(d) is nearly linear (exactly so if the CoM did not move): each iteration
//! linearises r and the ratio margins at the current d, solves the QP, and repeats until
//! the step is below 1e-6 g; the exact update then confirms the linear prediction
//! (docs/balancing.md, "Continuous optimum").
//!
//! # Scaling
//!
//! The QP's variables are grams, not kilograms, and every inequality row is divided by
//! its largest coefficient. With kilograms a POI tolerance of 1e-6 kg·m² puts Hessian
//! entries near 1e7 next to bounds of 0.01 and ratio rows near 1e-3, and the interior
//! point method stopped at its iteration limit; in grams the Hessian is O(10), the bounds
//! O(10) and every row O(1).

use super::problem::{Continuous, DesignError, Problem, relaxed_bounds, residuals};
use super::qp::{Qp, QpError, solve};
use nalgebra::{DMatrix, DVector};

/// Grams per kilogram: the QP's variable unit.
const G_PER_KG: f64 = 1e3;

/// A linearisation r ≈ r0 + G (d − d0), margins m ≈ m0 + ∇m·(d − d0), all in kg.
pub(super) struct Linear<'a> {
    pub r0: &'a DVector<f64>,
    pub g: &'a DMatrix<f64>,
    pub m0: &'a [f64; 2],
    pub gm: &'a [DVector<f64>; 2],
    pub d0: &'a DVector<f64>,
}

/// An inequality row a·x ≤ b divided by max |a_i| (rows of zeros are kept as they are).
fn scaled_row(a: DVector<f64>, b: f64) -> (DVector<f64>, f64) {
    let s = a.amax();
    if s > 0.0 { (a / s, b / s) } else { (a, b) }
}

impl Problem<'_> {
    /// The continuous optimum by sequential QP.
    pub fn continuous(&self) -> Result<Continuous, DesignError> {
        let n = self.n();
        let opts = self.options();
        let (lo, hi) = relaxed_bounds(&opts);
        let mut d = vec![0.0; n];
        let mut almost = false;
        let mut iterations = 0;
        let mut lin_err = 0.0;
        for it in 0..30 {
            iterations = it + 1;
            let (r0, g, m0, gm) = self.linearise(&d);
            let dv = DVector::from_row_slice(&d);
            let lin = Linear {
                r0: &r0,
                g: &g,
                m0: &m0,
                gm: &gm,
                d0: &dv,
            };
            let qp = self.continuous_qp(&lin, &lo, &hi);
            let sol = match solve(&qp) {
                Ok(s) => s,
                Err(QpError::Infeasible) => return Err(self.diagnose(&lo, &hi)),
                Err(e) => return Err(e.into()),
            };
            almost |= sol.almost;
            let x_kg = &sol.x / G_PER_KG;
            let step = (&x_kg - &dv).amax();
            // Linear prediction of the residuals at the new point vs the exact update.
            let pred = &r0 + &g * (&x_kg - &dv);
            d = x_kg
                .iter()
                .zip(lo.iter().zip(&hi))
                .map(|(x, (l, h))| x.clamp(*l, *h))
                .collect();
            let exact = residuals(&self.apply(&d), &self.hw.targets);
            lin_err = exact
                .iter()
                .zip(pred.iter())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            // NOTE: 1e-9 kg = 1 µg: far below the 0.02 g mass tolerance of any part.
            if step < 1e-9 {
                break;
            }
        }
        let p = self.apply(&d);
        Ok(Continuous {
            objective: self.objective(&d),
            added_mass_kg: d.iter().sum(),
            mass_by_hole_kg: d.clone(),
            residuals: residuals(&p, &self.hw.targets),
            linearisation_error: lin_err,
            iterations,
            almost_solved: almost,
        })
    }

    /// The QP of one SQP iteration in x (mass change per hole, grams) from the
    /// linearisation `lin`: minimise ½‖r0 + G(x/1000 − d0)‖² + λ Σ x/1000.
    fn continuous_qp(&self, lin: &Linear, lo: &[f64], hi: &[f64]) -> Qp {
        let t = &self.hw.targets;
        let n = self.n();
        // Residual per gram, and the residual at x = 0.
        let gg = lin.g / G_PER_KG;
        let rc = lin.r0 - lin.g * lin.d0;
        // ½‖rc + Gg x‖² + λ/1000 Σ x = ½ xᵀ(GgᵀGg)x + (Ggᵀ rc + λ/1000·1)ᵀ x + const.
        // NOTE: a ridge of 1e-12·trace keeps the Hessian positive definite (40 holes,
        // rank ≤ 7) so the solution is unique without changing it measurably.
        let mut hess = gg.transpose() * &gg;
        let ridge = 1e-12 * hess.trace().max(1.0);
        for j in 0..n {
            hess[(j, j)] += ridge;
        }
        let grad = gg.transpose() * &rc + DVector::from_element(n, t.mass_cost_per_kg / G_PER_KG);
        let unit = |j: usize, s: f64| {
            let mut v = DVector::zeros(n);
            v[j] = s;
            v
        };
        let mut ineq = Vec::new();
        // Block 1: per-hole bounds lo_i ≤ x_i ≤ hi_i (g): what fits, what is installed.
        for j in 0..n {
            ineq.push((unit(j, -1.0), -lo[j] * G_PER_KG));
            ineq.push((unit(j, 1.0), hi[j] * G_PER_KG));
        }
        // Block 2: added-mass budget Σ(installed + x) ≤ budget (g).
        let budget_g = (t.max_added_mass_kg - self.installed_mass()) * G_PER_KG;
        ineq.push((DVector::from_element(n, 1.0), budget_g));
        // Block 3: valid relaxation of the weight count: a weight of mass x_i needs at
        // least x_i / m_max,i of a slot, so Σ x_i / m_max,i ≤ max_weights (empty holes).
        let mut cnt = DVector::zeros(n);
        for j in 0..n {
            if self.installed[j].is_none() && hi[j] > 0.0 {
                cnt[j] = 1.0 / (hi[j] * G_PER_KG);
            }
        }
        ineq.push(scaled_row(cnt, t.max_weights as f64));
        // Block 4: inertia ratios, linearised: m0 + ∇m·(x/1000 − d0) ≥ 0, each row
        // divided by its largest coefficient (the margins are ~1e-3 kg·m²).
        for k in 0..2 {
            let a = -&lin.gm[k] / G_PER_KG;
            let b = lin.m0[k] - lin.gm[k].dot(lin.d0);
            ineq.push(scaled_row(a, b));
        }
        Qp {
            hessian: hess,
            gradient: grad,
            ineq,
            eq: vec![],
        }
    }
}
