//! Inertia tensors, the POI sign convention, and the principal frame.
//!
//! # Conventions
//!
//! All tensors are about the centre of mass (CoM), in payload-geometry (G) axes,
//! in kg·m². Products of inertia (POIs) follow **Pxy = ∫ x y dm**, so the tensor is
//!
//! ```text
//!     J = | Ixx  −Pxy  −Pxz |
//!         | −Pxy  Iyy  −Pyz |
//!         | −Pxz −Pyz   Izz |
//! ```
//!
//! The thesis (and its MATLAB code) writes the *tensor elements* J_xy as "Ixy";
//! [`tensor_from_thesis_elements`] takes numbers in that convention.
//!
//! The six unique elements are always ordered `Ixx, Iyy, Izz, Pxy, Pxz, Pyz`
//! ([`ELEMENT_NAMES`]).

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

/// Names of the six unique tensor elements, in the order used everywhere.
pub const ELEMENT_NAMES: [&str; 6] = ["Ixx", "Iyy", "Izz", "Pxy", "Pxz", "Pyz"];

/// Errors from inertia-tensor operations.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum InertiaError {
    /// An element is NaN or infinite.
    #[error("inertia tensor element {name} is not finite ({value})")]
    NotFinite { name: &'static str, value: f64 },
    /// The tensor has a non-positive eigenvalue.
    #[error("inertia tensor is not positive definite (smallest principal moment {min_moment_kg_m2:.6e} kg·m²)")]
    NotPositiveDefinite { min_moment_kg_m2: f64 },
    /// The principal moments violate I_a + I_b ≥ I_c.
    #[error(
        "inertia tensor violates the triangle inequality: {a} + {b} = {sum:.6e} < {c} = {value:.6e} kg·m² (no real body has these moments)"
    )]
    Triangle {
        a: &'static str,
        b: &'static str,
        c: &'static str,
        sum: f64,
        value: f64,
    },
}

/// Builds J (kg·m², G axes, about the CoM) from moments and POIs in this crate's
/// convention (Pxy = ∫ x y dm, tensor element −Pxy).
///
/// ```
/// let j = spinbal::inertia::tensor_from_elements(&[0.0106, 0.0106, 0.0133, 1.3e-5, -2.6e-5, 5.5e-5]);
/// assert_eq!(j[(0, 1)], -1.3e-5);
/// ```
pub fn tensor_from_elements(e: &[f64; 6]) -> Matrix3<f64> {
    let [ixx, iyy, izz, pxy, pxz, pyz] = *e;
    Matrix3::new(ixx, -pxy, -pxz, -pxy, iyy, -pyz, -pxz, -pyz, izz)
}

/// Builds J from the thesis' tensor elements: `(Ixx, Iyy, Izz, Ixy, Ixz, Iyz)` where
/// "Ixy" *is* the tensor element (MATLAB `[[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], …]`).
pub fn tensor_from_thesis_elements(ixx: f64, iyy: f64, izz: f64, ixy: f64, ixz: f64, iyz: f64) -> Matrix3<f64> {
    Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz)
}

/// The six unique elements `[Ixx, Iyy, Izz, Pxy, Pxz, Pyz]` of J (POIs as ∫ x y dm).
pub fn elements(j: &Matrix3<f64>) -> [f64; 6] {
    [
        j[(0, 0)],
        j[(1, 1)],
        j[(2, 2)],
        -0.5 * (j[(0, 1)] + j[(1, 0)]),
        -0.5 * (j[(0, 2)] + j[(2, 0)]),
        -0.5 * (j[(1, 2)] + j[(2, 1)]),
    ]
}

/// `S(d) = |d|² E − d dᵀ`: the inertia tensor of a unit point mass at offset `d` (m),
/// used by the parallel-axis theorem J_O = J_cm + m S(d).
pub fn point_mass_tensor(d: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * d.norm_squared() - d * d.transpose()
}

/// Moment of inertia about the unit axis `u` through the reference point: I_u = uᵀ J u.
pub fn moment_about_axis(j: &Matrix3<f64>, u: &Vector3<f64>) -> f64 {
    (u.transpose() * j * u)[(0, 0)]
}

