//! The report's warning list: every warning of the measurement and the balance
//! workflow with its severity and the section it concerns (`docs/engineer-guide.md` §3).
//!
//! The library's warnings are sentences; their severity is read from what each says
//! (the rules below are checked against every warning text the library emits in
//! `src/measure/` and `src/check/workflow.rs`, `src/montecarlo/study.rs`).

use super::render::{ListItem, Severity};
use crate::check::workflow::Outcome;
use crate::measure::Measurement;
use serde::Serialize;

/// One warning as `report.json` lists it.
#[derive(Debug, Clone, Serialize)]
pub struct Warning {
    pub severity: Severity,
    /// Section id: `measurement`, `design`, `evidence` or `verification`.
    pub section: &'static str,
    pub text: String,
}

/// (phrase, severity): the first phrase a warning contains decides; else medium.
// NOTE: high = the numbers may be wrong (inconsistent data, an unstable spin axis,
// non-finite runs); medium = a stated limitation; low = information.
const RULES: [(&str, Severity); 21] = [
    ("inconsistent", Severity::High),
    // A fused CAD entry the measurement contradicts (src/measure/tensor/results.rs):
    // the verdict fails on it (`prior_agrees`).
    ("and it was fused", Severity::High),
    ("too many non-physical", Severity::High),
    // The lab database (src/lab/view.rs): a drifted pendulum or fixture, an expired
    // certificate.
    ("is out of control", Severity::High),
    ("is overdue", Severity::High),
    ("mountings disagree", Severity::High),
    ("is not the largest principal moment", Severity::High),
    ("non-major principal axis", Severity::High),
    ("non-finite", Severity::High),
    ("Monte Carlo and linear uncertainty disagree", Severity::Medium),
    ("is an outlier", Severity::Medium),
    ("the procedure asks for", Severity::Medium),
    ("no such reading", Severity::Medium),
    ("is not resolved", Severity::Medium),
    ("branch-and-bound stopped", Severity::Medium),
    ("reduced accuracy", Severity::Medium),
    ("cannot bound", Severity::Medium),
    ("the attitude integration failed", Severity::High),
    ("quaternion norm drift", Severity::Medium),
    ("normalised", Severity::Low),
    ("is not used by the session", Severity::Low),
];

/// What an unresolved POI means at medium severity, said beside the warning: on a
/// balanced payload it is the expected state, not a fault.
pub const POI_NOT_RESOLVED_MEANS: &str = "On a balanced payload this is the expected state: the POI is below what \
the measurement resolves, so the payload is balanced to the measurement floor. Medium, because the result stands \
but the POI's sign is not known: a further trim of it would be guesswork until the measurement is more precise \
(spinbal plan)";

fn severity(text: &str) -> Severity {
    if text.contains("draws were rejected") {
        return Severity::Low;
    }
    RULES
        .iter()
        .find(|(p, _)| text.contains(p))
        .map_or(Severity::Medium, |(_, s)| *s)
}

/// Every warning, most severe first (stable within a severity).
pub fn collect(m: &Measurement, o: &Outcome) -> Vec<Warning> {
    let mut w: Vec<Warning> = m
        .warnings
        .iter()
        .map(|t| Warning {
            severity: severity(t),
            section: "measurement",
            text: match t.contains("is not resolved") {
                true => format!("{t}. {POI_NOT_RESOLVED_MEANS}"),
                false => t.clone(),
            },
        })
        .collect();
    w.extend(o.warnings.iter().map(|t| Warning {
        severity: severity(t),
        // The workflow prefixes the Monte Carlo check's warnings with the study's name.
        section: if t.starts_with("unbalanced payload check:") || t.starts_with("recommended candidate check:") {
            "evidence"
        } else {
            "design"
        },
        text: t.clone(),
    }));
    w.sort_by_key(|w| w.severity);
    w
}

/// The verification's warnings: an inconsistent installation (high, with the top
/// diagnosis), weights too light to verify (low), and `verify`'s own (medium).
pub fn verification(v: &crate::verify::VerificationView) -> Vec<Warning> {
    let mut w: Vec<Warning> = v
        .input_findings
        .iter()
        .map(|f| Warning {
            severity: Severity::High,
            section: "verification",
            text: f.message.clone(),
        })
        .collect();
    if !v.consistent {
        w.push(Warning {
            severity: Severity::High,
            section: "verification",
            text: format!(
                "{}; most likely: {}",
                v.outcome_text(),
                v.diagnosis
                    .first()
                    .map_or("no single mistake was tried".into(), |d| format!(
                        "{} ({}{})",
                        d.description,
                        d.mistake,
                        if d.explains {
                            ", explains the data"
                        } else {
                            ", does not explain the data alone"
                        }
                    ))
            ),
        });
    }
    if v.detectability.iter().any(|d| !d.detectable) {
        w.push(Warning {
            severity: Severity::Low,
            section: "verification",
            text: v.detectability_text(),
        });
    }
    // The after-session is the report's own measurement: its warnings are listed once,
    // in the measurement section.
    let own = |t: &&String| t.starts_with(crate::verify::AFTER_SESSION);
    w.extend(v.warnings.iter().filter(|t| !own(t)).map(|t| Warning {
        severity: Severity::Medium,
        section: "verification",
        text: t.clone(),
    }));
    w
}

/// The list items the summary shows, with each section's title.
pub fn items(w: &[Warning], title_of: impl Fn(&str) -> &'static str) -> Vec<ListItem> {
    w.iter()
        .map(|w| ListItem {
            severity: w.severity,
            section_id: w.section,
            section_title: title_of(w.section),
            text: w.text.clone(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn severities_from_the_library_texts() {
        assert_eq!(
            severity("periods.csv:75: set \"Izz\" reading 1.618 s is an outlier (modified z-score > 3.5); kept"),
            Severity::Medium
        );
        assert_eq!(
            severity("s.toml: the 6 orientations are inconsistent: χ² = 40 for 3 degrees of freedom"),
            Severity::High
        );
        assert_eq!(
            severity("recommended candidate check: 3 of 100 runs produced non-finite angles"),
            Severity::High
        );
        assert_eq!(
            severity("unbalanced payload check: 2 non-physical mass-property draws were rejected"),
            Severity::Low
        );
        assert_eq!(
            severity("lab: stiffness is out of control: this session's 3.07e-1 ± 1.9e-4 N·m/rad is beyond …"),
            Severity::High
        );
        assert_eq!(
            severity("lab: the calibration body's certificate C-1 is overdue: due 2026-10-15, …"),
            Severity::High
        );
        assert_eq!(severity("something new"), Severity::Medium);
    }
}
