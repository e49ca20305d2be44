//! Verification after installation (docs/balancing.md, "Verification after
//! installation"): the before-measurement plus the installed weights predict the
//! after-state; the re-measurement is compared with the prediction element by element
//! and jointly, and when they disagree the single installation mistake that best
//! explains the difference is named.
//!
//! # The comparison
//!
//! y_B, y_A: the ten measured entries (Ixx, Iyy, Izz, Pxy, Pxz, Pyz about the CoM in
//! G, kg·m²; mass, kg; CoM x, y, z in G, m) before and after. w: the installed and
//! removed weights' masses and their holes' positions (catalogue and hole tolerances).
//!
//! ```text
//! P   = g(y_B, w)                         exact update (docs/balancing.md)      (V1)
//! d   = y_A − P                                                                  (V2)
//! Σ_P = J_B Σ_B J_Bᵀ + J_w Σ_w J_wᵀ       GUM, JCGM 100 Eq 13                   (V3)
//! C   = Cov(y_A, y_B) = S_A[:, s] Σ_s S_B[:, s]ᵀ                                 (V4)
//! Σ_d = Σ_A + Σ_P − C J_Bᵀ − J_B Cᵀ       JCGM 100 Eq 13 with correlated inputs  (V5)
//! En_i = d_i / √(Σ_d,ii) = d_i / √(u_A,i² + u_P,i² − 2 (C J_Bᵀ)_ii)              (V6)
//! χ²  = dᵀ Σ_d⁻¹ d  ~ χ²(n) for a correct installation                          (V7)
//! ```
//!
//! # Shared errors (V4)
//!
//! The two sessions share an input when it is literally the same quantity in both:
//! the calibration body's certificate value I_c (or a given table stiffness k) when
//! both sessions state the same value and uncertainty, and a calibration or fixture
//! tare period set when both sessions use the same set for it (the same fixture name)
//! with identical readings (a tare run once and used for both sessions). A tare that
//! was re-run has new, independent reading noise and is not shared. S_A and S_B are
//! the sessions' state Jacobians with respect to their own inputs
//! ([`Measurement::state_jacobian`]), `s` the shared inputs and Σ_s their covariance.
//!
//! We compute the cross-covariance from the two measurement Jacobians rather than
//! stacking both sessions' inputs in one propagation: the measurement model lives in
//! `measure`, and `Measurement` already carries its Jacobian and input covariance, so
//! (V4) is exactly the off-diagonal block that the stacked propagation J Σ Jᵀ would give
//! (the stacked Jacobian is block-diagonal apart from the shared columns), without a
//! second copy of the measurement model here. It is also linear in the same sense as
//! the measurement's own covariance.
//!
//! The shared I_c dominates u(Izz) (its relative uncertainty scales every MOI), so
//! ignoring it would double-count the largest error and hide real mistakes; treating a
//! re-run tare as shared would do the opposite and raise false alarms.
//!
//! # The verdict
//!
//! Consistent when χ² ≤ χ²₁₋α(ν) (ν = rank of Σ_d, normally 10) and every
//! |En_i| ≤ z with z = Φ⁻¹(1 − α₁/2), α₁ = 1 − (1 − α)^(1/n) (Šidák), α = 0.01. The
//! union bound puts the false-alarm rate of the two together at ≤ 2α; they are strongly
//! dependent, and the seeded test below measures 1.5 % (3 of 200 correct installations).

use crate::balance::hardware::Hardware;
use crate::balance::installed::{Record, Weighed};
use crate::balance::predict::{Change, propagate_changes};
use crate::mass_properties::{ENTRY_NAMES, Estimate, N_ENTRIES};
use crate::measure::session::{Session, Stiffness};
use crate::measure::tensor::Measurement;
use nalgebra::{DMatrix, DVector, Vector3};
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use thiserror::Error;

/// NOTE: α = 0.01 — the issue's "χ² at 99 %": one false alarm in a hundred correct
/// installations is rare enough to be taken seriously and leaves power for real
/// mistakes of a few gram·centimetres.
pub const ALPHA: f64 = 0.01;

