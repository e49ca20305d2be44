//! Scenario files: every parameter of a Monte Carlo coning study (docs/scenarios.md).
//!
//! A scenario is TOML. Unknown keys are errors that name the key; missing keys take
//! the documented defaults, which are the thesis' (MATLAB main driver) values.

use crate::dynamics::BetaAxis;
use crate::dynamics::integrator::Method;
use crate::inertia::{derived_poi_error, tensor_from_elements, tensor_from_thesis_elements};
use crate::stats::Level;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

mod checks;
pub use checks::*;

/// Errors from reading or checking a scenario.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: cannot read scenario file")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The TOML is malformed or has an unknown/mistyped key.
    #[error("{path}: {message}")]
    Parse {
        path: PathBuf,
        /// The editor line the parser points at.
        line: Option<u64>,
        /// The dotted key on that line.
        key: Option<String>,
        message: String,
    },
    /// A value is out of its valid range.
    #[error("{path}: key `{key}` = {value}: {problem}")]
    Invalid {
        path: PathBuf,
        key: String,
        value: String,
        problem: String,
    },
}

/// Which POI-tensor convention the `[body]` elements use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Convention {
    /// `ixy, ixz, iyz` are tensor elements (thesis / MATLAB).
    Thesis,
    /// `pxy, pxz, pyz` are ∫ x y dm (tensor element −Pxy): this crate's convention.
    #[default]
    Poi,
}

/// `[body]`: nominal mass properties, about the CoM in G axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// Mass (kg).
    #[serde(default = "d_mass")]
    pub mass_kg: f64,
    /// Convention of the off-diagonal entries.
    #[serde(default)]
    pub convention: Convention,
    /// Moments (kg·m²).
    pub ixx: f64,
    pub iyy: f64,
    pub izz: f64,
    /// Thesis tensor elements (with `convention = "thesis"`).
    pub ixy: Option<f64>,
    pub ixz: Option<f64>,
    pub iyz: Option<f64>,
    /// POIs ∫ x y dm (with `convention = "poi"`).
    pub pxy: Option<f64>,
    pub pxz: Option<f64>,
    pub pyz: Option<f64>,
}

fn d_mass() -> f64 {
    3.4
}

impl Body {
    /// The nominal tensor J (kg·m², G axes).
    pub fn tensor(&self) -> Matrix3<f64> {
        match self.convention {
            Convention::Thesis => tensor_from_thesis_elements(
                self.ixx,
                self.iyy,
                self.izz,
                self.ixy.unwrap_or(0.0),
                self.ixz.unwrap_or(0.0),
                self.iyz.unwrap_or(0.0),
            ),
            Convention::Poi => tensor_from_elements(&[
                self.ixx,
                self.iyy,
                self.izz,
                self.pxy.unwrap_or(0.0),
                self.pxz.unwrap_or(0.0),
                self.pyz.unwrap_or(0.0),
            ]),
        }
    }

    /// The tensor elements (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) as the thesis writes them.
    pub fn thesis_elements(&self) -> [f64; 6] {
        let j = self.tensor();
        [j[(0, 0)], j[(1, 1)], j[(2, 2)], j[(0, 1)], j[(0, 2)], j[(1, 2)]]
    }
}

/// `[simulation]`: propagation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// Duration (s).
    #[serde(default = "d_tf")]
    pub t_final_s: f64,
    /// Step (s).
    #[serde(default = "d_dt")]
    pub dt_s: f64,
    /// Integrator (`rk4`, `rk38`, `rk5`).
    #[serde(default)]
    pub integrator: Method,
    /// `rotational` (7 states, default) or `full` (13 states with gravity).
    #[serde(default)]
    pub model: ModelKind,
}

/// Which state model a study integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// ω and e only (κ, β identical to the full model when M = 0).
    #[default]
    Rotational,
    /// All 13 states with point-mass gravity.
    Full,
}

fn d_tf() -> f64 {
    5.0
}
fn d_dt() -> f64 {
    0.001
}

