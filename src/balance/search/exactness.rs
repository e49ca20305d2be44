//! The a-priori bound of the linearisation error over every configuration the search
//! can prune, which turns the proof of the K best of the *linearised* objective into one
//! of the *exact* objective (docs/balancing.md, "Proven for the exact objective").
//!
//! # The exact error
//!
//! Let d* be the linearisation point (kg per hole), M* its mass (kg), c* its CoM (m),
//! u = d − d* the change of a configuration d, and for every hole i with position pᵢ
//! vᵢ = pᵢ − c* (m). With
//!
//! ```text
//! w = Σ uᵢ vᵢ   (kg·m),     ΔM = Σ uᵢ   (kg),     M′ = M* + ΔM   (kg)
//! ```
//!
//! the exact update (`MassProperties::with_masses`, src/balance/update.rs:
//! c′ = (M c + Σ mᵢ pᵢ)/M′, J′ = J_O′ − M′ S(c′) about the new CoM, S(x) = |x|² E − x xᵀ)
//! gives, exactly and for every d,
//!
//! ```text
//! c′ = c* + w / M′                              (the Jacobian gives c* + w / M*)
//! J′ = J′(d*) + Σ uᵢ S(vᵢ) − S(w) / M′           (the Jacobian gives the first two terms)
//! ```
//!
//! so the second-order part of the scaled residual (tolerances t_c m, t_p and t_i kg·m²)
//! is, in rows CoM x, y (z), Pxy, Pxz, Pyz, Ixx − Iyy,
//!
//! ```text
//! CoM:  −w ΔM / (M* M′ t_c)     Pxy: −w_x w_y / (M′ t_p)     Pxz: −w_x w_z / (M′ t_p)
//! Pyz:  −w_y w_z / (M′ t_p)     Ixx − Iyy: (w_x² − w_y²) / (M′ t_i)
//! ```
//!
//! The search's own Jacobian G is a central difference ([`Problem::linearise`]); its
//! difference from the analytic one J (CoM column vᵢ/(M* t), tensor column S(vᵢ)) is a
//! known matrix, so ‖(G − J)u‖ ≤ Φ = Σ|uᵢ| · maxᵢ ‖(G − J)ᵢ‖ (scaled, dimensionless).
//!
//! # As a map of the linearised residual
//!
//! With r̃ = r* + J u (‖r̃ − r_lin‖ ≤ Φ) the CoM rows give w_xy = M* t_c (r̃ − r*)_xy
//! exactly, so with s = M*/M′ and g = M* t_c w_z / (M′ t_p) (dimensionless)
//!
//! ```text
//! r′ = L r̃ + (I − L) r* + Q,    L = diag(B, B, s (CoM z), 1, 1)  on (x, Pxz), (y, Pyz), …
//! B = [[s, 0], [−g, 1]],        ‖Q‖ ≤ |w_xy|² max(1/(2 t_p), 1/t_i) / M′
//! ```
//!
//! (Q is Pxy and Ixx − Iyy: (w_x w_y)² + ((w_x² − w_y²)/2)² = |w_xy|⁴/4.) Hence
//!
//! ```text
//! ‖r′‖ ≥ σ (ρ − Φ) − ‖(I − L) r*‖ − ‖Q‖,     ρ = ‖r_lin‖,  σ = σ_min(B) = s / σ_max(B)
//! ‖r′ − r_lin‖ ≤ E = √((1 − s)² + g²) (ρ + Φ) + ‖(I − L) r*‖ + ‖Q‖ + Φ
//! ```
//!
//! σ_min(B) rises with s and falls with |g|, so the smallest s and the largest |g| over
//! the configurations considered bound it.
//!
//! # Over the configurations the search prunes
//!
//! A configuration's linearised objective is f_lin = a + ½ρ² with a = λΣd + μk its mass
//! and change cost, the same in the exact objective f = a + ½‖r′‖². Every valid
//! configuration keeps Σ final masses ≤ W = min(budget, max_weights × heaviest part), and
//! each changed hole moves at most δ_max kg, so Σ|dᵢ| ≤ A(a) = min(W + installed,
//! δ_max ⌊(a − a_m)/μ⌋, and for a plain design max_k min(k δ_max, (a − μk)/λ)), a_m the
//! least mass cost (λ × what removing every installed weight saves). From A follow the
//! ranges of M′, s, w_z (over the hull A·conv{0, vᵢ}, or ±vᵢ for a trim, less
//! w* = Σ d*ᵢ vᵢ) and the cap on |w_xy|; the CoM rows add
//! |w_xy| ≤ M* t_c (ρ + Φ + ‖r*_xy‖).
//!
//! A complete search has every valid configuration with f_lin below its threshold T in
//! its pool, each re-evaluated exactly. Any other has f_lin ≥ T: in a slice a ∈ [a_j,
//! a_{j+1}] of a ∈ [a_min, T] it has ρ ≥ √(2(T − a_{j+1})) and A ≤ A(a_{j+1}), so
//! f ≥ a_j + ½ max(0, inf ψ)² with ψ(ρ) the bound on ‖r′‖ above; a ≥ T gives f ≥ T.
//! The smallest of these is [`Curvature::lower_bound`]; when it is at least the K-th
//! best exact objective, the K candidates are the K best of the exact objective.

