//! Key cases: every key of the session and payload files with bad values.

use super::*;

pub(super) fn session_keys() -> KeyGrid {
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

pub(super) fn payload_keys() -> KeyGrid {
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
pub(super) fn semantic(key: &str, val: &str) -> Option<&'static str> {
    match (key, val) {
        ("empty_set", "\"Ixx\"") | ("loaded_set", "\"empty\"") => Some("calibration"),
        ("tare_set", "\"Ixx\"") => Some("tare set"),
        ("inertia_u_kg_m2", "1e300") => Some("is more than 10 % of its value"),
        _ => None,
    }
}

pub(super) fn key_cases(grid: KeyGrid, args: fn() -> Vec<String>) -> Vec<Case> {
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
pub(super) fn payload_section_cases() -> Vec<Case> {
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
