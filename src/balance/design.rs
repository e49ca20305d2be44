//! Balance design: the continuous optimum (sequential QP with clarabel) and the K best
//! discrete weight configurations (branch-and-bound on the QP relaxation).
//!
//! # Formulation (docs/balancing.md)
//!
//! Decision variables: the mass change d_i at each hole (kg); for a plain design every
//! hole starts empty and d_i ≥ 0, for a trim d_i may remove or swap an installed part.
//! Residuals r(d), each divided by its tolerance: CoM x, y (and z if targeted) from the
//! spin axis, Pxy, Pxz, Pyz, and Ixx − Iyy of the exact update ([`MassProperties`]).
//!
//! ```text
//! minimise   ½ ‖r(d)‖² + λ Σ d_i  (+ μ · number of changed holes, discrete only)
//! subject to d_i ∈ [lo_i, hi_i]                    (what fits, what is installed)
//!            Σ m_final ≤ budget                    (added mass)
//!            Izz' − ρ Ixx' ≥ 0,  Izz' − ρ Iyy' ≥ 0  (inertia ratio ρ = 1.25)
//! ```
//!
//! r(d) is nearly linear (exactly so if the CoM did not move): each sequential-QP
//! iteration linearises r and the ratio margins at the current d, solves the QP, and
//! repeats until the step is below 1e-9 kg; the exact update then confirms the linear
//! prediction.
//!
//! # Discrete weights
//!
//! Each hole takes one option: keep as is, or one catalogue part that fits (or, when
//! trimming, removal). Branch-and-bound: holes in order of decreasing continuous mass;
//! a node's lower bound is the QP over its free holes with their options relaxed to the
//! interval [min, max] and a valid linear relaxation of the weight count
//! (Σ d_i / m_max,i ≤ remaining count); nodes whose bound cannot beat the K-th best
//! configuration are pruned; every node also evaluates its "complete with nothing more"
//! configuration exactly, so good incumbents appear early. Stock, budgets, count and
//! the ratio constraints are enforced exactly on every candidate.
//!
//! The search runs over the holes of the continuous solution's support and their
//! neighbours (same station other plane, adjacent stations) — all holes when there are
//! at most 16 — and each candidate is then polished by single-hole moves over *every*
//! hole. When the node limit is reached the search says so; the gap between the best
//! discrete objective and the continuous optimum (a lower bound) is always reported.

use super::hardware::{Hardware, Targets};
use super::qp::{Qp, QpError, solve};
use super::update::MassProperties;
use crate::inertia::elements;
use nalgebra::{DMatrix, DVector, Vector3};
use serde::Serialize;
use thiserror::Error;

/// Errors of the balance design.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DesignError {
    /// A constraint cannot be met with the available holes, weights and budgets.
    #[error("{0}")]
    Infeasible(String),
    /// The QP solver failed.
    #[error(transparent)]
    Qp(#[from] QpError),
    /// No discrete configuration satisfies every constraint.
    #[error("{0}")]
    NoCandidate(String),
    /// A Monte Carlo check could not be set up (e.g. a covariance that is not
    /// positive semi-definite).
    #[error("Monte Carlo check: {0}")]
    Check(String),
}

/// One hole option.
#[derive(Debug, Clone, PartialEq)]
pub struct HoleOption {
    /// Part in the hole afterwards (`None` = empty).
    pub part: Option<usize>,
    /// Mass change (kg).
    pub delta_kg: f64,
    /// Whether the technician has to touch the hole.
    pub changed: bool,
}

/// The design problem: measured mass properties, hardware, what is installed.
pub struct Problem<'a> {
    /// As measured (with whatever is installed).
    pub base: MassProperties,
    pub hw: &'a Hardware,
    /// Installed part per hole (trim), `None` = empty.
    pub installed: Vec<Option<usize>>,
}

/// The continuous optimum.
#[derive(Debug, Clone, Serialize)]
pub struct Continuous {
    /// ½‖r‖² + λΣd at the optimum (exact update).
    pub objective: f64,
    /// Σ d_i (kg).
    pub added_mass_kg: f64,
    /// d_i per hole (kg), hole order of the hardware file.
    pub mass_by_hole_kg: Vec<f64>,
    /// Scaled residuals at the optimum (exact).
    pub residuals: Vec<f64>,
    /// Largest |exact − linear prediction| of a scaled residual at the last iterate.
    pub linearisation_error: f64,
    pub iterations: usize,
    /// clarabel reported reduced accuracy on some iteration.
    pub almost_solved: bool,
}

/// A discrete configuration.
#[derive(Debug, Clone, Serialize)]
pub struct Configuration {
    /// Option index per hole.
    #[serde(skip)]
    pub choice: Vec<usize>,
    /// Final part per hole, for holes that hold one: (hole, part).
    pub weights: Vec<(usize, usize)>,
    /// Holes the technician must touch.
    pub changed_holes: Vec<usize>,
    /// Total mass of the installed weights afterwards (kg).
    pub weights_mass_kg: f64,
    /// Σ d_i (kg): mass added by this change.
    pub delta_mass_kg: f64,
    /// Objective (exact update, including the change cost).
    pub objective: f64,
    /// Scaled residuals (exact update).
    pub residuals: Vec<f64>,
    /// Predicted mass properties (exact update).
    #[serde(skip)]
    pub predicted: MassProperties,
}

