//! `spinbal demo`: the whole job on the shipped example.

use super::Outcome;
use super::report::produce;
use std::path::PathBuf;

/// Run measure → balance → check → report on the shipped example payload.
#[derive(clap::Args)]
#[command(
    long_about = "Writes the shipped example (a torsion-pendulum session of a 3.4 kg payload, its \
hole geometry and weight catalogue) into DIR/inputs/, then measures it, designs balance weights, \
checks every candidate with the Monte Carlo ejection simulation and writes the report into DIR. \
Prints the verdict and the path of the report. Works from any directory: the example is built in.",
    after_help = "EXAMPLES:\n  cargo run --release -- demo\n  spinbal demo --out /tmp/demo --runs 5000\n  \
spinbal demo --lab demo-lab.db   # and the lab database: a control chart catching a stiffness change"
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
    /// Exit 1 if the recommended configuration fails a requirement (the verdict of
    /// `balance --strict` and `report --strict`).
    #[arg(long)]
    strict: bool,
    /// Also show the lab database: record the shipped series of nine sessions of one
    /// pendulum (the last after a stiffness change) into this lab database and write its
    /// control charts into DIR/lab/index.html (docs/lab.md).
    #[arg(long, value_name = "FILE")]
    lab: Option<PathBuf>,
}

impl Args {
    /// Where an error that names no file of its own is located: the output directory.
    pub fn primary_input(&self) -> &std::path::Path {
        &self.out
    }
}

/// The shipped example, compiled in: (file name, contents).
pub const EXAMPLE: [(&str, &str); 5] = [
    ("session.toml", include_str!("../../data/example/session.toml")),
    ("periods.csv", include_str!("../../data/example/periods.csv")),
    ("payload.toml", include_str!("../../data/example/payload.toml")),
    ("holes.csv", include_str!("../../data/example/holes.csv")),
    ("weights.csv", include_str!("../../data/example/weights.csv")),
];

/// The shipped lab series (`data/lab/`), compiled in: (folder, session.toml, periods.csv).
const LAB_SERIES: [(&str, &str, &str); 9] = [
    (
        "2026-07-06",
        include_str!("../../data/lab/2026-07-06/session.toml"),
        include_str!("../../data/lab/2026-07-06/periods.csv"),
    ),
    (
        "2026-07-20",
        include_str!("../../data/lab/2026-07-20/session.toml"),
        include_str!("../../data/lab/2026-07-20/periods.csv"),
    ),
    (
        "2026-08-03",
        include_str!("../../data/lab/2026-08-03/session.toml"),
        include_str!("../../data/lab/2026-08-03/periods.csv"),
    ),
    (
        "2026-08-17",
        include_str!("../../data/lab/2026-08-17/session.toml"),
        include_str!("../../data/lab/2026-08-17/periods.csv"),
    ),
    (
        "2026-08-31",
        include_str!("../../data/lab/2026-08-31/session.toml"),
        include_str!("../../data/lab/2026-08-31/periods.csv"),
    ),
    (
        "2026-09-14",
        include_str!("../../data/lab/2026-09-14/session.toml"),
        include_str!("../../data/lab/2026-09-14/periods.csv"),
    ),
    (
        "2026-09-28",
        include_str!("../../data/lab/2026-09-28/session.toml"),
        include_str!("../../data/lab/2026-09-28/periods.csv"),
    ),
    (
        "2026-10-19",
        include_str!("../../data/lab/2026-10-19/session.toml"),
        include_str!("../../data/lab/2026-10-19/periods.csv"),
    ),
    (
        "2026-11-02",
        include_str!("../../data/lab/2026-11-02/session.toml"),
        include_str!("../../data/lab/2026-11-02/periods.csv"),
    ),
];

