//! From a checked session to the inertia tensor about the CoM with its covariance
//! (thesis §4.3.1, Eqs 4.21–4.27; docs/measurement.md).
//!
//! # The measurement model y = f(x)
//!
//! Inputs x (independent unless stated): the mean period of every set, the
//! calibration body's MOI I_c (or the given stiffness k), the mass m and the CoM c
//! (its 3×3 covariance kept).
//!
//! ```text
//! k        = 4π² I_c / (T_c² − T_0²)                       (or given)
//! I_setup,f = k T_f² / 4π²                                  (tare of fixture f)
//! I_o      = k T_o² / 4π² − I_setup,f(o)                   (Eq 4.24, about the shaft axis)
//! d_o²     = |c − p_o|² − ((c − p_o)·u_o)²                  (CoM distance from the shaft)
//! I_cm,o   = I_o − m d_o²                                   (parallel axis)
//! I_cm,o   = u_oᵀ J u_o = ux² Ixx + uy² Iyy + uz² Izz − 2ux uy Pxy − 2ux uz Pxz − 2uy uz Pyz
//! ```
//!
//! The last line over all orientations is solved for (Ixx, Iyy, Izz, Pxy, Pxz, Pyz) by
//! weighted least squares; with the six thesis axes it is exactly Eqs 4.25–4.27
//! (Pxy = (Ixx + Iyy)/2 − I_Axy, …), and extra axes add redundancy and a χ² check.

use crate::inertia::{
    ELEMENT_NAMES, InertiaError, PrincipalFrame, check_physical, principal_frame, tensor_from_elements,
};
use crate::mass_properties::Estimate;
use crate::measure::consistency::{Chi2, chi2};
use crate::measure::determined::{Determination, combination_text, determination, least_squares_operator};
use crate::measure::pendulum::{FOUR_PI2, cycles_needed, repeats_needed};
use crate::measure::physical::{K_PHYSICAL, TriangleMargin, Verdict, triangle_margin};
use crate::measure::prior::{EN_FLAG, Fusion, FusionError, PriorSummary, fuse};
use crate::measure::session::{Session, SessionError, Stiffness};
use crate::measure::tilt::Tilt;
use crate::propagation::{Linear, MonteCarlo, propagate_linear, propagate_mc, summarize};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::Serialize;
use thiserror::Error;

/// Errors of the measurement computation.
#[derive(Debug, Error)]
pub enum MeasureError {
    /// The session could not be read or checked.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The body's MOI in an orientation came out non-positive.
    #[error(
        "{path}: orientation \"{orientation}\": I_body = {value:.4e} kg·m² ≤ 0 — the tare set \"{tare}\" (mean {tare_s:.5} s) is not shorter than the body set (mean {body_s:.5} s): wrong fixture, or tare and body rows swapped"
    )]
    NonPositive {
        path: String,
        orientation: String,
        value: f64,
        tare: String,
        tare_s: f64,
        body_s: f64,
    },
    /// The calibration periods give no positive stiffness.
    #[error(
        "{path}: calibration: loaded set \"{loaded}\" ({loaded_s:.5} s) must oscillate slower than empty set \"{empty}\" ({empty_s:.5} s) — sets swapped?"
    )]
    Calibration {
        path: String,
        empty: String,
        empty_s: f64,
        loaded: String,
        loaded_s: f64,
    },
    /// The orientation axes do not determine the six tensor elements.
    #[error(
        "{path}: the orientation axes are not independent (design-matrix condition {condition:.2e}): they cannot determine all six tensor elements — use x, y, z and three 45° axes"
    )]
    DependentAxes { path: String, condition: f64 },
    /// The measured tensor is not a physical inertia tensor.
    #[error(
        "{path}: the measured tensor (Ixx, Iyy, Izz, Pxy, Pxz, Pyz) = ({elements}) kg·m² is not physical: {reason}"
    )]
    NotPhysical {
        path: String,
        elements: String,
        reason: String,
    },
    /// A triangle inequality is violated beyond K_PHYSICAL times its uncertainty.
    #[error(
        "{path}: the {which} tensor is not physical: the triangle inequality {inequality} is violated by {shortfall:.3e} kg·m², {z:.1} times its standard uncertainty {u:.2e} kg·m² (more than k = {k}): check the axes, the fixtures' tares and the POI signs"
    )]
    Unphysical {
        path: String,
        /// "measured" or "fused (measurement + CAD prior)".
        which: String,
        inequality: String,
        /// −M: by how much the inequality fails, kg·m².
        shortfall: f64,
        u: f64,
        z: f64,
        k: f64,
    },
    /// The CAD prior could not be fused.
    #[error("{path}: [prior]: {source}")]
    Fusion {
        path: String,
        #[source]
        source: FusionError,
    },
    /// A CAD prior cannot be fused into a partial measurement.
    #[error(
        "{path}: [prior]: the orientations do not determine {missing}: a CAD prior is fused only into a full tensor — measure the missing elements (spinbal plan --design) or remove prior.use"
    )]
    PartialPrior { path: String, missing: String },
    /// Too many Monte Carlo propagation draws.
    #[error("--mc-draws {0}: at most {MAX_MC_DRAWS} (the Monte Carlo u converges to ~0.2 % by 1e6)")]
    TooManyDraws(usize),
    /// The propagated covariance is not finite: uncertainties so large they overflow.
    #[error(
        "{path}: the propagated covariance is not finite (an input uncertainty is so large that it overflows): check the `u` values of the session"
    )]
    NonFiniteCovariance { path: String },
}

