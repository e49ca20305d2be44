//! `capture` through a pseudo-terminal the test holds as the timer (master side), and
//! `import` of each saved format, both into `measure`.

use crate::util::{Fixture, assert_bad_input, json, run};
use spinbal::capture::format::{Gate, GateEvent};
use spinbal::capture::simulate::{Pendulum, gate_changes, vernier2_header, vernier2_line};
use std::io::Write;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The simulated undamped period (s) and the seed of every stream here.
const PERIOD_S: f64 = 1.62;
const SEED: u64 = 35;

/// The example session with a timestamps file and no `Izz` periods: the set the runs fill.
fn izz_fixture() -> Fixture {
    let f = Fixture::example();
    f.filter_periods(|l| !l.starts_with("Izz,"));
    f.replace(
        "session.toml",
        "file = \"periods.csv\"",
        "file = \"periods.csv\"\ntimestamps_file = \"crossings.csv\"",
    );
    f
}

/// The simulated pendulum's gate changes: `passes` passes, none missed by chance.
fn events(passes: u64) -> Vec<GateEvent> {
    let p = Pendulum {
        miss_probability: 0.0,
        ..Pendulum::new(PERIOD_S)
    };
    gate_changes(&p, passes, SEED)
}

fn vernier2(events: &[GateEvent]) -> String {
    let mut s = vernier2_header("test timer");
    for (i, e) in events.iter().enumerate() {
        s.push_str(&vernier2_line(i as u64 + 1, e));
    }
    s
}

/// Held while a pseudo-terminal is opened and while a capture is spawned: the test
/// threads run side by side, and a child started between `pair()` and `FD_CLOEXEC`
/// would inherit another test's master, which then never closes (no unplug).
static SPAWN: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn close_on_exec(fd: &impl std::os::fd::AsRawFd) {
    // SAFETY: F_SETFD on a descriptor this process owns.
    let r = unsafe { libc::fcntl(fd.as_raw_fd(), libc::F_SETFD, libc::FD_CLOEXEC) };
    assert_eq!(r, 0, "fcntl(FD_CLOEXEC)");
}

/// A pseudo-terminal pair, or `None` (with a note that the test is skipped).
fn pty(test: &str) -> Option<(serialport::TTYPort, serialport::TTYPort, String)> {
    let _guard = SPAWN.lock().unwrap_or_else(|e| e.into_inner());
    match serialport::TTYPort::pair() {
        Ok((master, slave)) => {
            close_on_exec(&master);
            close_on_exec(&slave);
            let name = serialport::SerialPort::name(&slave).expect("slave name");
            Some((master, slave, name))
        }
        Err(e) => {
            eprintln!("{test}: skipped: no pseudo-terminal on this machine ({e})");
            None
        }
    }
}

/// Writes everything to the master side, waiting while the reader catches up.
fn feed(master: &mut serialport::TTYPort, text: &[u8]) {
    let mut rest = text;
    let deadline = Instant::now() + Duration::from_secs(60);
    while !rest.is_empty() {
        match master.write(rest) {
            Ok(n) => rest = &rest[n..],
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("write to the pseudo-terminal: {e}"),
        }
        assert!(Instant::now() < deadline, "the capture stopped reading");
    }
}

/// A pseudo-terminal pair, the Izz fixture and `capture` on the pair's slave with
/// `extra` flags: what most capture tests start from (`None`: no pseudo-terminal, the
/// test says it is skipped).
fn start_capture(test: &str, extra: &[&str]) -> Option<(serialport::TTYPort, serialport::TTYPort, Fixture, Child)> {
    let (master, slave, device) = pty(test)?;
    let f = izz_fixture();
    let child = capture(&f, &device, extra);
    Some((master, slave, f, child))
}

fn capture(f: &Fixture, device: &str, extra: &[&str]) -> Child {
    let _guard = SPAWN.lock().unwrap_or_else(|e| e.into_inner());
    Command::new(assert_cmd::cargo::cargo_bin!("spinbal"))
        .args(["capture", &f.session(), "--set", "Izz", "--port", device])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("capture starts")
}

/// The timer unplugged: both sides of the pair closed, then the capture's end.
fn unplug(master: serialport::TTYPort, slave: serialport::TTYPort, child: Child) -> (i32, String, String) {
    drop(master);
    drop(slave);
    wait(child)
}

