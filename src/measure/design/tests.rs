use super::*;
use crate::measure::pendulum::SetStats;
use crate::measure::session::LoadOptions;
use crate::measure::synth::{Truth, WriteOptions};
use crate::measure::{MeasureOptions, measure};
use crate::random::run_rng;

/// The session's own design, predicted, is what `measure` reports.
#[test]
fn current_design_prediction_matches_measure() {
    let s = Session::load(
        std::path::Path::new("data/example/session.toml"),
        &LoadOptions::default(),
    )
    .unwrap();
    let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
    let d = design(&s, &m, &DesignOptions::default()).unwrap();
    assert_eq!(d.readings, 60);
    for (i, u) in d.current_u.elements().iter().enumerate() {
        // σ pooled over the sets instead of each set's own: within 25 %.
        assert!((u / m.tensor_u[i] - 1.0).abs() < 0.25, "{i}: {u} vs {}", m.tensor_u[i]);
    }
    let phi = |u: &ElementU| u.pxy.powi(2) + u.pxz.powi(2) + u.pyz.powi(2) + u.ixx_minus_iyy.powi(2);
    assert!(phi(&d.predicted_u) < phi(&d.current_u));
    let t = orientation_toml(&d).unwrap();
    assert!(t.contains("[[orientation]]") && t.contains("readings"));
    // The payload's tolerances (POI 2e-6, Ixx − Iyy 1e-5) weight the POIs more:
    // their u can only fall, Ixx − Iyy's only rise, against the equal weights.
    let w = design(
        &s,
        &m,
        &DesignOptions {
            poi_tolerance_kg_m2: 2e-6,
            ixx_minus_iyy_tolerance_kg_m2: 1e-5,
            ..DesignOptions::default()
        },
    )
    .unwrap();
    let poi = |u: &ElementU| u.pxy.powi(2) + u.pxz.powi(2) + u.pyz.powi(2);
    assert!(poi(&w.predicted_u) <= poi(&d.predicted_u) * (1.0 + 1e-9));
    assert!(w.predicted_u.ixx_minus_iyy >= d.predicted_u.ixx_minus_iyy * (1.0 - 1e-9));
}

/// φ with equal weights, from a design's u.
fn phi(u: &ElementU) -> f64 {
    u.pxy.powi(2) + u.pxz.powi(2) + u.pyz.powi(2) + u.ixx_minus_iyy.powi(2)
}

fn load_measure(p: &std::path::Path) -> (Session, Measurement) {
    let s = Session::load(p, &LoadOptions::default()).unwrap();
    let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
    (s, m)
}

/// σ is the pooled scatter of the body sets with Σ(n − 1) degrees of freedom,
/// floored at the timer; the timer's u when no set has repeats.
#[test]
fn reading_noise_pools_the_repeats_with_their_dof() {
    let (mut s, _) = load_measure(std::path::Path::new("data/example/session.toml"));
    let body: Vec<&SetStats> = s.orientations.iter().map(|o| &s.sets[&o.name]).collect();
    let dof: usize = body.iter().map(|b| b.n - 1).sum();
    let sp = (body.iter().map(|b| (b.n - 1) as f64 * b.std_s.powi(2)).sum::<f64>() / dof as f64).sqrt();
    let r = reading_noise(&s);
    assert_eq!(r.dof, dof);
    assert_eq!(dof, 54);
    assert!((r.pooled_s.unwrap() / sp - 1.0).abs() < 1e-12);
    assert_eq!(r.sigma_s, sp.max(s.timer_u_s));
    let expect = if sp >= s.timer_u_s {
        NoiseSource::Pooled
    } else {
        NoiseSource::TimerFloor
    };
    assert_eq!(r.source, expect);
    assert!((r.pooled_rel_u().unwrap() - 1.0 / 108f64.sqrt()).abs() < 1e-12);
    // A timer far above the scatter: its floor.
    s.timer_u_s = 10.0 * sp;
    assert_eq!(reading_noise(&s).source, NoiseSource::TimerFloor);
    assert_eq!(reading_noise(&s).sigma_s, 10.0 * sp);
    // No single-period repeats (timestamp fits only): the timer.
    let names: Vec<String> = s.orientations.iter().map(|o| o.name.clone()).collect();
    for n in names {
        s.sets.get_mut(&n).unwrap().from_timestamps = true;
    }
    let r = reading_noise(&s);
    assert_eq!((r.source, r.dof, r.pooled_s), (NoiseSource::Timer, 0, None));
}

