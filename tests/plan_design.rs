//! `plan --design`: the orientation planner's JSON contract and pasteable block.

use crate::util::{json, run};

#[test]
fn plan_design_json_has_the_contract_keys() {
    let r = run(&["plan", "data/example/session.toml", "--design", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    let d = &v["design"];
    assert_eq!(d["readings"], 60);
    let o = d["orientations"].as_array().unwrap();
    assert!(o.len() >= 6);
    for x in o {
        assert!(x["name"].is_string() && x["fixture"].is_string());
        assert_eq!(x["axis"].as_array().unwrap().len(), 3);
        assert!(x["repeats"].as_u64().unwrap() >= 3);
    }
    let total: u64 = o.iter().map(|x| x["repeats"].as_u64().unwrap()).sum();
    assert_eq!(total, 60);
    for k in ["Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz"] {
        assert!(d["predicted_u"][k].as_f64().unwrap() > 0.0, "{k}");
        assert!(d["current_u"][k].as_f64().unwrap() > 0.0, "{k}");
    }
    // The planned design beats the session's on every POI.
    for k in ["Pxy", "Pxz", "Pyz"] {
        assert!(d["predicted_u"][k].as_f64() < d["current_u"][k].as_f64(), "{k}");
    }
    assert!(v["orientation_toml"].as_str().unwrap().contains("[[orientation]]"));
}

#[test]
fn plan_design_budget_and_pasteable_block() {
    let r = run(&[
        "plan",
        "data/example/session.toml",
        "--design",
        "--budget-readings",
        "90",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout.contains("90 body readings") && r.stdout.contains("[[orientation]]"),
        "{}",
        r.stdout
    );
    let r = run(&[
        "plan",
        "data/example/session.toml",
        "--design",
        "--budget-readings",
        "10",
    ]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("at least 18 readings"), "{}", r.stderr);
}

/// The planned block, pasted into the session in place of its orientations, with
/// synthetic periods, is a session `measure` accepts.
#[test]
fn the_planned_block_is_a_valid_session() {
    let r = run(&["plan", "data/example/session.toml", "--design", "--json"]);
    let v = json(&r);
    let block = v["orientation_toml"].as_str().unwrap();
    let text = std::fs::read_to_string("data/example/session.toml").unwrap();
    let head = text.split("[[orientation]]").next().unwrap();
    let pasted = format!("{head}{block}\n[periods]\nfile = \"periods.csv\"\n");
    let parsed: toml::Value = toml::from_str(&pasted).unwrap();
    assert_eq!(
        parsed["orientation"].as_array().unwrap().len(),
        v["design"]["orientations"].as_array().unwrap().len()
    );
}

/// The payload's tolerances weight the design: the POIs get no worse.
#[test]
fn plan_design_tolerances_weight_the_pois() {
    let w = json(&run(&[
        "plan",
        "data/example/session.toml",
        "--design",
        "--poi",
        "2e-6",
        "--ixx-iyy",
        "1e-5",
        "--json",
    ]));
    let e = json(&run(&["plan", "data/example/session.toml", "--design", "--json"]));
    let u = |v: &serde_json::Value, k: &str| v["design"]["predicted_u"][k].as_f64().unwrap();
    let poi = |v: &serde_json::Value| ["Pxy", "Pxz", "Pyz"].iter().map(|k| u(v, k).powi(2)).sum::<f64>();
    assert!(poi(&w) <= poi(&e) * 1.000001);
    let r = run(&["plan", "data/example/session.toml", "--design", "--ixx-iyy", "0"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--ixx-iyy 0"), "{}", r.stderr);
}

fn phi(v: &serde_json::Value) -> f64 {
    let u = |k: &str| v["design"]["predicted_u"][k].as_f64().unwrap();
    u("Pxy").powi(2) + u("Pxz").powi(2) + u("Pyz").powi(2) + u("ixx_minus_iyy").powi(2)
}

/// The fixture-change budget: the JSON says the changes used, a budget is respected,
/// and a tight one costs u (here nothing: the example's plan already needs one change).
#[test]
fn plan_design_respects_a_fixture_change_budget() {
    let loose = json(&run(&["plan", "data/example/session.toml", "--design", "--json"]));
    assert_eq!(loose["design"]["current_fixture_changes"], 2);
    assert_eq!(loose["design"]["fixture_changes"], 1);
    assert!(loose["design"]["budget_changes"].is_null());
    let r = run(&[
        "plan",
        "data/example/session.toml",
        "--design",
        "--budget-changes",
        "1",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let tight = json(&r);
    assert!(tight["design"]["fixture_changes"].as_u64().unwrap() <= 1);
    assert_eq!(tight["design"]["budget_changes"], 1);
    assert!(phi(&tight) >= phi(&loose) * (1.0 - 1e-12));
    let r = run(&["plan", "data/example/session.toml", "--design", "--budget-changes", "0"]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("--budget-changes 0") && r.stderr.contains("at most 1 fixture"),
        "{}",
        r.stderr
    );
}

/// With the CAD prior the predicted u are posterior u, never above the readings alone;
/// the output says so, and which σ of one reading it used.
#[test]
fn plan_design_uses_the_sessions_prior_and_says_so() {
    let v = json(&run(&["plan", "data/example/session-cad.toml", "--design", "--json"]));
    let p = &v["design"]["prior"];
    assert_eq!(p["used"], true);
    assert_eq!(p["fused"], serde_json::json!(["Ixx", "Iyy", "Izz", "com_z"]));
    for k in ["Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz", "ixx_minus_iyy"] {
        let (post, alone) = (
            v["design"]["predicted_u"][k].as_f64().unwrap(),
            p["predicted_u_without"][k].as_f64().unwrap(),
        );
        assert!(post <= alone * (1.0 + 1e-12), "{k}: {post} > {alone}");
    }
    let n = &v["design"]["noise"];
    assert_eq!(n["dof"], 54);
    assert!(
        ["pooled", "timer_floor"].contains(&n["source"].as_str().unwrap()),
        "{n}"
    );
    let v = json(&run(&["plan", "data/example/session.toml", "--design", "--json"]));
    assert_eq!(v["design"]["prior"], serde_json::json!({ "used": false }));
    let r = run(&["plan", "data/example/session-cad.toml", "--design"]);
    assert!(
        r.stdout.contains("with the CAD prior (fused Ixx, Iyy, Izz, com_z)"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("readings alone"), "{}", r.stdout);
}
