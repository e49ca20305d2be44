//! `spinbal enter`: guided, crash-safe entry of period readings (the logic is in
//! `spinbal::measure::entry` and `spinbal::measure::log`).

use super::Outcome;
use spinbal::measure::entry::{EntryOptions, captured_sets, run_entry};
use spinbal::measure::log::PeriodLog;
use spinbal::measure::session::entry_plan;
use std::io::Write;
use std::path::PathBuf;

/// Enter period readings set by set; every reading is on disk before it is confirmed.
#[derive(clap::Args)]
#[command(
    long_about = "Guides a technician through the session's period sets in measuring order \
(empty table, calibration body, then each fixture's tare and the orientations in it), starting \
at the first incomplete set. Type one period in seconds per line, exactly as the timer shows it \
(the digits are kept). Each reading is checked first: outside `table.period_range_s` it is \
refused; far from the set so far or implausible against the other sets it is recorded only after \
an explicit yes. Every reading is appended to the periods CSV (in the file's own column order, \
with who and when) and flushed to disk (fsync) before it is confirmed, so closing the terminal \
or a crash loses nothing. The file is locked while `enter` runs: a second `enter` on it is \
refused. Commands (any case): `help`, `skip` (next set), `undo [SET]`, `correct [SET] [N] \
VALUE` (new rows that supersede earlier ones: nothing is deleted), `quit` (or end of input) to \
stop; `quit` lists what is incomplete.",
    after_help = "EXAMPLES:\n  spinbal enter sessions/SN-002/session.toml\n  \
spinbal enter session.toml --repeats 20 --operator \"A. Tech\"\n  \
printf '1.6238\\n1.6235\\n' | spinbal enter session.toml"
)]
pub struct Args {
    /// Session TOML file.
    session: PathBuf,
    /// Readings per set.
    #[arg(long, default_value_t = 10)]
    repeats: usize,
    /// Operator recorded with each reading (default: `[session] operator`, else $USER).
    #[arg(long)]
    operator: Option<String>,
    /// Prompts go to stderr; at the end one JSON document (file, readings per set,
    /// complete, incomplete) is printed on stdout.
    #[arg(long)]
    json: bool,
}

impl Args {
    /// Where an error that names no file of its own is located: the session file.
    pub fn primary_input(&self) -> &std::path::Path {
        &self.session
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    super::output::ensure_flag(
        args.repeats >= 3,
        "--repeats",
        args.repeats,
        "at least 3 readings per set are needed",
    )?;
    // The whole session is checked before the first reading: a value left to fill in
    // must not surface after the last one.
    for w in spinbal::measure::session::check_before_readings(&args.session)? {
        eprintln!("warning: {w}");
    }
    let plan = entry_plan(&args.session)?;
    let operator = args
        .operator
        .or_else(|| (!plan.operator.is_empty()).then(|| plan.operator.clone()))
        .or_else(|| std::env::var("USER").ok())
        .unwrap_or_default();
    let (mut log, report) = PeriodLog::open(&plan.periods_path, &operator)?;
    let mut out: Box<dyn Write> = if args.json {
        Box::new(std::io::stderr())
    } else {
        Box::new(std::io::stdout())
    };
    for n in &report.notes {
        eprintln!("note: {n}");
    }
    let summary = run_entry(
        &plan,
        &mut log,
        EntryOptions {
            repeats: args.repeats,
            captured: captured_sets(&plan)?,
        },
        &mut std::io::stdin().lock(),
        &mut out,
    )?;
    drop(out);
    if args.json {
        super::output::print_json(&serde_json::to_value(&summary)?)?;
    }
    Ok(Outcome::Ok)
}
