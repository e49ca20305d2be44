use super::*;
use crate::measure::session::LoadOptions;
use crate::measure::synth::{Truth, WriteOptions};
use crate::measure::{MeasureOptions, measure};
use crate::random::run_rng;
use rand::RngExt;
use rand_distr::StandardNormal;
use std::path::Path;

fn hardware() -> Hardware {
    Hardware::load(Path::new("data/example/payload.toml")).unwrap()
}

fn hole(hw: &Hardware, id: &str) -> usize {
    hw.holes.iter().position(|h| h.id == id).unwrap()
}

fn part(hw: &Hardware, id: &str) -> usize {
    hw.parts.iter().position(|p| p.id == id).unwrap()
}

/// The installation the tests verify (not a balance solution: a mix of parts and
/// holes in both planes).
fn listed(hw: &Hardware) -> Vec<(usize, usize)> {
    [
        ("U03", "W-M6-16"),
        ("L13", "W-M6-16"),
        ("U11", "B-M6-16"),
        ("L07", "W-M6-10"),
    ]
    .iter()
    .map(|(h, p)| (hole(hw, h), part(hw, p)))
    .collect()
}

/// A more precise session than the example (40 readings per set, σ = 0.1 ms, mass
/// to 0.1 g, CoM to 20 µm), so single mistakes of a few grams are detectable.
fn precise() -> Truth {
    Truth {
        sigma_s: 1e-4,
        repeats: 40,
        mass_u_kg: 1e-4,
        com_u_m: 2e-5,
        ..Truth::example_like()
    }
}

/// Before and after sessions from known truth: the after truth carries `actual`
/// (what is really installed); both use the same calibration body certificate,
/// drawn once per pair; tares re-run unless `shared_table`.
fn verify_pair(
    truth: &Truth,
    hw: &Hardware,
    listed: &[(usize, usize)],
    actual: &[(usize, usize)],
    seed: u64,
    shared_table: bool,
) -> Verification {
    verify_pair_with(truth, hw, listed, actual, seed, shared_table, &VerifyOptions::default())
}

fn verify_pair_with(
    truth: &Truth,
    hw: &Hardware,
    listed: &[(usize, usize)],
    actual: &[(usize, usize)],
    seed: u64,
    shared_table: bool,
    vo: &VerifyOptions,
) -> Verification {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = run_rng(seed, 0x7665_7269);
    let z: f64 = rng.sample(StandardNormal);
    let cert = truth.calibration_kg_m2.0 + truth.calibration_kg_m2.1 * z;
    let masses: Vec<(f64, Vector3<f64>)> = actual
        .iter()
        .map(|&(h, p)| (hw.parts[p].mass_kg, hw.holes[h].position_g_m))
        .collect();
    let after_truth = truth.with_masses(&masses);
    let opts = |name: &str| WriteOptions {
        session_name: format!("{name}.toml"),
        periods_name: format!("{name}-periods.csv"),
        calibration_reported_kg_m2: Some(cert),
        table_readings_seed: shared_table.then_some(seed),
    };
    let pb = truth.write_with(dir.path(), &mut rng, &opts("before")).unwrap();
    let pa = after_truth.write_with(dir.path(), &mut rng, &opts("after")).unwrap();
    let mo = MeasureOptions { mc_draws: 0, seed: 1 };
    let bs = Session::load(&pb, &LoadOptions::default()).unwrap();
    let as_ = Session::load(&pa, &LoadOptions::default()).unwrap();
    let (bm, am) = (measure(&bs, &mo).unwrap(), measure(&as_, &mo).unwrap());
    let s = Sessions {
        before_session: &bs,
        before: &bm,
        after_session: &as_,
        after: &am,
    };
    verify(&s, hw, &Installation::new(hw, &[], listed), vo).unwrap()
}

#[test]
fn thresholds_are_the_stated_quantiles() {
    let t = Test::new(0.01, 10, 10);
    assert!((t.chi2_threshold - 23.209).abs() < 1e-3, "{}", t.chi2_threshold);
    // α₁ = 1 − 0.99^(1/10) = 1.005e-3 → z = 3.29.
    assert!((t.en_limit - 3.289).abs() < 2e-3, "{}", t.en_limit);
}

