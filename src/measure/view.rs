//! The `measure --json` document as typed views (`#[derive(Serialize)]`): the keys of
//! the interface contract (README, "Commands and their JSON") plus extras. The CLI and
//! the report's `report.json` serialise these; nothing reads them back.

use crate::inertia::ELEMENT_NAMES;
use crate::mass_properties::Uncertain;
use crate::measure::design::Design;
use crate::measure::pendulum::SetStats;
use crate::measure::physical::K_PHYSICAL;
use crate::measure::prior::{EN_FLAG, PriorRow};
use crate::measure::session::Session;
use crate::measure::tensor::{BudgetRow, McSummary, Measurement, OrientationResult, PlanRow};
use serde::Serialize;

/// The POI convention and frame, stated in the document itself.
const POI_CONVENTION: &str = "Pxy = ∫ x y dm (tensor element −Pxy); about the CoM, G axes, kg·m²";

/// `measure --json`.
#[derive(Debug, Serialize)]
pub struct MeasurementView<'a> {
    pub session: SessionInfoView<'a>,
    pub mass_kg: Uncertain,
    pub com_m: ComView<'a>,
    pub inertia: InertiaView<'a>,
    pub prior: PriorView<'a>,
    pub physical: Vec<PhysicalView<'a>>,
    pub principal: PrincipalView,
    pub stiffness_nm_per_rad: Uncertain,
    pub setups_kg_m2: Vec<SetupView<'a>>,
    pub sets: Vec<&'a SetStats>,
    pub orientations: &'a [OrientationResult],
    pub budget: &'a [BudgetRow],
    pub warnings: &'a [String],
}

/// Which session was measured.
#[derive(Debug, Serialize)]
pub struct SessionInfoView<'a> {
    pub file: String,
    pub payload: &'a str,
    pub date: &'a str,
    pub operator: &'a str,
}

/// The CoM in G (m) with its covariance and where it came from.
#[derive(Debug, Serialize)]
pub struct ComView<'a> {
    pub value: [f64; 3],
    pub u: [f64; 3],
    pub covariance: [[f64; 3]; 3],
    pub source: &'a str,
}

/// The tensor about the CoM: linear (GUM) and Monte Carlo propagation.
#[derive(Debug, Serialize)]
pub struct InertiaView<'a> {
    pub order: [&'static str; 6],
    pub poi_convention: &'static str,
    pub value: [f64; 6],
    pub u: [f64; 6],
    pub covariance: [[f64; 6]; 6],
    pub mc: Option<&'a McSummary>,
    pub poi_resolved: [bool; 3],
    /// Per element of `order`: determined by the orientations (a partial measurement
    /// has `null` values, u, MC and covariance rows for the others).
    pub determined: [bool; 6],
    pub chi2: Option<Chi2View>,
}

/// The χ² of redundant orientations against the residuals' own covariance.
#[derive(Debug, Serialize)]
pub struct Chi2View {
    pub value: f64,
    pub dof: usize,
    pub p: f64,
}

/// The CAD prior: `{"used": false}` without one, the comparison with one.
#[derive(Debug, Serialize)]
#[serde(untagged)]
pub enum PriorView<'a> {
    None { used: bool },
    Some(PriorUsedView<'a>),
}

#[derive(Debug, Serialize)]
pub struct PriorUsedView<'a> {
    pub used: bool,
    pub source: &'a str,
    pub fused: &'a [String],
    pub cad: [f64; 6],
    pub en: [f64; 6],
    pub en_flag: f64,
    pub flagged: &'a [String],
    pub rows: &'a [PriorRow],
}

/// One triangle-inequality margin of a tensor.
#[derive(Debug, Serialize)]
pub struct PhysicalView<'a> {
    pub tensor: &'a str,
    pub inequality: &'a str,
    pub margin_kg_m2: f64,
    pub u_kg_m2: f64,
    pub k: f64,
}

/// Principal moments and axes, tilt and the inertia ratios.
#[derive(Debug, Serialize)]
pub struct PrincipalView {
    pub moments: [f64; 3],
    pub moments_u: [f64; 3],
    pub tilt_deg: Uncertain,
    pub axes_g: [[f64; 3]; 3],
    pub ratio_zz_xx: Uncertain,
    pub ratio_zz_yy: Uncertain,
    pub ixx_minus_iyy_kg_m2: Uncertain,
}

