//! Measurement sessions: a TOML file plus the CSV files it names (the `--json` contract in the README).
//!
//! Reading a session checks everything that can be checked without the physics:
//! keys, names, references between sets, fixtures and orientations, every period
//! reading (finite, positive, within the declared range, parseable), repeat counts,
//! outliers and axis vectors. Errors name the file, the line or key, the value and
//! what is expected; warnings are collected in [`Session::warnings`]. Input files are
//! never modified.

use crate::measure::com::{LoadCellSpec, com_from_load_cells};
use crate::measure::pendulum::{Crossing, Reading, SetStats, fit_timestamps, set_stats};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use thiserror::Error;

mod entry_plan;
mod mass;
mod readings;
mod table;
pub use entry_plan::*;
pub use mass::*;
pub use readings::*;
pub use table::*;

/// Errors reading a session.
#[derive(Debug, Error)]
pub enum SessionError {
    /// A file could not be read.
    #[error("{path}: cannot read")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The TOML is malformed or has an unknown or mistyped key.
    #[error("{path}: {message}")]
    Toml {
        path: PathBuf,
        /// The editor line the parser points at.
        line: Option<u64>,
        /// The dotted key on that line.
        key: Option<String>,
        message: String,
    },
    /// A key has an invalid value.
    #[error("{path}: key `{key}` = {value}: {problem}")]
    Key {
        path: PathBuf,
        key: String,
        value: String,
        problem: String,
    },
    /// A CSV problem at a line.
    #[error("{path}:{line}: {message}")]
    Csv { path: PathBuf, line: u64, message: String },
    /// A bad cell: the line and its column (the `--json` error's key).
    #[error("{path}:{line}: {message}")]
    Cell {
        path: PathBuf,
        line: u64,
        column: String,
        message: String,
    },
    /// A set the session refers to has no readings.
    #[error("{path}: key `{key}` names period set \"{set}\", but {periods} has no reading for it")]
    MissingSet {
        path: PathBuf,
        key: String,
        set: String,
        periods: PathBuf,
    },
    /// A set has too few readings (typed periods), or too few crossings (timestamps).
    #[error("{periods}: set \"{set}\" has {}", too_few_text(*.n, *.timestamps))]
    TooFew {
        periods: PathBuf,
        set: String,
        n: usize,
        /// The set is given as beam crossings in the timestamps file.
        timestamps: bool,
    },
}