#[test]
fn noncentral_chi2_matches_known_values() {
    // λ = 0 is the central distribution.
    assert!((noncentral_chi2_sf(10, 0.0, 23.209) - 0.01).abs() < 1e-4);
    // Mean k + λ: P(X > k + λ) is a little below ½ (right-skewed).
    let p = noncentral_chi2_sf(10, 40.0, 50.0);
    assert!((0.40..0.5).contains(&p), "{p}");
    assert!(noncentral_chi2_sf(10, 200.0, 23.2) > 0.999_999);
}

#[test]
fn geometry_gives_mirror_and_neighbour_holes() {
    let hw = hardware();
    let ids = |v: Vec<(usize, &str)>| -> Vec<String> { v.iter().map(|(k, _)| hw.holes[*k].id.clone()).collect() };
    assert_eq!(ids(mirror_holes(&hw, hole(&hw, "U03"))), ["U13", "U19", "L03"]);
    assert_eq!(ids(neighbour_holes(&hw, hole(&hw, "U03"))), ["U04", "U02"]);
    assert_eq!(ids(neighbour_holes(&hw, hole(&hw, "L01"))), ["L02", "L20"]);
    // U01 lies on the x axis: its mirrored clock angle is itself, so not listed.
    assert_eq!(ids(mirror_holes(&hw, hole(&hw, "U01"))), ["U11", "L01"]);
}

#[test]
fn shared_inputs_are_found_and_correlate_the_sessions() {
    let hw = hardware();
    let l = listed(&hw);
    let v = verify_pair(&precise(), &hw, &l, &l, 5, false);
    let names: Vec<&str> = v.shared.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["calibration body MOI I_c (same certificate)"]);
    // The certificate's error is a large positive covariance on the MOIs.
    let c = &v.comparison;
    let up = c.predicted.covariance.u();
    let um = v.measured.covariance.u();
    assert!(c.cov_shared[2] > 0.3 * up[2] * um[2], "{:?}", c.cov_shared);
    let v = verify_pair(&precise(), &hw, &l, &l, 5, true);
    assert_eq!(v.shared.len(), 6, "{:?}", v.shared);
}

/// A correct installation is called inconsistent about α of the time: 200 seeded
/// pairs at the example's precision, tares re-run (odd seeds) or shared (even).
#[test]
fn false_alarm_rate_is_about_one_percent() {
    let hw = hardware();
    let l = listed(&hw);
    let t = Truth::example_like();
    let n = 200;
    let alarms = (0..n)
        .filter(|&i| !verify_pair(&t, &hw, &l, &l, 1000 + i, i % 2 == 0).consistent)
        .count();
    let rate = alarms as f64 / n as f64;
    eprintln!("false-alarm rate {rate} ({alarms}/{n})");
    // NOTE: at a true rate of 1–2 % the count over 200 exceeds 8 with p < 2 %.
    assert!(rate <= 0.04, "false-alarm rate {rate}");
}

/// Each mistake type, made on purpose, is the top diagnosis when detectable.
#[test]
fn each_mistake_type_is_the_top_diagnosis() {
    let hw = hardware();
    let l = listed(&hw);
    let (u03, w16) = (hole(&hw, "U03"), part(&hw, "W-M6-16"));
    let cases: Vec<Case> = vec![
        // Diametrically opposite hole.
        (
            MistakeKind::MirrorHole,
            swap_hole(&l, u03, hole(&hw, "U13")),
            hole(&hw, "U13"),
        ),
        // The other plane.
        (
            MistakeKind::MirrorHole,
            swap_hole(&l, u03, hole(&hw, "L03")),
            hole(&hw, "L03"),
        ),
        (
            MistakeKind::NeighbourHole,
            swap_hole(&l, u03, hole(&hw, "U04")),
            hole(&hw, "U04"),
        ),
        (MistakeKind::WrongPart, swap_part(&l, u03, part(&hw, "B-M6-10")), u03),
        (
            MistakeKind::MissingWeight,
            l.iter().copied().filter(|&(h, _)| h != u03).collect(),
            u03,
        ),
        (
            MistakeKind::ExtraWeight,
            [l.clone(), vec![(hole(&hw, "U16"), w16)]].concat(),
            hole(&hw, "U16"),
        ),
    ];
    for (i, (kind, actual, where_)) in cases.into_iter().enumerate() {
        let v = verify_pair(&precise(), &hw, &l, &actual, 77 + i as u64, false);
        assert!(!v.consistent, "case {i} {kind:?}: not detected");
        let top = &v.diagnosis[0];
        assert!(top.detectable, "case {i}: {top:?}");
        assert_eq!(top.mistake.kind, kind, "case {i}: {:?}", v.diagnosis);
        let found = top.mistake.actual_hole.unwrap_or(top.mistake.hole);
        assert_eq!(found, where_, "case {i}: {}", top.mistake.describe(&hw));
        assert!(top.explains, "case {i}: {top:?}");
    }
}

