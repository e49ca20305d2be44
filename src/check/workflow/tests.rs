use super::*;
use crate::measure::session::LoadOptions;
use crate::measure::{MeasureOptions, measure};
use std::path::Path;

/// A complete search states which objective its ranking is proven for: the exact one
/// when the a-priori bound closes the gap, else the linearised one with the bound and
/// the gap; a linearisation error beyond half its band adds that the exact ranking is
/// not guaranteed, in the same statement as the proof.
#[test]
fn a_complete_search_names_an_unguaranteed_ranking() {
    let ok = SearchStats::fixture(true, None, 1e-3, 0.025);
    assert!(ok.within_half_band() && ok.exact_proven);
    assert_eq!(
        complete_search_proof(&ok, false),
        "the candidates proven best for the exact objective"
    );
    let open = SearchStats {
        exact_proven: false,
        linearisation_bound: 0.071,
        exact_margin: Some(0.0064),
        ..ok.clone()
    };
    assert_eq!(
        complete_search_proof(&open, false),
        "the candidates proven best for the linearised objective; the a-priori linearisation bound 0.071 does not close the gap 0.0064 to the pruning threshold"
    );
    let wide = SearchStats::fixture(true, None, 0.02, 0.025);
    assert!(!wide.within_half_band() && !wide.exact_proven);
    let excess = "linearisation error 0.020 exceeds half the re-evaluation band (0.013 of 0.025)";
    let bound = "the a-priori linearisation bound 0.050 does not close the gap 0.025 to the pruning threshold";
    let t = complete_search_proof(&wide, false);
    assert_eq!(
        t,
        format!(
            "the candidates proven best for the linearised objective, but their exact ranking is not guaranteed: {excess}; {bound}"
        )
    );
    let t = complete_search_proof(&wide, true);
    assert!(
        t.starts_with(&format!(
            "its lowest-objective configuration is the proven optimum for the linearised objective, but not guaranteed on the exact objective: {excess}; {bound}; the candidates are the trim's"
        )),
        "{t}"
    );
    // Proven for the exact objective, a large error met within the band is no caveat.
    let closed = SearchStats {
        exact_proven: true,
        ..wide.clone()
    };
    assert_eq!(
        complete_search_proof(&closed, false),
        "the candidates proven best for the exact objective"
    );
}

/// The limit that stopped a search is named with its key, a trim's share with its
/// count ("1 node", not "1 nodes").
#[test]
fn the_stop_limit_names_its_key() {
    let check = crate::balance::hardware::Check {
        max_nodes: 5,
        max_search_s: 2.5,
        ..Default::default()
    };
    let time = SearchStats::fixture(false, Some(Limit::Time), 0.0, 0.025);
    assert_eq!(
        stop_limit(&check, &time, false),
        "time limit ([check] max_search_s = 2.5 s)"
    );
    let nodes = SearchStats::fixture(false, Some(Limit::Nodes), 0.0, 0.025);
    assert_eq!(stop_limit(&check, &nodes, false), "node limit ([check] max_nodes = 5)");
    assert_eq!(
        stop_limit(&check, &nodes, true),
        "node limit beside a trim's proposal (1 node, a fifth of [check] max_nodes = 5)"
    );
    assert_eq!(node_count(1), "1 node");
    assert_eq!(node_count(2), "2 nodes");
}

/// The two stages are the workflow, and `studies` counts one study per distinct
/// configuration checked: the front's own points, not its repeats of candidates.
#[test]
fn stages_make_the_workflow_and_studies_count_each_configuration_once() {
    let session = Session::load(Path::new("data/example/session.toml"), &LoadOptions::default()).unwrap();
    let m = measure(
        &session,
        &MeasureOptions {
            mc_draws: 2000,
            seed: 1,
        },
    )
    .unwrap();
    let mut hw = Hardware::load(Path::new("data/example/payload.toml")).unwrap();
    // NOTE: 20 000 nodes: the proof is not under test. One thread: a search stopped by
    // its node limit is deterministic there only, and `run` repeats the search.
    hw.check.max_nodes = 20_000;
    let opts = Options {
        candidates: 3,
        runs: 20,
        seed: 1,
        installed: Vec::new(),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let (whole, staged) = pool.install(|| {
        let whole = run(&session, &m, &hw, &opts).unwrap();
        let designed = design_stage(&m, &hw, &opts).unwrap();
        (whole, check_stage(&session, &m, &hw, &opts, designed).unwrap())
    });
    let checked = |o: &Outcome| {
        let mut v: Vec<(Vec<usize>, bool, u64)> = (o.candidates.iter())
            .map(|c| {
                (
                    c.config.choice.clone(),
                    c.passes(),
                    c.stats.coning_deg.at(hw.requirements.level).to_bits(),
                )
            })
            .collect();
        v.extend(
            o.front
                .iter()
                .map(|f| (f.point.config.choice.clone(), f.verdict.passes, 0)),
        );
        v
    };
    assert_eq!(checked(&whole), checked(&staged));
    assert_eq!(whole.warnings, staged.warnings);
    let own = (whole.front.iter())
        .filter(|f| {
            !whole
                .candidates
                .iter()
                .any(|c| c.config.choice == f.point.config.choice)
        })
        .count();
    assert!(own < whole.front.len(), "the example's front repeats a candidate");
    assert_eq!(whole.studies(), 2 + whole.candidates.len() + own);
}

/// A tolerance is named when the measurement's u of its residual exceeds it, each
/// residual by itself: the example's POIs (u 3.6–6.5e-6 kg·m² against 2e-6), and nothing
/// once the tolerances are wider than every u.
#[test]
fn tolerances_tighter_than_the_measurement_are_named() {
    let s = Session::load(Path::new("data/example/session.toml"), &LoadOptions::default()).unwrap();
    let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 })
        .unwrap()
        .estimate();
    let hw = Hardware::load(Path::new("data/example/payload.toml")).unwrap();
    let w = unresolved_tolerances(&m, &hw.targets).expect("the example's POIs are below their u");
    for part in [
        "u(Pxy) = 3.6 × 10⁻⁶",
        "u(Pxz) = 6.5 × 10⁻⁶",
        "u(Pyz) = 6.4 × 10⁻⁶",
        "poi_kg_m2 = 2.0 × 10⁻⁶",
    ] {
        assert!(w.contains(part), "{part}: {w}");
    }
    assert!(!w.contains("CoM") && !w.contains("Ixx − Iyy"), "{w}");
    let mut t = hw.targets.clone();
    t.poi_kg_m2 = 1e-5;
    assert_eq!(unresolved_tolerances(&m, &t), None);
    t.ixx_minus_iyy_kg_m2 = 1e-6;
    t.com_xy_m = 1e-5;
    let w = unresolved_tolerances(&m, &t).unwrap();
    assert!(
        w.contains("u(CoM x) = 5.0 × 10⁻⁵") && w.contains("u(CoM y)") && w.contains("u(Ixx − Iyy) = 5.3 × 10⁻⁶"),
        "{w}"
    );
}