/// Principal frame of an inertia tensor.
///
/// `c` holds the principal axes P1, P2, P3 as columns written in G (x_G = c·x_P);
/// `moments_kg_m2[i]` is the moment about column i.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrincipalFrame {
    /// Principal moments I1, I2, I3 (kg·m²) about P1, P2, P3.
    pub moments_kg_m2: Vector3<f64>,
    /// Direction-cosine matrix whose columns are P1, P2, P3 in G. Proper (det = +1).
    pub c: Matrix3<f64>,
}

impl PrincipalFrame {
    /// Angle (degrees) between P3 (the spin principal axis) and G z: the principal-axis tilt.
    pub fn tilt_deg(&self) -> f64 {
        self.c[(2, 2)].clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// Rebuilds J_G = c·diag(I)·cᵀ.
    pub fn tensor(&self) -> Matrix3<f64> {
        self.c * Matrix3::from_diagonal(&self.moments_kg_m2) * self.c.transpose()
    }
}

/// Eigen-decomposition J_G = c·diag(I1, I2, I3)·cᵀ with `c` **proper and ordered**:
/// P3 is the eigenvector nearest G z, P1 the remaining one nearest G x, P3 and P1
/// point into the +z and +x half-spaces, and P2 = P3 × P1 completes a right-handed
/// frame.
///
/// NOTE: nalgebra's `symmetric_eigen` returns eigenvalues unsorted and an arbitrary
/// handedness; MATLAB's `eig` sorts ascending and may return det(c) = −1, which flips
/// the sign of the gyroscopic terms. We order by geometry, not by magnitude, so a
/// minor-axis spinner stays a minor-axis spinner (and can be warned about).
pub fn principal_frame(j: &Matrix3<f64>) -> Result<PrincipalFrame, InertiaError> {
    for (k, name) in ELEMENT_NAMES.iter().enumerate() {
        let v = elements(j)[k];
        if !v.is_finite() {
            return Err(InertiaError::NotFinite { name, value: v });
        }
    }
    // NOTE: symmetrise first so round-off asymmetry cannot leak into the eigenvectors.
    let sym = 0.5 * (j + j.transpose());
    let eig = sym.symmetric_eigen();
    let vals = eig.eigenvalues;
    let vecs = eig.eigenvectors;
    let i3 = (0..3)
        .max_by(|&a, &b| vecs[(2, a)].abs().total_cmp(&vecs[(2, b)].abs()))
        .unwrap_or(2);
    let others: Vec<usize> = (0..3).filter(|&k| k != i3).collect();
    let (i1, i2) = if vecs[(0, others[0])].abs() >= vecs[(0, others[1])].abs() {
        (others[0], others[1])
    } else {
        (others[1], others[0])
    };
    let mut p3: Vector3<f64> = vecs.column(i3).into();
    let mut p1: Vector3<f64> = vecs.column(i1).into();
    if p3.z < 0.0 {
        p3 = -p3;
    }
    if p1.x < 0.0 {
        p1 = -p1;
    }
    let p2 = p3.cross(&p1);
    let c = Matrix3::from_columns(&[p1, p2, p3]);
    Ok(PrincipalFrame {
        moments_kg_m2: Vector3::new(vals[i1], vals[i2], vals[i3]),
        c,
    })
}

/// The principal frame reordered as the thesis' MATLAB `eig` returns it: columns by
/// ascending principal moment, column 1 negated if that leaves the frame left-handed.
///
/// Only for replaying the thesis code's initial attitude (`attitude_init =
/// "thesis-code"`); the dynamics are the same in either frame.
pub fn thesis_code_frame(pf: &PrincipalFrame) -> PrincipalFrame {
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| pf.moments_kg_m2[a].total_cmp(&pf.moments_kg_m2[b]));
    let mut c = Matrix3::from_columns(&[pf.c.column(order[0]), pf.c.column(order[1]), pf.c.column(order[2])]);
    if c.determinant() < 0.0 {
        c.set_column(0, &(-c.column(0)));
    }
    PrincipalFrame {
        moments_kg_m2: Vector3::new(
            pf.moments_kg_m2[order[0]],
            pf.moments_kg_m2[order[1]],
            pf.moments_kg_m2[order[2]],
        ),
        c,
    }
}

