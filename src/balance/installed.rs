//! The weights in a payload as a file records them: an installed-weights CSV
//! (`hole,part`) or an installation sheet (`installation.csv`, [`super::sheet`]), whose
//! `action` column says which rows leave a hole empty and whose `weighed_g` column, when
//! the technician filled it in, gives the mass read off the scale (docs/balancing.md,
//! "Verification after installation").

use super::hardware::{Hardware, HardwareError, num};
use crate::measure::session::{SessionError, column as col, read_csv as read_rows};
use std::path::Path;

/// A part's mass read off the scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weighed {
    pub mass_kg: f64,
    /// Standard uncertainty: the scale's (`[payload] scale_u_g`) and the typed value's
    /// resolution combined.
    pub u_kg: f64,
}

/// What a sheet row says was done at its hole.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SheetAction {
    Add,
    Replace,
    Remove,
    Keep,
}

/// One row of an installation sheet (a file with an `action` column), for checking it
/// against the state before the installation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SheetRow {
    /// The editor's line.
    pub line: u64,
    pub hole: usize,
    pub action: SheetAction,
    /// The part in the hole afterwards (`None` for a removal).
    pub part: Option<usize>,
    /// The part the row says was taken out (`from_part`), when it names one.
    pub from_part: Option<usize>,
}

/// A file's record of the installation: the weights in the payload afterwards, and the
/// weighed masses per hole of the parts installed and taken out.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// The sheet's rows, when the file is a sheet (has an `action` column).
    pub sheet: Vec<SheetRow>,
    /// (hole, part) of every weight in place, in the file's order.
    pub weights: Vec<(usize, usize)>,
    /// Per hole: the weighed mass of the part the record installs there.
    pub weighed_installed: Vec<Option<Weighed>>,
    /// Per hole: the weighed mass of the part the record takes out there.
    pub weighed_removed: Vec<Option<Weighed>>,
}

impl Record {
    /// The first sheet row that contradicts the state before the installation
    /// (`before`: the part per hole), in words with its line: an `add` into a hole that
    /// held a weight, a `remove`/`replace` of a part the hole did not hold, a `keep` of
    /// a part that was not there. A `hole,part` list has no actions to check.
    pub fn contradiction(&self, before: &[Option<usize>], hw: &Hardware) -> Option<(u64, String)> {
        let part = |p: Option<usize>| p.map_or("nothing".to_string(), |p| hw.parts[p].id.clone());
        self.sheet.iter().find_map(|r| {
            let was = before.get(r.hole).copied().flatten();
            let hole = &hw.holes[r.hole].id;
            let ok = match r.action {
                SheetAction::Add => was.is_none(),
                SheetAction::Keep => was == r.part,
                SheetAction::Remove | SheetAction::Replace => {
                    was.is_some() && r.from_part.is_none_or(|f| Some(f) == was)
                }
            };
            (!ok).then(|| {
                let said = match r.action {
                    SheetAction::Add => format!("adds {} to {hole}", part(r.part)),
                    SheetAction::Keep => format!("keeps {} in {hole}", part(r.part)),
                    SheetAction::Remove => format!("takes {} out of {hole}", part(r.from_part)),
                    SheetAction::Replace => {
                        format!("replaces {} in {hole} by {}", part(r.from_part), part(r.part))
                    }
                };
                (
                    r.line,
                    format!(
                        "the sheet {said}, but {hole} held {} before the installation (the holes' `occupied` column or --before-installed): is this the sheet of another installation?",
                        part(was)
                    ),
                )
            })
        })
    }
}

/// Reads an installed-weights CSV (`hole,part`) or an installation sheet: the weights in
/// place afterwards.
pub fn read_installed(path: &Path, hw: &Hardware) -> Result<Vec<(usize, usize)>, HardwareError> {
    read_record(path, hw).map(|r| r.weights)
}

/// NOTE: a weighed mass outside [½, 2] × the catalogue's is not that part: brass for
/// tungsten is 0.48–0.79 ×, a mass in kilograms or milligrams 10⁻³ or 10³ ×.
const WEIGHED_RATIO: (f64, f64) = (0.5, 2.0);

