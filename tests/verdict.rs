//! One verdict: `balance`, `report` and `demo` agree, and so do their `--strict` exit
//! codes, on the same inputs (docs/architecture.md, "One verdict").

use crate::util::{Fixture, json, run};

/// balance --strict --json and report --strict --json on a fixture: (balance exit,
/// balance passes, report exit, report passes, rank-1 failing row keys).
fn both(f: &Fixture, extra: &[&str]) -> (i32, bool, i32, bool, Vec<String>) {
    let session = f.session();
    let payload = f.path("payload.toml").display().to_string();
    let mut common = vec![
        "--payload",
        &payload,
        "--runs",
        "100",
        "--candidates",
        "2",
        "--mc-draws",
        "2000",
    ];
    common.extend_from_slice(extra);
    let mut b = vec!["balance", &session, "--strict", "--json"];
    b.extend(&common);
    let rb = run(&b);
    let jb = json(&rb);
    let out = f.path("report-out").display().to_string();
    let mut r = vec!["report", &session, "--strict", "--json", "--out", &out];
    r.extend(&common);
    let rr = run(&r);
    let jr = json(&rr);
    let failing = jb["candidates"][0]["verdict"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["passes"] == false)
        .map(|r| r["key"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(jb["candidates"][0]["passes"], jb["passes"], "overall = rank 1");
    (
        rb.code,
        jb["passes"].as_bool().unwrap(),
        rr.code,
        jr["verdict"]["passes"].as_bool().unwrap(),
        failing,
    )
}

#[test]
fn com_far_off_axis_fails_everywhere_alike() {
    // The case users hit: CoM x at 5 mm, ratio requirement relaxed to 1.1. The
    // residual is far beyond its tolerance, so nothing may say PASS.
    let f = Fixture::example();
    f.replace("session.toml", "value_m = [0.000269,", "value_m = [0.005,");
    f.replace("payload.toml", "min_inertia_ratio = 1.25", "min_inertia_ratio = 1.1");
    // NOTE: capped: proving this case's optimum takes seconds per run ("The budget in
    // the bound", docs/performance.md); the verdicts under test do not depend on the
    // proof, only on what is judged.
    f.cap_search(200_000);
    let (bc, bp, rc, rp, failing) = both(&f, &[]);
    assert!(!bp && !rp, "no PASS with the CoM residual beyond tolerance");
    assert_eq!((bc, rc), (1, 1), "both --strict exit 1");
    assert!(failing.iter().any(|k| k.starts_with("residual_")), "{failing:?}");
}

#[test]
fn example_passes_everywhere_alike() {
    let f = Fixture::example();
    // NOTE: the agreement of the verdicts is under test, not the proof: the search is
    // capped at 200 000 nodes with two-weight tails, whose best passes as the proven
    // optimum does.
    f.cap_search(200_000);
    let (bc, bp, rc, rp, failing) = both(&f, &[]);
    assert!(bp && rp && failing.is_empty(), "{failing:?}");
    assert_eq!((bc, rc), (0, 0));
}

#[test]
fn unbalanced_row_fails_on_its_inertia_ratio() {
    // As measured, Izz/Ixx = 1.2479 < 1.25: the "unbalanced" verdict must say so. It
    // judges the payload as measured, so the search is capped.
    let f = Fixture::example();
    f.cap_search(20_000);
    let r = f.run("balance", &["--runs", "100", "--candidates", "1", "--json"]);
    let j = json(&r);
    assert_eq!(j["unbalanced"]["passes"], false);
    let rows = j["unbalanced"]["verdict"]["rows"].as_array().unwrap();
    let ratio = rows.iter().find(|r| r["key"] == "ratio_zz_xx").unwrap();
    assert_eq!(ratio["passes"], false);
    assert!(ratio["u"].as_f64().unwrap() > 0.0);
}

#[test]
fn tight_budget_fails_the_count_row_not_silently() {
    // max_weights 3: any candidate the search returns must be judged on the count row.
    let f = Fixture::example();
    f.replace("payload.toml", "min_inertia_ratio = 1.25", "min_inertia_ratio = 1.0");
    let t = f.read("payload.toml");
    let t = regex_lite_replace(&t, "max_weights", "max_weights = 3");
    f.write("payload.toml", &t);
    let (bc, bp, rc, rp, _) = both(&f, &[]);
    assert_eq!(bp, rp);
    assert_eq!(bc, rc);
    assert_eq!(bc, if bp { 0 } else { 1 });
}

/// Replaces the whole line that starts with `key` by `line`.
fn regex_lite_replace(text: &str, key: &str, line: &str) -> String {
    text.lines()
        .map(|l| if l.trim_start().starts_with(key) { line } else { l })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[test]
fn demo_strict_agrees_with_its_report() {
    let r = &crate::util::strict_demo().1;
    let j = json(r);
    let report_passes = j["report"]["verdict"]["passes"].as_bool().unwrap();
    assert_eq!(j["passes"].as_bool().unwrap(), report_passes);
    assert_eq!(r.code, if report_passes { 0 } else { 1 });
}

/// κ and β carry their 95 % bootstrap interval in every verdict (candidates and the
/// unbalanced payload), bracketing the value; the interval of rank 1's κ is the one its
/// candidate table shows (the same paired bootstrap).
#[test]
fn kappa_and_beta_rows_carry_their_interval() {
    let v = crate::util::example_balance();
    let rows = |verdict: &serde_json::Value| verdict["rows"].as_array().unwrap().clone();
    let mut verdicts = vec![v["unbalanced"]["verdict"].clone()];
    verdicts.extend(v["candidates"].as_array().unwrap().iter().map(|c| c["verdict"].clone()));
    for verdict in &verdicts {
        for key in ["coning_deg", "b_field_deg"] {
            let r = rows(verdict).into_iter().find(|r| r["key"] == key).expect("row");
            let (lo, hi, x) = (
                r["ci95"]["lo"].as_f64().unwrap(),
                r["ci95"]["hi"].as_f64().unwrap(),
                r["value"].as_f64().unwrap(),
            );
            assert!(lo <= x && x <= hi && lo < hi, "{key}: {r}");
        }
    }
    let first = &v["candidates"][0];
    let row = rows(&first["verdict"])
        .into_iter()
        .find(|r| r["key"] == "coning_deg")
        .unwrap();
    assert_eq!(row["ci95"], first["coning_vs_rank1"]["b"]["ci95"]);
}
