//! The payload hardware file: hole geometry, weight catalogue, targets, requirements
//! and the ejection dispersions used for the check (docs/balancing.md).

use crate::measure::session::SessionError;
use crate::montecarlo::scenario::{Dispersion, Ejection, Requirements, Simulation};
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Errors reading the hardware files (same shape as session errors).
pub type HardwareError = SessionError;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    payload: PayloadSpec,
    #[serde(default)]
    targets: Targets,
    #[serde(default = "default_requirements")]
    requirements: Requirements,
    #[serde(default)]
    check: Check,
    #[serde(default)]
    dispersion: Option<Dispersion>,
    #[serde(default)]
    ejection: Option<Ejection>,
    #[serde(default)]
    simulation: Option<Simulation>,
}

fn default_requirements() -> Requirements {
    Requirements::default()
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PayloadSpec {
    #[serde(default)]
    name: String,
    holes: String,
    weights: String,
    /// Standard uncertainty of the scale the weights are weighed on (g): the u of the
    /// masses the installation sheet's `weighed_g` column gives.
    #[serde(default)]
    scale_u_g: Option<f64>,
}

/// `[targets]`: tolerances and budgets of the balance design.
#[derive(Debug, Clone, Deserialize, PartialEq, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Targets {
    /// Tolerance on each of the CoM x and y offsets from the spin axis (m).
    #[serde(default = "d_com")]
    pub com_xy_m: f64,
    /// Optional tolerance on the CoM z offset (m); not balanced when absent.
    #[serde(default)]
    pub com_z_m: Option<f64>,
    /// Tolerance on each of Pxy, Pxz, Pyz (kg·m²).
    #[serde(default = "d_poi")]
    pub poi_kg_m2: f64,
    /// Tolerance on Ixx − Iyy (kg·m²).
    #[serde(default = "d_dixx")]
    pub ixx_minus_iyy_kg_m2: f64,
    /// Minimum Izz/Ixx and Izz/Iyy.
    #[serde(default = "d_ratio")]
    pub min_inertia_ratio: f64,
    /// Added-mass budget (kg).
    #[serde(default = "d_budget")]
    pub max_added_mass_kg: f64,
    /// Maximum number of weights installed.
    #[serde(default = "d_count")]
    pub max_weights: usize,
    /// Cost of added mass in the objective (per kg, in units of squared tolerances).
    #[serde(default = "d_lambda")]
    pub mass_cost_per_kg: f64,
    /// Cost of each hole the technician touches (squared tolerances): in a new design
    /// every installed weight, in a trim every add, swap or removal. Prefers fewer
    /// weights among configurations of similar residual.
    #[serde(default = "d_change")]
    pub change_cost: f64,
}

fn d_com() -> f64 {
    0.000127
}
fn d_poi() -> f64 {
    2e-6
}
fn d_dixx() -> f64 {
    1e-5
}
fn d_ratio() -> f64 {
    1.25
}
fn d_budget() -> f64 {
    0.06
}
fn d_count() -> usize {
    12
}
fn d_lambda() -> f64 {
    1.0
}
fn d_change() -> f64 {
    0.05
}

impl Default for Targets {
    fn default() -> Self {
        Self {
            com_xy_m: d_com(),
            com_z_m: None,
            poi_kg_m2: d_poi(),
            ixx_minus_iyy_kg_m2: d_dixx(),
            min_inertia_ratio: d_ratio(),
            max_added_mass_kg: d_budget(),
            max_weights: d_count(),
            mass_cost_per_kg: d_lambda(),
            change_cost: d_change(),
        }
    }
}

/// `[check]`: the Monte Carlo check of each candidate.
#[derive(Debug, Clone, Deserialize, PartialEq, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Check {
    /// Runs per study.
    #[serde(default = "d_runs")]
    pub runs: u64,
    /// Seed (the same for every candidate, so differences are the design).
    #[serde(default = "d_seed")]
    pub seed: u64,
    /// Default hole position standard uncertainty (m) when holes.csv has none.
    #[serde(default = "d_pos_u")]
    pub hole_position_u_m: f64,
    /// Node limit of the exact discrete search (head nodes, docs/balancing.md).
    #[serde(default = "d_nodes")]
    pub max_nodes: usize,
    /// Wall-time limit of the exact discrete search (s); a search stopped by it says so
    /// and states its proven gap.
    #[serde(default = "d_search_s")]
    pub max_search_s: f64,
    /// Memory limit of each tail table of the exact search (MB, docs/balancing.md): the
    /// longest tails whose table fits are used.
    #[serde(default = "d_table_mb")]
    pub max_table_mb: f64,
}

