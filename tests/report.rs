//! `spinbal demo` / `spinbal report`: every file, every section and figure, a
//! self-contained HTML, byte-identical JSON for the same seed, and a real render.

use crate::util::{json, run};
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
const FIGURES: [&str; 4] = ["coning_hist.svg", "b_field_hist.svg", "trace.svg", "hole_map.svg"];
const FILES: [&str; 8] = [
    "report.html",
    "report.md",
    "installation.csv",
    "report.json",
    "coning_hist.svg",
    "b_field_hist.svg",
    "trace.svg",
    "hole_map.svg",
];

fn demo(dir: &Path) -> crate::util::Run {
    run(&["demo", "--out", dir.to_str().unwrap(), "--runs", "300"])
}

/// Every opening tag of `tag` has its closing tag.
fn balanced(html: &str, tag: &str) -> bool {
    let open = html.matches(&format!("<{tag}>")).count() + html.matches(&format!("<{tag} ")).count();
    open > 0 && open == html.matches(&format!("</{tag}>")).count()
}

#[test]
fn demo_writes_every_file_and_section() {
    let d = tempfile::tempdir().unwrap();
    let r = demo(d.path());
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

#[test]
fn second_demo_run_gives_byte_identical_json() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    assert_eq!(demo(a.path()).code, 0);
    assert_eq!(demo(b.path()).code, 0);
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
    let r = run(&[
        "report",
        "data/example/session.toml",
        "--payload",
        "data/example/payload.toml",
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
    let chromium = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .find(|p| Path::new(p).exists());
    let Some(chromium) = chromium else {
        eprintln!("chromium not installed: render check not run");
        return;
    };
    let d = tempfile::tempdir().unwrap();
    assert_eq!(demo(d.path()).code, 0);
    let png = d.path().join("shot.png");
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
            "data/example/payload.toml".into(),
            "--runs".into(),
            "20".into(),
            "--candidates".into(),
            "1".into(),
        ],
        vec![
            "report".into(),
            "data/example/session.toml".into(),
            "--payload".into(),
            "data/example/payload.toml".into(),
            "--runs".into(),
            "20".into(),
            "--candidates".into(),
            "1".into(),
            "--out".into(),
            dd("rep"),
        ],
        vec!["demo".into(), "--runs".into(), "20".into(), "--out".into(), dd("demo")],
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
    // enter: prompts to stderr, the JSON summary on stdout.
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

fn report_into(dir: &Path, extra: &[&str]) -> crate::util::Run {
    let mut args = vec![
        "report",
        "data/example/session.toml",
        "--payload",
        "data/example/payload.toml",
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
    let d = tempfile::tempdir().unwrap();
    let r = report_into(d.path(), &[]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    for text in [&html, &md] {
        assert!(!text.contains("p997_lognormal") && !text.contains("p95_lognormal"));
        assert!(text.contains("Branch-and-bound search: "));
        assert!(text.contains("Prepared by") && text.contains("Checked by") && text.contains("Approved by"));
        assert!(text.contains(&format!("spinbal {} (", env!("CARGO_PKG_VERSION"))));
    }
    // Checksums are hex, not numbers; the continuous-optimum sentence comes from
    // `Outcome::design_summary` (src/balance/workflow.rs), shared with the terminal.
    for line in md
        .lines()
        .filter(|l| !l.contains("SHA-256") && !l.starts_with("| data/"))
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
    if spinbal::report::pdf::find_chromium().is_none() {
        eprintln!("skipped: chromium not installed");
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let r = report_into(d.path(), &["--pdf", "--paper", "letter"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let pdf = std::fs::read(d.path().join("report.pdf")).unwrap();
    assert!(pdf.starts_with(b"%PDF"), "not a PDF");
    assert!(pdf.len() > 20_000, "PDF looks empty ({} bytes)", pdf.len());
}

#[test]
fn report_pdf_without_chromium_exits_2_naming_it() {
    let d = tempfile::tempdir().unwrap();
    let empty = tempfile::tempdir().unwrap();
    let out = crate::util::spinbal()
        .args([
            "report",
            "data/example/session.toml",
            "--payload",
            "data/example/payload.toml",
            "--out",
            d.path().to_str().unwrap(),
            "--runs",
            "50",
            "--candidates",
            "1",
            "--pdf",
        ])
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
    let r = run(&[
        "report",
        "data/example/session.toml",
        "--payload",
        "data/example/payload.toml",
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
        "data/example/payload.toml",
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
