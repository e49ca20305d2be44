//! Numerical robustness and determinism across thread counts for every subcommand.

use crate::util::{Fixture, assert_bad_input, json, run, spinbal};

fn scenario_with(dir: &std::path::Path, body: &str, extra: &str) -> String {
    let p = dir.join("s.toml");
    std::fs::write(&p, format!("name = \"t\"\n[body]\n{body}\n{extra}")).unwrap();
    p.display().to_string()
}

#[test]
fn nearly_symmetric_tensor_with_zero_pois() {
    // Ixx = Iyy to 1e-9 relative, no POIs: the x-y principal axes are ill-defined,
    // the motion is not.
    let d = tempfile::tempdir().unwrap();
    let s = scenario_with(
        d.path(),
        "ixx = 0.0106\niyy = 0.0106000000106\nizz = 0.0133",
        "[dispersion.mass_properties]\nenabled = false\n[dispersion.rates]\nenabled = false\n[dispersion.pointing]\nenabled = false\n",
    );
    let r = run(&["simulate", &s, "--runs", "10", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    assert!(v["coning_deg"]["max"].as_f64().unwrap() < 1e-6, "{}", v["coning_deg"]);
    assert!(v["b_field_deg"]["max"].as_f64().unwrap() < 1e-6);
    let j = spinbal::inertia::tensor_from_elements(&[0.0106, 0.0106 * (1.0 + 1e-9), 0.0133, 0.0, 0.0, 0.0]);
    let pf = spinbal::inertia::principal_frame(&j).unwrap();
    assert!((pf.c.determinant() - 1.0).abs() < 1e-12 && pf.tilt_deg() < 1e-9);
}

#[test]
fn non_major_axis_spinner_is_warned_about() {
    let d = tempfile::tempdir().unwrap();
    // Izz smallest: a minor-axis spinner.
    let s = scenario_with(
        d.path(),
        "ixx = 0.013\niyy = 0.0131\nizz = 0.0106",
        "[simulation]\nt_final_s = 0.5\n",
    );
    let r = run(&["simulate", &s, "--runs", "20", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let w = json(&r)["warnings"].to_string();
    assert!(w.contains("non-major principal axis") && w.contains("unstable"), "{w}");
    assert!(r.stderr.contains("unstable"));
    // Intermediate axis too.
    let s = scenario_with(
        d.path(),
        "ixx = 0.010\niyy = 0.014\nizz = 0.012",
        "[simulation]\nt_final_s = 0.5\n",
    );
    let r = run(&["simulate", &s, "--runs", "20", "--json"]);
    assert!(json(&r)["non_major_axis_runs"].as_u64().unwrap() == 20);
    // The measurement warns as well: a synthetic session of a minor-axis spinner.
    let mut t = spinbal::measure::synth::Truth::example_like();
    t.tensor = [0.0133, 0.0131, 0.0106, 1e-5, -2e-5, 3e-5];
    let dir = tempfile::tempdir().unwrap();
    let p = t.write(dir.path(), &mut spinbal::random::run_rng(1, 1)).unwrap();
    let r = run(&["measure", p.to_str().unwrap(), "--json", "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        json(&r)["warnings"]
            .to_string()
            .contains("not the largest principal moment")
    );
}

#[test]
fn very_short_studies_and_dt_not_dividing_the_duration() {
    let d = tempfile::tempdir().unwrap();
    // Duration shorter than one step: a single shortened step.
    let s = scenario_with(
        d.path(),
        "ixx = 0.0106\niyy = 0.0106\nizz = 0.0133",
        "[simulation]\nt_final_s = 0.0004\ndt_s = 0.001\n",
    );
    let r = run(&["simulate", &s, "--runs", "2", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(json(&r)["coning_deg"]["mean"].is_number());
    // dt not dividing the duration: the trace ends exactly at t_final.
    let s = scenario_with(
        d.path(),
        "ixx = 0.0106\niyy = 0.0106\nizz = 0.0133",
        "[simulation]\nt_final_s = 0.0105\ndt_s = 0.001\n",
    );
    let tr = d.path().join("tr.csv");
    assert_eq!(
        run(&[
            "simulate",
            &s,
            "--runs",
            "2",
            "--trace",
            tr.to_str().unwrap(),
            "--quiet"
        ])
        .code,
        0
    );
    let csv = std::fs::read_to_string(&tr).unwrap();
    let last: f64 = csv.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
    assert!((last - 0.0105).abs() < 1e-15, "{last}");
    assert_eq!(csv.lines().count(), 1 + 12); // t = 0, 10 full steps, 1 short step
    // One run is refused with a clear message (a std needs two).
    let r = run(&["simulate", &s, "--runs", "1"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("at least 2 runs"));
}

fn with_threads(args: &[&str], threads: &str) -> Vec<u8> {
    let out = spinbal().args(args).env("RAYON_NUM_THREADS", threads).output().unwrap();
    assert!(
        out.status.code().is_some_and(|c| c == 0 || c == 1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// The subcommands without the search; `balance` and `report` below.
#[test]
fn every_subcommand_is_identical_for_1_2_and_4_threads() {
    let cases: Vec<Vec<&str>> = vec![
        vec!["validate", "--json", "--quiet"],
        vec!["measure", "data/example/session.toml", "--json", "--mc-draws", "5000"],
        vec!["plan", "data/example/session.toml", "--poi", "2e-6", "--json"],
        vec![
            "simulate",
            "data/scenarios/thesis-baseline.toml",
            "--runs",
            "150",
            "--json",
        ],
    ];
    for a in &cases {
        let one = with_threads(a, "1");
        assert_eq!(one, with_threads(a, "2"), "{a:?}: 1 vs 2 threads");
        assert_eq!(one, with_threads(a, "4"), "{a:?}: 1 vs 4 threads");
    }
}

/// Includes the complete exact search on the example (proven at every thread count: a
/// node-limited search is deterministic on one thread only). `balance --json` prints the
/// document that is report.json's `balance` section, and the demo is the report of the
/// example, so the shared runs cover all three: `balance` on one thread
/// (`example_balance`), the demo on two (the tests' default, `shared_demo`) and on four
/// (`strict_demo`).
#[test]
fn balance_and_report_are_identical_for_1_2_and_4_threads() {
    let one = crate::util::example_balance();
    let read = |d: &std::path::Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(d.join("report.json")).unwrap()).unwrap()
    };
    let ((d2, r2), (d4, r4)) = (crate::util::shared_demo(), crate::util::strict_demo());
    assert_eq!(r2.code, 0, "{}", r2.stderr);
    assert_eq!(r4.code, 0, "{}", r4.stderr);
    let (two, four) = (read(d2.path()), read(d4.path()));
    // The measurement's warnings name each run's own copy of periods.csv: compared
    // without the directory.
    let without_dirs = |v: &serde_json::Value| {
        let mut v = v.clone();
        for w in v["warnings"].as_array_mut().unwrap() {
            let t = w.as_str().unwrap();
            *w = serde_json::Value::from(
                t.rsplit_once("periods.csv")
                    .map_or(t.to_string(), |(_, r)| r.to_string()),
            );
        }
        v
    };
    let one = &without_dirs(one);
    assert_eq!(
        *one,
        without_dirs(&two["balance"]),
        "balance on 1 thread vs the demo's on 2"
    );
    assert_eq!(
        *one,
        without_dirs(&four["balance"]),
        "balance on 1 thread vs the demo's on 4"
    );
    // The rest of report.json, but for the input paths (each demo's are its copies).
    for k in ["verdict", "trace_run"] {
        assert_eq!(two[k], four[k], "report.json {k}: 2 vs 4 threads");
    }
}

/// A file rewritten while `measure` reads it: the tool reads each file once into
/// memory and parses that snapshot, so every run ends in 0 or 2 — never a panic.
#[test]
fn files_modified_while_being_read() {
    let f = Fixture::example();
    let good = f.read("periods.csv");
    let path = f.path("periods.csv");
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let writer = {
        let stop = stop.clone();
        let path = path.clone();
        let good = good.clone();
        std::thread::spawn(move || {
            let mut k = 0usize;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let cut = (k * 7919) % good.len();
                let _ = std::fs::write(&path, &good[..cut]);
                let _ = std::fs::write(&path, &good);
                k += 1;
            }
        })
    };
    for _ in 0..20 {
        let r = run(&["measure", &f.session(), "--mc-draws", "0", "--json"]);
        assert!(r.code == 0 || r.code == 2, "exit {}: {}", r.code, r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    writer.join().unwrap();
}

/// A calibration inertia in the wrong unit scales every moment: the measurement says
/// which key sets the scale; the example's own numbers give no such warning.
#[test]
fn a_calibration_inertia_in_the_wrong_unit_is_warned_about() {
    let f = Fixture::example();
    let clean = run(&["measure", &f.session(), "--json", "--mc-draws", "0"]);
    assert_eq!(clean.code, 0, "{}", clean.stderr);
    assert!(!json(&clean)["warnings"].to_string().contains("radius of gyration"));
    // 0.00612 kg·m² entered in kg·cm² (61.2), then in g·cm² (61200). (Entered 10⁴ times
    // too small, the tares exceed the payload and the tensor is refused as not physical.)
    for (value, radius) in [("61.2", "6.252e0 m"), ("61200", "1.977e2 m")] {
        let f = Fixture::example();
        f.replace(
            "session.toml",
            "inertia_kg_m2 = 0.00612",
            &format!("inertia_kg_m2 = {value}"),
        );
        let r = run(&["measure", &f.session(), "--json", "--mc-draws", "0"]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let w = json(&r)["warnings"].to_string();
        assert!(
            w.contains(&format!("radius of gyration of {radius}"))
                && w.contains(&format!("table.calibration.inertia_kg_m2 = {value}"))
                && w.contains("kg·cm²"),
            "{value}: {w}"
        );
    }
    // A given stiffness 10⁴ times too large: the warning names that key and its unit.
    let f = Fixture::example();
    f.given_stiffness(3100.0, 1.0);
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let w = json(&r)["warnings"].to_string();
    assert!(
        w.contains("table.stiffness_nm_per_rad = 3100") && w.contains("not N·cm/rad"),
        "{w}"
    );
}

/// Set names a periods file cannot hold as written are refused in the session, naming
/// the key, by `measure` and by `enter` before the first reading; the files are left
/// as they were.
#[test]
fn set_names_the_periods_file_would_change_are_refused() {
    for (name, problem) in [
        ("empty ", "starts or ends with a space"),
        ("#empty", "starts with `#`"),
        ("", "is empty"),
        ("em,pty", "contains a comma"),
    ] {
        let f = Fixture::example();
        f.replace(
            "session.toml",
            "empty_set = \"empty\"",
            &format!("empty_set = \"{name}\""),
        );
        let before = f.read("periods.csv");
        for cmd in ["measure", "enter"] {
            let r = run(&[cmd, &f.session()]);
            assert_bad_input(&r, &["key `table.calibration.empty_set`", problem]);
        }
        assert_eq!(f.read("periods.csv"), before);
    }
    let f = Fixture::example();
    f.replace("session.toml", "name = \"Axz\"", "name = \"Axz \"");
    assert_bad_input(
        &run(&["measure", &f.session()]),
        &["key `orientation[4].name`", "space"],
    );
}

/// A periods file saved with semicolons or tabs (a spreadsheet in a European locale)
/// gets a message that names the separator, also when its numbers have decimal commas
/// (which split its rows at the comma before any column is looked up).
#[test]
fn a_csv_with_another_separator_names_it() {
    for (sep, words) in [(";", "semicolons (;)"), ("\t", "tabs")] {
        for decimal in [".", ","] {
            let f = Fixture::example();
            let text = f.read("periods.csv").replace(',', sep).replace('.', decimal);
            f.write("periods.csv", &text);
            assert_bad_input(
                &run(&["measure", &f.session()]),
                &["periods.csv:1", &format!("separated by {words}, not commas")],
            );
        }
    }
}

/// An input that is a FIFO or a device would block a read forever or never end:
/// `measure` and `enter` refuse it at once, naming what it is.
#[test]
fn inputs_must_be_regular_files() {
    let f = Fixture::example();
    let periods = f.path("periods.csv");
    std::fs::remove_file(&periods).unwrap();
    let fifo = std::ffi::CString::new(periods.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a NUL-terminated path this test owns.
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
    for cmd in ["measure", "enter"] {
        assert_bad_input(
            &run(&[cmd, &f.session()]),
            &["periods.csv", "is a FIFO, not a regular file"],
        );
    }
    std::fs::remove_file(&periods).unwrap();
    std::os::unix::fs::symlink("/dev/full", &periods).unwrap();
    for cmd in ["measure", "enter"] {
        assert_bad_input(
            &run(&[cmd, &f.session()]),
            &["periods.csv", "is a device, not a regular file"],
        );
    }
}
