//! The third hostile round (trust round 3).

use super::*;

/// The cases of the third hostile round (trust round 3): set names the reader changes,
/// unit slips in the hardware files, a zero timer u, weighed masses in the wrong unit,
/// separators of a European spreadsheet, absurd prior u, and what verify must say first.
pub(super) fn round_three_cases() -> Vec<Case> {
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
            vec!["sheet.csv:3:", "U20 held nothing"],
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
