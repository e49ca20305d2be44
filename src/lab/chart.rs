//! The individuals control chart (I-MR) of one quantity and its run rules
//! (docs/lab.md, "Control charts").
//!
//! A lab measures the stiffness, the empty table and each tare once per session: one
//! value at a time, no rational subgroups, so the chart is of individuals. Its centre
//! is the mean of the history and its limits centre ± 2.66 · MR̄, MR̄ the mean moving
//! range |xᵢ − xᵢ₋₁| of the history (2.66 = 3 / d₂, d₂ = 1.128 for ranges of two).
//!
//! Every point is judged against the history *before it* (the points recorded earlier,
//! in date order): exactly what `measure --lab` told the technician that day, and a
//! point never widens the limits it is judged by. Signals:
//!
//! - beyond the limits: the point is outside centre ± 2.66 · MR̄;
//! - a run: the point and the [`RUN_LENGTH`] − 1 before it all lie on one side of the
//!   point's centre.
//!
//! Limits are computed from [`MIN_HISTORY`] points on; before that a point has no
//! limits and no signals.

use serde::Serialize;

/// 3 / d₂ for moving ranges of two points.
// NOTE: d₂ = 1.128 is E[|x₁ − x₂|] / σ for two normal draws; 3 / 1.128 = 2.66, the
// usual individuals-chart factor (limits at ±3σ, ~0.27 % false alarms a point).
pub const MR_FACTOR: f64 = 2.66;

/// History points needed before a point is judged.
// NOTE: five points give four moving ranges; MR̄ from four ranges has a relative
// standard error of about 40 %, enough to catch a step of several σ (a crept wire, a
// changed bolt) while a lab still has few sessions; below that the limits would be
// noise. Limits from fewer than 20 points are provisional (docs/lab.md).
pub const MIN_HISTORY: usize = 5;

/// The part of a value below which a difference from the centre is rounding.
// NOTE: the mean of identical values can differ from them in the last bits; without
// this, a history of identical sessions would flag the next identical one.
const ROUNDING: f64 = 1e-12;

/// Points on one side of the centre that make a run signal.
// NOTE: 8 in a row on one side has probability 2 · 0.5⁸ ≈ 0.8 % for a stable normal
// process, near the 0.27 % of the 3σ limits, and catches a sustained shift of about
// one σ that no single point shows (the Western Electric / Nelson run rule).
pub const RUN_LENGTH: usize = 8;

/// The limits one point is judged against.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Limits {
    pub centre: f64,
    pub lower: f64,
    pub upper: f64,
    /// Mean moving range of the history.
    pub mr_bar: f64,
    /// How many history points they come from.
    pub n: usize,
}

/// The limits from a history (in order), or `None` below [`MIN_HISTORY`] points.
pub fn limits(history: &[f64]) -> Option<Limits> {
    if history.len() < MIN_HISTORY {
        return None;
    }
    let n = history.len();
    let centre = history.iter().sum::<f64>() / n as f64;
    let mr_bar = history.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>() / (n - 1) as f64;
    Some(Limits {
        centre,
        lower: centre - MR_FACTOR * mr_bar,
        upper: centre + MR_FACTOR * mr_bar,
        mr_bar,
        n,
    })
}

/// A run rule that fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// Outside centre ± 2.66 · MR̄.
    BeyondLimits,
    /// [`RUN_LENGTH`] points in a row on one side of the centre.
    Run,
}

impl Rule {
    pub fn as_str(self) -> &'static str {
        match self {
            Rule::BeyondLimits => "beyond_limits",
            Rule::Run => "run",
        }
    }
}

/// One point judged against its history.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    /// `None` with fewer than [`MIN_HISTORY`] history points.
    pub limits: Option<Limits>,
    pub signals: Vec<Rule>,
}

