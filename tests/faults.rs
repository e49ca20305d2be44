//! Fault injection: a kill at every step of writing a report set leaves the old set or
//! the new one, never a mix; a full disk is exit 2 naming the file (docs/errors.md).

use crate::util::{Fixture, run, spinbal};
use std::path::Path;

/// The example with a capped search: what is under test is how the set is written, and
/// each of the five reports would otherwise spend seconds proving the optimum.
fn capped_example() -> (Fixture, String, String) {
    let f = Fixture::example();
    f.cap_search(20_000);
    let (session, payload) = (f.session(), f.path("payload.toml").display().to_string());
    (f, session, payload)
}

fn report_args<'a>(fx: &'a (Fixture, String, String), out: &'a str, seed: &'a str) -> Vec<&'a str> {
    vec![
        "report",
        &fx.1,
        "--payload",
        &fx.2,
        "--runs",
        "20",
        "--candidates",
        "1",
        "--mc-draws",
        "2000",
        "--seed",
        seed,
        "--out",
        out,
    ]
}

/// The seed a complete report set in `dir` was made with, checking that its JSON,
/// Markdown and HTML all agree (no file from another run).
fn set_seed(dir: &Path) -> u64 {
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).expect("report.json")).unwrap();
    let seed = j["provenance"]["seed"].as_u64().unwrap();
    for f in ["report.md", "report.html"] {
        let t = std::fs::read_to_string(dir.join(f)).expect(f);
        assert!(
            t.contains(&format!("seed {seed}")),
            "{f} is from another run than report.json"
        );
    }
    for f in [
        "installation.csv",
        "coning_hist.svg",
        "b_field_hist.svg",
        "trace.svg",
        "hole_map.svg",
    ] {
        assert!(dir.join(f).exists(), "{f} missing: the set is not whole");
    }
    seed
}

fn leftovers(parent: &Path) -> Vec<String> {
    std::fs::read_dir(parent)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn a_kill_at_every_step_leaves_the_old_set_or_the_new_one() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("rep");
    let out_s = out.to_str().unwrap();
    let fx = capped_example();
    assert_eq!(run(&report_args(&fx, out_s, "1")).code, 0);
    assert_eq!(set_seed(&out), 1);
    for (k, point) in ["set built", "set swapped"].iter().enumerate() {
        // NOTE: seeds 2 and 3, not 10 and 11: `set_seed` looks for "seed N" in the text,
        // and "seed 1" is a prefix of "seed 10".
        let seed = (2 + k).to_string();
        let o = spinbal()
            .args(report_args(&fx, out_s, &seed))
            .env("SPINBAL_FAULT_AT", point)
            .output()
            .unwrap();
        assert!(!o.status.success(), "the fault at {point} must kill the run");
        // Killed before the swap: the old set, whole; after it: the new one, whole.
        let expect = if *point == "set swapped" { 2 + k as u64 } else { 1 };
        assert_eq!(set_seed(&out), expect, "after a kill at {point}");
        // The next run repairs what the kill left and leaves nothing behind.
        assert_eq!(run(&report_args(&fx, out_s, "1")).code, 0);
        assert_eq!(set_seed(&out), 1);
        assert!(leftovers(d.path()).is_empty(), "{:?}", leftovers(d.path()));
    }
}

#[test]
fn a_clean_error_leaves_no_temporary_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("rep");
    let r = run(&[
        "report",
        "data/example/session.toml",
        "--payload",
        "data/example/payload.toml",
        "--runs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 2);
    assert!(!out.exists());
    assert!(leftovers(d.path()).is_empty(), "{:?}", leftovers(d.path()));
}

/// A full disk while the set is written (the write of report.html fails with ENOSPC,
/// injected: no mount or privilege needed) is exit 2 naming the file, and leaves no
/// temporary set and no half set behind.
#[test]
fn a_full_disk_is_exit_2_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("rep");
    let fx = capped_example();
    let o = crate::util::spinbal()
        .args(report_args(&fx, out.to_str().unwrap(), "1"))
        .env("SPINBAL_FAULT_AT", "no-space:report.html")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("No space left"), "{stderr}");
    assert!(
        stderr.contains(&*out.join("report.html").to_string_lossy()),
        "names the file: {stderr}"
    );
    assert!(!out.exists(), "no half set");
    assert!(
        leftovers(d.path()).is_empty(),
        "temporary set removed: {:?}",
        leftovers(d.path())
    );
}

/// An error reported to a standard error that is gone (a closed terminal, a closed
/// pipe) is still exit 2, not a panic: the pipe's read end is closed before the run.
#[test]
fn an_error_to_a_closed_stderr_is_exit_2() {
    use std::os::fd::{FromRawFd, OwnedFd};
    use std::process::{Command, Stdio};
    let mut fds = [0; 2];
    // SAFETY: pipe(2) fills the two descriptors; each is owned exactly once below.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    let (read, write) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    drop(read);
    let status = Command::new(assert_cmd::cargo::cargo_bin("spinbal"))
        .args(["measure", "no-such-session.toml"])
        .stdout(Stdio::null())
        .stderr(Stdio::from(write))
        .status()
        .unwrap();
    assert_eq!(status.code(), Some(2));
}
