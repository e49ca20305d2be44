//! Every input check of docs/measurement.md and the bad-input catalogue of docs/errors.md: each
//! asserts its exit status and message.

use crate::util::{Fixture, assert_bad_input, json, run};

fn measure(f: &Fixture) -> crate::util::Run {
    run(&["measure", &f.session(), "--mc-draws", "1000"])
}

#[test]
fn missing_orientation_set() {
    let f = Fixture::example();
    f.filter_periods(|l| !l.starts_with("Ayz,"));
    assert_bad_input(
        &measure(&f),
        &["session.toml", "orientation[5].name", "\"Ayz\"", "no reading"],
    );
}

#[test]
fn missing_tare_and_calibration_sets() {
    let f = Fixture::example();
    f.filter_periods(|l| !l.starts_with("tare-45deg,"));
    assert_bad_input(&measure(&f), &["fixture[2].tare_set", "\"tare-45deg\""]);
    let f = Fixture::example();
    f.filter_periods(|l| !l.starts_with("empty,"));
    assert_bad_input(&measure(&f), &["table.calibration.empty_set", "\"empty\""]);
}

#[test]
fn too_few_repeats_is_an_error_and_fewer_than_ten_a_warning() {
    let f = Fixture::example();
    f.filter_periods(|l| !(l.starts_with("Ixx,") && !l.starts_with("Ixx,1,") && !l.starts_with("Ixx,2,")));
    assert_bad_input(
        &measure(&f),
        &["periods.csv", "set \"Ixx\" has 2 reading(s)", "at least 3"],
    );
    let f = Fixture::example();
    f.filter_periods(|l| !(l.starts_with("Ixx,9,") || l.starts_with("Ixx,10,")));
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "1000"]);
    assert_eq!(r.code, 0);
    assert!(
        json(&r)["warnings"]
            .to_string()
            .contains("set \\\"Ixx\\\" has 8 readings; the procedure asks for 10")
    );
}

#[test]
fn bad_period_cells_name_file_line_and_value() {
    for (cell, expect) in [
        ("-1.6238", "period_s = -1.6238 must be positive"),
        ("0", "must be positive"),
        ("NaN", "not finite"),
        ("inf", "not finite"),
        ("\"1,6238\"", "a decimal comma? write 1.6238, not 1,6238"),
        ("1.6238 s", "units or text"),
        ("", "period_s is empty"),
        ("1e999", "not finite"),
    ] {
        let f = Fixture::example();
        f.replace("periods.csv", "Ixx,1,1.6238", &format!("Ixx,1,{cell}"));
        let r = measure(&f);
        assert_bad_input(&r, &["periods.csv:52:", expect]);
    }
}

#[test]
fn implausible_period_outside_declared_range() {
    let f = Fixture::example();
    f.replace(
        "session.toml",
        "timer_u_s = 0.0003",
        "timer_u_s = 0.0003\nperiod_range_s = [0.5, 2.0]",
    );
    f.replace("periods.csv", "Ixx,1,1.6238", "Ixx,1,16.238");
    assert_bad_input(
        &measure(&f),
        &["periods.csv:52:", "outside the session's plausible range [0.5, 2]"],
    );
}

#[test]
fn outlier_is_flagged_with_set_and_line_and_kept() {
    let f = Fixture::example();
    f.replace("periods.csv", "Iyy,3,1.6217", "Iyy,3,1.6300");
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "1000"]);
    assert_eq!(r.code, 0);
    let v = json(&r);
    assert!(
        v["warnings"]
            .to_string()
            .contains("periods.csv:64: set \\\"Iyy\\\" reading 1.63 s is an outlier")
    );
    let iyy = v["sets"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "Iyy")
        .unwrap()
        .clone();
    assert_eq!(iyy["n"], 10, "kept");
    assert_eq!(iyy["outlier_lines"], serde_json::json!([64]));
}

#[test]
fn tare_longer_than_body_is_caught() {
    let f = Fixture::example();
    // Tare and body rows swapped: the vertical fixture's tare now oscillates slower
    // than the body in it.
    f.write(
        "periods.csv",
        &f.read("periods.csv")
            .replace("Izz,", "X,")
            .replace("tare-vertical,", "Izz,")
            .replace("X,", "tare-vertical,"),
    );
    assert_bad_input(
        &measure(&f),
        &["orientation \"Izz\"", "I_body", "≤ 0", "tare-vertical", "swapped"],
    );
}