/// Checks that J is a physically realisable inertia tensor: finite, positive
/// definite, and with principal moments satisfying the triangle inequalities
/// I_a + I_b ≥ I_c (which also implies Ixx + Iyy ≥ Izz and cyclic for the diagonal).
pub fn check_physical(j: &Matrix3<f64>) -> Result<PrincipalFrame, InertiaError> {
    let pf = principal_frame(j)?;
    let m = pf.moments_kg_m2;
    let min = m.min();
    if min <= 0.0 {
        return Err(InertiaError::NotPositiveDefinite { min_moment_kg_m2: min });
    }
    // NOTE: a relative slack of 1e-12 keeps a thin plate (I1 + I2 = I3 exactly) valid.
    let names = ["I1", "I2", "I3"];
    for (a, b, c) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
        let sum = m[a] + m[b];
        if sum < m[c] * (1.0 - 1e-12) {
            return Err(InertiaError::Triangle {
                a: names[a],
                b: names[b],
                c: names[c],
                sum,
                value: m[c],
            });
        }
    }
    Ok(pf)
}

/// Which axis of the body the spin axis (P3) is, in the sense of stability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpinAxisKind {
    /// P3 has the largest moment: stable in the presence of energy dissipation.
    Major,
    /// P3 has the intermediate moment: unstable even for a rigid body.
    Intermediate,
    /// P3 has the smallest moment: stable for a rigid body, unstable with dissipation.
    Minor,
}

/// Classifies the spin axis P3 by its principal moment.
pub fn spin_axis_kind(pf: &PrincipalFrame) -> SpinAxisKind {
    let m = pf.moments_kg_m2;
    if m.z >= m.x && m.z >= m.y {
        SpinAxisKind::Major
    } else if m.z <= m.x && m.z <= m.y {
        SpinAxisKind::Minor
    } else {
        SpinAxisKind::Intermediate
    }
}

