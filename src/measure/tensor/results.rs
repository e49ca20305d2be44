//! What `measure` derives from the solved tensor: the χ² of redundant orientations,
//! the axis-alignment warning, the CAD fusion, physical margins, per-orientation
//! results, the Monte Carlo check, principal properties and the budget.

use super::*;

/// The χ² of the residuals against their own covariance (src/measure/consistency.rs),
/// with a warning naming the most discrepant orientation when they are inconsistent.
pub(super) fn consistency(
    session: &Session,
    model: &Model,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
    resid: &DVector<f64>,
    path: &str,
    warnings: &mut Vec<String>,
) -> Option<Chi2> {
    let dof = model.axes.len().saturating_sub(model.determination.rank);
    if dof == 0 {
        return None;
    }
    let lin_r = propagate_linear(&|x| model.residuals(x), x, &pooled_period_covariance(session, cov));
    let c = chi2(resid, &lin_r.covariance, dof)?;
    if c.inconsistent() {
        let w = &c.worst;
        warnings.push(format!(
            "{path}: the {} orientations are inconsistent: χ² = {:.2} for {} degrees of freedom (p = {:.2e}); the largest standardised residual is orientation \"{}\": {:.3e} kg·m², {:.1} times its u — usually a mounting tilt, a wrong axis in the session, or a reading typed into the wrong set",
            model.axes.len(),
            c.value,
            c.dof,
            c.p,
            session.orientations[w.orientation].name,
            w.residual_kg_m2,
            w.standardised,
        ));
    }
    Some(c)
}

/// The input covariance with every single-period set's u(T̄)² taken from the pooled
/// scatter of all such sets, max(s_p, timer_u)²/n, s_p² = Σ(n − 1)s² / Σ(n − 1).
///
/// NOTE: each set's own max(s, timer_u)/√n rests on n − 1 = 9 degrees of freedom and
/// its floor overstates u on average, which skews the test towards "consistent" (mean
/// χ² ≈ 0.9·dof on example-like sessions); pooled over ~100 degrees of freedom the
/// variances are nearly exact and χ² follows its distribution (docs/measurement.md).
pub(super) fn pooled_period_covariance(session: &Session, cov: &DMatrix<f64>) -> DMatrix<f64> {
    let single = || session.sets.values().filter(|st| !st.from_timestamps && st.n >= 2);
    let dof: usize = single().map(|st| st.n - 1).sum();
    if dof == 0 {
        return cov.clone();
    }
    let pooled_s = (single().map(|st| (st.n - 1) as f64 * st.std_s.powi(2)).sum::<f64>() / dof as f64).sqrt();
    let sigma_s = pooled_s.max(session.timer_u_s);
    let mut out = cov.clone();
    for (i, st) in session.sets.values().enumerate() {
        if !st.from_timestamps && st.n >= 2 {
            out[(i, i)] = sigma_s * sigma_s / st.n as f64;
        }
    }
    out
}

/// A warning when some orientation has no `axis_u_deg`: the size of the POIs' u with
/// 0.1° on those orientations, against the u without.
pub(super) fn axis_alignment_warning(
    session: &Session,
    tensor_u: &[f64; 6],
    determined: &[bool; 6],
    path: &str,
) -> Option<String> {
    let missing: Vec<&str> = session
        .orientations
        .iter()
        .filter(|o| o.axis_u_rad.is_none())
        .map(|o| o.name.as_str())
        .collect();
    if missing.is_empty() {
        return None;
    }
    // NOTE: 0.1° is the accuracy of a good fixture (docs/measurement.md, "Axis alignment").
    let with = tensor_u_with_axis_u(session, 0.1f64.to_radians())?;
    let pois: Vec<String> = (3..6)
        .filter(|&i| determined[i])
        .map(|i| {
            format!(
                "u({}) {:.2e} instead of {:.2e} kg·m² (×{:.2})",
                ELEMENT_NAMES[i],
                with[i],
                tensor_u[i],
                with[i] / tensor_u[i]
            )
        })
        .collect();
    Some(format!(
        "{path}: no `axis_u_deg` for orientation(s) {}: axis alignment is left out of the uncertainty; at 0.1° (a good fixture) this session would give {} — give `axis_u_deg` on each [[fixture]] (or [[orientation]])",
        missing.join(", "),
        if pois.is_empty() {
            "larger u".to_string()
        } else {
            pois.join(", ")
        },
    ))
}

