//! The one module that talks to clarabel (Goulart & Chen 2024).
//!
//! clarabel solves
//!
//! ```text
//! minimise ½ xᵀ P x + qᵀ x   subject to   A x + s = b,  s ∈ K
//! ```
//!
//! with K here the non-negative orthant (`NonnegativeConeT`, rows meaning A x ≤ b)
//! and, for equalities, the zero cone (`ZeroConeT`). Only the upper triangle of P is
//! read. The names P, q, A, b follow the solver's paper and stay inside this module.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// Why a QP could not be solved.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum QpError {
    /// The constraints admit no point.
    #[error("the constraints cannot all be met (primal infeasible)")]
    Infeasible,
    /// The solver stopped without a usable answer.
    #[error("QP solver stopped: {0}")]
    Failed(String),
}

/// A QP: minimise ½xᵀHx + gᵀx subject to C x ≤ d (inequalities) and E x = f.
#[derive(Debug, Clone)]
pub struct Qp {
    /// Hessian H (symmetric positive semi-definite).
    pub hessian: DMatrix<f64>,
    /// Linear term g.
    pub gradient: DVector<f64>,
    /// Inequality rows C x ≤ d.
    pub ineq: Vec<(DVector<f64>, f64)>,
    /// Equality rows E x = f.
    pub eq: Vec<(DVector<f64>, f64)>,
}

/// A solution.
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    pub x: DVector<f64>,
    /// ½xᵀHx + gᵀx at x.
    pub objective: f64,
    /// The solver only reached reduced accuracy (`AlmostSolved`): flagged, still used.
    pub almost: bool,
}

fn csc(rows: usize, cols: usize, dense: impl Fn(usize, usize) -> f64, upper_only: bool) -> CscMatrix<f64> {
    let (mut ri, mut ci, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for c in 0..cols {
        for r in 0..rows {
            if upper_only && r > c {
                continue;
            }
            let x = dense(r, c);
            if x != 0.0 {
                ri.push(r);
                ci.push(c);
                v.push(x);
            }
        }
    }
    CscMatrix::new_from_triplets(rows, cols, ri, ci, v)
}

/// Solves the QP with clarabel.
pub fn solve(qp: &Qp) -> Result<QpSolution, QpError> {
    let n = qp.gradient.len();
    // P: upper triangle of the Hessian.
    let p = csc(n, n, |r, c| qp.hessian[(r, c)], true);
    let q: Vec<f64> = qp.gradient.iter().copied().collect();
    // A, b: equality rows first (zero cone), then inequality rows (non-negative cone).
    let rows: Vec<&(DVector<f64>, f64)> = qp.eq.iter().chain(qp.ineq.iter()).collect();
    let a = csc(rows.len(), n, |r, c| rows[r].0[c], false);
    let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    if !qp.eq.is_empty() {
        cones.push(SupportedConeT::ZeroConeT(qp.eq.len()));
    }
    if !qp.ineq.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(qp.ineq.len()));
    }
    // NOTE: verbose(false): clarabel prints to stdout by default, which would corrupt
    // --json output. Tolerances are the defaults (1e-8 relative gap and feasibility).
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .map_err(|e| QpError::Failed(format!("settings: {e:?}")))?;
    let mut solver =
        DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|e| QpError::Failed(format!("setup: {e:?}")))?;
    solver.solve();
    let status = solver.solution.status;
    let x = DVector::from_vec(solver.solution.x.clone());
    let objective = 0.5 * (x.transpose() * &qp.hessian * &x)[(0, 0)] + qp.gradient.dot(&x);
    match status {
        SolverStatus::Solved => Ok(QpSolution {
            x,
            objective,
            almost: false,
        }),
        SolverStatus::AlmostSolved => Ok(QpSolution {
            x,
            objective,
            almost: true,
        }),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Err(QpError::Infeasible),
        other => Err(QpError::Failed(format!("{other:?}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// minimise ½(x² + y²) − x − y subject to x + y ≤ 1, x ≥ 0, y ≥ 0: x = y = ½.
    #[test]
    fn hand_solvable_qp() {
        let qp = Qp {
            hessian: DMatrix::identity(2, 2),
            gradient: DVector::from_vec(vec![-1.0, -1.0]),
            ineq: vec![
                (DVector::from_vec(vec![1.0, 1.0]), 1.0),
                (DVector::from_vec(vec![-1.0, 0.0]), 0.0),
                (DVector::from_vec(vec![0.0, -1.0]), 0.0),
            ],
            eq: vec![],
        };
        let s = solve(&qp).unwrap();
        assert!((s.x[0] - 0.5).abs() < 1e-7 && (s.x[1] - 0.5).abs() < 1e-7);
        assert!((s.objective - (0.25 - 1.0)).abs() < 1e-7);
        // With the equality x = 0.2: y = 0.8 (the sum constraint binds).
        let mut q2 = qp.clone();
        q2.eq.push((DVector::from_vec(vec![1.0, 0.0]), 0.2));
        let s = solve(&q2).unwrap();
        assert!((s.x[1] - 0.8).abs() < 1e-7);
    }

    /// x ≥ 1 and x ≤ 0 together: infeasible.
    #[test]
    fn infeasible_qp() {
        let qp = Qp {
            hessian: DMatrix::identity(1, 1),
            gradient: DVector::zeros(1),
            ineq: vec![
                (DVector::from_vec(vec![-1.0]), -1.0),
                (DVector::from_vec(vec![1.0]), 0.0),
            ],
            eq: vec![],
        };
        assert_eq!(solve(&qp).unwrap_err(), QpError::Infeasible);
    }
}
