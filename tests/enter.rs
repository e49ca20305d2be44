//! `spinbal template` and `spinbal enter`: stdin-driven entry, SIGKILL mid-session,
//! resume, a missing final newline, a torn last line, reordered columns, the lock,
//! the per-reading checks, and undo/correct read back by `measure`.

use crate::util::{Fixture, json, run, spinbal};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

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

/// The example's mass, CoM and calibration body: what a technician fills in.
const FILLED: [(&str, &str); 3] = [
    ("value_kg = nan ", "value_kg = 3.39826 "),
    ("value_m = [nan, nan, nan]", "value_m = [0.000269, -0.000374, 0.001248]"),
    ("inertia_kg_m2 = nan ", "inertia_kg_m2 = 0.00612 "),
];

/// `spinbal template DIR` with every FILL IN value filled in.
fn filled_template(dir: &std::path::Path) {
    assert_eq!(run(&["template", dir.to_str().unwrap()]).code, 0);
    fill_in(&dir.join("session.toml"));
}

fn fill_in(session: &std::path::Path) {
    let mut t = std::fs::read_to_string(session).unwrap();
    for (from, to) in FILLED {
        assert!(t.contains(from), "template has {from:?}");
        t = t.replacen(from, to, 1);
    }
    std::fs::write(session, t).unwrap();
}

/// Every value the template marks FILL IN is refused — by `measure` once periods
/// exist, and by `enter` before the first reading — naming every key; each filled in
/// alone still leaves the others named.
#[test]
fn template_placeholders_are_refused_before_the_first_reading() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    assert_eq!(run(&["template", dir.to_str().unwrap()]).code, 0);
    let session = dir.join("session.toml");
    let toml = std::fs::read_to_string(&session).unwrap();
    let marked: Vec<&str> = toml.lines().filter(|l| l.contains("FILL IN")).collect();
    assert_eq!(marked.len(), 3, "{marked:?}");
    assert!(marked.iter().all(|l| l.contains("nan")), "{marked:?}");
    let keys = "mass.value_kg, com.value_m, table.calibration.inertia_kg_m2";
    let out = spinbal()
        .args(["enter", session.to_str().unwrap()])
        .write_stdin("0.7313\n")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is not filled in") && err.contains(keys), "{err}");
    assert!(
        String::from_utf8_lossy(&out.stdout).is_empty(),
        "no prompt before the check"
    );
    assert_eq!(rows(&dir.join("periods.csv")).len(), 0, "no reading recorded");
    // measure, with every reading present.
    std::fs::copy(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/example/periods.csv"),
        dir.join("periods.csv"),
    )
    .unwrap();
    let r = run(&["measure", session.to_str().unwrap(), "--json"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let e = &json(&r)["error"];
    assert_eq!(e["key"], "mass.value_kg");
    assert!(e["message"].as_str().unwrap().contains(keys), "{e}");
    // One filled in: the others are still named.
    std::fs::write(&session, toml.replacen(FILLED[0].0, FILLED[0].1, 1)).unwrap();
    let r = run(&["measure", session.to_str().unwrap()]);
    assert!(
        r.stderr
            .contains("fill in com.value_m, table.calibration.inertia_kg_m2 before"),
        "{}",
        r.stderr
    );
    fill_in_rest(&session);
    let r = run(&["measure", session.to_str().unwrap(), "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

fn fill_in_rest(session: &std::path::Path) {
    let mut t = std::fs::read_to_string(session).unwrap();
    for (from, to) in &FILLED[1..] {
        t = t.replacen(from, to, 1);
    }
    std::fs::write(session, t).unwrap();
}

#[test]
fn template_writes_a_session_and_refuses_to_overwrite() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    let r = run(&["template", dir.to_str().unwrap(), "--payload", "SN-9"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let toml = std::fs::read_to_string(dir.join("session.toml")).unwrap();
    assert!(toml.contains("payload = \"SN-9\"") && toml.contains("MEASURE"));
    assert_eq!(
        std::fs::read_to_string(dir.join("periods.csv")).unwrap(),
        "set,repeat,period_s,note,supersedes,typed,operator,entered_at\n"
    );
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

/// Drives `spinbal enter` like a technician at a terminal: waits for each prompt
/// (the prompts end in `]: `), then answers.
struct Driver {
    child: Child,
    stdin: Option<ChildStdin>,
    rx: Receiver<String>,
    seen: String,
}

impl Driver {
    fn start(args: &[&str]) -> Driver {
        let mut c = Command::new(bin());
        c.args(args);
        Driver::spawn(c)
    }

    fn spawn(mut c: Command) -> Driver {
        let mut child = c
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (tx, rx) = channel();
        let mut out = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = out.read(&mut buf) {
                if n == 0 || tx.send(String::from_utf8_lossy(&buf[..n]).into_owned()).is_err() {
                    break;
                }
            }
        });
        Driver {
            stdin: child.stdin.take(),
            child,
            rx,
            seen: String::new(),
        }
    }

    /// Output up to and including the next prompt (or to the end of output).
    fn prompt(&mut self) -> String {
        let deadline = Instant::now() + Duration::from_secs(30);
        let mut got = String::new();
        while !got.ends_with("]: ") {
            match self.rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok(s) => got.push_str(&s),
                Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) => panic!("no prompt within 30 s; got {got:?}"),
            }
        }
        self.seen.push_str(&got);
        got
    }

    fn send(&mut self, line: &str) {
        // A process that has ended is seen by the caller's assertions (exit code, stderr).
        let _ = writeln!(self.stdin.as_mut().unwrap(), "{line}");
    }

    /// Sends `line` and returns the output up to the next prompt.
    fn answer(&mut self, line: &str) -> String {
        self.send(line);
        self.prompt()
    }

    /// Closes stdin and returns (exit code, all of stdout, stderr).
    fn finish(mut self) -> (i32, String, String) {
        drop(self.stdin.take());
        self.prompt();
        let mut err = String::new();
        self.child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
        let code = self.child.wait().unwrap().code().unwrap_or(-1);
        (code, self.seen, err)
    }
}

/// The example's readings of `set`, in file order.
fn example_readings(set: &str) -> Vec<String> {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/example/periods.csv"))
        .unwrap()
        .lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0] == set).then(|| f[2].to_string())
        })
        .collect()
}

