//! `report --pdf`: printed by Chromium when it is installed, part of the set, and a
//! failed print leaves none.

use super::*;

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
pub(super) fn pdf_report(f: &crate::util::Fixture, dir: &Path) -> assert_cmd::Command {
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
        "--mc-draws",
        "2000",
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

/// A stand-in Chromium: a shell script that writes `body` to the `--print-to-pdf=` path
/// and exits with `code`.
pub(super) fn fake_chromium(dir: &Path, body: &str, code: i32) -> std::path::PathBuf {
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
