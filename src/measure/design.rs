//! Choosing orientations: an A-optimal design of which axes to measure and how
//! often (`spinbal plan --design`; docs/measurement.md, "Choosing orientations").
//!
//! # Model
//!
//! For an orientation o with unit shaft axis u_o on fixture f (thesis Eq 4.24 and
//! the parallel-axis correction of `tensor.rs`):
//!
//! ```text
//! I_cm,o = k (T_o² − T_f²)/4π² − m d_o²  = a_oᵀ e,   a_o = design_row(u_o)
//! T_o    = 2π √((I_setup,f + a_oᵀ ê + m d_o²)/k)        (predicted from the measured ê)
//! Σ_I    = diag((2kT_o/4π²)² σ²/n_o) + G Σ_s Gᵀ           (kg·m⁴)
//! ```
//!
//! with n_o the readings of o, σ the standard deviation of one reading, and G the
//! sensitivities of I_cm,o to the inputs every orientation shares, s = (k, T̄_f per
//! fixture, m, c): ∂/∂k = (T_o² − T_f²)/4π², ∂/∂T_f = −2kT_f/4π², ∂/∂m = −d_o²,
//! ∂/∂c = −2m (r − (r·u)u), r = c − p_o. The estimate is the weighted least squares
//! of `tensor.rs` (W = diag(Σ_I)⁻¹), so its covariance is
//!
//! ```text
//! V = L Σ_I Lᵀ,   L = (AᵀWA)⁻¹AᵀW                                            (GUM Eq 13)
//! ```
//!
//! and, since the mass and CoM are among the shared inputs, the covariance of the
//! ten-entry state of src/measure/prior.rs (six elements, m, c) has the blocks V,
//! Cov(e, (m, c)) = L G Σ_s (the m, c columns) and the m, c block of Σ_s.
//!
//! # CAD prior
//!
//! When the session's `[prior]` fuses anything, the predicted covariance is the
//! posterior of the generalised least squares of src/measure/prior.rs,
//! Σ_f = (Σ_m⁻¹ + HᵀΣ_p⁻¹H)⁻¹ with Σ_m the ten-entry covariance above —
//! [`crate::measure::prior::fuse`] itself computes it, so the planner's posterior is
//! `measure`'s for the same readings. The criterion below is of the posterior, and
//! `current_u` is the posterior of the session's own design; the readings-alone u of
//! both are reported beside them (`prior.predicted_u_without`, `prior.current_u_without`).
//!
//! # Noise
//!
//! σ is the pooled standard deviation of the body sets' single-period repeats,
//! s_p² = Σ_o (n_o − 1) s_o² / ν with ν = Σ_o (n_o − 1) degrees of freedom (its relative
//! standard uncertainty is 1/√(2ν), ±9.6 % at ν = 54), floored at the timer's u as
//! `measure` floors every set (pendulum.rs); without repeats to pool (timestamp fits
//! only), the timer's u. [`ReadingNoise`] says which was used.
//!
//! # Criterion
//!
//! What the balance needs is the three POIs and Ixx − Iyy (docs/balancing.md);
//! φ = Σ_q c_qᵀ V c_q / t_q² over c_q = the rows picking Pxy, Pxz, Pyz and Ixx − Iyy,
//! t_q their tolerances (A-optimality of the tolerance-weighted linear functions).
//! NOTE: the tolerances default to equal (t = 1 kg·m² for all four): the balance drives
//! the four to zero with the same trim masses, so none is privileged unless the
//! payload's targets are given (`--poi`, `--ixx-iyy`, e.g. 2e-6 and 1e-5 kg·m² from
//! `data/example/payload.toml` `[targets]`).
//!
//! # Candidates (which fixture allows which axes)
//!
//! The family of a fixture is inferred from the session's orientations on it: all
//! axes with |u_z| < 1e-3 → horizontal (any axis in the G xy plane, azimuths
//! 0°, 15°, …, 165°); all with |u_z − 1/√2| < 1e-3 → 45° (axes at 45° to z, azimuths
//! 0°, 15°, …, 345°); all with |u_z| > 1 − 1e-6 → vertical (z); otherwise only the
//! session's own axes of that fixture. Each candidate passes through the point of the
//! fixture's first orientation.
//!
//! # Search
//!
//! Greedy then exchange, on integer readings: start from the session's orientations
//! at the minimum of 3 readings each, add readings one at a time (3 to open a new
//! orientation) where φ falls most per reading (while the design does not yet
//! determine the tensor, where the rank of its design matrix rises), then move
//! readings between orientations (closing one frees its readings) while φ falls.
//!
//! # Fixture changes
//!
//! A technician measures fixture by fixture (tares and calibration on the empty
//! table first), so a design on f fixtures costs f − 1 fixture changes. The search
//! runs once on every group of at most N + 1 fixtures (N the budget of changes, or
//! all fixtures without one; a group's candidates only, groups whose axes cannot
//! determine the tensor skipped) and keeps the lowest φ — so a tighter budget can
//! never give a lower φ than a looser one. Every group, not only the largest: the
//! search is local, so a group can lead it to a design the others miss (on the
//! example, the group of all three fixtures finds a two-fixture design with a 2 %
//! lower φ than the search confined to those two fixtures).

