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
use crate::measure::tilt::{self, Tilt};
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

/// One input quantity of the model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Input {
    /// Name (set name, `I_c`, `k`, `mass`, `com_x`, …).
    pub name: String,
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

/// A partial measurement (the axes do not determine all six elements): each
/// determined MOI must be positive, a prior cannot be fused, and a warning says what is
/// determined and, where that is not a set of elements, which combinations.
fn check_partial(
    session: &Session,
    det: &Determination,
    e: &[f64; 6],
    path: &str,
    warnings: &mut Vec<String>,
) -> Result<(), MeasureError> {
    if let Some(i) = (0..3).find(|&i| det.determined[i] && e[i] <= 0.0) {
        return Err(not_physical(
            path,
            e,
            InertiaError::NotPositiveDefinite { min_moment_kg_m2: e[i] },
        ));
    }
    if session.prior.as_ref().is_some_and(|p| p.fuses_any()) {
        return Err(MeasureError::PartialPrior {
            path: path.to_string(),
            missing: det.missing().join(", "),
        });
    }
    let present = det.present();
    let mut text = format!(
        "{path}: partial measurement: the {} orientation(s) determine {} of the six tensor elements ({}); {} not determined",
        session.orientations.len(),
        present.len(),
        if present.is_empty() {
            "none".to_string()
        } else {
            present.join(", ")
        },
        det.missing().join(", "),
    );
    if !det.combinations.is_empty() {
        let combos: Vec<String> = det.combinations.iter().map(combination_text).collect();
        text.push_str(&format!(
            "; they also determine the combination(s) {} (kg·m²), which are not tensor elements",
            combos.join(", ")
        ));
    }
    text.push_str("; principal axes and inertia ratios need the full tensor");
    if session.prior.is_some() {
        text.push_str(", and the [prior] is compared only with a full tensor (not compared)");
    }
    warnings.push(text);
    Ok(())
}

/// The χ² of the residuals against their own covariance (src/measure/consistency.rs),
/// with a warning naming the most discrepant orientation when they are inconsistent.
fn consistency(
    session: &Session,
    model: &Model,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
    resid: &DVector<f64>,
    path: &str,
    warnings: &mut Vec<String>,
) -> Option<Chi2> {
    let dof = model.axes.len().saturating_sub(model.determination.rank);
    if dof == 0 {
        return None;
    }
    let lin_r = propagate_linear(&|x| model.residuals(x), x, &pooled_period_covariance(session, cov));
    let c = chi2(resid, &lin_r.covariance, dof)?;
    if c.inconsistent() {
        let w = &c.worst;
        warnings.push(format!(
            "{path}: the {} orientations are inconsistent: χ² = {:.2} for {} degrees of freedom (p = {:.2e}); the largest standardised residual is orientation \"{}\": {:.3e} kg·m², {:.1} times its u — usually a mounting tilt, a wrong axis in the session, or a reading typed into the wrong set",
            model.axes.len(),
            c.value,
            c.dof,
            c.p,
            session.orientations[w.orientation].name,
            w.residual_kg_m2,
            w.standardised,
        ));
    }
    Some(c)
}

/// The input covariance with every single-period set's u(T̄)² taken from the pooled
/// scatter of all such sets, max(s_p, timer_u)²/n, s_p² = Σ(n − 1)s² / Σ(n − 1).
///
/// NOTE: each set's own max(s, timer_u)/√n rests on n − 1 = 9 degrees of freedom and
/// its floor overstates u on average, which skews the test towards "consistent" (mean
/// χ² ≈ 0.9·dof on example-like sessions); pooled over ~100 degrees of freedom the
/// variances are nearly exact and χ² follows its distribution (docs/measurement.md).
fn pooled_period_covariance(session: &Session, cov: &DMatrix<f64>) -> DMatrix<f64> {
    let single = || session.sets.values().filter(|st| !st.from_timestamps && st.n >= 2);
    let dof: usize = single().map(|st| st.n - 1).sum();
    if dof == 0 {
        return cov.clone();
    }
    let pooled_s = (single().map(|st| (st.n - 1) as f64 * st.std_s.powi(2)).sum::<f64>() / dof as f64).sqrt();
    let sigma_s = pooled_s.max(session.timer_u_s);
    let mut out = cov.clone();
    for (i, st) in session.sets.values().enumerate() {
        if !st.from_timestamps && st.n >= 2 {
            out[(i, i)] = sigma_s * sigma_s / st.n as f64;
        }
    }
    out
}

/// A warning when some orientation has no `axis_u_deg`: the size of the POIs' u with
/// 0.1° on those orientations, against the u without.
fn axis_alignment_warning(
    session: &Session,
    tensor_u: &[f64; 6],
    determined: &[bool; 6],
    path: &str,
) -> Option<String> {
    let missing: Vec<&str> = session
        .orientations
        .iter()
        .filter(|o| o.axis_u_rad.is_none())
        .map(|o| o.name.as_str())
        .collect();
    if missing.is_empty() {
        return None;
    }
    // NOTE: 0.1° is the accuracy of a good fixture (docs/measurement.md, "Axis alignment").
    let with = tensor_u_with_axis_u(session, 0.1f64.to_radians())?;
    let pois: Vec<String> = (3..6)
        .filter(|&i| determined[i])
        .map(|i| {
            format!(
                "u({}) {:.2e} instead of {:.2e} kg·m² (×{:.2})",
                ELEMENT_NAMES[i],
                with[i],
                tensor_u[i],
                with[i] / tensor_u[i]
            )
        })
        .collect();
    Some(format!(
        "{path}: no `axis_u_deg` for orientation(s) {}: axis alignment is left out of the uncertainty; at 0.1° (a good fixture) this session would give {} — give `axis_u_deg` on each [[fixture]] (or [[orientation]])",
        missing.join(", "),
        if pois.is_empty() {
            "larger u".to_string()
        } else {
            pois.join(", ")
        },
    ))
}

/// The tensor's linear u with `u_rad` on every orientation without an `axis_u_deg`.
fn tensor_u_with_axis_u(session: &Session, u_rad: f64) -> Option<[f64; 6]> {
    let mut s = session.clone();
    for o in s.orientations.iter_mut().filter(|o| o.axis_u_rad.is_none()) {
        o.axis_u_rad = Some(u_rad);
    }
    s.prior = None;
    let path = String::new();
    let (mut model, condition) = compile_model(&s, &path).ok()?;
    let (x, cov, _) = input_vector(&s, &model);
    weight_least_squares(&mut model, &x, &cov, condition, &path).ok()?;
    let lin = propagate_tensor(&model, &x, &cov, &path).ok()?;
    let u = lin.u();
    Some(std::array::from_fn(|i| u[i]))
}

