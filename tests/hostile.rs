//! The hostile catalogue: hundreds of generated bad (and awkward but valid) inputs
//! across every input file and subcommand. Each case asserts the exit code, that
//! nothing panicked or aborted, that the message names the file and the editor's line
//! or the key, and that every input file is byte-identical afterwards.

use crate::util::{Fixture, spinbal};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// What a case must produce.
#[derive(Clone, Debug)]
enum Expect {
    /// Exit 2; stderr contains every fragment.
    Bad(Vec<String>),
    /// Exit 0 (an awkward but valid input).
    Ok,
}

/// One case: a name, how it changes the fixture, the command (paths relative to the
/// fixture directory are made absolute), the expectation.
struct Case {
    name: String,
    mutate: Box<dyn Fn(&Fixture)>,
    args: Vec<String>,
    expect: Expect,
}

fn bad(frags: &[&str]) -> Expect {
    Expect::Bad(frags.iter().map(|s| s.to_string()).collect())
}

fn snapshot(f: &Fixture) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(f.dir.path())
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().to_string(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// Runs every case in a fresh copy of the example; returns the failures.
fn run_all(cases: Vec<Case>) -> usize {
    let n = cases.len();
    let mut failures = Vec::new();
    for c in cases {
        let f = Fixture::example();
        std::fs::write(f.path("installed.csv"), "hole,part\nL02,W-M6-06\n").unwrap();
        (c.mutate)(&f);
        let before = snapshot(&f);
        let args: Vec<String> = c
            .args
            .iter()
            .map(|a| match a.strip_prefix('@') {
                Some(rel) => f.path(rel).display().to_string(),
                None => a.clone(),
            })
            .collect();
        let out = spinbal().args(&args).output().unwrap();
        let code = out.status.code().unwrap_or(-1);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        let mut why = Vec::new();
        if stderr.contains("panicked") || code == 101 || code == 134 || code == -1 {
            why.push(format!("panic/abort (exit {code})"));
        }
        match &c.expect {
            Expect::Ok if code != 0 => why.push(format!("expected exit 0, got {code}")),
            Expect::Bad(frags) => {
                if code != 2 {
                    why.push(format!("expected exit 2, got {code}"));
                }
                for fr in frags {
                    if !stderr.contains(fr.as_str()) {
                        why.push(format!("message lacks {fr:?}"));
                    }
                }
            }
            _ => {}
        }
        // A number is quoted readably: 1e-300, never three hundred digits.
        let longest_digits = stderr
            .split(|ch: char| !ch.is_ascii_digit())
            .map(str::len)
            .max()
            .unwrap_or(0);
        if longest_digits > 24 {
            why.push(format!("a number of {longest_digits} digits in the message"));
        }
        let after = snapshot(&f);
        for (name, bytes) in &before {
            if after.get(name) != Some(bytes) {
                why.push(format!("input {name} changed"));
            }
        }
        if !why.is_empty() {
            failures.push(format!("{}: {} — stderr: {}", c.name, why.join("; "), stderr.trim()));
        }
    }
    for f in &failures {
        eprintln!("FAIL {f}");
    }
    assert!(failures.is_empty(), "{} of {n} hostile cases failed", failures.len());
    n
}

fn replace(file: &'static str, from: String, to: String) -> Box<dyn Fn(&Fixture)> {
    Box::new(move |f: &Fixture| f.replace(file, &from, &to))
}

fn measure_args() -> Vec<String> {
    ["measure", "@session.toml", "--mc-draws", "0"]
        .map(String::from)
        .to_vec()
}

fn balance_args() -> Vec<String> {
    [
        "balance",
        "@session.toml",
        "--payload",
        "@payload.toml",
        "--runs",
        "2",
        "--candidates",
        "1",
        "--mc-draws",
        "0",
    ]
    .map(String::from)
    .to_vec()
}

/// The command a case runs (paths with `@` are relative to the fixture).
type Args = fn() -> Vec<String>;

/// A CSV cell grid row: `(file, column, editor lines, bad values, command)`.
type CellGrid = Vec<(&'static str, usize, Vec<u64>, Vec<&'static str>, Args)>;

/// `(file, the line as shipped, the key's leaf name, bad values)`.
type KeyGrid = Vec<(&'static str, &'static str, &'static str, Vec<&'static str>)>;

const NOT_NUMBERS: [&str; 5] = ["\"abc\"", "1e999", "[1.0]", "true", "{ a = 1 }"];

fn session_keys() -> KeyGrid {
    let pos = ["-1", "0", "nan", "inf", "-inf", "-1e-9"];
    let nonneg = ["-1", "nan", "inf", "-1e-300"];
    vec![
        (
            "session.toml",
            "value_kg = 3.39826",
            "value_kg",
            vec!["-1", "0", "nan", "inf", "-inf", "-1e-9", "3398.26", "1e300"],
        ),
        ("session.toml", "u_kg = 0.0005", "u_kg", nonneg.to_vec()),
        (
            "session.toml",
            "timer_u_s = 0.0003",
            "timer_u_s",
            vec!["-1", "nan", "inf", "10", "0.5"],
        ),
        ("session.toml", "inertia_kg_m2 = 0.00612", "inertia_kg_m2", pos.to_vec()),
        (
            "session.toml",
            "inertia_u_kg_m2 = 3e-06",
            "inertia_u_kg_m2",
            vec!["-1", "nan", "inf", "1e300"],
        ),
        (
            "session.toml",
            "value_m = [0.000269, -0.000374, 0.001248]",
            "value_m",
            vec![
                "[0.1, 0.2]",
                "[1, 2, 3, 4]",
                "[nan, 0, 0]",
                "[0, inf, 0]",
                "[5, 0, 0]",
                "[]",
                "[\"a\", 0, 0]",
            ],
        ),
        (
            "session.toml",
            "u_m = [5e-05, 5e-05, 5e-05]",
            "u_m",
            vec!["[-1, 0, 0]", "[1, 2]", "[inf, 0, 0]", "[0, 0, 0, 0]", "[nan, 0, 0]"],
        ),
        (
            "session.toml",
            "axis = [1, 0, 0]",
            "axis",
            vec![
                "[0, 0, 0]",
                "[1, 0]",
                "[1, 0, 0, 0]",
                "[nan, 0, 0]",
                "[inf, 0, 0]",
                "[]",
            ],
        ),
        (
            "session.toml",
            "through_m = [0, 0, 0]",
            "through_m",
            vec!["[1, 2]", "[inf, 0, 0]", "[0, 0, 0, 1]", "[nan, 0, 0]"],
        ),
        (
            "session.toml",
            "empty_set = \"empty\"",
            "empty_set",
            vec!["\"nope\"", "\"\"", "3", "\"Ixx\""],
        ),
        (
            "session.toml",
            "loaded_set = \"calibration\"",
            "loaded_set",
            vec!["\"nope\"", "\"\"", "\"empty\""],
        ),
        (
            "session.toml",
            "name = \"Ixx\"",
            "name",
            vec!["\"\"", "\"Iyy\"", "\"nope\"", "7"],
        ),
        (
            "session.toml",
            "fixture = \"horizontal\"",
            "fixture",
            vec!["\"nope\"", "\"\"", "1"],
        ),
        (
            "session.toml",
            "tare_set = \"tare-vertical\"",
            "tare_set",
            vec!["\"nope\"", "\"\"", "\"Ixx\""],
        ),
        (
            "session.toml",
            "file = \"periods.csv\"",
            "file",
            vec!["\"missing.csv\"", "\"\"", "\".\"", "3"],
        ),
    ]
}

fn payload_keys() -> KeyGrid {
    let tol = ["-1", "0", "nan", "inf", "1e-300", "1e-13"];
    vec![
        ("payload.toml", "com_xy_m = 0.000127", "com_xy_m", tol.to_vec()),
        ("payload.toml", "poi_kg_m2 = 2.0e-6", "poi_kg_m2", tol.to_vec()),
        (
            "payload.toml",
            "ixx_minus_iyy_kg_m2 = 1.0e-5",
            "ixx_minus_iyy_kg_m2",
            tol.to_vec(),
        ),
        (
            "payload.toml",
            "min_inertia_ratio = 1.25",
            "min_inertia_ratio",
            vec!["-1", "0", "nan", "inf", "2.5", "1e300"],
        ),
        (
            "payload.toml",
            "max_added_mass_kg = 0.060",
            "max_added_mass_kg",
            vec!["-1", "0", "nan", "inf", "1e9"],
        ),
        (
            "payload.toml",
            "max_weights = 12",
            "max_weights",
            vec!["-1", "1.5", "\"x\""],
        ),
        (
            "payload.toml",
            "coning_deg = 5.0",
            "coning_deg",
            vec!["-1", "0", "nan", "inf", "1000"],
        ),
        (
            "payload.toml",
            "b_field_deg = 25.0",
            "b_field_deg",
            vec!["-1", "0", "nan", "500"],
        ),
        (
            "payload.toml",
            "level = \"p997_lognormal\"",
            "level",
            vec!["\"p99\"", "3", "\"\""],
        ),
        (
            "payload.toml",
            "holes = \"holes.csv\"",
            "holes",
            vec!["\"none.csv\"", "\"\"", "\".\""],
        ),
        (
            "payload.toml",
            "weights = \"weights.csv\"",
            "weights",
            vec!["\"none.csv\"", "\"\"", "\".\""],
        ),
    ]
}

/// Values whose error is a physical statement rather than a key check: the message
/// names what is wrong physically (the calibration, a tare, an overflow) instead.
fn semantic(key: &str, val: &str) -> Option<&'static str> {
    match (key, val) {
        ("empty_set", "\"Ixx\"") | ("loaded_set", "\"empty\"") => Some("calibration"),
        ("tare_set", "\"Ixx\"") => Some("tare set"),
        ("inertia_u_kg_m2", "1e300") => Some("is more than 10 % of its value"),
        _ => None,
    }
}

