//! Validation against the thesis (docs/validation.md): dynamics-engine cases (§4.2) and the
//! log-normal statistics (Eqs 5.1–5.3). Case names are part of the CLI contract.
//!
//! Every case compares the engine with an *external* reference: an analytic Kepler
//! orbit, a closed-form forced rigid body, or the thesis' printed numbers.

use crate::dynamics::integrator::{Method, propagate};
use crate::dynamics::kepler::OrbitalElements;
use crate::dynamics::{FullModel, MU_EARTH_M3_S2, MomentModel, RotationalModel, ZeroMoment};
use crate::inertia::{principal_frame, tensor_from_thesis_elements};
use crate::stats::lognormal_percentile;
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;

/// `validate --json`: the integrator used and every case.
#[derive(Debug, Serialize)]
pub struct ValidationView<'a> {
    pub integrator: &'static str,
    pub cases: &'a [Case],
}

/// One validation case: computed value beside the thesis', with the pass criterion.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    /// Fixed case name (docs/validation.md).
    pub name: String,
    /// Our value.
    pub value: f64,
    /// The thesis' value (or the centre of its stated range).
    pub thesis: f64,
    /// Unit of `value` and `thesis`.
    pub unit: String,
    /// Whether the pass criterion holds.
    pub pass: bool,
    /// The criterion, in words.
    pub criterion: String,
    /// Extra numbers (e.g. per-axis values), for the docs.
    pub detail: String,
}

fn case(name: &str, value: f64, thesis: f64, unit: &str, pass: bool, criterion: &str, detail: String) -> Case {
    Case {
        name: name.to_string(),
        value,
        thesis,
        unit: unit.to_string(),
        pass: pass && value.is_finite(),
        criterion: criterion.to_string(),
        detail,
    }
}

fn fmt_list(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>().join(", ")
}