impl Default for Simulation {
    fn default() -> Self {
        Self {
            t_final_s: d_tf(),
            dt_s: d_dt(),
            integrator: Method::Rk4,
            model: ModelKind::Rotational,
        }
    }
}

/// `[ejection]`: nominal initial conditions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ejection {
    /// Spin rate about G z (Hz); ω_G0 = (0, 0, 2π·spin_hz) before perturbation.
    #[serde(default = "d_spin")]
    pub spin_hz: f64,
    /// Nominal transverse rates added in G (rad/s).
    #[serde(default)]
    #[serde(deserialize_with = "crate::io::exact_array")]
    pub omega_g_extra_rad_s: [f64; 3],
    /// Ejection speed along I x (m/s).
    #[serde(default = "d_speed")]
    pub speed_m_s: f64,
    /// CoM position in I (m).
    #[serde(default = "d_pos")]
    #[serde(deserialize_with = "crate::io::exact_array")]
    pub position_i_m: [f64; 3],
    /// B-field direction in I (unit vector; normalised).
    #[serde(default = "d_b")]
    #[serde(deserialize_with = "crate::io::exact_array")]
    pub b_field_i: [f64; 3],
    /// Axis β is measured to: `boom` (G z, default) or `principal` (P3, thesis code).
    #[serde(default)]
    pub beta_axis: BetaAxis,
    /// Initial attitude: `composed` (R_IP = cᵀ·R_err, docs/conventions.md, default) or
    /// `thesis-code` (the MATLAB driver's Euler-angle construction, for comparison).
    #[serde(default)]
    pub attitude_init: AttitudeInit,
}

/// How the initial attitude is built from the principal frame and the pointing error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum AttitudeInit {
    /// R_IP(0) = cᵀ·R_err: G coincides with I but for the pointing error.
    #[default]
    Composed,
    /// The thesis MATLAB driver's construction (see `EjectionInit::state13_thesis_code`).
    ThesisCode,
}

fn d_spin() -> f64 {
    2.0
}
fn d_speed() -> f64 {
    50.0
}
fn d_pos() -> [f64; 3] {
    [6_378_000.0, 0.0, 0.0]
}
fn d_b() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

impl Default for Ejection {
    fn default() -> Self {
        Self {
            spin_hz: d_spin(),
            omega_g_extra_rad_s: [0.0; 3],
            speed_m_s: d_speed(),
            position_i_m: d_pos(),
            b_field_i: d_b(),
            beta_axis: BetaAxis::Boom,
            attitude_init: AttitudeInit::Composed,
        }
    }
}

/// `poi_error`: a number, or `"derived"` (worst-case rule of Eqs 4.25–4.27).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PoiError {
    /// A fixed relative error factor.
    Value(f64),
    /// A rule name; only `"derived"` is accepted.
    Rule(String),
}

/// `[dispersion.mass_properties]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassPropertiesDispersion {
    /// Switch for the group.
    #[serde(default = "d_true")]
    pub enabled: bool,
    /// Relative MOI error (3-σ): Ixx ← Ixx(1 + moi_error·rc_std·N).
    #[serde(default = "d_moi")]
    pub moi_error: f64,
    /// Relative POI error (3-σ) or `"derived"`.
    #[serde(default = "d_poi")]
    pub poi_error: PoiError,
    /// Relative mass error (3-σ).
    #[serde(default = "d_mass_err")]
    pub mass_error: f64,
}

fn d_true() -> bool {
    true
}
fn d_moi() -> f64 {
    0.01
}
fn d_poi() -> PoiError {
    PoiError::Value(90.55)
}
fn d_mass_err() -> f64 {
    0.05
}

impl Default for MassPropertiesDispersion {
    fn default() -> Self {
        Self {
            enabled: true,
            moi_error: d_moi(),
            poi_error: d_poi(),
            mass_error: d_mass_err(),
        }
    }
}

