//! Provenance: build identifier, Monte Carlo set-up, dispersions, and the SHA-256
//! of every input file.

use super::{Ctx, section};
use crate::format::sig;
use crate::report::ReportError;
use crate::report::render::{Block, Section, Table};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::path::Path;

/// The build identifier `build.rs` sets: git revision when known, and a SHA-256 of
/// the sources.
pub const BUILD_ID: &str = env!("SPINBAL_BUILD_ID");
/// Package version and build identifier, as the report prints them.
pub const BUILD_ID_SHORT: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("SPINBAL_BUILD_ID"), ")");

/// One input file and its checksum (`report.json` `provenance.inputs`).
#[derive(Debug, Clone, Serialize)]
pub struct Input {
    pub file: String,
    pub sha256: String,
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

/// Every input file of the report with its checksum: session, periods, timestamps,
/// payload, holes, weights, and the extra inputs.
pub fn inputs(d: &crate::report::ReportData) -> Result<Vec<Input>, ReportError> {
    let hw = d.hw;
    let mut paths = vec![d.session.path.clone(), d.session.periods_path.clone()];
    paths.extend(d.session.timestamps_path.clone());
    paths.extend([hw.path.clone(), hw.holes_path.clone(), hw.weights_path.clone()]);
    paths.extend(d.extra_inputs.iter().cloned());
    paths
        .iter()
        .map(|p| {
            Ok(Input {
                file: p.display().to_string(),
                sha256: sha256_file(p)?,
            })
        })
        .collect()
}

pub fn provenance(c: &Ctx, inputs: &[Input], date: &str) -> Section {
    let mut t = Table::new(&["input file", "SHA-256"]);
    for i in inputs {
        t.row(vec![i.file.clone(), i.sha256.clone()]);
    }
    let mut s = section("provenance");
    s.blocks = vec![
        Block::Para(format!(
            "Built by spinbal {} ({BUILD_ID}); report date {date}.",
            env!("CARGO_PKG_VERSION")
        )),
        Block::Para(setup_text(c)),
        Block::Table(t),
    ];
    s
}

fn setup_text(c: &Ctx) -> String {
    let (d, hw) = (c.d, c.d.hw);
    let disp = &hw.dispersion;
    format!(
        "Monte Carlo: {} runs per study, seed {} (the same for every study), {} integrator, {} s at dt = {} s, \
         β measured to the {} axis. Dispersions: rc_std {}, uf {}, residual rates {}/{} °/s, pressure imbalance {} psi, \
         tip-off {} °/s, roll/pointing {}/{}°, velocity error {} (thesis defaults unless the payload file overrides \
         them); mass properties drawn from each configuration's predicted mean and covariance. Measurement: {}. \
         POIs follow Pxy = ∫xy dm.",
        d.runs,
        d.seed,
        hw.simulation.integrator.name(),
        hw.simulation.t_final_s,
        hw.simulation.dt_s,
        match hw.ejection.beta_axis {
            crate::dynamics::BetaAxis::Boom => "boom (G z)",
            crate::dynamics::BetaAxis::Principal => "principal (P3)",
        },
        sig(disp.rc_std, 4),
        sig(disp.uf, 4),
        sig(disp.rates.roll_deg_s, 4),
        sig(disp.rates.transverse_deg_s, 4),
        sig(disp.rates.pressure_imbalance_psi, 4),
        sig(disp.rates.tipoff_deg_s, 4),
        sig(disp.pointing.roll_deg, 4),
        sig(disp.pointing.pointing_deg, 4),
        sig(disp.velocity.error, 4),
        match &d.measurement.mc {
            Some(mc) => format!("{} Monte Carlo propagation draws", mc.draws),
            None => "linear propagation only (no Monte Carlo draws)".into(),
        },
    )
}
