//! `measure` with a CAD prior: the `prior` key of the JSON contract, the side-by-side
//! table, and the physical-consistency exit code.

use crate::util::{json, run};

#[test]
fn measure_json_says_whether_a_prior_was_used() {
    let r = run(&["measure", "data/example/session.toml", "--json", "--mc-draws", "2000"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(json(&r)["prior"], serde_json::json!({ "used": false }));

    let r = run(&[
        "measure",
        "data/example/session-cad.toml",
        "--json",
        "--mc-draws",
        "2000",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    let p = &v["prior"];
    assert_eq!(p["used"], true);
    assert_eq!(p["fused"], serde_json::json!(["Ixx", "Iyy", "Izz", "com_z"]));
    assert_eq!(p["cad"].as_array().unwrap().len(), 6);
    // Eq 4.20 with Pxy = ∫xy dm = −(tensor element).
    assert_eq!(p["cad"][3].as_f64(), Some(1.3e-5));
    let en = p["en"].as_array().unwrap();
    assert_eq!(en.len(), 6);
    assert!(en.iter().all(|e| e.as_f64().unwrap().abs() < 3.0), "{en:?}");
    // The inertia key keeps its shape and holds the fused tensor.
    for k in ["order", "value", "u", "covariance", "mc"] {
        assert!(!v["inertia"][k].is_null(), "{k}");
    }
    let fused: Vec<f64> = (0..6).map(|i| p["rows"][i]["fused"].as_f64().unwrap()).collect();
    let value: Vec<f64> = (0..6).map(|i| v["inertia"]["value"][i].as_f64().unwrap()).collect();
    assert_eq!(fused, value);
}

#[test]
fn measure_prints_measured_cad_and_fused_side_by_side() {
    let r = run(&["measure", "data/example/session-cad.toml", "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for s in [
        "CAD prior",
        "fused Ixx, Iyy, Izz, com_z",
        "measured ± u",
        "CAD ± u",
        "fused ± u",
        "E_n",
    ] {
        assert!(r.stdout.contains(s), "{s}:\n{}", r.stdout);
    }
    let r = run(&["measure", "data/example/session.toml", "--mc-draws", "0"]);
    assert!(r.stdout.contains("CAD prior: none"), "{}", r.stdout);
}

#[test]
fn a_bad_prior_key_is_bad_input() {
    let f = crate::util::Fixture::example();
    f.replace("session-cad.toml", "use = [\"moments\", \"com_z\"]", "use = [\"Ixz\"]");
    let r = run(&[
        "measure",
        f.path("session-cad.toml").to_str().unwrap(),
        "--mc-draws",
        "0",
    ]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("prior.use") && r.stderr.contains("unknown quantity"),
        "{}",
        r.stderr
    );
}

#[test]
fn a_tensor_violating_the_triangle_inequality_beyond_3u_exits_2() {
    use spinbal::measure::synth::Truth;
    let dir = tempfile::tempdir().unwrap();
    let mut t = Truth::example_like();
    t.tensor = [0.0066, 0.0066, 0.0134, 0.0, 0.0, 0.0];
    let p = t.write(dir.path(), &mut spinbal::random::run_rng(5, 5)).unwrap();
    let r = run(&["measure", p.to_str().unwrap(), "--mc-draws", "0"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("I1 + I2 ≥ I3") && r.stderr.contains("not physical"),
        "{}",
        r.stderr
    );
}

/// The report's measurement section shows the prior: measured, CAD and fused side by
/// side; without a prior it says none was used.
#[test]
fn report_measurement_section_shows_the_prior() {
    let d = tempfile::tempdir().unwrap();
    // The measurement section is under test: the search is capped.
    let f = crate::util::Fixture::example();
    f.cap_search(20_000);
    let payload = f.path("payload.toml").display().to_string();
    for (session, expect) in [
        ("data/example/session-cad.toml", "CAD prior ("),
        ("data/example/session.toml", "CAD prior: none"),
    ] {
        let out = d.path().join(session.replace('/', "_"));
        let r = crate::util::run(&[
            "report",
            session,
            "--payload",
            &payload,
            "--runs",
            "20",
            "--candidates",
            "1",
            "--mc-draws",
            "2000",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        assert!(md.contains(expect), "{session}: {expect}");
    }
}

/// A fused CAD entry the measurement contradicts (|E_n| > 3) fails the verdict of
/// `balance --strict` (exit 1, the `prior_agrees` row), and its warning is in the JSON
/// warnings; an agreeing prior passes the same row.
#[test]
fn a_fused_prior_the_measurement_contradicts_fails_the_verdict() {
    let f = crate::util::Fixture::example();
    f.cap_search(20_000);
    let balance = |session: &str| {
        run(&[
            "balance",
            f.path(session).to_str().unwrap(),
            "--payload",
            f.path("payload.toml").to_str().unwrap(),
            "--runs",
            "200",
            "--candidates",
            "1",
            "--mc-draws",
            "0",
            "--strict",
            "--json",
        ])
    };
    let prior_row = |v: &serde_json::Value| {
        v["candidates"][0]["verdict"]["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["key"] == "prior_agrees")
            .cloned()
            .expect("a prior_agrees row")
    };
    let r = balance("session-cad.toml");
    let v = json(&r);
    assert_eq!(prior_row(&v)["passes"], true, "{}", r.stderr);

    // Izz of the CAD model 9 % high: fused, and 4–5 σ from the measurement.
    f.replace("session-cad.toml", "0.013255, 0.000013", "0.014500, 0.000013");
    let r = balance("session-cad.toml");
    assert_eq!(r.code, 1, "{}", r.stderr);
    let v = json(&r);
    let row = prior_row(&v);
    assert_eq!(row["passes"], false, "{row}");
    assert!(row["value"].as_f64().unwrap() > 3.0, "{row}");
    assert!(
        v["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("Izz") && w.as_str().unwrap().contains("and it was fused")),
        "{:#?}",
        v["warnings"]
    );
}