fn key_cases(grid: KeyGrid, args: fn() -> Vec<String>) -> Vec<Case> {
    let mut v = Vec::new();
    for (file, line, key, vals) in grid {
        let lhs = line.split(" = ").next().unwrap().to_string();
        let mut all: Vec<&str> = vals.clone();
        if !line.contains('"') {
            all.extend(NOT_NUMBERS.iter().filter(|x| !vals.contains(x)));
        }
        for val in all {
            let to = format!("{lhs} = {val}");
            // A missing file is named by its own path; every other error names the
            // TOML file and the key (checks) or its line (parse errors).
            let frags: Vec<&str> = if val.contains("missing") || val.contains("none") {
                vec![val.trim_matches('"')]
            } else if val == "\".\"" {
                vec!["directory"]
            } else if let Some(f) = semantic(key, val) {
                vec![file, f]
            } else {
                vec![file, key]
            };
            v.push(Case {
                name: format!("{file}: {to}"),
                mutate: replace(file, line.to_string(), to),
                args: args(),
                expect: bad(&frags),
            });
        }
        // The key removed: required keys are named; optional ones take defaults.
    }
    v
}

/// Payload sections that scenario files share: each type validated once, for both.
fn payload_section_cases() -> Vec<Case> {
    let sections: Vec<(&str, &str, Vec<&str>)> = vec![
        ("simulation", "dt_s", vec!["0", "-1", "nan", "1e-12", "\"x\""]),
        ("simulation", "t_final_s", vec!["0", "-5", "inf"]),
        ("simulation", "integrator", vec!["\"euler\"", "1"]),
        ("ejection", "spin_hz", vec!["-2", "nan", "0", "1e6"]),
        ("ejection", "speed_m_s", vec!["-1", "nan", "inf"]),
        (
            "ejection",
            "b_field_i",
            vec!["[0, 0, 0]", "[1, 0]", "[1, 0, 0, 0]", "[nan, 0, 1]"],
        ),
        ("ejection", "position_i_m", vec!["[inf, 0, 0]", "[0, 0]"]),
        ("ejection", "omega_g_extra_rad_s", vec!["[nan, 0, 0]", "[0, 0, 0, 0]"]),
        ("dispersion", "rc_std", vec!["-1", "nan"]),
        ("dispersion", "uf", vec!["-0.5", "inf"]),
        ("check", "runs", vec!["0", "1", "100000000000000000", "-3"]),
        ("check", "hole_position_u_m", vec!["-1", "nan"]),
        ("check", "max_nodes", vec!["0", "-1"]),
        ("check", "max_search_s", vec!["-1", "nan", "inf", "1e20"]),
        ("check", "max_table_mb", vec!["0", "-1", "nan", "inf", "1e20"]),
        ("requirements", "level", vec!["\"P997\""]),
    ];
    let mut v = Vec::new();
    for (section, key, vals) in sections {
        for val in vals {
            let text = format!("\n[{section}]\n{key} = {val}\n");
            let name = format!("payload.toml: [{section}] {key} = {val}");
            let frags = vec!["payload.toml".to_string(), key.to_string()];
            v.push(Case {
                name,
                mutate: Box::new(move |f: &Fixture| {
                    let t = f.read("payload.toml");
                    // [requirements] already exists: replace its level line instead.
                    if section == "requirements" {
                        f.write(
                            "payload.toml",
                            &t.replace("level = \"p997_lognormal\"", &format!("{key} = {val}")),
                        );
                    } else {
                        f.write("payload.toml", &(t + &text));
                    }
                }),
                args: balance_args(),
                expect: Expect::Bad(frags),
            });
        }
    }
    v
}

