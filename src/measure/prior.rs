//! CAD prior: the CAD model's mass properties fused with the measurement as a
//! Gaussian prior (docs/measurement.md, "CAD prior").
//!
//! # State and convention
//!
//! The fused state is the ten-entry measured state of
//! [`crate::measure::Measurement::estimate`]:
//! x = (Ixx, Iyy, Izz, Pxy, Pxz, Pyz, m, c_x, c_y, c_z) — tensor about the CoM in G
//! (kg·m², Pxy = ∫xy dm, i.e. the tensor element is −Pxy, docs/conventions.md), mass
//! (kg) and CoM in G (m). A `[prior]` gives CAD values p with standard uncertainties
//! u_p (independent), and a list `use` of the entries to fuse (the set S).
//!
//! # Fusion (generalised least squares)
//!
//! With measured mean x_m and covariance Σ_m (GUM, JCGM 100 §5), and H the rows of
//! the identity picking S, the posterior of a linear-Gaussian model is
//!
//! ```text
//! Σ_f = (Σ_m⁻¹ + Hᵀ Σ_p⁻¹ H)⁻¹,   x_f = Σ_f (Σ_m⁻¹ x_m + Hᵀ Σ_p⁻¹ p)        (GLS)
//! ```
//!
//! computed in the equivalent update form, which needs no inverse of Σ_m (the
//! measured covariance is close to singular between mass and tensor) and keeps Σ_f
//! symmetric positive semi-definite (Joseph form):
//!
//! ```text
//! K   = Σ_m Hᵀ (H Σ_m Hᵀ + Σ_p)⁻¹                                          (gain)
//! x_f = x_m + K (p − H x_m)
//! G   = I − K H
//! Σ_f = G Σ_m Gᵀ + K Σ_p Kᵀ
//! ```
//!
//! Entries outside S are still moved through their correlation with S (fusing c_z
//! moves the tensor, whose parallel-axis correction used c_z).
//!
//! # Normalised discrepancy
//!
//! For every entry the CAD model gives, E_n = (x_m − p)/√(u_m² + u_p²) (ISO 13528
//! §9.7 with standard uncertainties); |E_n| > 3 flags a likely measurement or model
//! error (a sign error in a POI, a wrong fixture, a missing harness in CAD).

use crate::measure::session::SessionError;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Names of the ten state entries, in order, as `use` accepts them.
pub const STATE_NAMES: [&str; 10] = [
    "Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz", "mass", "com_x", "com_y", "com_z",
];

/// Group names `use` accepts, with the entries they stand for.
pub const GROUPS: [(&str, &[usize]); 4] = [
    ("moments", &[0, 1, 2]),
    ("pois", &[3, 4, 5]),
    ("tensor", &[0, 1, 2, 3, 4, 5]),
    ("com", &[7, 8, 9]),
];

/// |E_n| above which a CAD–measurement discrepancy is flagged.
// NOTE: 3 standard uncertainties of the difference: a false alarm rate of 0.27 % per
// entry for Gaussian errors, ~2.6 % over the ten entries — rare enough that a flag
// is worth a look, the same k as the physical-consistency error.
pub const EN_FLAG: f64 = 3.0;

