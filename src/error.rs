//! Where an error is: the file, the editor's line and the key it names, read from the
//! typed errors of every module (never parsed back out of a message). The CLI uses it
//! for the `--json` error document `{"error": {"message", "file", "line", "key"}}`.

use crate::balance::design::DesignError;
use crate::capture::CaptureError;
use crate::io::OutputError;
use crate::measure::MeasureError;
use crate::measure::design::DesignError as PlanDesignError;
use crate::measure::log::LogError;
use crate::measure::session::SessionError;
use crate::measure::template::TemplateError;
use crate::montecarlo::scenario::ScenarioError;
use crate::report::ReportError;
use crate::report::pdf::PdfError;
use crate::verify::VerifyError;
use serde::Serialize;
use std::error::Error;
use std::path::Path;

/// The location an error names; absent parts are `None` (JSON null).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Location {
    pub file: Option<String>,
    pub line: Option<u64>,
    pub key: Option<String>,
}

fn at(path: &Path, line: Option<u64>, key: Option<&str>) -> Location {
    Location {
        file: Some(path.display().to_string()),
        line,
        key: key.map(str::to_string),
    }
}

/// A key of a TOML file, at the line that sets it when the file (read again) has one.
fn at_key(path: &Path, key: &str) -> Location {
    let line = if path.extension().is_some_and(|x| x == "toml") {
        crate::io::read_text(path)
            .ok()
            .and_then(|text| crate::io::toml_key_line(&text, key))
    } else {
        None
    };
    at(path, line, Some(key))
}

fn session(e: &SessionError) -> Location {
    match e {
        SessionError::Io { path, .. } => at(path, None, None),
        SessionError::Toml { path, line, key, .. } => at(path, *line, key.as_deref()),
        SessionError::Key { path, key, .. } => at_key(path, key),
        SessionError::Csv { path, line, .. } => at(path, Some(*line), None),
        SessionError::Cell { path, line, column, .. } => at(path, Some(*line), Some(column)),
        SessionError::MissingSet { path, key, .. } => at_key(path, key),
        SessionError::TooFew { periods, .. } => at(periods, None, None),
    }
}

fn capture(e: &CaptureError) -> Option<Location> {
    Some(match e {
        CaptureError::Session(s) => session(s),
        CaptureError::NoTimestampsFile { path } => at(path, None, Some("periods.timestamps_file")),
        CaptureError::UnknownSet { path, .. } => at(path, None, Some("--set")),
        CaptureError::SetHasData { path, line, .. } => at(path, Some(*line), None),
        CaptureError::File { path, line, .. } => at(path, Some(*line), None),
        CaptureError::Io { path, .. } => at(path, None, None),
        CaptureError::Stopped { path, line, .. } => at(path, *line, None),
        CaptureError::Log(l) => log(l),
        CaptureError::Port { device, .. } => at(Path::new(device), None, Some("--port")),
    })
}

fn scenario(e: &ScenarioError) -> Location {
    match e {
        ScenarioError::Io { path, .. } => at(path, None, None),
        ScenarioError::Parse { path, line, key, .. } => at(path, *line, key.as_deref()),
        ScenarioError::Invalid { path, key, .. } => at_key(path, key),
    }
}

fn measure(e: &MeasureError) -> Option<Location> {
    let in_file = |path: &str, key: Option<&str>| Location {
        file: Some(path.to_string()),
        line: None,
        key: key.map(str::to_string),
    };
    Some(match e {
        MeasureError::Session(s) => session(s),
        MeasureError::NonPositive { path, orientation, .. } => {
            in_file(path, Some(&format!("orientation {orientation}")))
        }
        MeasureError::Calibration { path, .. } => in_file(path, Some("table.calibration")),
        MeasureError::PartialPrior { path, .. } => in_file(path, Some("prior.use")),
        MeasureError::Fusion { path, .. } => in_file(path, Some("prior")),
        MeasureError::DependentAxes { path, .. } => in_file(path, Some("orientation")),
        MeasureError::NotPhysical { path, .. }
        | MeasureError::Unphysical { path, .. }
        | MeasureError::NonFiniteCovariance { path } => in_file(path, None),
        MeasureError::TooManyDraws(_) => Location {
            key: Some("--mc-draws".into()),
            ..Location::default()
        },
    })
}

fn log(e: &LogError) -> Location {
    match e {
        LogError::Csv { path, line, .. } => at(path, Some(*line), None),
        LogError::Io { path, .. }
        | LogError::Locked { path, .. }
        | LogError::Columns { path, .. }
        | LogError::Changed { path, .. }
        | LogError::NotAFile { path, .. } => at(path, None, None),
    }
}

fn template(e: &TemplateError) -> Location {
    match e {
        TemplateError::Exists { path }
        | TemplateError::NotADirectory { path }
        | TemplateError::Design { path, .. }
        | TemplateError::Io { path, .. } => at(path, None, None),
    }
}

fn plan_design(e: &PlanDesignError) -> Location {
    let in_file = |path: &str, key: &str| Location {
        file: Some(path.to_string()),
        line: None,
        key: Some(key.to_string()),
    };
    match e {
        PlanDesignError::Budget { path, .. }
        | PlanDesignError::TooLarge { path, .. }
        | PlanDesignError::Changes { path, .. } => in_file(path, "--budget-readings"),
        PlanDesignError::Singular { path } => in_file(path, "orientation"),
        PlanDesignError::Tolerance { flag, .. } => Location {
            key: Some(flag.to_string()),
            ..Location::default()
        },
    }
}