/// Over 30 seeds per mistake type at the precise session: how often the mistake is
/// detected and how often it is the top diagnosis.
#[test]
fn detection_and_diagnosis_rates() {
    let hw = hardware();
    let l = listed(&hw);
    let u03 = hole(&hw, "U03");
    let cases: Vec<(&str, Vec<(usize, usize)>)> = vec![
        ("mirror (opposite)", swap_hole(&l, u03, hole(&hw, "U13"))),
        ("neighbour", swap_hole(&l, u03, hole(&hw, "U04"))),
        ("wrong part", swap_part(&l, u03, part(&hw, "B-M6-10"))),
        ("missing", l.iter().copied().filter(|&(h, _)| h != u03).collect()),
        (
            "extra",
            [l.clone(), vec![(hole(&hw, "U16"), part(&hw, "W-M6-16"))]].concat(),
        ),
    ];
    let n = 30;
    for (name, actual) in cases {
        let (mut detected, mut top) = (0, 0);
        for i in 0..n {
            let v = verify_pair(&precise(), &hw, &l, &actual, 5000 + i, false);
            if !v.consistent {
                detected += 1;
                let d = &v.diagnosis[0].mistake;
                let implied = d.apply(&Installation::new(&hw, &[], &l).after);
                let truth = Installation::new(&hw, &[], &actual).after;
                if implied == truth {
                    top += 1;
                }
            }
        }
        eprintln!("{name}: detected {detected}/{n}, top diagnosis {top}/{detected}");
        // NOTE: these mistakes have λ ≳ 100 at this precision: detection is certain
        // and the right diagnosis wins nearly always; 90 % leaves room for the odd
        // draw where a neighbouring hypothesis fits as well.
        assert!(detected == n, "{name}: {detected}/{n}");
        assert!(top as f64 >= 0.9 * detected as f64, "{name}: {top}/{detected}");
    }
}

/// At the shipped example's precision (`Truth::example_like`: σ = 0.3 ms, 10
/// readings per set, mass to 0.5 g, CoM to 50 µm, as data/example/session.toml),
/// 30 seeds per mistake type: how often each is flagged and how often it is the top
/// diagnosis, the mean χ² − ν (an estimate of the noncentrality λ) and the
/// detection probability that λ implies; a light weight's absence is stated as too
/// small to detect (docs/balancing.md records the numbers).
/// One installation mistake of the detection study: what the sheet lists, what is
/// actually in the payload, and the mistake's kind and hole.
struct MistakeCase {
    name: &'static str,
    listed: Vec<(usize, usize)>,
    actual: Vec<(usize, usize)>,
    kind: MistakeKind,
    hole: usize,
}

