//! Command-line interface: one file per subcommand. CLI types stay here; the
//! library never sees them. `anyhow` is used only in this module tree.

mod balance;
mod bench;
mod completions;
mod demo;
mod enter;
mod measure;
mod output;
mod plan;
mod report;
mod simulate;
mod template;
mod validate;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// What a subcommand reports back to `main`.
pub enum Outcome {
    /// Everything ran and every checked requirement passed (or none was checked).
    Ok,
    /// A checked requirement failed; exit 1 only under `--strict`.
    RequirementFailed { strict: bool },
}

#[derive(Parser)]
#[command(
    name = "spinbal",
    version,
    about = "Balance small spin-stabilised payloads: measure → balance → check → report",
    long_about = "spinbal turns torsion-pendulum measurements into an inertia tensor with \
honest uncertainty, designs balance-weight installations for the payload's threaded \
holes, and checks every candidate with a Monte Carlo 6-DOF ejection simulation against \
the coning and B-field pointing requirements.\n\n\
Every subcommand accepts --json (one JSON document on stdout). Exit status: 0 ok, \
1 requirement failed (with --strict), 2 bad input or usage.",
    after_help = "EXAMPLES:\n  spinbal demo                                   # the whole job on the shipped example\n  \
spinbal template sessions/SN-2 && spinbal enter sessions/SN-2/session.toml\n  \
spinbal measure sessions/SN-2/session.toml\n  \
spinbal balance sessions/SN-2/session.toml --payload payload.toml\n  \
spinbal report sessions/SN-2/session.toml --payload payload.toml --out report/\n  \
spinbal validate --json | jq '.cases[] | select(.pass == false)'"
)]
pub struct Cli {
    /// Monte Carlo kernel path: auto (the fastest the CPU supports), avx512, avx2 or
    /// baseline; all give bit-identical results. Default: $SPINBAL_KERNEL, else auto.
    #[arg(long, global = true, value_name = "KERNEL")]
    kernel: Option<String>,
    #[command(subcommand)]
    command: Command,
}

/// Applies `--kernel` (else `SPINBAL_KERNEL`, else auto) process-wide.
fn select_kernel(flag: Option<&str>) -> anyhow::Result<()> {
    use anyhow::Context;
    use spinbal::dynamics::kernel::{KernelChoice, select};
    let (text, from) = match (flag, std::env::var("SPINBAL_KERNEL")) {
        (Some(f), _) => (f.to_string(), "--kernel"),
        (None, Ok(v)) if !v.trim().is_empty() => (v, "SPINBAL_KERNEL"),
        _ => ("auto".to_string(), "default"),
    };
    let choice: KernelChoice = text.parse().with_context(|| format!("bad {from}"))?;
    select(choice).with_context(|| format!("bad {from}"))?;
    Ok(())
}

#[derive(Subcommand)]
enum Command {
    Demo(demo::Args),
    Template(template::Args),
    Enter(enter::Args),
    Measure(measure::Args),
    Plan(plan::Args),
    Balance(balance::Args),
    Report(report::Args),
    Simulate(simulate::Args),
    Validate(validate::Args),
    Bench(bench::Args),
    Completions(completions::Args),
}

/// Parses the command line, runs the subcommand and maps the outcome to an exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = select_kernel(cli.kernel.as_deref()) {
        eprintln!("spinbal: error: {e:#}");
        return ExitCode::from(2);
    }
    let result = match cli.command {
        Command::Demo(a) => demo::run(a),
        Command::Report(a) => report::run(a),
        Command::Completions(a) => completions::run(a),
        Command::Balance(a) => balance::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Enter(a) => enter::run(a),
        Command::Measure(a) => measure::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Template(a) => template::run(a),
        Command::Validate(a) => validate::run(a),
    };
    match result {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::RequirementFailed { strict }) => {
            if strict {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("spinbal: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
