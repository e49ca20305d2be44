//! Explicit Runge–Kutta integrators, stored as Butcher tables.
//!
//! The reference method is the classic 4th-order Runge–Kutta (Kutta 1901), which is
//! what the thesis' MATLAB function `rk45` actually implements (thesis §4.2). The
//! others are alternatives validated against the same cases (`spinbal validate`).
//!
//! A fixed-step propagation from t0 to t_final takes steps of `dt` and shortens the
//! last one so the run ends exactly at t_final.

use serde::{Deserialize, Serialize};

/// A first-order ODE system ẏ = f(t, y) with an N-dimensional state.
pub trait OdeSystem<const N: usize> {
    /// The derivative f(t, y).
    fn derivative(&self, t: f64, y: &[f64; N]) -> [f64; N];
}

/// An explicit Runge–Kutta method as a Butcher table with `S` stages.
#[derive(Debug, Clone, Copy)]
pub struct ButcherTableau<const S: usize> {
    /// Name, as used in scenario files.
    pub name: &'static str,
    /// Order of accuracy.
    pub order: u32,
    /// Where the coefficients come from.
    pub source: &'static str,
    /// Strictly lower-triangular stage matrix.
    pub a: [[f64; S]; S],
    /// Weights.
    pub b: [f64; S],
    /// Nodes.
    pub c: [f64; S],
}

/// Classic RK4 (Kutta 1901; Hairer, Nørsett & Wanner, *Solving ODEs I*, Table 1.2).
pub const RK4: ButcherTableau<4> = ButcherTableau {
    name: "rk4",
    order: 4,
    source: "Kutta (1901); thesis MATLAB rk45.m",
    a: [
        [0.0, 0.0, 0.0, 0.0],
        [0.5, 0.0, 0.0, 0.0],
        [0.0, 0.5, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ],
    b: [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    c: [0.0, 0.5, 0.5, 1.0],
};

/// Kutta's 3/8 rule, 4th order (Hairer, Nørsett & Wanner, Table 1.2).
pub const RK38: ButcherTableau<4> = ButcherTableau {
    name: "rk38",
    order: 4,
    source: "Kutta (1901) 3/8 rule",
    a: [
        [0.0, 0.0, 0.0, 0.0],
        [1.0 / 3.0, 0.0, 0.0, 0.0],
        [-1.0 / 3.0, 1.0, 0.0, 0.0],
        [1.0, -1.0, 1.0, 0.0],
    ],
    b: [1.0 / 8.0, 3.0 / 8.0, 3.0 / 8.0, 1.0 / 8.0],
    c: [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0],
};

/// Butcher's 6-stage 5th-order method (Butcher, *Numerical Methods for ODEs*, 2008, §236).
pub const RK5_BUTCHER: ButcherTableau<6> = ButcherTableau {
    name: "rk5",
    order: 5,
    source: "Butcher (2008) 6-stage order-5 method",
    a: [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.25, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.125, 0.125, 0.0, 0.0, 0.0, 0.0],
        [0.0, -0.5, 1.0, 0.0, 0.0, 0.0],
        [3.0 / 16.0, 0.0, 0.0, 9.0 / 16.0, 0.0, 0.0],
        [-3.0 / 7.0, 2.0 / 7.0, 12.0 / 7.0, -12.0 / 7.0, 8.0 / 7.0, 0.0],
    ],
    b: [7.0 / 90.0, 0.0, 32.0 / 90.0, 12.0 / 90.0, 32.0 / 90.0, 7.0 / 90.0],
    c: [0.0, 0.25, 0.25, 0.5, 0.75, 1.0],
};

/// The integrators a scenario may choose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Classic RK4: the thesis reference.
    #[default]
    Rk4,
    /// Kutta's 3/8 rule (4th order).
    Rk38,
    /// Butcher's 5th-order method.
    Rk5,
}

impl Method {
    /// All methods, for validation loops.
    pub const ALL: [Method; 3] = [Method::Rk4, Method::Rk38, Method::Rk5];

    /// The scenario-file name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk4 => RK4.name,
            Method::Rk38 => RK38.name,
            Method::Rk5 => RK5_BUTCHER.name,
        }
    }

    /// The method's order of accuracy.
    pub fn order(self) -> u32 {
        match self {
            Method::Rk4 => RK4.order,
            Method::Rk38 => RK38.order,
            Method::Rk5 => RK5_BUTCHER.order,
        }
    }
}

/// One explicit Runge–Kutta step of size `h` from (t, y).
#[inline(always)]
pub fn rk_step<const N: usize, const S: usize, F: OdeSystem<N>>(
    tab: &ButcherTableau<S>,
    sys: &F,
    t: f64,
    y: &[f64; N],
    h: f64,
) -> [f64; N] {
    let mut k = [[0.0; N]; S];
    for s in 0..S {
        let mut ys = *y;
        for (j, kj) in k.iter().enumerate().take(s) {
            let a = tab.a[s][j];
            if a != 0.0 {
                for n in 0..N {
                    ys[n] += h * a * kj[n];
                }
            }
        }
        k[s] = sys.derivative(t + tab.c[s] * h, &ys);
    }
    let mut out = *y;
    for (s, ks) in k.iter().enumerate() {
        let b = tab.b[s];
        if b != 0.0 {
            for n in 0..N {
                out[n] += h * b * ks[n];
            }
        }
    }
    out
}

