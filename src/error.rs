//! Where an error is: the file, the editor's line and the key it names, read from the
//! typed errors of every module (never parsed back out of a message). The CLI uses it
//! for the `--json` error document `{"error": {"message", "file", "line", "key"}}`.

use crate::balance::design::DesignError;
use crate::capture::CaptureError;
use crate::io::OutputError;
use crate::measure::MeasureError;
use crate::measure::session::SessionError;
use crate::montecarlo::scenario::ScenarioError;
use crate::report::ReportError;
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

fn session(e: &SessionError) -> Location {
    match e {
        SessionError::Io { path, .. } => at(path, None, None),
        SessionError::Toml { path, line, .. } => at(path, *line, None),
        SessionError::Key { path, key, .. } => at(path, None, Some(key)),
        SessionError::Csv { path, line, .. } => at(path, Some(*line), None),
        SessionError::MissingSet { path, key, .. } => at(path, None, Some(key)),
        SessionError::TooFew { periods, .. } => at(periods, None, None),
    }
}

fn capture(e: &CaptureError) -> Option<Location> {
    Some(match e {
        CaptureError::Session(s) => session(s),
        CaptureError::NoTimestampsFile { path } => at(path, None, Some("periods.timestamps_file")),
        CaptureError::UnknownSet { path, .. } => at(path, None, None),
        CaptureError::SetHasData { path, line, .. } => at(path, Some(*line), None),
        CaptureError::File { path, line, .. } => at(path, Some(*line), None),
        CaptureError::Io { path, .. } => at(path, None, None),
        CaptureError::Stopped { path, line, .. } => at(path, *line, None),
        CaptureError::Log(_) | CaptureError::Port { .. } => return None,
    })
}

fn scenario(e: &ScenarioError) -> Location {
    match e {
        ScenarioError::Io { path, .. } => at(path, None, None),
        ScenarioError::Parse { path, line, .. } => at(path, *line, None),
        ScenarioError::Invalid { path, key, .. } => at(path, None, Some(key)),
    }
}

fn measure(e: &MeasureError) -> Option<Location> {
    match e {
        MeasureError::Session(s) => Some(session(s)),
        MeasureError::NonPositive { path, orientation, .. } => Some(Location {
            file: Some(path.clone()),
            line: None,
            key: Some(format!("orientation {orientation}")),
        }),
        MeasureError::Calibration { path, .. } => Some(Location {
            file: Some(path.clone()),
            line: None,
            key: Some("table.calibration".into()),
        }),
        MeasureError::PartialPrior { path, .. } => Some(Location {
            file: Some(path.clone()),
            line: None,
            key: Some("prior.use".into()),
        }),
        _ => None,
    }
}

fn verify(e: &VerifyError) -> Option<Location> {
    match e {
        VerifyError::Swapped { before, .. } => Some(at(before, None, Some("session.date"))),
        VerifyError::SameSession { after, .. } => Some(at(after, None, None)),
        VerifyError::ZeroInputUncertainty { path, key } => Some(at(path, None, Some(key))),
        _ => None,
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
