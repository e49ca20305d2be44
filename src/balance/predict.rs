//! Uncertainty-aware prediction of a configuration's mass properties (docs/balancing.md):
//! the measurement covariance, each weight's mass tolerance and each hole's position
//! tolerance, propagated linearly (GUM) through the exact update.

use super::design::{HoleOption, Problem};
use super::hardware::Hardware;
use super::installed::Weighed;
use crate::mass_properties::{Estimate, MassProperties, N_ENTRIES};
use crate::propagation::{Linear, propagate_linear};
use nalgebra::{DMatrix, DVector, Vector3};

/// One changed hole: the part removed and the part installed (`None` = empty).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Change {
    pub hole: usize,
    pub removed: Option<usize>,
    pub installed: Option<usize>,
    /// The removed part's mass off the scale, when the installation sheet gives it.
    pub weighed_removed: Option<Weighed>,
    /// The installed part's mass off the scale, when the installation sheet gives it.
    pub weighed_installed: Option<Weighed>,
}

impl Change {
    /// A change at `hole` with the catalogue's masses.
    pub fn catalogue(hole: usize, removed: Option<usize>, installed: Option<usize>) -> Self {
        Self {
            hole,
            removed,
            installed,
            weighed_removed: None,
            weighed_installed: None,
        }
    }

    /// (mass, standard uncertainty) in kg of the part removed and the part installed:
    /// weighed when the sheet gives it, else the catalogue's; (0, 0) for an empty hole.
    pub fn masses_kg(&self, hw: &Hardware) -> [(f64, f64); 2] {
        let mass = |p: Option<usize>, w: Option<Weighed>| match (p, w) {
            (None, _) => (0.0, 0.0),
            (Some(_), Some(w)) => (w.mass_kg, w.u_kg),
            (Some(p), None) => (hw.parts[p].mass_kg, hw.parts[p].mass_u_kg),
        };
        [
            mass(self.removed, self.weighed_removed),
            mass(self.installed, self.weighed_installed),
        ]
    }
}

/// Predicts the mass properties after applying `choice` to the measured `base`. Inputs besides the measured state: for every changed hole, the
/// mass of the part removed and of the part installed (catalogue tolerance) and the
/// hole position (3 coordinates, the hole's position tolerance).
pub fn predict(problem: &Problem, opts: &[Vec<HoleOption>], choice: &[usize], base: &Estimate) -> Estimate {
    let changes: Vec<Change> = choice
        .iter()
        .enumerate()
        .filter(|(h, c)| opts[*h][**c].changed)
        .map(|(h, &c)| Change::catalogue(h, problem.installed[h], opts[h][c].part))
        .collect();
    let lin = propagate_changes(problem.hw, &changes, base);
    Estimate::from_entries(&lin.value, &lin.covariance)
}

/// The GUM propagation (JCGM 100 Eq 13) of `base` and the changes' tolerances through
/// the exact update. The input vector is the ten entries of `base` (its covariance),
/// then per change (mass removed, mass installed, hole position x, y, z), independent;
/// so the first ten columns of the returned Jacobian are ∂(after)/∂(base).
pub fn propagate_changes(hw: &Hardware, changes: &[Change], base: &Estimate) -> Linear {
    let mut x: Vec<f64> = base.value.to_entries().iter().copied().collect();
    let mut var: Vec<f64> = Vec::new();
    for ch in changes {
        for (m, u) in ch.masses_kg(hw) {
            x.push(m);
            var.push(u.powi(2));
        }
        let pos = hw.holes[ch.hole].position_g_m;
        x.extend([pos.x, pos.y, pos.z]);
        var.extend([hw.holes[ch.hole].position_u_m.powi(2); 3]);
    }
    let n = x.len();
    let mut c = DMatrix::zeros(n, n);
    c.view_mut((0, 0), (N_ENTRIES, N_ENTRIES))
        .copy_from(&base.covariance.to_dmatrix());
    for (k, v) in var.iter().enumerate() {
        c[(N_ENTRIES + k, N_ENTRIES + k)] = *v;
    }
    let nch = changes.len();
    let f = move |x: &DVector<f64>| -> DVector<f64> {
        let base = MassProperties::from_entries(&x.as_slice()[..N_ENTRIES]);
        let masses: Vec<(f64, Vector3<f64>)> = (0..nch)
            .map(|k| {
                let o = N_ENTRIES + 5 * k;
                (x[o + 1] - x[o], Vector3::new(x[o + 2], x[o + 3], x[o + 4]))
            })
            .collect();
        DVector::from_column_slice(base.with_masses(&masses).to_entries().as_slice())
    };
    propagate_linear(&f, &DVector::from_vec(x), &c)
}