/// `[prior]` as written in the session TOML.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorSpec {
    /// Free text: which CAD model, revision.
    #[serde(default)]
    pub source: String,
    /// POI convention of `inertia_kg_m2`: "integral" (Pxy = ∫xy dm, spinbal's) or
    /// "tensor" (the tensor elements −∫xy dm, as the thesis prints them).
    pub poi_convention: String,
    /// CAD tensor about the CoM in G: Ixx, Iyy, Izz, Pxy, Pxz, Pyz (kg·m²).
    pub inertia_kg_m2: [f64; 6],
    /// Relative standard uncertainty of the CAD moments (e.g. 0.02).
    pub moi_u_rel: Option<f64>,
    /// Absolute standard uncertainty of the CAD moments (kg·m²).
    pub moi_u_kg_m2: Option<f64>,
    /// Absolute standard uncertainty of the CAD POIs (kg·m²).
    pub poi_u_kg_m2: Option<f64>,
    /// CAD mass (kg).
    pub mass_kg: Option<f64>,
    /// Relative standard uncertainty of the CAD mass.
    pub mass_u_rel: Option<f64>,
    /// Absolute standard uncertainty of the CAD mass (kg).
    pub mass_u_kg: Option<f64>,
    /// CAD CoM in G (m).
    pub com_m: Option<[f64; 3]>,
    /// Standard uncertainty of each CAD CoM coordinate (m).
    pub com_u_m: Option<[f64; 3]>,
    /// Entries to fuse: names of [`STATE_NAMES`] or groups of [`GROUPS`]. Empty:
    /// compare only (E_n), fuse nothing.
    #[serde(default, rename = "use")]
    pub use_: Vec<String>,
}

/// A checked prior: value and u of every state entry the CAD model gives.
#[derive(Debug, Clone, PartialEq)]
pub struct Prior {
    pub source: String,
    /// CAD value per state entry (`None`: the CAD model does not give it).
    pub value: [Option<f64>; 10],
    /// Its standard uncertainty.
    pub u: [f64; 10],
    /// Fused entries.
    pub used: [bool; 10],
}

impl Prior {
    /// Indices of the fused entries.
    pub fn used_indices(&self) -> Vec<usize> {
        (0..10).filter(|&i| self.used[i]).collect()
    }

    /// Whether the prior fuses anything (an empty `use` only compares, E_n).
    pub fn fuses_any(&self) -> bool {
        self.used.iter().any(|u| *u)
    }
}

/// CAD values and their standard uncertainties.
struct Entries<const N: usize> {
    value: [f64; N],
    u: [f64; N],
}

/// Errors of one prior file, each naming its `prior.*` key and value.
struct KeyCheck<'p> {
    path: &'p Path,
}

impl KeyCheck<'_> {
    /// The error for `prior.<k>` = `value`.
    fn err(&self, k: &str, value: String, problem: &str) -> SessionError {
        SessionError::Key {
            path: self.path.to_path_buf(),
            key: format!("prior.{k}"),
            value,
            problem: problem.to_string(),
        }
    }

    /// `v` if finite and above 0.
    fn positive(&self, k: &str, v: f64) -> Result<f64, SessionError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(k, crate::format::value_text(v), "must be a positive number"))
        }
    }

    /// A prior u at most its value's size: beyond it the prior says nothing, and its
    /// square (1e300²) overflows the fusion into a zero fused u.
    fn bounded(&self, k: &str, u: f64, limit: f64, unit: &str) -> Result<f64, SessionError> {
        let u = self.positive(k, u)?;
        if u > limit {
            return Err(self.err(
                k,
                crate::format::value_text(u),
                &format!(
                    "is above {} {unit}, the size of the CAD value itself: a prior that uncertain says nothing — leave its quantities out of `use` instead",
                    crate::format::value_text(limit)
                ),
            ));
        }
        Ok(u)
    }
}

impl PriorSpec {
    /// Checks the spec; errors name the `prior.*` key and value.
    pub fn check(&self, path: &Path) -> Result<Prior, SessionError> {
        let c = KeyCheck { path };
        let mut value = [None; 10];
        let mut u = [f64::NAN; 10];
        let tensor = self.tensor_entries(&c)?;
        for i in 0..6 {
            (value[i], u[i]) = (Some(tensor.value[i]), tensor.u[i]);
        }
        if let Some((m, mu)) = self.mass_entry(&c)? {
            (value[6], u[6]) = (Some(m), mu);
        }
        if let Some(com) = self.com_entries(&c)? {
            for i in 0..3 {
                (value[7 + i], u[7 + i]) = (Some(com.value[i]), com.u[i]);
            }
        }
        let key = |k: &str, v: String, p: &str| c.err(k, v, p);
        let used = self.used_quantities(&value, &key)?;
        Ok(Prior {
            source: self.source.clone(),
            value,
            u,
            used,
        })
    }