/// Most Monte Carlo propagation draws one measurement may take.
// NOTE: 1e7 draws × 6 elements is ~0.5 GB of intermediate state; 1e6 already gives
// u to ~0.1 %.
pub const MAX_MC_DRAWS: usize = 10_000_000;

/// Options of [`measure`].
#[derive(Debug, Clone, Copy)]
pub struct MeasureOptions {
    /// Monte Carlo propagation draws (0 = linear only).
    pub mc_draws: usize,
    /// Seed of the Monte Carlo propagation.
    pub seed: u64,
}

impl Default for MeasureOptions {
    fn default() -> Self {
        Self {
            mc_draws: 100_000,
            seed: 1,
        }
    }
}

/// Which input quantity of the model an [`Input`] is: what verification matches the
/// two sessions' inputs by, and the uncertainty budget groups by.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum InputId {
    /// The mean period of a set (by the set's name).
    Period(String),
    /// One of the two tilt angles (0, 1) of an orientation's shaft axis.
    AxisTilt { orientation: String, angle: u8 },
    /// The calibration body's certificate MOI I_c.
    CalibrationBody,
    /// A given table stiffness k.
    Stiffness,
    /// The payload's mass.
    Mass,
    /// A CoM coordinate (0 = x, 1 = y, 2 = z).
    Com(usize),
}

impl InputId {
    /// The name the budget and the JSON show: `T[Ixx]`, `axis[Axz] tilt 1`, `I_c
    /// (calibration body)`, `k (stiffness)`, `mass`, `com_x`.
    pub fn name(&self) -> String {
        match self {
            InputId::Period(set) => format!("T[{set}]"),
            InputId::AxisTilt { orientation, angle } => format!("axis[{orientation}] tilt {}", angle + 1),
            InputId::CalibrationBody => "I_c (calibration body)".into(),
            InputId::Stiffness => "k (stiffness)".into(),
            InputId::Mass => "mass".into(),
            InputId::Com(i) => format!("com_{}", ["x", "y", "z"][(*i).min(2)]),
        }
    }

    /// The budget row the input's share goes to: both tilt angles of an orientation in
    /// one, "axis alignment [O]"; every other input its own.
    pub fn budget_row(&self) -> String {
        match self {
            InputId::AxisTilt { orientation, .. } => format!("axis alignment [{orientation}]"),
            other => other.name(),
        }
    }
}

impl Serialize for InputId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

