//! The planner's words and output: the summary sentences and the `[[orientation]]`
//! block to paste into the session.

use super::*;

/// What the planner's summary sentences are about.
pub(super) struct SummaryInputs<'a> {
    pub(super) budget: usize,
    pub(super) budget_changes: Option<usize>,
    pub(super) orientations: &'a [DesignOrientation],
    pub(super) cands: &'a [Candidate],
    pub(super) n: &'a [usize],
    pub(super) changes: usize,
    pub(super) current_changes: usize,
    pub(super) predicted_u: &'a ElementU,
    pub(super) current_u: &'a ElementU,
    pub(super) noise: &'a ReadingNoise,
    pub(super) prior: &'a PriorUse,
}

/// The planner's summary: readings added and dropped, fixture changes, what the design
/// buys per element, the noise model and the prior.
pub(super) fn summary_sentences(x: &SummaryInputs) -> Vec<String> {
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
pub(super) fn added_dropped_sentence(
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