/// The position of a set in the input vector (the sets by name come first).
fn set_position(set_index: &[String], s: &str) -> usize {
    set_index.iter().position(|x| x == s).unwrap_or(0)
}

/// The input layout and the unweighted least-squares design of a session, with the
/// design's condition number; refuses a calibration whose loaded period is not longer
/// than the empty one and axes that do not determine the six elements.
fn compile_model(session: &Session, path: &str) -> Result<(Model, f64), MeasureError> {
    let set_index: Vec<String> = session.sets.keys().cloned().collect();
    let pos = |s: &str| set_position(&set_index, s);
    let (calibrated, cal_sets, k_value, k_u) = match &session.stiffness {
        Stiffness::Given { k_nm_per_rad, u } => (false, None, *k_nm_per_rad, *u),
        Stiffness::Calibrated {
            inertia_kg_m2,
            inertia_u_kg_m2,
            empty_set,
            loaded_set,
        } => {
            let (te, tl) = (session.sets[empty_set].mean_s, session.sets[loaded_set].mean_s);
            if tl <= te {
                return Err(MeasureError::Calibration {
                    path: path.to_string(),
                    empty: empty_set.clone(),
                    empty_s: te,
                    loaded: loaded_set.clone(),
                    loaded_s: tl,
                });
            }
            (
                true,
                Some((pos(empty_set), pos(loaded_set))),
                *inertia_kg_m2,
                *inertia_u_kg_m2,
            )
        }
    };
    let axes: Vec<Vector3<f64>> = session.orientations.iter().map(|o| o.axis_g).collect();
    let no = axes.len();
    let a = DMatrix::from_fn(no, 6, |r, c| design_row(&axes[r])[c]);
    let sv = a.clone().svd(false, false).singular_values;
    let condition = sv.max() / sv.min().max(f64::MIN_POSITIVE);
    let determination = determination(&axes);
    let mut n_tilt = 0;
    let tilts = session
        .orientations
        .iter()
        .map(|o| {
            o.axis_u_rad.map(|u| {
                let t = Tilt::new(&o.axis_g, set_index.len() + n_tilt, u);
                n_tilt += 2;
                t
            })
        })
        .collect();
    let model = Model {
        calibrated,
        cal_sets,
        k_input: Uncertain { value: k_value, u: k_u },
        tare_of_orientation: session.orientations.iter().map(|o| o.fixture).collect(),
        body_set: session.orientations.iter().map(|o| pos(&o.name)).collect(),
        fixture_tare: session.fixtures.iter().map(|f| pos(&f.tare_set)).collect(),
        axes,
        through: session.orientations.iter().map(|o| o.through_g_m).collect(),
        tilts,
        n_tilt,
        n_sets: set_index.len(),
        determination,
        ls: DMatrix::zeros(6, no),
        a,
        weights: DVector::from_element(no, 1.0),
    };
    Ok((model, condition))
}

/// The input vector x, its covariance and the named inputs: the mean period of every
/// set (by name), the stiffness or calibration body, the mass and the CoM (its 3×3
/// covariance kept).
fn input_vector(session: &Session, model: &Model) -> (DVector<f64>, DMatrix<f64>, Vec<Input>) {
    let n = model.idx_com() + 3;
    let mut x = vec![0.0; n];
    let mut cov = DMatrix::zeros(n, n);
    let mut inputs = Vec::new();
    for (i, (s, st)) in session.sets.iter().enumerate() {
        x[i] = st.mean_s;
        cov[(i, i)] = st.u_mean_s.powi(2);
        inputs.push(Input {
            name: format!("T[{s}]"),
            value: x[i],
            u: st.u_mean_s,
        });
    }
    for (o, t) in session.orientations.iter().zip(&model.tilts) {
        let Some(t) = t else { continue };
        for (j, name) in tilt::input_names(&o.name).into_iter().enumerate() {
            cov[(t.index + j, t.index + j)] = t.u_rad * t.u_rad;
            inputs.push(Input {
                name,
                value: 0.0,
                u: t.u_rad,
            });
        }
    }
    let k = model.k_input;
    let n_sets = model.idx_k();
    x[n_sets] = k.value;
    cov[(n_sets, n_sets)] = k.u * k.u;
    inputs.push(Input {
        name: if model.calibrated {
            "I_c (calibration body)".into()
        } else {
            "k (stiffness)".into()
        },
        value: k.value,
        u: k.u,
    });
    x[n_sets + 1] = session.mass_kg;
    cov[(n_sets + 1, n_sets + 1)] = session.mass_u_kg.powi(2);
    inputs.push(Input {
        name: "mass".into(),
        value: session.mass_kg,
        u: session.mass_u_kg,
    });
    for i in 0..3 {
        x[n_sets + 2 + i] = session.com.value_g_m[i];
        for j in 0..3 {
            cov[(n_sets + 2 + i, n_sets + 2 + j)] = session.com.covariance_m2[(i, j)];
        }
        inputs.push(Input {
            name: format!("com_{}", ["x", "y", "z"][i]),
            value: session.com.value_g_m[i],
            u: session.com.covariance_m2[(i, i)].max(0.0).sqrt(),
        });
    }
    (DVector::from_vec(x), cov, inputs)
}

/// Refuses an orientation whose MOI about the shaft is not positive (its period not
/// longer than its fixture's tare).
fn check_shaft_moments(session: &Session, om: &[(f64, f64)], path: &str) -> Result<(), MeasureError> {
    for (o, (i_shaft, _)) in om.iter().enumerate() {
        if *i_shaft <= 0.0 {
            let or = &session.orientations[o];
            let tare = &session.fixtures[or.fixture].tare_set;
            return Err(MeasureError::NonPositive {
                path: path.to_string(),
                orientation: or.name.clone(),
                value: *i_shaft,
                tare: tare.clone(),
                tare_s: session.sets[tare].mean_s,
                body_s: session.sets[&or.name].mean_s,
            });
        }
    }
    Ok(())
}

