//! `plan`: how many repeats or timestamp cycles per set reach a target uncertainty.

use super::*;

/// One row of a measurement plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanRow {
    /// Tensor element.
    pub element: String,
    /// Current standard uncertainty, kg·m².
    pub u_now: f64,
    /// Target standard uncertainty, kg·m².
    pub u_target: f64,
    /// Part of u² that more period readings cannot reduce (calibration body, CoM,
    /// mass), as a standard uncertainty.
    pub u_floor: f64,
    /// Repeats per set needed (same for every set), `None` if the floor exceeds the target.
    pub repeats_per_set: Option<u64>,
    /// Equivalent cycles per set in a timestamp run, `None` if unreachable.
    pub cycles_per_set: Option<u64>,
}

/// How many repeats (or timestamp cycles) per set reach the target uncertainties
/// at the session's observed scatter.
///
/// Every period set's contribution to u² scales as 1/n with that set's own reading
/// count n_s, the others (calibration body, CoM, mass) do not. With n repeats in every
/// set, u²(n) = Σ_s u²_s·n_s/n + u²_floor, so n = Σ_s u²_s·n_s / (target² − u²_floor).
/// (Scaling by one common n₀ would misjudge every set whose count differs, e.g. after
/// readings were excluded.)
pub fn plan(session: &Session, m: &Measurement, moi_rel: Option<f64>, poi_abs: Option<f64>) -> Vec<PlanRow> {
    let n_sets = session.sets.len();
    // The input order of `measure`: the sets by name, then the other inputs.
    let n_of: Vec<f64> = session.sets.values().map(|s| s.n.max(1) as f64).collect();
    let sigma = session
        .sets
        .values()
        .map(|s| s.std_s.max(session.timer_u_s))
        .fold(0.0f64, f64::max);
    (0..6)
        .filter(|&i| m.determination.determined[i])
        .filter_map(|i| {
            let target = if i < 3 {
                moi_rel.map(|r| r * m.tensor[i].abs())
            } else {
                poi_abs
            }?;
            // vp1: the period variance with one reading per set; vf: the floor.
            let mut vp1 = 0.0;
            let mut vf = 0.0;
            for k in 0..m.jacobian.ncols() {
                for l in 0..m.jacobian.ncols() {
                    let c = m.jacobian[(i, k)] * m.input_covariance[(k, l)] * m.jacobian[(i, l)];
                    if k < n_sets && l < n_sets {
                        // Periods of different sets are independent: only k == l is non-zero.
                        vp1 += c * n_of[k].sqrt() * n_of[l].sqrt();
                    } else {
                        vf += c
                    }
                }
            }
            let (repeats, cycles) = if target * target > vf {
                let n = (vp1 / (target * target - vf)).ceil().max(3.0) as u64;
                let u_t_needed = sigma / (n as f64).sqrt();
                (
                    Some(repeats_needed(sigma, u_t_needed).max(n)),
                    Some(cycles_needed(sigma, u_t_needed)),
                )
            } else {
                (None, None)
            };
            Some(PlanRow {
                element: ELEMENT_NAMES[i].to_string(),
                u_now: m.tensor_u[i],
                u_target: target,
                u_floor: vf.max(0.0).sqrt(),
                repeats_per_set: repeats,
                cycles_per_set: cycles,
            })
        })
        .collect()
}

/// The cycles per set of one timestamp run that reach every target of a plan: the
/// largest of the rows' counts. Refused when the plan has no row (no target given) or
/// a row's floor exceeds its target (no count reaches it).
pub fn planned_cycles(rows: &[PlanRow]) -> Result<u64, PlanError> {
    if rows.is_empty() {
        return Err(PlanError::NoTarget);
    }
    rows.iter().try_fold(0, |n, r| match r.cycles_per_set {
        Some(c) => Ok(n.max(c)),
        None => Err(PlanError::Unreachable {
            element: r.element.clone(),
            target: r.u_target,
            floor: r.u_floor,
        }),
    })
}

/// Why a plan gives no count.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("no target: give --moi-rel and/or --poi")]
    NoTarget,
    #[error(
        "{element}: the target u {target:.2e} kg·m² is below the floor {floor:.2e} kg·m² that no \
         number of cycles reduces"
    )]
    Unreachable { element: String, target: f64, floor: f64 },
}
