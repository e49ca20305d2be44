//! Gate times from a light-gate timer as a session's original observations
//! (`spinbal capture`, `spinbal import`; docs/technician-guide.md "Capture from the
//! light gate", docs/measurement.md "Gate-timer formats").
//!
//! | module | concept |
//! |---|---|
//! | [`format`] | the timer formats: `vernier2` and `lines` streams, `vernier3` and CSV exports |
//! | [`crossings`] | gate changes → passes → same-direction crossings by cycle, flags |
//! | [`record`] | the session's files: the gate-event log (and its import), the timestamps file, the original copy |
//! | [`serial`] | the port, lines from its bytes, the stop signals (Ctrl-C, SIGHUP, SIGTERM) |
//! | [`simulate`] | a simulated pendulum and timer on a pseudo-terminal |

pub mod crossings;
pub mod format;
pub mod record;
pub mod run;
pub mod serial;
pub mod simulate;
pub mod summary;

use std::path::PathBuf;
use thiserror::Error;

/// Errors of capture and import.
#[derive(Debug, Error)]
pub enum CaptureError {
    /// The session TOML cannot be read.
    #[error(transparent)]
    Session(#[from] crate::measure::session::SessionError),
    /// The session names no timestamps file.
    #[error(
        "{path}: the session has no `[periods] timestamps_file` to record the crossings in; add the key to the session, e.g. `timestamps_file = \"crossings.csv\"` under [periods] (spinbal never edits the session file)"
    )]
    NoTimestampsFile { path: PathBuf },
    /// The set is not one of the session's.
    #[error("{path}: set \"{set}\" is not a set of this session (its sets: {known})")]
    UnknownSet { path: PathBuf, set: String, known: String },
    /// The set already has data in one of the session's files.
    #[error(
        "{path}:{line}: set \"{set}\" already has {what} here; a set is one run, given either as periods or as timestamps — capture into another set, or remove those rows by hand"
    )]
    SetHasData {
        path: PathBuf,
        line: u64,
        set: String,
        what: &'static str,
    },
    /// An append-only file (gate-event log, timestamps file) cannot be used.
    #[error(transparent)]
    Log(#[from] crate::measure::log::LogError),
    /// The serial device cannot be opened.
    #[error(
        "{device}: cannot open the timer's serial port (is it plugged in? `ls /dev/ttyACM* /dev/ttyUSB*` lists them)"
    )]
    Port {
        device: String,
        #[source]
        source: serialport::Error,
    },
    /// A file is not valid in its format.
    #[error("{path}:{line}: {message}")]
    File { path: PathBuf, line: u64, message: String },
    /// A file cannot be read or written.
    #[error("{path}: cannot {action}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The capture stopped abnormally, after keeping everything received.
    #[error("{message}")]
    Stopped {
        path: PathBuf,
        line: Option<u64>,
        message: String,
    },
}

pub use record::{Finished, Recorder, Stop, Summary, Target, target};
pub use run::{Report, import_file, run_capture};
