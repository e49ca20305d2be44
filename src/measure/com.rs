//! Centre of mass from a three-load-cell table in two mountings (docs/measurement.md).
//!
//! The table rests on load cells at (x_i, y_i) in the table plane. With the body
//! mounted, tare-corrected readings W_i (kg) give the CoM in the table plane,
//!
//! ```text
//! x̄ = Σ W_i x_i / Σ W_i,   ȳ = Σ W_i y_i / Σ W_i,   m = Σ W_i
//! ```
//!
//! Each mounting says where the table's origin and in-plane axes lie in G, so
//! (c − o)·e_x = x̄ and (c − o)·e_y = ȳ: two equations in the CoM c. Two mountings
//! with different vertical body axes give four equations for three unknowns, solved
//! by least squares; the residual is the consistency check. Uncertainty: the reading
//! uncertainty propagated linearly (GUM) through the whole chain.

use crate::propagation::propagate_linear;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::Deserialize;
use thiserror::Error;

/// Errors in load-cell CoM input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ComError {
    /// Bad geometry or readings.
    #[error("{0}")]
    Invalid(String),
}

/// `[com_load_cells]` in a session file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoadCellSpec {
    /// Load-cell positions in the table plane (m), three or more.
    pub cells_m: Vec<[f64; 2]>,
    /// Standard uncertainty of one reading (kg).
    pub reading_u_kg: f64,
    /// The mountings (at least two, with different body axes vertical).
    pub mounting: Vec<MountingSpec>,
}

/// One mounting of the body on the CoM table.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MountingSpec {
    /// Free-text name (e.g. "z up").
    pub name: String,
    /// Readings of the empty fixture (kg), one per cell.
    pub tare_kg: Vec<f64>,
    /// Readings with the body mounted (kg), one per cell.
    pub loaded_kg: Vec<f64>,
    /// Table origin in G (m).
    #[serde(deserialize_with = "crate::io::exact_array")]
    pub origin_g_m: [f64; 3],
    /// Table +x axis as a direction in G.
    #[serde(deserialize_with = "crate::io::exact_array")]
    pub table_x_g: [f64; 3],
    /// Table +y axis as a direction in G.
    #[serde(deserialize_with = "crate::io::exact_array")]
    pub table_y_g: [f64; 3],
}

/// CoM, mass and their uncertainty from load cells.
#[derive(Debug, Clone, PartialEq)]
pub struct ComResult {
    /// CoM in G (m).
    pub com_g_m: Vector3<f64>,
    /// Covariance of the CoM (m²).
    pub covariance_m2: Matrix3<f64>,
    /// Mean of the mountings' total masses (kg).
    pub mass_kg: f64,
    /// Its standard uncertainty (kg).
    pub mass_u_kg: f64,
    /// RMS residual of the least-squares CoM (m): the consistency check.
    pub residual_rms_m: f64,
    /// Warnings (inconsistent mountings).
    pub warnings: Vec<String>,
}

/// Computes the CoM from load-cell readings (module docs).
pub fn com_from_load_cells(spec: &LoadCellSpec) -> Result<ComResult, ComError> {
    check_spec(spec)?;
    let nc = spec.cells_m.len();
    let frames = spec
        .mounting
        .iter()
        .map(|m| table_frame(m, nc))
        .collect::<Result<Vec<_>, _>>()?;
    check_geometry(&frames)?;
    // Inputs: every reading (tare and loaded), independent, u = reading_u_kg.
    let mut x = Vec::new();
    for m in &spec.mounting {
        x.extend(&m.tare_kg);
        x.extend(&m.loaded_kg);
    }
    let f = |x: &DVector<f64>| com_model(x, &frames, &spec.cells_m);
    let xv = DVector::from_vec(x.clone());
    let cov = DMatrix::from_diagonal_element(x.len(), x.len(), spec.reading_u_kg.powi(2));
    let lin = propagate_linear(&f, &xv, &cov);
    let v = &lin.value;
    if !(v[3].is_finite() && v[3] > 0.0) {
        return Err(ComError::Invalid(
            "the tare-corrected readings do not add up to a positive mass".into(),
        ));
    }
    let c = Matrix3::from_fn(|i, j| lin.covariance[(i, j)]);
    Ok(ComResult {
        com_g_m: Vector3::new(v[0], v[1], v[2]),
        covariance_m2: c,
        mass_kg: v[3],
        mass_u_kg: lin.covariance[(3, 3)].max(0.0).sqrt(),
        residual_rms_m: v[4],
        warnings: consistency_warning(v[4], &c).into_iter().collect(),
    })
}

/// At least three cells, two mountings and a non-negative reading uncertainty.
fn check_spec(spec: &LoadCellSpec) -> Result<(), ComError> {
    let nc = spec.cells_m.len();
    if nc < 3 {
        return Err(ComError::Invalid(format!(
            "cells_m has {nc} cells; at least 3 are needed"
        )));
    }
    if spec.mounting.len() < 2 {
        return Err(ComError::Invalid(format!(
            "{} mounting(s); two with different body axes vertical are needed for all three coordinates",
            spec.mounting.len()
        )));
    }
    if !(spec.reading_u_kg.is_finite() && spec.reading_u_kg >= 0.0) {
        return Err(ComError::Invalid(format!(
            "reading_u_kg = {} must be non-negative",
            spec.reading_u_kg
        )));
    }
    Ok(())
}

