//! The `verify --json` document as typed views: the contract's keys plus extras.

use super::*;

/// One element of the comparison (JSON contract).
#[derive(Debug, Clone, Serialize)]
pub struct ElementView {
    pub name: &'static str,
    pub unit: &'static str,
    pub predicted: f64,
    pub u_predicted: f64,
    pub measured: f64,
    pub u_measured: f64,
    /// Cov(measured, predicted) from the shared inputs (unit²).
    pub cov_shared: f64,
    /// √(u_m² + u_p² − 2 cov_shared).
    pub u_difference: f64,
    pub en: f64,
}

/// One diagnosis (JSON contract).
#[derive(Debug, Clone, Serialize)]
pub struct DiagnosisView {
    pub mistake: &'static str,
    pub hole: String,
    pub part: String,
    pub max_abs_en_after: f64,
    pub actual_hole: Option<String>,
    pub actual_part: Option<String>,
    pub description: String,
    pub chi2_after: f64,
    pub explains: bool,
    pub noncentrality: f64,
    pub detectable: bool,
}

/// The test (JSON).
#[derive(Debug, Clone, Serialize)]
pub struct TestView {
    pub description: String,
    pub chi2: f64,
    pub dof: usize,
    pub alpha: f64,
    pub chi2_threshold: f64,
    pub p_value: f64,
    pub max_abs_en: f64,
    pub en_limit: f64,
    pub en_correction: &'static str,
}

/// A weight's detectability (JSON).
#[derive(Debug, Clone, Serialize)]
pub struct DetectabilityView {
    pub hole: String,
    pub part: String,
    pub noncentrality: f64,
    pub detection_probability: f64,
    pub detectable: bool,
}

/// A changed hole (JSON).
#[derive(Debug, Clone, Serialize)]
pub struct ChangeView {
    pub hole: String,
    pub removed: Option<String>,
    pub installed: Option<String>,
    /// The masses the prediction used (g) and where they came from: "weighed" (the
    /// sheet's `weighed_g`) or "catalogue".
    pub removed_g: Option<f64>,
    pub installed_g: Option<f64>,
    pub removed_mass_from: Option<&'static str>,
    pub installed_mass_from: Option<&'static str>,
}

/// `verify --json`.
#[derive(Debug, Clone, Serialize)]
pub struct VerificationView {
    pub elements: Vec<ElementView>,
    pub elements_note: &'static str,
    pub consistent: bool,
    pub test: TestView,
    pub shared_inputs: Vec<String>,
    pub changes: Vec<ChangeView>,
    pub diagnosis: Vec<DiagnosisView>,
    pub detectability: Vec<DetectabilityView>,
    /// Holes whose weight's absence the test would not see.
    pub undetectable: Vec<String>,
    /// Single mistakes of any kind the test would not see (described, with P(detect)),
    /// smallest noncentrality first.
    pub undetectable_mistakes: Vec<String>,
    /// How many single-mistake hypotheses were judged.
    pub hypotheses_judged: usize,
    pub warnings: Vec<String>,
    /// What the inputs say before any χ²: different payloads, calibrations, fixtures.
    pub input_findings: Vec<InputFinding>,
}

impl Verification {
    /// The elements, for tables and JSON.
    pub fn elements(&self) -> Vec<ElementView> {
        let c = &self.comparison;
        let (up, um) = (c.predicted.covariance.u(), self.measured.covariance.u());
        let (p, m) = (c.predicted.value.to_entries(), self.measured.value.to_entries());
        (0..N_ENTRIES)
            .map(|i| ElementView {
                name: ENTRY_NAMES[i],
                unit: ENTRY_UNITS[i],
                predicted: p[i],
                u_predicted: up[i],
                measured: m[i],
                u_measured: um[i],
                cov_shared: c.cov_shared[i],
                u_difference: c.covariance[(i, i)].max(0.0).sqrt(),
                en: c.en[i],
            })
            .collect()
    }

