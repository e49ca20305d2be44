//! The session's mass and centre of mass (given, or from load cells), with the range
//! checks of their uncertainties.

use super::*;

/// The payload mass and its standard uncertainty (kg).
#[derive(Debug, Clone, Copy)]
pub(super) struct Mass {
    pub(super) value_kg: f64,
    pub(super) u_kg: f64,
}

/// `[mass]` and `[com]` or `[com_load_cells]` (whose readings give the mass too when
/// `[mass]` is absent).
pub(super) fn check_mass_and_com(
    f: &File,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<(Mass, ComInput), SessionError> {
    let mut mass = match &f.mass {
        Some(m) => check_mass(m, path)?,
        None => Mass {
            value_kg: f64::NAN,
            u_kg: f64::NAN,
        },
    };
    let com = match (&f.com, &f.com_load_cells) {
        (Some(_), Some(_)) => {
            return Err(key_err(
                path,
                "com_load_cells",
                "(section)".into(),
                "give either [com] or [com_load_cells], not both",
            ));
        }
        (None, None) => {
            return Err(key_err(
                path,
                "com",
                "(missing)".into(),
                "the CoM is needed: give [com] or [com_load_cells]",
            ));
        }
        (Some(c), None) => check_com(c, path)?,
        (None, Some(lc)) => {
            let (com, cells_mass) = com_of_load_cells(lc, path, warnings)?;
            if f.mass.is_none() {
                mass = cells_mass;
            }
            com
        }
    };
    if !mass.value_kg.is_finite() {
        return Err(key_err(
            path,
            "mass",
            "(missing)".into(),
            "give [mass] value_kg and u_kg (or load-cell readings)",
        ));
    }
    Ok((mass, com))
}

/// Heaviest payload a session may give (kg): [`crate::units::MAX_PAYLOAD_MASS_KG`].
pub(super) const MAX_MASS_KG: f64 = crate::units::MAX_PAYLOAD_MASS_KG;

/// `[mass]`: a positive value up to [`MAX_MASS_KG`] with a non-negative uncertainty.
pub(super) fn check_mass(m: &MassSpec, path: &Path) -> Result<Mass, SessionError> {
    if !(m.value_kg.is_finite() && m.value_kg > 0.0) {
        return Err(key_err(
            path,
            "mass.value_kg",
            crate::format::value_text(m.value_kg),
            "must be a positive number",
        ));
    }
    if m.value_kg > MAX_MASS_KG {
        let at_most = |v: &[f64]| v[0] <= MAX_MASS_KG;
        let why = crate::units::hint(&[m.value_kg], at_most, "kilograms", &crate::units::MASS_MISTAKES)
            .unwrap_or_else(|| "check its unit".into());
        return Err(key_err(
            path,
            "mass.value_kg",
            crate::format::value_text(m.value_kg),
            &format!("must be at most {MAX_MASS_KG} kg: {why}"),
        ));
    }
    if !(m.u_kg.is_finite() && m.u_kg >= 0.0) {
        return Err(key_err(
            path,
            "mass.u_kg",
            crate::format::value_text(m.u_kg),
            "must be a non-negative number",
        ));
    }
    check_relative_u(m.u_kg, m.value_kg, "mass.u_kg", path)?;
    Ok(Mass {
        value_kg: m.value_kg,
        u_kg: m.u_kg,
    })
}

/// Largest standard uncertainty of a CoM coordinate (m).
// NOTE: at 10 mm the dropped second-order term m·u² of a 3.4 kg payload is 3.4e-4
// kg·m², 3 % of its MOIs and a hundred times its POI tolerance: past that the linear
// propagation (and the measurement) means nothing.
pub const MAX_COM_U_M: f64 = 0.01;

/// Largest relative standard uncertainty of the mass, the stiffness and the
/// calibration body's MOI.
// NOTE: a lab knows each to well under 1 %; at 10 % the linear propagation of the
// ratios k·T² and m·d² is off by ~1 % of the u itself, and the number is a unit slip.
pub const MAX_RELATIVE_U: f64 = 0.1;

/// Refuses a standard uncertainty `u` above [`MAX_RELATIVE_U`] of its `value`.
pub(super) fn check_relative_u(u: f64, value: f64, key: &str, path: &Path) -> Result<(), SessionError> {
    if u > MAX_RELATIVE_U * value.abs() {
        return Err(key_err(
            path,
            key,
            crate::format::value_text(u),
            &format!(
                "is more than {:.0} % of its value {} (limit {}): a standard uncertainty, in the value's unit",
                MAX_RELATIVE_U * 100.0,
                crate::format::value_text(value),
                crate::format::value_text(MAX_RELATIVE_U * value.abs())
            ),
        ));
    }
    Ok(())
}

/// `[com]`: a finite CoM in metres with independent standard uncertainties.
pub(super) fn check_com(c: &ComSpec, path: &Path) -> Result<ComInput, SessionError> {
    for k in 0..3 {
        if !c.value_m[k].is_finite() {
            return Err(key_err(
                path,
                "com.value_m",
                format!("{:?}", c.value_m),
                "must be finite",
            ));
        }
        // NOTE: a small payload's CoM is within centimetres of G's origin;
        // a metre is a unit mistake (mm for m).
        if c.value_m[k].abs() > 1.0 {
            let within = |v: &[f64]| v.iter().all(|x| x.abs() <= 1.0);
            let hint = crate::units::hint(&c.value_m, within, "metres", &crate::units::LENGTH_MISTAKES)
                .unwrap_or_else(|| "the unit is metres".into());
            return Err(key_err(
                path,
                "com.value_m",
                format!("{:?}", c.value_m),
                &format!("is more than 1 m from the origin: {hint}"),
            ));
        }
        if !(c.u_m[k].is_finite() && c.u_m[k] >= 0.0) {
            return Err(key_err(path, "com.u_m", format!("{:?}", c.u_m), "must be non-negative"));
        }
        if c.u_m[k] > MAX_COM_U_M {
            return Err(key_err(
                path,
                "com.u_m",
                format!("{:?}", c.u_m),
                &format!(
                    "is above {} m: the parallel-axis correction m·d² is quadratic in the CoM and its linear propagation drops an m·u² term that large (the unit is metres; a CoM table reads to ~0.1 mm)",
                    MAX_COM_U_M
                ),
            ));
        }
    }
    let u = Vector3::from(c.u_m);
    Ok(ComInput {
        value_g_m: Vector3::from(c.value_m),
        covariance_m2: Matrix3::from_diagonal(&u.component_mul(&u)),
        source: "[com]".into(),
    })
}

/// `[com_load_cells]`: the CoM and the mass from the load-cell readings.
pub(super) fn com_of_load_cells(
    lc: &LoadCellSpec,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<(ComInput, Mass), SessionError> {
    let r = com_from_load_cells(lc).map_err(|e| key_err(path, "com_load_cells", "(section)".into(), &e.to_string()))?;
    warnings.extend(r.warnings.iter().map(|w| format!("{}: {w}", path.display())));
    let com = ComInput {
        value_g_m: r.com_g_m,
        covariance_m2: r.covariance_m2,
        source: "[com_load_cells]".into(),
    };
    let mass = Mass {
        value_kg: r.mass_kg,
        u_kg: r.mass_u_kg,
    };
    Ok((com, mass))
}