/// A mounting's table in G: unit in-plane axes and the table origin (m).
#[derive(Debug, Clone, Copy)]
struct TableFrame {
    x_g: Vector3<f64>,
    y_g: Vector3<f64>,
    origin_g_m: Vector3<f64>,
}

/// One mounting's readings (one per cell, finite) and its table frame.
fn table_frame(m: &MountingSpec, nc: usize) -> Result<TableFrame, ComError> {
    if m.tare_kg.len() != nc || m.loaded_kg.len() != nc {
        return Err(ComError::Invalid(format!(
            "mounting \"{}\": tare_kg and loaded_kg need {nc} readings each (one per cell)",
            m.name
        )));
    }
    if m.tare_kg.iter().chain(&m.loaded_kg).any(|v| !v.is_finite()) {
        return Err(ComError::Invalid(format!(
            "mounting \"{}\": readings must be finite",
            m.name
        )));
    }
    let ex = Vector3::from(m.table_x_g);
    let ey = Vector3::from(m.table_y_g);
    if ex.norm() < 1e-9 || ey.norm() < 1e-9 || (ex.normalize().dot(&ey.normalize())).abs() > 1e-6 {
        return Err(ComError::Invalid(format!(
            "mounting \"{}\": table_x_g and table_y_g must be non-zero and perpendicular",
            m.name
        )));
    }
    Ok(TableFrame {
        x_g: ex.normalize(),
        y_g: ey.normalize(),
        origin_g_m: Vector3::from(m.origin_g_m),
    })
}

/// The rows e_x, e_y of every mounting (2 n × 3): the CoM's least-squares design.
fn axis_matrix(frames: &[TableFrame]) -> DMatrix<f64> {
    DMatrix::from_fn(2 * frames.len(), 3, |r, c| {
        if r % 2 == 0 {
            frames[r / 2].x_g[c]
        } else {
            frames[r / 2].y_g[c]
        }
    })
}

/// Geometry check: the rows (e_x, e_y of every mounting) must span 3-D.
fn check_geometry(frames: &[TableFrame]) -> Result<(), ComError> {
    let sv = axis_matrix(frames).svd(false, false).singular_values;
    if sv.min() < 1e-6 * sv.max() {
        return Err(ComError::Invalid(
            "the mountings do not determine all three CoM coordinates (the same body axis is vertical in each)".into(),
        ));
    }
    Ok(())
}

/// The model y = f(x) from every reading (per mounting: tares, then loaded) to the
/// CoM (x, y, z in G), the mean total mass and the RMS residual of the least squares.
fn com_model(x: &DVector<f64>, frames: &[TableFrame], cells: &[[f64; 2]]) -> DVector<f64> {
    let (nm, nc) = (frames.len(), cells.len());
    let mut rhs = DVector::zeros(2 * nm);
    let mut total = 0.0;
    for (k, fr) in frames.iter().enumerate() {
        let base = k * 2 * nc;
        let w: Vec<f64> = (0..nc).map(|i| x[base + nc + i] - x[base + i]).collect();
        let sw: f64 = w.iter().sum();
        let xb = w.iter().zip(cells).map(|(wi, c)| wi * c[0]).sum::<f64>() / sw;
        let yb = w.iter().zip(cells).map(|(wi, c)| wi * c[1]).sum::<f64>() / sw;
        rhs[2 * k] = xb + fr.x_g.dot(&fr.origin_g_m);
        rhs[2 * k + 1] = yb + fr.y_g.dot(&fr.origin_g_m);
        total += sw;
    }
    let a = axis_matrix(frames);
    let sol = (a.transpose() * &a)
        .try_inverse()
        .map(|inv| inv * a.transpose() * &rhs)
        .unwrap_or(DVector::from_element(3, f64::NAN));
    let resid = &a * &sol - &rhs;
    DVector::from_vec(vec![
        sol[0],
        sol[1],
        sol[2],
        total / nm as f64,
        resid.norm() / (2.0 * nm as f64).sqrt(),
    ])
}

/// A warning when the mountings disagree: the RMS residual above 3 times the CoM's
/// overall standard uncertainty.
// NOTE: 3 u, the same k as the other consistency checks (E_n, triangle margins).
fn consistency_warning(residual_rms_m: f64, c: &Matrix3<f64>) -> Option<String> {
    let u_scale = (c[(0, 0)] + c[(1, 1)] + c[(2, 2)]).sqrt().max(1e-12);
    (residual_rms_m > 3.0 * u_scale).then(|| {
        format!(
            "load-cell mountings disagree: CoM residual {:.3} mm RMS vs {:.3} mm uncertainty — check the mounting geometry",
            residual_rms_m * 1e3,
            u_scale * 1e3
        )
    })
}