use crate::inertia::{ELEMENT_NAMES, tensor_from_elements};
use crate::measure::pendulum::{FOUR_PI2, SetStats};
use crate::measure::prior::{Prior, STATE_NAMES, fuse};
use crate::measure::session::Session;
use crate::measure::tensor::{Measurement, design_rank, design_row};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::Serialize;
use thiserror::Error;

mod search;
mod summary;
pub use search::*;
pub use summary::*;

/// Azimuth step of the horizontal and 45° candidates, degrees.
// NOTE: 15° gives 12 horizontal and 24 diagonal candidates: the A-criterion is smooth
// in azimuth, and a finer step buys < 1 % in u on the example (a technician sets the
// 45° fixture by an index plate, not continuously).
pub const AZIMUTH_STEP_DEG: f64 = 15.0;

/// Fewest readings of one orientation (the session reader's minimum).
pub const MIN_REPEATS: usize = 3;

/// Most exchange moves.
// NOTE: each accepted move lowers φ, and on the example the exchange stops after
// fewer than 40; 500 only bounds the run time of a pathological session.
pub const MAX_EXCHANGES: usize = 500;

/// Most body readings a design may plan.
// NOTE: 10 000 readings is ~30 hours at the pendulum; the greedy search is quadratic in
// the readings, and a typo (1e9) must not run for hours.
pub const MAX_BUDGET_READINGS: usize = 10_000;

/// Errors of the design.
#[derive(Debug, Error)]
pub enum DesignError {
    /// The budget cannot hold six orientations at the minimum repeats.
    #[error(
        "{path}: --budget-readings {budget}: at least {need} readings are needed (six orientations × {MIN_REPEATS})"
    )]
    Budget { path: String, budget: usize, need: usize },
    /// The budget is beyond any session a pendulum can run.
    #[error("{path}: --budget-readings {budget}: at most {MAX_BUDGET_READINGS} readings can be planned")]
    TooLarge { path: String, budget: usize },
    /// A tolerance is not a positive number.
    #[error("{flag} {value}: a tolerance must be a positive number of kg·m²")]
    Tolerance { flag: &'static str, value: f64 },
    /// The session's own design does not determine the tensor.
    #[error("{path}: the candidate axes do not determine the six tensor elements")]
    Singular { path: String },
    /// No group of fixtures within the change budget determines the tensor.
    #[error(
        "{path}: --budget-changes {budget}: no group of at most {fixtures} fixture(s) has axes that determine the six tensor elements (a horizontal fixture alone gives no Izz, Pxz, Pyz; a 45° fixture alone not Ixx, Iyy and Izz apart)",
        fixtures = budget + 1
    )]
    Changes { path: String, budget: usize },
}

