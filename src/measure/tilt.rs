//! Axis alignment: the shaft axis of an orientation is known only to the fixture's
//! accuracy (`axis_u_deg`, docs/measurement.md, "Axis alignment").
//!
//! The true axis is the nominal unit axis u tilted by two independent small rotations
//! a, b perpendicular to it, each with standard uncertainty σ = `axis_u_deg`:
//!
//! ```text
//! u'(a, b) = (u + a e₁ + b e₂) / |u + a e₁ + b e₂|,    e₁ ⊥ u, e₂ = u × e₁
//! I_cm,o   = u'ᵀ J u'  =  uᵀJu + 2a e₁ᵀJu + 2b e₂ᵀJu + O(a², b²)
//! ```
//!
//! a and b are inputs of the measurement model (value 0, u = σ), independent between
//! orientations, so the linear and the Monte Carlo propagation of `tensor.rs` carry
//! them like any other input. To first order a tilt changes the measured MOI by
//! 2a·e₁ᵀJu: about a principal axis that is a POI (small), about a 45° axis in the x–z
//! plane it is a·(Ixx − Izz) — why axis alignment dominates the u of the POIs.

use nalgebra::{DVector, Vector3};

/// The two tilt inputs of one orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Tilt {
    /// Unit direction ⊥ the axis that the first angle tilts it towards.
    pub e1: Vector3<f64>,
    /// u × e₁: the direction of the second angle.
    pub e2: Vector3<f64>,
    /// Input index of the first angle (the second follows it).
    pub index: usize,
    /// Standard uncertainty of each angle (rad).
    pub u_rad: f64,
}

impl Tilt {
    /// The tilt basis of unit axis `axis`, its angles at inputs `index`, `index + 1`.
    pub fn new(axis: &Vector3<f64>, index: usize, u_rad: f64) -> Self {
        // The coordinate axis least aligned with u gives a well-conditioned e₁.
        let c = (0..3)
            .min_by(|&i, &j| axis[i].abs().total_cmp(&axis[j].abs()))
            .map_or(Vector3::x(), |i| {
                let mut v = Vector3::zeros();
                v[i] = 1.0;
                v
            });
        let e1 = (c - c.dot(axis) * axis).normalize();
        Self {
            e1,
            e2: axis.cross(&e1),
            index,
            u_rad,
        }
    }

    /// The tilted axis u'(a, b) for the angles in input vector `x`.
    pub fn tilted(&self, axis: &Vector3<f64>, x: &DVector<f64>) -> Vector3<f64> {
        let (a, b) = (x[self.index], x[self.index + 1]);
        if a == 0.0 && b == 0.0 {
            return *axis;
        }
        (axis + a * self.e1 + b * self.e2).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_basis_is_orthonormal_and_perpendicular() {
        let r = std::f64::consts::FRAC_1_SQRT_2;
        for axis in [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            Vector3::new(r, 0.0, r),
            Vector3::new(0.0, -r, r),
        ] {
            let t = Tilt::new(&axis, 0, 1e-3);
            assert!(t.e1.dot(&axis).abs() < 1e-15 && t.e2.dot(&axis).abs() < 1e-15);
            assert!(t.e1.dot(&t.e2).abs() < 1e-15);
            assert!((t.e1.norm() - 1.0).abs() < 1e-15 && (t.e2.norm() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn a_small_tilt_turns_the_axis_by_its_angle() {
        let t = Tilt::new(&Vector3::z(), 0, 1e-3);
        let x = DVector::from_vec(vec![1e-3, 0.0]);
        let u = t.tilted(&Vector3::z(), &x);
        assert!((u.dot(&Vector3::z()).acos() - 1e-3).abs() < 1e-9);
        assert_eq!(t.tilted(&Vector3::z(), &DVector::zeros(2)), Vector3::z());
    }

    #[test]
    fn both_tilt_inputs_fold_into_one_budget_row() {
        use crate::measure::tensor::InputId;
        let tilt = |angle| InputId::AxisTilt {
            orientation: "Axz".into(),
            angle,
        };
        assert_eq!(tilt(0).name(), "axis[Axz] tilt 1");
        assert_eq!(tilt(1).name(), "axis[Axz] tilt 2");
        assert_eq!(tilt(0).budget_row(), "axis alignment [Axz]");
        assert_eq!(tilt(1).budget_row(), tilt(0).budget_row());
        assert_eq!(InputId::Period("Axz".into()).budget_row(), "T[Axz]");
    }
}
