//! Honest uncertainty to the last input (docs/measurement.md): axis alignment, the
//! calibrated χ², partial measurements, Monte Carlo draws that never fall back, and
//! tolerance inputs that cannot be propagated.

use crate::util::{Fixture, assert_bad_input, json, run};

/// The orientation blocks of the example session, keyed by name, with the rest.
fn keep_orientations(f: &Fixture, keep: &[&str]) {
    let text = f.read("session.toml");
    let mut out = String::new();
    for (i, block) in text.split("[[orientation]]").enumerate() {
        if i == 0 {
            out.push_str(block);
            continue;
        }
        let name = block
            .lines()
            .find_map(|l| l.strip_prefix("name = \""))
            .and_then(|l| l.strip_suffix('"'))
            .expect("orientation name");
        if keep.contains(&name) {
            out.push_str("[[orientation]]");
            out.push_str(block);
        } else if let Some(rest) = block.find("[periods]").map(|i| &block[i..]) {
            out.push_str(rest);
        }
    }
    f.write("session.toml", &out);
}

fn measure_json(f: &Fixture) -> (serde_json::Value, String) {
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "4000"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    (json(&r), r.stderr)
}

#[test]
fn three_axes_in_the_xz_plane_determine_ixx_izz_pxz_exactly() {
    let full = Fixture::example();
    let (vf, _) = measure_json(&full);
    let f = Fixture::example();
    keep_orientations(&f, &["Ixx", "Izz", "Axz"]);
    let (v, stderr) = measure_json(&f);
    let inertia = &v["inertia"];
    assert_eq!(
        inertia["determined"],
        serde_json::json!([true, false, true, false, true, false])
    );
    for i in [0, 2, 4] {
        let (a, b) = (
            inertia["value"][i].as_f64().unwrap(),
            vf["inertia"]["value"][i].as_f64().unwrap(),
        );
        // Eq 4.26 uses the same three moments in the full six-axis solution.
        assert!((a - b).abs() <= 1e-12 * b.abs(), "element {i}: {a} vs {b}");
        assert!(inertia["u"][i].is_number() && inertia["mc"]["u"][i].is_number());
    }
    for i in [1, 3, 5] {
        assert!(inertia["value"][i].is_null() && inertia["u"][i].is_null() && inertia["mc"]["value"][i].is_null());
        assert!(inertia["covariance"][i].as_array().unwrap().iter().all(|c| c.is_null()));
        assert!(inertia["covariance"][0][i].is_null());
    }
    assert!(v["principal"]["moments"][0].is_null() && v["principal"]["ratio_zz_xx"]["value"].is_null());
    assert!(inertia["chi2"].is_null());
    assert!(
        stderr.contains("partial measurement") && stderr.contains("Iyy, Pxy, Pyz not determined"),
        "{stderr}"
    );
    // Balancing needs the full tensor: refused, naming what is missing and what completes it.
    let b = f.run("balance", &["--json"]);
    assert_eq!(b.code, 2, "{}", b.stderr);
    let e = json(&b);
    let msg = e["error"]["message"].as_str().unwrap();
    assert!(
        msg.contains("not Iyy, Pxy, Pyz") && msg.contains("add the orientation(s)"),
        "{msg}"
    );
    assert_eq!(e["error"]["key"], "orientation");
    for cmd in ["report", "balance"] {
        let r = f.run(cmd, &[]);
        assert_bad_input(&r, &["partial measurement", "spinbal plan --design"]);
    }
}

#[test]
fn one_diagonal_axis_alone_names_the_combination_it_determines() {
    let f = Fixture::example();
    keep_orientations(&f, &["Axz"]);
    let (v, stderr) = measure_json(&f);
    assert_eq!(
        v["inertia"]["determined"],
        serde_json::json!([false, false, false, false, false, false])
    );
    assert!(stderr.contains("−0.5 Ixx − 0.5 Izz + Pxz"), "{stderr}");
}

