//! Batches of L runs in SIMD lanes (AVX-512, AVX2, or the portable path): the same
//! equations as `run_rotational`, lane by lane.

use super::*;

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
/// NOTE: `SKIP` pays on the baseline path only, where division and square root are 2
/// lanes wide; at AVX2 and AVX-512 width the skipped work costs less than the test for
/// it (docs/performance.md, "Kernel paths", which names the kernel it was measured on).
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
pub(super) fn batch_avx512<const L: usize, const SKIP: bool>(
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
pub(super) fn batch_avx2<const L: usize, const SKIP: bool>(
    moments_kg_m2: [[f64; 3]; L],
    probes: [AngleProbe; L],
    y0: [[f64; 7]; L],
    t_final_s: f64,
    dt_s: f64,
) -> [RunResult; L] {
    batch_body::<L, SKIP>(moments_kg_m2, probes, y0, t_final_s, dt_s)
}

/// Per-lane constants of a batch, `[component][lane]`.
pub(super) struct BatchConsts<const L: usize> {
    /// (I2 − I3)/I1 etc.
    pub(super) gyro: [[f64; L]; 3],
    /// Principal moments I (kg·m²) for H = I∘ω.
    pub(super) mom: [[f64; L]; 3],
    /// Boom axis in P.
    pub(super) boom: [[f64; L]; 3],
    /// The β form's coefficients ([`BetaForm::q`]).
    pub(super) beta: [[f64; L]; 10],
}

impl<const L: usize> BatchConsts<L> {
    /// cᵀẑ·H, |H|², aᵀR(e)b and |e|² of lane `l`: the expressions of
    /// [`AngleProbe::cos_kappa`] and [`AngleProbe::cos_beta`] before their divisions.
    #[inline(always)]
    pub(super) fn parts(&self, y: &[[f64; L]; 7], l: usize) -> [f64; 4] {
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
pub(super) struct BatchMinima<const L: usize> {
    pub(super) ck: [f64; L],
    pub(super) cb: [f64; L],
    pub(super) drift: [f64; L],
}

/// ω̇ and 2ė of every lane: the expressions of `rot_derivative` with M = 0, the
/// quaternion rows without their ½ (folded into their steps in `batch_body`).
#[inline(always)]
pub(super) fn batch_deriv<const L: usize>(g: &[[f64; L]; 3], y: &[[f64; L]; 7]) -> [[f64; L]; 7] {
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
pub(super) fn batch_observe<const L: usize>(c: &BatchConsts<L>, y: &[[f64; L]; 7], m: &mut BatchMinima<L>) {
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
pub(super) fn batch_observe_skip<const L: usize>(c: &BatchConsts<L>, y: &[[f64; L]; 7], m: &mut BatchMinima<L>) {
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
pub(super) fn batch_body<const L: usize, const SKIP: bool>(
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