/// Reads the record with its weighed masses (see the module docs).
pub fn read_record(path: &Path, hw: &Hardware) -> Result<Record, HardwareError> {
    let (h, rows) = read_rows(path)?;
    let (ch, cp) = (col(&h, "hole", path)?, col(&h, "part", path)?);
    // An installation sheet (balance/report output) has an `action` column: its
    // removals leave the hole empty, every other row is a weight in place.
    let ca = h.iter().position(|x| x == "action");
    let cw = h.iter().position(|x| x == "weighed_g");
    // A weighed-mass column in another unit would be ignored, and the catalogue used
    // without a word.
    if let Some(other) = h.iter().find(|x| x.starts_with("weighed") && *x != "weighed_g") {
        return Err(SessionError::Csv {
            path: path.to_path_buf(),
            line: 1,
            message: format!("column `{other}`: the weighed mass column is `weighed_g`, in grams"),
        });
    }
    let cf = h.iter().position(|x| x == "from_part");
    let shown = (
        h.iter().position(|x| x == "material"),
        h.iter().position(|x| x == "mass_g"),
    );
    let csv_err = |line: u64, message: String| SessionError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    let part_of = |line: u64, id: &str| {
        if id.trim().is_empty() {
            return Err(csv_err(
                line,
                "`part` is empty: name the part installed (a `part` of weights.csv)".into(),
            ));
        }
        hw.parts
            .iter()
            .position(|x| x.id == id)
            .ok_or_else(|| csv_err(line, format!("part \"{id}\" is not in {}", hw.weights_path.display())))
    };
    let n = hw.holes.len();
    let mut out = Record {
        sheet: Vec::new(),
        weights: Vec::new(),
        weighed_installed: vec![None; n],
        weighed_removed: vec![None; n],
    };
    for (line, r) in rows {
        let sheet_action = sheet_action(ca.map(|c| r[c].as_str())).map_err(|m| csv_err(line, m))?;
        let hole = hw.holes.iter().position(|x| x.id == r[ch]).ok_or_else(|| {
            csv_err(
                line,
                format!("hole \"{}\" is not in {}", &r[ch], hw.holes_path.display()),
            )
        })?;
        let weighed_cell = cw.map(|c| r[c].trim()).filter(|c| !c.is_empty());
        let from_part = match cf.map(|c| r[c].trim()).filter(|c| !c.is_empty()) {
            Some(id) => Some(part_of(line, id)?),
            None => None,
        };
        if sheet_action == Some(SheetAction::Remove) {
            out.sheet.push(SheetRow {
                line,
                hole,
                action: SheetAction::Remove,
                part: None,
                from_part,
            });
            // The part taken out is the row's `from_part` (the sheet names it there).
            if let Some(cell) = weighed_cell {
                let Some(part) = from_part else {
                    return Err(csv_err(
                        line,
                        "weighed_g on a remove row needs the part taken out in from_part".into(),
                    ));
                };
                out.weighed_removed[hole] = Some(weighed(path, line, cell, hw, part)?);
            }
            continue;
        }
        let part = part_of(line, &r[cp])?;
        shown_as_part(
            &hw.parts[part],
            shown.0.map(|c| r[c].as_str()),
            shown.1.map(|c| r[c].as_str()),
        )
        .map_err(|m| csv_err(line, m))?;
        if let Some(a) = sheet_action {
            out.sheet.push(SheetRow {
                line,
                hole,
                action: a,
                part: Some(part),
                from_part,
            });
        }
        if out.weights.iter().any(|(hh, _)| *hh == hole) {
            return Err(csv_err(line, format!("hole \"{}\" listed twice", &r[ch])));
        }
        out.weights.push((hole, part));
        // A weight that stays is not part of the change: its weighed mass is checked
        // but not used.
        if let Some(cell) = weighed_cell {
            let w = weighed(path, line, cell, hw, part)?;
            if sheet_action != Some(SheetAction::Keep) {
                out.weighed_installed[hole] = Some(w);
            }
        }
    }
    Ok(out)
}

