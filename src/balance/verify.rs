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

use super::hardware::Hardware;
use super::predict::{Change, propagate_changes};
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

/// What the inputs say before any χ² that does not stop the comparison but changes how
/// to read it: different payloads, calibrations or fixtures between the sessions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputFinding {
    /// `different_payload`, `different_calibration`, `different_fixtures`.
    pub check: &'static str,
    pub message: String,
}

/// How two sessions' calibrations differ, in words (`None`: the same certificate
/// value and uncertainty, or the same given stiffness).
fn calibration_difference(b: &Stiffness, a: &Stiffness) -> Option<String> {
    // NOTE: relative 1e-9: a certificate value is copied, not recomputed; any real
    // difference is a different certificate (or a typo in one session).
    let differs = |x: f64, y: f64| (x - y).abs() > 1e-9 * x.abs().max(y.abs());
    match (b, a) {
        (
            Stiffness::Calibrated {
                inertia_kg_m2: ib,
                inertia_u_kg_m2: ub,
                ..
            },
            Stiffness::Calibrated {
                inertia_kg_m2: ia,
                inertia_u_kg_m2: ua,
                ..
            },
        ) => (differs(*ib, *ia) || differs(*ub, *ua))
            .then(|| format!("calibration body I_c = {ib} ± {ub} kg·m² before, {ia} ± {ua} kg·m² after")),
        (
            Stiffness::Given {
                k_nm_per_rad: kb,
                u: ub,
            },
            Stiffness::Given {
                k_nm_per_rad: ka,
                u: ua,
            },
        ) => (differs(*kb, *ka) || differs(*ub, *ua))
            .then(|| format!("table stiffness k = {kb} ± {ub} N·m/rad before, {ka} ± {ua} N·m/rad after")),
        _ => Some("one session calibrates the table with a body, the other gives its stiffness".into()),
    }
}

/// The mass the record adds (installed minus removed parts, kg).
fn recorded_mass_change_kg(hw: &Hardware, changes: &[Change]) -> f64 {
    let m = |p: Option<usize>| p.map_or(0.0, |p| hw.parts[p].mass_kg);
    changes.iter().map(|c| m(c.installed) - m(c.removed)).sum()
}

/// A session date's `YYYY-MM-DD` prefix, when it has one (dates are free text).
fn iso_date(s: &str) -> Option<&str> {
    let d = s.trim().get(..10)?;
    let ok = d
        .char_indices()
        .all(|(i, c)| if i == 4 || i == 7 { c == '-' } else { c.is_ascii_digit() });
    ok.then_some(d)
}

/// The payload's name without what a session adds after a comma ("…, after balance
/// weights"), for comparing the two sessions' payloads.
fn payload_name(s: &str) -> String {
    s.split(',').next().unwrap_or("").trim().to_lowercase()
}

/// Checks the two sessions and the record before any χ² (docs/balancing.md,
/// "Verification after installation"): the same session twice, swapped sessions, a
/// record that changes nothing and a zero mass or CoM uncertainty are errors; different
/// payloads, calibrations or fixtures are findings stated first.
pub fn check_inputs(s: &Sessions, hw: &Hardware, inst: &Installation) -> Result<Vec<InputFinding>, VerifyError> {
    let changes = &inst.changes(&inst.after);
    let (bs, as_) = (s.before_session, s.after_session);
    let (before, after) = (s.before.estimate(), s.after.estimate());
    let same_file = match (bs.path.canonicalize(), as_.path.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => bs.path == as_.path,
    };
    if same_file || before.mean_entries() == after.mean_entries() {
        return Err(VerifyError::SameSession {
            before: bs.path.clone(),
            after: as_.path.clone(),
        });
    }
    for (sess, e) in [(bs, &before), (as_, &after)] {
        let u = e.covariance.u();
        if u[6] == 0.0 {
            return Err(VerifyError::ZeroInputUncertainty {
                path: sess.path.clone(),
                key: "mass.u_kg",
            });
        }
        if u[7..10].contains(&0.0) {
            return Err(VerifyError::ZeroInputUncertainty {
                path: sess.path.clone(),
                key: "com.u_m",
            });
        }
    }
    let mut why = Vec::new();
    if let (Some(db), Some(da)) = (iso_date(&bs.info.date), iso_date(&as_.info.date))
        && db > da
    {
        why.push(format!(
            "the BEFORE session is dated {db}, later than the AFTER session ({da})"
        ));
    }
    let recorded = recorded_mass_change_kg(hw, changes);
    let measured = after.value.mass_kg - before.value.mass_kg;
    let u = (before.covariance.mass() + after.covariance.mass()).sqrt();
    // NOTE: 3 u of the measured change: a reversed sign that large is not noise, and a
    // swap explains it better than the record does.
    if recorded != 0.0 && measured.abs() > 3.0 * u && (measured + recorded).abs() < (measured - recorded).abs() {
        why.push(format!(
            "the mass {} by {:.2} g from BEFORE to AFTER, where the installation record {} {:.2} g",
            if measured < 0.0 { "went down" } else { "went up" },
            measured.abs() * 1e3,
            if recorded > 0.0 { "adds" } else { "removes" },
            recorded.abs() * 1e3
        ));
    }
    if !why.is_empty() {
        return Err(VerifyError::Swapped {
            before: bs.path.clone(),
            after: as_.path.clone(),
            why: why.join("; "),
        });
    }
    if changes.is_empty() {
        return Err(VerifyError::NoChange {
            empty: if inst.after.iter().all(Option::is_none) {
                " (the installation sheet lists no weight)"
            } else {
                " (it lists the weights that were already in)"
            },
        });
    }
    let mut findings = Vec::new();
    let (pb, pa) = (payload_name(&bs.info.payload), payload_name(&as_.info.payload));
    if !pb.is_empty() && !pa.is_empty() && pb != pa {
        findings.push(InputFinding {
            check: "different_payload",
            message: format!(
                "the sessions name different payloads (\"{}\" before, \"{}\" after): a verification compares one payload with itself",
                bs.info.payload, as_.info.payload
            ),
        });
    }
    if let Some(m) = calibration_difference(&bs.stiffness, &as_.stiffness) {
        findings.push(InputFinding {
            check: "different_calibration",
            message: format!(
                "the sessions use different calibrations ({m}): their calibration errors are independent, and a wrong certificate value scales every moment of inertia of one session"
            ),
        });
    }
    let names = |x: &Session| {
        x.fixtures
            .iter()
            .map(|f| f.name.clone())
            .collect::<std::collections::BTreeSet<_>>()
    };
    let (fb, fa) = (names(bs), names(as_));
    if fb != fa {
        let list = |f: &std::collections::BTreeSet<String>| f.iter().cloned().collect::<Vec<_>>().join(", ");
        findings.push(InputFinding {
            check: "different_fixtures",
            message: format!(
                "the sessions use different fixtures ({} before, {} after): their tares are independent, and a fixture tare error moves the MOIs of one session only",
                list(&fb),
                list(&fa)
            ),
        });
    }
    Ok(findings)
}