#[test]
fn swapped_calibration_sets_are_caught() {
    let f = Fixture::example();
    f.replace("session.toml", "empty_set = \"empty\"", "empty_set = \"calibration\"");
    f.replace("session.toml", "loaded_set = \"calibration\"", "loaded_set = \"empty\"");
    assert_bad_input(&measure(&f), &["calibration", "slower", "swapped"]);
}

#[test]
fn non_physical_tensor_is_caught() {
    let f = Fixture::example();
    let t = f.read("periods.csv");
    let fixed: String = t
        .lines()
        .map(|l| {
            if l.starts_with("Izz,") {
                format!("{},2.6000", l.rsplit_once(',').unwrap().0)
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    f.write("periods.csv", &(fixed + "\n"));
    // (the triangle-inequality branch is unit-tested in inertia.rs)
    assert_bad_input(
        &measure(&f),
        &["the measured tensor", "not physical", "positive definite"],
    );
}

#[test]
fn duplicate_and_unknown_names() {
    let f = Fixture::example();
    f.replace("session.toml", "name = \"45deg\"", "name = \"vertical\"");
    assert_bad_input(&measure(&f), &["fixture[2].name", "duplicate fixture name"]);
    let f = Fixture::example();
    f.replace("session.toml", "name = \"Ayz\"", "name = \"Axz\"");
    assert_bad_input(&measure(&f), &["orientation[5].name", "duplicate orientation name"]);
    let f = Fixture::example();
    f.replace("session.toml", "fixture = \"45deg\"", "fixture = \"diagonal\"");
    assert_bad_input(
        &measure(&f),
        &[
            "orientation[4].fixture",
            "\"diagonal\"",
            "unknown fixture (known: vertical, horizontal, 45deg)",
        ],
    );
}

#[test]
fn duplicate_rows_are_caught() {
    let f = Fixture::example();
    f.replace("periods.csv", "Ixx,2,1.6235", "Ixx,1,1.6235");
    assert_bad_input(
        &measure(&f),
        &[
            "periods.csv:53:",
            "duplicate row: set \"Ixx\" repeat 1 already on line 52",
        ],
    );
}

#[test]
fn non_unit_axis_is_normalised_with_a_warning_and_zero_axis_refused() {
    let f = Fixture::example();
    f.replace("session.toml", "axis = [1, 0, 0]", "axis = [2, 0, 0]");
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "1000"]);
    assert_eq!(r.code, 0);
    assert!(
        json(&r)["warnings"]
            .to_string()
            .contains("has length 2.000000; normalised")
    );
    let f = Fixture::example();
    f.replace("session.toml", "axis = [1, 0, 0]", "axis = [0, 0, 0]");
    assert_bad_input(&measure(&f), &["orientation[0].axis", "non-zero direction"]);
}

#[test]
fn unknown_and_mistyped_keys() {
    let f = Fixture::example();
    f.replace("session.toml", "[mass]", "[mass]\nvalue_lb = 7.5");
    assert_bad_input(&measure(&f), &["session.toml", "unknown field `value_lb`"]);
    let f = Fixture::example();
    f.replace("session.toml", "value_kg = 3.39826", "value_kg = \"3.39826\"");
    assert_bad_input(&measure(&f), &["session.toml", "value_kg"]);
    let f = Fixture::example();
    f.replace("session.toml", "u_kg = 0.0005", "u_kg = -0.0005");
    assert_bad_input(&measure(&f), &["mass.u_kg", "non-negative"]);
}

#[test]
fn files_empty_missing_directory_header() {
    let f = Fixture::example();
    f.write("periods.csv", "");
    assert_bad_input(&measure(&f), &["periods.csv:1:", "file is empty"]);
    let f = Fixture::example();
    f.write(
        "periods.csv",
        &f.read("periods.csv")
            .replacen("set,repeat,period_s", "name,repeat,T", 1),
    );
    assert_bad_input(
        &measure(&f),
        &["periods.csv:1:", "header has no `set` column (found: name, repeat, T)"],
    );
    let f = Fixture::example();
    std::fs::remove_file(f.path("periods.csv")).unwrap();
    assert_bad_input(&measure(&f), &["periods.csv", "cannot read"]);
    let f = Fixture::example();
    std::fs::remove_file(f.path("periods.csv")).unwrap();
    std::fs::create_dir(f.path("periods.csv")).unwrap();
    assert_bad_input(&measure(&f), &["periods.csv", "is a directory"]);
    assert_bad_input(&run(&["measure", "data/example"]), &["data/example", "is a directory"]);
    let f = Fixture::example();
    f.write(
        "periods.csv",
        &f.read("periods.csv").replacen("Ixx,1,1.6238", "Ixx,1,1.6238,extra", 1),
    );
    let r = measure(&f);
    assert_bad_input(&r, &["periods.csv:52:", "row has 4 fields, the header has 3"]);
    assert!(!r.stderr.contains("decimal comma"), "{}", r.stderr);
}

/// A period typed with a decimal comma and not quoted splits into two fields: the error
/// says so and how to write it; a quoted one is refused as a number, not as a row.
#[test]
fn a_decimal_comma_is_named() {
    let f = Fixture::example();
    let before = f.read("periods.csv").replacen("Ixx,1,1.6238", "Ixx,1,1,6238", 1);
    f.write("periods.csv", &before);
    let r = measure(&f);
    assert_bad_input(
        &r,
        &[
            "periods.csv:52:",
            "row has 4 fields, the header has 3",
            "decimal comma (3,05), write them with a point (3.05)",
        ],
    );
    assert_eq!(f.read("periods.csv"), before, "the input is unchanged");
    let f = Fixture::example();
    let row = "U01,1,upper,0.085000,0.000000,0.035000,0.0100";
    f.replace("holes.csv", row, &row.replace('.', ","));
    let r = f.run("balance", &["--runs", "10"]);
    assert_bad_input(
        &r,
        &["holes.csv:2:", "row has 11 fields, the header has 7", "decimal comma"],
    );
    // A row with points elsewhere has another cause: no hint.
    let f = Fixture::example();
    f.replace("holes.csv", row, &format!("{row},spare"));
    let r = f.run("balance", &["--runs", "10"]);
    assert_bad_input(&r, &["holes.csv:2:", "row has 8 fields, the header has 7"]);
    assert!(!r.stderr.contains("decimal comma"), "{}", r.stderr);
    // A quoted cell keeps its comma, and a TOML value ends at it: both say so.
    let f = Fixture::example();
    f.replace("holes.csv", "U01,1,upper,0.085000", "U01,1,upper,\"0,085000\"");
    let r = f.run("balance", &["--runs", "10"]);
    assert_bad_input(&r, &["holes.csv:2:", "(a decimal comma? write 0.085000, not 0,085000)"]);
    let f = Fixture::example();
    let text = f.read("session.toml");
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("value_kg"))
        .unwrap()
        .to_string();
    let (key, value) = line.split_once('=').unwrap();
    let comma = format!("{key}= {}", value.trim().replacen('.', ",", 1));
    f.replace("session.toml", &line, &comma);
    let r = measure(&f);
    assert_bad_input(&r, &["session.toml", "(a decimal comma? write"]);
}

