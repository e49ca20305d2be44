//! The measurement's tables, built once: the terminal (`spinbal measure`) and the
//! report's measurement section (HTML and Markdown) render these same cells, every
//! value with an uncertainty rounded to it ([`crate::format::pm`]).

use crate::format::{MISSING, Table, interval_at_u, pm, sig};
use crate::inertia::ELEMENT_NAMES;
use crate::measure::pendulum::SetStats;
use crate::measure::prior::{EN_FLAG, PriorSummary};
use crate::measure::session::Session;
use crate::measure::tensor::Measurement;

/// What a period set's row notes: a timestamp fit, its damping, outliers kept, lines
/// excluded, fewer than ten repeats.
pub fn set_flags(st: &SetStats) -> String {
    let mut flags = Vec::new();
    if st.from_timestamps {
        flags.push("timestamp fit".to_string());
    }
    if let Some(z) = st.damping_ratio {
        flags.push(format!("ζ = {}", sig(z, 2)));
    }
    flags.extend(st.outlier_lines.iter().map(|l| format!("outlier at line {l} (kept)")));
    flags.extend(st.excluded_lines.iter().map(|l| format!("line {l} excluded")));
    // NOTE: ten repeats is the template's default; fewer leave u(mean) on few degrees
    // of freedom.
    if st.n < 10 && !st.from_timestamps {
        flags.push("fewer than 10 repeats".into());
    }
    flags.join("; ")
}

/// The period sets: n, mean ± u(mean), standard deviation, flags.
pub fn sets_table(s: &Session) -> Table {
    let mut t = Table::new(&["set", "n", "mean ± u(mean) (s)", "std (s)", "flags"]);
    for st in s.sets.values() {
        t.row(vec![
            st.name.clone(),
            st.n.to_string(),
            pm(st.mean_s, st.u_mean_s),
            sig(st.std_s, 2),
            set_flags(st),
        ]);
    }
    t
}

/// The six tensor elements about the CoM: linear (GUM) value ± u, relative u, the
/// Monte Carlo value ± u and 95 % interval, and whether a POI is resolved.
pub fn tensor_table(m: &Measurement) -> Table {
    let mut t = Table::new(&[
        "element",
        "value ± u (kg·m²)",
        "u/|value|",
        "Monte Carlo value ± u (kg·m²)",
        "Monte Carlo 95 % interval (kg·m²)",
        "note",
    ]);
    for (i, name) in ELEMENT_NAMES.iter().enumerate() {
        if !m.determination.determined[i] {
            t.row(vec![
                name.to_string(),
                "not determined".into(),
                MISSING.into(),
                MISSING.into(),
                MISSING.into(),
                "partial measurement".into(),
            ]);
            continue;
        }
        let note = if i >= 3 && !m.poi_resolved[i - 3] {
            "not resolved (|P| < 2u)"
        } else {
            ""
        };
        let (mc_value, mc_interval) = m.mc.as_ref().map_or((MISSING.into(), MISSING.into()), |mc| {
            (
                pm(mc.value[i], mc.u[i]),
                interval_at_u(mc.interval95[i][0], mc.interval95[i][1], mc.u[i]),
            )
        });
        t.row(vec![
            name.to_string(),
            pm(m.tensor[i], m.tensor_u[i]),
            format!("{} %", sig(100.0 * m.tensor_u[i] / m.tensor[i].abs(), 2)),
            mc_value,
            mc_interval,
            note.to_string(),
        ]);
    }
    t
}

/// A CAD prior beside the measurement: every entry measured, CAD and fused with its u,
/// E_n, and whether it was fused (|E_n| beyond [`EN_FLAG`] named).
pub fn prior_table(p: &PriorSummary) -> Table {
    let mut t = Table::new(&["quantity", "measured ± u", "CAD ± u", "fused ± u", "E_n", "note"]);
    for r in &p.rows {
        let flag = r.en.is_some_and(|e| e.abs() > EN_FLAG);
        t.row(vec![
            r.quantity.clone(),
            pm(r.measured, r.measured_u),
            match (r.cad, r.cad_u) {
                (Some(v), Some(u)) => pm(v, u),
                _ => MISSING.into(),
            },
            pm(r.fused, r.fused_u),
            r.en.map_or(MISSING.into(), |e| format!("{e:+.2}")),
            match (r.used, flag) {
                (true, true) => "fused; |E_n| > 3: likely error".into(),
                (false, true) => "|E_n| > 3: likely error".into(),
                (true, false) => "fused".into(),
                (false, false) => String::new(),
            },
        ]);
    }
    t
}