/// What is in each hole before and after (part index per hole, `None` = empty).
#[derive(Debug, Clone, PartialEq)]
pub struct Installation {
    /// At the before-measurement.
    pub before: Vec<Option<usize>>,
    /// At the after-measurement, as the installation record says.
    pub after: Vec<Option<usize>>,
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
        Self { before, after }
    }

    /// The changed holes, before → after.
    fn changes(&self, after: &[Option<usize>]) -> Vec<Change> {
        (0..after.len())
            .filter(|&h| self.before[h] != after[h])
            .map(|h| Change {
                hole: h,
                removed: self.before[h],
                installed: after[h],
            })
            .collect()
    }
}

/// An input the two sessions share (indices into each [`Measurement::inputs`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SharedInput {
    pub name: String,
    pub before_index: usize,
    pub after_index: usize,
}

/// The inputs the two sessions share (module docs, "Shared errors").
pub fn shared_inputs(bs: &Session, bm: &Measurement, as_: &Session, am: &Measurement) -> Vec<SharedInput> {
    // NOTE: a relative 1e-12 decides "the same number": identical readings give
    // bit-identical means unless reordered, which moves only the last few ulps.
    let same = |i: usize, j: usize| {
        let (a, b) = (&bm.inputs[i], &am.inputs[j]);
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * x.abs().max(y.abs());
        close(a.value, b.value) && close(a.u, b.u)
    };
    let index = |m: &Measurement, name: &str| m.inputs.iter().position(|x| x.name == name);
    let mut out = Vec::new();
    let mut pair = |nb: &str, na: &str, label: String| {
        if let (Some(i), Some(j)) = (index(bm, nb), index(am, na))
            && same(i, j)
            && !out.iter().any(|s: &SharedInput| s.before_index == i)
        {
            out.push(SharedInput {
                name: label,
                before_index: i,
                after_index: j,
            });
        }
    };
    match (&bs.stiffness, &as_.stiffness) {
        (
            Stiffness::Calibrated {
                empty_set: eb,
                loaded_set: lb,
                ..
            },
            Stiffness::Calibrated {
                empty_set: ea,
                loaded_set: la,
                ..
            },
        ) => {
            let n = "I_c (calibration body)";
            pair(n, n, "calibration body MOI I_c (same certificate)".into());
            pair(
                &format!("T[{eb}]"),
                &format!("T[{ea}]"),
                format!("calibration set {eb} (same readings)"),
            );
            pair(
                &format!("T[{lb}]"),
                &format!("T[{la}]"),
                format!("calibration set {lb} (same readings)"),
            );
        }
        (Stiffness::Given { .. }, Stiffness::Given { .. }) => {
            let n = "k (stiffness)";
            pair(n, n, "table stiffness k (same calibration)".into());
        }
        _ => {}
    }
    for fb in &bs.fixtures {
        if let Some(fa) = as_.fixtures.iter().find(|f| f.name == fb.name) {
            pair(
                &format!("T[{}]", fb.tare_set),
                &format!("T[{}]", fa.tare_set),
                format!("fixture {} tare (same readings)", fb.name),
            );
        }
    }
    out
}

/// Cov(y_A, y_B), 10 × 10, from the shared inputs (V4).
pub fn cross_covariance(bm: &Measurement, am: &Measurement, shared: &[SharedInput]) -> DMatrix<f64> {
    let (sb, sa) = (bm.state_jacobian(), am.state_jacobian());
    let mut c = DMatrix::zeros(N_ENTRIES, N_ENTRIES);
    for p in shared {
        for q in shared {
            let cov = bm.input_covariance[(p.before_index, q.before_index)];
            if cov != 0.0 {
                c += sa.column(p.after_index) * sb.column(q.before_index).transpose() * cov;
            }
        }
    }
    c
}

/// The joint test's settings: α and the derived thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Test {
    pub alpha: f64,
    /// Degrees of freedom (rank of Σ_d).
    pub dof: usize,
    /// χ²₁₋α(dof).
    pub chi2_threshold: f64,
    /// Number of elements the per-element limit is corrected for.
    pub elements: usize,
    /// Šidák-corrected per-element limit on |En|.
    pub en_limit: f64,
}

impl Test {
    fn new(alpha: f64, dof: usize, elements: usize) -> Self {
        let chi2_threshold = ChiSquared::new(dof.max(1) as f64).map_or(f64::INFINITY, |d| d.inverse_cdf(1.0 - alpha));
        let alpha_1 = 1.0 - (1.0 - alpha).powf(1.0 / elements.max(1) as f64);
        Self {
            alpha,
            dof,
            chi2_threshold,
            elements,
            en_limit: crate::stats::normal_quantile(1.0 - alpha_1 / 2.0),
        }
    }