    /// Ixx, Iyy, Izz, Pxy, Pxz, Pyz in spinbal's convention (POI = ∫xy dm) and their u.
    fn tensor_entries(&self, c: &KeyCheck) -> Result<Entries<6>, SessionError> {
        let sign = match self.poi_convention.as_str() {
            "integral" => 1.0,
            "tensor" => -1.0,
            other => {
                return Err(c.err(
                    "poi_convention",
                    format!("\"{other}\""),
                    "expected \"integral\" (Pxy = ∫xy dm, spinbal's outputs) or \"tensor\" (tensor elements −∫xy dm, the thesis' Eq 4.20)",
                ));
            }
        };
        let mut value = [0.0; 6];
        for (i, v) in self.inertia_kg_m2.iter().enumerate() {
            if !v.is_finite() || (i < 3 && *v <= 0.0) {
                return Err(c.err(
                    "inertia_kg_m2",
                    format!("{:?}", self.inertia_kg_m2),
                    "must be six finite numbers (Ixx, Iyy, Izz > 0, then Pxy, Pxz, Pyz)",
                ));
            }
            value[i] = if i < 3 { *v } else { sign * v };
        }
        let largest_moi = self.inertia_kg_m2[..3].iter().copied().fold(0.0, f64::max);
        let moi = match (self.moi_u_rel, self.moi_u_kg_m2) {
            (Some(r), None) => {
                let r = c.bounded("moi_u_rel", r, MAX_PRIOR_U_REL, "(relative)")?;
                [0, 1, 2].map(|i| r * self.inertia_kg_m2[i])
            }
            (None, Some(a)) => [c.bounded("moi_u_kg_m2", a, largest_moi, "kg·m²")?; 3],
            _ => {
                return Err(c.err(
                    "moi_u_rel",
                    "(moi_u_rel and moi_u_kg_m2)".into(),
                    "give exactly one of `moi_u_rel` (relative) or `moi_u_kg_m2` (absolute)",
                ));
            }
        };
        let poi = c.bounded(
            "poi_u_kg_m2",
            self.poi_u_kg_m2.ok_or_else(|| {
                c.err(
                    "poi_u_kg_m2",
                    "(missing)".into(),
                    "the CAD POIs need an absolute uncertainty",
                )
            })?,
            largest_moi,
            "kg·m² (the largest CAD MOI)",
        )?;
        Ok(Entries {
            value,
            u: [moi[0], moi[1], moi[2], poi, poi, poi],
        })
    }

    /// The CAD mass (kg) and its u, when the prior gives one.
    fn mass_entry(&self, c: &KeyCheck) -> Result<Option<(f64, f64)>, SessionError> {
        let Some(m) = self.mass_kg else { return Ok(None) };
        if !(m.is_finite() && m > 0.0) {
            return Err(c.err(
                "mass_kg",
                crate::format::value_text(m),
                "must be a positive number of kg",
            ));
        }
        let u = match (self.mass_u_rel, self.mass_u_kg) {
            (Some(r), None) => c.bounded("mass_u_rel", r, MAX_PRIOR_U_REL, "(relative)")? * m,
            (None, Some(a)) => c.bounded("mass_u_kg", a, m, "kg")?,
            _ => {
                return Err(c.err(
                    "mass_u_rel",
                    "(mass_u_rel and mass_u_kg)".into(),
                    "with `mass_kg`, give exactly one of `mass_u_rel` or `mass_u_kg`",
                ));
            }
        };
        Ok(Some((m, u)))
    }

