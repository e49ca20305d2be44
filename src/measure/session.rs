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
    /// A set the session refers to has no readings.
    #[error("{path}: key `{key}` names period set \"{set}\", but {periods} has no reading for it")]
    MissingSet {
        path: PathBuf,
        key: String,
        set: String,
        periods: PathBuf,
    },
    /// A set has too few readings.
    #[error("{periods}: set \"{set}\" has {n} reading(s); at least 3 are needed (the procedure asks for 10)")]
    TooFew { periods: PathBuf, set: String, n: usize },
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
    Some((set.to_string(), line.trim().parse().ok()?))
}

fn toml_err(path: &Path, text: &str, e: toml::de::Error) -> SessionError {
    SessionError::Toml {
        path: path.to_path_buf(),
        line: crate::io::toml_error_at(text, &e),
        message: crate::io::toml_error_line(text, &e),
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
            let hint = if c.contains(',') && c.replace(',', ".").parse::<f64>().is_ok() {
                " (a decimal comma? write 1.6021, not 1,6021)"
            } else if c.chars().any(|ch| ch.is_ascii_alphabetic()) {
                " (units or text in the cell? give a plain number in seconds)"
            } else {
                ""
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
    // Lines are the editor's: from each record's byte offset, for any line ending
    // (the csv crate's own line counter is off by one after CRLF).
    let line_at = |pos: Option<&csv::Position>| csv_text.position_line(pos);
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| SessionError::Csv {
            path: path.to_path_buf(),
            line: line_at(e.position()),
            message: crate::io::csv_record_message(&e),
        })?;
        rows.push((line_at(rec.position()), rec.iter().map(|s| s.to_string()).collect()));
    }
    Ok((header, rows))
}

