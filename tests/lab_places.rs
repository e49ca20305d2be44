//! The lab database in awkward places: `lab backup` never replaces the database's own
//! files or a file that is not a lab database and keeps an earlier backup's mode; a
//! database in a directory the reader cannot write to is still read; a `demo --lab` set
//! is spinbal's to replace, and a failed lab step keeps the demo's output.

use crate::lab::{scratch, status};
use crate::util::{Fixture, assert_bad_input, json, run, skipped};
use std::os::unix::fs::PermissionsExt;
use std::path::Path;

fn mode(path: &Path) -> u32 {
    std::fs::metadata(path).unwrap().permissions().mode() & 0o7777
}

#[test]
fn a_backup_never_replaces_the_database_files_or_a_foreign_file() {
    let f = Fixture::example();
    let (d, db) = scratch();
    assert_eq!(run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0"]).code, 0);
    for (suffix, what) in [
        ("-wal", "write-ahead log"),
        ("-shm", "shared-memory index"),
        ("-journal", "rollback journal"),
    ] {
        let r = run(&["lab", "backup", &format!("{db}{suffix}"), "--lab", &db]);
        assert_bad_input(&r, &[&format!("is the lab database's own {what} file")]);
    }
    assert_eq!(status(&db)["sessions"], 1, "the database kept its record");
    // A file of the user's, or of another program, is never overwritten.
    for (name, text) in [
        ("notes.txt", "precious\n"),
        ("session.toml", f.read("session.toml").as_str()),
    ] {
        let p = d.path().join(name);
        std::fs::write(&p, text).unwrap();
        let r = run(&["lab", "backup", p.to_str().unwrap(), "--lab", &db]);
        assert_bad_input(&r, &["exists and is not a spinbal lab database", "nothing was written"]);
        let r = run(&["lab", "backup", p.to_str().unwrap(), "--lab", &db, "--json"]);
        assert!(
            json(&r)["error"]["file"].as_str().unwrap().ends_with(name),
            "{}",
            r.stdout
        );
        assert_eq!(std::fs::read_to_string(&p).unwrap(), text);
    }
    // A new backup has a new file's mode; one over an earlier backup keeps that one's.
    let probe = d.path().join("probe");
    std::fs::write(&probe, "").unwrap();
    let copy = d.path().join("copy.db");
    let copy_s = copy.to_str().unwrap();
    assert_eq!(run(&["lab", "backup", copy_s, "--lab", &db]).code, 0);
    assert_eq!(mode(&copy), mode(&probe));
    std::fs::set_permissions(&copy, std::fs::Permissions::from_mode(0o640)).unwrap();
    assert_eq!(run(&["lab", "backup", copy_s, "--lab", &db]).code, 0);
    assert_eq!(mode(&copy), 0o640);
    assert_eq!(status(copy_s)["sessions"], 1);
    // A directory, and a directory that does not exist, are named without a temporary path.
    assert_bad_input(
        &run(&["lab", "backup", d.path().to_str().unwrap(), "--lab", &db]),
        &["is a directory"],
    );
    let r = run(&[
        "lab",
        "backup",
        d.path().join("no/x.db").to_str().unwrap(),
        "--lab",
        &db,
    ]);
    assert_bad_input(
        &r,
        &["no/x.db: cannot create the copy beside it: No such file or directory"],
    );
    assert!(!r.stderr.contains(".spinbal-backup-"), "{}", r.stderr);
    assert_eq!(
        r.stderr.matches("No such file or directory").count(),
        1,
        "the cause once: {}",
        r.stderr
    );
}

/// A command of the binary run as the user `nobody` (for a test of permissions when the
/// tests run as root, whom permissions do not stop), or as the current user otherwise.
/// `None` when neither can show the effect.
fn unprivileged(test: &str) -> Option<Vec<String>> {
    let bin = assert_cmd::cargo::cargo_bin("spinbal").display().to_string();
    // SAFETY: geteuid has no preconditions and cannot fail.
    if unsafe { libc::geteuid() } != 0 {
        return Some(vec![bin]);
    }
    let drop = ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"];
    let runs = std::process::Command::new(drop[0])
        .args(&drop[1..])
        .args([bin.as_str(), "--version"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !runs {
        skipped(test, "running as root without `setpriv` to run the binary as nobody");
        return None;
    }
    Some(drop.iter().map(|s| s.to_string()).chain([bin]).collect())
}

#[test]
fn a_database_in_a_read_only_directory_is_read() {
    let Some(cmd) = unprivileged("a_database_in_a_read_only_directory_is_read") else {
        return;
    };
    let f = Fixture::example();
    let d = tempfile::tempdir().unwrap();
    std::fs::set_permissions(d.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
    let ro = d.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    let db = ro.join("lab.db").display().to_string();
    assert_eq!(run(&["measure", &f.session(), "--lab", &db, "--mc-draws", "0"]).code, 0);
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o444)).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let as_reader = |args: &[&str]| {
        let out = std::process::Command::new(&cmd[0])
            .args(&cmd[1..])
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).to_string(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let (code, stdout, stderr) = as_reader(&["lab", "status", "--lab", &db, "--json"]);
    assert_eq!(code, Some(0), "{stderr}");
    let doc: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(doc["sessions"], 1);
    let new = ro.join("new.db").display().to_string();
    let (code, _, stderr) = as_reader(&["lab", "init", "--lab", &new]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("new.db: cannot create the lab database: its directory does not exist or cannot be written"),
        "{stderr}"
    );
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// A set a `demo --lab` wrote is replaced by the next demo (its `lab/` files are in the
/// set's manifest), and a lab database that cannot record leaves the demo's output and
/// exit 1, as every recording command's.
#[test]
fn a_demo_lab_set_is_spinbals_and_a_failed_lab_keeps_the_demo() {
    let (made, _) = crate::util::strict_demo();
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("set");
    made.copy_to(&out);
    let junk = d.path().join("junk.db");
    std::fs::write(&junk, "junk\n").unwrap();
    let r = run(&[
        "demo",
        "--out",
        out.to_str().unwrap(),
        "--runs",
        "20",
        "--lab",
        junk.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(json(&r)["passes"].is_boolean());
    assert!(r.stderr.contains("lab: not recorded"), "{}", r.stderr);
    assert_eq!(std::fs::read_to_string(&junk).unwrap(), "junk\n");
    // Every file of the set is the manifest's.
    let manifest = std::fs::read_to_string(out.join(".spinbal-set")).unwrap();
    let listed: Vec<&str> = manifest.lines().map(|l| l.rsplit("  ").next().unwrap()).collect();
    let mut stack = vec![out.clone()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if e.file_name() != ".spinbal-set" {
                let rel = p.strip_prefix(&out).unwrap().to_str().unwrap().to_string();
                assert!(listed.contains(&rel.as_str()), "{rel} is not in the manifest");
            }
        }
    }
    assert!(listed.iter().any(|l| l.starts_with("lab/sessions/")), "{manifest}");
}
