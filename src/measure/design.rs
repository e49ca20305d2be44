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

/// The prediction model of a session and its measurement (module docs, "Model").
fn model(session: &Session, m: &Measurement, opts: &DesignOptions, sigma_s: f64) -> Model {
    // The measured (not fused) tensor and the session's mass and CoM.
    let e: [f64; 6] = match &m.prior {
        Some(p) => std::array::from_fn(|i| p.rows[i].measured),
        None => predictive_tensor(m),
    };
    let nf = session.fixtures.len();
    let mut shared_cov = DMatrix::zeros(nf + 5, nf + 5);
    shared_cov[(0, 0)] = m.stiffness_nm_per_rad.u.powi(2);
    let mut tare_t = Vec::new();
    for (fi, f) in session.fixtures.iter().enumerate() {
        let st = &session.sets[&f.tare_set];
        tare_t.push(st.mean_s);
        shared_cov[(1 + fi, 1 + fi)] = st.u_mean_s.powi(2);
    }
    shared_cov[(1 + nf, 1 + nf)] = session.mass_u_kg.powi(2);
    for i in 0..3 {
        for k in 0..3 {
            shared_cov[(2 + nf + i, 2 + nf + k)] = session.com.covariance_m2[(i, k)];
        }
    }
    Model {
        k: m.stiffness_nm_per_rad.value,
        j: tensor_from_elements(&e),
        mass: session.mass_kg,
        com: session.com.value_g_m,
        setup: m.setups.iter().map(|(_, u)| u.value).collect(),
        tare_t,
        shared_cov,
        sigma_s,
        prior: session.prior.clone().filter(Prior::fuses_any),
        w_poi: opts.poi_tolerance_kg_m2.powi(-2),
        w_diff: opts.ixx_minus_iyy_tolerance_kg_m2.powi(-2),
    }
}

/// Greedy then exchange (module docs, "Search") over the `allowed` candidates, from
/// `n` readings per candidate, up to `budget` readings. Returns the readings and φ.
fn search(model: &Model, cands: &[Candidate], allowed: &[bool], mut n: Vec<usize>, budget: usize) -> (Vec<usize>, f64) {
    let mut used: usize = n.iter().sum();
    let mut phi = model.objective(cands, &n);
    while used < budget {
        let left = budget - used;
        // While the design does not determine the tensor (φ infinite), the key is the
        // rank it reaches; then φ's fall per reading.
        let mut best: Option<(usize, usize, (usize, f64))> = None;
        for c in (0..cands.len()).filter(|&c| allowed[c]) {
            let cost = if n[c] > 0 { 1 } else { MIN_REPEATS };
            if cost > left {
                continue;
            }
            let mut t = n.clone();
            t[c] += cost;
            let p = model.objective(cands, &t);
            let key = if phi.is_finite() {
                (6, (phi - p) / cost as f64)
            } else {
                (rank(cands, &t), -p)
            };
            if best.is_none_or(|(_, _, b)| key.0 > b.0 || (key.0 == b.0 && key.1 > b.1)) {
                best = Some((c, cost, key));
            }
        }
        let Some((c, cost, _)) = best else { break };
        n[c] += cost;
        used += cost;
        phi = model.objective(cands, &n);
    }
    // Exchange: move one reading (or a whole minimal orientation) elsewhere.
    for _ in 0..MAX_EXCHANGES {
        let mut best: Option<(Vec<usize>, f64)> = None;
        for i in (0..cands.len()).filter(|&i| n[i] > 0) {
            let freed = if n[i] > MIN_REPEATS { 1 } else { n[i] };
            for j in (0..cands.len()).filter(|&j| j != i && allowed[j]) {
                if n[j] == 0 && freed < MIN_REPEATS {
                    continue;
                }
                let mut t = n.clone();
                t[i] -= freed;
                t[j] += freed;
                let p = model.objective(cands, &t);
                if best.as_ref().is_none_or(|(_, b)| p < *b) {
                    best = Some((t, p));
                }
            }
        }
        // NOTE: a relative improvement below 1e-9 is round-off, not a better design.
        match best {
            Some((t, p)) if p < phi * (1.0 - 1e-9) => {
                n = t;
                phi = p;
            }
            _ => break,
        }
    }
    (n, phi)
}