/// Units of the ten entries, in [`ENTRY_NAMES`] order.
pub const ENTRY_UNITS: [&str; N_ENTRIES] = [
    "kg·m²", "kg·m²", "kg·m²", "kg·m²", "kg·m²", "kg·m²", "kg", "m", "m", "m",
];

/// Errors of the verification.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum VerifyError {
    /// A measurement or the prediction is not finite.
    #[error("{what} is not finite (an overflowed or invalid measurement)")]
    NotFinite { what: String },
    /// An element of the difference has no uncertainty, so En cannot be formed.
    #[error(
        "element {element}: the difference measured − predicted has zero uncertainty; check the mass and CoM uncertainties of both sessions"
    )]
    ZeroUncertainty { element: String },
    /// The installed-weights list and the hardware do not match.
    #[error("{0}")]
    Installation(String),
    /// BEFORE and AFTER look swapped (their dates, or the sign of the mass change
    /// against the installation record).
    #[error(
        "{before} and {after} look swapped: {why}. Give the session measured before the installation first: spinbal verify {after} {before} …"
    )]
    Swapped {
        before: std::path::PathBuf,
        after: std::path::PathBuf,
        why: String,
    },
    /// BEFORE and AFTER are the same session (file or readings).
    #[error(
        "{before} and {after} are the same measurement: verify compares the session measured before the installation with the one measured after it"
    )]
    SameSession {
        before: std::path::PathBuf,
        after: std::path::PathBuf,
    },
    /// A sheet row contradicts the state before the installation (at the editor's
    /// `line` of the record, which the CLI puts before the message as `FILE:LINE:`).
    #[error("{message}")]
    Sheet { line: u64, message: String },
    /// The installation record changes nothing (an empty sheet, or the weights that
    /// were already in).
    #[error(
        "the installation record changes no hole{empty}: there is nothing to verify (list the weights in the payload after the installation, as `hole,part`)"
    )]
    NoChange { empty: &'static str },
    /// A session states a zero uncertainty for its mass or CoM.
    #[error(
        "{path}: {key} is 0: a mass or CoM is never known exactly, and a zero uncertainty makes the comparison claim a precision no balance has; give the standard uncertainty of the measurement"
    )]
    ZeroInputUncertainty {
        path: std::path::PathBuf,
        key: &'static str,
    },
}

mod chi2;
mod inputs;
mod mistakes;
mod shared;
#[cfg(test)]
mod tests;
mod view;

pub use chi2::*;
pub use inputs::*;
pub use mistakes::*;
pub use shared::*;
pub use view::*;

/// What is in each hole before and after (part index per hole, `None` = empty).
#[derive(Debug, Clone, PartialEq)]
pub struct Installation {
    /// At the before-measurement.
    pub before: Vec<Option<usize>>,
    /// At the after-measurement, as the installation record says.
    pub after: Vec<Option<usize>>,
    /// Per hole, the weighed masses the record gives (the parts installed and taken
    /// out); empty when it gives none.
    pub weighed_installed: Vec<Option<Weighed>>,
    pub weighed_removed: Vec<Option<Weighed>>,
    /// The first sheet row that contradicts `before` (line, what it says).
    pub contradiction: Option<(u64, String)>,
}

impl Installation {
    /// From the hardware's `occupied` column (before) overlaid by `before_listed`, and
    /// the list of weights in the payload after the installation.
    pub fn new(hw: &Hardware, before_listed: &[(usize, usize)], after_listed: &[(usize, usize)]) -> Self {
        let mut before: Vec<Option<usize>> = hw
            .holes
            .iter()
            .map(|h| {
                h.occupied_by
                    .as_ref()
                    .and_then(|p| hw.parts.iter().position(|x| &x.id == p))
            })
            .collect();
        for &(h, p) in before_listed {
            before[h] = Some(p);
        }
        let mut after = vec![None; hw.holes.len()];
        for &(h, p) in after_listed {
            after[h] = Some(p);
        }
        let none = vec![None; hw.holes.len()];
        Self {
            before,
            after,
            weighed_installed: none.clone(),
            weighed_removed: none,
            contradiction: None,
        }
    }