/// One fixture's tare MOI.
#[derive(Debug, Serialize)]
pub struct SetupView<'a> {
    pub fixture: &'a str,
    pub value: f64,
    pub u: f64,
}

impl<'a> MeasurementView<'a> {
    /// The view of a measured session.
    pub fn new(s: &'a Session, m: &'a Measurement) -> Self {
        Self {
            session: SessionInfoView {
                file: s.path.display().to_string(),
                payload: &s.info.payload,
                date: &s.info.date,
                operator: &s.info.operator,
            },
            mass_kg: m.mass_kg,
            com_m: ComView {
                value: m.com_m.map(|c| c.value),
                u: m.com_m.map(|c| c.u),
                covariance: m.com_covariance_m2,
                source: &s.com.source,
            },
            inertia: inertia_view(m),
            prior: prior_view(m),
            physical: physical_views(m),
            principal: principal_view(m),
            stiffness_nm_per_rad: m.stiffness_nm_per_rad,
            setups_kg_m2: m
                .setups
                .iter()
                .map(|(n, u)| SetupView {
                    fixture: n,
                    value: u.value,
                    u: u.u,
                })
                .collect(),
            sets: s.sets.values().collect(),
            orientations: &m.orientations,
            budget: &m.budget,
            warnings: &m.warnings,
        }
    }
}

fn inertia_view(m: &Measurement) -> InertiaView<'_> {
    InertiaView {
        order: ELEMENT_NAMES,
        poi_convention: POI_CONVENTION,
        value: m.tensor,
        u: m.tensor_u,
        covariance: m.covariance,
        mc: m.mc.as_ref(),
        poi_resolved: m.poi_resolved,
        determined: m.determination.determined,
        chi2: m.chi2.as_ref().map(|c| Chi2View {
            value: c.value,
            dof: c.dof,
            p: c.p,
        }),
    }
}

fn prior_view(m: &Measurement) -> PriorView<'_> {
    match &m.prior {
        None => PriorView::None { used: false },
        Some(p) => PriorView::Some(PriorUsedView {
            used: !p.used.is_empty(),
            source: &p.source,
            fused: &p.used,
            cad: p.cad,
            en: p.en,
            en_flag: EN_FLAG,
            flagged: &p.flagged,
            rows: &p.rows,
        }),
    }
}

fn physical_views(m: &Measurement) -> Vec<PhysicalView<'_>> {
    m.physical
        .iter()
        .map(|(w, t)| PhysicalView {
            tensor: w,
            inequality: &t.inequality,
            margin_kg_m2: t.margin_kg_m2,
            u_kg_m2: t.u_kg_m2,
            k: K_PHYSICAL,
        })
        .collect()
}

fn principal_view(m: &Measurement) -> PrincipalView {
    let p = &m.principal;
    PrincipalView {
        moments: p.moments,
        moments_u: p.moments_u,
        tilt_deg: p.tilt_deg,
        axes_g: p.axes_g,
        ratio_zz_xx: p.ratio_zz_xx,
        ratio_zz_yy: p.ratio_zz_yy,
        ixx_minus_iyy_kg_m2: p.ixx_minus_iyy_kg_m2,
    }
}

/// `plan --json`: the repeats per set for each targeted element.
#[derive(Debug, Serialize)]
pub struct PlanView<'a> {
    pub plan: &'a [PlanRow],
}

/// `plan --design --json`: the planned orientations and their `[[orientation]]` TOML.
#[derive(Debug, Serialize)]
pub struct DesignView<'a> {
    pub design: &'a Design,
    pub orientation_toml: &'a str,
}

/// The measurement as the `measure --json` contract (plus extra keys), as a JSON value.
// NOTE: serialised through `serde_json::Value`, whose maps sort their keys: the
// document keeps the key order (alphabetical at every level) it has always had.
pub fn measurement_json(s: &Session, m: &Measurement) -> serde_json::Value {
    serde_json::to_value(MeasurementView::new(s, m)).expect("a measurement view serialises")
}