/// One orientation of a design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignOrientation {
    pub name: String,
    pub fixture: String,
    pub axis: [f64; 3],
    pub repeats: usize,
    /// Shaft-axis point (m, G), for the TOML block.
    #[serde(skip)]
    pub through_m: [f64; 3],
    /// Whether the session already has this axis.
    pub in_session: bool,
}

/// Standard uncertainties of the six elements (kg·m²), JSON keys Ixx … Pyz.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ElementU {
    #[serde(rename = "Ixx")]
    pub ixx: f64,
    #[serde(rename = "Iyy")]
    pub iyy: f64,
    #[serde(rename = "Izz")]
    pub izz: f64,
    #[serde(rename = "Pxy")]
    pub pxy: f64,
    #[serde(rename = "Pxz")]
    pub pxz: f64,
    #[serde(rename = "Pyz")]
    pub pyz: f64,
    /// u(Ixx − Iyy).
    pub ixx_minus_iyy: f64,
}

impl ElementU {
    fn from_cov(v: &DMatrix<f64>) -> Self {
        let u = |i: usize| v[(i, i)].max(0.0).sqrt();
        Self {
            ixx: u(0),
            iyy: u(1),
            izz: u(2),
            pxy: u(3),
            pxz: u(4),
            pyz: u(5),
            ixx_minus_iyy: (v[(0, 0)] + v[(1, 1)] - 2.0 * v[(0, 1)]).max(0.0).sqrt(),
        }
    }

    /// The six element u in [`ELEMENT_NAMES`] order.
    pub fn elements(&self) -> [f64; 6] {
        [self.ixx, self.iyy, self.izz, self.pxy, self.pxz, self.pyz]
    }
}

/// Where the planner's σ of one reading comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseSource {
    /// The pooled scatter of the body sets' repeats (at or above the timer's u).
    Pooled,
    /// The timer's u: the pooled scatter is below it, and `measure` floors every set's
    /// scatter at the timer's u.
    TimerFloor,
    /// The timer's u: no body set has repeats to pool.
    Timer,
}

/// The planner's noise model: σ of one period reading (module docs, "Noise").
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReadingNoise {
    /// σ used for every orientation (s).
    pub sigma_s: f64,
    pub source: NoiseSource,
    /// Pooled standard deviation of one reading over the body sets (s); `None`
    /// without repeats.
    pub pooled_s: Option<f64>,
    /// Its degrees of freedom, Σ (n_o − 1) over the body sets pooled.
    pub dof: usize,
    /// The session's `timer_u_s` (s).
    pub timer_u_s: f64,
}

impl ReadingNoise {
    /// Relative standard uncertainty of the pooled s, 1/√(2ν) (normal readings;
    /// JCGM 100 Table E.1 gives the same to within 3 % for ν ≥ 10).
    pub fn pooled_rel_u(&self) -> Option<f64> {
        (self.dof > 0).then(|| 1.0 / (2.0 * self.dof as f64).sqrt())
    }

    /// One sentence: which σ, and why.
    fn sentence(&self) -> String {
        let pooled = |s: f64| {
            format!(
                "pooled scatter {s:.2e} s (ν = {}, ±{:.0} %)",
                self.dof,
                100.0 * self.pooled_rel_u().unwrap_or(f64::NAN)
            )
        };
        match (self.source, self.pooled_s) {
            (NoiseSource::Pooled, Some(s)) => format!(
                "σ of one reading: the {}, above the timer's {:.2e} s",
                pooled(s),
                self.timer_u_s
            ),
            (NoiseSource::TimerFloor, Some(s)) => format!(
                "σ of one reading: the timer's {:.2e} s (the {} is below it; measure floors every set at the timer)",
                self.sigma_s,
                pooled(s)
            ),
            _ => format!(
                "σ of one reading: the timer's {:.2e} s (no repeats to pool)",
                self.sigma_s
            ),
        }
    }
}

