//! Verification of the installation: the report's session (measured after the
//! installation) against the prediction from the before session plus the installation
//! record — the same comparison, test and diagnosis as `spinbal verify`
//! ([`crate::verify::verify`], docs/balancing.md "Verification after
//! installation").

use super::{Ctx, section};
use crate::format::{pm, sig};
use crate::report::render::{Block, Section, Table, Tone};
use crate::verify::VerificationView;

pub fn verification(c: &Ctx, before: &str, v: &VerificationView) -> Section {
    let mut s = section("verification");
    for f in &v.input_findings {
        s.blocks.push(Block::Callout {
            tone: Tone::Caution,
            text: format!("Before any χ²: {}.", f.message),
        });
    }
    s.blocks.push(Block::Para(format!(
        "This report's session ({}) was measured after the installation; the before session ({before}) plus \
         the installation record predicts it. Installation: {}. {}.",
        c.d.session.path.display(),
        v.changes_text(),
        crate::format::capitalised(&v.shared_text()),
    )));
    let mut t = Table::new(&ELEMENT_HEADER);
    for r in element_rows(v) {
        t.row(r);
    }
    s.blocks.push(Block::Table(t));
    s.blocks.push(Block::Para(format!("Test: {}.", v.test.description)));
    s.blocks.push(Block::Callout {
        tone: if v.consistent { Tone::Ok } else { Tone::Caution },
        text: v.outcome_text(),
    });
    if !v.diagnosis.is_empty() {
        s.blocks.push(Block::Para(
            "Most likely single mistakes, best first (ranked by χ² after correcting for the mistake; \"explains\": \
             the corrected comparison passes the same test):"
                .into(),
        ));
        let mut t = Table::new(&DIAGNOSIS_HEADER);
        for r in diagnosis_rows(v) {
            t.row(r);
        }
        s.blocks.push(Block::Table(t));
    }
    s.blocks.push(Block::Para(format!(
        "{}.",
        crate::format::capitalised(&v.detectability_text())
    )));
    s.blocks.push(Block::Para(format!(
        "{}.",
        crate::format::capitalised(&v.mistakes_text())
    )));
    s
}

/// Columns of the element table (terminal and report).
pub const ELEMENT_HEADER: [&str; 6] = [
    "element",
    "unit",
    "predicted ± u",
    "measured ± u",
    "u(difference)",
    "En",
];

/// The element table's rows: predicted and measured with u, u of the difference, En.
/// Human views give the CoM in mm and the mass in g (the JSON stays SI).
pub fn element_rows(v: &VerificationView) -> Vec<Vec<String>> {
    v.elements
        .iter()
        .map(|e| {
            let (unit, f) = match e.unit {
                "m" => ("mm", 1e3),
                "kg" => ("g", 1e3),
                u => (u, 1.0),
            };
            vec![
                e.name.to_string(),
                unit.to_string(),
                pm(e.predicted * f, e.u_predicted * f),
                pm(e.measured * f, e.u_measured * f),
                sig(e.u_difference * f, 2),
                format!("{:+.2}", e.en),
            ]
        })
        .collect()
}

/// Columns of the diagnosis table (terminal and report).
pub const DIAGNOSIS_HEADER: [&str; 8] = [
    "rank",
    "mistake",
    "hole",
    "part",
    "what",
    "χ² after",
    "max |En| after",
    "explains",
];

/// The diagnosis table's rows, best first.
pub fn diagnosis_rows(v: &VerificationView) -> Vec<Vec<String>> {
    v.diagnosis
        .iter()
        .enumerate()
        .map(|(i, d)| {
            vec![
                (i + 1).to_string(),
                d.mistake.to_string(),
                d.hole.clone(),
                d.part.clone(),
                d.description.clone(),
                format!("{:.2}", d.chi2_after),
                format!("{:.2}", d.max_abs_en_after),
                if d.explains { "yes" } else { "no" }.to_string(),
            ]
        })
        .collect()
}
