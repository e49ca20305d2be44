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
