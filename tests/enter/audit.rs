//! What `enter` refuses or confirms before it records (out of range, a ten-times typo)
//! and the audit trail of `undo` and `correct` that `measure` honours.

use super::*;

#[test]
fn out_of_range_is_refused_and_never_recorded() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("s");
    filled_template(&dir);
    let out = crate::util::run_stdin(
        &["enter", dir.join("session.toml").to_str().unwrap()],
        "7.313\ny\nQUIT\n",
    );
    let stdout = out.stdout.clone();
    assert!(
        stdout.contains("not recorded: 7.313 s is outside the session's plausible range [0.3, 3] s"),
        "{stdout}"
    );
    assert!(
        stdout.contains("not recorded: \"y\" is neither a period nor a command (type `help`)"),
        "{stdout}"
    );
    assert_eq!(rows(&dir.join("periods.csv")).len(), 0);
}

#[test]
fn a_ten_times_typo_is_recorded_only_after_an_explicit_yes() {
    // Ixx: 5 readings on file; Iyy not started (its first reading is checked against
    // the other orientations and the tare).
    let mut ixx = 0;
    let f = audited_example(|l| {
        if l.starts_with("Ixx,") {
            ixx += 1;
            return ixx <= 5;
        }
        !l.starts_with("Iyy,")
    });
    let mut d = Driver::start(&["enter", &f.session()]);
    assert!(d.prompt().contains("Ixx reading 6/10"));
    let q = d.answer("16.238");
    assert!(
        q.contains("16.238 s is") && q.contains("σ from this set's median 1.623"),
        "{q}"
    );
    assert!(q.ends_with("record anyway? [y/N]: "), "{q}");
    // A reading typed at the question is named and the question asked again.
    let again = d.answer("1.6236");
    assert!(
        again.contains("\"1.6236\" is not an answer") && again.ends_with("record anyway? [y/N]: "),
        "{again}"
    );
    assert!(d.answer("n").contains("not recorded."));
    d.answer("16.238");
    assert!(d.answer("").contains("not recorded."), "Enter alone means no");
    d.answer("16.238");
    assert!(d.answer("Y").contains("saved. n = 6"));
    // Withdraw it again and finish the set.
    let u = d.answer("UNDO");
    assert!(u.contains("withdrew \"Ixx\" reading 6 (repeat 6, 16.238 s)"), "{u}");
    for v in ["1.6236", "1.6233", "1.6240", "1.6237"] {
        d.answer(v);
    }
    let last = d.answer("1.6235");
    assert!(last.contains("== set \"Iyy\""), "{last}");
    // First reading of a set: compared with the other orientations and the tare.
    let q = d.answer("16.215");
    assert!(
        q.contains("a factor 10.0 from the other orientations' median period"),
        "{q}"
    );
    d.answer("no");
    let q = d.answer("0.16215");
    assert!(q.contains("not longer than the empty table's period"), "{q}");
    d.answer("n");
    let (code, out, _) = d.finish();
    assert_eq!(code, 0);
    assert!(out.contains("incomplete: Iyy 0/10"), "{out}");
    let t = f.read("periods.csv");
    assert!(!t.contains("16.215") && !t.contains("0.16215"));
    assert_eq!(
        t.lines().filter(|l| l.contains("16.238")).count(),
        1,
        "recorded once, after the yes"
    );
}

