//! `spinbal plan`: how many repeats or timing cycles reach a target uncertainty.

use super::Outcome;
use super::measure::load_and_measure;
use super::output::{print_json, table};
use spinbal::measure::plan;
use std::path::PathBuf;

/// Plan the repeats (or timestamp cycles) needed for a target MOI/POI uncertainty.
#[derive(clap::Args)]
#[command(
    long_about = "Uses the session's observed scatter and the measurement model's sensitivities to say \
how many period readings per set (or cycles of a timestamp run) bring each tensor element's \
standard uncertainty to the target. Contributions that more readings cannot reduce (calibration \
body, CoM, mass) form a floor; when the floor exceeds the target, no number of repeats helps.",
    after_help = "EXAMPLES:\n  spinbal plan data/example/session.toml --moi-rel 0.005 --poi 2e-6\n  \
spinbal plan session.toml --poi 1e-6 --exclude Izz:75 --json"
)]
pub struct Args {
    /// Session TOML file.
    session: PathBuf,
    /// Target relative standard uncertainty of Ixx, Iyy, Izz (e.g. 0.005 = 0.5 %).
    #[arg(long)]
    moi_rel: Option<f64>,
    /// Target standard uncertainty of Pxy, Pxz, Pyz (kg·m²).
    #[arg(long)]
    poi: Option<f64>,
    /// Exclude a reading, as SET:LINE (repeatable), as in `measure`.
    #[arg(long, value_name = "SET:LINE")]
    exclude: Vec<String>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    anyhow::ensure!(
        args.moi_rel.is_some() || args.poi.is_some(),
        "give a target: --moi-rel (e.g. 0.005) and/or --poi (kg·m², e.g. 2e-6)"
    );
    for (k, v) in [("--moi-rel", args.moi_rel), ("--poi", args.poi)] {
        if let Some(v) = v {
            anyhow::ensure!(v.is_finite() && v > 0.0, "{k} {v}: must be a positive number");
        }
    }
    let (s, m) = load_and_measure(&args.session, &args.exclude, 0, 1)?;
    let rows = plan(&s, &m, args.moi_rel, args.poi);
    if args.json {
        print_json(&serde_json::json!({ "plan": rows }))?;
    } else {
        let mut t = table(&[
            "element",
            "u now (kg·m²)",
            "target (kg·m²)",
            "floor (kg·m²)",
            "repeats per set",
            "or cycles per set",
        ]);
        for r in &rows {
            t.add_row(vec![
                r.element.clone(),
                format!("{:.2e}", r.u_now),
                format!("{:.2e}", r.u_target),
                format!("{:.2e}", r.u_floor),
                r.repeats_per_set
                    .map_or("unreachable (floor)".into(), |n| n.to_string()),
                r.cycles_per_set.map_or("—".into(), |n| n.to_string()),
            ]);
        }
        outln!("{t}");
        outln!("(repeats apply to every set; cycles are of one timestamp run per set; see docs/measurement.md)");
    }
    Ok(Outcome::Ok)
}
