//! What a finished run says: its summary (`capture --json`, `import --json`), the
//! files it wrote, and the error of an abnormal stop.

use super::CaptureError;
use super::crossings::Flag;
use super::record::Stop;
use serde::Serialize;
use std::path::Path;

/// A value with its standard uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ValueU {
    pub value: f64,
    pub u: f64,
}

/// A flagged event as the summary shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlagView {
    /// The file the line is in (gate-event log or original copy).
    pub file: String,
    #[serde(flatten)]
    pub flag: Flag,
}

/// The files a run wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FilesView {
    /// The gate-event log (`capture`).
    pub events_log: Option<String>,
    /// The copy of the imported file (`import`).
    pub original: Option<String>,
    /// The timestamps file the crossings were appended to.
    pub timestamps: String,
}

/// The summary of a run (`capture --json`, `import --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub set: String,
    /// The format read.
    pub format: String,
    /// Same-direction crossings kept and appended (the N of `plan`'s cycles).
    pub cycles: usize,
    /// Passes of the flag through the gate.
    pub passes: usize,
    /// The fitted period with its u (3 or more crossings).
    pub period_s: Option<ValueU>,
    /// Residual standard deviation of the fit (s).
    pub scatter_s: Option<f64>,
    /// Damping ratio from the widening blocked intervals.
    pub damping_ratio: Option<f64>,
    /// Every flagged event, left out of the fit.
    pub flagged: Vec<FlagView>,
    /// Why the run ended.
    pub stopped: &'static str,
    /// The stop's message for an abnormal stop.
    pub stop_message: Option<String>,
    /// Why nothing was appended to the timestamps file (too few crossings, a period
    /// outside `table.period_range_s`); `None` when the crossings were appended.
    #[serde(skip)]
    pub not_appended: Option<String>,
    pub files: FilesView,
}

impl Summary {
    /// The error of an abnormal stop, naming the file and line.
    pub fn stop_error(&self, stop: &Stop, source: &Path) -> Option<CaptureError> {
        let line = match stop {
            Stop::ClockWentBack(b) => Some(b.line),
            Stop::Restarted { line } | Stop::Garbage { line, .. } => Some(*line),
            _ => None,
        };
        let message = match (&self.stop_message, &self.not_appended) {
            (None, None) => return None,
            (Some(m), None) => format!(
                "{m}; {} crossings of set \"{}\" appended to {}",
                self.cycles, self.set, self.files.timestamps
            ),
            (Some(m), Some(why)) => format!("{m}; {why}"),
            (None, Some(why)) => why.clone(),
        };
        Some(CaptureError::Stopped {
            path: source.to_path_buf(),
            line,
            message,
        })
    }
}
