//! `spinbal verify`: the re-measurement after installation against the prediction.

use super::Outcome;
use super::measure::load_and_measure_full;
use super::output::{print_json, table};
use spinbal::balance::hardware::{Hardware, read_installed};
use spinbal::balance::installed::read_record;
use spinbal::report::sections::verification::{DIAGNOSIS_HEADER, ELEMENT_HEADER, diagnosis_rows, element_rows};
use spinbal::verify::{Installation, Sessions, VerifyError, VerifyOptions, verify};
use std::path::PathBuf;

/// Verify an installation: predicted after-state vs the re-measurement.
#[derive(clap::Args)]
#[command(
    long_about = "Predicts the mass properties after the installation from the before-measurement \
and the installed weights (with their mass and hole-position tolerances), compares them element \
by element with the re-measurement (Ixx, Iyy, Izz, Pxy, Pxz, Pyz, mass, CoM x, y, z), and tests \
the whole difference against its covariance: consistent when χ² ≤ its 99 % quantile and every \
|En| is within the Šidák-corrected limit. Errors the two sessions share (the same calibration \
body certificate, calibration or tare readings used for both) are correlated and handled.\n\n\
When inconsistent, lists the single installation mistakes (mirror or neighbouring hole, wrong \
part, missing or extra weight) that best explain the difference. For every installed weight it \
says whether its absence would be detectable at the sessions' uncertainty.\n\n\
Exit status: 0 consistent (or inconsistent without --strict), 1 inconsistent with --strict, \
2 bad input.",
    after_help = "EXAMPLES:\n  spinbal verify data/example/session.toml data/example/after-session.toml \\\n      \
--payload data/example/payload.toml --installed data/example/installed.csv\n  \
spinbal verify before.toml after.toml --payload payload.toml --installed installed.csv --json --strict"
)]
pub struct Args {
    /// Session TOML measured before the installation.
    pub before: PathBuf,
    /// Session TOML measured after the installation.
    pub after: PathBuf,
    /// Payload hardware TOML (holes, weights).
    #[arg(long)]
    pub payload: PathBuf,
    /// Weights in the payload at the after-measurement (CSV `hole,part`).
    #[arg(long, value_name = "FILE")]
    pub installed: PathBuf,
    /// Weights already in the payload at the before-measurement (CSV `hole,part`;
    /// default: the holes' `occupied` column).
    #[arg(long, value_name = "FILE")]
    pub before_installed: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
    /// Exit 1 when the installation is inconsistent with the re-measurement.
    #[arg(long)]
    pub strict: bool,
    /// Record the session and this command's result in the payload's lineage in this
    /// lab database (default: $SPINBAL_LAB; neither: nothing is recorded). A failed
    /// record leaves the output whole and exits 1.
    #[arg(long, value_name = "FILE")]
    pub lab: Option<PathBuf>,
}

impl Args {
    /// Where an error that names no file of its own is located: the after-session.
    pub fn primary_input(&self) -> &std::path::Path {
        &self.after
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let hw = Hardware::load(&args.payload)?;
    let record = read_record(&args.installed, &hw)?;
    let before_listed = match &args.before_installed {
        Some(p) => read_installed(p, &hw)?,
        None => Vec::new(),
    };
    // Linear (GUM) propagation only: the comparison is linear.
    let (bs, bm) = load_and_measure_full(&args.before, &[], 0, 1)?;
    let (as_, am) = load_and_measure_full(&args.after, &[], 0, 1)?;
    let sessions = Sessions {
        before_session: &bs,
        before: &bm,
        after_session: &as_,
        after: &am,
    };
    let inst = Installation::from_record(&hw, &before_listed, &record);
    let v = verify(&sessions, &hw, &inst, &VerifyOptions::default()).map_err(|e| match e {
        VerifyError::Sheet { line, .. } => anyhow::Error::new(spinbal::error::InFile {
            line: Some(line),
            ..spinbal::error::InFile::new(&args.installed, e)
        }),
        VerifyError::NoChange { .. } | VerifyError::Installation(_) => {
            anyhow::Error::new(spinbal::error::InFile::new(&args.installed, e))
        }
        VerifyError::NotFinite { .. } | VerifyError::ZeroUncertainty { .. } => {
            anyhow::Error::new(spinbal::error::InFile::new(&args.after, e))
        }
        e => e.into(),
    })?;
    let view = v.view(&hw).with_session_warnings(&bm.warnings, &am.warnings);
    for w in &view.warnings {
        eprintln!("warning: {w}");
    }
    if args.json {
        print_json(&view)?;
    } else {
        print_view(&view);
    }
    let lab = super::lab::lab_path(args.lab.as_deref()).map(|p| {
        let event = spinbal::lab::record::verify_event(&bs, &as_, &view);
        spinbal::lab::record_events(&p, &[(&bs, &bm), (&as_, &am)], &[event])
    });
    let outcome = if v.consistent {
        Outcome::Ok
    } else {
        Outcome::RequirementFailed { strict: args.strict }
    };
    Ok(super::lab::after_record(lab, outcome))
}

fn print_view(v: &spinbal::verify::VerificationView) {
    for f in &v.input_findings {
        outln!("input check: {}", f.message);
    }
    outln!("installation: {}", v.changes_text());
    outln!("{}", v.shared_text());
    let mut t = table(&ELEMENT_HEADER);
    for r in element_rows(v) {
        t.add_row(r);
    }
    outln!("{t}");
    outln!("test: {}", v.test.description);
    outln!("{}", v.outcome_text());
    if !v.diagnosis.is_empty() {
        let mut t = table(&DIAGNOSIS_HEADER);
        for r in diagnosis_rows(v) {
            t.add_row(r);
        }
        outln!("most likely single mistakes:\n{t}");
    }
    outln!("{}", v.detectability_text());
    outln!("{}", v.mistakes_text());
}
