//! `spinbal template` and `spinbal enter`: stdin-driven entry, SIGKILL mid-session,
//! resume, a missing final newline, a torn last line, reordered columns, the lock,
//! the per-reading checks, and undo/correct read back by `measure`.

use crate::util::{Fixture, json, run, spinbal};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

mod audit;
mod crash;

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
    let out = crate::util::run_stdin(&["enter", session.to_str().unwrap()], "0.7313\n");
    assert_eq!(out.code, 2);
    let err = out.stderr.clone();
    assert!(err.contains("is not filled in") && err.contains(keys), "{err}");
    assert!(out.stdout.clone().is_empty(), "no prompt before the check");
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
    // A file where the directory should be, or above it, is named as a file.
    let file = dir.join("session.toml");
    for target in [file.clone(), file.join("deeper")] {
        let r = run(&["template", target.to_str().unwrap()]);
        crate::util::assert_bad_input(&r, &["session.toml: is a file, not a directory"]);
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
    let out = crate::util::run_stdin(&["enter", dir.join("session.toml").to_str().unwrap()], "0.7319\nquit\n");
    let stderr = out.stderr.clone();
    assert!(
        stderr.contains("periods.csv:3: the last line had no final newline; it is kept"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap(),
        "set,repeat,period_s\nempty,1,0.7313\nempty,2,0.7316\nempty,3,0.7319\n"
    );
    let stdout = out.stdout.clone();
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
    let out = crate::util::run_stdin(&["enter", &f.session()], &("skip\n".repeat(10) + "quit\n"));
    let text = out.stdout.clone();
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
    let out = crate::util::run_stdin(&["enter", &f.session()], "quit\n");
    let stderr = out.stderr.clone();
    assert!(!stderr.contains("not a complete row"), "{stderr}");
    assert!(!f.path("periods.csv.torn").exists());
    assert!(
        f.read("periods.csv").ends_with("empty,1,0.7317,,,,,\n"),
        "{}",
        f.read("periods.csv")
    );
    assert!(out.stdout.clone().contains("empty reading 2/10"));
}

/// A set captured from the light gate (crossings in the timestamps file) is complete to
/// `enter`: it is named as captured and never offered for typing, so the session stays
/// one that `measure` reads (a set is typed periods or crossings, not both).
#[test]
fn a_captured_set_is_not_offered_for_typing() {
    let f = Fixture::example();
    let periods: String = f
        .read("periods.csv")
        .lines()
        .filter(|l| !l.starts_with("Izz,"))
        .map(|l| format!("{l}\n"))
        .collect();
    f.write("periods.csv", &periods);
    f.replace(
        "session.toml",
        "file = \"periods.csv\"",
        "file = \"periods.csv\"\ntimestamps_file = \"crossings.csv\"",
    );
    let crossings: String = (0..30)
        .map(|i| format!("Izz,{:.6}\n", 0.5 + 1.619 * i as f64))
        .collect();
    f.write("crossings.csv", &format!("set,t_s\n{crossings}"));
    let out = crate::util::run_stdin(&["enter", &f.session(), "--json"], "quit\n");
    let stderr = out.stderr.clone();
    assert!(
        stderr.contains("set \"Izz\": 30 light-gate crossings in") && stderr.contains("(captured): not typed"),
        "{stderr}"
    );
    assert!(!stderr.contains("Izz reading"), "{stderr}");
    assert!(stderr.contains("all sets complete"), "{stderr}");
    let j: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(j["complete"], true, "{j}");
    assert_eq!(f.read("periods.csv"), periods, "nothing typed into the captured set");
    let m = run(&["measure", &f.session(), "--json", "--mc-draws", "0"]);
    assert_eq!(m.code, 0, "{}", m.stderr);
}
