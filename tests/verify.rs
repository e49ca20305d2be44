//! `spinbal verify` end to end: the shipped after-installation sessions, synthetic
//! before/after pairs from known truth written into a temporary directory, exit codes
//! and bad inputs.

use crate::util::{Fixture, assert_bad_input, json, run};
use nalgebra::Vector3;
use spinbal::balance::hardware::Hardware;
use spinbal::measure::synth::{Truth, WriteOptions};
use spinbal::random::run_rng;
use std::path::Path;

const PAYLOAD: &str = "data/example/payload.toml";
const INSTALLED: &str = "data/example/installed.csv";

fn shipped(after: &str, extra: &[&str]) -> crate::util::Run {
    let after = format!("data/example/{after}-session.toml");
    let mut args = vec![
        "verify",
        "data/example/session.toml",
        after.as_str(),
        "--payload",
        PAYLOAD,
        "--installed",
        INSTALLED,
    ];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn verify_shipped_correct_installation_is_consistent() {
    let r = shipped("after", &["--json", "--strict"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    assert_eq!(v["consistent"], true);
    let names: Vec<&str> = v["elements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz", "mass", "CoM x", "CoM y", "CoM z"
        ]
    );
    for e in v["elements"].as_array().unwrap() {
        for k in ["predicted", "u_predicted", "measured", "u_measured", "en"] {
            assert!(e[k].as_f64().unwrap().is_finite(), "{k}: {e}");
        }
        assert!(e["en"].as_f64().unwrap().abs() < v["test"]["en_limit"].as_f64().unwrap());
    }
    assert!(v["diagnosis"].as_array().unwrap().is_empty());
    assert_eq!(v["shared_inputs"][0], "calibration body MOI I_c (same certificate)");
    assert!((v["test"]["chi2_threshold"].as_f64().unwrap() - 23.21).abs() < 0.01);
    // The light brass weight is too small to be missed at the example's precision.
    let undetectable: Vec<&str> = v["undetectable"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h.as_str().unwrap())
        .collect();
    assert!(undetectable.contains(&"U14"), "{undetectable:?}");
    assert!(!undetectable.contains(&"L08"), "{undetectable:?}");
}

#[test]
fn verify_shipped_mirror_mistake_is_diagnosed() {
    let r = shipped("after-mirror", &["--json", "--strict"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let v = json(&r);
    assert_eq!(v["consistent"], false);
    let top = &v["diagnosis"][0];
    assert_eq!(top["mistake"], "mirror-hole");
    assert_eq!(top["hole"], "L08");
    assert_eq!(top["part"], "W-M6-16");
    assert_eq!(top["actual_hole"], "L14");
    assert!(top["max_abs_en_after"].as_f64().unwrap() < 3.29);
    assert_eq!(v["diagnosis"].as_array().unwrap().len(), 5);
    // Without --strict an inconsistent installation still exits 0.
    assert_eq!(shipped("after-mirror", &["--json"]).code, 0);
}

#[test]
fn verify_human_output_states_the_test() {
    let r = shipped("after-mirror", &[]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for f in [
        "χ² ≤ 23.21 (χ² at 99 %, 10 degrees of freedom)",
        "|En| ≤ 3.29 (Šidák",
        "INCONSISTENT",
        "W-M6-16 listed in L08 is in L14 (clock angle mirrored)",
        "too small to detect",
    ] {
        assert!(r.stdout.contains(f), "stdout lacks {f:?}:\n{}", r.stdout);
    }
}

/// A synthetic pair from known truth with a wrong part in one hole, written into a
/// temporary directory with the example hardware.
#[test]
fn verify_synthetic_wrong_part_is_the_top_diagnosis() {
    let fx = Fixture::example();
    let hw = Hardware::load(&fx.path("payload.toml")).unwrap();
    let pos = |id: &str| hw.holes.iter().find(|h| h.id == id).unwrap().position_g_m;
    let mass = |id: &str| hw.parts.iter().find(|p| p.id == id).unwrap().mass_kg;
    let listed = [("U03", "W-M6-16"), ("L13", "W-M6-16"), ("U11", "B-M6-16")];
    fx.write(
        "verify-installed.csv",
        &listed
            .iter()
            .fold("hole,part\n".to_string(), |s, (h, p)| s + &format!("{h},{p}\n")),
    );
    let actual: Vec<(f64, Vector3<f64>)> = listed
        .iter()
        .map(|&(h, p)| (mass(if h == "L13" { "B-M6-06" } else { p }), pos(h)))
        .collect();
    let truth = Truth {
        sigma_s: 1e-4,
        repeats: 40,
        mass_u_kg: 1e-4,
        com_u_m: 2e-5,
        ..Truth::example_like()
    };
    let opts = |n: &str| WriteOptions {
        session_name: format!("{n}.toml"),
        periods_name: format!("{n}-periods.csv"),
        calibration_reported_kg_m2: Some(0.006_121),
        table_readings_seed: Some(4),
    };
    let dir: &Path = fx.dir.path();
    let mut rng = run_rng(11, 0);
    truth.write_with(dir, &mut rng, &opts("before")).unwrap();
    truth
        .with_masses(&actual)
        .write_with(dir, &mut rng, &opts("after"))
        .unwrap();
    let p = |n: &str| fx.path(n).display().to_string();
    let r = run(&[
        "verify",
        &p("before.toml"),
        &p("after.toml"),
        "--payload",
        &p("payload.toml"),
        "--installed",
        &p("verify-installed.csv"),
        "--json",
        "--strict",
    ]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let v = json(&r);
    let top = &v["diagnosis"][0];
    assert_eq!(top["mistake"], "wrong-part", "{}", v["diagnosis"]);
    assert_eq!(top["hole"], "L13");
    assert_eq!(top["actual_part"], "B-M6-06");
    assert_eq!(top["explains"], true);
    // Calibration and tare readings shared by both sessions are recognised.
    assert_eq!(
        v["shared_inputs"].as_array().unwrap().len(),
        6,
        "{}",
        v["shared_inputs"]
    );
}

#[test]
fn verify_bad_inputs_name_the_file_line_and_key() {
    let fx = Fixture::example();
    let (before, after) = (fx.session(), fx.path("after-session.toml").display().to_string());
    let (payload, installed) = (
        fx.path("payload.toml").display().to_string(),
        fx.path("installed.csv").display().to_string(),
    );
    let args = |i: &str| {
        vec![
            "verify".to_string(),
            before.clone(),
            after.clone(),
            "--payload".into(),
            payload.clone(),
            "--installed".into(),
            i.to_string(),
        ]
    };
    let go = |a: Vec<String>| run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    // An unknown hole in the installation record.
    fx.replace("installed.csv", "L08,", "L44,");
    assert_bad_input(&go(args(&installed)), &["installed.csv:6", "hole \"L44\" is not in"]);
    fx.replace("installed.csv", "L44,", "L08,");
    // A bad key in the after session.
    fx.replace("after-session.toml", "u_kg = 5e-4", "u_kg = -5e-4");
    assert_bad_input(&go(args(&installed)), &["after-session.toml", "u_kg"]);
    // A missing installation file.
    assert_bad_input(&go(args(&fx.path("nope.csv").display().to_string())), &["nope.csv"]);
}

/// BEFORE and AFTER swapped: said plainly before any χ² (exit 2), from both the dates
/// and the sign of the mass change against the record, with the command to run
/// instead; `--json` gives the error document naming the BEFORE file.
#[test]
fn verify_swapped_sessions_say_so_before_any_chi2() {
    let args = [
        "verify",
        "data/example/after-session.toml",
        "data/example/session.toml",
        "--payload",
        PAYLOAD,
        "--installed",
        INSTALLED,
    ];
    let r = run(&args);
    assert_bad_input(
        &r,
        &[
            "look swapped",
            "dated 2026-11-27, later than the AFTER session (2026-11-20)",
            "the mass went down by 33.94",
            "record adds 34.05 g",
            "spinbal verify data/example/session.toml data/example/after-session.toml",
        ],
    );
    assert!(!r.stderr.contains("χ²") && r.stdout.is_empty(), "{}", r.stdout);
    let mut a = args.to_vec();
    a.push("--json");
    let r = run(&a);
    assert_eq!(r.code, 2);
    let e = &json(&r)["error"];
    assert_eq!(e["file"], "data/example/after-session.toml");
    assert!(e["message"].as_str().unwrap().contains("look swapped"), "{e}");
    // With the dates made equal, the mass change alone still tells.
    let fx = Fixture::example();
    fx.replace("after-session.toml", "date = \"2026-11-27\"", "date = \"2026-11-20\"");
    let r = run(&[
        "verify",
        fx.path("after-session.toml").to_str().unwrap(),
        fx.path("session.toml").to_str().unwrap(),
        "--payload",
        PAYLOAD,
        "--installed",
        INSTALLED,
    ]);
    assert_bad_input(&r, &["look swapped", "the mass went down"]);
    assert!(!r.stderr.contains("dated"), "{}", r.stderr);
}

/// The same session twice, an empty (header-only) sheet and a zero CoM uncertainty
/// are input errors that name what is wrong, not χ² results.
#[test]
fn verify_refuses_the_same_session_an_empty_sheet_and_a_zero_com_u() {
    let fx = Fixture::example();
    let go = |before: &str, after: &str, installed: &str| {
        run(&["verify", before, after, "--payload", PAYLOAD, "--installed", installed])
    };
    let (before, after) = (fx.session(), fx.path("after-session.toml").display().to_string());
    assert_bad_input(&go(&before, &before, INSTALLED), &["are the same measurement"]);
    fx.write("empty.csv", "hole,part\n");
    let empty = fx.path("empty.csv").display().to_string();
    assert_bad_input(
        &go(&before, &after, &empty),
        &["empty.csv", "changes no hole", "lists no weight"],
    );
    fx.replace("after-session.toml", "u_m = [5e-5, 5e-5, 5e-5]", "u_m = [0, 0, 0]");
    assert_bad_input(&go(&before, &after, INSTALLED), &["after-session.toml", "com.u_m is 0"]);
}

/// Different calibration certificates, payloads or fixtures between the sessions are
/// stated first (text: the first lines; JSON: `input_findings`) and in the report.
#[test]
fn verify_states_different_calibration_payload_and_fixtures_first() {
    let fx = Fixture::example();
    let after = fx.path("after-session.toml").display().to_string();
    let go = |extra: &[&str]| {
        let mut a = vec![
            "verify",
            "data/example/session.toml",
            after.as_str(),
            "--payload",
            PAYLOAD,
            "--installed",
            INSTALLED,
        ];
        a.extend_from_slice(extra);
        run(&a)
    };
    fx.replace(
        "after-session.toml",
        "inertia_kg_m2 = 6.12e-3",
        "inertia_kg_m2 = 6.13e-3",
    );
    fx.replace("after-session.toml", "SN-EX1", "SN-EX2");
    let r = go(&["--json"]);
    assert!(r.code == 0, "{}", r.stderr);
    let v = json(&r);
    let checks: Vec<&str> = v["input_findings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["check"].as_str().unwrap())
        .collect();
    assert_eq!(checks, ["different_payload", "different_calibration"]);
    let r = go(&[]);
    let first: Vec<&str> = r.stdout.lines().take(2).collect();
    assert!(
        first[0].starts_with("input check: the sessions name different payloads"),
        "{first:?}"
    );
    assert!(
        first[1].contains("different calibrations (calibration body I_c = 0.00612 ± 0.000003 kg·m² before, 0.00613"),
        "{first:?}"
    );
    // A renamed fixture: different fixtures.
    let fx = Fixture::example();
    let t = fx.read("after-session.toml").replace("\"horizontal\"", "\"side\"");
    fx.write("after-session.toml", &t);
    let r = run(&[
        "verify",
        "data/example/session.toml",
        fx.path("after-session.toml").to_str().unwrap(),
        "--payload",
        PAYLOAD,
        "--installed",
        INSTALLED,
        "--json",
    ]);
    assert!(r.code == 0, "{}", r.stderr);
    let v = json(&r);
    assert_eq!(
        v["input_findings"][0]["check"], "different_fixtures",
        "{}",
        v["input_findings"]
    );
}

/// The example's installation as a sheet with every part weighed `offset_g` heavier
/// than the catalogue says, written beside a copy of the example.
fn weighed_sheet(f: &Fixture, offset_g: f64, scale_u_g: Option<f64>) -> String {
    let hw = Hardware::load(Path::new(PAYLOAD)).unwrap();
    let mut rows = String::from("hole,action,part,from_part,weighed_g,initials\n");
    for line in std::fs::read_to_string(INSTALLED).unwrap().lines().skip(1) {
        let (hole, part) = line.split_once(',').unwrap();
        let mass_g = hw.parts.iter().find(|p| p.id == part).unwrap().mass_kg * 1e3 + offset_g;
        rows += &format!("{hole},add,{part},,{mass_g:.3},JH\n");
    }
    std::fs::write(f.path("sheet.csv"), rows).unwrap();
    if let Some(u) = scale_u_g {
        let payload = std::fs::read_to_string(f.path("payload.toml")).unwrap();
        let payload = payload.replacen("[payload]\n", &format!("[payload]\nscale_u_g = {u}\n"), 1);
        std::fs::write(f.path("payload.toml"), payload).unwrap();
    }
    f.path("sheet.csv").display().to_string()
}

fn verify_sheet(f: &Fixture, sheet: &str) -> crate::util::Run {
    verify_sheet_with(f, sheet, &["--json"])
}

fn verify_sheet_with(f: &Fixture, sheet: &str, extra: &[&str]) -> crate::util::Run {
    let (before, after, payload) = (f.session(), f.path("after-session.toml"), f.path("payload.toml"));
    let mut args = vec![
        "verify",
        &before,
        after.to_str().unwrap(),
        "--payload",
        payload.to_str().unwrap(),
        "--installed",
        sheet,
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// `weighed_g` replaces the catalogue mass in the prediction: the predicted mass grows
/// by exactly what the scale adds, each change says where its mass came from, and
/// without the scale's uncertainty a warning says the typed resolution is all there is.
#[test]
fn verify_predicts_with_the_weighed_masses() {
    let f = Fixture::example();
    let catalogue = json(&verify_sheet(&f, f.path("installed.csv").to_str().unwrap()));
    let typed_only = json(&verify_sheet(&f, &weighed_sheet(&f, 0.0, None)));
    let f2 = Fixture::example();
    let sheet = weighed_sheet(&f2, 0.02, Some(0.001));
    let r = verify_sheet(&f2, &sheet);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let heavier = json(&r);
    let mass = |v: &serde_json::Value| v["elements"][6]["predicted"].as_f64().unwrap();
    let n = heavier["changes"].as_array().unwrap().len() as f64;
    assert!(n >= 5.0);
    assert!(
        (mass(&heavier) - mass(&catalogue) - n * 0.02e-3).abs() < 1e-9,
        "predicted mass {} vs {} for {n} weights 0.02 g heavier",
        mass(&heavier),
        mass(&catalogue)
    );
    for c in heavier["changes"].as_array().unwrap() {
        assert_eq!(c["installed_mass_from"], "weighed", "{c}");
    }
    let warned = |v: &serde_json::Value, w: &str| {
        v["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|x| x.as_str().unwrap().contains(w))
    };
    assert!(warned(&typed_only, "scale_u_g"), "{}", typed_only["warnings"]);
    // Every stage's warnings: the sessions' measurement warnings are in the list too.
    assert!(warned(&catalogue, "before session: "), "{}", catalogue["warnings"]);
    assert!(!warned(&catalogue, "scale_u_g"), "{}", catalogue["warnings"]);
    assert_eq!(typed_only["changes"][0]["installed_mass_from"], "weighed");
    assert_eq!(catalogue["changes"][0]["installed_mass_from"], "catalogue");
    assert!(!warned(&heavier, "scale_u_g"), "{}", heavier["warnings"]);
    // The mass u: the catalogue's 0.02 g per part against the scale's 1 mg.
    let u_mass = |v: &serde_json::Value| v["elements"][6]["u_predicted"].as_f64().unwrap();
    assert!(
        u_mass(&heavier) < u_mass(&catalogue),
        "{} vs {}",
        u_mass(&heavier),
        u_mass(&catalogue)
    );
}

/// A weighed mass in kilograms (or of another part) is refused on its line, the
/// unit named, the sheet untouched.
#[test]
fn verify_refuses_a_weighed_mass_in_kilograms() {
    let f = Fixture::example();
    let sheet = weighed_sheet(&f, 0.0, None);
    let text = std::fs::read_to_string(&sheet).unwrap();
    let first = text.lines().nth(1).unwrap().to_string();
    let cells: Vec<&str> = first.split(',').collect();
    let kg = format!("{}", cells[4].parse::<f64>().unwrap() / 1000.0);
    let broken = text.replacen(&first, &first.replacen(cells[4], &kg, 1), 1);
    std::fs::write(&sheet, &broken).unwrap();
    let r = verify_sheet_with(&f, &sheet, &[]);
    assert_bad_input(&r, &["sheet.csv:2", "weighed_g", "plausible only in kilograms"]);
    assert_eq!(std::fs::read_to_string(&sheet).unwrap(), broken);
}

/// A sheet row that contradicts the state before the installation is cited as
/// `FILE:LINE:` like every other line error.
#[test]
fn a_contradicting_sheet_row_is_cited_at_its_line() {
    let f = Fixture::example();
    f.write("sheet.csv", "hole,part,action\nL05,W-M6-06,remove\n");
    let r = run(&[
        "verify",
        f.path("session.toml").to_str().unwrap(),
        f.path("after-session.toml").to_str().unwrap(),
        "--payload",
        f.path("payload.toml").to_str().unwrap(),
        "--installed",
        f.path("sheet.csv").to_str().unwrap(),
    ]);
    assert_bad_input(&r, &["sheet.csv:2: the sheet takes nothing out of L05"]);
}
