//! `spinbal measure`: torsion-pendulum session → inertia tensor about the CoM.

use super::Outcome;
use super::output::{pm, print_json, render, sig, table};
use spinbal::measure::prior::PriorSummary;
use spinbal::measure::session::{LoadOptions, Session, parse_exclude};
use spinbal::measure::{MeasureOptions, Measurement, measure, measurement_json};
use std::path::PathBuf;

/// Compute the inertia tensor with uncertainty from a measurement session.
#[derive(clap::Args)]
#[command(
    long_about = "Reads a torsion-pendulum session (TOML + periods CSV), checks every reading, and \
computes the stiffness, fixture tares, each orientation's MOI (Eq 4.24) corrected to the CoM, \
the tensor (Ixx, Iyy, Izz, Pxy, Pxz, Pyz) by least squares over the orientation axes, its full \
covariance by linear (GUM) propagation, a Monte Carlo propagation beside it, principal moments, \
principal-axis tilt and inertia ratios. POIs follow Pxy = ∫xy dm (tensor element −Pxy).\n\n\
Outliers are flagged (modified z-score > 3.5) and kept; exclude one with --exclude SET:LINE, \
using the line number printed in the warning.",
    after_help = "EXAMPLES:\n  spinbal measure data/example/session.toml\n  \
spinbal measure data/example/session.toml --json\n  \
spinbal measure session.toml --exclude Ixx:12 --mc-draws 1000000 --seed 7"
)]
pub struct Args {
    /// Session TOML file.
    pub session: PathBuf,
    /// Write one readings plot per set (SVG: value against order of entry, median,
    /// outlier band) into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
    /// Monte Carlo propagation draws (0 = linear only).
    #[arg(long, default_value_t = 100_000)]
    pub mc_draws: usize,
    /// Seed of the Monte Carlo propagation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Exclude a reading, as SET:LINE (repeatable).
    #[arg(long, value_name = "SET:LINE")]
    pub exclude: Vec<String>,
    /// Record the session in this lab database and judge it against the lab's history
    /// (default: $SPINBAL_LAB; neither: nothing is recorded). A failed record leaves the
    /// measurement's output whole and exits 1.
    #[arg(long, value_name = "FILE")]
    pub lab: Option<PathBuf>,
}

impl Args {
    /// Where an error that names no file of its own is located: the session file.
    pub fn primary_input(&self) -> &std::path::Path {
        &self.session
    }
}

/// Loads and measures a session per the common arguments.
pub fn load_and_measure(
    path: &std::path::Path,
    exclude: &[String],
    mc_draws: usize,
    seed: u64,
) -> anyhow::Result<(Session, Measurement)> {
    let mut ex = Vec::new();
    for e in exclude {
        ex.push(parse_exclude(e).ok_or_else(|| {
            super::output::flag_error(
                "--exclude",
                e,
                "expected SET:LINE, LINE from 1 as an editor shows it, e.g. Ixx:12",
            )
        })?);
    }
    let session = Session::load(path, &LoadOptions { exclude: ex })?;
    let m = measure(&session, &MeasureOptions { mc_draws, seed })?;
    Ok((session, m))
}

/// [`load_and_measure`] for the stages that need the full tensor (balance, report,
/// verify): a partial measurement is refused, naming what would complete it.
pub fn load_and_measure_full(
    path: &std::path::Path,
    exclude: &[String],
    mc_draws: usize,
    seed: u64,
) -> anyhow::Result<(Session, Measurement)> {
    let (s, m) = load_and_measure(path, exclude, mc_draws, seed)?;
    spinbal::measure::design::require_full(&s, &m)?;
    Ok((s, m))
}

/// Prints the technician-readable summary: the sets, the inputs, the orientations,
/// the tensor, the principal properties, the CAD prior and the consistency checks.
pub fn print_summary(s: &Session, m: &Measurement) {
    outln!(
        "session {} — {} ({}, {})",
        s.path.display(),
        s.info.payload,
        s.info.date,
        s.info.operator
    );
    outln!("{}", render(&spinbal::measure::tables::sets_table(s)));
    print_inputs(s, m);
    print_orientations(m);
    print_tensor(m);
    print_principal(m);
    if let Some(pr) = &m.prior {
        print_prior(pr);
    } else {
        outln!("CAD prior: none (the tensor above is the measurement alone)");
    }
    print_consistency(m);
}

/// Stiffness, mass and CoM.
fn print_inputs(s: &Session, m: &Measurement) {
    outln!(
        "stiffness k = {} N·m/rad; mass {} kg; CoM (mm) = ({}, {}, {}) from {}",
        pm(m.stiffness_nm_per_rad.value, m.stiffness_nm_per_rad.u),
        pm(m.mass_kg.value, m.mass_kg.u),
        pm(m.com_m[0].value * 1e3, m.com_m[0].u * 1e3),
        pm(m.com_m[1].value * 1e3, m.com_m[1].u * 1e3),
        pm(m.com_m[2].value * 1e3, m.com_m[2].u * 1e3),
        s.com.source
    );
}

/// Each orientation's MOIs.
fn print_orientations(m: &Measurement) {
    let mut t = table(&[
        "orientation",
        "axis (G)",
        "about shaft (kg·m²)",
        "m·d² (kg·m²)",
        "about CoM (kg·m²)",
    ]);
    for o in &m.orientations {
        t.add_row(vec![
            o.name.clone(),
            format!("({:.3}, {:.3}, {:.3})", o.axis_g[0], o.axis_g[1], o.axis_g[2]),
            format!("{:.6e}", o.about_shaft_kg_m2),
            format!("{:.2e}", o.parallel_axis_kg_m2),
            pm(o.about_com_kg_m2, o.u_kg_m2),
        ]);
    }
    outln!("{t}");
}

