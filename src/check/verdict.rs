//! The one verdict (`docs/architecture.md`, `docs/balancing.md` "Requirements").
//!
//! Every output that says PASS or FAIL — the `balance` table and `--json` `passes`,
//! the report, `demo`, `simulate` and every `--strict` exit code — calls
//! [`configuration`] or [`study`] here and nothing else. A verdict is a list of
//! requirement rows, each with its value, uncertainty, limit and outcome; it passes
//! when every row passes.

use crate::balance::hardware::Targets;
use crate::balance::residuals::{Residual, Residuals};
use crate::mass_properties::Estimate;
use crate::measure::prior::EN_FLAG;
use crate::montecarlo::StudyStats;
use crate::montecarlo::scenario::Requirements;
use crate::montecarlo::study::{MAX_QUAT_NORM_DRIFT, MAX_REJECTED_SHARE};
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

/// The unit of a row's value and limit (serialised as `"deg"`, `""`, `"kg"`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Unit {
    /// Degrees.
    #[serde(rename = "deg")]
    Deg,
    /// A plain number (a ratio, a drift, an |E_n|).
    #[serde(rename = "")]
    Number,
    /// Kilograms (shown in grams).
    #[serde(rename = "kg")]
    Kg,
    /// A residual divided by its tolerance.
    #[serde(rename = "tolerance")]
    Tolerance,
    /// A yes/no requirement (1 = yes).
    #[serde(rename = "flag")]
    Flag,
    /// A number of Monte Carlo runs.
    #[serde(rename = "runs")]
    Runs,
    /// A number of weights.
    #[serde(rename = "count")]
    Count,
    /// A share in per cent.
    #[serde(rename = "percent")]
    Percent,
}

impl Unit {
    /// What follows a number in a table: `°`, ` %`, or nothing.
    fn symbol(self) -> &'static str {
        match self {
            Unit::Deg => "°",
            Unit::Percent => " %",
            _ => "",
        }
    }
}

/// The requirement a row checks: its stable machine key in `verdict.rows[].key`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowKey {
    Coning,
    BField,
    NonFiniteRuns,
    QuatNormDrift,
    RejectedDraws,
    RatioZzXx,
    RatioZzYy,
    Residual(Residual),
    Finite,
    AddedMass,
    Weights,
    InstallationVerified,
    PriorAgrees,
}

impl RowKey {
    /// The key as the JSON gives it (`coning_deg`, `residual_pxy`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            RowKey::Coning => "coning_deg",
            RowKey::BField => "b_field_deg",
            RowKey::NonFiniteRuns => "non_finite_runs",
            RowKey::QuatNormDrift => "quat_norm_drift",
            RowKey::RejectedDraws => "rejected_draws",
            RowKey::RatioZzXx => "ratio_zz_xx",
            RowKey::RatioZzYy => "ratio_zz_yy",
            RowKey::Residual(r) => r.key(),
            RowKey::Finite => "finite",
            RowKey::AddedMass => "added_mass_kg",
            RowKey::Weights => "weights",
            RowKey::InstallationVerified => "installation_verified",
            RowKey::PriorAgrees => "prior_agrees",
        }
    }
}

impl Serialize for RowKey {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl PartialEq<&str> for RowKey {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

/// One requirement row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Stable machine key (`coning_deg`, `ratio_zz_xx`, `residual_pxy`, …).
    pub key: RowKey,
    /// What a person reads ("coning angle κ at 99.7 % (log-normal)").
    pub label: String,
    pub value: f64,
    /// Standard uncertainty of `value`, where it has one.
    pub u: Option<f64>,
    pub relation: Relation,
    pub limit: f64,
    /// Unit of `value` and `limit`.
    pub unit: Unit,
    pub passes: bool,
    /// 95 % confidence interval of a Monte Carlo statistic (κ, β at the level), where
    /// the runs were kept to bound it ([`Verdict::set_interval`]).
    pub ci95: Option<crate::stats::Interval>,
}

impl Row {
    fn new(key: RowKey, label: String, value: f64, u: Option<f64>, relation: Relation, limit: f64, unit: Unit) -> Self {
        Self {
            key,
            label,
            value,
            u,
            relation,
            passes: relation.holds(value, limit),
            limit,
            unit,
            ci95: None,
        }
    }
}

impl Row {
    /// The value as a person reads it: `1.25580 ± 0.00057`, `1.92° [1.88, 1.97]`,
    /// `42.75 g`, `+0.15` (a residual in tolerances). Every output that prints a row uses
    /// this.
    pub fn value_text(&self) -> String {
        match &self.ci95 {
            Some(ci) => format!("{} {}", self.point_text(), crate::format::interval(ci)),
            None => self.point_text(),
        }
    }

