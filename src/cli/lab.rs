//! `spinbal lab …`: the lab database (init, status, chart, history, import, backup),
//! and the `--lab` option the recording commands share.

use super::Outcome;
use super::output::{print_json, table};
use spinbal::date::Date;
use spinbal::lab::view::{Filter, QuantityView};
use spinbal::lab::{Access, Lab, LabError, SCHEMA_VERSION};
use std::path::{Path, PathBuf};

/// The lab database: `--lab`, else `$SPINBAL_LAB`, else none (nothing is recorded).
pub fn lab_path(flag: Option<&Path>) -> Option<PathBuf> {
    match flag {
        Some(p) => Some(p.to_path_buf()),
        None => std::env::var_os("SPINBAL_LAB")
            .filter(|v| !v.is_empty())
            .map(PathBuf::from),
    }
}

/// The database a `lab` subcommand works on (one must be given).
fn required(flag: Option<&Path>) -> anyhow::Result<PathBuf> {
    lab_path(flag)
        .ok_or_else(|| super::output::flag_error("--lab", "", "no lab database: give --lab FILE or set SPINBAL_LAB"))
}

/// A recording command's lab step: its warnings on stderr; a failure is reported
/// (the command's own output stands) and makes the exit status 1.
pub fn after_record(result: Option<Result<Vec<String>, LabError>>, outcome: Outcome) -> Outcome {
    match result {
        None => outcome,
        Some(Ok(warnings)) => {
            for w in warnings {
                eprintln!("warning: {w}");
            }
            outcome
        }
        Some(Err(e)) => {
            not_recorded(&e);
            Outcome::NotRecorded
        }
    }
}

/// Says on stderr that the lab step failed (the command's own output stands).
pub fn not_recorded(e: &dyn std::fmt::Display) {
    eprintln!("spinbal: error: lab: not recorded: {e}");
}

/// Record into and read the lab database (docs/lab.md).
#[derive(clap::Args)]
#[command(
    long_about = "The lab database is one SQLite file the lab keeps and backs up: every session recorded by \
`measure --lab` (instruments, calibration certificate, stiffness, tares, empty table, tensor with covariance, \
spinbal build, SHA-256 of the files), each payload's lineage (measure, balance, report, verify) and, from \
them, individuals control charts of the stiffness, the empty-table inertia and every fixture's tare.\n\n\
Every subcommand takes --lab FILE (default $SPINBAL_LAB). Exit status 2 when the database is missing, \
read-only (for a record), damaged or of a newer spinbal; nothing is changed then.",
    after_help = "EXAMPLES:\n  spinbal lab init --lab lab.db\n  \
spinbal lab import data/lab --lab lab.db && spinbal lab chart --lab lab.db --out lab-chart/\n  \
spinbal lab status --lab lab.db --json | jq '.quantities[] | select(.in_control == false)'\n  \
spinbal lab history SN-EX1 --lab lab.db\n  \
spinbal lab backup --lab lab.db lab-$(date +%F).db"
)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand)]
enum Command {
    Init(InitArgs),
    Status(StatusArgs),
    Chart(ChartArgs),
    History(HistoryArgs),
    Import(ImportArgs),
    Backup(BackupArgs),
}

