//! `spinbal validate`: the thesis verification cases (docs/validation.md).

use super::Outcome;
use super::output::{print_json_sorted, progress, row_with_verdict, sig, table};
use spinbal::dynamics::integrator::Method;
use spinbal::validation::{ValidationView, run_all};

/// Run every validation case of the dynamics engine and statistics against the thesis.
#[derive(clap::Args)]
#[command(
    long_about = "Runs every dynamics-engine and statistics case of the thesis verification \
(Kepler orbit vs analytic propagation, spinning body on orbit, forced-body convergence, \
cross-coupling, log-normal percentiles) and prints case, computed value, thesis value, \
unit and pass. Exit 0 when all pass, 1 otherwise.",
    after_help = "EXAMPLES:\n  spinbal validate\n  spinbal validate --json\n  spinbal validate --integrator rk5\n  spinbal validate --monte-carlo --runs 1000 --seed 1"
)]
pub struct Args {
    /// Print one JSON document `{ "cases": [ … ] }` on stdout.
    #[arg(long)]
    json: bool,
    /// Integrator to validate (rk4 is the thesis reference).
    #[arg(long, value_enum, default_value = "rk4")]
    integrator: MethodArg,
    /// Also run the six thesis Monte Carlo studies (Tables 5.1–5.3).
    #[arg(long)]
    monte_carlo: bool,
    /// Runs per Monte Carlo study.
    #[arg(long, default_value_t = 1000)]
    runs: u64,
    /// Seed of the Monte Carlo studies.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum MethodArg {
    Rk4,
    Rk38,
    Rk5,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Rk4 => Method::Rk4,
            MethodArg::Rk38 => Method::Rk38,
            MethodArg::Rk5 => Method::Rk5,
        }
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    if args.monte_carlo {
        spinbal::montecarlo::check_runs(args.runs).map_err(|e| super::output::flag_error("--runs", args.runs, e))?;
    }
    let pb = progress(6, "validating", args.quiet);
    let mut cases = run_all(args.integrator.into(), &|_| pb.inc(1));
    if args.monte_carlo {
        cases.extend(spinbal::validation::monte_carlo_cases(args.runs, args.seed));
    }
    pb.finish_and_clear();
    let all = cases.iter().all(|c| c.pass);
    if args.json {
        print_json_sorted(&ValidationView {
            integrator: Method::from(args.integrator).name(),
            cases: &cases,
        })?;
    } else {
        let mut t = table(&["case", "computed", "thesis", "unit", "detail", "pass"]);
        for c in &cases {
            t.add_row(row_with_verdict(
                vec![
                    c.name.clone(),
                    sig(c.value, 4),
                    sig(c.thesis, 4),
                    c.unit.clone(),
                    c.detail.clone(),
                ],
                c.pass,
            ));
        }
        outln!("{t}");
        let n_pass = cases.iter().filter(|c| c.pass).count();
        outln!("{n_pass} of {} cases pass", cases.len());
    }
    Ok(if all {
        Outcome::Ok
    } else {
        Outcome::RequirementFailed { strict: true }
    })
}
