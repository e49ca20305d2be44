//! The library's layering (docs/architecture.md): every top-level module of `src/`
//! imports only modules below it in [`LAYERS`]. A reference to a higher module in
//! code (not in a comment) fails with the file and line.

use std::path::{Path, PathBuf};

/// The library's modules from the bottom up. Core first (no stage imports it back),
/// then the pipeline's stages in the order data flows through them, then the one
/// error-location reader over all of them. `src/cli/` (the binary) may use any.
const LAYERS: &[&str] = &[
    // core: random streams, statistics, linear and Monte Carlo propagation, formatting, units, dates, files, inertia
    "random",
    "stats",
    "propagation",
    "format",
    "units",
    "date",
    "io",
    "inertia",
    "mass_properties",
    // stages
    "dynamics",
    "measure",
    "capture",
    "montecarlo",
    "validation",
    "balance",
    "verify",
    "check",
    "report",
    "lab",
    // every module's errors, located
    "error",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src/ is readable") {
        let p = e.expect("a directory entry").path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The top-level module a file under `src/` belongs to (`None` for the binary).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    let name = first.strip_suffix(".rs").unwrap_or(first);
    (!matches!(name, "lib" | "main" | "cli")).then(|| name.to_string())
}

/// The code of a line: without a `//` comment (doc comments included; a `//` inside a
/// string literal is rare enough in `use` paths to ignore).
fn code(line: &str) -> &str {
    line.find("//").map_or(line, |i| &line[..i])
}

/// Every module named after `crate::` on a line, including `crate::{a, b::c}` groups.
fn referenced(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    out.push(name);
                }
            }
        } else {
            let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            out.push(name);
        }
    }
    out
}

#[test]
fn no_module_imports_a_higher_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let rank = |m: &str| LAYERS.iter().position(|l| *l == m);
    let mut back_edges = Vec::new();
    for f in &files {
        let Some(module) = module_of(&src, f) else { continue };
        let Some(own) = rank(&module) else {
            panic!(
                "{}: module `{module}` is not in LAYERS (tests/layering.rs)",
                f.display()
            );
        };
        let text = std::fs::read_to_string(f).expect("a source file is readable");
        for (i, line) in text.lines().enumerate() {
            for target in referenced(code(line)) {
                if target == module {
                    continue;
                }
                match rank(&target) {
                    Some(r) if r < own => {}
                    Some(_) => back_edges.push(format!("{}:{}: {module} → {target}", f.display(), i + 1)),
                    None => {}
                }
            }
        }
    }
    assert!(
        back_edges.is_empty(),
        "imports from a higher layer (docs/architecture.md):\n{}",
        back_edges.join("\n")
    );
}

#[test]
fn every_library_module_has_a_layer() {
    let lib = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let declared: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';'))
        .collect();
    let mut missing: Vec<&str> = declared.iter().copied().filter(|m| !LAYERS.contains(m)).collect();
    missing.sort();
    assert!(missing.is_empty(), "modules without a layer: {missing:?}");
    assert_eq!(
        declared.len(),
        LAYERS.len(),
        "LAYERS lists a module lib.rs does not declare"
    );
}

/// The reader sees what the compiler sees: a grouped import and a path in code count,
/// a comment does not.
#[test]
fn the_reader_finds_grouped_imports_and_skips_comments() {
    assert_eq!(
        referenced("use crate::{format::sig, stats::Level};"),
        ["format", "stats"]
    );
    assert_eq!(referenced("let x = crate::report::sig(1.0, 2);"), ["report"]);
    assert!(referenced(code("/// see [`crate::report::build`]")).is_empty());
}