    fn point_text(&self) -> String {
        use crate::format::{pm, sig};
        let unit = self.unit.symbol();
        match (self.unit, self.u) {
            (Unit::Flag, _) => (if self.value >= 1.0 { "yes" } else { "no" }).into(),
            (Unit::Kg, Some(u)) => format!("{} g", pm(self.value * 1e3, u * 1e3)),
            (_, Some(u)) => format!("{}{unit}", pm(self.value, u)),
            (Unit::Kg, None) => format!("{:.2} g", self.value * 1e3),
            (Unit::Tolerance, None) => format!("{:+.2}", self.value),
            // NOTE: counts (weights, runs) are integers: no decimals.
            (_, None) if self.value.fract() == 0.0 && self.value.abs() < 1e9 => format!("{:.0}{unit}", self.value),
            (_, None) => format!("{}{unit}", sig(self.value, 3)),
        }
    }

    /// The limit with its relation: `≤ 5°`, `≥ 1.25`, `|·| ≤ 1`, `≤ 60 g`.
    pub fn limit_text(&self) -> String {
        let unit = self.unit.symbol();
        let limit = match self.unit {
            Unit::Flag => return "yes".into(),
            Unit::Kg => format!("{} g", self.limit * 1e3),
            _ => format!("{}{unit}", self.limit),
        };
        format!("{} {limit}", self.relation.symbol())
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
    pub fn row(&self, key: RowKey) -> Option<&Row> {
        self.rows.iter().find(|r| r.key == key)
    }

    /// Gives the row `key` the 95 % interval of its statistic (the Monte Carlo rows,
    /// whose runs the caller holds); the outcome stays the point value's.
    pub fn set_interval(&mut self, key: RowKey, ci95: crate::stats::Interval) {
        if let Some(r) = self.rows.iter_mut().find(|r| r.key == key) {
            r.ci95 = Some(ci95);
        }
    }

    /// Gives κ's and β's rows their 95 % bootstrap intervals from the study's runs
    /// `(κ, β)` in degrees ([`crate::stats::estimate`], seeded with `seed`).
    pub fn set_study_intervals(&mut self, values: &[(f64, f64)], level: crate::stats::Level, seed: u64) {
        let kappa: Vec<f64> = values.iter().map(|v| v.0).collect();
        let beta: Vec<f64> = values.iter().map(|v| v.1).collect();
        // NOTE: the two bootstraps side by side: each is a thousand resamples of the
        // whole study, and the verdict waits for both (the same results on any threads).
        let (k, b) = rayon::join(
            || crate::stats::estimate(&kappa, level, seed),
            || crate::stats::estimate(&beta, level, seed),
        );
        self.set_interval(RowKey::Coning, k.ci95);
        self.set_interval(RowKey::BField, b.ci95);
    }

    /// Adds a requirement row (e.g. [`installation_verified`]); the verdict then
    /// passes only if it did and the row does.
    pub fn require(&mut self, row: Row) {
        self.passes &= row.passes;
        self.rows.push(row);
    }

    /// The verdict in one line, naming the first failing row and its value: `PASS`, or
    /// `FAIL: installation verified by the re-measurement (verify): no` (every output
    /// that states the verdict in words says which row failed).
    pub fn headline(&self) -> String {
        match self.failures().next() {
            None => "PASS".into(),
            Some(r) => {
                let more = self.failures().count() - 1;
                let also = if more > 0 {
                    format!(" (and {more} more row{})", if more == 1 { "" } else { "s" })
                } else {
                    String::new()
                };
                format!("FAIL: {}: {}{also}", r.label, r.value_text())
            }
        }
    }
}

/// The row of a verification of the installation (`report --verify-before`, `balance
/// --verify-before`): the re-measurement is consistent with the installation record.
/// An inconsistent installation fails the verdict whatever the Monte Carlo says: the
/// design then starts from a record the payload contradicts.
pub fn installation_verified(consistent: bool) -> Row {
    Row::new(
        RowKey::InstallationVerified,
        "installation verified by the re-measurement (verify)".into(),
        if consistent { 1.0 } else { 0.0 },
        None,
        Relation::AtLeast,
        1.0,
        Unit::Flag,
    )
}

/// The row of a measurement fused with a CAD prior (`[prior] use`): every fused entry
/// agrees with what was measured, |E_n| ≤ [`EN_FLAG`]. A fused entry the measurement
/// contradicts fails the verdict whatever the Monte Carlo says: the design would then
/// balance the CAD model, not the payload.
pub fn prior_agrees(largest_fused_en: f64) -> Row {
    Row::new(
        RowKey::PriorAgrees,
        "fused CAD prior agrees with the measurement (largest |E_n|)".into(),
        largest_fused_en,
        None,
        Relation::AtMost,
        EN_FLAG,
        Unit::Number,
    )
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
            RowKey::Coning,
            format!("coning angle κ at {}", level.label()),
            stats.coning_deg.at(level),
            None,
            Relation::AtMost,
            req.coning_deg,
            Unit::Deg,
        ),
        Row::new(
            RowKey::BField,
            format!("B-field angle β at {}", level.label()),
            stats.b_field_deg.at(level),
            None,
            Relation::AtMost,
            req.b_field_deg,
            Unit::Deg,
        ),
        Row::new(
            RowKey::NonFiniteRuns,
            "runs with non-finite angles".into(),
            stats.non_finite_runs as f64,
            None,
            Relation::AtMost,
            0.0,
            Unit::Runs,
        ),
        // An integration that blew up can leave finite but meaningless angles (spin_hz
        // = 100 with dt_s = 0.01: drift ∞, every run "finite"); its statistics must not
        // pass. A smaller drift only warns ([`crate::montecarlo::study`]).
        Row::new(
            RowKey::QuatNormDrift,
            "largest quaternion norm drift (integration failed above)".into(),
            stats.max_quat_norm_drift,
            None,
            Relation::AtMost,
            MAX_QUAT_NORM_DRIFT,
            Unit::Number,
        ),
        // Rejection sampling keeps only physical draws: the study samples the stated
        // normal truncated by the rejected share. Above the limit it samples another
        // distribution than the one it reports.
        Row::new(
            RowKey::RejectedDraws,
            "non-physical mass-property draws rejected".into(),
            100.0 * stats.rejected_share(),
            None,
            Relation::AtMost,
            100.0 * MAX_REJECTED_SHARE,
            Unit::Percent,
        ),
    ]
}

