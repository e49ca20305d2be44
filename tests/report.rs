//! `spinbal demo` / `spinbal report`: every file, every section and figure, a
//! self-contained HTML, byte-identical JSON for the same seed, and a real render.

use crate::util::{json, run, shared_demo, strict_demo};
use std::path::Path;

const SECTIONS: [&str; 7] = [
    "summary",
    "measurement",
    "design",
    "evidence",
    "holes",
    "provenance",
    "signoff",
];
const FIGURES: [&str; 5] = [
    "coning_hist.svg",
    "b_field_hist.svg",
    "trace.svg",
    "hole_map.svg",
    "front.svg",
];
const FILES: [&str; 9] = [
    "report.html",
    "report.md",
    "installation.csv",
    "report.json",
    "coning_hist.svg",
    "b_field_hist.svg",
    "trace.svg",
    "hole_map.svg",
    "front.svg",
];

/// Every opening tag of `tag` has its closing tag.
fn balanced(html: &str, tag: &str) -> bool {
    let open = html.matches(&format!("<{tag}>")).count() + html.matches(&format!("<{tag} ")).count();
    open > 0 && open == html.matches(&format!("</{tag}>")).count()
}

#[test]
fn demo_writes_every_file_and_section() {
    let (d, r) = shared_demo();
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout.contains("verdict: PASS") && r.stdout.contains("report.html"),
        "{}",
        r.stdout
    );
    for f in FILES {
        let p = d.path().join(f);
        assert!(
            p.metadata().map(|m| m.len() > 100).unwrap_or(false),
            "{f} missing or empty"
        );
    }
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    for tag in ["html", "head", "body", "section", "table", "figure", "svg", "p"] {
        assert!(balanced(&html, tag), "unbalanced <{tag}>");
    }
    for s in SECTIONS {
        assert!(html.contains(&format!("<section id=\"{s}\">")), "section {s}");
    }
    for f in FIGURES {
        let at = html
            .find(&format!("<figure data-file=\"{f}\">"))
            .unwrap_or_else(|| panic!("figure {f}"));
        assert!(
            html[at..].trim_start_matches(|c| c != '>').get(1..5) == Some("<svg"),
            "figure {f} inline SVG"
        );
    }
    // Self-contained: nothing fetched from a network (SVG namespace URIs are names, not fetches).
    for bad in ["<script", "<link", "src=\"http", "href=\"http", "url(http", "@import"] {
        assert!(!html.contains(bad), "external reference {bad}");
    }
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    for s in [
        "## Summary verdict",
        "## Measurement",
        "## Balance design",
        "## Monte Carlo evidence",
        "## Hole map",
        "## Provenance",
        "## Review and sign-off",
    ] {
        assert!(md.contains(s), "{s}");
    }
    for f in FIGURES {
        assert!(md.contains(&format!("]({f})")), "markdown links {f}");
    }
    let csv = std::fs::read_to_string(d.path().join("installation.csv")).unwrap();
    assert!(
        csv.starts_with(
            "hole,plane,clock_deg,radius_mm,z_mm,action,part,from_part,material,mass_g,weighed_g,initials\n"
        )
    );
    assert!(csv.lines().count() >= 2);
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("report.json")).unwrap()).unwrap();
    assert_eq!(j["verdict"]["passes"], true);
    assert_eq!(j["provenance"]["inputs"].as_array().unwrap().len(), 5);
    assert!(j["provenance"]["inputs"][0]["sha256"].as_str().unwrap().len() == 64);
    // Inputs were written for reproducibility.
    assert!(d.path().join("inputs/session.toml").exists());
}

/// Two demo runs (the second on four threads and with `--strict --json`, which change
/// only stdout and the exit code) write the same report.json (but for the input paths)
/// and a byte-identical installation sheet.
#[test]
fn second_demo_run_gives_byte_identical_json() {
    let (a, ra) = shared_demo();
    let (b, rb) = strict_demo();
    assert_eq!(ra.code, 0);
    assert_eq!(rb.code, 0);
    let ja = std::fs::read(a.path().join("report.json")).unwrap();
    let jb = std::fs::read(b.path().join("report.json")).unwrap();
    // The input paths differ (two temporary directories); everything else must not.
    let strip = |v: &[u8], dir: &Path| String::from_utf8_lossy(v).replace(dir.to_str().unwrap(), "DIR");
    assert_eq!(strip(&ja, a.path()), strip(&jb, b.path()));
    assert_eq!(
        std::fs::read(a.path().join("installation.csv")).unwrap(),
        std::fs::read(b.path().join("installation.csv")).unwrap()
    );
}

