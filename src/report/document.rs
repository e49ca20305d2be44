//! The balance report: installation sheet, before/after mass properties, Monte Carlo
//! evidence, plots and provenance, as HTML (one self-contained file: inline CSS and
//! SVG, no network), Markdown (plots as linked SVG files), CSV and JSON.
//!
//! Every file is built in memory first; only then is each written atomically, so a
//! failure never leaves a partial report.

use crate::balance::design::{meets_targets, residual_names};
use crate::balance::hardware::Hardware;
use crate::balance::workflow::{Outcome, outcome_json};
use crate::dynamics::TraceSample;
use crate::inertia::ELEMENT_NAMES;
use crate::measure::session::Session;
use crate::measure::{Measurement, measurement_json};
use crate::report::plot::{MapHole, PlotError, Series, histogram_svg, hole_map_svg, trace_svg};
use crate::stats::Summary;
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Errors building or writing a report.
#[derive(Debug, Error)]
pub enum ReportError {
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error("{path}: cannot read input for its checksum")]
    Input {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: cannot write")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("the balance found no candidate to report")]
    NoCandidate,
}

/// Today's date (UTC) as `YYYY-MM-DD`, from `SOURCE_DATE_EPOCH` if set (reproducible
/// builds convention), else the system clock.
pub fn today_utc() -> String {
    let secs = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs())
        });
    civil_from_days((secs / 86_400) as i64)
}

/// Proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's algorithm).
pub fn civil_from_days(z: i64) -> String {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    format!("{:04}-{:02}-{:02}", if m <= 2 { y + 1 } else { y }, m, d)
}

/// A number with `sig` significant figures, plain or scientific as fits.
pub fn sig(x: f64, sig: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let mag = x.abs().log10().floor() as i32;
    if (-3..5).contains(&mag) {
        let decimals = (sig as i32 - 1 - mag).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.prec$e}", prec = sig.saturating_sub(1))
    }
}

/// "value ± u" with u to 2 significant figures and the value to the same decimal place.
pub fn pm(value: f64, u: f64) -> String {
    if !(u.is_finite() && u > 0.0) {
        return sig(value, 4);
    }
    let mag = u.log10().floor() as i32;
    let decimals = (1 - mag).max(0) as usize;
    if (-4..5).contains(&mag) {
        format!("{value:.decimals$} ± {u:.decimals$}")
    } else {
        format!("{value:.3e} ± {u:.1e}")
    }
}

/// The statistics cells of a summary, as every table shows them: mean, std,
/// p95 [95 % CI], p99.7 [95 % CI], p95 log-normal, p99.7 log-normal.
pub fn summary_cells(s: &Summary) -> Vec<String> {
    vec![
        sig(s.mean, 3),
        sig(s.std, 3),
        format!("{} {}", sig(s.p95, 3), interval(&s.p95_ci95)),
        format!("{} {}", sig(s.p997, 3), interval(&s.p997_ci95)),
        sig(s.p95_lognormal, 3),
        sig(s.p997_lognormal, 3),
    ]
}

/// A 95 % confidence interval as "[lo, hi]", saying "N too small" for a missing bound.
pub fn interval(i: &crate::stats::Interval) -> String {
    match (i.lo, i.hi) {
        (Some(a), Some(b)) => format!("[{}, {}]", sig(a, 3), sig(b, 3)),
        (Some(a), None) => format!("[{}, —] (N too small)", sig(a, 3)),
        _ => "N too small".into(),
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// SHA-256 of a file, hex.
pub fn sha256_file(path: &Path) -> Result<String, ReportError> {
    let bytes = std::fs::read(path).map_err(|source| ReportError::Input {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(Sha256::digest(&bytes).iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    }))
}

/// The holes of `hw` for the hole map, with the weights `(hole, part)` installed.
pub fn map_holes<'a>(hw: &'a Hardware, weights: &[(usize, usize)]) -> Vec<MapHole<'a>> {
    hw.holes
        .iter()
        .enumerate()
        .map(|(h, hole)| {
            let w = weights.iter().find(|(hh, _)| *hh == h);
            MapHole {
                id: &hole.id,
                xy_m: (hole.position_g_m.x, hole.position_g_m.y),
                upper: hole.position_g_m.z >= 0.0,
                mass_kg: w.map_or(0.0, |(_, p)| hw.parts[*p].mass_kg),
                part: w.map(|(_, p)| hw.parts[*p].id.as_str()),
            }
        })
        .collect()
}

