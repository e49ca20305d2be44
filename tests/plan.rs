//! `spinbal plan`: `--exclude` as in `measure`, a bad one is an error, and excluding
//! readings of one set does not skew the advice for every set.

use crate::util::{Fixture, assert_bad_input, json, run};

/// Repeats per set for a POI target of 2e-6 kg·m², on the example without its axis
/// alignment (at 0.1° the alignment floor of Pxz and Pyz, which no repeat reduces, is
/// above that target).
fn poi_repeats(extra: &[&str]) -> Vec<u64> {
    let f = Fixture::example();
    f.write(
        "session.toml",
        &f.read("session.toml").replace("axis_u_deg = 0.1\n", ""),
    );
    let session = f.session();
    let mut args = vec!["plan", session.as_str(), "--poi", "2e-6", "--json"];
    args.extend_from_slice(extra);
    let r = run(&args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    json(&r)["plan"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["repeats_per_set"].as_u64().unwrap())
        .collect()
}

#[test]
fn plan_accepts_exclude_and_one_sets_count_does_not_scale_all() {
    let all = poi_repeats(&[]);
    let five_fewer = poi_repeats(&[
        "--exclude",
        "empty:2",
        "--exclude",
        "empty:3",
        "--exclude",
        "empty:4",
        "--exclude",
        "empty:5",
        "--exclude",
        "empty:6",
    ]);
    for (a, b) in all.iter().zip(&five_fewer) {
        let r = *b as f64 / *a as f64;
        assert!((0.8..1.5).contains(&r), "{all:?} → {five_fewer:?}");
    }
}

#[test]
fn a_bad_exclude_is_an_error() {
    assert_bad_input(
        &run(&["plan", "data/example/session.toml", "--poi", "2e-6", "--exclude", "Izz"]),
        &["--exclude Izz: expected SET:LINE"],
    );
    assert_bad_input(
        &run(&[
            "plan",
            "data/example/session.toml",
            "--poi",
            "2e-6",
            "--exclude",
            "Izz:2",
        ]),
        &[
            "periods.csv:2:",
            "exclude Izz:2: that line holds no reading of that set",
        ],
    );
    assert_bad_input(
        &run(&["measure", "data/example/session.toml", "--exclude", "Nope:75"]),
        &["exclude Nope:75"],
    );
}