/// A row's `action` cell (any case; none or blank: a row of a plain `hole,part` list).
fn sheet_action(cell: Option<&str>) -> Result<Option<SheetAction>, String> {
    let Some(cell) = cell else {
        return Ok(None);
    };
    match cell.to_ascii_lowercase().as_str() {
        "" => Ok(None),
        "add" => Ok(Some(SheetAction::Add)),
        "replace" => Ok(Some(SheetAction::Replace)),
        "remove" => Ok(Some(SheetAction::Remove)),
        "keep" => Ok(Some(SheetAction::Keep)),
        other => Err(format!("action = \"{other}\": expected add, replace, remove or keep")),
    }
}

/// A sheet row's `material` and `mass_g` cells (shown for the part; blank is fine)
/// agree with its part in weights.csv: a row whose cells describe another part was
/// edited, and which of the two is right only the technician knows.
fn shown_as_part(p: &super::hardware::Part, material: Option<&str>, mass_g: Option<&str>) -> Result<(), String> {
    let other = |cell: String, listed: String| {
        format!(
            "{cell} but part {} is {listed} in weights.csv: is it another part? (the part column decides: correct whichever is wrong)",
            p.id
        )
    };
    if let Some(m) = material.map(str::trim).filter(|m| !m.is_empty())
        && !m.eq_ignore_ascii_case(&p.material)
    {
        return Err(other(format!("material = \"{m}\""), p.material.clone()));
    }
    if let Some(cell) = mass_g.map(str::trim).filter(|m| !m.is_empty()) {
        let catalogue_g = p.mass_kg * 1e3;
        // NOTE: the cell as the sheet rounds it: half its last digit (and 1e-9 g of
        // binary rounding) from the catalogue mass.
        let within = |g: f64| (g - catalogue_g).abs() <= 0.5 * resolution(cell) + 1e-9;
        if !cell.parse::<f64>().is_ok_and(within) {
            return Err(other(
                format!("mass_g = {cell}"),
                format!("{} g", crate::format::converted_text(catalogue_g)),
            ));
        }
    }
    Ok(())
}

/// The resolution of a typed number, one unit of its last decimal (0.01 for "5.12").
fn resolution(cell: &str) -> f64 {
    let decimals = cell.trim().split_once('.').map_or(0, |(_, f)| f.len()) as i32;
    10f64.powi(-decimals)
}

/// One `weighed_g` cell as a mass with its uncertainty, checked against the part's
/// catalogue mass.
///
/// u² = u_scale² + δ²/12, δ the resolution of the typed value (JCGM 100 F.2.2.1: a value
/// rounded to δ is uniform within ±δ/2); without `[payload] scale_u_g` the resolution
/// alone, which the verification's warnings say.
fn weighed(path: &Path, line: u64, cell: &str, hw: &Hardware, part: usize) -> Result<Weighed, HardwareError> {
    let g = num(path, line, "weighed_g", cell, true)?;
    let p = &hw.parts[part];
    let catalogue_g = p.mass_kg * 1e3;
    let within = |v: f64| (WEIGHED_RATIO.0..=WEIGHED_RATIO.1).contains(&(v / catalogue_g));
    if !within(g) {
        let why = if within(g * 1e3) {
            "plausible only in kilograms: the unit is grams (multiply by 1000)".to_string()
        } else if within(g * 1e-3) {
            "plausible only in milligrams: the unit is grams (divide by 1000)".to_string()
        } else {
            format!("is it another part? The row says {}", p.id)
        };
        return Err(SessionError::Csv {
            path: path.to_path_buf(),
            line,
            message: format!(
                "weighed_g = {cell} is not {} (catalogue mass {} g): {why}",
                p.id,
                crate::format::converted_text(catalogue_g)
            ),
        });
    }
    let resolution_g = resolution(cell);
    let scale_g = hw.scale_u_kg.map_or(0.0, |u| u * 1e3);
    Ok(Weighed {
        mass_kg: g * 1e-3,
        u_kg: (scale_g.powi(2) + resolution_g.powi(2) / 12.0).sqrt() * 1e-3,
    })
}
