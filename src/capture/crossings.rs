//! Gate changes → passes of the flag → same-direction crossings numbered by cycle, with
//! every missed or extra crossing flagged (docs/measurement.md, "From gate changes to
//! crossings").
//!
//! - **Pass instant.** A flag on the pendulum passes the gate twice per period, once
//!   each way, blocking it for a short interval each time. The pass instant is the
//!   middle of the blocked interval: for a gate at the rest position the flag's centre
//!   is in the beam then, whatever the speed, so the slow amplitude decay (which widens
//!   the interval) does not move it. A `lines` stream has only the blocked edge, which
//!   is the instant used (it drifts by half the widening; docs say so).
//! - **Pairing.** The first pass sets the direction; a pass is the same direction when
//!   it falls within a quarter period of a whole number of periods after the previous
//!   same-direction crossing. So every second pass is used, and a missed pass cannot
//!   swap the direction: the crossing after it gets the next-but-one cycle number.
//! - **Flags.** A second same-direction crossing in one cycle is extra; cycles without
//!   a crossing are missed (the cycle numbers keep the gap, so the fit is not shifted);
//!   a crossing that [`crate::measure::pendulum::off_line_crossings`] takes out is off
//!   the line — the same rule `measure` applies to the file. Flagged crossings are left
//!   out of the fit and the file, each named with its line.

use super::format::{Gate, GateEvent};
use crate::measure::pendulum::{Crossing, SetStats, fit_timestamps, off_line_crossings, timestamp_residuals};
use serde::Serialize;

/// One pass of the flag through the beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pass {
    /// The pass instant (s): the middle of the blocked interval, or the blocked edge.
    pub t_s: f64,
    /// How long the beam was blocked (s), when the unblocked edge is known.
    pub width_s: Option<f64>,
    /// Line of the blocked edge.
    pub line: u64,
}

/// What kind of irregularity a [`Flag`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FlagKind {
    /// A gate change without its partner (two blocked changes in a row, …).
    LostChange,
    /// A second same-direction crossing within one cycle.
    Extra,
    /// Cycles with no crossing before this line.
    Missed,
    /// A crossing off the fitted line by more than the residual limit.
    OffLine,
}

/// A flagged event, left out of the fit, with the line it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Flag {
    /// Line of the source (gate-event log or imported file).
    pub line: u64,
    /// Time of the event (s).
    pub t_s: f64,
    pub kind: FlagKind,
    /// What happened and what was done, for the technician.
    pub message: String,
}

/// The timer's clock went back: a restart, after which times are a new run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockWentBack {
    /// Line of the event with the earlier time.
    pub line: u64,
    pub t_s: f64,
    /// The time before it (s).
    pub previous_t_s: f64,
}

/// Turns gate changes into passes as they arrive.
#[derive(Debug, Clone, Default)]
pub struct PassBuilder {
    edges_only: bool,
    open: Option<GateEvent>,
    last: Option<GateEvent>,
    /// Passes so far.
    pub passes: Vec<Pass>,
    /// Gate changes without their partner.
    pub flags: Vec<Flag>,
}

impl PassBuilder {
    /// A builder for a stream of both edges, or of blocked edges only (`lines`).
    pub fn new(edges_only: bool) -> Self {
        Self {
            edges_only,
            ..Self::default()
        }
    }

    /// Takes one gate change; a time before the previous one is refused (the events
    /// up to it are kept).
    pub fn push(&mut self, e: GateEvent) -> Result<(), ClockWentBack> {
        if let Some(last) = self.last
            && (e.t_s < last.t_s || (self.edges_only && e.t_s == last.t_s))
        {
            return Err(ClockWentBack {
                line: e.line,
                t_s: e.t_s,
                previous_t_s: last.t_s,
            });
        }
        let first = self.last.is_none();
        self.last = Some(e);
        if self.edges_only {
            self.passes.push(Pass {
                t_s: e.t_s,
                width_s: None,
                line: e.line,
            });
            return Ok(());
        }
        match (e.gate, self.open.take()) {
            (Gate::Blocked, None) => self.open = Some(e),
            (Gate::Blocked, Some(b)) => {
                self.flags.push(Flag {
                    line: b.line,
                    t_s: b.t_s,
                    kind: FlagKind::LostChange,
                    message: format!(
                        "blocked at t = {} s and again at line {} with no unblocked change between (a lost gate change?): that pass is left out",
                        b.t_s, e.line
                    ),
                });
                self.open = Some(e);
            }
            (Gate::Unblocked, Some(b)) => self.passes.push(Pass {
                t_s: 0.5 * (b.t_s + e.t_s),
                width_s: Some(e.t_s - b.t_s),
                line: b.line,
            }),
            // The stream began with the flag in the beam: nothing to pair.
            (Gate::Unblocked, None) if first => {}
            (Gate::Unblocked, None) => self.flags.push(Flag {
                line: e.line,
                t_s: e.t_s,
                kind: FlagKind::LostChange,
                message: "unblocked with no blocked change before it (a lost gate change?): a pass is missing here"
                    .into(),
            }),
        }
        Ok(())
    }
}