    /// From a record read with [`crate::balance::installed::read_record`]: its weights
    /// and weighed masses.
    pub fn from_record(hw: &Hardware, before_listed: &[(usize, usize)], record: &Record) -> Self {
        let base = Self::new(hw, before_listed, &record.weights);
        Self {
            weighed_installed: record.weighed_installed.clone(),
            weighed_removed: record.weighed_removed.clone(),
            contradiction: record.contradiction(&base.before, hw),
            ..base
        }
    }

    /// The changed holes, before → after. A weighed mass goes with its part in its hole:
    /// an `after` of a mistake that puts another part there uses the catalogue's.
    fn changes(&self, after: &[Option<usize>]) -> Vec<Change> {
        (0..after.len())
            .filter(|&h| self.before[h] != after[h])
            .map(|h| Change {
                weighed_removed: self.weighed_removed.get(h).copied().flatten(),
                weighed_installed: self
                    .weighed_installed
                    .get(h)
                    .copied()
                    .flatten()
                    .filter(|_| after[h] == self.after[h]),
                ..Change::catalogue(h, self.before[h], after[h])
            })
            .collect()
    }
}

/// One mistake's diagnosis: how well it explains the difference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnosis {
    pub mistake: Mistake,
    /// χ² and max |En| of the comparison with the after-state this mistake implies.
    pub chi2_after: f64,
    pub max_abs_en_after: f64,
    /// Whether the corrected comparison passes the test.
    pub explains: bool,
    /// Noncentrality λ = δᵀ Σ_d⁻¹ δ of the mistake (δ: the shift of the prediction).
    pub noncentrality: f64,
    /// λ > the χ² threshold: the mistake alone, without noise, would fail the test.
    pub detectable: bool,
}

/// Whether removing an installed weight would show (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Detectability {
    pub hole: usize,
    pub part: usize,
    /// λ of its removal.
    pub noncentrality: f64,
    /// P(χ² > threshold) when it is missing (noncentral χ²).
    pub detection_probability: f64,
    /// λ > the χ² threshold.
    pub detectable: bool,
}

/// The whole verification.
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    pub test: Test,
    pub comparison: Comparison,
    pub measured: Estimate,
    pub consistent: bool,
    pub shared: Vec<SharedInput>,
    pub changes: Vec<Change>,
    /// Best single mistakes, best first (only when inconsistent).
    pub diagnosis: Vec<Diagnosis>,
    /// Every installed weight of this installation: would its absence show?
    pub detectability: Vec<Detectability>,
    /// The single mistakes of every kind (mirror, neighbour, wrong part, missing,
    /// extra) this test would not see, smallest noncentrality first.
    pub undetectable: Vec<UndetectableMistake>,
    /// How many single-mistake hypotheses were judged.
    pub hypotheses_judged: usize,
    pub warnings: Vec<String>,
    /// What the inputs say before any χ² ([`check_inputs`]).
    pub input_findings: Vec<InputFinding>,
}

/// A single mistake too small to detect at these sessions' uncertainty.
#[derive(Debug, Clone, PartialEq)]
pub struct UndetectableMistake {
    pub mistake: Mistake,
    /// λ = δᵀ Σ_d⁻¹ δ ≤ the χ² threshold.
    pub noncentrality: f64,
    /// P(χ² > threshold) were it made.
    pub detection_probability: f64,
}

/// Options of [`verify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifyOptions {
    pub alpha: f64,
    /// Diagnoses reported.
    pub top: usize,
    /// Ignore the shared inputs (a sensitivity check: what the test would say if the
    /// sessions were wrongly treated as independent).
    pub ignore_shared: bool,
}

impl Default for VerifyOptions {
    fn default() -> Self {
        // NOTE: five diagnoses — the issue's "top 5"; beyond that the list is noise.
        Self {
            alpha: ALPHA,
            top: 5,
            ignore_shared: false,
        }
    }
}

/// The two measured sessions.
pub struct Sessions<'a> {
    pub before_session: &'a Session,
    pub before: &'a Measurement,
    pub after_session: &'a Session,
    pub after: &'a Measurement,
}

