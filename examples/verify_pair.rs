//! Writes the shipped after-installation sessions for `spinbal verify` into
//! `data/example/` (deterministic; rerun after changing the synthetic model):
//!
//! - `installed.csv`: the installation record of rank 1 of `spinbal balance
//!   data/example/session.toml --payload data/example/payload.toml`, 7 weights, 34.05 g
//!   (docs/balancing.md, "Worked example");
//! - `after-session.toml` + `after-periods.csv`: the payload re-measured with exactly
//!   those weights;
//! - `after-mirror-session.toml` + `after-mirror-periods.csv`: the same, but the
//!   technician counted L08's clock angle the wrong way round and put its W-M6-16 into
//!   L14, at the negated angle (−126° = 234°; docs/conventions.md, "Clock angles").
//!
//! Known truth: the example session's measured mass properties are taken as the true
//! before-state; the after truth adds the weights by the exact update. The after
//! sessions use the same calibration body (certificate 0.00612 kg·m², as in the
//! example) and re-run their tares, with the example's noise (σ = 0.3 ms, 10 readings)
//! and fixtures (axis held to 0.1°, each mounting tilted by that much at random).
//!
//!     cargo run --example verify_pair

use nalgebra::Vector3;
use spinbal::balance::hardware::Hardware;
use spinbal::measure::session::{LoadOptions, Session};
use spinbal::measure::synth::{Truth, WriteOptions};
use spinbal::measure::{MeasureOptions, measure};
use spinbal::random::run_rng;
use std::path::Path;

const INSTALLED: [(&str, &str); 7] = [
    ("U14", "B-M6-06"),
    ("L02", "W-M6-06"),
    ("L03", "W-M6-10"),
    ("L06", "W-M6-06"),
    ("L08", "W-M6-16"),
    ("L09", "W-M6-10"),
    ("L11", "W-M6-16"),
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new("data/example");
    let hw = Hardware::load(&dir.join("payload.toml"))?;
    let before = Session::load(&dir.join("session.toml"), &LoadOptions::default())?;
    let m = measure(&before, &MeasureOptions { mc_draws: 0, seed: 1 })?.estimate();
    let truth = Truth {
        tensor: m.value.elements(),
        com_g_m: m.value.com_g_m.into(),
        mass_kg: m.value.mass_kg,
        // The example's fixtures: each holds the shaft axis to 0.1°.
        axis_u_deg: Some(0.1),
        ..Truth::example_like()
    };
    let position = |id: &str| -> Result<Vector3<f64>, String> {
        hw.holes
            .iter()
            .find(|h| h.id == id)
            .map(|h| h.position_g_m)
            .ok_or(format!("no hole {id}"))
    };
    let mass = |id: &str| -> Result<f64, String> {
        hw.parts
            .iter()
            .find(|p| p.id == id)
            .map(|p| p.mass_kg)
            .ok_or(format!("no part {id}"))
    };
    let mut csv = String::from("hole,part\n");
    for (h, p) in INSTALLED {
        csv.push_str(&format!("{h},{p}\n"));
    }
    std::fs::write(dir.join("installed.csv"), csv)?;
    for (name, mirror, seed) in [("after", false, 1), ("after-mirror", true, 2)] {
        let mut masses = Vec::new();
        for (h, p) in INSTALLED {
            let at = if mirror && h == "L08" { "L14" } else { h };
            masses.push((mass(p)?, position(at)?));
        }
        let opts = WriteOptions {
            session_name: format!("{name}-session.toml"),
            periods_name: format!("{name}-periods.csv"),
            calibration_reported_kg_m2: Some(0.00612),
            table_readings_seed: None,
        };
        let path = truth
            .with_masses(&masses)
            .write_with(dir, &mut run_rng(2026, seed), &opts)?;
        let text = std::fs::read_to_string(&path)?.replacen(
            "payload = \"synthetic\"\ndate = \"-\"",
            "payload = \"ASSP secondary payload SN-EX1, after balance weights\"\ndate = \"2026-11-27\"",
            1,
        );
        std::fs::write(&path, text)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