fn wait(child: Child) -> (i32, String, String) {
    let out = child.wait_with_output().expect("capture ends");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Waits until the gate-event log has `rows` rows: every line sent was logged.
fn wait_for_log(f: &Fixture, rows: usize) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::read_to_string(f.path("gate-events.csv")).map_or(0, |t| t.lines().count()) < rows + 1 {
        assert!(
            Instant::now() < deadline,
            "the gate-event log never reached {rows} rows"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The `Izz` set of `measure --json`: (mean_s, u_mean_s).
fn measured_izz(f: &Fixture) -> (f64, f64) {
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    let izz = v["sets"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "Izz")
        .unwrap()
        .clone();
    assert_eq!(izz["from_timestamps"], true);
    (izz["mean_s"].as_f64().unwrap(), izz["u_mean_s"].as_f64().unwrap())
}

/// 150 cycles streamed through a pseudo-terminal, one same-direction pass missed:
/// flagged with its line, the fit counts the gap, and `measure` gives the simulated
/// period within its stated u.
#[test]
fn capture_through_a_pty_into_measure_with_a_missed_crossing() {
    let Some((mut master, _slave, device)) = pty("capture_through_a_pty_into_measure") else {
        return;
    };
    let f = izz_fixture();
    let mut ev = events(300);
    // Pass 80 is a same-direction one (even): both its edges lost.
    ev.drain(160..162);
    let child = capture(&f, &device, &["--cycles", "140", "--json"]);
    feed(&mut master, vernier2(&ev).as_bytes());
    let (code, stdout, stderr) = wait(child);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON document");
    assert_eq!(v["set"], "Izz");
    assert_eq!(v["cycles"], 140);
    assert_eq!(v["stopped"], "cycles");
    let flagged = v["flagged"].as_array().unwrap();
    assert_eq!(flagged.len(), 1, "{flagged:?}");
    assert_eq!(flagged[0]["kind"], "missed");
    // The event after the gap: header 4 lines + 160 events, the log's header line 1.
    // The next same-direction pass after the gap: its blocked edge is event 162 (0-based)
    // of the stream, after 4 header lines, on the log's line 1 + 4 + 162 + 1.
    assert_eq!(flagged[0]["line"], 4 + 162 + 1 + 1);
    assert!(
        stderr.contains("flagged: ") && stderr.contains("gate-events.csv:168"),
        "{stderr}"
    );
    // Printed live, as it was found, and not again in the summary.
    assert_eq!(stderr.matches("flagged: ").count(), 1, "{stderr}");
    assert!(
        stderr.contains("/140 · T = 1.6") && stderr.contains("cycles 140/140 · "),
        "{stderr}"
    );
    let crossings = f.read("crossings.csv");
    assert!(crossings.starts_with("set,t_s,amplitude,cycle,source\n"), "{crossings}");
    assert!(crossings.contains(",41,gate-events.csv:168\n"), "{crossings}");
    // The flag's time with the stream's digits, no float noise.
    let flag = crossings
        .lines()
        .find(|l| l.starts_with("# Izz flagged"))
        .expect("a flag comment");
    let t = flag.split("t = ").nth(1).and_then(|r| r.split(' ').next()).unwrap();
    assert!(t.split('.').nth(1).is_some_and(|d| d.len() <= 7), "{flag}");
    let (t, u) = measured_izz(&f);
    assert!((t - PERIOD_S).abs() < u, "{t} ± {u} vs {PERIOD_S}");
    let p = &v["period_s"];
    assert!((p["value"].as_f64().unwrap() - t).abs() < 1e-12 && (p["u"].as_f64().unwrap() - u).abs() < 1e-12);
    // A second capture of the same set is refused: one run per set.
    let (code, _, stderr) = wait(capture(&f, &device, &[]));
    assert_eq!(code, 2);
    assert!(
        stderr.contains("crossings.csv:3: set \"Izz\" already has crossings"),
        "{stderr}"
    );
}

/// The timer unplugged mid-capture (the master side closed): a clear message, exit 2,
/// every line received in the log and the crossings so far appended.
#[test]
fn unplugging_mid_capture_keeps_everything() {
    let Some((mut master, slave, f, child)) = start_capture("unplugging_mid_capture_keeps_everything", &["--json"])
    else {
        return;
    };
    let ev = events(61);
    let text = vernier2(&ev);
    // The last line is cut in the middle by the unplug.
    feed(&mut master, format!("{text}123\t0\t4").as_bytes());
    wait_for_log(&f, 4 + ev.len());
    let (code, stdout, stderr) = unplug(master, slave, child);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("the timer disappeared") && stderr.contains("Everything received is kept"),
        "{stderr}"
    );
    assert!(stderr.contains("31 crossings of set \"Izz\" appended"), "{stderr}");
    let doc: serde_json::Value = serde_json::from_str(&stdout).expect("an error document");
    assert!(doc["error"]["message"].as_str().unwrap().contains("disappeared"));
    let log = f.read("gate-events.csv");
    assert_eq!(log.lines().count(), 1 + 4 + ev.len() + 1, "{log}");
    assert!(log.lines().last().unwrap().contains(",unfinished,,123\t0\t4,"), "{log}");
    assert_eq!(
        f.read("crossings.csv")
            .lines()
            .filter(|l| l.starts_with("Izz,"))
            .count(),
        31
    );
}

/// Garbage bytes (a wrong baud rate): each line named, three in a row stop the run.
#[test]
fn garbage_from_a_wrong_baud_rate_is_named() {
    let Some((mut master, _slave, f, child)) = start_capture("garbage_from_a_wrong_baud_rate_is_named", &[]) else {
        return;
    };
    feed(&mut master, b"\xff\xfe\x80\r\n\x0f\xf0xx\r\n\xe0\xe0\r\n");
    let (code, _, stderr) = wait(child);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("gate-events.csv:2: bytes that are not UTF-8 text: \"\\\\xFF\\\\xFE\\\\x80\""),
        "{stderr}"
    );
    assert!(
        stderr.contains("gate-events.csv:4: 3 lines in a row are not timer lines"),
        "{stderr}"
    );
    assert!(stderr.contains("wrong baud rate (--baud)"), "{stderr}");
    assert!(f.read("gate-events.csv").contains("\\xFF\\xFE\\x80"));
}

/// A timer that restarts (its header again, its clock from 0): the run stops there,
/// the crossings before it appended.
#[test]
fn a_restarting_timer_stops_the_run_and_keeps_what_came_before() {
    let Some((mut master, _slave, f, child)) = start_capture("a_restarting_timer", &[]) else {
        return;
    };
    let ev = events(40);
    feed(
        &mut master,
        format!("{}{}", vernier2(&ev), vernier2(&ev[..4])).as_bytes(),
    );
    let (code, _, stderr) = wait(child);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains(&format!(
            "gate-events.csv:{}: the timer printed its `Vernier Format 2` header again",
            4 + ev.len() + 2
        )),
        "{stderr}"
    );
    assert_eq!(
        f.read("crossings.csv")
            .lines()
            .filter(|l| l.starts_with("Izz,"))
            .count(),
        20
    );
    // The same without a header: the clock simply goes back.
    let f = izz_fixture();
    let (mut master, _slave, device) = pty("a_restarting_timer").unwrap();
    let child = capture(&f, &device, &[]);
    let mut text = vernier2(&ev);
    text.push_str("81\t0\t0.100000\r\n");
    feed(&mut master, text.as_bytes());
    wait_for_log(&f, 4 + ev.len() + 1);
    drop(master);
    let (code, _, stderr) = wait(child);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("the timer's clock went back from"), "{stderr}");
}

