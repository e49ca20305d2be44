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
    for s in [
        "tare-45deg",
        "Pxy",
        "principal-axis tilt",
        "Izz/Ixx",
        "outlier at line 75 (kept)",
    ] {
        assert!(r.stdout.contains(s), "missing {s}");
    }
}

#[test]
fn given_stiffness_session_works() {
    let f = Fixture::example();
    f.given_stiffness(0.31, 0.0002);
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

/// A set given as beam-crossing timestamps of one long oscillation (with amplitudes):
/// fitted over the cycles, far more precise than single periods.
#[test]
fn timestamp_set_end_to_end() {
    let f = Fixture::example();
    f.filter_periods(|l| !l.starts_with("Izz,"));
    f.replace(
        "session.toml",
        "file = \"periods.csv\"",
        "file = \"periods.csv\"\ntimestamps_file = \"crossings.csv\"",
    );
    let (t, zeta) = (1.61906f64, 0.001f64);
    let td = t / (1.0 - zeta * zeta).sqrt();
    let delta = 2.0 * std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt();
    let mut csv = String::from("set,t_s,amplitude\n");
    for k in 0..150 {
        let jitter = 2e-4 * (((k * 7919) % 17) as f64 / 17.0 - 0.5);
        csv.push_str(&format!(
            "Izz,{},{}\n",
            0.5 + k as f64 * td + jitter,
            30.0 * (-delta * k as f64).exp()
        ));
    }
    f.write("crossings.csv", &csv);
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "2000"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    let izz = v["sets"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "Izz")
        .unwrap()
        .clone();
    assert_eq!(izz["from_timestamps"], true);
    assert!((izz["mean_s"].as_f64().unwrap() - t).abs() < 1e-5);
    assert!((izz["damping_ratio"].as_f64().unwrap() - zeta).abs() < 1e-6);
    // 150 cycles: u(T) ≈ 100× smaller than a 10-reading set's.
    assert!(izz["u_mean_s"].as_f64().unwrap() < 1e-6, "{}", izz["u_mean_s"]);
    // A set in both files is refused.
    f.write("crossings.csv", &csv.replace("Izz,", "Ixx,"));
    let r = run(&["measure", &f.session(), "--mc-draws", "0"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("both as periods and as timestamps"), "{}", r.stderr);
    // One missed beam crossing (row 61 dropped): the fit's residual check names the set
    // and the first crossing after the gap, instead of an Ixx 11 % off with exit 0.
    let missed: String = csv
        .lines()
        .enumerate()
        .filter(|(i, _)| *i != 60)
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    f.write("crossings.csv", &missed);
    let r = run(&["measure", &f.session(), "--mc-draws", "0"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("crossings.csv:") && r.stderr.contains("set \"Izz\""),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("missed or extra beam crossing"), "{}", r.stderr);
}

/// CoM (and mass) from three load cells in two mountings instead of `[com]`.
#[test]
fn load_cell_com_end_to_end() {
    use nalgebra::Vector3;
    let f = Fixture::example();
    let com = Vector3::new(0.000269, -0.000374, 0.001248);
    let m = 3.39826;
    let cells = [[0.2, 0.0], [-0.1, 0.17], [-0.1, -0.17]];
    let mount = |name: &str, ex: Vector3<f64>, ey: Vector3<f64>, o: Vector3<f64>| {
        let w = spinbal::measure::com::three_cell_readings(&cells, &com, m, &ex, &ey, &o).unwrap();
        format!(
            "[[com_load_cells.mounting]]\nname = \"{name}\"\ntare_kg = [0.5, 0.5, 0.5]\nloaded_kg = [{}, {}, {}]\norigin_g_m = [{}, {}, {}]\ntable_x_g = [{}, {}, {}]\ntable_y_g = [{}, {}, {}]\n\n",
            0.5 + w[0],
            0.5 + w[1],
            0.5 + w[2],
            o.x,
            o.y,
            o.z,
            ex.x,
            ex.y,
            ex.z,
            ey.x,
            ey.y,
            ey.z
        )
    };
    let block = format!(
        "[com_load_cells]\ncells_m = [[0.2, 0.0], [-0.1, 0.17], [-0.1, -0.17]]\nreading_u_kg = 0.0001\n\n{}{}",
        mount("z up", Vector3::x(), Vector3::y(), Vector3::new(0.0, 0.0, -0.1)),
        mount("x up", Vector3::y(), Vector3::z(), Vector3::new(-0.1, 0.0, 0.0))
    );
    f.replace(
        "session.toml",
        "[mass]\nvalue_kg = 3.39826\nu_kg = 0.0005\n\n[com]\nvalue_m = [0.000269, -0.000374, 0.001248]\nu_m = [5e-05, 5e-05, 5e-05]\n",
        &block,
    );
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "2000"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    assert_eq!(v["com_m"]["source"], "[com_load_cells]");
    let c: Vec<f64> = v["com_m"]["value"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for k in 0..3 {
        assert!((c[k] - com[k]).abs() < 1e-9, "{c:?}");
    }
    assert!((v["mass_kg"]["value"].as_f64().unwrap() - m).abs() < 1e-9);
    // The tensor equals the [com] session's to within the CoM uncertainty's effect.
    let b = json(&run(&[
        "measure",
        "data/example/session.toml",
        "--json",
        "--mc-draws",
        "0",
    ]));
    for k in 0..6 {
        let (x, y) = (
            v["inertia"]["value"][k].as_f64().unwrap(),
            b["inertia"]["value"][k].as_f64().unwrap(),
        );
        assert!((x - y).abs() < 1e-9, "element {k}: {x} vs {y}");
    }
}

/// `measure --plot DIR`: one readings plot per set (value against order of entry, with
/// the median and the outlier band), the same plots the report's measurement section shows.
#[test]
fn measure_plot_writes_one_readings_plot_per_set() {
    let d = tempfile::tempdir().unwrap();
    let r = run(&[
        "measure",
        "data/example/session.toml",
        "--mc-draws",
        "0",
        "--plot",
        d.path().to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for set in ["empty", "calibration", "tare-45deg", "Ixx", "Izz", "Ayz"] {
        let svg = std::fs::read_to_string(d.path().join(format!("readings-{set}.svg"))).expect(set);
        assert!(svg.starts_with("<svg") && svg.contains("order of entry"), "{set}");
    }
    // The Izz set's outlier (line 75, 1.618 s) is drawn outside the band: an open circle.
    let izz = std::fs::read_to_string(d.path().join("readings-Izz.svg")).unwrap();
    assert!(izz.contains("fill=\"none\""), "the outlier is an open circle");
}