/// One input quantity of the model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Input {
    /// Which input (serialised as its name: `T[Ixx]`, `I_c (calibration body)`, …).
    #[serde(rename = "name")]
    pub id: InputId,
    /// Value (SI).
    pub value: f64,
    /// Standard uncertainty.
    pub u: f64,
}

/// Per-orientation intermediate results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OrientationResult {
    /// Orientation (= set) name.
    pub name: String,
    /// Shaft axis in G.
    pub axis_g: [f64; 3],
    /// Body MOI about the shaft axis (Eq 4.24), kg·m².
    pub about_shaft_kg_m2: f64,
    /// Parallel-axis term m d² removed, kg·m².
    pub parallel_axis_kg_m2: f64,
    /// MOI about the parallel axis through the CoM, kg·m².
    pub about_com_kg_m2: f64,
    /// Its standard uncertainty, kg·m².
    pub u_kg_m2: f64,
    /// Least-squares residual I_cm,o − uᵀJu, kg·m² (zero with exactly six axes).
    pub residual_kg_m2: f64,
}

pub use crate::mass_properties::Uncertain;

mod plan;
mod results;
mod solve;
pub use plan::*;
pub use results::*;
use solve::*;

impl Principal {
    /// The principal properties of a partial measurement: not determined (NaN, null
    /// in JSON).
    fn undetermined() -> Self {
        let nan = Uncertain {
            value: f64::NAN,
            u: f64::NAN,
        };
        Self {
            moments: [f64::NAN; 3],
            moments_u: [f64::NAN; 3],
            tilt_deg: nan,
            ratio_zz_xx: nan,
            ratio_zz_yy: nan,
            ixx_minus_iyy_kg_m2: nan,
            axes_g: [[f64::NAN; 3]; 3],
        }
    }
}

/// Principal properties with uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Principal {
    /// Principal moments I1, I2, I3 (about P1, P2, P3), kg·m².
    pub moments: [f64; 3],
    /// Their standard uncertainties (linear), kg·m².
    pub moments_u: [f64; 3],
    /// P3 tilt from G z, degrees (u from the Monte Carlo draws when available: the
    /// tilt is non-negative and its distribution is far from normal near zero).
    pub tilt_deg: Uncertain,
    /// Izz/Ixx.
    pub ratio_zz_xx: Uncertain,
    /// Izz/Iyy.
    pub ratio_zz_yy: Uncertain,
    /// Ixx − Iyy, kg·m².
    pub ixx_minus_iyy_kg_m2: Uncertain,
    /// Columns P1, P2, P3 in G.
    pub axes_g: [[f64; 3]; 3],
}

/// Monte Carlo propagation summary for the six elements.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct McSummary {
    pub draws: usize,
    pub value: [f64; 6],
    pub u: [f64; 6],
    /// 95 % coverage intervals.
    pub interval95: [[f64; 2]; 6],
}

/// One row of the uncertainty budget: share of each element's variance from an input.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BudgetRow {
    pub input: String,
    /// Fraction of the variance of Ixx, Iyy, Izz, Pxy, Pxz, Pyz (0–1).
    pub share: [f64; 6],
}