    /// The p-value of the χ².
    pub fn p_value(&self) -> f64 {
        ChiSquared::new(self.test.dof.max(1) as f64).map_or(f64::NAN, |d| d.sf(self.comparison.chi2))
    }

    /// The JSON view.
    pub fn view(&self, hw: &Hardware) -> VerificationView {
        let hole = |h: usize| hw.holes[h].id.clone();
        let part = |p: usize| hw.parts[p].id.clone();
        VerificationView {
            elements: self.elements(),
            elements_note: "Ixx, Iyy, Izz, Pxy, Pxz, Pyz about the CoM in G (kg·m², Pxy = ∫xy dm); mass (kg); CoM x, y, z in G (m)",
            consistent: self.consistent,
            test: TestView {
                description: self.test.describe(),
                chi2: self.comparison.chi2,
                dof: self.test.dof,
                alpha: self.test.alpha,
                chi2_threshold: self.test.chi2_threshold,
                p_value: self.p_value(),
                max_abs_en: self.comparison.max_abs_en(),
                en_limit: self.test.en_limit,
                en_correction: "Šidák",
            },
            shared_inputs: self.shared.iter().map(|s| s.name.clone()).collect(),
            changes: self
                .changes
                .iter()
                .map(|c| {
                    let [(removed_kg, _), (installed_kg, _)] = c.masses_kg(hw);
                    let from = |w: bool| if w { "weighed" } else { "catalogue" };
                    ChangeView {
                        hole: hole(c.hole),
                        removed: c.removed.map(part),
                        installed: c.installed.map(part),
                        removed_g: c.removed.map(|_| crate::format::converted(removed_kg * 1e3)),
                        installed_g: c.installed.map(|_| crate::format::converted(installed_kg * 1e3)),
                        removed_mass_from: c.removed.map(|_| from(c.weighed_removed.is_some())),
                        installed_mass_from: c.installed.map(|_| from(c.weighed_installed.is_some())),
                    }
                })
                .collect(),
            diagnosis: self
                .diagnosis
                .iter()
                .map(|d| DiagnosisView {
                    mistake: d.mistake.kind.label(),
                    hole: hole(d.mistake.hole),
                    part: part(d.mistake.part),
                    max_abs_en_after: d.max_abs_en_after,
                    actual_hole: d.mistake.actual_hole.map(hole),
                    actual_part: d.mistake.actual_part.map(part),
                    description: d.mistake.describe(hw),
                    chi2_after: d.chi2_after,
                    explains: d.explains,
                    noncentrality: d.noncentrality,
                    detectable: d.detectable,
                })
                .collect(),
            detectability: self
                .detectability
                .iter()
                .map(|d| DetectabilityView {
                    hole: hole(d.hole),
                    part: part(d.part),
                    noncentrality: d.noncentrality,
                    detection_probability: d.detection_probability,
                    detectable: d.detectable,
                })
                .collect(),
            undetectable: self
                .detectability
                .iter()
                .filter(|d| !d.detectable)
                .map(|d| hole(d.hole))
                .collect(),
            undetectable_mistakes: self
                .undetectable
                .iter()
                .map(|u| {
                    format!(
                        "{} (P(detect) = {:.2})",
                        u.mistake.describe(hw),
                        u.detection_probability
                    )
                })
                .collect(),
            hypotheses_judged: self.hypotheses_judged,
            warnings: self.warnings.clone(),
            input_findings: self.input_findings.clone(),
        }
    }
}

/// How [`VerificationView::with_session_warnings`] marks a warning of the after-session's
/// measurement (a report shows those in its own measurement section).
pub const AFTER_SESSION: &str = "after session: ";