#[test]
fn dependent_axes_make_a_partial_measurement() {
    let f = Fixture::example();
    f.replace(
        "session.toml",
        "axis = [0.7071067812, 0.7071067812, 0]",
        "axis = [1, 0, 0]",
    );
    let (v, stderr) = measure_json(&f);
    assert_eq!(
        v["inertia"]["determined"],
        serde_json::json!([true, true, true, false, true, true])
    );
    assert!(stderr.contains("Pxy not determined"), "{stderr}");
    // The repeated x axis is redundant: one degree of freedom for the χ².
    assert_eq!(v["inertia"]["chi2"]["dof"], 1);
    let r = f.run("balance", &[]);
    assert_bad_input(&r, &["not Pxy", "add the orientation(s) axis [0.7071, 0.7071, 0.0000]"]);
}

#[test]
fn axis_alignment_is_in_the_budget_and_its_absence_is_warned() {
    let f = Fixture::example();
    let (with, stderr) = measure_json(&f);
    assert!(!stderr.contains("axis_u_deg"), "{stderr}");
    let budget = with["budget"].as_array().unwrap();
    let row = budget
        .iter()
        .find(|b| b["input"] == "axis alignment [Axz]")
        .expect("budget row");
    assert!(row["share"][4].as_f64().unwrap() > 0.3, "{row}");
    f.write(
        "session.toml",
        &f.read("session.toml").replace("axis_u_deg = 0.1\n", ""),
    );
    let (without, stderr) = measure_json(&f);
    assert!(
        stderr.contains("no `axis_u_deg`") && stderr.contains("u(Pxz)"),
        "{stderr}"
    );
    let ratio = with["inertia"]["u"][4].as_f64().unwrap() / without["inertia"]["u"][4].as_f64().unwrap();
    assert!((1.3..1.6).contains(&ratio), "u(Pxz) ratio {ratio}");
    // An orientation's own value overrides its fixture's.
    f.replace(
        "session.toml",
        "fixture = \"45deg\"",
        "fixture = \"45deg\"\naxis_u_deg = 0.3",
    );
    let (over, _) = measure_json(&f);
    assert!(over["inertia"]["u"][4].as_f64().unwrap() > 2.0 * without["inertia"]["u"][4].as_f64().unwrap());
}

#[test]
fn the_chi2_document_has_value_dof_and_p() {
    let f = Fixture::example();
    let (v, _) = measure_json(&f);
    assert!(v["inertia"]["chi2"].is_null(), "six axes: no redundancy");
    // A seventh axis repeating Ixx, with its own readings: redundant and consistent.
    let periods = f.read("periods.csv");
    let extra: String = periods
        .lines()
        .filter(|l| l.starts_with("Ixx,"))
        .map(|l| format!("{}\n", l.replacen("Ixx,", "Ixx2,", 1)))
        .collect();
    f.write("periods.csv", &format!("{periods}{extra}"));
    f.replace(
        "session.toml",
        "[periods]",
        "[[orientation]]\nname = \"Ixx2\"\nfixture = \"horizontal\"\naxis = [1, 0, 0]\nthrough_m = [0, 0, 0]\n\n[periods]",
    );
    let (v, stderr) = measure_json(&f);
    let c = &v["inertia"]["chi2"];
    assert_eq!(c["dof"], 1, "{c}");
    assert!(
        c["value"].as_f64().unwrap() < 1e-9,
        "identical readings leave no residual: {c}"
    );
    assert!(c["p"].as_f64().unwrap() > 0.99);
    assert!(!stderr.contains("inconsistent"));
    // The same readings typed into the x axis but mounted on y: flagged, naming the set.
    let f2 = Fixture::example();
    f2.write(
        "periods.csv",
        &format!(
            "{}{}",
            f2.read("periods.csv"),
            periods
                .lines()
                .filter(|l| l.starts_with("Izz,"))
                .map(|l| format!("{}\n", l.replacen("Izz,", "Ixx2,", 1)))
                .collect::<String>()
        ),
    );
    f2.replace(
        "session.toml",
        "[periods]",
        "[[orientation]]\nname = \"Ixx2\"\nfixture = \"horizontal\"\naxis = [1, 0, 0]\nthrough_m = [0, 0, 0]\n\n[periods]",
    );
    let (v, stderr) = measure_json(&f2);
    assert!(v["inertia"]["chi2"]["p"].as_f64().unwrap() < 0.01);
    assert!(
        stderr.contains("inconsistent")
            && stderr.contains("largest standardised residual")
            && stderr.contains("wrong set"),
        "{stderr}"
    );
}

