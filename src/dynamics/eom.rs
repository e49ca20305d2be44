//! Rigid-body 6-DOF ejection dynamics (thesis §4.1–4.2, MATLAB `diffeq_6_DOF`).
//!
//! # State (13 numbers, thesis order)
//!
//! | index | symbol | meaning | frame, unit |
//! |---|---|---|---|
//! | 0–2 | v | CoM velocity | P components, m/s |
//! | 3–5 | A | CoM position | I, m |
//! | 6–8 | ω | angular velocity | P components, rad/s |
//! | 9–12 | e | Euler parameters (scalar first) of I → P | — |
//!
//! # Equations of motion (Baruh §8.7; thesis Eqs 4.1–4.13)
//!
//! ```text
//! v̇ = v × ω + F_P/m                               (4.1–4.3)
//! Ȧ = R(e)ᵀ v                                     (4.4–4.6)
//! ω̇1 = (I2 − I3) ω2 ω3 / I1 + M1/I1  (cyclic)     (4.7–4.9)
//! ė  = ½ Ω(ω) e                                   (4.10–4.13)
//! ```
//!
//! Only ω and e affect the coning and B-field angles when the moment does not depend
//! on position, so Monte Carlo runs integrate the 7-state [`RotationalModel`]; the
//! 13-state [`FullModel`] gives the same κ, β (tested below).

use crate::dynamics::integrator::{Method, OdeSystem, propagate};
use crate::inertia::PrincipalFrame;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

mod batch;
pub use batch::*;

/// Earth's gravitational parameter μ (m³/s²), as in the MATLAB driver (`GMearth`).
pub const MU_EARTH_M3_S2: f64 = 398_600.435_6e9;

/// Direction-cosine matrix R(e) from I to P (x_P = R·x_I) for Euler parameters
/// `e = (e0, e1, e2, e3)`, scalar first (docs/conventions.md). Equal to the thesis' 3-1-3 matrix
/// for the corresponding angles; computed straight from e.
#[inline(always)]
pub fn dcm_from_quat(e: &[f64; 4]) -> Matrix3<f64> {
    let [e0, e1, e2, e3] = *e;
    Matrix3::new(
        e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3,
        2.0 * (e1 * e2 + e0 * e3),
        2.0 * (e1 * e3 - e0 * e2),
        2.0 * (e1 * e2 - e0 * e3),
        e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3,
        2.0 * (e2 * e3 + e0 * e1),
        2.0 * (e1 * e3 + e0 * e2),
        2.0 * (e2 * e3 - e0 * e1),
        e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3,
    )
}

/// Euler parameters of a proper rotation matrix R (I → P) by Shepperd's method
/// (J. Guidance Control 1978): pick the largest of e0², e1², e2², e3² to divide by,
/// so the result is accurate for every attitude. Returns e0 ≥ 0.
pub fn quat_from_dcm(r: &Matrix3<f64>) -> [f64; 4] {
    let tr = r.trace();
    let cands = [tr, r[(0, 0)], r[(1, 1)], r[(2, 2)]];
    let mut i = 0;
    for k in 1..4 {
        if cands[k] > cands[i] {
            i = k;
        }
    }
    // Off-diagonal combinations, from the matrix of dcm_from_quat:
    // r01 − r10 = 4 e0 e3, r20 − r02 = 4 e0 e2, r12 − r21 = 4 e0 e1,
    // r01 + r10 = 4 e1 e2, r02 + r20 = 4 e1 e3, r12 + r21 = 4 e2 e3.
    let e = match i {
        0 => {
            let e0 = 0.5 * (1.0 + tr).sqrt();
            let f = 0.25 / e0;
            [
                e0,
                (r[(1, 2)] - r[(2, 1)]) * f,
                (r[(2, 0)] - r[(0, 2)]) * f,
                (r[(0, 1)] - r[(1, 0)]) * f,
            ]
        }
        1 => {
            let e1 = 0.5 * (1.0 + 2.0 * r[(0, 0)] - tr).sqrt();
            let f = 0.25 / e1;
            [
                (r[(1, 2)] - r[(2, 1)]) * f,
                e1,
                (r[(0, 1)] + r[(1, 0)]) * f,
                (r[(0, 2)] + r[(2, 0)]) * f,
            ]
        }
        2 => {
            let e2 = 0.5 * (1.0 + 2.0 * r[(1, 1)] - tr).sqrt();
            let f = 0.25 / e2;
            [
                (r[(2, 0)] - r[(0, 2)]) * f,
                (r[(0, 1)] + r[(1, 0)]) * f,
                e2,
                (r[(1, 2)] + r[(2, 1)]) * f,
            ]
        }
        _ => {
            let e3 = 0.5 * (1.0 + 2.0 * r[(2, 2)] - tr).sqrt();
            let f = 0.25 / e3;
            [
                (r[(0, 1)] - r[(1, 0)]) * f,
                (r[(0, 2)] + r[(2, 0)]) * f,
                (r[(1, 2)] + r[(2, 1)]) * f,
                e3,
            ]
        }
    };
    if e[0] < 0.0 { [-e[0], -e[1], -e[2], -e[3]] } else { e }
}

