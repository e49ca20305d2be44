//! Balance design: continuous optimum, the branch-and-bound status, the candidates,
//! the recommended installation, and the mass properties before and after.

use super::{Ctx, section};
use crate::balance::hardware::Hardware;
use crate::balance::residuals::Residuals;
use crate::check::workflow::{self, Candidate, Outcome};
use crate::format::{pass_fail, pm, sig};
use crate::mass_properties::Estimate;
use crate::report::ReportError;
use crate::report::render::{Block, Section, Table, Tone};

pub fn design(c: &Ctx) -> Result<Section, ReportError> {
    let (hw, o) = (c.d.hw, c.d.outcome);
    let [cont_line, _] = o.design_summary();
    let mut before_after = Table::new(&["quantity", "as measured", "after balancing (predicted)"]);
    before_after_rows(&mut before_after, &o.measured, &c.best.prediction);
    let mut s = section("design");
    s.blocks = vec![
        Block::Para(format!(
            "{cont_line} Residuals are divided by their tolerances (CoM {} mm, POIs {} kg·m², Ixx − Iyy {} kg·m²): \
             |r| ≤ 1 is within tolerance.",
            sig(hw.targets.com_xy_m * 1e3, 3),
            sig(hw.targets.poi_kg_m2, 2),
            sig(hw.targets.ixx_minus_iyy_kg_m2, 2)
        )),
        search_status(o, &hw.check),
        Block::Para(crate::check::workflow::RANKING_RULE.into()),
        Block::Table(candidates_table_of(c)),
        Block::Para(
            "Weights versus residual: the best configuration for each number of weights (design objective; \
             proven = no configuration with that many weights does better on the linearised objective; κ from \
             the same Monte Carlo runs as the candidates; docs/balancing.md):"
                .into(),
        ),
        Block::Table(front_table(hw, o)),
    ];
    s.blocks.extend(front_figure(o)?);
    s.blocks.extend([
        Block::Para(format!(
            "Recommended installation (also installation.csv). {}",
            crate::balance::sheet::CLOCK_CONVENTION
        )),
        Block::Table(installation_table(hw, &c.d.outcome.installed, c.best)),
        Block::Para(
            "Mass properties before and after, with standard uncertainties (measurement covariance, weight mass \
             tolerance, hole position tolerance):"
                .into(),
        ),
        Block::Table(before_after),
    ]);
    Ok(s)
}

/// The branch-and-bound status in plain words: proven best, or best found.
fn search_status(o: &Outcome, check: &crate::balance::hardware::Check) -> Block {
    search_callout(&o.search, o.trimmed, o.candidates.len(), check)
}

/// [`search_status`] of a search `s` with `candidates` candidates (a trim's when
/// `trimmed`).
fn search_callout(
    s: &crate::balance::design::SearchStats,
    trimmed: bool,
    candidates: usize,
    check: &crate::balance::hardware::Check,
) -> Block {
    let counts = format!(
        "{}, {} over {}",
        workflow::plural(s.nodes, "head node"),
        workflow::counted(s.tail_queries, "tail query", "tail queries"),
        workflow::plural(s.holes_searched, "hole")
    );
    // A complete search whose exact ranking is not guaranteed is a caution, not a proof.
    let complete_tone = if s.exact_proven || s.within_half_band() {
        Tone::Ok
    } else {
        Tone::Caution
    };
    if s.complete && trimmed {
        Block::Callout {
            tone: complete_tone,
            text: format!(
                "Exact search: complete ({counts}): {}. Its optimum is {} above the continuous lower bound.",
                workflow::complete_search_proof(s, true),
                sig(s.gap, 3)
            ),
        }
    } else if s.complete {
        Block::Callout {
            tone: complete_tone,
            text: format!(
                "Exact search: complete ({counts}). The candidates are the proven {} best configurations of \
                 the design objective (docs/balancing.md) over every hole and weight count{}; the best is {} above \
                 the continuous lower bound.",
                candidates,
                workflow::exact_clause(s),
                sig(s.gap, 3)
            ),
        }
    } else {
        Block::Callout {
            tone: Tone::Caution,
            text: format!(
                "Exact search: stopped at its {} after {counts}: {}. {} {} above the continuous lower bound.{}",
                workflow::stop_limit(check, s, trimmed),
                workflow::stopped_search_proof(s, trimmed),
                if trimmed {
                    "Its lowest-objective configuration is"
                } else {
                    "The best candidate is"
                },
                sig(s.gap, 3),
                // Under a trim the candidates do not depend on the search: no advice to
                // search further.
                if trimmed {
                    ""
                } else {
                    " Raise [check] max_nodes or max_search_s in the payload file to search further."
                }
            ),
        }
    }
}