    /// The test in words, for the output.
    pub fn describe(&self) -> String {
        format!(
            "joint χ² of the {} differences against their covariance (shared errors accounted for): consistent when χ² ≤ {:.2} (χ² at {:.0} %, {} degrees of freedom) and every |En| ≤ {:.2} (Šidák-corrected for {} elements at α = {})",
            self.elements,
            self.chi2_threshold,
            (1.0 - self.alpha) * 100.0,
            self.dof,
            self.en_limit,
            self.elements,
            self.alpha
        )
    }
}

/// The comparison of the re-measurement with one predicted after-state.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub predicted: Estimate,
    /// d = measured − predicted (V2).
    pub difference: DVector<f64>,
    /// Σ_d (V5).
    pub covariance: DMatrix<f64>,
    /// Cov(measured_i, predicted_i) from the shared inputs, (C J_Bᵀ)_ii.
    pub cov_shared: Vec<f64>,
    /// En_i (V6).
    pub en: Vec<f64>,
    /// χ² (V7) and its degrees of freedom.
    pub chi2: f64,
    pub dof: usize,
}

impl Comparison {
    /// max |En|.
    pub fn max_abs_en(&self) -> f64 {
        self.en.iter().fold(0.0, |m, e| m.max(e.abs()))
    }

    /// The quadratic form vᵀ Σ_d⁻¹ v on the correlation scale (pseudo-inverse over the
    /// eigenvalues kept), and the number kept.
    fn quadratic(&self, v: &DVector<f64>) -> (f64, usize) {
        quadratic(&self.covariance, v)
    }
}

/// vᵀ Σ⁺ v and the rank of Σ, computed on the correlation scale so that kg·m², kg and
/// m mix without round-off trouble.
fn quadratic(cov: &DMatrix<f64>, v: &DVector<f64>) -> (f64, usize) {
    let n = v.len();
    let s: Vec<f64> = (0..n).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let r = DMatrix::from_fn(n, n, |i, j| cov[(i, j)] / (s[i] * s[j]));
    let z = DVector::from_fn(n, |i, _| v[i] / s[i]);
    let eig = (0.5 * (&r + r.transpose())).symmetric_eigen();
    // NOTE: eigenvalues below 1e-10 of the largest (a correlation matrix's is ≤ n) are
    // directions the data cannot test (rank deficiency); they are dropped and the
    // degrees of freedom reduced accordingly.
    let lmax = eig.eigenvalues.max();
    let mut q = 0.0;
    let mut rank = 0;
    for k in 0..n {
        let l = eig.eigenvalues[k];
        if l > 1e-10 * lmax {
            q += eig.eigenvectors.column(k).dot(&z).powi(2) / l;
            rank += 1;
        }
    }
    (q, rank)
}

/// Compares the measured after-state with the prediction from `before` and `changes`.
fn compare(
    hw: &Hardware,
    changes: &[Change],
    before: &Estimate,
    after: &Estimate,
    cross: &DMatrix<f64>,
) -> Result<Comparison, VerifyError> {
    let lin = propagate_changes(hw, changes, before);
    let predicted = Estimate::from_entries(&lin.value, &lin.covariance);
    if !predicted.is_finite() {
        return Err(VerifyError::NotFinite {
            what: "the predicted after-state".into(),
        });
    }
    let jb = lin.jacobian.columns(0, N_ENTRIES).into_owned();
    let c_ap = cross * jb.transpose();
    let covariance = after.covariance.to_dmatrix() + &lin.covariance - &c_ap - c_ap.transpose();
    let difference = after.mean_entries() - &lin.value;
    let mut en = Vec::with_capacity(N_ENTRIES);
    for i in 0..N_ENTRIES {
        let v = covariance[(i, i)];
        if v.is_nan() || v <= 0.0 {
            return Err(VerifyError::ZeroUncertainty {
                element: ENTRY_NAMES[i].into(),
            });
        }
        en.push(difference[i] / v.sqrt());
    }
    let (chi2, dof) = quadratic(&covariance, &difference);
    Ok(Comparison {
        predicted,
        cov_shared: (0..N_ENTRIES).map(|i| c_ap[(i, i)]).collect(),
        difference,
        covariance,
        en,
        chi2,
        dof,
    })
}

/// The kinds of single installation mistake the diagnosis considers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MistakeKind {
    /// The weight is in a mirror hole: diametrically opposite, at the negated clock
    /// angle, or in the other plane at the same clock position (same radius).
    MirrorHole,
    /// The weight is in the adjacent clock position of the same plane.
    NeighbourHole,
    /// Another catalogue part is in the listed hole.
    WrongPart,
    /// The listed weight is not installed.
    MissingWeight,
    /// A weight not listed is installed in an otherwise empty hole.
    ExtraWeight,
}

impl MistakeKind {
    pub fn label(self) -> &'static str {
        match self {
            Self::MirrorHole => "mirror-hole",
            Self::NeighbourHole => "neighbour-hole",
            Self::WrongPart => "wrong-part",
            Self::MissingWeight => "missing-weight",
            Self::ExtraWeight => "extra-weight",
        }
    }
}

/// One single-mistake hypothesis: the listed (hole, part) and what is actually there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mistake {
    pub kind: MistakeKind,
    /// The hole the record lists (for an extra weight, the hole it is in).
    pub hole: usize,
    /// The part the record lists (for an extra weight, the extra part).
    pub part: usize,
    /// Where the weight actually is (mirror or neighbour hole).
    pub actual_hole: Option<usize>,
    /// The part actually installed (wrong part).
    pub actual_part: Option<usize>,
    /// Which mirror or neighbour ("diametrically opposite", …).
    pub relation: Option<&'static str>,
}

