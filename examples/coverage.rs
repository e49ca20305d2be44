//! Uncertainty coverage study: do the reported 95 % intervals contain the truth 95 %
//! of the time?
//!
//! Generates N synthetic sessions around a known payload (the example-like tensor,
//! thesis axes, CoM ~1 mm off the shaft axes, σ = 0.3 ms per reading, 10 repeats, the
//! calibration body's certificate, mass and CoM all drawn from their stated
//! uncertainties), measures each, and counts how often the truth lies inside the
//! linear (±1.96u) and the Monte Carlo (2.5–97.5 %) intervals, per tensor element.
//!
//!     cargo run --release --example coverage -- [SESSIONS] [MC_DRAWS] [SEED]

use spinbal::inertia::ELEMENT_NAMES;
use spinbal::measure::session::{LoadOptions, Session};
use spinbal::measure::synth::Truth;
use spinbal::measure::{MeasureOptions, measure};
use spinbal::random::run_rng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).map_or(Ok(400), |s| s.parse())?;
    let draws: usize = args.get(2).map_or(Ok(10_000), |s| s.parse())?;
    let seed: u64 = args.get(3).map_or(Ok(2026), |s| s.parse())?;
    let truth = Truth::example_like();
    let dir = tempfile::tempdir()?;
    let mut lin = [0u64; 6];
    let mut mc = [0u64; 6];
    for i in 0..n {
        let p = truth.write(dir.path(), &mut run_rng(seed, i))?;
        let s = Session::load(&p, &LoadOptions::default())?;
        let m = measure(
            &s,
            &MeasureOptions {
                mc_draws: draws,
                seed: i,
            },
        )?;
        let iv = &m.mc.as_ref().ok_or("no MC")?.interval95;
        for k in 0..6 {
            if (m.tensor[k] - truth.tensor[k]).abs() <= 1.959964 * m.tensor_u[k] {
                lin[k] += 1;
            }
            if (iv[k][0]..=iv[k][1]).contains(&truth.tensor[k]) {
                mc[k] += 1;
            }
        }
    }
    println!("{n} synthetic sessions, {draws} MC draws each, seed {seed}");
    println!("| element | linear 95 % coverage | Monte Carlo 95 % coverage |");
    println!("|---|---|---|");
    for k in 0..6 {
        println!(
            "| {} | {:.1} % | {:.1} % |",
            ELEMENT_NAMES[k],
            100.0 * lin[k] as f64 / n as f64,
            100.0 * mc[k] as f64 / n as f64
        );
    }
    let tl: u64 = lin.iter().sum();
    let tm: u64 = mc.iter().sum();
    println!(
        "| all six | {:.1} % | {:.1} % |",
        100.0 * tl as f64 / (6 * n) as f64,
        100.0 * tm as f64 / (6 * n) as f64
    );
    Ok(())
}