/// `[dispersion.rates]`: angular-rate perturbations added to ω_G0 (`ang_rate_pert`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RatesDispersion {
    /// Switch for the whole group.
    #[serde(default = "d_true")]
    pub enabled: bool,
    /// Residual roll/transverse rates of the main payload on/off.
    #[serde(default = "d_true")]
    pub residual: bool,
    /// Gas-spring pressure-imbalance rate on/off.
    #[serde(default = "d_true")]
    pub ejection_imbalance: bool,
    /// Tip-off on/off.
    #[serde(default = "d_true")]
    pub tipoff: bool,
    /// Residual roll rate bound before `uf` (deg/s), uniform.
    #[serde(default = "d_roll")]
    pub roll_deg_s: f64,
    /// Residual transverse rate bound before `uf` (deg/s), uniform.
    #[serde(default = "d_trans")]
    pub transverse_deg_s: f64,
    /// Gas-spring pressure imbalance 3-σ before `uf` (psi), normal.
    #[serde(default = "d_dp")]
    pub pressure_imbalance_psi: f64,
    /// Worst-case tip-off rate (deg/s); `uf` is not applied (as in the thesis).
    #[serde(default = "d_tip")]
    pub tipoff_deg_s: f64,
    /// Eq 4.32 parameter (ASSUMPTION): gas-spring piston area (m²); 1.5 in bore.
    #[serde(default = "d_area")]
    pub piston_area_m2: f64,
    /// Eq 4.32 parameter (ASSUMPTION): lever arm, main-payload CG to gas spring (m).
    #[serde(default = "d_la")]
    pub lever_arm_m: f64,
    /// Eq 4.32 parameter (ASSUMPTION): ejection duration (s).
    #[serde(default = "d_dte")]
    pub ejection_duration_s: f64,
    /// Eq 4.32 parameter (ASSUMPTION): main-payload transverse MOI (kg·m²).
    #[serde(default = "d_itrans")]
    pub main_payload_transverse_moi_kg_m2: f64,
}

fn d_roll() -> f64 {
    0.5
}
fn d_trans() -> f64 {
    0.2
}
fn d_dp() -> f64 {
    20.0
}
fn d_tip() -> f64 {
    60.0
}
fn d_area() -> f64 {
    std::f64::consts::PI * (1.5f64 * 0.0254).powi(2) / 4.0
}
fn d_la() -> f64 {
    0.25
}
fn d_dte() -> f64 {
    0.012
}
fn d_itrans() -> f64 {
    150.0
}

impl Default for RatesDispersion {
    fn default() -> Self {
        Self {
            enabled: true,
            residual: true,
            ejection_imbalance: true,
            tipoff: true,
            roll_deg_s: d_roll(),
            transverse_deg_s: d_trans(),
            pressure_imbalance_psi: d_dp(),
            tipoff_deg_s: d_tip(),
            piston_area_m2: d_area(),
            lever_arm_m: d_la(),
            ejection_duration_s: d_dte(),
            main_payload_transverse_moi_kg_m2: d_itrans(),
        }
    }
}

/// `[dispersion.pointing]`: roll and pointing error of the ACS (`pointing_error`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointingDispersion {
    /// Switch.
    #[serde(default = "d_true")]
    pub enabled: bool,
    /// Roll error bound before `uf` (deg), uniform.
    #[serde(default = "d_er")]
    pub roll_deg: f64,
    /// Pointing error bound before `uf` (deg), uniform.
    #[serde(default = "d_ep")]
    pub pointing_deg: f64,
}

fn d_er() -> f64 {
    0.8
}
fn d_ep() -> f64 {
    0.5
}

impl Default for PointingDispersion {
    fn default() -> Self {
        Self {
            enabled: true,
            roll_deg: d_er(),
            pointing_deg: d_ep(),
        }
    }
}

/// `[dispersion.velocity]`: ejection-velocity error (no effect on attitude).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocityDispersion {
    /// Switch.
    #[serde(default = "d_true")]
    pub enabled: bool,
    /// Relative 3-σ error of each component.
    #[serde(default = "d_verr")]
    pub error: f64,
}

fn d_verr() -> f64 {
    0.01
}

impl Default for VelocityDispersion {
    fn default() -> Self {
        Self {
            enabled: true,
            error: d_verr(),
        }
    }
}