/// Bad cells in a CSV row: `(file, header column, editor line, bad values)`.
fn csv_cell_cases() -> Vec<Case> {
    let grid: CellGrid = vec![
        (
            "periods.csv",
            2,
            vec![2, 37, 75, 110],
            vec![
                "abc", "-1", "0", "1e999", "nan", "inf", "1.6 s", "\"1,6\"", "", "0x1", "1.2.3",
            ],
            measure_args,
        ),
        ("periods.csv", 0, vec![5, 60], vec![""], measure_args),
        ("periods.csv", 1, vec![8], vec!["abc", "1", "-1"], measure_args),
        (
            "holes.csv",
            3,
            vec![2, 20, 41],
            vec!["abc", "nan", "inf", ""],
            balance_args,
        ),
        ("holes.csv", 6, vec![3, 30], vec!["-1", "abc", "nan"], balance_args),
        ("holes.csv", 0, vec![4], vec!["", "U01"], balance_args),
        (
            "weights.csv",
            2,
            vec![2, 5],
            vec!["-1", "0", "abc", "nan"],
            balance_args,
        ),
        ("weights.csv", 3, vec![3], vec!["-1", "abc"], balance_args),
        ("weights.csv", 5, vec![4], vec!["-1", "1.5", "abc"], balance_args),
        ("weights.csv", 0, vec![6], vec!["", "B-M6-06"], balance_args),
    ];
    let mut v = Vec::new();
    for (file, col, lines, vals, args) in grid {
        for line in lines {
            for val in &vals {
                let val = val.to_string();
                // The fragment a CSV error carries: `file:line:`.
                let frag = format!("{file}:{line}:");
                v.push(Case {
                    name: format!("{file}:{line} column {col} = {val:?}"),
                    mutate: Box::new(move |f: &Fixture| {
                        let t = f.read(file);
                        let mut out = Vec::new();
                        for (i, l) in t.lines().enumerate() {
                            if i + 1 == line as usize {
                                let mut cells: Vec<String> = l.split(',').map(String::from).collect();
                                cells[col] = val.clone();
                                out.push(cells.join(","));
                            } else {
                                out.push(l.to_string());
                            }
                        }
                        f.write(file, &(out.join("\n") + "\n"));
                    }),
                    args: args(),
                    expect: Expect::Bad(vec![frag]),
                });
            }
        }
    }
    v
}