/// Sets the model's least-squares weights and operator; returns the linear propagation
/// of the about-CoM MOIs the weights come from.
// NOTE: weights are 1/u² of each about-CoM MOI (linear, correlations ignored for the
// weights only; the covariance of the tensor keeps them).
fn weight_least_squares(
    model: &mut Model,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
    condition: f64,
    path: &str,
) -> Result<Linear, MeasureError> {
    let lin_o = propagate_linear(&|x| model.about_com(x), x, cov);
    let no = model.axes.len();
    let w = DVector::from_iterator(no, lin_o.u().iter().map(|u| 1.0 / u.max(1e-30).powi(2)));
    model.ls = least_squares_operator(&model.a, &w, &model.determination).ok_or(MeasureError::DependentAxes {
        path: path.to_string(),
        condition,
    })?;
    model.weights = w;
    Ok(lin_o)
}

/// The tensor's linear (GUM) propagation; refuses an overflowed one, which would print
/// as "± 0" and pass.
fn propagate_tensor(model: &Model, x: &DVector<f64>, cov: &DMatrix<f64>, path: &str) -> Result<Linear, MeasureError> {
    let lin: Linear = propagate_linear(&|x| model.tensor(x), x, cov);
    if !(lin.covariance.iter().all(|v| v.is_finite()) && cov.iter().all(|v| v.is_finite())) {
        return Err(MeasureError::NonFiniteCovariance { path: path.to_string() });
    }
    Ok(lin)
}

/// The error of a tensor that is not a physical body.
fn not_physical(path: &str, e: &[f64; 6], err: InertiaError) -> MeasureError {
    MeasureError::NotPhysical {
        path: path.to_string(),
        elements: e.iter().map(|v| format!("{v:.4e}")).collect::<Vec<_>>().join(", "),
        reason: err.to_string(),
    }
}

/// Positive definiteness and finiteness are hard checks; the triangle inequality is
/// tested against its uncertainty in [`physical_margins`] (src/measure/physical.rs).
fn check_hard_physical(e: &[f64; 6], path: &str) -> Result<(), MeasureError> {
    match check_physical(&tensor_from_elements(e)) {
        Ok(_) | Err(InertiaError::Triangle { .. }) => Ok(()),
        Err(err) => Err(not_physical(path, e, err)),
    }
}

/// The ten-entry state (tensor, mass, CoM): as measured, and fused with the CAD prior
/// when the session uses one.
struct FusedState {
    /// Jacobian (10 × n) of the measured state with respect to the inputs.
    s_meas: DMatrix<f64>,
    /// The state the measurement reports: fused, or as measured.
    mean: DVector<f64>,
    covariance: DMatrix<f64>,
    fusion: Option<Fusion>,
    prior_summary: Option<PriorSummary>,
}

/// The measured state and, with a prior, its fusion and the side-by-side summary.
fn fused_state(
    session: &Session,
    model: &Model,
    lin: &Linear,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
    path: &str,
) -> Result<FusedState, MeasureError> {
    let s_meas = measured_state_jacobian(&lin.jacobian);
    let mut mean_meas: Vec<f64> = lin.value.iter().take(6).copied().collect();
    mean_meas.extend_from_slice(&[
        x[model.idx_mass()],
        x[model.idx_com()],
        x[model.idx_com() + 1],
        x[model.idx_com() + 2],
    ]);
    let mean_meas = DVector::from_vec(mean_meas);
    let cov_meas = &s_meas * cov * s_meas.transpose();
    let fusion = match &session.prior {
        Some(p) if p.fuses_any() => Some(fuse(&mean_meas, &cov_meas, p).map_err(|source| MeasureError::Fusion {
            path: path.to_string(),
            source,
        })?),
        _ => None,
    };
    let (mean, covariance) = match &fusion {
        Some(f) => (f.mean.clone(), f.covariance.clone()),
        None => (mean_meas.clone(), cov_meas.clone()),
    };
    // A partial measurement has no values for its undetermined elements to compare
    // (check_partial says so).
    let prior_summary = session
        .prior
        .as_ref()
        .filter(|_| model.determination.full())
        .map(|p| crate::measure::prior::summarize(p, &mean_meas, &cov_meas, &mean, &covariance));
    Ok(FusedState {
        s_meas,
        mean,
        covariance,
        fusion,
        prior_summary,
    })
}

/// A warning for every entry where the measurement and the CAD prior disagree.
fn prior_warnings(ps: &PriorSummary, path: &str) -> Vec<String> {
    ps.rows
        .iter()
        .filter(|r| ps.flagged.contains(&r.quantity))
        .map(|r| {
            format!(
                "{path}: {}: measured {:.4e} ± {:.1e} and CAD {:.4e} ± {:.1e} disagree, E_n = {:+.1} (|E_n| > {EN_FLAG}): a likely measurement or model error (a POI sign, a wrong fixture, a part missing in CAD){}",
                r.quantity,
                r.measured,
                r.measured_u,
                r.cad.unwrap_or(f64::NAN),
                r.cad_u.unwrap_or(f64::NAN),
                r.en.unwrap_or(f64::NAN),
                if r.used { " — and it was fused: remove it from prior.use until resolved" } else { "" }
            )
        })
        .collect()
}

/// Physical consistency with uncertainty: the binding triangle inequality of the
/// measured tensor and of the fused one (`fused`: its elements and covariance),
/// against K_PHYSICAL times its u. Violated beyond that is an error; within it, a
/// warning.
fn physical_margins(
    e_meas: &[f64; 6],
    cov_meas: &DMatrix<f64>,
    fused: Option<(&[f64; 6], &DMatrix<f64>)>,
    path: &str,
    warnings: &mut Vec<String>,
) -> Result<Vec<(String, TriangleMargin)>, MeasureError> {
    let mut physical = Vec::new();
    let margin_m = triangle_margin(e_meas, cov_meas);
    let margin_f = fused.and_then(|(e, c)| triangle_margin(e, c));
    let unphysical = |which: &str, t: &TriangleMargin| MeasureError::Unphysical {
        path: path.to_string(),
        which: which.to_string(),
        inequality: t.inequality.clone(),
        shortfall: -t.margin_kg_m2,
        u: t.u_kg_m2,
        z: -t.z(),
        k: K_PHYSICAL,
    };
    if let Some(t) = &margin_m {
        match t.verdict() {
            Verdict::Violated => return Err(unphysical("measured", t)),
            Verdict::WithinUncertainty => {
                let rescued = margin_f.as_ref().is_some_and(|f| f.verdict() == Verdict::Physical);
                warnings.push(format!(
                    "{path}: the measured tensor violates the triangle inequality {} by {:.2e} kg·m², within {K_PHYSICAL} standard uncertainties ({:.1} u, u = {:.2e} kg·m²){}",
                    t.inequality,
                    -t.margin_kg_m2,
                    -t.z(),
                    t.u_kg_m2,
                    if rescued {
                        ": the fused tensor is physical only thanks to the CAD prior"
                    } else {
                        ": accepted as measurement scatter"
                    }
                ));
            }
            Verdict::Physical => {}
        }
        physical.push(("measured".to_string(), t.clone()));
    }
    if let Some(t) = &margin_f {
        match t.verdict() {
            Verdict::Violated => return Err(unphysical("fused (measurement + CAD prior)", t)),
            Verdict::WithinUncertainty => warnings.push(format!(
                "{path}: the fused tensor violates the triangle inequality {} by {:.2e} kg·m², within {K_PHYSICAL} standard uncertainties ({:.1} u)",
                t.inequality,
                -t.margin_kg_m2,
                -t.z()
            )),
            Verdict::Physical => {}
        }
        physical.push(("fused".to_string(), t.clone()));
    }
    Ok(physical)
}