/// `[dispersion]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dispersion {
    /// Turns a 3-σ bound into a standard deviation (1/3).
    #[serde(default = "d_rc")]
    pub rc_std: f64,
    /// Margin applied to the launch-vehicle team's numbers (1.25).
    #[serde(default = "d_uf")]
    pub uf: f64,
    #[serde(default)]
    pub mass_properties: MassPropertiesDispersion,
    #[serde(default)]
    pub rates: RatesDispersion,
    #[serde(default)]
    pub pointing: PointingDispersion,
    #[serde(default)]
    pub velocity: VelocityDispersion,
}

fn d_rc() -> f64 {
    1.0 / 3.0
}
fn d_uf() -> f64 {
    1.25
}

impl Default for Dispersion {
    fn default() -> Self {
        Self {
            rc_std: d_rc(),
            uf: d_uf(),
            mass_properties: Default::default(),
            rates: Default::default(),
            pointing: Default::default(),
            velocity: Default::default(),
        }
    }
}

/// `[requirements]`: pass/fail thresholds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Requirements {
    /// Maximum coning angle (deg).
    #[serde(default = "d_kappa")]
    pub coning_deg: f64,
    /// Maximum B-field alignment angle (deg).
    #[serde(default = "d_beta")]
    pub b_field_deg: f64,
    /// Statistic judged: mean, p95, p997, p95_lognormal, p997_lognormal.
    #[serde(default)]
    pub level: Level,
}

fn d_kappa() -> f64 {
    5.0
}
fn d_beta() -> f64 {
    25.0
}

impl Default for Requirements {
    fn default() -> Self {
        Self {
            coning_deg: d_kappa(),
            b_field_deg: d_beta(),
            level: Level::P997Lognormal,
        }
    }
}

/// `[study]`: default run count and seed (the command line may override them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyDefaults {
    #[serde(default = "d_runs")]
    pub runs: u64,
    #[serde(default = "d_seed")]
    pub seed: u64,
}

fn d_runs() -> u64 {
    1000
}
fn d_seed() -> u64 {
    1
}

impl Default for StudyDefaults {
    fn default() -> Self {
        Self {
            runs: d_runs(),
            seed: d_seed(),
        }
    }
}

/// A complete Monte Carlo scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name.
    #[serde(default)]
    pub name: String,
    /// What the scenario reproduces or asks.
    #[serde(default)]
    pub description: String,
    pub body: Body,
    #[serde(default)]
    pub simulation: Simulation,
    #[serde(default)]
    pub ejection: Ejection,
    #[serde(default)]
    pub dispersion: Dispersion,
    #[serde(default)]
    pub requirements: Requirements,
    #[serde(default)]
    pub study: StudyDefaults,
}