/// Feeds `values` to `enter` on `session`, answering yes to every suspect question.
fn enter_all(session: &str, values: &[String]) -> (i32, String, String) {
    let mut d = Driver::start(&["enter", session]);
    d.prompt();
    for v in values {
        let mut out = d.answer(v);
        while out.ends_with("[y/N]: ") {
            out = d.answer("y");
        }
    }
    d.finish()
}

/// The example with the audit columns `enter` writes, keeping the rows `keep` accepts.
fn audited_example(mut keep: impl FnMut(&str) -> bool) -> Fixture {
    let f = Fixture::example();
    let t = f.read("periods.csv");
    let mut out = String::from("set,repeat,period_s,note,supersedes,typed,operator,entered_at\n");
    for l in t.lines().skip(1).filter(|l| keep(l)) {
        out.push_str(&format!("{l},,,,,\n"));
    }
    f.write("periods.csv", &out);
    f
}

#[test]
fn template_is_read_back_by_measure_once_periods_exist() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    let name = "ASSP \"Echo\" \\ SN-3";
    let r = run(&[
        "template",
        dir.to_str().unwrap(),
        "--payload",
        name,
        "--operator",
        "O'Neil, A.",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let session = dir.join("session.toml");
    let s = session.to_str().unwrap();
    fill_in(&session);
    let (sets, _, _) = spinbal::measure::session::planned_sets(&session).unwrap();
    let values: Vec<String> = sets.iter().flat_map(|p| example_readings(&p.name)).collect();
    assert_eq!(values.len(), 110);
    let (code, out, err) = enter_all(s, &values);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("all sets complete"), "{out}");
    // The digits typed are kept (the example has 0.7310-style trailing zeros).
    let csv = std::fs::read_to_string(dir.join("periods.csv")).unwrap();
    for v in &values {
        assert!(csv.contains(&format!(",{v},")), "{v} not kept as typed");
    }
    assert!(csv.contains("\"O'Neil, A.\""), "operator quoted by the csv writer");
    let r = run(&["measure", s, "--json", "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(json(&r)["session"]["payload"], name);
}

#[test]
fn last_reading_without_final_newline_is_kept() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    filled_template(&dir);
    let csv = dir.join("periods.csv");
    std::fs::write(&csv, "set,repeat,period_s\nempty,1,0.7313\nempty,2,0.7316").unwrap();
    let out = spinbal()
        .args(["enter", dir.join("session.toml").to_str().unwrap()])
        .write_stdin("0.7319\nquit\n")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("periods.csv:3: the last line had no final newline; it is kept"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap(),
        "set,repeat,period_s\nempty,1,0.7313\nempty,2,0.7316\nempty,3,0.7319\n"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("resuming: 2 reading(s) already on file"), "{stdout}");
    assert!(stdout.contains("incomplete: empty 3/10, calibration 0/10"), "{stdout}");
}

/// A hand-made file with its own column order, a `note` column, CRLF line ends and
/// repeats renumbered by hand: rows are appended in its order with max + 1, and
/// `measure` reads the result.
#[test]
fn reordered_columns_and_hand_numbered_repeats() {
    let f = Fixture::example();
    let t = f.read("periods.csv");
    let mut out = String::from("period_s,note,set,repeat\r\n");
    let mut ayz = 0;
    for l in t.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        if c[0] == "Ayz" {
            ayz += 1;
            if ayz > 8 {
                continue;
            }
            // Gaps and a high number, as after a hand edit.
            let rep = [1, 2, 3, 5, 6, 7, 8, 12][ayz - 1];
            out.push_str(&format!("{},hand,{},{rep}\r\n", c[2], c[0]));
        } else {
            out.push_str(&format!("{},,{},{}\r\n", c[2], c[0], c[1]));
        }
    }
    f.write("periods.csv", &out);
    let (code, _, err) = enter_all(&f.session(), &["1.7221".into(), "1.7219".into()]);
    assert_eq!(code, 0, "{err}");
    let t = f.read("periods.csv");
    assert!(
        t.ends_with(",hand,Ayz,12\r\n1.7221,,Ayz,13\r\n1.7219,,Ayz,14\r\n"),
        "{t}"
    );
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let sets = &json(&r)["sets"];
    let ayz = sets.as_array().unwrap().iter().find(|s| s["name"] == "Ayz").unwrap();
    assert_eq!(ayz["n"], 10);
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

#[test]
fn out_of_range_is_refused_and_never_recorded() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    filled_template(&dir);
    let out = spinbal()
        .args(["enter", dir.join("session.toml").to_str().unwrap()])
        .write_stdin("7.313\ny\nQUIT\n")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("not recorded: 7.313 s is outside the session's plausible range [0.3, 3] s"),
        "{stdout}"
    );
    assert!(
        stdout.contains("not recorded: \"y\" is neither a period nor a command (type `help`)"),
        "{stdout}"
    );
    assert_eq!(rows(&dir.join("periods.csv")).len(), 0);
}

