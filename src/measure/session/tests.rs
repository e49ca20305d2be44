use super::*;

fn example() -> Session {
    Session::load(Path::new("data/example/session.toml"), &LoadOptions::default()).unwrap()
}

#[test]
fn example_session_loads() {
    let s = example();
    assert_eq!(s.orientations.len(), 6);
    assert_eq!(s.fixtures.len(), 3);
    assert_eq!(s.sets.len(), 11);
    assert_eq!(s.sets["Ixx"].n, 10);
    assert!(matches!(s.stiffness, Stiffness::Calibrated { .. }));
}

#[test]
fn number_messages_explain_common_mistakes() {
    assert!(
        parse_number("1,6021", "period_s")
            .unwrap_err()
            .contains("decimal comma")
    );
    assert!(parse_number("1.6 s", "period_s").unwrap_err().contains("units"));
    assert!(parse_number("NaN", "period_s").unwrap_err().contains("not finite"));
    assert!(parse_number("", "period_s").unwrap_err().contains("empty"));
    assert_eq!(parse_number(" 1.25 ", "p").unwrap(), 1.25);
}

/// Every cited line is the editor's, whatever the line ending, with blank and
/// comment lines before a row, with and without a final newline.
#[test]
fn csv_lines_are_the_editors_for_every_line_ending() {
    let d = tempfile::tempdir().unwrap();
    for nl in ["\n", "\r\n", "\r"] {
        for final_nl in [true, false] {
            let lines = [
                "set,period_s",
                "# a comment",
                "",
                "A,1.0",
                "",
                "# two",
                "B,2.0",
                "C,3.0",
            ];
            let mut t = lines.join(nl);
            if final_nl {
                t.push_str(nl);
            }
            let p = d.path().join("p.csv");
            std::fs::write(&p, &t).unwrap();
            let (_, rows) = read_csv(&p).unwrap();
            let got: Vec<(u64, &str)> = rows.iter().map(|(l, r)| (*l, r[0].as_str())).collect();
            assert_eq!(
                got,
                vec![(4, "A"), (7, "B"), (8, "C")],
                "{nl:?} final newline {final_nl}"
            );
        }
    }
}

/// The example session with its periods CSV replaced by `periods`.
fn with_periods(periods: &str) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    std::fs::copy("data/example/session.toml", d.path().join("session.toml")).unwrap();
    std::fs::write(d.path().join("periods.csv"), periods).unwrap();
    let p = d.path().join("session.toml");
    (d, p)
}

/// The example periods with audit columns `note,supersedes,typed,operator` added.
fn audited_example() -> String {
    let t = std::fs::read_to_string("data/example/periods.csv").unwrap();
    let mut out = String::from("set,repeat,period_s,note,supersedes,typed,operator\n");
    for l in t.lines().skip(1) {
        out.push_str(&format!("{l},,,,\n"));
    }
    out
}

#[test]
fn corrections_and_withdrawals_supersede_earlier_rows() {
    let base = example();
    let mut t = audited_example();
    // Ixx repeat 3 corrected to 1.7000 (far off, so the effect is visible), Ixx
    // repeat 4 withdrawn.
    t.push_str("Ixx,11,1.7000,typo,3,correct 3 1.7000,A. Tech\nIxx,12,,withdrawn,4,undo,A. Tech\n");
    let (_d, p) = with_periods(&t);
    let s = Session::load(&p, &LoadOptions::default()).unwrap();
    let ixx = &s.readings["Ixx"];
    assert_eq!(ixx.len(), 9, "10 − 1 withdrawn (the correction replaces its row)");
    let old: Vec<f64> = base.readings["Ixx"].iter().map(|r| r.period_s).collect();
    let mut expect: Vec<f64> = old
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != 2 && *i != 3)
        .map(|(_, v)| *v)
        .collect();
    expect.push(1.7);
    let got: Vec<f64> = ixx.iter().map(|r| r.period_s).collect();
    assert_eq!(got, expect);
    // A superseded line cannot be excluded (it is not used anyway).
    let line3 = base.readings["Ixx"][2].line;
    let e = Session::load(
        &p,
        &LoadOptions {
            exclude: vec![("Ixx".into(), line3)],
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("superseded"), "{e}");
}

#[test]
fn bad_supersedes_and_bad_exclude_are_errors() {
    let mut t = audited_example();
    t.push_str("Ixx,11,1.6,,99,,\n");
    let (_d, p) = with_periods(&t);
    let e = Session::load(&p, &LoadOptions::default()).unwrap_err().to_string();
    assert!(
        e.contains(":112:") && e.contains("no earlier row of set \"Ixx\" has repeat 99"),
        "{e}"
    );
    let mut t = audited_example();
    t.push_str("Ixx,11,1.6,,3,,\nIxx,12,1.6,,3,,\n");
    let (_d, p) = with_periods(&t);
    let e = Session::load(&p, &LoadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("already superseded on line 112"), "{e}");
    let e = Session::load(
        Path::new("data/example/session.toml"),
        &LoadOptions {
            exclude: vec![("Ixx".into(), 2)],
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("exclude Ixx:2: that line holds no reading of that set"),
        "{e}"
    );
}

#[test]
fn exclude_syntax() {
    assert_eq!(parse_exclude("Ixx:12"), Some(("Ixx".into(), 12)));
    assert_eq!(parse_exclude("tare:45deg:3"), Some(("tare:45deg".into(), 3)));
    assert_eq!(parse_exclude("Ixx"), None);
}

#[test]
fn axes_in_words_for_the_technician() {
    use super::entry_plan::axis_words;
    // As a session types a 45° axis (ten digits), not the exact constant.
    let h: f64 = "0.7071067812".parse().unwrap();
    assert_eq!(axis_words([1.0, 0.0, 0.0]), "along +x");
    assert_eq!(axis_words([0.0, 0.0, -2.0]), "along −z");
    assert_eq!(axis_words([h, 0.0, h]), "45° between +x and +z");
    assert_eq!(axis_words([0.0, h, -h]), "45° between +y and −z");
    assert_eq!(axis_words([0.6, 0.8, 0.0]), "along (0.600, 0.800, 0.000)");
}
