//! What `verify` says before any χ²: swapped sessions, other payloads, other
//! calibrations or fixtures between the two sessions.

use super::*;

/// What the inputs say before any χ² that does not stop the comparison but changes how
/// to read it: different payloads, calibrations or fixtures between the sessions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputFinding {
    /// `different_payload`, `different_calibration`, `different_fixtures`.
    pub check: &'static str,
    pub message: String,
}

/// How two sessions' calibrations differ, in words (`None`: the same certificate
/// value and uncertainty, or the same given stiffness).
pub(super) fn calibration_difference(b: &Stiffness, a: &Stiffness) -> Option<String> {
    // NOTE: relative 1e-9: a certificate value is copied, not recomputed; any real
    // difference is a different certificate (or a typo in one session).
    let differs = |x: f64, y: f64| (x - y).abs() > 1e-9 * x.abs().max(y.abs());
    match (b, a) {
        (
            Stiffness::Calibrated {
                inertia_kg_m2: ib,
                inertia_u_kg_m2: ub,
                ..
            },
            Stiffness::Calibrated {
                inertia_kg_m2: ia,
                inertia_u_kg_m2: ua,
                ..
            },
        ) => (differs(*ib, *ia) || differs(*ub, *ua))
            .then(|| format!("calibration body I_c = {ib} ± {ub} kg·m² before, {ia} ± {ua} kg·m² after")),
        (
            Stiffness::Given {
                k_nm_per_rad: kb,
                u: ub,
            },
            Stiffness::Given {
                k_nm_per_rad: ka,
                u: ua,
            },
        ) => (differs(*kb, *ka) || differs(*ub, *ua))
            .then(|| format!("table stiffness k = {kb} ± {ub} N·m/rad before, {ka} ± {ua} N·m/rad after")),
        _ => Some("one session calibrates the table with a body, the other gives its stiffness".into()),
    }
}

/// The mass the record adds (installed minus removed parts, kg).
pub(super) fn recorded_mass_change_kg(hw: &Hardware, changes: &[Change]) -> f64 {
    changes
        .iter()
        .map(|c| {
            let [(removed, _), (installed, _)] = c.masses_kg(hw);
            installed - removed
        })
        .sum()
}

/// A session date's `YYYY-MM-DD` prefix, when it has one (dates are free text).
pub(super) fn iso_date(s: &str) -> Option<&str> {
    let d = s.trim().get(..10)?;
    let ok = d
        .char_indices()
        .all(|(i, c)| if i == 4 || i == 7 { c == '-' } else { c.is_ascii_digit() });
    ok.then_some(d)
}

/// The payload's name without what a session adds after a comma ("…, after balance
/// weights"), for comparing the two sessions' payloads.
pub(super) fn payload_name(s: &str) -> String {
    s.split(',').next().unwrap_or("").trim().to_lowercase()
}

/// Checks the two sessions and the record before any χ² (docs/balancing.md,
/// "Verification after installation"): the same session twice, swapped sessions, a
/// record that changes nothing and a zero mass or CoM uncertainty are errors; different
/// payloads, calibrations or fixtures are findings stated first.
pub fn check_inputs(s: &Sessions, hw: &Hardware, inst: &Installation) -> Result<Vec<InputFinding>, VerifyError> {
    if let Some((line, message)) = &inst.contradiction {
        return Err(VerifyError::Sheet {
            line: *line,
            message: message.clone(),
        });
    }
    let changes = &inst.changes(&inst.after);
    let (bs, as_) = (s.before_session, s.after_session);
    let (before, after) = (s.before.estimate(), s.after.estimate());
    let same_file = match (bs.path.canonicalize(), as_.path.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => bs.path == as_.path,
    };
    if same_file || before.mean_entries() == after.mean_entries() {
        return Err(VerifyError::SameSession {
            before: bs.path.clone(),
            after: as_.path.clone(),
        });
    }
    for (sess, e) in [(bs, &before), (as_, &after)] {
        let u = e.covariance.u();
        if u[6] == 0.0 {
            return Err(VerifyError::ZeroInputUncertainty {
                path: sess.path.clone(),
                key: "mass.u_kg",
            });
        }
        if u[7..10].contains(&0.0) {
            return Err(VerifyError::ZeroInputUncertainty {
                path: sess.path.clone(),
                key: "com.u_m",
            });
        }
    }
    let mut why = Vec::new();
    if let (Some(db), Some(da)) = (iso_date(&bs.info.date), iso_date(&as_.info.date))
        && db > da
    {
        why.push(format!(
            "the BEFORE session is dated {db}, later than the AFTER session ({da})"
        ));
    }
    let recorded = recorded_mass_change_kg(hw, changes);
    let measured = after.value.mass_kg - before.value.mass_kg;
    let u = (before.covariance.mass() + after.covariance.mass()).sqrt();
    // NOTE: 3 u of the measured change: a reversed sign that large is not noise, and a
    // swap explains it better than the record does.
    if recorded != 0.0 && measured.abs() > 3.0 * u && (measured + recorded).abs() < (measured - recorded).abs() {
        why.push(format!(
            "the mass {} by {:.2} g from BEFORE to AFTER, where the installation record {} {:.2} g",
            if measured < 0.0 { "went down" } else { "went up" },
            measured.abs() * 1e3,
            if recorded > 0.0 { "adds" } else { "removes" },
            recorded.abs() * 1e3
        ));
    }
    if !why.is_empty() {
        return Err(VerifyError::Swapped {
            before: bs.path.clone(),
            after: as_.path.clone(),
            why: why.join("; "),
        });
    }
    if changes.is_empty() {
        return Err(VerifyError::NoChange {
            empty: if inst.after.iter().all(Option::is_none) {
                " (the installation sheet lists no weight)"
            } else {
                " (it lists the weights that were already in)"
            },
        });
    }
    let mut findings = Vec::new();
    let (pb, pa) = (payload_name(&bs.info.payload), payload_name(&as_.info.payload));
    if !pb.is_empty() && !pa.is_empty() && pb != pa {
        findings.push(InputFinding {
            check: "different_payload",
            message: format!(
                "the sessions name different payloads (\"{}\" before, \"{}\" after): a verification compares one payload with itself",
                bs.info.payload, as_.info.payload
            ),
        });
    }
    if let Some(m) = calibration_difference(&bs.stiffness, &as_.stiffness) {
        findings.push(InputFinding {
            check: "different_calibration",
            message: format!(
                "the sessions use different calibrations ({m}): their calibration errors are independent, and a wrong certificate value scales every moment of inertia of one session"
            ),
        });
    }
    let names = |x: &Session| {
        x.fixtures
            .iter()
            .map(|f| f.name.clone())
            .collect::<std::collections::BTreeSet<_>>()
    };
    let (fb, fa) = (names(bs), names(as_));
    if fb != fa {
        let list = |f: &std::collections::BTreeSet<String>| f.iter().cloned().collect::<Vec<_>>().join(", ");
        findings.push(InputFinding {
            check: "different_fixtures",
            message: format!(
                "the sessions use different fixtures ({} before, {} after): their tares are independent, and a fixture tare error moves the MOIs of one session only",
                list(&fb),
                list(&fa)
            ),
        });
    }
    Ok(findings)
}