/// Line endings, BOM, blank and comment lines, reordered columns: valid files, and
/// a bad cell in them is cited at the editor's line.
fn layout_cases() -> Vec<Case> {
    let mut v = Vec::new();
    type Layout = (&'static str, fn(&str) -> String);
    let layouts: Vec<Layout> = vec![
        ("CRLF", |t| t.replace('\n', "\r\n")),
        ("CR", |t| t.replace('\n', "\r")),
        ("no final newline", |t| t.trim_end().to_string()),
        ("BOM", |t| format!("\u{feff}{t}")),
        ("blank lines", |t| t.replacen('\n', "\n\n\n", 3)),
        ("comment lines", |t| {
            let mut l: Vec<&str> = t.lines().collect();
            l.insert(1, "# a note from the technician");
            l.insert(5, "# another");
            l.join("\n") + "\n"
        }),
        ("trailing spaces", |t| t.replace(",", " , ")),
    ];
    for (file, args) in [
        ("periods.csv", measure_args as fn() -> Vec<String>),
        ("holes.csv", balance_args),
        ("weights.csv", balance_args),
    ] {
        for (name, f) in &layouts {
            let f = *f;
            v.push(Case {
                name: format!("{file} with {name}"),
                mutate: Box::new(move |fx: &Fixture| {
                    let t = fx.read(file);
                    fx.write(file, &f(&t));
                    // NOTE: these cases test that the file is read, not the search: a
                    // 20 000-node search with two-weight tails (exit 0, with its warning)
                    // instead of the full proof keeps the 14 balance runs at a fraction
                    // of a second each.
                    if file != "periods.csv" {
                        fx.cap_search(20_000);
                    }
                }),
                args: args(),
                expect: Expect::Ok,
            });
            // A bad value on (original) line 6, after the layout change: the cited
            // line must be where an editor shows it.
            v.push(Case {
                name: format!("{file} with {name}, bad value on line 6"),
                mutate: Box::new(move |fx: &Fixture| {
                    let t = fx.read(file);
                    let mut lines: Vec<String> = t.lines().map(String::from).collect();
                    let cells: Vec<&str> = lines[5].split(',').collect();
                    let mut c: Vec<String> = cells.iter().map(|s| s.to_string()).collect();
                    let last = c.len() - 1;
                    c[if file == "periods.csv" { 2 } else { last.min(3) }] = "abc".into();
                    lines[5] = c.join(",");
                    fx.write(file, &f(&(lines.join("\n") + "\n")));
                }),
                args: args(),
                expect: Expect::Bad(vec![format!("{file}:{}:", editor_line_of_row6(name))]),
            });
        }
    }
    // A reading of a set the session does not name is warned about, not refused (a
    // session may keep calibration readings it no longer uses).
    v.push(Case {
        name: "periods.csv row of an unknown set".into(),
        mutate: Box::new(|fx: &Fixture| {
            let t = fx.read("periods.csv");
            fx.write("periods.csv", &(t + "nosuchset,1,1.0\n"));
        }),
        args: measure_args(),
        expect: Expect::Ok,
    });
    // Reordered and extra columns are fine.
    v.push(Case {
        name: "periods.csv with columns reordered".into(),
        mutate: Box::new(|fx: &Fixture| {
            let t = fx.read("periods.csv");
            let out: Vec<String> = t
                .lines()
                .map(|l| {
                    let c: Vec<&str> = l.split(',').collect();
                    format!("{},{},{},x", c[2], c[0], c[1])
                })
                .enumerate()
                .map(|(i, l)| if i == 0 { "period_s,set,repeat,note".into() } else { l })
                .collect();
            fx.write("periods.csv", &(out.join("\n") + "\n"));
        }),
        args: measure_args(),
        expect: Expect::Ok,
    });
    v
}

/// Original line 6 after each layout: blank lines added after lines 1–3 shift it by 6;
/// comment lines inserted at 2 and 6 shift it by 2.
fn editor_line_of_row6(layout: &str) -> u64 {
    match layout {
        "blank lines" => 12,
        "comment lines" => 8,
        _ => 6,
    }
}

/// Header problems and whole-file problems.
fn file_cases() -> Vec<Case> {
    let mut v = Vec::new();
    let files: [(&str, Args); 4] = [
        ("periods.csv", measure_args),
        ("holes.csv", balance_args),
        ("weights.csv", balance_args),
        ("session.toml", measure_args),
    ];
    for (file, args) in files {
        let whole: Vec<(&str, Vec<u8>)> = vec![
            ("empty", Vec::new()),
            ("whitespace", b"  \n\n".to_vec()),
            ("not UTF-8", vec![0xff, 0xfe, 0x00, 0x41]),
            ("binary", (0..=255u8).collect()),
        ];
        for (what, bytes) in whole {
            v.push(Case {
                name: format!("{file} {what}"),
                mutate: Box::new(move |f: &Fixture| std::fs::write(f.path(file), &bytes).unwrap()),
                args: args(),
                expect: bad(&[file]),
            });
        }
        v.push(Case {
            name: format!("{file} is a directory"),
            mutate: Box::new(move |f: &Fixture| {
                std::fs::remove_file(f.path(file)).unwrap();
                std::fs::create_dir(f.path(file)).unwrap();
            }),
            args: args(),
            expect: bad(&[file, "directory"]),
        });
        v.push(Case {
            name: format!("{file} missing"),
            mutate: Box::new(move |f: &Fixture| std::fs::remove_file(f.path(file)).unwrap()),
            args: args(),
            expect: bad(&[file]),
        });
    }
    for (file, header, args) in [
        (
            "periods.csv",
            "set,repeat,period_s",
            measure_args as fn() -> Vec<String>,
        ),
        ("holes.csv", "hole,station,plane,x_m,y_m,z_m,max_mass_kg", balance_args),
        (
            "weights.csv",
            "part,material,mass_kg,mass_u_kg,length_mm,stock",
            balance_args,
        ),
    ] {
        let cols: Vec<&str> = header.split(',').collect();
        for (i, c) in cols.iter().enumerate() {
            // Optional columns (defaults documented in docs/balancing.md).
            if ["repeat", "station", "material", "plane"].contains(c) {
                continue;
            }
            // Each required column renamed: the header is named (line 1).
            let mut renamed = cols.clone();
            renamed[i] = "bogus";
            let new = renamed.join(",");
            v.push(Case {
                name: format!("{file} header without `{c}`"),
                mutate: replace(file, header.to_string(), new),
                args: args(),
                expect: bad(&[&format!("{file}:1:"), c]),
            });
        }
        v.push(Case {
            name: format!("{file} header only"),
            mutate: Box::new(move |f: &Fixture| f.write(file, &format!("{header}\n"))),
            args: args(),
            expect: bad(&[file]),
        });
        v.push(Case {
            name: format!("{file} a short row"),
            mutate: Box::new(move |f: &Fixture| {
                let t = f.read(file);
                f.write(file, &(t + "X\n"));
            }),
            args: args(),
            expect: bad(&[file]),
        });
    }
    v.push(Case {
        name: "periods.csv with a second period_s column".into(),
        mutate: replace(
            "periods.csv",
            "set,repeat,period_s".into(),
            "set,repeat,period_s,period_s".into(),
        ),
        args: measure_args(),
        expect: bad(&["periods.csv", "period_s"]),
    });
    v.push(Case {
        name: "periods.csv duplicate row".into(),
        mutate: Box::new(|f: &Fixture| {
            let t = f.read("periods.csv");
            f.write("periods.csv", &(t + "empty,1,0.7313\n"));
        }),
        args: measure_args(),
        expect: bad(&["periods.csv", "duplicate"]),
    });
    v
}

/// The installed-weights CSV.
fn installed_cases() -> Vec<Case> {
    let rows: Vec<(&str, &str, Vec<&str>)> = vec![
        (
            "unknown hole",
            "hole,part\nZ99,W-M6-06\n",
            vec!["installed.csv:2:", "Z99"],
        ),
        (
            "unknown part",
            "hole,part\nL02,NOPE\n",
            vec!["installed.csv:2:", "NOPE"],
        ),
        (
            "hole twice",
            "hole,part\nL02,W-M6-06\nL02,W-M6-10\n",
            vec!["installed.csv:3:", "twice"],
        ),
        (
            "no part column",
            "hole,weight\nL02,W-M6-06\n",
            vec!["installed.csv:1:", "part"],
        ),
        (
            "bad action",
            "hole,part,action\nL02,W-M6-06,glue\n",
            vec!["installed.csv:2:", "glue"],
        ),
        ("empty", "", vec!["installed.csv"]),
        (
            "CRLF unknown part on line 3",
            "hole,part\r\nL02,W-M6-06\r\nL03,NOPE\r\n",
            vec!["installed.csv:3:"],
        ),
    ];
    rows.into_iter()
        .map(|(name, text, frags)| {
            let text = text.to_string();
            let mut args = balance_args();
            args.extend(["--installed".into(), "@installed.csv".into()]);
            Case {
                name: format!("installed.csv {name}"),
                mutate: Box::new(move |f: &Fixture| f.write("installed.csv", &text)),
                args,
                expect: bad(&frags),
            }
        })
        .collect()
}

/// A scenario file: every section, bad values, named by key.
fn scenario_cases() -> Vec<Case> {
    let keys: Vec<(&str, &str, Vec<&str>)> = vec![
        ("body", "ixx", vec!["-1", "0", "nan", "\"x\""]),
        ("body", "mass_kg", vec!["-1", "0", "inf"]),
        ("simulation", "dt_s", vec!["0", "-0.01", "nan", "1e-12"]),
        ("simulation", "t_final_s", vec!["0", "-1", "1e300"]),
        ("ejection", "spin_hz", vec!["-2", "nan", "0"]),
        ("ejection", "b_field_i", vec!["[0, 0, 0]", "[1, 2]", "[1, 2, 3, 4]"]),
        ("dispersion", "rc_std", vec!["-1"]),
        ("dispersion.rates", "piston_area_m2", vec!["-1", "nan"]),
        ("dispersion.rates", "ejection_duration_s", vec!["-1", "inf"]),
        ("body", "ixx", vec!["-1e-300"]),
        ("requirements", "coning_deg", vec!["-5", "0", "nan"]),
        ("study", "runs", vec!["0", "1", "100000000000000000"]),
    ];
    let base =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/thesis-baseline.toml"))
            .unwrap();
    let mut v = Vec::new();
    for (section, key, vals) in keys {
        for val in vals {
            let base = base.clone();
            v.push(Case {
                name: format!("scenario [{section}] {key} = {val}"),
                mutate: Box::new(move |f: &Fixture| {
                    // Replace the key in its section, or add the section.
                    let header = format!("[{section}]");
                    let text = if let Some(at) = base.find(&header) {
                        let (a, b) = base.split_at(at + header.len());
                        let b: String = b
                            .lines()
                            .filter(|l| !l.trim_start().starts_with(&format!("{key} ")))
                            .collect::<Vec<_>>()
                            .join("\n");
                        format!("{a}\n{key} = {val}{b}\n")
                    } else {
                        format!("{base}\n{header}\n{key} = {val}\n")
                    };
                    f.write("scenario.toml", &text);
                }),
                args: ["simulate", "@scenario.toml", "--runs", "2"].map(String::from).to_vec(),
                expect: bad(&["scenario.toml", key]),
            });
        }
    }
    v
}

/// Flags of every subcommand.
fn flag_cases() -> Vec<Case> {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let scen = "data/scenarios/thesis-baseline.toml";
    let rows: Vec<(Vec<String>, Vec<&str>)> = vec![
        (s(&["simulate", scen, "--runs", "1"]), vec!["--runs", "at least 2"]),
        (s(&["simulate", scen, "--runs", "0"]), vec!["at least 2"]),
        (s(&["simulate", scen, "--runs", "100000000000000000"]), vec!["at most"]),
        (
            s(&["validate", "--monte-carlo", "--runs", "100000000000000000"]),
            vec!["--runs 100000000000000000", "at most"],
        ),
        (
            s(&["validate", "--monte-carlo", "--runs", "1"]),
            vec!["--runs 1", "at least 2"],
        ),
        (s(&["simulate", scen, "--runs", "-5"]), vec!["-5"]),
        (s(&["simulate", scen, "--runs", "abc"]), vec!["--runs"]),
        (
            s(&["simulate", scen, "--runs", "10", "--first-run", "18446744073709551610"]),
            vec!["--first-run"],
        ),
        (
            s(&["simulate", scen, "--runs", "10", "--threads", "0"]),
            vec!["--threads"],
        ),
        (
            s(&["simulate", scen, "--runs", "10", "--threads", "100000"]),
            vec!["--threads"],
        ),
        (s(&["simulate", scen, "--seed", "-1"]), vec!["-1"]),
        (s(&["simulate", "@nope.toml"]), vec!["nope.toml"]),
        (s(&["simulate", "@."]), vec!["directory"]),
        (
            s(&[
                "simulate",
                scen,
                "--runs",
                "10",
                "--save-runs",
                "@x.csv",
                "--trace",
                "@x.csv",
            ]),
            vec!["x.csv"],
        ),
        (s(&["simulate", "@session.toml", "--runs", "2"]), vec!["session.toml"]),
        (
            s(&["measure", "@session.toml", "--mc-draws", "100000000000000000"]),
            vec!["--mc-draws"],
        ),
        (
            s(&["measure", "@session.toml", "--exclude", "Izz"]),
            vec!["--exclude Izz", "SET:LINE"],
        ),
        (
            s(&["measure", "@session.toml", "--exclude", "Izz:abc"]),
            vec!["--exclude"],
        ),
        (
            s(&["measure", "@session.toml", "--exclude", "Izz:1"]),
            vec!["periods.csv:1:", "Izz:1"],
        ),
        (
            s(&["measure", "@session.toml", "--exclude", "Izz:2"]),
            vec!["periods.csv:2:"],
        ),
        (
            s(&["measure", "@session.toml", "--exclude", "Nope:75"]),
            vec!["periods.csv:75:"],
        ),
        (
            s(&["measure", "@session.toml", "--exclude", "Izz:100000"]),
            vec!["periods.csv:100000:"],
        ),
        (
            s(&["plan", "@session.toml", "--poi", "2e-6", "--exclude", "Izz:2"]),
            vec!["periods.csv:2:"],
        ),
        (s(&["measure", "@payload.toml"]), vec!["payload.toml"]),
        (s(&["measure", "@holes.csv"]), vec!["holes.csv"]),
        (
            s(&["balance", "@session.toml", "--payload", "@session.toml"]),
            vec!["session.toml"],
        ),
        (
            s(&[
                "balance",
                "@session.toml",
                "--payload",
                "@payload.toml",
                "--candidates",
                "0",
            ]),
            vec!["--candidates"],
        ),
        (
            s(&["balance", "@session.toml", "--payload", "@payload.toml", "--runs", "1"]),
            vec!["--runs"],
        ),
        (
            s(&["balance", "@session.toml", "--payload", "@nope.toml"]),
            vec!["nope.toml"],
        ),
        (
            s(&[
                "balance",
                "@session.toml",
                "--payload",
                "@payload.toml",
                "--installed",
                "@nope.csv",
            ]),
            vec!["nope.csv"],
        ),
        (
            s(&[
                "report",
                "@session.toml",
                "--payload",
                "@payload.toml",
                "--runs",
                "1",
                "--out",
                "@rep",
            ]),
            vec!["--runs"],
        ),
        (
            s(&[
                "report",
                "@session.toml",
                "--payload",
                "@payload.toml",
                "--runs",
                "5",
                "--candidates",
                "1",
                "--out",
                "@session.toml",
            ]),
            vec!["session.toml"],
        ),
        (
            s(&[
                "report",
                "@session.toml",
                "--payload",
                "@payload.toml",
                "--runs",
                "5",
                "--candidates",
                "1",
                "--out",
                "@.",
            ]),
            vec!["output directory"],
        ),
        (
            s(&[
                "report",
                "@session.toml",
                "--payload",
                "@payload.toml",
                "--exclude",
                "Izz:1",
            ]),
            vec!["periods.csv:1:"],
        ),
        (
            s(&[
                "verify",
                "@session.toml",
                "@nope.toml",
                "--payload",
                "@payload.toml",
                "--installed",
                "@installed.csv",
            ]),
            vec!["nope.toml"],
        ),
        (s(&["validate", "--integrator", "euler"]), vec!["euler"]),
        (s(&["bench", "--runs", "1"]), vec!["--runs"]),
        (s(&["enter", "@nope.toml"]), vec!["nope.toml"]),
        (s(&["template", "@session.toml"]), vec!["session.toml"]),
        (s(&["nosuchcommand"]), vec!["nosuchcommand"]),
        (s(&["measure"]), vec!["SESSION"]),
        (
            s(&["measure", "@session.toml", "--no-such-flag"]),
            vec!["--no-such-flag"],
        ),
    ];
    rows.into_iter()
        .enumerate()
        .map(|(i, (args, frags))| Case {
            name: format!("flags #{i}: {}", args.join(" ")),
            mutate: Box::new(|_f: &Fixture| {}),
            args,
            expect: bad(&frags),
        })
        .collect()
}

/// `verify BEFORE AFTER --payload … --installed sheet.csv` on the fixture.
fn verify_pair_args(before: &str, after: &str) -> Vec<String> {
    [
        "verify",
        before,
        after,
        "--payload",
        "@payload.toml",
        "--installed",
        "@sheet.csv",
    ]
    .map(String::from)
    .to_vec()
}

fn verify_args() -> Vec<String> {
    verify_pair_args("@session.toml", "@after-session.toml")
}

/// The example's installation as a filled-in sheet with `weighed` as the first row's
/// weighed mass (the rest at their catalogue masses).
fn sheet_with_first_weighed(f: &Fixture, weighed: &str) {
    let masses: BTreeMap<String, f64> = f
        .read("weights.csv")
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[0].to_string(), c[2].parse::<f64>().unwrap() * 1e3)
        })
        .collect();
    let mut out = String::from("hole,action,part,from_part,weighed_g,initials\n");
    for (i, l) in f.read("installed.csv").lines().skip(1).enumerate() {
        let (hole, part) = l.split_once(',').unwrap();
        let w = if i == 0 {
            weighed.to_string()
        } else {
            format!("{:.2}", masses[part])
        };
        out += &format!("{hole},add,{part},,{w},JH\n");
    }
    f.write("sheet.csv", &out);
}

