//! The Monte Carlo check of a balance design: the unbalanced payload, the measurement
//! floor and every candidate through the coning simulation with the *measured*
//! dispersion model (docs/scenarios.md, 05), all with the same seed so differences between them
//! are the design, not the noise.
//!
//! Common random numbers: run i of every study draws from the streams of (seed, i)
//! ([`crate::random::run_rng`], rejected mass-property draws from their own
//! [`crate::random::retry_rng`]), the rate, pointing and velocity dispersions are the
//! hardware's, and the mass-property deviation is the symmetric square root of each
//! study's covariance times the same normal draws. So run i of the floor and run i of a
//! candidate see the same dispersed conditions except the mass properties under study,
//! and [`FloorComparison`] takes their difference run by run.

use crate::balance::hardware::Hardware;
use crate::dynamics::RunSettings;
use crate::mass_properties::Estimate;
use crate::montecarlo::dispersion::{DispersionModel, MassModel, MeasuredMassProperties};
use crate::montecarlo::{Study, StudyStats};
use crate::stats::{Level, Paired, paired};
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
            .map(|s| crate::check::verdict::study(&hw.requirements, &s).passes)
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

/// The measurement floor against the recommended candidate, κ_max at the requirement
/// level, paired run by run (common random numbers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorComparison {
    /// `a` the floor, `b` the recommended candidate, `difference` recommended − floor.
    pub coning: Paired,
}

impl FloorComparison {
    /// Pairs the floor's per-run values with the candidate's (same runs, same seed).
    pub fn new(floor: &RunValues, recommended: &RunValues, level: Level, seed: u64) -> Self {
        let k = |v: &RunValues| v.iter().map(|x| x.0).collect::<Vec<f64>>();
        Self {
            coning: paired(&k(floor), &k(recommended), level, seed),
        }
    }

    /// Whether the recommendation's κ is below the floor's.
    pub fn below_floor(&self) -> bool {
        self.coning.b.value < self.coning.a.value
    }

    /// Why the recommendation appears to beat the floor, when it does; `None` when it
    /// does not. Every output that states the floor says this.
    pub fn explanation(&self) -> Option<String> {
        if !self.below_floor() {
            return None;
        }
        let d = &self.coning.difference;
        let ci = crate::format::interval(&d.ci95);
        Some(if self.coning.agree() {
            format!(
                "the recommendation is below the floor by {}° (paired 95 % CI {ci}°): within the Monte Carlo \
                 noise of the paired runs, so statistically the two are the same",
                crate::format::sig(-d.value, 2)
            )
        } else {
            format!(
                "the recommendation is below the floor by {}° (paired 95 % CI {ci}°, beyond the Monte Carlo noise): \
                 the floor corrects POIs and CoM exactly at the continuous optimum's moments, and a candidate \
                 with other moments (another inertia ratio) can cone less",
                crate::format::sig(-d.value, 2)
            )
        })
    }

