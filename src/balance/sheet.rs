//! What the technician does at the bench: the actions that turn the installed weights
//! into a candidate (remove, add, replace), and the installation sheet
//! (`installation.csv`, docs/engineer-guide.md) that lists them in walking order with
//! blank columns for the weighed mass and initials. The sheet reads back as
//! `--installed` ([`super::hardware::read_installed`]).

use super::hardware::Hardware;
use serde::Serialize;

/// What to do at one hole.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ActionKind {
    /// Take the installed weight out; leave the hole empty.
    Remove,
    /// Install a weight in an empty hole.
    Add,
    /// Take the installed weight out and install another.
    Replace,
}

impl ActionKind {
    /// The word on the sheet and the terminal.
    pub fn word(self) -> &'static str {
        match self {
            ActionKind::Remove => "remove",
            ActionKind::Add => "add",
            ActionKind::Replace => "replace",
        }
    }
}

/// One action at one hole (indices into the hardware's holes and parts).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Action {
    pub kind: ActionKind,
    pub hole: usize,
    /// The part installed afterwards (`None` for a removal).
    pub part: Option<usize>,
    /// The part taken out (`None` for an addition).
    pub from_part: Option<usize>,
}

/// The actions that turn `installed` (part per hole) into the configuration
/// `weights` ((hole, part) after), in hole order.
pub fn actions(installed: &[Option<usize>], weights: &[(usize, usize)]) -> Vec<Action> {
    let mut after = vec![None; installed.len()];
    for &(h, p) in weights {
        after[h] = Some(p);
    }
    installed
        .iter()
        .zip(&after)
        .enumerate()
        .filter_map(|(hole, (&from, &to))| {
            let kind = match (from, to) {
                (None, None) => return None,
                (Some(a), Some(b)) if a == b => return None,
                (None, Some(_)) => ActionKind::Add,
                (Some(_), None) => ActionKind::Remove,
                (Some(_), Some(_)) => ActionKind::Replace,
            };
            Some(Action {
                kind,
                hole,
                part: to,
                from_part: from,
            })
        })
        .collect()
}

/// Applies `actions` to `installed`: the configuration the technician ends with.
pub fn apply(installed: &[Option<usize>], actions: &[Action]) -> Vec<Option<usize>> {
    let mut v = installed.to_vec();
    for a in actions {
        v[a.hole] = a.part;
    }
    v
}

/// One row of the installation sheet (the CSV's columns, in order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SheetRow {
    pub hole: String,
    pub plane: String,
    pub clock_deg: String,
    pub radius_mm: String,
    pub z_mm: String,
    /// add, replace, remove, or keep (a weight already installed that stays).
    pub action: &'static str,
    /// The part in the hole afterwards (blank for a removal).
    pub part: String,
    /// The part taken out (blank unless replace or remove).
    pub from_part: String,
    pub material: String,
    /// Catalogue mass in grams at the catalogue's resolution.
    pub mass_g: String,
    /// Blank: the technician writes the weighed mass.
    pub weighed_g: String,
    /// Blank: the technician's initials.
    pub initials: String,
}

/// Totals of a sheet: weights after, mass added and removed (g).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SheetTotals {
    pub weights_after: usize,
    pub added_g: f64,
    pub removed_g: f64,
}

/// Decimals that show every catalogue mass in grams exactly (the catalogue's
/// resolution), between 1 and 4.
fn gram_decimals(hw: &Hardware) -> usize {
    // NOTE: 4 decimals (0.1 mg) is finer than any bench scale a technician uses.
    (1..=4)
        .find(|&d| {
            hw.parts.iter().all(|p| {
                let g = p.mass_kg * 1e3;
                let scaled = g * 10f64.powi(d as i32);
                (scaled - scaled.round()).abs() < 1e-6
            })
        })
        .unwrap_or(4)
}

/// The clock angle of every sheet, map and guide, defined once (docs/conventions.md,
/// "Clock angles"): `clock_deg` = atan2(y, x) of the hole in G, 0° to 360°.
pub const CLOCK_CONVENTION: &str = "Clock angles: 0° is +x_G (E-field boom #1); angles increase counter-clockwise \
as seen from +z looking down at the upper plane (90° is +y_G). Both planes are drawn and numbered as seen from +z: \
working on the lower plane from below (from −z) you see it mirrored, and the same angle then runs clockwise. \
Counting the wrong way puts a weight in the mirror hole (clock angle −θ), the mistake `spinbal verify` names \
\"clock angle mirrored\".";

