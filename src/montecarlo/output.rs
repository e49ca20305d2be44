//! The study's CSV outputs (`simulate --trace`, `--save-runs`), written with the csv
//! crate so every file spinbal writes reads back as CSV.

use super::StudyRuns;
use crate::dynamics::TraceSample;
use serde::Serialize;

#[derive(Serialize)]
struct TraceRow {
    t_s: f64,
    kappa_deg: f64,
    beta_deg: f64,
    omega1_rad_s: f64,
    omega2_rad_s: f64,
    omega3_rad_s: f64,
}

#[derive(Serialize)]
struct RunRow {
    run: u64,
    kappa_max_deg: f64,
    beta_max_deg: f64,
}

fn to_csv<T: Serialize>(rows: impl Iterator<Item = T>) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        // NOTE: serialising plain numbers into memory cannot fail.
        let _ = w.serialize(r);
    }
    w.into_inner().unwrap_or_default()
}

/// κ(t), β(t) and the body rates of one run, one row per sample.
pub fn trace_csv(trace: &[TraceSample]) -> Vec<u8> {
    to_csv(trace.iter().map(|s| TraceRow {
        t_s: s.t_s,
        kappa_deg: s.kappa_deg,
        beta_deg: s.beta_deg,
        omega1_rad_s: s.omega_p_rad_s[0],
        omega2_rad_s: s.omega_p_rad_s[1],
        omega3_rad_s: s.omega_p_rad_s[2],
    }))
}

/// Every run's κ_max and β_max, with its run index.
pub fn runs_csv(runs: &StudyRuns) -> Vec<u8> {
    to_csv(runs.kappa_beta_deg.iter().enumerate().map(|(i, (k, b))| RunRow {
        run: runs.first + i as u64,
        kappa_max_deg: *k,
        beta_max_deg: *b,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_csv_reads_back() {
        let r = StudyRuns {
            first: 5,
            kappa_beta_deg: vec![(1.5, 2.5), (f64::NAN, 3.0)],
            rejections: 0,
            non_major_axis_runs: 0,
            max_quat_norm_drift: 0.0,
        };
        let bytes = runs_csv(&r);
        let mut rdr = csv::Reader::from_reader(bytes.as_slice());
        assert_eq!(rdr.headers().unwrap(), vec!["run", "kappa_max_deg", "beta_max_deg"]);
        let rows: Vec<csv::StringRecord> = rdr.records().map(|x| x.unwrap()).collect();
        assert_eq!(&rows[0][0], "5");
        assert_eq!(rows[0][1].parse::<f64>().unwrap(), 1.5);
        assert_eq!(rows.len(), 2);
    }
}