/// Whether the planner used the session's CAD prior, and what the readings alone give.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PriorUse {
    /// The session's `[prior]` fuses something: `predicted_u` and `current_u` are
    /// posterior u.
    pub used: bool,
    /// The fused entries, by name.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub fused: Vec<String>,
    /// The planned design's u from its readings alone (without the prior).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted_u_without: Option<ElementU>,
    /// The session's design's u from its readings alone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub current_u_without: Option<ElementU>,
}

/// The planner's answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    /// Grouped by fixture, in the session's fixture order: the order a technician
    /// measures them (one mounting per fixture).
    pub orientations: Vec<DesignOrientation>,
    /// u of the planned design (posterior u when `prior.used`).
    pub predicted_u: ElementU,
    /// The session's own design at the same number of readings.
    pub current_u: ElementU,
    /// Body readings of the design (tare and calibration sets not counted).
    pub readings: usize,
    /// Fixture changes of the design, measured fixture by fixture in the order of
    /// `orientations` ([`fixture_changes`]).
    pub fixture_changes: usize,
    /// Fixture changes of the session's own design.
    pub current_fixture_changes: usize,
    /// The budget of fixture changes (`None`: not limited).
    pub budget_changes: Option<usize>,
    /// σ of one reading and where it comes from.
    pub noise: ReadingNoise,
    /// The CAD prior's part in the prediction.
    pub prior: PriorUse,
    /// What the design buys, one sentence per quantity.
    pub summary: Vec<String>,
}

struct Candidate {
    name: String,
    fixture: usize,
    axis: Vector3<f64>,
    through: Vector3<f64>,
    in_session: bool,
    /// Standard uncertainty of each of the axis's two tilts (rad; 0 when not given).
    axis_u_rad: f64,
}

/// Everything the prediction needs, fixed by the session.
struct Model {
    k: f64,
    j: Matrix3<f64>,
    mass: f64,
    com: Vector3<f64>,
    setup: Vec<f64>,
    tare_t: Vec<f64>,
    /// Shared-input covariance: k, T̄_f (per fixture), m, c (3).
    shared_cov: DMatrix<f64>,
    sigma_s: f64,
    /// The session's prior, when it fuses anything.
    prior: Option<Prior>,
    /// 1/t² of the POIs and of Ixx − Iyy.
    w_poi: f64,
    w_diff: f64,
}

/// Options of [`design`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignOptions {
    /// Body readings the design may use (`None`: the session's).
    pub budget_readings: Option<usize>,
    /// Fixture changes the design may use (`None`: not limited).
    pub budget_changes: Option<usize>,
    /// Tolerance t of each POI in φ (kg·m²).
    pub poi_tolerance_kg_m2: f64,
    /// Tolerance t of Ixx − Iyy in φ (kg·m²).
    pub ixx_minus_iyy_tolerance_kg_m2: f64,
}

impl Default for DesignOptions {
    fn default() -> Self {
        Self {
            budget_readings: None,
            budget_changes: None,
            poi_tolerance_kg_m2: 1.0,
            ixx_minus_iyy_tolerance_kg_m2: 1.0,
        }
    }
}