#[test]
fn a_session_without_a_timestamps_file_is_refused_naming_the_key() {
    let f = Fixture::example();
    let r = run(&["import", "x.txt", "--session", &f.session(), "--set", "Izz"]);
    assert_bad_input(
        &r,
        &["`[periods] timestamps_file`", "timestamps_file = \"crossings.csv\""],
    );
    let r = run(&["import", "x.txt", "--session", &f.session(), "--set", "Izz", "--json"]);
    assert_eq!(json(&r)["error"]["key"], "periods.timestamps_file");
    let f = izz_fixture();
    let r = run(&["import", "x.txt", "--session", &f.session(), "--set", "Izzz"]);
    assert_bad_input(&r, &["set \"Izzz\" is not a set of this session"]);
}

/// Writes `text` as `name` in the fixture, imports it into `Izz` and measures.
fn import_and_measure(name: &str, text: &str, extra: &[&str]) -> (Fixture, serde_json::Value) {
    let f = izz_fixture();
    f.write(name, text);
    let file = f.path(name).display().to_string();
    let mut args = vec!["import", file.as_str(), "--session", "", "--set", "Izz", "--json"];
    let session = f.session();
    args[3] = &session;
    args.extend_from_slice(extra);
    let r = run(&args);
    assert_eq!(r.code, 0, "{name}: {}", r.stderr);
    let v = json(&r);
    let copy = v["files"]["original"].as_str().unwrap().to_string();
    assert_eq!(
        std::fs::read_to_string(&copy).unwrap(),
        text,
        "{name}: the original is copied unchanged"
    );
    let (t, u) = measured_izz(&f);
    assert!((t - PERIOD_S).abs() < u, "{name}: {t} ± {u} vs {PERIOD_S}");
    (f, v)
}

