//! `spinbal template` and `spinbal enter`: stdin-driven entry, SIGKILL mid-session,
//! resume, and a torn last line.

use crate::util::run;
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};

fn bin() -> std::path::PathBuf {
    assert_cmd::cargo::cargo_bin("spinbal")
}

fn rows(csv: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(str::to_string)
        .collect()
}

#[test]
fn template_writes_a_session_and_refuses_to_overwrite() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    let r = run(&["template", dir.to_str().unwrap(), "--payload", "SN-9"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let toml = std::fs::read_to_string(dir.join("session.toml")).unwrap();
    assert!(toml.contains("payload = \"SN-9\"") && toml.contains("MEASURE"));
    let (sets, _, _) = spinbal::session::planned_sets(&dir.join("session.toml")).unwrap();
    assert_eq!(sets.len(), 11);
    let r = run(&["template", dir.to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("refusing to overwrite"));
}

#[test]
fn enter_survives_sigkill_and_resumes() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    assert_eq!(run(&["template", dir.to_str().unwrap()]).code, 0);
    let session = dir.join("session.toml");
    let csv = dir.join("periods.csv");
    for round in 0..3 {
        let mut child = Command::new(bin())
            .args(["enter", session.to_str().unwrap(), "--repeats", "4"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        // Confirm 5 readings, then kill without closing stdin.
        let mut confirmed = 0;
        let mut line = String::new();
        writeln!(stdin, "1.{round}01").unwrap();
        while confirmed < 5 {
            line.clear();
            if out.read_line(&mut line).unwrap() == 0 {
                break;
            }
            if line.contains("saved. n =") {
                confirmed += 1;
                writeln!(stdin, "1.{round}0{}", confirmed + 1).unwrap();
            }
        }
        child.kill().unwrap();
        child.wait().unwrap();
        let r = rows(&csv);
        assert!(r.len() >= 5 * (round + 1), "round {round}: {} rows", r.len());
        assert!(
            r.iter()
                .all(|l| l.split(',').count() == 3 && l.rsplit(',').next().unwrap().parse::<f64>().is_ok())
        );
    }
    // A torn last line (a reading being written when the power went) is dropped.
    let mut f = std::fs::OpenOptions::new().append(true).open(&csv).unwrap();
    write!(f, "tare-45deg,1,1.20").unwrap();
    drop(f);
    let before = rows(&csv).len() - 1;
    // Finish every set from a script on stdin.
    let feed: String = (0..60).map(|k| format!("1.{:03}\n", 100 + k)).collect();
    let out = Command::new(bin())
        .args(["enter", session.to_str().unwrap(), "--repeats", "4"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .and_then(|mut c| {
            c.stdin.take().unwrap().write_all(feed.as_bytes())?;
            c.wait_with_output()
        })
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("all sets complete"), "{stdout}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("dropping an unconfirmed partial line"));
    let r = rows(&csv);
    assert_eq!(r.len(), 11 * 4, "every set has 4 readings");
    assert!(r.len() > before);
    // Each set's repeats are numbered 1..=4 exactly once.
    for set in ["empty", "calibration", "tare-vertical", "Izz", "Ayz"] {
        let reps: Vec<&str> = r
            .iter()
            .filter(|l| l.starts_with(&format!("{set},")))
            .map(|l| l.split(',').nth(1).unwrap())
            .collect();
        assert_eq!(reps, ["1", "2", "3", "4"], "{set}");
    }
}
