//! What a set of orientations determines (docs/measurement.md, "Partial measurements").
//!
//! Each orientation measures one linear combination a_oᵀe of the six elements
//! e = (Ixx, Iyy, Izz, Pxy, Pxz, Pyz), a_o = `design_row(u_o)`. An element e_i is
//! determined when its unit vector lies in the row space of A = [a_o]: then every
//! least-squares solution gives it the same value, the minimum-norm one included.
//! Three axes in the x–z plane (x, z and a 45° axis) determine Ixx, Izz and Pxz; one
//! 45° axis alone only the combination ½Ixx + ½Izz − Pxz.

use crate::inertia::ELEMENT_NAMES;
use crate::measure::tensor::{DEPENDENT_AXES_SV_RATIO, design_row};
use nalgebra::{DMatrix, DVector, Matrix6, Vector3, Vector6};

/// What the design matrix of a set of axes determines.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Determination {
    /// Rank of the design matrix (6: the full tensor).
    pub rank: usize,
    /// Per element (Ixx, Iyy, Izz, Pxy, Pxz, Pyz): determined.
    pub determined: [bool; 6],
    /// Combinations determined beyond the determined elements (a basis, each scaled
    /// so that its largest coefficient is ±1).
    pub combinations: Vec<[f64; 6]>,
    /// An orthonormal basis of the row space (`rank` vectors of six elements).
    #[serde(skip)]
    pub basis: Vec<[f64; 6]>,
}

impl Determination {
    /// Whether the full tensor is determined.
    pub fn full(&self) -> bool {
        self.rank == 6
    }

    /// The names of the undetermined elements.
    pub fn missing(&self) -> Vec<&'static str> {
        (0..6)
            .filter(|&i| !self.determined[i])
            .map(|i| ELEMENT_NAMES[i])
            .collect()
    }

    /// The names of the determined elements.
    pub fn present(&self) -> Vec<&'static str> {
        (0..6)
            .filter(|&i| self.determined[i])
            .map(|i| ELEMENT_NAMES[i])
            .collect()
    }
}

/// A projector's diagonal at least this close to 1 marks a determined element.
// NOTE: the projector is built from an SVD (round-off ~1e-15); an element only nearly
// in the row space (an axis a hundredth of a degree off a plane) is amplified by the
// inverse of that distance, so 1e-9 accepts round-off and nothing else.
const DETERMINED_TOL: f64 = 1e-9;

/// The row space of the design matrix of `axes` (its right singular vectors above
/// [`DEPENDENT_AXES_SV_RATIO`] of the largest singular value).
fn row_space(axes: &[Vector3<f64>]) -> Vec<Vector6<f64>> {
    if axes.is_empty() {
        return Vec::new();
    }
    let a = DMatrix::from_fn(axes.len(), 6, |r, c| design_row(&axes[r])[c]);
    // NOTE: AᵀA is 6×6 whatever the number of axes; its eigenvectors are A's right
    // singular vectors and its eigenvalues their squares.
    let ata = Matrix6::from_fn(|r, c| a.column(r).dot(&a.column(c)));
    let eig = ata.symmetric_eigen();
    let top = eig.eigenvalues.max();
    (0..6)
        .filter(|&k| eig.eigenvalues[k] > (DEPENDENT_AXES_SV_RATIO).powi(2) * top)
        .map(|k| eig.eigenvectors.column(k).into_owned())
        .collect()
}

/// What `axes` determine.
pub fn determination(axes: &[Vector3<f64>]) -> Determination {
    let basis = row_space(axes);
    let p: Matrix6<f64> = basis.iter().map(|v| v * v.transpose()).sum();
    let determined: [bool; 6] = std::array::from_fn(|i| p[(i, i)] > 1.0 - DETERMINED_TOL);
    let mut q = p;
    for i in (0..6).filter(|&i| determined[i]) {
        q[(i, i)] -= 1.0;
    }
    let eig = q.symmetric_eigen();
    let mut combinations: Vec<[f64; 6]> = (0..6)
        .filter(|&k| eig.eigenvalues[k] > 0.5)
        .map(|k| {
            let v = eig.eigenvectors.column(k);
            let big = v
                .iter()
                .copied()
                .fold(0.0f64, |m, c| if c.abs() > m.abs() { c } else { m });
            std::array::from_fn(|i| {
                let c = v[i] / big;
                if c.abs() < 1e-12 { 0.0 } else { c }
            })
        })
        .collect();
    combinations.sort_by(|a, b| {
        b.iter()
            .map(|c| c.abs())
            .sum::<f64>()
            .total_cmp(&a.iter().map(|c| c.abs()).sum())
    });
    Determination {
        rank: basis.len(),
        determined,
        combinations,
        basis: basis.iter().map(|v| std::array::from_fn(|i| v[i])).collect(),
    }
}

