//! The hostile catalogue: hundreds of generated bad (and awkward but valid) inputs
//! across every input file and subcommand. Each case asserts the exit code, that
//! nothing panicked or aborted, that the message names the file and the editor's line
//! or the key, and that every input file is byte-identical afterwards.

use crate::util::{Fixture, spinbal};
use std::collections::BTreeMap;
use std::path::PathBuf;

mod files;
mod flags;
mod keys;
mod round_three;

use files::*;
use flags::*;
use keys::*;
use round_three::*;

/// What a case must produce.
#[derive(Clone, Debug)]
enum Expect {
    /// Exit 2; stderr contains every fragment.
    Bad(Vec<String>),
    /// Exit 0 (an awkward but valid input).
    Ok,
}

/// One case: a name, how it changes the fixture, the command (paths relative to the
/// fixture directory are made absolute), the expectation.
struct Case {
    name: String,
    mutate: Box<dyn Fn(&Fixture)>,
    args: Vec<String>,
    expect: Expect,
}

fn bad(frags: &[&str]) -> Expect {
    Expect::Bad(frags.iter().map(|s| s.to_string()).collect())
}

fn snapshot(f: &Fixture) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(f.dir.path())
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().to_string(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// Runs every case in a fresh copy of the example; returns the failures.
fn run_all(cases: Vec<Case>) -> usize {
    let n = cases.len();
    let mut failures = Vec::new();
    for c in cases {
        let f = Fixture::example();
        std::fs::write(f.path("installed.csv"), "hole,part\nL02,W-M6-06\n").unwrap();
        (c.mutate)(&f);
        let before = snapshot(&f);
        let args: Vec<String> = c
            .args
            .iter()
            .map(|a| match a.strip_prefix('@') {
                Some(rel) => f.path(rel).display().to_string(),
                None => a.clone(),
            })
            .collect();
        let out = spinbal().args(&args).output().unwrap();
        let code = out.status.code().unwrap_or(-1);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        let mut why = Vec::new();
        if stderr.contains("panicked") || code == 101 || code == 134 || code == -1 {
            why.push(format!("panic/abort (exit {code})"));
        }
        match &c.expect {
            Expect::Ok if code != 0 => why.push(format!("expected exit 0, got {code}")),
            Expect::Bad(frags) => {
                if code != 2 {
                    why.push(format!("expected exit 2, got {code}"));
                }
                for fr in frags {
                    if !stderr.contains(fr.as_str()) {
                        why.push(format!("message lacks {fr:?}"));
                    }
                }
            }
            _ => {}
        }
        // A number is quoted readably: 1e-300, never three hundred digits.
        let longest_digits = stderr
            .split(|ch: char| !ch.is_ascii_digit())
            .map(str::len)
            .max()
            .unwrap_or(0);
        if longest_digits > 24 {
            why.push(format!("a number of {longest_digits} digits in the message"));
        }
        let after = snapshot(&f);
        for (name, bytes) in &before {
            if after.get(name) != Some(bytes) {
                why.push(format!("input {name} changed"));
            }
        }
        if !why.is_empty() {
            failures.push(format!("{}: {} — stderr: {}", c.name, why.join("; "), stderr.trim()));
        }
    }
    for f in &failures {
        eprintln!("FAIL {f}");
    }
    assert!(failures.is_empty(), "{} of {n} hostile cases failed", failures.len());
    n
}

fn replace(file: &'static str, from: String, to: String) -> Box<dyn Fn(&Fixture)> {
    Box::new(move |f: &Fixture| f.replace(file, &from, &to))
}

fn measure_args() -> Vec<String> {
    ["measure", "@session.toml", "--mc-draws", "0"]
        .map(String::from)
        .to_vec()
}

fn balance_args() -> Vec<String> {
    [
        "balance",
        "@session.toml",
        "--payload",
        "@payload.toml",
        "--runs",
        "2",
        "--candidates",
        "1",
        "--mc-draws",
        "0",
    ]
    .map(String::from)
    .to_vec()
}

/// The command a case runs (paths with `@` are relative to the fixture).
type Args = fn() -> Vec<String>;

/// A CSV cell grid row: `(file, column, editor lines, bad values, command)`.
type CellGrid = Vec<(&'static str, usize, Vec<u64>, Vec<&'static str>, Args)>;

/// `(file, the line as shipped, the key's leaf name, bad values)`.
type KeyGrid = Vec<(&'static str, &'static str, &'static str, Vec<&'static str>)>;

const NOT_NUMBERS: [&str; 5] = ["\"abc\"", "1e999", "[1.0]", "true", "{ a = 1 }"];

#[test]
fn hostile_round_three() {
    run_all(round_three_cases());
}

/// With `--json`, an error is one JSON document on stdout, with the file, the line and
/// (for a cell) the column.
#[test]
fn json_errors_are_one_document_naming_file_and_line() {
    let f = Fixture::example();
    f.replace("periods.csv", "Izz,3,1.6188", "Izz,3,abc");
    let line = f.read("periods.csv").lines().position(|l| l.contains("abc")).unwrap() + 1;
    let out = spinbal().args(["measure", &f.session(), "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document on stdout");
    assert!(j["error"]["message"].as_str().unwrap().contains("abc"));
    assert!(j["error"]["file"].as_str().unwrap().ends_with("periods.csv"));
    assert_eq!(j["error"]["line"].as_u64(), Some(line as u64));
    assert_eq!(j["error"]["key"], "period_s", "a bad cell is keyed by its column");
    // A key error names the key; a usage error is a document too.
    f.replace("session.toml", "u_kg = 0.0005", "u_kg = -1");
    let out = spinbal().args(["measure", &f.session(), "--json"]).output().unwrap();
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["error"]["key"], "mass.u_kg");
    let out = spinbal()
        .args(["simulate", "--json", "--runs", "x", "y.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(j["error"]["message"].is_string());
}

/// `measure | head -1`: a closed pipe is a quiet exit 0, never a panic.
#[test]
fn a_closed_pipe_is_not_a_panic() {
    let bin = assert_cmd::cargo::cargo_bin("spinbal");
    for cmd in [
        "measure data/example/session.toml --mc-draws 0",
        "validate",
        "measure data/example/session.toml --json --mc-draws 0",
    ] {
        let o = std::process::Command::new("bash")
            .arg("-c")
            .arg(format!(
                // The reader exits before the first write: every write meets EPIPE.
                "{{ sleep 0.3; {} {cmd}; }} | true; echo \"${{PIPESTATUS[0]}}\"",
                bin.display()
            ))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{cmd}: {err}");
        // The closed pipe is a quiet exit 0, not 101 (panic) or 141 (SIGPIPE).
        assert_eq!(
            String::from_utf8_lossy(&o.stdout).trim(),
            "0",
            "{cmd}: exit status; stderr {err}"
        );
    }
}

#[test]
fn hostile_session_keys() {
    run_all(key_cases(session_keys(), measure_args));
}

#[test]
fn hostile_payload_keys_and_sections() {
    let mut v = key_cases(payload_keys(), balance_args);
    v.extend(payload_section_cases());
    run_all(v);
}

#[test]
fn hostile_csv_cells() {
    run_all(csv_cell_cases());
}

#[test]
fn hostile_layouts_and_files() {
    let mut v = layout_cases();
    v.extend(file_cases());
    v.extend(installed_cases());
    run_all(v);
}

#[test]
fn hostile_scenarios_and_flags() {
    let mut v = scenario_cases();
    v.extend(flag_cases());
    run_all(v);
}

/// The catalogue is as large as docs/errors.md says (≥ 400 cases).
#[test]
fn catalogue_size() {
    let n = key_cases(session_keys(), measure_args).len()
        + key_cases(payload_keys(), balance_args).len()
        + payload_section_cases().len()
        + csv_cell_cases().len()
        + layout_cases().len()
        + file_cases().len()
        + installed_cases().len()
        + scenario_cases().len()
        + flag_cases().len()
        + round_three_cases().len();
    eprintln!("hostile catalogue: {n} cases");
    assert!(n >= 400, "{n}");
}

/// Every `--json` error locates itself: the file it is about, or the flag (the cases the
/// hostile round found with a null `file`, and one of each error kind besides). Errors
/// that name neither a file nor a flag are located at the command's main input.
#[test]
fn every_json_error_locates_itself() {
    let f = Fixture::example();
    let scen = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/thesis-baseline.toml");
    let scen = scen.to_str().unwrap();
    let dir = f.dir.path().to_str().unwrap().to_string();
    let p = |n: &str| format!("{dir}/{n}");
    std::fs::create_dir(f.path("t")).unwrap();
    assert_eq!(
        spinbal().args(["template", &p("t")]).output().unwrap().status.code(),
        Some(0)
    );
    f.write("empty.csv", "hole,part\n");
    // (args, the file the error must name (suffix) or the key it must name)
    let cases: Vec<(Vec<String>, &str, Option<&str>)> = vec![
        (vec!["template".into(), p("t")], "t/session.toml", None),
        // A negative number with an exponent's sign is the flag's value, not flags `-2…`.
        (
            vec!["plan".into(), p("session.toml"), "--poi".into(), "-2e-6".into()],
            "",
            Some("--poi"),
        ),
        (
            vec![
                "plan".into(),
                p("session.toml"),
                "--design".into(),
                "--budget-readings".into(),
                "99999999999".into(),
            ],
            "session.toml",
            Some("--budget-readings"),
        ),
        (
            vec![
                "simulate".into(),
                scen.into(),
                "--runs".into(),
                "10".into(),
                "--save-runs".into(),
                p("holes.csv/x.csv"),
            ],
            "holes.csv/x.csv",
            None,
        ),
        (
            vec![
                "simulate".into(),
                scen.into(),
                "--runs".into(),
                "10".into(),
                "--plot".into(),
                p("holes.csv/p.svg"),
            ],
            "holes.csv/p.svg",
            None,
        ),
        (
            vec![
                "verify".into(),
                p("session.toml"),
                p("after-session.toml"),
                "--payload".into(),
                p("payload.toml"),
                "--installed".into(),
                p("empty.csv"),
            ],
            "empty.csv",
            None,
        ),
        (
            vec![
                "balance".into(),
                p("session.toml"),
                "--payload".into(),
                p("payload.toml"),
                "--candidates".into(),
                "0".into(),
            ],
            "",
            Some("--candidates"),
        ),
        (
            vec!["simulate".into(), scen.into(), "--runs".into(), "x".into()],
            "",
            Some("--runs"),
        ),
        (
            vec!["validate".into(), "--monte-carlo".into(), "--runs".into(), "1".into()],
            "",
            Some("--runs"),
        ),
        (
            vec!["measure".into(), p("session.toml"), "--exclude".into(), "foo".into()],
            "",
            Some("--exclude"),
        ),
        (
            vec!["measure".into(), p("session.toml"), "--kernel".into(), "avx9".into()],
            "",
            Some("--kernel"),
        ),
        (vec!["lab".into(), "frob".into()], "", Some("frob")),
        (vec!["measure".into()], "", Some("<SESSION>")),
        (vec!["balance".into(), p("session.toml")], "", Some("--payload")),
        // A negative count is the flag's invalid value, not an unknown argument `-1`.
        (
            vec!["measure".into(), p("session.toml"), "--mc-draws".into(), "-1".into()],
            "",
            Some("--mc-draws"),
        ),
        (
            vec![
                "report".into(),
                p("session.toml"),
                "--payload".into(),
                p("payload.toml"),
                "--out".into(),
                p("r"),
                "--runs".into(),
                "1".into(),
            ],
            "",
            Some("--runs"),
        ),
    ];
    for (args, file, key) in cases {
        let out = spinbal().args(&args).arg("--json").output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
        let e = &j["error"];
        if !file.is_empty() {
            assert!(e["file"].as_str().is_some_and(|f| f.ends_with(file)), "{args:?}: {e}");
        }
        if let Some(k) = key {
            assert_eq!(e["key"], k, "{args:?}: {e}");
        }
        assert!(e["file"].is_string() || e["key"].is_string(), "{args:?}: {e}");
    }
}