/// The cases of the third hostile round (trust round 3): set names the reader changes,
/// unit slips in the hardware files, a zero timer u, weighed masses in the wrong unit,
/// separators of a European spreadsheet, absurd prior u, and what verify must say first.
fn round_three_cases() -> Vec<Case> {
    let mut v = Vec::new();
    for (name, val, frag) in [
        ("trailing space", "\"empty \"", "empty_set"),
        ("leading #", "\"#empty\"", "empty_set"),
        ("empty", "\"\"", "empty_set"),
    ] {
        v.push(Case {
            name: format!("set name with {name}"),
            mutate: replace(
                "session.toml",
                "empty_set = \"empty\"".into(),
                format!("empty_set = {val}"),
            ),
            args: measure_args(),
            expect: bad(&["session.toml", frag]),
        });
    }
    v.push(Case {
        name: "timer_u_s = 0".into(),
        mutate: replace("session.toml", "timer_u_s = 0.0003".into(), "timer_u_s = 0".into()),
        args: measure_args(),
        expect: bad(&["table.timer_u_s", "no timer is perfect"]),
    });
    v.push(Case {
        name: "weights.csv mass in grams".into(),
        mutate: replace(
            "weights.csv",
            "B-M6-06,brass,0.00145".into(),
            "B-M6-06,brass,1.45".into(),
        ),
        args: balance_args(),
        expect: bad(&["weights.csv:2", "grams"]),
    });
    v.push(Case {
        name: "holes.csv position in mm".into(),
        mutate: replace(
            "holes.csv",
            "U01,1,upper,0.085000,0.000000,0.035000".into(),
            "U01,1,upper,85.000,0.000000,35.000".into(),
        ),
        args: balance_args(),
        expect: bad(&["holes.csv:2", "millimetres"]),
    });
    v.push(Case {
        name: "holes.csv max_mass_kg in grams".into(),
        mutate: replace(
            "holes.csv",
            "U01,1,upper,0.085000,0.000000,0.035000,0.0100".into(),
            "U01,1,upper,0.085000,0.000000,0.035000,10".into(),
        ),
        args: balance_args(),
        expect: bad(&["holes.csv:2", "max_mass_kg"]),
    });
    for (name, file, from, to, frags) in [
        (
            "[targets] com_xy_m in mm",
            "payload.toml",
            "com_xy_m = 0.000127",
            "com_xy_m = 0.127",
            vec!["targets.com_xy_m", "millimetres"],
        ),
        (
            "[targets] poi_kg_m2 absurd",
            "payload.toml",
            "poi_kg_m2 = 2.0e-6",
            "poi_kg_m2 = 2.0",
            vec!["targets.poi_kg_m2", "kg·m²"],
        ),
        (
            "weights.csv length in metres",
            "weights.csv",
            "B-M6-06,brass,0.00145,0.00002,6,",
            "B-M6-06,brass,0.00145,0.00002,0.006,",
            vec!["weights.csv:2", "length_mm", "metres"],
        ),
    ] {
        v.push(Case {
            name: name.into(),
            mutate: replace(file, from.into(), to.into()),
            args: balance_args(),
            expect: bad(&frags),
        });
    }
    for (sep, word) in [(";", "semicolon"), ("\t", "tab")] {
        v.push(Case {
            name: format!("periods.csv separated by {word}"),
            mutate: Box::new(move |f: &Fixture| {
                let t = f.read("periods.csv").replace(',', sep);
                f.write("periods.csv", &t);
            }),
            args: measure_args(),
            expect: bad(&["periods.csv", word]),
        });
    }
    v.push(Case {
        name: "an orientation's through_m of 1e300".into(),
        mutate: Box::new(|f: &Fixture| {
            let t = f.read("session.toml");
            f.write(
                "session.toml",
                &t.replacen("through_m = [0, 0, 0]", "through_m = [1e300, 0, 0]", 1),
            );
        }),
        args: measure_args(),
        expect: bad(&["orientation[0].through_m"]),
    });
    v.push(Case {
        name: "periods.csv reading of 1e308 s".into(),
        mutate: replace("periods.csv", "Izz,3,1.6188".into(), "Izz,3,1e308".into()),
        args: measure_args(),
        expect: bad(&["periods.csv:", "period_s", "above 1000 s"]),
    });
    v.push(Case {
        name: "periods.csv is a FIFO".into(),
        mutate: Box::new(|f: &Fixture| {
            std::fs::remove_file(f.path("periods.csv")).unwrap();
            let ok = std::process::Command::new("mkfifo")
                .arg(f.path("periods.csv"))
                .status()
                .unwrap();
            assert!(ok.success());
        }),
        args: measure_args(),
        expect: bad(&["periods.csv", "FIFO"]),
    });
    for (from, to, key) in [
        ("moi_u_rel = 0.02", "moi_u_rel = 1e300", "prior.moi_u_rel"),
        ("poi_u_kg_m2 = 3e-6", "poi_u_kg_m2 = 1e300", "prior.poi_u_kg_m2"),
        (
            "inertia_kg_m2 = [0.010601, 0.010601, 0.013255, 0.000013, -0.000026, 0.000055]",
            "inertia_kg_m2 = [0.010601, 0.010601, 0.013255]",
            "inertia_kg_m2",
        ),
    ] {
        v.push(Case {
            name: format!("prior {to}"),
            mutate: replace("session-cad.toml", from.into(), to.into()),
            args: ["measure", "@session-cad.toml", "--mc-draws", "0"]
                .map(String::from)
                .to_vec(),
            expect: bad(&["session-cad.toml", key]),
        });
    }
    v.push(Case {
        name: "payload scale_u_g = 0".into(),
        mutate: replace(
            "payload.toml",
            "[payload]\n".into(),
            "[payload]\nscale_u_g = 0\n".into(),
        ),
        args: balance_args(),
        expect: bad(&["payload.scale_u_g", "no scale is perfect"]),
    });
    v.push(Case {
        name: "payload scale_u_g in mg".into(),
        mutate: replace(
            "payload.toml",
            "[payload]\n".into(),
            "[payload]\nscale_u_g = 5\n".into(),
        ),
        args: balance_args(),
        expect: bad(&["payload.scale_u_g", "milligrams"]),
    });
    for (name, weighed, frags) in [
        ("in kilograms", "0.00305", vec!["sheet.csv:2", "kilograms"]),
        ("in milligrams", "3050", vec!["sheet.csv:2", "milligrams"]),
        ("not a number", "abc", vec!["sheet.csv:2", "weighed_g"]),
        ("zero", "0", vec!["sheet.csv:2", "weighed_g"]),
    ] {
        v.push(Case {
            name: format!("weighed_g {name}"),
            mutate: Box::new(move |f: &Fixture| sheet_with_first_weighed(f, weighed)),
            args: verify_args(),
            expect: bad(&frags),
        });
    }
    for (name, sheet, frags) in [
        (
            "a remove of a part the hole did not hold",
            "hole,action,part,from_part,weighed_g\nL02,add,W-M6-06,,3.05\nU20,remove,,W-M6-16,8.15\n",
            vec!["sheet.csv", "line 3", "U20 held nothing"],
        ),
        (
            "a keep row with a bad weighed mass",
            "hole,action,part,weighed_g\nL02,add,W-M6-06,3.05\nU01,keep,B-M6-06,abc\n",
            vec!["sheet.csv:3", "weighed_g"],
        ),
        (
            "a weighed mass column in kg",
            "hole,part,weighed_kg\nL02,W-M6-06,0.00305\n",
            vec!["sheet.csv:1", "weighed_kg", "weighed_g"],
        ),
    ] {
        v.push(Case {
            name: format!("verify {name}"),
            mutate: Box::new(move |f: &Fixture| f.write("sheet.csv", sheet)),
            args: verify_args(),
            expect: bad(&frags),
        });
    }
    v.push(Case {
        name: "verify a header-only sheet".into(),
        mutate: Box::new(|f: &Fixture| f.write("sheet.csv", "hole,part\n")),
        args: verify_args(),
        expect: bad(&["sheet.csv", "changes no hole"]),
    });
    for (name, before, after, frag) in [
        (
            "the same session twice",
            "@session.toml",
            "@session.toml",
            "same measurement",
        ),
        (
            "swapped sessions",
            "@after-session.toml",
            "@session.toml",
            "look swapped",
        ),
    ] {
        v.push(Case {
            name: format!("verify {name}"),
            mutate: Box::new(|f: &Fixture| f.write("sheet.csv", &f.read("installed.csv"))),
            args: verify_pair_args(before, after),
            expect: bad(&[frag]),
        });
    }
    v.push(Case {
        name: "verify a session with CoM u = 0".into(),
        mutate: Box::new(|f: &Fixture| {
            f.write("sheet.csv", &f.read("installed.csv"));
            let t = f.read("after-session.toml");
            let u = t.lines().find(|l| l.starts_with("u_m = ")).unwrap().to_string();
            f.write("after-session.toml", &t.replacen(&u, "u_m = [0, 0, 0]", 1));
        }),
        args: verify_args(),
        expect: bad(&["after-session.toml", "com.u_m"]),
    });
    v.push(Case {
        name: "plan --design --budget-readings 2^64-1".into(),
        mutate: Box::new(|_: &Fixture| {}),
        args: [
            "plan",
            "@session.toml",
            "--design",
            "--budget-readings",
            "18446744073709551615",
        ]
        .map(String::from)
        .to_vec(),
        expect: bad(&["--budget-readings", "at most"]),
    });
    v
}