/// Chooses orientations and repeats for `budget` body readings (default: the
/// session's) on at most `budget_changes + 1` fixtures, minimising φ (module docs).
pub fn design(session: &Session, m: &Measurement, opts: &DesignOptions) -> Result<Design, DesignError> {
    let path = session.path.display().to_string();
    for (flag, t) in [
        ("--poi", opts.poi_tolerance_kg_m2),
        ("--ixx-iyy", opts.ixx_minus_iyy_tolerance_kg_m2),
    ] {
        if !(t.is_finite() && t > 0.0) {
            return Err(DesignError::Tolerance { flag, value: t });
        }
    }
    let budget = opts
        .budget_readings
        .unwrap_or_else(|| session.orientations.iter().map(|o| session.sets[&o.name].n).sum());
    let need = 6 * MIN_REPEATS;
    if budget < need {
        return Err(DesignError::Budget { path, budget, need });
    }
    if budget > MAX_BUDGET_READINGS {
        return Err(DesignError::TooLarge { path, budget });
    }
    let noise = reading_noise(session);
    let model = model(session, m, opts, noise.sigma_s);
    let cands = candidates(session);
    let current = scaled_current(session, &cands, budget);
    // A partial session's own design has no covariance of the full tensor: its
    // `current_u` is undetermined (NaN, null in JSON).
    let current_v = match model.covariance(&cands, &current, true) {
        Some(v) => v,
        None if !m.determination.full() => DMatrix::from_element(6, 6, f64::NAN),
        None => return Err(DesignError::Singular { path: path.clone() }),
    };
    let best = best_over_fixture_groups(session, &model, &cands, &current, budget, opts.budget_changes);
    let n = best.ok_or_else(|| match opts.budget_changes {
        Some(budget) => DesignError::Changes {
            path: path.clone(),
            budget,
        },
        None => DesignError::Singular { path: path.clone() },
    })?;
    let v = model
        .covariance(&cands, &n, true)
        .ok_or(DesignError::Singular { path: path.clone() })?;
    let predicted_u = ElementU::from_cov(&v);
    let current_u = ElementU::from_cov(&current_v);
    let without = |n: &[usize]| model.covariance(&cands, n, false).map(|v| ElementU::from_cov(&v));
    let prior = PriorUse {
        used: model.prior.is_some(),
        fused: model.prior.as_ref().map_or(Vec::new(), |p| {
            p.used_indices().iter().map(|&i| STATE_NAMES[i].to_string()).collect()
        }),
        predicted_u_without: model.prior.as_ref().and_then(|_| without(&n)),
        current_u_without: model.prior.as_ref().and_then(|_| without(&current)),
    };
    // NOTE: the candidates are generated fixture by fixture, so this keeps the
    // orientations grouped by fixture — the order `fixture_changes` counts.
    let orientations: Vec<DesignOrientation> = (0..cands.len())
        .filter(|&c| n[c] > 0)
        .map(|c| DesignOrientation {
            name: cands[c].name.clone(),
            fixture: session.fixtures[cands[c].fixture].name.clone(),
            axis: cands[c].axis.into(),
            repeats: n[c],
            through_m: cands[c].through.into(),
            in_session: cands[c].in_session,
        })
        .collect();
    let changes = fixture_changes(&cands, &n);
    let current_changes = fixture_changes(&cands, &current);
    let summary = summary_sentences(&SummaryInputs {
        budget,
        budget_changes: opts.budget_changes,
        orientations: &orientations,
        cands: &cands,
        n: &n,
        changes,
        current_changes,
        predicted_u: &predicted_u,
        current_u: &current_u,
        noise: &noise,
        prior: &prior,
    });
    Ok(Design {
        orientations,
        predicted_u,
        current_u,
        readings: n.iter().sum(),
        fixture_changes: changes,
        current_fixture_changes: current_changes,
        budget_changes: opts.budget_changes,
        noise,
        prior,
        summary,
    })
}