fn d_runs() -> u64 {
    1000
}
fn d_seed() -> u64 {
    1
}
fn d_pos_u() -> f64 {
    1e-4
}
// NOTE: 25 million head nodes of the exact search: enough for the shipped example and
// the 80-hole stress layout to prove their K best (docs/performance.md, "Current
// figures"). A
// search that completes gives the same candidates on any machine and thread count; one
// stopped by a limit does so on one thread only. The 60 s wall-time limit is a safety net.
fn d_nodes() -> usize {
    25_000_000
}
fn d_search_s() -> f64 {
    60.0
}
// NOTE: 512 MB: 40 holes with 6 parts each make 2.1e6 tails of three weights (42 MB),
// 80 holes 17.7e6 (462 MB), and three-weight tails are what lets the 80-hole search
// complete (docs/performance.md, "Compact tail tables"); 160 holes would need 3.8 GB
// and get two-weight tails unless the limit is raised.
fn d_table_mb() -> f64 {
    512.0
}

impl Default for Check {
    fn default() -> Self {
        Self {
            runs: d_runs(),
            seed: d_seed(),
            hole_position_u_m: d_pos_u(),
            max_nodes: d_nodes(),
            max_search_s: d_search_s(),
            max_table_mb: d_table_mb(),
        }
    }
}

/// A threaded hole.
#[derive(Debug, Clone, PartialEq)]
pub struct Hole {
    pub id: String,
    pub station: String,
    pub plane: String,
    /// Position in G (m).
    pub position_g_m: Vector3<f64>,
    /// Standard uncertainty of each position coordinate (m).
    pub position_u_m: f64,
    /// Largest weight mass that fits (kg).
    pub max_mass_kg: f64,
    /// Longest weight that fits (mm), if limited.
    pub max_length_mm: Option<f64>,
    /// Part already installed at the time of the measurement, if any.
    pub occupied_by: Option<String>,
}

/// A catalogue part.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub id: String,
    pub material: String,
    pub mass_kg: f64,
    pub mass_u_kg: f64,
    pub length_mm: f64,
    pub stock: usize,
}

/// The payload hardware: holes, parts, targets, requirements, check settings.
#[derive(Debug, Clone)]
pub struct Hardware {
    pub path: PathBuf,
    pub holes_path: PathBuf,
    pub weights_path: PathBuf,
    pub name: String,
    pub holes: Vec<Hole>,
    pub parts: Vec<Part>,
    pub targets: Targets,
    pub requirements: Requirements,
    pub check: Check,
    /// Dispersions of the check (thesis defaults).
    pub dispersion: Dispersion,
    /// Nominal ejection (beta_axis defaults to the boom axis for real payloads).
    pub ejection: Ejection,
    pub simulation: Simulation,
    /// `[payload] scale_u_g` in kg: the weighing scale's standard uncertainty.
    pub scale_u_kg: Option<f64>,
}

/// Largest scale uncertainty `[payload] scale_u_g` may state (g).
// NOTE: a weight of a few grams weighed to worse than 0.1 g is better taken from the
// catalogue; above this the value is a unit slip (mg typed as g).
pub const MAX_SCALE_U_G: f64 = 0.1;

impl Hardware {
    /// Every file the hardware was read from (payload TOML, holes, weights).
    pub fn input_files(&self) -> Vec<PathBuf> {
        vec![self.path.clone(), self.holes_path.clone(), self.weights_path.clone()]
    }

    /// Whether `part` fits `hole`.
    pub fn fits(&self, hole: usize, part: usize) -> bool {
        let h = &self.holes[hole];
        let p = &self.parts[part];
        p.mass_kg <= h.max_mass_kg * (1.0 + 1e-12) && h.max_length_mm.is_none_or(|l| p.length_mm <= l)
    }