#[test]
fn a_ten_times_typo_is_recorded_only_after_an_explicit_yes() {
    // Ixx: 5 readings on file; Iyy not started (its first reading is checked against
    // the other orientations and the tare).
    let mut ixx = 0;
    let f = audited_example(|l| {
        if l.starts_with("Ixx,") {
            ixx += 1;
            return ixx <= 5;
        }
        !l.starts_with("Iyy,")
    });
    let mut d = Driver::start(&["enter", &f.session()]);
    assert!(d.prompt().contains("Ixx reading 6/10"));
    let q = d.answer("16.238");
    assert!(
        q.contains("16.238 s is") && q.contains("σ from this set's median 1.623"),
        "{q}"
    );
    assert!(q.ends_with("record anyway? [y/N]: "), "{q}");
    // A reading typed at the question is named and the question asked again.
    let again = d.answer("1.6236");
    assert!(
        again.contains("\"1.6236\" is not an answer") && again.ends_with("record anyway? [y/N]: "),
        "{again}"
    );
    assert!(d.answer("n").contains("not recorded."));
    d.answer("16.238");
    assert!(d.answer("").contains("not recorded."), "Enter alone means no");
    d.answer("16.238");
    assert!(d.answer("Y").contains("saved. n = 6"));
    // Withdraw it again and finish the set.
    let u = d.answer("UNDO");
    assert!(u.contains("withdrew \"Ixx\" reading 6 (repeat 6, 16.238 s)"), "{u}");
    for v in ["1.6236", "1.6233", "1.6240", "1.6237"] {
        d.answer(v);
    }
    let last = d.answer("1.6235");
    assert!(last.contains("== set \"Iyy\""), "{last}");
    // First reading of a set: compared with the other orientations and the tare.
    let q = d.answer("16.215");
    assert!(
        q.contains("a factor 10.0 from the other orientations' median period"),
        "{q}"
    );
    d.answer("no");
    let q = d.answer("0.16215");
    assert!(q.contains("not longer than the empty table's period"), "{q}");
    d.answer("n");
    let (code, out, _) = d.finish();
    assert_eq!(code, 0);
    assert!(out.contains("incomplete: Iyy 0/10"), "{out}");
    let t = f.read("periods.csv");
    assert!(!t.contains("16.215") && !t.contains("0.16215"));
    assert_eq!(
        t.lines().filter(|l| l.contains("16.238")).count(),
        1,
        "recorded once, after the yes"
    );
}