    /// The CAD centre of mass (m) and its u per axis, when the prior gives both.
    fn com_entries(&self, c: &KeyCheck) -> Result<Option<Entries<3>>, SessionError> {
        match (self.com_m, self.com_u_m) {
            (Some(com), Some(cu)) => {
                if !com.iter().all(|v| v.is_finite()) {
                    return Err(c.err("com_m", format!("{com:?}"), "must be three finite numbers (m)"));
                }
                let mut u = [0.0; 3];
                for i in 0..3 {
                    u[i] = c.bounded("com_u_m", cu[i], MAX_PRIOR_COM_U_M, "m")?;
                }
                Ok(Some(Entries { value: com, u }))
            }
            (None, None) => Ok(None),
            _ => Err(c.err(
                "com_m",
                "(com_m or com_u_m alone)".into(),
                "give both `com_m` and `com_u_m`",
            )),
        }
    }

    /// The quantities `use` fuses (names or groups), each one the prior gives a value for.
    fn used_quantities(
        &self,
        value: &[Option<f64>; 10],
        key: &impl Fn(&str, String, &str) -> SessionError,
    ) -> Result<[bool; 10], SessionError> {
        let mut used = [false; 10];
        for name in &self.use_ {
            let idx: Vec<usize> = if let Some(i) = STATE_NAMES.iter().position(|n| n == name) {
                vec![i]
            } else if let Some((_, g)) = GROUPS.iter().find(|(g, _)| g == name) {
                g.to_vec()
            } else {
                return Err(key(
                    "use",
                    format!("\"{name}\""),
                    &format!(
                        "unknown quantity (known: {}, or the groups moments, pois, tensor, com)",
                        STATE_NAMES.join(", ")
                    ),
                ));
            };
            for i in idx {
                if value[i].is_none() {
                    return Err(key(
                        "use",
                        format!("\"{name}\""),
                        &format!("the prior gives no CAD value for {}", STATE_NAMES[i]),
                    ));
                }
                used[i] = true;
            }
        }
        Ok(used)
    }
}

/// The result of [`fuse`].
#[derive(Debug, Clone)]
pub struct Fusion {
    /// x_f (10).
    pub mean: DVector<f64>,
    /// Σ_f (10 × 10).
    pub covariance: DMatrix<f64>,
    /// G = I − K H (10 × 10): x_f = G x_m + K p.
    pub g: DMatrix<f64>,
    /// K (10 × |S|).
    pub k: DMatrix<f64>,
    /// p over S.
    pub p: DVector<f64>,
    /// Σ_p over S (diagonal).
    pub prior_covariance: DMatrix<f64>,
}

/// Largest relative uncertainty of a prior value (`moi_u_rel`, `mass_u_rel`).
// NOTE: 1 (100 %): a CAD value less certain than its own size adds nothing to a
// measurement, and its fused result is the measured one to within 10⁻⁶ relative.
pub const MAX_PRIOR_U_REL: f64 = 1.0;

/// Largest uncertainty of a prior CoM coordinate (m).
// NOTE: 1 m, far beyond any CAD model of a small payload; bounds the fusion's squares.
pub const MAX_PRIOR_COM_U_M: f64 = 1.0;

/// Errors of the fusion.
#[derive(Debug, thiserror::Error)]
pub enum FusionError {
    /// H Σ_m Hᵀ + Σ_p is singular (cannot happen with positive prior u).
    #[error("the CAD prior cannot be fused: the innovation covariance is singular")]
    Singular,
}

/// Fuses the prior's used entries with the measured state (module docs).
pub fn fuse(mean: &DVector<f64>, cov: &DMatrix<f64>, prior: &Prior) -> Result<Fusion, FusionError> {
    let s = prior.used_indices();
    let n = mean.len();
    let h = DMatrix::from_fn(s.len(), n, |r, c| if s[r] == c { 1.0 } else { 0.0 });
    let p = DVector::from_iterator(s.len(), s.iter().map(|&i| prior.value[i].unwrap_or(f64::NAN)));
    let sp = DMatrix::from_diagonal(&DVector::from_iterator(s.len(), s.iter().map(|&i| prior.u[i].powi(2))));
    let innov = &h * cov * h.transpose() + &sp;
    let chol = innov.cholesky().ok_or(FusionError::Singular)?;
    // K = Σ_m Hᵀ S⁻¹ = (S⁻¹ H Σ_m)ᵀ (S and Σ_m symmetric).
    let k = chol.solve(&(&h * cov)).transpose();
    let g = DMatrix::identity(n, n) - &k * &h;
    let fused_mean = mean + &k * (&p - &h * mean);
    let c = &g * cov * g.transpose() + &k * &sp * k.transpose();
    let covariance = 0.5 * (&c + c.transpose());
    Ok(Fusion {
        mean: fused_mean,
        covariance,
        g,
        k,
        p,
        prior_covariance: sp,
    })
}

