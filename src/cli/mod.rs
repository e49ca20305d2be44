//! Command-line interface: one file per subcommand. CLI types stay here; the
//! library never sees them. `anyhow` is used only in this module tree.

/// `println!` for stdout that survives a closed pipe (see [`output::write_stdout`]).
macro_rules! outln {
    () => { $crate::cli::output::write_stdout("\n") };
    ($($t:tt)*) => { $crate::cli::output::write_stdout(&format!("{}\n", format_args!($($t)*))) };
}

/// `print!` for stdout that survives a closed pipe.
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::output::write_stdout(&format!($($t)*)) };
}

mod balance;
mod bench;
mod capture;
mod completions;
mod demo;
mod enter;
mod import;
mod lab;
mod measure;
mod output;
mod plan;
mod report;
mod simulate;
mod template;
mod validate;
mod verify;

use clap::{Parser, Subcommand};
use std::io::Write;
use std::process::ExitCode;

/// What a subcommand reports back to `main`.
pub enum Outcome {
    /// Everything ran and every checked requirement passed (or none was checked).
    Ok,
    /// A checked requirement failed; exit 1 only under `--strict`.
    RequirementFailed { strict: bool },
    /// The command's output is complete but its `--lab` record failed: exit 1.
    NotRecorded,
}

#[derive(Parser)]
#[command(
    name = "spinbal",
    version = spinbal::report::BUILD_ID_SHORT,
    about = "Balance small spin-stabilised payloads: measure → balance → check → report",
    long_about = "spinbal turns torsion-pendulum measurements into an inertia tensor with \
honest uncertainty, designs balance-weight installations for the payload's threaded \
holes, and checks every candidate with a Monte Carlo 6-DOF ejection simulation against \
the coning and B-field pointing requirements.\n\n\
Every subcommand accepts --json (one JSON document on stdout). Exit status: 0 ok, \
1 requirement failed (with --strict) or the --lab record failed (the output is complete), \
2 bad input or usage.",
    after_help = "EXAMPLES:\n  spinbal demo                                   # the whole job on the shipped example\n  \
spinbal template sessions/SN-2 && spinbal enter sessions/SN-2/session.toml\n  \
spinbal capture sessions/SN-2/session.toml --set Izz --port /dev/ttyACM0 --cycles 300\n  \
spinbal measure sessions/SN-2/session.toml\n  \
spinbal balance sessions/SN-2/session.toml --payload payload.toml\n  \
spinbal verify sessions/SN-2/session.toml after.toml --payload payload.toml --installed installed.csv\n  \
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
    Capture(capture::Args),
    Import(import::Args),
    Measure(measure::Args),
    Plan(plan::Args),
    Balance(balance::Args),
    Report(report::Args),
    Simulate(simulate::Args),
    Validate(validate::Args),
    Verify(verify::Args),
    Lab(lab::Args),
    Bench(bench::Args),
    Completions(completions::Args),
}

/// Whether the command line asks for `--json` (also for errors clap itself reports).
fn wants_json() -> bool {
    std::env::args_os().skip(1).any(|a| a == "--json")
}

/// Reports an error: the message on stderr, and with `--json` also one document
/// `{"error": {"message", "file", "line", "key"}}` on stdout. Exit 2.
fn report_error(message: &str, location: spinbal::error::Location) -> ExitCode {
    // Not `eprintln!`: after a hang-up the terminal is gone, and a failed write to it
    // must not turn exit 2 into a panic.
    let _ = writeln!(std::io::stderr(), "spinbal: error: {message}");
    if wants_json() {
        #[derive(serde::Serialize)]
        struct ErrorDoc<'a> {
            error: ErrorBody<'a>,
        }
        #[derive(serde::Serialize)]
        struct ErrorBody<'a> {
            message: &'a str,
            #[serde(flatten)]
            location: spinbal::error::Location,
        }
        let doc = ErrorDoc {
            error: ErrorBody { message, location },
        };
        let _ = output::print_json(&doc);
    }
    ExitCode::from(2)
}

/// The error and its causes, "outer: inner", each cause once: an error whose own text
/// already quotes its cause (`"{path}: {what}: {source}"`) does not repeat it.
fn error_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.is_empty() {
            text = part;
        } else if !text.contains(&part) {
            text = format!("{text}: {part}");
        }
    }
    text
}

/// Parses the command line, runs the subcommand and maps the outcome to an exit code.
pub fn main() -> ExitCode {
    let cli = match parse_command_line() {
        Ok(c) => c,
        Err(e) => return refused_command_line(&e),
    };
    if let Err(e) = select_kernel(cli.kernel.as_deref()) {
        let key = if cli.kernel.is_some() {
            "--kernel"
        } else {
            "SPINBAL_KERNEL"
        };
        return report_error(
            &error_text(&e),
            spinbal::error::Location {
                key: Some(key.into()),
                ..Default::default()
            },
        );
    }
    let primary = cli.command.primary_input().map(std::path::Path::to_path_buf);
    match cli.command.run() {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::NotRecorded) => ExitCode::from(1),
        Ok(Outcome::RequirementFailed { strict }) => {
            if strict {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            let mut location = e
                .chain()
                .map(spinbal::error::locate)
                .find(|l| l.file.is_some() || l.key.is_some())
                .unwrap_or_default();
            // An error that names neither a file nor a flag is about the command's main
            // input.
            if location.file.is_none() && location.key.is_none() {
                location.file = primary.map(|p| p.display().to_string());
            }
            report_error(&error_text(&e), location)
        }
    }
}