impl Mistake {
    /// The after-state this mistake implies.
    fn apply(&self, listed: &[Option<usize>]) -> Vec<Option<usize>> {
        let mut a = listed.to_vec();
        match self.kind {
            MistakeKind::MirrorHole | MistakeKind::NeighbourHole => {
                a[self.hole] = None;
                if let Some(t) = self.actual_hole {
                    a[t] = Some(self.part);
                }
            }
            MistakeKind::WrongPart => a[self.hole] = self.actual_part,
            MistakeKind::MissingWeight => a[self.hole] = None,
            MistakeKind::ExtraWeight => a[self.hole] = Some(self.part),
        }
        a
    }

    /// A sentence for the technician.
    pub fn describe(&self, hw: &Hardware) -> String {
        let (h, p) = (&hw.holes[self.hole].id, &hw.parts[self.part].id);
        match self.kind {
            MistakeKind::MirrorHole | MistakeKind::NeighbourHole => format!(
                "{p} listed in {h} is in {} ({})",
                self.actual_hole.map_or("?", |t| hw.holes[t].id.as_str()),
                self.relation.unwrap_or("")
            ),
            MistakeKind::WrongPart => format!(
                "{h} holds {} instead of {p}",
                self.actual_part.map_or("?", |q| hw.parts[q].id.as_str())
            ),
            MistakeKind::MissingWeight => format!("{p} listed in {h} is not installed"),
            MistakeKind::ExtraWeight => format!("an unlisted {p} is installed in {h}"),
        }
    }
}

/// Clock angle (rad), radius (m) and axial position (m) of a hole.
fn polar(p: &Vector3<f64>) -> (f64, f64, f64) {
    (p.y.atan2(p.x), p.x.hypot(p.y), p.z)
}

/// Wraps an angle to (−π, π].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a.rem_euclid(t);
    if w > std::f64::consts::PI { w - t } else { w }
}

/// The geometric tolerance for "the same place": a quarter of the smallest distance
/// between two holes.
///
/// NOTE: a quarter of the hole spacing tells neighbouring holes apart with margin and
/// still matches positions rounded to 0.1 mm in holes.csv.
fn match_tolerance_m(hw: &Hardware) -> f64 {
    let mut d = f64::INFINITY;
    for (i, a) in hw.holes.iter().enumerate() {
        for b in &hw.holes[i + 1..] {
            let x = (a.position_g_m - b.position_g_m).norm();
            if x > 0.0 {
                d = d.min(x);
            }
        }
    }
    if d.is_finite() { 0.25 * d } else { 1e-3 }
}

