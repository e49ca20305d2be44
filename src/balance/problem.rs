//! The balance design problem (docs/balancing.md): hole options, the exact
//! mass-property update of a choice, scaled residuals, inertia-ratio margins, the
//! exact evaluation of a discrete configuration and the diagnosis of infeasibility.
//!
//! # Formulation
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
//! The continuous optimum is in [`super::sqp`], the exact discrete search in
//! [`super::search`], the trim after re-measurement in [`super::trim`].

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
    /// The layout has more hole options than the exact search can index.
    #[error("{0}")]
    TooLarge(String),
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

/// Scaled residuals of mass properties `p`, as the solver's vector.
pub fn residuals(p: &MassProperties, t: &Targets) -> Vec<f64> {
    super::residuals::Residuals::of(p, t).values()
}

/// Inertia-ratio margins Izz − ρ Ixx and Izz − ρ Iyy (kg·m²), ≥ 0 when met.
pub fn ratio_margins(p: &MassProperties, rho: f64) -> [f64; 2] {
    let e = elements(&p.tensor_kg_m2);
    [e[2] - rho * e[0], e[2] - rho * e[1]]
}

/// The continuous relaxation of each hole's options: [smallest, largest] mass change.
pub(super) fn relaxed_bounds(opts: &[Vec<HoleOption>]) -> (Vec<f64>, Vec<f64>) {
    let fold = |f: fn(f64, f64) -> f64| -> Vec<f64> {
        opts.iter().map(|o| o.iter().map(|x| x.delta_kg).fold(0.0, f)).collect()
    };
    (fold(f64::min), fold(f64::max))
}

