//! `spinbal report`: the balance report for a session and payload.

use super::Outcome;
use super::measure::load_and_measure_full;
use super::output::print_json;
use anyhow::Context;
use spinbal::balance::hardware::{Hardware, read_installed};
use spinbal::balance::installed::{Record, read_record};
use spinbal::check::workflow::{self, Options};
use spinbal::report::pdf::{Paper, print_pdf};
use spinbal::report::{ALWAYS_WRITTEN, REPORT_PDF, ReportData, Verified, build, typical_trace, write};
use spinbal::verify::{Installation, Sessions, VerifyOptions, verify};
use std::path::{Path, PathBuf};

/// Write the balance report (HTML, Markdown, installation CSV, JSON, SVG plots).
#[derive(clap::Args)]
#[command(
    long_about = "Runs measure → balance → check for a session and payload and writes, atomically, into \
DIR: report.html (one self-contained file: inline CSS and SVG, no network; summary verdict first, \
then the measurement, the balance design, the Monte Carlo evidence, the hole map and the \
provenance with SHA-256 of every input), report.md (the same as Markdown, plots as linked SVGs), \
installation.csv (the bench sheet: hole, plane, clock_deg, radius_mm, z_mm, action, part, \
from_part, material, mass_g and blank weighed_g, initials; it reads back as --installed), report.json \
(all the numbers) and the SVG plots. report.html prints to clean A4 or Letter pages; --pdf writes \
report.pdf through headless Chromium (chromium, chromium-browser or google-chrome on PATH, or \
SPINBAL_CHROMIUM) and fails with exit 2, naming the program, when none is installed.\n\n\
After an installation, give the session measured after it with --installed (the weights now in \
the payload) and the session measured before it with --verify-before: the report then has a \
verification section — the same comparison, joint test, verdict and ranked diagnosis as \
`spinbal verify BEFORE SESSION --installed INSTALLED` — and report.json a `verification` key.",
    after_help = "EXAMPLES:\n  spinbal report data/example/session.toml --payload data/example/payload.toml --out report/\n  \
spinbal report remeasured.toml --payload payload.toml --installed installed.csv --runs 5000 --seed 3\n  \
spinbal report session.toml --payload payload.toml --out report/ --pdf --paper letter\n  \
spinbal report data/example/after-session.toml --payload data/example/payload.toml \\\n      \
--installed data/example/installed.csv --verify-before data/example/session.toml --out report-after/"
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
    /// Exclude a reading, as SET:LINE (repeatable; the line an editor shows).
    #[arg(long, value_name = "SET:LINE")]
    pub exclude: Vec<String>,
    /// Monte Carlo draws of the measurement's uncertainty propagation, shown beside the
    /// linear (GUM) uncertainties (0 = linear only).
    #[arg(long, default_value_t = MEASUREMENT_MC_DRAWS)]
    pub mc_draws: usize,
    /// Session measured before the installation: adds the verification of the
    /// installation (`--installed`) against this report's session, as `spinbal verify`.
    #[arg(long, value_name = "BEFORE.toml", requires = "installed")]
    pub verify_before: Option<PathBuf>,
    /// Weights already in the payload at the before-measurement (CSV `hole,part`;
    /// default: the holes' `occupied` column), as `verify --before-installed`.
    #[arg(long, value_name = "FILE", requires = "verify_before")]
    pub before_installed: Option<PathBuf>,
    /// Print report.json on stdout as well.
    #[arg(long)]
    pub json: bool,
    /// Exit 1 if the recommended configuration fails a requirement.
    #[arg(long)]
    pub strict: bool,
    /// Also write report.pdf (needs headless Chromium).
    #[arg(long)]
    pub pdf: bool,
    /// Paper size of report.pdf.
    #[arg(long, value_enum, default_value_t = PaperArg::A4, requires = "pdf")]
    pub paper: PaperArg,
    /// Record the session and this command's result in the payload's lineage in this
    /// lab database (default: $SPINBAL_LAB; neither: nothing is recorded). A failed
    /// record leaves the output whole and exits 1.
    #[arg(long, value_name = "FILE")]
    pub lab: Option<PathBuf>,
}

impl Args {
    /// Where an error that names no file of its own is located: the payload (as for balance).
    pub fn primary_input(&self) -> &std::path::Path {
        &self.payload
    }
}

