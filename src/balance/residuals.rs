//! The residuals a balance design drives to zero, each divided by its tolerance
//! (docs/balancing.md, "Inputs"): CoM x, y (and z when `[targets] com_z_m` is given),
//! the three POIs and Ixx − Iyy. |r| ≤ 1 is within tolerance.

use super::hardware::Targets;
use super::update::MassProperties;
use crate::inertia::elements;

/// One residual.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Residual {
    ComX,
    ComY,
    ComZ,
    Pxy,
    Pxz,
    Pyz,
    IxxMinusIyy,
}

impl Residual {
    /// The residuals of `t` in the design's order (the solver's vector order).
    pub fn all(t: &Targets) -> Vec<Residual> {
        let mut v = vec![Residual::ComX, Residual::ComY];
        if t.com_z_m.is_some() {
            v.push(Residual::ComZ);
        }
        v.extend([Residual::Pxy, Residual::Pxz, Residual::Pyz, Residual::IxxMinusIyy]);
        v
    }

    /// What a person reads: "CoM x", "Pxy", "Ixx − Iyy".
    pub fn name(self) -> &'static str {
        match self {
            Residual::ComX => "CoM x",
            Residual::ComY => "CoM y",
            Residual::ComZ => "CoM z",
            Residual::Pxy => "Pxy",
            Residual::Pxz => "Pxz",
            Residual::Pyz => "Pyz",
            Residual::IxxMinusIyy => "Ixx − Iyy",
        }
    }

    /// The verdict row key: `residual_com_x`, `residual_ixx_minus_iyy`.
    pub fn key(self) -> &'static str {
        match self {
            Residual::ComX => "residual_com_x",
            Residual::ComY => "residual_com_y",
            Residual::ComZ => "residual_com_z",
            Residual::Pxy => "residual_pxy",
            Residual::Pxz => "residual_pxz",
            Residual::Pyz => "residual_pyz",
            Residual::IxxMinusIyy => "residual_ixx_minus_iyy",
        }
    }

    /// This residual of `p` divided by its tolerance in `t` (NaN for CoM z without
    /// `com_z_m`, which [`Residual::all`] never lists).
    pub fn of(self, p: &MassProperties, t: &Targets) -> f64 {
        let e = elements(&p.tensor_kg_m2);
        match self {
            Residual::ComX => p.com_g_m.x / t.com_xy_m,
            Residual::ComY => p.com_g_m.y / t.com_xy_m,
            Residual::ComZ => t.com_z_m.map_or(f64::NAN, |z| p.com_g_m.z / z),
            Residual::Pxy => e[3] / t.poi_kg_m2,
            Residual::Pxz => e[4] / t.poi_kg_m2,
            Residual::Pyz => e[5] / t.poi_kg_m2,
            Residual::IxxMinusIyy => (e[0] - e[1]) / t.ixx_minus_iyy_kg_m2,
        }
    }
}

/// The scaled residuals of a payload state, each named.
#[derive(Debug, Clone, PartialEq)]
pub struct Residuals(pub Vec<(Residual, f64)>);

impl Residuals {
    /// Every residual of `p` against `t`.
    pub fn of(p: &MassProperties, t: &Targets) -> Self {
        Self(Residual::all(t).into_iter().map(|r| (r, r.of(p, t))).collect())
    }

    /// The values alone, in the design's order (the solver's residual vector).
    pub fn values(&self) -> Vec<f64> {
        self.0.iter().map(|(_, v)| *v).collect()
    }

    /// The residuals of a solver vector `values` in the design's order of `t`.
    pub fn named(t: &Targets, values: &[f64]) -> Self {
        Self(Residual::all(t).into_iter().zip(values.iter().copied()).collect())
    }

    /// "CoM x +0.12, Pxy −0.30, …" (every table that lists them).
    pub fn text(&self) -> String {
        self.0
            .iter()
            .map(|(r, v)| format!("{} {v:+.2}", r.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}