/// The result of a measurement.
#[derive(Debug, Clone, Serialize)]
pub struct Measurement {
    pub mass_kg: Uncertain,
    pub com_m: [Uncertain; 3],
    /// Full CoM covariance (m²).
    pub com_covariance_m2: [[f64; 3]; 3],
    pub stiffness_nm_per_rad: Uncertain,
    /// The empty table's MOI k T_0² / 4π² (kg·m²), when calibrated in the session.
    #[serde(skip)]
    pub empty_table_kg_m2: Option<Uncertain>,
    /// Fixture setup MOIs (name, value, u).
    pub setups: Vec<(String, Uncertain)>,
    pub orientations: Vec<OrientationResult>,
    /// Ixx, Iyy, Izz, Pxy, Pxz, Pyz about the CoM, G axes, kg·m² (Pxy = ∫xy dm).
    pub tensor: [f64; 6],
    pub tensor_u: [f64; 6],
    pub covariance: [[f64; 6]; 6],
    pub mc: Option<McSummary>,
    pub principal: Principal,
    /// POI resolved: |P| ≥ 2u(P), for Pxy, Pxz, Pyz.
    pub poi_resolved: [bool; 3],
    /// Which elements the orientations determine (all six for a full measurement;
    /// the others are NaN in `tensor`, `tensor_u`, `covariance`, `mc` and `principal`).
    pub determination: Determination,
    /// χ² of the residuals against their own covariance (redundant axes only;
    /// src/measure/consistency.rs).
    pub chi2: Option<Chi2>,
    pub inputs: Vec<Input>,
    pub budget: Vec<BudgetRow>,
    pub warnings: Vec<String>,
    /// The CAD prior: measured, CAD and fused side by side with E_n (`None`: the
    /// session has no `[prior]`). When it fuses anything, `tensor`, `tensor_u`,
    /// `covariance`, `mc`, `mass_kg`, `com_m`, `principal` and [`Measurement::estimate`]
    /// are the fused values.
    pub prior: Option<PriorSummary>,
    /// Binding triangle inequality of the measured tensor (and of the fused one).
    pub physical: Vec<(String, TriangleMargin)>,
    /// The fusion (`None`: no prior, or one that fuses nothing).
    #[serde(skip)]
    pub fusion: Option<Fusion>,
    /// Jacobian of the six *measured* elements with respect to the inputs (6 × n);
    /// [`Measurement::state_jacobian`] applies the fusion.
    #[serde(skip)]
    pub jacobian: DMatrix<f64>,
    /// Input covariance (n × n).
    #[serde(skip)]
    pub input_covariance: DMatrix<f64>,
}

impl Measurement {
    /// The measured mass properties with their full covariance: the one value the
    /// balance, the check and the report read.
    pub fn estimate(&self) -> Estimate {
        Estimate::from_entries(&self.state_mean(), &self.state_covariance())
    }

    /// Mean of the state (Ixx, Iyy, Izz, Pxy, Pxz, Pyz, mass, com x, y, z): fused
    /// when a prior fused anything.
    fn state_mean(&self) -> DVector<f64> {
        if let Some(f) = &self.fusion {
            return f.mean.clone();
        }
        let mut v: Vec<f64> = self.tensor.to_vec();
        v.push(self.mass_kg.value);
        v.extend(self.com_m.iter().map(|c| c.value));
        DVector::from_vec(v)
    }

    /// Full 10×10 covariance of [`Measurement::state_mean`]: the tensor's rows of the
    /// Jacobian plus the mass and CoM inputs (the last four inputs), so the
    /// tensor–CoM correlation from the parallel-axis correction is kept.
    ///
    /// With a prior: Σ_f = G Σ_m Gᵀ + K Σ_p Kᵀ (src/measure/prior.rs).
    fn state_covariance(&self) -> DMatrix<f64> {
        if let Some(f) = &self.fusion {
            return f.covariance.clone();
        }
        let s = self.state_jacobian();
        &s * &self.input_covariance * s.transpose()
    }

    /// Jacobian (10 × n) of the measured state (Ixx, Iyy, Izz, Pxy, Pxz, Pyz, mass,
    /// com x, y, z) with respect to [`Measurement::inputs`]: the tensor rows of
    /// [`Measurement::jacobian`], and the mass and CoM rows picking the last four inputs;
    /// with a prior, G times that (the prior is independent of every input, so its
    /// term K Σ_p Kᵀ is in the covariance only).
    pub fn state_jacobian(&self) -> DMatrix<f64> {
        let s = measured_state_jacobian(&self.jacobian);
        match &self.fusion {
            Some(f) => &f.g * s,
            None => s,
        }
    }
}

/// The measured-state Jacobian (10 × n) from the tensor's (6 × n).
fn measured_state_jacobian(jacobian: &DMatrix<f64>) -> DMatrix<f64> {
    let n = jacobian.ncols();
    let mut out = DMatrix::zeros(10, n);
    for i in 0..6 {
        for k in 0..n {
            out[(i, k)] = jacobian[(i, k)];
        }
    }
    for j in 0..4 {
        out[(6 + j, n - 4 + j)] = 1.0;
    }
    out
}