/// The mass-property rows: both inertia ratios with their propagated u, and every
/// residual against its tolerance (scaled: 1 = the tolerance).
fn mass_property_rows(t: &Targets, est: &Estimate) -> Vec<Row> {
    let mut rows = Vec::new();
    for (key, label, r) in [
        (RowKey::RatioZzXx, "inertia ratio Izz/Ixx", est.ratio_zz_xx()),
        (RowKey::RatioZzYy, "inertia ratio Izz/Iyy", est.ratio_zz_yy()),
    ] {
        rows.push(Row::new(
            key,
            label.into(),
            r.value,
            Some(r.u),
            Relation::AtLeast,
            t.min_inertia_ratio,
            Unit::Number,
        ));
    }
    for (residual, r) in Residuals::of(&est.value, t).0 {
        rows.push(Row::new(
            RowKey::Residual(residual),
            format!("{} / tolerance", residual.name()),
            r,
            None,
            Relation::AbsAtMost,
            1.0,
            Unit::Tolerance,
        ));
    }
    rows.push(Row::new(
        RowKey::Finite,
        "mass properties and covariance finite".into(),
        if est.is_finite() { 1.0 } else { 0.0 },
        None,
        Relation::AtLeast,
        1.0,
        Unit::Flag,
    ));
    rows
}