/// How the discrete search went.
#[derive(Debug, Clone, Serialize)]
pub struct SearchStats {
    pub nodes: usize,
    pub qp_solves: usize,
    /// The branch-and-bound finished (the K best over the searched holes are proven).
    pub complete: bool,
    pub holes_searched: usize,
    /// Best discrete objective − continuous optimum (≥ 0 up to linearisation).
    pub gap: f64,
    /// Smallest lower bound among the nodes left unexplored at the node limit (the
    /// best objective itself when the search completed).
    pub open_bound: f64,
    /// Best discrete objective − `open_bound`: how far the best candidate can be from
    /// the optimum over the searched holes (0 when the search completed).
    pub proven_gap: f64,
}

/// Residual labels, in order (CoM z only when targeted).
pub fn residual_names(t: &Targets) -> Vec<&'static str> {
    let mut v = vec!["CoM x", "CoM y"];
    if t.com_z_m.is_some() {
        v.push("CoM z");
    }
    v.extend(["Pxy", "Pxz", "Pyz", "Ixx − Iyy"]);
    v
}

/// Scaled residuals of mass properties `p`.
pub fn residuals(p: &MassProperties, t: &Targets) -> Vec<f64> {
    let e = elements(&p.tensor_kg_m2);
    let mut r = vec![p.com_g_m.x / t.com_xy_m, p.com_g_m.y / t.com_xy_m];
    if let Some(z) = t.com_z_m {
        r.push(p.com_g_m.z / z);
    }
    r.extend([
        e[3] / t.poi_kg_m2,
        e[4] / t.poi_kg_m2,
        e[5] / t.poi_kg_m2,
        (e[0] - e[1]) / t.ixx_minus_iyy_kg_m2,
    ]);
    r
}

/// Inertia-ratio margins Izz − ρ Ixx and Izz − ρ Iyy (kg·m²), ≥ 0 when met.
pub fn ratio_margins(p: &MassProperties, rho: f64) -> [f64; 2] {
    let e = elements(&p.tensor_kg_m2);
    [e[2] - rho * e[0], e[2] - rho * e[1]]
}

/// The continuous relaxation of each hole's options: [smallest, largest] mass change.
fn relaxed_bounds(opts: &[Vec<HoleOption>]) -> (Vec<f64>, Vec<f64>) {
    let fold = |f: fn(f64, f64) -> f64| -> Vec<f64> {
        opts.iter().map(|o| o.iter().map(|x| x.delta_kg).fold(0.0, f)).collect()
    };
    (fold(f64::min), fold(f64::max))
}