/// A combination in words, e.g. `0.5 Ixx + 0.5 Izz − Pxz`.
pub fn combination_text(c: &[f64; 6]) -> String {
    let mut out = String::new();
    for (i, &v) in c.iter().enumerate().filter(|(_, v)| **v != 0.0) {
        let sign = if v < 0.0 { "−" } else { "+" };
        let mag = v.abs();
        // NOTE: three decimals name a combination; its value is printed elsewhere.
        let coef = if (mag - 1.0).abs() < 1e-9 {
            String::new()
        } else {
            format!("{} ", (mag * 1e3).round() / 1e3)
        };
        if out.is_empty() {
            out = format!("{}{coef}{}", if v < 0.0 { "−" } else { "" }, ELEMENT_NAMES[i]);
        } else {
            out.push_str(&format!(" {sign} {coef}{}", ELEMENT_NAMES[i]));
        }
    }
    out
}

/// The weighted least-squares operator L (6 × n) with e = L·I for the about-CoM MOIs
/// I and weights `w`: (AᵀWA)⁻¹AᵀW for a full design; for a partial one (`basis` V, an
/// orthonormal basis of the nominal row space) the solution within that space,
/// e = V z with z = (CᵀWC)⁻¹CᵀW I, C = AV — the minimum-norm solution for the nominal
/// axes, which gives every determined element its unique value.
///
/// NOTE: the solution stays in the nominal row space for tilted axes too: an in-plane
/// axis tilted out of its plane would otherwise add a tiny singular value and fit the
/// readings exactly through an undetermined element amplified by 1/tilt.
pub(crate) fn least_squares_operator(a: &DMatrix<f64>, w: &DVector<f64>, d: &Determination) -> Option<DMatrix<f64>> {
    let wd = DMatrix::from_diagonal(w);
    if d.full() {
        let aw = a.transpose() * wd;
        return (&aw * a).try_inverse().map(|inv| inv * &aw);
    }
    let v = DMatrix::from_fn(6, d.basis.len(), |r, c| d.basis[c][r]);
    let c = a * &v;
    let cw = c.transpose() * wd;
    (&cw * &c).try_inverse().map(|inv| v * inv * cw)
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = std::f64::consts::FRAC_1_SQRT_2;

    #[test]
    fn the_six_thesis_axes_determine_everything() {
        let axes = [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            Vector3::new(R, R, 0.0),
            Vector3::new(R, 0.0, R),
            Vector3::new(0.0, R, R),
        ];
        let d = determination(&axes);
        assert!(d.full() && d.determined.iter().all(|&b| b) && d.combinations.is_empty());
    }

    #[test]
    fn three_axes_in_the_xz_plane_determine_ixx_izz_pxz() {
        let d = determination(&[Vector3::x(), Vector3::z(), Vector3::new(R, 0.0, R)]);
        assert_eq!(d.rank, 3);
        assert_eq!(d.determined, [true, false, true, false, true, false]);
        assert!(d.combinations.is_empty());
        assert_eq!(d.missing(), ["Iyy", "Pxy", "Pyz"]);
    }

    #[test]
    fn one_diagonal_axis_determines_a_combination_only() {
        let d = determination(&[Vector3::new(R, 0.0, R)]);
        assert_eq!(d.rank, 1);
        assert_eq!(d.determined, [false; 6]);
        assert_eq!(d.combinations.len(), 1);
        assert_eq!(combination_text(&d.combinations[0]), "−0.5 Ixx − 0.5 Izz + Pxz");
    }

    #[test]
    fn the_minimum_norm_solution_gives_the_determined_values() {
        // J = diag(1, 2, 3) with Pxz = 0.1: the x–z plane's three MOIs.
        let e = [1.0, 2.0, 3.0, 0.0, 0.1, 0.0];
        let axes = [Vector3::x(), Vector3::z(), Vector3::new(R, 0.0, R)];
        let a = DMatrix::from_fn(3, 6, |r, c| design_row(&axes[r])[c]);
        let i = &a * DVector::from_row_slice(&e);
        let l = least_squares_operator(&a, &DVector::from_element(3, 1.0), &determination(&axes)).unwrap();
        let got = l * i;
        for k in [0, 2, 4] {
            assert!((got[k] - e[k]).abs() < 1e-12, "{k}: {}", got[k]);
        }
    }
}