/// Each orientation's MOIs: about the shaft, the parallel-axis term, about the CoM with
/// its u, and the least-squares residual.
fn orientation_results(
    session: &Session,
    model: &Model,
    om: &[(f64, f64)],
    i_cm: &DVector<f64>,
    lin_o: &Linear,
    resid: &DVector<f64>,
) -> Vec<OrientationResult> {
    let u = lin_o.u();
    (0..model.axes.len())
        .map(|o| OrientationResult {
            name: session.orientations[o].name.clone(),
            axis_g: model.axes[o].into(),
            about_shaft_kg_m2: om[o].0,
            parallel_axis_kg_m2: om[o].1,
            about_com_kg_m2: i_cm[o],
            u_kg_m2: u[o],
            residual_kg_m2: -resid[o],
        })
        .collect()
}

/// The table stiffness and each fixture's tare MOI, with their uncertainties.
fn stiffness_and_tares(
    session: &Session,
    model: &Model,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
) -> (Uncertain, Vec<(String, Uncertain)>) {
    let k_lin = propagate_linear(&|x| DVector::from_vec(vec![model.stiffness(x)]), x, cov);
    let setups = session
        .fixtures
        .iter()
        .enumerate()
        .map(|(fi, f)| {
            let l = propagate_linear(
                &|x| {
                    let t = x[model.fixture_tare[fi]];
                    DVector::from_vec(vec![model.stiffness(x) * t * t / FOUR_PI2])
                },
                x,
                cov,
            );
            (
                f.name.clone(),
                Uncertain {
                    value: l.value[0],
                    u: l.u()[0],
                },
            )
        })
        .collect();
    let k = Uncertain {
        value: k_lin.value[0],
        u: k_lin.u()[0],
    };
    (k, setups)
}

/// The empty table's MOI with its uncertainty: only a session that calibrates has an
/// empty-table period set.
fn empty_table(model: &Model, x: &DVector<f64>, cov: &DMatrix<f64>) -> Option<Uncertain> {
    let (e, _) = model.cal_sets.filter(|_| model.calibrated)?;
    let l = propagate_linear(
        &|x| DVector::from_vec(vec![model.stiffness(x) * x[e] * x[e] / FOUR_PI2]),
        x,
        cov,
    );
    Some(Uncertain {
        value: l.value[0],
        u: l.u()[0],
    })
}

/// Monte Carlo propagation of the ten-entry state (none below two draws).
///
/// With a prior each draw is fused with a draw of the prior,
/// x_f = G x + K (p + Σ_p^½ z), whose mean and covariance are those of the linear
/// fusion (src/measure/prior.rs).
fn monte_carlo(
    model: &Model,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
    fusion: Option<&Fusion>,
    opts: &MeasureOptions,
) -> Option<MonteCarlo> {
    if opts.mc_draws <= 1 {
        return None;
    }
    let state = |x: &DVector<f64>| {
        let t = model.tensor(x);
        let (im, ic) = (model.idx_mass(), model.idx_com());
        DVector::from_iterator(10, t.iter().copied().chain([x[im], x[ic], x[ic + 1], x[ic + 2]]))
    };
    let mut rng = crate::random::run_rng(opts.seed, 0x6d65_6173);
    let raw = propagate_mc(&state, x, cov, opts.mc_draws, &mut rng);
    let Some(f) = fusion else {
        return Some(raw);
    };
    use rand::RngExt;
    let up: Vec<f64> = (0..f.p.len()).map(|i| f.prior_covariance[(i, i)].sqrt()).collect();
    let fused: Vec<DVector<f64>> = raw
        .samples
        .iter()
        .map(|s| {
            let pd = DVector::from_iterator(
                f.p.len(),
                (0..f.p.len()).map(|i| f.p[i] + up[i] * rng.sample::<f64, _>(rand_distr::StandardNormal)),
            );
            &f.g * s + &f.k * pd
        })
        .collect();
    Some(summarize(fused))
}

/// A warning for every element whose Monte Carlo and linear u differ by more than 10 %.
fn mc_linear_warnings(m: &MonteCarlo, tensor_u: &[f64; 6], determined: &[bool; 6]) -> Vec<String> {
    (0..6)
        .filter(|&i| determined[i])
        .filter_map(|i| {
            let r = m.std[i] / tensor_u[i];
            ((r - 1.0).abs() > 0.10).then(|| {
                format!(
                    "{}: Monte Carlo and linear uncertainty disagree by {:+.0} % (u = {:.3e} vs {:.3e} kg·m²): the model is nonlinear at this uncertainty",
                    ELEMENT_NAMES[i],
                    (r - 1.0) * 100.0,
                    m.std[i],
                    tensor_u[i]
                )
            })
        })
        .collect()
}

/// Principal moments and axes, tilt, inertia ratios and Ixx − Iyy, each with its u
/// propagated from the tensor covariance (the tilt's by Monte Carlo when there is one);
/// warns when z is not the major axis.
fn principal_properties(
    e: &[f64; 6],
    cov6: &DMatrix<f64>,
    mc: Option<&MonteCarlo>,
    path: &str,
    warnings: &mut Vec<String>,
) -> Result<Principal, MeasureError> {
    let ev = DVector::from_row_slice(e);
    let d_lin = propagate_linear(&derived, &ev, cov6);
    let d_mc: Option<MonteCarlo> = mc.map(|m| summarize(m.samples.iter().map(derived).collect()));
    let du = d_lin.u();
    let pf = principal_frame(&tensor_from_elements(e)).map_err(|err| not_physical(path, e, err))?;
    let tilt_u = d_mc.as_ref().map_or(du[3], |m| m.std[3]);
    let principal = Principal {
        moments: [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z],
        moments_u: [du[0], du[1], du[2]],
        tilt_deg: Uncertain {
            value: pf.tilt_deg(),
            u: tilt_u,
        },
        ratio_zz_xx: Uncertain {
            value: e[2] / e[0],
            u: du[4],
        },
        ratio_zz_yy: Uncertain {
            value: e[2] / e[1],
            u: du[5],
        },
        ixx_minus_iyy_kg_m2: Uncertain {
            value: e[0] - e[1],
            u: du[6],
        },
        axes_g: std::array::from_fn(|c| std::array::from_fn(|r| pf.c[(r, c)])),
    };
    if crate::inertia::spin_axis_kind(&pf) != crate::inertia::SpinAxisKind::Major {
        warnings.push(format!(
            "{path}: Izz is not the largest principal moment ({:?}): spin about z is unstable (minor or intermediate axis)",
            principal.moments
        ));
    }
    Ok(principal)
}