/// A same-direction crossing with its cycle number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleCrossing {
    /// Cycle number k (0 for the first crossing).
    pub cycle: u64,
    /// Crossing time (s).
    pub t_s: f64,
    /// Amplitude in flag half-widths, 1/sin(π w/T), from the blocked width w.
    pub amplitude: Option<f64>,
    /// Line of the blocked edge.
    pub line: u64,
}

impl CycleCrossing {
    fn crossing(&self) -> Crossing {
        Crossing {
            t_s: self.t_s,
            amplitude: self.amplitude,
            cycle: Some(self.cycle),
        }
    }
}

/// The crossings of a run so far and their fit.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Analysis {
    /// Passes seen.
    pub passes: usize,
    /// Crossings kept for the fit, in time order.
    pub crossings: Vec<CycleCrossing>,
    /// Everything flagged, in line order.
    pub flagged: Vec<Flag>,
    /// The least-squares period of the kept crossings (3 or more).
    pub fit: Option<SetStats>,
    /// Residual standard deviation of the fit (s), before the timer-u floor.
    pub scatter_s: Option<f64>,
}

/// A robust period from passes: the median time between every second pass.
fn period_estimate(passes: &[Pass]) -> Option<f64> {
    if passes.len() < 3 {
        return None;
    }
    let d: Vec<f64> = passes.windows(3).map(|w| w[2].t_s - w[0].t_s).collect();
    let t = crate::measure::pendulum::median(&d);
    (t > 0.0 && t.is_finite()).then_some(t)
}

/// The largest distance from a whole number of periods at which a pass still counts
/// as a same-direction crossing (in periods).
// NOTE: the passes the other way lie half a period off for a gate at the rest
// position; a quarter period separates the two directions for any gate within 70 % of
// the amplitude from rest.
const SAME_DIRECTION_WINDOW: f64 = 0.25;

/// Numbers the same-direction crossings by cycle and flags extras and gaps.
fn number_cycles(passes: &[Pass], period_s: f64, flags: &mut Vec<Flag>) -> Vec<CycleCrossing> {
    let amplitude = |p: &Pass| {
        p.width_s
            .filter(|w| *w > 0.0 && *w < period_s / 2.0)
            .map(|w| 1.0 / (std::f64::consts::PI * w / period_s).sin())
    };
    let Some(first) = passes.first() else {
        return Vec::new();
    };
    let mut out = vec![CycleCrossing {
        cycle: 0,
        t_s: first.t_s,
        amplitude: amplitude(first),
        line: first.line,
    }];
    for p in &passes[1..] {
        let last = out[out.len() - 1];
        let x = (p.t_s - last.t_s) / period_s;
        let n = x.round();
        if (x - n).abs() > SAME_DIRECTION_WINDOW {
            continue;
        }
        if n < 1.0 {
            flags.push(Flag {
                line: p.line,
                t_s: p.t_s,
                kind: FlagKind::Extra,
                message: format!(
                    "an extra crossing {:.4} s after the one at line {} (cycle {}): left out",
                    p.t_s - last.t_s,
                    last.line,
                    last.cycle
                ),
            });
            continue;
        }
        let k = last.cycle + n as u64;
        if n > 1.0 {
            flags.push(Flag {
                line: p.line,
                t_s: p.t_s,
                kind: FlagKind::Missed,
                message: format!(
                    "no crossing for {} cycle(s) before this one (missed by the gate?): counted as cycle {k}, the gap left out of the fit",
                    n as u64 - 1
                ),
            });
        }
        out.push(CycleCrossing {
            cycle: k,
            t_s: p.t_s,
            amplitude: amplitude(p),
            line: p.line,
        });
    }
    out
}

