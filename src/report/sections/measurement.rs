//! Measurement: period sets, the tensor with its uncertainties, principal moments,
//! and the uncertainty budget.

use super::{Ctx, section};
use crate::format::pm;
use crate::inertia::ELEMENT_NAMES;
use crate::measure::Measurement;
use crate::measure::session::Session;
use crate::measure::tables::{prior_table, sets_table, tensor_table};
use crate::report::render::{Block, Section, Table};

pub fn measurement(c: &Ctx) -> Result<Section, crate::report::ReportError> {
    let (s, m) = (c.d.session, c.d.measurement);
    let mut sec = section("measurement");
    sec.blocks = vec![
        Block::Para(format!(
            "Torsion-pendulum session {} ({} sets). Tensor about the CoM, G axes, by least squares over {} orientations; \
             linear (GUM) and Monte Carlo propagation. Every value is shown with its standard uncertainty, rounded to it.",
            s.path.display(),
            s.sets.len(),
            m.orientations.len()
        )),
        Block::Table(sets_table(s)),
        Block::Table(tensor_table(m)),
        Block::Para(principal_text(m)),
        Block::Para(
            "Uncertainty budget: share of each element's variance from each input (rows below 0.5 % omitted).".into(),
        ),
        Block::Table(budget_table(m)),
    ];
    sec.blocks.extend(prior_blocks(m));
    sec.blocks.push(Block::Para(
        "Every set's readings in order of entry, with the outlier band, are plotted in the appendix.".into(),
    ));
    Ok(sec)
}

/// The appendix: one readings plot per period set, after the sign-off, so that the
/// design follows the measurement's tables directly.
pub fn readings_appendix(c: &Ctx) -> Result<Section, crate::report::ReportError> {
    let mut sec = section("readings");
    sec.blocks = readings_figures(c.d.session)?;
    Ok(sec)
}

/// One readings plot per period set (value against order of entry, median, outlier
/// band): a typo or a drifting table shows at a glance.
fn readings_figures(s: &Session) -> Result<Vec<Block>, crate::report::ReportError> {
    Ok(readings_plots(s)?
        .into_iter()
        .map(|(file, svg)| Block::Figure {
            caption: format!(
                "Readings of set {}: median and the ±3.5 robust σ band `measure` flags outliers by.",
                file.trim_start_matches("readings-").trim_end_matches(".svg")
            ),
            file,
            svg,
        })
        .collect())
}

/// Every period set's readings plot: (file name, SVG). Used by the report and by
/// `measure --plot`.
pub fn readings_plots(s: &Session) -> Result<Vec<(String, String)>, crate::report::ReportError> {
    let mut v = Vec::new();
    for (name, readings) in &s.readings {
        let periods: Vec<f64> = readings.iter().filter(|r| !r.excluded).map(|r| r.period_s).collect();
        if !periods.is_empty() {
            v.push((readings_file(name), crate::report::plot::readings_svg(name, &periods)?));
        }
    }
    Ok(v)
}

/// `readings-SET.svg`, with characters a file name cannot safely hold replaced.
pub fn readings_file(set: &str) -> String {
    let safe: String = set
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("readings-{safe}.svg")
}

/// The CAD prior, when the session has one: measured, CAD and fused side by side with
/// each quantity's E_n (|E_n| > 3 flagged); otherwise a sentence saying none was used.
fn prior_blocks(m: &Measurement) -> Vec<Block> {
    let Some(p) = &m.prior else {
        return vec![Block::Para(
            "CAD prior: none — the tensor above is the measurement alone.".into(),
        )];
    };
    let t = prior_table(p);
    vec![
        Block::Para(format!(
            "CAD prior ({}) fused by generalised least squares for: {}. The tensor, budget and Monte Carlo above are the fused ones.{}",
            p.source,
            if p.used.is_empty() {
                "nothing".to_string()
            } else {
                p.used.join(", ")
            },
            if p.flagged.is_empty() {
                String::new()
            } else {
                format!(
                    " |E_n| > 3 for {}: a likely measurement or CAD error (a POI sign, a wrong fixture, a missing harness).",
                    p.flagged.join(", ")
                )
            }
        )),
        Block::Table(t),
    ]
}

fn principal_text(m: &Measurement) -> String {
    let p = &m.principal;
    format!(
        "Principal moments {} / {} / {} kg·m²; principal-axis tilt from G z {}°; Izz/Ixx = {}, Izz/Iyy = {}; \
         Ixx − Iyy = {} kg·m². Mass {} kg; CoM x, y, z = {}, {}, {} mm; table stiffness {} N·m/rad.",
        pm(p.moments[0], p.moments_u[0]),
        pm(p.moments[1], p.moments_u[1]),
        pm(p.moments[2], p.moments_u[2]),
        pm(p.tilt_deg.value, p.tilt_deg.u),
        pm(p.ratio_zz_xx.value, p.ratio_zz_xx.u),
        pm(p.ratio_zz_yy.value, p.ratio_zz_yy.u),
        pm(p.ixx_minus_iyy_kg_m2.value, p.ixx_minus_iyy_kg_m2.u),
        pm(m.mass_kg.value, m.mass_kg.u),
        pm(m.com_m[0].value * 1e3, m.com_m[0].u * 1e3),
        pm(m.com_m[1].value * 1e3, m.com_m[1].u * 1e3),
        pm(m.com_m[2].value * 1e3, m.com_m[2].u * 1e3),
        pm(m.stiffness_nm_per_rad.value, m.stiffness_nm_per_rad.u),
    )
}

fn budget_table(m: &Measurement) -> Table {
    let mut header = vec!["input"];
    header.extend(ELEMENT_NAMES);
    let mut t = Table::new(&header);
    // NOTE: shares below 0.5 % print as "·" and rows with none above it are dropped:
    // the budget is read for what limits an element, not for its tail.
    for b in m.budget.iter().filter(|b| b.share.iter().any(|s| *s >= 0.005)) {
        let mut r = vec![b.input.clone()];
        r.extend(b.share.iter().map(|s| {
            if *s >= 0.005 {
                format!("{:.0} %", s * 100.0)
            } else {
                "·".into()
            }
        }));
        t.row(r);
    }
    t
}