/// Radii of gyration √(I/M) outside which a measured body is not plausible for a torsion
/// pendulum: 2 mm and 3 m.
///
/// NOTE: the example payload (3.4 kg) has 0.0625 m from its largest moment, a 1000 kg
/// satellite (the largest mass a session accepts) ≈ 0.7 m. Its calibration inertia
/// entered in kg·cm² (×10⁴) gives 6.25 m, in g·cm² (×10⁷) 198 m. A check this coarse
/// misses factors of 10–1000 (a stiffness in N·cm/rad gives 0.63 m, in N·mm/rad 1.98 m),
/// and one entered ×10⁻⁴ too small leaves a tensor that is refused as not physical.
pub const GYRATION_RADIUS_M: std::ops::RangeInclusive<f64> = 2e-3..=3.0;

/// A warning when the principal moments and the mass give a radius of gyration outside
/// [`GYRATION_RADIUS_M`]: the scale of every moment comes from the stiffness, so it names
/// where the scale is set (the calibration body's inertia or the given stiffness).
fn gyration_warning(moments_kg_m2: &[f64; 3], mass_kg: f64, session: &Session, path: &str) -> Option<String> {
    let largest = moments_kg_m2.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let radius_m = (largest / mass_kg).sqrt();
    if !radius_m.is_finite() || GYRATION_RADIUS_M.contains(&radius_m) {
        return None;
    }
    let (scale, units) = match &session.stiffness {
        Stiffness::Calibrated { inertia_kg_m2, .. } => (
            format!(
                "table.calibration.inertia_kg_m2 = {}",
                crate::format::value_text(*inertia_kg_m2)
            ),
            "kg·m², not kg·cm² or g·cm²",
        ),
        Stiffness::Given { k_nm_per_rad, .. } => (
            format!(
                "table.stiffness_nm_per_rad = {}",
                crate::format::value_text(*k_nm_per_rad)
            ),
            "N·m/rad, not N·cm/rad or N·mm/rad",
        ),
    };
    Some(format!(
        "{path}: the largest principal moment {largest:.4e} kg·m² and the mass {mass_kg:.4} kg give a radius of \
         gyration of {radius_m:.3e} m, outside {} to {} m for a body on a torsion pendulum: every moment takes its \
         scale from {scale}; check its units ({units})",
        GYRATION_RADIUS_M.start(),
        GYRATION_RADIUS_M.end(),
    ))
}

/// Which POIs the measurement resolves (|P| ≥ 2u), with a warning for each it does not.
// NOTE: 2u is the ~95 % coverage of a Gaussian: below it the sign is not known.
fn resolved_pois(e: &[f64; 6], tensor_u: &[f64; 6], determined: &[bool; 6], warnings: &mut Vec<String>) -> [bool; 3] {
    let poi_resolved: [bool; 3] = std::array::from_fn(|i| determined[3 + i] && e[3 + i].abs() >= 2.0 * tensor_u[3 + i]);
    for i in 0..3 {
        if determined[3 + i] && !poi_resolved[i] {
            warnings.push(format!(
                "{} = {:.2e} ± {:.2e} kg·m² is not resolved (|P| < 2u): the measurement cannot tell its sign",
                ELEMENT_NAMES[3 + i],
                e[3 + i],
                tensor_u[3 + i]
            ));
        }
    }
    poi_resolved
}

/// Budget: share of each element's variance from each input (of the fused elements
/// with a prior: Jacobian G·S, plus the prior's K Σ_p Kᵀ as one row).
fn budget(
    inputs: &[Input],
    lin: &Linear,
    fusion: Option<&Fusion>,
    s_meas: &DMatrix<f64>,
    cov6: &DMatrix<f64>,
) -> Vec<BudgetRow> {
    let jf = match fusion {
        Some(f) => (&f.g * s_meas).rows(0, 6).into_owned(),
        None => lin.jacobian.clone(),
    };
    let share_of = |i: usize, var: f64| {
        let v = cov6[(i, i)];
        if v > 0.0 { var / v } else { 0.0 }
    };
    let rows: Vec<BudgetRow> = inputs
        .iter()
        .enumerate()
        .map(|(k, inp)| BudgetRow {
            input: inp.name.clone(),
            share: std::array::from_fn(|i| share_of(i, (jf[(i, k)] * inp.u).powi(2))),
        })
        .collect();
    let mut budget = merge_tilt_rows(rows);
    if let Some(f) = fusion {
        let kp = &f.k * &f.prior_covariance * f.k.transpose();
        budget.push(BudgetRow {
            input: "CAD prior".into(),
            share: std::array::from_fn(|i| share_of(i, kp[(i, i)])),
        });
    }
    budget
}

/// The budget with both tilt angles of an orientation in one row, "axis alignment [O]".
fn merge_tilt_rows(rows: Vec<BudgetRow>) -> Vec<BudgetRow> {
    let mut out: Vec<BudgetRow> = Vec::with_capacity(rows.len());
    for r in rows {
        match tilt::budget_name(&r.input) {
            Some(name) => match out.iter_mut().find(|o| o.input == name) {
                Some(o) => (0..6).for_each(|i| o.share[i] += r.share[i]),
                None => out.push(BudgetRow { input: name, ..r }),
            },
            None => out.push(r),
        }
    }
    out
}

/// The Monte Carlo summary of the six tensor elements.
fn mc_summary(m: &MonteCarlo, determined: &[bool; 6]) -> McSummary {
    let mask = |i: usize, v: f64| if determined[i] { v } else { f64::NAN };
    McSummary {
        draws: m.draws,
        value: std::array::from_fn(|i| mask(i, m.mean[i])),
        u: std::array::from_fn(|i| mask(i, m.std[i])),
        interval95: std::array::from_fn(|i| [mask(i, m.interval95[i].0), mask(i, m.interval95[i].1)]),
    }
}