/// Each saved format imported into `measure`: the simulated period within its u. The
/// blocked-edge-only formats get an undamped pendulum: with decay their edge drifts
/// (docs/measurement.md), which the last check shows.
#[test]
fn import_of_each_format_then_measure() {
    let ev = events(200);
    let undamped = gate_changes(
        &Pendulum {
            miss_probability: 0.0,
            damping_ratio: 0.0,
            ..Pendulum::new(PERIOD_S)
        },
        200,
        SEED,
    );
    let edges_of = |ev: &[GateEvent]| -> String {
        ev.iter()
            .filter(|e| e.gate == Gate::Blocked)
            .map(|e| format!("{:.6}\n", e.t_s))
            .collect()
    };
    // vernier2 with LF (the stream is CRLF).
    let (_, v) = import_and_measure("run.txt", &vernier2(&ev).replace("\r\n", "\n"), &[]);
    assert_eq!(
        (v["format"].as_str(), v["cycles"].as_u64()),
        (Some("vernier2"), Some(100))
    );
    // lines: the blocked edges only.
    let edges = edges_of(&undamped);
    let (_, v) = import_and_measure("edges.txt", &edges, &[]);
    assert_eq!(v["format"], "lines");
    // Logger Pro text export, its gate state 1 = blocked.
    let mut v3 =
        String::from("Vernier Format 3\nLogger Pro 3.16 12/25/2026 10:00:00\nRun 1\nTime\tGate State\nt\tGS\ns\t\n\n");
    for e in &ev {
        v3.push_str(&format!(
            "{:.6}\t{}\n",
            e.t_s,
            if e.gate == Gate::Blocked { 1 } else { 0 }
        ));
    }
    let (_, v) = import_and_measure("export.txt", &v3.replace('\n', "\r\n"), &[]);
    assert_eq!(v["format"], "vernier3");
    // CSV export with a gate-state column (0 = blocked), and a plain time column.
    let mut csv = String::from("Time (s),Gate State\n");
    for e in &ev {
        csv.push_str(&format!(
            "{:.6},{}\n",
            e.t_s,
            if e.gate == Gate::Blocked { 0 } else { 1 }
        ));
    }
    let (_, v) = import_and_measure("export.csv", &csv, &[]);
    assert_eq!(v["format"], "csv");
    let plain = format!(
        "run,gate_time\n{}",
        edges.lines().map(|l| format!("1,{l}\n")).collect::<String>()
    );
    import_and_measure("plain.csv", &plain, &["--column", "gate_time"]);
    // The damped pendulum's blocked edges: the period comes out short, and a note says why.
    let f = izz_fixture();
    f.write("damped.txt", &edges_of(&ev));
    let file = f.path("damped.txt").display().to_string();
    let r = run(&["import", &file, "--session", &f.session(), "--set", "Izz"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("note: blocked edges only"), "{}", r.stderr);
    let (t, u) = measured_izz(&f);
    assert!(t < PERIOD_S - 10.0 * u, "{t} ± {u}");
}

/// A bad line of an imported file is named with its line; nothing is written.
#[test]
fn a_bad_line_in_an_import_is_named() {
    let f = izz_fixture();
    let text = vernier2(&events(20)).replace("5\t0\t", "5\tx\t");
    f.write("run.txt", &text);
    let file = f.path("run.txt").display().to_string();
    let r = run(&["import", &file, "--session", &f.session(), "--set", "Izz"]);
    assert_bad_input(&r, &["run.txt:9: gate state \"x\" is neither 0 nor 1"]);
    assert!(!f.path("crossings.csv").exists());
}

/// A CSV export saved in a European locale (semicolons, decimal commas) is named for what
/// it is, whether or not its rows split at the decimal commas; nothing is written.
#[test]
fn a_semicolon_export_is_named() {
    for decimal in [".", ","] {
        let f = izz_fixture();
        let mut csv = String::from("Time (s);Gate State\n");
        for (k, e) in events(20).iter().enumerate() {
            csv.push_str(&format!("{:.6};{}\n", e.t_s, k % 2).replace('.', decimal));
        }
        f.write("export.csv", &csv);
        let r = import_izz(&f, "export.csv", "csv");
        assert_bad_input(
            &r,
            &["export.csv:1: the header is separated by semicolons (;), not commas"],
        );
        assert!(!f.path("crossings.csv").exists());
    }
}

/// An empty (or blank) timer file is named as empty, in every format; nothing is written.
#[test]
fn an_empty_export_is_named() {
    for (text, format) in [("", "auto"), ("\n \n", "csv"), ("\u{feff}", "vernier2")] {
        let f = izz_fixture();
        f.write("e.txt", text);
        let r = import_izz(&f, "e.txt", format);
        assert_bad_input(&r, &["e.txt:1: the file is empty: no reading to import"]);
        assert!(!f.path("crossings.csv").exists());
    }
}

/// `import FILE --set Izz --format FORMAT` of the fixture's file `name` into its session.
fn import_izz(f: &crate::util::Fixture, name: &str, format: &str) -> crate::util::Run {
    let file = f.path(name).display().to_string();
    run(&[
        "import",
        &file,
        "--session",
        &f.session(),
        "--set",
        "Izz",
        "--format",
        format,
    ])
}

/// Ctrl-C (SIGINT) stops the run with exit 0, everything kept and the crossings so far
/// appended.
#[test]
fn ctrl_c_stops_and_keeps_everything() {
    let Some((mut master, _slave, f, child)) = start_capture("ctrl_c_stops_and_keeps_everything", &["--json"]) else {
        return;
    };
    let ev = events(41);
    feed(&mut master, vernier2(&ev).as_bytes());
    wait_for_log(&f, 4 + ev.len());
    // SAFETY: a signal to the child this test started.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) }, 0);
    let (code, stdout, stderr) = wait(child);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON document");
    assert_eq!(
        (v["stopped"].as_str(), v["cycles"].as_u64()),
        (Some("interrupted"), Some(21))
    );
    assert_eq!(
        f.read("crossings.csv")
            .lines()
            .filter(|l| l.starts_with("Izz,"))
            .count(),
        21
    );
}

/// `--moi-rel`/`--poi` stop the run at `plan`'s cycles per set for those targets
/// (planned from a complete session), and a session that does not measure yet is told
/// to give `--plan-session` or `--cycles`.
#[test]
fn targets_stop_at_the_planned_count() {
    let done = Fixture::example();
    let p = run(&["plan", &done.session(), "--moi-rel", "0.01", "--json"]);
    assert_eq!(p.code, 0, "{}", p.stderr);
    let planned = json(&p)["plan"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["cycles_per_set"].as_u64().expect("reachable"))
        .max()
        .unwrap();
    let f = izz_fixture();
    let r = run(&[
        "capture",
        &f.session(),
        "--set",
        "Izz",
        "--simulate",
        "1.62",
        "--speed",
        "2000",
        "--moi-rel",
        "0.01",
        "--plan-session",
        &done.session(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    assert_eq!(
        (v["stopped"].as_str(), v["cycles"].as_u64()),
        (Some("cycles"), Some(planned))
    );
    assert!(
        r.stderr.contains(&format!("plan: {planned} cycles per set")),
        "{}",
        r.stderr
    );

    let g = izz_fixture();
    let r = run(&[
        "capture",
        &g.session(),
        "--set",
        "Izz",
        "--simulate",
        "1.62",
        "--poi",
        "1e-6",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("--plan-session SESSION, or give the count with --cycles N"),
        "{}",
        r.stderr
    );
    assert!(!g.path("gate-events.csv").exists());
}

/// The `Izz` rows of the fixture's timestamps file (a missing file has none).
fn izz_rows(f: &Fixture) -> usize {
    std::fs::read_to_string(f.path("crossings.csv"))
        .unwrap_or_default()
        .lines()
        .filter(|l| l.starts_with("Izz,"))
        .count()
}

/// A run of fewer than 3 crossings is not appended (a set of 2 would make `measure`
/// refuse it, and a second run into the set be refused): exit 2 saying so, and the set
/// can be captured again. `measure` words a short timestamp set for what it needs.
#[test]
fn a_run_of_fewer_than_3_crossings_is_not_appended() {
    let f = izz_fixture();
    f.write("short.txt", &vernier2(&events(4)));
    let r = import_izz(&f, "short.txt", "auto");
    assert_bad_input(
        &r,
        &[
            "set \"Izz\": 2 crossings kept from 4 passes",
            "nothing appended to ",
            "crossings.csv: 2 crossing(s) of set \"Izz\" kept, and a period fit needs at least 3",
            "short.txt is not copied beside the session; import a longer record of the set",
        ],
    );
    assert_eq!(izz_rows(&f), 0);
    let copies = std::fs::read_dir(f.dir.path())
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().starts_with("import-"))
        .count();
    assert_eq!(copies, 0);
    f.write("long.txt", &vernier2(&events(40)));
    let r = import_izz(&f, "long.txt", "auto");
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(izz_rows(&f), 20);

    // A capture stopped by hand after two crossings.
    let Some((mut master, _slave, device)) = pty("a_run_of_fewer_than_3_crossings_is_not_appended") else {
        return;
    };
    let g = izz_fixture();
    let ev = events(4);
    let child = capture(&g, &device, &[]);
    feed(&mut master, vernier2(&ev).as_bytes());
    wait_for_log(&g, 4 + ev.len());
    // SAFETY: a signal to the child this test started.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) }, 0);
    let (code, _, stderr) = wait(child);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("2 crossing(s) of set \"Izz\" kept")
            && stderr.contains("gate-events.csv; run the capture again"),
        "{stderr}"
    );
    assert_eq!(izz_rows(&g), 0);

    // Two crossings written by hand: `measure` says what a timestamp set needs.
    let h = izz_fixture();
    h.write("crossings.csv", "set,t_s\nIzz,0.5\nIzz,2.12\n");
    let r = run(&["measure", &h.session()]);
    assert_bad_input(
        &r,
        &["set \"Izz\" has 2 crossing(s); a period fit from timestamps needs at least 3 same-direction crossings"],
    );
    assert!(!r.stderr.contains("the procedure asks for 10"), "{}", r.stderr);
}

/// SIGTERM (`kill`) and SIGHUP (the terminal closed) stop a capture as Ctrl-C does:
/// exit 0, the crossings appended, and the line cut by the stop kept as unfinished.
#[test]
fn sigterm_and_sighup_stop_like_ctrl_c_and_keep_the_partial_line() {
    for (signal, name) in [
        (libc::SIGTERM, "SIGTERM"),
        (libc::SIGHUP, "SIGHUP"),
        (libc::SIGINT, "SIGINT"),
    ] {
        let Some((mut master, _slave, f, child)) = start_capture("sigterm_and_sighup_stop_like_ctrl_c", &["--json"])
        else {
            return;
        };
        let ev = events(41);
        feed(&mut master, format!("{}123\t0\t4", vernier2(&ev)).as_bytes());
        wait_for_log(&f, 4 + ev.len());
        // SAFETY: a signal to the child this test started.
        assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, signal) }, 0);
        let (code, stdout, stderr) = wait(child);
        assert_eq!(code, 0, "{name}: {stderr}");
        let v: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON document");
        assert_eq!(
            (v["stopped"].as_str(), v["cycles"].as_u64()),
            (Some("interrupted"), Some(21)),
            "{name}"
        );
        assert!(stderr.contains(&format!("note: stopped by {name}")), "{name}: {stderr}");
        assert_eq!(izz_rows(&f), 21, "{name}");
        let log = f.read("gate-events.csv");
        let last = log.lines().last().unwrap();
        assert!(
            last.contains(&format!(",unfinished,,123\t0\t4,the capture was stopped by {name}")),
            "{name}: {log}"
        );
    }
}