/// The six elements with their linear and Monte Carlo uncertainties.
fn print_tensor(m: &Measurement) {
    outln!(
        "inertia tensor about the CoM, G axes (Pxy = ∫xy dm):\n{}",
        render(&spinbal::measure::tables::tensor_table(m))
    );
}

/// Principal moments, tilt and the inertia ratios.
fn print_principal(m: &Measurement) {
    if !m.determination.full() {
        outln!(
            "principal axes, tilt and inertia ratios: not determined (a partial measurement; they need all six elements)"
        );
        return;
    }
    let p = &m.principal;
    outln!(
        "principal moments (kg·m²): {}, {}, {}",
        pm(p.moments[0], p.moments_u[0]),
        pm(p.moments[1], p.moments_u[1]),
        pm(p.moments[2], p.moments_u[2])
    );
    outln!(
        "principal-axis tilt from G z: {}°; Izz/Ixx = {}; Izz/Iyy = {}; Ixx − Iyy = {} kg·m²",
        pm(p.tilt_deg.value, p.tilt_deg.u),
        pm(p.ratio_zz_xx.value, p.ratio_zz_xx.u),
        pm(p.ratio_zz_yy.value, p.ratio_zz_yy.u),
        pm(p.ixx_minus_iyy_kg_m2.value, p.ixx_minus_iyy_kg_m2.u)
    );
}

/// The CAD prior: what was fused, and every entry beside the measurement.
fn print_prior(pr: &PriorSummary) {
    outln!(
        "CAD prior ({}): {}",
        pr.source,
        if pr.used.is_empty() {
            "compared only, nothing fused".to_string()
        } else {
            format!("fused {} — the tensor above is the fused one", pr.used.join(", "))
        }
    );
    outln!("{}", render(&spinbal::measure::tables::prior_table(pr)));
}

/// The triangle-inequality margins and the least-squares χ².
fn print_consistency(m: &Measurement) {
    for (which, t) in &m.physical {
        outln!(
            "physical consistency ({which}): {} holds with margin {} kg·m² ({:.0} u)",
            t.inequality,
            pm(t.margin_kg_m2, t.u_kg_m2),
            t.z()
        );
    }
    if let Some(c) = &m.chi2 {
        outln!(
            "least-squares consistency: χ² = {} for {} degrees of freedom, p = {}",
            sig(c.value, 3),
            c.dof,
            sig(c.p, 2)
        );
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let (s, mut m) = load_and_measure(&args.session, &args.exclude, args.mc_draws, args.seed)?;
    let lab_path = super::lab::lab_path(args.lab.as_deref());
    // The measurement is complete before the lab is opened: a lab that cannot be read
    // or written costs the record, never the measurement (docs/lab.md).
    let lab = lab_path.as_deref().map(|p| spinbal::lab::record_measurement(p, &s, &m));
    match &lab {
        Some(Ok(r)) => m.warnings.extend(r.warnings.iter().cloned()),
        Some(Err(e)) => m.warnings.push(format!("lab: the session was not recorded: {e}")),
        None => {}
    }
    for w in &m.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(dir) = &args.plot {
        let files = spinbal::report::readings_plots(&s)?;
        let outs: Vec<PathBuf> = files.iter().map(|(n, _)| dir.join(n)).collect();
        let ins = s.input_files();
        spinbal::io::refuse_overwriting_inputs(
            &outs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
            &ins.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
        )?;
        spinbal::io::create_output_dir(dir)?;
        for (p, (_, svg)) in outs.iter().zip(&files) {
            spinbal::io::write_output(p, svg.as_bytes())?;
        }
        eprintln!("wrote {} readings plots into {}", files.len(), dir.display());
    }
    if args.json {
        let mut doc = measurement_json(&s, &m);
        if let (Some(p), Some(r), Some(obj)) = (&lab_path, &lab, doc.as_object_mut()) {
            obj.insert("lab".into(), lab_json(p, r));
        }
        print_json(&doc)?;
    } else {
        print_summary(&s, &m);
        if let (Some(p), Some(Ok(r))) = (&lab_path, &lab) {
            outln!("{}", lab_line(p, r));
        }
    }
    Ok(match lab {
        Some(Err(e)) => {
            eprintln!("spinbal: error: lab: not recorded: {e}");
            Outcome::NotRecorded
        }
        _ => Outcome::Ok,
    })
}

/// `measure --json`'s `lab`: what was recorded where, or why not.
fn lab_json(
    path: &std::path::Path,
    r: &Result<spinbal::lab::MeasureRecord, spinbal::lab::LabError>,
) -> serde_json::Value {
    match r {
        Ok(r) => serde_json::json!({
            "file": path.display().to_string(),
            "recorded": true,
            "new": r.recorded.new,
            "version": r.recorded.version,
            "created": r.created,
            "warnings": r.warnings.len(),
            "error": null,
        }),
        Err(e) => serde_json::json!({
            "file": path.display().to_string(),
            "recorded": false,
            "new": false,
            "version": null,
            "created": false,
            "warnings": 0,
            "error": e.to_string(),
        }),
    }
}

/// The summary's last line: the record.
fn lab_line(path: &std::path::Path, r: &spinbal::lab::MeasureRecord) -> String {
    let created = if r.created { " (created it)" } else { "" };
    if r.recorded.new {
        format!(
            "lab: recorded in {}{created} as version {} of this session; {} lab warning(s)",
            path.display(),
            r.recorded.version,
            r.warnings.len()
        )
    } else {
        format!(
            "lab: already recorded in {} (version {}, the same files); {} lab warning(s)",
            path.display(),
            r.recorded.version,
            r.warnings.len()
        )
    }
}