use super::super::problem::{HoleOption, Problem};
use super::space::Space;
use nalgebra::Vector3;

/// Slices of the mass-and-change cost a in [`Curvature::lower_bound`].
// NOTE: 4096 slices: each costs the bound at most (T − a_min)/4096 of objective
// (a 4096th of the threshold on a plain design), far below the margin a band leaves,
// for 4096 passes over the holes, once per search.
const SLICES: usize = 4096;

/// The constants of the bound, from the linearisation point, the hardware and the
/// tolerances (module docs).
#[derive(Debug, Clone)]
pub(super) struct Curvature {
    /// M*: mass at the linearisation point (kg).
    m_star: f64,
    /// Mass as measured, nothing changed (kg).
    m_base: f64,
    /// Σ |d*ᵢ| (kg).
    abs_d_star: f64,
    /// w* = Σ d*ᵢ vᵢ (kg·m).
    w_star: Vector3<f64>,
    /// Every change adds mass (plain design).
    plain: bool,
    /// vᵢ (m) of the holes that can change.
    v: Vec<Vector3<f64>>,
    /// Largest |Σdᵢ|-side limits: Σd ≤ `sum_hi`, Σd ≥ `sum_lo` (kg).
    sum_hi: f64,
    sum_lo: f64,
    /// Σ|dᵢ| ≤ `abs_hi` (kg) whatever the cost.
    abs_hi: f64,
    /// Largest |mass change| of one option (kg).
    delta_max: f64,
    /// λ (1/kg), μ.
    lambda: f64,
    mu: f64,
    /// Least mass cost λΣd (≤ 0) and least mass-and-change cost a of any configuration.
    a_mass_min: f64,
    a_min: f64,
    /// Tolerances t_c (m), t_z (m, when CoM z is a target), t_p, t_i (kg·m²).
    t_c: f64,
    t_z: Option<f64>,
    t_p: f64,
    t_i: f64,
    /// ‖r*_c‖ over the CoM rows and ‖r*_xy‖ (scaled).
    r_star_c: f64,
    r_star_xy: f64,
    /// maxᵢ ‖(G − J)ᵢ‖ (scaled per kg).
    fd_per_kg: f64,
}

/// The terms of the bound for configurations with Σ|dᵢ| ≤ A.
#[derive(Debug, Clone, Copy)]
struct Terms {
    /// σ_min of L.
    sigma: f64,
    /// ‖L − I‖.
    #[cfg(test)]
    stretch: f64,
    /// ‖(I − L) r*‖.
    offset: f64,
    /// Φ.
    fd: f64,
    /// ‖Q‖ ≤ `q` |w_xy|² (per (kg·m)²).
    q: f64,
    /// |w_xy| ≤ `hull_xy` (kg·m) whatever ρ.
    hull_xy: f64,
    /// |w_xy| ≤ `beta` (ρ + Φ + ‖r*_xy‖) (kg·m).
    beta: f64,
}

