use crate::util::{assert_bad_input, json, run};

const KEYS: [&str; 8] = [
    "mean",
    "std",
    "min",
    "max",
    "p95",
    "p997",
    "p95_lognormal",
    "p997_lognormal",
];

#[test]
fn simulate_json_has_the_contract_keys() {
    let r = run(&[
        "simulate",
        "data/scenarios/thesis-baseline.toml",
        "--runs",
        "200",
        "--seed",
        "1",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    assert_eq!(v["runs"], 200);
    assert_eq!(v["seed"], 1);
    for block in ["coning_deg", "b_field_deg"] {
        for k in KEYS {
            assert!(v[block][k].is_number(), "{block}.{k} missing: {}", v[block]);
        }
    }
    assert!(v["passes"].is_boolean());
}

#[test]
fn simulate_json_is_identical_for_1_2_and_4_threads() {
    let base = [
        "simulate",
        "data/scenarios/thesis-balanced-1pct.toml",
        "--runs",
        "300",
        "--seed",
        "5",
        "--json",
    ];
    let outs: Vec<String> = ["1", "2", "4"]
        .iter()
        .map(|t| {
            let mut a = base.to_vec();
            a.extend(["--threads", t]);
            let r = run(&a);
            assert_eq!(r.code, 0);
            r.stdout
        })
        .collect();
    assert_eq!(outs[0], outs[1]);
    assert_eq!(outs[0], outs[2]);
}

#[test]
fn simulate_in_pieces_gives_the_same_runs() {
    let d = tempfile::tempdir().unwrap();
    let whole = d.path().join("whole.csv");
    let a = d.path().join("a.csv");
    let b = d.path().join("b.csv");
    let sc = "data/scenarios/thesis-isolation-rates.toml";
    assert_eq!(
        run(&[
            "simulate",
            sc,
            "--runs",
            "100",
            "--json",
            "--save-runs",
            whole.to_str().unwrap()
        ])
        .code,
        0
    );
    assert_eq!(
        run(&[
            "simulate",
            sc,
            "--runs",
            "40",
            "--json",
            "--save-runs",
            a.to_str().unwrap()
        ])
        .code,
        0
    );
    assert_eq!(
        run(&[
            "simulate",
            sc,
            "--runs",
            "60",
            "--first-run",
            "40",
            "--json",
            "--save-runs",
            b.to_str().unwrap()
        ])
        .code,
        0
    );
    let w = std::fs::read_to_string(&whole).unwrap();
    let pa = std::fs::read_to_string(&a).unwrap();
    let pb = std::fs::read_to_string(&b).unwrap();
    let joined: Vec<&str> = pa.lines().chain(pb.lines().skip(1)).collect();
    assert_eq!(w.lines().collect::<Vec<_>>(), joined);
}

#[test]
fn simulate_writes_plots_and_trace() {
    let d = tempfile::tempdir().unwrap();
    let trace = d.path().join("run0.csv");
    let r = run(&[
        "simulate",
        "data/scenarios/thesis-balanced-halfpct.toml",
        "--runs",
        "50",
        "--plot",
        d.path().to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("coning κ_max") && r.stdout.contains("verdict"));
    for f in ["coning_hist.svg", "b_field_hist.svg", "run0.svg"] {
        let s = std::fs::read_to_string(d.path().join(f)).unwrap();
        assert!(s.starts_with("<svg"), "{f}");
    }
    let csv = std::fs::read_to_string(&trace).unwrap();
    assert!(csv.starts_with("t_s,kappa_deg,beta_deg"));
    assert_eq!(csv.lines().count(), 5002); // header + t = 0 + 5000 steps
}

#[test]
fn strict_exits_1_when_requirement_fails() {
    let r = run(&[
        "simulate",
        "data/scenarios/thesis-baseline.toml",
        "--runs",
        "100",
        "--strict",
        "--json",
    ]);
    assert_eq!(r.code, 1);
    assert_eq!(json(&r)["passes"], false);
}

#[test]
fn bad_scenarios_exit_2_naming_the_key() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("s.toml");
    let base = std::fs::read_to_string("data/scenarios/thesis-baseline.toml").unwrap();
    for (mutation, expect) in [
        (base.replace("dt_s = 0.001", "dt_s = -0.001"), "simulation.dt_s"),
        (base.replace("[simulation]", "[simulation]\nstep = 3"), "step"),
        (base.replace("moi_error = 0.01", "moi_error = \"big\""), "moi_error"),
        (base.replace("poi_error = 16.30", "poi_error = \"guess\""), "poi_error"),
        (base.replace("izz = 0.013255", "izz = 0.03"), "triangle"),
        ("not = [toml".to_string(), "s.toml"),
    ] {
        std::fs::write(&p, mutation).unwrap();
        let r = run(&["simulate", p.to_str().unwrap(), "--runs", "10"]);
        assert_bad_input(&r, &[expect]);
    }
    let r = run(&["simulate", "no/such/file.toml"]);
    assert_bad_input(&r, &["no/such/file.toml", "cannot read"]);
}