/// The compiled model: input layout and the fixed least-squares operator.
struct Model {
    calibrated: bool,
    cal_sets: Option<(usize, usize)>,
    /// The stiffness k (N·m/rad) or, calibrated, the calibration body's MOI (kg·m²).
    k_input: Uncertain,
    tare_of_orientation: Vec<usize>,
    body_set: Vec<usize>,
    fixture_tare: Vec<usize>,
    axes: Vec<Vector3<f64>>,
    through: Vec<Vector3<f64>>,
    /// Per orientation: its axis-tilt inputs (`None`: no `axis_u_deg`).
    tilts: Vec<Option<Tilt>>,
    /// Number of tilt angles among the inputs (two per tilted orientation).
    n_tilt: usize,
    n_sets: usize,
    /// What the axes determine.
    determination: Determination,
    /// 6 × n_orient weighted least-squares operator (AᵀWA)⁻¹AᵀW.
    ls: DMatrix<f64>,
    a: DMatrix<f64>,
    weights: DVector<f64>,
}

impl Model {
    fn idx_k(&self) -> usize {
        self.n_sets + self.n_tilt
    }
    fn idx_mass(&self) -> usize {
        self.idx_k() + 1
    }
    fn idx_com(&self) -> usize {
        self.idx_k() + 2
    }

    /// The shaft axis of orientation `o`, tilted by its angles in `x`.
    fn axis(&self, o: usize, x: &DVector<f64>) -> Vector3<f64> {
        match &self.tilts[o] {
            Some(t) => t.tilted(&self.axes[o], x),
            None => self.axes[o],
        }
    }

    /// Whether every tilt angle in `x` is zero (the nominal axes).
    fn untilted(&self, x: &DVector<f64>) -> bool {
        self.tilts
            .iter()
            .flatten()
            .all(|t| x[t.index] == 0.0 && x[t.index + 1] == 0.0)
    }

    /// The design matrix of the axes tilted by `x`.
    fn design(&self, x: &DVector<f64>) -> DMatrix<f64> {
        if self.untilted(x) {
            return self.a.clone();
        }
        let axes: Vec<Vector3<f64>> = (0..self.axes.len()).map(|o| self.axis(o, x)).collect();
        DMatrix::from_fn(axes.len(), 6, |r, c| design_row(&axes[r])[c])
    }

    fn stiffness(&self, x: &DVector<f64>) -> f64 {
        if self.calibrated {
            let (e, l) = self.cal_sets.unwrap_or((0, 0));
            FOUR_PI2 * x[self.idx_k()] / (x[l] * x[l] - x[e] * x[e])
        } else {
            x[self.idx_k()]
        }
    }

    /// (about-shaft MOI, parallel-axis term) per orientation.
    fn orientation_moments(&self, x: &DVector<f64>) -> Vec<(f64, f64)> {
        let k = self.stiffness(x);
        let m = x[self.idx_mass()];
        let c = Vector3::new(x[self.idx_com()], x[self.idx_com() + 1], x[self.idx_com() + 2]);
        (0..self.axes.len())
            .map(|o| {
                let t = x[self.body_set[o]];
                let tf = x[self.fixture_tare[self.tare_of_orientation[o]]];
                let i_shaft = k * (t * t - tf * tf) / FOUR_PI2;
                let r = c - self.through[o];
                let d2 = r.norm_squared() - r.dot(&self.axis(o, x)).powi(2);
                (i_shaft, m * d2)
            })
            .collect()
    }

    fn about_com(&self, x: &DVector<f64>) -> DVector<f64> {
        let v = self.orientation_moments(x);
        DVector::from_iterator(v.len(), v.iter().map(|(i, p)| i - p))
    }

