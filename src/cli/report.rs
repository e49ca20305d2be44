//! `spinbal report`: the balance report for a session and payload.

use super::Outcome;
use super::measure::load_and_measure;
use super::output::print_json;
use anyhow::Context;
use spinbal::balance::check::study_for;
use spinbal::balance::hardware::{Hardware, read_installed};
use spinbal::balance::workflow::{self, Options};
use spinbal::report::{ReportData, build, write};
use std::path::{Path, PathBuf};

/// Write the balance report (HTML, Markdown, installation CSV, JSON, SVG plots).
#[derive(clap::Args)]
#[command(
    long_about = "Runs measure → balance → check for a session and payload and writes, atomically, into \
DIR: report.html (one self-contained file: inline CSS and SVG, no network; summary verdict first, \
then the measurement, the balance design, the Monte Carlo evidence, the hole map and the \
provenance with SHA-256 of every input), report.md (the same as Markdown, plots as linked SVGs), \
installation.csv (hole, station, plane, part, material, mass_kg for the technician), report.json \
(all the numbers) and the SVG plots.",
    after_help = "EXAMPLES:\n  spinbal report data/example/session.toml --payload data/example/payload.toml --out report/\n  \
spinbal report remeasured.toml --payload payload.toml --installed installed.csv --runs 5000 --seed 3"
)]
pub struct Args {
    /// Session TOML file.
    pub session: PathBuf,
    /// Payload hardware TOML.
    #[arg(long)]
    pub payload: PathBuf,
    /// Output directory.
    #[arg(long, default_value = "spinbal-report")]
    pub out: PathBuf,
    /// Monte Carlo runs per study (default: the payload's [check] runs).
    #[arg(long)]
    pub runs: Option<u64>,
    /// Seed (default: the payload's [check] seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Number of candidates.
    #[arg(long, default_value_t = 5)]
    pub candidates: usize,
    /// Weights installed when the session was measured (CSV `hole,part`).
    #[arg(long, value_name = "FILE")]
    pub installed: Option<PathBuf>,
    /// Print report.json on stdout as well.
    #[arg(long)]
    pub json: bool,
    /// Exit 1 if the recommended configuration fails a requirement.
    #[arg(long)]
    pub strict: bool,
}

/// What a produced report says, for a short summary.
pub struct Produced {
    pub out: PathBuf,
    pub passes: bool,
    pub json: serde_json::Value,
}

/// Runs the whole workflow and writes the report.
#[allow(clippy::too_many_arguments)]
pub fn produce(
    session: &Path,
    payload: &Path,
    out: &Path,
    runs: Option<u64>,
    seed: Option<u64>,
    candidates: usize,
    installed: Option<&Path>,
) -> anyhow::Result<Produced> {
    let hw = Hardware::load(payload)?;
    let (s, m) = load_and_measure(session, &[], 100_000, 1)?;
    let inst = match installed {
        Some(p) => read_installed(p, &hw)?,
        None => Vec::new(),
    };
    let opts = Options {
        candidates,
        runs: runs.unwrap_or(hw.check.runs).max(2),
        seed: seed.unwrap_or(hw.check.seed),
        installed: inst,
    };
    let o = workflow::run(&s, &m, &hw, &opts)?;
    for w in m.warnings.iter().chain(&o.warnings) {
        eprintln!("warning: {w}");
    }
    let best = o.candidates.first().context("no candidate")?;
    // A typical run: the one with the median κ_max.
    let mut idx: Vec<usize> = (0..best.values.len()).collect();
    idx.sort_by(|&a, &b| best.values[a].0.total_cmp(&best.values[b].0));
    let trace_run = idx.get(idx.len() / 2).copied().unwrap_or(0) as u64;
    let study = study_for(&hw, &best.prediction.mean, &best.prediction.covariance).map_err(anyhow::Error::msg)?;
    let full = study.trace(opts.seed, trace_run, 1);
    let trace: Vec<_> = full.iter().step_by((full.len() / 1500).max(1)).copied().collect();
    let data = ReportData {
        session: &s,
        measurement: &m,
        hw: &hw,
        outcome: &o,
        runs: opts.runs,
        seed: opts.seed,
        trace,
        trace_run,
        extra_inputs: installed.map(Path::to_path_buf).into_iter().collect(),
    };
    let files = build(&data)?;
    let json: serde_json::Value = files
        .iter()
        .find(|(n, _)| n == "report.json")
        .and_then(|(_, b)| serde_json::from_slice(b).ok())
        .unwrap_or_default();
    write(out, &files)?;
    Ok(Produced {
        out: out.to_path_buf(),
        passes: json["verdict"]["passes"].as_bool().unwrap_or(false),
        json,
    })
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let p = produce(
        &args.session,
        &args.payload,
        &args.out,
        args.runs,
        args.seed,
        args.candidates,
        args.installed.as_deref(),
    )?;
    if args.json {
        print_json(&p.json)?;
    } else {
        println!(
            "verdict: {} — report written to {}",
            if p.passes { "PASS" } else { "FAIL" },
            p.out.join("report.html").display()
        );
    }
    Ok(if p.passes {
        Outcome::Ok
    } else {
        Outcome::RequirementFailed { strict: args.strict }
    })
}