#[test]
fn absurd_tolerances_are_refused_naming_the_key_and_the_limit() {
    let cases: [(&str, &str, &str, &[&str]); 7] = [
        (
            "session.toml",
            "u_m = [5e-05, 5e-05, 5e-05]",
            "u_m = [1e17, 5e-05, 5e-05]",
            &["com.u_m", "0.01 m"],
        ),
        ("session.toml", "u_kg = 0.0005", "u_kg = 1e18", &["mass.u_kg", "10 %"]),
        (
            "session.toml",
            "timer_u_s = 0.0003",
            "timer_u_s = 0",
            &["table.timer_u_s", "positive"],
        ),
        (
            "session.toml",
            "axis_u_deg = 0.1",
            "axis_u_deg = 10",
            &["fixture[0].axis_u_deg", "2°"],
        ),
        (
            "session.toml",
            "inertia_u_kg_m2 = 3e-06",
            "inertia_u_kg_m2 = 1e300",
            &["table.calibration.inertia_u_kg_m2"],
        ),
        (
            "weights.csv",
            "B-M6-06,brass,0.00145,0.00002",
            "B-M6-06,brass,0.00145,1e18",
            &["weights.csv:2", "mass_u_kg"],
        ),
        (
            "payload.toml",
            "[requirements]",
            "[check]\nhole_position_u_m = 1e18\n\n[requirements]",
            &[
                "payload.toml: key `check.hole_position_u_m` = 1e18",
                "the unit is metres",
            ],
        ),
    ];
    for (file, from, to, fragments) in cases {
        let f = Fixture::example();
        f.replace(file, from, to);
        let before = f.read(file);
        let r = f.run("balance", &["--strict"]);
        assert_bad_input(&r, fragments);
        assert_eq!(f.read(file), before, "{file} unchanged");
    }
}

#[test]
fn unknown_keys_are_refused_with_the_nearest_known_one() {
    let f = Fixture::example();
    f.replace("session.toml", "axis_u_deg = 0.1", "axis_u_degs = 0.1");
    let r = run(&["measure", &f.session()]);
    assert_bad_input(&r, &["unknown field `axis_u_degs`", "did you mean `axis_u_deg`?"]);
    let f = Fixture::example();
    f.replace(
        "payload.toml",
        "[requirements]",
        "[dispersion.mass_properties]\nmoi_error = 0.5\n\n[requirements]",
    );
    let r = f.run("balance", &[]);
    assert_bad_input(&r, &["dispersion.mass_properties", "scenarios"]);
}

#[test]
fn every_study_reports_its_rejected_draws() {
    let f = Fixture::example();
    f.cap_search(20_000);
    let r = f.run("balance", &["--json", "--runs", "200", "--candidates", "2"]);
    let v = json(&r);
    for study in [&v["unbalanced"], &v["candidates"][0], &v["candidates"][1]] {
        let rows = study["verdict"]["rows"].as_array().unwrap();
        let row = rows
            .iter()
            .find(|r| r["key"] == "rejected_draws")
            .expect("rejected_draws row");
        assert_eq!(row["value"], 0.0, "the example's covariance keeps every draw");
        assert_eq!(row["passes"], true);
        assert_eq!(study["rejected_draws"], 0.0);
    }
    assert_eq!(v["floor"]["rejected_draws"], 0.0);
    let s = run(&[
        "simulate",
        "data/scenarios/thesis-baseline.toml",
        "--runs",
        "100",
        "--json",
    ]);
    let sv = json(&s);
    assert!(
        sv["verdict"]["rows"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r["key"] == "rejected_draws")
    );
    assert_eq!(sv["rejected_draws"], 0.0);
}