/// What a set with too few readings lacks: typed periods and timestamp sets need
/// different things.
fn too_few_text(n: usize, timestamps: bool) -> String {
    if timestamps {
        format!(
            "{n} crossing(s); a period fit from timestamps needs at least 3 same-direction crossings (a capture of `plan`'s cycles per set, see docs/technician-guide.md): remove the set's rows and capture it again"
        )
    } else {
        format!("{n} reading(s); at least 3 are needed (the procedure asks for 10)")
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    session: Info,
    mass: Option<MassSpec>,
    com: Option<ComSpec>,
    com_load_cells: Option<LoadCellSpec>,
    table: TableSpec,
    #[serde(default)]
    fixture: Vec<FixtureSpec>,
    #[serde(default)]
    orientation: Vec<OrientationSpec>,
    periods: PeriodsSpec,
    /// `[prior]`: CAD mass properties (src/measure/prior.rs).
    prior: Option<crate::measure::prior::PriorSpec>,
}

/// `[session]`: free-text provenance.
#[derive(Debug, Clone, Default, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Info {
    #[serde(default)]
    pub payload: String,
    #[serde(default)]
    pub date: String,
    #[serde(default)]
    pub operator: String,
    /// Who checked the session (lab records, docs/lab.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checked_by: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MassSpec {
    value_kg: f64,
    u_kg: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ComSpec {
    #[serde(deserialize_with = "crate::io::exact_array")]
    value_m: [f64; 3],
    #[serde(deserialize_with = "crate::io::exact_array")]
    u_m: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TableSpec {
    timer_u_s: f64,
    stiffness_nm_per_rad: Option<f64>,
    stiffness_u: Option<f64>,
    calibration: Option<CalibrationSpec>,
    period_range_s: Option<[f64; 2]>,
    pendulum_id: Option<String>,
    timer_id: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationSpec {
    inertia_kg_m2: f64,
    inertia_u_kg_m2: f64,
    empty_set: String,
    loaded_set: String,
    certificate: Option<String>,
    /// A TOML date or a "YYYY-MM-DD" string.
    certificate_due: Option<toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FixtureSpec {
    name: String,
    tare_set: String,
    axis_u_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OrientationSpec {
    name: String,
    fixture: String,
    #[serde(deserialize_with = "crate::io::exact_array")]
    axis: [f64; 3],
    #[serde(deserialize_with = "crate::io::exact_array")]
    through_m: [f64; 3],
    axis_u_deg: Option<f64>,
    /// How the technician mounts the body, in words (`enter` shows it).
    mounting: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PeriodsSpec {
    file: String,
    timestamps_file: Option<String>,
    #[serde(default)]
    exclude: Vec<String>,
}

/// How the table stiffness is known.
#[derive(Debug, Clone, PartialEq)]
pub enum Stiffness {
    /// From an earlier calibration: k ± u (N·m/rad).
    Given { k_nm_per_rad: f64, u: f64 },
    /// Calibrated in this session with a body of certified MOI.
    Calibrated {
        inertia_kg_m2: f64,
        inertia_u_kg_m2: f64,
        empty_set: String,
        loaded_set: String,
    },
}

/// A fixture and its tare set.
#[derive(Debug, Clone, PartialEq)]
pub struct Fixture {
    pub name: String,
    pub tare_set: String,
    /// Standard uncertainty of the shaft-axis direction of every orientation mounted
    /// on it (rad; `None`: not given).
    pub axis_u_rad: Option<f64>,
}

/// One mounting of the body: the shaft axis as a unit direction and a point, in G.
#[derive(Debug, Clone, PartialEq)]
pub struct Orientation {
    /// Set name of the body's periods in this orientation.
    pub name: String,
    /// Index into [`Session::fixtures`].
    pub fixture: usize,
    /// Unit shaft-axis direction in G.
    pub axis_g: Vector3<f64>,
    /// A point of the shaft axis in G (m).
    pub through_g_m: Vector3<f64>,
    /// Standard uncertainty of the axis direction: each of two independent small
    /// rotations perpendicular to it (rad; the orientation's `axis_u_deg`, else its
    /// fixture's; `None`: given by neither).
    pub axis_u_rad: Option<f64>,
}

/// Centre of mass input: value and covariance in G (m, m²).
#[derive(Debug, Clone, PartialEq)]
pub struct ComInput {
    pub value_g_m: Vector3<f64>,
    pub covariance_m2: Matrix3<f64>,
    /// `[com]` or `[com_load_cells]`.
    pub source: String,
}

/// A checked measurement session with the statistics of every period set.
#[derive(Debug, Clone)]
pub struct Session {
    /// The session TOML.
    pub path: PathBuf,
    /// The periods CSV.
    pub periods_path: PathBuf,
    /// The timestamps CSV, if any.
    pub timestamps_path: Option<PathBuf>,
    pub info: Info,
    pub mass_kg: f64,
    pub mass_u_kg: f64,
    pub com: ComInput,
    pub timer_u_s: f64,
    pub stiffness: Stiffness,
    pub fixtures: Vec<Fixture>,
    pub orientations: Vec<Orientation>,
    /// Statistics of every set the session uses, by name.
    pub sets: BTreeMap<String, SetStats>,
    /// Raw readings by set (single-period sets).
    pub readings: BTreeMap<String, Vec<Reading>>,
    /// Warnings (each also meant for stderr).
    pub warnings: Vec<String>,
    /// The checked `[prior]`, if any.
    pub prior: Option<crate::measure::prior::Prior>,
    /// The instruments and the calibration certificate (lab records).
    pub instruments: Instruments,
}

/// `[table] pendulum_id`, `timer_id` and `[table.calibration] certificate`,
/// `certificate_due`: what the lab database records (docs/lab.md).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Instruments {
    pub pendulum_id: Option<String>,
    pub timer_id: Option<String>,
    pub certificate: Option<String>,
    pub certificate_due: Option<crate::date::Date>,
}

/// Options of [`Session::load`].
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// Readings to exclude, as (set, CSV line).
    pub exclude: Vec<(String, u64)>,
}

/// Parses `SET:LINE` (as printed in outlier warnings).
pub fn parse_exclude(s: &str) -> Option<(String, u64)> {
    let (set, line) = s.rsplit_once(':')?;
    // Lines count from 1, as an editor shows them.
    let line: u64 = line.trim().parse().ok().filter(|&l| l >= 1)?;
    Some((set.to_string(), line))
}

pub(crate) fn toml_err(path: &Path, text: &str, e: toml::de::Error) -> SessionError {
    let f = crate::io::TomlFault::new(text, &e);
    SessionError::Toml {
        path: path.to_path_buf(),
        line: f.line,
        key: f.key,
        message: f.message,
    }
}

/// Parses a number cell, with messages for the usual mistakes.
fn parse_number(cell: &str, what: &str) -> Result<f64, String> {
    let c = cell.trim();
    if c.is_empty() {
        return Err(format!("{what} is empty"));
    }
    match c.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!("{what} = \"{c}\" is not finite ({v})")),
        Err(_) => {
            let comma = crate::io::decimal_comma_hint(c);
            let hint = if !comma.is_empty() {
                comma
            } else if c.chars().any(|ch| ch.is_ascii_alphabetic()) {
                " (units or text in the cell? give a plain number in seconds)".into()
            } else {
                String::new()
            };
            Err(format!("{what} = \"{c}\" is not a number{hint}"))
        }
    }
}

/// A CSV file: its header and its rows with their line numbers.
pub(crate) type CsvTable = (Vec<String>, Vec<(u64, Vec<String>)>);

/// Reads a CSV with a header, returning (header, rows with their line numbers).
pub(crate) fn read_csv(path: &Path) -> Result<CsvTable, SessionError> {
    let text = crate::io::read_text(path).map_err(|source| SessionError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if text.trim().is_empty() {
        return Err(SessionError::Csv {
            path: path.to_path_buf(),
            line: 1,
            message: "file is empty: expected a header line".into(),
        });
    }
    let csv_text = crate::io::CsvText::new(&text);
    let text = &csv_text.text;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| SessionError::Csv {
            path: path.to_path_buf(),
            line: 1,
            message: e.to_string(),
        })?
        .iter()
        .map(|h| h.to_string())
        .collect();
    for (i, h) in header.iter().enumerate() {
        if !h.is_empty() && header[..i].contains(h) {
            return Err(SessionError::Csv {
                path: path.to_path_buf(),
                line: csv_text.record_line(0),
                message: format!("the header names column `{h}` twice"),
            });
        }
    }
    // A file separated by semicolons fails on its first row with decimal commas: the
    // header says why first.
    if let Some(sep) = crate::io::other_separator(&header) {
        return Err(SessionError::Csv {
            path: path.to_path_buf(),
            line: csv_text.record_line(0),
            message: crate::io::separator_message(sep, &header),
        });
    }
    // Lines are the editor's: from each record's byte offset, for any line ending
    // (the csv crate's own line counter is off by one after CRLF).
    let line_at = |pos: Option<&csv::Position>| csv_text.position_line(pos);
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| SessionError::Csv {
            path: path.to_path_buf(),
            line: line_at(e.position()),
            message: crate::io::csv_record_message(&e, &csv_text.text),
        })?;
        rows.push((line_at(rec.position()), rec.iter().map(|s| s.to_string()).collect()));
    }
    Ok((header, rows))
}