pub(crate) fn column(header: &[String], name: &str, path: &Path) -> Result<usize, SessionError> {
    header.iter().position(|h| h == name).ok_or_else(|| SessionError::Csv {
        path: path.to_path_buf(),
        line: 1,
        message: format!("header has no `{name}` column (found: {})", header.join(", ")),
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
        let timestamps = read_timestamps(&f.periods, dir, &periods.readings)?;
        let referenced = referenced_sets(&stiffness, &fixtures, &orientations);
        let sets = set_statistics(
            &referenced,
            &periods,
            &timestamps,
            f.table.timer_u_s,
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

/// `[table]`: the timer uncertainty, the stiffness (given or calibrated) and the
/// optional plausible period range.
fn check_table(t: &TableSpec, path: &Path) -> Result<Stiffness, SessionError> {
    check_timer(t.timer_u_s, path)?;
    let stiffness = match (&t.calibration, t.stiffness_nm_per_rad) {
        (Some(_), Some(_)) => {
            return Err(key_err(
                path,
                "table.stiffness_nm_per_rad",
                t.stiffness_nm_per_rad.map_or(String::new(), crate::format::value_text),
                "give either a stiffness or a [table.calibration], not both",
            ));
        }
        (None, None) => {
            return Err(key_err(
                path,
                "table",
                "(no stiffness)".into(),
                "missing `stiffness_nm_per_rad` (with `stiffness_u`) or a [table.calibration] section",
            ));
        }
        (None, Some(k)) => given_stiffness(k, t.stiffness_u, path)?,
        (Some(c), None) => calibrated_stiffness(c, path)?,
    };
    if let Some([lo, hi]) = t.period_range_s
        && !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi)
    {
        return Err(key_err(
            path,
            "table.period_range_s",
            format!("[{lo}, {hi}]"),
            "must be [min, max] with 0 ≤ min < max",
        ));
    }
    Ok(stiffness)
}

/// The instrument ids and the certificate; `certificate_due` a date `YYYY-MM-DD`.
fn check_instruments(t: &TableSpec, path: &Path) -> Result<Instruments, SessionError> {
    const KEY: &str = "table.calibration.certificate_due";
    let cal = t.calibration.as_ref();
    let due = match cal.and_then(|c| c.certificate_due.as_ref()) {
        None => None,
        Some(toml::Value::String(text)) => Some(
            text.parse()
                .map_err(|e: crate::date::DateError| key_err(path, KEY, format!("\"{text}\""), &e.problem()))?,
        ),
        // NOTE: an unquoted TOML date (`certificate_due = 2027-03-01`) is read by its
        // text; a time of day or an offset makes it no plain date.
        Some(toml::Value::Datetime(dt)) => Some(
            dt.to_string()
                .parse()
                .map_err(|e: crate::date::DateError| key_err(path, KEY, dt.to_string(), &e.problem()))?,
        ),
        Some(other) => return Err(key_err(path, KEY, other.to_string(), "must be a date YYYY-MM-DD")),
    };
    Ok(Instruments {
        pendulum_id: t.pendulum_id.clone(),
        timer_id: t.timer_id.clone(),
        certificate: cal.and_then(|c| c.certificate.clone()),
        certificate_due: due,
    })
}

/// `table.timer_u_s`: a positive number of seconds, and not milliseconds.
fn check_timer(timer_u_s: f64, path: &Path) -> Result<(), SessionError> {
    // NOTE: no timer is perfect, and the timer's u floors every set's u and scales the
    // missed-crossing check of timestamp fits: zero would switch both off.
    if !(timer_u_s.is_finite() && timer_u_s > 0.0) {
        return Err(key_err(
            path,
            "table.timer_u_s",
            crate::format::value_text(timer_u_s),
            "must be a positive number of seconds (no timer is perfect: a photogate reads to ~1e-4 s)",
        ));
    }
    // NOTE: a stopwatch or photogate reads a ~1 s period to well under 0.1 s; more
    // is a unit mistake (ms for s) that would swamp every other input.
    if timer_u_s > 0.1 {
        return Err(key_err(
            path,
            "table.timer_u_s",
            crate::format::value_text(timer_u_s),
            "is above 0.1 s: the unit is seconds (a period reading's standard uncertainty)",
        ));
    }
    Ok(())
}

/// `table.stiffness_nm_per_rad` with `table.stiffness_u`.
fn given_stiffness(k: f64, u: Option<f64>, path: &Path) -> Result<Stiffness, SessionError> {
    let u = u.ok_or_else(|| {
        key_err(
            path,
            "table.stiffness_u",
            "(missing)".into(),
            "a given stiffness needs its standard uncertainty",
        )
    })?;
    if !(k.is_finite() && k > 0.0) {
        return Err(key_err(
            path,
            "table.stiffness_nm_per_rad",
            crate::format::value_text(k),
            "must be a positive number",
        ));
    }
    if !(u.is_finite() && u >= 0.0) {
        return Err(key_err(
            path,
            "table.stiffness_u",
            crate::format::value_text(u),
            "must be a non-negative number",
        ));
    }
    check_relative_u(u, k, "table.stiffness_u", path)?;
    Ok(Stiffness::Given { k_nm_per_rad: k, u })
}

/// `[table.calibration]`: the certified body and its two period sets.
fn calibrated_stiffness(c: &CalibrationSpec, path: &Path) -> Result<Stiffness, SessionError> {
    if !(c.inertia_kg_m2.is_finite() && c.inertia_kg_m2 > 0.0) {
        return Err(key_err(
            path,
            "table.calibration.inertia_kg_m2",
            crate::format::value_text(c.inertia_kg_m2),
            "must be a positive number",
        ));
    }
    if !(c.inertia_u_kg_m2.is_finite() && c.inertia_u_kg_m2 >= 0.0) {
        return Err(key_err(
            path,
            "table.calibration.inertia_u_kg_m2",
            crate::format::value_text(c.inertia_u_kg_m2),
            "must be a non-negative number",
        ));
    }
    check_relative_u(
        c.inertia_u_kg_m2,
        c.inertia_kg_m2,
        "table.calibration.inertia_u_kg_m2",
        path,
    )?;
    Ok(Stiffness::Calibrated {
        inertia_kg_m2: c.inertia_kg_m2,
        inertia_u_kg_m2: c.inertia_u_kg_m2,
        empty_set: c.empty_set.clone(),
        loaded_set: c.loaded_set.clone(),
    })
}

/// `[[fixture]]`: names unique.
fn check_fixtures(specs: &[FixtureSpec], path: &Path) -> Result<Vec<Fixture>, SessionError> {
    let mut names = BTreeSet::new();
    let mut fixtures = Vec::new();
    for (i, fx) in specs.iter().enumerate() {
        if !names.insert(fx.name.clone()) {
            return Err(key_err(
                path,
                &format!("fixture[{i}].name"),
                format!("\"{}\"", fx.name),
                "duplicate fixture name",
            ));
        }
        fixtures.push(Fixture {
            name: fx.name.clone(),
            tare_set: fx.tare_set.clone(),
            axis_u_rad: fx
                .axis_u_deg
                .map(|d| check_axis_u(d, &format!("fixture[{i}].axis_u_deg"), path))
                .transpose()?,
        });
    }
    Ok(fixtures)
}

/// `[[orientation]]`: names unique, fixtures known, at least one (fewer than six
/// independent axes make a partial measurement, src/measure/determined.rs).
fn check_orientations(
    specs: &[OrientationSpec],
    fixtures: &[Fixture],
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<Orientation>, SessionError> {
    let mut names = BTreeSet::new();
    let mut orientations = Vec::new();
    for (i, o) in specs.iter().enumerate() {
        if !names.insert(o.name.clone()) {
            return Err(key_err(
                path,
                &format!("orientation[{i}].name"),
                format!("\"{}\"", o.name),
                "duplicate orientation name",
            ));
        }
        orientations.push(check_orientation(i, o, fixtures, path, warnings)?);
    }
    if orientations.is_empty() {
        return Err(key_err(
            path,
            "orientation",
            "(none)".into(),
            "at least one [[orientation]] is needed (six independent axes, e.g. x, y, z and three 45° axes, for the full tensor)",
        ));
    }
    Ok(orientations)
}

/// One `[[orientation]]`: its fixture, a non-zero axis (normalised, with a warning
/// when it was not a unit vector) and a finite point of the shaft axis.
fn check_orientation(
    i: usize,
    o: &OrientationSpec,
    fixtures: &[Fixture],
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Orientation, SessionError> {
    let fixture = fixtures.iter().position(|fx| fx.name == o.fixture).ok_or_else(|| {
        key_err(
            path,
            &format!("orientation[{i}].fixture"),
            format!("\"{}\"", o.fixture),
            &format!(
                "unknown fixture (known: {})",
                fixtures.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    let a = Vector3::from(o.axis);
    let n = a.norm();
    if !(n.is_finite() && n > 1e-9) {
        return Err(key_err(
            path,
            &format!("orientation[{i}].axis"),
            format!("{:?}", o.axis),
            "must be a non-zero direction",
        ));
    }
    if (n - 1.0).abs() > 1e-6 {
        warnings.push(format!(
            "{}: orientation \"{}\" axis {:?} has length {n:.6}; normalised",
            path.display(),
            o.name,
            o.axis
        ));
    }
    let p = Vector3::from(o.through_m);
    if !p.iter().all(|v| v.is_finite()) {
        return Err(key_err(
            path,
            &format!("orientation[{i}].through_m"),
            format!("{:?}", o.through_m),
            "must be finite",
        ));
    }
    let axis_u_rad = match o.axis_u_deg {
        Some(d) => Some(check_axis_u(d, &format!("orientation[{i}].axis_u_deg"), path)?),
        None => fixtures[fixture].axis_u_rad,
    };
    Ok(Orientation {
        name: o.name.clone(),
        fixture,
        axis_g: a / n,
        through_g_m: p,
        axis_u_rad,
    })
}

/// Largest axis-direction uncertainty a session may state, degrees.
// NOTE: fixtures hold the shaft axis to 0.1–0.3°; at 2° the neglected second-order
// term of a tilt a, a²·(I_⊥ − I_u), reaches a tenth of the first-order one on the
// example's 45° axes, and the linear (GUM) propagation stops being a fair summary.
pub const MAX_AXIS_U_DEG: f64 = 2.0;

/// An `axis_u_deg` value in (0, [`MAX_AXIS_U_DEG`]], returned in radians.
fn check_axis_u(deg: f64, key: &str, path: &Path) -> Result<f64, SessionError> {
    if !(deg.is_finite() && deg > 0.0) {
        return Err(key_err(
            path,
            key,
            crate::format::value_text(deg),
            "must be a positive number of degrees (no fixture holds the shaft axis perfectly; 0.1–0.3° is typical)",
        ));
    }
    if deg > MAX_AXIS_U_DEG {
        return Err(key_err(
            path,
            key,
            crate::format::value_text(deg),
            &format!(
                "is above {MAX_AXIS_U_DEG}°: the linear propagation of a tilt is no longer valid there (the unit is degrees; a fixture holds the axis to 0.1–0.3°)"
            ),
        ));
    }
    Ok(deg.to_radians())
}

/// The payload mass and its standard uncertainty (kg).
#[derive(Debug, Clone, Copy)]
struct Mass {
    value_kg: f64,
    u_kg: f64,
}

/// `[mass]` and `[com]` or `[com_load_cells]` (whose readings give the mass too when
/// `[mass]` is absent).
fn check_mass_and_com(f: &File, path: &Path, warnings: &mut Vec<String>) -> Result<(Mass, ComInput), SessionError> {
    let mut mass = match &f.mass {
        Some(m) => check_mass(m, path)?,
        None => Mass {
            value_kg: f64::NAN,
            u_kg: f64::NAN,
        },
    };
    let com = match (&f.com, &f.com_load_cells) {
        (Some(_), Some(_)) => {
            return Err(key_err(
                path,
                "com_load_cells",
                "(section)".into(),
                "give either [com] or [com_load_cells], not both",
            ));
        }
        (None, None) => {
            return Err(key_err(
                path,
                "com",
                "(missing)".into(),
                "the CoM is needed: give [com] or [com_load_cells]",
            ));
        }
        (Some(c), None) => check_com(c, path)?,
        (None, Some(lc)) => {
            let (com, cells_mass) = com_of_load_cells(lc, path, warnings)?;
            if f.mass.is_none() {
                mass = cells_mass;
            }
            com
        }
    };
    if !mass.value_kg.is_finite() {
        return Err(key_err(
            path,
            "mass",
            "(missing)".into(),
            "give [mass] value_kg and u_kg (or load-cell readings)",
        ));
    }
    Ok((mass, com))
}

/// Heaviest payload a session may give (kg).
// NOTE: a tonne: the torsion tables this tool reads carry payloads of a few kg to tens of
// kg; above a tonne is a unit mistake (grams as kg). `value_kg = 1e300` was reported as
// "the orientation axes are not independent" (the tensor overflowed).
const MAX_MASS_KG: f64 = 1000.0;

/// `[mass]`: a positive value up to [`MAX_MASS_KG`] with a non-negative uncertainty.
fn check_mass(m: &MassSpec, path: &Path) -> Result<Mass, SessionError> {
    if !(m.value_kg.is_finite() && m.value_kg > 0.0) {
        return Err(key_err(
            path,
            "mass.value_kg",
            crate::format::value_text(m.value_kg),
            "must be a positive number",
        ));
    }
    if m.value_kg > MAX_MASS_KG {
        let at_most = |v: &[f64]| v[0] <= MAX_MASS_KG;
        let why = crate::units::hint(&[m.value_kg], at_most, "kilograms", &crate::units::MASS_MISTAKES)
            .unwrap_or_else(|| "check its unit".into());
        return Err(key_err(
            path,
            "mass.value_kg",
            crate::format::value_text(m.value_kg),
            &format!("must be at most {MAX_MASS_KG} kg: {why}"),
        ));
    }
    if !(m.u_kg.is_finite() && m.u_kg >= 0.0) {
        return Err(key_err(
            path,
            "mass.u_kg",
            crate::format::value_text(m.u_kg),
            "must be a non-negative number",
        ));
    }
    check_relative_u(m.u_kg, m.value_kg, "mass.u_kg", path)?;
    Ok(Mass {
        value_kg: m.value_kg,
        u_kg: m.u_kg,
    })
}

/// Largest standard uncertainty of a CoM coordinate (m).
// NOTE: at 10 mm the dropped second-order term m·u² of a 3.4 kg payload is 3.4e-4
// kg·m², 3 % of its MOIs and a hundred times its POI tolerance: past that the linear
// propagation (and the measurement) means nothing.
pub const MAX_COM_U_M: f64 = 0.01;

/// Largest relative standard uncertainty of the mass, the stiffness and the
/// calibration body's MOI.
// NOTE: a lab knows each to well under 1 %; at 10 % the linear propagation of the
// ratios k·T² and m·d² is off by ~1 % of the u itself, and the number is a unit slip.
pub const MAX_RELATIVE_U: f64 = 0.1;

/// Refuses a standard uncertainty `u` above [`MAX_RELATIVE_U`] of its `value`.
fn check_relative_u(u: f64, value: f64, key: &str, path: &Path) -> Result<(), SessionError> {
    if u > MAX_RELATIVE_U * value.abs() {
        return Err(key_err(
            path,
            key,
            crate::format::value_text(u),
            &format!(
                "is more than {:.0} % of its value {} (limit {}): a standard uncertainty, in the value's unit",
                MAX_RELATIVE_U * 100.0,
                crate::format::value_text(value),
                crate::format::value_text(MAX_RELATIVE_U * value.abs())
            ),
        ));
    }
    Ok(())
}

/// `[com]`: a finite CoM in metres with independent standard uncertainties.
fn check_com(c: &ComSpec, path: &Path) -> Result<ComInput, SessionError> {
    for k in 0..3 {
        if !c.value_m[k].is_finite() {
            return Err(key_err(
                path,
                "com.value_m",
                format!("{:?}", c.value_m),
                "must be finite",
            ));
        }
        // NOTE: a small payload's CoM is within centimetres of G's origin;
        // a metre is a unit mistake (mm for m).
        if c.value_m[k].abs() > 1.0 {
            let within = |v: &[f64]| v.iter().all(|x| x.abs() <= 1.0);
            let hint = crate::units::hint(&c.value_m, within, "metres", &crate::units::LENGTH_MISTAKES)
                .unwrap_or_else(|| "the unit is metres".into());
            return Err(key_err(
                path,
                "com.value_m",
                format!("{:?}", c.value_m),
                &format!("is more than 1 m from the origin: {hint}"),
            ));
        }
        if !(c.u_m[k].is_finite() && c.u_m[k] >= 0.0) {
            return Err(key_err(path, "com.u_m", format!("{:?}", c.u_m), "must be non-negative"));
        }
        if c.u_m[k] > MAX_COM_U_M {
            return Err(key_err(
                path,
                "com.u_m",
                format!("{:?}", c.u_m),
                &format!(
                    "is above {} m: the parallel-axis correction m·d² is quadratic in the CoM and its linear propagation drops an m·u² term that large (the unit is metres; a CoM table reads to ~0.1 mm)",
                    MAX_COM_U_M
                ),
            ));
        }
    }
    let u = Vector3::from(c.u_m);
    Ok(ComInput {
        value_g_m: Vector3::from(c.value_m),
        covariance_m2: Matrix3::from_diagonal(&u.component_mul(&u)),
        source: "[com]".into(),
    })
}

/// `[com_load_cells]`: the CoM and the mass from the load-cell readings.
fn com_of_load_cells(
    lc: &LoadCellSpec,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<(ComInput, Mass), SessionError> {
    let r = com_from_load_cells(lc).map_err(|e| key_err(path, "com_load_cells", "(section)".into(), &e.to_string()))?;
    warnings.extend(r.warnings.iter().map(|w| format!("{}: {w}", path.display())));
    let com = ComInput {
        value_g_m: r.com_g_m,
        covariance_m2: r.covariance_m2,
        source: "[com_load_cells]".into(),
    };
    let mass = Mass {
        value_kg: r.mass_kg,
        u_kg: r.mass_u_kg,
    };
    Ok((com, mass))
}

/// The periods CSV, read and checked: the readings of every set.
struct PeriodFile {
    path: PathBuf,
    readings: BTreeMap<String, Vec<Reading>>,
}

/// The columns of a periods CSV that the readings come from.
#[derive(Debug, Clone, Copy)]
struct PeriodColumns {
    set: usize,
    period: usize,
    repeat: Option<usize>,
}

/// `[periods]`: reads the CSV, applies the audit columns and the exclusions (from the
/// command line and the session), and checks that every exclusion names a reading.
fn read_periods(
    spec: &PeriodsSpec,
    range_s: Option<[f64; 2]>,
    dir: &Path,
    opts: &LoadOptions,
    path: &Path,
) -> Result<PeriodFile, SessionError> {
    if spec.file.trim().is_empty() {
        return Err(key_err(
            path,
            "periods.file",
            "\"\"".into(),
            "is empty: name the periods CSV",
        ));
    }
    let periods_path = dir.join(&spec.file);
    let (header, rows) = read_csv(&periods_path)?;
    let cols = PeriodColumns {
        set: column(&header, "set", &periods_path)?,
        period: column(&header, "period_s", &periods_path)?,
        repeat: header.iter().position(|h| h == "repeat"),
    };
    let exclude = exclusions(spec, opts, path)?;
    let audit = supersession(&header, &rows, cols.set, cols.repeat, cols.period, &periods_path)?;
    let readings = period_readings(&rows, cols, &audit, &exclude, range_s, &periods_path)?;
    check_exclusions(&exclude, &readings, &rows, cols.set, &audit, &periods_path)?;
    Ok(PeriodFile {
        path: periods_path,
        readings,
    })
}

/// The readings to exclude: `--exclude` first, then `periods.exclude`.
fn exclusions(spec: &PeriodsSpec, opts: &LoadOptions, path: &Path) -> Result<Vec<(String, u64)>, SessionError> {
    let mut exclude: Vec<(String, u64)> = opts.exclude.clone();
    for (i, e) in spec.exclude.iter().enumerate() {
        exclude.push(parse_exclude(e).ok_or_else(|| {
            key_err(
                path,
                &format!("periods.exclude[{i}]"),
                format!("\"{e}\""),
                "expected \"SET:LINE\", e.g. \"Ixx:12\"",
            )
        })?);
    }
    Ok(exclude)
}

/// Every row of the periods CSV that is a reading, by set, each checked.
fn period_readings(
    rows: &[(u64, Vec<String>)],
    cols: PeriodColumns,
    audit: &Audit,
    exclude: &[(String, u64)],
    range_s: Option<[f64; 2]>,
    path: &Path,
) -> Result<BTreeMap<String, Vec<Reading>>, SessionError> {
    let mut readings: BTreeMap<String, Vec<Reading>> = BTreeMap::new();
    let mut seen_repeat: BTreeMap<(String, String), u64> = BTreeMap::new();
    for (line, row) in rows {
        let set = row[cols.set].clone();
        if set.is_empty() {
            return Err(csv_err(path, *line, "`set` is empty".into()));
        }
        // A withdrawal (`undo`) row and a reading a later row supersedes are kept in
        // the file for the audit trail but are not readings (docs/technician-guide.md).
        if audit.withdrawals.contains(line) || audit.superseded_lines.contains(line) {
            if let Some(cr) = cols.repeat
                && let Some(prev) = seen_repeat.insert((set.clone(), row[cr].clone()), *line)
            {
                return Err(csv_err(
                    path,
                    *line,
                    format!("duplicate row: set \"{set}\" repeat {} already on line {prev}", row[cr]),
                ));
            }
            continue;
        }
        let p = period_value(&row[cols.period], range_s).map_err(|m| csv_err(path, *line, m))?;
        if let Some(cr) = cols.repeat {
            check_repeat(&set, &row[cr], *line, &mut seen_repeat).map_err(|m| csv_err(path, *line, m))?;
        }
        let excluded = exclude.iter().any(|(s, l)| *s == set && l == line);
        readings.entry(set).or_default().push(Reading {
            period_s: p,
            line: *line,
            excluded,
        });
    }
    Ok(readings)
}

/// One `period_s` cell: a positive number within the session's plausible range.
fn period_value(cell: &str, range_s: Option<[f64; 2]>) -> Result<f64, String> {
    let p = parse_number(cell, "period_s")?;
    if p <= 0.0 {
        return Err(format!("period_s = {p} must be positive"));
    }
    if let Some([lo, hi]) = range_s
        && !(lo..=hi).contains(&p)
    {
        return Err(format!(
            "period_s = {p} is outside the session's plausible range [{lo}, {hi}] s (table.period_range_s)"
        ));
    }
    Ok(p)
}

/// One `repeat` cell: empty or a repeat number, not already given for the set.
fn check_repeat(set: &str, repeat: &str, line: u64, seen: &mut BTreeMap<(String, String), u64>) -> Result<(), String> {
    if !repeat.is_empty() && !repeat.parse::<u64>().is_ok_and(|n| n >= 1) {
        return Err(format!("repeat = \"{repeat}\" is not a repeat number (1, 2, 3, …)"));
    }
    if let Some(prev) = seen.insert((set.to_string(), repeat.to_string()), line) {
        return Err(format!(
            "duplicate row: set \"{set}\" repeat {repeat} already on line {prev}"
        ));
    }
    Ok(())
}

/// Refuses an exclusion that names no reading of its set.
fn check_exclusions(
    exclude: &[(String, u64)],
    readings: &BTreeMap<String, Vec<Reading>>,
    rows: &[(u64, Vec<String>)],
    c_set: usize,
    audit: &Audit,
    path: &Path,
) -> Result<(), SessionError> {
    for (s, l) in exclude {
        if readings.get(s).is_some_and(|r| r.iter().any(|x| x.line == *l)) {
            continue;
        }
        let holds = rows
            .iter()
            .find(|(line, _)| line == l)
            .map_or("no reading".to_string(), |(_, r)| {
                format!("a reading of set \"{}\"", r[c_set])
            });
        let why = if audit.superseded_lines.contains(l) || audit.withdrawals.contains(l) {
            "that line is superseded (undone or corrected) and not used anyway".to_string()
        } else {
            format!(
                "that line holds no reading of that set (line {l} holds {holds}; lines are the editor's, counting from 1 with the header)"
            )
        };
        return Err(csv_err(path, *l, format!("exclude {s}:{l}: {why}")));
    }
    Ok(())
}

/// The optional timestamps CSV: beam crossings by set, with each crossing's editor
/// line (for the fit's residual check).
#[derive(Default)]
struct TimestampFile {
    path: Option<PathBuf>,
    crossings: BTreeMap<String, Vec<Crossing>>,
    lines: BTreeMap<String, Vec<u64>>,
}

/// Header of a new timestamps file: the contract's `set,t_s,amplitude`, then the cycle
/// number and where each crossing came from.
pub const TIMESTAMPS_HEADER: [&str; 5] = ["set", "t_s", "amplitude", "cycle", "source"];

/// `periods.timestamps_file`: crossings in time order, no set given both ways.
fn read_timestamps(
    spec: &PeriodsSpec,
    dir: &Path,
    readings: &BTreeMap<String, Vec<Reading>>,
) -> Result<TimestampFile, SessionError> {
    let mut ts = TimestampFile {
        path: spec.timestamps_file.as_ref().map(|p| dir.join(p)),
        ..TimestampFile::default()
    };
    let Some(tp) = ts.path.clone() else {
        return Ok(ts);
    };
    let (h, rows) = read_csv(&tp)?;
    let cs = column(&h, "set", &tp)?;
    let ct = column(&h, "t_s", &tp)?;
    let ca = h.iter().position(|x| x == "amplitude");
    let cc = h.iter().position(|x| x == "cycle");
    for (line, row) in &rows {
        let err = |message: String| csv_err(&tp, *line, message);
        let t_s = parse_number(&row[ct], "t_s").map_err(err)?;
        let amplitude = match ca {
            Some(c) if !row[c].is_empty() => Some(parse_number(&row[c], "amplitude").map_err(err)?),
            _ => None,
        };
        let cycle = match cc {
            Some(c) if !row[c].is_empty() => Some(
                row[c]
                    .parse::<u64>()
                    .map_err(|_| err(format!("cycle = \"{}\" is not a whole number", row[c])))?,
            ),
            _ => None,
        };
        let v = ts.crossings.entry(row[cs].clone()).or_default();
        if let Some(last) = v.last() {
            if t_s <= last.t_s {
                return Err(err(format!(
                    "t_s = {t_s} is not after the previous crossing ({})",
                    last.t_s
                )));
            }
            if last.cycle.is_some() != cycle.is_some() || cycle.zip(last.cycle).is_some_and(|(c, l)| c <= l) {
                return Err(err(format!(
                    "cycle = {}: every crossing of set \"{}\" needs a cycle number, each above the previous ({})",
                    cycle.map_or("(empty)".into(), |c| c.to_string()),
                    row[cs],
                    last.cycle.map_or("(empty)".into(), |c| c.to_string())
                )));
            }
        }
        v.push(Crossing { t_s, amplitude, cycle });
        ts.lines.entry(row[cs].clone()).or_default().push(*line);
    }
    if let Some(s) = ts.crossings.keys().find(|s| readings.contains_key(*s)) {
        return Err(csv_err(
            &tp,
            1,
            format!("set \"{s}\" is given both as periods and as timestamps"),
        ));
    }
    Ok(ts)
}

/// Every set the session names, with the key that names it: the calibration sets,
/// the fixtures' tares and the orientations.
fn referenced_sets(stiffness: &Stiffness, fixtures: &[Fixture], orientations: &[Orientation]) -> Vec<(String, String)> {
    let mut referenced: Vec<(String, String)> = Vec::new();
    if let Stiffness::Calibrated {
        empty_set, loaded_set, ..
    } = stiffness
    {
        referenced.push(("table.calibration.empty_set".into(), empty_set.clone()));
        referenced.push(("table.calibration.loaded_set".into(), loaded_set.clone()));
    }
    for (i, fx) in fixtures.iter().enumerate() {
        referenced.push((format!("fixture[{i}].tare_set"), fx.tare_set.clone()));
    }
    for (i, o) in orientations.iter().enumerate() {
        referenced.push((format!("orientation[{i}].name"), o.name.clone()));
    }
    referenced
}

/// The statistics of every referenced set: each must exist, with enough readings.
fn set_statistics(
    referenced: &[(String, String)],
    periods: &PeriodFile,
    timestamps: &TimestampFile,
    timer_u_s: f64,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<BTreeMap<String, SetStats>, SessionError> {
    let mut sets = BTreeMap::new();
    for (k, s) in referenced {
        if sets.contains_key(s) {
            continue;
        }
        let st = match timestamps.crossings.get(s) {
            Some(c) => timestamp_set_stats(s, c, timestamps, timer_u_s)?,
            None => {
                let r = periods.readings.get(s).ok_or_else(|| SessionError::MissingSet {
                    path: path.to_path_buf(),
                    key: k.clone(),
                    set: s.clone(),
                    periods: periods.path.clone(),
                })?;
                period_set_stats(s, r, &periods.path, timer_u_s, warnings)?
            }
        };
        sets.insert(s.clone(), st);
    }
    Ok(sets)
}

/// A set given as beam crossings: the checked least-squares period fit.
fn timestamp_set_stats(
    s: &str,
    c: &[Crossing],
    timestamps: &TimestampFile,
    timer_u_s: f64,
) -> Result<SetStats, SessionError> {
    check_timestamp_fit(
        s,
        c,
        timestamps.lines.get(s).map_or(&[][..], |v| v.as_slice()),
        timer_u_s,
        timestamps.path.as_deref().unwrap_or(Path::new("")),
    )?;
    fit_timestamps(s, c, timer_u_s).ok_or_else(|| SessionError::TooFew {
        periods: timestamps.path.clone().unwrap_or_default(),
        set: s.to_string(),
        n: c.len(),
    })
}

/// A set given as period readings: at least 3 (10 asked), outliers reported and kept.
fn period_set_stats(
    s: &str,
    r: &[Reading],
    periods_path: &Path,
    timer_u_s: f64,
    warnings: &mut Vec<String>,
) -> Result<SetStats, SessionError> {
    let st = set_stats(s, r, timer_u_s);
    if st.n < 3 {
        return Err(SessionError::TooFew {
            periods: periods_path.to_path_buf(),
            set: s.to_string(),
            n: st.n,
        });
    }
    if st.n < 10 {
        warnings.push(format!(
            "{}: set \"{s}\" has {} readings; the procedure asks for 10",
            periods_path.display(),
            st.n
        ));
    }
    for l in &st.outlier_lines {
        let v = r.iter().find(|x| x.line == *l).map_or(f64::NAN, |x| x.period_s);
        warnings.push(format!(
            "{}:{l}: set \"{s}\" reading {v} s is an outlier (modified z-score > {}); kept — exclude it with --exclude {s}:{l}",
            periods_path.display(),
            crate::measure::pendulum::OUTLIER_Z
        ));
    }
    Ok(st)
}

/// A set the session never names is reported, not refused: a session measured with a
/// calibrated table keeps its calibration readings when it moves to a given stiffness
/// (docs/measurement.md).
fn unused_set_warnings(
    sets: &BTreeMap<String, SetStats>,
    periods: &PeriodFile,
    timestamps: &TimestampFile,
) -> Vec<String> {
    periods
        .readings
        .keys()
        .chain(timestamps.crossings.keys())
        .filter(|s| !sets.contains_key(*s))
        .map(|s| format!("{}: set \"{s}\" is not used by the session", periods.path.display()))
        .collect()
}

/// Refuses a timestamp run in which [`crate::measure::pendulum::off_line_crossing`] finds a
/// crossing (the rule `capture` applies before writing): one more than
/// [`crate::measure::pendulum::TIMESTAMP_RESIDUAL_K`] timer u off the line: a missed or
/// extra beam crossing, which would otherwise shift the period by percents with no
/// warning. Names the set and the suspect crossing's line.
fn check_timestamp_fit(
    set: &str,
    c: &[Crossing],
    lines: &[u64],
    timer_u_s: f64,
    path: &Path,
) -> Result<(), SessionError> {
    use crate::measure::pendulum::{TIMESTAMP_RESIDUAL_K, off_line_crossing};
    let Some((k, worst)) = off_line_crossing(c, timer_u_s) else {
        return Ok(());
    };
    Err(SessionError::Csv {
        path: path.to_path_buf(),
        line: lines.get(k).copied().unwrap_or(1),
        message: format!(
            "set \"{set}\": the crossing at t = {} s is {:.3e} s ({:.0} timer u) off the fitted period: \
             a missed or extra beam crossing? Remove or fix that row (residuals must stay within {TIMESTAMP_RESIDUAL_K} u)",
            c[k].t_s,
            worst,
            worst.abs() / timer_u_s
        ),
    })
}

/// Rows of a periods CSV that the audit columns take out of use.
#[derive(Debug, Default)]
struct Audit {
    /// Lines of withdrawal rows (`supersedes` set, `period_s` empty: an `undo`).
    withdrawals: BTreeSet<u64>,
    /// Lines of readings that a later row supersedes.
    superseded_lines: BTreeSet<u64>,
}

/// Applies the optional `supersedes` column: a row whose `supersedes` cell holds the
/// `repeat` of an earlier row of the same set replaces that row (a correction), or
/// withdraws it when its own `period_s` is empty (an undo). Nothing is deleted.
fn supersession(
    header: &[String],
    rows: &[(u64, Vec<String>)],
    c_set: usize,
    c_rep: Option<usize>,
    c_per: usize,
    path: &Path,
) -> Result<Audit, SessionError> {
    let mut audit = Audit::default();
    let Some(c_sup) = header.iter().position(|h| h == "supersedes") else {
        return Ok(audit);
    };
    let err = |line: u64, message: String| SessionError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    let Some(c_rep) = c_rep else {
        return Err(err(
            1,
            "a `supersedes` column needs a `repeat` column to refer to".into(),
        ));
    };
    let mut earlier: BTreeMap<(String, String), u64> = BTreeMap::new();
    let mut superseded_by: BTreeMap<u64, u64> = BTreeMap::new();
    for (line, row) in rows {
        let target = row[c_sup].trim();
        if !target.is_empty() {
            let set = &row[c_set];
            let Some(&target_line) = earlier.get(&(set.clone(), target.to_string())) else {
                return Err(err(
                    *line,
                    format!("supersedes = {target}: no earlier row of set \"{set}\" has repeat {target}"),
                ));
            };
            if let Some(prev) = superseded_by.insert(target_line, *line) {
                return Err(err(
                    *line,
                    format!(
                        "supersedes = {target}: set \"{set}\" repeat {target} is already superseded on line {prev}"
                    ),
                ));
            }
            if row[c_per].trim().is_empty() {
                audit.withdrawals.insert(*line);
            }
        }
        earlier.insert((row[c_set].clone(), row[c_rep].clone()), *line);
    }
    audit.superseded_lines = superseded_by.into_keys().collect();
    Ok(audit)
}

/// What a period set is, for the plausibility checks at entry.
#[derive(Debug, Clone, PartialEq)]
pub enum SetRole {
    /// The empty table (calibration).
    Empty,
    /// The calibration body on the empty table.
    Calibration,
    /// A fixture alone.
    Tare { fixture: String },
    /// The body mounted in a fixture.
    Orientation { fixture: String },
}

/// One period set a session expects, in measuring order, with what to do.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedSet {
    /// Set name (the `set` column of the periods CSV).
    pub name: String,
    /// Instruction for the technician.
    pub what: String,
    /// What is on the table.
    pub role: SetRole,
}

/// What entry needs from a session TOML, read before any period exists.
#[derive(Debug, Clone, PartialEq)]
pub struct EntryPlan {
    /// The session TOML.
    pub path: PathBuf,
    /// Sets in measuring order.
    pub sets: Vec<PlannedSet>,
    /// The periods CSV.
    pub periods_path: PathBuf,
    /// `[periods] timestamps_file`, if given (beside the TOML).
    pub timestamps_path: Option<PathBuf>,
    /// Standard uncertainty of one reading (s).
    pub timer_u_s: f64,
    /// `table.period_range_s`, if given.
    pub period_range_s: Option<[f64; 2]>,
    /// `[session] operator`.
    pub operator: String,
}

/// The sets a session expects, in the order a technician measures them, and the
/// periods CSV path — read from the TOML alone, so entry can start before any
/// period exists.
pub fn planned_sets(path: &Path) -> Result<(Vec<PlannedSet>, PathBuf, f64), SessionError> {
    let p = entry_plan(path)?;
    Ok((p.sets, p.periods_path, p.timer_u_s))
}

/// [`EntryPlan`] of a session TOML: its sets in measuring order (calibration, then
/// each fixture's tare and orientations), the periods file and the range check.
pub fn entry_plan(path: &Path) -> Result<EntryPlan, SessionError> {
    let text = crate::io::read_text(path).map_err(|source| SessionError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let f: File = toml::from_str(&text).map_err(|e| toml_err(path, &text, e))?;
    let mut out: Vec<PlannedSet> = Vec::new();
    let mut push = |name: &str, what: String, role: SetRole| {
        if !out.iter().any(|p| p.name == name) {
            out.push(PlannedSet {
                name: name.to_string(),
                what,
                role,
            });
        }
    };
    if let Some(c) = &f.table.calibration {
        push(&c.empty_set, "empty table (no fixture, no body)".into(), SetRole::Empty);
        push(
            &c.loaded_set,
            format!("calibration body ({} kg·m²) on the empty table", c.inertia_kg_m2),
            SetRole::Calibration,
        );
    }
    for fx in &f.fixture {
        push(
            &fx.tare_set,
            format!("fixture \"{}\" alone (tare)", fx.name),
            SetRole::Tare {
                fixture: fx.name.clone(),
            },
        );
        for o in f.orientation.iter().filter(|o| o.fixture == fx.name) {
            push(
                &o.name,
                format!(
                    "body in fixture \"{}\", shaft axis {:?} (G) through {:?} m",
                    fx.name, o.axis, o.through_m
                ),
                SetRole::Orientation {
                    fixture: fx.name.clone(),
                },
            );
        }
    }
    for o in &f.orientation {
        push(
            &o.name,
            format!("body in fixture \"{}\", shaft axis {:?} (G)", o.fixture, o.axis),
            SetRole::Orientation {
                fixture: o.fixture.clone(),
            },
        );
    }
    if let Some([lo, hi]) = f.table.period_range_s
        && !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi)
    {
        return Err(SessionError::Key {
            path: path.to_path_buf(),
            key: "table.period_range_s".into(),
            value: format!("[{lo}, {hi}]"),
            problem: "must be [min, max] with 0 ≤ min < max".into(),
        });
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    Ok(EntryPlan {
        path: path.to_path_buf(),
        sets: out,
        periods_path: dir.join(&f.periods.file),
        timestamps_path: f.periods.timestamps_file.as_ref().map(|t| dir.join(t)),
        timer_u_s: f.table.timer_u_s,
        period_range_s: f.table.period_range_s,
        operator: f.session.operator.clone(),
    })
}

/// Parses one typed period reading (for interactive entry): the same rules as the CSV.
pub fn parse_period(cell: &str) -> Result<f64, String> {
    let v = parse_number(cell, "period")?;
    if v <= 0.0 {
        return Err(format!("period = {v} must be positive"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Session {
        Session::load(Path::new("data/example/session.toml"), &LoadOptions::default()).unwrap()
    }

    #[test]
    fn example_session_loads() {
        let s = example();
        assert_eq!(s.orientations.len(), 6);
        assert_eq!(s.fixtures.len(), 3);
        assert_eq!(s.sets.len(), 11);
        assert_eq!(s.sets["Ixx"].n, 10);
        assert!(matches!(s.stiffness, Stiffness::Calibrated { .. }));
    }

    #[test]
    fn number_messages_explain_common_mistakes() {
        assert!(
            parse_number("1,6021", "period_s")
                .unwrap_err()
                .contains("decimal comma")
        );
        assert!(parse_number("1.6 s", "period_s").unwrap_err().contains("units"));
        assert!(parse_number("NaN", "period_s").unwrap_err().contains("not finite"));
        assert!(parse_number("", "period_s").unwrap_err().contains("empty"));
        assert_eq!(parse_number(" 1.25 ", "p").unwrap(), 1.25);
    }

    /// Every cited line is the editor's, whatever the line ending, with blank and
    /// comment lines before a row, with and without a final newline.
    #[test]
    fn csv_lines_are_the_editors_for_every_line_ending() {
        let d = tempfile::tempdir().unwrap();
        for nl in ["\n", "\r\n", "\r"] {
            for final_nl in [true, false] {
                let lines = [
                    "set,period_s",
                    "# a comment",
                    "",
                    "A,1.0",
                    "",
                    "# two",
                    "B,2.0",
                    "C,3.0",
                ];
                let mut t = lines.join(nl);
                if final_nl {
                    t.push_str(nl);
                }
                let p = d.path().join("p.csv");
                std::fs::write(&p, &t).unwrap();
                let (_, rows) = read_csv(&p).unwrap();
                let got: Vec<(u64, &str)> = rows.iter().map(|(l, r)| (*l, r[0].as_str())).collect();
                assert_eq!(
                    got,
                    vec![(4, "A"), (7, "B"), (8, "C")],
                    "{nl:?} final newline {final_nl}"
                );
            }
        }
    }

    /// The example session with its periods CSV replaced by `periods`.
    fn with_periods(periods: &str) -> (tempfile::TempDir, PathBuf) {
        let d = tempfile::tempdir().unwrap();
        std::fs::copy("data/example/session.toml", d.path().join("session.toml")).unwrap();
        std::fs::write(d.path().join("periods.csv"), periods).unwrap();
        let p = d.path().join("session.toml");
        (d, p)
    }

    /// The example periods with audit columns `note,supersedes,typed,operator` added.
    fn audited_example() -> String {
        let t = std::fs::read_to_string("data/example/periods.csv").unwrap();
        let mut out = String::from("set,repeat,period_s,note,supersedes,typed,operator\n");
        for l in t.lines().skip(1) {
            out.push_str(&format!("{l},,,,\n"));
        }
        out
    }

    #[test]
    fn corrections_and_withdrawals_supersede_earlier_rows() {
        let base = example();
        let mut t = audited_example();
        // Ixx repeat 3 corrected to 1.7000 (far off, so the effect is visible), Ixx
        // repeat 4 withdrawn.
        t.push_str("Ixx,11,1.7000,typo,3,correct 3 1.7000,A. Tech\nIxx,12,,withdrawn,4,undo,A. Tech\n");
        let (_d, p) = with_periods(&t);
        let s = Session::load(&p, &LoadOptions::default()).unwrap();
        let ixx = &s.readings["Ixx"];
        assert_eq!(ixx.len(), 9, "10 − 1 withdrawn (the correction replaces its row)");
        let old: Vec<f64> = base.readings["Ixx"].iter().map(|r| r.period_s).collect();
        let mut expect: Vec<f64> = old
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 2 && *i != 3)
            .map(|(_, v)| *v)
            .collect();
        expect.push(1.7);
        let got: Vec<f64> = ixx.iter().map(|r| r.period_s).collect();
        assert_eq!(got, expect);
        // A superseded line cannot be excluded (it is not used anyway).
        let line3 = base.readings["Ixx"][2].line;
        let e = Session::load(
            &p,
            &LoadOptions {
                exclude: vec![("Ixx".into(), line3)],
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("superseded"), "{e}");
    }

    #[test]
    fn bad_supersedes_and_bad_exclude_are_errors() {
        let mut t = audited_example();
        t.push_str("Ixx,11,1.6,,99,,\n");
        let (_d, p) = with_periods(&t);
        let e = Session::load(&p, &LoadOptions::default()).unwrap_err().to_string();
        assert!(
            e.contains(":112:") && e.contains("no earlier row of set \"Ixx\" has repeat 99"),
            "{e}"
        );
        let mut t = audited_example();
        t.push_str("Ixx,11,1.6,,3,,\nIxx,12,1.6,,3,,\n");
        let (_d, p) = with_periods(&t);
        let e = Session::load(&p, &LoadOptions::default()).unwrap_err().to_string();
        assert!(e.contains("already superseded on line 112"), "{e}");
        let e = Session::load(
            Path::new("data/example/session.toml"),
            &LoadOptions {
                exclude: vec![("Ixx".into(), 2)],
            },
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("exclude Ixx:2: that line holds no reading of that set"),
            "{e}"
        );
    }

    #[test]
    fn exclude_syntax() {
        assert_eq!(parse_exclude("Ixx:12"), Some(("Ixx".into(), 12)));
        assert_eq!(parse_exclude("tare:45deg:3"), Some(("tare:45deg".into(), 3)));
        assert_eq!(parse_exclude("Ixx"), None);
    }
}