/// The crossings of `passes` and their period fit for set `set`: cycles numbered,
/// extras and off-line crossings flagged and left out (module docs).
pub fn analyse(set: &str, passes: &[Pass], lost: &[Flag], timer_u_s: f64) -> Analysis {
    let mut flagged = lost.to_vec();
    let Some(period_s) = period_estimate(passes) else {
        return Analysis {
            passes: passes.len(),
            flagged,
            ..Analysis::default()
        };
    };
    let mut crossings = number_cycles(passes, period_s, &mut flagged);
    let all: Vec<Crossing> = crossings.iter().map(CycleCrossing::crossing).collect();
    for i in off_line_crossings(&all, timer_u_s).into_iter().rev() {
        let c = crossings.remove(i);
        let r = timestamp_residuals(&all)[i];
        flagged.push(Flag {
            line: c.line,
            t_s: c.t_s,
            kind: FlagKind::OffLine,
            message: format!(
                "the crossing of cycle {} is {r:.3e} s ({:.0} timer u) off the fitted period (limit {} u): left out",
                c.cycle,
                r.abs() / timer_u_s,
                crate::measure::pendulum::TIMESTAMP_RESIDUAL_K
            ),
        });
    }
    flagged.sort_by_key(|f| f.line);
    let kept: Vec<Crossing> = crossings.iter().map(CycleCrossing::crossing).collect();
    let fit = fit_timestamps(set, &kept, timer_u_s);
    let scatter_s = (kept.len() >= 3).then(|| {
        let r = timestamp_residuals(&kept);
        (r.iter().map(|x| x * x).sum::<f64>() / (r.len() as f64 - 2.0)).sqrt()
    });
    Analysis {
        passes: passes.len(),
        crossings,
        flagged,
        fit,
        scatter_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::simulate::{Pendulum, gate_changes};

    fn passes_of(events: &[GateEvent]) -> PassBuilder {
        let mut b = PassBuilder::new(false);
        for e in events {
            b.push(*e).unwrap();
        }
        b
    }

    /// A damped pendulum with the gate at rest: the middle of each blocked interval is
    /// the zero crossing t = n·T_d/2 after the start, late by ζ/(ω₀A²) only (A in flag
    /// half-widths: the decay makes the exit edge a little slower than the entry edge).
    #[test]
    fn midpoints_are_the_analytic_zero_crossings() {
        let p = Pendulum {
            jitter_s: 0.0,
            miss_probability: 0.0,
            ..Pendulum::new(1.6)
        };
        let ev = gate_changes(&p, 200, 1);
        let b = passes_of(&ev);
        let td = p.damped_period_s();
        let w0 = 2.0 * std::f64::consts::PI / p.period_s;
        for (n, pass) in b.passes.iter().enumerate() {
            let zero = p.start_s + n as f64 * td / 2.0;
            let a = p.amplitude * (-p.damping_ratio * w0 * (zero - p.start_s)).exp();
            let exact = zero + p.damping_ratio / (w0 * a * a);
            // NOTE: the 6-decimal times of the stream round each edge by 0.5 µs.
            assert!((pass.t_s - exact).abs() < 1e-6, "pass {n}: {} vs {exact}", pass.t_s);
        }
        let a = analyse("Izz", &b.passes, &b.flags, 1e-4);
        assert!(a.flagged.is_empty(), "{:?}", a.flagged);
        assert_eq!(a.crossings.len(), 100);
        let fit = a.fit.unwrap();
        // The widening blocked interval gives the decay, hence the undamped period.
        assert!(
            (fit.damping_ratio.unwrap() - p.damping_ratio).abs() < 2e-5,
            "{:?}",
            fit.damping_ratio
        );
        assert!((fit.mean_s - 1.6).abs() < 1e-6, "{}", fit.mean_s);
    }

    #[test]
    fn a_missed_pass_keeps_the_cycle_count_and_an_extra_one_is_left_out() {
        let p = Pendulum {
            jitter_s: 2e-5,
            miss_probability: 0.0,
            ..Pendulum::new(1.6)
        };
        let mut ev = gate_changes(&p, 100, 3);
        // Remove the 41st pass (both its edges: a same-direction one) and add a bounce
        // 5 ms after the 61st.
        ev.drain(80..82);
        let bounce = ev[119].t_s + 0.005;
        ev.insert(
            120,
            GateEvent {
                t_s: bounce,
                gate: Gate::Blocked,
                line: 9000,
            },
        );
        ev.insert(
            121,
            GateEvent {
                t_s: bounce + 0.001,
                gate: Gate::Unblocked,
                line: 9001,
            },
        );
        let b = passes_of(&ev);
        let a = analyse("Izz", &b.passes, &b.flags, 1e-4);
        let kinds: Vec<FlagKind> = a.flagged.iter().map(|f| f.kind).collect();
        assert!(
            kinds.contains(&FlagKind::Missed) && kinds.contains(&FlagKind::Extra),
            "{:?}",
            a.flagged
        );
        assert!(a.flagged.iter().any(|f| f.line == 9000));
        assert!(a.crossings.iter().all(|c| c.line != 9000));
        assert_eq!(a.crossings.last().unwrap().cycle, 49);
        let fit = a.fit.unwrap();
        assert!(
            (fit.mean_s - 1.6).abs() < 4.0 * fit.u_mean_s,
            "{} ± {}",
            fit.mean_s,
            fit.u_mean_s
        );
    }

    #[test]
    fn a_lost_change_and_a_clock_that_goes_back() {
        let ev = |t_s, gate, line| GateEvent { t_s, gate, line };
        let mut b = PassBuilder::new(false);
        b.push(ev(0.0, Gate::Blocked, 5)).unwrap();
        b.push(ev(0.8, Gate::Blocked, 6)).unwrap();
        assert_eq!(b.flags[0].line, 5);
        let e = b.push(ev(0.1, Gate::Unblocked, 7)).unwrap_err();
        assert_eq!((e.line, e.previous_t_s), (7, 0.8));
    }
}