#[test]
fn undo_and_correct_leave_an_audit_trail_that_measure_honours() {
    let f = audited_example(|l| !l.starts_with("Ixx,") && !l.starts_with("Iyy,"));
    let ixx = example_readings("Ixx");
    let mut d = Driver::start(&["enter", &f.session(), "--operator", "A. Tech"]);
    d.prompt();
    d.answer(&ixx[0]);
    d.answer(&ixx[1]);
    // A slip of the finger: 1.6334 for 1.6234, confirmed by mistake.
    let q = d.answer("1.6334");
    assert!(q.contains("record anyway?"), "{q}");
    d.answer("y");
    let c = d.answer("correct 3 1.6234");
    assert!(
        c.contains("corrected \"Ixx\" reading 3 (repeat 3): 1.6334 s → 1.6234 s") && c.contains("saved. n = 3"),
        "{c}"
    );
    for v in &ixx[3..] {
        d.answer(v);
    }
    // The set is complete and the prompt has moved on to Iyy; `undo` withdraws Ixx's
    // last reading, and the prompt goes back to Ixx for it.
    let u = d.answer("undo");
    assert!(
        u.contains("withdrew \"Ixx\" reading 10 (repeat 11") && u.contains("Ixx reading 10/10"),
        "{u}"
    );
    let back = d.answer(&ixx[9]);
    assert!(back.contains("Iyy reading 1/10"), "{back}");
    let mut out = String::new();
    for v in example_readings("Iyy") {
        out = d.answer(&v);
        while out.ends_with("[y/N]: ") {
            out = d.answer("y");
        }
    }
    assert!(out.contains("all sets complete"), "{out}");
    assert_eq!(d.finish().0, 0);
    let t = f.read("periods.csv");
    assert!(t.contains("\nIxx,3,1.6334,recorded after a warning:"), "{t}");
    assert!(t.contains(",3,correct 3 1.6234,A. Tech,20"), "{t}");
    assert!(t.contains("\nIxx,12,,withdrawn,11,undo,A. Tech,20"), "{t}");
    // `measure` uses exactly the example's ten Ixx readings.
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let base = run(&["measure", "data/example/session.toml", "--json", "--mc-draws", "0"]);
    let pick = |r: &crate::util::Run| {
        json(r)["sets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == "Ixx")
            .unwrap()
            .clone()
    };
    let (a, b) = (pick(&r), pick(&base));
    assert_eq!(a["n"], 10);
    let close = |x: &serde_json::Value, y: &serde_json::Value| {
        let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
        (x - y).abs() <= 1e-12 * y.abs().max(1e-12)
    };
    assert!(close(&a["mean_s"], &b["mean_s"]), "{a} vs {b}");
    for i in 0..6 {
        let (x, y) = (&json(&r)["inertia"]["value"][i], &json(&base)["inertia"]["value"][i]);
        assert!(close(x, y), "element {i}: {x} vs {y}");
    }
}

#[test]
fn undo_needs_the_audit_columns() {
    let f = Fixture::example();
    f.filter_periods(|l| !l.starts_with("Ayz,"));
    let out = spinbal()
        .args(["enter", &f.session()])
        .write_stdin("1.7221\nundo\nquit\n")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("not possible:") && stdout.contains("need `repeat` and `supersedes` columns"),
        "{stdout}"
    );
}

