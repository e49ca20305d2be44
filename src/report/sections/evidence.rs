//! Monte Carlo evidence: histograms, a typical trace, and the statistics tables.

use super::{Ctx, section};
use crate::format::{interval, pass_fail, summary_cells};
use crate::report::ReportError;
use crate::report::plot::{Series, histogram_svg, trace_svg};
use crate::report::render::{Block, Section, Table};
use crate::stats::{Level, Summary};

pub fn evidence(c: &Ctx) -> Result<Section, ReportError> {
    let (d, o, best, level) = (c.d, c.d.outcome, c.best, c.level);
    let (hw, req) = (d.hw, &d.hw.requirements);
    let col = |v: &[(f64, f64)], k: usize| -> Vec<f64> { v.iter().map(|x| if k == 0 { x.0 } else { x.1 }).collect() };
    let (unb, rec) = (&o.unbalanced.values, &best.values);
    let hist = |title: &str, x: &str, k: usize, limit: f64| {
        let (a, b) = (col(unb, k), col(rec, k));
        histogram_svg(
            title,
            x,
            &[
                Series {
                    label: "unbalanced",
                    values: &a,
                },
                Series {
                    label: "recommended",
                    values: &b,
                },
            ],
            Some(limit),
            level,
        )
    };
    let coning = hist("maximum coning angle κ_max", "κ_max (deg)", 0, req.coning_deg)?;
    let b_field = hist(
        "maximum B-field alignment angle β_max",
        "β_max (deg)",
        1,
        req.b_field_deg,
    )?;
    let trace = trace_svg(
        &format!(
            "κ(t), β(t) of run {} (median κ_max), recommended configuration",
            d.trace_run
        ),
        &d.trace,
    )?;
    let study = |k: usize| {
        let pick = |s: &crate::montecarlo::StudyStats| {
            if k == 0 {
                s.coning_deg.clone()
            } else {
                s.b_field_deg.clone()
            }
        };
        let limit = if k == 0 { req.coning_deg } else { req.b_field_deg };
        stats_table(
            "study",
            &[
                ("unbalanced", pick(&o.unbalanced.stats), limit),
                ("floor (perfect correction)", pick(&o.floor.stats), limit),
                ("recommended", pick(&best.stats), limit),
            ],
            level,
        )
    };
    let mut s = section("evidence");
    s.blocks = vec![
        Block::Para(format!(
            "Each study is {} simulated ejections (6-DOF, {} at dt = {} s, seed {}) with dispersed rates, pointing, \
             velocity and mass properties (measured model: each configuration's predicted mean and covariance).",
            d.runs,
            hw.simulation.integrator.name(),
            hw.simulation.dt_s,
            d.seed
        )),
        Block::Para(format!(
            "A mass-property draw that is no physical body (not positive definite, or violating a triangle \
             inequality) is rejected and drawn again; no run falls back to the mean tensor, and a run with no \
             physical draw in {} counts as non-finite. Rejected: unbalanced {}, floor {}, recommended {} of all \
             draws; the verdict's `rejected_draws` row allows {} %, beyond which a study samples another \
             distribution than the covariance it reports (docs/balancing.md, \"Monte Carlo draws\").",
            crate::montecarlo::dispersion::MAX_REDRAWS,
            rejected(&o.unbalanced.stats),
            rejected(&o.floor.stats),
            rejected(&best.stats),
            100.0 * crate::montecarlo::study::MAX_REJECTED_SHARE
        )),
        Block::Figure {
            file: "coning_hist.svg".into(),
            caption: "κ_max histograms with log-normal fits and the requirement line.".into(),
            svg: coning,
        },
        Block::Figure {
            file: "b_field_hist.svg".into(),
            caption: "β_max histograms with log-normal fits and the requirement line.".into(),
            svg: b_field,
        },
        Block::Figure {
            file: "trace.svg".into(),
            caption: "κ(t) and β(t) of a typical run of the recommended configuration.".into(),
            svg: trace,
        },
        Block::Para(format!(
            "Coning angle κ_max statistics in degrees; each study's {} is judged against the limit (95 % \
             confidence intervals; order-statistic intervals for percentiles):",
            level.label()
        )),
        Block::Table(study(0)),
        Block::Para(format!(
            "B-field angle β_max statistics in degrees; each study's {} is judged against the limit:",
            level.label()
        )),
        Block::Table(study(1)),
    ];
    if let Some(f) = &o.floor_comparison {
        s.blocks.extend(paired_blocks(f));
    }
    Ok(s)
}

/// A study's rejected mass-property draws as a share of all its draws, in percent.
fn rejected(stats: &crate::montecarlo::StudyStats) -> String {
    format!("{:.2} %", 100.0 * stats.rejected_share())
}

/// The floor and the recommendation paired run by run: both at the level with their
/// intervals, the difference with the paired interval, and why when below the floor.
fn paired_blocks(f: &crate::check::study::FloorComparison) -> Vec<Block> {
    let p = &f.coning;
    let mut t = Table::new(&["κ_max", &format!("at {} (deg)", p.level.label()), "95 % CI (deg)"]);
    for (name, e) in [
        ("floor (perfect correction)", &p.a),
        ("recommended", &p.b),
        ("recommended − floor (paired)", &p.difference),
    ] {
        t.row(vec![name.into(), crate::format::sig(e.value, 3), interval(&e.ci95)]);
    }
    let mut blocks = vec![
        Block::Para(format!(
            "Floor against recommendation on common random numbers: run i of both studies saw the same rates, \
             pointing and velocity, and the same normal draws for the mass properties (each through its own \
             covariance), so their difference is measured run by run ({} paired runs; bootstrap 95 % intervals \
             over the runs, the same resampled runs for both):",
            p.runs
        )),
        Block::Table(t),
    ];
    blocks.push(Block::Para(match f.explanation() {
        Some(why) => format!("Below the floor: {why}."),
        None if p.agree() => {
            "The recommendation is at the floor: the paired interval of the difference contains zero.".into()
        }
        None => "The recommendation cones more than the floor by more than the Monte Carlo noise: the weights' \
                 residuals and tolerances cost coning that a perfect correction would not."
            .into(),
    }));
    blocks
}

/// Monte Carlo statistics of one angle in degrees, a row per study (report) or per
/// angle (`simulate`): mean, std, the empirical percentiles with their intervals, the
/// log-normal fits, the mean's interval, and the limit with its verdict at `level`.
/// NOTE: short headers, so the terminal's table fits 100 columns; the level and the
/// unit are in the text around it.
pub fn stats_table(first_header: &str, rows: &[(&str, Summary, f64)], level: Level) -> Table {
    let mut t = Table::new(&[
        first_header,
        "mean",
        "std",
        "p95 [95 % CI]",
        "p99.7 [95 % CI]",
        "p95 log-normal",
        "p99.7 log-normal",
        "mean [95 % CI]",
        "limit",
        "pass",
    ]);
    for (name, s, req) in rows {
        let mut r = vec![name.to_string()];
        r.extend(summary_cells(s));
        r.extend([
            interval(&s.mean_ci95),
            format!("≤ {req}°"),
            pass_fail(s.at(level) <= *req),
        ]);
        t.row(r);
    }
    t
}