/// The tensor's linear u with `u_rad` on every orientation without an `axis_u_deg`.
pub(super) fn tensor_u_with_axis_u(session: &Session, u_rad: f64) -> Option<[f64; 6]> {
    let mut s = session.clone();
    for o in s.orientations.iter_mut().filter(|o| o.axis_u_rad.is_none()) {
        o.axis_u_rad = Some(u_rad);
    }
    s.prior = None;
    let path = String::new();
    let (mut model, condition) = compile_model(&s, &path).ok()?;
    let (x, cov, _) = input_vector(&s, &model);
    weight_least_squares(&mut model, &x, &cov, condition, &path).ok()?;
    let lin = propagate_tensor(&model, &x, &cov, &path).ok()?;
    let u = lin.u();
    Some(std::array::from_fn(|i| u[i]))
}

/// The ten-entry state (tensor, mass, CoM): as measured, and fused with the CAD prior
/// when the session uses one.
pub(super) struct FusedState {
    /// Jacobian (10 × n) of the measured state with respect to the inputs.
    pub(super) s_meas: DMatrix<f64>,
    /// The state the measurement reports: fused, or as measured.
    pub(super) mean: DVector<f64>,
    pub(super) covariance: DMatrix<f64>,
    pub(super) fusion: Option<Fusion>,
    pub(super) prior_summary: Option<PriorSummary>,
}

/// The measured state and, with a prior, its fusion and the side-by-side summary.
pub(super) fn fused_state(
    session: &Session,
    model: &Model,
    lin: &Linear,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
    path: &str,
) -> Result<FusedState, MeasureError> {
    let s_meas = measured_state_jacobian(&lin.jacobian);
    let mut mean_meas: Vec<f64> = lin.value.iter().take(6).copied().collect();
    mean_meas.extend_from_slice(&[
        x[model.idx_mass()],
        x[model.idx_com()],
        x[model.idx_com() + 1],
        x[model.idx_com() + 2],
    ]);
    let mean_meas = DVector::from_vec(mean_meas);
    let cov_meas = &s_meas * cov * s_meas.transpose();
    let fusion = match &session.prior {
        Some(p) if p.fuses_any() => Some(fuse(&mean_meas, &cov_meas, p).map_err(|source| MeasureError::Fusion {
            path: path.to_string(),
            source,
        })?),
        _ => None,
    };
    let (mean, covariance) = match &fusion {
        Some(f) => (f.mean.clone(), f.covariance.clone()),
        None => (mean_meas.clone(), cov_meas.clone()),
    };
    // A partial measurement has no values for its undetermined elements to compare
    // (check_partial says so).
    let prior_summary = session
        .prior
        .as_ref()
        .filter(|_| model.determination.full())
        .map(|p| crate::measure::prior::summarize(p, &mean_meas, &cov_meas, &mean, &covariance));
    Ok(FusedState {
        s_meas,
        mean,
        covariance,
        fusion,
        prior_summary,
    })
}

/// A warning for every entry where the measurement and the CAD prior disagree.
pub(super) fn prior_warnings(ps: &PriorSummary, path: &str) -> Vec<String> {
    ps.rows
        .iter()
        .filter(|r| ps.flagged.contains(&r.quantity))
        .map(|r| {
            format!(
                "{path}: {}: measured {:.4e} ± {:.1e} and CAD {:.4e} ± {:.1e} disagree, E_n = {:+.1} (|E_n| > {EN_FLAG}): a likely measurement or model error (a POI sign, a wrong fixture, a part missing in CAD){}",
                r.quantity,
                r.measured,
                r.measured_u,
                r.cad.unwrap_or(f64::NAN),
                r.cad_u.unwrap_or(f64::NAN),
                r.en.unwrap_or(f64::NAN),
                if r.used { " — and it was fused: remove it from prior.use until resolved" } else { "" }
            )
        })
        .collect()
}

