//! `spinbal demo`: the whole job on the shipped example.

use super::Outcome;
use super::report::produce;
use anyhow::Context;
use std::path::PathBuf;

/// Run measure → balance → check → report on the shipped example payload.
#[derive(clap::Args)]
#[command(
    long_about = "Writes the shipped example (a torsion-pendulum session of a 3.4 kg payload, its \
hole geometry and weight catalogue) into DIR/inputs/, then measures it, designs balance weights, \
checks every candidate with the Monte Carlo ejection simulation and writes the report into DIR. \
Prints the verdict and the path of the report. Works from any directory: the example is built in.",
    after_help = "EXAMPLES:\n  cargo run --release -- demo\n  spinbal demo --out /tmp/demo --runs 5000"
)]
pub struct Args {
    /// Output directory.
    #[arg(long, default_value = "spinbal-demo")]
    out: PathBuf,
    /// Monte Carlo runs per study.
    #[arg(long, default_value_t = 1000)]
    runs: u64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON document (verdict, files, the report's numbers) on stdout; the
    /// summary goes to stderr.
    #[arg(long)]
    json: bool,
}

/// The shipped example, compiled in: (file name, contents).
pub const EXAMPLE: [(&str, &str); 5] = [
    ("session.toml", include_str!("../../data/example/session.toml")),
    ("periods.csv", include_str!("../../data/example/periods.csv")),
    ("payload.toml", include_str!("../../data/example/payload.toml")),
    ("holes.csv", include_str!("../../data/example/holes.csv")),
    ("weights.csv", include_str!("../../data/example/weights.csv")),
];

/// Writes the shipped example into `dir`.
pub fn write_example(dir: &std::path::Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for (name, text) in EXAMPLE {
        spinbal::io::write_atomic(&dir.join(name), text.as_bytes())
            .with_context(|| format!("cannot write {}", dir.join(name).display()))?;
    }
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let t0 = std::time::Instant::now();
    let inputs = args.out.join("inputs");
    write_example(&inputs)?;
    let p = produce(
        &inputs.join("session.toml"),
        &inputs.join("payload.toml"),
        &args.out,
        Some(args.runs),
        Some(args.seed),
        5,
        None,
    )?;
    let j = &p.json;
    let mut text = String::new();
    macro_rules! say {
        ($($t:tt)*) => {{ text.push_str(&format!($($t)*)); text.push('\n'); }};
    }
    let b = &j["balance"];
    let best = &b["candidates"][0];
    let lvl = b["requirements"]["level"]
        .as_str()
        .unwrap_or("p997_lognormal")
        .to_string();
    let label = serde_json::from_value::<spinbal::stats::Level>(serde_json::json!(lvl))
        .map_or(lvl.clone(), |l| l.label().to_string());
    let k = |v: &serde_json::Value| v["coning_deg"][&lvl].as_f64().unwrap_or(f64::NAN);
    say!(
        "spinbal demo — ASSP secondary payload (example), {} runs per study, seed {}",
        args.runs,
        args.seed
    );
    say!(
        "  measured : Izz/Ixx = {:.4}, Izz/Iyy = {:.4}; κ at {label} = {:.2}° as measured",
        j["measurement"]["principal"]["ratio_zz_xx"]["value"]
            .as_f64()
            .unwrap_or(f64::NAN),
        j["measurement"]["principal"]["ratio_zz_yy"]["value"]
            .as_f64()
            .unwrap_or(f64::NAN),
        k(&b["unbalanced"])
    );
    say!(
        "  balance  : {} weights, {:.2} g (rank 1 of {}); κ = {:.2}°, β = {:.2}°; measurement floor κ = {:.2}°",
        best["weights"].as_array().map_or(0, |w| w.len()),
        best["added_mass_kg"].as_f64().unwrap_or(f64::NAN) * 1e3,
        b["candidates"].as_array().map_or(0, |c| c.len()),
        k(best),
        best["b_field_deg"][&lvl].as_f64().unwrap_or(f64::NAN),
        k(&b["floor"])
    );
    for c in j["verdict"]["checks"].as_array().into_iter().flatten() {
        say!(
            "  {:<48} {:>22}  {:<8} {}",
            c["requirement"].as_str().unwrap_or(""),
            c["value"].as_str().unwrap_or(""),
            c["limit"].as_str().unwrap_or(""),
            if c["pass"].as_bool() == Some(true) {
                "pass"
            } else {
                "FAIL"
            }
        );
    }
    say!(
        "verdict: {} — report: {} ({:.1} s)",
        if p.passes { "PASS" } else { "FAIL" },
        p.out.join("report.html").display(),
        t0.elapsed().as_secs_f64()
    );
    say!(
        "  also: report.md, installation.csv, report.json and the SVG plots in {}",
        p.out.display()
    );
    if args.json {
        eprint!("{text}");
        let files: Vec<String> = ["report.html", "report.md", "installation.csv", "report.json"]
            .iter()
            .map(|f| p.out.join(f).display().to_string())
            .collect();
        super::output::print_json(&serde_json::json!({
            "passes": p.passes,
            "out": p.out.display().to_string(),
            "files": files,
            "report": p.json,
        }))?;
    } else {
        print!("{text}");
    }
    Ok(Outcome::Ok)
}