/// The sheet's rows: every action, then every weight that stays, in the order a
/// technician walks the holes (by plane, then counter-clockwise from +x in G).
pub fn sheet_rows(hw: &Hardware, installed: &[Option<usize>], weights: &[(usize, usize)]) -> Vec<SheetRow> {
    let acts = actions(installed, weights);
    // (hole, action word, part after, part before)
    let mut rows: Vec<(usize, &'static str, Option<usize>, Option<usize>)> = acts
        .iter()
        .map(|a| (a.hole, a.kind.word(), a.part, a.from_part))
        .collect();
    for &(h, p) in weights {
        if installed.get(h).copied().flatten() == Some(p) {
            rows.push((h, "keep", Some(p), None));
        }
    }
    let clock = |h: usize| {
        let r = hw.holes[h].position_g_m;
        r.y.atan2(r.x).to_degrees().rem_euclid(360.0)
    };
    rows.sort_by(|a, b| {
        hw.holes[a.0]
            .plane
            .cmp(&hw.holes[b.0].plane)
            .then(clock(a.0).total_cmp(&clock(b.0)))
            .then(a.0.cmp(&b.0))
    });
    let dec = gram_decimals(hw);
    let id = |p: Option<usize>| p.map_or(String::new(), |p| hw.parts[p].id.clone());
    rows.into_iter()
        .map(|(h, word, part, from)| {
            let hole = &hw.holes[h];
            let r = hole.position_g_m;
            let shown = part.or(from).map(|p| &hw.parts[p]);
            SheetRow {
                hole: hole.id.clone(),
                plane: hole.plane.clone(),
                clock_deg: format!("{:.1}", clock(h)),
                radius_mm: format!("{:.2}", r.x.hypot(r.y) * 1e3),
                z_mm: format!("{:.2}", r.z * 1e3),
                action: word,
                part: id(part),
                from_part: id(from),
                material: shown.map_or(String::new(), |p| p.material.clone()),
                mass_g: shown.map_or(String::new(), |p| format!("{:.dec$}", p.mass_kg * 1e3)),
                weighed_g: String::new(),
                initials: String::new(),
            }
        })
        .collect()
}

/// The sheet's totals.
pub fn sheet_totals(hw: &Hardware, installed: &[Option<usize>], weights: &[(usize, usize)]) -> SheetTotals {
    let acts = actions(installed, weights);
    let g = |p: Option<usize>| p.map_or(0.0, |p| hw.parts[p].mass_kg * 1e3);
    SheetTotals {
        weights_after: weights.len(),
        added_g: acts.iter().map(|a| g(a.part)).sum(),
        removed_g: acts.iter().map(|a| g(a.from_part)).sum(),
    }
}

/// The installation sheet as CSV, written with the csv crate (quoting included).
pub fn installation_csv(rows: &[SheetRow]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in rows {
        // NOTE: serialising a struct of strings into memory cannot fail.
        let _ = w.serialize(row);
    }
    if rows.is_empty() {
        // A header even for an empty sheet, so it still reads back.
        let _ = w.write_record([
            "hole",
            "plane",
            "clock_deg",
            "radius_mm",
            "z_mm",
            "action",
            "part",
            "from_part",
            "material",
            "mass_g",
            "weighed_g",
            "initials",
        ]);
    }
    w.into_inner().unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_applied_to_installed_give_the_configuration() {
        let installed = vec![Some(0), None, Some(1), Some(2), None];
        let weights = vec![(0, 0), (1, 3), (3, 1)];
        let a = actions(&installed, &weights);
        let kinds: Vec<(usize, ActionKind)> = a.iter().map(|x| (x.hole, x.kind)).collect();
        assert_eq!(
            kinds,
            vec![(1, ActionKind::Add), (2, ActionKind::Remove), (3, ActionKind::Replace)]
        );
        let after = apply(&installed, &a);
        assert_eq!(after, vec![Some(0), Some(3), None, Some(1), None]);
        assert_eq!(a[1].part, None);
        assert_eq!(a[0].from_part, None);
    }
}