impl Model {
    /// Covariance (10 × 10) of the measured state (six elements, mass, CoM x, y, z;
    /// the state of src/measure/prior.rs) for `n[c]` readings of candidate c, from the
    /// readings alone: V = LΣ_ILᵀ, Cov(e, s) = LGΣ_s, and the mass and CoM block of Σ_s.
    fn measured_covariance(&self, cands: &[Candidate], n: &[usize]) -> Option<DMatrix<f64>> {
        // A design `measure` would refuse (dependent axes) has no covariance, even
        // where φ's functions are estimable (the 45° fixture alone gives the POIs and
        // Ixx − Iyy, but not Ixx, Iyy, Izz apart).
        if rank(cands, n) < 6 {
            return None;
        }
        let used: Vec<usize> = (0..cands.len()).filter(|&c| n[c] > 0).collect();
        let no = used.len();
        let nf = self.setup.len();
        let ns = 1 + nf + 4;
        let mut a = DMatrix::zeros(no, 6);
        let mut g = DMatrix::zeros(no, ns);
        let mut own = DVector::zeros(no);
        for (r, &c) in used.iter().enumerate() {
            let cd = &cands[c];
            let u = cd.axis;
            let row = design_row(&u);
            for i in 0..6 {
                a[(r, i)] = row[i];
            }
            let rr = self.com - cd.through;
            let d2 = rr.norm_squared() - rr.dot(&u).powi(2);
            let i_shaft = (u.transpose() * self.j * u)[(0, 0)] + self.mass * d2;
            let f = cd.fixture;
            let t2 = FOUR_PI2 * (self.setup[f] + i_shaft) / self.k;
            let t = t2.sqrt();
            // Axis alignment (src/measure/tilt.rs): two tilts of σ each change I by
            // 2σ e_iᵀJu, so 4σ²(|Ju|² − (uᵀJu)²); more readings do not reduce it.
            // NOTE: the tilt's change of the parallel-axis term m d² is second order in
            // the CoM offset and left out.
            let ju = self.j * u;
            let tilt_var = 4.0 * cd.axis_u_rad.powi(2) * (ju.norm_squared() - u.dot(&ju).powi(2)).max(0.0);
            own[r] = (2.0 * self.k * t / FOUR_PI2).powi(2) * self.sigma_s.powi(2) / n[c] as f64 + tilt_var;
            g[(r, 0)] = i_shaft / self.k;
            g[(r, 1 + f)] = -2.0 * self.k * self.tare_t[f] / FOUR_PI2;
            g[(r, 1 + nf)] = -d2;
            let dc = -2.0 * self.mass * (rr - rr.dot(&u) * u);
            for i in 0..3 {
                g[(r, 2 + nf + i)] = dc[i];
            }
        }
        let sigma = DMatrix::from_diagonal(&own) + &g * &self.shared_cov * g.transpose();
        let w = DVector::from_iterator(no, (0..no).map(|r| 1.0 / sigma[(r, r)]));
        let aw = a.transpose() * DMatrix::from_diagonal(&w);
        let l = (&aw * &a).try_inverse()? * aw;
        let ve = &l * &sigma * l.transpose();
        let cross = &l * &g * &self.shared_cov;
        let mc = 1 + nf;
        let v = DMatrix::from_fn(10, 10, |r, c| match (r < 6, c < 6) {
            (true, true) => ve[(r, c)],
            (true, false) => cross[(r, mc + c - 6)],
            (false, true) => cross[(c, mc + r - 6)],
            (false, false) => self.shared_cov[(mc + r - 6, mc + c - 6)],
        });
        v.iter().all(|x| x.is_finite()).then_some(v)
    }

    /// Covariance (6 × 6) of the six elements; `with_prior` and a prior: the posterior
    /// of the generalised least squares of src/measure/prior.rs ([`fuse`]).
    fn covariance(&self, cands: &[Candidate], n: &[usize], with_prior: bool) -> Option<DMatrix<f64>> {
        let v = self.measured_covariance(cands, n)?;
        let v = match (&self.prior, with_prior) {
            // NOTE: the posterior covariance does not depend on the means; the zero
            // mean only spares the planner a state it does not predict.
            (Some(p), true) => fuse(&DVector::zeros(10), &v, p).ok()?.covariance,
            _ => v,
        };
        Some(v.view((0, 0), (6, 6)).into_owned())
    }

    /// φ (module docs), infinite for a design that does not determine the tensor.
    fn objective(&self, cands: &[Candidate], n: &[usize]) -> f64 {
        match self.covariance(cands, n, true) {
            None => f64::INFINITY,
            Some(v) => {
                self.w_poi * (v[(3, 3)] + v[(4, 4)] + v[(5, 5)])
                    + self.w_diff * (v[(0, 0)] + v[(1, 1)] - 2.0 * v[(0, 1)])
            }
        }
    }
}

