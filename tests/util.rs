//! Helpers: run the binary, copy fixtures into a temporary directory, mutate them.

#![allow(dead_code)]

use assert_cmd::Command;
use std::path::{Path, PathBuf};

/// The `spinbal` binary, run from the repository root.
pub fn spinbal() -> Command {
    let mut c = Command::cargo_bin("spinbal").expect("binary built");
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Output of a run: exit code, stdout, stderr.
pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

pub fn run(args: &[&str]) -> Run {
    run_env(&[], args)
}

/// [`run`] with environment variables set.
pub fn run_env(env: &[(&str, &str)], args: &[&str]) -> Run {
    let mut c = spinbal();
    for (k, v) in env {
        c.env(k, v);
    }
    finished(c.args(args))
}

/// `spinbal ARGS…` with `stdin` typed on its standard input (an `enter` session).
pub fn run_stdin(args: &[&str], stdin: &str) -> Run {
    finished(spinbal().args(args).write_stdin(stdin))
}

/// Runs `c` to its end as a [`Run`].
fn finished(c: &mut Command) -> Run {
    let out = c.output().expect("runs");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Parses stdout as one JSON document, with a readable failure.
pub fn json(r: &Run) -> serde_json::Value {
    serde_json::from_str(&r.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not one JSON document ({e}):\n{}\nstderr:\n{}",
            r.stdout, r.stderr
        )
    })
}

/// A demo's scratch directory (the working directory it ran in, kept for the test
/// process: a static is never dropped) and its output set inside it.
pub struct DemoSet {
    dir: PathBuf,
    out: PathBuf,
}

impl DemoSet {
    /// The output set (`spinbal-demo/` in the working directory).
    pub fn path(&self) -> &Path {
        &self.out
    }

    /// The working directory the demo ran in.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// A copy of the output set at `to` (`cp -a`: the files and their times), for a test
    /// that writes into a demo's set without touching the shared one.
    pub fn copy_to(&self, to: &Path) {
        let copied = std::process::Command::new("cp")
            .args([
                "-a",
                self.out.to_str().expect("utf-8 path"),
                to.to_str().expect("utf-8 path"),
            ])
            .status()
            .expect("cp runs");
        assert!(copied.success(), "cp -a {} {}", self.out.display(), to.display());
    }
}

/// `spinbal demo` (plus `extra`) as the README types it: from a fresh directory, the
/// default output directory and runs, with the environment `env`.
/// NOTE: the directory stays in Cargo's scratch directory (`target/tmp`), one per test
/// process, for `cargo clean`.
fn demo_run(env: &[(&str, &str)], extra: &[&str]) -> (DemoSet, Run) {
    let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR"))
        .expect("scratch directory")
        .keep();
    let mut c = spinbal();
    c.current_dir(&dir).arg("demo").args(extra);
    for (k, v) in env {
        c.env(k, v);
    }
    let run = finished(&mut c);
    let out = dir.join("spinbal-demo");
    (DemoSet { dir, out }, run)
}

/// The README's `spinbal demo`, shared by the tests of this process that only read its
/// set or its output (the demo is deterministic: `second_demo_run_gives_byte_identical_json`
/// compares it with [`strict_demo`]). It runs on two threads whatever the machine (the
/// thread-count test of tests/robustness.rs compares it with one and four).
pub fn shared_demo() -> &'static (DemoSet, Run) {
    static DEMO: std::sync::OnceLock<(DemoSet, Run)> = std::sync::OnceLock::new();
    DEMO.get_or_init(|| demo_run(&[("RAYON_NUM_THREADS", "2")], &[]))
}

/// The same demo with `--strict --json --lab lab.db` (the JSON on stdout, the verdict in
/// the exit code, the lab series recorded into `lab.db` of its directory) on four
/// threads, shared like [`shared_demo`]: its report files must be the same
/// (`second_demo_run_gives_byte_identical_json`, and the thread-count test of
/// tests/robustness.rs).
pub fn strict_demo() -> &'static (DemoSet, Run) {
    static DEMO: std::sync::OnceLock<(DemoSet, Run)> = std::sync::OnceLock::new();
    DEMO.get_or_init(|| {
        demo_run(
            &[("RAYON_NUM_THREADS", "4")],
            &["--strict", "--json", "--lab", "lab.db"],
        )
    })
}

/// `balance --json` of the example (K = 5, the complete search, the demo's 1000 runs) on one
/// thread, run once per test process for the tests that only read it (the output is
/// deterministic; on one thread it is also the thread-count test's reference, against
/// the demos on two and four).
pub fn example_balance() -> &'static serde_json::Value {
    static V: std::sync::OnceLock<serde_json::Value> = std::sync::OnceLock::new();
    V.get_or_init(|| {
        let r = run_env(
            &[("RAYON_NUM_THREADS", "1")],
            &[
                "balance",
                "data/example/session.toml",
                "--payload",
                "data/example/payload.toml",
                "--json",
            ],
        );
        assert!(r.code == 0 || r.code == 1, "{}", r.stderr);
        json(&r)
    })
}