#[test]
fn report_command_with_json() {
    let d = tempfile::tempdir().unwrap();
    // The command's JSON and files are under test, not the search's proof.
    let f = crate::util::Fixture::example();
    f.cap_search(20_000);
    let payload = f.path("payload.toml").display().to_string();
    let r = run(&[
        "report",
        &f.session(),
        "--payload",
        &payload,
        "--out",
        d.path().to_str().unwrap(),
        "--runs",
        "200",
        "--candidates",
        "2",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    assert!(v["balance"]["candidates"].as_array().unwrap().len() == 2);
    assert!(d.path().join("report.html").exists());
}

/// Renders the HTML in headless Chromium (when installed) and checks the page is not
/// blank: a white page compresses to a few kB, this report to hundreds.
#[test]
fn report_renders_in_chromium() {
    let Some(chromium) = crate::util::chromium_or_skip("report_renders_in_chromium") else {
        return;
    };
    let (d, r) = shared_demo();
    assert_eq!(r.code, 0);
    let shots = tempfile::tempdir().unwrap();
    let png = shots.path().join("shot.png");
    let profile = tempfile::tempdir().unwrap();
    let status = std::process::Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            &format!("--user-data-dir={}", profile.path().display()),
            "--window-size=1280,2400",
            &format!("--screenshot={}", png.display()),
            &format!("file://{}", d.path().join("report.html").display()),
        ])
        .stderr(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"), "not a PNG");
    assert!(bytes.len() > 60_000, "page looks blank ({} bytes)", bytes.len());
}

#[test]
fn completions_and_help_examples() {
    let r = run(&["completions", "bash"]);
    assert_eq!(r.code, 0);
    assert!(r.stdout.contains("spinbal") && r.stdout.contains("measure"));
    for sub in [
        "validate",
        "simulate",
        "measure",
        "plan",
        "template",
        "enter",
        "balance",
        "report",
        "demo",
        "bench",
        "completions",
    ] {
        let r = run(&[sub, "--help"]);
        assert_eq!(r.code, 0, "{sub}");
        assert!(r.stdout.contains("EXAMPLES:"), "{sub} --help has no EXAMPLES");
    }
}

/// 06-interface: every subcommand accepts --json and prints exactly one JSON document
/// on stdout (progress, prompts and summaries go to stderr).
#[test]
fn every_subcommand_accepts_json() {
    let d = tempfile::tempdir().unwrap();
    let dd = |s: &str| d.path().join(s).display().to_string();
    // The JSON contract is under test, not the search's proof: a capped payload.
    let f = crate::util::Fixture::example();
    f.cap_search(20_000);
    let capped = f.path("payload.toml").display().to_string();
    let cases: Vec<Vec<String>> = vec![
        vec!["validate".into(), "--quiet".into()],
        vec![
            "simulate".into(),
            "data/scenarios/thesis-baseline.toml".into(),
            "--runs".into(),
            "20".into(),
        ],
        vec![
            "measure".into(),
            "data/example/session.toml".into(),
            "--mc-draws".into(),
            "100".into(),
        ],
        vec![
            "plan".into(),
            "data/example/session.toml".into(),
            "--poi".into(),
            "2e-6".into(),
        ],
        vec![
            "balance".into(),
            "data/example/session.toml".into(),
            "--payload".into(),
            capped.clone(),
            "--runs".into(),
            "20".into(),
            "--candidates".into(),
            "1".into(),
        ],
        vec![
            "report".into(),
            "data/example/session.toml".into(),
            "--payload".into(),
            capped.clone(),
            "--runs".into(),
            "20".into(),
            "--candidates".into(),
            "1".into(),
            "--out".into(),
            dd("rep"),
        ],
        vec!["template".into(), dd("tpl")],
        vec![
            "bench".into(),
            "--runs".into(),
            "16".into(),
            "--repeat".into(),
            "1".into(),
            "--no-workflow".into(),
        ],
        vec!["completions".into(), "bash".into()],
    ];
    for mut a in cases {
        a.push("--json".into());
        let args: Vec<&str> = a.iter().map(String::as_str).collect();
        let r = run(&args);
        assert!(r.code == 0 || r.code == 1, "{a:?}: exit {} {}", r.code, r.stderr);
        let _ = json(&r);
    }
    // demo --json: the shared `demo --strict --json` run.
    let r = &crate::util::strict_demo().1;
    assert!(r.code == 0 || r.code == 1, "demo --json: exit {} {}", r.code, r.stderr);
    let _ = json(r);
    // enter: prompts to stderr, the JSON summary on stdout (the template filled in).
    let tpl = dd("tpl/session.toml");
    let t = std::fs::read_to_string(&tpl).unwrap();
    let t = t
        .replacen("value_kg = nan", "value_kg = 3.39826", 1)
        .replacen(
            "value_m = [nan, nan, nan]",
            "value_m = [0.000269, -0.000374, 0.001248]",
            1,
        )
        .replacen("inertia_kg_m2 = nan", "inertia_kg_m2 = 0.00612", 1);
    std::fs::write(&tpl, t).unwrap();
    let out = crate::util::spinbal()
        .args(["enter", &dd("tpl/session.toml"), "--repeats", "3", "--json"])
        .write_stdin("0.7313\n0.7316\nquit\n")
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    assert_eq!(v["readings"]["empty"], 2);
    assert_eq!(v["complete"], false);
    assert!(String::from_utf8_lossy(&out.stderr).contains("empty reading"));
}

/// `report` of the example into `dir`, its search capped at 20 000 nodes (what surrounds
/// the report, the PDF, is under test, not the search's proof).
fn report_into(dir: &Path, extra: &[&str]) -> crate::util::Run {
    let f = crate::util::Fixture::example();
    f.cap_search(20_000);
    let (session, payload) = (f.session(), f.path("payload.toml").display().to_string());
    let mut args = vec![
        "report",
        &session,
        "--payload",
        &payload,
        "--out",
        dir.to_str().unwrap(),
        "--runs",
        "100",
        "--candidates",
        "1",
    ];
    args.extend(extra);
    run(&args)
}

/// A number in e-notation ("2.03766e-7"): a digit, 'e', a sign or digit, a digit.
fn has_e_notation(text: &str) -> bool {
    let b = text.as_bytes();
    b.windows(4).any(|w| {
        w[0].is_ascii_digit()
            && (w[1] == b'e' || w[1] == b'E')
            && (w[2] == b'-' || w[2] == b'+' || w[2].is_ascii_digit())
            && w[3].is_ascii_digit()
    })
}

/// Issue 13 §2: rounded numbers, level names in words, warnings with severity and
/// section, branch-and-bound status, sign-off, build identifier, print stylesheet.
#[test]
fn report_reads_as_a_review_board_document() {
    let (d, r) = shared_demo();
    assert_eq!(r.code, 0, "{}", r.stderr);
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    for text in [&html, &md] {
        assert!(!text.contains("p997_lognormal") && !text.contains("p95_lognormal"));
        assert!(text.contains("Exact search: "));
        assert!(text.contains("Prepared by") && text.contains("Checked by") && text.contains("Approved by"));
        assert!(text.contains(&format!("spinbal {} (", env!("CARGO_PKG_VERSION"))));
    }
    // Checksums are hex, not numbers (the provenance rows: a file and its SHA-256); the
    // continuous-optimum sentence comes from `Outcome::design_summary`
    // (src/check/workflow.rs), shared with the terminal.
    let checksum = |c: &str| c.trim().len() == 64 && c.trim().chars().all(|x| x.is_ascii_hexdigit());
    for line in md
        .lines()
        .filter(|l| !l.contains("SHA-256") && !l.split('|').any(checksum))
    {
        let line = line.split("linearisation error").next().unwrap_or("");
        assert!(!has_e_notation(line), "e-notation in the Markdown report: {line}");
    }
    assert!(html.contains("<section id=\"signoff\">") && html.contains("<table class=\"signoff\">"));
    assert!(html.contains("<ul class=\"warnings\">") && html.contains("<span class=\"sev\">medium</span>"));
    assert!(html.contains("@media print") && html.contains("@page") && html.contains("break-before: page"));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("report.json")).unwrap()).unwrap();
    // Every key report.json had before issue 13, and the new ones.
    for k in [
        "spinbal_version",
        "date",
        "verdict",
        "provenance",
        "measurement",
        "balance",
        "trace_run",
        "build",
        "warnings",
    ] {
        assert!(j.get(k).is_some(), "report.json lacks {k}");
    }
    assert!(j["build"].as_str().unwrap().contains("source SHA-256 "));
    let w = j["warnings"].as_array().unwrap();
    assert!(!w.is_empty() && w.iter().all(|w| w["severity"].is_string() && w["section"].is_string()));
}