#[test]
fn undo_and_correct_leave_an_audit_trail_that_measure_honours() {
    let f = audited_example(|l| !l.starts_with("Ixx,") && !l.starts_with("Iyy,"));
    let ixx = example_readings("Ixx");
    let mut d = Driver::start(&["enter", &f.session(), "--operator", "A. Tech"]);
    d.prompt();
    d.answer(&ixx[0]);
    d.answer(&ixx[1]);
    // A slip of the finger: 1.6334 for 1.6234, confirmed by mistake.
    let q = d.answer("1.6334");
    assert!(q.contains("record anyway?"), "{q}");
    d.answer("y");
    let c = d.answer("correct 3 1.6234");
    assert!(
        c.contains("corrected \"Ixx\" reading 3 (repeat 3): 1.6334 s → 1.6234 s") && c.contains("saved. n = 3"),
        "{c}"
    );
    for v in &ixx[3..] {
        d.answer(v);
    }
    // The set is complete and the prompt has moved on to Iyy; `undo` withdraws Ixx's
    // last reading, and the prompt goes back to Ixx for it.
    let u = d.answer("undo");
    assert!(
        u.contains("withdrew \"Ixx\" reading 10 (repeat 11") && u.contains("Ixx reading 10/10"),
        "{u}"
    );
    let back = d.answer(&ixx[9]);
    assert!(back.contains("Iyy reading 1/10"), "{back}");
    let mut out = String::new();
    for v in example_readings("Iyy") {
        out = d.answer(&v);
        while out.ends_with("[y/N]: ") {
            out = d.answer("y");
        }
    }
    assert!(out.contains("all sets complete"), "{out}");
    assert_eq!(d.finish().0, 0);
    let t = f.read("periods.csv");
    assert!(t.contains("\nIxx,3,1.6334,recorded after a warning:"), "{t}");
    assert!(t.contains(",3,correct 3 1.6234,A. Tech,20"), "{t}");
    assert!(t.contains("\nIxx,12,,withdrawn,11,undo,A. Tech,20"), "{t}");
    // `measure` uses exactly the example's ten Ixx readings.
    let r = run(&["measure", &f.session(), "--json", "--mc-draws", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let base = run(&["measure", "data/example/session.toml", "--json", "--mc-draws", "0"]);
    let pick = |r: &crate::util::Run| {
        json(r)["sets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == "Ixx")
            .unwrap()
            .clone()
    };
    let (a, b) = (pick(&r), pick(&base));
    assert_eq!(a["n"], 10);
    let close = |x: &serde_json::Value, y: &serde_json::Value| {
        let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
        (x - y).abs() <= 1e-12 * y.abs().max(1e-12)
    };
    assert!(close(&a["mean_s"], &b["mean_s"]), "{a} vs {b}");
    for i in 0..6 {
        let (x, y) = (&json(&r)["inertia"]["value"][i], &json(&base)["inertia"]["value"][i]);
        assert!(close(x, y), "element {i}: {x} vs {y}");
    }
}

#[test]
fn undo_needs_the_audit_columns() {
    let f = Fixture::example();
    f.filter_periods(|l| !l.starts_with("Ayz,"));
    let out = crate::util::run_stdin(&["enter", &f.session()], "1.7221\nundo\nquit\n");
    let stdout = out.stdout.clone();
    assert!(
        stdout.contains("not possible:") && stdout.contains("need `repeat` and `supersedes` columns"),
        "{stdout}"
    );
}

/// `correct N` changes the reading the prompt called reading N, after an `undo` and a
/// `correct` have added rows (repeat numbers no longer match reading numbers); driven
/// through a pseudo-terminal as at the bench.
#[test]
fn correct_n_names_the_reading_the_prompt_showed() {
    if Command::new("script").arg("--version").output().is_err() {
        crate::util::skipped(
            "pseudo-terminal test",
            "no `script` (util-linux) to make a pseudo-terminal",
        );
        return;
    }
    let f = audited_example(|l| !l.starts_with("Ixx,"));
    let cmd = format!("{} enter {}", bin().display(), f.session());
    let mut c = Command::new("script");
    c.args(["-q", "-e", "-c", &cmd, "/dev/null"]);
    let mut t = Driver::spawn(c);
    assert!(t.prompt().contains("Ixx reading 1/10"));
    for v in ["1.6238", "1.6236", "1.6233", "1.6240"] {
        t.answer(v);
    }
    // Reading 5 typed wrong, withdrawn, typed again (repeat 6).
    if t.answer("1.6299").ends_with("[y/N]: ") {
        t.answer("y");
    }
    assert!(t.answer("undo").contains("withdrew \"Ixx\" reading 5 (repeat 5"));
    let p = t.answer("1.6237");
    assert!(p.contains("Ixx reading 6/10"), "{p}");
    // Reading 2 corrected (repeat 7 supersedes repeat 2): still reading 2.
    let c2 = t.answer("correct 2 1.6235");
    assert!(
        c2.contains("corrected \"Ixx\" reading 2 (repeat 2): 1.6236 s → 1.6235 s"),
        "{c2}"
    );
    let p = t.answer("1.6239");
    assert!(p.contains("Ixx reading 7/10"), "{p}");
    // The prompt called 1.6237 reading 5: `correct 5` changes it, not repeat 5.
    let c5 = t.answer("correct 5 1.6236");
    assert!(
        c5.contains("corrected \"Ixx\" reading 5 (repeat 7): 1.6237 s → 1.6236 s"),
        "{c5}"
    );
    let c6 = t.answer("CORRECT 6 1.6238");
    assert!(
        c6.contains("corrected \"Ixx\" reading 6 (repeat 9): 1.6239 s → 1.6238 s"),
        "{c6}"
    );
    assert!(t.answer("correct 9 1.6").contains("no such reading in use"));
    t.send("quit");
    assert_eq!(t.finish().0, 0);
    let log = spinbal::measure::log::PeriodLog::open(&f.path("periods.csv"), "x")
        .unwrap()
        .0;
    let values: Vec<&str> = log.readings("Ixx").iter().map(|r| r.period_text.as_str()).collect();
    assert_eq!(values, ["1.6238", "1.6235", "1.6233", "1.6240", "1.6236", "1.6238"]);
}

/// `correct` to the digits a reading already has writes nothing; a semicolon periods
/// file is named as such, as `measure` names it.
#[test]
fn a_correction_to_the_same_value_and_a_semicolon_file_are_named() {
    let f = audited_example(|l| !l.starts_with("Ayz,"));
    let before = f.read("periods.csv");
    let out = crate::util::run_stdin(&["enter", &f.session()], "1.7221\ncorrect 1 1.7221\nquit\n");
    let stdout = out.stdout.clone();
    assert!(
        stdout.contains("nothing to correct: \"Ayz\" reading 1 is 1.7221 s already"),
        "{stdout}"
    );
    let after = f.read("periods.csv");
    assert_eq!(
        after.lines().count(),
        before.lines().count() + 1,
        "only the reading itself"
    );
    f.write("periods.csv", &after.replace(',', ";"));
    let out = crate::util::run_stdin(&["enter", &f.session()], "quit\n");
    let stderr = out.stderr.clone();
    assert!(
        stderr.contains("the header is separated by semicolons (;), not commas"),
        "{stderr}"
    );
}
