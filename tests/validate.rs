use crate::util::{json, run};

#[test]
fn validate_json_names_every_case_and_all_pass() {
    let r = run(&["validate", "--json", "--quiet"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = json(&r);
    let cases = v["cases"].as_array().expect("cases");
    let names: Vec<&str> = cases.iter().map(|c| c["name"].as_str().unwrap()).collect();
    for n in spinbal::validation::CASE_NAMES {
        assert!(names.contains(&n), "missing case {n}");
    }
    for c in cases {
        for k in ["name", "value", "thesis", "unit", "pass"] {
            assert!(c.get(k).is_some(), "case lacks {k}: {c}");
        }
        assert_eq!(c["pass"], true, "{c}");
    }
}