impl Terms {
    /// The cap on |w_xy| at linearised residual norm ρ (kg·m).
    fn w_xy(&self, curv: &Curvature, rho: f64) -> f64 {
        self.hull_xy.min(self.beta * (rho + self.fd + curv.r_star_xy))
    }

    /// ψ(ρ): a lower bound on ‖r′‖ of a configuration with ‖r_lin‖ = ρ (may be < 0).
    fn psi(&self, curv: &Curvature, rho: f64) -> f64 {
        let w = self.w_xy(curv, rho);
        self.sigma * (rho - self.fd) - self.offset - self.q * w * w
    }

    /// inf ψ over ρ ≥ ρ₀. ψ is concave below the ρ at which the cap on |w_xy| binds and
    /// increasing above it, so the infimum is at ρ₀ or at that ρ.
    fn inf_psi(&self, curv: &Curvature, rho0: f64) -> f64 {
        let cross = self.hull_xy / self.beta - self.fd - curv.r_star_xy;
        let at0 = self.psi(curv, rho0);
        if cross.is_finite() && cross > rho0 {
            at0.min(self.psi(curv, cross))
        } else {
            at0
        }
    }
}

impl Curvature {
    /// The bound's constants for the search space `sp` linearised at `d_star` (kg per
    /// hole).
    pub(super) fn new(p: &Problem, opts: &[Vec<HoleOption>], sp: &Space, d_star: &[f64]) -> Curvature {
        let t = &p.hw.targets;
        let at = p.apply(d_star);
        let (m_star, c_star) = (at.mass_kg, at.com_g_m);
        let r_star = super::super::problem::residuals(&at, t);
        let nc = if t.com_z_m.is_some() { 3 } else { 2 };
        let norm = |x: &[f64]| x.iter().map(|y| y * y).sum::<f64>().sqrt();
        let changeable: Vec<usize> = (0..p.n()).filter(|&h| opts[h].len() > 1).collect();
        let v: Vec<Vector3<f64>> = changeable
            .iter()
            .map(|&h| p.hw.holes[h].position_g_m - c_star)
            .collect();
        let w_star = (0..p.n()).fold(Vector3::zeros(), |w, h| {
            w + d_star[h] * (p.hw.holes[h].position_g_m - c_star)
        });
        let installed = p.installed_mass();
        let plain = opts.iter().flatten().all(|o| o.delta_kg >= 0.0);
        // The heaviest part any hole can hold afterwards (installed or fitting).
        let heaviest = opts
            .iter()
            .flatten()
            .filter_map(|o| o.part.map(|q| p.hw.parts[q].mass_kg))
            .fold(0.0, f64::max);
        // NOTE: the leaves' own 1e-12 relative slack on the budget.
        let w_hi = (t.max_added_mass_kg * (1.0 + 1e-12)).min(t.max_weights as f64 * heaviest);
        let delta_max = opts.iter().flatten().map(|o| o.delta_kg.abs()).fold(0.0, f64::max);
        let a_min: f64 = opts
            .iter()
            .map(|o| {
                o.iter()
                    .filter(|x| x.changed)
                    .map(|x| t.mass_cost_per_kg * x.delta_kg + t.change_cost)
                    .fold(0.0, f64::min)
            })
            .sum();
        // The analytic Jacobian's column of hole i: vᵢ/(M* t) on the CoM rows, S(vᵢ)'s
        // elements on the tensor rows (Pxy = −J_xy, so +vₓv_y).
        let jacobian = |x: &Vector3<f64>| -> Vec<f64> {
            let mut col = vec![x.x / (m_star * t.com_xy_m), x.y / (m_star * t.com_xy_m)];
            if let Some(tz) = t.com_z_m {
                col.push(x.z / (m_star * tz));
            }
            col.extend([
                x.x * x.y / t.poi_kg_m2,
                x.x * x.z / t.poi_kg_m2,
                x.y * x.z / t.poi_kg_m2,
                (x.y * x.y - x.x * x.x) / t.ixx_minus_iyy_kg_m2,
            ]);
            col
        };
        let fd_per_kg = sp
            .holes
            .iter()
            .enumerate()
            .map(|(q, &h)| {
                let j = jacobian(&(p.hw.holes[h].position_g_m - c_star));
                let g = &sp.items.dir[q];
                norm(&j.iter().zip(g.iter()).map(|(a, b)| a - b).collect::<Vec<_>>())
            })
            .fold(0.0, f64::max);
        Curvature {
            m_star,
            m_base: p.base.mass_kg,
            abs_d_star: d_star.iter().map(|x| x.abs()).sum(),
            w_star,
            plain,
            v,
            sum_hi: w_hi - installed,
            sum_lo: -installed,
            abs_hi: w_hi + installed,
            delta_max,
            lambda: t.mass_cost_per_kg,
            mu: t.change_cost,
            a_mass_min: -t.mass_cost_per_kg * installed,
            a_min,
            t_c: t.com_xy_m,
            t_z: t.com_z_m,
            t_p: t.poi_kg_m2,
            t_i: t.ixx_minus_iyy_kg_m2,
            r_star_c: norm(&r_star[..nc]),
            r_star_xy: norm(&r_star[..2]),
            fd_per_kg,
        }
    }

