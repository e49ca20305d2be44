//! `spinbal bench --search`: the exact discrete search on the shipped layouts at their
//! default limits, against the proof targets of docs/performance.md.

use serde::Serialize;
use spinbal::balance::design::Problem;
use spinbal::balance::hardware::Hardware;
use spinbal::measure::session::{LoadOptions, Session};
use spinbal::measure::{MeasureOptions, measure};
use std::path::Path;
use std::time::Instant;

/// The shipped layouts' files, compiled in, under the folders they have in `data/` (the
/// stress files name the example's by `../example/`).
const FILES: [(&str, &str); 10] = [
    (
        "example/session.toml",
        include_str!("../../../data/example/session.toml"),
    ),
    ("example/periods.csv", include_str!("../../../data/example/periods.csv")),
    (
        "example/payload.toml",
        include_str!("../../../data/example/payload.toml"),
    ),
    ("example/holes.csv", include_str!("../../../data/example/holes.csv")),
    ("example/weights.csv", include_str!("../../../data/example/weights.csv")),
    (
        "stress/heavy-session.toml",
        include_str!("../../../data/stress/heavy-session.toml"),
    ),
    (
        "stress/payload-80.toml",
        include_str!("../../../data/stress/payload-80.toml"),
    ),
    ("stress/holes-80.csv", include_str!("../../../data/stress/holes-80.csv")),
    (
        "stress/payload-160.toml",
        include_str!("../../../data/stress/payload-160.toml"),
    ),
    (
        "stress/holes-160.csv",
        include_str!("../../../data/stress/holes-160.csv"),
    ),
];

/// A shipped layout and the wall time within which its K best should be proven on two
/// cores (docs/performance.md, "Targets").
struct Layout {
    name: &'static str,
    session: &'static str,
    payload: &'static str,
    target_s: f64,
}

const LAYOUTS: [Layout; 4] = [
    Layout {
        name: "example (40 holes)",
        session: "example/session.toml",
        payload: "example/payload.toml",
        target_s: 10.0,
    },
    Layout {
        name: "heavy imbalance (40 holes)",
        session: "stress/heavy-session.toml",
        payload: "example/payload.toml",
        target_s: 10.0,
    },
    Layout {
        name: "80 holes",
        session: "example/session.toml",
        payload: "stress/payload-80.toml",
        target_s: 20.0,
    },
    Layout {
        name: "160 holes",
        session: "example/session.toml",
        payload: "stress/payload-160.toml",
        target_s: 30.0,
    },
];

/// One layout's search: its time and what it proved.
#[derive(Serialize)]
pub struct SearchRun {
    layout: &'static str,
    holes: usize,
    candidates: usize,
    wall_s: f64,
    cpu_s: Option<f64>,
    nodes: usize,
    tail_queries: usize,
    complete: bool,
    stopped_by: Option<spinbal::balance::search::Limit>,
    proven_gap_relative: f64,
    best_objective: Option<f64>,
    target_s: f64,
    /// Complete within the target's wall time.
    within_target: bool,
}

/// Runs the search of every shipped layout once, K = `candidates`, at the payload's
/// own limits (`[check] max_nodes`, `max_search_s`, `max_table_mb`).
pub fn run_layouts(candidates: usize) -> anyhow::Result<Vec<SearchRun>> {
    let dir = write_files()?;
    LAYOUTS.iter().map(|l| run_one(dir.path(), l, candidates)).collect()
}

/// [`FILES`] in a temporary directory.
fn write_files() -> anyhow::Result<tempfile::TempDir> {
    let dir = tempfile::Builder::new().prefix("spinbal-bench-search-").tempdir()?;
    for (name, text) in FILES {
        let path = dir.path().join(name);
        spinbal::io::create_output_dir(path.parent().unwrap_or(dir.path()))?;
        spinbal::io::write_output(&path, text.as_bytes())?;
    }
    Ok(dir)
}

/// A layout's hardware and the payload as its session measures it.
fn load(dir: &Path, l: &Layout) -> anyhow::Result<(Hardware, spinbal::mass_properties::MassProperties)> {
    let session = Session::load(&dir.join(l.session), &LoadOptions::default())?;
    // The search reads the estimate's value only: no Monte Carlo draws.
    let m = measure(&session, &MeasureOptions { mc_draws: 0, seed: 1 })?;
    Ok((Hardware::load(&dir.join(l.payload))?, m.estimate().value))
}

fn run_one(dir: &Path, l: &Layout, candidates: usize) -> anyhow::Result<SearchRun> {
    let (hw, base) = load(dir, l)?;
    let problem = Problem {
        base,
        hw: &hw,
        installed: vec![None; hw.holes.len()],
    };
    let cont = problem.continuous()?;
    let cpu0 = super::cpu_time_s();
    let t0 = Instant::now();
    let (configs, stats) = problem.discrete(&cont, candidates, hw.check.max_nodes)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let cpu_s = cpu0.zip(super::cpu_time_s()).map(|(a, b)| b - a);
    Ok(SearchRun {
        layout: l.name,
        holes: hw.holes.len(),
        candidates,
        wall_s,
        cpu_s,
        nodes: stats.nodes,
        tail_queries: stats.tail_queries,
        complete: stats.complete,
        stopped_by: stats.stopped_by,
        proven_gap_relative: stats.proven_gap_relative,
        best_objective: configs.first().map(|c| c.objective),
        target_s: l.target_s,
        within_target: stats.complete && wall_s <= l.target_s,
    })
}

/// The terminal table of [`run_layouts`].
pub fn table(runs: &[SearchRun]) -> comfy_table::Table {
    let mut t = super::super::output::table(&[
        "layout (K best)",
        "wall",
        "CPU",
        "head nodes",
        "tail queries",
        "result",
        "target",
    ]);
    for r in runs {
        let result = if r.complete {
            format!("complete, best {:.6}", r.best_objective.unwrap_or(f64::NAN))
        } else {
            let limit = match r.stopped_by {
                Some(spinbal::balance::search::Limit::Time) => "time",
                _ => "nodes",
            };
            format!("stopped by {limit}, proven gap {:.2} %", 100.0 * r.proven_gap_relative)
        };
        t.add_row(vec![
            format!("{}, K = {}", r.layout, r.candidates),
            format!("{:.2} s", r.wall_s),
            r.cpu_s.map_or("n/a".into(), |c| format!("{c:.1} s")),
            r.nodes.to_string(),
            r.tail_queries.to_string(),
            result,
            format!(
                "proven ≤ {} s: {}",
                r.target_s,
                if r.within_target { "met" } else { "not met" }
            ),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every layout's compiled-in files load as the bench reads them, with the holes
    /// its name says.
    #[test]
    fn every_layout_loads() {
        let dir = write_files().unwrap();
        for (l, holes) in LAYOUTS.iter().zip([40, 40, 80, 160]) {
            let (hw, base) = load(dir.path(), l).unwrap_or_else(|e| panic!("{}: {e:#}", l.name));
            assert_eq!(hw.holes.len(), holes, "{}", l.name);
            assert!(base.mass_kg > 3.0, "{}", l.name);
        }
    }
}