/// What a report is made of.
pub struct ReportData<'a> {
    pub session: &'a Session,
    pub measurement: &'a Measurement,
    pub hw: &'a Hardware,
    pub outcome: &'a Outcome,
    pub runs: u64,
    pub seed: u64,
    /// κ(t), β(t) of a typical run of the recommended candidate, and its index.
    pub trace: Vec<TraceSample>,
    pub trace_run: u64,
    /// Extra input files to list (e.g. the installed-weights CSV).
    pub extra_inputs: Vec<PathBuf>,
}

/// One requirement line of the verdict.
struct Check {
    what: String,
    value: String,
    limit: String,
    pass: bool,
}

/// A table as header + rows of cells (rendered to HTML and Markdown alike).
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn new(h: &[&str]) -> Self {
        Self {
            header: h.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }
    fn row(&mut self, r: Vec<String>) {
        self.rows.push(r);
    }
    fn html(&self) -> String {
        let mut s = String::from("<table><thead><tr>");
        for h in &self.header {
            let _ = write!(s, "<th>{}</th>", esc(h));
        }
        s.push_str("</tr></thead><tbody>");
        for r in &self.rows {
            s.push_str("<tr>");
            for c in r {
                let class = match c.as_str() {
                    "PASS" => " class=\"pass\"",
                    "FAIL" => " class=\"fail\"",
                    _ => "",
                };
                let _ = write!(s, "<td{class}>{}</td>", esc(c));
            }
            s.push_str("</tr>");
        }
        s.push_str("</tbody></table>\n");
        s
    }
    fn md(&self) -> String {
        let mut s = format!(
            "| {} |\n|{}|\n",
            self.header.join(" | "),
            vec!["---"; self.header.len()].join("|")
        );
        for r in &self.rows {
            let _ = writeln!(
                s,
                "| {} |",
                r.iter().map(|c| c.replace('|', "\\|")).collect::<Vec<_>>().join(" | ")
            );
        }
        s
    }
}

/// One report section: title, paragraphs, tables, figures (file name, caption).
struct Section {
    id: &'static str,
    title: String,
    blocks: Vec<Block>,
}