/// Physical consistency with uncertainty: the binding triangle inequality of the
/// measured tensor and of the fused one (`fused`: its elements and covariance),
/// against K_PHYSICAL times its u. Violated beyond that is an error; within it, a
/// warning.
pub(super) fn physical_margins(
    e_meas: &[f64; 6],
    cov_meas: &DMatrix<f64>,
    fused: Option<(&[f64; 6], &DMatrix<f64>)>,
    path: &str,
    warnings: &mut Vec<String>,
) -> Result<Vec<(String, TriangleMargin)>, MeasureError> {
    let mut physical = Vec::new();
    let margin_m = triangle_margin(e_meas, cov_meas);
    let margin_f = fused.and_then(|(e, c)| triangle_margin(e, c));
    let unphysical = |which: &str, t: &TriangleMargin| MeasureError::Unphysical {
        path: path.to_string(),
        which: which.to_string(),
        inequality: t.inequality.clone(),
        shortfall: -t.margin_kg_m2,
        u: t.u_kg_m2,
        z: -t.z(),
        k: K_PHYSICAL,
    };
    if let Some(t) = &margin_m {
        match t.verdict() {
            Verdict::Violated => return Err(unphysical("measured", t)),
            Verdict::WithinUncertainty => {
                let rescued = margin_f.as_ref().is_some_and(|f| f.verdict() == Verdict::Physical);
                warnings.push(format!(
                    "{path}: the measured tensor violates the triangle inequality {} by {:.2e} kg·m², within {K_PHYSICAL} standard uncertainties ({:.1} u, u = {:.2e} kg·m²){}",
                    t.inequality,
                    -t.margin_kg_m2,
                    -t.z(),
                    t.u_kg_m2,
                    if rescued {
                        ": the fused tensor is physical only thanks to the CAD prior"
                    } else {
                        ": accepted as measurement scatter"
                    }
                ));
            }
            Verdict::Physical => {}
        }
        physical.push(("measured".to_string(), t.clone()));
    }
    if let Some(t) = &margin_f {
        match t.verdict() {
            Verdict::Violated => return Err(unphysical("fused (measurement + CAD prior)", t)),
            Verdict::WithinUncertainty => warnings.push(format!(
                "{path}: the fused tensor violates the triangle inequality {} by {:.2e} kg·m², within {K_PHYSICAL} standard uncertainties ({:.1} u)",
                t.inequality,
                -t.margin_kg_m2,
                -t.z()
            )),
            Verdict::Physical => {}
        }
        physical.push(("fused".to_string(), t.clone()));
    }
    Ok(physical)
}

/// Each orientation's MOIs: about the shaft, the parallel-axis term, about the CoM with
/// its u, and the least-squares residual.
pub(super) fn orientation_results(
    session: &Session,
    model: &Model,
    om: &[(f64, f64)],
    i_cm: &DVector<f64>,
    lin_o: &Linear,
    resid: &DVector<f64>,
) -> Vec<OrientationResult> {
    let u = lin_o.u();
    (0..model.axes.len())
        .map(|o| OrientationResult {
            name: session.orientations[o].name.clone(),
            axis_g: model.axes[o].into(),
            about_shaft_kg_m2: om[o].0,
            parallel_axis_kg_m2: om[o].1,
            about_com_kg_m2: i_cm[o],
            u_kg_m2: u[o],
            residual_kg_m2: -resid[o],
        })
        .collect()
}