impl Problem<'_> {
    fn n(&self) -> usize {
        self.hw.holes.len()
    }

    /// Mass properties after applying the mass changes `d` (kg per hole).
    pub fn apply(&self, d: &[f64]) -> MassProperties {
        let masses: Vec<(f64, Vector3<f64>)> = d
            .iter()
            .enumerate()
            .filter(|(_, m)| **m != 0.0)
            .map(|(i, m)| (*m, self.hw.holes[i].position_g_m))
            .collect();
        self.base.with_masses(&masses)
    }

    /// The options of every hole.
    pub fn options(&self) -> Vec<Vec<HoleOption>> {
        (0..self.n())
            .map(|h| {
                let cur = self.installed[h];
                let m0 = cur.map_or(0.0, |p| self.hw.parts[p].mass_kg);
                let mut v = vec![HoleOption {
                    part: cur,
                    delta_kg: 0.0,
                    changed: false,
                }];
                if cur.is_some() {
                    v.push(HoleOption {
                        part: None,
                        delta_kg: -m0,
                        changed: true,
                    });
                }
                for p in 0..self.hw.parts.len() {
                    if Some(p) != cur && self.hw.fits(h, p) && self.hw.parts[p].stock > 0 {
                        v.push(HoleOption {
                            part: Some(p),
                            delta_kg: self.hw.parts[p].mass_kg - m0,
                            changed: true,
                        });
                    }
                }
                v
            })
            .collect()
    }

    fn installed_mass(&self) -> f64 {
        self.installed.iter().flatten().map(|p| self.hw.parts[*p].mass_kg).sum()
    }

    /// Linearisation at d: residuals r, Jacobian G (rows residuals, columns holes),
    /// ratio margins and their gradients.
    fn linearise(&self, d: &[f64]) -> (DVector<f64>, DMatrix<f64>, [f64; 2], [DVector<f64>; 2]) {
        let t = &self.hw.targets;
        let p0 = self.apply(d);
        let r0 = DVector::from_vec(residuals(&p0, t));
        let m0 = ratio_margins(&p0, t.min_inertia_ratio);
        let n = self.n();
        let mut g = DMatrix::zeros(r0.len(), n);
        let mut gm = [DVector::zeros(n), DVector::zeros(n)];
        // NOTE: central differences with a 0.1 g step: the update is a rational function
        // of the masses whose curvature over 0.1 g is ~1e-9 of the derivative.
        let h = 1e-4;
        for i in 0..n {
            let mut dp = d.to_vec();
            let mut dm = d.to_vec();
            dp[i] += h;
            dm[i] -= h;
            let (pp, pm) = (self.apply(&dp), self.apply(&dm));
            let (rp, rm) = (residuals(&pp, t), residuals(&pm, t));
            for k in 0..r0.len() {
                g[(k, i)] = (rp[k] - rm[k]) / (2.0 * h);
            }
            let (mp, mm) = (
                ratio_margins(&pp, t.min_inertia_ratio),
                ratio_margins(&pm, t.min_inertia_ratio),
            );
            for k in 0..2 {
                gm[k][i] = (mp[k] - mm[k]) / (2.0 * h);
            }
        }
        (r0, g, m0, gm)
    }

    /// Exact objective of mass changes d (without the change cost).
    pub fn objective(&self, d: &[f64]) -> f64 {
        let r = residuals(&self.apply(d), &self.hw.targets);
        0.5 * r.iter().map(|x| x * x).sum::<f64>() + self.hw.targets.mass_cost_per_kg * d.iter().sum::<f64>()
    }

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
            let qp = self.build_qp(&r0, &g, &m0, &gm, &dv, &lo, &hi, None);
            let sol = match solve(&qp) {
                Ok(s) => s,
                Err(QpError::Infeasible) => return Err(self.diagnose(&lo, &hi)),
                Err(e) => return Err(e.into()),
            };
            almost |= sol.almost;
            let step = (&sol.x - &dv).amax();
            // Linear prediction of the residuals at the new point vs the exact update.
            let pred = &r0 + &g * (&sol.x - &dv);
            d = sol
                .x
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

    /// Builds the QP in x (mass changes of the free holes) from a linearisation at d0:
    /// r ≈ r0 + G (x − d0). `fixed` = Some((free holes, fixed deltas, remaining count
    /// budget)) for a branch-and-bound node; None for the continuous problem.
    #[allow(clippy::too_many_arguments)]
    fn build_qp(
        &self,
        r0: &DVector<f64>,
        g: &DMatrix<f64>,
        m0: &[f64; 2],
        gm: &[DVector<f64>; 2],
        d0: &DVector<f64>,
        lo: &[f64],
        hi: &[f64],
        fixed: Option<(&[usize], &[f64], f64)>,
    ) -> Qp {
        let t = &self.hw.targets;
        let n = self.n();
        let (free, fixed_d, count_left): (Vec<usize>, Vec<f64>, f64) = match fixed {
            Some((f, fd, c)) => (f.to_vec(), fd.to_vec(), c),
            None => ((0..n).collect(), vec![0.0; n], t.max_weights as f64),
        };
        let nf = free.len();
        // Constant part of the residual: r0 + G (d_fixed − d0) with the free holes at 0.
        let mut dconst = DVector::from_row_slice(&fixed_d);
        for &i in &free {
            dconst[i] = 0.0;
        }
        let rc = r0 + g * (&dconst - d0);
        let gf = DMatrix::from_fn(g.nrows(), nf, |k, j| g[(k, free[j])]);
        // Objective ½‖rc + Gf x‖² + λ Σ x = ½ xᵀ(GfᵀGf)x + (Gfᵀ rc + λ1)ᵀ x + const.
        // NOTE: a ridge of 1e-12·trace keeps the Hessian positive definite (40 holes,
        // rank ≤ 7) so the solution is unique without changing it measurably.
        let mut hess = gf.transpose() * &gf;
        let ridge = 1e-12 * hess.trace().max(1.0);
        for j in 0..nf {
            hess[(j, j)] += ridge;
        }
        let mut grad = gf.transpose() * &rc + DVector::from_element(nf, t.mass_cost_per_kg);
        // At a branch-and-bound node the bound also carries a valid relaxation of the
        // per-hole handling cost μ·[x_i > 0] ≥ μ·x_i/m_max,i (empty holes; an installed
        // hole's change cost is bounded by 0). The continuous problem of docs/balancing.md keeps
        // the plain objective.
        if fixed.is_some() {
            for (j, &i) in free.iter().enumerate() {
                if self.installed[i].is_none() && hi[i] > 0.0 {
                    grad[j] += t.change_cost / hi[i];
                }
            }
        }
        let mut ineq = Vec::new();
        let unit = |j: usize, s: f64| {
            let mut v = DVector::zeros(nf);
            v[j] = s;
            v
        };
        // Block 1: per-hole bounds lo_i ≤ x_i ≤ hi_i (what fits / what is installed).
        for (j, &i) in free.iter().enumerate() {
            ineq.push((unit(j, -1.0), -lo[i]));
            ineq.push((unit(j, 1.0), hi[i]));
        }
        // Block 2: added-mass budget Σ(installed + fixed + x) ≤ budget.
        let used = self.installed_mass() + dconst.sum();
        ineq.push((DVector::from_element(nf, 1.0), t.max_added_mass_kg - used));
        // Block 3: valid relaxation of the weight count: a weight of mass x_i needs at
        // least x_i / m_max,i of a slot, so Σ x_i / m_max,i ≤ slots left (empty holes).
        let mut cnt = DVector::zeros(nf);
        for (j, &i) in free.iter().enumerate() {
            if self.installed[i].is_none() && hi[i] > 0.0 {
                cnt[j] = 1.0 / hi[i];
            }
        }
        ineq.push((cnt, count_left));
        // Block 4: inertia ratios, linearised: m0 + ∇m·(x − d0) ≥ 0.
        for k in 0..2 {
            let gfk = DVector::from_fn(nf, |j, _| gm[k][free[j]]);
            let c = m0[k] + gm[k].dot(&(&dconst - d0));
            ineq.push((-gfk, c));
        }
        Qp {
            hessian: hess,
            gradient: grad,
            ineq,
            eq: vec![],
        }
    }

    /// Says which constraint cannot be met, and by how much.
    fn diagnose(&self, lo: &[f64], hi: &[f64]) -> DesignError {
        let t = &self.hw.targets;
        let n = self.n();
        let d0 = vec![0.0; n];
        let (_, _, m0, gm) = self.linearise(&d0);
        let names = ["Izz/Ixx", "Izz/Iyy"];
        let mut msgs = Vec::new();
        for k in 0..2 {
            // Maximise the margin alone over the bounds and the budget (a tiny
            // quadratic term keeps the LP bounded and unique).
            let qp = Qp {
                hessian: DMatrix::identity(n, n) * 1e-12,
                gradient: -gm[k].clone(),
                ineq: (0..n)
                    .flat_map(|i| {
                        let mut a = DVector::zeros(n);
                        a[i] = -1.0;
                        let mut b = DVector::zeros(n);
                        b[i] = 1.0;
                        [(a, -lo[i]), (b, hi[i])]
                    })
                    .chain(std::iter::once((
                        DVector::from_element(n, 1.0),
                        t.max_added_mass_kg - self.installed_mass(),
                    )))
                    .collect(),
                eq: vec![],
            };
            if let Ok(s) = solve(&qp) {
                let d: Vec<f64> = s.x.iter().copied().collect();
                let p = self.apply(&d);
                let e = elements(&p.tensor_kg_m2);
                let best = if k == 0 { e[2] / e[0] } else { e[2] / e[1] };
                if m0[k] + gm[k].dot(&DVector::from_row_slice(&d)) < 0.0 {
                    msgs.push(format!(
                        "the inertia ratio {} cannot exceed {best:.4} with the available holes and {:.0} g (required ≥ {})",
                        names[k],
                        t.max_added_mass_kg * 1e3,
                        t.min_inertia_ratio
                    ));
                }
            }
        }
        if msgs.is_empty() {
            msgs.push(format!(
                "the inertia ratios {} ≥ {} cannot both be met with the available holes and {:.0} g",
                names.join(" and "),
                t.min_inertia_ratio,
                t.max_added_mass_kg * 1e3
            ));
        }
        DesignError::Infeasible(msgs.join("; "))
    }

    /// Evaluates a full choice exactly; `None` if it violates a hard constraint.
    pub fn evaluate(&self, opts: &[Vec<HoleOption>], choice: &[usize]) -> Option<Configuration> {
        let t = &self.hw.targets;
        let d: Vec<f64> = choice.iter().enumerate().map(|(h, &c)| opts[h][c].delta_kg).collect();
        let mut stock = vec![0usize; self.hw.parts.len()];
        let mut weights = Vec::new();
        let mut changed = Vec::new();
        let mut wmass = 0.0;
        for (h, &c) in choice.iter().enumerate() {
            let o = &opts[h][c];
            if let Some(p) = o.part {
                weights.push((h, p));
                wmass += self.hw.parts[p].mass_kg;
                if o.changed {
                    stock[p] += 1;
                }
            }
            if o.changed {
                changed.push(h);
            }
        }
        if stock.iter().zip(&self.hw.parts).any(|(u, p)| *u > p.stock)
            || weights.len() > t.max_weights
            || wmass > t.max_added_mass_kg * (1.0 + 1e-12)
        {
            return None;
        }
        let p = self.apply(&d);
        let m = ratio_margins(&p, t.min_inertia_ratio);
        if m[0] < 0.0 || m[1] < 0.0 {
            return None;
        }
        let r = residuals(&p, t);
        let objective = 0.5 * r.iter().map(|x| x * x).sum::<f64>()
            + t.mass_cost_per_kg * d.iter().sum::<f64>()
            + t.change_cost * changed.len() as f64;
        Some(Configuration {
            choice: choice.to_vec(),
            weights,
            changed_holes: changed,
            weights_mass_kg: wmass,
            delta_mass_kg: d.iter().sum(),
            objective,
            residuals: r,
            predicted: p,
        })
    }

    /// The holes searched by branch-and-bound: all when ≤ 16, otherwise the continuous
    /// support (d_i above 0.05 g in magnitude), the other plane of the same station,
    /// adjacent stations, and every installed hole.
    fn search_holes(&self, cont: &Continuous) -> Vec<usize> {
        let n = self.n();
        if n <= 16 {
            return (0..n).collect();
        }
        let support: Vec<usize> = (0..n).filter(|&i| cont.mass_by_hole_kg[i].abs() > 5e-5).collect();
        let angle = |i: usize| {
            let p = self.hw.holes[i].position_g_m;
            p.y.atan2(p.x)
        };
        let mut set: Vec<usize> = (0..n)
            .filter(|&j| {
                self.installed[j].is_some()
                    || support.iter().any(|&i| {
                        let da = (angle(i) - angle(j)).rem_euclid(std::f64::consts::TAU);
                        let da = da.min(std::f64::consts::TAU - da);
                        // Same or adjacent station: within 1.5 station spacings.
                        da < 1.5 * std::f64::consts::TAU / (n as f64 / 2.0).max(1.0)
                    })
            })
            .collect();
        set.sort_by(|&a, &b| {
            cont.mass_by_hole_kg[b]
                .abs()
                .total_cmp(&cont.mass_by_hole_kg[a].abs())
                .then(a.cmp(&b))
        });
        set
    }

    /// Best-improvement local search from `c`: single moves, then pair moves.
    fn polish(&self, opts: &[Vec<HoleOption>], mut cur: Configuration) -> Configuration {
        let n = self.n();
        let better = |e: &Configuration, best: &Option<Configuration>, cur: &Configuration| {
            e.objective < best.as_ref().map_or(cur.objective, |b| b.objective) - 1e-12
        };
        // NOTE: at most 50 improving steps: each lowers the objective, and on the
        // example polishing converges in a handful.
        for _ in 0..50 {
            let mut best: Option<Configuration> = None;
            for h in 0..n {
                for o in 0..opts[h].len() {
                    if o == cur.choice[h] {
                        continue;
                    }
                    let mut ch = cur.choice.clone();
                    ch[h] = o;
                    if let Some(e) = self.evaluate(opts, &ch)
                        && better(&e, &best, &cur)
                    {
                        best = Some(e);
                    }
                }
            }
            if best.is_none() {
                let occupied: Vec<usize> = (0..n).filter(|&h| opts[h][cur.choice[h]].delta_kg != 0.0).collect();
                for &a in &occupied {
                    for oa in 0..opts[a].len() {
                        if oa == cur.choice[a] {
                            continue;
                        }
                        for b in (0..n).filter(|&b| b != a) {
                            for ob in 0..opts[b].len() {
                                if ob == cur.choice[b] {
                                    continue;
                                }
                                let mut ch = cur.choice.clone();
                                ch[a] = oa;
                                ch[b] = ob;
                                if let Some(e) = self.evaluate(opts, &ch)
                                    && better(&e, &best, &cur)
                                {
                                    best = Some(e);
                                }
                            }
                        }
                    }
                }
            }
            match best {
                Some(b) => cur = b,
                None => break,
            }
        }
        cur
    }

    /// The K best distinct discrete configurations.
    pub fn discrete(
        &self,
        cont: &Continuous,
        k: usize,
        max_nodes: usize,
    ) -> Result<(Vec<Configuration>, SearchStats), DesignError> {
        let opts = self.options();
        let n = self.n();
        let (lo, hi) = relaxed_bounds(&opts);
        let order = self.search_holes(cont);
        let (r0, g, m0, gm) = self.linearise(&cont.mass_by_hole_kg);
        let d0 = DVector::from_row_slice(&cont.mass_by_hole_kg);
        let mut pool: Vec<Configuration> = Vec::new();
        let mut stats = SearchStats {
            nodes: 0,
            qp_solves: 0,
            complete: true,
            holes_searched: order.len(),
            gap: 0.0,
            open_bound: f64::INFINITY,
            proven_gap: 0.0,
        };
        let worst = |pool: &Vec<Configuration>| {
            if pool.len() < k {
                f64::INFINITY
            } else {
                pool.last().map_or(f64::INFINITY, |c| c.objective)
            }
        };
        let insert = |pool: &mut Vec<Configuration>, c: Configuration| {
            if pool.iter().any(|p| p.choice == c.choice) {
                return;
            }
            let pos = pool.partition_point(|p| p.objective <= c.objective);
            pool.insert(pos, c);
            pool.truncate(k);
        };
        // Depth-first branch-and-bound. Stack entries: (depth, choice, bound, qp x).
        struct Node {
            depth: usize,
            choice: Vec<usize>,
            bound: f64,
            x: Option<Vec<f64>>,
        }
        let mut stack = vec![Node {
            depth: 0,
            choice: vec![0; n],
            bound: f64::NEG_INFINITY,
            x: None,
        }];
        while let Some(node) = stack.pop() {
            if node.bound >= worst(&pool) - 1e-12 {
                continue;
            }
            stats.nodes += 1;
            // Incumbent: this node's fixed holes, nothing more.
            if let Some(c) = self.evaluate(&opts, &node.choice) {
                insert(&mut pool, c);
            }
            if node.depth == order.len() {
                continue;
            }
            if stats.qp_solves >= max_nodes {
                // Unexplored: its bound (the parent's, a valid lower bound for it too)
                // limits how much better than the incumbent the optimum can be.
                stats.complete = false;
                stats.open_bound = stats.open_bound.min(node.bound);
                continue;
            }
            let free: Vec<usize> = order[node.depth..].to_vec();
            let fixed_d: Vec<f64> = (0..n).map(|h| opts[h][node.choice[h]].delta_kg).collect();
            let count_fixed = (0..n)
                .filter(|h| !free.contains(h))
                .filter(|&h| opts[h][node.choice[h]].part.is_some())
                .count();
            let count_left = self.hw.targets.max_weights as f64 - count_fixed as f64;
            // Node bound: QP over the free holes (unless the parent's solution is reused).
            let (bound, x) = match &node.x {
                Some(x) => (node.bound, x.clone()),
                None => {
                    if count_left < 0.0 {
                        continue;
                    }
                    let qp = self.build_qp(&r0, &g, &m0, &gm, &d0, &lo, &hi, Some((&free, &fixed_d, count_left)));
                    stats.qp_solves += 1;
                    match solve(&qp) {
                        Ok(s) => {
                            let rc_const = {
                                // ½‖rc‖² + λ Σ fixed deltas + change cost of fixed holes.
                                let mut dconst = DVector::from_row_slice(&fixed_d);
                                for &i in &free {
                                    dconst[i] = 0.0;
                                }
                                let rc = &r0 + &g * (&dconst - &d0);
                                let changes = (0..n)
                                    .filter(|h| !free.contains(h) && opts[*h][node.choice[*h]].changed)
                                    .count();
                                0.5 * rc.norm_squared()
                                    + self.hw.targets.mass_cost_per_kg * dconst.sum()
                                    + self.hw.targets.change_cost * changes as f64
                            };
                            (s.objective + rc_const, s.x.iter().copied().collect::<Vec<f64>>())
                        }
                        Err(QpError::Infeasible) => continue,
                        Err(e) => return Err(e.into()),
                    }
                }
            };
            if bound >= worst(&pool) - 1e-12 {
                continue;
            }
            let h = order[node.depth];
            let xh = x[0];
            // Children: options nearest the relaxed value first (pushed last).
            let mut kids: Vec<usize> = (0..opts[h].len()).collect();
            kids.sort_by(|&a, &b| {
                (opts[h][b].delta_kg - xh)
                    .abs()
                    .total_cmp(&(opts[h][a].delta_kg - xh).abs())
            });
            for c in kids {
                let mut choice = node.choice.clone();
                choice[h] = c;
                // The parent's relaxed solution stays feasible for the child when the
                // child keeps the hole as it is and the relaxation had it there too:
                // same bound, no QP needed. (Only for a zero change: a fixed part uses a
                // whole count slot, which the relaxation charged only x/m_max for.)
                // NOTE: 1 µg: the interior-point solution of an empty hole is ~1e-10 kg, not 0;
                // the bound differs by far less than the linearisation error.
                let reuse = opts[h][c].delta_kg == 0.0 && xh.abs() < 1e-9;
                stack.push(Node {
                    depth: node.depth + 1,
                    choice,
                    bound,
                    x: if reuse { Some(x[1..].to_vec()) } else { None },
                });
            }
        }
        // Polish to local optimality over *every* hole: single-hole moves (add, remove,
        // swap a part), then pair moves that change one occupied hole together with any
        // other hole (moving a weight, or trading one for two), which single moves cannot
        // reach when both intermediate states are worse.
        let mut polished: Vec<Configuration> = Vec::new();
        for c in pool.clone() {
            polished.push(self.polish(&opts, c));
        }
        for c in polished {
            insert(&mut pool, c);
        }
        if pool.is_empty() {
            return Err(DesignError::NoCandidate(format!(
                "no weight configuration meets every constraint (inertia ratio ≥ {}, ≤ {:.0} g, ≤ {} weights, stock) — \
                 the continuous optimum needs {:.1} g",
                self.hw.targets.min_inertia_ratio,
                self.hw.targets.max_added_mass_kg * 1e3,
                self.hw.targets.max_weights,
                cont.added_mass_kg * 1e3
            )));
        }
        stats.gap = pool[0].objective - cont.objective;
        stats.open_bound = stats.open_bound.min(pool[0].objective);
        stats.proven_gap = (pool[0].objective - stats.open_bound).max(0.0);
        Ok((pool, stats))
    }
}

