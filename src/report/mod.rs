//! The balance report: one self-contained HTML document (screen and print), Markdown,
//! the installation sheet, JSON, SVG plots and, through headless Chromium, a PDF
//! (`docs/engineer-guide.md` §3).
//!
//! | module | concept |
//! |---|---|
//! | [`format`] | numbers rounded to their uncertainty, dates, escaping |
//! | [`render`] | the section / table / figure model, rendered to HTML and Markdown |
//! | [`sections`] | one function per section: summary, verification (when given the before session), measurement, design, evidence, holes, provenance, sign-off |
//! | [`warnings`] | the warning list with severity and section |
//! | [`plot`] | SVG histograms, traces, hole maps |
//! | [`pdf`] | `report.pdf` through headless Chromium |
//!
//! Every file is built in memory first; only then is each written atomically, so a
//! failure never leaves a partial report.

pub mod pdf;
pub mod plot;
pub mod render;
pub mod sections;
pub mod warnings;

pub use sections::{BUILD_ID, BUILD_ID_SHORT, readings_plots, sha256_file};

use crate::balance::hardware::Hardware;
use crate::check::verdict::Verdict;
use crate::check::view::{OutcomeView, outcome_view};
use crate::check::workflow::Outcome;
use crate::dynamics::TraceSample;
use crate::measure::session::Session;
use crate::measure::{Measurement, measurement_json};
use plot::{MapHole, PlotError};
use serde::Serialize;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Errors building or writing a report.
#[derive(Debug, Error)]
pub enum ReportError {
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error("{path}: cannot read input for its checksum")]
    Input {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: cannot write")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Output(crate::io::OutputError),
    #[error("the balance found no candidate to report")]
    NoCandidate,
    #[error("cannot set up the Monte Carlo trace: {0}")]
    Check(String),
    #[error("cannot serialise report.json")]
    Json(#[from] serde_json::Error),
}

/// The holes of `hw` for the hole map, with the weights `(hole, part)` installed.
pub fn map_holes<'a>(hw: &'a Hardware, weights: &[(usize, usize)]) -> Vec<MapHole<'a>> {
    hw.holes
        .iter()
        .enumerate()
        .map(|(h, hole)| {
            let w = weights.iter().find(|(hh, _)| *hh == h);
            MapHole {
                id: &hole.id,
                xy_m: (hole.position_g_m.x, hole.position_g_m.y),
                upper: hole.position_g_m.z >= 0.0,
                mass_kg: w.map_or(0.0, |(_, p)| hw.parts[*p].mass_kg),
                part: w.map(|(_, p)| hw.parts[*p].id.as_str()),
            }
        })
        .collect()
}

/// What a report is made of.
pub struct ReportData<'a> {
    pub session: &'a Session,
    pub measurement: &'a Measurement,
    pub hw: &'a Hardware,
    pub outcome: &'a Outcome,
    pub runs: u64,
    pub seed: u64,
    /// κ(t), β(t) of a typical run of the recommended candidate, and its index.
    pub trace: Vec<TraceSample>,
    pub trace_run: u64,
    /// Extra input files to list (e.g. the installed-weights CSV).
    pub extra_inputs: Vec<PathBuf>,
    /// The verification of the installation, when the report was given the session
    /// measured before it (`report --verify-before`).
    pub verification: Option<Verified>,
}

/// A verification for the report: the before session's path and `verify`'s view.
pub struct Verified {
    pub before_session: PathBuf,
    pub view: crate::verify::VerificationView,
}

/// A built report: every file in memory, and `report.json`'s document.
pub struct Built {
    /// (file name, contents).
    pub files: Vec<(String, Vec<u8>)>,
    pub json: serde_json::Value,
}

/// The recommended candidate's typical run (the one with the median κ_max) and its
/// κ(t), β(t) history, thinned to ≤ ~1500 samples for the plot.
pub fn typical_trace(hw: &Hardware, o: &Outcome) -> Result<(u64, Vec<TraceSample>), ReportError> {
    let best = o.recommended().ok_or(ReportError::NoCandidate)?;
    let mut idx: Vec<usize> = (0..best.values.len()).collect();
    idx.sort_by(|&a, &b| best.values[a].0.total_cmp(&best.values[b].0));
    let run = idx.get(idx.len() / 2).copied().unwrap_or(0) as u64;
    let study = crate::check::study::study_for(hw, &best.prediction).map_err(ReportError::Check)?;
    let full = study.trace(o.seed, run, 1);
    // NOTE: 1500 points draw a smooth SVG line at report width; more only add bytes.
    Ok((run, full.iter().step_by((full.len() / 1500).max(1)).copied().collect()))
}

/// `report.json`: every number of the report, as typed views.
#[derive(Serialize)]
struct ReportView<'a> {
    spinbal_version: &'static str,
    /// Git revision (when built from a repository) and SHA-256 of the sources.
    build: &'static str,
    date: &'a str,
    verdict: &'a Verdict,
    provenance: ProvenanceView<'a>,
    /// `measure --json`'s document (owned by `crate::measure`).
    measurement: serde_json::Value,
    balance: OutcomeView<'a>,
    trace_run: u64,
    /// Every warning with its severity and section.
    warnings: &'a [warnings::Warning],
    /// `verify --json`'s document, when the report was given the before session.
    #[serde(skip_serializing_if = "Option::is_none")]
    verification: Option<&'a crate::verify::VerificationView>,
}

#[derive(Serialize)]
struct ProvenanceView<'a> {
    inputs: &'a [sections::Input],
    runs: u64,
    seed: u64,
}

