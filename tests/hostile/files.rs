//! File cases: bad CSV cells, layouts (line endings, BOM, blank and comment lines,
//! reordered columns), header and whole-file problems, installed sheets, scenarios.

use super::*;

/// Bad cells in a CSV row: `(file, header column, editor line, bad values)`.
pub(super) fn csv_cell_cases() -> Vec<Case> {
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
pub(super) fn layout_cases() -> Vec<Case> {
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
pub(super) fn editor_line_of_row6(layout: &str) -> u64 {
    match layout {
        "blank lines" => 12,
        "comment lines" => 8,
        _ => 6,
    }
}

/// Header problems and whole-file problems.
pub(super) fn file_cases() -> Vec<Case> {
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
pub(super) fn installed_cases() -> Vec<Case> {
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
            "material of another part",
            "hole,part,material,mass_g\nL02,W-M6-06,brass,3.05\n",
            vec![
                "installed.csv:2:",
                "material = \"brass\" but part W-M6-06 is tungsten",
                "another part?",
            ],
        ),
        (
            "mass of another part",
            "hole,part,material,mass_g\nL02,W-M6-06,tungsten,1.45\n",
            vec!["installed.csv:2:", "mass_g = 1.45 but part W-M6-06 is 3.05 g"],
        ),
        (
            "empty part",
            "hole,part\nL02,\n",
            vec!["installed.csv:2:", "`part` is empty"],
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
pub(super) fn scenario_cases() -> Vec<Case> {
    let keys: Vec<(&str, &str, Vec<&str>)> = vec![
        ("body", "ixx", vec!["-1", "0", "nan", "\"x\""]),
        ("body", "mass_kg", vec!["-1", "0", "inf", "1e300", "3400"]),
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