/// `--paper`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum PaperArg {
    A4,
    Letter,
}

impl From<PaperArg> for Paper {
    fn from(p: PaperArg) -> Self {
        match p {
            PaperArg::A4 => Paper::A4,
            PaperArg::Letter => Paper::Letter,
        }
    }
}

/// A written report and what it says.
pub struct Produced {
    pub out: PathBuf,
    pub hw: Hardware,
    pub session: spinbal::measure::session::Session,
    pub measurement: spinbal::measure::Measurement,
    /// The verification's verdict, when the report has one.
    pub verified: Option<bool>,
    pub outcome: workflow::Outcome,
    /// `report.json`'s document, for `--json`.
    pub json: serde_json::Value,
}

/// What to produce a report from.
pub struct Request<'a> {
    pub session: &'a Path,
    pub payload: &'a Path,
    pub out: &'a Path,
    pub runs: Option<u64>,
    pub seed: Option<u64>,
    pub candidates: usize,
    pub installed: Option<&'a Path>,
    pub exclude: &'a [String],
    /// Monte Carlo draws of the measurement (`--mc-draws`).
    pub mc_draws: usize,
    /// The session measured before the installation (adds the verification section).
    pub verify_before: Option<&'a Path>,
    pub before_installed: Option<&'a Path>,
}

/// The report's and the demo's measurement Monte Carlo: `measure`'s default.
pub const MEASUREMENT_MC_DRAWS: usize = 100_000;

/// `--runs` refused at once, naming the flag, not after the measurement.
pub fn check_runs_flag(runs: Option<u64>) -> anyhow::Result<()> {
    match runs {
        Some(n) => spinbal::montecarlo::check_runs(n).map_err(|e| super::output::flag_error("--runs", n, e)),
        None => Ok(()),
    }
}

/// Runs the whole workflow and writes the report.
pub fn produce(r: &Request) -> anyhow::Result<Produced> {
    check_runs_flag(r.runs)?;
    // Outputs over the inputs given on the command line, then a directory that cannot
    // take the set, fail before the measurement (both are checked again with every
    // input file once the session is read).
    let always: Vec<PathBuf> = ALWAYS_WRITTEN.iter().map(|n| r.out.join(n)).collect();
    let given: Vec<&Path> = [
        Some(r.session),
        Some(r.payload),
        r.installed,
        r.verify_before,
        r.before_installed,
    ]
    .into_iter()
    .flatten()
    .collect();
    spinbal::io::refuse_overwriting_inputs(&always.iter().map(PathBuf::as_path).collect::<Vec<_>>(), &given)?;
    spinbal::io::check_output_dir(r.out)?;
    let hw = Hardware::load(r.payload)?;
    let (s, m) = load_and_measure_full(r.session, r.exclude, r.mc_draws, 1)?;
    let record = match r.installed {
        Some(p) => read_record(p, &hw)?,
        None => Record::default(),
    };
    let opts = Options {
        candidates: r.candidates,
        runs: r.runs.unwrap_or(hw.check.runs),
        seed: r.seed.unwrap_or(hw.check.seed),
        installed: record.weights.clone(),
    };
    let verification = match r.verify_before {
        Some(before) => Some(verify_installation(before, r.before_installed, &hw, &s, &m, &record)?),
        None => None,
    };
    let mut extra_inputs: Vec<PathBuf> = r.installed.map(Path::to_path_buf).into_iter().collect();
    if let Some((files, _)) = &verification {
        extra_inputs.extend(files.iter().cloned());
    }
    let mut inputs = s.input_files();
    inputs.extend(hw.input_files());
    inputs.extend(extra_inputs.iter().cloned());
    // A wrong --out fails before the search and the Monte Carlo studies, not after: an
    // input where every report writes, then a directory that cannot take the set. Every
    // written file is checked against the inputs again once the set is built (below).
    let always: Vec<PathBuf> = ALWAYS_WRITTEN.iter().map(|n| r.out.join(n)).collect();
    spinbal::io::refuse_overwriting_inputs(
        &always.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    )?;
    spinbal::io::check_output_dir(r.out)?;
    let mut o = workflow::run(&s, &m, &hw, &opts)?;
    if let Some((_, v)) = &verification {
        o.require(&spinbal::check::verdict::installation_verified(v.view.consistent));
    }
    for w in m.warnings.iter().chain(&o.warnings) {
        eprintln!("warning: {w}");
    }
    let (trace_run, trace) = typical_trace(&hw, &o)?;
    let data = ReportData {
        session: &s,
        measurement: &m,
        hw: &hw,
        outcome: &o,
        runs: opts.runs,
        seed: opts.seed,
        trace,
        trace_run,
        extra_inputs,
        verification: verification.map(|(_, v)| v),
    };
    let verified = data.verification.as_ref().map(|v| v.view.consistent);
    let built = build(&data)?;
    let outputs: Vec<PathBuf> = built.files.iter().map(|(n, _)| r.out.join(n)).collect();
    spinbal::io::refuse_overwriting_inputs(
        &outputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    )?;
    write(
        r.out,
        &built.files,
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    )?;
    Ok(Produced {
        out: r.out.to_path_buf(),
        json: built.json,
        hw,
        session: s,
        measurement: m,
        verified,
        outcome: o,
    })
}

