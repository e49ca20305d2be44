//! The least-squares steps of `measure`: the model's inputs, the shaft moments, the
//! weighted solve and its linear propagation, and the physical checks of the result.

use super::*;

/// A partial measurement (the axes do not determine all six elements): each
/// determined MOI must be positive, a prior cannot be fused, and a warning says what is
/// determined and, where that is not a set of elements, which combinations.
pub(super) fn check_partial(
    session: &Session,
    det: &Determination,
    e: &[f64; 6],
    path: &str,
    warnings: &mut Vec<String>,
) -> Result<(), MeasureError> {
    if let Some(i) = (0..3).find(|&i| det.determined[i] && e[i] <= 0.0) {
        return Err(not_physical(
            path,
            e,
            InertiaError::NotPositiveDefinite { min_moment_kg_m2: e[i] },
        ));
    }
    if session.prior.as_ref().is_some_and(|p| p.fuses_any()) {
        return Err(MeasureError::PartialPrior {
            path: path.to_string(),
            missing: det.missing().join(", "),
        });
    }
    let present = det.present();
    let mut text = format!(
        "{path}: partial measurement: the {} orientation(s) determine {} of the six tensor elements ({}); {} not determined",
        session.orientations.len(),
        present.len(),
        if present.is_empty() {
            "none".to_string()
        } else {
            present.join(", ")
        },
        det.missing().join(", "),
    );
    if !det.combinations.is_empty() {
        let combos: Vec<String> = det.combinations.iter().map(combination_text).collect();
        text.push_str(&format!(
            "; they also determine the combination(s) {} (kg·m²), which are not tensor elements",
            combos.join(", ")
        ));
    }
    text.push_str("; principal axes and inertia ratios need the full tensor");
    if session.prior.is_some() {
        text.push_str(", and the [prior] is compared only with a full tensor (not compared)");
    }
    warnings.push(text);
    Ok(())
}

/// The position of a set in the input vector (the sets by name come first).
pub(super) fn set_position(set_index: &[String], s: &str) -> usize {
    set_index.iter().position(|x| x == s).unwrap_or(0)
}

/// The input layout and the unweighted least-squares design of a session, with the
/// design's condition number; refuses a calibration whose loaded period is not longer
/// than the empty one and axes that do not determine the six elements.
pub(super) fn compile_model(session: &Session, path: &str) -> Result<(Model, f64), MeasureError> {
    let set_index: Vec<String> = session.sets.keys().cloned().collect();
    let pos = |s: &str| set_position(&set_index, s);
    let (calibrated, cal_sets, k_value, k_u) = match &session.stiffness {
        Stiffness::Given { k_nm_per_rad, u } => (false, None, *k_nm_per_rad, *u),
        Stiffness::Calibrated {
            inertia_kg_m2,
            inertia_u_kg_m2,
            empty_set,
            loaded_set,
        } => {
            let (te, tl) = (session.sets[empty_set].mean_s, session.sets[loaded_set].mean_s);
            if tl <= te {
                return Err(MeasureError::Calibration {
                    path: path.to_string(),
                    empty: empty_set.clone(),
                    empty_s: te,
                    loaded: loaded_set.clone(),
                    loaded_s: tl,
                });
            }
            (
                true,
                Some((pos(empty_set), pos(loaded_set))),
                *inertia_kg_m2,
                *inertia_u_kg_m2,
            )
        }
    };
    let axes: Vec<Vector3<f64>> = session.orientations.iter().map(|o| o.axis_g).collect();
    let no = axes.len();
    let a = DMatrix::from_fn(no, 6, |r, c| design_row(&axes[r])[c]);
    let sv = a.clone().svd(false, false).singular_values;
    let condition = sv.max() / sv.min().max(f64::MIN_POSITIVE);
    let determination = determination(&axes);
    let mut n_tilt = 0;
    let tilts = session
        .orientations
        .iter()
        .map(|o| {
            o.axis_u_rad.map(|u| {
                let t = Tilt::new(&o.axis_g, set_index.len() + n_tilt, u);
                n_tilt += 2;
                t
            })
        })
        .collect();
    let model = Model {
        calibrated,
        cal_sets,
        k_input: Uncertain { value: k_value, u: k_u },
        tare_of_orientation: session.orientations.iter().map(|o| o.fixture).collect(),
        body_set: session.orientations.iter().map(|o| pos(&o.name)).collect(),
        fixture_tare: session.fixtures.iter().map(|f| pos(&f.tare_set)).collect(),
        axes,
        through: session.orientations.iter().map(|o| o.through_g_m).collect(),
        tilts,
        n_tilt,
        n_sets: set_index.len(),
        determination,
        ls: DMatrix::zeros(6, no),
        a,
        weights: DVector::from_element(no, 1.0),
    };
    Ok((model, condition))
}