/// The forward model for three cells: tare-corrected readings (kg) that a body of mass
/// `mass_kg` with CoM `com_g_m` (G) produces in a mounting whose table origin is `o`
/// and in-plane axes `ex`, `ey` (G). The inverse of [`com_from_load_cells`]; used to
/// synthesise readings in tests and examples. `None` if the cells are collinear.
pub fn three_cell_readings(
    cells_m: &[[f64; 2]; 3],
    com_g_m: &Vector3<f64>,
    mass_kg: f64,
    ex: &Vector3<f64>,
    ey: &Vector3<f64>,
    o: &Vector3<f64>,
) -> Option<[f64; 3]> {
    let (xb, yb) = ((com_g_m - o).dot(ex), (com_g_m - o).dot(ey));
    let c = cells_m;
    let a = Matrix3::new(1.0, 1.0, 1.0, c[0][0], c[1][0], c[2][0], c[0][1], c[1][1], c[2][1]);
    let w = a.try_inverse()? * Vector3::new(mass_kg, mass_kg * xb, mass_kg * yb);
    Some([w[0], w[1], w[2]])
}

/// Refuses a `[com]` that lies outside the body: for some orientation the shift of the
/// parallel-axis theorem, M d⊥² (d⊥ the CoM's distance from the shaft axis), is at
/// least the moment measured about the shaft, which would leave a non-positive moment
/// about the CoM. `shaft` holds each orientation's shaft moment (kg·m²) first. When the
/// CoM read in mm or cm would fit, the error names the unit ([`crate::units::hint`]).
pub fn check_com_scale(
    session: &crate::measure::session::Session,
    shaft: &[(f64, f64)],
) -> Result<(), crate::measure::session::SessionError> {
    if session.com.source != "[com]" {
        return Ok(());
    }
    let inside = |c: &[f64]| {
        let c = Vector3::new(c[0], c[1], c[2]);
        session.orientations.iter().zip(shaft).all(|(o, (i_shaft, _))| {
            let r = c - o.through_g_m;
            let d2 = r.norm_squared() - r.dot(&o.axis_g).powi(2);
            session.mass_kg * d2 < *i_shaft
        })
    };
    let c = session.com.value_g_m;
    if inside(c.as_slice()) {
        return Ok(());
    }
    let hint = crate::units::hint(c.as_slice(), inside, "metres", &crate::units::LENGTH_MISTAKES)
        .unwrap_or_else(|| "check the CoM and the orientations' through_m".to_string());
    Err(crate::measure::session::SessionError::Key {
        path: session.path.clone(),
        key: "com.value_m".into(),
        value: format!("{:?}", [c.x, c.y, c.z]),
        problem: format!(
            "lies outside the body: its distance from a shaft axis gives a parallel-axis shift M·d² larger than the moment measured about that shaft; {hint}"
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Synthesises readings for a known CoM and checks the round trip.
    #[test]
    fn round_trip_two_mountings() {
        let cells = vec![[0.2, 0.0], [-0.1, 0.17], [-0.1, -0.17]];
        let com = Vector3::new(0.00027, -0.00037, 0.00125);
        let m = 3.4;
        let mount = |name: &str, ex: Vector3<f64>, ey: Vector3<f64>, o: Vector3<f64>| {
            let cells3 = [cells[0], cells[1], cells[2]];
            let w = three_cell_readings(&cells3, &com, m, &ex, &ey, &o).unwrap();
            let tare = [0.5, 0.5, 0.5];
            MountingSpec {
                name: name.into(),
                tare_kg: tare.to_vec(),
                loaded_kg: (0..3).map(|i| tare[i] + w[i]).collect(),
                origin_g_m: o.into(),
                table_x_g: ex.into(),
                table_y_g: ey.into(),
            }
        };
        let spec = LoadCellSpec {
            cells_m: cells.clone(),
            reading_u_kg: 1e-4,
            mounting: vec![
                mount("z up", Vector3::x(), Vector3::y(), Vector3::new(0.0, 0.0, -0.1)),
                mount("x up", Vector3::y(), Vector3::z(), Vector3::new(-0.1, 0.0, 0.0)),
            ],
        };
        let r = com_from_load_cells(&spec).unwrap();
        assert!((r.com_g_m - com).norm() < 1e-12, "{:?}", r.com_g_m);
        assert!((r.mass_kg - m).abs() < 1e-12);
        assert!(r.residual_rms_m < 1e-12 && r.warnings.is_empty());
        // u(x̄) ≈ u_W·|x_i − x̄|/m: tens of micrometres here.
        assert!(r.covariance_m2[(0, 0)].sqrt() > 1e-6 && r.covariance_m2[(0, 0)].sqrt() < 1e-4);
        // y appears in both mountings: smaller uncertainty than x.
        assert!(r.covariance_m2[(1, 1)] < r.covariance_m2[(0, 0)]);
        // Same vertical axis twice: refused.
        let mut bad = spec.clone();
        bad.mounting[1] = bad.mounting[0].clone();
        assert!(
            com_from_load_cells(&bad)
                .unwrap_err()
                .to_string()
                .contains("do not determine")
        );
    }
}
