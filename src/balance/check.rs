//! The Monte Carlo check of a balance design: the unbalanced payload, the measurement
//! floor and every candidate through the coning simulation with the *measured*
//! dispersion model (docs/scenarios.md, 05), all with the same seed so differences between them
//! are the design, not the noise.

use super::hardware::Hardware;
use crate::dynamics::RunSettings;
use crate::mass_properties::Estimate;
use crate::montecarlo::dispersion::{DispersionModel, MassModel, MeasuredMassProperties};
use crate::montecarlo::{Study, StudyStats};
use nalgebra::{SMatrix, SVector, Vector3};

/// The study that draws mass properties from `est` (its tensor and mass, with their
/// covariance) and every other input from the hardware's dispersions.
pub fn study_for(hw: &Hardware, est: &Estimate) -> Result<Study, String> {
    if !est.is_finite() {
        return Err("the mass properties or their covariance are not finite (an uncertainty overflowed)".into());
    }
    let entries = est.value.to_entries();
    // The first seven entries: the six tensor elements, then the mass.
    let m7 = SVector::<f64, 7>::from_fn(|i, _| entries[i]);
    let c7: SMatrix<f64, 7, 7> = est.covariance.0.fixed_view::<7, 7>(0, 0).into_owned();
    let measured = MeasuredMassProperties::from_full(m7, c7).map_err(|e| e.to_string())?;
    let d = &hw.dispersion;
    Ok(Study {
        dispersion: DispersionModel {
            mass: MassModel::Measured(Box::new(measured)),
            rates: d.rates.clone(),
            pointing: d.pointing.clone(),
            velocity: d.velocity.clone(),
            rc_std: d.rc_std,
            uf: d.uf,
            omega_g0_rad_s: Vector3::new(0.0, 0.0, 2.0 * std::f64::consts::PI * hw.ejection.spin_hz)
                + Vector3::from(hw.ejection.omega_g_extra_rad_s),
            speed_m_s: hw.ejection.speed_m_s,
            position_i_m: Vector3::from(hw.ejection.position_i_m),
        },
        settings: RunSettings {
            t_final_s: hw.simulation.t_final_s,
            dt_s: hw.simulation.dt_s,
            method: hw.simulation.integrator,
        },
        model: hw.simulation.model,
        b_field_i: Vector3::from(hw.ejection.b_field_i).normalize(),
        beta_axis: hw.ejection.beta_axis,
        attitude_init: hw.ejection.attitude_init,
    })
}

/// Per-run (κ_max, β_max) in degrees.
pub type RunValues = Vec<(f64, f64)>;

/// Runs the check study of `hw` for `est`: statistics and per-run values.
pub fn check_values(hw: &Hardware, est: &Estimate, runs: u64, seed: u64) -> Result<(StudyStats, RunValues), String> {
    let st = study_for(hw, est)?;
    let rec = st.run_range(seed, 0..runs, &|_| {});
    Ok((
        StudyStats::from_records(&rec),
        rec.iter().map(|r| (r.kappa_max_deg, r.beta_max_deg)).collect(),
    ))
}

/// Runs the check study of `hw` for `est`.
pub fn check(hw: &Hardware, est: &Estimate, runs: u64, seed: u64) -> Result<StudyStats, String> {
    check_values(hw, est, runs, seed).map(|r| r.0)
}

/// The largest factor f ≤ 1 by which the measurement's standard uncertainties would
/// have to shrink for the floor study (perfect correction) to pass, by bisection on
/// the covariance scale (f² Σ); `None` if even f = 1/64 fails.
pub fn required_uncertainty_factor(hw: &Hardware, est: &Estimate, runs: u64, seed: u64) -> Option<f64> {
    let ok = |f: f64| {
        let scaled = Estimate {
            value: est.value,
            covariance: crate::mass_properties::Covariance(est.covariance.0 * (f * f)),
        };
        check(hw, &scaled, runs, seed)
            .map(|s| crate::verdict::study(&hw.requirements, &s).passes)
            .unwrap_or(false)
    };
    let (mut lo, mut hi) = (1.0 / 64.0, 1.0);
    if !ok(lo) {
        return None;
    }
    if ok(hi) {
        return Some(1.0);
    }
    // NOTE: 7 halvings give f to 1 % of its range: enough for "measure N× better".
    for _ in 0..7 {
        let mid = (lo * hi).sqrt();
        if ok(mid) { lo = mid } else { hi = mid }
    }
    Some(lo)
}