/// Through a pseudo-terminal (util-linux `script`), as at the bench: the prompts appear
/// before the answer is typed, and the commands work in any case.
#[test]
fn enter_through_a_pseudo_terminal() {
    if Command::new("script").arg("--version").output().is_err() {
        crate::util::skipped(
            "pseudo-terminal test",
            "no `script` (util-linux) to make a pseudo-terminal",
        );
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    filled_template(&dir);
    let cmd = format!(
        "{} enter {} --repeats 3",
        bin().display(),
        dir.join("session.toml").display()
    );
    let mut c = Command::new("script");
    c.args(["-q", "-e", "-c", &cmd, "/dev/null"]);
    let mut t = Driver::spawn(c);
    assert!(
        t.prompt()
            .contains("empty reading 1/3 (s) [help skip undo correct quit]: ")
    );
    assert!(
        t.answer("0.7313")
            .contains("saved. n = 1, mean = 0.73130 s (n = 1, no spread yet)")
    );
    assert!(t.answer("Help").contains("Nothing is deleted"));
    let q = t.answer("7.313");
    assert!(q.contains("outside the session's plausible range"), "{q}");
    t.send("Quit");
    let (code, out, _) = t.finish();
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("incomplete: empty 1/3"), "{out}");
    assert_eq!(rows(&dir.join("periods.csv")).len(), 1);
}

/// `correct N` changes the reading the prompt called reading N, after an `undo` and a
/// `correct` have added rows (repeat numbers no longer match reading numbers); driven
/// through a pseudo-terminal as at the bench.
#[test]
fn correct_n_names_the_reading_the_prompt_showed() {
    if Command::new("script").arg("--version").output().is_err() {
        crate::util::skipped(
            "pseudo-terminal test",
            "no `script` (util-linux) to make a pseudo-terminal",
        );
        return;
    }
    let f = audited_example(|l| !l.starts_with("Ixx,"));
    let cmd = format!("{} enter {}", bin().display(), f.session());
    let mut c = Command::new("script");
    c.args(["-q", "-e", "-c", &cmd, "/dev/null"]);
    let mut t = Driver::spawn(c);
    assert!(t.prompt().contains("Ixx reading 1/10"));
    for v in ["1.6238", "1.6236", "1.6233", "1.6240"] {
        t.answer(v);
    }
    // Reading 5 typed wrong, withdrawn, typed again (repeat 6).
    if t.answer("1.6299").ends_with("[y/N]: ") {
        t.answer("y");
    }
    assert!(t.answer("undo").contains("withdrew \"Ixx\" reading 5 (repeat 5"));
    let p = t.answer("1.6237");
    assert!(p.contains("Ixx reading 6/10"), "{p}");
    // Reading 2 corrected (repeat 7 supersedes repeat 2): still reading 2.
    let c2 = t.answer("correct 2 1.6235");
    assert!(
        c2.contains("corrected \"Ixx\" reading 2 (repeat 2): 1.6236 s → 1.6235 s"),
        "{c2}"
    );
    let p = t.answer("1.6239");
    assert!(p.contains("Ixx reading 7/10"), "{p}");
    // The prompt called 1.6237 reading 5: `correct 5` changes it, not repeat 5.
    let c5 = t.answer("correct 5 1.6236");
    assert!(
        c5.contains("corrected \"Ixx\" reading 5 (repeat 7): 1.6237 s → 1.6236 s"),
        "{c5}"
    );
    let c6 = t.answer("CORRECT 6 1.6238");
    assert!(
        c6.contains("corrected \"Ixx\" reading 6 (repeat 9): 1.6239 s → 1.6238 s"),
        "{c6}"
    );
    assert!(t.answer("correct 9 1.6").contains("no such reading in use"));
    t.send("quit");
    assert_eq!(t.finish().0, 0);
    let log = spinbal::measure::log::PeriodLog::open(&f.path("periods.csv"), "x")
        .unwrap()
        .0;
    let values: Vec<&str> = log.readings("Ixx").iter().map(|r| r.period_text.as_str()).collect();
    assert_eq!(values, ["1.6238", "1.6235", "1.6233", "1.6240", "1.6236", "1.6238"]);
}