/// The thesis' 3-1-3 rotation matrix `R_matrix_313(φ, θ, ψ)` (rad): from the reference
/// frame to the rotated frame.
pub fn r313(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    Matrix3::new(
        cf * cp - sf * ct * sp,
        sf * cp + cf * ct * sp,
        st * sp,
        -cf * sp - sf * ct * cp,
        -sf * sp + cf * ct * cp,
        st * cp,
        sf * st,
        -cf * st,
        ct,
    )
}

/// An external moment about the CoM, in P components (N·m), as a function of time.
pub trait MomentModel: Sync {
    /// M_P(t) in N·m.
    fn moment_p(&self, t: f64) -> [f64; 3];
}

/// No external moment (the exo-atmospheric ejection of the thesis).
#[derive(Debug, Clone, Copy, Default)]
pub struct ZeroMoment;
impl MomentModel for ZeroMoment {
    #[inline(always)]
    fn moment_p(&self, _t: f64) -> [f64; 3] {
        [0.0; 3]
    }
}

/// A constant moment (N·m, P components).
#[derive(Debug, Clone, Copy)]
pub struct ConstantMoment(pub [f64; 3]);
impl MomentModel for ConstantMoment {
    fn moment_p(&self, _t: f64) -> [f64; 3] {
        self.0
    }
}

/// A time-varying moment given by a closure `t ↦ M_P(t)` (N·m).
pub struct FnMoment<F: Fn(f64) -> [f64; 3] + Sync>(pub F);
impl<F: Fn(f64) -> [f64; 3] + Sync> MomentModel for FnMoment<F> {
    fn moment_p(&self, t: f64) -> [f64; 3] {
        (self.0)(t)
    }
}

/// Euler's equations and the Euler-parameter kinematics: state (ω1, ω2, ω3, e0..e3).
pub struct RotationalModel<M: MomentModel> {
    /// Principal moments I1, I2, I3 (kg·m²).
    pub moments_kg_m2: [f64; 3],
    /// External moment (P components).
    pub moment: M,
    // NOTE: precomputed (I2−I3)/I1 etc. and 1/I: the hot loop then has no division.
    gyro: [f64; 3],
    inv_i: [f64; 3],
}

impl<M: MomentModel> RotationalModel<M> {
    /// Builds the model for principal moments `I` (kg·m²) and a moment model.
    pub fn new(moments_kg_m2: [f64; 3], moment: M) -> Self {
        let [i1, i2, i3] = moments_kg_m2;
        Self {
            moments_kg_m2,
            moment,
            gyro: [(i2 - i3) / i1, (i3 - i1) / i2, (i1 - i2) / i3],
            inv_i: [1.0 / i1, 1.0 / i2, 1.0 / i3],
        }
    }
}