impl Problem<'_> {
    pub(super) fn n(&self) -> usize {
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

    pub(super) fn installed_mass(&self) -> f64 {
        self.installed.iter().flatten().map(|p| self.hw.parts[*p].mass_kg).sum()
    }

    /// Linearisation at d: residuals r, Jacobian G (rows residuals, columns holes),
    /// ratio margins and their gradients.
    pub(super) fn linearise(&self, d: &[f64]) -> (DVector<f64>, DMatrix<f64>, [f64; 2], [DVector<f64>; 2]) {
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
    /// Says which constraint cannot be met, and by how much.
    pub(super) fn diagnose(&self, lo: &[f64], hi: &[f64]) -> DesignError {
        let t = &self.hw.targets;
        let causes = self.causes(&self.options());
        if !causes.is_empty() {
            let e = elements(&self.base.tensor_kg_m2);
            return DesignError::Infeasible(format!(
                "the inertia ratios cannot reach {} (as measured Izz/Ixx = {:.4}, Izz/Iyy = {:.4}): {}",
                t.min_inertia_ratio,
                e[2] / e[0],
                e[2] / e[1],
                causes.join("; ")
            ));
        }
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
                        "the inertia ratio {} cannot exceed {best:.4} with the available holes and {} g (required ≥ {})",
                        names[k],
                        grams(t.max_added_mass_kg),
                        crate::format::value_text(t.min_inertia_ratio)
                    ));
                }
            }
        }
        if msgs.is_empty() {
            msgs.push(format!(
                "the inertia ratios {} ≥ {} cannot both be met with the available holes and {} g",
                names.join(" and "),
                t.min_inertia_ratio,
                grams(t.max_added_mass_kg)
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
}

/// Whether a configuration meets every tolerance (|scaled residual| ≤ 1); ratios,
/// stock and budgets are already enforced by [`Problem::evaluate`].
pub fn meets_targets(c: &Configuration) -> bool {
    c.residuals.iter().all(|r| r.abs() <= 1.0)
}

impl Problem<'_> {
    /// Structural reasons why weights cannot help, in words (empty when none applies):
    /// a zero count limit, no stock, parts heavier than every hole allows, nothing that
    /// fits, every hole on the spin axis, a budget below the lightest part.
    pub(super) fn causes(&self, opts: &[Vec<HoleOption>]) -> Vec<String> {
        let (hw, t) = (self.hw, &self.hw.targets);
        let mut v = Vec::new();
        if t.max_weights == 0 {
            v.push("max_weights = 0 in [targets] allows no weight".to_string());
        }
        let in_stock: Vec<&super::hardware::Part> = hw.parts.iter().filter(|p| p.stock > 0).collect();
        let hole_max_kg = hw.holes.iter().map(|h| h.max_mass_kg).fold(0.0, f64::max);
        let lightest_kg = in_stock.iter().map(|p| p.mass_kg).fold(f64::INFINITY, f64::min);
        if in_stock.is_empty() {
            v.push(format!(
                "no part is in stock (every stock in {} is 0)",
                hw.weights_path.display()
            ));
        } else if lightest_kg > hole_max_kg {
            v.push(format!(
                "every part in stock is heavier than every hole allows (lightest part {:.2} g, largest hole limit {:.2} g)",
                lightest_kg * 1e3,
                hole_max_kg * 1e3
            ));
        } else if self.installed.iter().all(|p| p.is_none()) && opts.iter().all(|o| o.len() <= 1) {
            v.push("no part in stock fits any hole (hole mass or length limits)".to_string());
        }
        // NOTE: 1 µm from the axis: a weight there changes Izz, the CoM offset and the
        // POIs by less than 1e-9 of a weight at the ring radius.
        if !hw.holes.is_empty() && hw.holes.iter().all(|h| h.position_g_m.xy().norm() < 1e-6) {
            v.push(
                "every hole lies on the spin axis: a weight there cannot raise Izz, move the CoM or change the POIs"
                    .into(),
            );
        }
        let installed_kg = self.installed_mass();
        if installed_kg > t.max_added_mass_kg * (1.0 + 1e-12) {
            // A trim over the budget must remove weights first.
            v.push(format!(
                "the installed weights ({:.2} g) exceed the added-mass budget ({:.2} g): a trim must remove at least {:.2} g",
                installed_kg * 1e3,
                t.max_added_mass_kg * 1e3,
                (installed_kg - t.max_added_mass_kg) * 1e3
            ));
        } else if !in_stock.is_empty() && installed_kg == 0.0 && t.max_added_mass_kg < lightest_kg {
            v.push(format!(
                "the added-mass budget ({:.2} g) is below the lightest part in stock ({:.2} g)",
                t.max_added_mass_kg * 1e3,
                lightest_kg * 1e3
            ));
        } else if !in_stock.is_empty() && t.max_added_mass_kg - installed_kg < lightest_kg {
            v.push(format!(
                "the added-mass budget ({:.2} g) leaves {:.2} g beside the installed weights ({:.2} g), less than the lightest part in stock ({:.2} g): only removals and lighter swaps fit",
                t.max_added_mass_kg * 1e3,
                (t.max_added_mass_kg - installed_kg) * 1e3,
                installed_kg * 1e3,
                lightest_kg * 1e3
            ));
        }
        v
    }

    /// Why no discrete configuration meets every constraint, naming the cause.
    pub(super) fn no_candidate_message(&self, opts: &[Vec<HoleOption>], cont: &Continuous) -> String {
        let t = &self.hw.targets;
        let causes = self.causes(opts);
        if !causes.is_empty() {
            return format!("no weight configuration meets every constraint: {}", causes.join("; "));
        }
        format!(
            "no weight configuration meets every constraint (inertia ratio ≥ {}, ≤ {:.0} g, ≤ {} weights, stock) — \
             the continuous optimum needs {:.1} g",
            t.min_inertia_ratio,
            t.max_added_mass_kg * 1e3,
            t.max_weights,
            cont.added_mass_kg * 1e3
        )
    }
}

/// A mass in grams for a message: whole grams when whole, else to 0.01 g (a 1.45 g
/// budget must not read "1 g").
fn grams(kg: f64) -> String {
    let g = kg * 1e3;
    if (g - g.round()).abs() < 5e-4 {
        format!("{:.0}", g)
    } else {
        format!("{g:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{base, small_hw};
    use super::*;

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

    /// Each structural cause is named, not "the inertia ratio cannot be met" alone: the
    /// payload needs weights (Izz/Ixx ≥ 1.26 > 1.2547 as measured) and cannot get them.
    #[test]
    fn infeasibility_names_the_real_cause() {
        type Edit = fn(&mut Hardware);
        let cases: [(&str, Edit, &str); 4] = [
            ("zero count", |hw| hw.targets.max_weights = 0, "max_weights = 0"),
            (
                "no stock",
                |hw| hw.parts.iter_mut().for_each(|p| p.stock = 0),
                "no part is in stock",
            ),
            (
                "on the axis",
                |hw| {
                    hw.holes
                        .iter_mut()
                        .for_each(|h| h.position_g_m = Vector3::new(0.0, 0.0, h.position_g_m.z))
                },
                "on the spin axis",
            ),
            (
                "too heavy",
                |hw| hw.holes.iter_mut().for_each(|h| h.max_mass_kg = 0.001),
                "heavier than every hole allows",
            ),
        ];
        for (name, edit, want) in cases {
            let mut hw = small_hw(6, &[(0.00145, 10), (0.00385, 10)]);
            hw.targets.min_inertia_ratio = 1.26;
            edit(&mut hw);
            let p = Problem {
                base: base(),
                hw: &hw,
                installed: vec![None; 6],
            };
            let e = p.continuous().expect_err(name).to_string();
            assert!(e.contains(want) && e.contains("1.26"), "{name}: {e}");
        }
    }

    /// A POI tolerance of 1e-6 kg·m² on the example (issue 11: the kilogram-scaled QP
    /// stopped at MaxIterations) solves, as do its neighbours 8e-7 and 1.2e-6.
    #[test]
    fn tight_poi_tolerance_is_well_conditioned() {
        let (mut hw, b) = super::super::fixtures::example();
        for tol in [8e-7, 1.0e-6, 1.2e-6] {
            hw.targets.poi_kg_m2 = tol;
            let p = Problem {
                base: b,
                hw: &hw,
                installed: vec![None; hw.holes.len()],
            };
            let c = p.continuous().unwrap_or_else(|e| panic!("poi {tol}: {e}"));
            assert!(!c.almost_solved && c.linearisation_error < 1e-3, "poi {tol}: {c:?}");
        }
    }
}
