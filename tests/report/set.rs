//! The output set a report writes: the installation sheet round-trips, an input or a
//! changed file is never replaced, an earlier set is replaced whole.

use super::*;

/// The installation sheet reads back as `--installed`: a trim from it finds nothing
/// to change, and the JSON lists the installed weights and (no) actions.
#[test]
fn installation_sheet_round_trips_as_installed() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("rep");
    // The round trip holds for any candidate: the search is capped.
    let f = crate::util::Fixture::example();
    f.cap_search(20_000);
    let payload = f.path("payload.toml").display().to_string();
    let r = run(&[
        "report",
        "data/example/session.toml",
        "--payload",
        &payload,
        "--runs",
        "100",
        "--candidates",
        "1",
        "--mc-draws",
        "2000",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = json(&r);
    let best: Vec<(String, String)> = j["balance"]["candidates"][0]["weights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w["hole"].as_str().unwrap().into(), w["part"].as_str().unwrap().into()))
        .collect();
    // Every new-design weight is an "add" action on the sheet.
    let sheet = std::fs::read_to_string(out.join("installation.csv")).unwrap();
    assert_eq!(sheet.lines().count(), best.len() + 1, "{sheet}");
    assert!(sheet.lines().skip(1).all(|l| l.contains(",add,")), "{sheet}");
    // Read back: --installed with the sheet, the installed list is the candidate.
    let sheet_path = d.path().join("installed.csv");
    std::fs::copy(out.join("installation.csv"), &sheet_path).unwrap();
    let r = run(&[
        "balance",
        "data/example/session.toml",
        "--payload",
        &payload,
        "--runs",
        "50",
        "--candidates",
        "1",
        "--installed",
        sheet_path.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = json(&r);
    let mut installed: Vec<(String, String)> = j["installed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w["hole"].as_str().unwrap().into(), w["part"].as_str().unwrap().into()))
        .collect();
    let mut expect = best.clone();
    installed.sort();
    expect.sort();
    assert_eq!(installed, expect);
    // The session was measured without those weights, so a trim must act; every
    // action has the contract's keys, with nulls where the contract says.
    for a in j["candidates"][0]["actions"].as_array().unwrap() {
        let kind = a["action"].as_str().unwrap();
        assert!(["add", "remove", "replace"].contains(&kind));
        assert_eq!(a["part"].is_null(), kind == "remove");
        assert_eq!(a["from_part"].is_null(), kind == "add");
        assert!(a["hole"].is_string());
    }
}

/// The report refuses to write installation.csv over the --installed file it was given.
#[test]
fn report_never_overwrites_its_installed_input() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("X");
    std::fs::create_dir_all(&out).unwrap();
    let inst = out.join("installation.csv");
    std::fs::write(&inst, "hole,part\nL02,W-M6-06\n").unwrap();
    let before = std::fs::read(&inst).unwrap();
    let r = run(&[
        "report",
        "data/example/session.toml",
        "--payload",
        "data/example/payload.toml",
        "--runs",
        "20",
        "--candidates",
        "1",
        "--mc-draws",
        "2000",
        "--installed",
        inst.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("refusing to overwrite the input"), "{}", r.stderr);
    assert_eq!(std::fs::read(&inst).unwrap(), before, "input unchanged");
    let names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(names.len(), 1, "no temporary directory left: {names:?}");
}

/// A report written over an earlier set replaces it whole: a figure of that set's
/// (readings of a set this session does not have) and its `inputs/` (the copies a demo
/// made, which this report was not made from) are gone; the demo's own report, made
/// from its `inputs/`, keeps them (`shared_demo`).
#[test]
fn a_report_replaces_an_earlier_set_whole() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("rep");
    let earlier = [
        ("inputs/session.toml".to_string(), b"# a demo's copy\n".to_vec()),
        ("readings-gone.svg".to_string(), b"<svg/>\n".to_vec()),
    ];
    spinbal::io::write_set_atomic(&out, &earlier, &[]).unwrap();
    let r = report_into(&out, &[]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(out.join("report.html").exists());
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("Measurement: 2000 Monte Carlo propagation draws."), "{md}");
    assert!(!out.join("inputs").exists(), "a stale inputs/ beside the report");
    assert!(
        !out.join("readings-gone.svg").exists(),
        "a stale figure beside the report"
    );
    let (demo, _) = shared_demo();
    assert!(demo.path().join("inputs/session.toml").exists());
}

/// An --out under a file, or a symbolic link to nothing, is refused before the workflow,
/// naming why, with nothing written.
#[test]
fn report_refuses_an_out_that_cannot_be_a_directory() {
    let f = crate::util::Fixture::example();
    let link = f.path("dangling");
    std::os::unix::fs::symlink(f.path("nothing-here"), &link).unwrap();
    let under = f.path("holes.csv").join("rep");
    for (out, why) in [(under, "lies under the file"), (link, "is a symbolic link to nothing")] {
        let r = f.run("report", &["--out", out.to_str().unwrap()]);
        crate::util::assert_bad_input(&r, &["not usable as an output directory", why]);
        assert!(!r.stderr.contains("os error"), "{}", r.stderr);
    }
    let mut names: Vec<String> = std::fs::read_dir(f.dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(
        !names.iter().any(|n| n.starts_with('.')),
        "nothing left behind: {names:?}"
    );
}

/// A set owns its files by content: a sheet filled in since the report wrote it is
/// refused by name on the next report into the directory, and left as it was.
#[test]
fn a_report_never_replaces_a_file_changed_since_it_wrote_it() {
    let d = tempfile::tempdir().unwrap();
    let first = report_into(d.path(), &[]);
    assert_eq!(first.code, 0, "{}", first.stderr);
    let manifest = std::fs::read_to_string(d.path().join(".spinbal-set")).unwrap();
    assert!(
        manifest
            .lines()
            .all(|l| l.len() > 66 && l.as_bytes()[64..66] == *b"  " && l[..64].bytes().all(|b| b.is_ascii_hexdigit())),
        "not sha256sum lines:\n{manifest}"
    );
    let sheet = d.path().join("installation.csv");
    let filled = std::fs::read_to_string(&sheet)
        .unwrap()
        .replacen('\n', "\n# weighed by JH\n", 1);
    std::fs::write(&sheet, &filled).unwrap();
    let again = report_into(d.path(), &[]);
    assert_eq!(again.code, 2, "{}", again.stderr);
    assert!(
        again.stderr.contains("installation.csv changed since spinbal wrote it"),
        "{}",
        again.stderr
    );
    assert_eq!(std::fs::read_to_string(&sheet).unwrap(), filled);
    // Deleting a file is the user's choice: nothing is lost, the set is rewritten.
    std::fs::remove_file(&sheet).unwrap();
    assert_eq!(report_into(d.path(), &[]).code, 0);
    assert!(sheet.exists());
}

/// `demo --out DIR` never replaces an input the user edited in `DIR/inputs/`.
#[test]
fn demo_keeps_an_edited_input() {
    let (shared, first) = crate::util::shared_demo();
    assert_eq!(first.code, 0, "{}", first.stderr);
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("demo");
    shared.copy_to(&out);
    let session = out.join("inputs/session.toml");
    let edited = std::fs::read_to_string(&session).unwrap() + "# my notes\n";
    std::fs::write(&session, &edited).unwrap();
    let again = run(&["demo", "--out", out.to_str().unwrap(), "--runs", "50"]);
    assert_eq!(again.code, 2, "{}", again.stderr);
    assert!(
        again
            .stderr
            .contains("inputs/session.toml changed since spinbal wrote it"),
        "{}",
        again.stderr
    );
    assert_eq!(std::fs::read_to_string(&session).unwrap(), edited);
}

/// `--mc-draws 0`: the measurement's linear uncertainties alone, and the report says so
/// (no Monte Carlo column values, "linear propagation only").
#[test]
fn a_report_without_measurement_draws_says_linear_only() {
    let d = tempfile::tempdir().unwrap();
    let f = crate::util::Fixture::example();
    f.cap_search(20_000);
    let out = d.path().join("rep");
    let r = f.run(
        "report",
        &[
            "--runs",
            "20",
            "--candidates",
            "1",
            "--mc-draws",
            "0",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("Measurement: linear propagation only (no Monte Carlo draws)."),
        "{md}"
    );
    assert!(
        md.contains("| Ixx | (10.6433 ± 0.0075) × 10⁻³ | 0.070 % | — | — |"),
        "{md}"
    );
}
