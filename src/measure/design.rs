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
//! orientation) where φ falls most per reading, then move readings between
//! orientations (closing one frees its readings) while φ falls.

use crate::inertia::{ELEMENT_NAMES, tensor_from_elements};
use crate::measure::pendulum::FOUR_PI2;
use crate::measure::session::Session;
use crate::measure::tensor::{Measurement, design_row};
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

/// Errors of the design.
#[derive(Debug, Error)]
pub enum DesignError {
    /// The budget cannot hold six orientations at the minimum repeats.
    #[error(
        "{path}: --budget-readings {budget}: at least {need} readings are needed (six orientations × {MIN_REPEATS})"
    )]
    Budget { path: String, budget: usize, need: usize },
    /// A tolerance is not a positive number.
    #[error("{flag} {value}: a tolerance must be a positive number of kg·m²")]
    Tolerance { flag: &'static str, value: f64 },
    /// The session's own design does not determine the tensor.
    #[error("{path}: the candidate axes do not determine the six tensor elements")]
    Singular { path: String },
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

/// The planner's answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    pub orientations: Vec<DesignOrientation>,
    pub predicted_u: ElementU,
    /// The session's own design at the same number of readings.
    pub current_u: ElementU,
    /// Body readings of the design (tare and calibration sets not counted).
    pub readings: usize,
    /// Standard deviation of one reading used (s).
    pub sigma_s: f64,
    /// What the design buys, one sentence per quantity.
    pub summary: Vec<String>,
}

struct Candidate {
    name: String,
    fixture: usize,
    axis: Vector3<f64>,
    through: Vector3<f64>,
    in_session: bool,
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
    /// 1/t² of the POIs and of Ixx − Iyy.
    w_poi: f64,
    w_diff: f64,
}

/// Options of [`design`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignOptions {
    /// Body readings the design may use (`None`: the session's).
    pub budget_readings: Option<usize>,
    /// Tolerance t of each POI in φ (kg·m²).
    pub poi_tolerance_kg_m2: f64,
    /// Tolerance t of Ixx − Iyy in φ (kg·m²).
    pub ixx_minus_iyy_tolerance_kg_m2: f64,
}

impl Default for DesignOptions {
    fn default() -> Self {
        Self {
            budget_readings: None,
            poi_tolerance_kg_m2: 1.0,
            ixx_minus_iyy_tolerance_kg_m2: 1.0,
        }
    }
}

impl Model {
    /// Covariance V of the six elements for `n[c]` readings of candidate c.
    fn covariance(&self, cands: &[Candidate], n: &[usize]) -> Option<DMatrix<f64>> {
        let used: Vec<usize> = (0..cands.len()).filter(|&c| n[c] > 0).collect();
        let no = used.len();
        if no < 6 {
            return None;
        }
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
            own[r] = (2.0 * self.k * t / FOUR_PI2).powi(2) * self.sigma_s.powi(2) / n[c] as f64;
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
        let v = &l * sigma * l.transpose();
        v.iter().all(|x| x.is_finite()).then_some(v)
    }

    /// φ (module docs), infinite for a design that does not determine the tensor.
    fn objective(&self, cands: &[Candidate], n: &[usize]) -> f64 {
        match self.covariance(cands, n) {
            None => f64::INFINITY,
            Some(v) => {
                self.w_poi * (v[(3, 3)] + v[(4, 4)] + v[(5, 5)])
                    + self.w_diff * (v[(0, 0)] + v[(1, 1)] - 2.0 * v[(0, 1)])
            }
        }
    }
}

/// Round-off components (cos 90° = 6e-17) set to zero.
fn snap(v: Vector3<f64>) -> Vector3<f64> {
    // NOTE: 1e-12 is far below any axis a fixture can be set to.
    v.map(|x| if x.abs() < 1e-12 { 0.0 } else { x })
}

