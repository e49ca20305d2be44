use crate::util::{Fixture, json, run};

#[test]
fn measure_json_has_the_contract_keys() {
    let r = run(&["measure", "data/example/session.toml", "--json", "--mc-draws", "20000"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    assert!(v["mass_kg"]["value"].is_number() && v["mass_kg"]["u"].is_number());
    assert_eq!(v["com_m"]["value"].as_array().unwrap().len(), 3);
    assert_eq!(v["com_m"]["u"].as_array().unwrap().len(), 3);
    let inertia = &v["inertia"];
    assert_eq!(
        inertia["order"],
        serde_json::json!(["Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz"])
    );
    for k in ["value", "u"] {
        assert_eq!(inertia[k].as_array().unwrap().len(), 6);
        assert_eq!(inertia["mc"][k].as_array().unwrap().len(), 6);
    }
    let cov = inertia["covariance"].as_array().unwrap();
    assert_eq!(cov.len(), 6);
    assert!(cov.iter().all(|r| r.as_array().unwrap().len() == 6));
    assert_eq!(v["principal"]["moments"].as_array().unwrap().len(), 3);
    assert!(v["principal"]["tilt_deg"]["value"].is_number() && v["principal"]["tilt_deg"]["u"].is_number());
    // The example has two outliers; they are warnings, in JSON and on stderr.
    let w = v["warnings"].as_array().unwrap();
    assert!(w.iter().any(|x| x.as_str().unwrap().contains("outlier")));
    assert!(r.stderr.contains("outlier"));
}

#[test]
fn measure_is_deterministic_and_excluding_an_outlier_changes_the_set() {
    let a = run(&["measure", "data/example/session.toml", "--json", "--mc-draws", "5000"]);
    let b = run(&["measure", "data/example/session.toml", "--json", "--mc-draws", "5000"]);
    assert_eq!(a.stdout, b.stdout);
    let c = run(&[
        "measure",
        "data/example/session.toml",
        "--json",
        "--mc-draws",
        "5000",
        "--exclude",
        "Izz:75",
    ]);
    assert_eq!(c.code, 0);
    let sets = json(&c)["sets"].as_array().unwrap().clone();
    let izz = sets.iter().find(|s| s["name"] == "Izz").unwrap();
    assert_eq!(izz["n"], 9);
    assert_eq!(izz["excluded_lines"], serde_json::json!([75]));
}

#[test]
fn human_summary_lists_sets_tensor_and_principal() {
    let r = run(&["measure", "data/example/session.toml", "--mc-draws", "2000"]);
    assert_eq!(r.code, 0);
    for s in ["tare-45deg", "Pxy", "principal-axis tilt", "Izz/Ixx", "outlier line 75"] {
        assert!(r.stdout.contains(s), "missing {s}");
    }
}

#[test]
fn given_stiffness_session_works() {
    let f = Fixture::example();
    f.replace(
        "session.toml",
        "[table.calibration]\ninertia_kg_m2 = 0.00612\ninertia_u_kg_m2 = 3e-06\nempty_set = \"empty\"\nloaded_set = \"calibration\"\n",
        "",
    );
    f.replace(
        "session.toml",
        "timer_u_s = 0.0003",
        "timer_u_s = 0.0003\nstiffness_nm_per_rad = 0.31\nstiffness_u = 0.0002",
    );
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "2000"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    // The calibration sets are now unused: a warning, not an error.
    assert!(v["warnings"].to_string().contains("not used"));
}

#[test]
fn plan_reports_repeats_for_a_target() {
    let r = run(&[
        "plan",
        "data/example/session.toml",
        "--moi-rel",
        "0.0005",
        "--poi",
        "1e-6",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let rows = json(&r)["plan"].as_array().unwrap().clone();
    assert_eq!(rows.len(), 6);
    let pxy = rows.iter().find(|x| x["element"] == "Pxy").unwrap();
    assert!(pxy["repeats_per_set"].as_u64().unwrap() > 10);
}