/// `spinbal verify BEFORE SESSION --installed …` for a report or a balance: the before
/// session's input files and the verification.
pub fn verify_installation(
    before: &Path,
    before_installed: Option<&Path>,
    hw: &Hardware,
    after_session: &spinbal::measure::session::Session,
    after: &spinbal::measure::Measurement,
    installed: &Record,
) -> anyhow::Result<(Vec<PathBuf>, Verified)> {
    let before_listed = match before_installed {
        Some(p) => read_installed(p, hw)?,
        None => Vec::new(),
    };
    // Linear (GUM) propagation only, as `verify`: the comparison is linear.
    let (bs, bm) = load_and_measure_full(before, &[], 0, 1)?;
    let sessions = Sessions {
        before_session: &bs,
        before: &bm,
        after_session,
        after,
    };
    let v = verify(
        &sessions,
        hw,
        &Installation::from_record(hw, &before_listed, installed),
        &VerifyOptions::default(),
    )?;
    // The after session is this command's own measurement, whose warnings are printed
    // with it; the view keeps both, as `verify --json` does.
    for w in v.view(hw).with_session_warnings(&bm.warnings, &[]).warnings {
        eprintln!("warning: {w}");
    }
    let mut files = bs.input_files();
    files.extend(before_installed.map(Path::to_path_buf));
    Ok((
        files,
        Verified {
            before_session: before.to_path_buf(),
            view: v.view(hw).with_session_warnings(&bm.warnings, &after.warnings),
        },
    ))
}

/// The verdict in one line: PASS, or FAIL naming the recommended candidate's first
/// failing row.
pub fn headline(o: &workflow::Outcome) -> String {
    o.recommended()
        .map_or_else(|| "FAIL: no candidate".into(), |c| c.verdict.headline())
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let p = produce(&Request {
        session: &args.session,
        payload: &args.payload,
        out: &args.out,
        runs: args.runs,
        seed: args.seed,
        candidates: args.candidates,
        installed: args.installed.as_deref(),
        exclude: &args.exclude,
        mc_draws: args.mc_draws,
        verify_before: args.verify_before.as_deref(),
        before_installed: args.before_installed.as_deref(),
    })?;
    if args.pdf {
        let pdf = p.out.join(REPORT_PDF);
        let not_written = || format!("the report is written to {}, but not report.pdf", p.out.display());
        let bytes = print_pdf(&p.out.join("report.html"), &pdf, args.paper.into()).with_context(not_written)?;
        spinbal::io::add_to_set(&p.out, REPORT_PDF, &bytes).with_context(not_written)?;
        eprintln!("PDF written to {}", pdf.display());
    }
    let passes = p.outcome.passes();
    if args.json {
        print_json(&p.json)?;
    } else {
        outln!(
            "verdict: {} — report written to {}",
            headline(&p.outcome),
            p.out.join("report.html").display()
        );
    }
    let lab = super::lab::lab_path(args.lab.as_deref()).map(|path| {
        spinbal::lab::record::report_event(&p.session, &p.outcome, &p.out, p.verified)
            .and_then(|event| spinbal::lab::record_events(&path, &[(&p.session, &p.measurement)], &[event]))
    });
    let outcome = if passes {
        Outcome::Ok
    } else {
        Outcome::RequirementFailed { strict: args.strict }
    };
    Ok(super::lab::after_record(lab, outcome))
}