/// `demo --lab`: the series written into `out/lab/sessions/`, recorded into the lab
/// database, and its chart page `out/lab/index.html`.
/// Each file joins the demo's output set (its manifest), so that the next demo into
/// the directory replaces it like the rest of the set.
fn lab_demo(out: &std::path::Path, lab: &std::path::Path) -> anyhow::Result<LabDemo> {
    let dir = out.join("lab");
    let mut files = Vec::new();
    for (date, session, periods) in LAB_SERIES {
        let d = dir.join("sessions").join(date);
        for (name, text) in [("session.toml", session), ("periods.csv", periods)] {
            spinbal::io::add_to_set(out, &format!("lab/sessions/{date}/{name}"), text.as_bytes())?;
        }
        files.push(d.join("session.toml"));
    }
    let report = spinbal::lab::import::import(lab, &files)?;
    anyhow::ensure!(
        report.failed.is_empty(),
        "the shipped lab series did not import: {}",
        report
            .failed
            .iter()
            .map(|f| f.error.as_str())
            .collect::<Vec<_>>()
            .join("; ")
    );
    let db = spinbal::lab::Lab::open(lab, spinbal::lab::Access::Read)?;
    let series = db.series(&spinbal::lab::view::Filter::default())?;
    let cals = db.calibrations(spinbal::date::Date::today_utc())?;
    let html = spinbal::lab::page::chart_page(&lab.display().to_string(), &series, &cals)?;
    let chart = dir.join("index.html");
    spinbal::io::add_to_set(out, "lab/index.html", html.as_bytes())?;
    Ok(LabDemo {
        lab: lab.display().to_string(),
        chart: chart.display().to_string(),
        warnings: report.imported.into_iter().flat_map(|i| i.warnings).collect(),
    })
}

/// What `demo --lab` did.
#[derive(serde::Serialize)]
struct LabDemo {
    lab: String,
    chart: String,
    /// The lab's warnings while recording the series.
    warnings: Vec<String>,
}

/// Writes the shipped example into `dir`.
pub fn write_example(dir: &std::path::Path) -> anyhow::Result<()> {
    spinbal::io::create_output_dir(dir)?;
    for (name, text) in EXAMPLE {
        spinbal::io::write_output(&dir.join(name), text.as_bytes())?;
    }
    Ok(())
}

/// Writes the shipped example into `out/inputs/` as the demo's output set (replacing an
/// earlier set whole); the report written next into `out` is made from these files and
/// keeps them ([`spinbal::report::write`]).
fn write_example_set(out: &std::path::Path) -> anyhow::Result<()> {
    let files: Vec<(String, Vec<u8>)> = EXAMPLE
        .iter()
        .map(|(n, t)| (format!("{}/{n}", spinbal::report::INPUTS_DIR), t.as_bytes().to_vec()))
        .collect();
    spinbal::io::write_set_atomic(out, &files, &[])?;
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let t0 = std::time::Instant::now();
    super::report::check_runs_flag(Some(args.runs))?;
    let inputs = args.out.join(spinbal::report::INPUTS_DIR);
    write_example_set(&args.out)?;
    let p = produce(&super::report::Request {
        session: &inputs.join("session.toml"),
        payload: &inputs.join("payload.toml"),
        out: &args.out,
        runs: Some(args.runs),
        seed: Some(args.seed),
        candidates: 5,
        installed: None,
        exclude: &[],
        mc_draws: super::report::MEASUREMENT_MC_DRAWS,
        verify_before: None,
        before_installed: None,
    })?;
    // A failed lab step is reported like every recording command's: the demo's own
    // output stands and the exit status is 1 (`lab::after_record`).
    let (lab, lab_failed) = match args.lab.as_deref().map(|l| lab_demo(&args.out, l)) {
        None => (None, false),
        Some(Ok(l)) => (Some(l), false),
        Some(Err(e)) => {
            super::lab::not_recorded(&format!("{e:#}"));
            (None, true)
        }
    };
    let mut text = summary(&p, &args, t0.elapsed().as_secs_f64());
    if let Some(l) = &lab {
        text.push_str(&format!("  lab      : the shipped series recorded into {}\n", l.lab));
        for w in &l.warnings {
            text.push_str(&format!("  warning  : {w}\n"));
        }
        text.push_str(&format!("  chart    : {}\n", l.chart));
    }
    let passes = p.outcome.passes();
    if args.json {
        eprint!("{text}");
        let files: Vec<String> = spinbal::report::ALWAYS_WRITTEN
            .iter()
            .map(|f| p.out.join(f).display().to_string())
            .collect();
        super::output::print_json_sorted(&DemoView {
            passes,
            out: p.out.display().to_string(),
            files,
            report: &p.json,
            lab,
        })?;
    } else {
        out!("{text}");
    }
    Ok(if lab_failed {
        Outcome::NotRecorded
    } else if passes {
        Outcome::Ok
    } else {
        Outcome::RequirementFailed { strict: args.strict }
    })
}

