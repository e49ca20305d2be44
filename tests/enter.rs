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
    let (sets, _, _) = spinbal::measure::session::planned_sets(&dir.join("session.toml")).unwrap();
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

/// SIGKILL at pseudo-random moments while readings stream in, twelve times over: every
/// reading confirmed on stdout is on disk, and every complete line of the CSV is valid.
#[test]
fn enter_survives_sigkill_at_random_points() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    assert_eq!(run(&["template", dir.to_str().unwrap()]).code, 0);
    let session = dir.join("session.toml");
    let csv = dir.join("periods.csv");
    let mut confirmed_total = 0usize;
    for round in 0..12u64 {
        let mut child = Command::new(bin())
            .args(["enter", session.to_str().unwrap(), "--repeats", "50"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        let out = child.stdout.take().unwrap();
        let confirmed = Arc::new(AtomicUsize::new(0));
        let c2 = confirmed.clone();
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                // Prompts and confirmations share lines: count confirmations.
                c2.fetch_add(line.matches("saved. n =").count(), Ordering::SeqCst);
            }
        });
        let writer = std::thread::spawn(move || {
            for k in 0..400 {
                if writeln!(stdin, "1.{:04}", 1000 + k).is_err() {
                    break;
                }
            }
        });
        // NOTE: delays from a fixed LCG: reproducible, spread over 0–25 ms.
        let delay = (round
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407)
            >> 33)
            % 25;
        std::thread::sleep(std::time::Duration::from_millis(delay));
        child.kill().unwrap();
        child.wait().unwrap();
        let _ = writer.join();
        let _ = reader.join();
        let text = std::fs::read_to_string(&csv).unwrap();
        let complete: Vec<&str> = text
            .split_inclusive('\n')
            .filter(|l| l.ends_with('\n'))
            .skip(1)
            .collect();
        for l in &complete {
            let f: Vec<&str> = l.trim_end().split(',').collect();
            assert_eq!(f.len(), 3, "round {round}: bad line {l:?}");
            assert!(f[2].parse::<f64>().is_ok(), "round {round}: bad period {l:?}");
        }
        confirmed_total += confirmed.load(Ordering::SeqCst);
        eprintln!(
            "round {round}: killed after {delay} ms, {confirmed_total} confirmed, {} lines",
            complete.len()
        );
        assert!(
            complete.len() >= confirmed_total,
            "round {round}: {} lines on disk < {confirmed_total} confirmed",
            complete.len()
        );
    }
}