/// Worst-case relative POI error from the 45° method (thesis Eqs 4.25–4.27): when
/// every MOI (including the 45° ones) carries the relative error `moi_error`,
///
/// `POI_error = max over pairs (a, b) of moi_error·((I_aa + I_bb) − |I_ab|)/|I_ab|`.
///
/// `thesis_elements` = (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) as tensor elements. Pairs with a
/// zero POI are skipped (their relative error is undefined).
pub fn derived_poi_error(thesis_elements: &[f64; 6], moi_error: f64) -> f64 {
    let [ixx, iyy, izz, ixy, ixz, iyz] = *thesis_elements;
    [(ixx, iyy, ixy), (ixx, izz, ixz), (iyy, izz, iyz)]
        .iter()
        .filter(|(_, _, p)| *p != 0.0)
        .map(|(a, b, p)| moi_error * ((a + b) - p.abs()) / p.abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Rotation3;
    use proptest::prelude::*;

    #[test]
    fn elements_round_trip_and_sign_convention() {
        let e = [0.0106, 0.0107, 0.0133, 1.3e-5, -2.6e-5, 5.5e-5];
        let j = tensor_from_elements(&e);
        assert_eq!(elements(&j), e);
        // A point mass at (1, 1, 0) m has Pxy = ∫xy dm = +1 and tensor element −1.
        let s = point_mass_tensor(&Vector3::new(1.0, 1.0, 0.0));
        assert_eq!(elements(&s)[3], 1.0);
        assert_eq!(s[(0, 1)], -1.0);
    }

    #[test]
    fn diagonal_tensor_gives_identity_frame() {
        let j = Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.0));
        let pf = principal_frame(&j).unwrap();
        assert_relative_eq!(pf.c, Matrix3::identity(), epsilon = 1e-15);
        assert_eq!(pf.moments_kg_m2, Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(pf.tilt_deg(), 0.0);
    }

    #[test]
    fn minor_axis_spinner_keeps_geometric_order() {
        // Izz smallest: P3 must still be the axis nearest z.
        let j = Matrix3::from_diagonal(&Vector3::new(3.0, 2.0, 1.0));
        let pf = principal_frame(&j).unwrap();
        assert_eq!(pf.moments_kg_m2.z, 1.0);
        assert_eq!(spin_axis_kind(&pf), SpinAxisKind::Minor);
    }

    #[test]
    fn derived_poi_error_matches_thesis_values() {
        // Balanced code tensor: 90.56 at 1 % (docs/scenarios.md); CAD tensor: 16.30.
        let bal = [0.010789, 0.010718, 0.013393, 2.67e-6, 2.67e-6, 2.67e-6];
        assert!((derived_poi_error(&bal, 0.01) - 90.56).abs() < 0.01);
        let cad = [0.010601, 0.010601, 0.013255, -1.3e-5, 2.6e-5, -5.5e-5];
        assert!((derived_poi_error(&cad, 0.01) - 16.30).abs() < 0.01);
        assert!((derived_poi_error(&bal, 0.005) - 45.28).abs() < 0.01);
    }

    #[test]
    fn non_physical_tensors_are_rejected() {
        let j = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0));
        assert!(matches!(check_physical(&j), Err(InertiaError::Triangle { .. })));
        let j = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        assert!(matches!(
            check_physical(&j),
            Err(InertiaError::NotPositiveDefinite { .. })
        ));
        let mut j = Matrix3::identity();
        j[(0, 1)] = f64::NAN;
        assert!(matches!(principal_frame(&j), Err(InertiaError::NotFinite { .. })));
    }

    proptest! {
        /// The principal frame is proper, ordered by geometry and recomposes J.
        #[test]
        fn principal_frame_is_proper_and_recomposes(
            i1 in 0.5f64..2.0, i2 in 0.5f64..2.0, i3 in 0.5f64..2.0,
            ax in -0.4f64..0.4, ay in -0.4f64..0.4, az in -3.0f64..3.0,
        ) {
            let rot = Rotation3::from_euler_angles(ax, ay, az);
            let j = rot.matrix() * Matrix3::from_diagonal(&Vector3::new(i1, i2, i3)) * rot.matrix().transpose();
            let pf = principal_frame(&j).unwrap();
            prop_assert!((pf.c.determinant() - 1.0).abs() < 1e-12);
            prop_assert!((pf.c.transpose() * pf.c - Matrix3::identity()).norm() < 1e-12);
            prop_assert!((pf.tensor() - j).norm() < 1e-12 * j.norm());
            prop_assert!(pf.c[(2, 2)] >= pf.c[(2, 0)].abs() && pf.c[(2, 2)] >= pf.c[(2, 1)].abs());
            prop_assert!(pf.c[(0, 0)] >= 0.0 && pf.c[(2, 2)] >= 0.0);
        }

        /// Rotating a body rotates its tensor: J' = R J Rᵀ has the same principal moments.
        #[test]
        fn rotation_preserves_principal_moments(
            e in prop::array::uniform6(-1e-3f64..1e-3), ax in -1.0f64..1.0, ay in -1.0f64..1.0,
        ) {
            let j = tensor_from_elements(&[1.0 + e[0], 1.1 + e[1], 1.4 + e[2], e[3], e[4], e[5]]);
            let rot = Rotation3::from_euler_angles(ax, ay, 0.3);
            let jr = rot.matrix() * j * rot.matrix().transpose();
            let mut a: Vec<f64> = j.symmetric_eigenvalues().iter().copied().collect();
            let mut b: Vec<f64> = jr.symmetric_eigenvalues().iter().copied().collect();
            a.sort_by(f64::total_cmp);
            b.sort_by(f64::total_cmp);
            for k in 0..3 { prop_assert!((a[k] - b[k]).abs() < 1e-12); }
        }
    }
}