#[test]
fn hostile_round_three() {
    run_all(round_three_cases());
}

/// With `--json`, an error is one JSON document on stdout, with the file and line.
#[test]
fn json_errors_are_one_document_naming_file_and_line() {
    let f = Fixture::example();
    f.replace("periods.csv", "Izz,3,1.6188", "Izz,3,abc");
    let line = f.read("periods.csv").lines().position(|l| l.contains("abc")).unwrap() + 1;
    let out = spinbal().args(["measure", &f.session(), "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document on stdout");
    assert!(j["error"]["message"].as_str().unwrap().contains("abc"));
    assert!(j["error"]["file"].as_str().unwrap().ends_with("periods.csv"));
    assert_eq!(j["error"]["line"].as_u64(), Some(line as u64));
    assert!(j["error"]["key"].is_null());
    // A key error names the key; a usage error is a document too.
    f.replace("session.toml", "u_kg = 0.0005", "u_kg = -1");
    let out = spinbal().args(["measure", &f.session(), "--json"]).output().unwrap();
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["error"]["key"], "mass.u_kg");
    let out = spinbal()
        .args(["simulate", "--json", "--runs", "x", "y.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(j["error"]["message"].is_string());
}

/// `measure | head -1`: a closed pipe is a quiet exit 0, never a panic.
#[test]
fn a_closed_pipe_is_not_a_panic() {
    let bin = assert_cmd::cargo::cargo_bin("spinbal");
    for cmd in [
        "measure data/example/session.toml --mc-draws 0",
        "validate",
        "measure data/example/session.toml --json --mc-draws 0",
    ] {
        let o = std::process::Command::new("bash")
            .arg("-c")
            .arg(format!(
                // The reader exits before the first write: every write meets EPIPE.
                "{{ sleep 0.3; {} {cmd}; }} | true; echo \"${{PIPESTATUS[0]}}\"",
                bin.display()
            ))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{cmd}: {err}");
        // The closed pipe is a quiet exit 0, not 101 (panic) or 141 (SIGPIPE).
        assert_eq!(
            String::from_utf8_lossy(&o.stdout).trim(),
            "0",
            "{cmd}: exit status; stderr {err}"
        );
    }
}

#[test]
fn hostile_session_keys() {
    run_all(key_cases(session_keys(), measure_args));
}

#[test]
fn hostile_payload_keys_and_sections() {
    let mut v = key_cases(payload_keys(), balance_args);
    v.extend(payload_section_cases());
    run_all(v);
}

#[test]
fn hostile_csv_cells() {
    run_all(csv_cell_cases());
}

#[test]
fn hostile_layouts_and_files() {
    let mut v = layout_cases();
    v.extend(file_cases());
    v.extend(installed_cases());
    run_all(v);
}

#[test]
fn hostile_scenarios_and_flags() {
    let mut v = scenario_cases();
    v.extend(flag_cases());
    run_all(v);
}

/// The catalogue is as large as docs/errors.md says (≥ 400 cases).
#[test]
fn catalogue_size() {
    let n = key_cases(session_keys(), measure_args).len()
        + key_cases(payload_keys(), balance_args).len()
        + payload_section_cases().len()
        + csv_cell_cases().len()
        + layout_cases().len()
        + file_cases().len()
        + installed_cases().len()
        + scenario_cases().len()
        + flag_cases().len()
        + round_three_cases().len();
    eprintln!("hostile catalogue: {n} cases");
    assert!(n >= 400, "{n}");
}

/// Every `--json` error locates itself: the file it is about, or the flag (the cases the
/// hostile round found with a null `file`, and one of each error kind besides). Errors
/// that name neither a file nor a flag are located at the command's main input.
#[test]
fn every_json_error_locates_itself() {
    let f = Fixture::example();
    let scen = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/thesis-baseline.toml");
    let scen = scen.to_str().unwrap();
    let dir = f.dir.path().to_str().unwrap().to_string();
    let p = |n: &str| format!("{dir}/{n}");
    std::fs::create_dir(f.path("t")).unwrap();
    assert_eq!(
        spinbal().args(["template", &p("t")]).output().unwrap().status.code(),
        Some(0)
    );
    f.write("empty.csv", "hole,part\n");
    // (args, the file the error must name (suffix) or the key it must name)
    let cases: Vec<(Vec<String>, &str, Option<&str>)> = vec![
        (vec!["template".into(), p("t")], "t/session.toml", None),
        (
            vec![
                "plan".into(),
                p("session.toml"),
                "--design".into(),
                "--budget-readings".into(),
                "99999999999".into(),
            ],
            "session.toml",
            Some("--budget-readings"),
        ),
        (
            vec![
                "simulate".into(),
                scen.into(),
                "--runs".into(),
                "10".into(),
                "--save-runs".into(),
                p("holes.csv/x.csv"),
            ],
            "holes.csv/x.csv",
            None,
        ),
        (
            vec![
                "simulate".into(),
                scen.into(),
                "--runs".into(),
                "10".into(),
                "--plot".into(),
                p("holes.csv/p.svg"),
            ],
            "holes.csv/p.svg",
            None,
        ),
        (
            vec![
                "verify".into(),
                p("session.toml"),
                p("after-session.toml"),
                "--payload".into(),
                p("payload.toml"),
                "--installed".into(),
                p("empty.csv"),
            ],
            "empty.csv",
            None,
        ),
        (
            vec![
                "balance".into(),
                p("session.toml"),
                "--payload".into(),
                p("payload.toml"),
                "--candidates".into(),
                "0".into(),
            ],
            "",
            Some("--candidates"),
        ),
        (
            vec!["simulate".into(), scen.into(), "--runs".into(), "x".into()],
            "",
            Some("--runs"),
        ),
        (
            vec!["validate".into(), "--monte-carlo".into(), "--runs".into(), "1".into()],
            "",
            Some("--runs"),
        ),
        (
            vec!["measure".into(), p("session.toml"), "--exclude".into(), "foo".into()],
            "",
            Some("--exclude"),
        ),
        (
            vec!["measure".into(), p("session.toml"), "--kernel".into(), "avx9".into()],
            "",
            Some("--kernel"),
        ),
        (vec!["lab".into(), "frob".into()], "", Some("frob")),
        (vec!["measure".into()], "", Some("<SESSION>")),
        (vec!["balance".into(), p("session.toml")], "", Some("--payload")),
        // A negative count is the flag's invalid value, not an unknown argument `-1`.
        (
            vec!["measure".into(), p("session.toml"), "--mc-draws".into(), "-1".into()],
            "",
            Some("--mc-draws"),
        ),
        (
            vec![
                "report".into(),
                p("session.toml"),
                "--payload".into(),
                p("payload.toml"),
                "--out".into(),
                p("r"),
                "--runs".into(),
                "1".into(),
            ],
            "",
            Some("--runs"),
        ),
    ];
    for (args, file, key) in cases {
        let out = spinbal().args(&args).arg("--json").output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
        let e = &j["error"];
        if !file.is_empty() {
            assert!(e["file"].as_str().is_some_and(|f| f.ends_with(file)), "{args:?}: {e}");
        }
        if let Some(k) = key {
            assert_eq!(e["key"], k, "{args:?}: {e}");
        }
        assert!(e["file"].is_string() || e["key"].is_string(), "{args:?}: {e}");
    }
}
