//! The session's table, fixtures and orientations: the timer, the stiffness (given or
//! calibrated), the instruments, the fixtures' tare sets and each orientation's axis.

use super::*;

/// `[table]`: the timer uncertainty, the stiffness (given or calibrated) and the
/// optional plausible period range.
pub(super) fn check_table(t: &TableSpec, path: &Path) -> Result<Stiffness, SessionError> {
    check_timer(t.timer_u_s, path)?;
    let stiffness = match (&t.calibration, t.stiffness_nm_per_rad) {
        (Some(_), Some(_)) => {
            return Err(key_err(
                path,
                "table.stiffness_nm_per_rad",
                t.stiffness_nm_per_rad.map_or(String::new(), crate::format::value_text),
                "give either a stiffness or a [table.calibration], not both",
            ));
        }
        (None, None) => {
            return Err(key_err(
                path,
                "table",
                "(no stiffness)".into(),
                "missing `stiffness_nm_per_rad` (with `stiffness_u`) or a [table.calibration] section",
            ));
        }
        (None, Some(k)) => given_stiffness(k, t.stiffness_u, path)?,
        (Some(c), None) => calibrated_stiffness(c, path)?,
    };
    if let Some([lo, hi]) = t.period_range_s
        && !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi)
    {
        return Err(key_err(
            path,
            "table.period_range_s",
            format!("[{lo}, {hi}]"),
            "must be [min, max] with 0 ≤ min < max",
        ));
    }
    Ok(stiffness)
}

/// The instrument ids and the certificate; `certificate_due` a date `YYYY-MM-DD`.
pub(super) fn check_instruments(t: &TableSpec, path: &Path) -> Result<Instruments, SessionError> {
    const KEY: &str = "table.calibration.certificate_due";
    let cal = t.calibration.as_ref();
    let due = match cal.and_then(|c| c.certificate_due.as_ref()) {
        None => None,
        Some(toml::Value::String(text)) => Some(
            text.parse()
                .map_err(|e: crate::date::DateError| key_err(path, KEY, format!("\"{text}\""), &e.problem()))?,
        ),
        // NOTE: an unquoted TOML date (`certificate_due = 2027-03-01`) is read by its
        // text; a time of day or an offset makes it no plain date.
        Some(toml::Value::Datetime(dt)) => Some(
            dt.to_string()
                .parse()
                .map_err(|e: crate::date::DateError| key_err(path, KEY, dt.to_string(), &e.problem()))?,
        ),
        Some(other) => return Err(key_err(path, KEY, other.to_string(), "must be a date YYYY-MM-DD")),
    };
    Ok(Instruments {
        pendulum_id: t.pendulum_id.clone(),
        timer_id: t.timer_id.clone(),
        certificate: cal.and_then(|c| c.certificate.clone()),
        certificate_due: due,
    })
}

/// `table.timer_u_s`: a positive number of seconds, and not milliseconds.
pub(super) fn check_timer(timer_u_s: f64, path: &Path) -> Result<(), SessionError> {
    // NOTE: no timer is perfect, and the timer's u floors every set's u and scales the
    // missed-crossing check of timestamp fits: zero would switch both off.
    if !(timer_u_s.is_finite() && timer_u_s > 0.0) {
        return Err(key_err(
            path,
            "table.timer_u_s",
            crate::format::value_text(timer_u_s),
            "must be a positive number of seconds (no timer is perfect: a photogate reads to ~1e-4 s)",
        ));
    }
    // NOTE: a stopwatch or photogate reads a ~1 s period to well under 0.1 s; more
    // is a unit mistake (ms for s) that would swamp every other input.
    if timer_u_s > 0.1 {
        return Err(key_err(
            path,
            "table.timer_u_s",
            crate::format::value_text(timer_u_s),
            "is above 0.1 s: the unit is seconds (a period reading's standard uncertainty)",
        ));
    }
    Ok(())
}

/// `table.stiffness_nm_per_rad` with `table.stiffness_u`.
pub(super) fn given_stiffness(k: f64, u: Option<f64>, path: &Path) -> Result<Stiffness, SessionError> {
    let u = u.ok_or_else(|| {
        key_err(
            path,
            "table.stiffness_u",
            "(missing)".into(),
            "a given stiffness needs its standard uncertainty",
        )
    })?;
    if !(k.is_finite() && k > 0.0) {
        return Err(key_err(
            path,
            "table.stiffness_nm_per_rad",
            crate::format::value_text(k),
            "must be a positive number",
        ));
    }
    if !(u.is_finite() && u >= 0.0) {
        return Err(key_err(
            path,
            "table.stiffness_u",
            crate::format::value_text(u),
            "must be a non-negative number",
        ));
    }
    check_relative_u(u, k, "table.stiffness_u", path)?;
    Ok(Stiffness::Given { k_nm_per_rad: k, u })
}

