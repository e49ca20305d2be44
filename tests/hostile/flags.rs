//! Flag cases of every subcommand, and the verify commands the later rounds use.

use super::*;

/// Flags of every subcommand.
pub(super) fn flag_cases() -> Vec<Case> {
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
pub(super) fn verify_pair_args(before: &str, after: &str) -> Vec<String> {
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

pub(super) fn verify_args() -> Vec<String> {
    verify_pair_args("@session.toml", "@after-session.toml")
}

/// The example's installation as a filled-in sheet with `weighed` as the first row's
/// weighed mass (the rest at their catalogue masses).
pub(super) fn sheet_with_first_weighed(f: &Fixture, weighed: &str) {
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

/// `bench --search` times the search alone: the kernel's flags are refused beside it.
#[test]
fn bench_search_refuses_the_kernel_flags() {
    for flag in [
        &["--runs", "10"][..],
        &["--repeat", "2"],
        &["--threads", "1"],
        &["--no-workflow"],
    ] {
        let mut args = vec!["bench", "--search"];
        args.extend_from_slice(flag);
        let r = crate::util::run(&args);
        assert_eq!(r.code, 2, "{flag:?}: {}", r.stderr);
        assert!(r.stderr.contains("cannot be used with"), "{flag:?}: {}", r.stderr);
    }
}
