//! `lab import`: existing session folders recorded in bulk, in date order.

use super::{LabError, record_measurement};
use crate::measure::session::{LoadOptions, Session};
use crate::measure::{MeasureOptions, measure};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Every file named `session.toml` under `dir`, sorted (or `dir` itself when it is a
/// file).
pub fn session_files(dir: &Path) -> Result<Vec<PathBuf>, LabError> {
    let mut out = Vec::new();
    collect(dir, &mut out)?;
    Ok(out)
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), LabError> {
    if dir.is_file() {
        out.push(dir.to_path_buf());
        return Ok(());
    }
    let rd = std::fs::read_dir(dir).map_err(|source| LabError::File {
        path: dir.to_path_buf(),
        what: "cannot read the folder",
        source,
    })?;
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect(&p, out)?;
        } else if p.file_name().is_some_and(|n| n == "session.toml") {
            out.push(p);
        }
    }
    Ok(())
}

/// One session recorded by an import.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Imported {
    pub session: String,
    pub date: String,
    pub version: i64,
    /// A new version (false: the same files were recorded already).
    pub new: bool,
    /// The lab's warnings about it (out of control, an overdue certificate).
    pub warnings: Vec<String>,
}

/// A session an import could not read, measure or record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failed {
    pub session: String,
    pub error: String,
}

/// What an import did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImportReport {
    pub lab: String,
    pub imported: Vec<Imported>,
    pub failed: Vec<Failed>,
}

/// Measures every session file (linear propagation) and records them in date order,
/// each in its own transaction, so each is judged against the sessions before it. A
/// session that cannot be read or measured is listed and the others go on; a database
/// that cannot be written stops the import (every further record would fail alike).
pub fn import(lab_path: &Path, files: &[PathBuf]) -> Result<ImportReport, LabError> {
    let mut loaded = Vec::new();
    let mut failed = Vec::new();
    for f in files {
        // NOTE: no Monte Carlo draws: a record stores the linear (GUM) values, which do
        // not depend on them.
        let measured = Session::load(f, &LoadOptions::default())
            .map_err(crate::measure::MeasureError::from)
            .and_then(|s| Ok((measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 })?, s)));
        match measured {
            Ok((m, s)) => loaded.push((s, m)),
            Err(e) => failed.push(Failed {
                session: f.display().to_string(),
                error: e.to_string(),
            }),
        }
    }
    loaded.sort_by(|(a, _), (b, _)| a.info.date.cmp(&b.info.date).then_with(|| a.path.cmp(&b.path)));
    let mut imported = Vec::new();
    for (s, m) in &loaded {
        match record_measurement(lab_path, s, m) {
            Ok(r) => imported.push(Imported {
                session: s.path.display().to_string(),
                date: s.info.date.clone(),
                version: r.recorded.version,
                new: r.recorded.new,
                warnings: r.warnings,
            }),
            Err(e @ (LabError::SessionDate { .. } | LabError::File { .. })) => failed.push(Failed {
                session: s.path.display().to_string(),
                error: e.to_string(),
            }),
            Err(e) => return Err(e),
        }
    }
    Ok(ImportReport {
        lab: lab_path.display().to_string(),
        imported,
        failed,
    })
}
