//! Uncertainty-aware prediction of a configuration's mass properties (docs/balancing.md):
//! the measurement covariance, each weight's mass tolerance and each hole's position
//! tolerance, propagated linearly (GUM) through the exact update.

use super::design::{HoleOption, Problem};
use super::update::MassProperties;
use crate::inertia::{elements, tensor_from_elements};
use crate::measure::uncertainty::propagate_linear;
use nalgebra::{DMatrix, DVector, Vector3};

/// Predicted state (Ixx, Iyy, Izz, Pxy, Pxz, Pyz, mass, com x, y, z) and covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub mean: DVector<f64>,
    pub covariance: DMatrix<f64>,
}

impl Prediction {
    /// Standard uncertainties of the ten entries.
    pub fn u(&self) -> Vec<f64> {
        (0..10).map(|i| self.covariance[(i, i)].max(0.0).sqrt()).collect()
    }
}

/// The measured state as mass properties.
pub fn state_to_props(x: &DVector<f64>) -> MassProperties {
    MassProperties {
        mass_kg: x[6],
        com_g_m: Vector3::new(x[7], x[8], x[9]),
        tensor_kg_m2: tensor_from_elements(&[x[0], x[1], x[2], x[3], x[4], x[5]]),
    }
}

fn props_to_state(p: &MassProperties) -> DVector<f64> {
    let e = elements(&p.tensor_kg_m2);
    DVector::from_vec(vec![
        e[0],
        e[1],
        e[2],
        e[3],
        e[4],
        e[5],
        p.mass_kg,
        p.com_g_m.x,
        p.com_g_m.y,
        p.com_g_m.z,
    ])
}

/// Predicts the state after applying `choice`, from the measured state (`mean`,
/// `cov`, 10 entries). Inputs besides the measured state: for every changed hole, the
/// mass of the part removed and of the part installed (catalogue tolerance) and the
/// hole position (3 coordinates, the hole's position tolerance).
pub fn predict(
    problem: &Problem,
    opts: &[Vec<HoleOption>],
    choice: &[usize],
    mean: &DVector<f64>,
    cov: &DMatrix<f64>,
) -> Prediction {
    let hw = problem.hw;
    // (hole, removed part, installed part) for every changed hole.
    let changes: Vec<(usize, Option<usize>, Option<usize>)> = choice
        .iter()
        .enumerate()
        .filter(|(h, c)| opts[*h][**c].changed)
        .map(|(h, &c)| (h, problem.installed[h], opts[h][c].part))
        .collect();
    let mut x: Vec<f64> = mean.iter().copied().collect();
    let mut var: Vec<f64> = Vec::new();
    for &(h, old, new) in &changes {
        for p in [old, new] {
            x.push(p.map_or(0.0, |p| hw.parts[p].mass_kg));
            var.push(p.map_or(0.0, |p| hw.parts[p].mass_u_kg.powi(2)));
        }
        let pos = hw.holes[h].position_g_m;
        x.extend([pos.x, pos.y, pos.z]);
        var.extend([hw.holes[h].position_u_m.powi(2); 3]);
    }
    let n = x.len();
    let mut c = DMatrix::zeros(n, n);
    for i in 0..10 {
        for j in 0..10 {
            c[(i, j)] = cov[(i, j)];
        }
    }
    for (k, v) in var.iter().enumerate() {
        c[(10 + k, 10 + k)] = *v;
    }
    let nch = changes.len();
    let f = move |x: &DVector<f64>| -> DVector<f64> {
        let base = state_to_props(&x.rows(0, 10).into_owned());
        let masses: Vec<(f64, Vector3<f64>)> = (0..nch)
            .map(|k| {
                let o = 10 + 5 * k;
                (x[o + 1] - x[o], Vector3::new(x[o + 2], x[o + 3], x[o + 4]))
            })
            .collect();
        props_to_state(&base.with_masses(&masses))
    };
    let lin = propagate_linear(&f, &DVector::from_vec(x), &c);
    Prediction {
        mean: lin.value,
        covariance: lin.covariance,
    }
}