/// The table stiffness and each fixture's tare MOI, with their uncertainties.
pub(super) fn stiffness_and_tares(
    session: &Session,
    model: &Model,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
) -> (Uncertain, Vec<(String, Uncertain)>) {
    let k_lin = propagate_linear(&|x| DVector::from_vec(vec![model.stiffness(x)]), x, cov);
    let setups = session
        .fixtures
        .iter()
        .enumerate()
        .map(|(fi, f)| {
            let l = propagate_linear(
                &|x| {
                    let t = x[model.fixture_tare[fi]];
                    DVector::from_vec(vec![model.stiffness(x) * t * t / FOUR_PI2])
                },
                x,
                cov,
            );
            (
                f.name.clone(),
                Uncertain {
                    value: l.value[0],
                    u: l.u()[0],
                },
            )
        })
        .collect();
    let k = Uncertain {
        value: k_lin.value[0],
        u: k_lin.u()[0],
    };
    (k, setups)
}

/// The empty table's MOI with its uncertainty: only a session that calibrates has an
/// empty-table period set.
pub(super) fn empty_table(model: &Model, x: &DVector<f64>, cov: &DMatrix<f64>) -> Option<Uncertain> {
    let (e, _) = model.cal_sets.filter(|_| model.calibrated)?;
    let l = propagate_linear(
        &|x| DVector::from_vec(vec![model.stiffness(x) * x[e] * x[e] / FOUR_PI2]),
        x,
        cov,
    );
    Some(Uncertain {
        value: l.value[0],
        u: l.u()[0],
    })
}

/// Monte Carlo propagation of the ten-entry state (none below two draws).
///
/// With a prior each draw is fused with a draw of the prior,
/// x_f = G x + K (p + Σ_p^½ z), whose mean and covariance are those of the linear
/// fusion (src/measure/prior.rs).
pub(super) fn monte_carlo(
    model: &Model,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
    fusion: Option<&Fusion>,
    opts: &MeasureOptions,
) -> Option<MonteCarlo> {
    if opts.mc_draws <= 1 {
        return None;
    }
    let state = |x: &DVector<f64>| {
        let t = model.tensor(x);
        let (im, ic) = (model.idx_mass(), model.idx_com());
        DVector::from_iterator(10, t.iter().copied().chain([x[im], x[ic], x[ic + 1], x[ic + 2]]))
    };
    let mut rng = crate::random::run_rng(opts.seed, 0x6d65_6173);
    let raw = propagate_mc(&state, x, cov, opts.mc_draws, &mut rng);
    let Some(f) = fusion else {
        return Some(raw);
    };
    use rand::RngExt;
    let up: Vec<f64> = (0..f.p.len()).map(|i| f.prior_covariance[(i, i)].sqrt()).collect();
    let fused: Vec<DVector<f64>> = raw
        .samples
        .iter()
        .map(|s| {
            let pd = DVector::from_iterator(
                f.p.len(),
                (0..f.p.len()).map(|i| f.p[i] + up[i] * rng.sample::<f64, _>(rand_distr::StandardNormal)),
            );
            &f.g * s + &f.k * pd
        })
        .collect();
    Some(summarize(fused))
}

/// A warning for every element whose Monte Carlo and linear u differ by more than 10 %.
pub(super) fn mc_linear_warnings(m: &MonteCarlo, tensor_u: &[f64; 6], determined: &[bool; 6]) -> Vec<String> {
    (0..6)
        .filter(|&i| determined[i])
        .filter_map(|i| {
            let r = m.std[i] / tensor_u[i];
            ((r - 1.0).abs() > 0.10).then(|| {
                format!(
                    "{}: Monte Carlo and linear uncertainty disagree by {:+.0} % (u = {:.3e} vs {:.3e} kg·m²): the model is nonlinear at this uncertainty",
                    ELEMENT_NAMES[i],
                    (r - 1.0) * 100.0,
                    m.std[i],
                    tensor_u[i]
                )
            })
        })
        .collect()
}