impl VerificationView {
    /// The verdict in words, as every output states it.
    pub fn verdict_text(&self) -> &'static str {
        if self.consistent {
            "CONSISTENT: the payload is as installed"
        } else {
            "INCONSISTENT: the re-measurement does not match the installation record"
        }
    }

    /// The joint test's outcome: χ², p, max |En| and the verdict.
    pub fn outcome_text(&self) -> String {
        format!(
            "χ² = {:.2} (p = {}), max |En| = {:.2} → {}",
            self.test.chi2,
            crate::format::p_value(self.test.p_value),
            self.test.max_abs_en,
            self.verdict_text()
        )
    }

    /// Which installed weights' absence this test would not see, with their detection
    /// probabilities — or that every one would be seen.
    pub fn detectability_text(&self) -> String {
        let list: Vec<String> = self
            .detectability
            .iter()
            .filter(|d| !d.detectable)
            .map(|d| format!("{} {} (P(detect) = {:.2})", d.hole, d.part, d.detection_probability))
            .collect();
        if list.is_empty() {
            "every installed weight's absence would be detected (χ² beyond the threshold)".into()
        } else {
            format!(
                "too small to detect at these sessions' uncertainty (removal would not move χ² beyond {:.2}): {}",
                self.test.chi2_threshold,
                list.join(", ")
            )
        }
    }

    /// Which single mistakes of any kind (mirror or neighbour hole, wrong part, missing or
    /// extra weight) this test would not see — or that it would see every one.
    pub fn mistakes_text(&self) -> String {
        let n = self.undetectable_mistakes.len();
        if n == 0 {
            return format!(
                "each of the {} single mistakes judged (mirror or neighbouring hole, wrong part, missing or extra weight) \
                 would be detected",
                self.hypotheses_judged
            );
        }
        // NOTE: five listed, the least visible first; the JSON has them all.
        let shown: Vec<&str> = self.undetectable_mistakes.iter().take(5).map(String::as_str).collect();
        format!(
            "{n} of the {} single mistakes judged are too small to detect at these sessions' uncertainty{}: {}",
            self.hypotheses_judged,
            if n > 5 { " (the five least visible)" } else { "" },
            shown.join("; ")
        )
    }

    /// The view with the two sessions' measurement warnings first, each saying which
    /// session it is from: the warnings of every stage `verify` runs, in one list for
    /// the terminal and `--json`.
    pub fn with_session_warnings(mut self, before: &[String], after: &[String]) -> Self {
        let mut all: Vec<String> = before
            .iter()
            .map(|w| format!("before session: {w}"))
            .chain(after.iter().map(|w| format!("{AFTER_SESSION}{w}")))
            .collect();
        all.append(&mut self.warnings);
        self.warnings = all;
        self
    }

    /// The installation as changes per hole: "U01: +B-M6-06", "L04: −W-M6-16", "U03: A → B".
    pub fn changes_text(&self) -> String {
        self.changes
            .iter()
            .map(|c| {
                let weighed = |name: &str, g: Option<f64>, from: Option<&str>| match (g, from) {
                    (Some(g), Some("weighed")) => format!("{name} ({} g weighed)", crate::format::converted_text(g)),
                    _ => name.to_string(),
                };
                let r = c
                    .removed
                    .as_deref()
                    .map(|r| weighed(r, c.removed_g, c.removed_mass_from));
                let p = c
                    .installed
                    .as_deref()
                    .map(|p| weighed(p, c.installed_g, c.installed_mass_from));
                match (r, p) {
                    (None, Some(p)) => format!("{}: +{p}", c.hole),
                    (Some(r), None) => format!("{}: −{r}", c.hole),
                    (Some(r), Some(p)) => format!("{}: {r} → {p}", c.hole),
                    (None, None) => c.hole.clone(),
                }
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Which inputs the sessions share, in words.
    pub fn shared_text(&self) -> String {
        if self.shared_inputs.is_empty() {
            "shared inputs: none (sessions treated as independent)".into()
        } else {
            format!(
                "shared inputs (correlated between the sessions): {}",
                self.shared_inputs.join("; ")
            )
        }
    }
}