    /// A(a): the largest Σ|dᵢ| (kg) of a valid configuration whose mass-and-change cost
    /// is at most `a`.
    fn reach(&self, a: f64) -> f64 {
        let mut reach = self.abs_hi;
        if self.mu > 0.0 {
            // NOTE: a relative 1e-12 before the floor, so a cost of exactly k changes
            // (summed in another order) still counts k.
            let k = ((a - self.a_mass_min) / self.mu * (1.0 + 1e-12)).floor().max(0.0);
            reach = reach.min(k * self.delta_max);
        }
        if self.plain && self.lambda > 0.0 {
            // k changes add at most k δ_max and cost μk + λΣd ≤ a: the most mass over k,
            // min(k δ_max, (a − μk)/λ), rises to k = a/(λ δ_max + μ) and falls after.
            let most = |k: f64| (k * self.delta_max).min((a - self.mu * k) / self.lambda);
            let cross = a / (self.lambda * self.delta_max + self.mu);
            reach = reach.min(most(cross.floor()).max(most(cross.floor() + 1.0)).max(0.0));
        }
        reach.max(0.0)
    }

    /// The terms of the bound over the configurations with Σ|dᵢ| ≤ `reach` (kg).
    fn terms(&self, reach: f64) -> Terms {
        let (lo, hi) = if self.plain {
            (0.0, reach.min(self.sum_hi))
        } else {
            (self.sum_lo.max(-reach), reach.min(self.sum_hi))
        };
        let hi = hi.max(lo);
        // M′ = M_base + Σd over Σd ∈ [lo, hi], so s = M*/M′ ∈ [s_lo, s_hi].
        let (m_lo, m_hi) = (self.m_base + lo, self.m_base + hi);
        let (s_lo, s_hi) = (self.m_star / m_hi, self.m_star / m_lo);
        let one_minus_s = (1.0 - s_lo).abs().max((1.0 - s_hi).abs());
        // The range of w_z = Σ dᵢ v_z,ᵢ − w*_z and the cap on |w_xy|: a convex function's
        // largest value over the hull is at a vertex.
        let signs: &[f64] = if self.plain { &[1.0] } else { &[1.0, -1.0] };
        let (mut wz, mut wxy) = (self.w_star.z.abs(), self.w_star.xy().norm());
        for v in &self.v {
            for &sign in signs {
                let x = sign * reach * v;
                wz = wz.max((x.z - self.w_star.z).abs());
                wxy = wxy.max((x.xy() - self.w_star.xy()).norm());
            }
        }
        let g = self.m_star * self.t_c * wz / (m_lo * self.t_p);
        let s2 = s_lo * s_lo;
        let tr = s2 + g * g + 1.0;
        // NOTE: σ_min² = det² / σ_max² = 2s² / (T + √(T² − 4s²)), T = s² + g² + 1 the trace
        // of BᵀB: the form without the cancellation of T − √(T² − 4s²) at g → 0.
        let mut sigma = (2.0 * s2 / (tr + (tr * tr - 4.0 * s2).max(0.0).sqrt())).sqrt();
        if self.t_z.is_some() {
            sigma = sigma.min(s_lo);
        }
        let fd = self.fd_per_kg * (reach + self.abs_d_star);
        Terms {
            sigma: sigma.min(1.0),
            #[cfg(test)]
            stretch: (one_minus_s * one_minus_s + g * g).sqrt(),
            offset: (one_minus_s * one_minus_s * self.r_star_c * self.r_star_c
                + g * g * self.r_star_xy * self.r_star_xy)
                .sqrt(),
            fd,
            q: (0.5 / self.t_p).max(1.0 / self.t_i) / m_lo,
            hull_xy: wxy,
            beta: self.m_star * self.t_c,
        }
    }