/// Principal moments and axes, tilt, inertia ratios and Ixx − Iyy, each with its u
/// propagated from the tensor covariance (the tilt's by Monte Carlo when there is one);
/// warns when z is not the major axis.
pub(super) fn principal_properties(
    e: &[f64; 6],
    cov6: &DMatrix<f64>,
    mc: Option<&MonteCarlo>,
    path: &str,
    warnings: &mut Vec<String>,
) -> Result<Principal, MeasureError> {
    let ev = DVector::from_row_slice(e);
    let d_lin = propagate_linear(&derived, &ev, cov6);
    let d_mc: Option<MonteCarlo> = mc.map(|m| summarize(m.samples.iter().map(derived).collect()));
    let du = d_lin.u();
    let pf = principal_frame(&tensor_from_elements(e)).map_err(|err| not_physical(path, e, err))?;
    let tilt_u = d_mc.as_ref().map_or(du[3], |m| m.std[3]);
    let principal = Principal {
        moments: [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z],
        moments_u: [du[0], du[1], du[2]],
        tilt_deg: Uncertain {
            value: pf.tilt_deg(),
            u: tilt_u,
        },
        ratio_zz_xx: Uncertain {
            value: e[2] / e[0],
            u: du[4],
        },
        ratio_zz_yy: Uncertain {
            value: e[2] / e[1],
            u: du[5],
        },
        ixx_minus_iyy_kg_m2: Uncertain {
            value: e[0] - e[1],
            u: du[6],
        },
        axes_g: std::array::from_fn(|c| std::array::from_fn(|r| pf.c[(r, c)])),
    };
    if crate::inertia::spin_axis_kind(&pf) != crate::inertia::SpinAxisKind::Major {
        warnings.push(format!(
            "{path}: Izz is not the largest principal moment ({:?}): spin about z is unstable (minor or intermediate axis)",
            principal.moments
        ));
    }
    Ok(principal)
}

/// Radii of gyration √(I/M) outside which a measured body is not plausible for a torsion
/// pendulum: 2 mm and 3 m.
///
/// NOTE: the example payload (3.4 kg) has 0.0625 m from its largest moment, a 1000 kg
/// satellite (the largest mass a session accepts) ≈ 0.7 m. Its calibration inertia
/// entered in kg·cm² (×10⁴) gives 6.25 m, in g·cm² (×10⁷) 198 m. A check this coarse
/// misses factors of 10–1000 (a stiffness in N·cm/rad gives 0.63 m, in N·mm/rad 1.98 m),
/// and one entered ×10⁻⁴ too small leaves a tensor that is refused as not physical.
pub const GYRATION_RADIUS_M: std::ops::RangeInclusive<f64> = 2e-3..=3.0;

/// A warning when the principal moments and the mass give a radius of gyration outside
/// [`GYRATION_RADIUS_M`]: the scale of every moment comes from the stiffness, so it names
/// where the scale is set (the calibration body's inertia or the given stiffness).
pub(super) fn gyration_warning(
    moments_kg_m2: &[f64; 3],
    mass_kg: f64,
    session: &Session,
    path: &str,
) -> Option<String> {
    let largest = moments_kg_m2.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let radius_m = (largest / mass_kg).sqrt();
    if !radius_m.is_finite() || GYRATION_RADIUS_M.contains(&radius_m) {
        return None;
    }
    let (scale, units) = match &session.stiffness {
        Stiffness::Calibrated { inertia_kg_m2, .. } => (
            format!(
                "table.calibration.inertia_kg_m2 = {}",
                crate::format::value_text(*inertia_kg_m2)
            ),
            "kg·m², not kg·cm² or g·cm²",
        ),
        Stiffness::Given { k_nm_per_rad, .. } => (
            format!(
                "table.stiffness_nm_per_rad = {}",
                crate::format::value_text(*k_nm_per_rad)
            ),
            "N·m/rad, not N·cm/rad or N·mm/rad",
        ),
    };
    Some(format!(
        "{path}: the largest principal moment {largest:.4e} kg·m² and the mass {mass_kg:.4} kg give a radius of \
         gyration of {radius_m:.3e} m, outside {} to {} m for a body on a torsion pendulum: every moment takes its \
         scale from {scale}; check its units ({units})",
        GYRATION_RADIUS_M.start(),
        GYRATION_RADIUS_M.end(),
    ))
}