/// A session whose tilted fixture allows only its own three axes (two at 45° to z,
/// one at 30°: not a 45° family): the vertical fixture pins Izz, which those axes
/// mix into Pxz and Pyz, and a budget of one change binds.
#[test]
fn a_fixture_change_budget_binds() {
    let mut truth = Truth::example_like();
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let (s30, c30) = (0.5, 30f64.to_radians().cos());
    truth.axes = vec![
        ([1.0, 0.0, 0.0], 1),
        ([0.0, 1.0, 0.0], 1),
        ([r, r, 0.0], 1),
        ([0.0, 0.0, 1.0], 0),
        ([r, 0.0, r], 2),
        ([0.0, r, r], 2),
        ([s30 * r, s30 * r, c30], 2),
    ];
    truth.through_g_m = vec![[0.0; 3]; truth.axes.len()];
    let dir = tempfile::tempdir().unwrap();
    let (s, m) = load_measure(&truth.write(dir.path(), &mut run_rng(21, 0)).unwrap());
    let loose = design(&s, &m, &DesignOptions::default()).unwrap();
    assert_eq!(loose.current_fixture_changes, 2);
    assert_eq!(loose.fixture_changes, 2, "{:?}", loose.summary);
    let tight = design(
        &s,
        &m,
        &DesignOptions {
            budget_changes: Some(1),
            ..DesignOptions::default()
        },
    )
    .unwrap();
    assert!(tight.fixture_changes <= 1);
    assert_eq!(tight.readings, loose.readings);
    assert!(phi(&tight.predicted_u) > phi(&loose.predicted_u), "{:?}", tight.summary);
    let mut fixtures: Vec<&str> = tight.orientations.iter().map(|o| o.fixture.as_str()).collect();
    fixtures.dedup();
    assert_eq!(fixtures.len(), tight.fixture_changes + 1, "grouped by fixture");
    // A budget of 2 does not bind here; 0 leaves no fixture that determines the tensor.
    let two = DesignOptions {
        budget_changes: Some(2),
        ..DesignOptions::default()
    };
    assert_eq!(design(&s, &m, &two).unwrap().predicted_u, loose.predicted_u);
    let zero = DesignOptions {
        budget_changes: Some(0),
        ..DesignOptions::default()
    };
    let e = design(&s, &m, &zero).unwrap_err().to_string();
    assert!(
        e.contains("--budget-changes 0") && e.contains("at most 1 fixture"),
        "{e}"
    );
}

