//! The scenario's range checks, section by section, each naming its key and value.

use super::*;

/// A value outside its valid range: its key within the section, the value, the
/// problem. Each section type validates itself once ([`Simulation::check`], …); every
/// file that holds the section (scenario files, payload files) calls that check and
/// prefixes the section's name.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    pub key: String,
    pub value: String,
    pub problem: String,
}

pub(super) fn invalid(key: &str, value: impl std::fmt::Display, problem: &str) -> Invalid {
    Invalid {
        key: key.to_string(),
        value: value.to_string(),
        problem: problem.to_string(),
    }
}

/// `Ok` when `v` is finite and ≥ 0 (or > 0 with `positive`).
pub(super) fn non_negative(key: &str, v: f64, positive: bool) -> Result<(), Invalid> {
    if v.is_finite() && (v > 0.0 || (!positive && v == 0.0)) {
        Ok(())
    } else if positive {
        Err(invalid(key, crate::format::value_text(v), "must be a positive number"))
    } else {
        Err(invalid(
            key,
            crate::format::value_text(v),
            "must be a non-negative number",
        ))
    }
}

pub(super) fn finite3(key: &str, v: &[f64; 3]) -> Result<(), Invalid> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(key, format!("{v:?}"), "every component must be finite"))
    }
}

/// Most steps one run may take.
// NOTE: 1e8 steps keep one core busy for many seconds per run: a typo (dt_s = 1e-9),
// not a study.
pub const MAX_STEPS_PER_RUN: f64 = 1e8;

impl Simulation {
    /// Step and duration positive, at most [`MAX_STEPS_PER_RUN`] steps.
    pub fn check(&self) -> Result<(), Invalid> {
        non_negative("dt_s", self.dt_s, true)?;
        non_negative("t_final_s", self.t_final_s, true)?;
        if self.t_final_s / self.dt_s > MAX_STEPS_PER_RUN {
            return Err(invalid(
                "dt_s",
                crate::format::value_text(self.dt_s),
                &format!(
                    "with t_final_s = {} s that is more than 1e8 steps per run; use a larger step or a shorter run",
                    crate::format::value_text(self.t_final_s)
                ),
            ));
        }
        Ok(())
    }
}

impl Ejection {
    /// Spin rate positive (a spin-stabilised payload), speed non-negative, vectors finite,
    /// B field non-zero.
    pub fn check(&self) -> Result<(), Invalid> {
        non_negative("spin_hz", self.spin_hz, true)?;
        // NOTE: 100 Hz is far above any spin a small payload survives; above it is a
        // unit mistake (rad/s or rpm for Hz).
        if self.spin_hz > 100.0 {
            return Err(invalid(
                "spin_hz",
                crate::format::value_text(self.spin_hz),
                "is above 100 Hz: the unit is Hz (revolutions per second)",
            ));
        }
        non_negative("speed_m_s", self.speed_m_s, false)?;
        finite3("omega_g_extra_rad_s", &self.omega_g_extra_rad_s)?;
        finite3("position_i_m", &self.position_i_m)?;
        finite3("b_field_i", &self.b_field_i)?;
        let bn = Vector3::from(self.b_field_i).norm();
        if !(bn.is_finite() && bn > 0.0) {
            return Err(invalid(
                "b_field_i",
                format!("{:?}", self.b_field_i),
                "must be a non-zero vector",
            ));
        }
        Ok(())
    }
}

impl Dispersion {
    /// Every spread non-negative and finite; the POI rule spelled right.
    pub fn check(&self) -> Result<(), Invalid> {
        if let PoiError::Rule(r) = &self.mass_properties.poi_error
            && r != "derived"
        {
            return Err(invalid(
                "mass_properties.poi_error",
                format!("\"{r}\""),
                "expected a number or \"derived\"",
            ));
        }
        if let PoiError::Value(v) = self.mass_properties.poi_error {
            non_negative("mass_properties.poi_error", v, false)?;
        }
        for (k, v) in [
            ("rc_std", self.rc_std),
            ("uf", self.uf),
            ("mass_properties.moi_error", self.mass_properties.moi_error),
            ("mass_properties.mass_error", self.mass_properties.mass_error),
            ("rates.roll_deg_s", self.rates.roll_deg_s),
            ("rates.transverse_deg_s", self.rates.transverse_deg_s),
            ("rates.pressure_imbalance_psi", self.rates.pressure_imbalance_psi),
            ("rates.tipoff_deg_s", self.rates.tipoff_deg_s),
            ("rates.lever_arm_m", self.rates.lever_arm_m),
            ("rates.piston_area_m2", self.rates.piston_area_m2),
            ("rates.ejection_duration_s", self.rates.ejection_duration_s),
            ("pointing.roll_deg", self.pointing.roll_deg),
            ("pointing.pointing_deg", self.pointing.pointing_deg),
            ("velocity.error", self.velocity.error),
        ] {
            non_negative(k, v, false)?;
        }
        non_negative(
            "rates.main_payload_transverse_moi_kg_m2",
            self.rates.main_payload_transverse_moi_kg_m2,
            true,
        )
    }
}

impl Requirements {
    /// Both limits positive: a negative or zero limit can never pass.
    pub fn check(&self) -> Result<(), Invalid> {
        non_negative("coning_deg", self.coning_deg, true)?;
        non_negative("b_field_deg", self.b_field_deg, true)?;
        // NOTE: angles are at most 180°; a larger limit is a unit mistake.
        for (k, v) in [("coning_deg", self.coning_deg), ("b_field_deg", self.b_field_deg)] {
            if v > 180.0 {
                return Err(invalid(
                    k,
                    crate::format::value_text(v),
                    "is above 180°: the unit is degrees",
                ));
            }
        }
        Ok(())
    }
}

impl StudyDefaults {
    /// Runs within [`crate::montecarlo::check_runs`].
    pub fn check(&self) -> Result<(), Invalid> {
        crate::montecarlo::check_runs(self.runs).map_err(|p| invalid("runs", self.runs, &p))
    }
}