enum Block {
    Para(String),
    Table(Table),
    Figure { file: &'static str, caption: String },
}

fn pf(b: bool) -> String {
    if b { "PASS".into() } else { "FAIL".into() }
}

fn stats_table(rows: &[(&str, &Summary, f64)], level: crate::stats::Level) -> Table {
    let mut t = Table::new(&[
        "study",
        "mean (deg)",
        "std (deg)",
        "p95 [95 % CI]",
        "p99.7 [95 % CI]",
        "p95 log-normal",
        "p99.7 log-normal",
        "mean 95 % CI",
        "requirement",
        "pass",
    ]);
    for (name, s, req) in rows {
        let mut r = vec![name.to_string()];
        r.extend(summary_cells(s));
        r.extend([
            interval(&s.mean_ci95),
            format!("≤ {req}° at {}", level.label()),
            pf(s.at(level) <= *req),
        ]);
        t.row(r);
    }
    t
}

/// Builds every report file in memory: (file name, contents).
pub fn build(d: &ReportData) -> Result<Vec<(String, Vec<u8>)>, ReportError> {
    let hw = d.hw;
    let m = d.measurement;
    let o = d.outcome;
    let best = o.candidates.first().ok_or(ReportError::NoCandidate)?;
    let level = hw.requirements.level;
    let req = &hw.requirements;
    let pm_state = &best.prediction.mean;
    let pu = best.prediction.u();
    let ratio = |i: usize| (pm_state[2] / pm_state[i], pu[2] / pm_state[i]);
    let (rx, ry) = (ratio(0), ratio(1));

    // ---- Verdict.
    let checks = vec![
        Check {
            what: format!("coning angle κ at {}", level.label()),
            value: format!("{}°", sig(best.stats.coning_deg.at(level), 3)),
            limit: format!("≤ {}°", req.coning_deg),
            pass: best.stats.coning_deg.at(level) <= req.coning_deg,
        },
        Check {
            what: format!("B-field angle β at {}", level.label()),
            value: format!("{}°", sig(best.stats.b_field_deg.at(level), 3)),
            limit: format!("≤ {}°", req.b_field_deg),
            pass: best.stats.b_field_deg.at(level) <= req.b_field_deg,
        },
        Check {
            what: "inertia ratio Izz/Ixx".into(),
            value: pm(rx.0, rx.1),
            limit: format!("≥ {}", hw.targets.min_inertia_ratio),
            pass: rx.0 >= hw.targets.min_inertia_ratio,
        },
        Check {
            what: "inertia ratio Izz/Iyy".into(),
            value: pm(ry.0, ry.1),
            limit: format!("≥ {}", hw.targets.min_inertia_ratio),
            pass: ry.0 >= hw.targets.min_inertia_ratio,
        },
        Check {
            what: "CoM offset, POIs, Ixx − Iyy within tolerance".into(),
            value: format!(
                "largest |residual|/tolerance {}",
                sig(best.config.residuals.iter().map(|r| r.abs()).fold(0.0, f64::max), 2)
            ),
            limit: "≤ 1".into(),
            pass: meets_targets(&best.config),
        },
    ];
    let overall = checks.iter().all(|c| c.pass);
    let mut verdict = Table::new(&["requirement", "recommended configuration", "limit", "verdict"]);
    for c in &checks {
        verdict.row(vec![c.what.clone(), c.value.clone(), c.limit.clone(), pf(c.pass)]);
    }

    // ---- Measurement.
    let mut sets = Table::new(&["set", "n", "mean (s)", "std (s)", "u(mean) (s)", "flags"]);
    for st in d.session.sets.values() {
        let mut flags: Vec<String> = st
            .outlier_lines
            .iter()
            .map(|l| format!("outlier at line {l} (kept)"))
            .collect();
        flags.extend(st.excluded_lines.iter().map(|l| format!("line {l} excluded")));
        if st.from_timestamps {
            flags.push("timestamp fit".into());
        }
        sets.row(vec![
            st.name.clone(),
            st.n.to_string(),
            format!("{:.5}", st.mean_s),
            format!("{:.2e}", st.std_s),
            format!("{:.2e}", st.u_mean_s),
            flags.join("; "),
        ]);
    }
    let mut tensor = Table::new(&["element", "value (kg·m²)", "u (kg·m²)", "MC u (kg·m²)", "resolved"]);
    for (i, name) in ELEMENT_NAMES.iter().enumerate() {
        tensor.row(vec![
            name.to_string(),
            format!("{:.5e}", m.tensor[i]),
            format!("{:.2e}", m.tensor_u[i]),
            m.mc.as_ref().map_or("—".into(), |mc| format!("{:.2e}", mc.u[i])),
            if i < 3 {
                "—".into()
            } else if m.poi_resolved[i - 3] {
                "yes".into()
            } else {
                "NO (|P| < 2u)".into()
            },
        ]);
    }
    let p = &m.principal;
    let principal = format!(
        "Principal moments {} / {} / {} kg·m²; principal-axis tilt from G z {}°; Izz/Ixx = {}, Izz/Iyy = {}; \
         Ixx − Iyy = {} kg·m². Mass {} kg; CoM ({}, {}, {}) mm; table stiffness {} N·m/rad.",
        pm(p.moments[0], p.moments_u[0]),
        pm(p.moments[1], p.moments_u[1]),
        pm(p.moments[2], p.moments_u[2]),
        pm(p.tilt_deg.value, p.tilt_deg.u),
        pm(p.ratio_zz_xx.value, p.ratio_zz_xx.u),
        pm(p.ratio_zz_yy.value, p.ratio_zz_yy.u),
        pm(p.ixx_minus_iyy_kg_m2.value, p.ixx_minus_iyy_kg_m2.u),
        pm(m.mass_kg.value, m.mass_kg.u),
        pm(m.com_m[0].value * 1e3, m.com_m[0].u * 1e3),
        pm(m.com_m[1].value * 1e3, m.com_m[1].u * 1e3),
        pm(m.com_m[2].value * 1e3, m.com_m[2].u * 1e3),
        pm(m.stiffness_nm_per_rad.value, m.stiffness_nm_per_rad.u),
    );
    let mut budget = Table::new(&["input", "Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz"]);
    for b in m.budget.iter().filter(|b| b.share.iter().any(|s| *s >= 0.005)) {
        let mut r = vec![b.input.clone()];
        r.extend(b.share.iter().map(|s| {
            if *s >= 0.005 {
                format!("{:.0} %", s * 100.0)
            } else {
                "·".into()
            }
        }));
        budget.row(r);
    }

    // ---- Design.
    let names = residual_names(&hw.targets);
    let mut cands = Table::new(&[
        "rank",
        "weights",
        "added (g)",
        "residuals / tolerance",
        &format!("κ {} (deg)", level.label()),
        &format!("β {} (deg)", level.label()),
        "pass",
    ]);
    for c in &o.candidates {
        cands.row(vec![
            c.rank.to_string(),
            c.config
                .weights
                .iter()
                .map(|&(h, p)| format!("{} {}", hw.holes[h].id, hw.parts[p].id))
                .collect::<Vec<_>>()
                .join(", "),
            format!("{:.2}", c.config.weights_mass_kg * 1e3),
            names
                .iter()
                .zip(&c.config.residuals)
                .map(|(n, r)| format!("{n} {r:+.2}"))
                .collect::<Vec<_>>()
                .join(", "),
            sig(c.stats.coning_deg.at(level), 3),
            sig(c.stats.b_field_deg.at(level), 3),
            pf(c.passes),
        ]);
    }
    let mut install = Table::new(&["hole", "station", "plane", "part", "material", "mass (g)"]);
    let mut csv = String::from("hole,station,plane,part,material,mass_kg\n");
    for &(h, p) in &best.config.weights {
        let (hole, part) = (&hw.holes[h], &hw.parts[p]);
        install.row(vec![
            hole.id.clone(),
            hole.station.clone(),
            hole.plane.clone(),
            part.id.clone(),
            part.material.clone(),
            format!("{:.2}", part.mass_kg * 1e3),
        ]);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{}",
            hole.id, hole.station, hole.plane, part.id, part.material, part.mass_kg
        );
    }
    let mut before_after = Table::new(&["quantity", "as measured", "after balancing (predicted)"]);
    let ms = &o.measured_mean;
    let mu: Vec<f64> = (0..10).map(|i| o.measured_cov[(i, i)].max(0.0).sqrt()).collect();
    let labels = [
        "Ixx (kg·m²)",
        "Iyy (kg·m²)",
        "Izz (kg·m²)",
        "Pxy (kg·m²)",
        "Pxz (kg·m²)",
        "Pyz (kg·m²)",
        "mass (kg)",
    ];
    for (i, l) in labels.iter().enumerate() {
        let f = |v: f64, u: f64| {
            if i == 6 {
                pm(v, u)
            } else {
                format!("{v:.5e} ± {u:.1e}")
            }
        };
        before_after.row(vec![l.to_string(), f(ms[i], mu[i]), f(pm_state[i], pu[i])]);
    }
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        before_after.row(vec![
            format!("CoM {axis} (mm)"),
            pm(ms[7 + k] * 1e3, mu[7 + k] * 1e3),
            pm(pm_state[7 + k] * 1e3, pu[7 + k] * 1e3),
        ]);
    }
    before_after.row(vec![
        "Izz/Ixx, Izz/Iyy".into(),
        format!("{:.4}, {:.4}", ms[2] / ms[0], ms[2] / ms[1]),
        format!("{:.4}, {:.4}", rx.0, ry.0),
    ]);
    let [cont_line, search_line] = o.design_summary();
    let design_text = format!(
        "{cont_line} {search_line} Residuals are divided by their tolerances (CoM {} mm, POIs {:.1e} kg·m², \
         Ixx − Iyy {:.1e} kg·m²).",
        hw.targets.com_xy_m * 1e3,
        hw.targets.poi_kg_m2,
        hw.targets.ixx_minus_iyy_kg_m2
    );

    // ---- Plots.
    let unb_k: Vec<f64> = o.unbalanced_values.iter().map(|v| v.0).collect();
    let unb_b: Vec<f64> = o.unbalanced_values.iter().map(|v| v.1).collect();
    let rec_k: Vec<f64> = best.values.iter().map(|v| v.0).collect();
    let rec_b: Vec<f64> = best.values.iter().map(|v| v.1).collect();
    let coning_svg = histogram_svg(
        "maximum coning angle κ_max",
        "κ_max (deg)",
        &[
            Series {
                label: "unbalanced",
                values: &unb_k,
            },
            Series {
                label: "recommended",
                values: &rec_k,
            },
        ],
        Some(req.coning_deg),
    )?;
    let bfield_svg = histogram_svg(
        "maximum B-field alignment angle β_max",
        "β_max (deg)",
        &[
            Series {
                label: "unbalanced",
                values: &unb_b,
            },
            Series {
                label: "recommended",
                values: &rec_b,
            },
        ],
        Some(req.b_field_deg),
    )?;
    let trace_svg_s = trace_svg(
        &format!(
            "κ(t), β(t) of run {} (median κ_max), recommended configuration",
            d.trace_run
        ),
        &d.trace,
    )?;
    let holes = map_holes(hw, &best.config.weights);
    let map_svg = hole_map_svg("recommended installation (top view, weights drawn by mass)", &holes)?;
    let stats_k = stats_table(
        &[
            ("unbalanced", &o.unbalanced.coning_deg, req.coning_deg),
            ("floor (perfect correction)", &o.floor.coning_deg, req.coning_deg),
            ("recommended", &best.stats.coning_deg, req.coning_deg),
        ],
        level,
    );
    let stats_b = stats_table(
        &[
            ("unbalanced", &o.unbalanced.b_field_deg, req.b_field_deg),
            ("floor (perfect correction)", &o.floor.b_field_deg, req.b_field_deg),
            ("recommended", &best.stats.b_field_deg, req.b_field_deg),
        ],
        level,
    );

    // ---- Provenance.
    let mut inputs: Vec<PathBuf> = vec![d.session.path.clone(), d.session.periods_path.clone()];
    inputs.extend(d.session.timestamps_path.clone());
    inputs.extend([hw.path.clone(), hw.holes_path.clone(), hw.weights_path.clone()]);
    inputs.extend(d.extra_inputs.iter().cloned());
    let mut prov = Table::new(&["input file", "SHA-256"]);
    let mut prov_json = Vec::new();
    for p in &inputs {
        let h = sha256_file(p)?;
        prov.row(vec![p.display().to_string(), h.clone()]);
        prov_json.push(serde_json::json!({"file": p.display().to_string(), "sha256": h}));
    }
    let date = today_utc();
    let version = env!("CARGO_PKG_VERSION");
    let disp = &hw.dispersion;
    let prov_text = format!(
        "spinbal {version}, report date {date}. Monte Carlo: {} runs per study, seed {} (the same for every study), RK4, \
         {} s at dt = {} s, β measured to the {} axis. Dispersions: rc_std {:.4}, uf {}, residual rates {}/{} °/s, \
         pressure imbalance {} psi, tip-off {} °/s, roll/pointing {}/{}°, velocity error {} (thesis defaults unless \
         the payload file overrides them); mass properties drawn from each configuration's predicted mean and covariance. \
         Measurement: {} Monte Carlo propagation draws. POIs follow Pxy = ∫xy dm.",
        d.runs,
        d.seed,
        hw.simulation.t_final_s,
        hw.simulation.dt_s,
        match hw.ejection.beta_axis {
            crate::dynamics::BetaAxis::Boom => "boom (G z)",
            crate::dynamics::BetaAxis::Principal => "principal (P3)",
        },
        disp.rc_std,
        disp.uf,
        disp.rates.roll_deg_s,
        disp.rates.transverse_deg_s,
        disp.rates.pressure_imbalance_psi,
        disp.rates.tipoff_deg_s,
        disp.pointing.roll_deg,
        disp.pointing.pointing_deg,
        disp.velocity.error,
        m.mc.as_ref().map_or(0, |mc| mc.draws),
    );

    let summary_text = format!(
        "Payload {} — session of {} by {}. Recommended: {} weights, {} g added. Overall verdict: {}. \
         Coning at {} goes from {}° (as measured) to {}° (recommended); the measurement floor is {}°.{}{}",
        if d.session.info.payload.is_empty() {
            hw.name.clone()
        } else {
            d.session.info.payload.clone()
        },
        d.session.info.date,
        d.session.info.operator,
        best.config.weights.len(),
        sig(best.config.weights_mass_kg * 1e3, 3),
        if overall { "PASS" } else { "FAIL" },
        level.label(),
        sig(o.unbalanced.coning_deg.at(level), 3),
        sig(best.stats.coning_deg.at(level), 3),
        sig(o.floor.coning_deg.at(level), 3),
        {
            let r = &o.measured_mean;
            let rho = hw.targets.min_inertia_ratio;
            if r[2] / r[0] < rho || r[2] / r[1] < rho {
                format!(
                    " As measured, the inertia ratios ({:.4}, {:.4}) are below the {rho} design requirement; the weights fix that too.",
                    r[2] / r[0],
                    r[2] / r[1]
                )
            } else {
                String::new()
            }
        },
        o.advice.as_ref().map_or(String::new(), |a| format!(" Advice: {a}")),
    );
    let mut warn = m.warnings.clone();
    warn.extend(o.warnings.iter().cloned());

    let sections = vec![
        Section {
            id: "summary",
            title: "Summary verdict".into(),
            blocks: vec![Block::Para(summary_text), Block::Table(verdict)],
        },
        Section {
            id: "measurement",
            title: "Measurement".into(),
            blocks: vec![
                Block::Para(format!(
                    "Torsion-pendulum session {} ({} sets). Tensor about the CoM, G axes, by least squares over {} orientations; \
                     linear (GUM) and Monte Carlo propagation.",
                    d.session.path.display(),
                    d.session.sets.len(),
                    m.orientations.len()
                )),
                Block::Table(sets),
                Block::Table(tensor),
                Block::Para(principal),
                Block::Para("Uncertainty budget: share of each element's variance from each input (rows below 0.5 % omitted).".into()),
                Block::Table(budget),
            ]
            .into_iter()
            .chain((!warn.is_empty()).then(|| Block::Para(format!("Warnings: {}", warn.join(" · ")))))
            .collect(),
        },
        Section {
            id: "design",
            title: "Balance design".into(),
            blocks: vec![
                Block::Para(design_text),
                Block::Table(cands),
                Block::Para("Recommended installation (also installation.csv):".into()),
                Block::Table(install),
                Block::Para("Mass properties before and after, with standard uncertainties (measurement covariance, weight mass tolerance, hole position tolerance):".into()),
                Block::Table(before_after),
            ],
        },
        Section {
            id: "evidence",
            title: "Monte Carlo evidence".into(),
            blocks: vec![
                Block::Para(format!(
                    "Each study is {} simulated ejections (6-DOF, RK4) with dispersed rates, pointing, velocity and mass properties.",
                    d.runs
                )),
                Block::Figure { file: "coning_hist.svg", caption: "κ_max histograms with log-normal fits and the requirement line.".into() },
                Block::Figure { file: "b_field_hist.svg", caption: "β_max histograms with log-normal fits and the requirement line.".into() },
                Block::Figure { file: "trace.svg", caption: "κ(t) and β(t) of a typical run of the recommended configuration.".into() },
                Block::Para("Coning angle κ_max statistics (95 % confidence intervals; order-statistic intervals for percentiles):".into()),
                Block::Table(stats_k),
                Block::Para("B-field angle β_max statistics:".into()),
                Block::Table(stats_b),
            ],
        },
        Section {
            id: "holes",
            title: "Hole map".into(),
            blocks: vec![Block::Figure { file: "hole_map.svg", caption: "Both correction planes, top view; filled circles are the recommended weights.".into() }],
        },
        Section {
            id: "provenance",
            title: "Provenance".into(),
            blocks: vec![Block::Para(prov_text), Block::Table(prov)],
        },
    ];
    let svgs: [(&str, &String); 4] = [
        ("coning_hist.svg", &coning_svg),
        ("b_field_hist.svg", &bfield_svg),
        ("trace.svg", &trace_svg_s),
        ("hole_map.svg", &map_svg),
    ];
    let svg_of = |f: &str| svgs.iter().find(|(n, _)| *n == f).map_or("", |(_, s)| s.as_str());

    // ---- HTML.
    let title = format!("Balance report — {}", esc(&d.session.info.payload));
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n<header><h1>{title}</h1><p class=\"verdict {}\">{}</p></header>\n<nav>",
        if overall { "pass" } else { "fail" },
        if overall {
            "PASS — the recommended configuration meets every requirement"
        } else {
            "FAIL — see the summary"
        },
    );
    for s in &sections {
        let _ = write!(html, "<a href=\"#{}\">{}</a>", s.id, esc(&s.title));
    }
    html.push_str("</nav>\n<main>\n");
    for s in &sections {
        let _ = writeln!(html, "<section id=\"{}\"><h2>{}</h2>", s.id, esc(&s.title));
        for b in &s.blocks {
            match b {
                Block::Para(t) => {
                    let _ = writeln!(html, "<p>{}</p>", esc(t));
                }
                Block::Table(t) => html.push_str(&t.html()),
                Block::Figure { file, caption } => {
                    let _ = writeln!(
                        html,
                        "<figure data-file=\"{file}\">{}<figcaption>{}</figcaption></figure>",
                        svg_of(file),
                        esc(caption)
                    );
                }
            }
        }
        html.push_str("</section>\n");
    }
    html.push_str("</main>\n</body>\n</html>\n");

    // ---- Markdown.
    let mut md = format!(
        "# Balance report — {}\n\n**{}**\n\n",
        d.session.info.payload,
        if overall { "PASS" } else { "FAIL" }
    );
    for s in &sections {
        let _ = writeln!(md, "## {}\n", s.title);
        for b in &s.blocks {
            match b {
                Block::Para(t) => {
                    let _ = writeln!(md, "{t}\n");
                }
                Block::Table(t) => {
                    let _ = writeln!(md, "{}", t.md());
                }
                Block::Figure { file, caption } => {
                    let _ = writeln!(md, "![{caption}]({file})\n\n*{caption}*\n");
                }
            }
        }
    }

    // ---- JSON.
    let json = serde_json::json!({
        "spinbal_version": version,
        "date": date,
        "verdict": {
            "passes": overall,
            "checks": checks.iter().map(|c| serde_json::json!({"requirement": c.what, "value": c.value, "limit": c.limit, "pass": c.pass})).collect::<Vec<_>>(),
        },
        "provenance": { "inputs": prov_json, "runs": d.runs, "seed": d.seed },
        "measurement": measurement_json(d.session, m),
        "balance": outcome_json(hw, o),
        "trace_run": d.trace_run,
    });
    let json = serde_json::to_string_pretty(&json).unwrap_or_default() + "\n";

    let mut files: Vec<(String, Vec<u8>)> = vec![
        ("report.html".into(), html.into_bytes()),
        ("report.md".into(), md.into_bytes()),
        ("installation.csv".into(), csv.into_bytes()),
        ("report.json".into(), json.into_bytes()),
    ];
    for (n, s) in svgs {
        files.push((n.to_string(), s.as_bytes().to_vec()));
    }
    Ok(files)
}

