//! `report --installed … --verify-before …`: the verification of an installation in
//! the report and its verdict.

use super::*;

/// `report AFTER --installed I --verify-before BEFORE` into `dir`: the shipped pair, with
/// the example's payload capped at 20 000 search nodes (the verification is under test;
/// for the mirror case the exact search beside the trim would otherwise run to its node
/// limit).
pub(super) fn report_with_verification(after: &str, dir: &Path, extra: &[&str]) -> crate::util::Run {
    let session = format!("data/example/{after}-session.toml");
    let f = crate::util::Fixture::example();
    f.cap_search(20_000);
    let payload = f.path("payload.toml").display().to_string();
    let mut args = vec![
        "report",
        session.as_str(),
        "--payload",
        payload.as_str(),
        "--installed",
        "data/example/installed.csv",
        "--verify-before",
        "data/example/session.toml",
        "--out",
        dir.to_str().unwrap(),
        "--runs",
        "200",
        "--candidates",
        "2",
        "--mc-draws",
        "2000",
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// `verify --json` on the same pair: the numbers the report's section must show.
pub(super) fn verify_json(after: &str) -> serde_json::Value {
    let session = format!("data/example/{after}-session.toml");
    json(&run(&[
        "verify",
        "data/example/session.toml",
        session.as_str(),
        "--payload",
        "data/example/payload.toml",
        "--installed",
        "data/example/installed.csv",
        "--json",
    ]))
}

/// Given the session measured before the installation, the report has the
/// verification section with `verify`'s numbers (the same library call) in HTML,
/// Markdown and JSON; the correct shipped installation is consistent and the light
/// weights are reported as too small to detect.
#[test]
fn report_includes_the_verification_of_a_correct_installation() {
    let d = tempfile::tempdir().unwrap();
    let r = report_with_verification("after", d.path(), &["--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let doc = json(&r);
    let v = &doc["verification"];
    assert_eq!(
        v,
        &verify_json("after"),
        "report.json's verification is verify --json's document"
    );
    assert_eq!(v["consistent"], true);
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    assert!(
        html.contains("<section id=\"verification\">"),
        "no verification section"
    );
    assert!(html.contains("href=\"#verification\""), "not in the navigation");
    for text in [&html, &md] {
        assert!(text.contains("Verification of the installation"));
        assert!(text.contains("CONSISTENT: the payload is as installed"));
        assert!(text.contains("Too small to detect at these sessions' uncertainty"));
        assert!(text.contains("consistent when χ² ≤ 23.21"));
        for e in ["Ixx", "Pyz", "CoM z"] {
            assert!(text.contains(e), "element {e}");
        }
    }
    // The after-session is the report's own measurement: its warnings are listed once
    // (the measurement's), while report.json's verification keeps verify's whole list.
    assert!(!md.contains("after session: "), "a warning listed twice");
    assert!(
        v["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().starts_with("after session: "))
    );
    // The section sits right after the summary; the before session is an input.
    let pos = |id: &str| html.find(&format!("<section id=\"{id}\">")).unwrap();
    assert!(pos("summary") < pos("verification") && pos("verification") < pos("measurement"));
    let inputs: Vec<&str> = doc["provenance"]["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["file"].as_str().unwrap())
        .collect();
    assert!(inputs.contains(&"data/example/session.toml"), "{inputs:?}");
    assert!(inputs.contains(&"data/example/periods.csv"), "{inputs:?}");
    // Without the flag, no section and no key.
    let plain = tempfile::tempdir().unwrap();
    let r = run(&[
        "report",
        "data/example/after-session.toml",
        "--payload",
        "data/example/payload.toml",
        "--installed",
        "data/example/installed.csv",
        "--out",
        plain.path().to_str().unwrap(),
        "--runs",
        "200",
        "--candidates",
        "2",
        "--mc-draws",
        "2000",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(json(&r).get("verification").is_none());
}

/// The shipped mistake (L08's W-M6-16 in L14, its clock angle mirrored): the section says INCONSISTENT and
/// names the mirror hole as the top diagnosis; the summary and the warning list say so.
#[test]
fn report_names_the_top_diagnosis_of_an_inconsistent_installation() {
    let d = tempfile::tempdir().unwrap();
    let r = report_with_verification("after-mirror", d.path(), &["--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let doc = json(&r);
    let v = &doc["verification"];
    assert_eq!(v, &verify_json("after-mirror"));
    assert_eq!(v["consistent"], false);
    let top = &v["diagnosis"][0];
    assert_eq!(
        (
            top["mistake"].as_str(),
            top["hole"].as_str(),
            top["actual_hole"].as_str()
        ),
        (Some("mirror-hole"), Some("L08"), Some("L14")),
        "{top}"
    );
    let high: Vec<&serde_json::Value> = doc["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| w["section"] == "verification" && w["severity"] == "high")
        .collect();
    assert_eq!(high.len(), 1, "{:?}", doc["warnings"]);
    assert!(high[0]["text"].as_str().unwrap().contains("listed in L08 is in L14"));
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    for text in [&html, &md] {
        assert!(text.contains("INCONSISTENT: the re-measurement does not match the installation record"));
        assert!(text.contains("Most likely single mistakes"));
        assert!(text.contains("W-M6-16 listed in L08 is in L14 (clock angle mirrored)"));
        assert!(text.contains("most likely W-M6-16 listed in L08 is in L14"), "summary");
    }
}

/// `--verify-before` needs the installation record.
#[test]
fn report_verify_before_requires_installed() {
    let d = tempfile::tempdir().unwrap();
    let r = run(&[
        "report",
        "data/example/after-session.toml",
        "--payload",
        "data/example/payload.toml",
        "--verify-before",
        "data/example/session.toml",
        "--out",
        d.path().to_str().unwrap(),
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--installed"), "{}", r.stderr);
}

/// The shipped mirror mistake ends in one verdict: `installation_verified` fails, so
/// the report's verdict, `--strict` (exit 1), report.json's `passes` and the HTML and
/// Markdown banners all say FAIL, and the banner names what `verify` found first.
#[test]
fn an_inconsistent_installation_fails_the_report_verdict() {
    let d = tempfile::tempdir().unwrap();
    let r = report_with_verification("after-mirror", d.path(), &["--strict", "--json"]);
    assert_eq!(r.code, 1, "--strict exits 1: {}", r.stderr);
    let doc = json(&r);
    assert_eq!(doc["verdict"]["passes"], false);
    let row = doc["verdict"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["key"] == "installation_verified")
        .expect("installation_verified row");
    assert_eq!(row["passes"], false, "{row}");
    for c in doc["balance"]["candidates"].as_array().unwrap() {
        assert_eq!(c["passes"], false, "every candidate rests on the record: {c}");
    }
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    let banner = html
        .split("<p class=\"verdict fail\">")
        .nth(1)
        .and_then(|s| s.split("</p>").next())
        .expect("red banner");
    assert!(
        banner.contains("installation not verified") && banner.contains("listed in L08 is in L14"),
        "{banner}"
    );
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    assert!(md.contains("**FAIL — installation not verified"), "markdown banner");
    // The text verdict names the failing row.
    let r = report_with_verification("after-mirror", d.path(), &["--strict"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stdout.contains("verdict: FAIL: installation verified"),
        "{}",
        r.stdout
    );
}

/// A consistent installation adds a passing `installation_verified` row.
#[test]
fn a_consistent_installation_adds_a_passing_row() {
    let d = tempfile::tempdir().unwrap();
    let r = report_with_verification("after", d.path(), &["--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let doc = json(&r);
    let row = doc["verdict"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["key"] == "installation_verified")
        .expect("installation_verified row")
        .clone();
    assert_eq!(row["passes"], true, "{row}");
}
