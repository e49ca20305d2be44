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

/// Number of runs integrated side by side by [`run_rotational_batch`] on the baseline
/// path (the other paths: [`crate::dynamics::kernel`]).
pub const BATCH_LANES: usize = crate::dynamics::kernel::BASELINE_LANES;

/// Integrates `L` torque-free rotational runs side by side with classic RK4 on the
/// baseline instruction set: the Monte Carlo hot loop.
///
/// NOTE: structure of arrays (`[state][lane]`) so every arithmetic line is a loop
/// over lanes that LLVM vectorises; each lane performs exactly the operations of
/// [`run_rotational`] with `ZeroMoment` and `Method::Rk4`, in the same order, so the
/// results are bit-identical to the scalar path (tested below).
pub fn run_rotational_batch<const L: usize>(
    moments_kg_m2: [[f64; 3]; L],
    probes: [AngleProbe; L],
    y0: [[f64; 7]; L],
    t_final_s: f64,
    dt_s: f64,
) -> [RunResult; L] {
    batch_body::<L, false>(moments_kg_m2, probes, y0, t_final_s, dt_s)
}

/// [`run_rotational_batch`] compiled for the instruction set of `kernel`
/// (docs/performance.md, "Kernel paths"); bit-identical on every path. A path the CPU
/// lacks falls back to the baseline (callers resolve the kernel first:
/// [`crate::dynamics::kernel::KernelChoice::resolve`]).
///
/// `SKIP` chooses the κ/β sampling: `false` computes cos κ, cos β at every step,
/// `true` skips the `sqrt` and divisions when no lane's minimum can change
/// (`batch_observe_skip`); both give the same bits.
///
/// NOTE: `SKIP` pays on the baseline path only (CPU s for 2000 runs, 8 lanes:
/// baseline 0.23–0.31 with vs 0.31–0.38 without; AVX2 0.13–0.15 vs 0.11–0.14; AVX-512
/// 0.25–0.26 vs 0.23–0.27), where division and square root are 2 lanes wide. Measured
/// before the fused multiply-adds (2026-12-17): the baseline path is now bound by its
/// `fma` calls, and the choice was not re-measured there.
pub fn run_rotational_batch_on<const L: usize, const SKIP: bool>(
    kernel: crate::dynamics::kernel::Kernel,
    moments_kg_m2: [[f64; 3]; L],
    probes: [AngleProbe; L],
    y0: [[f64; 7]; L],
    t_final_s: f64,
    dt_s: f64,
) -> [RunResult; L] {
    use crate::dynamics::kernel::Kernel;
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 if kernel.supported() => {
            // SAFETY: `kernel.supported()` has just checked
            // `is_x86_feature_detected!` for "avx512f", "avx512vl", "avx2" and "fma": the
            // features this copy enables and, through them, implies (AVX and SSE3 to
            // SSE4.2, which every such CPU has).
            unsafe { batch_avx512::<L, SKIP>(moments_kg_m2, probes, y0, t_final_s, dt_s) }
        }
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 if kernel.supported() => {
            // SAFETY: `kernel.supported()` has just checked
            // `is_x86_feature_detected!` for "avx2" and "fma", the features this copy
            // enables (they imply AVX and SSE3 to SSE4.2, which every such CPU has).
            unsafe { batch_avx2::<L, SKIP>(moments_kg_m2, probes, y0, t_final_s, dt_s) }
        }
        _ => batch_body::<L, SKIP>(moments_kg_m2, probes, y0, t_final_s, dt_s),
    }
}

/// The batched kernel compiled with AVX-512F (8 f64 per instruction).
///
/// NOTE: `avx512vl` as well: without it LLVM cannot lower the 256-bit compares of
/// short remainders to mask registers (an instruction-selection failure, seen with
/// rustc 1.95). Every AVX-512 CPU but Xeon Phi has VL. `fma` so that each `mul_add`
/// is one instruction; it rounds as the baseline's does (module docs of
/// [`crate::dynamics::kernel`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,fma")]
fn batch_avx512<const L: usize, const SKIP: bool>(
    moments_kg_m2: [[f64; 3]; L],
    probes: [AngleProbe; L],
    y0: [[f64; 7]; L],
    t_final_s: f64,
    dt_s: f64,
) -> [RunResult; L] {
    batch_body::<L, SKIP>(moments_kg_m2, probes, y0, t_final_s, dt_s)
}