/// ω̇ (Eqs 4.7–4.9) and ė (Eqs 4.10–4.13).
///
/// NOTE: the quaternion rates come from [`twice_quat_rate`], which the batched kernel
/// (`batch_deriv`) calls too; ω̇ there is the same product with M = 0 (its NOTE), which is
/// what keeps the paths bit-identical (docs/performance.md, "Fused multiply-adds on every
/// path").
#[inline(always)]
fn rot_derivative(gyro: &[f64; 3], inv_i: &[f64; 3], m: [f64; 3], w: [f64; 3], e: [f64; 4]) -> ([f64; 3], [f64; 4]) {
    let [w1, w2, w3] = w;
    (
        [
            m[0].mul_add(inv_i[0], gyro[0] * w2 * w3),
            m[1].mul_add(inv_i[1], gyro[1] * w3 * w1),
            m[2].mul_add(inv_i[2], gyro[2] * w1 * w2),
        ],
        twice_quat_rate(w, e).map(|x| 0.5 * x),
    )
}

/// 2ė (Eqs 4.10–4.13 without their ½): the one home of these sums for the scalar path
/// and the batched kernel, which folds the ½ into its steps (`batch_body`).
#[inline(always)]
fn twice_quat_rate(w: [f64; 3], e: [f64; 4]) -> [f64; 4] {
    let [w1, w2, w3] = w;
    let [e0, e1, e2, e3] = e;
    [
        (-w3).mul_add(e3, (-w2).mul_add(e2, -w1 * e1)),
        (-w2).mul_add(e3, w3.mul_add(e2, w1 * e0)),
        w1.mul_add(e3, (-w3).mul_add(e1, w2 * e0)),
        (-w1).mul_add(e2, w2.mul_add(e1, w3 * e0)),
    ]
}

impl<M: MomentModel> OdeSystem<7> for RotationalModel<M> {
    #[inline(always)]
    fn derivative(&self, t: f64, y: &[f64; 7]) -> [f64; 7] {
        let m = self.moment.moment_p(t);
        let (wd, ed) = rot_derivative(&self.gyro, &self.inv_i, m, [y[0], y[1], y[2]], [y[3], y[4], y[5], y[6]]);
        [wd[0], wd[1], wd[2], ed[0], ed[1], ed[2], ed[3]]
    }
}

/// The full 13-state translational + rotational model with point-mass gravity.
pub struct FullModel<M: MomentModel> {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Gravitational parameter μ (m³/s²); 0 switches gravity off.
    pub mu_m3_s2: f64,
    rot: RotationalModel<M>,
}

impl<M: MomentModel> FullModel<M> {
    /// Builds the model for a body of mass `mass_kg` and principal moments `I`.
    pub fn new(mass_kg: f64, moments_kg_m2: [f64; 3], mu_m3_s2: f64, moment: M) -> Self {
        Self {
            mass_kg,
            mu_m3_s2,
            rot: RotationalModel::new(moments_kg_m2, moment),
        }
    }
}

impl<M: MomentModel> OdeSystem<13> for FullModel<M> {
    // NOTE: inline(always) so that the FMA copy of `propagate` compiles the fused
    // operations of `rot_derivative` as instructions, not calls.
    #[inline(always)]
    fn derivative(&self, t: f64, y: &[f64; 13]) -> [f64; 13] {
        let v = Vector3::new(y[0], y[1], y[2]);
        let a = Vector3::new(y[3], y[4], y[5]);
        let w = [y[6], y[7], y[8]];
        let e = [y[9], y[10], y[11], y[12]];
        let r = dcm_from_quat(&e);
        // Point-mass gravity F_I = −μ m A/|A|³ (MATLAB ASSP_force), per unit mass.
        let r3 = a.norm().powi(3);
        let g_i = if self.mu_m3_s2 == 0.0 {
            Vector3::zeros()
        } else {
            -self.mu_m3_s2 * a / r3
        };
        let g_p = r * g_i;
        let wv = Vector3::new(w[0], w[1], w[2]);
        let vdot = v.cross(&wv) + g_p; // Eqs 4.1–4.3 (F/m = g)
        let adot = r.transpose() * v; // Eqs 4.4–4.6
        let m = self.rot.moment.moment_p(t);
        let (wd, ed) = rot_derivative(&self.rot.gyro, &self.rot.inv_i, m, w, e);
        [
            vdot.x, vdot.y, vdot.z, adot.x, adot.y, adot.z, wd[0], wd[1], wd[2], ed[0], ed[1], ed[2], ed[3],
        ]
    }
}

