//! The one verdict (`docs/architecture.md`, `docs/balancing.md` "Requirements").
//!
//! Every output that says PASS or FAIL — the `balance` table and `--json` `passes`,
//! the report, `demo`, `simulate` and every `--strict` exit code — calls
//! [`configuration`] or [`study`] here and nothing else. A verdict is a list of
//! requirement rows, each with its value, uncertainty, limit and outcome; it passes
//! when every row passes.

use crate::balance::design::{residual_names, residuals};
use crate::balance::hardware::Targets;
use crate::mass_properties::Estimate;
use crate::montecarlo::StudyStats;
use crate::montecarlo::scenario::Requirements;
use serde::Serialize;

/// How a row's value is compared with its limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Relation {
    /// value ≤ limit.
    AtMost,
    /// value ≥ limit.
    AtLeast,
    /// |value| ≤ limit.
    AbsAtMost,
}

impl Relation {
    /// The symbol a table shows before the limit.
    pub fn symbol(self) -> &'static str {
        match self {
            Relation::AtMost => "≤",
            Relation::AtLeast => "≥",
            Relation::AbsAtMost => "|·| ≤",
        }
    }

    /// Whether `value` meets `limit`; a non-finite value never does.
    pub fn holds(self, value: f64, limit: f64) -> bool {
        value.is_finite()
            && match self {
                Relation::AtMost => value <= limit,
                Relation::AtLeast => value >= limit,
                Relation::AbsAtMost => value.abs() <= limit,
            }
    }
}

/// One requirement row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Stable machine key (`coning_deg`, `ratio_zz_xx`, `residual_pxy`, …).
    pub key: String,
    /// What a person reads ("coning angle κ at 99.7 % (log-normal)").
    pub label: String,
    pub value: f64,
    /// Standard uncertainty of `value`, where it has one.
    pub u: Option<f64>,
    pub relation: Relation,
    pub limit: f64,
    /// Unit of `value` and `limit` ("deg", "", "kg", "tolerance").
    pub unit: &'static str,
    pub passes: bool,
}

impl Row {
    fn new(
        key: &str,
        label: String,
        value: f64,
        u: Option<f64>,
        relation: Relation,
        limit: f64,
        unit: &'static str,
    ) -> Self {
        Self {
            key: key.to_string(),
            label,
            value,
            u,
            relation,
            passes: relation.holds(value, limit),
            limit,
            unit,
        }
    }
}

/// A verdict: its rows and whether every one passes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    pub passes: bool,
    pub rows: Vec<Row>,
}

impl Verdict {
    fn from_rows(rows: Vec<Row>) -> Self {
        Self {
            passes: rows.iter().all(|r| r.passes),
            rows,
        }
    }

    /// The rows that fail.
    pub fn failures(&self) -> impl Iterator<Item = &Row> {
        self.rows.iter().filter(|r| !r.passes)
    }

    /// The row with key `key`.
    pub fn row(&self, key: &str) -> Option<&Row> {
        self.rows.iter().find(|r| r.key == key)
    }
}

/// What a configuration adds, for the budget and count rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Installation {
    /// Number of weights installed after the change.
    pub weights: usize,
    /// Total mass of the installed weights (kg).
    pub added_mass_kg: f64,
}

/// The Monte Carlo rows: κ and β at the configured level, and no run that produced
/// non-finite angles (such a run is excluded from the statistics, so its absence
/// is itself a requirement: a NaN must never look like a perfect run).
fn monte_carlo_rows(req: &Requirements, stats: &StudyStats) -> Vec<Row> {
    let level = req.level;
    vec![
        Row::new(
            "coning_deg",
            format!("coning angle κ at {}", level.label()),
            stats.coning_deg.at(level),
            None,
            Relation::AtMost,
            req.coning_deg,
            "deg",
        ),
        Row::new(
            "b_field_deg",
            format!("B-field angle β at {}", level.label()),
            stats.b_field_deg.at(level),
            None,
            Relation::AtMost,
            req.b_field_deg,
            "deg",
        ),
        Row::new(
            "non_finite_runs",
            "runs with non-finite angles".into(),
            stats.non_finite_runs as f64,
            None,
            Relation::AtMost,
            0.0,
            "runs",
        ),
    ]
}

