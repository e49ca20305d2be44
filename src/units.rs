//! Unit hints: a value that is implausible in its SI unit but plausible in a unit a
//! technician or a CAD export commonly uses (mm, cm, g) gets a hint naming that unit.
//! Every file check that knows a plausible range calls [`hint`] (session mass and CoM,
//! hole positions, catalogue masses), so the wording is the same everywhere.

/// Heaviest payload a session or a scenario may give (kg).
// NOTE: a tonne: the torsion tables this tool reads carry payloads of a few kg to tens of
// kg; above a tonne is a unit mistake (grams as kg), and a far larger value (1e300)
// would overflow the tensor and be misreported as dependent orientation axes.
pub const MAX_PAYLOAD_MASS_KG: f64 = 1000.0;

/// A unit a value may have been typed in by mistake, with its factor to the SI unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    /// Plural name, as a sentence says it ("millimetres").
    pub name: &'static str,
    pub symbol: &'static str,
    /// SI value of one of this unit.
    pub to_si: f64,
}

pub const MILLIMETRE: Unit = Unit {
    name: "millimetres",
    symbol: "mm",
    to_si: 1e-3,
};
pub const CENTIMETRE: Unit = Unit {
    name: "centimetres",
    symbol: "cm",
    to_si: 1e-2,
};
pub const GRAM: Unit = Unit {
    name: "grams",
    symbol: "g",
    to_si: 1e-3,
};

/// Lengths: positions typed in mm or cm instead of m.
pub const LENGTH_MISTAKES: [Unit; 2] = [MILLIMETRE, CENTIMETRE];
/// Masses: typed in g instead of kg.
pub const MASS_MISTAKES: [Unit; 1] = [GRAM];

/// When `plausible(values)` fails as given (in `si`, "metres" or "kilograms") but holds
/// for the values read in one of `mistakes`, the sentence that says so: "plausible
/// only in millimetres: the unit is metres (divide by 1000)". `None` when the values
/// are plausible as given, or in none of the units.
pub fn hint(values: &[f64], plausible: impl Fn(&[f64]) -> bool, si: &str, mistakes: &[Unit]) -> Option<String> {
    if plausible(values) {
        return None;
    }
    let fits: Vec<&Unit> = mistakes
        .iter()
        .filter(|u| plausible(&values.iter().map(|v| v * u.to_si).collect::<Vec<_>>()))
        .collect();
    match fits.as_slice() {
        [] => None,
        [one] => Some(format!(
            "plausible only in {}: the unit is {si} (from {}, divide by {})",
            one.name,
            one.symbol,
            crate::format::value_text(1.0 / one.to_si)
        )),
        many => Some(format!(
            "plausible only in {}: the unit is {si}",
            many.iter().map(|u| u.name).collect::<Vec<_>>().join(" or ")
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_length_in_millimetres_is_named() {
        let within_1_m = |v: &[f64]| v.iter().all(|x| x.abs() <= 1.0);
        assert_eq!(hint(&[0.085, 0.0], within_1_m, "metres", &LENGTH_MISTAKES), None);
        assert_eq!(
            hint(&[85.0, 0.0], within_1_m, "metres", &LENGTH_MISTAKES).as_deref(),
            Some("plausible only in millimetres or centimetres: the unit is metres")
        );
        assert_eq!(
            hint(&[850.0], within_1_m, "metres", &LENGTH_MISTAKES).as_deref(),
            Some("plausible only in millimetres: the unit is metres (from mm, divide by 1000)")
        );
        assert_eq!(hint(&[1e9], within_1_m, "metres", &LENGTH_MISTAKES), None);
    }

    #[test]
    fn a_mass_in_grams_is_named() {
        let at_most_a_tonne = |v: &[f64]| v[0] <= 1000.0;
        assert_eq!(
            hint(&[3398.26], at_most_a_tonne, "kilograms", &MASS_MISTAKES).as_deref(),
            Some("plausible only in grams: the unit is kilograms (from g, divide by 1000)")
        );
    }
}
