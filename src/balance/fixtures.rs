//! Test fixtures of the balance design: a small ring of holes, a payload, brute force.

use super::hardware::{Check, Hardware, Hole, Part, Targets};
use super::problem::Problem;
use super::update::MassProperties;
use crate::inertia::tensor_from_elements;
use crate::montecarlo::scenario::{Dispersion, Ejection, Requirements, Simulation};
use nalgebra::Vector3;
use std::path::PathBuf;

pub fn small_hw(n_holes: usize, parts: &[(f64, usize)]) -> Hardware {
    let holes = (0..n_holes)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / n_holes as f64 + 0.3;
            Hole {
                id: format!("H{k}"),
                station: k.to_string(),
                plane: if k % 2 == 0 { "upper".into() } else { "lower".into() },
                position_g_m: Vector3::new(
                    0.085 * a.cos(),
                    0.085 * a.sin(),
                    if k % 2 == 0 { 0.035 } else { -0.035 },
                ),
                position_u_m: 1e-4,
                max_mass_kg: 0.01,
                max_length_mm: None,
                occupied_by: None,
            }
        })
        .collect();
    Hardware {
        path: PathBuf::new(),
        holes_path: PathBuf::new(),
        weights_path: PathBuf::new(),
        name: "t".into(),
        holes,
        parts: parts
            .iter()
            .enumerate()
            .map(|(i, (m, s))| Part {
                id: format!("P{i}"),
                material: "brass".into(),
                mass_kg: *m,
                mass_u_kg: 2e-5,
                length_mm: 6.0,
                stock: *s,
            })
            .collect(),
        targets: Targets {
            min_inertia_ratio: 1.2,
            ..Targets::default()
        },
        requirements: Requirements::default(),
        check: Check::default(),
        scale_u_kg: None,
        dispersion: Dispersion::default(),
        ejection: Ejection::default(),
        simulation: Simulation::default(),
    }
}

pub fn base() -> MassProperties {
    MassProperties {
        mass_kg: 3.4,
        com_g_m: Vector3::new(2.7e-4, -3.7e-4, 1.2e-3),
        tensor_kg_m2: tensor_from_elements(&[0.0106, 0.0105, 0.0133, 1.7e-5, -2.8e-5, 5.4e-5]),
    }
}

/// Exhaustive enumeration of every choice, for comparison.
pub fn brute_force(p: &Problem, k: usize) -> Vec<f64> {
    let opts = p.options();
    let n = opts.len();
    let mut best: Vec<f64> = Vec::new();
    let mut choice = vec![0usize; n];
    loop {
        if let Some(c) = p.evaluate(&opts, &choice) {
            best.push(c.objective);
        }
        let mut i = 0;
        while i < n {
            choice[i] += 1;
            if choice[i] < opts[i].len() {
                break;
            }
            choice[i] = 0;
            i += 1;
        }
        if i == n {
            break;
        }
    }
    best.sort_by(f64::total_cmp);
    best.truncate(k);
    best
}

/// The shipped example's hardware with the payload as measured (linear propagation).
pub fn example() -> (Hardware, MassProperties) {
    use crate::measure::session::{LoadOptions, Session};
    use crate::measure::{MeasureOptions, measure};
    let hw = Hardware::load(std::path::Path::new("data/example/payload.toml")).expect("example payload");
    let s = Session::load(
        std::path::Path::new("data/example/session.toml"),
        &LoadOptions::default(),
    )
    .expect("session");
    let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).expect("measure");
    (hw, m.estimate().value)
}