fn candidates_table_of(c: &Ctx) -> Table {
    candidates_table(c.d.hw, c.d.outcome, c.level)
}

/// The ranked candidates, built once for the terminal (`balance`) and the report: the
/// weights, their mass, every residual against its tolerance, both inertia ratios with
/// their u, κ with its interval and paired difference to rank 1, β, the verdict.
pub fn candidates_table(hw: &Hardware, o: &Outcome, level: crate::stats::Level) -> Table {
    let mut t = Table::new(&[
        "rank",
        "weights (hole: part)",
        "added (g)",
        "residuals / tolerance",
        "Izz/Ixx, Izz/Iyy",
        &format!("κ at {} (deg) [95 % CI]", level.label()),
        "κ − rank 1 (deg, paired)",
        &format!("β at {} (deg)", level.label()),
        "pass",
    ]);
    for k in &o.candidates {
        let (rx, ry) = (k.prediction.ratio_zz_xx(), k.prediction.ratio_zz_yy());
        t.row(vec![
            k.rank.to_string(),
            weights_text(hw, &k.config.weights),
            format!("{:.2}", k.config.weights_mass_kg * 1e3),
            Residuals::named(&hw.targets, &k.config.residuals).text(),
            format!("{}, {}", pm(rx.value, rx.u), pm(ry.value, ry.u)),
            k.coning_text(level),
            k.versus_first_text(),
            sig(k.stats.b_field_deg.at(level), 3),
            pass_fail(k.passes()),
        ]);
    }
    t
}

/// Columns of the weights-versus-residual front (`front` in the JSON), shared by the
/// terminal and the report.
pub const FRONT_HEADER: [&str; 7] = [
    "weights",
    "objective",
    "largest |residual| / tolerance",
    "added (g)",
    "κ at the requirement level (deg)",
    "proven best at this count",
    "configuration (hole: part)",
];

/// One row per weight count of the front: the best configuration, its Monte Carlo κ at
/// the requirement level and whether the count is proven.
pub fn front_rows(hw: &Hardware, o: &Outcome) -> Vec<Vec<String>> {
    let level = hw.requirements.level;
    o.front
        .iter()
        .map(|c| {
            let p = &c.point;
            vec![
                p.weights.to_string(),
                sig(p.objective, 4),
                format!("{:.2}", p.max_residual_ratio),
                format!("{:.2}", p.added_mass_kg * 1e3),
                format!(
                    "{:.2} ({})",
                    c.stats.coning_deg.at(level),
                    if c.verdict.passes { "pass" } else { "FAIL" }
                ),
                if p.proven {
                    "yes".into()
                } else {
                    format!("no (lower bound {})", sig(p.lower_bound, 4))
                },
                weights_text(hw, &p.config.weights),
            ]
        })
        .collect()
}