#[test]
fn report_pdf_when_chromium_is_installed() {
    if crate::util::chromium_or_skip("report_pdf_when_chromium_is_installed").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let r = report_into(d.path(), &["--pdf", "--paper", "letter"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let pdf = std::fs::read(d.path().join("report.pdf")).unwrap();
    assert!(pdf.starts_with(b"%PDF"), "not a PDF");
    assert!(pdf.len() > 20_000, "PDF looks empty ({} bytes)", pdf.len());
}

/// `report … --pdf` of the example into `dir`, its search capped (the PDF is under test).
fn pdf_report(f: &crate::util::Fixture, dir: &Path) -> assert_cmd::Command {
    f.cap_search(20_000);
    let mut c = crate::util::spinbal();
    c.args([
        "report",
        &f.session(),
        "--payload",
        f.path("payload.toml").to_str().unwrap(),
    ])
    .args([
        "--out",
        dir.to_str().unwrap(),
        "--runs",
        "50",
        "--candidates",
        "1",
        "--pdf",
    ]);
    c
}

#[test]
fn report_pdf_without_chromium_exits_2_naming_it() {
    let d = tempfile::tempdir().unwrap();
    let empty = tempfile::tempdir().unwrap();
    let f = crate::util::Fixture::example();
    let out = pdf_report(&f, d.path())
        .env("PATH", empty.path())
        .env_remove("SPINBAL_CHROMIUM")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("headless Chromium") && stderr.contains("chromium"),
        "{stderr}"
    );
    assert!(stderr.contains("but not report.pdf"), "{stderr}");
    // The rest of the report is written all the same.
    assert!(d.path().join("report.html").exists() && !d.path().join("report.pdf").exists());
}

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

/// `report AFTER --installed I --verify-before BEFORE` into `dir`: the shipped pair, with
/// the example's payload capped at 20 000 search nodes (the verification is under test;
/// for the mirror case the exact search beside the trim would otherwise run to its node
/// limit).
fn report_with_verification(after: &str, dir: &Path, extra: &[&str]) -> crate::util::Run {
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
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// `verify --json` on the same pair: the numbers the report's section must show.
fn verify_json(after: &str) -> serde_json::Value {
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

/// The floor and the recommendation are paired run by run: report.json gives both
/// at the level with their intervals and the paired difference, and the summary and
/// evidence sections state them.
#[test]
fn report_states_the_paired_floor_comparison() {
    let (d, r) = shared_demo();
    assert_eq!(r.code, 0, "{}", r.stderr);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("report.json")).unwrap()).unwrap();
    let f = &doc["balance"]["floor"]["versus_recommended"];
    assert_eq!(f["level"], "p997_lognormal");
    assert_eq!(f["paired_runs"], 1000);
    let val = |k: &str| f[k]["value"].as_f64().unwrap();
    let (lo, hi) = (
        f["difference_deg"]["ci95"]["lo"].as_f64().unwrap(),
        f["difference_deg"]["ci95"]["hi"].as_f64().unwrap(),
    );
    assert!((val("recommended_deg") - val("floor_deg") - val("difference_deg")).abs() < 1e-12);
    assert!(lo <= val("difference_deg") && val("difference_deg") <= hi);
    // Common random numbers: the paired interval is far narrower than the floor's own.
    let floor_width = f["floor_deg"]["ci95"]["hi"].as_f64().unwrap() - f["floor_deg"]["ci95"]["lo"].as_f64().unwrap();
    assert!(hi - lo < 0.5 * floor_width, "{f}");
    assert_eq!(f["below_floor"], val("difference_deg") < 0.0);
    assert_eq!(f["explanation"].is_string(), val("difference_deg") < 0.0);
    // The floor value is the floor study's own statistic.
    assert_eq!(
        f["floor_deg"]["value"],
        doc["balance"]["floor"]["coning_deg"]["p997_lognormal"]
    );
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    assert!(
        md.contains("on common random numbers (1000 paired runs, 95 % CIs)"),
        "summary"
    );
    assert!(md.contains("| recommended − floor (paired) |"), "evidence table");
    if val("difference_deg") < 0.0 {
        assert!(md.contains("Why below the floor:") && md.contains("Below the floor:"));
    }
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

/// The README's sample output is what `spinbal demo` prints (stderr, then stdout), run
/// as the README says, from a fresh directory ([`shared_demo`]); only the wall time is
/// normalised.
#[test]
fn readme_sample_output_is_the_demos() {
    let (_, out) = shared_demo();
    assert_eq!(out.code, 0, "{}", out.stderr);
    let normalise = |t: &str| -> String {
        t.lines()
            .map(|l| match (l.starts_with("verdict:"), l.rfind(" (")) {
                (true, Some(i)) if l.ends_with(" s)") => format!("{} (… s)", &l[..i]),
                _ => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let printed = normalise(&format!("{}{}", out.stderr, out.stdout));
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let start = readme.find("What it prints").expect("README: What it prints");
    let block = &readme[start..];
    let block = &block[block.find("```text\n").unwrap() + 8..];
    let block = &block[..block.find("```").unwrap()];
    assert_eq!(
        normalise(block.trim_end()),
        printed.trim_end(),
        "README.md's sample output differs from `spinbal demo`: paste the demo's output"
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

/// A stand-in Chromium: a shell script that writes `body` to the `--print-to-pdf=` path
/// and exits with `code`.
fn fake_chromium(dir: &Path, body: &str, code: i32) -> std::path::PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join("chromium");
    let script = format!(
        "#!/bin/sh\nfor a in \"$@\"; do case \"$a\" in --print-to-pdf=*) printf '%s' '{body}' > \"${{a#--print-to-pdf=}}\";; esac; done\nexit {code}\n"
    );
    std::fs::write(&p, script).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

/// `report.pdf` belongs to the set (listed with its hash, so the next report into the
/// directory replaces it), and a Chromium that fails leaves no PDF behind, not even
/// the half it printed.
#[test]
fn the_pdf_is_part_of_the_set_and_a_failed_print_leaves_none() {
    let bin = tempfile::tempdir().unwrap();
    let d = tempfile::tempdir().unwrap();
    let with = |chromium: &Path| {
        let f = crate::util::Fixture::example();
        pdf_report(&f, d.path())
            .env("SPINBAL_CHROMIUM", chromium)
            .output()
            .unwrap()
    };
    let good = with(&fake_chromium(bin.path(), "%PDF-1.4 stand-in", 0));
    assert_eq!(good.status.code(), Some(0), "{}", String::from_utf8_lossy(&good.stderr));
    let manifest = std::fs::read_to_string(d.path().join(".spinbal-set")).unwrap();
    assert!(manifest.lines().any(|l| l.ends_with("  report.pdf")), "{manifest}");
    let bad = with(&fake_chromium(bin.path(), "%PDF-1.4 half", 1));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("but not report.pdf"), "{stderr}");
    assert!(d.path().join("report.html").exists());
    assert!(!d.path().join("report.pdf").exists(), "a failed print left a PDF");
}

/// `demo --out DIR` never replaces an input the user edited in `DIR/inputs/`.
#[test]
fn demo_keeps_an_edited_input() {
    let (shared, first) = crate::util::shared_demo();
    assert_eq!(first.code, 0, "{}", first.stderr);
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("demo");
    let copied = std::process::Command::new("cp")
        .args(["-a", shared.path().to_str().unwrap(), out.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(copied.success());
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

/// Every value with an uncertainty in the report (HTML and Markdown) is rounded to it:
/// in each "value ± u" both carry the same number of decimals (`format::pm`).
#[test]
fn every_report_value_is_rounded_to_its_uncertainty() {
    let (d, r) = crate::util::shared_demo();
    assert_eq!(r.code, 0, "{}", r.stderr);
    let decimals = |t: &str| t.split_once('.').map_or(0, |(_, f)| f.len());
    for file in ["report.md", "report.html"] {
        let text = std::fs::read_to_string(d.path().join(file)).unwrap();
        let mut seen = 0;
        for (i, _) in text.match_indices(" ± ") {
            let before = text[..i].rsplit([' ', '(', '>', '|', '[']).next().unwrap_or("");
            let after = text[i + " ± ".len()..]
                .split([' ', ')', '<', '|', ';', ',', ']'])
                .next()
                .unwrap_or("");
            let number = |t: &str| t.parse::<f64>().is_ok();
            if !(number(before) && number(after)) {
                continue;
            }
            seen += 1;
            assert_eq!(
                decimals(before),
                decimals(after),
                "{file}: \"{before} ± {after}\" is not rounded to its u"
            );
        }
        assert!(seen > 20, "{file}: only {seen} values with u found");
    }
}