/// The batched kernel compiled with AVX2 and FMA (4 f64 per instruction).
///
/// NOTE: with `fma` so that each `mul_add` is one instruction; a fused operation rounds
/// once, as the baseline's software or hardware `fma` does, so the paths stay
/// bit-identical (module docs of [`crate::dynamics::kernel`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn batch_avx2<const L: usize, const SKIP: bool>(
    moments_kg_m2: [[f64; 3]; L],
    probes: [AngleProbe; L],
    y0: [[f64; 7]; L],
    t_final_s: f64,
    dt_s: f64,
) -> [RunResult; L] {
    batch_body::<L, SKIP>(moments_kg_m2, probes, y0, t_final_s, dt_s)
}

/// Per-lane constants of a batch, `[component][lane]`.
struct BatchConsts<const L: usize> {
    /// (I2 − I3)/I1 etc.
    gyro: [[f64; L]; 3],
    /// Principal moments I (kg·m²) for H = I∘ω.
    mom: [[f64; L]; 3],
    /// Boom axis in P.
    boom: [[f64; L]; 3],
    /// The β form's coefficients ([`BetaForm::q`]).
    beta: [[f64; L]; 10],
}

impl<const L: usize> BatchConsts<L> {
    /// cᵀẑ·H, |H|², aᵀR(e)b and |e|² of lane `l`: the expressions of
    /// [`AngleProbe::cos_kappa`] and [`AngleProbe::cos_beta`] before their divisions.
    #[inline(always)]
    fn parts(&self, y: &[[f64; L]; 7], l: usize) -> [f64; 4] {
        let lane = |v: &[[f64; L]; 3]| [v[0][l], v[1][l], v[2][l]];
        let (dot, n2) = kappa_parts(&lane(&self.mom), &lane(&self.boom), &[y[0][l], y[1][l], y[2][l]]);
        let (e0, e1, e2, e3) = (y[3][l], y[4][l], y[5][l], y[6][l]);
        let q2 = quat_norm2(&[e0, e1, e2, e3]);
        let num = BetaForm {
            q: std::array::from_fn(|i| self.beta[i][l]),
        }
        .eval(e0, e1, e2, e3);
        [dot, n2, num, q2]
    }
}

/// Running minima of cos κ, cos β and the maximum norm drift, per lane.
struct BatchMinima<const L: usize> {
    ck: [f64; L],
    cb: [f64; L],
    drift: [f64; L],
}

/// ω̇ and 2ė of every lane: the expressions of `rot_derivative` with M = 0, the
/// quaternion rows without their ½ (folded into their steps in `batch_body`).
#[inline(always)]
fn batch_deriv<const L: usize>(g: &[[f64; L]; 3], y: &[[f64; L]; 7]) -> [[f64; L]; 7] {
    let mut d = [[0.0; L]; 7];
    for l in 0..L {
        let (w1, w2, w3) = (y[0][l], y[1][l], y[2][l]);
        let (e0, e1, e2, e3) = (y[3][l], y[4][l], y[5][l], y[6][l]);
        // NOTE: `+ 0.0` where the scalar path fuses M·(1/I) = 0·(1/I) in: the same bits for
        // every finite 1/I ≥ +0 (0·(1/I) = +0, and x + 0 turns −0 into +0 as there) and
        // for a NaN one (g is NaN too), without three multiplications per evaluation.
        // Physical draws never have another (non-physical ones are rejected); for a
        // negative or zero moment the two differ at most in the sign of a zero, or ∞
        // against NaN in a run that is non-finite either way, and neither reaches κ, β or
        // the drift (test `a_batch_with_a_degenerate_moment_equals_the_scalar_path`).
        d[0][l] = g[0][l] * w2 * w3 + 0.0;
        d[1][l] = g[1][l] * w3 * w1 + 0.0;
        d[2][l] = g[2][l] * w1 * w2 + 0.0;
        [d[3][l], d[4][l], d[5][l], d[6][l]] = twice_quat_rate([w1, w2, w3], [e0, e1, e2, e3]);
    }
    d
}