/// A timer that ends its lines with CR alone is read line by line.
#[test]
fn a_cr_only_stream_captures() {
    let Some((mut master, _slave, f, mut child)) =
        start_capture("a_cr_only_stream_captures", &["--cycles", "15", "--json"])
    else {
        return;
    };
    feed(&mut master, vernier2(&events(41)).replace("\r\n", "\r").as_bytes());
    // A reader that waits for LF would never reach --cycles: stopped, not waited for.
    let deadline = Instant::now() + Duration::from_secs(60);
    while child.try_wait().expect("capture runs").is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    if child.try_wait().expect("capture runs").is_none() {
        let _ = child.kill();
    }
    let (code, stdout, stderr) = wait(child);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON document");
    assert_eq!(
        (v["format"].as_str(), v["cycles"].as_u64()),
        (Some("vernier2"), Some(15))
    );
    assert_eq!(izz_rows(&f), 15);
}

/// Bytes with no line end at all (a wrong baud rate): said once, live.
#[test]
fn bytes_without_a_line_end_are_warned_about() {
    let Some((mut master, _slave, f, mut child)) = start_capture("bytes_without_a_line_end_are_warned_about", &[])
    else {
        return;
    };
    feed(&mut master, &vec![b'~'; 9000]);
    // Stderr read as it comes: the signal goes once the warning is out.
    let (tx, rx) = std::sync::mpsc::channel();
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        let mut line = String::new();
        while std::io::BufRead::read_line(&mut err, &mut line).is_ok_and(|n| n > 0) {
            if line.contains("no line end") {
                let _ = tx.send(());
            }
            all.push_str(&line);
            line.clear();
        }
        all
    });
    assert!(rx.recv_timeout(Duration::from_secs(60)).is_ok(), "no warning");
    // SAFETY: a signal to the child this test started.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) }, 0);
    let (code, _, _) = wait(child);
    let stderr = reader.join().unwrap();
    assert_eq!(code, 2, "{stderr}");
    assert_eq!(
        stderr.matches("bytes are arriving but no line end").count(),
        1,
        "{stderr}"
    );
    assert!(stderr.contains("a wrong --baud"), "{stderr}");
    assert!(f.read("gate-events.csv").contains(",unfinished,,~~~~"));
}

