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
                mounting_text(o),
                SetRole::Orientation {
                    fixture: fx.name.clone(),
                },
            );
        }
    }
    for o in &f.orientation {
        push(
            &o.name,
            mounting_text(o),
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
    super::readings::period_value(cell, None)
}

/// What `enter` shows for an orientation set: the fixture, the shaft axis in words and
/// the session's `mounting` description when it gives one.
fn mounting_text(o: &OrientationSpec) -> String {
    let base = format!("body in fixture \"{}\", shaft {} (G)", o.fixture, axis_words(o.axis));
    match o.mounting.as_deref().map(str::trim) {
        Some(m) if !m.is_empty() => format!("{base}: {m}"),
        _ => base,
    }
}

/// A shaft axis in words: "along +x", "45° between +x and −z", else its unit direction
/// to three decimals.
pub(super) fn axis_words(axis: [f64; 3]) -> String {
    // NOTE: 1e-6 of a unit vector: sessions type 45° axes to ten digits (0.7071067812).
    const TOL: f64 = 1e-6;
    let n = axis.iter().map(|a| a * a).sum::<f64>().sqrt();
    if !(n.is_finite() && n > 0.0) {
        return format!("{axis:?}");
    }
    let u = axis.map(|a| a / n);
    let name = |i: usize| format!("{}{}", if u[i] < 0.0 { "−" } else { "+" }, ["x", "y", "z"][i]);
    let along: Vec<usize> = (0..3).filter(|&i| u[i].abs() > TOL).collect();
    match along.as_slice() {
        [i] => format!("along {}", name(*i)),
        [i, j] if (u[*i].abs() - u[*j].abs()).abs() < TOL => format!("45° between {} and {}", name(*i), name(*j)),
        _ => format!("along ({:.3}, {:.3}, {:.3})", u[0], u[1], u[2]),
    }
}
