//! `spinbal balance`: weights for the holes, every candidate checked by Monte Carlo.

use super::Outcome;
use super::measure::load_and_measure_full;
use super::output::{print_json, render};
use spinbal::balance::hardware::Hardware;
use spinbal::balance::installed::{Record, read_record};
use spinbal::check::view::outcome_view;
use spinbal::check::workflow::{self, Options};
use spinbal::report::plot::{Series, histogram_svg, hole_map_svg};
use spinbal::report::sections::design;
use std::path::PathBuf;
use std::time::Instant;

/// Design balance weights for a measured payload and check each candidate.
#[derive(clap::Args)]
#[command(
    long_about = "Measures the session, then chooses catalogue weights for the payload's holes: \
the continuous optimum by sequential QP (clarabel), then the K best discrete configurations by \
branch-and-bound within stock and budgets, each with its predicted mass properties ± u \
(measurement covariance, weight mass tolerance, hole position tolerance). The unbalanced \
payload, the measurement floor (a perfect correction with today's measurement uncertainty) and \
every candidate go through the Monte Carlo ejection simulation with the same seed; candidates \
pass first, then by coning at the requirement level where the paired difference is beyond the \
Monte Carlo noise, else by fewer weights, then less added mass.\n\n\
With --installed (a CSV `hole,part` of the weights in the payload when it was measured) the \
tool proposes the smallest change (add, swap, remove) that reaches the targets.",
    after_help = "EXAMPLES:\n  spinbal balance data/example/session.toml --payload data/example/payload.toml\n  \
spinbal balance data/example/session.toml --payload data/example/payload.toml --json --runs 2000\n  \
spinbal balance remeasured.toml --payload payload.toml --installed installed.csv --plot out/"
)]
pub struct Args {
    /// Session TOML file (the measurement).
    pub session: PathBuf,
    /// Payload hardware TOML (holes, weights, targets, requirements).
    #[arg(long)]
    pub payload: PathBuf,
    /// Number of candidates.
    #[arg(long, default_value_t = 5)]
    pub candidates: usize,
    /// Monte Carlo runs per study (default: the payload's [check] runs).
    #[arg(long)]
    pub runs: Option<u64>,
    /// Seed shared by every study (default: the payload's [check] seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Weights installed when the session was measured (CSV `hole,part`).
    #[arg(long, value_name = "FILE")]
    pub installed: Option<PathBuf>,
    /// Write the hole map and κ histograms (SVG) into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Monte Carlo draws of the measurement's uncertainty propagation.
    #[arg(long, default_value_t = 20_000)]
    pub mc_draws: usize,
    /// Exclude a reading, as SET:LINE (repeatable).
    #[arg(long, value_name = "SET:LINE")]
    pub exclude: Vec<String>,
    /// Session measured before the installation: verifies the installation
    /// (`--installed`) against this session, as `spinbal verify`; an inconsistent one
    /// fails the verdict (row `installation_verified`).
    #[arg(long, value_name = "BEFORE.toml", requires = "installed")]
    pub verify_before: Option<PathBuf>,
    /// Weights already in the payload at the before-measurement (CSV `hole,part`;
    /// default: the holes' `occupied` column), as `verify --before-installed`.
    #[arg(long, value_name = "FILE", requires = "verify_before")]
    pub before_installed: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
    /// Exit 1 if the recommended candidate fails a requirement (the same verdict as
    /// `report --strict`).
    #[arg(long)]
    pub strict: bool,
    /// Record the session and this command's result in the payload's lineage in this
    /// lab database (default: $SPINBAL_LAB; neither: nothing is recorded). A failed
    /// record leaves the output whole and exits 1.
    #[arg(long, value_name = "FILE")]
    pub lab: Option<PathBuf>,
}

impl Args {
    /// Where an error that names no file of its own is located: the payload (the design is built from its hardware and targets; session errors name the session themselves).
    pub fn primary_input(&self) -> &std::path::Path {
        &self.payload
    }
}