/// Rank of the design matrix of the candidates with readings (6: the design
/// determines the tensor, by the test `measure` applies, `tensor::design_rank`).
fn rank(cands: &[Candidate], n: &[usize]) -> usize {
    let axes: Vec<Vector3<f64>> = (0..cands.len()).filter(|&c| n[c] > 0).map(|c| cands[c].axis).collect();
    design_rank(&axes)
}

/// Fixture changes of a design measured fixture by fixture (the order of
/// [`Design::orientations`]): one fewer than the fixtures it uses. Tare and
/// calibration sets are measured on the empty table before the body is mounted and
/// count no change.
fn fixture_changes(cands: &[Candidate], n: &[usize]) -> usize {
    let mut fixtures: Vec<usize> = (0..cands.len())
        .filter(|&c| n[c] > 0)
        .map(|c| cands[c].fixture)
        .collect();
    fixtures.sort_unstable();
    fixtures.dedup();
    fixtures.len().saturating_sub(1)
}

/// Most fixtures whose every group [`fixture_groups`] searches.
// NOTE: 2^n − 1 groups, 7 for the usual three fixtures; beyond 10 fixtures (1023
// groups, minutes of search) only the group of all of them, or of the budget's size.
pub const MAX_GROUPED_FIXTURES: usize = 10;

/// The groups of fixtures a search runs on under a budget of `changes` fixture
/// changes: every group of at most `changes + 1` of the `n_fixtures` (each as a mask;
/// all sizes, because the greedy search is local and a smaller group can lead it to a
/// better design).
fn fixture_groups(n_fixtures: usize, changes: Option<usize>) -> Vec<Vec<bool>> {
    let size = changes.map_or(n_fixtures, |c| (c + 1).min(n_fixtures));
    if n_fixtures > MAX_GROUPED_FIXTURES {
        return vec![(0..n_fixtures).map(|f| f < size).collect()];
    }
    (1u64..1 << n_fixtures)
        .filter(|m| m.count_ones() as usize <= size)
        .map(|m| (0..n_fixtures).map(|f| m >> f & 1 == 1).collect())
        .collect()
}

/// Round-off components (cos 90° = 6e-17) set to zero.
fn snap(v: Vector3<f64>) -> Vector3<f64> {
    // NOTE: 1e-12 is far below any axis a fixture can be set to.
    v.map(|x| if x.abs() < 1e-12 { 0.0 } else { x })
}