/// Which body axis the B-field alignment angle β is measured to (docs/conventions.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BetaAxis {
    /// The science-boom axis, G z (a_P = cᵀ ẑ). Default for real payloads.
    #[default]
    Boom,
    /// The principal axis P3 (a_P = (0, 0, 1)), as the MATLAB code measures.
    Principal,
}

/// Initial conditions of an ejection, given in G and I (docs/conventions.md, "Initial conditions").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EjectionInit {
    /// Angular velocity at t = 0 in G components (rad/s).
    pub omega_g0_rad_s: Vector3<f64>,
    /// Roll/pointing error: 3-1-3 angles (φ, θ, ψ) of R_err from I to G (rad).
    pub attitude_error_313_rad: [f64; 3],
    /// CoM velocity in I (m/s).
    pub velocity_i_m_s: Vector3<f64>,
    /// CoM position in I (m).
    pub position_i_m: Vector3<f64>,
}

impl EjectionInit {
    /// The thesis' nominal ejection: 2 Hz spin about G z, no attitude error,
    /// (50, 0, 0) m/s at (6 378 000, 0, 0) m.
    pub fn nominal() -> Self {
        Self {
            omega_g0_rad_s: Vector3::new(0.0, 0.0, 4.0 * std::f64::consts::PI),
            attitude_error_313_rad: [0.0; 3],
            velocity_i_m_s: Vector3::new(50.0, 0.0, 0.0),
            position_i_m: Vector3::new(6_378_000.0, 0.0, 0.0),
        }
    }

    /// The 13-element initial state for a body with principal frame `pf`:
    /// R_IP(0) = cᵀ·R_err, ω_P0 = cᵀ·ω_G0, v_P0 = R_IP(0)·v_I.
    pub fn state13(&self, pf: &PrincipalFrame) -> [f64; 13] {
        let [phi, theta, psi] = self.attitude_error_313_rad;
        let r_ip = pf.c.transpose() * r313(phi, theta, psi);
        let e = quat_from_dcm(&r_ip);
        let w = pf.c.transpose() * self.omega_g0_rad_s;
        let v = r_ip * self.velocity_i_m_s;
        let a = self.position_i_m;
        [v.x, v.y, v.z, a.x, a.y, a.z, w.x, w.y, w.z, e[0], e[1], e[2], e[3]]
    }

    /// The 13-element initial state built the way the thesis' MATLAB driver does it,
    /// for comparison only: with `pf` from [`crate::inertia::thesis_code_frame`] (columns
    /// by ascending eigenvalue, as `eig` returns them), θ0 = acos(c33), φ0 = asin(c31/sin θ0), ψ0 = acos(c23/sin θ0),
    /// the pointing errors are *added* to these angles, and R_IP(0) = R_313(φ, θ, ψ).
    ///
    /// This treats `c` as if it mapped I → P (it maps P → G) and loses signs in
    /// asin/acos, so even with zero pointing error the G z axis does not start on the
    /// B field. It is kept to show where the thesis' B-field statistics come from
    /// (docs/validation.md); never use it for a real payload.
    pub fn state13_thesis_code(&self, pf: &PrincipalFrame) -> [f64; 13] {
        // `pf` must already be in the MATLAB column order: see `inertia::thesis_code_frame`.
        let c = pf.c;
        let theta0 = c[(2, 2)].clamp(-1.0, 1.0).acos();
        let st = theta0.sin();
        let (phi0, psi0) = if st.abs() < 1e-300 {
            (0.0, 0.0)
        } else {
            (
                (c[(2, 0)] / st).clamp(-1.0, 1.0).asin(),
                (c[(1, 2)] / st).clamp(-1.0, 1.0).acos(),
            )
        };
        let [dphi, dtheta, dpsi] = self.attitude_error_313_rad;
        let r_ip = r313(phi0 + dphi, theta0 + dtheta, psi0 + dpsi);
        let e = quat_from_dcm(&r_ip);
        let w = c.transpose() * self.omega_g0_rad_s;
        let v = r_ip * self.velocity_i_m_s;
        let a = self.position_i_m;
        [v.x, v.y, v.z, a.x, a.y, a.z, w.x, w.y, w.z, e[0], e[1], e[2], e[3]]
    }