/// `demo --json`: the verdict, the files written and `report.json`'s document.
#[derive(serde::Serialize)]
struct DemoView<'a> {
    passes: bool,
    out: String,
    files: Vec<String>,
    report: &'a serde_json::Value,
    /// `--lab` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    lab: Option<LabDemo>,
}

/// κ, β and the floor in plain words, one line each (docs/conventions.md "Angles",
/// docs/balancing.md "the floor").
const TERMS: [&str; 3] = [
    "κ (coning) = how far the spin axis wobbles away from the payload's z axis after ejection",
    "β (B-field angle) = how far the science booms (z) point away from the magnetic field",
    "floor = the κ a perfect correction would still show with today's measurement uncertainty: balancing cannot do better",
];

/// The demo's terminal summary, from the typed outcome.
fn summary(p: &super::report::Produced, args: &Args, wall_s: f64) -> String {
    use super::output::{pass_str, pm};
    let (o, hw, m) = (&p.outcome, &p.hw, &p.measurement);
    let level = hw.requirements.level;
    let mut text = String::new();
    macro_rules! say {
        ($($t:tt)*) => {{ text.push_str(&format!($($t)*)); text.push('\n'); }};
    }
    say!(
        "spinbal demo — ASSP secondary payload (example), {} runs per study, seed {}",
        args.runs,
        args.seed
    );
    let (rx, ry) = (o.measured.ratio_zz_xx(), o.measured.ratio_zz_yy());
    say!(
        "  measured : Izz/Ixx = {}, Izz/Iyy = {}; κ at {} = {:.2}° as measured",
        pm(rx.value, rx.u),
        pm(ry.value, ry.u),
        level.label(),
        o.unbalanced.stats.coning_deg.at(level)
    );
    if let Some(best) = o.recommended() {
        say!(
            "  balance  : {} (rank 1 of {}); κ = {:.2}°, β = {:.2}°; measurement floor κ = {:.2}°",
            best.change_text(),
            o.candidates.len(),
            best.stats.coning_deg.at(level),
            best.stats.b_field_deg.at(level),
            o.floor.stats.coning_deg.at(level)
        );
        if let Some(f) = &o.floor_comparison {
            say!("  floor    : {}", f.describe());
            if let Some(why) = f.explanation() {
                say!("  floor    : {why}");
            }
        }
        let width = best
            .verdict
            .rows
            .iter()
            .map(|r| r.label.chars().count())
            .max()
            .unwrap_or(0);
        for r in &best.verdict.rows {
            say!(
                "  {:<width$} {:>20}  {:<10} {}",
                r.label,
                r.value_text(),
                r.limit_text(),
                pass_str(r.passes)
            );
        }
    }
    let warnings = m.warnings.len() + o.warnings.len();
    if warnings > 0 {
        say!("  warnings : {warnings} (printed above, each once; in the report's warning list with its severity)");
    }
    say!("  terms    : {}", TERMS[0]);
    for t in &TERMS[1..] {
        say!("             {t}");
    }
    say!(
        "verdict: {} — report: {} ({:.1} s)",
        super::report::headline(o),
        p.out.join("report.html").display(),
        wall_s
    );
    say!(
        "  also: report.md, installation.csv, report.json and the SVG plots in {}",
        p.out.display()
    );
    text
}
