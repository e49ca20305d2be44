use crate::util::{json, run};

#[test]
fn validate_json_names_every_case_and_all_pass() {
    let r = run(&["validate", "--json", "--quiet"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    let cases = v["cases"].as_array().expect("cases");
    let names: Vec<&str> = cases.iter().map(|c| c["name"].as_str().unwrap()).collect();
    for n in spinbal::validation::CASE_NAMES {
        assert!(names.contains(&n), "missing case {n}");
    }
    for c in cases {
        for k in ["name", "value", "thesis", "unit", "pass"] {
            assert!(c.get(k).is_some(), "case lacks {k}: {c}");
        }
        assert_eq!(c["pass"], true, "{c}");
    }
}

/// `--version` names the build (git commit when built from a repository, always the
/// source SHA-256), and the README installs with the lock file's versions.
#[test]
fn version_names_the_build_and_the_readme_installs_locked() {
    let r = crate::util::run(&["--version"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout
            .starts_with(&format!("spinbal {} (", env!("CARGO_PKG_VERSION")))
            && r.stdout.contains("source SHA-256 "),
        "{}",
        r.stdout
    );
    if std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".git").exists() {
        assert!(r.stdout.contains("(git "), "{}", r.stdout);
    }
    let readme = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    assert!(readme.contains("cargo install --path . --locked"));
    assert!(
        !readme.contains("cargo install --path . ("),
        "an unlocked install is left"
    );
}