    /// The 7-element rotational initial state (ω_P, e).
    pub fn state7(&self, pf: &PrincipalFrame) -> [f64; 7] {
        let s = self.state13(pf);
        [s[6], s[7], s[8], s[9], s[10], s[11], s[12]]
    }
}

/// Samples κ and β from (ω_P, e): the per-run figures of merit.
///
/// κ = angle between H and G z: cos κ = (cᵀẑ)·(I∘ω)/|I∘ω|.
/// β = angle between b (in I) and the body axis a: cos β = (R b_I)·a_P / |e|².
///
/// NOTE: the maxima are tracked as *minimum cosines*; one `acos` per run at the end.
/// NOTE: R(e) is divided by |e|² so β is that of the normalised quaternion; the
/// quaternion itself is integrated unnormalised, as in the thesis.
/// NOTE: β's numerator aᵀR(e)b is a quadratic form eᵀQe whose ten coefficients depend
/// on a and b only, folded once per run ([`BetaForm`]; docs/performance.md, "β as a
/// quadratic form"): 31 flops per sample with |e|² and the division, 55 through R(e)b.
/// It rounds differently from R(e)b, so cos β can move by a few units in the
/// last place.
#[derive(Debug, Clone, Copy)]
pub struct AngleProbe {
    /// Principal moments I (kg·m²), for H = I∘ω.
    moments: [f64; 3],
    /// Boom axis (G z) in P.
    boom_p: [f64; 3],
    /// Coefficients of aᵀR(e)b as a quadratic form in e ([`BetaForm`]).
    beta: BetaForm,
}

/// The ten coefficients of aᵀR(e)b = eᵀQe for fixed unit vectors a (in P) and b (in I),
/// with R(e) the I → P matrix of [`dcm_from_quat`] (homogeneous quadratic in e).
///
/// Expanding R(e)b row by row and dotting with a: the squares carry
/// q₀₀ = a·b, q₁₁ = a₀b₀ − a₁b₁ − a₂b₂, q₂₂ = −a₀b₀ + a₁b₁ − a₂b₂,
/// q₃₃ = −a₀b₀ − a₁b₁ + a₂b₂; the products 2(a₁b₂ − a₂b₁) e₀e₁, 2(a₂b₀ − a₀b₂) e₀e₂,
/// 2(a₀b₁ − a₁b₀) e₀e₃, 2(a₀b₁ + a₁b₀) e₁e₂, 2(a₀b₂ + a₂b₀) e₁e₃, 2(a₁b₂ + a₂b₁) e₂e₃.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BetaForm {
    /// The upper triangle of Q by rows, as [`BetaForm::eval`] reads it: e₀², e₀e₁,
    /// e₀e₂, e₀e₃, e₁², e₁e₂, e₁e₃, e₂², e₂e₃, e₃².
    pub q: [f64; 10],
}

impl BetaForm {
    /// The form of aᵀR(e)b.
    pub fn new(a: [f64; 3], b: [f64; 3]) -> Self {
        let (p0, p1, p2) = (a[0] * b[0], a[1] * b[1], a[2] * b[2]);
        let cross = |i: usize, j: usize, sign: f64| 2.0 * (a[i] * b[j] + sign * a[j] * b[i]);
        Self {
            q: [
                p0 + p1 + p2,
                cross(1, 2, -1.0),
                cross(2, 0, -1.0),
                cross(0, 1, -1.0),
                p0 - p1 - p2,
                cross(0, 1, 1.0),
                cross(0, 2, 1.0),
                -p0 + p1 - p2,
                cross(1, 2, 1.0),
                -p0 - p1 + p2,
            ],
        }
    }

    /// eᵀQe, nested by rows (Horner in e₀, e₁, e₂): 5 multiplications and 9 fused
    /// multiply-adds, each row's sum first term first.
    #[inline(always)]
    pub fn eval(&self, e0: f64, e1: f64, e2: f64, e3: f64) -> f64 {
        let q = &self.q;
        let r0 = q[3].mul_add(e3, q[2].mul_add(e2, q[1].mul_add(e1, q[0] * e0)));
        let r1 = q[6].mul_add(e3, q[5].mul_add(e2, q[4] * e1));
        let r2 = q[8].mul_add(e3, q[7] * e2);
        e3.mul_add(q[9] * e3, e2.mul_add(r2, e1.mul_add(r1, e0 * r0)))
    }
}