/// One row of a measurement plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanRow {
    /// Tensor element.
    pub element: String,
    /// Current standard uncertainty, kg·m².
    pub u_now: f64,
    /// Target standard uncertainty, kg·m².
    pub u_target: f64,
    /// Part of u² that more period readings cannot reduce (calibration body, CoM,
    /// mass), as a standard uncertainty.
    pub u_floor: f64,
    /// Repeats per set needed (same for every set), `None` if the floor exceeds the target.
    pub repeats_per_set: Option<u64>,
    /// Equivalent cycles per set in a timestamp run, `None` if unreachable.
    pub cycles_per_set: Option<u64>,
}

/// How many repeats (or timestamp cycles) per set reach the target uncertainties
/// at the session's observed scatter.
///
/// Every period set's contribution to u² scales as 1/n with that set's own reading
/// count n_s, the others (calibration body, CoM, mass) do not. With n repeats in every
/// set, u²(n) = Σ_s u²_s·n_s/n + u²_floor, so n = Σ_s u²_s·n_s / (target² − u²_floor).
/// (Scaling by one common n₀ would misjudge every set whose count differs, e.g. after
/// readings were excluded.)
pub fn plan(session: &Session, m: &Measurement, moi_rel: Option<f64>, poi_abs: Option<f64>) -> Vec<PlanRow> {
    let n_sets = session.sets.len();
    // The input order of `measure`: the sets by name, then the other inputs.
    let n_of: Vec<f64> = session.sets.values().map(|s| s.n.max(1) as f64).collect();
    let sigma = session
        .sets
        .values()
        .map(|s| s.std_s.max(session.timer_u_s))
        .fold(0.0f64, f64::max);
    (0..6)
        .filter(|&i| m.determination.determined[i])
        .filter_map(|i| {
            let target = if i < 3 {
                moi_rel.map(|r| r * m.tensor[i].abs())
            } else {
                poi_abs
            }?;
            // vp1: the period variance with one reading per set; vf: the floor.
            let mut vp1 = 0.0;
            let mut vf = 0.0;
            for k in 0..m.jacobian.ncols() {
                for l in 0..m.jacobian.ncols() {
                    let c = m.jacobian[(i, k)] * m.input_covariance[(k, l)] * m.jacobian[(i, l)];
                    if k < n_sets && l < n_sets {
                        // Periods of different sets are independent: only k == l is non-zero.
                        vp1 += c * n_of[k].sqrt() * n_of[l].sqrt();
                    } else {
                        vf += c
                    }
                }
            }
            let (repeats, cycles) = if target * target > vf {
                let n = (vp1 / (target * target - vf)).ceil().max(3.0) as u64;
                let u_t_needed = sigma / (n as f64).sqrt();
                (
                    Some(repeats_needed(sigma, u_t_needed).max(n)),
                    Some(cycles_needed(sigma, u_t_needed)),
                )
            } else {
                (None, None)
            };
            Some(PlanRow {
                element: ELEMENT_NAMES[i].to_string(),
                u_now: m.tensor_u[i],
                u_target: target,
                u_floor: vf.max(0.0).sqrt(),
                repeats_per_set: repeats,
                cycles_per_set: cycles,
            })
        })
        .collect()
}

/// The cycles per set of one timestamp run that reach every target of a plan: the
/// largest of the rows' counts. Refused when the plan has no row (no target given) or
/// a row's floor exceeds its target (no count reaches it).
pub fn planned_cycles(rows: &[PlanRow]) -> Result<u64, PlanError> {
    if rows.is_empty() {
        return Err(PlanError::NoTarget);
    }
    rows.iter().try_fold(0, |n, r| match r.cycles_per_set {
        Some(c) => Ok(n.max(c)),
        None => Err(PlanError::Unreachable {
            element: r.element.clone(),
            target: r.u_target,
            floor: r.u_floor,
        }),
    })
}