    /// E: a bound on ‖r(d) − r_lin(d)‖ (scaled residual, dimensionless) of every valid
    /// configuration with ‖r_lin‖ ≤ `rho` and mass-and-change cost ≤ `a`.
    #[cfg(test)]
    pub(super) fn residual_error(&self, rho: f64, a: f64) -> f64 {
        let tm = self.terms(self.reach(a));
        let w = tm.w_xy(self, rho);
        tm.stretch * (rho + tm.fd) + tm.offset + tm.q * w * w + tm.fd
    }

    /// A lower bound on ‖r(d)‖ of every valid configuration with ‖r_lin‖ ≥ `rho` and
    /// mass-and-change cost ≤ `a` (0 when the bound says nothing).
    pub(super) fn residual_floor(&self, rho: f64, a: f64) -> f64 {
        self.terms(self.reach(a)).inf_psi(self, rho).max(0.0)
    }

    /// A lower bound on the exact objective of every valid configuration whose linearised
    /// objective is at least `threshold` (module docs); `threshold` itself at most.
    pub(super) fn lower_bound(&self, threshold: f64) -> f64 {
        if !threshold.is_finite() {
            return threshold;
        }
        if threshold <= self.a_min {
            return self.a_min;
        }
        let step = (threshold - self.a_min) / SLICES as f64;
        (0..SLICES).fold(threshold, |lb, j| {
            let (a0, a1) = (self.a_min + step * j as f64, self.a_min + step * (j + 1) as f64);
            let rho0 = (2.0 * (threshold - a1)).max(0.0).sqrt();
            let psi = self.residual_floor(rho0, a1);
            lb.min(a0 + 0.5 * psi * psi)
        })
    }

    /// The least mass-and-change cost of any configuration.
    #[cfg(test)]
    pub(super) fn a_min(&self) -> f64 {
        self.a_min
    }
}

/// What the a-priori bound proves of a complete search's K candidates: the pruning
/// threshold T (the K-th best linearised objective + the band covered), the K-th best
/// exact objective among those ranked, and the bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Exactness {
    /// The bound closes the gap: the K candidates are the K best of the exact objective.
    pub(super) proven: bool,
    /// T − the lower bound on the exact objective of every configuration pruned.
    pub(super) bound: f64,
    /// T − the K-th best exact objective (`None`: nothing was pruned by a threshold).
    pub(super) margin: Option<f64>,
}

/// [`Exactness`] of a search whose threshold is `threshold` (∞ when fewer than K
/// configurations were found) and whose K-th best exact objective is `kth`.
pub(super) fn exactness(curv: &Curvature, threshold: f64, kth: f64, complete: bool) -> Exactness {
    if !threshold.is_finite() {
        return Exactness {
            proven: complete,
            bound: 0.0,
            margin: None,
        };
    }
    let lb = curv.lower_bound(threshold);
    // NOTE: a relative 1e-12 against the rounding of the objectives' sums (their own
    // error is ~1e-16 relative; the Jacobian's is inside the bound).
    let slack = 1e-12 * threshold.abs().max(kth.abs());
    Exactness {
        proven: complete && lb - slack >= kth,
        bound: (threshold - lb).max(0.0),
        margin: Some(threshold - kth),
    }
}

#[cfg(test)]
mod tests;