/// The fixture families and the candidate axes (module docs), fixture by fixture in
/// the session's order.
fn candidates(session: &Session) -> Vec<Candidate> {
    // NOTE: 1e-3 on u_z tolerates axes written to 3–4 digits (0.7071).
    let tol = 1e-3;
    let mut out: Vec<Candidate> = Vec::new();
    for (fi, f) in session.fixtures.iter().enumerate() {
        let ors: Vec<_> = session.orientations.iter().filter(|o| o.fixture == fi).collect();
        let Some(first) = ors.first() else { continue };
        let through = first.through_g_m;
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let family: Vec<(String, Vector3<f64>)> = if ors.iter().all(|o| o.axis_g.z.abs() < tol) {
            (0..(180.0 / AZIMUTH_STEP_DEG) as usize)
                .map(|i| {
                    let az = i as f64 * AZIMUTH_STEP_DEG;
                    let (s, c) = az.to_radians().sin_cos();
                    (format!("H{az:03.0}"), snap(Vector3::new(c, s, 0.0)))
                })
                .collect()
        } else if ors.iter().all(|o| (o.axis_g.z.abs() - r).abs() < tol) {
            (0..(360.0 / AZIMUTH_STEP_DEG) as usize)
                .map(|i| {
                    let az = i as f64 * AZIMUTH_STEP_DEG;
                    let (s, c) = az.to_radians().sin_cos();
                    (format!("D{az:03.0}"), snap(Vector3::new(c * r, s * r, r)))
                })
                .collect()
        } else if ors.iter().all(|o| o.axis_g.z.abs() > 1.0 - 1e-6) {
            vec![("V".to_string(), Vector3::z())]
        } else {
            Vec::new()
        };
        let same = |a: &Vector3<f64>, b: &Vector3<f64>| (a - b).norm() < tol || (a + b).norm() < tol;
        // A new axis on the fixture is mounted as well as the fixture's worst one.
        let fixture_axis_u = ors
            .iter()
            .filter_map(|o| o.axis_u_rad)
            .fold(f.axis_u_rad.unwrap_or(0.0), f64::max);
        for o in &ors {
            out.push(Candidate {
                name: o.name.clone(),
                fixture: fi,
                axis: o.axis_g,
                through: o.through_g_m,
                in_session: true,
                axis_u_rad: o.axis_u_rad.unwrap_or(0.0),
            });
        }
        for (name, axis) in family {
            if !ors.iter().any(|o| same(&o.axis_g, &axis)) {
                out.push(Candidate {
                    name: format!("{}-{name}", f.name),
                    fixture: fi,
                    axis,
                    through,
                    in_session: false,
                    axis_u_rad: fixture_axis_u,
                });
            }
        }
    }
    out
}

/// The session's own repeats spread over `budget` readings (proportionally, at
/// least [`MIN_REPEATS`] each).
fn scaled_current(session: &Session, cands: &[Candidate], budget: usize) -> Vec<usize> {
    let n0: Vec<usize> = session.orientations.iter().map(|o| session.sets[&o.name].n).collect();
    let total: usize = n0.iter().sum();
    let mut n = vec![0; cands.len()];
    for (i, o) in session.orientations.iter().enumerate() {
        if let Some(c) = cands.iter().position(|c| c.in_session && c.name == o.name) {
            n[c] = ((n0[i] * budget) as f64 / total.max(1) as f64)
                .round()
                .max(MIN_REPEATS as f64) as usize;
        }
    }
    n
}

/// σ of one reading for the prediction (module docs, "Noise"): the pooled standard
/// deviation of the body sets' single-period repeats, s_p² = Σ(n_o − 1)s_o² / Σ(n_o − 1),
/// floored at the timer's u; the timer's u when there are no repeats to pool.
pub fn reading_noise(session: &Session) -> ReadingNoise {
    let timer_u_s = session.timer_u_s;
    // Timestamp fits are not period readings: their σ is of a crossing time.
    let sets: Vec<&SetStats> = session
        .orientations
        .iter()
        .map(|o| &session.sets[&o.name])
        .filter(|s| !s.from_timestamps && s.n > 1)
        .collect();
    let dof: usize = sets.iter().map(|s| s.n - 1).sum();
    if dof == 0 {
        return ReadingNoise {
            sigma_s: timer_u_s,
            source: NoiseSource::Timer,
            pooled_s: None,
            dof,
            timer_u_s,
        };
    }
    let pooled = (sets.iter().map(|s| (s.n - 1) as f64 * s.std_s.powi(2)).sum::<f64>() / dof as f64).sqrt();
    // NOTE: floored at the timer's u — the floor the session reader puts on every
    // set's u(T̄) (pendulum.rs) — so the prediction is the u `measure` will report.
    let (sigma_s, source) = if pooled >= timer_u_s {
        (pooled, NoiseSource::Pooled)
    } else {
        (timer_u_s, NoiseSource::TimerFloor)
    };
    ReadingNoise {
        sigma_s,
        source,
        pooled_s: Some(pooled),
        dof,
        timer_u_s,
    }
}

