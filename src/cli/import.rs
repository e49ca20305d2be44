//! `spinbal import`: a saved timer file into the session (the logic is in
//! `spinbal::capture`).

use super::Outcome;
use spinbal::capture::{format::Format, import_file, target};
use std::path::PathBuf;

/// Import a saved gate-timer file as the set's beam crossings.
#[derive(clap::Args)]
#[command(
    long_about = "The same pipeline as `capture`, from a saved file: a serial log in the vernier2 or \
lines format, a Logger Pro / Graphical Analysis text export (`Vernier Format 3`), a CSV export with \
a time column and a gate-state column, or a plain CSV with a time column (each time a blocked edge; \
--column names it; times in seconds), or capture's own gate-events.csv (the set's last run in it). \
The file is checked, then copied unchanged beside the session as the original observation and the \
set's same-direction crossings are appended to the session's `[periods] timestamps_file`, missed or \
extra ones flagged with their line and left out; a run of fewer than 3 crossings, or whose period is \
outside `table.period_range_s`, is neither copied nor appended (exit 2).",
    after_help = "EXAMPLES:\n  spinbal import run3.txt --session sessions/SN-002/session.toml --set Izz\n  \
spinbal import export.csv --session session.toml --set Ixx --format csv --column \"Time (s)\""
)]
pub struct Args {
    /// The saved file.
    file: PathBuf,
    /// Session TOML file (its `[periods] timestamps_file` receives the crossings).
    #[arg(long)]
    session: PathBuf,
    /// The set the file measures (a set of the session).
    #[arg(long)]
    set: String,
    /// auto (from the first lines), vernier2, lines, vernier3 or csv.
    #[arg(long, default_value = "auto")]
    format: Format,
    /// The time column of a CSV or Vernier Format 3 export.
    #[arg(long)]
    column: Option<String>,
    /// Operator written in the lock note (default: `[session] operator`, else $USER).
    #[arg(long)]
    operator: Option<String>,
    /// Print one JSON summary document on stdout.
    #[arg(long)]
    json: bool,
}

impl Args {
    /// Where an error that names no file of its own is located: the file file.
    pub fn primary_input(&self) -> &std::path::Path {
        &self.file
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let t = target(&args.session, &args.set)?;
    let operator = args
        .operator
        .clone()
        .or_else(|| (!t.operator.is_empty()).then(|| t.operator.clone()))
        .or_else(|| std::env::var("USER").ok())
        .unwrap_or_default();
    let (finished, notes) = import_file(t, &args.file, args.format, args.column.as_deref(), &operator)?;
    for n in notes {
        eprintln!("note: {n}");
    }
    super::capture::finish(finished, args.json, &Default::default())
}