/// Writes the report files into `dir` (created if missing), each atomically.
pub fn write(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    for (name, bytes) in files {
        let p = dir.join(name);
        crate::io::write_atomic(&p, bytes).map_err(|source| ReportError::Write {
            path: p.clone(),
            source,
        })?;
    }
    Ok(())
}

const CSS: &str = r#"
:root { --ink: #1d2430; --muted: #5b6676; --line: #d8dde5; --pass: #17803d; --fail: #b3261e; --bg: #fbfcfd; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--ink); background: var(--bg); }
header { padding: 24px 40px 12px; border-bottom: 1px solid var(--line); background: #fff; }
h1 { margin: 0 0 8px; font-size: 24px; }
h2 { margin: 32px 0 12px; font-size: 19px; border-bottom: 2px solid var(--line); padding-bottom: 4px; }
.verdict { display: inline-block; margin: 4px 0; padding: 6px 14px; border-radius: 6px; font-weight: 600; color: #fff; }
.verdict.pass { background: var(--pass); } .verdict.fail { background: var(--fail); }
nav { padding: 8px 40px; background: #fff; border-bottom: 1px solid var(--line); position: sticky; top: 0; }
nav a { margin-right: 18px; color: var(--muted); text-decoration: none; font-size: 14px; }
main { padding: 0 40px 40px; max-width: 1180px; }
p { max-width: 980px; }
table { border-collapse: collapse; margin: 10px 0 18px; font-size: 13px; background: #fff; }
th, td { border: 1px solid var(--line); padding: 4px 8px; text-align: left; vertical-align: top; }
th { background: #eef1f5; font-weight: 600; }
td.pass { color: var(--pass); font-weight: 700; } td.fail { color: var(--fail); font-weight: 700; }
figure { margin: 12px 0 20px; } figure svg { max-width: 100%; height: auto; border: 1px solid var(--line); background: #fff; }
figcaption { color: var(--muted); font-size: 13px; }
@media print { nav { display: none; } body { background: #fff; } section { break-inside: avoid-page; } h2 { break-after: avoid; } }
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), "1970-01-01");
        assert_eq!(civil_from_days(20_799), "2026-12-12");
        assert_eq!(civil_from_days(11_016), "2000-02-29");
    }

    #[test]
    fn number_formats() {
        assert_eq!(pm(0.30998, 0.00019), "0.30998 ± 0.00019");
        assert_eq!(sig(1.2345e-7, 3), "1.23e-7");
        assert_eq!(sig(12.345, 3), "12.3");
        assert_eq!(esc("<a&b>"), "&lt;a&amp;b&gt;");
    }
}