impl AngleProbe {
    /// A probe for a body with principal frame `pf`, B-field direction `b_i` (unit, in
    /// I) and β measured to `axis`.
    pub fn new(pf: &PrincipalFrame, b_i: Vector3<f64>, axis: BetaAxis) -> Self {
        let boom = pf.c.row(2);
        let boom_p = [boom[0], boom[1], boom[2]];
        let b = b_i.normalize();
        let moments = [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z];
        let axis_p = match axis {
            BetaAxis::Boom => boom_p,
            BetaAxis::Principal => [0.0, 0.0, 1.0],
        };
        Self {
            moments,
            boom_p,
            beta: BetaForm::new(axis_p, [b.x, b.y, b.z]),
        }
    }

    /// cos κ for body rates ω_P.
    #[inline(always)]
    pub fn cos_kappa(&self, w: &[f64; 3]) -> f64 {
        let (dot, n2) = kappa_parts(&self.moments, &self.boom_p, w);
        if n2 == 0.0 { 1.0 } else { dot / n2.sqrt() }
    }

    /// cos β for Euler parameters e (I → P).
    #[inline(always)]
    pub fn cos_beta(&self, e: &[f64; 4]) -> f64 {
        let [e0, e1, e2, e3] = *e;
        self.beta.eval(e0, e1, e2, e3) / quat_norm2(e)
    }
}

/// cos κ before its division: (ĉ·H, |H|²) with H = I∘ω (kg·m²/s), the boom axis ĉ
/// and I in P. The one home of this arithmetic for the scalar and batched paths.
#[inline(always)]
pub fn kappa_parts(moments: &[f64; 3], boom_p: &[f64; 3], w: &[f64; 3]) -> (f64, f64) {
    let h = [moments[0] * w[0], moments[1] * w[1], moments[2] * w[2]];
    let dot = boom_p[2].mul_add(h[2], boom_p[1].mul_add(h[1], boom_p[0] * h[0]));
    let n2 = h[2].mul_add(h[2], h[1].mul_add(h[1], h[0] * h[0]));
    (dot, n2)
}

/// |e|² of Euler parameters, summed e₀² first.
#[inline(always)]
pub fn quat_norm2(e: &[f64; 4]) -> f64 {
    e[3].mul_add(e[3], e[2].mul_add(e[2], e[1].mul_add(e[1], e[0] * e[0])))
}

/// Converts a cosine to degrees, clamped to [−1, 1].
#[inline]
pub fn acos_deg(c: f64) -> f64 {
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Settings of one run's propagation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    /// End time (s); runs start at 0.
    pub t_final_s: f64,
    /// Nominal step (s).
    pub dt_s: f64,
    /// Integrator.
    pub method: Method,
}

impl Default for RunSettings {
    /// The thesis settings: 0–5 s, dt = 1 ms, RK4.
    fn default() -> Self {
        Self {
            t_final_s: 5.0,
            dt_s: 0.001,
            method: Method::Rk4,
        }
    }
}

/// The figures of merit of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RunResult {
    /// Maximum coning angle over the samples, t = 0 included (deg).
    pub kappa_max_deg: f64,
    /// Maximum B-field alignment angle over the samples (deg).
    pub beta_max_deg: f64,
    /// Largest |‖e‖ − 1| over the run (quaternion norm drift).
    pub quat_norm_drift: f64,
}

impl RunResult {
    /// From the smallest cos κ and cos β seen and the drift. A run whose final state is
    /// not finite gives NaN angles — counted as a non-finite run and failing the
    /// verdict — never the 0° that `f64::min` would leave after dropping the NaNs.
    fn new(min_cos_kappa: f64, min_cos_beta: f64, drift: f64, finite_end: bool) -> Self {
        // NOTE: NaN propagates through every arithmetic step of the integrator, so a
        // NaN anywhere in the run leaves a non-finite final state: one check suffices.
        if !finite_end || min_cos_kappa.is_nan() || min_cos_beta.is_nan() {
            return Self {
                kappa_max_deg: f64::NAN,
                beta_max_deg: f64::NAN,
                quat_norm_drift: f64::NAN,
            };
        }
        Self {
            kappa_max_deg: acos_deg(min_cos_kappa),
            beta_max_deg: acos_deg(min_cos_beta),
            quat_norm_drift: drift,
        }
    }
}