/// Writes the hole-map and histogram SVGs for an outcome.
pub fn write_plots(dir: &std::path::Path, hw: &Hardware, o: &workflow::Outcome) -> anyhow::Result<()> {
    spinbal::io::create_output_dir(dir)?;
    let best = o.candidates.first();
    let weights = best.map_or(&[][..], |c| &c.config.weights[..]);
    let holes = spinbal::report::map_holes(hw, weights);
    let svg = hole_map_svg("balance weights of the recommended candidate (seen from +z)", &holes)?;
    spinbal::io::write_output(&dir.join("hole_map.svg"), svg.as_bytes())?;
    let unb: Vec<f64> = o.unbalanced.values.iter().map(|s| s.0).collect();
    let rec: Vec<f64> = best.map_or(Vec::new(), |c| c.values.iter().map(|s| s.0).collect());
    let svg = histogram_svg(
        "maximum coning angle κ_max: unbalanced vs recommended",
        "κ_max (deg)",
        &[
            Series {
                label: "unbalanced",
                values: &unb,
            },
            Series {
                label: "recommended",
                values: &rec,
            },
        ],
        Some(hw.requirements.coning_deg),
        hw.requirements.level,
    )?;
    spinbal::io::write_output(&dir.join("coning_hist.svg"), svg.as_bytes())?;
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let t0 = Instant::now();
    super::report::check_runs_flag(args.runs)?;
    let hw = Hardware::load(&args.payload)?;
    let (session, m) = load_and_measure_full(&args.session, &args.exclude, args.mc_draws, 1)?;
    let record = match &args.installed {
        Some(p) => read_record(p, &hw)?,
        None => Record::default(),
    };
    super::output::ensure_flag(args.candidates >= 1, "--candidates", args.candidates, "at least 1")?;
    let opts = Options {
        candidates: args.candidates,
        runs: args.runs.unwrap_or(hw.check.runs),
        seed: args.seed.unwrap_or(hw.check.seed),
        installed: record.weights.clone(),
    };
    let verification = match &args.verify_before {
        Some(before) => Some(
            super::report::verify_installation(before, args.before_installed.as_deref(), &hw, &session, &m, &record)?.1,
        ),
        None => None,
    };
    let mut o = workflow::run(&session, &m, &hw, &opts)?;
    if let Some(v) = &verification {
        o.require(&spinbal::check::verdict::installation_verified(v.view.consistent));
    }
    for w in m.warnings.iter().chain(&o.warnings) {
        eprintln!("warning: {w}");
    }
    if let Some(a) = &o.floor.advice {
        eprintln!("advice: {a}");
    }
    if let Some(dir) = &args.plot {
        write_plots(dir, &hw, &o)?;
    }
    if args.json {
        let mut doc = serde_json::to_value(outcome_view(&hw, &o))?;
        if let (Some(v), Some(obj)) = (&verification, doc.as_object_mut()) {
            obj.insert("verification".into(), serde_json::to_value(&v.view)?);
        }
        print_json(&doc)?;
    } else {
        if let Some(v) = &verification {
            outln!("installation: {}", v.view.outcome_text());
            if let Some(top) = v.view.diagnosis.first() {
                outln!("most likely: {}", top.description);
            }
        }
        print_tables(&hw, &o, hw.requirements.level);
        outln!("verdict: {}", super::report::headline(&o));
        outln!("({:.2} s)", t0.elapsed().as_secs_f64());
    }
    let lab = super::lab::lab_path(args.lab.as_deref()).map(|p| {
        let event = spinbal::lab::record::balance_event(&session, &hw, &o);
        spinbal::lab::record_events(&p, &[(&session, &m)], &[event])
    });
    let outcome = if o.passes() {
        Outcome::Ok
    } else {
        Outcome::RequirementFailed { strict: args.strict }
    };
    Ok(super::lab::after_record(lab, outcome))
}

/// Terminal tables of a balance outcome.
pub fn print_tables(hw: &Hardware, o: &workflow::Outcome, level: spinbal::stats::Level) {
    for line in o.design_summary() {
        outln!("{line}");
    }
    if o.trimming {
        outln!("{}", render(&design::actions_table(hw, o)));
    }
    outln!("{}", render(&design::candidates_table(hw, o, level)));
    outln!("{}", spinbal::check::workflow::RANKING_RULE);
    for cand in o.candidates.iter().filter(|c| !c.passes()) {
        let why: Vec<String> = cand.verdict.failures().map(|r| r.label.clone()).collect();
        outln!("rank {} fails: {}", cand.rank, why.join("; "));
    }
    print_front(hw, o);
    outln!("{}", render(&design::studies_table(o, level)));
    for (name, v) in [("unbalanced", &o.unbalanced.verdict), ("floor", &o.floor.verdict)] {
        let why: Vec<String> = v
            .failures()
            .map(|r| format!("{} {}", r.label, r.value_text()))
            .collect();
        if !why.is_empty() {
            outln!("{name} fails: {}", why.join("; "));
        }
    }
    if let Some(f) = &o.floor_comparison {
        outln!("{}", f.describe());
        if let Some(why) = f.explanation() {
            outln!("below the floor: {why}");
        }
    }
    if let Some(a) = &o.floor.advice {
        outln!("advice: {a}");
    }
}

/// The weights-versus-residual front: the best configuration per number of weights.
fn print_front(hw: &Hardware, o: &workflow::Outcome) {
    if o.front.is_empty() {
        return;
    }
    let t = render(&design::front_table(hw, o));
    println!("weights versus residual (best configuration per number of weights):\n{t}");
}