/// The final append failing (the timestamps file changed by another program during the
/// run): the message says the gate events are safe, and where.
#[test]
fn a_failed_final_append_says_the_gate_events_are_safe() {
    let Some((mut master, _slave, f, child)) =
        start_capture("a_failed_final_append_says_the_gate_events_are_safe", &[])
    else {
        return;
    };
    let ev = events(21);
    feed(&mut master, vernier2(&ev).as_bytes());
    wait_for_log(&f, 4 + ev.len());
    let t = f.read("crossings.csv");
    f.write("crossings.csv", &format!("{t}Ixx,0.5,,,\n"));
    // SAFETY: a signal to the child this test started.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) }, 0);
    let (code, _, stderr) = wait(child);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("the crossings of set \"Izz\" were not appended; every gate event is safe in ")
            && stderr.contains("gate-events.csv — once the timestamps file can be written, `spinbal import "),
        "{stderr}"
    );
    assert_eq!(izz_rows(&f), 0);
    // The log imported again: the run's crossings, cited by their lines in it.
    let r = import_izz(&f, "gate-events.csv", "auto");
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("note: gate-event log: run Izz@"), "{}", r.stderr);
    assert_eq!(izz_rows(&f), 11);
    assert!(
        f.read("crossings.csv").contains(",0,import-Izz-"),
        "{}",
        f.read("crossings.csv")
    );
}