/// One state entry side by side: measured, CAD, fused and E_n.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PriorRow {
    pub quantity: String,
    pub measured: f64,
    pub measured_u: f64,
    pub cad: Option<f64>,
    pub cad_u: Option<f64>,
    pub fused: f64,
    pub fused_u: f64,
    /// (measured − CAD)/√(u_m² + u_CAD²); `None` without a CAD value.
    pub en: Option<f64>,
    /// Whether the CAD value was fused.
    pub used: bool,
}

/// What the report and the outputs need of a prior (the `measure --json` `prior` key).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PriorSummary {
    pub source: String,
    /// Fused entries, by name.
    pub used: Vec<String>,
    /// CAD tensor (Ixx, Iyy, Izz, Pxy, Pxz, Pyz; Pxy = ∫xy dm), kg·m².
    pub cad: [f64; 6],
    /// E_n of the six tensor elements.
    pub en: [f64; 6],
    /// All ten state entries side by side.
    pub rows: Vec<PriorRow>,
    /// Entries with |E_n| > [`EN_FLAG`].
    pub flagged: Vec<String>,
}

impl PriorSummary {
    /// The largest |E_n| of an entry the measurement fused (`None` when no fused entry
    /// has a CAD value): above [`EN_FLAG`] the fused result rests on a prior the
    /// measurement contradicts (docs/measurement.md, "CAD prior").
    pub fn largest_fused_en(&self) -> Option<f64> {
        self.rows
            .iter()
            .filter(|r| r.used)
            .filter_map(|r| r.en.map(f64::abs))
            .reduce(f64::max)
    }
}

