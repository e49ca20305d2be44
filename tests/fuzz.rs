//! Proptest-driven fuzzing of every parser and of the whole `measure` pipeline.
//!
//! cargo-fuzz needs a nightly toolchain, which a fresh machine of this project's kind
//! cannot fetch; these properties run under stable `cargo test` instead. Each case
//! mutates a valid example file (byte flips, deleted/duplicated/swapped lines, inserted
//! junk, truncation) and asserts that parsing and computing never panic and that every
//! error names its file. Set PROPTEST_CASES for a longer run (see docs/errors.md).
//! Failing inputs are kept by proptest in `tests/fuzz.proptest-regressions` and replayed
//! first on every run.

use proptest::prelude::*;
use spinbal::balance::hardware::Hardware;
use spinbal::measure::session::{LoadOptions, Session};
use spinbal::measure::{MeasureOptions, measure};
use spinbal::montecarlo::Scenario;
use std::path::Path;

const SESSION: &str = include_str!("../data/example/session.toml");
const PERIODS: &str = include_str!("../data/example/periods.csv");
const PAYLOAD: &str = include_str!("../data/example/payload.toml");
const HOLES: &str = include_str!("../data/example/holes.csv");
const WEIGHTS: &str = include_str!("../data/example/weights.csv");
const SCENARIO: &str = include_str!("../data/scenarios/thesis-baseline.toml");

/// A mutation of a text file.
#[derive(Debug, Clone)]
enum Mutation {
    FlipByte(usize, u8),
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    Insert(usize, String),
    Truncate(usize),
    ReplaceNumber(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let junk = prop_oneof![
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-0".to_string()),
        Just("1e308".to_string()),
        Just("1e-320".to_string()),
        Just("\"".to_string()),
        Just(",".to_string()),
        Just("[[".to_string()),
        Just("\u{feff}".to_string()),
        Just("\r\n".to_string()),
        "[ -~]{0,12}",
    ];
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::FlipByte(i, b)),
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        (any::<usize>(), junk.clone()).prop_map(|(i, s)| Mutation::Insert(i, s)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), junk).prop_map(|(i, s)| Mutation::ReplaceNumber(i, s)),
    ]
}

fn apply(text: &str, muts: &[Mutation]) -> Vec<u8> {
    let mut bytes = text.as_bytes().to_vec();
    for m in muts {
        let s = String::from_utf8_lossy(&bytes).into_owned();
        let mut lines: Vec<String> = s.lines().map(str::to_string).collect();
        let n = lines.len().max(1);
        match m {
            Mutation::FlipByte(i, b) => {
                if !bytes.is_empty() {
                    let k = i % bytes.len();
                    bytes[k] = *b;
                }
                continue;
            }
            Mutation::DeleteLine(i) => {
                if !lines.is_empty() {
                    lines.remove(i % n);
                }
            }
            Mutation::DuplicateLine(i) => {
                if !lines.is_empty() {
                    let l = lines[i % n].clone();
                    lines.insert(i % n, l);
                }
            }
            Mutation::SwapLines(a, b) => {
                if !lines.is_empty() {
                    lines.swap(a % n, b % n);
                }
            }
            Mutation::Insert(i, j) => {
                let k = i % (s.len() + 1);
                let k = (0..=k).rev().find(|&k| s.is_char_boundary(k)).unwrap_or(0);
                bytes = format!("{}{j}{}", &s[..k], &s[k..]).into_bytes();
                continue;
            }
            Mutation::Truncate(i) => {
                bytes.truncate(i % (bytes.len() + 1));
                continue;
            }
            Mutation::ReplaceNumber(i, j) => {
                let re: Vec<(usize, usize)> = {
                    let mut v = Vec::new();
                    let b = s.as_bytes();
                    let mut k = 0;
                    while k < b.len() {
                        if b[k].is_ascii_digit() {
                            let st = k;
                            while k < b.len() && (b[k].is_ascii_digit() || b[k] == b'.' || b[k] == b'e' || b[k] == b'-')
                            {
                                k += 1;
                            }
                            v.push((st, k));
                        } else {
                            k += 1;
                        }
                    }
                    v
                };
                if !re.is_empty() {
                    let (a, b) = re[i % re.len()];
                    bytes = format!("{}{j}{}", &s[..a], &s[b..]).into_bytes();
                }
                continue;
            }
        }
        bytes = (lines.join("\n") + "\n").into_bytes();
    }
    bytes
}

fn write_example(dir: &Path, session: &[u8], periods: &[u8]) {
    std::fs::write(dir.join("session.toml"), session).unwrap();
    std::fs::write(dir.join("periods.csv"), periods).unwrap();
}

proptest! {
    // NOTE: a fixed seed makes CI's 48 cases per target the same every run; a
    // failing case is written to tests/fuzz.proptest-regressions and replayed first
    // on every later run (the regression corpus). PROPTEST_CASES raises the count.
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2026),
        ..ProptestConfig::default()
    })]

    /// The whole measure pipeline on a mutated session or periods file.
    #[test]
    fn measure_never_panics(which in 0..2usize, muts in prop::collection::vec(mutation(), 1..4)) {
        let dir = tempfile::tempdir().unwrap();
        let (s, p) = if which == 0 { (apply(SESSION, &muts), PERIODS.as_bytes().to_vec()) } else { (SESSION.as_bytes().to_vec(), apply(PERIODS, &muts)) };
        write_example(dir.path(), &s, &p);
        let path = dir.path().join("session.toml");
        let here = dir.path().to_str().unwrap().to_string();
        match Session::load(&path, &LoadOptions::default()) {
            Ok(session) => {
                if let Err(e) = measure(&session, &MeasureOptions { mc_draws: 200, seed: 1 }) {
                    prop_assert!(e.to_string().contains(&here), "{e}");
                }
            }
            Err(e) => prop_assert!(e.to_string().contains(&here), "{e}"),
        }
    }

    /// The payload TOML and the holes/weights CSVs.
    #[test]
    fn payload_parsers_never_panic(which in 0..3usize, muts in prop::collection::vec(mutation(), 1..4)) {
        let dir = tempfile::tempdir().unwrap();
        let files = [("payload.toml", PAYLOAD), ("holes.csv", HOLES), ("weights.csv", WEIGHTS)];
        for (k, (name, text)) in files.iter().enumerate() {
            let bytes = if k == which { apply(text, &muts) } else { text.as_bytes().to_vec() };
            std::fs::write(dir.path().join(name), bytes).unwrap();
        }
        if let Err(e) = Hardware::load(&dir.path().join("payload.toml")) {
            // The error names a file of this directory (a mutation may rename the CSVs).
            let m = e.to_string();
            prop_assert!(m.contains(dir.path().to_str().unwrap()), "{m}");
        }
    }

    /// Scenario files: parse, and a short study when they parse.
    #[test]
    fn scenario_parser_never_panics(muts in prop::collection::vec(mutation(), 1..4)) {
        let bytes = apply(SCENARIO, &muts);
        let text = String::from_utf8_lossy(&bytes);
        match Scenario::from_toml(&text, Path::new("s.toml")) {
            Ok(mut s) => {
                s.simulation.t_final_s = s.simulation.t_final_s.min(0.05);
                let st = spinbal::montecarlo::Study::from_scenario(&s);
                let _ = spinbal::montecarlo::StudyStats::from_records(&st.run_range(1, 0..4, &|_| {}));
            }
            Err(e) => prop_assert!(e.to_string().contains("s.toml"), "{e}"),
        }
    }
}