/// The mass-property rows: both inertia ratios with their propagated u, and every
/// residual against its tolerance (scaled: 1 = the tolerance).
fn mass_property_rows(t: &Targets, est: &Estimate) -> Vec<Row> {
    let mut rows = Vec::new();
    for (key, label, r) in [
        ("ratio_zz_xx", "inertia ratio Izz/Ixx", est.ratio_zz_xx()),
        ("ratio_zz_yy", "inertia ratio Izz/Iyy", est.ratio_zz_yy()),
    ] {
        rows.push(Row::new(
            key,
            label.into(),
            r.value,
            Some(r.u),
            Relation::AtLeast,
            t.min_inertia_ratio,
            "",
        ));
    }
    for (name, r) in residual_names(t).iter().zip(residuals(&est.value, t)) {
        rows.push(Row::new(
            &residual_key(name),
            format!("{name} / tolerance"),
            r,
            None,
            Relation::AbsAtMost,
            1.0,
            "tolerance",
        ));
    }
    rows.push(Row::new(
        "finite",
        "mass properties and covariance finite".into(),
        if est.is_finite() { 1.0 } else { 0.0 },
        None,
        Relation::AtLeast,
        1.0,
        "",
    ));
    rows
}

/// `residual_com_x`, `residual_ixx_minus_iyy`, … from a residual's name.
fn residual_key(name: &str) -> String {
    let slug: String = name
        .to_lowercase()
        .replace('−', "minus")
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let parts: Vec<&str> = slug.split('_').filter(|s| !s.is_empty()).collect();
    format!("residual_{}", parts.join("_"))
}

/// The budget and count rows of a configuration.
fn installation_rows(t: &Targets, i: Installation) -> Vec<Row> {
    vec![
        Row::new(
            "added_mass_kg",
            "installed weight mass".into(),
            i.added_mass_kg,
            None,
            Relation::AtMost,
            t.max_added_mass_kg,
            "kg",
        ),
        Row::new(
            "weights",
            "number of weights".into(),
            i.weights as f64,
            None,
            Relation::AtMost,
            t.max_weights as f64,
            "",
        ),
    ]
}

/// The verdict on a payload state: a candidate configuration (with its
/// [`Installation`]) or the payload as measured (`None`): κ and β, both ratios,
/// every residual, and for a configuration its budget and count.
pub fn configuration(
    req: &Requirements,
    targets: &Targets,
    est: &Estimate,
    stats: &StudyStats,
    installation: Option<Installation>,
) -> Verdict {
    let mut rows = monte_carlo_rows(req, stats);
    rows.extend(mass_property_rows(targets, est));
    if let Some(i) = installation {
        rows.extend(installation_rows(targets, i));
    }
    Verdict::from_rows(rows)
}

/// The verdict on a Monte Carlo study alone (a scenario, or the measurement floor,
/// whose mass properties are not a configuration): κ, β and finite runs.
pub fn study(req: &Requirements, stats: &StudyStats) -> Verdict {
    Verdict::from_rows(monte_carlo_rows(req, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn residual_keys_are_stable() {
        assert_eq!(residual_key("CoM x"), "residual_com_x");
        assert_eq!(residual_key("Ixx − Iyy"), "residual_ixx_minus_iyy");
        assert_eq!(residual_key("Pxy"), "residual_pxy");
    }

    #[test]
    fn non_finite_never_passes() {
        for r in [Relation::AtMost, Relation::AtLeast, Relation::AbsAtMost] {
            assert!(!r.holds(f64::NAN, 1.0));
            assert!(!r.holds(f64::INFINITY, f64::INFINITY));
        }
    }
}
