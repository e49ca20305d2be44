use crate::util::{Fixture, assert_bad_input, example_balance, json, run};

#[test]
fn balance_json_has_the_contract_keys_and_k_candidates() {
    let v = example_balance();
    for k in ["objective", "added_mass_kg", "mass_kg_by_hole"] {
        assert!(!v["continuous"][k].is_null(), "continuous.{k}");
    }
    assert_eq!(v["continuous"]["mass_kg_by_hole"].as_object().unwrap().len(), 40);
    for s in ["unbalanced", "floor"] {
        for k in ["coning_deg", "b_field_deg"] {
            assert!(v[s][k]["p997_lognormal"].is_number(), "{s}.{k}");
        }
    }
    let c = v["candidates"].as_array().unwrap();
    assert_eq!(c.len(), 5);
    for (i, cand) in c.iter().enumerate() {
        assert_eq!(cand["rank"], i + 1);
        for w in cand["weights"].as_array().unwrap() {
            assert!(w["hole"].is_string() && w["part"].is_string() && w["mass_kg"].is_number());
        }
        assert!(cand["added_mass_kg"].as_f64().unwrap() <= 0.060 + 1e-12);
        assert!(cand["weights"].as_array().unwrap().len() <= 12);
        assert!(cand["predicted"]["mass_kg"].is_number());
        assert_eq!(cand["predicted"]["com_m"].as_array().unwrap().len(), 3);
        assert_eq!(cand["predicted"]["inertia"]["value"].as_array().unwrap().len(), 6);
        assert_eq!(cand["predicted"]["inertia"]["u"].as_array().unwrap().len(), 6);
        assert!(cand["coning_deg"]["mean"].is_number() && cand["b_field_deg"]["p95"].is_number());
        assert!(cand["passes"].is_boolean());
    }
    // Ranks 1..K (the rule: `candidates_rank_by_coning_only_beyond_the_paired_noise`).
    let ranks: Vec<u64> = c.iter().map(|x| x["rank"].as_u64().unwrap()).collect();
    assert_eq!(ranks, (1..=c.len() as u64).collect::<Vec<_>>());
}

