//! `enter` under a kill, a second `enter` and a file changed beneath it: every reading
//! typed is kept, nothing is saved into a file another program changed.

use super::*;

#[test]
fn enter_survives_sigkill_and_resumes() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    filled_template(&dir);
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
        // NOTE: a slowly rising sequence passes every entry check (each set above the
        // ones before it, every set's spread within the timer's resolution).
        let value = |c: usize| format!("{:.5}", 1.6 + round as f64 * 3e-4 + c as f64 * 1e-5);
        writeln!(stdin, "{}", value(1)).unwrap();
        while confirmed < 5 {
            line.clear();
            if out.read_line(&mut line).unwrap() == 0 {
                break;
            }
            if line.contains("saved. n =") {
                confirmed += 1;
                writeln!(stdin, "{}", value(confirmed + 1)).unwrap();
            }
        }
        child.kill().unwrap();
        child.wait().unwrap();
        let r = rows(&csv);
        assert!(r.len() >= 5 * (round + 1), "round {round}: {} rows", r.len());
        assert!(
            r.iter()
                .all(|l| l.split(',').count() == 8 && l.split(',').nth(2).unwrap().parse::<f64>().is_ok()),
            "{r:?}"
        );
    }
    // A torn last line (a reading being written when the power went) is set aside.
    let mut f = std::fs::OpenOptions::new().append(true).open(&csv).unwrap();
    write!(f, "tare-45deg,1,1.20,,,1.20,op,2026-12").unwrap();
    drop(f);
    let before = rows(&csv).len() - 1;
    // Finish every set from a script on stdin (readings that pass every check: each
    // set above the empty table, bodies above their tares).
    let feed: String = (0..60).map(|k| format!("{:.5}\n", 1.6008 + k as f64 * 1e-5)).collect();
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
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("is not a complete row; it was moved to"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(dir.join("periods.csv.torn")).unwrap(),
        "tare-45deg,1,1.20,,,1.20,op,2026-12\n"
    );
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
    filled_template(&dir);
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
                if writeln!(stdin, "{:.6}", 1.1 + (round * 400 + k) as f64 * 1e-6).is_err() {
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
            assert_eq!(f.len(), 8, "round {round}: bad line {l:?}");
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

#[test]
fn a_second_enter_is_refused_while_the_first_runs() {
    let f = Fixture::example();
    f.filter_periods(|l| !l.starts_with("Ayz,"));
    let before = f.read("periods.csv");
    let mut a = Driver::start(&["enter", &f.session(), "--operator", "A. Tech"]);
    assert!(a.prompt().contains("Ayz reading 1/10"));
    let r = run(&["enter", &f.session(), "--operator", "B. Other"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("another `spinbal enter` is entering readings into this file")
            && r.stderr.contains("operator \"A. Tech\""),
        "{}",
        r.stderr
    );
    assert_eq!(f.read("periods.csv"), before, "the refused one wrote nothing");
    a.send("quit");
    assert_eq!(a.finish().0, 0);
    // Once the first has ended, the lock is free again.
    let out = spinbal()
        .args(["enter", &f.session()])
        .write_stdin("quit\n")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
}

/// The file under the lock is the file on disk: a periods file replaced while `enter`
/// runs (an editor saving by rename), deleted, or appended to by hand makes the next
/// reading fail with exit 2, nothing "saved" into a file nobody reads.
#[test]
fn a_periods_file_changed_under_enter_is_never_saved_into() {
    let ixx = example_readings("Ixx");
    for change in ["replace", "delete", "append"] {
        let f = audited_example(|l| !l.starts_with("Ixx,"));
        let periods = f.path("periods.csv");
        let mut d = Driver::start(&["enter", &f.session()]);
        assert!(d.prompt().contains("Ixx reading 1/10"));
        assert!(d.answer(&ixx[0]).contains("saved. n = 1"));
        match change {
            "replace" => {
                let tmp = f.path("periods.csv.new");
                std::fs::copy(&periods, &tmp).unwrap();
                std::fs::rename(&tmp, &periods).unwrap();
            }
            "delete" => std::fs::remove_file(&periods).unwrap(),
            _ => {
                let mut w = std::fs::OpenOptions::new().append(true).open(&periods).unwrap();
                writeln!(w, "Ixx,2,1.6236,,,,,").unwrap();
            }
        }
        let out = d.answer(&ixx[1]);
        assert!(!out.contains("saved. n = 2"), "{change}: {out}");
        let (code, _, err) = d.finish();
        assert_eq!(code, 2, "{change}: {err}");
        let why = match change {
            "replace" => "was replaced by another one",
            "delete" => "was deleted",
            _ => "another program wrote to the file",
        };
        assert!(
            err.contains(why) && err.contains("nothing was written"),
            "{change}: {err}"
        );
    }
}