/// The input vector x, its covariance and the named inputs: the mean period of every
/// set (by name), the stiffness or calibration body, the mass and the CoM (its 3×3
/// covariance kept).
pub(super) fn input_vector(session: &Session, model: &Model) -> (DVector<f64>, DMatrix<f64>, Vec<Input>) {
    let n = model.idx_com() + 3;
    let mut x = vec![0.0; n];
    let mut cov = DMatrix::zeros(n, n);
    let mut inputs = Vec::new();
    for (i, (s, st)) in session.sets.iter().enumerate() {
        x[i] = st.mean_s;
        cov[(i, i)] = st.u_mean_s.powi(2);
        inputs.push(Input {
            id: InputId::Period(s.clone()),
            value: x[i],
            u: st.u_mean_s,
        });
    }
    for (o, t) in session.orientations.iter().zip(&model.tilts) {
        let Some(t) = t else { continue };
        for j in 0..2 {
            cov[(t.index + j, t.index + j)] = t.u_rad * t.u_rad;
            inputs.push(Input {
                id: InputId::AxisTilt {
                    orientation: o.name.clone(),
                    angle: j as u8,
                },
                value: 0.0,
                u: t.u_rad,
            });
        }
    }
    let k = model.k_input;
    let n_sets = model.idx_k();
    x[n_sets] = k.value;
    cov[(n_sets, n_sets)] = k.u * k.u;
    inputs.push(Input {
        id: if model.calibrated {
            InputId::CalibrationBody
        } else {
            InputId::Stiffness
        },
        value: k.value,
        u: k.u,
    });
    x[n_sets + 1] = session.mass_kg;
    cov[(n_sets + 1, n_sets + 1)] = session.mass_u_kg.powi(2);
    inputs.push(Input {
        id: InputId::Mass,
        value: session.mass_kg,
        u: session.mass_u_kg,
    });
    for i in 0..3 {
        x[n_sets + 2 + i] = session.com.value_g_m[i];
        for j in 0..3 {
            cov[(n_sets + 2 + i, n_sets + 2 + j)] = session.com.covariance_m2[(i, j)];
        }
        inputs.push(Input {
            id: InputId::Com(i),
            value: session.com.value_g_m[i],
            u: session.com.covariance_m2[(i, i)].max(0.0).sqrt(),
        });
    }
    (DVector::from_vec(x), cov, inputs)
}

/// Refuses an orientation whose MOI about the shaft is not positive (its period not
/// longer than its fixture's tare).
pub(super) fn check_shaft_moments(session: &Session, om: &[(f64, f64)], path: &str) -> Result<(), MeasureError> {
    for (o, (i_shaft, _)) in om.iter().enumerate() {
        if *i_shaft <= 0.0 {
            let or = &session.orientations[o];
            let tare = &session.fixtures[or.fixture].tare_set;
            return Err(MeasureError::NonPositive {
                path: path.to_string(),
                orientation: or.name.clone(),
                value: *i_shaft,
                tare: tare.clone(),
                tare_s: session.sets[tare].mean_s,
                body_s: session.sets[&or.name].mean_s,
            });
        }
    }
    Ok(())
}

/// Sets the model's least-squares weights and operator; returns the linear propagation
/// of the about-CoM MOIs the weights come from.
// NOTE: weights are 1/u² of each about-CoM MOI (linear, correlations ignored for the
// weights only; the covariance of the tensor keeps them).
pub(super) fn weight_least_squares(
    model: &mut Model,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
    condition: f64,
    path: &str,
) -> Result<Linear, MeasureError> {
    let lin_o = propagate_linear(&|x| model.about_com(x), x, cov);
    let no = model.axes.len();
    let w = DVector::from_iterator(no, lin_o.u().iter().map(|u| 1.0 / u.max(1e-30).powi(2)));
    model.ls = least_squares_operator(&model.a, &w, &model.determination).ok_or(MeasureError::DependentAxes {
        path: path.to_string(),
        condition,
    })?;
    model.weights = w;
    Ok(lin_o)
}

/// The tensor's linear (GUM) propagation; refuses an overflowed one, which would print
/// as "± 0" and pass.
pub(super) fn propagate_tensor(
    model: &Model,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
    path: &str,
) -> Result<Linear, MeasureError> {
    let lin: Linear = propagate_linear(&|x| model.tensor(x), x, cov);
    if !(lin.covariance.iter().all(|v| v.is_finite()) && cov.iter().all(|v| v.is_finite())) {
        return Err(MeasureError::NonFiniteCovariance { path: path.to_string() });
    }
    Ok(lin)
}

/// The error of a tensor that is not a physical body.
pub(super) fn not_physical(path: &str, e: &[f64; 6], err: InertiaError) -> MeasureError {
    MeasureError::NotPhysical {
        path: path.to_string(),
        elements: e.iter().map(|v| format!("{v:.4e}")).collect::<Vec<_>>().join(", "),
        reason: err.to_string(),
    }
}

/// Positive definiteness and finiteness are hard checks; the triangle inequality is
/// tested against its uncertainty in [`physical_margins`] (src/measure/physical.rs).
pub(super) fn check_hard_physical(e: &[f64; 6], path: &str) -> Result<(), MeasureError> {
    match check_physical(&tensor_from_elements(e)) {
        Ok(_) | Err(InertiaError::Triangle { .. }) => Ok(()),
        Err(err) => Err(not_physical(path, e, err)),
    }
}