/// The budget and count rows of a configuration.
fn installation_rows(t: &Targets, i: Installation) -> Vec<Row> {
    vec![
        Row::new(
            RowKey::AddedMass,
            "installed weight mass".into(),
            i.added_mass_kg,
            None,
            Relation::AtMost,
            t.max_added_mass_kg,
            Unit::Kg,
        ),
        Row::new(
            RowKey::Weights,
            "number of weights".into(),
            i.weights as f64,
            None,
            Relation::AtMost,
            t.max_weights as f64,
            Unit::Count,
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
    use crate::mass_properties::{Covariance, MassProperties};
    use crate::montecarlo::study::StudyRuns;
    use nalgebra::{SMatrix, Vector3};

    /// A balanced payload that passes every row with margin.
    fn passing() -> (Requirements, Targets, Estimate, StudyStats, Installation) {
        let est = Estimate {
            value: MassProperties {
                mass_kg: 3.4,
                com_g_m: Vector3::new(1e-5, -5e-6, 0.0),
                tensor_kg_m2: crate::inertia::tensor_from_elements(&[0.0106, 0.0106, 0.0134, 1e-7, -5e-8, 3e-8]),
            },
            covariance: Covariance(SMatrix::from_diagonal_element(1e-14)),
        };
        let runs = StudyRuns {
            first: 0,
            kappa_beta_deg: (0..200)
                .map(|i| (1.0 + 0.002 * i as f64, 4.0 + 0.01 * i as f64))
                .collect(),
            rejections: 0,
            non_major_axis_runs: 0,
            max_quat_norm_drift: 0.0,
        };
        let inst = Installation {
            weights: 6,
            added_mass_kg: 0.034,
        };
        (
            Requirements::default(),
            Targets::default(),
            est,
            StudyStats::from_runs(&runs),
            inst,
        )
    }

    /// Each requirement swept across its limit, one at a time: just inside, every row
    /// passes; just outside, exactly that row fails and so does the verdict.
    #[test]
    fn each_requirement_swept_across_its_limit() {
        let (req, t, est, stats, inst) = passing();
        let base = configuration(&req, &t, &est, &stats, Some(inst));
        assert!(base.passes, "{:?}", base.failures().collect::<Vec<_>>());
        let eps = 1e-9;
        type Case = (
            &'static str,
            Box<dyn Fn(f64, &mut Requirements, &mut Targets, &mut Estimate, &mut Installation)>,
        );
        // (row key, mover: sets the limit at `value × (1 ± s)`, s > 0 fails).
        let cases: Vec<Case> = vec![
            (
                "coning_deg",
                Box::new(|s, r, _, _, _| r.coning_deg = stats_at(|x| x.coning_deg.at(r.level)) * (1.0 - s)),
            ),
            (
                "b_field_deg",
                Box::new(|s, r, _, _, _| r.b_field_deg = stats_at(|x| x.b_field_deg.at(r.level)) * (1.0 - s)),
            ),
            (
                "ratio_zz_xx",
                Box::new(|s, _, t, e, _| {
                    t.min_inertia_ratio = e.value.ratio_zz_xx().min(e.value.ratio_zz_yy()) * (1.0 + s)
                }),
            ),
            (
                "residual_com_x",
                Box::new(|s, _, t, e, _| t.com_xy_m = e.value.com_g_m.x.abs() * (1.0 - s)),
            ),
            (
                "residual_pxy",
                Box::new(|s, _, t, e, _| t.poi_kg_m2 = e.value.elements()[3].abs() * (1.0 - s)),
            ),
            (
                "residual_ixx_minus_iyy",
                Box::new(|s, _, t, e, _| {
                    e.value.tensor_kg_m2[(0, 0)] += 2e-6;
                    t.ixx_minus_iyy_kg_m2 = e.value.ixx_minus_iyy_kg_m2().abs() * (1.0 - s)
                }),
            ),
            (
                "added_mass_kg",
                Box::new(|s, _, t, _, i| t.max_added_mass_kg = i.added_mass_kg * (1.0 - s)),
            ),
            (
                "weights",
                Box::new(|s, _, t, _, i| t.max_weights = if s > 0.0 { i.weights - 1 } else { i.weights }),
            ),
        ];
        fn stats_at(f: impl Fn(&StudyStats) -> f64) -> f64 {
            let (_, _, _, s, _) = passing();
            f(&s)
        }
        for (key, mv) in &cases {
            for (s, expect) in [(-eps, true), (eps, false)] {
                let (mut r, mut t, mut e, st, mut i) = passing();
                mv(s, &mut r, &mut t, &mut e, &mut i);
                let v = configuration(&r, &t, &e, &st, Some(i));
                let failing: Vec<&str> = v.failures().map(|r| r.key.as_str()).collect();
                assert_eq!(v.passes, expect, "{key} at {s:+e}: failing {failing:?}");
                if !expect {
                    // Only the swept row fails (both ratios share one limit).
                    let allowed: Vec<&str> = if *key == "ratio_zz_xx" {
                        vec!["ratio_zz_xx", "ratio_zz_yy"]
                    } else {
                        vec![*key]
                    };
                    assert!(
                        failing.iter().all(|f| allowed.contains(f)) && !failing.is_empty(),
                        "{key}: {failing:?}"
                    );
                }
            }
        }
    }

    /// A study whose integration failed (drift ∞ or just over 1 %, the angles finite)
    /// fails on its drift row alone; the 3e-12 of a shipped scenario and the 5e-4 of a
    /// 50 Hz spin at 1 ms steps (warned) pass it.
    #[test]
    fn a_study_with_a_drifting_integration_fails() {
        let (req, t, est, _, inst) = passing();
        for (drift, passes) in [(3.4e-12, true), (5e-4, true), (0.011, false), (f64::INFINITY, false)] {
            let runs = StudyRuns {
                first: 0,
                kappa_beta_deg: vec![(1.0, 4.0); 50],
                rejections: 0,
                non_major_axis_runs: 0,
                max_quat_norm_drift: drift,
            };
            let v = configuration(&req, &t, &est, &StudyStats::from_runs(&runs), Some(inst));
            assert_eq!(v.passes, passes, "drift {drift}");
            assert_eq!(
                v.row(RowKey::QuatNormDrift).map(|r| r.passes),
                Some(passes),
                "drift {drift}"
            );
        }
    }

    #[test]
    fn non_finite_run_or_estimate_fails() {
        let (req, t, mut est, stats, inst) = passing();
        let mut runs = StudyRuns {
            first: 0,
            kappa_beta_deg: vec![(1.0, 4.0); 50],
            rejections: 0,
            non_major_axis_runs: 0,
            max_quat_norm_drift: 0.0,
        };
        runs.kappa_beta_deg[7] = (f64::NAN, 4.0);
        let v = configuration(&req, &t, &est, &StudyStats::from_runs(&runs), Some(inst));
        assert!(!v.passes && v.row(RowKey::NonFiniteRuns).is_some_and(|r| !r.passes));
        est.covariance.0[(0, 0)] = f64::INFINITY;
        let v = configuration(&req, &t, &est, &stats, Some(inst));
        assert!(!v.passes && v.row(RowKey::Finite).is_some_and(|r| !r.passes));
    }

    #[test]
    fn study_verdict_has_only_monte_carlo_rows() {
        let (req, _, _, stats, _) = passing();
        let v = study(&req, &stats);
        assert!(v.passes);
        let keys: Vec<&str> = v.rows.iter().map(|r| r.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "coning_deg",
                "b_field_deg",
                "non_finite_runs",
                "quat_norm_drift",
                "rejected_draws"
            ]
        );
    }

    #[test]
    fn a_study_that_rejects_more_than_its_share_fails() {
        let (req, _, _, mut stats, _) = passing();
        // 200 runs: three rejections are 1.48 % of 203 draws, over the 0.1 % limit.
        stats.rejections = 3;
        let v = study(&req, &stats);
        let row = v.row(RowKey::RejectedDraws).unwrap();
        assert!(!v.passes && !row.passes, "{row:?}");
        assert!((row.value - 300.0 / 203.0).abs() < 1e-12);
        assert_eq!(row.limit_text(), "≤ 0.1 %");
        stats.rejections = 0;
        assert!(study(&req, &stats).passes);
    }

    #[test]
    fn residual_keys_are_stable() {
        let t = Targets {
            com_z_m: Some(1e-3),
            ..Targets::default()
        };
        let keys: Vec<&str> = Residual::all(&t).into_iter().map(|r| r.key()).collect();
        assert_eq!(
            keys,
            [
                "residual_com_x",
                "residual_com_y",
                "residual_com_z",
                "residual_pxy",
                "residual_pxz",
                "residual_pyz",
                "residual_ixx_minus_iyy"
            ]
        );
    }

    #[test]
    fn non_finite_never_passes() {
        for r in [Relation::AtMost, Relation::AtLeast, Relation::AbsAtMost] {
            assert!(!r.holds(f64::NAN, 1.0));
            assert!(!r.holds(f64::INFINITY, f64::INFINITY));
        }
    }
}