/// u of the six tensor entries from `measure --json` of `session` in the fixture.
fn tensor_u(f: &Fixture, session: &str) -> Vec<f64> {
    let r = run(&[
        "measure",
        f.path(session).to_str().unwrap(),
        "--json",
        "--mc-draws",
        "0",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    json(&r)["inertia"]["u"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u.as_f64().unwrap())
        .collect()
}

/// A bigger input u never gives a smaller output u: each session uncertainty raised
/// step by step up to its limit (docs/measurement.md, "Uncertainty budget") raises or
/// keeps every tensor entry's u — the central-difference Jacobian keeps the term at
/// every accepted size.
#[test]
fn a_bigger_input_u_never_gives_a_smaller_output_u() {
    let ladders: [(&str, &[&str]); 4] = [
        (
            "u_m = [5e-05, 5e-05, 5e-05]",
            &["5e-4", "2e-3", "5e-3", "0.01"]
                .map(|u| format!("u_m = [{u}, {u}, {u}]"))
                .map(|s| &*s.leak()),
        ),
        ("u_kg = 0.0005", &["u_kg = 0.005", "u_kg = 0.05", "u_kg = 0.3"]),
        (
            "inertia_u_kg_m2 = 3e-06",
            &[
                "inertia_u_kg_m2 = 3e-05",
                "inertia_u_kg_m2 = 3e-04",
                "inertia_u_kg_m2 = 6e-04",
            ],
        ),
        (
            "timer_u_s = 0.0003",
            &["timer_u_s = 0.001", "timer_u_s = 0.003", "timer_u_s = 0.01"],
        ),
    ];
    let shipped = tensor_u(&Fixture::example(), "session.toml");
    for (from, steps) in ladders {
        let mut last = shipped.clone();
        for to in steps {
            let f = Fixture::example();
            f.replace("session.toml", from, to);
            let u = tensor_u(&f, "session.toml");
            for (i, (a, b)) in last.iter().zip(&u).enumerate() {
                assert!(b >= &(a * (1.0 - 1e-9)), "{to}: u of entry {i} fell from {a} to {b}");
            }
            last = u;
        }
    }
}

/// A CAD prior's u raised toward its limit makes the fused u rise to the measured one
/// (a prior that says nothing changes nothing); beyond the limit it is refused by key.
#[test]
fn a_prior_with_huge_u_changes_nothing_and_beyond_its_limit_is_refused() {
    let fused_ixx = |rel: &str| -> (f64, f64) {
        let f = Fixture::example();
        f.replace("session-cad.toml", "moi_u_rel = 0.02", &format!("moi_u_rel = {rel}"));
        let r = run(&[
            "measure",
            f.path("session-cad.toml").to_str().unwrap(),
            "--json",
            "--mc-draws",
            "0",
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let row = json(&r)["prior"]["rows"][0].clone();
        (row["fused_u"].as_f64().unwrap(), row["measured_u"].as_f64().unwrap())
    };
    let mut last = 0.0;
    for rel in ["0.001", "0.02", "0.2", "1"] {
        let (fused, measured) = fused_ixx(rel);
        assert!(
            fused >= last && fused <= measured * (1.0 + 1e-12),
            "moi_u_rel = {rel}: {fused} after {last}"
        );
        last = fused;
        // NOTE: 10⁻⁴, not 10⁻⁷: the prior's CoM z (u 0.5 mm) stays fused, and its
        // correlation with Ixx keeps a share of the reduction.
        if rel == "1" {
            assert!((fused - measured).abs() <= 1e-4 * measured, "{fused} vs {measured}");
        }
    }
    for (from, to, key) in [
        ("moi_u_rel = 0.02", "moi_u_rel = 1e300", "prior.moi_u_rel"),
        ("poi_u_kg_m2 = 3e-6", "poi_u_kg_m2 = 1", "prior.poi_u_kg_m2"),
        ("mass_u_rel = 0.01", "mass_u_rel = 2", "prior.mass_u_rel"),
    ] {
        let f = Fixture::example();
        f.replace("session-cad.toml", from, to);
        let before = f.read("session-cad.toml");
        let r = run(&["measure", f.path("session-cad.toml").to_str().unwrap()]);
        assert_bad_input(&r, &["session-cad.toml", key, "says nothing"]);
        assert_eq!(f.read("session-cad.toml"), before);
    }
}