/// The best design over every group of fixtures the change budget allows (one search
/// per group, lowest φ wins); `None` when no group determines the tensor.
fn best_over_fixture_groups(
    session: &Session,
    model: &Model,
    cands: &[Candidate],
    current: &[usize],
    budget: usize,
    budget_changes: Option<usize>,
) -> Option<Vec<usize>> {
    // One search per group of fixtures the change budget allows; the best φ wins.
    let mut best: Option<(Vec<usize>, f64)> = None;
    for group in fixture_groups(session.fixtures.len(), budget_changes) {
        let allowed: Vec<bool> = cands.iter().map(|c| group[c.fixture]).collect();
        if rank(cands, &allowed.iter().map(|&a| a as usize).collect::<Vec<_>>()) < 6 {
            continue;
        }
        // Start: the session's axes in the group at the minimum; when the budget
        // cannot hold them, the session's design scaled (the exchange still improves it).
        let mut start: Vec<usize> = cands
            .iter()
            .zip(&allowed)
            .map(|(c, &a)| if c.in_session && a { MIN_REPEATS } else { 0 })
            .collect();
        if start.iter().sum::<usize>() > budget {
            start = current
                .iter()
                .zip(&allowed)
                .map(|(&n, &a)| if a { n } else { 0 })
                .collect();
        }
        // The scaled design keeps every orientation at the minimum and can still
        // exceed the budget (9 orientations × 3 > 24): then the search builds the
        // design from nothing, three readings per new axis, while the rank rises.
        if start.iter().sum::<usize>() > budget {
            start = vec![0; cands.len()];
        }
        let (n, phi) = search(model, cands, &allowed, start, budget);
        debug_assert!(n.iter().sum::<usize>() <= budget);
        if phi.is_finite() && n.iter().sum::<usize>() <= budget && best.as_ref().is_none_or(|(_, b)| phi < *b) {
            best = Some((n, phi));
        }
    }
    best.map(|(n, _)| n)
}

/// What the planner's summary sentences are about.
struct SummaryInputs<'a> {
    budget: usize,
    budget_changes: Option<usize>,
    orientations: &'a [DesignOrientation],
    cands: &'a [Candidate],
    n: &'a [usize],
    changes: usize,
    current_changes: usize,
    predicted_u: &'a ElementU,
    current_u: &'a ElementU,
    noise: &'a ReadingNoise,
    prior: &'a PriorUse,
}

/// The planner's summary: readings added and dropped, fixture changes, what the design
/// buys per element, the noise model and the prior.
fn summary_sentences(x: &SummaryInputs) -> Vec<String> {
    let mut summary = vec![added_dropped_sentence(x.budget, x.orientations, x.cands, x.n)];
    let mut sequence: Vec<&str> = x.orientations.iter().map(|o| o.fixture.as_str()).collect();
    sequence.dedup();
    summary.push(format!(
        "fixture changes: {} ({}){}; the session's design: {}",
        x.changes,
        sequence.join(" → "),
        x.budget_changes.map_or(String::new(), |b| format!(", budget {b}")),
        x.current_changes
    ));
    let (pe, ce) = (x.predicted_u.elements(), x.current_u.elements());
    for i in 3..6 {
        summary.push(format!(
            "u({}) from {:.2e} to {:.2e} kg·m²",
            ELEMENT_NAMES[i], ce[i], pe[i]
        ));
    }
    summary.push(format!(
        "u(Ixx − Iyy) from {:.2e} to {:.2e} kg·m²",
        x.current_u.ixx_minus_iyy, x.predicted_u.ixx_minus_iyy
    ));
    summary.push(x.noise.sentence());
    if let Some(w) = &x.prior.predicted_u_without {
        summary.push(format!(
            "with the CAD prior (fused {}): the u above are posterior u; the readings alone give u(Pxy, Pxz, Pyz) = ({:.2e}, {:.2e}, {:.2e}), u(Ixx − Iyy) = {:.2e} kg·m²",
            x.prior.fused.join(", "),
            w.pxy,
            w.pxz,
            w.pyz,
            w.ixx_minus_iyy
        ));
    }
    summary
}