    /// The least-squares tensor: e = L I, with L of the tilted axes when `x` tilts any.
    fn tensor(&self, x: &DVector<f64>) -> DVector<f64> {
        let i_cm = self.about_com(x);
        if self.untilted(x) {
            return &self.ls * i_cm;
        }
        match least_squares_operator(&self.design(x), &self.weights, &self.determination) {
            Some(l) => l * i_cm,
            None => DVector::from_element(6, f64::NAN),
        }
    }

    /// The least-squares residuals A ê − I of the (tilted) axes.
    fn residuals(&self, x: &DVector<f64>) -> DVector<f64> {
        self.design(x) * self.tensor(x) - self.about_com(x)
    }
}

/// Singular values of the design matrix below this fraction of the largest count as
/// zero: axes that dependent cannot determine all six elements.
// NOTE: the thesis' six axes give 0.38, any independent axes a fixture can be set to
// well above 1e-3; dependent axes give round-off (~1e-16). 1e-6 refuses a design that
// would amplify the period errors into the tensor a million-fold.
pub(crate) const DEPENDENT_AXES_SV_RATIO: f64 = 1e-6;

/// Rank of the least-squares design matrix of `axes` (its singular values above
/// [`DEPENDENT_AXES_SV_RATIO`] of the largest); 6: the axes determine the tensor.
pub(crate) fn design_rank(axes: &[Vector3<f64>]) -> usize {
    if axes.is_empty() {
        return 0;
    }
    let sv = DMatrix::from_fn(axes.len(), 6, |r, c| design_row(&axes[r])[c]).singular_values();
    let top = sv.max();
    sv.iter().filter(|&&s| s > DEPENDENT_AXES_SV_RATIO * top).count()
}

/// Row of the least-squares design matrix for shaft axis u (unit, G):
/// I_cm = ux² Ixx + uy² Iyy + uz² Izz − 2ux uy Pxy − 2ux uz Pxz − 2uy uz Pyz.
pub(crate) fn design_row(u: &Vector3<f64>) -> [f64; 6] {
    [
        u.x * u.x,
        u.y * u.y,
        u.z * u.z,
        -2.0 * u.x * u.y,
        -2.0 * u.x * u.z,
        -2.0 * u.y * u.z,
    ]
}

/// Derived quantities g(J): I1, I2, I3, tilt (deg), Izz/Ixx, Izz/Iyy, Ixx − Iyy.
fn derived(e: &DVector<f64>) -> DVector<f64> {
    let j = tensor_from_elements(&[e[0], e[1], e[2], e[3], e[4], e[5]]);
    let pf = principal_frame(&j).unwrap_or(PrincipalFrame {
        moments_kg_m2: Vector3::repeat(f64::NAN),
        c: Matrix3::identity(),
    });
    DVector::from_vec(vec![
        pf.moments_kg_m2.x,
        pf.moments_kg_m2.y,
        pf.moments_kg_m2.z,
        pf.tilt_deg(),
        e[2] / e[0],
        e[2] / e[1],
        e[0] - e[1],
    ])
}