/// The example's listed weights with one mistake each: the mirrors, a neighbour, a wrong
/// part, a missing and an extra weight, and a missing light (1.45 g) weight.
fn example_mistakes(hw: &Hardware) -> Vec<MistakeCase> {
    let l = listed(hw);
    let u03 = hole(hw, "U03");
    let (u05, u13, l03, u04, u16) = (
        hole(hw, "U05"),
        hole(hw, "U13"),
        hole(hw, "L03"),
        hole(hw, "U04"),
        hole(hw, "U16"),
    );
    let case = |name, actual, kind, hole| MistakeCase {
        name,
        listed: l.clone(),
        actual,
        kind,
        hole,
    };
    vec![
        case(
            "mirror (opposite)",
            swap_hole(&l, u03, u13),
            MistakeKind::MirrorHole,
            u13,
        ),
        case(
            "mirror (other plane)",
            swap_hole(&l, u03, l03),
            MistakeKind::MirrorHole,
            l03,
        ),
        case("neighbour", swap_hole(&l, u03, u04), MistakeKind::NeighbourHole, u04),
        case(
            "wrong part",
            swap_part(&l, u03, part(hw, "B-M6-10")),
            MistakeKind::WrongPart,
            u03,
        ),
        case(
            "missing",
            l.iter().copied().filter(|&(h, _)| h != u03).collect(),
            MistakeKind::MissingWeight,
            u03,
        ),
        case(
            "extra",
            [l.clone(), vec![(u16, part(hw, "W-M6-16"))]].concat(),
            MistakeKind::ExtraWeight,
            u16,
        ),
        // A 1.45 g brass weight listed in U05 but not installed.
        MistakeCase {
            name: "missing light (1.45 g)",
            listed: [l.clone(), vec![(u05, part(hw, "B-M6-06"))]].concat(),
            actual: l.clone(),
            kind: MistakeKind::MissingWeight,
            hole: u05,
        },
    ]
}

/// What `n` seeded verifications of one mistake found.
#[derive(Debug, Default)]
struct Tally {
    /// Flagged inconsistent.
    detected: usize,
    /// Top diagnosis of the right kind at the right hole.
    top: usize,
    /// Top diagnosis exactly right (the right part too).
    exact: usize,
    /// Stated too small to detect (the light weight in U05).
    stated_light: usize,
    /// Mean χ² − ν: the non-centrality λ.
    lambda: f64,
}

fn tally(t: &Truth, hw: &Hardware, c: &MistakeCase, n: usize) -> Tally {
    let mut r = Tally::default();
    let mut chi2_sum = 0.0;
    for i in 0..n {
        let seed = 6000 + i as u64;
        let v = verify_pair(t, hw, &c.listed, &c.actual, seed, false);
        chi2_sum += v.comparison.chi2;
        let view = v.view(hw);
        if view.undetectable.iter().any(|h| h == "U05") {
            r.stated_light += 1;
            assert!(view.detectability_text().contains("too small to detect"));
            assert!(view.detectability_text().contains("U05 B-M6-06"));
            // The light weight's other mistakes are as invisible as its absence.
            assert!(
                view.mistakes_text().contains("too small to detect"),
                "{}",
                view.mistakes_text()
            );
            assert!(view.undetectable_mistakes.iter().any(|m| m.contains("U05")));
        }
        if !v.consistent {
            r.detected += 1;
            let d = &v.diagnosis[0].mistake;
            if d.kind == c.kind && d.actual_hole.unwrap_or(d.hole) == c.hole {
                r.top += 1;
            }
            let implied = d.apply(&Installation::new(hw, &[], &c.listed).after);
            if implied == Installation::new(hw, &[], &c.actual).after {
                r.exact += 1;
            } else {
                eprintln!("  {}, seed {seed}: top diagnosis {}", c.name, d.describe(hw));
            }
        }
    }
    r.lambda = (chi2_sum / n as f64 - 10.0).max(0.0);
    r
}

#[test]
fn detection_at_the_example_precision() {
    let hw = hardware();
    let (n, t) = (30, Truth::example_like());
    let threshold = Test::new(ALPHA, 10, 10).chi2_threshold;
    for c in example_mistakes(&hw) {
        let r = tally(&t, &hw, &c, n);
        let p = noncentral_chi2_sf(10, r.lambda, threshold);
        eprintln!("{}: {r:?} of {n}, P(detect | λ) = {p:.2}", c.name);
        if c.name.starts_with("missing light") {
            // Below the detectable size: stated as such on every seed, and rarely
            // flagged (P(detect) ≈ 0.3).
            assert_eq!(r.stated_light, n, "{}", c.name);
            assert!(r.detected <= n / 2, "{}: {r:?}", c.name);
        } else {
            // NOTE: every 8.15 g mistake here has λ ≥ 60 at the example's precision,
            // so detection is certain. Naming it is harder than at the precise
            // session: the neighbour hole is confused with moving the opposite
            // weight the other way, and a wrong part is found in the right hole but
            // the lighter parts (1.45–2.6 g) are not told apart; 80 % of the right
            // kind at the right hole is the bound.
            assert!(r.detected == n, "{}: {r:?}", c.name);
            assert!(r.top as f64 >= 0.8 * r.detected as f64, "{}: {r:?}", c.name);
        }
    }
}

