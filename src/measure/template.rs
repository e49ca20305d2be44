//! A blank measurement session for a new payload (`spinbal template`,
//! docs/technician-guide.md §1): the session TOML with instructions and an empty
//! periods CSV with the audit columns `enter` fills in.
//!
//! The text keeps its comments, so it is written from a fixed layout; every value a
//! user supplies goes through the `toml` serializer, so any name (quotes, backslashes,
//! newlines) reads back unchanged.

use crate::measure::log::PERIODS_HEADER;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Errors writing a template.
#[derive(Debug, Error)]
pub enum TemplateError {
    /// The file exists: templates never overwrite.
    #[error("{path} exists: refusing to overwrite it")]
    Exists { path: PathBuf },
    /// A file could not be written.
    #[error("{path}: cannot write")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// A TOML basic string holding exactly `s`.
fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// The session TOML of a new payload.
pub fn session_template(payload: &str, operator: &str, date: &str) -> String {
    let (payload, operator, date) = (toml_string(payload), toml_string(operator), toml_string(date));
    format!(
        r#"# Torsion-pendulum measurement session for spinbal (see docs/technician-guide.md).
# POI convention: Pxy = integral of x*y dm (tensor element -Pxy). Units: SI.
# Frame G: origin at the geometric centre, -z along the magnetometer boom,
# +x along E-field boom #1.

[session]
payload = {payload}
date = {date}
operator = {operator}

[mass]
value_kg = 0.0        # FILL IN: scale reading
u_kg = 0.0005         # standard uncertainty of the scale

[com]
value_m = [0.0, 0.0, 0.0]   # FILL IN: CoM in G from the CoM table (m)
u_m = [5e-05, 5e-05, 5e-05]

[table]
timer_u_s = 0.0003    # standard uncertainty of one period reading (optical timer)
period_range_s = [0.3, 3.0]   # readings outside are refused as typos: widen it if your table needs

# Calibrate the stiffness in this session (or give stiffness_nm_per_rad and
# stiffness_u under [table] instead).
[table.calibration]
inertia_kg_m2 = 0.00612      # FILL IN: certified MOI of the calibration body
inertia_u_kg_m2 = 3e-06      # its standard uncertainty (from the certificate)
empty_set = "empty"          # MEASURE: empty table, nothing mounted
loaded_set = "calibration"   # MEASURE: calibration body on the empty table

# One tare per fixture: MEASURE the fixture alone after every fixture change.
[[fixture]]
name = "vertical"            # body spin axis (z) vertical
tare_set = "tare-vertical"

[[fixture]]
name = "horizontal"          # body on its spin-up bearings, z horizontal
tare_set = "tare-horizontal"

[[fixture]]
name = "45deg"               # body tilted 45 degrees
tare_set = "tare-45deg"

# Six orientations: `axis` is the shaft direction in G, `through_m` a point of the
# shaft axis in G. MEASURE each with the body mounted as described.
[[orientation]]
name = "Ixx"                 # horizontal fixture, x axis vertical
fixture = "horizontal"
axis = [1, 0, 0]
through_m = [0, 0, 0]

[[orientation]]
name = "Iyy"                 # horizontal fixture, turned 90 deg on the bearings
fixture = "horizontal"
axis = [0, 1, 0]
through_m = [0, 0, 0]

[[orientation]]
name = "Izz"                 # vertical fixture
fixture = "vertical"
axis = [0, 0, 1]
through_m = [0, 0, 0]

[[orientation]]
name = "Axy"                 # horizontal fixture, turned 45 deg between x and y
fixture = "horizontal"
axis = [0.7071067812, 0.7071067812, 0]
through_m = [0, 0, 0]

[[orientation]]
name = "Axz"                 # 45-degree fixture, between x and z
fixture = "45deg"
axis = [0.7071067812, 0, 0.7071067812]
through_m = [0, 0, 0]

[[orientation]]
name = "Ayz"                 # 45-degree fixture, between y and z
fixture = "45deg"
axis = [0, 0.7071067812, 0.7071067812]
through_m = [0, 0, 0]

[periods]
file = "periods.csv"         # one reading per row: set,repeat,period_s (+ audit columns)
"#
    )
}

/// The header line of a new periods CSV.
pub fn periods_header() -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    // Writing to memory cannot fail.
    let _ = w.write_record(PERIODS_HEADER);
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// Writes `dir/session.toml` and `dir/periods.csv` (creating `dir`), refusing to
/// overwrite either; returns their paths.
pub fn write_template(
    dir: &Path,
    payload: &str,
    operator: &str,
    date: &str,
) -> Result<(PathBuf, PathBuf), TemplateError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| TemplateError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let toml = dir.join("session.toml");
    let csv = dir.join("periods.csv");
    for p in [&toml, &csv] {
        if p.exists() {
            return Err(TemplateError::Exists { path: p.clone() });
        }
    }
    crate::io::write_atomic(&toml, session_template(payload, operator, date).as_bytes()).map_err(io(&toml))?;
    crate::io::write_atomic(&csv, periods_header().as_bytes()).map_err(io(&csv))?;
    Ok((toml, csv))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_toml() {
        for name in ["ASSP \"Echo\"", "back\\slash", "two\nlines", "naïve 'x'"] {
            let t = session_template(name, name, "2026-12-13");
            let v: toml::Table = toml::from_str(&t).unwrap_or_else(|e| panic!("{name:?}: {e}"));
            assert_eq!(v["session"]["payload"].as_str(), Some(name));
            assert_eq!(v["session"]["operator"].as_str(), Some(name));
        }
    }
}