/// Builds the side-by-side summary.
pub fn summarize(
    prior: &Prior,
    measured: &DVector<f64>,
    measured_cov: &DMatrix<f64>,
    fused: &DVector<f64>,
    fused_cov: &DMatrix<f64>,
) -> PriorSummary {
    let rows: Vec<PriorRow> = (0..10)
        .map(|i| {
            let um = measured_cov[(i, i)].max(0.0).sqrt();
            let cad_u = prior.value[i].map(|_| prior.u[i]);
            let en = prior.value[i].map(|p| (measured[i] - p) / (um * um + prior.u[i].powi(2)).sqrt());
            PriorRow {
                quantity: STATE_NAMES[i].to_string(),
                measured: measured[i],
                measured_u: um,
                cad: prior.value[i],
                cad_u,
                fused: fused[i],
                fused_u: fused_cov[(i, i)].max(0.0).sqrt(),
                en,
                used: prior.used[i],
            }
        })
        .collect();
    let flagged = rows
        .iter()
        .filter(|r| r.en.is_some_and(|e| e.abs() > EN_FLAG))
        .map(|r| r.quantity.clone())
        .collect();
    PriorSummary {
        source: prior.source.clone(),
        used: prior
            .used_indices()
            .iter()
            .map(|&i| STATE_NAMES[i].to_string())
            .collect(),
        cad: std::array::from_fn(|i| prior.value[i].unwrap_or(f64::NAN)),
        en: std::array::from_fn(|i| rows[i].en.unwrap_or(f64::NAN)),
        rows,
        flagged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prior_all(p: &[f64], u: &[f64]) -> Prior {
        Prior {
            source: String::new(),
            value: std::array::from_fn(|i| Some(p[i])),
            u: std::array::from_fn(|i| u[i]),
            used: [true; 10],
        }
    }

    #[test]
    fn update_form_equals_gls_formula() {
        // A correlated, well-conditioned measured covariance.
        let a = DMatrix::from_fn(10, 10, |r, c| ((r * 7 + c * 3) % 11) as f64 / 11.0 - 0.5);
        let cov = &a * a.transpose() + DMatrix::identity(10, 10) * 0.3;
        let m = DVector::from_fn(10, |i, _| i as f64);
        let p: Vec<f64> = (0..10).map(|i| i as f64 + 1.0).collect();
        let u: Vec<f64> = (0..10).map(|i| 0.5 + 0.1 * i as f64).collect();
        let prior = prior_all(&p, &u);
        let f = fuse(&m, &cov, &prior).unwrap();
        let sp_inv = DMatrix::from_diagonal(&DVector::from_iterator(10, u.iter().map(|v| 1.0 / (v * v))));
        let cm_inv = cov.clone().try_inverse().unwrap();
        let post = (&cm_inv + &sp_inv).try_inverse().unwrap();
        let mean = &post * (&cm_inv * &m + &sp_inv * DVector::from_vec(p));
        assert!((&f.mean - mean).norm() < 1e-10);
        assert!((&f.covariance - post).norm() < 1e-10);
    }

    #[test]
    fn fusing_one_entry_moves_its_correlated_partner() {
        // Two entries, correlation 0.8; fuse the first only with an equal-u prior.
        let mut cov = DMatrix::identity(10, 10);
        cov[(0, 9)] = 0.8;
        cov[(9, 0)] = 0.8;
        let m = DVector::zeros(10);
        let mut prior = prior_all(&[0.0; 10], &[1.0; 10]);
        prior.value[9] = Some(2.0);
        prior.used = [false; 10];
        prior.used[9] = true;
        let f = fuse(&m, &cov, &prior).unwrap();
        // Scalar update: K = 1/2 on entry 9, 0.8/2 on entry 0.
        assert!((f.mean[9] - 1.0).abs() < 1e-12);
        assert!((f.mean[0] - 0.8).abs() < 1e-12);
        assert!((f.covariance[(9, 9)] - 0.5).abs() < 1e-12);
        assert!((f.covariance[(0, 0)] - (1.0 - 0.32)).abs() < 1e-12);
        // Untouched, uncorrelated entries stay.
        assert_eq!(f.covariance[(3, 3)], 1.0);
        assert_eq!(f.mean[3], 0.0);
    }

    #[test]
    fn spec_checks_convention_groups_and_keys() {
        let spec = |extra: &str| -> Result<Prior, SessionError> {
            let t = format!(
                "poi_convention = \"tensor\"\ninertia_kg_m2 = [0.01, 0.01, 0.013, -1e-5, 2e-5, -5e-5]\nmoi_u_rel = 0.02\npoi_u_kg_m2 = 3e-6\nmass_kg = 3.4\nmass_u_rel = 0.01\n{extra}"
            );
            let s: PriorSpec = toml::from_str(&t).unwrap();
            s.check(Path::new("s.toml"))
        };
        let p = spec("use = [\"moments\", \"mass\"]").unwrap();
        assert_eq!(p.used_indices(), vec![0, 1, 2, 6]);
        // "tensor" convention: Pxy = −(tensor element).
        assert_eq!(p.value[3], Some(1e-5));
        assert_eq!(p.value[5], Some(5e-5));
        assert!((p.u[0] - 2e-4).abs() < 1e-15);
        assert!((p.u[6] - 0.034).abs() < 1e-12);
        let e = spec("use = [\"com_z\"]").unwrap_err().to_string();
        assert!(e.contains("prior.use") && e.contains("no CAD value for com_z"), "{e}");
        let e = spec("use = [\"Pzz\"]").unwrap_err().to_string();
        assert!(e.contains("unknown quantity"), "{e}");
        let e = spec("moi_u_kg_m2 = 1e-5").unwrap_err().to_string();
        assert!(e.contains("exactly one of"), "{e}");
    }
}
