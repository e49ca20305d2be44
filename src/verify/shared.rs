//! The inputs both sessions share (V4 in the module docs of `verify`) and the
//! cross-covariance they give.

use super::*;
use crate::measure::tensor::InputId;

/// An input the two sessions share (indices into each [`Measurement::inputs`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SharedInput {
    pub name: String,
    pub before_index: usize,
    pub after_index: usize,
}

/// The inputs the two sessions share (module docs, "Shared errors").
pub fn shared_inputs(bs: &Session, bm: &Measurement, as_: &Session, am: &Measurement) -> Vec<SharedInput> {
    // NOTE: a relative 1e-12 decides "the same number": identical readings give
    // bit-identical means unless reordered, which moves only the last few ulps.
    let same = |i: usize, j: usize| {
        let (a, b) = (&bm.inputs[i], &am.inputs[j]);
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * x.abs().max(y.abs());
        close(a.value, b.value) && close(a.u, b.u)
    };
    let index = |m: &Measurement, id: &InputId| m.inputs.iter().position(|x| x.id == *id);
    let mut out = Vec::new();
    let mut pair = |nb: InputId, na: InputId, label: String| {
        if let (Some(i), Some(j)) = (index(bm, &nb), index(am, &na))
            && same(i, j)
            && !out.iter().any(|s: &SharedInput| s.before_index == i)
        {
            out.push(SharedInput {
                name: label,
                before_index: i,
                after_index: j,
            });
        }
    };
    match (&bs.stiffness, &as_.stiffness) {
        (
            Stiffness::Calibrated {
                empty_set: eb,
                loaded_set: lb,
                ..
            },
            Stiffness::Calibrated {
                empty_set: ea,
                loaded_set: la,
                ..
            },
        ) => {
            pair(
                InputId::CalibrationBody,
                InputId::CalibrationBody,
                "calibration body MOI I_c (same certificate)".into(),
            );
            pair(
                InputId::Period(eb.clone()),
                InputId::Period(ea.clone()),
                format!("calibration set {eb} (same readings)"),
            );
            pair(
                InputId::Period(lb.clone()),
                InputId::Period(la.clone()),
                format!("calibration set {lb} (same readings)"),
            );
        }
        (Stiffness::Given { .. }, Stiffness::Given { .. }) => {
            pair(
                InputId::Stiffness,
                InputId::Stiffness,
                "table stiffness k (same calibration)".into(),
            );
        }
        _ => {}
    }
    for fb in &bs.fixtures {
        if let Some(fa) = as_.fixtures.iter().find(|f| f.name == fb.name) {
            pair(
                InputId::Period(fb.tare_set.clone()),
                InputId::Period(fa.tare_set.clone()),
                format!("fixture {} tare (same readings)", fb.name),
            );
        }
    }
    out
}

/// Cov(y_A, y_B), 10 × 10, from the shared inputs (V4).
pub fn cross_covariance(bm: &Measurement, am: &Measurement, shared: &[SharedInput]) -> DMatrix<f64> {
    let (sb, sa) = (bm.state_jacobian(), am.state_jacobian());
    let mut c = DMatrix::zeros(N_ENTRIES, N_ENTRIES);
    for p in shared {
        for q in shared {
            let cov = bm.input_covariance[(p.before_index, q.before_index)];
            if cov != 0.0 {
                c += sa.column(p.after_index) * sb.column(q.before_index).transpose() * cov;
            }
        }
    }
    c
}