/// The command line as [`Cli`]. A value that reads as a negative number (`--mc-draws
/// -1`) is taken as the flag's value, so it is refused as that flag's invalid value
/// (key: the flag) rather than as an unknown argument `-1`.
fn parse_command_line() -> Result<Cli, clap::Error> {
    use clap::{CommandFactory, FromArgMatches};
    fn negative_values(cmd: clap::Command) -> clap::Command {
        cmd.mut_args(|a| {
            if a.get_action().takes_values() {
                a.allow_negative_numbers(true)
            } else {
                a
            }
        })
        .mut_subcommands(negative_values)
    }
    let mut cmd = negative_values(Cli::command());
    let matches = cmd.try_get_matches_from_mut(negative_numbers_joined(std::env::args_os()))?;
    Cli::from_arg_matches(&matches).map_err(|e| e.format(&mut cmd))
}

/// `--flag -2e-6` as `--flag=-2e-6`: clap reads a negative number with an exponent's
/// sign as the short flags `-2…`, so a long flag followed by any number below zero
/// gets it as its value (refused by the flag's own check, or by clap for a flag that
/// takes none).
fn negative_numbers_joined(args: impl Iterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let mut out: Vec<std::ffi::OsString> = Vec::new();
    for arg in args {
        let negative = arg
            .to_str()
            .is_some_and(|a| a.starts_with('-') && !a.starts_with("--") && a.parse::<f64>().is_ok());
        let after_flag = out
            .last()
            .and_then(|p| p.to_str())
            .is_some_and(|p| p.len() > 2 && p.starts_with("--") && !p.contains('='));
        match out.last_mut() {
            Some(flag) if negative && after_flag => {
                flag.push("=");
                flag.push(&arg);
            }
            _ => out.push(arg),
        }
    }
    out
}

/// What clap refused: help and version printed as asked (exit 0, or 2 for help on a
/// missing argument), any other error reported with the refused argument as its key.
fn refused_command_line(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
            ExitCode::from(2)
        } else {
            ExitCode::SUCCESS
        };
    }
    if !wants_json() {
        let _ = e.print();
        return ExitCode::from(2);
    }
    let msg = e.render().to_string();
    // The message up to the usage line: "the following required arguments were not
    // provided: <SESSION>", not its first line alone.
    let first = msg
        .lines()
        .take_while(|l| !l.starts_with("Usage:"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
        .trim_start_matches("error: ")
        .to_string();
    // The flag, argument or subcommand clap refused, as the error's key.
    let first_word = |s: &str| s.split([' ', '=']).next().map(str::to_string);
    let key = [
        clap::error::ContextKind::InvalidArg,
        clap::error::ContextKind::InvalidSubcommand,
    ]
    .into_iter()
    .find_map(|k| match e.get(k) {
        Some(clap::error::ContextValue::String(s)) => first_word(s),
        Some(clap::error::ContextValue::Strings(v)) => v.first().and_then(|s| first_word(s)),
        _ => None,
    })
    .or_else(|| Some(e.kind().to_string()));
    report_error(
        &first,
        spinbal::error::Location {
            key,
            ..Default::default()
        },
    )
}

impl Command {
    /// The subcommand's main input, where an error that names no file is located.
    fn primary_input(&self) -> Option<&std::path::Path> {
        match self {
            Command::Demo(a) => Some(a.primary_input()),
            Command::Report(a) => Some(a.primary_input()),
            Command::Balance(a) => Some(a.primary_input()),
            Command::Enter(a) => Some(a.primary_input()),
            Command::Capture(a) => Some(a.primary_input()),
            Command::Import(a) => Some(a.primary_input()),
            Command::Measure(a) => Some(a.primary_input()),
            Command::Plan(a) => Some(a.primary_input()),
            Command::Simulate(a) => Some(a.primary_input()),
            Command::Template(a) => Some(a.primary_input()),
            Command::Verify(a) => Some(a.primary_input()),
            Command::Validate(_) | Command::Lab(_) | Command::Bench(_) | Command::Completions(_) => None,
        }
    }

    /// Runs the subcommand.
    fn run(self) -> anyhow::Result<Outcome> {
        match self {
            Command::Demo(a) => demo::run(a),
            Command::Report(a) => report::run(a),
            Command::Completions(a) => completions::run(a),
            Command::Balance(a) => balance::run(a),
            Command::Bench(a) => bench::run(a),
            Command::Enter(a) => enter::run(a),
            Command::Capture(a) => capture::run(a),
            Command::Import(a) => import::run(a),
            Command::Measure(a) => measure::run(a),
            Command::Plan(a) => plan::run(a),
            Command::Simulate(a) => simulate::run(a),
            Command::Template(a) => template::run(a),
            Command::Validate(a) => validate::run(a),
            Command::Verify(a) => verify::run(a),
            Command::Lab(a) => lab::run(a),
        }
    }
}