/// Verifies an installation: compare, test, and diagnose when inconsistent.
pub fn verify(
    s: &Sessions,
    hw: &Hardware,
    inst: &Installation,
    opts: &VerifyOptions,
) -> Result<Verification, VerifyError> {
    let n_holes = hw.holes.len();
    if inst.before.len() != n_holes || inst.after.len() != n_holes {
        return Err(VerifyError::Installation(format!(
            "the installation lists {} / {} holes, the hardware has {n_holes}",
            inst.before.len(),
            inst.after.len()
        )));
    }
    let (before, after) = (s.before.estimate(), s.after.estimate());
    for (what, e) in [("the before-measurement", &before), ("the after-measurement", &after)] {
        if !e.is_finite() {
            return Err(VerifyError::NotFinite { what: what.into() });
        }
    }
    let input_findings = check_inputs(s, hw, inst)?;
    let shared = if opts.ignore_shared {
        Vec::new()
    } else {
        shared_inputs(s.before_session, s.before, s.after_session, s.after)
    };
    let cross = cross_covariance(s.before, s.after, &shared);
    let changes = inst.changes(&inst.after);
    let cmp = compare(hw, &changes, &before, &after, &cross)?;
    let test = Test::new(opts.alpha, cmp.dof, N_ENTRIES);
    let passes = |c: &Comparison| c.chi2 <= test.chi2_threshold && c.max_abs_en() <= test.en_limit;
    let consistent = passes(&cmp);
    let mut warnings = Vec::new();
    if shared.is_empty() {
        warnings.push(
            "the two sessions share no calibration or tare input: their errors are treated as independent".to_string(),
        );
    }
    for ch in &changes {
        if let Some(p) = ch.installed
            && !hw.fits(ch.hole, p)
        {
            warnings.push(format!(
                "{} does not fit hole {} (mass or length limit)",
                hw.parts[p].id, hw.holes[ch.hole].id
            ));
        }
    }
    warnings.extend(weighed_warnings(hw, &changes));
    warnings.extend(payload_warning(
        &s.before_session.info.payload,
        &s.after_session.info.payload,
    ));
    // The shift of the prediction a mistake causes, and its noncentrality on Σ_d.
    let shift = |m: &Mistake| -> Result<(Comparison, f64), VerifyError> {
        let c = compare(hw, &inst.changes(&m.apply(&inst.after)), &before, &after, &cross)?;
        let delta = &c.predicted.mean_entries() - &cmp.predicted.mean_entries();
        let (lambda, _) = cmp.quadratic(&delta);
        Ok((c, lambda))
    };
    let detectability = weight_detectability(&changes, &test, &shift)?;
    let mut judged = Vec::new();
    for m in hypotheses(hw, inst) {
        let (c, lambda) = shift(&m)?;
        judged.push((m, c, lambda));
    }
    let undetectable = undetectable_mistakes(&judged, &test);
    let hypotheses_judged = judged.len();
    let mut diagnosis = Vec::new();
    if !consistent {
        for (m, c, lambda) in judged {
            diagnosis.push(Diagnosis {
                chi2_after: c.chi2,
                max_abs_en_after: c.max_abs_en(),
                explains: passes(&c),
                noncentrality: lambda,
                detectable: lambda > test.chi2_threshold,
                mistake: m,
            });
        }
        // The best explanation has the smallest χ² after correction (the likelihood of
        // the difference under that mistake); max |En| breaks ties.
        diagnosis.sort_by(|a, b| {
            a.chi2_after
                .total_cmp(&b.chi2_after)
                .then(a.max_abs_en_after.total_cmp(&b.max_abs_en_after))
        });
        diagnosis.truncate(opts.top);
    }
    Ok(Verification {
        test,
        comparison: cmp,
        measured: after,
        consistent,
        shared,
        changes,
        diagnosis,
        detectability,
        undetectable,
        hypotheses_judged,
        warnings,
        input_findings,
    })
}

/// NOTE: a weighed mass more than 5 u from its catalogue mass (u of the two combined)
/// is beyond what noise explains: the catalogue, the scale or the part is off.
const WEIGHED_CATALOGUE_LIMIT: f64 = 5.0;