/// Which POIs the measurement resolves (|P| ≥ 2u), with a warning for each it does not.
// NOTE: 2u is the ~95 % coverage of a Gaussian: below it the sign is not known.
pub(super) fn resolved_pois(
    e: &[f64; 6],
    tensor_u: &[f64; 6],
    determined: &[bool; 6],
    warnings: &mut Vec<String>,
) -> [bool; 3] {
    let poi_resolved: [bool; 3] = std::array::from_fn(|i| determined[3 + i] && e[3 + i].abs() >= 2.0 * tensor_u[3 + i]);
    for i in 0..3 {
        if determined[3 + i] && !poi_resolved[i] {
            warnings.push(format!(
                "{} = {:.2e} ± {:.2e} kg·m² is not resolved (|P| < 2u): the measurement cannot tell its sign",
                ELEMENT_NAMES[3 + i],
                e[3 + i],
                tensor_u[3 + i]
            ));
        }
    }
    poi_resolved
}

/// Budget: share of each element's variance from each input (of the fused elements
/// with a prior: Jacobian G·S, plus the prior's K Σ_p Kᵀ as one row).
pub(super) fn budget(
    inputs: &[Input],
    lin: &Linear,
    fusion: Option<&Fusion>,
    s_meas: &DMatrix<f64>,
    cov6: &DMatrix<f64>,
) -> Vec<BudgetRow> {
    let jf = match fusion {
        Some(f) => (&f.g * s_meas).rows(0, 6).into_owned(),
        None => lin.jacobian.clone(),
    };
    let share_of = |i: usize, var: f64| {
        let v = cov6[(i, i)];
        if v > 0.0 { var / v } else { 0.0 }
    };
    let rows: Vec<BudgetRow> = inputs
        .iter()
        .enumerate()
        .map(|(k, inp)| BudgetRow {
            input: inp.id.budget_row(),
            share: std::array::from_fn(|i| share_of(i, (jf[(i, k)] * inp.u).powi(2))),
        })
        .collect();
    let mut budget = merge_tilt_rows(rows);
    if let Some(f) = fusion {
        let kp = &f.k * &f.prior_covariance * f.k.transpose();
        budget.push(BudgetRow {
            input: "CAD prior".into(),
            share: std::array::from_fn(|i| share_of(i, kp[(i, i)])),
        });
    }
    budget
}

/// The budget with the rows of one name summed: both tilt angles of an orientation in
/// one row, "axis alignment [O]" ([`InputId::budget_row`]).
pub(super) fn merge_tilt_rows(rows: Vec<BudgetRow>) -> Vec<BudgetRow> {
    let mut out: Vec<BudgetRow> = Vec::with_capacity(rows.len());
    for r in rows {
        match out.iter_mut().find(|o| o.input == r.input) {
            Some(o) => (0..6).for_each(|i| o.share[i] += r.share[i]),
            None => out.push(r),
        }
    }
    out
}

/// The Monte Carlo summary of the six tensor elements.
pub(super) fn mc_summary(m: &MonteCarlo, determined: &[bool; 6]) -> McSummary {
    let mask = |i: usize, v: f64| if determined[i] { v } else { f64::NAN };
    McSummary {
        draws: m.draws,
        value: std::array::from_fn(|i| mask(i, m.mean[i])),
        u: std::array::from_fn(|i| mask(i, m.std[i])),
        interval95: std::array::from_fn(|i| [mask(i, m.interval95[i].0), mask(i, m.interval95[i].1)]),
    }
}