/// "N body readings: adding …, dropping …".
fn added_dropped_sentence(
    budget: usize,
    orientations: &[DesignOrientation],
    cands: &[Candidate],
    n: &[usize],
) -> String {
    let added: Vec<String> = orientations
        .iter()
        .filter(|o| !o.in_session)
        .map(|o| {
            format!(
                "{} ({:.3}, {:.3}, {:.3}) × {}",
                o.name, o.axis[0], o.axis[1], o.axis[2], o.repeats
            )
        })
        .collect();
    let dropped: Vec<String> = cands
        .iter()
        .enumerate()
        .filter(|(c, cd)| cd.in_session && n[*c] == 0)
        .map(|(_, cd)| cd.name.clone())
        .collect();
    format!(
        "{budget} body readings: {}{}",
        if added.is_empty() {
            "no new axis".to_string()
        } else {
            format!("adding {}", added.join(", "))
        },
        if dropped.is_empty() {
            String::new()
        } else {
            format!(", dropping {}", dropped.join(", "))
        }
    )
}

/// The design as `[[orientation]]` blocks to paste into the session, each preceded
/// by a comment with its number of readings (written with the `toml` serializer).
pub fn orientation_toml(d: &Design) -> Result<String, toml::ser::Error> {
    #[derive(Serialize)]
    struct Block<'a> {
        orientation: [Orientation<'a>; 1],
    }
    #[derive(Serialize)]
    struct Orientation<'a> {
        name: &'a str,
        fixture: &'a str,
        axis: [f64; 3],
        through_m: [f64; 3],
    }
    let mut out = String::new();
    for o in &d.orientations {
        // NOTE: 10 decimals, as the shipped sessions write 1/√2.
        let round = |v: f64| (v * 1e10).round() / 1e10 + 0.0;
        out.push_str(&format!(
            "# {} readings in set \"{}\"{}\n",
            o.repeats,
            o.name,
            if o.in_session { "" } else { " (new axis)" }
        ));
        out.push_str(&toml::to_string(&Block {
            orientation: [Orientation {
                name: &o.name,
                fixture: &o.fixture,
                axis: o.axis.map(round),
                through_m: o.through_m,
            }],
        })?);
        out.push('\n');
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::pendulum::SetStats;
    use crate::measure::session::LoadOptions;
    use crate::measure::synth::{Truth, WriteOptions};
    use crate::measure::{MeasureOptions, measure};
    use crate::random::run_rng;

    /// The session's own design, predicted, is what `measure` reports.
    #[test]
    fn current_design_prediction_matches_measure() {
        let s = Session::load(
            std::path::Path::new("data/example/session.toml"),
            &LoadOptions::default(),
        )
        .unwrap();
        let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
        let d = design(&s, &m, &DesignOptions::default()).unwrap();
        assert_eq!(d.readings, 60);
        for (i, u) in d.current_u.elements().iter().enumerate() {
            // σ pooled over the sets instead of each set's own: within 25 %.
            assert!((u / m.tensor_u[i] - 1.0).abs() < 0.25, "{i}: {u} vs {}", m.tensor_u[i]);
        }
        let phi = |u: &ElementU| u.pxy.powi(2) + u.pxz.powi(2) + u.pyz.powi(2) + u.ixx_minus_iyy.powi(2);
        assert!(phi(&d.predicted_u) < phi(&d.current_u));
        let t = orientation_toml(&d).unwrap();
        assert!(t.contains("[[orientation]]") && t.contains("readings"));
        // The payload's tolerances (POI 2e-6, Ixx − Iyy 1e-5) weight the POIs more:
        // their u can only fall, Ixx − Iyy's only rise, against the equal weights.
        let w = design(
            &s,
            &m,
            &DesignOptions {
                poi_tolerance_kg_m2: 2e-6,
                ixx_minus_iyy_tolerance_kg_m2: 1e-5,
                ..DesignOptions::default()
            },
        )
        .unwrap();
        let poi = |u: &ElementU| u.pxy.powi(2) + u.pxz.powi(2) + u.pyz.powi(2);
        assert!(poi(&w.predicted_u) <= poi(&d.predicted_u) * (1.0 + 1e-9));
        assert!(w.predicted_u.ixx_minus_iyy >= d.predicted_u.ixx_minus_iyy * (1.0 - 1e-9));
    }

    /// φ with equal weights, from a design's u.
    fn phi(u: &ElementU) -> f64 {
        u.pxy.powi(2) + u.pxz.powi(2) + u.pyz.powi(2) + u.ixx_minus_iyy.powi(2)
    }

    fn load_measure(p: &std::path::Path) -> (Session, Measurement) {
        let s = Session::load(p, &LoadOptions::default()).unwrap();
        let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
        (s, m)
    }

    /// σ is the pooled scatter of the body sets with Σ(n − 1) degrees of freedom,
    /// floored at the timer; the timer's u when no set has repeats.
    #[test]
    fn reading_noise_pools_the_repeats_with_their_dof() {
        let (mut s, _) = load_measure(std::path::Path::new("data/example/session.toml"));
        let body: Vec<&SetStats> = s.orientations.iter().map(|o| &s.sets[&o.name]).collect();
        let dof: usize = body.iter().map(|b| b.n - 1).sum();
        let sp = (body.iter().map(|b| (b.n - 1) as f64 * b.std_s.powi(2)).sum::<f64>() / dof as f64).sqrt();
        let r = reading_noise(&s);
        assert_eq!(r.dof, dof);
        assert_eq!(dof, 54);
        assert!((r.pooled_s.unwrap() / sp - 1.0).abs() < 1e-12);
        assert_eq!(r.sigma_s, sp.max(s.timer_u_s));
        let expect = if sp >= s.timer_u_s {
            NoiseSource::Pooled
        } else {
            NoiseSource::TimerFloor
        };
        assert_eq!(r.source, expect);
        assert!((r.pooled_rel_u().unwrap() - 1.0 / 108f64.sqrt()).abs() < 1e-12);
        // A timer far above the scatter: its floor.
        s.timer_u_s = 10.0 * sp;
        assert_eq!(reading_noise(&s).source, NoiseSource::TimerFloor);
        assert_eq!(reading_noise(&s).sigma_s, 10.0 * sp);
        // No single-period repeats (timestamp fits only): the timer.
        let names: Vec<String> = s.orientations.iter().map(|o| o.name.clone()).collect();
        for n in names {
            s.sets.get_mut(&n).unwrap().from_timestamps = true;
        }
        let r = reading_noise(&s);
        assert_eq!((r.source, r.dof, r.pooled_s), (NoiseSource::Timer, 0, None));
    }

    /// A session whose tilted fixture allows only its own three axes (two at 45° to z,
    /// one at 30°: not a 45° family): the vertical fixture pins Izz, which those axes
    /// mix into Pxz and Pyz, and a budget of one change binds.
    #[test]
    fn a_fixture_change_budget_binds() {
        let mut truth = Truth::example_like();
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let (s30, c30) = (0.5, 30f64.to_radians().cos());
        truth.axes = vec![
            ([1.0, 0.0, 0.0], 1),
            ([0.0, 1.0, 0.0], 1),
            ([r, r, 0.0], 1),
            ([0.0, 0.0, 1.0], 0),
            ([r, 0.0, r], 2),
            ([0.0, r, r], 2),
            ([s30 * r, s30 * r, c30], 2),
        ];
        truth.through_g_m = vec![[0.0; 3]; truth.axes.len()];
        let dir = tempfile::tempdir().unwrap();
        let (s, m) = load_measure(&truth.write(dir.path(), &mut run_rng(21, 0)).unwrap());
        let loose = design(&s, &m, &DesignOptions::default()).unwrap();
        assert_eq!(loose.current_fixture_changes, 2);
        assert_eq!(loose.fixture_changes, 2, "{:?}", loose.summary);
        let tight = design(
            &s,
            &m,
            &DesignOptions {
                budget_changes: Some(1),
                ..DesignOptions::default()
            },
        )
        .unwrap();
        assert!(tight.fixture_changes <= 1);
        assert_eq!(tight.readings, loose.readings);
        assert!(phi(&tight.predicted_u) > phi(&loose.predicted_u), "{:?}", tight.summary);
        let mut fixtures: Vec<&str> = tight.orientations.iter().map(|o| o.fixture.as_str()).collect();
        fixtures.dedup();
        assert_eq!(fixtures.len(), tight.fixture_changes + 1, "grouped by fixture");
        // A budget of 2 does not bind here; 0 leaves no fixture that determines the tensor.
        let two = DesignOptions {
            budget_changes: Some(2),
            ..DesignOptions::default()
        };
        assert_eq!(design(&s, &m, &two).unwrap().predicted_u, loose.predicted_u);
        let zero = DesignOptions {
            budget_changes: Some(0),
            ..DesignOptions::default()
        };
        let e = design(&s, &m, &zero).unwrap_err().to_string();
        assert!(
            e.contains("--budget-changes 0") && e.contains("at most 1 fixture"),
            "{e}"
        );
    }

    /// With a prior, the planner's u is the posterior: ≤ the readings-alone u, and
    /// for the session's own readings the u `measure` reports, fused and not.
    #[test]
    fn a_prior_gives_the_posterior_u_of_measure() {
        let truth = Truth::example_like();
        let dir = tempfile::tempdir().unwrap();
        let p = truth.write(dir.path(), &mut run_rng(31, 0)).unwrap();
        // NOTE: a timer at twice the scatter puts every set (and the pooled σ) on the
        // timer floor, so planner and `measure` use the same σ for every set and only
        // the model, not the noise estimate, is compared.
        let text = std::fs::read_to_string(&p).unwrap().replace(
            &format!("timer_u_s = {:e}", truth.sigma_s),
            &format!("timer_u_s = {:e}", 2.0 * truth.sigma_s),
        );
        let t = truth.tensor;
        let c = truth.com_g_m;
        let prior = format!(
            "\n[prior]\nsource = \"truth\"\npoi_convention = \"integral\"\ninertia_kg_m2 = [{:e}, {:e}, {:e}, {:e}, {:e}, {:e}]\nmoi_u_rel = 0.02\npoi_u_kg_m2 = 3e-6\nmass_kg = 3.4\nmass_u_rel = 0.01\ncom_m = [{:e}, {:e}, {:e}]\ncom_u_m = [5e-4, 5e-4, 5e-4]\nuse = [\"tensor\", \"com_z\"]\n",
            t[0], t[1], t[2], t[3], t[4], t[5], c[0], c[1], c[2]
        );
        std::fs::write(&p, format!("{text}{prior}")).unwrap();
        let (s, m) = load_measure(&p);
        let d = design(&s, &m, &DesignOptions::default()).unwrap();
        assert_eq!(d.noise.source, NoiseSource::TimerFloor);
        assert!(d.prior.used);
        assert_eq!(d.prior.fused, ["Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz", "com_z"]);
        let (pw, cw) = (
            d.prior.predicted_u_without.as_ref().unwrap(),
            d.prior.current_u_without.as_ref().unwrap(),
        );
        let rows = &m.prior.as_ref().unwrap().rows;
        for i in 0..6 {
            let name = ELEMENT_NAMES[i];
            assert!(
                d.predicted_u.elements()[i] <= pw.elements()[i] * (1.0 + 1e-12),
                "{name}"
            );
            // The session's design: posterior u against `measure`'s fused u, and the
            // readings-alone u against its measured u.
            let (post, meas) = (d.current_u.elements()[i], cw.elements()[i]);
            assert!(
                (post / m.tensor_u[i] - 1.0).abs() < 0.01,
                "{name}: {post:e} vs {:e}",
                m.tensor_u[i]
            );
            assert!(
                (meas / rows[i].measured_u - 1.0).abs() < 0.01,
                "{name}: {meas:e} vs {:e}",
                rows[i].measured_u
            );
        }
        // The fused POIs are well below the readings alone (3e-6 against ≈ 4e-6).
        let (post, alone) = (d.predicted_u.elements(), pw.elements());
        for (i, name) in ELEMENT_NAMES.iter().enumerate().skip(3) {
            assert!(post[i] < 0.9 * alone[i], "{name}");
        }
        assert!(phi(&d.predicted_u) <= phi(pw));
    }

    /// Predicted u of a planned design against the scatter of 300 synthetic sessions
    /// measured with it: within 10 %.
    #[test]
    fn predicted_u_matches_synthetic_scatter() {
        let truth = Truth::example_like();
        let dir = tempfile::tempdir().unwrap();
        let p = truth.write(dir.path(), &mut run_rng(11, 0)).unwrap();
        let s = Session::load(&p, &LoadOptions::default()).unwrap();
        let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
        let d = design(&s, &m, &DesignOptions::default()).unwrap();
        // The prediction uses this one session's pooled scatter (ν = 54, itself
        // uncertain by ±9.6 %), not the truth's σ: here 2.6 % above it, which the 10 %
        // below has to absorb. A seed whose pooled σ strays further tests the estimate
        // of σ, not the model.
        assert_eq!((d.noise.source, d.noise.dof), (NoiseSource::Pooled, 54));
        assert!((d.noise.sigma_s / truth.sigma_s - 1.0).abs() < 0.05, "{:?}", d.noise);
        let fixtures = ["vertical", "horizontal", "45deg"];
        let mut t = truth.clone();
        t.axes = d
            .orientations
            .iter()
            .map(|o| (o.axis, fixtures.iter().position(|f| *f == o.fixture).unwrap()))
            .collect();
        t.through_g_m = d.orientations.iter().map(|o| o.through_m).collect();
        let reps: Vec<usize> = d.orientations.iter().map(|o| o.repeats).collect();
        // NOTE: 300 sessions: the scatter's own u is 1/√600 ≈ 4 % of u.
        let n = 300;
        let mut sum = [0.0; 6];
        let mut sum2 = [0.0; 6];
        for i in 0..n {
            let p = t
                .write_designed(dir.path(), &mut run_rng(12, i), &WriteOptions::default(), Some(&reps))
                .unwrap();
            let s = Session::load(&p, &LoadOptions::default()).unwrap();
            let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
            for k in 0..6 {
                sum[k] += m.tensor[k];
                sum2[k] += m.tensor[k].powi(2);
            }
        }
        let pu = d.predicted_u.elements();
        for k in 0..6 {
            let mean = sum[k] / n as f64;
            let sd = ((sum2[k] - n as f64 * mean * mean) / (n as f64 - 1.0)).sqrt();
            assert!(
                (pu[k] / sd - 1.0).abs() < 0.10,
                "{}: predicted {:.3e}, scatter {sd:.3e}",
                ELEMENT_NAMES[k],
                pu[k]
            );
        }
    }
}