/// Least-squares slope of log(err) against log(dt): the observed convergence order.
pub fn convergence_slope(dts: &[f64], errs: &[f64]) -> f64 {
    let x: Vec<f64> = dts.iter().map(|d| d.ln()).collect();
    let y: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// Errors of one orbit propagation against the analytic Kepler truth.
#[derive(Debug, Clone, Copy)]
pub struct OrbitErrors {
    /// Mean over the steps of |A − A_true| per inertial axis (m).
    pub position_mean_abs_m: [f64; 3],
    /// Mean over the steps of |v − v_true| per axis (m/s), v in P (= I when ω = 0).
    pub velocity_mean_abs_m_s: [f64; 3],
    /// RMS position error / RMS radius over the steps.
    pub position_rel_l2: f64,
}

/// Propagates the Table 4.1 orbit with the full 13-state model for `t_final_s` at
/// step `dt_s`, starting with body rates `omega_p0` (rad/s), identity attitude and
/// principal moments `moments`, and compares with the analytic orbit.
pub fn orbit_errors(method: Method, moments: [f64; 3], omega_p0: [f64; 3], t_final_s: f64, dt_s: f64) -> OrbitErrors {
    let el = OrbitalElements::thesis_table_4_1();
    let (r0, v0) = el.state_at(MU_EARTH_M3_S2, 0.0);
    let model = FullModel::new(1.0, moments, MU_EARTH_M3_S2, ZeroMoment);
    let y0 = [
        v0.x,
        v0.y,
        v0.z,
        r0.x,
        r0.y,
        r0.z,
        omega_p0[0],
        omega_p0[1],
        omega_p0[2],
        1.0,
        0.0,
        0.0,
        0.0,
    ];
    let mut pos = [0.0; 3];
    let mut vel = [0.0; 3];
    let (mut se2, mut sr2) = (0.0, 0.0);
    let mut n = 0usize;
    let rotating = omega_p0.iter().any(|w| *w != 0.0);
    propagate(method, &model, 0.0, y0, t_final_s, dt_s, |t, y| {
        if t == 0.0 {
            return;
        }
        let (rt, vt) = el.state_at(MU_EARTH_M3_S2, t);
        let a = Vector3::new(y[3], y[4], y[5]);
        for k in 0..3 {
            pos[k] += (a[k] - rt[k]).abs();
        }
        if !rotating {
            for k in 0..3 {
                vel[k] += (y[k] - vt[k]).abs();
            }
        }
        se2 += (a - rt).norm_squared();
        sr2 += rt.norm_squared();
        n += 1;
    });
    let nf = n.max(1) as f64;
    OrbitErrors {
        position_mean_abs_m: pos.map(|p| p / nf),
        velocity_mean_abs_m_s: vel.map(|v| v / nf),
        position_rel_l2: (se2 / sr2).sqrt(),
    }
}

/// Maximum |ω_axis − truth| for the forced body at rest (Eqs 4.14–4.18):
/// I = diag(0.1, 0.1, 0.12), M(t) = sin(2πt) about `axis` for 1 s.
pub fn moment_case_error(method: Method, axis: usize, dt_s: f64) -> f64 {
    struct SinMoment(usize);
    impl MomentModel for SinMoment {
        fn moment_p(&self, t: f64) -> [f64; 3] {
            let mut m = [0.0; 3];
            m[self.0] = (2.0 * PI * t).sin();
            m
        }
    }
    let i = [0.1, 0.1, 0.12];
    let model = RotationalModel::new(i, SinMoment(axis));
    let mut worst: f64 = 0.0;
    propagate(
        method,
        &model,
        0.0,
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        1.0,
        dt_s,
        |t, y| {
            let truth = (1.0 - (2.0 * PI * t).cos()) / (2.0 * PI * i[axis]);
            worst = worst.max((y[axis] - truth).abs());
        },
    );
    worst
}

/// Result of the cross-coupling case (Fig 4.8).
#[derive(Debug, Clone, Copy)]
pub struct CrossCoupling {
    /// Time of the first maximum of ωx (s), refined by a parabola through 3 samples.
    pub peak_time_s: f64,
    /// ωx > 0 just after the start.
    pub omega_x_rises: bool,
    /// ωy ≥ 0 throughout.
    pub omega_y_positive: bool,
    /// Max |ω − closed form| over the run (rad/s).
    pub closed_form_error: f64,
}

/// Ixx = Iyy = 0.1, Izz = 0.12, ω0 = (0, 0, 4π), Mx = 1 N·m, 2 s: closed form
/// ωx = A sin λt, ωy = A(1 − cos λt), A = M/(I1 λ), λ = (I3 − I1)/I1·ω3.
pub fn cross_coupling(method: Method, dt_s: f64) -> CrossCoupling {
    let (i1, i3, w3, m) = (0.1, 0.12, 4.0 * PI, 1.0);
    let lambda = (i3 - i1) / i1 * w3;
    let amp = m / (i1 * lambda);
    let model = RotationalModel::new([i1, i1, i3], crate::dynamics::ConstantMoment([m, 0.0, 0.0]));
    let mut samples: Vec<(f64, f64)> = Vec::new();
    let mut err: f64 = 0.0;
    let mut y_pos = true;
    propagate(
        method,
        &model,
        0.0,
        [0.0, 0.0, w3, 1.0, 0.0, 0.0, 0.0],
        2.0,
        dt_s,
        |t, y| {
            let wx = amp * (lambda * t).sin();
            let wy = amp * (1.0 - (lambda * t).cos());
            err = err.max((y[0] - wx).abs()).max((y[1] - wy).abs()).max((y[2] - w3).abs());
            y_pos &= y[1] >= -1e-12;
            samples.push((t, y[0]));
        },
    );
    let k = (1..samples.len() - 1)
        .find(|&k| samples[k].1 >= samples[k - 1].1 && samples[k].1 > samples[k + 1].1)
        .unwrap_or(samples.len() - 1);
    let peak = if k + 1 < samples.len() {
        let (y0, y1, y2) = (samples[k - 1].1, samples[k].1, samples[k + 1].1);
        let d = (y0 - y2) / (2.0 * (y0 - 2.0 * y1 + y2));
        samples[k].0 + d * dt_s
    } else {
        samples[k].0
    };
    CrossCoupling {
        peak_time_s: peak,
        omega_x_rises: samples.get(1).is_some_and(|s| s.1 > 0.0),
        omega_y_positive: y_pos,
        closed_form_error: err,
    }
}

/// The principal moments of the balanced code tensor (thesis appendix driver).
fn balanced_moments() -> [f64; 3] {
    let j = tensor_from_thesis_elements(0.010789, 0.010718, 0.013393, 2.67e-6, 2.67e-6, 2.67e-6);
    let pf = principal_frame(&j).expect("balanced code tensor is valid");
    [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z]
}

/// Runs every dynamics-engine and statistics case of docs/validation.md with `method`
/// (RK4 is the reference). `progress` is called after each group.
pub fn run_all(method: Method, progress: &(dyn Fn(&str) + Sync)) -> Vec<Case> {
    let period = OrbitalElements::thesis_table_4_1().period_s(MU_EARTH_M3_S2);
    let groups: Vec<Box<dyn Fn() -> Vec<Case> + Send + Sync>> = vec![
        Box::new(move || kepler_cases(method, period, progress)),
        Box::new(move || kepler_convergence_cases(method, period, progress)),
        Box::new(move || spin_orbit_cases(method, period, progress)),
        Box::new(move || moment_convergence_cases(method, progress)),
        Box::new(move || cross_coupling_cases(method, progress)),
        Box::new(lognormal_cases),
    ];
    let mut results: Vec<(usize, Vec<Case>)> = groups.par_iter().enumerate().map(|(k, g)| (k, g())).collect();
    results.sort_by_key(|(k, _)| *k);
    results.into_iter().flat_map(|(_, c)| c).collect()
}

/// Names of the axes, for case names.
const AXES: [&str; 3] = ["x", "y", "z"];

/// Kepler orbit, Table 4.2: position and velocity errors after one period.
fn kepler_cases(method: Method, period: f64, progress: &(dyn Fn(&str) + Sync)) -> Vec<Case> {
    let e = orbit_errors(method, [1.0, 1.0, 1.0], [0.0; 3], period, 2.0);
    let tp = [3.64e-6, 3.83e-6, 2.99e-6];
    let tv = [2.11e-9, 2.40e-9, 1.63e-9];
    let mut out = Vec::new();
    for k in 0..3 {
        let v = e.position_mean_abs_m[k];
        out.push(case(
            &format!("kepler-position-error-{}", AXES[k]),
            v,
            tp[k],
            "m",
            v / tp[k] <= 2.0 && tp[k] / v <= 2.0,
            "within a factor 2 of Table 4.2",
            format!("dt = 2 s, one period ({period:.1} s)"),
        ));
    }
    for k in 0..3 {
        let v = e.velocity_mean_abs_m_s[k];
        out.push(case(
            &format!("kepler-velocity-error-{}", AXES[k]),
            v,
            tv[k],
            "m/s",
            v / tv[k] <= 2.0 && tv[k] / v <= 2.0,
            "within a factor 2 of Table 4.2",
            format!("dt = 2 s, one period ({period:.1} s)"),
        ));
    }
    progress("kepler");
    out
}

/// Kepler orbit: the convergence order of the position error.
fn kepler_convergence_cases(method: Method, period: f64, progress: &(dyn Fn(&str) + Sync)) -> Vec<Case> {
    let dts = [2.0, 4.0, 8.0, 16.0];
    let errs: Vec<f64> = dts
        .par_iter()
        .map(|&dt| orbit_errors(method, [1.0; 3], [0.0; 3], period, dt).position_rel_l2)
        .collect();
    let s = convergence_slope(&dts, &errs);
    progress("kepler convergence");
    vec![case(
        "kepler-convergence-order",
        s,
        4.0,
        "",
        (3.9..=4.1).contains(&s),
        "slope in 3.9–4.1 (thesis 3.98–4.01)",
        format!("dt = 2, 4, 8, 16 s; relative L2 errors {}", fmt_list(&errs)),
    )]
}

/// Spinning body on the same orbit, Table 4.3.
fn spin_orbit_cases(method: Method, period: f64, progress: &(dyn Fn(&str) + Sync)) -> Vec<Case> {
    let w = [2.0 * PI * 0.5, 2.0 * PI * 2.0, 2.0 * PI * 1.0];
    let dts = [0.001, 0.002, 0.004, 0.008, 0.016];
    let runs: Vec<OrbitErrors> = dts
        .par_iter()
        .map(|&dt| orbit_errors(method, balanced_moments(), w, period / 10.0, dt))
        .collect();
    let tp = [0.255, 5.25, 3.65];
    let mut out = Vec::new();
    for k in 0..3 {
        let v = runs[0].position_mean_abs_m[k];
        out.push(case(
            &format!("spin-orbit-position-error-{}", AXES[k]),
            v,
            tp[k],
            "m",
            (0.1..=20.0).contains(&v),
            "between 0.1 and 20 m",
            format!(
                "ω0 = 2π(0.5, 2, 1) rad/s, dt = 1 ms, first tenth of the orbit ({:.1} s)",
                period / 10.0
            ),
        ));
    }
    let errs: Vec<f64> = runs.iter().map(|r| r.position_rel_l2).collect();
    let s = convergence_slope(&dts, &errs);
    out.push(case(
        "spin-orbit-convergence-order",
        s,
        4.0,
        "",
        (3.7..=4.2).contains(&s),
        "slope in 3.7–4.2 (thesis 3.79–4.13)",
        format!("dt = 1, 2, 4, 8, 16 ms; relative L2 errors {}", fmt_list(&errs)),
    ));
    progress("spin-orbit");
    out
}

/// Forced body at rest, Eqs 4.14–4.18 / Fig 4.7: the convergence order per axis.
fn moment_convergence_cases(method: Method, progress: &(dyn Fn(&str) + Sync)) -> Vec<Case> {
    let dts = [0.001, 0.002, 0.004, 0.008];
    let slopes: Vec<f64> = (0..3)
        .map(|axis| {
            let errs: Vec<f64> = dts.iter().map(|&dt| moment_case_error(method, axis, dt)).collect();
            convergence_slope(&dts, &errs)
        })
        .collect();
    let worst = slopes
        .iter()
        .copied()
        .max_by(|a, b| (a - 4.0).abs().total_cmp(&(b - 4.0).abs()))
        .unwrap_or(f64::NAN);
    progress("moment");
    vec![case(
        "moment-convergence-order",
        worst,
        4.0,
        "",
        slopes.iter().all(|s| (3.9..=4.1).contains(s)),
        "slope in 3.9–4.1 for each axis (value: the axis farthest from 4)",
        format!("x {:.4}, y {:.4}, z {:.4}", slopes[0], slopes[1], slopes[2]),
    )]
}

/// Cross-coupling, Fig 4.8.
fn cross_coupling_cases(method: Method, progress: &(dyn Fn(&str) + Sync)) -> Vec<Case> {
    let c = cross_coupling(method, 0.001);
    progress("cross-coupling");
    vec![case(
        "cross-coupling",
        c.peak_time_s,
        0.625,
        "s",
        c.omega_x_rises && c.omega_y_positive && (c.peak_time_s - 0.625).abs() <= 0.02 && c.closed_form_error < 1e-9,
        "ωx rises, ωy > 0, ωx peaks at 0.625 ± 0.02 s, closed form to 1e-9 rad/s",
        format!(
            "ωx rises: {}, ωy ≥ 0: {}, max |ω − closed form| = {:.2e} rad/s",
            c.omega_x_rises, c.omega_y_positive, c.closed_form_error
        ),
    )]
}

/// Log-normal statistics, Eqs 5.1–5.3.
fn lognormal_cases() -> Vec<Case> {
    let mut out = Vec::new();
    for (name, m, s, t95, t997) in [
        ("lognormal-table-5-1", 10.67, 5.91, 21.90, 38.70),
        ("lognormal-table-5-3", 4.00, 1.94, 7.70, 12.70),
    ] {
        let p95 = lognormal_percentile(m, s, 0.95);
        let p997 = lognormal_percentile(m, s, 0.997);
        out.push(case(
            name,
            p997,
            t997,
            "deg",
            (p95 - t95).abs() <= 0.1 && (p997 - t997).abs() <= 0.1,
            "95 % and 99.7 % within 0.1 of the thesis (value: 99.7 %)",
            format!("mean {m}, std {s}: p95 {p95:.3} (thesis {t95}), p99.7 {p997:.3} (thesis {t997})"),
        ));
    }
    out
}

/// Thesis Monte Carlo results (docs/validation.md): coning mean, std; B-field mean, std.
pub const THESIS_MC: [(&str, [f64; 4]); 6] = [
    ("thesis-baseline", [10.67, 5.91, 12.76, 7.26]),
    ("thesis-isolation-mass", [10.93, 6.03, 12.87, 7.32]),
    ("thesis-isolation-rates", [2.82, 0.31, 3.83, 0.60]),
    ("thesis-isolation-pointing", [2.37, 0.00, 3.24, 0.58]),
    ("thesis-balanced-1pct", [4.00, 1.94, 4.85, 2.54]),
    ("thesis-balanced-halfpct", [2.16, 0.96, 2.71, 1.28]),
];

/// The Monte Carlo cases: each shipped scenario, `runs` runs with `seed`.
///
/// Coning mean and std must lie within 10 % of the thesis (std within 0.05° where
/// the thesis' is 0). The B-field cases compare the thesis with the same study
/// replayed with the MATLAB driver's initial attitude (`attitude_init =
/// "thesis-code"`); the physically consistent value (docs/conventions.md) is in `detail`, and
/// docs/validation.md explains the difference. B-field replays pass within 15 %,
/// except the two isolation studies with the fixed CAD tensor (rates, pointing), whose
/// thesis values hinge on the eigenvector signs LAPACK returned: informative only.
pub fn monte_carlo_cases(runs: u64, seed: u64) -> Vec<Case> {
    use crate::montecarlo::scenario::{AttitudeInit, builtin};
    use crate::montecarlo::{Study, StudyStats};
    let mut out = Vec::new();
    for (name, t) in THESIS_MC {
        let Some(sc) = builtin(name) else { continue };
        let stats = StudyStats::from_records(&Study::from_scenario(&sc).run_range(seed, 0..runs, &|_| {}));
        let mut replay = sc.clone();
        replay.ejection.attitude_init = AttitudeInit::ThesisCode;
        let rs = StudyStats::from_records(&Study::from_scenario(&replay).run_range(seed, 0..runs, &|_| {}));
        let within = |v: f64, t: f64, rel: f64| {
            if t == 0.0 {
                v.abs() <= 0.05
            } else {
                (v / t - 1.0).abs() <= rel
            }
        };
        let crit = "within 10 % of the thesis (0.05° where the thesis has 0)";
        out.push(case(
            &format!("{name}-coning-mean"),
            stats.coning_deg.mean,
            t[0],
            "deg",
            within(stats.coning_deg.mean, t[0], 0.10),
            crit,
            format!("{runs} runs, seed {seed}"),
        ));
        out.push(case(
            &format!("{name}-coning-std"),
            stats.coning_deg.std,
            t[1],
            "deg",
            within(stats.coning_deg.std, t[1], 0.10),
            crit,
            format!("{runs} runs, seed {seed}"),
        ));
        // NOTE: the two isolation studies without mass dispersion use the exact CAD
        // tensor, whose MATLAB attitude depends on the eigenvector signs LAPACK returns.
        let informative = matches!(name, "thesis-isolation-pointing" | "thesis-isolation-rates");
        for (k, (label, ours, replayed)) in [
            ("mean", stats.b_field_deg.mean, rs.b_field_deg.mean),
            ("std", stats.b_field_deg.std, rs.b_field_deg.std),
        ]
        .into_iter()
        .enumerate()
        {
            out.push(case(
                &format!("{name}-b-field-{label}-thesis-code"),
                replayed,
                t[2 + k],
                "deg",
                informative || within(replayed, t[2 + k], 0.15),
                if informative {
                    "informative (depends on LAPACK eigenvector signs)"
                } else {
                    "thesis-code attitude replay within 15 % of the thesis"
                },
                format!("physically consistent attitude (docs/conventions.md): {ours:.3}°"),
            ));
        }
    }
    out
}

/// The fixed case names of docs/validation.md, in output order.
pub const CASE_NAMES: [&str; 15] = [
    "kepler-position-error-x",
    "kepler-position-error-y",
    "kepler-position-error-z",
    "kepler-velocity-error-x",
    "kepler-velocity-error-y",
    "kepler-velocity-error-z",
    "kepler-convergence-order",
    "spin-orbit-position-error-x",
    "spin-orbit-position-error-y",
    "spin-orbit-position-error-z",
    "spin-orbit-convergence-order",
    "moment-convergence-order",
    "cross-coupling",
    "lognormal-table-5-1",
    "lognormal-table-5-3",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convergence_slope_of_power_law() {
        let dts = [1.0, 2.0, 4.0];
        let errs: Vec<f64> = dts.iter().map(|d: &f64| 3.0 * d.powi(4)).collect();
        assert!((convergence_slope(&dts, &errs) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn val_moment_convergence_order() {
        for axis in 0..3 {
            let dts = [0.001, 0.002, 0.004, 0.008];
            let errs: Vec<f64> = dts.iter().map(|&dt| moment_case_error(Method::Rk4, axis, dt)).collect();
            let s = convergence_slope(&dts, &errs);
            assert!((3.9..=4.1).contains(&s), "axis {axis}: slope {s}");
        }
    }

    #[test]
    fn val_cross_coupling() {
        let c = cross_coupling(Method::Rk4, 0.001);
        assert!(c.omega_x_rises && c.omega_y_positive);
        assert!((c.peak_time_s - 0.625).abs() <= 0.02, "{}", c.peak_time_s);
        assert!(c.closed_form_error < 1e-9, "{}", c.closed_form_error);
    }

    #[test]
    fn val_kepler_errors_and_order() {
        let el = OrbitalElements::thesis_table_4_1();
        let p = el.period_s(MU_EARTH_M3_S2);
        let e = orbit_errors(Method::Rk4, [1.0; 3], [0.0; 3], p, 2.0);
        let tp = [3.64e-6, 3.83e-6, 2.99e-6];
        let tv = [2.11e-9, 2.40e-9, 1.63e-9];
        for k in 0..3 {
            let r = e.position_mean_abs_m[k] / tp[k];
            assert!(
                (0.5..=2.0).contains(&r),
                "position axis {k}: {} m",
                e.position_mean_abs_m[k]
            );
            let r = e.velocity_mean_abs_m_s[k] / tv[k];
            assert!(
                (0.5..=2.0).contains(&r),
                "velocity axis {k}: {} m/s",
                e.velocity_mean_abs_m_s[k]
            );
        }
        let dts = [2.0, 4.0, 8.0, 16.0];
        let errs: Vec<f64> = dts
            .iter()
            .map(|&dt| orbit_errors(Method::Rk4, [1.0; 3], [0.0; 3], p, dt).position_rel_l2)
            .collect();
        let s = convergence_slope(&dts, &errs);
        assert!((3.9..=4.1).contains(&s), "slope {s}");
    }

    #[test]
    fn val_spin_orbit_errors_and_order() {
        let p = OrbitalElements::thesis_table_4_1().period_s(MU_EARTH_M3_S2);
        let w = [2.0 * PI * 0.5, 2.0 * PI * 2.0, 2.0 * PI * 1.0];
        let dts = [0.002, 0.004, 0.008, 0.016];
        // NOTE: a fiftieth of the orbit (not the tenth of the CLI case) keeps the test
        // fast; the errors scale with the duration, the order does not.
        let runs: Vec<OrbitErrors> = dts
            .iter()
            .map(|&dt| orbit_errors(Method::Rk4, balanced_moments(), w, p / 50.0, dt))
            .collect();
        let s = convergence_slope(&dts, &runs.iter().map(|r| r.position_rel_l2).collect::<Vec<_>>());
        assert!((3.7..=4.2).contains(&s), "slope {s}");
        assert!(runs[0].position_mean_abs_m.iter().all(|e| *e > 0.0 && *e < 20.0));
    }

    #[test]
    fn alternative_integrators_converge_at_their_order_on_cross_coupling() {
        // NOTE: the forced-body case is pure quadrature, where RK5's weights are Boole's
        // rule (order 6) and hit round-off; the coupled case shows the true order.
        for m in Method::ALL {
            let dts = [0.01, 0.02, 0.04];
            let errs: Vec<f64> = dts.iter().map(|&dt| cross_coupling(m, dt).closed_form_error).collect();
            let s = convergence_slope(&dts, &errs);
            assert!((s - m.order() as f64).abs() < 0.3, "{}: {s}", m.name());
        }
    }
}
