//! Summary verdict: one paragraph, the requirement table, the warning list.

use super::{Ctx, section};
use crate::check::verdict::Row;
use crate::format::{pass_fail, pm, sig};
use crate::report::render::{Block, Section, Table};
use crate::report::warnings::{self, Warning};

pub fn summary(c: &Ctx, warns: &[Warning]) -> Section {
    let mut verdict = Table::new(&["requirement", "recommended configuration", "limit", "verdict"]);
    for r in &c.best.verdict.rows {
        verdict.row(verdict_cells(r));
    }
    let mut s = section("summary");
    s.blocks = vec![
        Block::Para(summary_text(c)),
        Block::Table(verdict),
        Block::Para(format!(
            "Warnings ({}), most severe first. High: the result may be wrong until it is resolved; \
             medium: the result stands with the stated limitation; low: information.",
            warns.len()
        )),
        Block::Warnings(warnings::items(warns, super::title)),
    ];
    s
}

/// The paragraph a reader reads first: payload, session, recommendation, verdict,
/// coning before/after against the floor, and any advice.
fn summary_text(c: &Ctx) -> String {
    let (d, o, best, level) = (c.d, c.d.outcome, c.best, c.level);
    let hw = d.hw;
    let payload = super::payload(d);
    let (k_unb, k_rec, k_floor) = (
        o.unbalanced.stats.coning_deg.at(level),
        best.stats.coning_deg.at(level),
        o.floor.stats.coning_deg.at(level),
    );
    let mut t = format!(
        "{payload} — session of {} by {}. Recommended: {}. Overall verdict: {}. \
         Coning at {} goes from {}° (as measured) to {}° (recommended); the measurement floor is {}°.",
        d.session.info.date,
        d.session.info.operator,
        best.change_text(),
        pass_fail(o.passes()),
        level.label(),
        sig(k_unb, 3),
        sig(k_rec, 3),
        sig(k_floor, 3),
    );
    if let Some(f) = &o.floor_comparison {
        // NOTE: floor and candidate run on common random numbers (src/check/study.rs),
        // so their difference has the paired runs' interval, not the two studies' own.
        t.push_str(&format!(" Paired run by run, {}.", f.describe()));
        if let Some(why) = f.explanation() {
            t.push_str(&format!(" {}.", crate::format::capitalised(&why)));
        }
    }
    let rho = hw.targets.min_inertia_ratio;
    let below: Vec<String> = [
        ("Izz/Ixx", o.measured.ratio_zz_xx()),
        ("Izz/Iyy", o.measured.ratio_zz_yy()),
    ]
    .into_iter()
    .filter(|(_, r)| r.value < rho)
    .map(|(name, r)| format!("{name} = {}", pm(r.value, r.u)))
    .collect();
    if !below.is_empty() {
        let (verb, noun) = if below.len() == 1 {
            ("is", "ratio")
        } else {
            ("are", "ratios")
        };
        t.push_str(&format!(
            " As measured, the inertia {noun} {} {verb} below the {rho} design requirement.",
            below.join(" and ")
        ));
    }
    if let Some(v) = &d.verification {
        t.push_str(&format!(
            " Installation checked against the session measured before it: {}",
            v.view.verdict_text()
        ));
        match v.view.diagnosis.first() {
            Some(top) => t.push_str(&format!(
                "; most likely {} (see the verification section).",
                top.description
            )),
            None => t.push('.'),
        }
        if !v.view.consistent {
            t.push_str(
                " The design below starts from the installation record, which the re-measurement contradicts: \
                 correct the installation (or the record) first.",
            );
        }
    }
    if let Some(a) = &o.floor.advice {
        t.push_str(&format!(" Advice: {a}"));
    }
    t
}

/// The cells of one verdict row: requirement, value ± u, limit, PASS/FAIL (the row's
/// own text, as every output shows it).
fn verdict_cells(r: &Row) -> Vec<String> {
    vec![r.label.clone(), r.value_text(), r.limit_text(), pass_fail(r.passes)]
}