#[test]
fn bom_and_crlf_are_accepted() {
    let f = Fixture::example();
    let csv = f.read("periods.csv").replace('\n', "\r\n");
    f.write("periods.csv", &format!("\u{feff}{csv}"));
    let toml = f.read("session.toml").replace('\n', "\r\n");
    f.write("session.toml", &format!("\u{feff}{toml}"));
    let a = run(&["measure", &f.session(), "--json", "--mc-draws", "0"]);
    assert_eq!(a.code, 0, "{}", a.stderr);
    let b = run(&["measure", "data/example/session.toml", "--json", "--mc-draws", "0"]);
    assert_eq!(json(&a)["inertia"]["value"], json(&b)["inertia"]["value"]);
}

#[test]
fn inputs_are_never_modified() {
    let f = Fixture::example();
    let before: Vec<String> = ["session.toml", "periods.csv"].iter().map(|n| f.read(n)).collect();
    assert_eq!(measure(&f).code, 0);
    let after: Vec<String> = ["session.toml", "periods.csv"].iter().map(|n| f.read(n)).collect();
    assert_eq!(before, after);
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(run(&["measure"]).code, 2);
    assert_eq!(run(&["no-such-command"]).code, 2);
    assert_bad_input(
        &run(&["measure", "data/example/session.toml", "--exclude", "Ixx"]),
        &["expected SET:LINE"],
    );
    // Lines count from 1: line 0 is the flag's mistake, not a line of periods.csv.
    let r = run(&["measure", "data/example/session.toml", "--exclude", "Izz:0", "--json"]);
    assert_eq!(r.code, 2);
    let e = &crate::util::json(&r)["error"];
    assert_eq!(e["key"], "--exclude", "{e}");
    assert!(e["message"].as_str().unwrap().contains("LINE from 1"), "{e}");
}