/// One line reader: the same bad row of periods.csv, with LF, CRLF or lone-CR line ends
/// and comment and blank lines before it, is cited at the same editor line by `enter`
/// (a note on opening the file) and by `measure` (the error), for a bad period and for
/// a row with too many fields.
#[test]
fn enter_and_measure_cite_the_same_line_for_a_bad_row() {
    let line_of = |text: &str| -> Option<u64> {
        let i = text.find("periods.csv:")? + "periods.csv:".len();
        text[i..].split(':').next()?.parse().ok()
    };
    let example =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/example/periods.csv"))
            .unwrap();
    let rows: Vec<&str> = example.lines().skip(1).collect();
    for (bad, what) in [("Ixx,3,1.62x8", "is not"), ("Ixx,3,1.6238,extra", "fields")] {
        for eol in ["\n", "\r\n", "\r"] {
            for comments in [false, true] {
                let mut lines: Vec<String> = vec!["set,repeat,period_s".into()];
                if comments {
                    lines.extend(["# bench 2, timer T-7".into(), String::new(), "# after lunch".into()]);
                }
                lines.extend(rows[..20].iter().map(|s| s.to_string()));
                if comments {
                    lines.push(String::new());
                }
                lines.push(bad.into());
                let expected = lines.len() as u64;
                lines.extend(rows[20..].iter().map(|s| s.to_string()));
                let f = Fixture::example();
                f.write("periods.csv", &(lines.join(eol) + eol));
                let case = format!("{bad:?} eol {eol:?} comments {comments}");
                let m = run(&["measure", &f.session(), "--mc-draws", "0"]);
                assert_eq!(m.code, 2, "{case}: {}", m.stderr);
                assert!(m.stderr.contains(what), "{case}: {}", m.stderr);
                let e = spinbal()
                    .args(["enter", &f.session()])
                    .write_stdin("quit\n")
                    .output()
                    .unwrap();
                let e_err = String::from_utf8_lossy(&e.stderr);
                assert_eq!(line_of(&m.stderr), Some(expected), "{case}: measure: {}", m.stderr);
                assert_eq!(line_of(&e_err), Some(expected), "{case}: enter: {e_err}");
            }
        }
    }
}

/// Each orientation's header says how to mount the body: the shaft axis in words, and
/// the session's `mounting` text when it gives one; `measure` accepts the key.
#[test]
fn set_headers_describe_the_mounting() {
    let f = Fixture::example();
    f.replace(
        "session.toml",
        "axis = [0.7071067812, 0, 0.7071067812]",
        "axis = [0.7071067812, 0, 0.7071067812]\nmounting = \"on its side, connector up\"",
    );
    assert_eq!(run(&["measure", &f.session(), "--mc-draws", "0"]).code, 0);
    f.filter_periods(|l| l.starts_with("set,"));
    let out = spinbal()
        .args(["enter", &f.session()])
        .write_stdin("skip\n".repeat(10) + "quit\n")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("== set \"Ixx\" (6 of 11): body in fixture \"horizontal\", shaft along +x (G) =="),
        "{text}"
    );
    assert!(
        text.contains("== set \"Axz\" (10 of 11): body in fixture \"45deg\", shaft 45° between +x and +z (G): on its side, connector up =="),
        "{text}"
    );
}

/// A row typed by hand in the template's header (audit cells empty) and saved without a
/// final newline is a complete row: `enter` keeps it, adds the newline and counts it;
/// only a torn write of its own is set aside.
#[test]
fn a_hand_typed_last_row_without_newline_is_kept() {
    let f = Fixture::example();
    f.write(
        "periods.csv",
        "set,repeat,period_s,note,supersedes,typed,operator,entered_at\nempty,1,0.7317,,,,,",
    );
    let out = spinbal()
        .args(["enter", &f.session()])
        .write_stdin("quit\n")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("not a complete row"), "{stderr}");
    assert!(!f.path("periods.csv.torn").exists());
    assert!(
        f.read("periods.csv").ends_with("empty,1,0.7317,,,,,\n"),
        "{}",
        f.read("periods.csv")
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("empty reading 2/10"));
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