/// Judges every point of a series (in date order) against the points before it.
pub fn judge(values: &[f64]) -> Vec<Judged> {
    (0..values.len())
        .map(|i| {
            let limits = limits(&values[..i]);
            let mut signals = Vec::new();
            if let Some(l) = limits {
                let eps = ROUNDING * l.centre.abs();
                let x = values[i];
                if x < l.lower - eps || x > l.upper + eps {
                    signals.push(Rule::BeyondLimits);
                }
                if i + 1 >= RUN_LENGTH {
                    let run = &values[i + 1 - RUN_LENGTH..=i];
                    if run.iter().all(|&v| v > l.centre + eps) || run.iter().all(|&v| v < l.centre - eps) {
                        signals.push(Rule::Run);
                    }
                }
            }
            Judged { limits, signals }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_are_the_mean_and_the_mean_moving_range_by_hand() {
        // Moving ranges 2, 1, 3, 2, 1: MR̄ = 9/5 = 1.8; mean 62/6.
        let h = [10.0, 12.0, 11.0, 8.0, 10.0, 11.0];
        let l = limits(&h).unwrap();
        assert!((l.centre - 62.0 / 6.0).abs() < 1e-12);
        assert!((l.mr_bar - 1.8).abs() < 1e-12);
        assert!((l.upper - (62.0 / 6.0 + 2.66 * 1.8)).abs() < 1e-12);
        assert!((l.lower - (62.0 / 6.0 - 2.66 * 1.8)).abs() < 1e-12);
        assert_eq!(l.n, 6);
        // Five points: ranges 2, 1, 3, 2, MR̄ = 2, mean 51/5 = 10.2: limits 4.88–15.52.
        let l5 = limits(&h[..5]).unwrap();
        assert!((l5.lower - 4.88).abs() < 1e-12 && (l5.upper - 15.52).abs() < 1e-12);
        assert_eq!(limits(&h[..4]), None);
    }

    #[test]
    fn a_point_beyond_the_limits_of_its_history_is_flagged_and_only_it() {
        // Centre 10.333…, limits 5.545…–15.121…: 15.0 is inside, 15.2 beyond.
        let mut v = vec![10.0, 12.0, 11.0, 8.0, 10.0, 11.0, 15.0];
        let j = judge(&v);
        assert!(j[..5].iter().all(|p| p.limits.is_none() && p.signals.is_empty()));
        assert!(j[..6].iter().all(|p| p.signals.is_empty()));
        assert_eq!(j[6].signals, vec![]);
        v[6] = 15.2;
        assert_eq!(judge(&v)[6].signals, vec![Rule::BeyondLimits]);
        v[6] = 5.5;
        assert_eq!(judge(&v)[6].signals, vec![Rule::BeyondLimits]);
    }

    #[test]
    fn eight_in_a_row_above_the_centre_is_a_run_seven_is_not() {
        // An alternating history ending below its centre (89/9), then a small shift
        // above it that no limit catches (MR̄ ≥ 1.1, limits ±2.9 or wider).
        let mut v: Vec<f64> = (0..9).map(|i| if i % 2 == 0 { 9.0 } else { 11.0 }).collect();
        v.extend([10.5; 7]);
        let j = judge(&v);
        assert!(j.iter().all(|p| p.signals.is_empty()), "7 points above: no run yet");
        v.push(10.5);
        let j = judge(&v);
        assert_eq!(j.last().unwrap().signals, vec![Rule::Run]);
        // Its centre is that of the 16 points before it.
        let c = j.last().unwrap().limits.unwrap().centre;
        assert!((c - (89.0 + 7.0 * 10.5) / 16.0).abs() < 1e-12);
    }

    #[test]
    fn identical_sessions_stay_in_control_and_a_step_after_them_does_not() {
        // MR̄ = 0: the limits close on the centre, rounding of the mean aside.
        let mut v = vec![0.1 + 0.2; 12];
        assert!(judge(&v).iter().all(|p| p.signals.is_empty()));
        v.push(0.3 * 1.001);
        assert_eq!(judge(&v).last().unwrap().signals, vec![Rule::BeyondLimits]);
    }
}