/// The fixture families and the candidate axes (module docs).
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
        for o in &ors {
            out.push(Candidate {
                name: o.name.clone(),
                fixture: fi,
                axis: o.axis_g,
                through: o.through_g_m,
                in_session: true,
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

/// Chooses orientations and repeats for `budget` body readings (default: the
/// session's), minimising φ (module docs).
pub fn design(session: &Session, m: &Measurement, opts: &DesignOptions) -> Result<Design, DesignError> {
    let path = session.path.display().to_string();
    let budget = opts.budget_readings;
    for (flag, t) in [
        ("--poi", opts.poi_tolerance_kg_m2),
        ("--ixx-iyy", opts.ixx_minus_iyy_tolerance_kg_m2),
    ] {
        if !(t.is_finite() && t > 0.0) {
            return Err(DesignError::Tolerance { flag, value: t });
        }
    }
    let body: Vec<&crate::measure::pendulum::SetStats> =
        session.orientations.iter().map(|o| &session.sets[&o.name]).collect();
    let budget = budget.unwrap_or_else(|| body.iter().map(|s| s.n).sum());
    let need = 6 * MIN_REPEATS;
    if budget < need {
        return Err(DesignError::Budget { path, budget, need });
    }
    // NOTE: σ of one reading pooled over the body sets, floored at the timer's u —
    // the same floor the session reader puts on u(T̄) (pendulum.rs).
    let pooled = (body.iter().map(|s| s.std_s.powi(2)).sum::<f64>() / body.len().max(1) as f64).sqrt();
    let sigma_s = pooled.max(session.timer_u_s);
    // The measured (not fused) tensor and the session's mass and CoM.
    let e: [f64; 6] = match &m.prior {
        Some(p) => std::array::from_fn(|i| p.rows[i].measured),
        None => m.tensor,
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
    let model = Model {
        k: m.stiffness_nm_per_rad.value,
        j: tensor_from_elements(&e),
        mass: session.mass_kg,
        com: session.com.value_g_m,
        setup: m.setups.iter().map(|(_, u)| u.value).collect(),
        tare_t,
        shared_cov,
        sigma_s,
        w_poi: opts.poi_tolerance_kg_m2.powi(-2),
        w_diff: opts.ixx_minus_iyy_tolerance_kg_m2.powi(-2),
    };
    let cands = candidates(session);
    let current = scaled_current(session, &cands, budget);
    let current_v = model
        .covariance(&cands, &current)
        .ok_or(DesignError::Singular { path: path.clone() })?;
    // Greedy: the session's axes at the minimum, then the best reading at a time.
    let mut n: Vec<usize> = cands
        .iter()
        .map(|c| if c.in_session { MIN_REPEATS } else { 0 })
        .collect();
    let mut used: usize = n.iter().sum();
    if used > budget {
        // More session axes than the budget holds at the minimum: start from the
        // session's design scaled, the exchange below still improves it.
        n = current.clone();
        used = n.iter().sum();
    }
    let mut phi = model.objective(&cands, &n);
    while used < budget {
        let left = budget - used;
        let mut best: Option<(usize, usize, f64)> = None;
        for c in 0..cands.len() {
            let cost = if n[c] > 0 { 1 } else { MIN_REPEATS };
            if cost > left {
                continue;
            }
            let mut t = n.clone();
            t[c] += cost;
            let gain = (phi - model.objective(&cands, &t)) / cost as f64;
            if best.is_none_or(|(_, _, g)| gain > g) {
                best = Some((c, cost, gain));
            }
        }
        let Some((c, cost, _)) = best else { break };
        n[c] += cost;
        used += cost;
        phi = model.objective(&cands, &n);
    }
    // Exchange: move one reading (or a whole minimal orientation) elsewhere.
    for _ in 0..MAX_EXCHANGES {
        let mut best: Option<(Vec<usize>, f64)> = None;
        for i in (0..cands.len()).filter(|&i| n[i] > 0) {
            let freed = if n[i] > MIN_REPEATS { 1 } else { n[i] };
            for j in (0..cands.len()).filter(|&j| j != i) {
                if n[j] == 0 && freed < MIN_REPEATS {
                    continue;
                }
                let mut t = n.clone();
                t[i] -= freed;
                t[j] += freed;
                let p = model.objective(&cands, &t);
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
    let v = model
        .covariance(&cands, &n)
        .ok_or(DesignError::Singular { path: path.clone() })?;
    let predicted_u = ElementU::from_cov(&v);
    let current_u = ElementU::from_cov(&current_v);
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
    let mut summary = vec![format!(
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
    )];
    let (pe, ce) = (predicted_u.elements(), current_u.elements());
    for i in 3..6 {
        summary.push(format!(
            "u({}) from {:.2e} to {:.2e} kg·m²",
            ELEMENT_NAMES[i], ce[i], pe[i]
        ));
    }
    summary.push(format!(
        "u(Ixx − Iyy) from {:.2e} to {:.2e} kg·m²",
        current_u.ixx_minus_iyy, predicted_u.ixx_minus_iyy
    ));
    Ok(Design {
        orientations,
        predicted_u,
        current_u,
        readings: n.iter().sum(),
        sigma_s,
        summary,
    })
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
    use crate::measure::session::LoadOptions;
    use crate::measure::synth::{Truth, WriteOptions};
    use crate::measure::{MeasureOptions, measure};
    use crate::montecarlo::run_rng;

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