/// A light weight's absence at the example's precision is flagged as undetectable;
/// at the precise session it is detectable.
#[test]
fn small_mistakes_are_reported_undetectable() {
    let hw = hardware();
    let l = vec![
        (hole(&hw, "U03"), part(&hw, "B-M6-06")),
        (hole(&hw, "L13"), part(&hw, "W-M6-16")),
    ];
    let v = verify_pair(&Truth::example_like(), &hw, &l, &l, 9, false);
    let d: Vec<(bool, f64)> = v
        .detectability
        .iter()
        .map(|d| (d.detectable, d.noncentrality))
        .collect();
    assert!(!d[0].0 && d[1].0, "{d:?}");
    assert!(v.detectability[0].detection_probability < 0.5);
}

/// A mistake made on purpose: its kind, what is really installed, where it is.
type Case = (MistakeKind, Vec<(usize, usize)>, usize);

/// Ignoring the shared calibration certificate double-counts its error: the test
/// loses power (a smaller noncentrality for the same missing weight) and the
/// correct installation's χ² is deflated.
#[test]
fn ignoring_shared_errors_loses_power() {
    let hw = hardware();
    let l = listed(&hw);
    let t = Truth::example_like();
    let with = verify_pair(&t, &hw, &l, &l, 21, false);
    let ignore = VerifyOptions {
        ignore_shared: true,
        ..VerifyOptions::default()
    };
    let without = verify_pair_with(&t, &hw, &l, &l, 21, false, &ignore);
    assert!(without.shared.is_empty());
    let lambda = |v: &Verification| v.detectability.iter().map(|d| d.noncentrality).collect::<Vec<_>>();
    eprintln!("λ of each removal, shared: {:?}", lambda(&with));
    eprintln!("λ of each removal, ignored: {:?}", lambda(&without));
    for (a, b) in lambda(&with).iter().zip(lambda(&without)) {
        assert!(*a > b, "{a} vs {b}");
    }
    // u(Izz difference) with the certificate's error removed is smaller.
    let u = |v: &Verification| v.comparison.covariance[(2, 2)].sqrt();
    eprintln!("u(ΔIzz) shared {:.3e}, ignored {:.3e}", u(&with), u(&without));
    assert!(u(&with) < 0.9 * u(&without));
}

fn swap_hole(l: &[(usize, usize)], from: usize, to: usize) -> Vec<(usize, usize)> {
    l.iter().map(|&(h, p)| (if h == from { to } else { h }, p)).collect()
}

fn swap_part(l: &[(usize, usize)], at: usize, to: usize) -> Vec<(usize, usize)> {
    l.iter().map(|&(h, p)| (h, if h == at { to } else { p })).collect()
}

/// Two sessions of one payload pass quietly (the after-session adding to the name, or
/// only the serial number in common); another payload's serial number is a warning.
#[test]
fn a_before_session_of_another_payload_is_named() {
    let ex = "ASSP secondary payload SN-EX1";
    assert_eq!(
        payload_warning(ex, "ASSP secondary payload SN-EX1, after balance weights"),
        None
    );
    assert_eq!(payload_warning("SN-EX1 (NOVA lab)", "payload sn-ex1 remeasured"), None);
    assert_eq!(payload_warning("", ex), None);
    let w = payload_warning(
        "ASSP secondary payload SN-L01",
        "ASSP secondary payload SN-EX1, after balance weights",
    )
    .expect("another payload");
    assert!(
        w.contains("before \"ASSP secondary payload SN-L01\"") && w.contains("this payload's?"),
        "{w}"
    );
}