fn pdf(e: &PdfError) -> Location {
    match e {
        PdfError::Prepare { path, .. } => at(path, None, None),
        PdfError::NoOutput { pdf, .. } => at(pdf, None, None),
        PdfError::Spawn { program, .. } | PdfError::Timeout { program } => at(program, None, None),
        PdfError::NoChromium => Location {
            key: Some("--pdf".into()),
            ..Location::default()
        },
    }
}

/// `None` for the errors about the comparison itself, which name no file: the CLI
/// locates them at the session or record they concern ([`InFile`]).
fn verify(e: &VerifyError) -> Option<Location> {
    match e {
        VerifyError::Swapped { before, .. } => Some(at(before, None, Some("session.date"))),
        VerifyError::SameSession { after, .. } => Some(at(after, None, None)),
        VerifyError::ZeroInputUncertainty { path, key } => Some(at(path, None, Some(key))),
        VerifyError::NotFinite { .. }
        | VerifyError::ZeroUncertainty { .. }
        | VerifyError::Installation(_)
        | VerifyError::Sheet { .. }
        | VerifyError::NoChange { .. } => None,
    }
}

fn output(e: &OutputError) -> Location {
    match e {
        OutputError::WouldReplaceInput { output, .. } => at(output, None, None),
        OutputError::Write { path, .. } => at(path, None, None),
        OutputError::NotAnOutputDir { dir, .. } => at(dir, None, None),
        OutputError::ChangedSinceWritten { dir, files } => {
            at(&dir.join(files.split(", ").next().unwrap_or_default()), None, None)
        }
    }
}

/// An error of a layer that names no file (a verification finding, a design that
/// cannot be built), located at the file it concerns by the code that knows it: its
/// message is the path, its source the error.
#[derive(Debug, thiserror::Error)]
#[error("{}{}", path.display(), line.map_or(String::new(), |l| format!(":{l}")))]
pub struct InFile {
    pub path: std::path::PathBuf,
    pub line: Option<u64>,
    pub key: Option<String>,
    #[source]
    pub source: Box<dyn Error + Send + Sync>,
}

impl InFile {
    pub fn new(path: &Path, source: impl Error + Send + Sync + 'static) -> Self {
        Self {
            path: path.to_path_buf(),
            line: None,
            key: None,
            source: Box::new(source),
        }
    }
}

/// A command-line flag refused: `--runs 1: at least 2`. Located by the flag as its key.
#[derive(Debug, thiserror::Error)]
#[error("{flag}{}: {problem}", if value.is_empty() { String::new() } else { format!(" {value}") })]
pub struct FlagError {
    pub flag: String,
    pub value: String,
    pub problem: String,
}

/// The first location named along the error's source chain.
pub fn locate(e: &(dyn Error + 'static)) -> Location {
    let mut cur: Option<&(dyn Error + 'static)> = Some(e);
    while let Some(err) = cur {
        if let Some(s) = err.downcast_ref::<SessionError>() {
            return session(s);
        }
        if let Some(l) = err.downcast_ref::<CaptureError>().and_then(capture) {
            return l;
        }
        if let Some(s) = err.downcast_ref::<ScenarioError>() {
            return scenario(s);
        }
        if let Some(l) = err.downcast_ref::<MeasureError>().and_then(measure) {
            return l;
        }
        if let Some(i) = err.downcast_ref::<crate::measure::design::Incomplete>() {
            return Location {
                file: Some(i.path.clone()),
                line: None,
                key: Some("orientation".into()),
            };
        }
        if let Some(s) = err.downcast_ref::<OutputError>() {
            return output(s);
        }
        if let Some(l) = err.downcast_ref::<VerifyError>().and_then(verify) {
            return l;
        }
        if let Some(ReportError::Output(s)) = err.downcast_ref::<ReportError>() {
            return output(s);
        }
        if let Some(ReportError::Write { path, .. } | ReportError::Input { path, .. }) =
            err.downcast_ref::<ReportError>()
        {
            return at(path, None, None);
        }
        if let Some(l) = err.downcast_ref::<LogError>() {
            return log(l);
        }
        if let Some(t) = err.downcast_ref::<TemplateError>() {
            return template(t);
        }
        if let Some(d) = err.downcast_ref::<PlanDesignError>() {
            return plan_design(d);
        }
        if let Some(p) = err.downcast_ref::<PdfError>() {
            return pdf(p);
        }
        if let Some(f) = err.downcast_ref::<FlagError>() {
            return Location {
                key: Some(f.flag.clone()),
                ..Location::default()
            };
        }
        if let Some(f) = err.downcast_ref::<InFile>() {
            return at(&f.path, f.line, f.key.as_deref());
        }
        if let Some(l) = err.downcast_ref::<crate::lab::LabError>() {
            return at(l.path(), None, l.key());
        }
        if err.downcast_ref::<DesignError>().is_some() {
            return Location::default();
        }
        cur = err.source();
    }
    Location::default()
}