/// A CoM, a hole position or a mass plausible only in another unit gets a hint naming
/// that unit (one wording, `spinbal::units::hint`), with the file and the key or line.
#[test]
fn values_plausible_only_in_another_unit_name_it() {
    let f = Fixture::example();
    // The example's CoM typed in millimetres: 0.269 mm → "0.269" m is inside 1 m but
    // outside the body (its parallel-axis shift exceeds the measured moments).
    f.replace(
        "session.toml",
        "value_m = [0.000269, -0.000374, 0.001248]",
        "value_m = [0.269, -0.374, 1.248]",
    );
    let r = run(&["measure", &f.session(), "--mc-draws", "0"]);
    assert_bad_input(
        &r,
        &[
            "session.toml",
            "com.value_m",
            "plausible only in millimetres",
            "the unit is metres",
        ],
    );
    f.replace(
        "session.toml",
        "value_m = [0.269, -0.374, 1.248]",
        "value_m = [0.269, -0.374, 0.248]",
    );
    let r = run(&["measure", &f.session(), "--mc-draws", "0", "--json"]);
    assert_eq!(r.code, 2);
    let e = &json(&r)["error"];
    assert_eq!(e["key"], "com.value_m");
    assert!(
        e["message"].as_str().unwrap().contains("lies outside the body")
            && e["message"].as_str().unwrap().contains("plausible only in millimetres"),
        "{e}"
    );
    f.replace(
        "session.toml",
        "value_m = [0.269, -0.374, 0.248]",
        "value_m = [0.000269, -0.000374, 0.001248]",
    );
    // The mass in grams.
    f.replace("session.toml", "value_kg = 3.39826", "value_kg = 3398.26");
    assert_bad_input(
        &run(&["measure", &f.session(), "--mc-draws", "0"]),
        &["mass.value_kg", "plausible only in grams: the unit is kilograms"],
    );
    f.replace("session.toml", "value_kg = 3398.26", "value_kg = 3.39826");
    // A hole position in millimetres.
    f.replace(
        "holes.csv",
        "U01,1,upper,0.085000,0.000000,0.035000",
        "U01,1,upper,85.0,0.0,35.0",
    );
    assert_bad_input(
        &f.run("balance", &[]),
        &[
            "holes.csv:2:",
            "hole \"U01\"",
            "plausible only in millimetres or centimetres: the unit is metres",
        ],
    );
    f.replace(
        "holes.csv",
        "U01,1,upper,85.0,0.0,35.0",
        "U01,1,upper,0.085000,0.000000,0.035000",
    );
    // A catalogue mass in grams.
    f.replace("weights.csv", "B-M6-06,brass,0.00145", "B-M6-06,brass,1.45");
    assert_bad_input(
        &f.run("balance", &[]),
        &[
            "weights.csv:2:",
            "B-M6-06",
            "plausible only in grams: the unit is kilograms",
        ],
    );
}

/// A bad cell's `--json` error names its file, the editor's line and its column as the
/// key, in every CSV a user fills in.
#[test]
fn a_bad_cell_is_located_by_its_column() {
    for (file, from, to, line, column) in [
        ("periods.csv", "Izz,3,1.6188", "Izz,3,abc", 74, "period_s"),
        ("holes.csv", "U01,1,upper,0.085000", "U01,1,upper,\"0,085\"", 2, "x_m"),
        (
            "weights.csv",
            "B-M6-06,brass,0.00145",
            "B-M6-06,brass,heavy",
            2,
            "mass_kg",
        ),
    ] {
        let f = Fixture::example();
        f.replace(file, from, to);
        let r = run(&[
            "balance",
            &f.session(),
            "--payload",
            f.path("payload.toml").to_str().unwrap(),
            "--json",
        ]);
        assert_eq!(r.code, 2, "{file}: {}", r.stderr);
        let e = &json(&r)["error"];
        assert!(e["file"].as_str().unwrap().ends_with(file), "{e}");
        assert_eq!(
            (e["line"].as_u64(), e["key"].as_str()),
            (Some(line), Some(column)),
            "{e}"
        );
    }
}