/// Create the lab database (or check an existing one, migrating an older schema).
#[derive(clap::Args)]
struct InitArgs {
    /// The lab database (default: $SPINBAL_LAB).
    #[arg(long, value_name = "FILE")]
    lab: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// The control state of every quantity and the calibration certificates.
#[derive(clap::Args)]
struct StatusArgs {
    /// The lab database (default: $SPINBAL_LAB).
    #[arg(long, value_name = "FILE")]
    lab: Option<PathBuf>,
    /// Only the sessions of this pendulum (`[table] pendulum_id`).
    #[arg(long, value_name = "ID")]
    pendulum: Option<String>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// Write DIR/index.html: a control chart per quantity and the certificates.
#[derive(clap::Args)]
struct ChartArgs {
    /// The lab database (default: $SPINBAL_LAB).
    #[arg(long, value_name = "FILE")]
    lab: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Only the sessions of this pendulum (`[table] pendulum_id`).
    #[arg(long, value_name = "ID")]
    pendulum: Option<String>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// A payload's lineage: measure, balance, report, verify, in time order.
#[derive(clap::Args)]
struct HistoryArgs {
    /// The `[session] payload`, or a word of it (a serial number: every payload holding it).
    payload: String,
    /// The lab database (default: $SPINBAL_LAB).
    #[arg(long, value_name = "FILE")]
    lab: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// Record existing session folders: every session.toml found, in date order.
#[derive(clap::Args)]
struct ImportArgs {
    /// Folders searched for files named session.toml (or session TOML files).
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// The lab database (default: $SPINBAL_LAB).
    #[arg(long, value_name = "FILE")]
    lab: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// Write a consistent copy of the database (SQLite's online backup).
#[derive(clap::Args)]
struct BackupArgs {
    /// The copy to write.
    file: PathBuf,
    /// The lab database (default: $SPINBAL_LAB).
    #[arg(long, value_name = "FILE")]
    lab: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    match args.command {
        Command::Init(a) => init(a),
        Command::Status(a) => status(a),
        Command::Chart(a) => chart(a),
        Command::History(a) => history(a),
        Command::Import(a) => import(a),
        Command::Backup(a) => backup(a),
    }
}

fn init(a: InitArgs) -> anyhow::Result<Outcome> {
    let path = required(a.lab.as_deref())?;
    let lab = Lab::open(&path, Access::Record)?;
    let (sessions, _) = lab.counts()?;
    #[derive(serde::Serialize)]
    struct InitView<'a> {
        lab: &'a Path,
        created: bool,
        migrated_from: Option<i64>,
        schema_version: i64,
        sessions: i64,
    }
    if a.json {
        print_json(&InitView {
            lab: &path,
            created: lab.created,
            migrated_from: lab.migrated_from,
            schema_version: SCHEMA_VERSION,
            sessions,
        })?;
    } else if lab.created {
        outln!(
            "created the lab database {} (schema version {SCHEMA_VERSION})",
            path.display()
        );
    } else {
        let migrated = lab
            .migrated_from
            .map_or(String::new(), |v| format!(", migrated from version {v}"));
        outln!(
            "{} is a lab database (schema version {SCHEMA_VERSION}{migrated}) with {sessions} session(s)",
            path.display()
        );
    }
    Ok(Outcome::Ok)
}

fn status(a: StatusArgs) -> anyhow::Result<Outcome> {
    let path = required(a.lab.as_deref())?;
    let lab = Lab::open(&path, Access::Read)?;
    let view = lab.status(
        &Filter {
            pendulum_id: a.pendulum,
        },
        Date::today_utc(),
    )?;
    if a.json {
        print_json(&view)?;
        return Ok(Outcome::Ok);
    }
    outln!(
        "lab database {}: {} session(s), {} version(s)",
        path.display(),
        view.sessions,
        view.session_versions
    );
    let mut t = table(&["quantity", "n", "centre", "limits", "last ± u", "state"]);
    for q in &view.quantities {
        t.add_row(quantity_row(q));
    }
    outln!("{t}");
    for q in &view.quantities {
        for s in &q.signals {
            outln!(
                "  {}: {} at {} ({}): {:.6e} against {:.6e} to {:.6e}",
                q.name,
                s.rule.replace('_', " "),
                s.session,
                s.date,
                s.value,
                s.lower,
                s.upper
            );
        }
    }
    if !view.calibrations.is_empty() {
        let mut t = table(&["certificate", "due", "state", "last used", "sessions"]);
        for c in &view.calibrations {
            t.add_row(vec![
                c.certificate.clone(),
                c.due.clone().unwrap_or_else(|| "—".into()),
                if c.overdue { "OVERDUE" } else { "valid" }.into(),
                c.last_used.clone(),
                c.sessions.to_string(),
            ]);
        }
        outln!("{t}");
    }
    Ok(Outcome::Ok)
}

/// A quantity's row of the status table.
fn quantity_row(q: &QuantityView) -> Vec<String> {
    let f = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.6e}"));
    vec![
        format!("{} ({})", q.name, q.unit),
        q.n.to_string(),
        f(q.centre),
        match (q.lower, q.upper) {
            (Some(l), Some(u)) => format!("{l:.6e} to {u:.6e}"),
            _ => "—".into(),
        },
        match (q.last, q.last_u) {
            (Some(v), Some(u)) => format!("{v:.6e} ± {u:.1e}"),
            (Some(v), None) => format!("{v:.6e}"),
            _ => "—".into(),
        },
        match q.in_control {
            Some(true) => "in control".into(),
            Some(false) => "OUT OF CONTROL".into(),
            None => format!("not judged (< {} earlier points)", spinbal::lab::chart::MIN_HISTORY),
        },
    ]
}

fn chart(a: ChartArgs) -> anyhow::Result<Outcome> {
    let path = required(a.lab.as_deref())?;
    let lab = Lab::open(&path, Access::Read)?;
    let series = lab.series(&Filter {
        pendulum_id: a.pendulum,
    })?;
    let cals = lab.calibrations(Date::today_utc())?;
    let html = spinbal::lab::page::chart_page(&path.display().to_string(), &series, &cals)?;
    let index = a.out.join("index.html");
    spinbal::io::refuse_overwriting_inputs(&[&index], &[&path])?;
    spinbal::io::create_output_dir(&a.out)?;
    spinbal::io::write_output(&index, html.as_bytes())?;
    if a.json {
        #[derive(serde::Serialize)]
        struct ChartView<'a> {
            written: &'a Path,
            quantities: Vec<&'a str>,
        }
        print_json(&ChartView {
            written: &index,
            quantities: series.iter().map(|s| s.name.as_str()).collect(),
        })?;
    } else {
        outln!("wrote {} ({} control charts)", index.display(), series.len());
    }
    Ok(Outcome::Ok)
}

fn history(a: HistoryArgs) -> anyhow::Result<Outcome> {
    let path = required(a.lab.as_deref())?;
    let lab = Lab::open(&path, Access::Read)?;
    let h = lab.history(&a.payload)?;
    if h.events.is_empty() {
        eprintln!(
            "note: no recorded payload matches \"{}\"; the lab has events of: {}",
            a.payload,
            if h.recorded.is_empty() {
                "none yet".into()
            } else {
                h.recorded.join("; ")
            }
        );
    }
    if a.json {
        print_json(&h)?;
        return Ok(Outcome::Ok);
    }
    outln!("payload {}: {} event(s)", h.payload, h.events.len());
    let mut t = table(&["when", "kind", "session", "operator", "summary"]);
    for e in &h.events {
        t.add_row(vec![
            e.when.clone(),
            e.kind.clone(),
            e.session.clone(),
            e.operator.clone(),
            e.summary.clone(),
        ]);
    }
    outln!("{t}");
    Ok(Outcome::Ok)
}

fn import(a: ImportArgs) -> anyhow::Result<Outcome> {
    let path = required(a.lab.as_deref())?;
    let mut files = Vec::new();
    for d in &a.dirs {
        files.extend(spinbal::lab::import::session_files(d)?);
    }
    anyhow::ensure!(!files.is_empty(), "no session.toml found in {}", list(&a.dirs));
    let report = spinbal::lab::import::import(&path, &files)?;
    for i in &report.imported {
        for w in &i.warnings {
            eprintln!("warning: {}: {w}", i.session);
        }
    }
    for f in &report.failed {
        eprintln!("spinbal: error: {}: not imported: {}", f.session, f.error);
    }
    // A failed session is exit 2, and with --json the error is the one document.
    anyhow::ensure!(
        report.failed.is_empty(),
        "{} of {} session(s) not imported (listed above); the other {} are recorded",
        report.failed.len(),
        files.len(),
        report.imported.len()
    );
    if a.json {
        print_json(&report)?;
        return Ok(Outcome::Ok);
    }
    let mut t = table(&["session", "date", "recorded", "lab warnings"]);
    for i in &report.imported {
        t.add_row(vec![
            i.session.clone(),
            i.date.clone(),
            if i.new {
                format!("version {}", i.version)
            } else {
                format!("already (version {})", i.version)
            },
            i.warnings.len().to_string(),
        ]);
    }
    outln!("{t}");
    Ok(Outcome::Ok)
}

fn list(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

fn backup(a: BackupArgs) -> anyhow::Result<Outcome> {
    let path = required(a.lab.as_deref())?;
    let lab = Lab::open(&path, Access::Read)?;
    lab.backup(&a.file)?;
    let bytes = std::fs::metadata(&a.file).map(|m| m.len()).unwrap_or(0);
    if a.json {
        #[derive(serde::Serialize)]
        struct BackupView<'a> {
            lab: &'a Path,
            backup: &'a Path,
            bytes: u64,
        }
        print_json(&BackupView {
            lab: &path,
            backup: &a.file,
            bytes,
        })?;
    } else {
        outln!("backed up {} to {} ({bytes} bytes)", path.display(), a.file.display());
    }
    Ok(Outcome::Ok)
}
