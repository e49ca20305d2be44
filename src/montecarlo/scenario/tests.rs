use super::*;

const MINIMAL: &str = "[body]\nixx = 0.0106\niyy = 0.0106\nizz = 0.0133\n";

#[test]
fn builtin_scenarios_parse() {
    for (n, _) in BUILTIN {
        let s = builtin(n).unwrap();
        assert_eq!(s.name, n);
    }
}

#[test]
fn minimal_scenario_takes_thesis_defaults() {
    let s = Scenario::from_toml(MINIMAL, Path::new("s.toml")).unwrap();
    assert_eq!(s.simulation.dt_s, 0.001);
    assert_eq!(s.dispersion.rates.tipoff_deg_s, 60.0);
    assert_eq!(s.poi_error(), 90.55);
    assert_eq!(s.requirements.level, Level::P997Lognormal);
}

#[test]
fn unknown_key_is_named() {
    let e = Scenario::from_toml(&format!("{MINIMAL}bogus_key = 1\n"), Path::new("s.toml")).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("s.toml") && msg.contains("bogus_key"), "{msg}");
}

#[test]
fn bad_values_are_named() {
    let e = Scenario::from_toml(&format!("{MINIMAL}[simulation]\ndt_s = -1\n"), Path::new("s.toml")).unwrap_err();
    assert!(e.to_string().contains("simulation.dt_s"), "{e}");
    let e = Scenario::from_toml(
        &format!("{MINIMAL}[dispersion.mass_properties]\npoi_error = \"guess\"\n"),
        Path::new("s.toml"),
    )
    .unwrap_err();
    assert!(e.to_string().contains("poi_error"), "{e}");
    let e = Scenario::from_toml("[body]\nixx = 1\niyy = 1\nizz = 3\n", Path::new("s.toml")).unwrap_err();
    assert!(e.to_string().contains("triangle"), "{e}");
}

#[test]
fn derived_poi_error_rule() {
    let t = "[body]\nconvention = \"thesis\"\nixx = 0.010601\niyy = 0.010601\nizz = 0.013255\nixy = -1.3e-5\nixz = 2.6e-5\niyz = -5.5e-5\n[dispersion.mass_properties]\npoi_error = \"derived\"\n";
    let s = Scenario::from_toml(t, Path::new("s.toml")).unwrap();
    assert!((s.poi_error() - 16.30).abs() < 0.01);
}