/// Builds every report file in memory.
pub fn build(d: &ReportData) -> Result<Built, ReportError> {
    let best = d.outcome.candidates.first().ok_or(ReportError::NoCandidate)?;
    let c = sections::Ctx {
        d,
        best,
        level: d.hw.requirements.level,
    };
    let mut warns = warnings::collect(d.measurement, d.outcome);
    if let Some(v) = &d.verification {
        warns.extend(warnings::verification(&v.view));
        warns.sort_by_key(|w| w.severity);
    }
    let inputs = sections::inputs(d)?;
    let date = crate::date::today_utc();
    let payload = sections::payload(d);
    let doc = render::Document {
        title: format!("Balance report — {payload}"),
        meta: format!(
            "Session of {} by {} · report date {date} · spinbal {}",
            d.session.info.date,
            d.session.info.operator,
            sections::BUILD_ID_SHORT
        ),
        passes: d.outcome.passes(),
        headline: headline(&best.verdict, d.verification.as_ref().map(|v| &v.view)),
        sections: [sections::summary(&c, &warns)]
            .into_iter()
            .chain(
                d.verification
                    .as_ref()
                    .map(|v| sections::verification(&c, &v.before_session.display().to_string(), &v.view)),
            )
            .chain([
                sections::measurement(&c)?,
                sections::design(&c)?,
                sections::evidence(&c)?,
                sections::holes(&c)?,
                sections::provenance(&c, &inputs, &date),
                sections::signoff(&c, &date),
                sections::readings_appendix(&c)?,
            ])
            .collect(),
    };
    let json = serde_json::to_value(ReportView {
        spinbal_version: env!("CARGO_PKG_VERSION"),
        build: sections::BUILD_ID,
        date: &date,
        verdict: &best.verdict,
        provenance: ProvenanceView {
            inputs: &inputs,
            runs: d.runs,
            seed: d.seed,
        },
        measurement: measurement_json(d.session, d.measurement),
        balance: outcome_view(d.hw, d.outcome),
        trace_run: d.trace_run,
        warnings: &warns,
        verification: d.verification.as_ref().map(|v| &v.view),
    })?;
    let mut files: Vec<(String, Vec<u8>)> = vec![
        (REPORT_HTML.into(), render::html(&doc).into_bytes()),
        (REPORT_MD.into(), render::markdown(&doc).into_bytes()),
        (
            INSTALLATION_CSV.into(),
            crate::balance::sheet::installation_csv(&crate::balance::sheet::sheet_rows(
                d.hw,
                &d.outcome.installed,
                &best.config.weights,
            )),
        ),
        (
            REPORT_JSON.into(),
            (serde_json::to_string_pretty(&json)? + "\n").into_bytes(),
        ),
    ];
    for (file, svg) in doc.figures() {
        files.push((file.to_string(), svg.as_bytes().to_vec()));
    }
    Ok(Built { files, json })
}

/// The banner's sentence: PASS, or FAIL naming the first failing row; a failed
/// verification says what `verify` found first, since every other number of the report
/// rests on the installation record it contradicts.
fn headline(v: &Verdict, verification: Option<&crate::verify::VerificationView>) -> String {
    let Some(first) = v.failures().next() else {
        return "PASS — the recommended configuration meets every requirement".into();
    };
    if first.key == crate::check::verdict::RowKey::InstallationVerified
        && let Some(view) = verification
    {
        let top = view
            .diagnosis
            .first()
            .map_or(String::new(), |d| format!("; most likely {}", d.description));
        return format!(
            "FAIL — installation not verified: {}{top}. Correct the installation (or its record) before using the design below",
            view.verdict_text()
        );
    }
    format!("FAIL — {}", v.headline().trim_start_matches("FAIL: "))
}

/// The report's files (besides its figures, which vary with its sections).
pub const REPORT_HTML: &str = "report.html";
pub const REPORT_MD: &str = "report.md";
pub const INSTALLATION_CSV: &str = "installation.csv";
pub const REPORT_JSON: &str = "report.json";
/// The PDF `report --pdf` adds to the set.
pub const REPORT_PDF: &str = "report.pdf";

/// The files every report set holds: what an input must not be before the workflow runs.
pub const ALWAYS_WRITTEN: [&str; 4] = [REPORT_HTML, REPORT_MD, INSTALLATION_CSV, REPORT_JSON];

/// The directory of a set's input copies (`demo` writes the example there and reports
/// from it).
pub const INPUTS_DIR: &str = "inputs";

/// Writes the report set into `dir` whole or not at all ([`crate::io::write_set_atomic`]),
/// made from the files `inputs`. It replaces an earlier set whole, figures included
/// (which vary with the sections), except an `inputs/` that holds one of its inputs (the
/// demo's), which is kept whole.
pub fn write(dir: &Path, files: &[(String, Vec<u8>)], inputs: &[&Path]) -> Result<(), ReportError> {
    let keep: &[&str] = if made_from_set_inputs(dir, inputs) {
        &[INPUTS_DIR]
    } else {
        &[]
    };
    crate::io::write_set_atomic(dir, files, keep).map_err(ReportError::Output)
}

/// Whether any of `inputs` lies in `dir/inputs/` (compared as canonical paths).
fn made_from_set_inputs(dir: &Path, inputs: &[&Path]) -> bool {
    let Ok(set_inputs) = std::fs::canonicalize(dir.join(INPUTS_DIR)) else {
        return false;
    };
    inputs
        .iter()
        .filter_map(|p| std::fs::canonicalize(p).ok())
        .any(|p| p.starts_with(&set_inputs))
}