/// What the weighed masses say: a mass far from the catalogue's, and a missing scale
/// uncertainty.
/// A warning when the two sessions name different payloads: neither `[session] payload`
/// holds the other, and they share no word with a digit in it (a serial number such as
/// `SN-EX1`). The after-session often adds to the name ("…, after balance weights").
fn payload_warning(before: &str, after: &str) -> Option<String> {
    let serials = |name: &str| -> Vec<String> {
        name.split(|c: char| c.is_whitespace() || ",;()".contains(c))
            .filter(|w| w.chars().any(|c| c.is_ascii_digit()))
            .map(str::to_lowercase)
            .collect()
    };
    let (b, a) = (before.trim(), after.trim());
    let same = b.is_empty()
        || a.is_empty()
        || a.contains(b)
        || b.contains(a)
        || serials(b).iter().any(|w| serials(a).contains(w));
    (!same).then(|| {
        format!(
            "the sessions name different payloads (before \"{b}\", after \"{a}\"): is the before-session this payload's?"
        )
    })
}

fn weighed_warnings(hw: &Hardware, changes: &[Change]) -> Vec<String> {
    let mut out = Vec::new();
    let mut any = false;
    for c in changes {
        for (part, w) in [(c.removed, c.weighed_removed), (c.installed, c.weighed_installed)] {
            let (Some(p), Some(w)) = (part, w) else { continue };
            any = true;
            let cat = &hw.parts[p];
            let z = (w.mass_kg - cat.mass_kg).abs() / w.u_kg.hypot(cat.mass_u_kg);
            if z > WEIGHED_CATALOGUE_LIMIT {
                out.push(format!(
                    "{} in hole {} weighed {} g against the catalogue's {} ± {} g ({z:.0} u apart): the prediction uses the weighed mass; check the catalogue and the part",
                    cat.id,
                    hw.holes[c.hole].id,
                    crate::format::converted_text(w.mass_kg * 1e3),
                    crate::format::converted_text(cat.mass_kg * 1e3),
                    crate::format::converted_text(cat.mass_u_kg * 1e3),
                ));
            }
        }
    }
    if any && hw.scale_u_kg.is_none() {
        out.push(
            "the weighed masses carry only the resolution of the typed value as their uncertainty: give the scale's in the payload file ([payload] scale_u_g)".into(),
        );
    }
    out
}

/// Whether each installed weight's absence would show: λ of its removal (module docs).
pub(super) fn weight_detectability(
    changes: &[Change],
    test: &Test,
    shift: &impl Fn(&Mistake) -> Result<(Comparison, f64), VerifyError>,
) -> Result<Vec<Detectability>, VerifyError> {
    let mut detectability = Vec::new();
    for ch in changes {
        if let Some(p) = ch.installed {
            let m = Mistake {
                kind: MistakeKind::MissingWeight,
                hole: ch.hole,
                part: p,
                actual_hole: None,
                actual_part: None,
                relation: None,
            };
            let (_, lambda) = shift(&m)?;
            detectability.push(Detectability {
                hole: ch.hole,
                part: p,
                noncentrality: lambda,
                detection_probability: noncentral_chi2_sf(test.dof, lambda, test.chi2_threshold),
                detectable: lambda > test.chi2_threshold,
            });
        }
    }
    Ok(detectability)
}

/// The judged single mistakes (mistake, corrected comparison, λ) the test would not
/// see (λ ≤ the χ² threshold), smallest λ first.
pub(super) fn undetectable_mistakes(judged: &[(Mistake, Comparison, f64)], test: &Test) -> Vec<UndetectableMistake> {
    let mut undetectable: Vec<UndetectableMistake> = judged
        .iter()
        .filter(|(_, _, lambda)| *lambda <= test.chi2_threshold)
        .map(|(m, _, lambda)| UndetectableMistake {
            mistake: m.clone(),
            noncentrality: *lambda,
            detection_probability: noncentral_chi2_sf(test.dof, *lambda, test.chi2_threshold),
        })
        .collect();
    undetectable.sort_by(|a, b| a.noncentrality.total_cmp(&b.noncentrality));
    undetectable
}