/// A copy of `data/example` in a temporary directory.
pub struct Fixture {
    pub dir: tempfile::TempDir,
}

impl Fixture {
    pub fn example() -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/example");
        for e in std::fs::read_dir(&src).expect("data/example") {
            let e = e.expect("entry");
            std::fs::copy(e.path(), dir.path().join(e.file_name())).expect("copy");
        }
        Self { dir }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    pub fn session(&self) -> String {
        self.path("session.toml").display().to_string()
    }

    /// `spinbal COMMAND SESSION --payload PAYLOAD EXTRA…` on the fixture's session and
    /// payload.
    pub fn run(&self, command: &str, extra: &[&str]) -> Run {
        let (session, payload) = (self.session(), self.path("payload.toml").display().to_string());
        let mut args = vec![command, session.as_str(), "--payload", payload.as_str()];
        args.extend_from_slice(extra);
        run(&args)
    }

    pub fn read(&self, name: &str) -> String {
        std::fs::read_to_string(self.path(name)).expect("read")
    }

    pub fn write(&self, name: &str, text: &str) {
        std::fs::write(self.path(name), text).expect("write");
    }

    /// Replaces the first occurrence of `from` in file `name`, asserting it exists.
    pub fn replace(&self, name: &str, from: &str, to: &str) {
        let t = self.read(name);
        assert!(t.contains(from), "{name} does not contain {from:?}");
        self.write(name, &t.replacen(from, to, 1));
    }

    /// Replaces the session's `[table.calibration]` by a given stiffness k ± u (N·m/rad).
    pub fn given_stiffness(&self, k_nm_per_rad: f64, u: f64) {
        self.replace(
            "session.toml",
            "[table.calibration]\ninertia_kg_m2 = 0.00612\ninertia_u_kg_m2 = 3e-06\nempty_set = \"empty\"\nloaded_set = \"calibration\"\n",
            "",
        );
        self.replace(
            "session.toml",
            "timer_u_s = 0.0003",
            &format!("timer_u_s = 0.0003\nstiffness_nm_per_rad = {k_nm_per_rad}\nstiffness_u = {u}"),
        );
    }

    /// Appends a `[check]` table holding `line` to the payload file `payload`.
    pub fn check(&self, payload: &str, line: &str) {
        let p = self.read(payload);
        assert!(!p.contains("[check]"), "{payload} has a [check] table already");
        self.write(payload, &format!("{p}\n[check]\n{line}\n"));
    }

    /// Caps the search of the fixture's payload at `max_nodes` with two-weight tails
    /// (`max_table_mb = 1`): for tests of what surrounds the search (a verdict, a
    /// warning, a file), not of its proof, which would otherwise spend seconds proving
    /// the optimum on every run.
    /// NOTE: `max_table_mb = 1` leaves the example's three-weight table out: building it
    /// would be most of a capped run (docs/performance.md, "Compact tail tables").
    pub fn cap_search(&self, max_nodes: u64) {
        self.check("payload.toml", &format!("max_nodes = {max_nodes}\nmax_table_mb = 1"));
    }

    /// Keeps only the CSV lines for which `keep(line)` is true (header always kept).
    pub fn filter_periods(&self, keep: impl Fn(&str) -> bool) {
        let t = self.read("periods.csv");
        let mut out = String::new();
        for (i, l) in t.lines().enumerate() {
            if i == 0 || keep(l) {
                out.push_str(l);
                out.push('\n');
            }
        }
        self.write("periods.csv", &out);
    }
}

/// Asserts exit status 2 and that stderr contains every fragment.
pub fn assert_bad_input(r: &Run, fragments: &[&str]) {
    assert_eq!(r.code, 2, "expected exit 2, got {}\nstderr: {}", r.code, r.stderr);
    assert!(r.stdout.is_empty(), "stdout must be empty on error, got: {}", r.stdout);
    for f in fragments {
        assert!(r.stderr.contains(f), "stderr lacks {f:?}:\n{}", r.stderr);
    }
}

/// Says on the terminal that a test could not run and why. Written to the stderr
/// handle itself, not through `eprintln!`, which the test harness captures and shows
/// only for a failing test: a skip must be seen in every `cargo test` run.
pub fn skipped(test: &str, why: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "skipped: {test}: {why}");
}

/// Headless Chromium for a test, or `None` after saying the test is skipped. With
/// `SPINBAL_REQUIRE_CHROMIUM` set (.ci/run sets it once Chromium is installed), a
/// missing Chromium fails the test instead.
pub fn chromium_or_skip(test: &str) -> Option<PathBuf> {
    let found = spinbal::report::pdf::find_chromium();
    if found.is_none() {
        assert!(
            std::env::var_os("SPINBAL_REQUIRE_CHROMIUM").is_none(),
            "{test}: SPINBAL_REQUIRE_CHROMIUM is set but no Chromium was found"
        );
        skipped(
            test,
            "headless Chromium is not installed (chromium, chromium-browser or google-chrome on PATH, or SPINBAL_CHROMIUM)",
        );
    }
    found
}