    /// One line for the terminal and the report: floor, recommended and their paired
    /// difference at the level, each with its 95 % CI.
    pub fn describe(&self) -> String {
        let p = &self.coning;
        let f = |e: &crate::stats::Estimated| {
            format!(
                "{}° {}",
                crate::format::sig(e.value, 3),
                crate::format::interval(&e.ci95)
            )
        };
        format!(
            "κ at {} on common random numbers ({} paired runs, 95 % CIs): floor {}, recommended {}, \
             recommended − floor {}{}",
            p.level.label(),
            p.runs,
            f(&p.a),
            f(&p.b),
            if p.difference.value > 0.0 { "+" } else { "" },
            f(&p.difference)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mass_properties::Covariance;
    use crate::measure::session::{LoadOptions, Session};
    use crate::measure::{MeasureOptions, measure};
    use std::path::Path;

    fn example() -> (Hardware, Estimate) {
        let hw = Hardware::load(Path::new("data/example/payload.toml")).unwrap();
        let s = Session::load(Path::new("data/example/session.toml"), &LoadOptions::default()).unwrap();
        let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
        (hw, m.estimate())
    }

    /// Another payload state: POIs zeroed, Izz scaled by `izz`, the covariance by
    /// `scale` — as a candidate's prediction differs from the floor's.
    fn other(est: &Estimate, izz: f64, scale: f64) -> Estimate {
        let mut e = est.clone();
        let mut el = e.value.elements();
        el[2] *= izz;
        el[3..].fill(0.0);
        e.value.tensor_kg_m2 = crate::inertia::tensor_from_elements(&el);
        e.covariance = Covariance(est.covariance.0 * scale);
        e
    }

    /// Run i of two studies sees the same dispersed conditions except the mass
    /// properties: identical initial rates, attitude and velocity, and mass-property
    /// deviations from the same normal draws through each study's own covariance —
    /// also when one study rejects draws and the other does not.
    #[test]
    fn paired_runs_share_their_dispersions() {
        let (hw, est) = example();
        let f = study_for(&hw, &est).unwrap();
        let c = study_for(&hw, &other(&est, 1.01, 1.05 * 1.05)).unwrap();
        // So wide that Izz often exceeds Ixx + Iyy: many rejections.
        let mut wide = other(&est, 1.01, 1.0);
        wide.covariance.0[(2, 2)] = (0.01f64).powi(2);
        let w = study_for(&hw, &wide).unwrap();
        let dev = |st: &Study, i: u64| {
            let r = st.inputs(3, i);
            let mean = match &st.dispersion.mass {
                crate::montecarlo::MassModel::Measured(m) => crate::inertia::tensor_from_elements(&[
                    m.mean[0], m.mean[1], m.mean[2], m.mean[3], m.mean[4], m.mean[5],
                ]),
                _ => unreachable!(),
            };
            (r, r.tensor_g_kg_m2 - mean)
        };
        let mut rejected = 0;
        for i in 0..500 {
            let ((rf, df), (rc, dc), (rw, _)) = (dev(&f, i), dev(&c, i), dev(&w, i));
            assert_eq!(rf.init, rc.init, "run {i}");
            assert_eq!(rf.init, rw.init, "run {i} (rejections {})", rw.rejections);
            rejected += rw.rejections;
            // A covariance 1.05² wider: the same deviation, 1.05 times larger.
            assert!((dc - df * 1.05).norm() <= 1e-9 * df.norm(), "run {i}: {df} vs {dc}");
        }
        assert!(rejected > 50, "the wide study rejected only {rejected} draws");
    }

    /// A covariance too wide for the tensor (Izz's u so large that it often exceeds
    /// Ixx + Iyy) fails the `rejected_draws` row; one so wide that no draw is physical
    /// gives every run NaN angles, never the mean tensor's.
    #[test]
    fn a_covariance_too_wide_for_the_tensor_fails_instead_of_falling_back() {
        let (hw, est) = example();
        let mut wide = other(&est, 1.0, 1.0);
        wide.covariance.0[(2, 2)] = 0.01f64.powi(2);
        let (stats, _) = check_values(&hw, &wide, 200, 5).unwrap();
        assert!(stats.rejected_share() > 0.1, "{}", stats.rejected_share());
        let v = crate::check::verdict::study(&hw.requirements, &stats);
        assert!(
            !v.passes
                && v.row(crate::check::verdict::RowKey::RejectedDraws)
                    .is_some_and(|r| !r.passes)
        );
        assert_eq!(stats.non_finite_runs, 0, "a wide but possible covariance still samples");
        let mut absurd = wide.clone();
        absurd.covariance.0[(2, 2)] = 1e12;
        let (stats, values) = check_values(&hw, &absurd, 20, 5).unwrap();
        assert_eq!(stats.non_finite_runs, 20);
        assert!(values.iter().all(|(k, b)| k.is_nan() && b.is_nan()));
        assert!(!crate::check::verdict::study(&hw.requirements, &stats).passes);
        // The untouched estimate rejects nothing and passes this row.
        let (stats, _) = check_values(&hw, &est, 50, 5).unwrap();
        assert_eq!(stats.rejections, 0);
    }

    /// With identical mass properties the floor and a candidate are the same study:
    /// identical statistics, and a paired difference of exactly zero.
    #[test]
    fn identical_mass_properties_give_identical_statistics() {
        let (hw, est) = example();
        let (sa, va) = check_values(&hw, &est, 300, 11).unwrap();
        let (sb, vb) = check_values(&hw, &est.clone(), 300, 11).unwrap();
        assert_eq!(sa, sb);
        assert_eq!(va, vb);
        let p = FloorComparison::new(&va, &vb, hw.requirements.level, 11);
        assert_eq!(p.coning.difference.value, 0.0);
        assert_eq!(p.coning.difference.ci95.lo, Some(0.0));
        assert_eq!(p.coning.difference.ci95.hi, Some(0.0));
        assert!(p.coning.agree() && p.explanation().is_none());
        // A floor-like state against a candidate-like one (Izz 1 % up, covariance 5 %
        // wider): the paired interval of the difference is much narrower than either
        // study's own, because the runs share their dispersions.
        let (_, vf) = check_values(&hw, &other(&est, 1.0, 1.0), 300, 11).unwrap();
        let (_, vc) = check_values(&hw, &other(&est, 1.01, 1.05 * 1.05), 300, 11).unwrap();
        let p = FloorComparison::new(&vf, &vc, hw.requirements.level, 11);
        eprintln!("{}", p.describe());
        let width = |e: &crate::stats::Estimated| e.ci95.hi.unwrap() - e.ci95.lo.unwrap();
        assert!(width(&p.coning.difference) < 0.5 * width(&p.coning.a), "{:?}", p.coning);
    }
}