impl Scenario {
    /// Parses a scenario from TOML text; `path` is used in messages.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| {
            let f = crate::io::TomlFault::new(text, &e);
            ScenarioError::Parse {
                path: path.to_path_buf(),
                line: f.line,
                key: f.key,
                message: f.message,
            }
        })?;
        s.check(path)?;
        Ok(s)
    }

    /// Reads and checks a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = crate::io::read_text(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// The effective POI error factor (resolving `"derived"`).
    pub fn poi_error(&self) -> f64 {
        let mp = &self.dispersion.mass_properties;
        match &mp.poi_error {
            PoiError::Value(v) => *v,
            PoiError::Rule(_) => derived_poi_error(&self.body.thesis_elements(), mp.moi_error),
        }
    }

    /// ω_G0 before perturbation (rad/s).
    pub fn omega_g0(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, 2.0 * std::f64::consts::PI * self.ejection.spin_hz)
            + Vector3::from(self.ejection.omega_g_extra_rad_s)
    }

    fn check(&self, path: &Path) -> Result<(), ScenarioError> {
        let bad = |key: &str, value: f64, problem: &str| ScenarioError::Invalid {
            path: path.to_path_buf(),
            key: key.to_string(),
            value: crate::format::value_text(value),
            problem: problem.to_string(),
        };
        let b = &self.body;
        let (set_t, set_p) = (
            b.ixy.is_some() || b.ixz.is_some() || b.iyz.is_some(),
            b.pxy.is_some() || b.pxz.is_some() || b.pyz.is_some(),
        );
        if (b.convention == Convention::Thesis && set_p) || (b.convention == Convention::Poi && set_t) {
            return Err(ScenarioError::Invalid {
                path: path.to_path_buf(),
                key: "body.convention".into(),
                value: format!("{:?}", b.convention).to_lowercase(),
                problem: "convention \"thesis\" takes ixy/ixz/iyz (tensor elements); \"poi\" takes pxy/pxz/pyz (∫xy dm); do not mix them".into(),
            });
        }
        for (k, v) in [
            ("body.ixx", b.ixx),
            ("body.iyy", b.iyy),
            ("body.izz", b.izz),
            ("body.mass_kg", b.mass_kg),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(k, v, "must be a positive number"));
            }
        }
        if b.mass_kg > crate::units::MAX_PAYLOAD_MASS_KG {
            return Err(bad(
                "body.mass_kg",
                b.mass_kg,
                &format!(
                    "must be at most {} kg, as a session's mass (grams typed as kilograms?)",
                    crate::units::MAX_PAYLOAD_MASS_KG
                ),
            ));
        }
        for (k, v) in [
            ("ixy", b.ixy),
            ("ixz", b.ixz),
            ("iyz", b.iyz),
            ("pxy", b.pxy),
            ("pxz", b.pxz),
            ("pyz", b.pyz),
        ] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return Err(bad(&format!("body.{k}"), v, "must be finite"));
            }
        }
        crate::inertia::check_physical(&b.tensor()).map_err(|e| ScenarioError::Invalid {
            path: path.to_path_buf(),
            key: "body".into(),
            value: format!("{:?}", crate::inertia::elements(&b.tensor())),
            problem: e.to_string(),
        })?;
        let wrap = |section: &str, e: Invalid| ScenarioError::Invalid {
            path: path.to_path_buf(),
            key: format!("{section}.{}", e.key),
            value: e.value,
            problem: e.problem,
        };
        self.simulation.check().map_err(|e| wrap("simulation", e))?;
        self.ejection.check().map_err(|e| wrap("ejection", e))?;
        self.dispersion.check().map_err(|e| wrap("dispersion", e))?;
        self.requirements.check().map_err(|e| wrap("requirements", e))?;
        self.study.check().map_err(|e| wrap("study", e))?;
        if !(self.poi_error().is_finite()) {
            return Err(bad(
                "dispersion.mass_properties.poi_error",
                self.poi_error(),
                "must be finite",
            ));
        }
        Ok(())
    }
}

/// The six thesis scenarios shipped in `data/scenarios/`, compiled in so `validate`,
/// `bench` and `demo` work from any directory: (name, TOML text).
pub const BUILTIN: [(&str, &str); 6] = [
    (
        "thesis-baseline",
        include_str!("../../data/scenarios/thesis-baseline.toml"),
    ),
    (
        "thesis-isolation-mass",
        include_str!("../../data/scenarios/thesis-isolation-mass.toml"),
    ),
    (
        "thesis-isolation-rates",
        include_str!("../../data/scenarios/thesis-isolation-rates.toml"),
    ),
    (
        "thesis-isolation-pointing",
        include_str!("../../data/scenarios/thesis-isolation-pointing.toml"),
    ),
    (
        "thesis-balanced-1pct",
        include_str!("../../data/scenarios/thesis-balanced-1pct.toml"),
    ),
    (
        "thesis-balanced-halfpct",
        include_str!("../../data/scenarios/thesis-balanced-halfpct.toml"),
    ),
];

/// A built-in scenario by name.
pub fn builtin(name: &str) -> Option<Scenario> {
    BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .and_then(|(n, t)| Scenario::from_toml(t, Path::new(&format!("data/scenarios/{n}.toml"))).ok())
}

#[cfg(test)]
mod tests;
