//! The lab database (docs/lab.md): one SQLite file a lab keeps and backs up, holding
//! every recorded session (instruments, calibration certificate, stiffness, tares,
//! empty table, tensor with covariance, build, file hashes), the lineage of each
//! payload (measure → balance → report → verify) and, read from those, control charts
//! of the stiffness, the empty table and every fixture's tare.
//!
//! - [`db`]: opening, the schema and its migrations, reliability settings;
//! - [`record`]: what a session or an event records, append-only and idempotent;
//! - [`chart`]: the individuals (I-MR) control chart and its run rules;
//! - [`view`]: the series, the `lab status` and `lab history` documents, the warnings;
//! - [`page`]: the `lab chart` page;
//! - [`import`]: `lab import`, session folders in bulk.

pub mod chart;
pub mod db;
pub mod import;
pub mod page;
pub mod record;
pub mod view;

pub use db::{Access, Lab, SCHEMA_VERSION};
pub use record::{EventKind, EventRecord, Recorded, SessionRecord};

use std::path::PathBuf;
use thiserror::Error;

/// Errors of the lab database; each names the database file (or the session file).
#[derive(Debug, Error)]
pub enum LabError {
    /// A read asked for a database that does not exist.
    #[error("{path}: no lab database here: create one with `spinbal lab init --lab {path}`")]
    Missing { path: PathBuf },
    /// The path is a directory.
    #[error("{path}: is a directory, not a lab database file")]
    NotAFile { path: PathBuf },
    /// The file cannot be written.
    #[error("{path}: the lab database is read-only: nothing was recorded (make it writable, or record into a copy)")]
    ReadOnly { path: PathBuf },
    /// Not a SQLite file, a damaged one, or a SQLite file of another program.
    #[error(
        "{path}: not a spinbal lab database, or a damaged one ({message}): nothing was changed; restore it from a backup (`spinbal lab backup`)"
    )]
    Corrupt { path: PathBuf, message: String },
    /// Written by a newer spinbal.
    #[error(
        "{path}: the lab database has schema version {found} (written by {written_by}); this spinbal {version} knows schema versions up to {known}: nothing was changed; open it with a newer spinbal"
    )]
    Newer {
        path: PathBuf,
        found: i64,
        known: i64,
        version: &'static str,
        written_by: String,
    },
    /// Any other SQLite failure, with what was being done.
    #[error("{path}: {what}: {source}")]
    Sqlite {
        path: PathBuf,
        what: String,
        #[source]
        source: rusqlite::Error,
    },
    /// A chart over every session would mix pendulums (each its own stiffness and tares).
    #[error(
        "{path}: the lab holds sessions of {} pendulums ({}): their stiffness, empty table and tares are different quantities, so one chart cannot judge them: give --pendulum ID",
        ids.len(),
        ids.join(", ")
    )]
    MixedPendulums { path: PathBuf, ids: Vec<String> },
    /// A session's date does not order it.
    #[error("{session}: key `session.date` = \"{date}\": {problem}: the lab database orders sessions by date")]
    SessionDate {
        session: PathBuf,
        date: String,
        /// What is wrong with it ([`crate::date::DateError::problem`]).
        problem: String,
    },
    /// An input or output file of a record.
    #[error("{path}: {what}: {source}")]
    File {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The file system does not give WAL mode (e.g. a network share).
    #[error("{path}: the file system gives journal mode {mode}, not WAL: keep the lab database on a local disk")]
    NoWal { path: PathBuf, mode: String },
    /// A new database whose directory is missing or cannot be written.
    #[error("{path}: cannot create the lab database: its directory does not exist or cannot be written")]
    CannotCreate { path: PathBuf },
    /// A backup asked to replace the database itself.
    #[error("{path}: is the lab database itself: back it up to another file")]
    BackupOntoItself { path: PathBuf },
    /// A backup asked to replace the database's write-ahead log, shared-memory index or
    /// rollback journal (`lab.db-wal`, `-shm`, `-journal`): a part of the database.
    #[error("{path}: is the lab database's own {what} file: back it up to another file")]
    BackupOntoCompanion { path: PathBuf, what: &'static str },
    /// A backup would replace a file that is not a spinbal lab database.
    #[error(
        "{path}: exists and is not a spinbal lab database ({message}): nothing was written; back up to a new file or over an earlier backup"
    )]
    BackupOverForeign { path: PathBuf, message: String },
    /// A read of a database in a directory it cannot write to, whose write-ahead log
    /// holds records not yet merged into the file (SQLite needs its index beside it).
    #[error(
        "{path}: cannot be read here: the directory is read-only and the database's write-ahead log ({path}-wal) holds records not yet merged into it; open it once where it can be written (`spinbal lab status`), or copy the database with its -wal file"
    )]
    UnmergedLog { path: PathBuf },
    /// A stored JSON column that does not read back (a damaged record).
    #[error("{path}: a stored record does not read back ({message})")]
    Stored { path: PathBuf, message: String },
}

impl LabError {
    /// The file the error names.
    pub fn path(&self) -> &std::path::Path {
        match self {
            LabError::Missing { path }
            | LabError::NotAFile { path }
            | LabError::ReadOnly { path }
            | LabError::Corrupt { path, .. }
            | LabError::Newer { path, .. }
            | LabError::Sqlite { path, .. }
            | LabError::File { path, .. }
            | LabError::BackupOntoItself { path }
            | LabError::BackupOntoCompanion { path, .. }
            | LabError::BackupOverForeign { path, .. }
            | LabError::UnmergedLog { path }
            | LabError::CannotCreate { path }
            | LabError::NoWal { path, .. }
            | LabError::Stored { path, .. }
            | LabError::MixedPendulums { path, .. } => path,
            LabError::SessionDate { session, .. } => session,
        }
    }

    /// The key the error names, if any.
    pub fn key(&self) -> Option<&'static str> {
        matches!(self, LabError::SessionDate { .. }).then_some("session.date")
    }
}

/// What `measure --lab` recorded and what the lab says about it.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasureRecord {
    pub recorded: Recorded,
    /// The database was created by this record.
    pub created: bool,
    /// Out-of-control quantities and an overdue certificate (each meant for the
    /// measurement's warnings).
    pub warnings: Vec<String>,
}

/// Records a measured session (idempotently) and judges it against the lab's history.
pub fn record_measurement(
    lab_path: &std::path::Path,
    s: &crate::measure::session::Session,
    m: &crate::measure::Measurement,
) -> Result<MeasureRecord, LabError> {
    let r = SessionRecord::new(s, m)?;
    let mut lab = Lab::open(lab_path, Access::Record)?;
    let recorded = lab.record(&[&r], &[])?.remove(0);
    let warnings = lab.session_warnings(&r)?;
    Ok(MeasureRecord {
        recorded,
        created: lab.created,
        warnings,
    })
}

/// Records the sessions a command measured (idempotently) and its events, in one
/// transaction; returns the lab's warnings about the sessions.
pub fn record_events(
    lab_path: &std::path::Path,
    sessions: &[(&crate::measure::session::Session, &crate::measure::Measurement)],
    events: &[EventRecord],
) -> Result<Vec<String>, LabError> {
    let records = sessions
        .iter()
        .map(|(s, m)| SessionRecord::new(s, m))
        .collect::<Result<Vec<_>, _>>()?;
    let mut lab = Lab::open(lab_path, Access::Record)?;
    lab.record(&records.iter().collect::<Vec<_>>(), events)?;
    let mut w = Vec::new();
    for r in &records {
        w.extend(lab.session_warnings(r)?);
    }
    Ok(w)
}
