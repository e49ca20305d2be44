//! What `enter` asks for: the sets a session needs, in measuring order, with their
//! roles and planned counts.

use super::*;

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