/// Mirror holes of `h` with their relation: diametrically opposite (same plane, clock
/// angle + 180°), negated clock angle (same plane, y → −y), other plane at the same
/// clock angle — all at the same radius.
pub fn mirror_holes(hw: &Hardware, h: usize) -> Vec<(usize, &'static str)> {
    let tol = match_tolerance_m(hw);
    let p = hw.holes[h].position_g_m;
    let (a, r, _) = polar(&p);
    let mut out = Vec::new();
    let targets: [(Vector3<f64>, &'static str); 2] = [
        (Vector3::new(-p.x, -p.y, p.z), "diametrically opposite"),
        (Vector3::new(p.x, -p.y, p.z), "clock angle mirrored"),
    ];
    for (t, rel) in targets {
        if (t - p).norm() < tol {
            continue;
        }
        if let Some(k) = (0..hw.holes.len())
            .filter(|&k| k != h && (hw.holes[k].position_g_m - t).norm() < tol)
            .min_by(|&x, &y| {
                let dx = (hw.holes[x].position_g_m - t).norm();
                let dy = (hw.holes[y].position_g_m - t).norm();
                dx.total_cmp(&dy)
            })
            && !out.iter().any(|(o, _)| *o == k)
        {
            out.push((k, rel));
        }
    }
    for (k, other) in hw.holes.iter().enumerate() {
        let (ak, rk, _) = polar(&other.position_g_m);
        let in_other_plane = if hw.holes[h].plane.is_empty() || other.plane.is_empty() {
            (other.position_g_m.z - p.z).abs() > tol
        } else {
            other.plane != hw.holes[h].plane
        };
        if k != h
            && in_other_plane
            && (rk - r).abs() < tol
            && wrap(ak - a).abs() * r.max(rk) < tol
            && !out.iter().any(|(o, _)| *o == k)
        {
            out.push((k, "other plane, same clock angle"));
        }
    }
    out
}

/// The neighbouring holes of `h`: the adjacent clock positions on either side in the
/// same plane (same plane name, or the same z when planes are not named) and radius.
pub fn neighbour_holes(hw: &Hardware, h: usize) -> Vec<(usize, &'static str)> {
    let tol = match_tolerance_m(hw);
    let p = hw.holes[h].position_g_m;
    let (a, r, z) = polar(&p);
    let mut best: [Option<(usize, f64)>; 2] = [None, None];
    for (k, other) in hw.holes.iter().enumerate() {
        let (ak, rk, zk) = polar(&other.position_g_m);
        let same_plane = if hw.holes[h].plane.is_empty() || other.plane.is_empty() {
            (zk - z).abs() < tol
        } else {
            other.plane == hw.holes[h].plane
        };
        if k == h || !same_plane || (rk - r).abs() >= tol {
            continue;
        }
        let d = wrap(ak - a);
        let side = usize::from(d < 0.0);
        if d.abs() * r < tol {
            continue;
        }
        if best[side].is_none_or(|(_, bd)| d.abs() < bd) {
            best[side] = Some((k, d.abs()));
        }
    }
    let mut out = Vec::new();
    for (side, rel) in [
        (0, "next clock position, counter-clockwise"),
        (1, "next clock position, clockwise"),
    ] {
        if let Some((k, _)) = best[side]
            && !out.iter().any(|(o, _)| *o == k)
        {
            out.push((k, rel));
        }
    }
    out
}

/// Every single-mistake hypothesis for the listed after-state.
pub fn hypotheses(hw: &Hardware, inst: &Installation) -> Vec<Mistake> {
    let mut out = Vec::new();
    let listed = &inst.after;
    for h in 0..listed.len() {
        let Some(p) = listed[h] else {
            for q in 0..hw.parts.len() {
                if hw.fits(h, q) {
                    out.push(Mistake {
                        kind: MistakeKind::ExtraWeight,
                        hole: h,
                        part: q,
                        actual_hole: None,
                        actual_part: None,
                        relation: None,
                    });
                }
            }
            continue;
        };
        if inst.before[h] == Some(p) {
            // Untouched by this installation.
            continue;
        }
        let base = Mistake {
            kind: MistakeKind::MissingWeight,
            hole: h,
            part: p,
            actual_hole: None,
            actual_part: None,
            relation: None,
        };
        out.push(base.clone());
        for (kind, list) in [
            (MistakeKind::MirrorHole, mirror_holes(hw, h)),
            (MistakeKind::NeighbourHole, neighbour_holes(hw, h)),
        ] {
            for (t, rel) in list {
                if listed[t].is_none() {
                    out.push(Mistake {
                        kind,
                        actual_hole: Some(t),
                        relation: Some(rel),
                        ..base.clone()
                    });
                }
            }
        }
        for q in (0..hw.parts.len()).filter(|&q| q != p && hw.fits(h, q)) {
            out.push(Mistake {
                kind: MistakeKind::WrongPart,
                actual_part: Some(q),
                ..base.clone()
            });
        }
    }
    out
}

/// P(χ²(k, λ) > c): the noncentral χ² survival function as a Poisson mixture of
/// central ones, Σ_j e^(−λ/2) (λ/2)^j / j! · Q(k + 2j, c).
///
/// NOTE: terms are summed until the Poisson weight left is below 1e-12; beyond
/// λ = 1e4 the probability is 1 to double precision for any threshold used here.
pub fn noncentral_chi2_sf(k: usize, lambda: f64, c: f64) -> f64 {
    if lambda <= 0.0 {
        return ChiSquared::new(k.max(1) as f64).map_or(0.0, |d| d.sf(c));
    }
    if lambda > 1e4 {
        return 1.0;
    }
    let half = 0.5 * lambda;
    let (mut sum, mut weight_sum) = (0.0, 0.0);
    let jmax = (half + 12.0 * half.sqrt() + 60.0) as usize;
    let mut ln_fact = 0.0;
    for j in 0..=jmax {
        if j > 0 {
            ln_fact += (j as f64).ln();
        }
        let w = (-half + j as f64 * half.ln() - ln_fact).exp();
        let q = ChiSquared::new((k + 2 * j) as f64).map_or(0.0, |d| d.sf(c));
        sum += w * q;
        weight_sum += w;
        if 1.0 - weight_sum < 1e-12 && j as f64 > half {
            break;
        }
    }
    sum.clamp(0.0, 1.0)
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

/// Whether each installed weight's absence would show: λ of its removal (module docs).
fn weight_detectability(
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
fn undetectable_mistakes(judged: &[(Mistake, Comparison, f64)], test: &Test) -> Vec<UndetectableMistake> {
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

// ---------------------------------------------------------------------------------
// JSON views.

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
                .map(|c| ChangeView {
                    hole: hole(c.hole),
                    removed: c.removed.map(part),
                    installed: c.installed.map(part),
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
            crate::report::sig(self.test.p_value, 2),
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

    /// The installation as changes per hole: "U01: +B-M6-06", "L04: −W-M6-16", "U03: A → B".
    pub fn changes_text(&self) -> String {
        self.changes
            .iter()
            .map(|c| match (&c.removed, &c.installed) {
                (None, Some(p)) => format!("{}: +{p}", c.hole),
                (Some(r), None) => format!("{}: −{r}", c.hole),
                (Some(r), Some(p)) => format!("{}: {r} → {p}", c.hole),
                (None, None) => c.hole.clone(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::session::LoadOptions;
    use crate::measure::synth::{Truth, WriteOptions};
    use crate::measure::{MeasureOptions, measure};
    use crate::montecarlo::run_rng;
    use rand::RngExt;
    use rand_distr::StandardNormal;
    use std::path::Path;

    fn hardware() -> Hardware {
        Hardware::load(Path::new("data/example/payload.toml")).unwrap()
    }

    fn hole(hw: &Hardware, id: &str) -> usize {
        hw.holes.iter().position(|h| h.id == id).unwrap()
    }

    fn part(hw: &Hardware, id: &str) -> usize {
        hw.parts.iter().position(|p| p.id == id).unwrap()
    }

    /// The installation the tests verify (not a balance solution: a mix of parts and
    /// holes in both planes).
    fn listed(hw: &Hardware) -> Vec<(usize, usize)> {
        [
            ("U03", "W-M6-16"),
            ("L13", "W-M6-16"),
            ("U11", "B-M6-16"),
            ("L07", "W-M6-10"),
        ]
        .iter()
        .map(|(h, p)| (hole(hw, h), part(hw, p)))
        .collect()
    }

    /// A more precise session than the example (40 readings per set, σ = 0.1 ms, mass
    /// to 0.1 g, CoM to 20 µm), so single mistakes of a few grams are detectable.
    fn precise() -> Truth {
        Truth {
            sigma_s: 1e-4,
            repeats: 40,
            mass_u_kg: 1e-4,
            com_u_m: 2e-5,
            ..Truth::example_like()
        }
    }

    /// Before and after sessions from known truth: the after truth carries `actual`
    /// (what is really installed); both use the same calibration body certificate,
    /// drawn once per pair; tares re-run unless `shared_table`.
    fn verify_pair(
        truth: &Truth,
        hw: &Hardware,
        listed: &[(usize, usize)],
        actual: &[(usize, usize)],
        seed: u64,
        shared_table: bool,
    ) -> Verification {
        verify_pair_with(truth, hw, listed, actual, seed, shared_table, &VerifyOptions::default())
    }

    fn verify_pair_with(
        truth: &Truth,
        hw: &Hardware,
        listed: &[(usize, usize)],
        actual: &[(usize, usize)],
        seed: u64,
        shared_table: bool,
        vo: &VerifyOptions,
    ) -> Verification {
        let dir = tempfile::tempdir().unwrap();
        let mut rng = run_rng(seed, 0x7665_7269);
        let z: f64 = rng.sample(StandardNormal);
        let cert = truth.calibration_kg_m2.0 + truth.calibration_kg_m2.1 * z;
        let masses: Vec<(f64, Vector3<f64>)> = actual
            .iter()
            .map(|&(h, p)| (hw.parts[p].mass_kg, hw.holes[h].position_g_m))
            .collect();
        let after_truth = truth.with_masses(&masses);
        let opts = |name: &str| WriteOptions {
            session_name: format!("{name}.toml"),
            periods_name: format!("{name}-periods.csv"),
            calibration_reported_kg_m2: Some(cert),
            table_readings_seed: shared_table.then_some(seed),
        };
        let pb = truth.write_with(dir.path(), &mut rng, &opts("before")).unwrap();
        let pa = after_truth.write_with(dir.path(), &mut rng, &opts("after")).unwrap();
        let mo = MeasureOptions { mc_draws: 0, seed: 1 };
        let bs = Session::load(&pb, &LoadOptions::default()).unwrap();
        let as_ = Session::load(&pa, &LoadOptions::default()).unwrap();
        let (bm, am) = (measure(&bs, &mo).unwrap(), measure(&as_, &mo).unwrap());
        let s = Sessions {
            before_session: &bs,
            before: &bm,
            after_session: &as_,
            after: &am,
        };
        verify(&s, hw, &Installation::new(hw, &[], listed), vo).unwrap()
    }

    #[test]
    fn thresholds_are_the_stated_quantiles() {
        let t = Test::new(0.01, 10, 10);
        assert!((t.chi2_threshold - 23.209).abs() < 1e-3, "{}", t.chi2_threshold);
        // α₁ = 1 − 0.99^(1/10) = 1.005e-3 → z = 3.29.
        assert!((t.en_limit - 3.289).abs() < 2e-3, "{}", t.en_limit);
    }

    #[test]
    fn noncentral_chi2_matches_known_values() {
        // λ = 0 is the central distribution.
        assert!((noncentral_chi2_sf(10, 0.0, 23.209) - 0.01).abs() < 1e-4);
        // Mean k + λ: P(X > k + λ) is a little below ½ (right-skewed).
        let p = noncentral_chi2_sf(10, 40.0, 50.0);
        assert!((0.40..0.5).contains(&p), "{p}");
        assert!(noncentral_chi2_sf(10, 200.0, 23.2) > 0.999_999);
    }

    #[test]
    fn geometry_gives_mirror_and_neighbour_holes() {
        let hw = hardware();
        let ids = |v: Vec<(usize, &str)>| -> Vec<String> { v.iter().map(|(k, _)| hw.holes[*k].id.clone()).collect() };
        assert_eq!(ids(mirror_holes(&hw, hole(&hw, "U03"))), ["U13", "U19", "L03"]);
        assert_eq!(ids(neighbour_holes(&hw, hole(&hw, "U03"))), ["U04", "U02"]);
        assert_eq!(ids(neighbour_holes(&hw, hole(&hw, "L01"))), ["L02", "L20"]);
        // U01 lies on the x axis: its mirrored clock angle is itself, so not listed.
        assert_eq!(ids(mirror_holes(&hw, hole(&hw, "U01"))), ["U11", "L01"]);
    }

    #[test]
    fn shared_inputs_are_found_and_correlate_the_sessions() {
        let hw = hardware();
        let l = listed(&hw);
        let v = verify_pair(&precise(), &hw, &l, &l, 5, false);
        let names: Vec<&str> = v.shared.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["calibration body MOI I_c (same certificate)"]);
        // The certificate's error is a large positive covariance on the MOIs.
        let c = &v.comparison;
        let up = c.predicted.covariance.u();
        let um = v.measured.covariance.u();
        assert!(c.cov_shared[2] > 0.3 * up[2] * um[2], "{:?}", c.cov_shared);
        let v = verify_pair(&precise(), &hw, &l, &l, 5, true);
        assert_eq!(v.shared.len(), 6, "{:?}", v.shared);
    }

    /// A correct installation is called inconsistent about α of the time: 200 seeded
    /// pairs at the example's precision, tares re-run (odd seeds) or shared (even).
    #[test]
    fn false_alarm_rate_is_about_one_percent() {
        let hw = hardware();
        let l = listed(&hw);
        let t = Truth::example_like();
        let n = 200;
        let alarms = (0..n)
            .filter(|&i| !verify_pair(&t, &hw, &l, &l, 1000 + i, i % 2 == 0).consistent)
            .count();
        let rate = alarms as f64 / n as f64;
        eprintln!("false-alarm rate {rate} ({alarms}/{n})");
        // NOTE: at a true rate of 1–2 % the count over 200 exceeds 8 with p < 2 %.
        assert!(rate <= 0.04, "false-alarm rate {rate}");
    }

    /// Each mistake type, made on purpose, is the top diagnosis when detectable.
    #[test]
    fn each_mistake_type_is_the_top_diagnosis() {
        let hw = hardware();
        let l = listed(&hw);
        let (u03, w16) = (hole(&hw, "U03"), part(&hw, "W-M6-16"));
        let cases: Vec<Case> = vec![
            // Diametrically opposite hole.
            (
                MistakeKind::MirrorHole,
                swap_hole(&l, u03, hole(&hw, "U13")),
                hole(&hw, "U13"),
            ),
            // The other plane.
            (
                MistakeKind::MirrorHole,
                swap_hole(&l, u03, hole(&hw, "L03")),
                hole(&hw, "L03"),
            ),
            (
                MistakeKind::NeighbourHole,
                swap_hole(&l, u03, hole(&hw, "U04")),
                hole(&hw, "U04"),
            ),
            (MistakeKind::WrongPart, swap_part(&l, u03, part(&hw, "B-M6-10")), u03),
            (
                MistakeKind::MissingWeight,
                l.iter().copied().filter(|&(h, _)| h != u03).collect(),
                u03,
            ),
            (
                MistakeKind::ExtraWeight,
                [l.clone(), vec![(hole(&hw, "U16"), w16)]].concat(),
                hole(&hw, "U16"),
            ),
        ];
        for (i, (kind, actual, where_)) in cases.into_iter().enumerate() {
            let v = verify_pair(&precise(), &hw, &l, &actual, 77 + i as u64, false);
            assert!(!v.consistent, "case {i} {kind:?}: not detected");
            let top = &v.diagnosis[0];
            assert!(top.detectable, "case {i}: {top:?}");
            assert_eq!(top.mistake.kind, kind, "case {i}: {:?}", v.diagnosis);
            let found = top.mistake.actual_hole.unwrap_or(top.mistake.hole);
            assert_eq!(found, where_, "case {i}: {}", top.mistake.describe(&hw));
            assert!(top.explains, "case {i}: {top:?}");
        }
    }

    /// Over 30 seeds per mistake type at the precise session: how often the mistake is
    /// detected and how often it is the top diagnosis.
    #[test]
    fn detection_and_diagnosis_rates() {
        let hw = hardware();
        let l = listed(&hw);
        let u03 = hole(&hw, "U03");
        let cases: Vec<(&str, Vec<(usize, usize)>)> = vec![
            ("mirror (opposite)", swap_hole(&l, u03, hole(&hw, "U13"))),
            ("neighbour", swap_hole(&l, u03, hole(&hw, "U04"))),
            ("wrong part", swap_part(&l, u03, part(&hw, "B-M6-10"))),
            ("missing", l.iter().copied().filter(|&(h, _)| h != u03).collect()),
            (
                "extra",
                [l.clone(), vec![(hole(&hw, "U16"), part(&hw, "W-M6-16"))]].concat(),
            ),
        ];
        let n = 30;
        for (name, actual) in cases {
            let (mut detected, mut top) = (0, 0);
            for i in 0..n {
                let v = verify_pair(&precise(), &hw, &l, &actual, 5000 + i, false);
                if !v.consistent {
                    detected += 1;
                    let d = &v.diagnosis[0].mistake;
                    let implied = d.apply(&Installation::new(&hw, &[], &l).after);
                    let truth = Installation::new(&hw, &[], &actual).after;
                    if implied == truth {
                        top += 1;
                    }
                }
            }
            eprintln!("{name}: detected {detected}/{n}, top diagnosis {top}/{detected}");
            // NOTE: these mistakes have λ ≳ 100 at this precision: detection is certain
            // and the right diagnosis wins nearly always; 90 % leaves room for the odd
            // draw where a neighbouring hypothesis fits as well.
            assert!(detected == n, "{name}: {detected}/{n}");
            assert!(top as f64 >= 0.9 * detected as f64, "{name}: {top}/{detected}");
        }
    }

    /// At the shipped example's precision (`Truth::example_like`: σ = 0.3 ms, 10
    /// readings per set, mass to 0.5 g, CoM to 50 µm, as data/example/session.toml),
    /// 30 seeds per mistake type: how often each is flagged and how often it is the top
    /// diagnosis, the mean χ² − ν (an estimate of the noncentrality λ) and the
    /// detection probability that λ implies; a light weight's absence is stated as too
    /// small to detect (docs/balancing.md records the numbers).
    #[test]
    fn detection_at_the_example_precision() {
        let hw = hardware();
        let l = listed(&hw);
        let u03 = hole(&hw, "U03");
        // The light case: a 1.45 g brass weight listed in U05 but not installed.
        let (u05, b06) = (hole(&hw, "U05"), part(&hw, "B-M6-06"));
        let light: Vec<(usize, usize)> = [l.clone(), vec![(u05, b06)]].concat();
        let (u13, l03, u04, u16) = (hole(&hw, "U13"), hole(&hw, "L03"), hole(&hw, "U04"), hole(&hw, "U16"));
        // (name, listed, actually installed, the mistake's kind and where it is).
        type Row<'a> = (&'a str, Vec<(usize, usize)>, Vec<(usize, usize)>, MistakeKind, usize);
        let cases: Vec<Row> = vec![
            (
                "mirror (opposite)",
                l.clone(),
                swap_hole(&l, u03, u13),
                MistakeKind::MirrorHole,
                u13,
            ),
            (
                "mirror (other plane)",
                l.clone(),
                swap_hole(&l, u03, l03),
                MistakeKind::MirrorHole,
                l03,
            ),
            (
                "neighbour",
                l.clone(),
                swap_hole(&l, u03, u04),
                MistakeKind::NeighbourHole,
                u04,
            ),
            (
                "wrong part",
                l.clone(),
                swap_part(&l, u03, part(&hw, "B-M6-10")),
                MistakeKind::WrongPart,
                u03,
            ),
            (
                "missing",
                l.clone(),
                l.iter().copied().filter(|&(h, _)| h != u03).collect(),
                MistakeKind::MissingWeight,
                u03,
            ),
            (
                "extra",
                l.clone(),
                [l.clone(), vec![(u16, part(&hw, "W-M6-16"))]].concat(),
                MistakeKind::ExtraWeight,
                u16,
            ),
            (
                "missing light (1.45 g)",
                light.clone(),
                l.clone(),
                MistakeKind::MissingWeight,
                u05,
            ),
        ];
        let n = 30;
        let t = Truth::example_like();
        let threshold = Test::new(ALPHA, 10, 10).chi2_threshold;
        for (name, listed, actual, kind, where_) in cases {
            // Flagged; top diagnosis of the right kind at the right hole; exactly right
            // (also the right part for a wrong part).
            let (mut detected, mut top, mut exact, mut chi2_sum) = (0, 0, 0, 0.0);
            let mut stated_light = 0;
            for i in 0..n {
                let v = verify_pair(&t, &hw, &listed, &actual, 6000 + i, false);
                chi2_sum += v.comparison.chi2;
                let view = v.view(&hw);
                if view.undetectable.iter().any(|h| h == "U05") {
                    stated_light += 1;
                    assert!(view.detectability_text().contains("too small to detect"));
                    assert!(view.detectability_text().contains("U05 B-M6-06"));
                    // The light weight's other mistakes are as invisible as its absence.
                    assert!(
                        view.mistakes_text().contains("too small to detect"),
                        "{}",
                        view.mistakes_text()
                    );
                    assert!(view.undetectable_mistakes.iter().any(|m| m.contains("U05")));
                }
                if !v.consistent {
                    detected += 1;
                    let d = &v.diagnosis[0].mistake;
                    if d.kind == kind && d.actual_hole.unwrap_or(d.hole) == where_ {
                        top += 1;
                    }
                    let implied = d.apply(&Installation::new(&hw, &[], &listed).after);
                    if implied == Installation::new(&hw, &[], &actual).after {
                        exact += 1;
                    } else {
                        eprintln!("  {name}, seed {}: top diagnosis {}", 6000 + i, d.describe(&hw));
                    }
                }
            }
            let lambda = (chi2_sum / n as f64 - 10.0).max(0.0);
            let p = noncentral_chi2_sf(10, lambda, threshold);
            eprintln!(
                "{name}: detected {detected}/{n}, top diagnosis (kind and hole) {top}/{detected}, exact {exact}/{detected}, \
                 mean χ² − ν = {lambda:.1}, P(detect | λ) = {p:.2}"
            );
            if name.starts_with("missing light") {
                // Below the detectable size: stated as such on every seed, and rarely
                // flagged (P(detect) ≈ 0.3).
                assert_eq!(stated_light, n, "{name}");
                assert!(detected <= n / 2, "{name}: {detected}/{n}");
            } else {
                // NOTE: every 8.15 g mistake here has λ ≥ 60 at the example's precision,
                // so detection is certain. Naming it is harder than at the precise
                // session: the neighbour hole is confused with moving the opposite
                // weight the other way (measured 25 of 30 right), and a wrong part is
                // found in the right hole but the lighter parts (1.45–2.6 g) are not
                // told apart; 80 % of the right kind at the right hole is the bound.
                assert!(detected == n, "{name}: {detected}/{n}");
                assert!(top as f64 >= 0.8 * detected as f64, "{name}: {top}/{detected}");
            }
        }
    }

    /// A light weight's absence at the example's precision is flagged as undetectable;
    /// at the precise session it is detectable.
    #[test]
    fn small_mistakes_are_reported_undetectable() {
        let hw = hardware();
        let l = vec![
            (hole(&hw, "U03"), part(&hw, "B-M6-06")),
            (hole(&hw, "L13"), part(&hw, "W-M6-16")),
        ];
        let v = verify_pair(&Truth::example_like(), &hw, &l, &l, 9, false);
        let d: Vec<(bool, f64)> = v
            .detectability
            .iter()
            .map(|d| (d.detectable, d.noncentrality))
            .collect();
        assert!(!d[0].0 && d[1].0, "{d:?}");
        assert!(v.detectability[0].detection_probability < 0.5);
    }

    /// A mistake made on purpose: its kind, what is really installed, where it is.
    type Case = (MistakeKind, Vec<(usize, usize)>, usize);

    /// Ignoring the shared calibration certificate double-counts its error: the test
    /// loses power (a smaller noncentrality for the same missing weight) and the
    /// correct installation's χ² is deflated.
    #[test]
    fn ignoring_shared_errors_loses_power() {
        let hw = hardware();
        let l = listed(&hw);
        let t = Truth::example_like();
        let with = verify_pair(&t, &hw, &l, &l, 21, false);
        let ignore = VerifyOptions {
            ignore_shared: true,
            ..VerifyOptions::default()
        };
        let without = verify_pair_with(&t, &hw, &l, &l, 21, false, &ignore);
        assert!(without.shared.is_empty());
        let lambda = |v: &Verification| v.detectability.iter().map(|d| d.noncentrality).collect::<Vec<_>>();
        eprintln!("λ of each removal, shared: {:?}", lambda(&with));
        eprintln!("λ of each removal, ignored: {:?}", lambda(&without));
        for (a, b) in lambda(&with).iter().zip(lambda(&without)) {
            assert!(*a > b, "{a} vs {b}");
        }
        // u(Izz difference) with the certificate's error removed is smaller.
        let u = |v: &Verification| v.comparison.covariance[(2, 2)].sqrt();
        eprintln!("u(ΔIzz) shared {:.3e}, ignored {:.3e}", u(&with), u(&without));
        assert!(u(&with) < 0.9 * u(&without));
    }

    fn swap_hole(l: &[(usize, usize)], from: usize, to: usize) -> Vec<(usize, usize)> {
        l.iter().map(|&(h, p)| (if h == from { to } else { h }, p)).collect()
    }

    fn swap_part(l: &[(usize, usize)], at: usize, to: usize) -> Vec<(usize, usize)> {
        l.iter().map(|&(h, p)| (h, if h == at { to } else { p })).collect()
    }
}
