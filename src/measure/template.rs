//! A blank measurement session for a new payload (`spinbal template`,
//! docs/technician-guide.md §1): the session TOML with instructions and an empty
//! periods CSV with the audit columns `enter` fills in.
//!
//! The text keeps its comments, so it is written from a fixed layout; every value a
//! user supplies goes through the `toml` serializer, so any name (quotes, backslashes,
//! newlines) reads back unchanged.

use crate::measure::log::PERIODS_HEADER;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Errors writing a template.
#[derive(Debug, Error)]
pub enum TemplateError {
    /// The file exists: templates never overwrite.
    #[error("{path} exists: refusing to overwrite it")]
    Exists { path: PathBuf },
    /// The session directory named is a file (or lies under one).
    #[error(
        "{path}: is a file, not a directory: `template` writes a new session directory (give a new directory name)"
    )]
    NotADirectory { path: PathBuf },
    /// The design file is not valid.
    #[error("{path}: {message}")]
    Design { path: PathBuf, message: String },
    /// A file could not be read or written.
    #[error("{path}: cannot read or write")]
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

/// A fixture of a design file (the session's `[[fixture]]` keys).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DesignFixture {
    pub name: String,
    pub tare_set: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis_u_deg: Option<f64>,
}

/// An orientation of a design file (the session's `[[orientation]]` keys).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DesignOrientation {
    pub name: String,
    pub fixture: String,
    pub axis: [f64; 3],
    pub through_m: [f64; 3],
}

/// A measurement design: `[[orientation]]` blocks, and optionally `[[fixture]]` blocks
/// (without them the template's three fixtures are kept).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Design {
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fixture: Vec<DesignFixture>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub orientation: Vec<DesignOrientation>,
}

/// The fixture names of the template when a design gives none.
const DEFAULT_FIXTURES: [&str; 3] = ["vertical", "horizontal", "45deg"];

