//! `spinbal plan`: how many repeats or timing cycles reach a target uncertainty.

use super::Outcome;
use super::measure::load_and_measure;
use super::output::{print_json_sorted, table};
use spinbal::measure::{DesignView, PlanView, plan};
use std::path::PathBuf;

/// Plan the repeats (or timestamp cycles) needed for a target MOI/POI uncertainty.
#[derive(clap::Args)]
#[command(
    long_about = "Uses the session's observed scatter and the measurement model's sensitivities to say \
how many period readings per set (or cycles of a timestamp run) bring each tensor element's \
standard uncertainty to the target. Contributions that more readings cannot reduce (calibration \
body, CoM, mass) form a floor; when the floor exceeds the target, no number of repeats helps.",
    after_help = "EXAMPLES:\n  spinbal plan data/example/session.toml --moi-rel 0.005 --poi 2e-6\n  \
spinbal plan session.toml --poi 1e-6 --exclude Izz:75 --json\n  \
spinbal plan data/example/session-cad.toml --design --budget-readings 90 --budget-changes 1"
)]
pub struct Args {
    /// Session TOML file.
    session: PathBuf,
    /// Target relative standard uncertainty of Ixx, Iyy, Izz (e.g. 0.005 = 0.5 %).
    #[arg(long)]
    moi_rel: Option<f64>,
    /// Target standard uncertainty of Pxy, Pxz, Pyz (kg·m²).
    #[arg(long)]
    poi: Option<f64>,
    /// Exclude a reading, as SET:LINE (repeatable), as in `measure`.
    #[arg(long, value_name = "SET:LINE")]
    exclude: Vec<String>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
    /// Choose orientations and repeats (A-optimal for the POIs and Ixx − Iyy) instead
    /// of repeats for a target (docs/measurement.md, "Choosing orientations").
    #[arg(long)]
    design: bool,
    /// Body readings the design may use (with --design; default: the session's).
    #[arg(long, value_name = "N", requires = "design")]
    budget_readings: Option<usize>,
    /// Fixture changes the design may use (with --design; default: not limited). A
    /// change is a switch between fixtures, measuring fixture by fixture.
    #[arg(long, value_name = "N", requires = "design")]
    budget_changes: Option<usize>,
    /// Tolerance of Ixx − Iyy weighting the design (kg·m², with --design; --poi is
    /// the POIs'; both default to equal weights).
    #[arg(long, value_name = "KG_M2", requires = "design")]
    ixx_iyy: Option<f64>,
}

impl Args {
    /// Where an error that names no file of its own is located: the session file.
    pub fn primary_input(&self) -> &std::path::Path {
        &self.session
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    if args.design {
        return run_design(&args);
    }
    anyhow::ensure!(
        args.moi_rel.is_some() || args.poi.is_some(),
        "give a target: --moi-rel (e.g. 0.005) and/or --poi (kg·m², e.g. 2e-6)"
    );
    check_targets(args.moi_rel, args.poi)?;
    let (s, m) = load_and_measure(&args.session, &args.exclude, 0, 1)?;
    let rows = plan(&s, &m, args.moi_rel, args.poi);
    if args.json {
        print_json_sorted(&PlanView { plan: &rows })?;
    } else {
        let mut t = table(&[
            "element",
            "u now (kg·m²)",
            "target (kg·m²)",
            "floor (kg·m²)",
            "repeats per set",
            "or cycles per set",
        ]);
        for r in &rows {
            t.add_row(vec![
                r.element.clone(),
                format!("{:.2e}", r.u_now),
                format!("{:.2e}", r.u_target),
                format!("{:.2e}", r.u_floor),
                r.repeats_per_set
                    .map_or("unreachable (floor)".into(), |n| n.to_string()),
                r.cycles_per_set.map_or("—".into(), |n| n.to_string()),
            ]);
        }
        outln!("{t}");
        outln!("(repeats apply to every set; cycles are of one timestamp run per set; see docs/measurement.md)");
    }
    Ok(Outcome::Ok)
}

/// The targets of `--moi-rel` and `--poi` (`plan`, `capture`): positive when given.
pub fn check_targets(moi_rel: Option<f64>, poi: Option<f64>) -> anyhow::Result<()> {
    for (k, v) in [("--moi-rel", moi_rel), ("--poi", poi)] {
        if let Some(v) = v {
            super::output::ensure_flag(v.is_finite() && v > 0.0, k, v, "must be a positive number")?;
        }
    }
    Ok(())
}

/// `plan --design`: the orientation planner (src/measure/design.rs).
fn run_design(args: &Args) -> anyhow::Result<Outcome> {
    let (s, m) = load_and_measure(&args.session, &[], 0, 1)?;
    let opts = spinbal::measure::design::DesignOptions {
        budget_readings: args.budget_readings,
        budget_changes: args.budget_changes,
        poi_tolerance_kg_m2: args.poi.unwrap_or(1.0),
        ixx_minus_iyy_tolerance_kg_m2: args.ixx_iyy.unwrap_or(1.0),
    };
    let d = spinbal::measure::design::design(&s, &m, &opts)?;
    let block = spinbal::measure::design::orientation_toml(&d)?;
    if args.json {
        print_json_sorted(&DesignView {
            design: &d,
            orientation_toml: &block,
        })?;
    } else {
        let mut t = table(&["orientation", "fixture", "axis (G)", "readings", ""]);
        for o in &d.orientations {
            t.add_row(vec![
                o.name.clone(),
                o.fixture.clone(),
                format!("({:.3}, {:.3}, {:.3})", o.axis[0], o.axis[1], o.axis[2]),
                o.repeats.to_string(),
                if o.in_session { String::new() } else { "new axis".into() },
            ]);
        }
        outln!("{t}");
        let mut t = table(&["u (kg·m²)", "Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz", "Ixx − Iyy"]);
        let mut rows = vec![("session's design", &d.current_u), ("planned", &d.predicted_u)];
        if let (Some(c), Some(p)) = (&d.prior.current_u_without, &d.prior.predicted_u_without) {
            rows.extend([("session's, readings alone", c), ("planned, readings alone", p)]);
        }
        for (label, u) in rows {
            let mut row = vec![label.to_string()];
            row.extend(u.elements().iter().map(|v| format!("{v:.2e}")));
            row.push(format!("{:.2e}", u.ixx_minus_iyy));
            t.add_row(row);
        }
        outln!("{t}");
        for line in &d.summary {
            outln!("{line}");
        }
        outln!(
            "\n# paste into the session (σ of one reading {:.2e} s):\n{block}",
            d.noise.sigma_s
        );
    }
    Ok(Outcome::Ok)
}