/// Classic RK4 step written out by hand: the Monte Carlo hot loop.
///
/// NOTE: arithmetically the same scheme as `rk_step(&RK4, …)`; it groups the final
/// update as h/6·(k1 + 2k2 + 2k3 + k4) like the thesis' `rk45.m`, so results agree with
/// the table-driven step to rounding (tested below), not bit for bit. Every y + c·k is
/// one fused multiply-add, as in the batched kernel (docs/performance.md, "Fused
/// multiply-adds on every path").
#[inline(always)]
pub fn rk4_step<const N: usize, F: OdeSystem<N>>(sys: &F, t: f64, y: &[f64; N], h: f64) -> [f64; N] {
    let hh = 0.5 * h;
    let k1 = sys.derivative(t, y);
    let mut tmp = [0.0; N];
    for n in 0..N {
        tmp[n] = hh.mul_add(k1[n], y[n]);
    }
    let k2 = sys.derivative(t + hh, &tmp);
    for n in 0..N {
        tmp[n] = hh.mul_add(k2[n], y[n]);
    }
    let k3 = sys.derivative(t + hh, &tmp);
    for n in 0..N {
        tmp[n] = h.mul_add(k3[n], y[n]);
    }
    let k4 = sys.derivative(t + h, &tmp);
    let h6 = h / 6.0;
    let mut out = [0.0; N];
    for n in 0..N {
        out[n] = h6.mul_add(2.0f64.mul_add(k2[n] + k3[n], k1[n]) + k4[n], y[n]);
    }
    out
}

/// Number of steps to go from `t0` to `t_final` with nominal step `dt`; the last is
/// shortened when `dt` does not divide the interval.
///
/// NOTE: a remainder below 1e-9·dt is treated as round-off, not as an extra step.
pub fn step_count(t0: f64, t_final: f64, dt: f64) -> usize {
    let span = (t_final - t0) / dt;
    let n = span.floor();
    if span - n > 1e-9 {
        n as usize + 1
    } else {
        n.max(0.0) as usize
    }
}

/// Propagates `y0` from `t0` to `t_final` with fixed step `dt` (last step shortened),
/// calling `observe(t, &y)` at t0 and after every step. Returns the final state.
///
/// NOTE: compiled twice and chosen at run time, like the batched kernel: on an x86-64
/// CPU with FMA the copy with `fma` enabled runs each `mul_add` of the step and of the
/// model as one instruction, and of `observe` too where the closure is
/// `#[inline(always)]` (`run_extremes`, `trace_rotational`); the plain copy calls
/// compiler-builtins' `fma` for each, which is much slower (docs/performance.md, "Fused
/// multiply-adds on every path"). Both round every fused
/// operation once, so they give the same bits (test
/// `both_copies_of_propagate_give_the_same_bits`).
pub fn propagate<const N: usize, F: OdeSystem<N>>(
    method: Method,
    sys: &F,
    t0: f64,
    y0: [f64; N],
    t_final: f64,
    dt: f64,
    observe: impl FnMut(f64, &[f64; N]),
) -> [f64; N] {
    #[cfg(target_arch = "x86_64")]
    if fma_copy_runs() {
        // SAFETY: `fma_copy_runs` has just checked the CPU for "fma" and "avx"; the copy
        // enables "fma", which implies AVX and SSE3 to SSE4.2 (which every AVX CPU has).
        return unsafe { propagate_fma(method, sys, t0, y0, t_final, dt, observe) };
    }
    propagate_body(method, sys, t0, y0, t_final, dt, observe)
}

/// Whether [`propagate`] takes its FMA copy on this CPU.
#[cfg(target_arch = "x86_64")]
fn fma_copy_runs() -> bool {
    std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx")
}

/// [`propagate`] compiled with FMA instructions.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
fn propagate_fma<const N: usize, F: OdeSystem<N>>(
    method: Method,
    sys: &F,
    t0: f64,
    y0: [f64; N],
    t_final: f64,
    dt: f64,
    observe: impl FnMut(f64, &[f64; N]),
) -> [f64; N] {
    propagate_body(method, sys, t0, y0, t_final, dt, observe)
}