/// Why a plan gives no count.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("no target: give --moi-rel and/or --poi")]
    NoTarget,
    #[error(
        "{element}: the target u {target:.2e} kg·m² is below the floor {floor:.2e} kg·m² that no \
         number of cycles reduces"
    )]
    Unreachable { element: String, target: f64, floor: f64 },
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::session::LoadOptions;
    use std::path::Path;

    fn example() -> (Session, Measurement) {
        let s = Session::load(Path::new("data/example/session.toml"), &LoadOptions::default()).unwrap();
        let m = measure(
            &s,
            &MeasureOptions {
                mc_draws: 20_000,
                seed: 1,
            },
        )
        .unwrap();
        (s, m)
    }

    #[test]
    fn example_tensor_is_plausible_and_uncertain() {
        let (_, m) = example();
        for i in 0..3 {
            assert!(m.tensor[i] > 0.009 && m.tensor[i] < 0.016, "{:?}", m.tensor);
        }
        // MOIs known to a fraction of a percent; POIs far less well.
        assert!(m.tensor_u[0] / m.tensor[0] < 0.01);
        let mc = m.mc.as_ref().unwrap();
        for i in 0..6 {
            assert!((mc.u[i] / m.tensor_u[i] - 1.0).abs() < 0.1, "element {i}");
        }
        // Budget shares add to 1 for every element.
        for i in 0..6 {
            let s: f64 = m.budget.iter().map(|b| b.share[i]).sum();
            assert!((s - 1.0).abs() < 1e-6, "{i}: {s}");
        }
    }

    /// The axis-alignment share of u against an independent propagation: each
    /// orientation's axis in the session text turned by ±h about two perpendicular
    /// directions, the whole session re-measured, the tensor differenced; the
    /// variance added by `axis_u_deg` is Σ (∂e/∂a)² σ² over the 2 × 6 tilts.
    #[test]
    fn axis_alignment_u_matches_finite_differences_of_the_whole_measurement() {
        let path = Path::new("data/example/session.toml");
        let base = std::fs::read_to_string(path).unwrap().replace("axis_u_deg = 0.1\n", "");
        let run = |text: &str| {
            let s = Session::from_toml(text, path, &LoadOptions::default()).unwrap();
            measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap()
        };
        let sigma = 0.3f64.to_radians();
        let with_u = base
            .replace(
                "tare_set = \"tare-vertical\"",
                "tare_set = \"tare-vertical\"\naxis_u_deg = 0.3",
            )
            .replace(
                "tare_set = \"tare-horizontal\"",
                "tare_set = \"tare-horizontal\"\naxis_u_deg = 0.3",
            )
            .replace(
                "tare_set = \"tare-45deg\"",
                "tare_set = \"tare-45deg\"\naxis_u_deg = 0.3",
            );
        let (m0, m1) = (run(&base), run(&with_u));
        let s0 = Session::from_toml(&base, path, &LoadOptions::default()).unwrap();
        let mut var = [0.0f64; 6];
        let h = 1e-4;
        for o in &s0.orientations {
            let u = o.axis_g;
            let helper = Vector3::new(0.23, -0.61, 0.76);
            let e1 = u.cross(&helper).normalize();
            let e2 = u.cross(&e1);
            let line = base
                .lines()
                .skip_while(|l| *l != format!("name = \"{}\"", o.name))
                .find(|l| l.starts_with("axis = "))
                .unwrap()
                .to_string();
            for e in [e1, e2] {
                let at = |sign: f64| {
                    let v = (u + sign * h * e).normalize();
                    let text = base.replacen(&line, &format!("axis = [{:e}, {:e}, {:e}]", v.x, v.y, v.z), 1);
                    run(&text).tensor
                };
                let (p, m) = (at(1.0), at(-1.0));
                for i in 0..6 {
                    var[i] += ((p[i] - m[i]) / (2.0 * h) * sigma).powi(2);
                }
            }
        }
        for i in 0..6 {
            let expected = (m0.tensor_u[i].powi(2) + var[i]).sqrt();
            assert!(
                (m1.tensor_u[i] / expected - 1.0).abs() < 1e-3,
                "{}: {} vs independent {}",
                ELEMENT_NAMES[i],
                m1.tensor_u[i],
                expected
            );
        }
        // The POIs of 45° axes are the ones it moves (×1.4–1.5 at 0.1°, docs/measurement.md).
        assert!(m1.tensor_u[4] > 1.5 * m0.tensor_u[4]);
        assert!(
            m1.budget
                .iter()
                .any(|b| b.input == "axis alignment [Axz]" && b.share[4] > 0.3)
        );
        let shares: f64 = m1.budget.iter().map(|b| b.share[4]).sum();
        assert!((shares - 1.0).abs() < 1e-6, "{shares}");
    }

    /// A redundant partial session (four axes in the x–z plane) with 0.1° alignment:
    /// the tilts leave the plane, yet the Monte Carlo u and mean of the determined
    /// elements agree with the linear ones (the operator keeps the nominal rank).
    #[test]
    fn a_redundant_partial_session_with_alignment_agrees_with_its_monte_carlo() {
        use crate::measure::synth::Truth;
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let mut t = Truth::example_like();
        t.axes = vec![
            ([1.0, 0.0, 0.0], 1),
            ([0.0, 0.0, 1.0], 0),
            ([r, 0.0, r], 2),
            ([r, 0.0, -r], 2),
        ];
        t.through_g_m = vec![[0.0; 3]; 4];
        t.axis_u_deg = Some(0.1);
        let dir = tempfile::tempdir().unwrap();
        let p = t.write(dir.path(), &mut crate::random::run_rng(5, 5)).unwrap();
        let s = Session::load(&p, &LoadOptions::default()).unwrap();
        let m = measure(
            &s,
            &MeasureOptions {
                mc_draws: 20_000,
                seed: 3,
            },
        )
        .unwrap();
        assert_eq!(m.determination.determined, [true, false, true, false, true, false]);
        assert_eq!(m.chi2.as_ref().unwrap().dof, 1);
        let mc = m.mc.as_ref().unwrap();
        for i in [0, 2, 4] {
            assert!(
                (mc.u[i] / m.tensor_u[i] - 1.0).abs() < 0.05,
                "{i}: MC u {} vs {}",
                mc.u[i],
                m.tensor_u[i]
            );
            assert!((mc.value[i] - m.tensor[i]).abs() < 0.1 * m.tensor_u[i], "{i}: MC mean");
            assert!((m.tensor[i] - t.tensor[i]).abs() < 4.0 * m.tensor_u[i], "{i}: truth");
        }
    }

    #[test]
    fn six_axis_solution_is_eqs_4_25_to_4_27() {
        let (_, m) = example();
        let moi = |name: &str| m.orientations.iter().find(|o| o.name == name).unwrap().about_com_kg_m2;
        let (ixx, iyy, izz) = (moi("Ixx"), moi("Iyy"), moi("Izz"));
        assert!((m.tensor[3] - ((ixx + iyy) / 2.0 - moi("Axy"))).abs() < 1e-12);
        assert!((m.tensor[4] - ((ixx + izz) / 2.0 - moi("Axz"))).abs() < 1e-12);
        assert!((m.tensor[5] - ((iyy + izz) / 2.0 - moi("Ayz"))).abs() < 1e-12);
        assert!(m.chi2.is_none());
    }

    fn cad(use_: &str, edit: &dyn Fn(String) -> String) -> Measurement {
        let path = Path::new("data/example/session-cad.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let text = text.replace("use = [\"moments\", \"com_z\"]", use_);
        let s = Session::from_toml(&edit(text), path, &LoadOptions::default()).unwrap();
        measure(
            &s,
            &MeasureOptions {
                mc_draws: 20_000,
                seed: 1,
            },
        )
        .unwrap()
    }

    /// The fused value and covariance are what `estimate()` hands to the balance, and
    /// the Monte Carlo draws are fused too.
    #[test]
    fn cad_prior_flows_into_the_estimate_and_the_monte_carlo() {
        let m = cad("use = [\"pois\", \"com_z\"]", &|t| t);
        let p = m.prior.as_ref().unwrap();
        assert_eq!(p.used, ["Pxy", "Pxz", "Pyz", "com_z"]);
        let est = m.estimate();
        for i in 0..6 {
            assert!((est.value.elements()[i] - m.tensor[i]).abs() < 1e-15);
            assert!((est.tensor_u()[i] / m.tensor_u[i] - 1.0).abs() < 1e-9);
            assert!((m.mc.as_ref().unwrap().u[i] / m.tensor_u[i] - 1.0).abs() < 0.03, "{i}");
            assert!((m.tensor[i] - p.rows[i].fused).abs() < 1e-15);
        }
        // Pxy: measured 3.57e-6 and CAD 3e-6 give ≈ (1/3.57² + 1/3²)^-½ = 2.30e-6.
        let r = &p.rows[3];
        let expect = (1.0 / r.measured_u.powi(2) + 1.0 / 3e-6f64.powi(2)).powf(-0.5);
        assert!((r.fused_u / expect - 1.0).abs() < 0.02, "{} vs {expect}", r.fused_u);
        assert!((est.covariance.0[(9, 9)].sqrt() - p.rows[9].fused_u).abs() < 1e-15);
        // The budget still adds to 1 with the prior's row.
        for i in 0..6 {
            let s: f64 = m.budget.iter().map(|b| b.share[i]).sum();
            assert!((s - 1.0).abs() < 1e-3, "{i}: {s}");
        }
        // The default file fuses the moments and CoM z only: POIs move by < 0.1 u.
        let d = cad("use = [\"moments\", \"com_z\"]", &|t| t);
        let (_, plain) = example();
        assert!(plain.prior.is_none());
        for i in 3..6 {
            assert!((d.tensor[i] - plain.tensor[i]).abs() < 0.1 * plain.tensor_u[i]);
        }
    }

    /// A sign error in a CAD POI is flagged by |E_n| > 3 (the Pyz of Eq 4.20 written
    /// with the thesis' tensor-element sign).
    #[test]
    fn a_poi_sign_error_is_flagged() {
        let m = cad("use = []", &|t| t.replace("0.000055]", "-0.000055]"));
        let p = m.prior.as_ref().unwrap();
        assert!(p.used.is_empty());
        assert_eq!(p.flagged, ["Pyz"]);
        assert!(p.en[5] > 3.0, "{:?}", p.en);
        assert!(m.warnings.iter().any(|w| w.contains("Pyz") && w.contains("E_n")));
        // Compare-only: nothing fused, the tensor is the measurement.
        let (_, plain) = example();
        assert_eq!(m.tensor, plain.tensor);
        assert!(m.fusion.is_none());
    }

    /// Physical consistency against synthetic truth: a tensor violating I1 + I2 ≥ I3
    /// by ≫ 3u is refused naming the inequality; a violation within the scatter is a
    /// warning, and one a prior repairs is said to be physical only thanks to it.
    #[test]
    fn triangle_inequality_is_tested_against_its_uncertainty() {
        use crate::measure::synth::Truth;
        use crate::random::run_rng;
        let dir = tempfile::tempdir().unwrap();
        let mut t = Truth::example_like();
        t.tensor = [0.0066, 0.0066, 0.0134, 0.0, 0.0, 0.0];
        let p = t.write(dir.path(), &mut run_rng(5, 5)).unwrap();
        let s = Session::load(&p, &LoadOptions::default()).unwrap();
        let e = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 })
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("I1 + I2 ≥ I3") && e.contains("measured") && e.contains("k = 3"),
            "{e}"
        );
        // Violated by ~1 u: accepted with a warning (seeded so the draw is violated).
        t.tensor = [0.0066, 0.0066, 0.01321, 0.0, 0.0, 0.0];
        let mut found = false;
        for seed in 0..20 {
            let p = t.write(dir.path(), &mut run_rng(7, seed)).unwrap();
            let s = Session::load(&p, &LoadOptions::default()).unwrap();
            let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
            let mm = &m.physical[0].1;
            assert!(mm.verdict() != Verdict::Violated);
            if mm.verdict() == Verdict::WithinUncertainty {
                assert!(m.warnings.iter().any(|w| w.contains("accepted as measurement scatter")));
                // A tight CAD Izz makes the fused tensor physical.
                let text = std::fs::read_to_string(&p).unwrap()
                    + "[prior]\npoi_convention = \"integral\"\ninertia_kg_m2 = [0.0066, 0.0066, 0.0131, 0, 0, 0]\nmoi_u_rel = 1e-5\npoi_u_kg_m2 = 1e-6\nuse = [\"Izz\"]\n";
                let s = Session::from_toml(&text, &p, &LoadOptions::default()).unwrap();
                let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
                assert_eq!(m.physical[1].1.verdict(), Verdict::Physical);
                assert!(
                    m.warnings
                        .iter()
                        .any(|w| w.contains("physical only thanks to the CAD prior")),
                    "{:?}",
                    m.warnings
                );
                found = true;
                break;
            }
        }
        assert!(found, "no seed gave a violation within the uncertainty");
    }

    #[test]
    fn plan_scales_each_set_by_its_own_count() {
        // Excluding five `empty` readings must not change the advice much: the other
        // sets still have 10 readings each (it used to halve the POI repeats).
        let (s, m) = example();
        let lines: Vec<(String, u64)> = s.readings["empty"][..5]
            .iter()
            .map(|r| ("empty".to_string(), r.line))
            .collect();
        let s5 = Session::load(Path::new("data/example/session.toml"), &LoadOptions { exclude: lines }).unwrap();
        let m5 = measure(&s5, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
        let p = plan(&s, &m, Some(0.001), Some(1e-6));
        let p5 = plan(&s5, &m5, Some(0.001), Some(1e-6));
        for (a, b) in p.iter().zip(&p5) {
            if let (Some(x), Some(y)) = (a.repeats_per_set, b.repeats_per_set) {
                let r = y as f64 / x as f64;
                assert!((0.8..1.5).contains(&r), "{}: {x} → {y}", a.element);
            }
        }
        // With every set at n readings, the plan for the current u asks for about n.
        let now = plan(&s, &m, None, Some(m.tensor_u[3]));
        let n = now[0].repeats_per_set.unwrap();
        assert!((9..=11).contains(&n), "{n}");
    }

    #[test]
    fn planned_cycles_is_the_largest_row_or_refused() {
        let (s, m) = example();
        let rows = plan(&s, &m, Some(0.01), Some(1e-5));
        let n = planned_cycles(&rows).unwrap();
        assert_eq!(Some(n), rows.iter().filter_map(|r| r.cycles_per_set).max());
        assert!(rows.iter().all(|r| r.cycles_per_set.is_some()));
        assert_eq!(planned_cycles(&[]), Err(PlanError::NoTarget));
        // A POI target far below the floor: no count reaches it.
        let rows = plan(&s, &m, None, Some(1e-12));
        assert!(matches!(planned_cycles(&rows), Err(PlanError::Unreachable { .. })));
    }

    #[test]
    fn plan_reports_floor_and_repeats() {
        let (s, m) = example();
        let p = plan(&s, &m, Some(0.001), Some(1e-6));
        assert_eq!(p.len(), 6);
        for r in &p {
            if let Some(n) = r.repeats_per_set {
                assert!(n >= 3);
            } else {
                assert!(r.u_floor >= r.u_target);
            }
        }
    }
}