pub(crate) fn column(header: &[String], name: &str, path: &Path) -> Result<usize, SessionError> {
    header.iter().position(|h| h == name).ok_or_else(|| SessionError::Csv {
        path: path.to_path_buf(),
        line: 1,
        message: match crate::io::other_separator(header) {
            Some(sep) => crate::io::separator_message(sep, header),
            None => format!("header has no `{name}` column (found: {})", header.join(", ")),
        },
    })
}

impl Session {
    /// Every file the session was read from: outputs must never replace one.
    pub fn input_files(&self) -> Vec<PathBuf> {
        let mut v = vec![self.path.clone(), self.periods_path.clone()];
        v.extend(self.timestamps_path.clone());
        v
    }

    /// Reads and checks a session TOML and its CSV files.
    pub fn load(path: &Path, opts: &LoadOptions) -> Result<Session, SessionError> {
        let text = crate::io::read_text(path).map_err(|source| SessionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path, opts)
    }

    /// Checks a session given as TOML text; `path` locates the CSV files.
    ///
    /// One section at a time, in this order (the first error found is the one
    /// reported): table, fixtures, orientations, mass and CoM, periods, timestamps,
    /// then the sets the session references.
    pub fn from_toml(text: &str, path: &Path, opts: &LoadOptions) -> Result<Session, SessionError> {
        let f: File = toml::from_str(text).map_err(|e| toml_err(path, text, e))?;
        check_filled_in(&f, path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut warnings = Vec::new();
        let stiffness = check_table(&f.table, path)?;
        let instruments = check_instruments(&f.table, path)?;
        let fixtures = check_fixtures(&f.fixture, path)?;
        let orientations = check_orientations(&f.orientation, &fixtures, path, &mut warnings)?;
        let (mass, com) = check_mass_and_com(&f, path, &mut warnings)?;
        let periods = read_periods(&f.periods, f.table.period_range_s, dir, opts, path)?;
        let timestamps = read_timestamps(&f.periods, dir, &periods.readings, path)?;
        let referenced = referenced_sets(&stiffness, &fixtures, &orientations);
        let sets = set_statistics(
            &referenced,
            &periods,
            &timestamps,
            (f.table.timer_u_s, f.table.period_range_s),
            path,
            &mut warnings,
        )?;
        warnings.extend(unused_set_warnings(&sets, &periods, &timestamps));
        Ok(Session {
            path: path.to_path_buf(),
            periods_path: periods.path,
            timestamps_path: timestamps.path,
            info: f.session,
            mass_kg: mass.value_kg,
            mass_u_kg: mass.u_kg,
            com,
            timer_u_s: f.table.timer_u_s,
            stiffness,
            fixtures,
            orientations,
            sets,
            readings: periods.readings,
            warnings,
            prior: f.prior.as_ref().map(|p| p.check(path)).transpose()?,
            instruments,
        })
    }
}

/// Refuses a session whose values `spinbal template` leaves to fill in (written as
/// `nan`, [`crate::measure::template`]), naming every such key at once.
fn check_filled_in(f: &File, path: &Path) -> Result<(), SessionError> {
    let mut keys: Vec<&str> = Vec::new();
    if f.mass.as_ref().is_some_and(|m| m.value_kg.is_nan()) {
        keys.push("mass.value_kg");
    }
    if f.com.as_ref().is_some_and(|c| c.value_m.iter().any(|v| v.is_nan())) {
        keys.push("com.value_m");
    }
    if f.table.calibration.as_ref().is_some_and(|c| c.inertia_kg_m2.is_nan()) {
        keys.push("table.calibration.inertia_kg_m2");
    }
    match keys.first() {
        None => Ok(()),
        Some(first) => Err(key_err(
            path,
            first,
            "nan".into(),
            &format!(
                "is not filled in (the template's placeholder `nan`); fill in {} before measuring",
                keys.join(", ")
            ),
        )),
    }
}

/// Checks everything a session TOML states before any period exists (the table, the
/// fixtures, the orientations, the mass and the CoM, the values to fill in): `enter`
/// calls it before the first reading. Returns the warnings.
pub fn check_before_readings(path: &Path) -> Result<Vec<String>, SessionError> {
    let text = crate::io::read_text(path).map_err(|source| SessionError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let f: File = toml::from_str(&text).map_err(|e| toml_err(path, &text, e))?;
    check_filled_in(&f, path)?;
    let mut warnings = Vec::new();
    check_table(&f.table, path)?;
    let fixtures = check_fixtures(&f.fixture, path)?;
    check_orientations(&f.orientation, &fixtures, path, &mut warnings)?;
    check_mass_and_com(&f, path, &mut warnings)?;
    if let Some(p) = &f.prior {
        p.check(path)?;
    }
    Ok(warnings)
}

/// The error of a session TOML key: its value and what is wrong with it.
fn key_err(path: &Path, key: &str, value: String, problem: &str) -> SessionError {
    SessionError::Key {
        path: path.to_path_buf(),
        key: key.to_string(),
        value,
        problem: problem.to_string(),
    }
}

/// The error of a CSV line.
fn csv_err(path: &Path, line: u64, message: String) -> SessionError {
    SessionError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    }
}

#[cfg(test)]
mod tests;