/// The propagation loop; `#[inline(always)]` so each copy of [`propagate`] compiles its
/// own instance, with the steps and the model's derivative inlined into it (and
/// `observe` where the closure is `#[inline(always)]`).
#[inline(always)]
fn propagate_body<const N: usize, F: OdeSystem<N>>(
    method: Method,
    sys: &F,
    t0: f64,
    y0: [f64; N],
    t_final: f64,
    dt: f64,
    mut observe: impl FnMut(f64, &[f64; N]),
) -> [f64; N] {
    let n = step_count(t0, t_final, dt);
    let mut y = y0;
    observe(t0, &y);
    for k in 0..n {
        // NOTE: t from the step index, not by accumulation, so t_k carries no drift.
        let t = t0 + k as f64 * dt;
        let h = if k + 1 == n { t_final - t } else { dt };
        y = match method {
            Method::Rk4 => rk4_step(sys, t, &y, h),
            Method::Rk38 => rk_step(&RK38, sys, t, &y, h),
            Method::Rk5 => rk_step(&RK5_BUTCHER, sys, t, &y, h),
        };
        observe(t + h, &y);
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The FMA copy of `propagate` and the plain one (which calls `fma`) give the same
    /// bits, for every method, on the full 13-state model with its κ/β sampling.
    #[test]
    fn both_copies_of_propagate_give_the_same_bits() {
        #[cfg(target_arch = "x86_64")]
        if fma_copy_runs() {
            check_both_copies();
            return;
        }
        println!("skipped: propagate has an FMA copy only on x86-64 CPUs with fma");
    }

    #[cfg(target_arch = "x86_64")]
    fn check_both_copies() {
        use crate::dynamics::eom::{FullModel, ZeroMoment};
        let model = FullModel::new(3.4, [0.011, 0.012, 0.019], 3.986e14, ZeroMoment);
        let y0 = [
            50.0, 0.3, -0.2, 6.9e6, 1.0e3, -2.0e3, 0.05, -0.03, 12.566, 0.9, 0.1, -0.2, 0.37,
        ];
        for m in Method::ALL {
            let run = |fused: bool| {
                let mut seen = Vec::new();
                let observe = |t: f64, y: &[f64; 13]| seen.push((t.to_bits(), y.map(f64::to_bits)));
                let end = if fused {
                    // SAFETY: the caller checked `fma_copy_runs`.
                    unsafe { propagate_fma(m, &model, 0.0, y0, 0.5, 0.001, observe) }
                } else {
                    propagate_body(m, &model, 0.0, y0, 0.5, 0.001, observe)
                };
                (end.map(f64::to_bits), seen)
            };
            let (a, b) = (run(true), run(false));
            assert_eq!(a.0, b.0, "{}: final state", m.name());
            assert!(a.1 == b.1, "{}: the observed states differ", m.name());
        }
    }

    /// ẏ = λ y.
    struct Exp(f64);
    impl OdeSystem<1> for Exp {
        fn derivative(&self, _t: f64, y: &[f64; 1]) -> [f64; 1] {
            [self.0 * y[0]]
        }
    }

    /// Harmonic oscillator ẍ = −x.
    struct Sho;
    impl OdeSystem<2> for Sho {
        fn derivative(&self, _t: f64, y: &[f64; 2]) -> [f64; 2] {
            [y[1], -y[0]]
        }
    }

    #[test]
    fn tableaus_are_consistent() {
        fn check<const S: usize>(t: &ButcherTableau<S>) {
            let sb: f64 = t.b.iter().sum();
            assert!((sb - 1.0).abs() < 1e-15, "{}", t.name);
            for s in 0..S {
                let row: f64 = t.a[s].iter().sum();
                assert!((row - t.c[s]).abs() < 1e-15, "{} row {s}", t.name);
                for j in s..S {
                    assert_eq!(t.a[s][j], 0.0);
                }
            }
        }
        check(&RK4);
        check(&RK38);
        check(&RK5_BUTCHER);
    }

    #[test]
    fn hand_written_rk4_equals_table_rk4_to_rounding() {
        let y0 = [1.0, 0.3];
        let a = rk4_step(&Sho, 0.0, &y0, 0.1);
        let b = rk_step(&RK4, &Sho, 0.0, &y0, 0.1);
        for n in 0..2 {
            assert!((a[n] - b[n]).abs() < 1e-15);
        }
    }

    #[test]
    fn convergence_orders_on_harmonic_oscillator() {
        for m in Method::ALL {
            let err = |dt: f64| {
                let y = propagate(m, &Sho, 0.0, [1.0, 0.0], 10.0, dt, |_, _| {});
                ((y[0] - 10f64.cos()).powi(2) + (y[1] + 10f64.sin()).powi(2)).sqrt()
            };
            let slope = (err(0.1) / err(0.05)).log2();
            assert!((slope - m.order() as f64).abs() < 0.15, "{}: slope {slope}", m.name());
        }
    }

    #[test]
    fn last_step_is_shortened_to_land_on_t_final() {
        let mut last_t = 0.0;
        let mut calls = 0;
        let y = propagate(Method::Rk4, &Exp(1.0), 0.0, [1.0], 1.0, 0.3, |t, _| {
            last_t = t;
            calls += 1;
        });
        assert_eq!(last_t, 1.0);
        assert_eq!(calls, 5); // t = 0, .3, .6, .9, 1.0
        assert!((y[0] - 1f64.exp()).abs() < 1e-3);
        assert_eq!(step_count(0.0, 5.0, 0.001), 5000);
        assert_eq!(step_count(0.0, 1.0, 0.3), 4);
        assert_eq!(step_count(0.0, 0.0, 0.1), 0);
    }
}
