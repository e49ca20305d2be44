//! The exact mass-property update for added point masses (docs/balancing.md).
//!
//! ```text
//! M' = M + Σ m_i
//! c' = (M c + Σ m_i r_i) / M'
//! J' = J_cm + M S(c − c') + Σ m_i S(r_i − c')      S(d) = |d|² E − d dᵀ
//! ```
//!
//! J' is about the new CoM. A negative m_i removes a weight. A weight's own inertia
//! about its centre (≲ 1e-8 kg·m² for these parts) is neglected.

use crate::inertia::point_mass_tensor;
pub use crate::mass_properties::MassProperties;
use nalgebra::Vector3;

impl MassProperties {
    /// Adds point masses `(m_i, r_i)` (kg, m in G): the exact update above.
    pub fn with_masses(&self, masses: &[(f64, Vector3<f64>)]) -> MassProperties {
        let mut m_new = self.mass_kg;
        let mut first = self.mass_kg * self.com_g_m;
        for (m, r) in masses {
            m_new += m;
            first += *m * r;
        }
        let c_new = first / m_new;
        let mut j = self.tensor_kg_m2 + self.mass_kg * point_mass_tensor(&(self.com_g_m - c_new));
        for (m, r) in masses {
            j += *m * point_mass_tensor(&(r - c_new));
        }
        MassProperties {
            mass_kg: m_new,
            com_g_m: c_new,
            tensor_kg_m2: j,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inertia::{elements, tensor_from_elements};
    use nalgebra::Matrix3;
    use proptest::prelude::*;

    fn base() -> MassProperties {
        MassProperties {
            mass_kg: 3.4,
            com_g_m: Vector3::new(2.7e-4, -3.7e-4, 1.2e-3),
            tensor_kg_m2: tensor_from_elements(&[0.0106, 0.0106, 0.0133, 1.7e-5, -2.8e-5, 5.4e-5]),
        }
    }

    /// Independent computation: total inertia about the G origin is additive.
    fn about_origin(p: &MassProperties) -> Matrix3<f64> {
        p.tensor_kg_m2 + p.mass_kg * point_mass_tensor(&p.com_g_m)
    }

    proptest! {
        #[test]
        fn add_then_remove_restores(m in 0.001f64..0.02, x in -0.1f64..0.1, y in -0.1f64..0.1, z in -0.05f64..0.05) {
            let r = Vector3::new(x, y, z);
            let b = base();
            let back = b.with_masses(&[(m, r)]).with_masses(&[(-m, r)]);
            prop_assert!((back.mass_kg - b.mass_kg).abs() < 1e-14);
            prop_assert!((back.com_g_m - b.com_g_m).norm() < 1e-15);
            prop_assert!((back.tensor_kg_m2 - b.tensor_kg_m2).norm() < 1e-15);
        }

        #[test]
        fn update_agrees_with_origin_additivity(m in 0.001f64..0.02, x in -0.1f64..0.1, y in -0.1f64..0.1, z in -0.05f64..0.05) {
            let r = Vector3::new(x, y, z);
            let b = base();
            let a = b.with_masses(&[(m, r)]);
            let expect = about_origin(&b) + m * point_mass_tensor(&r);
            prop_assert!((about_origin(&a) - expect).norm() < 1e-15);
        }
    }

    #[test]
    fn symmetric_pattern_leaves_pois_and_com_unchanged() {
        let b = MassProperties {
            com_g_m: Vector3::zeros(),
            ..base()
        };
        let m = 0.005;
        let pattern: Vec<(f64, Vector3<f64>)> = [(0.085, 0.0), (-0.085, 0.0), (0.0, 0.085), (0.0, -0.085)]
            .iter()
            .flat_map(|&(x, y)| [(m, Vector3::new(x, y, 0.035)), (m, Vector3::new(x, y, -0.035))])
            .collect();
        let a = b.with_masses(&pattern);
        assert!(a.com_g_m.norm() < 1e-18);
        let (eb, ea) = (elements(&b.tensor_kg_m2), elements(&a.tensor_kg_m2));
        for k in 3..6 {
            assert!((ea[k] - eb[k]).abs() < 1e-18);
        }
        // Izz grows by Σ m r² = 8 m 0.085².
        assert!((ea[2] - eb[2] - 8.0 * m * 0.085f64.powi(2)).abs() < 1e-15);
    }
}