    /// Reads and checks a payload TOML and the CSV files it names.
    pub fn load(path: &Path) -> Result<Self, HardwareError> {
        let text = crate::io::read_text(path).map_err(|source| SessionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let key = |k: &str, v: String, p: &str| SessionError::Key {
            path: path.to_path_buf(),
            key: k.into(),
            value: v,
            problem: p.into(),
        };
        // A session file given as the payload: said so, instead of its first key unknown
        // to a payload file.
        let table = toml::from_str::<toml::Table>(&text).ok();
        if table
            .as_ref()
            .is_some_and(|t| t.contains_key("session") && !t.contains_key("payload"))
        {
            return Err(key(
                "session",
                "(a table)".into(),
                "this is a session file (it has a [session] table, no [payload]): --payload takes the payload's hardware file (payload.toml)",
            ));
        }
        let f: File = toml::from_str(&text).map_err(|e| crate::measure::session::toml_err(path, &text, e))?;
        if table
            .as_ref()
            .and_then(|t| t.get("dispersion").and_then(|d| d.get("mass_properties")))
            .is_some()
        {
            return Err(key(
                "dispersion.mass_properties",
                "(a table)".into(),
                "the balance check draws the mass properties from the measurement's covariance; [dispersion.mass_properties] applies to scenarios (spinbal simulate) only — remove it",
            ));
        }
        super::validate::targets(&f.targets, &key)?;
        super::validate::check(&f.check, &key)?;
        // The same per-type checks as scenario files (docs/scenarios.md).
        let section = |name: &str, r: Result<(), crate::montecarlo::scenario::Invalid>| {
            r.map_err(|e| key(&format!("{name}.{}", e.key), e.value, &e.problem))
        };
        section("requirements", f.requirements.check())?;
        if let Some(s) = &f.simulation {
            section("simulation", s.check())?;
        }
        if let Some(e) = &f.ejection {
            section("ejection", e.check())?;
        }
        if let Some(d) = &f.dispersion {
            section("dispersion", d.check())?;
        }
        for (k, v) in [
            ("payload.holes", &f.payload.holes),
            ("payload.weights", &f.payload.weights),
        ] {
            if v.trim().is_empty() {
                return Err(key(k, "\"\"".into(), "is empty: name the CSV file"));
            }
        }
        // NOTE: balance weights for a small payload are grams to tens of grams; a
        // kilogram budget is a unit mistake (g for kg).
        if f.targets.max_added_mass_kg > 1.0 {
            return Err(key(
                "targets.max_added_mass_kg",
                crate::format::value_text(f.targets.max_added_mass_kg),
                "is above 1 kg: the unit is kilograms",
            ));
        }
        if let Some(u) = f.payload.scale_u_g
            && !(u > 0.0 && u <= MAX_SCALE_U_G)
        {
            let problem = if u > MAX_SCALE_U_G && u <= MAX_SCALE_U_G * 1e3 {
                format!("is above {MAX_SCALE_U_G} g: the unit is grams (is it in milligrams? divide by 1000)")
            } else {
                format!(
                    "must be a standard uncertainty in grams above 0 and at most {MAX_SCALE_U_G} g: no scale is perfect"
                )
            };
            return Err(key("payload.scale_u_g", crate::format::value_text(u), &problem));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let holes_path = dir.join(&f.payload.holes);
        let weights_path = dir.join(&f.payload.weights);
        let parts = read_parts(&weights_path)?;
        let holes = read_holes(&holes_path, (path, f.check.hole_position_u_m), &parts)?;
        Ok(Self {
            path: path.to_path_buf(),
            holes_path,
            weights_path,
            name: f.payload.name,
            holes,
            parts,
            targets: f.targets,
            requirements: f.requirements,
            check: f.check,
            dispersion: f.dispersion.unwrap_or_default(),
            ejection: f.ejection.unwrap_or_default(),
            simulation: f.simulation.unwrap_or_default(),
            scale_u_kg: f.payload.scale_u_g.map(|u| u * 1e-3),
        })
    }
}

pub use super::installed::read_installed;
use crate::measure::session::{column as col, read_csv as read_rows};

pub(super) fn num(path: &Path, line: u64, field: &str, cell: &str, positive: bool) -> Result<f64, HardwareError> {
    let v: f64 = cell.trim().parse().map_err(|_| SessionError::Cell {
        path: path.to_path_buf(),
        line,
        column: field.into(),
        message: format!(
            "{field} = \"{cell}\" is not a number{}",
            crate::io::decimal_comma_hint(cell)
        ),
    })?;
    if !v.is_finite() || v < 0.0 || (positive && v == 0.0) {
        return Err(SessionError::Cell {
            path: path.to_path_buf(),
            line,
            column: field.into(),
            message: format!(
                "{field} = {v} must be {}",
                if positive { "positive" } else { "non-negative" }
            ),
        });
    }
    Ok(v)
}

/// Largest standard uncertainty of a part's mass, relative to the mass.
// NOTE: a lab balance weighs a 1 g weight to ~1 mg (0.1 %); 10 % is a part never
// weighed, or a u typed in grams against a mass in kilograms.
pub const MAX_PART_MASS_U_REL: f64 = 0.1;

/// Largest hole-position uncertainty relative to the hole's distance from G's origin.
// NOTE: the exact update is quadratic in a hole's position (m x y); its linear
// propagation drops the m·u² term, u/(2r) of the first-order one: at 5 % that is 2.5 %.
pub const MAX_POSITION_U_REL: f64 = 0.05;

/// Distance from the origin below which a hole's position-u limit stops shrinking (m).
// NOTE: 20 mm (limit 1 mm): near the spin axis both terms are far below any tolerance.
pub const POSITION_U_FLOOR_RADIUS_M: f64 = 0.02;

/// The largest position uncertainty a hole at `r` may have (m).
pub fn max_position_u_m(r: &Vector3<f64>) -> f64 {
    MAX_POSITION_U_REL * r.norm().max(POSITION_U_FLOOR_RADIUS_M)
}

/// Heaviest balance weight a catalogue may list (kg).
// NOTE: balance weights of a small payload are grams to tens of grams (the same bound as
// `targets.max_added_mass_kg`); a kilogram is a weight typed in grams.
const MAX_PART_MASS_KG: f64 = 1.0;

/// NOTE: a threaded balance weight is millimetres to centimetres long; below half a
/// millimetre the value is in metres.
const MIN_LENGTH_MM: f64 = 0.5;

/// A part's `length_mm` or a hole's `max_length_mm`, refused below [`MIN_LENGTH_MM`].
fn part_length_mm(path: &Path, line: u64, field: &str, mm: f64) -> Result<f64, HardwareError> {
    if mm < MIN_LENGTH_MM {
        return Err(SessionError::Csv {
            path: path.to_path_buf(),
            line,
            message: format!(
                "{field} = {} is below {MIN_LENGTH_MM} mm: the unit is millimetres (is it in metres? multiply by 1000)",
                crate::format::value_text(mm)
            ),
        });
    }
    Ok(mm)
}

/// A hole's `max_mass_kg`, refused above [`MAX_PART_MASS_KG`] (a limit typed in grams).
fn hole_mass_limit(path: &Path, line: u64, id: &str, kg: f64) -> Result<f64, HardwareError> {
    let light = |v: &[f64]| v[0] <= MAX_PART_MASS_KG;
    match crate::units::hint(&[kg], light, "kilograms", &crate::units::MASS_MISTAKES) {
        None if kg <= MAX_PART_MASS_KG => Ok(kg),
        hint => Err(SessionError::Csv {
            path: path.to_path_buf(),
            line,
            message: format!(
                "max_mass_kg = {kg} of hole \"{id}\" is above {MAX_PART_MASS_KG} kg: {}",
                hint.unwrap_or_else(|| "a balance weight is grams to tens of grams".into())
            ),
        }),
    }
}

/// Farthest a hole may be from G's origin along any axis (m).
// NOTE: a metre: the payloads this tool balances are tens of centimetres across; a hole
// at 85 m is a position typed in millimetres.
const MAX_HOLE_COORDINATE_M: f64 = 1.0;

fn read_parts(path: &Path) -> Result<Vec<Part>, HardwareError> {
    let (h, rows) = read_rows(path)?;
    let (cp, cm, cmu, cl, cs) = (
        col(&h, "part", path)?,
        col(&h, "mass_kg", path)?,
        col(&h, "mass_u_kg", path)?,
        col(&h, "length_mm", path)?,
        col(&h, "stock", path)?,
    );
    let cmat = h.iter().position(|x| x == "material");
    let mut out: Vec<Part> = Vec::new();
    for (line, r) in rows {
        let id = r[cp].to_string();
        if id.is_empty() {
            return Err(SessionError::Csv {
                path: path.to_path_buf(),
                line,
                message: "`part` is empty: every part needs an id".into(),
            });
        }
        if out.iter().any(|p| p.id == id) {
            return Err(SessionError::Csv {
                path: path.to_path_buf(),
                line,
                message: format!("duplicate part \"{id}\""),
            });
        }
        let stock = num(path, line, "stock", &r[cs], false)?;
        if stock.fract() != 0.0 {
            return Err(SessionError::Csv {
                path: path.to_path_buf(),
                line,
                message: format!("stock = {stock} must be a whole number"),
            });
        }
        let mass_kg = num(path, line, "mass_kg", &r[cm], true)?;
        let light = |v: &[f64]| v[0] <= MAX_PART_MASS_KG;
        if !light(&[mass_kg]) {
            let hint = crate::units::hint(&[mass_kg], light, "kilograms", &crate::units::MASS_MISTAKES)
                .unwrap_or_else(|| "check its unit".into());
            return Err(SessionError::Csv {
                path: path.to_path_buf(),
                line,
                message: format!("mass_kg = {mass_kg} of part \"{id}\" is above {MAX_PART_MASS_KG} kg: {hint}"),
            });
        }
        let mass_u_kg = num(path, line, "mass_u_kg", &r[cmu], false)?;
        if mass_u_kg > MAX_PART_MASS_U_REL * mass_kg {
            return Err(SessionError::Csv {
                path: path.to_path_buf(),
                line,
                message: format!(
                    "mass_u_kg = {} is more than {:.0} % of the part's mass {} kg (limit {} kg): a weighed part is known far better — is it in grams?",
                    crate::format::value_text(mass_u_kg),
                    MAX_PART_MASS_U_REL * 100.0,
                    crate::format::value_text(mass_kg),
                    crate::format::value_text(MAX_PART_MASS_U_REL * mass_kg)
                ),
            });
        }
        out.push(Part {
            id,
            material: cmat.map_or(String::new(), |c| r[c].to_string()),
            mass_kg,
            mass_u_kg,
            length_mm: part_length_mm(path, line, "length_mm", num(path, line, "length_mm", &r[cl], false)?)?,
            stock: stock as usize,
        });
    }
    if out.is_empty() {
        return Err(SessionError::Csv {
            path: path.to_path_buf(),
            line: 1,
            message: "the weight catalogue lists no part".into(),
        });
    }
    Ok(out)
}

/// `default_u` is `[check] hole_position_u_m` and the payload file it is in.
fn read_holes(path: &Path, default_u: (&Path, f64), parts: &[Part]) -> Result<Vec<Hole>, HardwareError> {
    let (h, rows) = read_rows(path)?;
    let (ci, cx, cy, cz, cmax) = (
        col(&h, "hole", path)?,
        col(&h, "x_m", path)?,
        col(&h, "y_m", path)?,
        col(&h, "z_m", path)?,
        col(&h, "max_mass_kg", path)?,
    );
    let opt = |n: &str| h.iter().position(|x| x == n);
    let (cst, cpl, clen, cocc, cpu) = (
        opt("station"),
        opt("plane"),
        opt("max_length_mm"),
        opt("occupied"),
        opt("position_u_m"),
    );
    let mut out: Vec<Hole> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    // The holes whose position u is the payload's default.
    let mut defaulted = Vec::new();
    for (line, r) in rows {
        let id = r[ci].to_string();
        if id.is_empty() {
            return Err(SessionError::Csv {
                path: path.to_path_buf(),
                line,
                message: "`hole` is empty: every hole needs an id".into(),
            });
        }
        // A set: a list search made reading 44 000 holes quadratic.
        if !seen.insert(id.to_string()) {
            return Err(SessionError::Csv {
                path: path.to_path_buf(),
                line,
                message: format!("duplicate hole \"{id}\""),
            });
        }
        let occupied_by = cocc.map(|c| r[c].to_string()).filter(|s| !s.is_empty() && s != "-");
        if let Some(p) = &occupied_by
            && !parts.iter().any(|x| &x.id == p)
        {
            return Err(SessionError::Csv {
                path: path.to_path_buf(),
                line,
                message: format!("occupied = \"{p}\" is not a part of the weight catalogue"),
            });
        }
        let position_g_m = hole_position_g_m(path, line, &id, [&r[cx], &r[cy], &r[cz]])?;
        let typed_u = cpu.map(|c| r[c].as_str()).filter(|v| !v.is_empty());
        let position_u_m = match typed_u {
            Some(v) => typed_position_u_m(path, line, &id, &position_g_m, v)?,
            None => {
                defaulted.push(out.len());
                default_u.1
            }
        };
        let max_mass_kg = hole_mass_limit(path, line, &id, num(path, line, "max_mass_kg", &r[cmax], false)?)?;
        out.push(Hole {
            id,
            station: cst.map_or(String::new(), |c| r[c].to_string()),
            plane: cpl.map_or(String::new(), |c| r[c].to_string()),
            position_g_m,
            position_u_m,
            max_mass_kg,
            max_length_mm: match clen {
                Some(c) if !r[c].is_empty() => Some(part_length_mm(
                    path,
                    line,
                    "max_length_mm",
                    num(path, line, "max_length_mm", &r[c], false)?,
                )?),
                _ => None,
            },
            occupied_by,
        });
    }
    if out.is_empty() {
        return Err(SessionError::Csv {
            path: path.to_path_buf(),
            line: 1,
            message: "the hole geometry lists no hole".into(),
        });
    }
    check_default_position_u(path, default_u, &out, &defaulted)?;
    Ok(out)
}

/// A hole's `x_m, y_m, z_m` in G (m): finite and within [`MAX_HOLE_COORDINATE_M`] of
/// the origin, or a unit hint (mm typed as m).
fn hole_position_g_m(path: &Path, line: u64, id: &str, xyz: [&str; 3]) -> Result<Vector3<f64>, HardwareError> {
    let mut v = [0.0; 3];
    for (k, (text, name)) in xyz.iter().zip(["x_m", "y_m", "z_m"]).enumerate() {
        v[k] = text
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| SessionError::Cell {
                path: path.to_path_buf(),
                line,
                column: name.into(),
                message: format!(
                    "{name} = \"{text}\" is not a finite number{}",
                    crate::io::decimal_comma_hint(text)
                ),
            })?;
    }
    let within = |v: &[f64]| v.iter().all(|x| x.abs() <= MAX_HOLE_COORDINATE_M);
    if !within(&v) {
        let hint = crate::units::hint(&v, within, "metres", &crate::units::LENGTH_MISTAKES)
            .unwrap_or_else(|| "check the position".into());
        return Err(SessionError::Csv {
            path: path.to_path_buf(),
            line,
            message: format!(
                "hole \"{id}\" at (x_m, y_m, z_m) = ({}, {}, {}) is more than {MAX_HOLE_COORDINATE_M} m from G's origin: {hint}",
                v[0], v[1], v[2]
            ),
        });
    }
    Ok(Vector3::from(v))
}

/// Why a hole's position u is too large: above 5 % of its distance from the origin,
/// where the linear propagation of hole positions no longer holds.
fn position_u_problem(hole: &str, position_g_m: &Vector3<f64>) -> String {
    format!(
        "is above {} m, {:.0} % of hole \"{hole}\"'s {:.1} mm distance from the origin: the prediction propagates hole positions linearly, which no longer holds there (the unit is metres)",
        crate::format::sig(max_position_u_m(position_g_m), 3),
        MAX_POSITION_U_REL * 100.0,
        position_g_m.norm() * 1e3
    )
}

/// A hole's own `position_u_m` cell (m), at most [`max_position_u_m`].
fn typed_position_u_m(
    path: &Path,
    line: u64,
    id: &str,
    position_g_m: &Vector3<f64>,
    typed: &str,
) -> Result<f64, HardwareError> {
    let u = num(path, line, "position_u_m", typed, false)?;
    if u <= max_position_u_m(position_g_m) {
        return Ok(u);
    }
    Err(SessionError::Csv {
        path: path.to_path_buf(),
        line,
        message: format!(
            "position_u_m = {} m {}",
            crate::format::value_text(u),
            position_u_problem(id, position_g_m)
        ),
    })
}

/// `[check] hole_position_u_m` (the payload file's key, `default_u`) against the
/// holes that use it: refused by its key when above the smallest of their limits,
/// naming that hole.
fn check_default_position_u(
    path: &Path,
    default_u: (&Path, f64),
    holes: &[Hole],
    defaulted: &[usize],
) -> Result<(), HardwareError> {
    let nearest = defaulted
        .iter()
        .map(|&i| &holes[i])
        .min_by(|a, b| max_position_u_m(&a.position_g_m).total_cmp(&max_position_u_m(&b.position_g_m)));
    match nearest {
        Some(h) if default_u.1 > max_position_u_m(&h.position_g_m) => Err(SessionError::Key {
            path: default_u.0.to_path_buf(),
            key: "check.hole_position_u_m".into(),
            value: crate::format::value_text(default_u.1),
            problem: format!(
                "the default for the holes of {} without `position_u_m` {}",
                path.display(),
                position_u_problem(&h.id, &h.position_g_m)
            ),
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn example_hardware_loads() {
        let hw = Hardware::load(Path::new("data/example/payload.toml")).unwrap();
        assert_eq!(hw.holes.len(), 40);
        assert_eq!(hw.parts.len(), 6);
        assert_eq!(hw.targets.max_weights, 12);
        assert!(hw.fits(0, 5));
        assert_eq!(hw.requirements.coning_deg, 5.0);
    }
}