/// Whether a configuration meets every tolerance (|scaled residual| ≤ 1); ratios,
/// stock and budgets are already enforced by [`Problem::evaluate`].
pub fn meets_targets(c: &Configuration) -> bool {
    c.residuals.iter().all(|r| r.abs() <= 1.0)
}

impl Problem<'_> {
    /// Trim after re-measurement: the smallest change (fewest holes touched) that
    /// meets every tolerance, K best by objective at that number of changes.
    ///
    /// Changes are searched by increasing count: none; every single move; every pair
    /// of moves (exhaustive: ~40 000 exact evaluations for 40 holes); then a beam of
    /// the 64 best configurations extended one move at a time. Returns `None` when no
    /// configuration within `max_weights` changes meets the tolerances.
    pub fn trim(&self, k: usize) -> Option<Vec<Configuration>> {
        let opts = self.options();
        let n = self.n();
        let current = vec![0usize; n];
        let moves: Vec<(usize, usize)> = (0..n).flat_map(|h| (1..opts[h].len()).map(move |o| (h, o))).collect();
        let finish = |mut v: Vec<Configuration>| {
            v.sort_by(|a, b| a.objective.total_cmp(&b.objective));
            v.dedup_by(|a, b| a.choice == b.choice);
            v.truncate(k);
            v
        };
        if let Some(c) = self.evaluate(&opts, &current)
            && meets_targets(&c)
        {
            return Some(vec![c]);
        }
        // One and two changes, exhaustively.
        let mut level: Vec<Configuration> = Vec::new();
        for &(h, o) in &moves {
            let mut ch = current.clone();
            ch[h] = o;
            if let Some(c) = self.evaluate(&opts, &ch) {
                level.push(c);
            }
        }
        let ok: Vec<Configuration> = level.iter().filter(|c| meets_targets(c)).cloned().collect();
        if !ok.is_empty() {
            return Some(finish(ok));
        }
        let mut pairs: Vec<Configuration> = Vec::new();
        for (i, &(h1, o1)) in moves.iter().enumerate() {
            for &(h2, o2) in &moves[i + 1..] {
                if h1 == h2 {
                    continue;
                }
                let mut ch = current.clone();
                ch[h1] = o1;
                ch[h2] = o2;
                if let Some(c) = self.evaluate(&opts, &ch) {
                    pairs.push(c);
                }
            }
        }
        let ok: Vec<Configuration> = pairs.iter().filter(|c| meets_targets(c)).cloned().collect();
        if !ok.is_empty() {
            return Some(finish(ok));
        }
        // Beam: extend the best configurations one move at a time.
        // NOTE: a beam of 64 keeps each level at ~64 × 240 evaluations (milliseconds).
        let mut beam = finish(pairs);
        beam.truncate(64);
        for _ in 3..=self.hw.targets.max_weights.max(3) {
            let mut next: Vec<Configuration> = Vec::new();
            for b in &beam {
                for &(h, o) in &moves {
                    if b.choice[h] != 0 {
                        continue;
                    }
                    let mut ch = b.choice.clone();
                    ch[h] = o;
                    if let Some(c) = self.evaluate(&opts, &ch) {
                        next.push(c);
                    }
                }
            }
            let ok: Vec<Configuration> = next.iter().filter(|c| meets_targets(c)).cloned().collect();
            if !ok.is_empty() {
                return Some(finish(ok));
            }
            next.sort_by(|a, b| a.objective.total_cmp(&b.objective));
            next.dedup_by(|a, b| a.choice == b.choice);
            next.truncate(64);
            if next.is_empty() {
                break;
            }
            beam = next;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::balance::hardware::{Check, Hole, Part};
    use crate::inertia::tensor_from_elements;
    use crate::montecarlo::scenario::{Dispersion, Ejection, Requirements, Simulation};
    use std::path::PathBuf;

    fn small_hw(n_holes: usize, parts: &[(f64, usize)]) -> Hardware {
        let holes = (0..n_holes)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / n_holes as f64 + 0.3;
                Hole {
                    id: format!("H{k}"),
                    station: k.to_string(),
                    plane: if k % 2 == 0 { "upper".into() } else { "lower".into() },
                    position_g_m: Vector3::new(
                        0.085 * a.cos(),
                        0.085 * a.sin(),
                        if k % 2 == 0 { 0.035 } else { -0.035 },
                    ),
                    position_u_m: 1e-4,
                    max_mass_kg: 0.01,
                    max_length_mm: None,
                    occupied_by: None,
                }
            })
            .collect();
        Hardware {
            path: PathBuf::new(),
            holes_path: PathBuf::new(),
            weights_path: PathBuf::new(),
            name: "t".into(),
            holes,
            parts: parts
                .iter()
                .enumerate()
                .map(|(i, (m, s))| Part {
                    id: format!("P{i}"),
                    material: "brass".into(),
                    mass_kg: *m,
                    mass_u_kg: 2e-5,
                    length_mm: 6.0,
                    stock: *s,
                })
                .collect(),
            targets: Targets {
                min_inertia_ratio: 1.2,
                ..Targets::default()
            },
            requirements: Requirements::default(),
            check: Check::default(),
            dispersion: Dispersion::default(),
            ejection: Ejection::default(),
            simulation: Simulation::default(),
        }
    }

    fn base() -> MassProperties {
        MassProperties {
            mass_kg: 3.4,
            com_g_m: Vector3::new(2.7e-4, -3.7e-4, 1.2e-3),
            tensor_kg_m2: tensor_from_elements(&[0.0106, 0.0105, 0.0133, 1.7e-5, -2.8e-5, 5.4e-5]),
        }
    }

    /// Exhaustive enumeration of every choice, for comparison.
    fn brute_force(p: &Problem, k: usize) -> Vec<f64> {
        let opts = p.options();
        let n = opts.len();
        let mut best: Vec<f64> = Vec::new();
        let mut choice = vec![0usize; n];
        loop {
            if let Some(c) = p.evaluate(&opts, &choice) {
                best.push(c.objective);
            }
            let mut i = 0;
            while i < n {
                choice[i] += 1;
                if choice[i] < opts[i].len() {
                    break;
                }
                choice[i] = 0;
                i += 1;
            }
            if i == n {
                break;
            }
        }
        best.sort_by(f64::total_cmp);
        best.truncate(k);
        best
    }

    #[test]
    fn branch_and_bound_matches_brute_force_on_a_small_hole_set() {
        let hw = small_hw(6, &[(0.00145, 2), (0.00385, 2), (0.00815, 1)]);
        let p = Problem {
            base: base(),
            hw: &hw,
            installed: vec![None; 6],
        };
        let cont = p.continuous().unwrap();
        let (cands, stats) = p.discrete(&cont, 5, 100_000).unwrap();
        assert!(stats.complete);
        let bf = brute_force(&p, 5);
        let got: Vec<f64> = cands.iter().map(|c| c.objective).collect();
        for (a, b) in got.iter().zip(&bf) {
            assert!((a - b).abs() < 1e-9, "B&B {got:?} vs brute force {bf:?}");
        }
        // The continuous optimum is a lower bound (up to linearisation).
        assert!(cont.objective <= got[0] + 1e-6);
        assert!(cont.linearisation_error < 1e-3);
    }

    #[test]
    fn stock_and_count_limits_are_respected() {
        let mut hw = small_hw(6, &[(0.00385, 1)]);
        hw.targets.max_weights = 2;
        let p = Problem {
            base: base(),
            hw: &hw,
            installed: vec![None; 6],
        };
        let cont = p.continuous().unwrap();
        let (cands, _) = p.discrete(&cont, 5, 100_000).unwrap();
        for c in &cands {
            assert!(c.weights.len() <= 1, "one part in stock: {:?}", c.weights);
        }
    }

    /// Trim: the payload re-measured with a good configuration installed, except one
    /// weight in the wrong hole. The smallest change fixes it in a few moves.
    #[test]
    fn trim_moves_the_misplaced_weight() {
        let hw = Hardware::load(std::path::Path::new("data/example/payload.toml")).unwrap();
        let bare = base();
        let plain = Problem {
            base: bare,
            hw: &hw,
            installed: vec![None; hw.holes.len()],
        };
        let cont = plain.continuous().unwrap();
        let (cands, _) = plain.discrete(&cont, 1, 2000).unwrap();
        let good = &cands[0];
        // Install it with the first weight one station further round.
        let mut installed = vec![None; hw.holes.len()];
        for (k, &(h, p)) in good.weights.iter().enumerate() {
            let hole = if k == 0 { (h + 1) % 20 + (h / 20) * 20 } else { h };
            installed[hole] = Some(p);
        }
        let masses: Vec<(f64, Vector3<f64>)> = installed
            .iter()
            .enumerate()
            .filter_map(|(h, p)| p.map(|p| (hw.parts[p].mass_kg, hw.holes[h].position_g_m)))
            .collect();
        let remeasured = bare.with_masses(&masses);
        let trim = Problem {
            base: remeasured,
            hw: &hw,
            installed,
        };
        let t = trim.trim(3).expect("a trim exists");
        assert!(t[0].changed_holes.len() <= 3, "changes: {:?}", t[0].changed_holes);
        assert!(meets_targets(&t[0]), "{:?}", t[0].residuals);
    }

    #[test]
    fn infeasible_ratio_is_diagnosed() {
        let mut hw = small_hw(6, &[(0.00145, 10)]);
        hw.targets.min_inertia_ratio = 1.4;
        hw.targets.max_added_mass_kg = 0.005;
        let p = Problem {
            base: base(),
            hw: &hw,
            installed: vec![None; 6],
        };
        let e = p.continuous().unwrap_err().to_string();
        assert!(
            e.contains("inertia ratio") && e.contains("cannot exceed") && e.contains("5 g"),
            "{e}"
        );
    }
}
