//! `spinbal simulate`: one Monte Carlo coning study from a scenario file.

use super::Outcome;
use super::output::{print_json_sorted, progress, render};
use spinbal::check::{SimulationView, StudyRun};
use spinbal::montecarlo::{Scenario, Study, StudyStats};
use spinbal::report::plot::{Series, histogram_svg, trace_svg};
use spinbal::report::sections::evidence::stats_table;
use std::path::PathBuf;
use std::time::Instant;

/// Run a Monte Carlo coning study (6-DOF ejections with dispersed inputs).
#[derive(clap::Args)]
#[command(
    long_about = "Runs N ejection simulations of the scenario with dispersed initial conditions and \
mass properties, and prints coning (κ_max) and B-field (β_max) statistics: mean, std, \
empirical and log-normal 95 % / 99.7 %, with confidence intervals, and pass/fail against \
the scenario's requirements. Run i uses its own random stream derived from (seed, i): \
results are identical for any --threads and for a study split with --first-run.",
    after_help = "EXAMPLES:\n  spinbal simulate data/scenarios/thesis-baseline.toml\n  \
spinbal simulate data/scenarios/thesis-baseline.toml --runs 1000 --seed 1 --json\n  \
spinbal simulate data/scenarios/thesis-balanced-1pct.toml --plot out/ --trace out/run0.csv\n  \
spinbal simulate data/scenarios/thesis-baseline.toml --runs 1000000 --threads 2"
)]
pub struct Args {
    /// Scenario TOML file (see docs/scenarios.md).
    scenario: PathBuf,
    /// Number of runs (default: the scenario's [study] runs, 1000).
    #[arg(long)]
    runs: Option<u64>,
    /// Random seed (default: the scenario's [study] seed, 1).
    #[arg(long)]
    seed: Option<u64>,
    /// Index of the first run (to run a study in pieces).
    #[arg(long, default_value_t = 0)]
    first_run: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
    /// Write κ_max and β_max histograms (SVG) into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Write the κ(t), β(t) history of one run as CSV (and an SVG beside it).
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    /// Which run --trace records.
    #[arg(long, default_value_t = 0)]
    trace_run: u64,
    /// Write every run's κ_max, β_max as CSV.
    #[arg(long, value_name = "FILE")]
    save_runs: Option<PathBuf>,
    /// Exit 1 if the requirements are not met.
    #[arg(long)]
    strict: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

impl Args {
    /// Where an error that names no file of its own is located: the scenario file.
    pub fn primary_input(&self) -> &std::path::Path {
        &self.scenario
    }
}

/// Refuses outputs that would replace the scenario or each other.
fn guard_outputs(args: &Args) -> anyhow::Result<()> {
    let mut outs: Vec<PathBuf> = Vec::new();
    if let Some(d) = &args.plot {
        outs.extend(["coning_hist.svg", "b_field_hist.svg"].map(|f| d.join(f)));
    }
    if let Some(t) = &args.trace {
        outs.push(t.clone());
        outs.push(t.with_extension("svg"));
    }
    outs.extend(args.save_runs.clone());
    let outs: Vec<&std::path::Path> = outs.iter().map(PathBuf::as_path).collect();
    spinbal::io::refuse_overwriting_inputs(&outs, &[args.scenario.as_path()])?;
    spinbal::io::refuse_duplicate_outputs(&outs)?;
    Ok(())
}

/// Writes what `--plot`, `--trace` and `--save-runs` ask for.
fn write_outputs(
    args: &Args,
    scenario: &Scenario,
    study: &Study,
    seed: u64,
    runs_out: &spinbal::montecarlo::StudyRuns,
) -> anyhow::Result<()> {
    let req = &scenario.requirements;
    if let Some(dir) = &args.plot {
        spinbal::io::create_output_dir(dir)?;
        let k: Vec<f64> = runs_out.kappa_beta_deg.iter().map(|r| r.0).collect();
        let b: Vec<f64> = runs_out.kappa_beta_deg.iter().map(|r| r.1).collect();
        let label = scenario.name.as_str();
        for (file, title, vals, req) in [
            ("coning_hist.svg", "maximum coning angle κ_max", &k, req.coning_deg),
            ("b_field_hist.svg", "maximum B-field angle β_max", &b, req.b_field_deg),
        ] {
            let svg = histogram_svg(
                title,
                "angle (deg)",
                &[Series {
                    label: if label.is_empty() { "study" } else { label },
                    values: vals,
                }],
                Some(req),
                scenario.requirements.level,
            )?;
            let p = dir.join(file);
            spinbal::io::write_output(&p, svg.as_bytes())?;
        }
    }
    if let Some(path) = &args.trace {
        let tr = study.trace(seed, args.trace_run, 1);
        let csv = spinbal::montecarlo::output::trace_csv(&tr);
        spinbal::io::write_output(path, &csv)?;
        let thin: Vec<_> = tr.iter().step_by((tr.len() / 2000).max(1)).copied().collect();
        let svg = trace_svg(&format!("run {} of {}", args.trace_run, scenario.name), &thin)?;
        let p = path.with_extension("svg");
        spinbal::io::write_output(&p, svg.as_bytes())?;
    }
    if let Some(path) = &args.save_runs {
        let csv = spinbal::montecarlo::output::runs_csv(runs_out);
        spinbal::io::write_output(path, &csv)?;
    }
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let scenario = Scenario::from_file(&args.scenario)?;
    let runs = args.runs.unwrap_or(scenario.study.runs);
    let seed = args.seed.unwrap_or(scenario.study.seed);
    spinbal::montecarlo::check_runs(runs).map_err(|e| super::output::flag_error("--runs", runs, e))?;
    spinbal::montecarlo::check_run_range(args.first_run, runs)
        .map_err(|e| super::output::flag_error("--first-run", args.first_run, e))?;
    guard_outputs(&args)?;
    let study = Study::from_scenario(&scenario);
    let pool = super::output::thread_pool(args.threads)?;
    let pb = progress(runs, "simulating", args.quiet || args.json && runs < 20_000);
    let t0 = Instant::now();
    let range = args.first_run..args.first_run + runs;
    let runs_out = pool.install(|| study.run_streamed(seed, range, &|k| pb.inc(k)));
    let wall = t0.elapsed().as_secs_f64();
    pb.finish_and_clear();
    let stats = StudyStats::from_runs(&runs_out);
    let req = &scenario.requirements;
    let verdict = spinbal::check::verdict::study(req, &stats);
    let passes = verdict.passes;
    let warnings = stats.warnings(runs, req.level);
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    write_outputs(&args, &scenario, &study, seed, &runs_out)?;
    if args.json {
        let study_run = StudyRun {
            scenario: &scenario.name,
            runs,
            seed,
            first_run: args.first_run,
        };
        print_json_sorted(&SimulationView::new(study_run, req, &stats, &verdict, &warnings))?;
    } else {
        outln!(
            "{} — {} runs, seed {}, {} steps/run, level {}",
            if scenario.name.is_empty() {
                args.scenario.display().to_string()
            } else {
                scenario.name.clone()
            },
            runs,
            seed,
            study.steps_per_run(),
            req.level.label()
        );
        let rows = [
            ("coning κ_max", stats.coning_deg.clone(), req.coning_deg),
            ("B-field β_max", stats.b_field_deg.clone(), req.b_field_deg),
        ];
        outln!("{}", render(&stats_table("angle (deg)", &rows, req.level)));
        let steps = (runs * study.steps_per_run()) as f64;
        outln!(
            "verdict: {} at {} — {:.3} s wall, {:.1}e6 run-steps/s",
            if passes { "PASS" } else { "FAIL" },
            req.level.label(),
            wall,
            steps / wall / 1e6
        );
    }
    Ok(if passes {
        Outcome::Ok
    } else {
        Outcome::RequirementFailed { strict: args.strict }
    })
}
