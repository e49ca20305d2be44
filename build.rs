//! Build identifier for the report's provenance (`docs/engineer-guide.md` §3):
//! `SPINBAL_BUILD_ID` = the git revision when git and a `.git` exist (with "+modified"
//! when the sources differ from it), always followed by a SHA-256 of the sources, so a
//! clean clone, a tarball or an offline build each name what they were built from.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_else(|| ".".into()));
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rerun-if-changed=Cargo.lock");
    println!("cargo:rerun-if-changed=build.rs");
    let source = source_hash(&root);
    let id = match git_revision(&root) {
        Some(rev) => format!("git {rev}, source SHA-256 {source}"),
        None => format!("source SHA-256 {source}"),
    };
    println!("cargo:rustc-env=SPINBAL_BUILD_ID={id}");
}

/// `git rev-parse --short HEAD` (+ "+modified" for uncommitted source changes), or
/// `None` without git or a repository; also asks cargo to rerun when HEAD moves.
fn git_revision(root: &Path) -> Option<String> {
    if !root.join(".git").exists() {
        return None;
    }
    let git = |args: &[&str]| -> Option<String> {
        let out = Command::new("git").arg("-C").arg(root).args(args).output().ok()?;
        out.status
            .success()
            .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
    };
    let rev = git(&["rev-parse", "--short=10", "HEAD"])?;
    // NOTE: only files that exist: cargo reruns a build script whose watched file is
    // missing on every build, which would rebuild the crate every time.
    let mut watch = vec!["HEAD".to_string(), "packed-refs".to_string()];
    watch.extend(git(&["symbolic-ref", "-q", "HEAD"]));
    for w in watch {
        if let Some(path) = git(&["rev-parse", "--git-path", &w]).map(|p| root.join(p))
            && path.is_file()
        {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
    let modified = git(&[
        "status",
        "--porcelain",
        "--untracked-files=no",
        "--",
        "src",
        "Cargo.toml",
        "Cargo.lock",
        "build.rs",
    ])
    .is_some_and(|s| !s.is_empty());
    Some(if modified { format!("{rev}+modified") } else { rev })
}

/// SHA-256 over the sorted relative paths and contents of `src/`, `Cargo.toml`,
/// `Cargo.lock` and `build.rs`, first 12 hex digits.
fn source_hash(root: &Path) -> String {
    let mut files = Vec::new();
    collect(&root.join("src"), &mut files);
    files.extend(["Cargo.toml", "Cargo.lock", "build.rs"].map(|f| root.join(f)));
    files.sort();
    let mut h = Sha256::new();
    for f in files {
        let rel = f.strip_prefix(root).unwrap_or(&f);
        // NOTE: '/' separators whatever the platform, so the hash is the same everywhere.
        let name: Vec<String> = rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        h.update(name.join("/").as_bytes());
        h.update([0]);
        h.update(std::fs::read(&f).unwrap_or_default());
        h.update([0]);
    }
    h.finalize().iter().take(6).map(|b| format!("{b:02x}")).collect()
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            collect(&p, out);
        } else {
            out.push(p);
        }
    }
}