/// A period set's name as the CSV's `set` column can hold it: not empty, no space at
/// either end (a CSV reader trims it), not starting with `#` (the row would be a
/// comment), and no comma, quote or line break (the cell would need quoting).
pub(super) fn check_set_name(name: &str, key: &str, path: &Path) -> Result<(), SessionError> {
    let problem = if name.is_empty() {
        "is empty: a period set needs a name"
    } else if name.trim() != name {
        "starts or ends with a space, which the periods file's `set` cell cannot keep: remove it"
    } else if name.starts_with('#') {
        "starts with `#`, which makes every row of that set a comment in the periods file"
    } else if name.contains([',', '"', '\n', '\r', ';', '\t']) {
        "contains a comma, semicolon, tab, quote or line break, which a periods file cell cannot hold unquoted"
    } else {
        return Ok(());
    };
    Err(key_err(path, key, format!("\"{name}\""), problem))
}

/// `[table.calibration]`: the certified body and its two period sets.
pub(super) fn calibrated_stiffness(c: &CalibrationSpec, path: &Path) -> Result<Stiffness, SessionError> {
    if !(c.inertia_kg_m2.is_finite() && c.inertia_kg_m2 > 0.0) {
        return Err(key_err(
            path,
            "table.calibration.inertia_kg_m2",
            crate::format::value_text(c.inertia_kg_m2),
            "must be a positive number",
        ));
    }
    if !(c.inertia_u_kg_m2.is_finite() && c.inertia_u_kg_m2 >= 0.0) {
        return Err(key_err(
            path,
            "table.calibration.inertia_u_kg_m2",
            crate::format::value_text(c.inertia_u_kg_m2),
            "must be a non-negative number",
        ));
    }
    check_relative_u(
        c.inertia_u_kg_m2,
        c.inertia_kg_m2,
        "table.calibration.inertia_u_kg_m2",
        path,
    )?;
    check_set_name(&c.empty_set, "table.calibration.empty_set", path)?;
    check_set_name(&c.loaded_set, "table.calibration.loaded_set", path)?;
    Ok(Stiffness::Calibrated {
        inertia_kg_m2: c.inertia_kg_m2,
        inertia_u_kg_m2: c.inertia_u_kg_m2,
        empty_set: c.empty_set.clone(),
        loaded_set: c.loaded_set.clone(),
    })
}

/// `[[fixture]]`: names unique, and each fixture its own tare set.
pub(super) fn check_fixtures(specs: &[FixtureSpec], path: &Path) -> Result<Vec<Fixture>, SessionError> {
    let mut names = BTreeSet::new();
    let mut fixtures: Vec<Fixture> = Vec::new();
    for (i, fx) in specs.iter().enumerate() {
        if !names.insert(fx.name.clone()) {
            return Err(key_err(
                path,
                &format!("fixture[{i}].name"),
                format!("\"{}\"", fx.name),
                "duplicate fixture name",
            ));
        }
        check_set_name(&fx.tare_set, &format!("fixture[{i}].tare_set"), path)?;
        // A tare is one fixture swinging alone: another fixture's tare would subtract the
        // wrong inertia from every orientation in this one.
        if let Some(other) = fixtures.iter().find(|f| f.tare_set == fx.tare_set) {
            return Err(key_err(
                path,
                &format!("fixture[{i}].tare_set"),
                format!("\"{}\"", fx.tare_set),
                &format!(
                    "is also the tare of fixture \"{}\": each fixture is tared alone, in a set of its own (a copied line?)",
                    other.name
                ),
            ));
        }
        fixtures.push(Fixture {
            name: fx.name.clone(),
            tare_set: fx.tare_set.clone(),
            axis_u_rad: fx
                .axis_u_deg
                .map(|d| check_axis_u(d, &format!("fixture[{i}].axis_u_deg"), path))
                .transpose()?,
        });
    }
    Ok(fixtures)
}