/// Samples cos κ, cos β and the norm drift of every lane (the expressions of
/// [`AngleProbe::cos_kappa`], [`AngleProbe::cos_beta`] and [`run_rotational`]).
#[inline(always)]
fn batch_observe<const L: usize>(c: &BatchConsts<L>, y: &[[f64; L]; 7], m: &mut BatchMinima<L>) {
    for l in 0..L {
        let [dot, n2, num, q2] = c.parts(y, l);
        let ck = if n2 == 0.0 { 1.0 } else { dot / n2.sqrt() };
        let cb = num / q2;
        m.ck[l] = m.ck[l].min(ck);
        m.cb[l] = m.cb[l].min(cb);
        m.drift[l] = m.drift[l].max(0.5 * (q2 - 1.0).abs());
    }
}

/// [`batch_observe`] that skips the exact cos κ, cos β (one `sqrt`, two divisions per
/// lane) when every lane's new sample provably cannot lower its running minimum.
///
/// Bit-identical to [`batch_observe`]: a sample c ≥ m leaves `min(m, c) = m`, so it
/// need not be computed once c ≥ m is certain. With u = 2⁻⁵³ the unit round-off and
/// D, N, U, Q the computed dot, |H|², numerator and |e|² (shared with the exact path):
///
/// ```text
/// κ: c = fl(D / fl(√N)) ≥ m  if  m < 0 ≤ D,
///    or if m ≥ 1e-10, D > 0, 1e-280 ≤ fl(D²) ≤ 1e280, N ≤ 1e280 and
///       fl(D²) > fl(fl(m²)·N)·(1 + 1e-14)   (covers (1+u)³/(1−u)³ ≈ 1 + 6u)
/// β: c = fl(U / Q) ≥ m  if  fl(U − fl(m·Q)) > fl(|fl(m·Q)|·1e-14) + 1e-300
/// ```
///
/// (the 1e-300 covers the absolute error of a subnormal product; every NaN or ∞
/// makes a test false, i.e. the exact path runs).
#[inline(always)]
fn batch_observe_skip<const L: usize>(c: &BatchConsts<L>, y: &[[f64; L]; 7], m: &mut BatchMinima<L>) {
    let mut dot = [0.0; L];
    let mut n2 = [0.0; L];
    let mut num = [0.0; L];
    let mut q2 = [0.0; L];
    let mut exact = false;
    for l in 0..L {
        [dot[l], n2[l], num[l], q2[l]] = c.parts(y, l);
        m.drift[l] = m.drift[l].max(0.5 * (q2[l] - 1.0).abs());
        // NOTE: the bounds of the doc comment above; 1e-14 ≫ 6u is the safety factor.
        let (mk, d, n) = (m.ck[l], dot[l], n2[l]);
        let dd = d * d;
        let kappa_cannot_lower = (mk < 0.0 && d >= 0.0)
            | ((mk >= 1e-10)
                & (d > 0.0)
                & (1e-280..=1e280).contains(&dd)
                & (n <= 1e280)
                & (dd > (mk * mk * n) * (1.0 + 1e-14)));
        let p = m.cb[l] * q2[l];
        let beta_cannot_lower = (num[l] - p) > p.abs() * 1e-14 + 1e-300;
        exact |= !(kappa_cannot_lower & beta_cannot_lower);
    }
    if exact {
        for l in 0..L {
            let ck = if n2[l] == 0.0 { 1.0 } else { dot[l] / n2[l].sqrt() };
            let cb = num[l] / q2[l];
            m.ck[l] = m.ck[l].min(ck);
            m.cb[l] = m.cb[l].min(cb);
        }
    }
}