/// The best candidate, applied to the *measured* payload by the exact update, meets
/// the inertia-ratio constraint and brings each POI and the CoM offset within
/// tolerance (or to the measurement floor: within 2 u of zero).
/// The shipped example against the independent reference optimum (a MIQP/MINLP
/// solve of the same objective, docs/balancing.md): objective 0.390196 with six
/// weights, 34.05 g, proven optimal, on the path a user takes (`balance --json`, the
/// default limits). The node limit, not the time limit, decides, so the test is the
/// same on a loaded machine.
#[test]
fn val_example_optimum_matches_the_independent_reference() {
    let v = example_balance();
    let s = &v["search"];
    let num = |x: &serde_json::Value| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}"));
    assert!(s["complete"] == true && num(&s["proven_gap_relative"]) <= 1e-6, "{s}");
    // The K best by objective; `candidates` ranks them by coning (beyond the paired
    // noise), so the optimum need not be rank 1.
    let candidates = v["candidates"].as_array().unwrap();
    let best = candidates
        .iter()
        .min_by(|a, b| num(&a["objective"]).total_cmp(&num(&b["objective"])))
        .unwrap();
    assert!(num(&best["objective"]) <= 0.3902, "{best}");
    let configuration = |c: &serde_json::Value| -> Vec<(String, String)> {
        let mut w: Vec<(String, String)> = c["weights"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| (w["hole"].as_str().unwrap().into(), w["part"].as_str().unwrap().into()))
            .collect();
        w.sort();
        w
    };
    let want = [
        ("L02", "W-M6-06"),
        ("L03", "W-M6-10"),
        ("L07", "W-M6-16"),
        ("L09", "W-M6-16"),
        ("L11", "W-M6-16"),
        ("U14", "B-M6-06"),
    ];
    let want: Vec<(String, String)> = want.iter().map(|(h, p)| (h.to_string(), p.to_string())).collect();
    assert_eq!(configuration(best), want);
    assert!((num(&best["added_mass_kg"]) - 0.03405).abs() < 1e-9);
    // The K best are distinct configurations.
    assert_eq!(candidates.len(), 5);
    for (i, c) in candidates.iter().enumerate() {
        assert!(candidates[..i].iter().all(|o| configuration(o) != configuration(c)));
    }
    // The band covers the linearisation error of everything re-evaluated.
    assert!(num(&s["linearisation_error"]) <= 0.5 * num(&s["band"]), "{s}");
    // The a-priori bound is stated against the gap it must close, and proves the exact
    // ranking only if it closes it (on the example it does not: docs/balancing.md,
    // "Proven for the exact objective").
    let margin = num(&s["exact_margin"]);
    assert!(
        margin >= 0.5 * num(&s["band"]) && num(&s["linearisation_bound"]) > 0.0,
        "{s}"
    );
    assert_eq!(s["exact_proven"], num(&s["linearisation_bound"]) < margin, "{s}");
    // The front: one point per count from the first that meets the tolerances to
    // max_weights, each within tolerance, and a proven point is not above its bound.
    let front = v["front"].as_array().unwrap();
    let counts: Vec<u64> = front.iter().map(|f| f["weights"].as_u64().unwrap()).collect();
    assert_eq!(
        counts,
        (5..=v["targets"]["max_weights"].as_u64().unwrap()).collect::<Vec<_>>()
    );
    for f in front {
        let (linearised, lower) = (num(&f["linearised_objective"]), num(&f["lower_bound"]));
        assert!(num(&f["max_residual_ratio"]) <= 1.0, "{f}");
        assert!(f["proven"] == false || linearised <= lower + 1e-12, "{f}");
        assert!(lower <= linearised + 1e-12, "{f}");
    }
    let six = front.iter().find(|f| f["weights"] == 6).unwrap();
    assert!(six["proven"] == true && (num(&six["objective"]) - num(&best["objective"])).abs() < 1e-12);
    // Stopped early, the bound a search states stays at or below the complete one's.
    for limit in [3_000, 30_000, 300_000] {
        let f = Fixture::example();
        f.check("payload.toml", &format!("max_nodes = {limit}"));
        let r = crate::util::run_env(
            &[("RAYON_NUM_THREADS", "1")],
            &[
                "balance",
                &f.session(),
                "--payload",
                f.path("payload.toml").to_str().unwrap(),
                "--json",
                "--runs",
                "2",
            ],
        );
        let st = &json(&r)["search"];
        assert!(
            st["complete"] == false && num(&st["open_bound"]) <= num(&s["open_bound"]) + 1e-12,
            "{limit}: {st}"
        );
    }
}