/// The front as a figure (none for a trim, which has no front).
fn front_figure(o: &Outcome) -> Result<Option<Block>, ReportError> {
    use crate::report::plot::{FrontMark, front_svg};
    if o.front.is_empty() {
        return Ok(None);
    }
    let marks: Vec<FrontMark> = o
        .front
        .iter()
        .map(|c| FrontMark {
            weights: c.point.weights,
            ratio: c.point.max_residual_ratio,
            proven: c.point.proven,
        })
        .collect();
    let recommended = o.recommended().map(|r| FrontMark {
        weights: r.config.weights.len(),
        ratio: r.config.residuals.iter().fold(0.0, |m: f64, x| m.max(x.abs())),
        proven: false,
    });
    Ok(Some(Block::Figure {
        file: "front.svg".into(),
        caption: "Largest |residual| / tolerance of the best configuration for each number of weights (filled: \
                  proven best at that count; open: best found); the red diamond is the recommendation (rank 1, \
                  chosen by the ranking rule above the candidate table)."
            .into(),
        svg: front_svg("weights versus residual", &marks, recommended.as_ref())?,
    }))
}

/// A trim's bench actions per candidate (from the installed weights), before the
/// configurations they lead to.
pub fn actions_table(hw: &Hardware, o: &Outcome) -> Table {
    use crate::balance::sheet::ActionKind;
    let mut t = Table::new(&["rank", "actions at the bench (from the installed weights)"]);
    let part = |p: Option<usize>| p.map_or("", |p| hw.parts[p].id.as_str());
    for c in &o.candidates {
        let a: Vec<String> = c
            .actions
            .iter()
            .map(|a| match a.kind {
                ActionKind::Remove => format!("remove {} from {}", part(a.from_part), hw.holes[a.hole].id),
                ActionKind::Add => format!("add {} in {}", part(a.part), hw.holes[a.hole].id),
                ActionKind::Replace => format!(
                    "replace {} by {} in {}",
                    part(a.from_part),
                    part(a.part),
                    hw.holes[a.hole].id
                ),
            })
            .collect();
        t.row(vec![
            c.rank.to_string(),
            if a.is_empty() {
                "none: keep what is installed".into()
            } else {
                a.join("; ")
            },
        ]);
    }
    t
}

/// The studies at a glance: unbalanced, the floor and rank 1, with κ's mean, p95 and
/// value at `level`, β's at `level`, and each study's verdict.
pub fn studies_table(o: &Outcome, level: crate::stats::Level) -> Table {
    let mut t = Table::new(&[
        "study",
        "κ mean (deg)",
        "κ p95 (deg)",
        &format!("κ {} (deg)", level.label()),
        &format!("β {} (deg)", level.label()),
        "pass",
    ]);
    let studies = [
        ("unbalanced", &o.unbalanced.stats, o.unbalanced.verdict.passes),
        ("floor (perfect correction)", &o.floor.stats, o.floor.verdict.passes),
    ]
    .into_iter()
    .chain(
        o.candidates
            .iter()
            .take(1)
            .map(|c| ("recommended (rank 1)", &c.stats, c.passes())),
    );
    for (name, s, passes) in studies {
        t.row(vec![
            name.to_string(),
            sig(s.coning_deg.mean, 3),
            sig(s.coning_deg.p95, 3),
            sig(s.coning_deg.at(level), 3),
            sig(s.b_field_deg.at(level), 3),
            pass_fail(passes),
        ]);
    }
    t
}

/// A configuration's weights as "hole: part, …" (terminal and report).
pub fn weights_text(hw: &Hardware, weights: &[(usize, usize)]) -> String {
    let w: Vec<String> = weights
        .iter()
        .map(|&(h, p)| format!("{}: {}", hw.holes[h].id, hw.parts[p].id))
        .collect();
    w.join(", ")
}

/// The weights-versus-residual front, a row per weight count (terminal and report).
pub fn front_table(hw: &Hardware, o: &Outcome) -> Table {
    let mut t = Table::new(&FRONT_HEADER);
    for r in front_rows(hw, o) {
        t.row(r);
    }
    t
}

