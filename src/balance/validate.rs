//! The ranges of a payload file's `[targets]` and `[check]` (docs/balancing.md,
//! "Inputs"): each value refused outside them, naming the key and the unit.

use super::hardware::{Check, Targets};
use crate::measure::session::SessionError;

/// A file's key error: the key, its value, what is wrong.
pub(super) type KeyError<'a> = dyn Fn(&str, String, &str) -> SessionError + 'a;

/// The `[targets]` table's ranges: tolerances and budgets positive, costs non-negative.
pub(super) fn targets(t: &Targets, key: &KeyError) -> Result<(), SessionError> {
    for (k, v) in [
        ("targets.com_xy_m", t.com_xy_m),
        ("targets.poi_kg_m2", t.poi_kg_m2),
        ("targets.ixx_minus_iyy_kg_m2", t.ixx_minus_iyy_kg_m2),
        ("targets.max_added_mass_kg", t.max_added_mass_kg),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(key(k, crate::format::value_text(v), "must be a positive number"));
        }
    }
    if let Some(z) = t.com_z_m
        && !(z.is_finite() && z > 0.0)
    {
        return Err(key(
            "targets.com_z_m",
            crate::format::value_text(z),
            "must be a positive number",
        ));
    }
    // NOTE: floors of 1 nm and 1e-12 kg·m², far below what a mass-properties measurement
    // resolves (the example's CoM is ±50 µm): residuals are divided by their tolerance and squared,
    // so a tolerance of 1e-300 overflowed the objective (the QP stopped with
    // `NumericalError`), and the search's linear model is meaningless long before.
    for (k, v, floor, unit) in [
        ("targets.com_xy_m", Some(t.com_xy_m), 1e-9, "m"),
        ("targets.com_z_m", t.com_z_m, 1e-9, "m"),
        ("targets.poi_kg_m2", Some(t.poi_kg_m2), 1e-12, "kg·m²"),
        (
            "targets.ixx_minus_iyy_kg_m2",
            Some(t.ixx_minus_iyy_kg_m2),
            1e-12,
            "kg·m²",
        ),
    ] {
        if let Some(v) = v.filter(|&v| v < floor) {
            return Err(key(
                k,
                crate::format::value_text(v),
                &format!("must be at least {floor:e} {unit}: a tolerance finer than any measurement resolves"),
            ));
        }
    }
    // NOTE: ceilings for a small spin-stabilised payload: a CoM tolerance of 5 cm, a POI
    // tolerance of 0.1 kg·m² or an Ixx − Iyy tolerance of 1 kg·m² is no balance target
    // (the example's MOIs are 0.01 kg·m²); above them the value is a unit slip.
    for (k, v, ceiling, unit, mistakes) in [
        (
            "targets.com_xy_m",
            Some(t.com_xy_m),
            0.05,
            "metres",
            &crate::units::LENGTH_MISTAKES[..],
        ),
        (
            "targets.com_z_m",
            t.com_z_m,
            0.05,
            "metres",
            &crate::units::LENGTH_MISTAKES[..],
        ),
        ("targets.poi_kg_m2", Some(t.poi_kg_m2), 0.1, "kg·m²", &[][..]),
        (
            "targets.ixx_minus_iyy_kg_m2",
            Some(t.ixx_minus_iyy_kg_m2),
            1.0,
            "kg·m²",
            &[][..],
        ),
    ] {
        if let Some(v) = v.filter(|&v| v > ceiling) {
            let hint = crate::units::hint(&[v], |x| x[0] <= ceiling, unit, mistakes)
                .unwrap_or_else(|| format!("the unit is {unit}"));
            return Err(key(
                k,
                crate::format::value_text(v),
                &format!("is above {ceiling} {unit}, no balance tolerance of a small payload: {hint}"),
            ));
        }
    }
    if !(t.min_inertia_ratio.is_finite() && t.min_inertia_ratio > 0.0) {
        return Err(key(
            "targets.min_inertia_ratio",
            crate::format::value_text(t.min_inertia_ratio),
            "must be positive",
        ));
    }
    // Izz ≤ Ixx + Iyy for every rigid body, so Izz/Ixx ≥ ρ and Izz/Iyy ≥ ρ together give
    // Izz ≤ 2 Izz/ρ: no payload can meet a ratio above 2.
    if t.min_inertia_ratio > 2.0 {
        return Err(key(
            "targets.min_inertia_ratio",
            crate::format::value_text(t.min_inertia_ratio),
            "must be at most 2: no rigid body has both Izz/Ixx and Izz/Iyy above 2 (Izz ≤ Ixx + Iyy)",
        ));
    }
    if !(t.mass_cost_per_kg.is_finite() && t.mass_cost_per_kg >= 0.0) {
        return Err(key(
            "targets.mass_cost_per_kg",
            crate::format::value_text(t.mass_cost_per_kg),
            "must be non-negative",
        ));
    }
    if !(t.change_cost.is_finite() && t.change_cost >= 0.0) {
        return Err(key(
            "targets.change_cost",
            crate::format::value_text(t.change_cost),
            "must be non-negative",
        ));
    }
    Ok(())
}

/// The `[check]` table's ranges: runs, hole position u, the search's node, time and
/// table-memory limits.
pub(super) fn check(c: &Check, key: &KeyError) -> Result<(), SessionError> {
    crate::montecarlo::check_runs(c.runs).map_err(|p| key("check.runs", c.runs.to_string(), &p))?;
    if !(c.hole_position_u_m.is_finite() && c.hole_position_u_m >= 0.0) {
        return Err(key(
            "check.hole_position_u_m",
            crate::format::value_text(c.hole_position_u_m),
            "must be a non-negative number",
        ));
    }
    if c.max_nodes == 0 {
        return Err(key("check.max_nodes", "0".into(), "must be at least 1"));
    }
    // NOTE: at most 10⁹ s (32 years): the deadline is an Instant, which cannot hold
    // an infinite or overflowing span.
    if !(c.max_search_s.is_finite() && (0.0..=1e9).contains(&c.max_search_s)) {
        return Err(key(
            "check.max_search_s",
            crate::format::value_text(c.max_search_s),
            "must be a number of seconds from 0 to 1e9",
        ));
    }
    // NOTE: 1 MB to 10⁶ MB (1 TB): a typo such as 1e20 is refused; a table of more than
    // 2³² tails is never built whatever the limit (its tree indexes them in 32 bits).
    if !(c.max_table_mb.is_finite() && (1.0..=1e6).contains(&c.max_table_mb)) {
        return Err(key(
            "check.max_table_mb",
            crate::format::value_text(c.max_table_mb),
            "must be a number of megabytes from 1 to 1e6",
        ));
    }
    Ok(())
}