#[test]
fn best_candidate_meets_ratio_and_tolerances() {
    let v = example_balance();
    let best = &v["candidates"][0];
    let p = &best["predicted"];
    let e: Vec<f64> = p["inertia"]["value"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let u: Vec<f64> = p["inertia"]["u"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        e[2] / e[0] >= 1.25 && e[2] / e[1] >= 1.25,
        "ratios {} {}",
        e[2] / e[0],
        e[2] / e[1]
    );
    for k in 3..6 {
        assert!(
            e[k].abs() <= 2.0e-6 || e[k].abs() <= 2.0 * u[k],
            "POI {k}: {} ± {}",
            e[k],
            u[k]
        );
    }
    let com: Vec<f64> = p["com_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(com[0].abs() <= 0.000127 && com[1].abs() <= 0.000127, "{com:?}");
    // And it cones less than the unbalanced payload.
    assert!(
        best["coning_deg"]["p997_lognormal"].as_f64().unwrap()
            < v["unbalanced"]["coning_deg"]["p997_lognormal"].as_f64().unwrap()
    );
    // Stock respected across the candidate.
    let mut used = std::collections::BTreeMap::new();
    for w in best["weights"].as_array().unwrap() {
        *used.entry(w["part"].as_str().unwrap().to_string()).or_insert(0) += 1;
    }
    assert!(used.values().all(|n| *n <= 10));
}

/// Under a trim the candidates are the trim's smallest changes, not the search's best:
/// a stopped search's warning says what its proven gap is of.
#[test]
fn a_stopped_search_under_a_trim_says_the_candidates_are_the_trims() {
    let f = Fixture::example();
    f.cap_search(20_000);
    let r = run(&[
        "balance",
        f.path("after-mirror-session.toml").to_str().unwrap(),
        "--payload",
        f.path("payload.toml").to_str().unwrap(),
        "--installed",
        f.path("installed.csv").to_str().unwrap(),
        "--json",
        "--runs",
        "20",
        "--candidates",
        "1",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let changes = json(&r)["candidates"][0]["changes"].as_array().unwrap().len();
    assert!(changes > 0, "the candidate is a trim's change of the installation");
    assert!(
        r.stderr.contains("its lowest-objective configuration is proven within"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr
            .contains("the candidates are the trim's smallest changes that meet every tolerance"),
        "{}",
        r.stderr
    );
    assert!(
        !r.stderr.contains("the best candidate is proven within"),
        "{}",
        r.stderr
    );
    // Beside the trim's proposal the search has a fifth of the node limit, and says so.
    let nodes = json(&r)["search"]["nodes"].as_u64().unwrap();
    assert!(nodes < 20_000, "{nodes}");
    assert!(
        r.stderr.contains(
            "stopped at its node limit beside a trim's proposal (4000 nodes, a fifth of [check] max_nodes = 20000)"
        ),
        "{}",
        r.stderr
    );
}

#[test]
fn trim_proposes_a_small_change_to_an_installed_configuration() {
    let f = Fixture::example();
    // Pretend the recommended weights were installed, but one of them in the wrong hole.
    let v = example_balance();
    let mut csv = String::from("hole,part\n");
    for w in v["candidates"][0]["weights"].as_array().unwrap().iter().skip(1) {
        csv.push_str(&format!(
            "{},{}\n",
            w["hole"].as_str().unwrap(),
            w["part"].as_str().unwrap()
        ));
    }
    f.write("installed.csv", &csv);
    // The trim's proposal is under test: its candidates do not depend on the search
    // beside it (docs/balancing.md), which is capped.
    f.cap_search(20_000);
    let r = run(&[
        "balance",
        "data/example/session.toml",
        "--payload",
        f.path("payload.toml").to_str().unwrap(),
        "--installed",
        f.path("installed.csv").to_str().unwrap(),
        "--json",
        "--runs",
        "200",
        "--candidates",
        "2",
    ]);
    assert!(r.code == 0, "{}", r.stderr);
    let t = json(&r);
    let changes = t["candidates"][0]["changes"].as_array().unwrap();
    // (This session does not contain the "installed" weights, so the proposal removes
    // or moves many of them; the minimal-change property is tested on an emulated
    // re-measurement in balance::design.)
    assert!(!changes.is_empty(), "a trim is a change");
    // An unknown hole in the installed file is an input error.
    f.write("bad.csv", "hole,part\nX99,B-M6-06\n");
    let r = run(&[
        "balance",
        "data/example/session.toml",
        "--payload",
        "data/example/payload.toml",
        "--installed",
        f.path("bad.csv").to_str().unwrap(),
    ]);
    assert_bad_input(&r, &["bad.csv:2:", "hole \"X99\""]);
}

#[test]
fn plot_writes_hole_map_and_histograms() {
    let d = tempfile::tempdir().unwrap();
    // The plots are under test, not the search's proof.
    let f = Fixture::example();
    f.cap_search(20_000);
    let r = run(&[
        "balance",
        "data/example/session.toml",
        "--payload",
        f.path("payload.toml").to_str().unwrap(),
        "--runs",
        "100",
        "--candidates",
        "1",
        "--plot",
        d.path().to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("rank") && r.stdout.contains("floor (perfect correction)"));
    for f in ["hole_map.svg", "coning_hist.svg"] {
        assert!(
            std::fs::read_to_string(d.path().join(f)).unwrap().starts_with("<svg"),
            "{f}"
        );
    }
}

#[test]
fn bad_payload_files_exit_2() {
    // Each case: one file of a copied example mutated, then `balance` on it.
    for (file, from, to, expect) in [
        (
            "payload.toml",
            "poi_kg_m2 = 2.0e-6",
            "poi_kg_m2 = -2.0e-6",
            &["payload.toml", "targets.poi_kg_m2", "positive"][..],
        ),
        // A tolerance finer than any measurement: refused, the value in exponent form
        // (it used to overflow the QP's objective, "QP solver stopped: NumericalError").
        (
            "payload.toml",
            "com_xy_m = 0.000127",
            "com_xy_m = 1e-300",
            &["payload.toml", "`targets.com_xy_m` = 1e-300: must be at least 1e-9 m"][..],
        ),
        (
            "holes.csv",
            "U01,1,upper,0.085000",
            "U01,1,upper,abc",
            &["holes.csv:2:", "x_m = \"abc\""][..],
        ),
        (
            "weights.csv",
            "B-M6-10,brass,0.00240",
            "B-M6-06,brass,0.00240",
            &["weights.csv:3:", "duplicate part \"B-M6-06\""][..],
        ),
        (
            "payload.toml",
            "min_inertia_ratio = 1.25",
            "min_inertia_ratio = 1.45",
            &["inertia ratio", "cannot exceed", "60 g"][..],
        ),
    ] {
        let f = Fixture::example();
        f.replace(file, from, to);
        let r = run(&[
            "balance",
            "data/example/session.toml",
            "--payload",
            f.path("payload.toml").to_str().unwrap(),
        ]);
        assert_bad_input(&r, expect);
    }
    // The session file given as the payload is named as a session file.
    let r = run(&[
        "balance",
        "data/example/session.toml",
        "--payload",
        "data/example/session.toml",
    ]);
    assert_bad_input(
        &r,
        &[
            "session.toml",
            "this is a session file",
            "--payload takes the payload's",
        ],
    );
}

/// A trim end to end: the actions in `balance --json`, applied to the top-level
/// `installed` weights, give exactly each candidate's weights.
#[test]
fn trim_actions_applied_to_installed_give_the_candidate() {
    use std::collections::BTreeMap;
    let r = run(&[
        "balance",
        "data/example/after-session.toml",
        "--payload",
        "data/example/payload.toml",
        "--installed",
        "data/example/installed.csv",
        "--runs",
        "50",
        "--candidates",
        "3",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = json(&r);
    let installed: BTreeMap<String, String> = j["installed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w["hole"].as_str().unwrap().into(), w["part"].as_str().unwrap().into()))
        .collect();
    assert!(!installed.is_empty());
    for c in j["candidates"].as_array().unwrap() {
        let mut state = installed.clone();
        for a in c["actions"].as_array().unwrap() {
            let hole = a["hole"].as_str().unwrap().to_string();
            match a["action"].as_str().unwrap() {
                "remove" => {
                    assert_eq!(
                        state.remove(&hole).as_deref(),
                        a["from_part"].as_str(),
                        "remove what is there"
                    );
                }
                "add" => {
                    assert!(!state.contains_key(&hole), "add into an empty hole");
                    state.insert(hole, a["part"].as_str().unwrap().into());
                }
                "replace" => {
                    assert_eq!(state.get(&hole).map(String::as_str), a["from_part"].as_str());
                    state.insert(hole, a["part"].as_str().unwrap().into());
                }
                other => panic!("unknown action {other}"),
            }
        }
        let weights: BTreeMap<String, String> = c["weights"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| (w["hole"].as_str().unwrap().into(), w["part"].as_str().unwrap().into()))
            .collect();
        assert_eq!(state, weights, "rank {}", c["rank"]);
    }
}

/// A copy of the example with the stress session `data/stress/heavy-session.toml`
/// (9–11 weights needed, the 60 g budget binds) beside it as `heavy-session.toml`.
fn heavy_fixture() -> Fixture {
    let f = Fixture::example();
    let s = std::fs::read_to_string("data/stress/heavy-session.toml").unwrap();
    f.write(
        "heavy-session.toml",
        &s.replace("../example/periods.csv", "periods.csv"),
    );
    f
}

/// Runs `balance --json` on one thread (a node-limited search is then deterministic) with
/// `session` and the payload file `payload` from the fixture, `check` (a line of the
/// payload's `[check]` table) appended to the payload.
fn limited_balance(f: &Fixture, session: &str, payload: &str, check: &str) -> (serde_json::Value, String) {
    limited_balance_k(f, session, payload, check, 1)
}

/// [`limited_balance`] for the K = `k` best.
fn limited_balance_k(f: &Fixture, session: &str, payload: &str, check: &str, k: usize) -> (serde_json::Value, String) {
    f.check(payload, check);
    let k = k.to_string();
    let r = crate::util::run_env(
        &[("RAYON_NUM_THREADS", "1")],
        &[
            "balance",
            f.path(session).to_str().unwrap(),
            "--payload",
            f.path(payload).to_str().unwrap(),
            "--json",
            "--runs",
            "2",
            "--mc-draws",
            "0",
            "--candidates",
            &k,
        ],
    );
    assert!(r.code == 0 || r.code == 1, "{}", r.stderr);
    (json(&r), r.stderr)
}

/// The heavy stress case: the search's bound carries the budget. Without its multiplier
/// the open bound after 300 000 head nodes was 0.517 (the relaxation spent several times
/// the budget, docs/performance.md); with it 0.92.
#[test]
#[ignore = "a slow proof on a large layout: `cargo test -- --ignored` runs it"]
fn a_heavy_imbalance_bound_carries_the_budget() {
    let f = heavy_fixture();
    let (v, stderr) = limited_balance(&f, "heavy-session.toml", "payload.toml", "max_nodes = 300000");
    let s = &v["search"];
    assert_eq!(s["complete"], false);
    assert_eq!(s["stopped_by"], "nodes");
    let open = s["open_bound"].as_f64().unwrap();
    assert!(open > 0.8, "open bound {open}: the budget is not in the bound");
    let best = v["candidates"][0]["objective"].as_f64().unwrap();
    assert!(open <= best, "bound {open} above the best {best}");
    // A stopped search states a proven gap consistent with its bound: proven_gap = best
    // linearised objective − open bound, relative to the best.
    let (gap, rel) = (
        s["proven_gap"].as_f64().unwrap(),
        s["proven_gap_relative"].as_f64().unwrap(),
    );
    assert!(gap > 0.0, "{s}");
    assert!((rel - gap / (open + gap)).abs() < 1e-12, "{s}");
    assert!(
        stderr.contains("the exact search stopped at its node limit ([check] max_nodes = 300000) after"),
        "{stderr}"
    );
    assert!(stderr.contains("not proven best"), "{stderr}");
}

/// The 80-hole stress layout (`data/stress/payload-80.toml`) is read and searched with
/// three-weight tails. For the K = 5 best a million nodes finish every count up to six
/// weights (the optimum has six) and stop among the seven-weight heads, whose bounds
/// start above it: nothing left open can beat the best on the linearised objective
/// (proven gap 0), and the warning says so rather than "proven within 0 …, not proven
/// best", without claiming the exact ranking, which a stopped search has not
/// re-evaluated. (For K = 1 the search completes within the million.)
#[test]
#[ignore = "a slow proof on a large layout: `cargo test -- --ignored` runs it"]
fn the_80_hole_layout_proves_its_best_before_its_ranking() {
    let f = Fixture::example();
    for name in ["payload-80.toml", "holes-80.csv"] {
        let t = std::fs::read_to_string(format!("data/stress/{name}")).unwrap();
        f.write(name, &t.replace("../example/weights.csv", "weights.csv"));
    }
    let (v, stderr) = limited_balance_k(&f, "session.toml", "payload-80.toml", "max_nodes = 1000000", 5);
    let s = &v["search"];
    assert_eq!(s["holes_searched"], 80);
    assert_eq!(s["complete"], false, "{s}");
    assert_eq!(s["proven_gap"], 0.0, "{s}");
    assert_eq!(s["proven_gap_relative"], 0.0, "{s}");
    assert!(
        stderr.contains(
            "nothing it left open can beat the lowest-objective candidate on the linearised objective (proven gap 0); \
             the ranking below it is not proven"
        ),
        "{stderr}"
    );
    assert!(!stderr.contains("not proven best"), "{stderr}");
}

/// A search stopped by its wall-time limit says so, not "node limit".
#[test]
fn a_search_stopped_by_time_says_so() {
    let f = heavy_fixture();
    let (v, stderr) = limited_balance(&f, "heavy-session.toml", "payload.toml", "max_search_s = 0.2");
    assert_eq!(v["search"]["complete"], false);
    assert_eq!(v["search"]["stopped_by"], "time");
    assert!(
        stderr.contains("the exact search stopped at its time limit ([check] max_search_s = 0.2 s) after"),
        "{stderr}"
    );
}

/// An installed weight outside its hole's limits is kept, with a warning naming it.
#[test]
fn an_installed_weight_outside_its_holes_limits_is_named() {
    let f = Fixture::example();
    f.replace(
        "holes.csv",
        "U05,5,upper,0.026266,0.080840,0.035000,0.0100",
        "U05,5,upper,0.026266,0.080840,0.035000,0.0050",
    );
    f.write("inst.csv", "hole,part\nU05,W-M6-16\n");
    // The warning comes from reading the installation; the search's proof is not under test.
    f.cap_search(20_000);
    let r = f.run(
        "balance",
        &[
            "--installed",
            f.path("inst.csv").to_str().unwrap(),
            "--runs",
            "10",
            "--json",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr.contains(
            "installed W-M6-16 (8.15 g, 16 mm) in U05 is outside the hole's limits (max 5.00 g): kept as installed"
        ),
        "{}",
        r.stderr
    );
}

/// With one of each part in stock at most six weights exist, whatever `max_weights`
/// (12) allows: the search runs the counts that can exist and completes. It used to
/// search seven to twelve weights too, whose relaxation held the open bound at 0.38
/// against a proven best of 16.6, and stop at its node limit with a 98 % gap.
#[test]
fn counts_beyond_the_stock_are_not_searched() {
    let f = Fixture::example();
    let w = f.read("weights.csv");
    f.write("weights.csv", &w.replace(",10\n", ",1\n"));
    let (v, stderr) = limited_balance(&f, "session.toml", "payload.toml", "max_nodes = 25000000");
    let s = &v["search"];
    assert_eq!(s["complete"], true, "{s} {stderr}");
    assert_eq!(s["proven_gap"], 0.0, "{s}");
    let weights = v["candidates"][0]["weights"].as_array().unwrap().len();
    assert!(weights <= 6, "{weights} weights from six parts");
    assert!(
        v["front"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["weights"].as_u64().unwrap() <= 6)
    );
}

/// A stopped search whose tails the memory limit shortened says which key lets it go
/// deeper, with the memory the longer table would take; the JSON carries both.
#[test]
fn shortened_tails_name_the_table_limit() {
    let f = Fixture::example();
    let (v, stderr) = limited_balance(
        &f,
        "session.toml",
        "payload.toml",
        "max_nodes = 20000\nmax_table_mb = 1",
    );
    let s = &v["search"];
    assert_eq!(s["tail_weights"], 2, "{s}");
    let mb = s["longer_table_mb"].as_f64().unwrap();
    assert!(
        (30.0..60.0).contains(&mb),
        "the example's three-weight table is about 42 MB: {mb}"
    );
    assert!(
        stderr.contains("the exact search's tails stop at 2 weights: 3-weight tails would take")
            && stderr.contains("above [check] max_table_mb = 1;"),
        "{stderr}"
    );
}

/// A floor that fails on β alone (a 0.01° B-field requirement) while its κ meets the
/// coning requirement: the advice names the β row and its value, not κ (it used to read
/// "even a perfect correction gives κ = 1.99°" beside a 5° limit).
#[test]
fn the_floor_advice_names_the_rows_that_fail() {
    let f = Fixture::example();
    f.cap_search(20_000);
    f.replace("payload.toml", "b_field_deg = 25.0", "b_field_deg = 0.01");
    let r = f.run("balance", &["--runs", "200", "--candidates", "1", "--json"]);
    let v = json(&r);
    let floor = &v["floor"];
    assert_eq!(floor["passes"], false, "{}", r.stderr);
    let advice = floor["advice"].as_str().unwrap();
    assert!(
        advice.contains("B-field angle β") && advice.contains("(≤ 0.01°)"),
        "{advice}"
    );
    assert!(!advice.contains("coning angle κ"), "{advice}");
}

/// `balance --verify-before`: the mirror mistake fails the verdict through the
/// `installation_verified` row of every candidate, `--strict` exits 1 and the text
/// output names the row and the diagnosis.
#[test]
fn balance_with_an_inconsistent_verification_fails() {
    let f = Fixture::example();
    f.cap_search(20_000);
    let payload = f.path("payload.toml").display().to_string();
    let args = |extra: &[&'static str]| {
        let mut a = vec![
            "balance",
            "data/example/after-mirror-session.toml",
            "--payload",
            payload.as_str(),
            "--installed",
            "data/example/installed.csv",
            "--verify-before",
            "data/example/session.toml",
            "--runs",
            "200",
            "--candidates",
            "2",
            "--strict",
        ];
        a.extend_from_slice(extra);
        run(&a)
    };
    let r = args(&["--json"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let v = json(&r);
    assert_eq!(v["verification"]["consistent"], false);
    for c in v["candidates"].as_array().unwrap() {
        assert_eq!(c["passes"], false);
        let row = c["verdict"]["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["key"] == "installation_verified")
            .expect("row");
        assert_eq!(row["passes"], false);
    }
    let r = args(&[]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stdout.contains("most likely: W-M6-16 listed in L08 is in L14"),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout.contains("verdict: FAIL: installation verified"),
        "{}",
        r.stdout
    );
}

/// The ranking rule: κ decides only beyond the paired Monte Carlo noise, within it
/// fewer weights (then less mass) come first; every candidate carries κ − rank 1 with
/// its paired interval.
#[test]
fn candidates_rank_by_coning_only_beyond_the_paired_noise() {
    let v = example_balance();
    let c = v["candidates"].as_array().unwrap();
    assert!(c.len() >= 2);
    let n = |x: &serde_json::Value| x["weights"].as_array().unwrap().len();
    let first = &c[0];
    for k in c {
        let p = &k["coning_vs_rank1"];
        let d = &p["difference"];
        let (lo, hi) = (d["ci95"]["lo"].as_f64(), d["ci95"]["hi"].as_f64());
        assert!(lo.is_some() && hi.is_some(), "paired interval: {p}");
        if k["rank"] == 1 {
            assert_eq!(d["value"].as_f64(), Some(0.0), "{p}");
            continue;
        }
        if k["passes"] != first["passes"] {
            continue;
        }
        let within_noise = lo.unwrap() <= 0.0 && hi.unwrap() >= 0.0;
        if within_noise {
            // Equivalent in κ: rank 1 has no more weights (and, at equal count, no more mass).
            assert!(
                n(first) < n(k) || (n(first) == n(k) && first["added_mass_kg"].as_f64() <= k["added_mass_kg"].as_f64()),
                "rank 1 {} weights, rank {} {} weights within the noise",
                n(first),
                k["rank"],
                n(k)
            );
        } else {
            assert!(
                d["value"].as_f64().unwrap() > 0.0,
                "beyond the noise, rank 1 cones less: {p}"
            );
        }
    }
}

/// `balance --json` carries the warnings of every stage it ran: the measurement's
/// (the example's two outliers) before the workflow's.
#[test]
fn balance_json_keeps_the_measurements_warnings() {
    let w: Vec<&str> = example_balance()["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(w.len() >= 2, "{w:#?}");
    assert!(w[0].contains("periods.csv:75") && w[0].contains("outlier"), "{w:#?}");
    assert!(w[1].contains("periods.csv:110"), "{w:#?}");
}