/// `[periods] timestamps_file` naming a file not created yet: no crossings, not an
/// error; a path that cannot be read names the key.
#[test]
fn a_missing_timestamps_file_holds_no_crossings() {
    let f = Fixture::example();
    f.replace(
        "session.toml",
        "file = \"periods.csv\"",
        "file = \"periods.csv\"\ntimestamps_file = \"crossings.csv\"",
    );
    let r = run(&["measure", &f.session(), "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    std::fs::create_dir(f.path("crossings.csv")).unwrap();
    let r = run(&["measure", &f.session(), "--json"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let e = &json(&r)["error"];
    assert_eq!(e["key"], "periods.timestamps_file");
    assert!(e["message"].as_str().unwrap().contains("cannot read"), "{e}");
}

/// Times in another unit than seconds are refused naming the column and the unit; a
/// period fitted from timestamps must be within `table.period_range_s`, at import and
/// in `measure`, in the words used for typed periods.
#[test]
fn times_not_in_seconds_and_implausible_fitted_periods_are_refused() {
    let f = izz_fixture();
    let mut csv = String::from("Time (ms),Gate State\n");
    for e in events(40) {
        csv.push_str(&format!(
            "{:.3},{}\n",
            e.t_s * 1000.0,
            u8::from(e.gate != Gate::Blocked)
        ));
    }
    f.write("ms.csv", &csv);
    let r = import_izz(&f, "ms.csv", "auto");
    assert_bad_input(&r, &["ms.csv:1: the time column `Time (ms)` is in ms, not seconds"]);
    assert!(!f.path("crossings.csv").exists());

    f.replace(
        "session.toml",
        "timer_u_s = 0.0003",
        "timer_u_s = 0.0003\nperiod_range_s = [0.3, 1.5]",
    );
    f.write("run.txt", &vernier2(&events(40)));
    let r = import_izz(&f, "run.txt", "auto");
    assert_bad_input(
        &r,
        &[
            "set \"Izz\": the period fitted from its 20 crossings, T = 1.6",
            "s, is outside the session's plausible range [0.3, 1.5] s (table.period_range_s): nothing appended to",
        ],
    );
    assert_eq!(izz_rows(&f), 0);
    // Crossings written by hand 1620 s apart (times in ms taken as seconds).
    let g = izz_fixture();
    g.replace(
        "session.toml",
        "timer_u_s = 0.0003",
        "timer_u_s = 0.0003\nperiod_range_s = [0.3, 3.0]",
    );
    g.write("crossings.csv", "set,t_s\nIzz,10\nIzz,1630\nIzz,3250\nIzz,4870\n");
    let r = run(&["measure", &g.session()]);
    assert_bad_input(
        &r,
        &[
            "crossings.csv:2: set \"Izz\": the period fitted from its 4 crossings, T = 1620.00 s, is above 1000 s, no torsion-pendulum period",
        ],
    );
    g.write("crossings.csv", "set,t_s\nIzz,10\nIzz,26.2\nIzz,42.4\nIzz,58.6\n");
    let r = run(&["measure", &g.session()]);
    assert_bad_input(
        &r,
        &[
            "crossings.csv:2: set \"Izz\": the period fitted from its 4 crossings, T = 16.2000 s, is outside the session's plausible range [0.3, 3] s (table.period_range_s)",
        ],
    );
}

/// A list of times with decimal commas gets the decimal-comma hint.
#[test]
fn a_timer_file_with_decimal_commas_gets_the_hint() {
    let f = izz_fixture();
    let text: String = events(20)
        .iter()
        .filter(|e| e.gate == Gate::Blocked)
        .map(|e| format!("{:.6}\n", e.t_s).replace('.', ","))
        .collect();
    f.write("comma.txt", &text);
    let r = import_izz(&f, "comma.txt", "auto");
    let first = text.lines().next().unwrap();
    assert_bad_input(
        &r,
        &[&format!(
            "comma.txt:1: \"{first}\" is not a time in seconds (a decimal comma? write {}",
            first.replace(',', ".")
        )],
    );
}

#[test]
fn baud_0_is_refused() {
    let f = izz_fixture();
    let r = run(&[
        "capture",
        &f.session(),
        "--set",
        "Izz",
        "--port",
        "/dev/null",
        "--baud",
        "0",
        "--json",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let e = &json(&r)["error"];
    assert_eq!(e["key"], "--baud");
    assert!(!f.path("gate-events.csv").exists());
}

/// A capture that joins a running timer mid-line: the tail of a line (a bare number)
/// comes first, then whole vernier2 lines without their header. The first line is held
/// (logged, left out) and the stream is read as vernier2, every pass kept.
#[test]
fn a_capture_joining_a_running_timer_reads_on() {
    let Some((mut master, slave, f, child)) = start_capture("a_capture_joining_a_running_timer_reads_on", &[]) else {
        return;
    };
    let ev = events(61);
    let data: String = vernier2(&ev).split_inclusive('\n').skip(4).collect();
    feed(&mut master, format!("45678\r\n{data}").as_bytes());
    wait_for_log(&f, 1 + ev.len());
    let (code, _, stderr) = unplug(master, slave, child);
    assert_eq!(code, 2, "a disconnect: {stderr}");
    assert!(stderr.contains("31 crossings of set \"Izz\" appended"), "{stderr}");
    let log = f.read("gate-events.csv");
    assert!(log.lines().nth(1).unwrap().contains(",held,,45678,"), "{log}");
}

/// A timer whose reset puts bytes of noise on the header's line (`\xFF\xFEVernier
/// Format 2`): the header still counts and the run is read, with `--format vernier2`.
#[test]
fn reset_noise_before_the_header_is_read_past() {
    let Some((mut master, slave, f, child)) =
        start_capture("reset_noise_before_the_header_is_read_past", &["--format", "vernier2"])
    else {
        return;
    };
    let ev = events(61);
    let mut bytes = b"\xFF\xFE".to_vec();
    bytes.extend_from_slice(vernier2(&ev).as_bytes());
    feed(&mut master, &bytes);
    wait_for_log(&f, 4 + ev.len());
    let (code, _, stderr) = unplug(master, slave, child);
    assert_eq!(code, 2, "a disconnect: {stderr}");
    assert!(stderr.contains("31 crossings of set \"Izz\" appended"), "{stderr}");
    assert!(!stderr.contains("not timer lines"), "{stderr}");
}
