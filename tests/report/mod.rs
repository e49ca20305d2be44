//! `spinbal demo` / `spinbal report`: every file, every section and figure, a
//! self-contained HTML, byte-identical JSON for the same seed, and a real render.

use crate::util::{json, run, shared_demo, strict_demo};
use std::path::Path;

mod pdf;
mod set;
mod verification;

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
        "--mc-draws",
        "2000",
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
            "--mc-draws".into(),
            "2000".into(),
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
        "--mc-draws",
        "2000",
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
        assert!(md.contains(". The recommendation is below the floor by") && md.contains("Below the floor:"));
    }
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