/// A TOML parse error's `--json` error names its file, line and dotted key, in the
/// session, the payload and a scenario (a mistyped value, an unknown key, a duplicate).
#[test]
fn a_toml_error_is_located_by_its_dotted_key() {
    let f = Fixture::example();
    f.replace("session.toml", "value_kg = 3.39826", "value_kg = \"3.39826\"");
    f.replace("payload.toml", "max_weights = 12", "max_weights = 12\nmax_weight = 12");
    let scenario = f.path("scenario.toml");
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/thesis-baseline.toml"),
    )
    .expect("scenario");
    std::fs::write(&scenario, text.replacen("seed = 1", "seed = 1\nseed = 2", 1)).expect("write");
    let (session, payload) = (f.session(), f.path("payload.toml").display().to_string());
    let cases: [(Vec<&str>, &str, &str); 3] = [
        (vec!["measure", &session, "--json"], "session.toml", "mass.value_kg"),
        (
            vec!["balance", "--json", "--payload", &payload, &session],
            "payload.toml",
            "targets.max_weight",
        ),
        (
            vec!["simulate", scenario.to_str().unwrap(), "--json"],
            "scenario.toml",
            "study.seed",
        ),
    ];
    for (args, file, key) in cases {
        let r = run(&args);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        let e = &json(&r)["error"];
        assert!(e["file"].as_str().unwrap().ends_with(file), "{e}");
        assert!(e["line"].as_u64().is_some(), "{e}");
        assert_eq!(e["key"].as_str(), Some(key), "{e}");
    }
}

/// A set the session does not have, given to `import`, is located at the flag.
#[test]
fn an_unknown_capture_set_is_located_at_its_flag() {
    let f = Fixture::example();
    f.replace(
        "session.toml",
        "file = \"periods.csv\"",
        "file = \"periods.csv\"\ntimestamps_file = \"crossings.csv\"",
    );
    f.write("x.txt", "0.5\n");
    let x = f.path("x.txt").display().to_string();
    let r = run(&["import", &x, "--session", &f.session(), "--set", "Izzz", "--json"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let e = &json(&r)["error"];
    assert_eq!(e["key"], "--set", "{e}");
    assert!(
        e["message"]
            .as_str()
            .unwrap()
            .contains("set \"Izzz\" is not a set of this session"),
        "{e}"
    );
}

/// Two fixtures naming one tare set (a copied line) are refused at the key: the wrong
/// tare would shift every orientation of one fixture (its tensor tens of times off).
#[test]
fn two_fixtures_sharing_a_tare_set_are_refused() {
    let f = Fixture::example();
    f.replace(
        "session.toml",
        "tare_set = \"tare-45deg\"",
        "tare_set = \"tare-horizontal\"",
    );
    assert_bad_input(
        &measure(&f),
        &[
            "fixture[2].tare_set",
            "is also the tare of fixture \"horizontal\": each fixture is tared alone",
        ],
    );
}

/// A reading filed under a misspelt set (`emtpy` for `empty`) is left out with its line
/// and the set it most likely meant.
#[test]
fn a_misspelt_set_name_is_named_with_its_line() {
    let f = Fixture::example();
    f.replace("periods.csv", "\nempty,5,", "\nemtpy,5,");
    let r = measure(&f);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr.contains(
            "periods.csv:6: set \"emtpy\" is not used by the session (1 reading(s) left out) — did you mean \"empty\"?"
        ),
        "{}",
        r.stderr
    );
}

/// A refused value's `--json` error gives the line that sets its key, also in an array
/// of tables (`orientation[0].axis`).
#[test]
fn a_refused_value_is_located_at_its_line() {
    let f = Fixture::example();
    f.replace("session.toml", "u_kg = 0.0005", "u_kg = -0.0005");
    let e = &json(&run(&["measure", &f.session(), "--json"]))["error"];
    assert_eq!(
        (e["key"].as_str(), e["line"].as_u64()),
        (Some("mass.u_kg"), Some(10)),
        "{e}"
    );
    let f = Fixture::example();
    f.replace("session.toml", "axis = [1, 0, 0]", "axis = [0, 0, 0]");
    let text = f.read("session.toml");
    let want = text.lines().position(|l| l.starts_with("axis = [0, 0, 0]")).unwrap() as u64 + 1;
    let e = &json(&run(&["measure", &f.session(), "--json"]))["error"];
    assert_eq!(
        (e["key"].as_str(), e["line"].as_u64()),
        (Some("orientation[0].axis"), Some(want)),
        "{e}"
    );
}