/// The measured tensor with every undetermined element of a partial measurement
/// filled for prediction only: an MOI by the mean of the determined MOIs (else of the
/// orientations' MOIs about the CoM), a POI by zero.
fn predictive_tensor(m: &Measurement) -> [f64; 6] {
    let known: Vec<f64> = (0..3)
        .filter(|&i| m.determination.determined[i])
        .map(|i| m.tensor[i])
        .collect();
    let fill = if known.is_empty() {
        m.orientations.iter().map(|o| o.about_com_kg_m2).sum::<f64>() / m.orientations.len().max(1) as f64
    } else {
        known.iter().sum::<f64>() / known.len() as f64
    };
    std::array::from_fn(|i| match (m.determination.determined[i], i < 3) {
        (true, _) => m.tensor[i],
        (false, true) => fill,
        (false, false) => 0.0,
    })
}

/// A partial measurement where the full tensor is needed.
#[derive(Debug, Error)]
#[error(
    "{path}: partial measurement: the orientations determine {present} but not {missing}; balancing, the report and verification need the full tensor — {completion}"
)]
pub struct Incomplete {
    pub path: String,
    pub present: String,
    pub missing: String,
    pub completion: String,
}

/// Refuses a partial measurement, naming the missing elements and orientations that
/// would complete it ([`completing_orientations`]).
pub fn require_full(session: &Session, m: &Measurement) -> Result<(), Incomplete> {
    let d = &m.determination;
    if d.full() {
        return Ok(());
    }
    let add = completing_orientations(session);
    let mut axes: Vec<Vector3<f64>> = session.orientations.iter().map(|o| o.axis_g).collect();
    axes.extend(add.iter().map(|(_, a)| Vector3::from(*a)));
    let listed: Vec<String> = add
        .iter()
        .map(|(f, a)| format!("axis [{:.4}, {:.4}, {:.4}] on fixture \"{f}\"", a[0], a[1], a[2]))
        .collect();
    let completion = if design_rank(&axes) == 6 {
        format!(
            "add the orientation(s) {} (spinbal plan --design chooses their readings)",
            listed.join(", ")
        )
    } else {
        "the session's fixtures cannot complete it: add a vertical (z), a horizontal (x, y and x+y) and a 45° fixture (x+z, y+z) orientation".to_string()
    };
    let names = |v: Vec<&str>| {
        if v.is_empty() {
            "no element".to_string()
        } else {
            v.join(", ")
        }
    };
    Err(Incomplete {
        path: session.path.display().to_string(),
        present: names(d.present()),
        missing: names(d.missing()),
        completion,
    })
}

/// Axes that complete a partial measurement: from the fixtures' candidates (module
/// docs, "Candidates"), in their order, each one that raises the rank of the session's
/// own axes, until the tensor is determined. Fewer than needed when the session's
/// fixtures cannot complete it.
pub fn completing_orientations(session: &Session) -> Vec<(String, [f64; 3])> {
    let mut axes: Vec<Vector3<f64>> = session.orientations.iter().map(|o| o.axis_g).collect();
    let mut out = Vec::new();
    // The axes a technician sets without an index plate first: x, y, z and the 45°
    // diagonals (components 0, ±1/√2, ±1), then the rest in azimuth order.
    let plain = |a: &Vector3<f64>| {
        a.iter()
            .filter(|c| {
                ![0.0, std::f64::consts::FRAC_1_SQRT_2, 1.0]
                    .iter()
                    .any(|v| (c.abs() - v).abs() < 1e-9)
            })
            .count()
    };
    let mut cands: Vec<Candidate> = candidates(session).into_iter().filter(|c| !c.in_session).collect();
    cands.sort_by_key(|c| plain(&c.axis));
    for c in &cands {
        if design_rank(&axes) == 6 {
            break;
        }
        let mut with = axes.clone();
        with.push(c.axis);
        if design_rank(&with) > design_rank(&axes) {
            axes = with;
            out.push((session.fixtures[c.fixture].name.clone(), c.axis.into()));
        }
    }
    out
}

#[cfg(test)]
mod tests;