/// With a prior, the planner's u is the posterior: ≤ the readings-alone u, and
/// for the session's own readings the u `measure` reports, fused and not.
#[test]
fn a_prior_gives_the_posterior_u_of_measure() {
    let truth = Truth::example_like();
    let dir = tempfile::tempdir().unwrap();
    let p = truth.write(dir.path(), &mut run_rng(31, 0)).unwrap();
    // NOTE: a timer at twice the scatter puts every set (and the pooled σ) on the
    // timer floor, so planner and `measure` use the same σ for every set and only
    // the model, not the noise estimate, is compared.
    let text = std::fs::read_to_string(&p).unwrap().replace(
        &format!("timer_u_s = {:e}", truth.sigma_s),
        &format!("timer_u_s = {:e}", 2.0 * truth.sigma_s),
    );
    let t = truth.tensor;
    let c = truth.com_g_m;
    let prior = format!(
        "\n[prior]\nsource = \"truth\"\npoi_convention = \"integral\"\ninertia_kg_m2 = [{:e}, {:e}, {:e}, {:e}, {:e}, {:e}]\nmoi_u_rel = 0.02\npoi_u_kg_m2 = 3e-6\nmass_kg = 3.4\nmass_u_rel = 0.01\ncom_m = [{:e}, {:e}, {:e}]\ncom_u_m = [5e-4, 5e-4, 5e-4]\nuse = [\"tensor\", \"com_z\"]\n",
        t[0], t[1], t[2], t[3], t[4], t[5], c[0], c[1], c[2]
    );
    std::fs::write(&p, format!("{text}{prior}")).unwrap();
    let (s, m) = load_measure(&p);
    let d = design(&s, &m, &DesignOptions::default()).unwrap();
    assert_eq!(d.noise.source, NoiseSource::TimerFloor);
    assert!(d.prior.used);
    assert_eq!(d.prior.fused, ["Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz", "com_z"]);
    let (pw, cw) = (
        d.prior.predicted_u_without.as_ref().unwrap(),
        d.prior.current_u_without.as_ref().unwrap(),
    );
    let rows = &m.prior.as_ref().unwrap().rows;
    for i in 0..6 {
        let name = ELEMENT_NAMES[i];
        assert!(
            d.predicted_u.elements()[i] <= pw.elements()[i] * (1.0 + 1e-12),
            "{name}"
        );
        // The session's design: posterior u against `measure`'s fused u, and the
        // readings-alone u against its measured u.
        let (post, meas) = (d.current_u.elements()[i], cw.elements()[i]);
        assert!(
            (post / m.tensor_u[i] - 1.0).abs() < 0.01,
            "{name}: {post:e} vs {:e}",
            m.tensor_u[i]
        );
        assert!(
            (meas / rows[i].measured_u - 1.0).abs() < 0.01,
            "{name}: {meas:e} vs {:e}",
            rows[i].measured_u
        );
    }
    // The fused POIs are well below the readings alone (3e-6 against ≈ 4e-6).
    let (post, alone) = (d.predicted_u.elements(), pw.elements());
    for (i, name) in ELEMENT_NAMES.iter().enumerate().skip(3) {
        assert!(post[i] < 0.9 * alone[i], "{name}");
    }
    assert!(phi(&d.predicted_u) <= phi(pw));
}

/// Predicted u of a planned design against the scatter of 300 synthetic sessions
/// measured with it: within 10 %.
#[test]
fn predicted_u_matches_synthetic_scatter() {
    let truth = Truth::example_like();
    let dir = tempfile::tempdir().unwrap();
    let p = truth.write(dir.path(), &mut run_rng(11, 0)).unwrap();
    let s = Session::load(&p, &LoadOptions::default()).unwrap();
    let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
    let d = design(&s, &m, &DesignOptions::default()).unwrap();
    // The prediction uses this one session's pooled scatter (ν = 54, itself
    // uncertain by ±9.6 %), not the truth's σ: here 2.6 % above it, which the 10 %
    // below has to absorb. A seed whose pooled σ strays further tests the estimate
    // of σ, not the model.
    assert_eq!((d.noise.source, d.noise.dof), (NoiseSource::Pooled, 54));
    assert!((d.noise.sigma_s / truth.sigma_s - 1.0).abs() < 0.05, "{:?}", d.noise);
    let fixtures = ["vertical", "horizontal", "45deg"];
    let mut t = truth.clone();
    t.axes = d
        .orientations
        .iter()
        .map(|o| (o.axis, fixtures.iter().position(|f| *f == o.fixture).unwrap()))
        .collect();
    t.through_g_m = d.orientations.iter().map(|o| o.through_m).collect();
    let reps: Vec<usize> = d.orientations.iter().map(|o| o.repeats).collect();
    // NOTE: 300 sessions: the scatter's own u is 1/√600 ≈ 4 % of u.
    let n = 300;
    let mut sum = [0.0; 6];
    let mut sum2 = [0.0; 6];
    for i in 0..n {
        let p = t
            .write_designed(dir.path(), &mut run_rng(12, i), &WriteOptions::default(), Some(&reps))
            .unwrap();
        let s = Session::load(&p, &LoadOptions::default()).unwrap();
        let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
        for k in 0..6 {
            sum[k] += m.tensor[k];
            sum2[k] += m.tensor[k].powi(2);
        }
    }
    let pu = d.predicted_u.elements();
    for k in 0..6 {
        let mean = sum[k] / n as f64;
        let sd = ((sum2[k] - n as f64 * mean * mean) / (n as f64 - 1.0)).sqrt();
        assert!(
            (pu[k] / sd - 1.0).abs() < 0.10,
            "{}: predicted {:.3e}, scatter {sd:.3e}",
            ELEMENT_NAMES[k],
            pu[k]
        );
    }
}