/// The bench sheet as a table: actions first (from the installed weights), then the
/// weights that stay, with totals — the same rows as installation.csv.
fn installation_table(hw: &Hardware, installed: &[Option<usize>], best: &Candidate) -> Table {
    use crate::balance::sheet::{sheet_rows, sheet_totals};
    let mut t = Table::new(&[
        "hole",
        "plane",
        "clock (deg)",
        "action",
        "part",
        "taken out",
        "material",
        "mass (g)",
    ]);
    for r in sheet_rows(hw, installed, &best.config.weights) {
        t.row(vec![
            r.hole,
            r.plane,
            r.clock_deg,
            r.action.to_string(),
            r.part,
            r.from_part,
            r.material,
            r.mass_g,
        ]);
    }
    let totals = sheet_totals(hw, installed, &best.config.weights);
    t.row(vec![
        "total".into(),
        String::new(),
        String::new(),
        format!("{} weights after", totals.weights_after),
        String::new(),
        String::new(),
        String::new(),
        format!("+{:.2} / −{:.2}", totals.added_g, totals.removed_g),
    ]);
    t
}

/// Before/after rows: each entry as measured and as predicted, with u.
fn before_after_rows(t: &mut Table, measured: &Estimate, pred: &Estimate) {
    let (mb, pb) = (measured.tensor_elements(), pred.tensor_elements());
    for ((name, a), (_, b)) in mb.iter().zip(pb.iter()) {
        t.row(vec![format!("{name} (kg·m²)"), pm(a.value, a.u), pm(b.value, b.u)]);
    }
    let (ma, pa) = (measured.mass_kg(), pred.mass_kg());
    t.row(vec!["mass (kg)".into(), pm(ma.value, ma.u), pm(pa.value, pa.u)]);
    for (k, (a, b)) in measured.com_g_m().iter().zip(pred.com_g_m().iter()).enumerate() {
        t.row(vec![
            format!("CoM {} (mm)", ["x", "y", "z"][k]),
            pm(a.value * 1e3, a.u * 1e3),
            pm(b.value * 1e3, b.u * 1e3),
        ]);
    }
    for (label, a, b) in [
        ("Izz/Ixx", measured.ratio_zz_xx(), pred.ratio_zz_xx()),
        ("Izz/Iyy", measured.ratio_zz_yy(), pred.ratio_zz_yy()),
    ] {
        t.row(vec![label.into(), pm(a.value, a.u), pm(b.value, b.u)]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::balance::design::{Limit, SearchStats};
    use crate::balance::hardware::Check;

    fn callout(s: &SearchStats, trimmed: bool) -> (bool, String) {
        let check = Check {
            max_nodes: 20_000,
            ..Default::default()
        };
        match search_callout(s, trimmed, 5, &check) {
            Block::Callout { tone, text } => (tone == Tone::Ok, text),
            _ => panic!("the search status is a callout"),
        }
    }

    /// The report's statement of the search: green only for a complete search whose
    /// ranking holds on the exact objective; a stopped one names its limit and key.
    #[test]
    fn the_search_callout_names_its_limit_and_its_caveat() {
        let (ok, t) = callout(&SearchStats::fixture(true, None, 1e-3, 0.025), false);
        assert!(
            ok && t.contains("the proven 5 best configurations") && !t.contains("not guaranteed"),
            "{t}"
        );
        let (ok, t) = callout(&SearchStats::fixture(true, None, 0.02, 0.025), false);
        assert!(
            !ok && t.contains("but their exact ranking is not guaranteed: linearisation error 0.020"),
            "{t}"
        );
        let (ok, t) = callout(&SearchStats::fixture(true, None, 0.02, 0.025), true);
        assert!(!ok && t.contains("not guaranteed on the exact objective"), "{t}");
        let (ok, t) = callout(&SearchStats::fixture(false, Some(Limit::Nodes), 0.0, 0.025), false);
        assert!(
            !ok && t
                .starts_with("Exact search: stopped at its node limit ([check] max_nodes = 20000) after 1 head node, 0 tail queries over 40 holes"),
            "{t}"
        );
        assert!(!t.contains("node or time"), "{t}");
        let (_, t) = callout(&SearchStats::fixture(false, Some(Limit::Time), 0.0, 0.025), false);
        assert!(
            t.starts_with("Exact search: stopped at its time limit ([check] max_search_s = 60 s)"),
            "{t}"
        );
    }
}
