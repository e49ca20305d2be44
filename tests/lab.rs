//! The lab database end to end (docs/lab.md): recording, idempotence and versions,
//! lineage, control charts on the shipped drifting series, concurrency, a kill
//! mid-record, read-only, corrupt and newer databases, migration, backup.

use crate::util::{Fixture, assert_bad_input, json, run, run_env};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// A scratch directory and the lab database path inside it.
pub(crate) fn scratch() -> (tempfile::TempDir, String) {
    let d = tempfile::tempdir().expect("tempdir");
    let db = d.path().join("lab.db").display().to_string();
    (d, db)
}

/// The shipped sessions of `data/lab`, in date order.
fn lab_sessions() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lab");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("data/lab")
        .filter_map(|e| e.ok().map(|e| e.path().join("session.toml")))
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

pub(crate) fn status(db: &str) -> serde_json::Value {
    let r = run(&["lab", "status", "--lab", db, "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    json(&r)
}

fn quantity<'a>(status: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    status["quantities"]
        .as_array()
        .expect("quantities")
        .iter()
        .find(|q| q["name"] == name)
        .unwrap_or_else(|| panic!("no quantity {name} in {status:#}"))
}

/// `measure SESSION --lab DB --mc-draws 0` with the environment `env`, spawned with
/// stderr piped.
fn spawn_measure(session: &str, db: &str, env: &[(&str, &str)]) -> Child {
    let mut c = Command::new(assert_cmd::cargo::cargo_bin("spinbal"));
    c.args(["measure", session, "--lab", db, "--mc-draws", "0", "--json"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    for (k, v) in env {
        c.env(k, v);
    }
    c.spawn().expect("spawns")
}

/// Reads the child's stderr until the record's hold message (`SPINBAL_LAB_HOLD_MS`):
/// the child is then inside its write transaction. The rest of stderr is drained in a
/// thread so the child never blocks on a full pipe.
fn wait_until_holding(child: &mut Child) {
    let mut lines = BufReader::new(child.stderr.take().expect("stderr")).lines();
    loop {
        let l = lines
            .next()
            .expect("the child reaches its record")
            .expect("stderr is text");
        if l.contains("holding the record's transaction open") {
            break;
        }
    }
    std::thread::spawn(move || for _ in lines {});
}

#[test]
fn lab_import_of_the_shipped_series_catches_the_stiffness_change() {
    let (_d, db) = scratch();
    let r = run(&["lab", "import", "data/lab", "--lab", &db]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("lab: stiffness is out of control"), "{}", r.stderr);
    assert!(
        r.stderr.contains("certificate NOVA-CB-2025-07 is overdue"),
        "{}",
        r.stderr
    );
    let s = status(&db);
    for q in s["quantities"].as_array().unwrap() {
        for k in [
            "name",
            "unit",
            "n",
            "centre",
            "lower",
            "upper",
            "last",
            "in_control",
            "signals",
        ] {
            assert!(q.get(k).is_some(), "quantity without {k}: {q:#}");
        }
    }
    let names: Vec<&str> = s["quantities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| q["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "stiffness",
            "empty_table",
            "tare:45deg",
            "tare:horizontal",
            "tare:vertical"
        ]
    );
    let k = quantity(&s, "stiffness");
    assert_eq!(k["n"], 9);
    assert_eq!(k["in_control"], false);
    let last = k["last"].as_f64().unwrap();
    assert!(last < k["lower"].as_f64().unwrap(), "{k:#}");
    let sig = k["signals"].as_array().unwrap();
    assert_eq!(sig.len(), 1, "{k:#}");
    assert_eq!(sig[0]["session"], "2026-11-02/session.toml");
    assert_eq!(sig[0]["rule"], "beyond_limits");
    // The tares and the empty table did not move: the periods scale with the stiffness.
    for q in ["empty_table", "tare:45deg", "tare:horizontal", "tare:vertical"] {
        assert_eq!(quantity(&s, q)["in_control"], true, "{q}: {s:#}");
    }
    let cals = s["calibrations"].as_array().unwrap();
    let old = cals
        .iter()
        .find(|c| c["certificate"] == "NOVA-CB-2025-07")
        .expect("old certificate");
    assert_eq!(old["due"], "2026-10-15");
    assert_eq!(old["overdue"], true);
    assert!(
        cals.iter()
            .all(|c| c.get("overdue").is_some() && c.get("due").is_some())
    );
    // The same import again records nothing new.
    let again = run(&["lab", "import", "data/lab", "--lab", &db, "--json"]);
    assert_eq!(again.code, 0, "{}", again.stderr);
    let v = json(&again);
    assert!(v["imported"].as_array().unwrap().iter().all(|i| i["new"] == false));
    assert_eq!(status(&db)["session_versions"], 9);
}

#[test]
fn control_limits_in_status_are_the_hand_computed_ones() {
    // The first seven shipped sessions: the last is judged against the six before it.
    let (_d, db) = scratch();
    let mut ks = Vec::new();
    for p in &lab_sessions()[..7] {
        let r = run(&[
            "measure",
            p.to_str().unwrap(),
            "--lab",
            &db,
            "--mc-draws",
            "0",
            "--json",
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        ks.push(json(&r)["stiffness_nm_per_rad"]["value"].as_f64().unwrap());
    }
    let h = &ks[..6];
    let centre = h.iter().sum::<f64>() / 6.0;
    let mr = h.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>() / 5.0;
    let k = quantity(&status(&db), "stiffness").clone();
    let close = |a: &serde_json::Value, b: f64| (a.as_f64().unwrap() - b).abs() <= 1e-12 * b.abs();
    assert!(close(&k["centre"], centre), "{k:#} vs {centre}");
    assert!(close(&k["lower"], centre - 2.66 * mr), "{k:#}");
    assert!(close(&k["upper"], centre + 2.66 * mr), "{k:#}");
    assert!(close(&k["last"], ks[6]), "{k:#}");
    assert_eq!(k["in_control"], true);
    // With five points there are no limits and no signals, only n.
    let (_d2, db2) = scratch();
    for p in &lab_sessions()[..5] {
        let r = run(&["measure", p.to_str().unwrap(), "--lab", &db2, "--mc-draws", "0"]);
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    let k = quantity(&status(&db2), "stiffness").clone();
    assert_eq!(k["n"], 5);
    assert!(
        k["centre"].is_null() && k["lower"].is_null() && k["upper"].is_null(),
        "{k:#}"
    );
    assert_eq!(k["signals"], serde_json::json!([]));
}

#[test]
fn measure_lab_warns_when_todays_stiffness_is_out_of_control() {
    let (_d, db) = scratch();
    let sessions = lab_sessions();
    let (history, today) = sessions.split_at(8);
    for p in history {
        let r = run(&["measure", p.to_str().unwrap(), "--lab", &db, "--mc-draws", "0"]);
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    let r = run(&[
        "measure",
        today[0].to_str().unwrap(),
        "--lab",
        &db,
        "--mc-draws",
        "0",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    let w: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    let k = w
        .iter()
        .find(|w| w.contains("stiffness is out of control"))
        .unwrap_or_else(|| panic!("no stiffness warning in {w:#?}"));
    // It names today's value with u, the limits and the sessions they come from.
    let today_k = v["stiffness_nm_per_rad"]["value"].as_f64().unwrap();
    assert!(k.contains(&format!("{today_k:.6e} ±")), "{k}");
    assert!(k.contains("beyond the control limits"), "{k}");
    assert!(k.contains("8 earlier session(s) 2026-07-06/session.toml"), "{k}");
    assert!(k.contains("to 2026-10-19/session.toml"), "{k}");
    assert!(r.stderr.contains("warning: lab: stiffness is out of control"));
    assert_eq!(v["lab"]["recorded"], true);
    assert_eq!(v["lab"]["version"], 1);
    assert!(
        w.iter().all(|w| !w.contains("tare:")),
        "the tares are in control: {w:#?}"
    );
}

#[test]
fn an_overdue_certificate_is_a_warning_of_the_session_date() {
    let f = Fixture::example();
    f.replace(
        "session.toml",
        "loaded_set = \"calibration\"",
        "loaded_set = \"calibration\"\ncertificate = \"CB-7\"\ncertificate_due = 2026-11-19",
    );
    let (_d, db) = scratch();
    let r = run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let w = json(&r)["warnings"].to_string();
    assert!(
        w.contains("certificate CB-7 is overdue: due 2026-11-19, the session is of 2026-11-20"),
        "{w}"
    );
    let cal = &status(&db)["calibrations"][0];
    assert_eq!(cal["certificate"], "CB-7");
    assert_eq!(cal["due"], "2026-11-19");
    assert_eq!(cal["overdue"], true);
}

#[test]
fn a_bad_certificate_due_date_names_its_key() {
    let f = Fixture::example();
    f.replace(
        "session.toml",
        "loaded_set = \"calibration\"",
        "loaded_set = \"calibration\"\ncertificate_due = \"2027-02-30\"",
    );
    let r = run(&["measure", &f.session(), "--json"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let e = &json(&r)["error"];
    assert_eq!(e["key"], "table.calibration.certificate_due");
    assert!(
        e["message"].as_str().unwrap().contains("2027-02 has no day 30"),
        "{e:#}"
    );
    f.replace("session.toml", "\"2027-02-30\"", "2027-02-28T10:00:00");
    assert_bad_input(
        &run(&["measure", &f.session()]),
        &["certificate_due` = 2027-02-28T10:00:00: must be a date YYYY-MM-DD"],
    );
}

#[test]
fn without_lab_nothing_is_recorded_and_spinbal_lab_is_the_default() {
    let f = Fixture::example();
    let (d, db) = scratch();
    let r = run(&["measure", &f.session(), "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(!r.stdout.contains("lab:"));
    assert!(std::fs::read_dir(d.path()).unwrap().next().is_none());
    let r = run_env(&[("SPINBAL_LAB", &db)], &["measure", &f.session(), "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("lab: recorded in"), "{}", r.stdout);
    let r = run_env(&[("SPINBAL_LAB", &db)], &["lab", "status", "--json"]);
    assert_eq!(json(&r)["sessions"], 1);
    // A lab command needs a database.
    assert_bad_input(&run(&["lab", "status"]), &["no lab database", "--lab"]);
    assert_bad_input(
        &run(&["lab", "status", "--lab", &format!("{db}.missing")]),
        &["no lab database here", "spinbal lab init"],
    );
}

#[test]
fn the_same_files_are_recorded_once_and_a_changed_file_is_a_new_version() {
    let f = Fixture::example();
    let (_d, db) = scratch();
    let measure = || {
        let r = run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0", "--json"]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        json(&r)["lab"].clone()
    };
    let first = measure();
    assert_eq!(
        (first["version"].clone(), first["new"].clone()),
        (1.into(), true.into())
    );
    let again = measure();
    assert_eq!(
        (again["version"].clone(), again["new"].clone()),
        (1.into(), false.into())
    );
    f.replace("periods.csv", "empty,1,0.7313", "empty,1,0.7314");
    let amended = measure();
    assert_eq!(
        (amended["version"].clone(), amended["new"].clone()),
        (2.into(), true.into())
    );
    let s = status(&db);
    assert_eq!(
        (s["sessions"].clone(), s["session_versions"].clone()),
        (1.into(), 2.into())
    );
    // The chart reads the latest version only; the history keeps both.
    assert_eq!(quantity(&s, "stiffness")["n"], 1);
    let h = json(&run(&["lab", "history", "SN-EX1", "--lab", &db, "--json"]));
    let summaries: Vec<&str> = h["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["summary"].as_str().unwrap())
        .collect();
    assert_eq!(summaries.len(), 2, "{summaries:#?}");
    assert!(summaries[0].contains("version 1") && summaries[1].contains("version 2, amends version 1"));
    // Both versions' rows are kept, and the schema refuses to edit them.
    let c = rusqlite::Connection::open(&db).unwrap();
    let n: i64 = c.query_row("SELECT count(*) FROM tare", [], |r| r.get(0)).unwrap();
    assert_eq!(n, 6);
    assert!(c.execute("UPDATE session SET operator = 'x'", []).is_err());
    drop(c);
    // The same file rewritten for another day is another session.
    f.replace("session.toml", "date = \"2026-11-20\"", "date = \"2026-11-21\"");
    let next = measure();
    assert_eq!((next["version"].clone(), next["new"].clone()), (1.into(), true.into()));
    assert_eq!(quantity(&status(&db), "stiffness")["n"], 2);
}

#[test]
fn the_lineage_of_the_example_runs_measure_balance_report_verify() {
    let f = Fixture::example();
    f.cap_search(20_000);
    let (d, db) = scratch();
    let r = run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = f.run("balance", &["--runs", "100", "--candidates", "2", "--lab", &db]);
    assert!(r.code == 0, "{}", r.stderr);
    let out = d.path().join("report").display().to_string();
    let r = f.run(
        "report",
        &[
            "--runs",
            "100",
            "--candidates",
            "2",
            "--mc-draws",
            "2000",
            "--out",
            &out,
            "--lab",
            &db,
        ],
    );
    assert!(r.code == 0, "{}", r.stderr);
    let (after, payload, installed) = (
        f.path("after-session.toml").display().to_string(),
        f.path("payload.toml").display().to_string(),
        f.path("installed.csv").display().to_string(),
    );
    let r = run(&[
        "verify",
        &f.session(),
        &after,
        "--payload",
        &payload,
        "--installed",
        &installed,
        "--lab",
        &db,
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let h = json(&run(&["lab", "history", "SN-EX1", "--lab", &db, "--json"]));
    assert_eq!(h["payload"], "SN-EX1");
    let events = h["events"].as_array().unwrap();
    for e in events {
        for k in ["kind", "when", "session", "operator", "summary"] {
            assert!(e.get(k).is_some(), "event without {k}: {e:#}");
        }
    }
    let kinds: Vec<&str> = events.iter().map(|e| e["kind"].as_str().unwrap()).collect();
    // The example session, then the after-session verify recorded, then the three runs.
    assert_eq!(kinds, ["measure", "measure", "balance", "report", "verify"], "{h:#}");
    assert_eq!(events[0]["when"], "2026-11-20");
    assert_eq!(
        events[0]["session"],
        format!("{}/session.toml", f.dir.path().file_name().unwrap().to_string_lossy())
    );
    assert!(
        events[2]["summary"].as_str().unwrap().starts_with("candidate 1 of 2"),
        "{h:#}"
    );
    assert!(
        events[3]["summary"].as_str().unwrap().contains("checked by (blank)"),
        "{h:#}"
    );
    assert_eq!(events[4]["summary"], "installation consistent with the re-measurement");
    // The balance measured the same files: no second version of the session.
    assert_eq!(status(&db)["session_versions"], 2);
    // The readable table.
    let t = run(&["lab", "history", "SN-EX1", "--lab", &db]);
    assert_eq!(t.code, 0, "{}", t.stderr);
    assert!(
        t.stdout.contains("5 event(s)") && t.stdout.contains("verify"),
        "{}",
        t.stdout
    );
    // A name that matches nothing lists what the lab has.
    let t = run(&["lab", "history", "SN-EXX", "--lab", &db]);
    assert_eq!(t.code, 0, "{}", t.stderr);
    assert!(
        t.stderr
            .contains("no recorded payload matches \"SN-EXX\"; the lab has events of: ASSP secondary payload SN-EX1"),
        "{}",
        t.stderr
    );
}

#[test]
fn two_technicians_recording_at_once_both_land() {
    let (a, b) = (Fixture::example(), Fixture::example());
    let (_d, db) = scratch();
    assert_eq!(run(&["lab", "init", "--lab", &db]).code, 0);
    // A holds its write transaction open; B starts meanwhile and must wait its turn.
    let mut first = spawn_measure(&a.session(), &db, &[("SPINBAL_LAB_HOLD_MS", "1500")]);
    wait_until_holding(&mut first);
    let mut second = spawn_measure(&b.session(), &db, &[]);
    assert!(first.wait().unwrap().success());
    assert!(second.wait().unwrap().success());
    let s = status(&db);
    assert_eq!(s["sessions"], 2, "{s:#}");
    assert_eq!(quantity(&s, "tare:vertical")["n"], 2);
    // And both at once with no hold, on a fresh database both create: repeated, since
    // the race (the WAL switch, the schema read while the other creates it) is timing.
    for _ in 0..8 {
        let (_d2, db2) = scratch();
        let kids: Vec<Child> = [&a, &b]
            .iter()
            .map(|f| spawn_measure(&f.session(), &db2, &[]))
            .collect();
        for k in kids {
            let out = k.wait_with_output().unwrap();
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        }
        assert_eq!(status(&db2)["sessions"], 2);
    }
}

#[test]
fn a_process_killed_mid_record_leaves_the_database_as_it_was() {
    let (a, b) = (Fixture::example(), Fixture::example());
    let (_d, db) = scratch();
    assert_eq!(run(&["measure", &a.session(), "--lab", &db, "--mc-draws", "0"]).code, 0);
    let mut child = spawn_measure(&b.session(), &db, &[("SPINBAL_LAB_HOLD_MS", "60000")]);
    wait_until_holding(&mut child);
    child.kill().expect("SIGKILL");
    child.wait().unwrap();
    let s = status(&db);
    assert_eq!(
        (s["sessions"].clone(), s["session_versions"].clone()),
        (1.into(), 1.into())
    );
    let c = rusqlite::Connection::open(&db).unwrap();
    let ok: String = c.query_row("PRAGMA integrity_check", [], |r| r.get(0)).unwrap();
    assert_eq!(ok, "ok");
    let orphans: i64 = c
        .query_row(
            "SELECT (SELECT count(*) FROM tare) + (SELECT count(*) FROM session_file) + (SELECT count(*) FROM event)",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(orphans, 3 + 2 + 1, "only the first record's rows");
    drop(c);
    // The same record again lands whole.
    assert_eq!(run(&["measure", &b.session(), "--lab", &db, "--mc-draws", "0"]).code, 0);
    let s = status(&db);
    assert_eq!(s["sessions"], 2);
    assert!(s["quantities"].as_array().unwrap().iter().all(|q| q["n"] == 2), "{s:#}");
}

#[test]
fn a_read_only_database_is_refused_for_records_and_left_untouched() {
    use std::os::unix::fs::PermissionsExt;
    let f = Fixture::example();
    let (_d, db) = scratch();
    assert_eq!(run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0"]).code, 0);
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o444)).unwrap();
    let before = std::fs::read(&db).unwrap();
    f.replace("periods.csv", "empty,1,0.7313", "empty,1,0.7314");
    // measure's own output is whole; the failed record is a warning and exit 1.
    let r = run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0", "--json"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let v = json(&r);
    assert!(v["inertia"]["value"].is_array());
    assert_eq!(v["lab"]["recorded"], false);
    assert!(v["lab"]["error"].as_str().unwrap().contains("read-only"), "{v:#}");
    assert!(r.stderr.contains("spinbal: error: lab: not recorded"), "{}", r.stderr);
    assert_bad_input(
        &run(&["lab", "import", &f.dir.path().display().to_string(), "--lab", &db]),
        &["read-only"],
    );
    assert_bad_input(&run(&["lab", "init", "--lab", &db]), &["read-only"]);
    // Reading it is fine.
    assert_eq!(status(&db)["sessions"], 1);
    assert_eq!(std::fs::read(&db).unwrap(), before);
}

#[test]
fn a_corrupt_database_is_refused_and_left_untouched() {
    let f = Fixture::example();
    let (_d, db) = scratch();
    let junk = b"SQLite format 3\0 but then nothing a database would hold\n".repeat(100);
    std::fs::write(&db, &junk).unwrap();
    let r = run(&["lab", "status", "--lab", &db, "--json"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let e = &json(&r)["error"];
    assert_eq!(e["file"], db.as_str());
    assert!(
        e["message"]
            .as_str()
            .unwrap()
            .contains("not a spinbal lab database, or a damaged one"),
        "{e:#}"
    );
    let r = run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stdout.contains("inertia tensor about the CoM"),
        "measure's output stands"
    );
    assert_bad_input(&run(&["lab", "init", "--lab", &db]), &["damaged"]);
    assert_eq!(std::fs::read(&db).unwrap(), junk);
    // A real database with one damaged page: found before a record writes beside it.
    let (_d2, good) = scratch();
    assert_eq!(run(&["lab", "import", "data/lab", "--lab", &good]).code, 0);
    let mut bytes = std::fs::read(&good).unwrap();
    assert!(bytes.len() > 6 * 4096, "a database of several pages");
    bytes[5 * 4096 + 100..5 * 4096 + 3100].fill(0x13);
    std::fs::write(&good, &bytes).unwrap();
    let r = run(&["measure", &f.session(), "--lab", &good, "--mc-draws", "0"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("quick_check"), "{}", r.stderr);
    assert_eq!(std::fs::read(&good).unwrap(), bytes);
}

#[test]
fn an_older_database_is_migrated_and_a_newer_one_refused() {
    let f = Fixture::example();
    let (_d, db) = scratch();
    {
        // What spinbal with schema version 1 created.
        let c = rusqlite::Connection::open(&db).unwrap();
        c.execute_batch("PRAGMA journal_mode = WAL;").unwrap();
        c.execute_batch(spinbal::lab::db::MIGRATIONS[0]).unwrap();
        c.execute_batch("PRAGMA user_version = 1; PRAGMA application_id = 1397771330;")
            .unwrap();
    }
    let r = run(&["lab", "init", "--lab", &db]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("migrated from version 1"), "{}", r.stdout);
    assert_eq!(run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0"]).code, 0);
    assert_eq!(status(&db)["schema_version"], spinbal::lab::SCHEMA_VERSION);
    rusqlite::Connection::open(&db)
        .unwrap()
        .execute_batch("PRAGMA user_version = 7;")
        .unwrap();
    let r = run(&["lab", "status", "--lab", &db]);
    assert_bad_input(&r, &["schema version 7", "newer spinbal", "nothing was changed"]);
    let r = run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("schema version 7"), "{}", r.stderr);
}

#[test]
fn a_backup_while_another_process_writes_is_a_consistent_copy() {
    let (a, b) = (Fixture::example(), Fixture::example());
    let (d, db) = scratch();
    assert_eq!(run(&["measure", &a.session(), "--lab", &db, "--mc-draws", "0"]).code, 0);
    let mut writer = spawn_measure(&b.session(), &db, &[("SPINBAL_LAB_HOLD_MS", "2000")]);
    wait_until_holding(&mut writer);
    let copy = d.path().join("copy.db").display().to_string();
    let r = run(&["lab", "backup", &copy, "--lab", &db, "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(writer.wait().unwrap().success());
    // The copy holds the committed record, not the one in flight; the database both.
    assert_eq!(status(&copy)["sessions"], 1);
    assert_eq!(status(&db)["sessions"], 2);
    assert_bad_input(
        &run(&["lab", "backup", &db, "--lab", &db]),
        &["is the lab database itself"],
    );
}

#[test]
fn lab_chart_writes_a_self_contained_page() {
    let (d, db) = scratch();
    assert_eq!(run(&["lab", "import", "data/lab", "--lab", &db]).code, 0);
    let out = d.path().join("chart");
    let r = run(&["lab", "chart", "--lab", &db, "--out", out.to_str().unwrap(), "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert_eq!(html.matches("<svg").count(), 5);
    for s in lab_sessions() {
        let name = format!(
            "{}/session.toml",
            s.parent().unwrap().file_name().unwrap().to_string_lossy()
        );
        assert!(html.contains(&name), "{name}");
    }
    assert!(html.contains("beyond limits") && html.contains("OVERDUE"));
    for external in ["<script", "<link", "src=\"http", "url(http"] {
        assert!(!html.contains(external), "the page fetches something: {external}");
    }
}

#[test]
fn an_import_records_what_it_can_and_names_what_it_cannot() {
    let (good, bad, dated) = (Fixture::example(), Fixture::example(), Fixture::example());
    std::fs::remove_file(bad.path("periods.csv")).unwrap();
    dated.replace("session.toml", "date = \"2026-11-20\"", "date = \"2026-13-45\"");
    let (_d, db) = scratch();
    let dirs = [good.dir.path(), bad.dir.path(), dated.dir.path()].map(|p| p.display().to_string());
    let r = run(&["lab", "import", &dirs[0], &dirs[1], &dirs[2], "--lab", &db, "--json"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let e = &json(&r)["error"]["message"];
    assert!(e.as_str().unwrap().contains("2 of 3 session(s) not imported"), "{e}");
    assert!(r.stderr.contains("periods.csv: cannot read"), "{}", r.stderr);
    // A date in the right shape but no day of the calendar says which part is wrong.
    assert!(
        r.stderr
            .contains("\"2026-13-45\": must be a date YYYY-MM-DD: month 13 is not 1-12"),
        "{}",
        r.stderr
    );
    assert_eq!(status(&db)["sessions"], 1);
    assert_bad_input(
        &run(&["lab", "import", "docs", "--lab", &db]),
        &["no session.toml found in docs"],
    );
}

#[test]
fn demo_lab_records_the_shipped_series_and_writes_its_chart() {
    let (d, r) = crate::util::strict_demo();
    let db = d.dir().join("lab.db").display().to_string();
    assert!(r.code == 0 || r.code == 1, "{}", r.stderr);
    let lab = &json(r)["lab"];
    assert!(
        lab["warnings"].to_string().contains("stiffness is out of control"),
        "{lab:#}"
    );
    // The chart's path as printed: relative to the directory the demo ran in.
    let chart = std::fs::read_to_string(d.dir().join(lab["chart"].as_str().unwrap())).unwrap();
    assert!(chart.contains("OUT OF CONTROL"));
    assert_eq!(status(&db)["sessions"], 9);
}

/// Sessions of two pendulums: `lab status` and `lab chart` refuse to chart them together
/// and name the ids; `--pendulum` charts one; a session that names no pendulum is
/// recorded with a warning that it had no control check.
#[test]
fn two_pendulums_are_never_charted_together() {
    let (d, db) = scratch();
    for p in &lab_sessions()[..3] {
        let r = run(&["measure", p.to_str().unwrap(), "--lab", &db, "--mc-draws", "0"]);
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    // The same session measured on another pendulum: a copy with another id.
    let src = lab_sessions()[3].parent().unwrap().to_path_buf();
    let other = d.path().join("other");
    std::fs::create_dir(&other).unwrap();
    for e in std::fs::read_dir(&src).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), other.join(e.file_name())).unwrap();
    }
    let toml = other.join("session.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(&toml, text.replace("pendulum_id = \"TP-1\"", "pendulum_id = \"TP-2\"")).unwrap();
    let r = run(&["measure", toml.to_str().unwrap(), "--lab", &db, "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);

    let r = run(&["lab", "status", "--lab", &db, "--json"]);
    assert_eq!(r.code, 2, "{}", r.stdout);
    let e = &json(&r)["error"]["message"];
    assert!(
        e.as_str().unwrap().contains("2 pendulums (TP-1, TP-2)") && e.as_str().unwrap().contains("--pendulum ID"),
        "{e}"
    );
    let r = run(&[
        "lab",
        "chart",
        "--lab",
        &db,
        "--out",
        d.path().join("chart").to_str().unwrap(),
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = run(&["lab", "status", "--lab", &db, "--pendulum", "TP-1", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(quantity(&json(&r), "stiffness")["n"], 3);

    std::fs::write(&toml, text.replace("pendulum_id = \"TP-1\"\n", "")).unwrap();
    let r = run(&["measure", toml.to_str().unwrap(), "--lab", &db, "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("no control check: the session names no `[table] pendulum_id`"),
        "{}",
        r.stderr
    );
}