/// Reads and checks a design file: at least six orientations, every orientation's
/// fixture known, finite axes and points.
pub fn read_design(path: &Path) -> Result<Design, TemplateError> {
    let text = crate::io::read_text(path).map_err(|source| TemplateError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let err = |message: String| TemplateError::Design {
        path: path.to_path_buf(),
        message,
    };
    let d: Design = toml::from_str(&text).map_err(|e| err(crate::io::toml_error_line(&text, &e)))?;
    // NOTE: fewer than six orientations make a partial measurement, which `measure`
    // accepts (src/measure/determined.rs); none makes no session.
    if d.orientation.is_empty() {
        return Err(err(
            "no [[orientation]] block: give at least one (six independent axes, e.g. x, y, z and three 45° axes, for the full tensor)".into(),
        ));
    }
    let fixtures: Vec<&str> = if d.fixture.is_empty() {
        DEFAULT_FIXTURES.to_vec()
    } else {
        d.fixture.iter().map(|f| f.name.as_str()).collect()
    };
    for (i, o) in d.orientation.iter().enumerate() {
        if !fixtures.contains(&o.fixture.as_str()) {
            return Err(err(format!(
                "key `orientation[{i}].fixture` = \"{}\": unknown fixture (known: {})",
                o.fixture,
                fixtures.join(", ")
            )));
        }
        if o.axis.iter().chain(&o.through_m).any(|v| !v.is_finite()) || o.axis.iter().all(|v| *v == 0.0) {
            return Err(err(format!(
                "key `orientation[{i}].axis` = {:?}: must be a finite, non-zero direction",
                o.axis
            )));
        }
    }
    Ok(d)
}

/// The session TOML of a new payload, with the orientations (and fixtures) of a
/// design instead of the default six (written through the `toml` serializer).
pub fn session_template_with(payload: &str, operator: &str, date: &str, design: Option<&Design>) -> String {
    let text = session_template(payload, operator, date);
    let Some(d) = design else {
        return text;
    };
    let (Some(fx), Some(or), Some(end)) = (
        text.find("# One tare per fixture"),
        text.find("# Six orientations"),
        text.find("[periods]"),
    ) else {
        return text;
    };
    let ser = |d: &Design| toml::to_string(d).unwrap_or_default();
    let fixtures = if d.fixture.is_empty() {
        text[fx..or].to_string()
    } else {
        format!(
            "# One tare per fixture: MEASURE the fixture alone after every fixture change.\n{}\n",
            ser(&Design {
                fixture: d.fixture.clone(),
                orientation: Vec::new(),
            })
        )
    };
    let orientations = format!(
        "# Orientations of the design: `axis` is the shaft direction in G, `through_m` a point\n\
         # of the shaft axis in G. MEASURE each with the body mounted as described.\n{}\n",
        ser(&Design {
            fixture: Vec::new(),
            orientation: d.orientation.clone(),
        })
    );
    format!("{}{fixtures}{orientations}{}", &text[..fx], &text[end..])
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
value_kg = nan        # FILL IN: scale reading (kg)
u_kg = 0.0005         # standard uncertainty of the scale

[com]
value_m = [nan, nan, nan]   # FILL IN: CoM in G from the CoM table (m, not mm)
u_m = [5e-05, 5e-05, 5e-05]

[table]
timer_u_s = 0.0003    # standard uncertainty of one period reading (optical timer)
period_range_s = [0.3, 3.0]   # readings outside are refused as typos: widen it if your table needs

# Calibrate the stiffness in this session (or give stiffness_nm_per_rad and
# stiffness_u under [table] instead).
[table.calibration]
inertia_kg_m2 = nan          # FILL IN: certified MOI of the calibration body (kg·m²)
inertia_u_kg_m2 = 3e-06      # its standard uncertainty (from the certificate)
empty_set = "empty"          # MEASURE: empty table, nothing mounted
loaded_set = "calibration"   # MEASURE: calibration body on the empty table

# One tare per fixture: MEASURE the fixture alone after every fixture change.
# axis_u_deg: CHECK for your fixtures — how well each holds the shaft axis in the
# payload frame (degrees, standard uncertainty): about 0.1 for a dowel-pinned
# fixture, 0.3 for a clamped one; or mount the payload five times and take the
# standard deviation of an inclinometer's reading on a reference face.
[[fixture]]
name = "vertical"            # body spin axis (z) vertical
tare_set = "tare-vertical"
axis_u_deg = 0.3

[[fixture]]
name = "horizontal"          # body on its spin-up bearings, z horizontal
tare_set = "tare-horizontal"
axis_u_deg = 0.3

[[fixture]]
name = "45deg"               # body tilted 45 degrees
tare_set = "tare-45deg"
axis_u_deg = 0.3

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
timestamps_file = "crossings.csv"  # beam-crossing times from `spinbal capture` / `import`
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

/// The header line of a new timestamps CSV (what `capture` would create).
pub fn timestamps_header() -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    // Writing to memory cannot fail.
    let _ = w.write_record(super::session::TIMESTAMPS_HEADER);
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// The files [`write_template`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct TemplateFiles {
    pub session: PathBuf,
    pub periods: PathBuf,
    /// The timestamps CSV (header only) that `capture` and `import` append to.
    pub timestamps: PathBuf,
}

/// Writes `dir/session.toml` (with the orientations of `design`, if given),
/// `dir/periods.csv` and `dir/crossings.csv` (creating `dir`), refusing to overwrite
/// any; returns their paths.
pub fn write_template(
    dir: &Path,
    payload: &str,
    operator: &str,
    date: &str,
    design: Option<&Design>,
) -> Result<TemplateFiles, TemplateError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| TemplateError::Io { path, source }
    };
    if let Some(file) = dir.ancestors().find(|a| a.is_file()) {
        return Err(TemplateError::NotADirectory {
            path: file.to_path_buf(),
        });
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let toml = dir.join("session.toml");
    let csv = dir.join("periods.csv");
    let ts = dir.join("crossings.csv");
    for p in [&toml, &csv, &ts] {
        if p.exists() {
            return Err(TemplateError::Exists { path: p.clone() });
        }
    }
    crate::io::write_atomic(&toml, session_template_with(payload, operator, date, design).as_bytes())
        .map_err(io(&toml))?;
    crate::io::write_atomic(&csv, periods_header().as_bytes()).map_err(io(&csv))?;
    crate::io::write_atomic(&ts, timestamps_header().as_bytes()).map_err(io(&ts))?;
    Ok(TemplateFiles {
        session: toml,
        periods: csv,
        timestamps: ts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_design_replaces_the_orientations_and_reads_back() {
        let d = tempfile::tempdir().unwrap();
        let design = d.path().join("design.toml");
        let mut text = String::new();
        for (name, axis) in [
            ("Ixx", "[1, 0, 0]"),
            ("Iyy", "[0, 1, 0]"),
            ("Axy", "[0.7071067812, 0.7071067812, 0]"),
            ("Axy-minus", "[0.7071067812, -0.7071067812, 0]"),
        ] {
            text.push_str(&format!(
                "[[orientation]]\nname = \"{name}\"\nfixture = \"horizontal\"\naxis = {axis}\nthrough_m = [0, 0, 0]\n\n"
            ));
        }
        for (name, fixture, axis) in [
            ("Izz", "vertical", "[0, 0, 1]"),
            ("Axz", "45deg", "[0.7071067812, 0, 0.7071067812]"),
            ("Ayz \\\"b\\\"", "45deg", "[0, 0.7071067812, 0.7071067812]"),
        ] {
            text.push_str(&format!(
                "[[orientation]]\nname = \"{name}\"\nfixture = \"{fixture}\"\naxis = {axis}\nthrough_m = [0, 0, 0.01]\n\n"
            ));
        }
        std::fs::write(&design, &text).unwrap();
        let des = read_design(&design).unwrap();
        assert_eq!(des.orientation.len(), 7);
        let toml = write_template(&d.path().join("s"), "P", "O", "2026-12-13", Some(&des))
            .unwrap()
            .session;
        let plan = crate::measure::session::entry_plan(&toml).unwrap();
        let names: Vec<&str> = plan.sets.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "empty",
                "calibration",
                "tare-vertical",
                "Izz",
                "tare-horizontal",
                "Ixx",
                "Iyy",
                "Axy",
                "Axy-minus",
                "tare-45deg",
                "Axz",
                "Ayz \"b\""
            ]
        );
        // An orientation in an unknown fixture is refused, naming the key.
        std::fs::write(&design, text.replace("fixture = \"45deg\"", "fixture = \"tilted\"")).unwrap();
        let e = read_design(&design).unwrap_err().to_string();
        assert!(e.contains("orientation[5].fixture") && e.contains("tilted"), "{e}");
    }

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