/// Computes the tensor, its covariance (GUM and Monte Carlo), principal properties,
/// budget and warnings from a checked session.
///
/// The steps, in order (the first error found is the one reported): input layout,
/// weighted least squares, linear propagation, fusion with a CAD prior, physical
/// consistency, χ² of redundant axes, stiffness and tares, Monte Carlo, principal axes,
/// budget.
pub fn measure(session: &Session, opts: &MeasureOptions) -> Result<Measurement, MeasureError> {
    if opts.mc_draws > MAX_MC_DRAWS {
        return Err(MeasureError::TooManyDraws(opts.mc_draws));
    }
    let path = session.path.display().to_string();
    let (mut model, condition) = compile_model(session, &path)?;
    let (x, cov, inputs) = input_vector(session, &model);
    let mut warnings = session.warnings.clone();
    let om = model.orientation_moments(&x);
    check_shaft_moments(session, &om, &path)?;
    crate::measure::com::check_com_scale(session, &om)?;
    let lin_o = weight_least_squares(&mut model, &x, &cov, condition, &path)?;
    let lin = propagate_tensor(&model, &x, &cov, &path)?;
    let det = model.determination.clone();
    let e_meas: [f64; 6] = std::array::from_fn(|i| lin.value[i]);
    if det.full() {
        check_hard_physical(&e_meas, &path)?;
    } else {
        check_partial(session, &det, &e_meas, &path, &mut warnings)?;
    }
    let st = fused_state(session, &model, &lin, &x, &cov, &path)?;
    if let Some(ps) = &st.prior_summary {
        warnings.extend(prior_warnings(ps, &path));
    }
    let e: [f64; 6] = std::array::from_fn(|i| st.mean[i]);
    let cov6 = st.covariance.view((0, 0), (6, 6)).into_owned();
    if st.fusion.is_some() {
        check_hard_physical(&e, &path)?;
    }
    let physical = if det.full() {
        physical_margins(
            &e_meas,
            &lin.covariance,
            st.fusion.as_ref().map(|_| (&e, &cov6)),
            &path,
            &mut warnings,
        )?
    } else {
        Vec::new()
    };
    let tensor_u: [f64; 6] = std::array::from_fn(|i| cov6[(i, i)].max(0.0).sqrt());
    let i_cm = model.about_com(&x);
    let resid = &model.a * &lin.value - &i_cm;
    let chi2 = consistency(session, &model, &x, &cov, &resid, &path, &mut warnings);
    let orientations = orientation_results(session, &model, &om, &i_cm, &lin_o, &resid);
    let (stiffness_nm_per_rad, setups) = stiffness_and_tares(session, &model, &x, &cov);
    let mc = monte_carlo(&model, &x, &cov, st.fusion.as_ref(), opts);
    if let Some(m) = &mc {
        warnings.extend(mc_linear_warnings(m, &tensor_u, &det.determined));
    }
    let principal = if det.full() {
        let p = principal_properties(&e, &cov6, mc.as_ref(), &path, &mut warnings)?;
        warnings.extend(gyration_warning(&p.moments, st.mean[6], session, &path));
        p
    } else {
        Principal::undetermined()
    };
    let poi_resolved = resolved_pois(&e, &tensor_u, &det.determined, &mut warnings);
    let u_meas = lin.u();
    warnings.extend(axis_alignment_warning(
        session,
        &std::array::from_fn(|i| u_meas[i]),
        &det.determined,
        &path,
    ));
    let mut budget = budget(&inputs, &lin, st.fusion.as_ref(), &st.s_meas, &cov6);
    for row in &mut budget {
        (0..6)
            .filter(|&i| !det.determined[i])
            .for_each(|i| row.share[i] = f64::NAN);
    }
    let (mean_f, cov_f) = (&st.mean, &st.covariance);
    let known = |i: usize| det.determined[i];
    let mask = |i: usize, v: f64| if known(i) { v } else { f64::NAN };
    Ok(Measurement {
        mass_kg: Uncertain {
            value: mean_f[6],
            u: cov_f[(6, 6)].max(0.0).sqrt(),
        },
        com_m: std::array::from_fn(|i| Uncertain {
            value: mean_f[7 + i],
            u: cov_f[(7 + i, 7 + i)].max(0.0).sqrt(),
        }),
        com_covariance_m2: std::array::from_fn(|i| std::array::from_fn(|k| cov_f[(7 + i, 7 + k)])),
        stiffness_nm_per_rad,
        empty_table_kg_m2: empty_table(&model, &x, &cov),
        setups,
        orientations,
        tensor: std::array::from_fn(|i| mask(i, e[i])),
        tensor_u: std::array::from_fn(|i| mask(i, tensor_u[i])),
        covariance: std::array::from_fn(|i| std::array::from_fn(|k| mask(i, mask(k, cov6[(i, k)])))),
        mc: mc.as_ref().map(|m| mc_summary(m, &det.determined)),
        principal,
        poi_resolved,
        determination: det,
        chi2,
        inputs,
        budget,
        warnings,
        prior: st.prior_summary,
        physical,
        fusion: st.fusion,
        jacobian: lin.jacobian,
        input_covariance: cov,
    })
}

#[cfg(test)]
mod tests;