/// One sample of a run's time history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TraceSample {
    /// Time (s).
    pub t_s: f64,
    /// Coning angle κ (deg).
    pub kappa_deg: f64,
    /// B-field alignment angle β (deg).
    pub beta_deg: f64,
    /// Body rates ω_P (rad/s).
    pub omega_p_rad_s: [f64; 3],
}

/// Integrates the rotational subsystem of one run and returns κ_max, β_max.
pub fn run_rotational<M: MomentModel>(
    model: &RotationalModel<M>,
    probe: &AngleProbe,
    y0: [f64; 7],
    settings: &RunSettings,
) -> RunResult {
    run_extremes(model, probe, y0, settings, 0, 3)
}

/// Integrates any state that holds ω_P at `omega..omega + 3` and the quaternion at
/// `quat..quat + 4`, tracking the smallest cos κ and cos β and the quaternion drift.
fn run_extremes<const N: usize, F: OdeSystem<N>>(
    sys: &F,
    probe: &AngleProbe,
    y0: [f64; N],
    settings: &RunSettings,
    omega: usize,
    quat: usize,
) -> RunResult {
    let mut min_ck = f64::INFINITY;
    let mut min_cb = f64::INFINITY;
    let mut drift: f64 = 0.0;
    let end = propagate(
        settings.method,
        sys,
        0.0,
        y0,
        settings.t_final_s,
        settings.dt_s,
        // NOTE: inline(always) so that the FMA copy of `propagate` runs the probes' fused
        // operations as instructions: out of line, the closure is compiled without `fma`
        // and calls it 16 times a step (docs/performance.md, "Fused multiply-adds on
        // every path").
        #[inline(always)]
        |_, y| {
            let ck = probe.cos_kappa(&[y[omega], y[omega + 1], y[omega + 2]]);
            let e = [y[quat], y[quat + 1], y[quat + 2], y[quat + 3]];
            let cb = probe.cos_beta(&e);
            min_ck = min_ck.min(ck);
            min_cb = min_cb.min(cb);
            let n2 = quat_norm2(&e);
            // NOTE: |‖e‖ − 1| ≈ |‖e‖² − 1|/2 for the tiny drifts seen here; no sqrt per step.
            drift = drift.max(0.5 * (n2 - 1.0).abs());
        },
    );
    RunResult::new(min_ck, min_cb, drift, end.iter().all(|v| v.is_finite()))
}

/// Integrates the full 13-state model of one run and returns κ_max, β_max.
pub fn run_full<M: MomentModel>(
    model: &FullModel<M>,
    probe: &AngleProbe,
    y0: [f64; 13],
    settings: &RunSettings,
) -> RunResult {
    run_extremes(model, probe, y0, settings, 6, 9)
}

/// The κ(t), β(t) history of one rotational run, every `every`-th sample.
pub fn trace_rotational<M: MomentModel>(
    model: &RotationalModel<M>,
    probe: &AngleProbe,
    y0: [f64; 7],
    settings: &RunSettings,
    every: usize,
) -> Vec<TraceSample> {
    let every = every.max(1);
    let mut out = Vec::new();
    let mut k = 0usize;
    propagate(
        settings.method,
        model,
        0.0,
        y0,
        settings.t_final_s,
        settings.dt_s,
        // NOTE: inline(always) as in `run_extremes`.
        #[inline(always)]
        |t, y| {
            if k.is_multiple_of(every) {
                out.push(TraceSample {
                    t_s: t,
                    kappa_deg: acos_deg(probe.cos_kappa(&[y[0], y[1], y[2]])),
                    beta_deg: acos_deg(probe.cos_beta(&[y[3], y[4], y[5], y[6]])),
                    omega_p_rad_s: [y[0], y[1], y[2]],
                });
            }
            k += 1;
        },
    );
    out
}

#[cfg(test)]
mod tests;