/// The batched RK4 loop; `#[inline(always)]` so each `#[target_feature]` copy above
/// compiles its own instance for its instruction set.
#[inline(always)]
fn batch_body<const L: usize, const SKIP: bool>(
    moments_kg_m2: [[f64; 3]; L],
    probes: [AngleProbe; L],
    y0: [[f64; 7]; L],
    t_final_s: f64,
    dt_s: f64,
) -> [RunResult; L] {
    let mut c = BatchConsts {
        gyro: [[0.0; L]; 3],
        mom: [[0.0; L]; 3],
        boom: [[0.0; L]; 3],
        beta: [[0.0; L]; 10],
    };
    let mut y = [[0.0; L]; 7];
    for l in 0..L {
        let m = RotationalModel::new(moments_kg_m2[l], ZeroMoment);
        let p = &probes[l];
        for k in 0..3 {
            c.gyro[k][l] = m.gyro[k];
            c.mom[k][l] = p.moments[k];
            c.boom[k][l] = p.boom_p[k];
        }
        for (i, q) in p.beta.q.into_iter().enumerate() {
            c.beta[i][l] = q;
        }
        for k in 0..7 {
            y[k][l] = y0[l][k];
        }
    }
    let mut m = BatchMinima {
        ck: [f64::INFINITY; L],
        cb: [f64::INFINITY; L],
        drift: [0.0f64; L],
    };
    batch_observe(&c, &y, &mut m);
    let n = crate::dynamics::integrator::step_count(0.0, t_final_s, dt_s);
    for k in 0..n {
        let t = k as f64 * dt_s;
        let h = if k + 1 == n { t_final_s - t } else { dt_s };
        let hh = 0.5 * h;
        let h6 = h / 6.0;
        // The step of each row: the quaternion rows' derivatives are twice ė
        // ([`batch_deriv`]), so their steps are halved (exactly).
        let row = |s: usize, step: f64| if s < 3 { step } else { 0.5 * step };
        let k1 = batch_deriv(&c.gyro, &y);
        let mut tmp = [[0.0; L]; 7];
        for s in 0..7 {
            let hs = row(s, hh);
            for l in 0..L {
                tmp[s][l] = hs.mul_add(k1[s][l], y[s][l]);
            }
        }
        let k2 = batch_deriv(&c.gyro, &tmp);
        for s in 0..7 {
            let hs = row(s, hh);
            for l in 0..L {
                tmp[s][l] = hs.mul_add(k2[s][l], y[s][l]);
            }
        }
        let k3 = batch_deriv(&c.gyro, &tmp);
        for s in 0..7 {
            let hs = row(s, h);
            for l in 0..L {
                tmp[s][l] = hs.mul_add(k3[s][l], y[s][l]);
            }
        }
        let k4 = batch_deriv(&c.gyro, &tmp);
        for s in 0..7 {
            let hs = row(s, h6);
            for l in 0..L {
                y[s][l] = hs.mul_add(2.0f64.mul_add(k2[s][l] + k3[s][l], k1[s][l]) + k4[s][l], y[s][l]);
            }
        }
        if SKIP {
            batch_observe_skip(&c, &y, &mut m);
        } else {
            batch_observe(&c, &y, &mut m);
        }
    }
    std::array::from_fn(|l| RunResult::new(m.ck[l], m.cb[l], m.drift[l], (0..7).all(|s| y[s][l].is_finite())))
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
mod tests {
    use super::*;
    use crate::inertia::{principal_frame, tensor_from_thesis_elements};
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn cad() -> PrincipalFrame {
        principal_frame(&tensor_from_thesis_elements(
            0.010601, 0.010601, 0.013255, -1.3e-5, 2.6e-5, -5.5e-5,
        ))
        .unwrap()
    }

    #[test]
    fn dcm_equals_313_matrix_of_the_same_rotation() {
        let (phi, theta, psi): (f64, f64, f64) = (0.3, 0.7, -1.1);
        let e = [
            ((phi + psi) / 2.0).cos() * (theta / 2.0).cos(),
            ((phi - psi) / 2.0).cos() * (theta / 2.0).sin(),
            ((phi - psi) / 2.0).sin() * (theta / 2.0).sin(),
            ((phi + psi) / 2.0).sin() * (theta / 2.0).cos(),
        ];
        assert!((dcm_from_quat(&e) - r313(phi, theta, psi)).norm() < 1e-14);
    }

    proptest! {
        #[test]
        fn shepperd_inverts_dcm(a in -PI..PI, b in 0.0..PI, c in -PI..PI) {
            let r = r313(a, b, c);
            let e = quat_from_dcm(&r);
            prop_assert!((dcm_from_quat(&e) - r).norm() < 1e-13);
            prop_assert!((e.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-14);
        }

        /// The folded β form is aᵀR(e)b with R from `dcm_from_quat`, for unnormalised e
        /// too (the integrated quaternion drifts), and cos κ is the angle of H = I∘ω.
        #[test]
        fn folded_probe_constants_give_the_rotated_dot(
            e in proptest::array::uniform4(-1.5f64..1.5),
            a in proptest::array::uniform3(-1.0f64..1.0),
            b in proptest::array::uniform3(-1.0f64..1.0),
            w in proptest::array::uniform3(-20.0f64..20.0),
        ) {
            let (a, b) = (Vector3::from(a), Vector3::from(b));
            prop_assume!(a.norm() > 0.1 && b.norm() > 0.1);
            let (a, b) = (a.normalize(), b.normalize());
            let direct = a.dot(&(dcm_from_quat(&e) * b));
            let form = BetaForm::new([a.x, a.y, a.z], [b.x, b.y, b.z]).eval(e[0], e[1], e[2], e[3]);
            let e2: f64 = e.iter().map(|v| v * v).sum();
            prop_assert!((form - direct).abs() <= 1e-14 * e2.max(1e-300), "{form} vs {direct}");

            let pf = PrincipalFrame { moments_kg_m2: Vector3::new(0.011, 0.012, 0.016), c: r313(0.3, 0.2, -0.5) };
            let probe = AngleProbe::new(&pf, b, BetaAxis::Boom);
            let boom = Vector3::new(pf.c[(2, 0)], pf.c[(2, 1)], pf.c[(2, 2)]);
            prop_assert!((probe.cos_beta(&e) - boom.dot(&(dcm_from_quat(&e) * b)) / e2).abs() < 1e-13);
            let h = pf.moments_kg_m2.component_mul(&Vector3::from(w));
            prop_assume!(h.norm() > 1e-9);
            prop_assert!((probe.cos_kappa(&w) - boom.dot(&h) / h.norm()).abs() < 1e-14);
        }
    }

    /// Torque-free rigid body: H (in I) and rotational energy are conserved.
    #[test]
    fn torque_free_conserves_momentum_and_energy() {
        let pf = cad();
        let mut init = EjectionInit::nominal();
        init.omega_g0_rad_s += Vector3::new(0.2, -0.1, 0.05);
        init.attitude_error_313_rad = [0.0, 0.01, 0.005];
        let y0 = init.state7(&pf);
        let i = pf.moments_kg_m2;
        let model = RotationalModel::new([i.x, i.y, i.z], ZeroMoment);
        let h_i = |y: &[f64; 7]| {
            let r = dcm_from_quat(&[y[3], y[4], y[5], y[6]]);
            r.transpose() * Vector3::new(i.x * y[0], i.y * y[1], i.z * y[2])
        };
        let energy = |y: &[f64; 7]| 0.5 * (i.x * y[0] * y[0] + i.y * y[1] * y[1] + i.z * y[2] * y[2]);
        let (h0, t0) = (h_i(&y0), energy(&y0));
        let y = propagate(Method::Rk4, &model, 0.0, y0, 5.0, 0.001, |_, _| {});
        assert!((h_i(&y) - h0).norm() / h0.norm() < 1e-9);
        assert!((energy(&y) - t0).abs() / t0 < 1e-9);
    }

    /// Axisymmetric body: κ is constant and ω_T rotates at λ = (I3 − I1)/I1·ω3.
    #[test]
    fn axisymmetric_precession_rate_and_constant_coning() {
        let (i1, i3, w3) = (0.1, 0.12, 4.0 * PI);
        let pf = principal_frame(&Matrix3::from_diagonal(&Vector3::new(i1, i1, i3))).unwrap();
        let probe = AngleProbe::new(&pf, Vector3::z(), BetaAxis::Boom);
        let model = RotationalModel::new([i1, i1, i3], ZeroMoment);
        let y0 = [0.3, 0.0, w3, 1.0, 0.0, 0.0, 0.0];
        let lambda = (i3 - i1) / i1 * w3;
        let k0 = acos_deg(probe.cos_kappa(&[0.3, 0.0, w3]));
        let mut worst: f64 = 0.0;
        let mut worst_k: f64 = 0.0;
        propagate(Method::Rk4, &model, 0.0, y0, 5.0, 0.001, |t, y| {
            let expect = [0.3 * (lambda * t).cos(), 0.3 * (lambda * t).sin()];
            worst = worst.max((y[0] - expect[0]).abs()).max((y[1] - expect[1]).abs());
            worst_k = worst_k.max((acos_deg(probe.cos_kappa(&[y[0], y[1], y[2]])) - k0).abs());
        });
        assert!(worst < 1e-10, "ω_T error {worst}");
        assert!(worst_k < 1e-9, "κ varies by {worst_k}°");
    }

    /// The 7-state path and the 13-state model give the same κ_max, β_max.
    #[test]
    fn rotational_path_equals_full_model() {
        let pf = cad();
        let mut init = EjectionInit::nominal();
        init.omega_g0_rad_s += Vector3::new(0.1, 0.3, -0.02);
        init.attitude_error_313_rad = [0.0, 0.012, 0.004];
        let i = [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z];
        let s = RunSettings::default();
        for axis in [BetaAxis::Boom, BetaAxis::Principal] {
            let probe = AngleProbe::new(&pf, Vector3::z(), axis);
            let a = run_rotational(&RotationalModel::new(i, ZeroMoment), &probe, init.state7(&pf), &s);
            let b = run_full(
                &FullModel::new(3.4, i, MU_EARTH_M3_S2, ZeroMoment),
                &probe,
                init.state13(&pf),
                &s,
            );
            assert!((a.kappa_max_deg - b.kappa_max_deg).abs() < 1e-10);
            assert!((a.beta_max_deg - b.beta_max_deg).abs() < 1e-10);
            assert!(a.quat_norm_drift < 1e-9);
        }
    }

    /// `L` lanes with different bodies, rates, attitudes and β axes, integrated by
    /// `kernel`, compared bit for bit with the scalar path.
    fn check_batch_equals_scalar<const L: usize, const SKIP: bool>(kernel: crate::dynamics::kernel::Kernel) {
        let s = RunSettings {
            t_final_s: 1.2345,
            dt_s: 0.001,
            method: Method::Rk4,
        };
        let frames: [PrincipalFrame; L] = std::array::from_fn(|k| {
            let d = 1.0e-5 * (k % 5) as f64;
            principal_frame(&tensor_from_thesis_elements(
                0.010601 + d,
                0.010601 - 0.5 * d,
                0.013255,
                -1.3e-5 + d,
                2.6e-5,
                -5.5e-5 - d,
            ))
            .unwrap()
        });
        let inits: [EjectionInit; L] = std::array::from_fn(|k| {
            let mut e = EjectionInit::nominal();
            e.omega_g0_rad_s += Vector3::new(0.05 * k as f64, -0.1, 0.3 - 0.01 * k as f64);
            e.attitude_error_313_rad = [0.0, 0.01 * (k % 7) as f64, 0.002];
            e
        });
        let probes: [AngleProbe; L] = std::array::from_fn(|k| {
            let axis = if k % 2 == 0 {
                BetaAxis::Boom
            } else {
                BetaAxis::Principal
            };
            AngleProbe::new(&frames[k], Vector3::new(0.1 * (k % 3) as f64, 0.0, 1.0), axis)
        });
        let moments: [[f64; 3]; L] = std::array::from_fn(|k| {
            let m = frames[k].moments_kg_m2;
            [m.x, m.y, m.z]
        });
        let batch = run_rotational_batch_on::<L, SKIP>(
            kernel,
            moments,
            probes,
            std::array::from_fn(|k| inits[k].state7(&frames[k])),
            s.t_final_s,
            s.dt_s,
        );
        let bits = |r: &RunResult| {
            [
                r.kappa_max_deg.to_bits(),
                r.beta_max_deg.to_bits(),
                r.quat_norm_drift.to_bits(),
            ]
        };
        for k in 0..L {
            let one = run_rotational(
                &RotationalModel::new(moments[k], ZeroMoment),
                &probes[k],
                inits[k].state7(&frames[k]),
                &s,
            );
            assert_eq!(
                bits(&batch[k]),
                bits(&one),
                "{kernel}, {L} lanes, skip {SKIP}, lane {k}"
            );
        }
    }

    /// The batched hot loop is bit-identical to the scalar path on every kernel path
    /// this CPU supports, at every lane count a path uses.
    #[test]
    fn batch_equals_scalar_bit_for_bit() {
        use crate::dynamics::kernel::{AVX2_LANES, AVX512_LANES, BASELINE_LANES, Kernel};
        for kernel in Kernel::ALL {
            if !kernel.supported() {
                println!("skipped: CPU lacks {}", kernel.missing_features().join("+"));
                continue;
            }
            check_batch_equals_scalar::<4, false>(kernel);
            check_batch_equals_scalar::<4, true>(kernel);
            check_batch_equals_scalar::<BASELINE_LANES, true>(kernel);
            check_batch_equals_scalar::<AVX2_LANES, false>(kernel);
            check_batch_equals_scalar::<AVX512_LANES, false>(kernel);
            check_batch_equals_scalar::<16, true>(kernel);
        }
        // The plain entry point is the baseline path.
        let pf = cad();
        let i = [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z];
        let probe = AngleProbe::new(&pf, Vector3::z(), BetaAxis::Boom);
        let y0 = EjectionInit::nominal().state7(&pf);
        let a = run_rotational_batch([i; 2], [probe; 2], [y0; 2], 0.3, 0.001);
        let b = run_rotational_batch_on::<2, false>(Kernel::Baseline, [i; 2], [probe; 2], [y0; 2], 0.3, 0.001);
        assert_eq!(a, b);
    }

    /// Lanes where the batch's `+ 0.0` and the scalar path's `+ 0·(1/I)` differ (a
    /// negative moment: 0·(1/I) = −0; a zero moment: 0·∞ = NaN), with rates of −0, give
    /// the scalar path's κ, β and drift bit for bit on every kernel path, as does the
    /// physical lane beside them.
    #[test]
    fn a_batch_with_a_degenerate_moment_equals_the_scalar_path() {
        use crate::dynamics::kernel::Kernel;
        let pf = cad();
        let i = [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z];
        let moments = [[-i[0], i[1], i[2]], [0.0, i[1], i[2]], i];
        let probe = AngleProbe::new(&pf, Vector3::z(), BetaAxis::Boom);
        let mut y0 = EjectionInit::nominal().state7(&pf);
        (y0[0], y0[1]) = (-0.0, -0.0);
        let s = RunSettings {
            t_final_s: 0.05,
            dt_s: 0.001,
            method: Method::Rk4,
        };
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        for kernel in Kernel::ALL.into_iter().filter(|k| k.supported()) {
            let batch = run_rotational_batch_on::<3, false>(kernel, moments, [probe; 3], [y0; 3], s.t_final_s, s.dt_s);
            for (k, m) in moments.iter().enumerate() {
                let one = run_rotational(&RotationalModel::new(*m, ZeroMoment), &probe, y0, &s);
                assert!(
                    same(batch[k].kappa_max_deg, one.kappa_max_deg)
                        && same(batch[k].beta_max_deg, one.beta_max_deg)
                        && same(batch[k].quat_norm_drift, one.quat_norm_drift),
                    "{kernel}, lane {k}: {:?} against {one:?}",
                    batch[k]
                );
            }
        }
    }

    /// The CAD tensor with no dispersion cones ≈ 2.37° (Table 5.2 pointing row).
    #[test]
    fn cad_tensor_nominal_coning_is_thesis_anchor() {
        let pf = cad();
        let probe = AngleProbe::new(&pf, Vector3::z(), BetaAxis::Principal);
        let i = [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z];
        let r = run_rotational(
            &RotationalModel::new(i, ZeroMoment),
            &probe,
            EjectionInit::nominal().state7(&pf),
            &RunSettings::default(),
        );
        assert!((r.kappa_max_deg - 2.37).abs() < 0.05, "κ = {}", r.kappa_max_deg);
    }

    /// A run whose state goes non-finite reports NaN (counted, failing), never 0°.
    #[test]
    fn non_finite_run_is_nan_not_perfect() {
        let pf = cad();
        let probe = AngleProbe::new(&pf, Vector3::z(), BetaAxis::Principal);
        let i = [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z];
        let mut y0 = EjectionInit::nominal().state7(&pf);
        y0[1] = f64::NAN;
        let s = RunSettings {
            t_final_s: 0.1,
            dt_s: 0.01,
            method: Method::Rk4,
        };
        let one = run_rotational(&RotationalModel::new(i, ZeroMoment), &probe, y0, &s);
        assert!(one.kappa_max_deg.is_nan() && one.beta_max_deg.is_nan(), "{one:?}");
        let batch = run_rotational_batch(
            [i; 2],
            [probe, probe],
            [y0, EjectionInit::nominal().state7(&pf)],
            0.1,
            0.01,
        );
        assert!(batch[0].kappa_max_deg.is_nan());
        assert!(batch[1].kappa_max_deg.is_finite());
        // An infinite rate too.
        let mut y0 = EjectionInit::nominal().state7(&pf);
        y0[0] = f64::INFINITY;
        assert!(
            run_rotational(&RotationalModel::new(i, ZeroMoment), &probe, y0, &s)
                .kappa_max_deg
                .is_nan()
        );
    }
}