/// `[[orientation]]`: names unique, fixtures known, at least one (fewer than six
/// independent axes make a partial measurement, src/measure/determined.rs).
pub(super) fn check_orientations(
    specs: &[OrientationSpec],
    fixtures: &[Fixture],
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<Orientation>, SessionError> {
    let mut names = BTreeSet::new();
    let mut orientations = Vec::new();
    for (i, o) in specs.iter().enumerate() {
        if !names.insert(o.name.clone()) {
            return Err(key_err(
                path,
                &format!("orientation[{i}].name"),
                format!("\"{}\"", o.name),
                "duplicate orientation name",
            ));
        }
        check_set_name(&o.name, &format!("orientation[{i}].name"), path)?;
        orientations.push(check_orientation(i, o, fixtures, path, warnings)?);
    }
    if orientations.is_empty() {
        return Err(key_err(
            path,
            "orientation",
            "(none)".into(),
            "at least one [[orientation]] is needed (six independent axes, e.g. x, y, z and three 45° axes, for the full tensor)",
        ));
    }
    Ok(orientations)
}

/// One `[[orientation]]`: its fixture, a non-zero axis (normalised, with a warning
/// when it was not a unit vector) and a finite point of the shaft axis.
pub(super) fn check_orientation(
    i: usize,
    o: &OrientationSpec,
    fixtures: &[Fixture],
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Orientation, SessionError> {
    let fixture = fixtures.iter().position(|fx| fx.name == o.fixture).ok_or_else(|| {
        key_err(
            path,
            &format!("orientation[{i}].fixture"),
            format!("\"{}\"", o.fixture),
            &format!(
                "unknown fixture (known: {})",
                fixtures.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    let a = Vector3::from(o.axis);
    let n = a.norm();
    if !(n.is_finite() && n > 1e-9) {
        return Err(key_err(
            path,
            &format!("orientation[{i}].axis"),
            format!("{:?}", o.axis),
            "must be a non-zero direction",
        ));
    }
    if (n - 1.0).abs() > 1e-6 {
        warnings.push(format!(
            "{}: orientation \"{}\" axis {:?} has length {n:.6}; normalised",
            path.display(),
            o.name,
            o.axis
        ));
    }
    let p = Vector3::from(o.through_m);
    if !p.iter().all(|v| v.is_finite()) {
        return Err(key_err(
            path,
            &format!("orientation[{i}].through_m"),
            format!("{:?}", o.through_m),
            "must be finite",
        ));
    }
    // NOTE: the same 1 m as a CoM: a shaft passing further from G's origin than that
    // is a coordinate in millimetres.
    if p.amax() > MAX_THROUGH_M {
        let hint = crate::units::hint(
            p.as_slice(),
            |v| v.iter().all(|x| x.abs() <= MAX_THROUGH_M),
            "metres",
            &crate::units::LENGTH_MISTAKES,
        )
        .unwrap_or_else(|| "the unit is metres".into());
        return Err(key_err(
            path,
            &format!("orientation[{i}].through_m"),
            format!("{:?}", o.through_m),
            &format!("is more than {MAX_THROUGH_M} m from G's origin: {hint}"),
        ));
    }
    let axis_u_rad = match o.axis_u_deg {
        Some(d) => Some(check_axis_u(d, &format!("orientation[{i}].axis_u_deg"), path)?),
        None => fixtures[fixture].axis_u_rad,
    };
    Ok(Orientation {
        name: o.name.clone(),
        fixture,
        axis_g: a / n,
        through_g_m: p,
        axis_u_rad,
    })
}

/// Largest distance of a shaft's point `through_m` from G's origin (m).
pub const MAX_THROUGH_M: f64 = 1.0;

/// Largest axis-direction uncertainty a session may state, degrees.
// NOTE: fixtures hold the shaft axis to 0.1–0.3°; at 2° the neglected second-order
// term of a tilt a, a²·(I_⊥ − I_u), reaches a tenth of the first-order one on the
// example's 45° axes, and the linear (GUM) propagation stops being a fair summary.
pub const MAX_AXIS_U_DEG: f64 = 2.0;

/// An `axis_u_deg` value in (0, [`MAX_AXIS_U_DEG`]], returned in radians.
pub(super) fn check_axis_u(deg: f64, key: &str, path: &Path) -> Result<f64, SessionError> {
    if !(deg.is_finite() && deg > 0.0) {
        return Err(key_err(
            path,
            key,
            crate::format::value_text(deg),
            "must be a positive number of degrees (no fixture holds the shaft axis perfectly; 0.1–0.3° is typical)",
        ));
    }
    if deg > MAX_AXIS_U_DEG {
        return Err(key_err(
            path,
            key,
            crate::format::value_text(deg),
            &format!(
                "is above {MAX_AXIS_U_DEG}°: the linear propagation of a tilt is no longer valid there (the unit is degrees; a fixture holds the axis to 0.1–0.3°)"
            ),
        ));
    }
    Ok(deg.to_radians())
}
