//! Guided entry of period readings (`spinbal enter`, docs/technician-guide.md §3).
//!
//! Sets are offered in measuring order (calibration, then each fixture's tare and its
//! orientations), starting at the first incomplete one. Every typed reading is checked
//! against what `measure` refuses or flags before it is written: out of
//! `table.period_range_s` is refused; a reading far from the set so far, or
//! implausible against the other sets (not longer than the empty table, not longer
//! than its fixture's tare, far from the other orientations) is recorded only after an
//! explicit yes. Readings go through [`PeriodLog`], which syncs each one to disk before
//! it is confirmed here.

use crate::measure::log::{LogError, LogRow, NewRow, PeriodLog};
use crate::measure::pendulum::{OUTLIER_Z, median, robust_center_scale};
use crate::measure::session::{EntryPlan, PlannedSet, SessionError, SetRole, parse_period};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Errors of an entry session.
#[derive(Debug, Error)]
pub enum EntryError {
    /// The periods file.
    #[error(transparent)]
    Log(#[from] LogError),
    /// Reading the operator's input or writing the prompts failed.
    #[error("terminal: {0}")]
    Terminal(#[from] std::io::Error),
}

/// Options of [`run_entry`].
#[derive(Debug, Clone, Default)]
pub struct EntryOptions {
    /// Readings wanted per set.
    pub repeats: usize,
    /// Sets given as light-gate crossings ([`captured_sets`]) and how many: complete
    /// already, and never offered for typing (a set is typed periods or crossings).
    pub captured: BTreeMap<String, usize>,
}

/// The sets that have crossings in the session's `[periods] timestamps_file`, with
/// their counts; none when it has no such file (or the file is not made yet).
pub fn captured_sets(plan: &EntryPlan) -> Result<BTreeMap<String, usize>, SessionError> {
    let mut out = BTreeMap::new();
    let Some(path) = plan.timestamps_path.as_deref().filter(|p| p.exists()) else {
        return Ok(out);
    };
    let (header, rows) = crate::measure::session::read_csv(path)?;
    let set = crate::measure::session::column(&header, "set", path)?;
    for (_, row) in rows {
        *out.entry(row[set].clone()).or_insert(0) += 1;
    }
    Ok(out)
}

/// What an entry session left on file.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EntrySummary {
    /// The periods CSV.
    pub file: PathBuf,
    /// Readings in use per planned set.
    pub readings: BTreeMap<String, usize>,
    /// Every planned set has the wanted number of readings.
    pub complete: bool,
    /// Sets still short, as `NAME n/N`.
    pub incomplete: Vec<String>,
}

/// The verdict on a typed reading.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Record it.
    Ok,
    /// Never record it (`measure` would refuse it); the reason.
    Refuse(String),
    /// Record it only after an explicit yes; the reason.
    Suspect(String),
}

/// NOTE: the robust scale of a set is floored at the timer's per-reading uncertainty:
/// a reading within a few timer σ of the median is never "suspect", because the timer
/// cannot resolve better (the same floor as u(T̄) in docs/measurement.md).
///
/// NOTE: with one reading in the set (or no scale at all), a reading more than 2 %
/// away (and more than 10 timer σ) is suspect: readings of one configuration agree to about 0.1 %
/// (0.02 % in data/example), a typo is off by far more.
const FIRST_PAIR_REL: f64 = 0.02;

/// NOTE: a first reading whose period differs by more than a factor 1.5 from the
/// median of the other sets of its kind (orientations, or tares) is suspect: a factor
/// 1.5 in period is 2.25 in inertia, beyond what the orientations of a compact payload
/// or the fixtures of one table differ by (7 % and 25 % in data/example), while a
/// misplaced decimal point is a factor 10.
const KIND_BAND: f64 = 1.5;

fn medians(log: &PeriodLog, names: impl Iterator<Item = String>) -> Vec<(String, f64)> {
    names
        .filter_map(|n| {
            let v: Vec<f64> = log.active(&n).iter().filter_map(|r| r.period_s).collect();
            (!v.is_empty()).then(|| (n, median(&v)))
        })
        .collect()
}

/// Checks one typed reading of `set` (`typed` as shown back, `value_s` its value)
/// against the session's range, the set so far (without the reading of repeat
/// `replacing`, for a correction) and the other sets.
pub fn check_reading(
    plan: &EntryPlan,
    log: &PeriodLog,
    set: &PlannedSet,
    typed: &str,
    value_s: f64,
    replacing: Option<u64>,
) -> Verdict {
    let v = value_s;
    if let Some([lo, hi]) = plan.period_range_s
        && !(lo..=hi).contains(&v)
    {
        return Verdict::Refuse(format!(
            "{typed} s is outside the session's plausible range [{lo}, {hi}] s (table.period_range_s); `measure` would refuse it"
        ));
    }
    let so_far: Vec<f64> = log
        .active(&set.name)
        .iter()
        .filter(|r| replacing.is_none_or(|n| r.repeat != Some(n)))
        .filter_map(|r| r.period_s)
        .collect();
    let timer = plan.timer_u_s;
    // NOTE: the centre and scale come from the set so far, without the new reading: a
    // typo among few readings would otherwise inflate the scale that judges it (two
    // equal readings and a 10× typo give a modified z-score of only 2.4).
    let scale = robust_center_scale(&so_far).map_or(0.0, |c| c.1).max(timer);
    if so_far.len() >= 2 && scale > 0.0 {
        let med = median(&so_far);
        let z = (v - med).abs() / scale;
        if z > OUTLIER_Z {
            return Verdict::Suspect(format!(
                "{typed} s is {z:.0} σ from this set's median {med:.4} s (`measure` flags beyond {OUTLIER_Z} σ)"
            ));
        }
    } else if !so_far.is_empty() {
        let med = median(&so_far);
        let d = (v - med).abs();
        if d > FIRST_PAIR_REL * med && d > 10.0 * timer {
            return Verdict::Suspect(format!(
                "{typed} s differs by {:.0} % from this set's reading(s) so far ({med} s)",
                100.0 * d / med
            ));
        }
    }
    if so_far.len() >= 3 {
        return Verdict::Ok;
    }
    let role_sets = |f: &dyn Fn(&SetRole) -> bool| {
        plan.sets
            .iter()
            .filter(|s| s.name != set.name && f(&s.role))
            .map(|s| s.name.clone())
            .collect::<Vec<_>>()
    };
    if set.role != SetRole::Empty
        && let Some((name, e)) = medians(log, role_sets(&|r| *r == SetRole::Empty).into_iter()).pop()
        && v <= e
    {
        return Verdict::Suspect(format!(
            "{typed} s is not longer than the empty table's period ({name}: {e:.4} s), but anything mounted adds inertia"
        ));
    }
    let band = |kind: &str, others: Vec<(String, f64)>| {
        let m: Vec<f64> = others.iter().map(|o| o.1).collect();
        let mid = median(&m);
        (!m.is_empty() && (v > KIND_BAND * mid || v < mid / KIND_BAND)).then(|| {
            Verdict::Suspect(format!(
                "{typed} s is a factor {:.1} from the other {kind}' median period {mid:.4} s",
                if v > mid { v / mid } else { mid / v }
            ))
        })
    };
    match &set.role {
        SetRole::Orientation { fixture } => {
            let tare = role_sets(&|r| matches!(r, SetRole::Tare { fixture: f } if f == fixture));
            if let Some((name, t)) = medians(log, tare.into_iter()).pop()
                && v <= t
            {
                return Verdict::Suspect(format!(
                    "{typed} s is not longer than the tare of fixture \"{fixture}\" ({name}: {t:.4} s); `measure` refuses a body set that is not"
                ));
            }
            let others = medians(
                log,
                role_sets(&|r| matches!(r, SetRole::Orientation { .. })).into_iter(),
            );
            if let Some(s) = band("orientations", others) {
                return s;
            }
        }
        SetRole::Tare { fixture } => {
            let bodies = role_sets(&|r| matches!(r, SetRole::Orientation { fixture: f } if f == fixture));
            if let Some((name, b)) = medians(log, bodies.into_iter())
                .into_iter()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                && v >= b
            {
                return Verdict::Suspect(format!(
                    "{typed} s is not shorter than the body in fixture \"{fixture}\" ({name}: {b:.4} s); `measure` refuses a body set that is not longer than its tare"
                ));
            }
            if let Some(s) = band(
                "tares",
                medians(log, role_sets(&|r| matches!(r, SetRole::Tare { .. })).into_iter()),
            ) {
                return s;
            }
        }
        SetRole::Empty | SetRole::Calibration => {}
    }
    Verdict::Ok
}

const HELP: &str = "   Type one period in seconds per line, exactly as the timer shows it (the digits are kept).
   Commands (any case):
     skip                        leave this set for later
     undo [SET]                  withdraw the last reading of this set (or of SET)
                                 (in a set not started yet: of the previous set)
     correct [SET] [N] VAL       replace a reading (the last one, or reading N as the prompt numbered it) by VAL
     quit                        stop here; everything confirmed is saved
     help                        this text
   Nothing is deleted: undo and correct add rows that supersede earlier ones.";

struct Session<'a> {
    plan: &'a EntryPlan,
    log: &'a mut PeriodLog,
    opts: EntryOptions,
    input: &'a mut dyn BufRead,
    out: &'a mut dyn Write,
}

impl Session<'_> {
    fn read_line(&mut self) -> Result<Option<String>, EntryError> {
        let mut line = String::new();
        if self.input.read_line(&mut line)? == 0 {
            return Ok(None);
        }
        Ok(Some(line.trim().to_string()))
    }

    fn summary(&self) -> EntrySummary {
        let mut readings = BTreeMap::new();
        let mut incomplete = Vec::new();
        for s in &self.plan.sets {
            let n = self.log.active(&s.name).len();
            readings.insert(s.name.clone(), n);
            if n < self.opts.repeats && !self.opts.captured.contains_key(&s.name) {
                incomplete.push(format!("{} {n}/{}", s.name, self.opts.repeats));
            }
        }
        EntrySummary {
            file: self.log.path().to_path_buf(),
            readings,
            complete: incomplete.is_empty(),
            incomplete,
        }
    }

    fn stop(&mut self, why: &str) -> Result<EntrySummary, EntryError> {
        let s = self.summary();
        writeln!(
            self.out,
            "\n{why}: everything confirmed is saved in {}; run `spinbal enter` again to resume",
            s.file.display()
        )?;
        if !s.incomplete.is_empty() {
            writeln!(self.out, "   incomplete: {}", s.incomplete.join(", "))?;
        }
        Ok(s)
    }

    /// Asks a yes/no question until it gets y/yes or n/no (any case); an empty answer
    /// (Enter) or the end of input is no. Anything else — a reading typed too early —
    /// is named and the question asked again, so no number is ever swallowed.
    fn confirm(&mut self, question: &str) -> Result<bool, EntryError> {
        loop {
            write!(self.out, "   {question} — record anyway? [y/N]: ")?;
            self.out.flush()?;
            let Some(a) = self.read_line()? else {
                return Ok(false);
            };
            match a.trim().to_lowercase().as_str() {
                "y" | "yes" => return Ok(true),
                "" | "n" | "no" => return Ok(false),
                other => writeln!(
                    self.out,
                    "   \"{other}\" is not an answer: type y to record the reading above, n (or Enter) to drop it; then type the next reading"
                )?,
            }
        }
    }

    /// `saved. n = …` after a reading (`what` = "saved"), or the state after a withdrawal.
    fn stats_line(&mut self, what: &str, set: &str, row: &LogRow) -> Result<(), EntryError> {
        let v: Vec<f64> = self.log.active(set).iter().filter_map(|r| r.period_s).collect();
        let n = v.len();
        let rep = row.repeat.map_or(String::new(), |r| format!(" [repeat {r}]"));
        if n == 0 {
            return Ok(writeln!(
                self.out,
                "   {what} n = 0: no reading in use in \"{set}\"{rep}"
            )?);
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        if n == 1 {
            writeln!(
                self.out,
                "   {what} n = 1, mean = {mean:.5} s (n = 1, no spread yet){rep}"
            )?;
        } else {
            let std = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
            writeln!(
                self.out,
                "   {what} n = {n}, mean = {mean:.5} s, std = {std:.1e} s{rep}"
            )?;
        }
        Ok(())
    }

    /// Checks, asks if needed, and appends a reading (or a correction).
    fn record(
        &mut self,
        set: &PlannedSet,
        value_text: &str,
        supersedes: Option<u64>,
        typed: &str,
    ) -> Result<Option<LogRow>, EntryError> {
        let v = match parse_period(value_text) {
            Ok(v) => v,
            Err(_) if value_text.chars().next().is_some_and(|c| c.is_alphabetic()) => {
                writeln!(
                    self.out,
                    "   not recorded: \"{value_text}\" is neither a period nor a command (type `help`)"
                )?;
                return Ok(None);
            }
            Err(e) => {
                writeln!(self.out, "   not recorded: {e}")?;
                return Ok(None);
            }
        };
        let mut note = String::new();
        match check_reading(self.plan, self.log, set, value_text, v, supersedes) {
            Verdict::Ok => {}
            Verdict::Refuse(m) => {
                writeln!(self.out, "   not recorded: {m}")?;
                return Ok(None);
            }
            Verdict::Suspect(m) => {
                if !self.confirm(&m)? {
                    writeln!(self.out, "   not recorded.")?;
                    return Ok(None);
                }
                note = format!("recorded after a warning: {m}");
            }
        }
        let row = self.log.append(NewRow {
            set: &set.name,
            period_text: value_text,
            supersedes,
            typed,
            note: &note,
        })?;
        Ok(Some(row))
    }

    /// `undo [SET]` and `correct [SET] [N] VALUE` (N: the reading number the prompt showed).
    fn amend(&mut self, current: &PlannedSet, cmd: &str, args: &[&str], typed: &str) -> Result<(), EntryError> {
        let (set, args) = match args.first().and_then(|a| self.plan.sets.iter().find(|s| s.name == *a)) {
            Some(s) => (s.clone(), &args[1..]),
            // A set just completed has moved the prompt on: without a set name, undo and
            // correct act on the set of the last reading when this set has none yet.
            None if self.log.active(&current.name).is_empty() => {
                let last = self.log.rows().iter().rev().find(|r| !r.period_text.is_empty());
                let set = last
                    .and_then(|r| self.plan.sets.iter().find(|s| s.name == r.set))
                    .unwrap_or(current);
                (set.clone(), args)
            }
            None => (current.clone(), args),
        };
        if let Err(e) = self.log.require_audit() {
            writeln!(self.out, "   not possible: {e}")?;
            return Ok(());
        }
        // Numbered as the prompt numbers them ([`PeriodLog::readings`]); `undo` and a
        // bare `correct` take the reading typed last.
        let numbered: Vec<LogRow> = self.log.readings(&set.name).into_iter().cloned().collect();
        let last = self.log.active(&set.name).last().map(|r| r.line);
        let last = numbered.iter().find(|r| Some(r.line) == last);
        let (target, value) = match (cmd, args) {
            ("undo", []) => (last, None),
            ("correct", [v]) => (last, Some(*v)),
            ("correct", [r, v]) => match r.parse::<usize>() {
                Ok(k) if k >= 1 => (numbered.get(k - 1), Some(*v)),
                _ => {
                    writeln!(
                        self.out,
                        "   usage: correct [SET] [N] VALUE (reading number \"{r}\" is not 1, 2, …)"
                    )?;
                    return Ok(());
                }
            },
            _ => {
                writeln!(self.out, "   usage: undo [SET] | correct [SET] [N] VALUE")?;
                return Ok(());
            }
        };
        let number = target
            .and_then(|t| numbered.iter().position(|r| r.line == t.line))
            .map_or(0, |i| i + 1);
        let Some(target) = target.cloned() else {
            writeln!(
                self.out,
                "   nothing to {cmd}: no such reading in use in \"{}\"",
                set.name
            )?;
            return Ok(());
        };
        let Some(rep) = target.repeat else {
            writeln!(self.out, "   not possible: that row has no repeat number to refer to")?;
            return Ok(());
        };
        match value {
            None => {
                let row = self.log.append(NewRow {
                    set: &set.name,
                    period_text: "",
                    supersedes: Some(rep),
                    typed,
                    note: "withdrawn",
                })?;
                writeln!(
                    self.out,
                    "   withdrew \"{}\" reading {number} (repeat {rep}, {} s): it stays in the file, superseded by line {}",
                    set.name, target.period_text, row.line
                )?;
                self.stats_line("now", &set.name, &row)?;
            }
            Some(v) if v.trim() == target.period_text.trim() => {
                // The same digits: a correction row would change nothing but the file.
                writeln!(
                    self.out,
                    "   nothing to correct: \"{}\" reading {number} is {v} s already",
                    set.name
                )?;
            }
            Some(v) => {
                if let Some(row) = self.record(&set, v, Some(rep), typed)? {
                    writeln!(
                        self.out,
                        "   corrected \"{}\" reading {number} (repeat {rep}): {} s → {v} s (line {}; the old row stays in the file)",
                        set.name, target.period_text, row.line
                    )?;
                    self.stats_line("saved.", &set.name, &row)?;
                }
            }
        }
        Ok(())
    }

    fn run(&mut self) -> Result<EntrySummary, EntryError> {
        let total = self.plan.sets.len();
        let captured = self.opts.captured.clone();
        let complete = |log: &PeriodLog, s: &PlannedSet, n: usize| {
            captured.contains_key(&s.name) || log.active(&s.name).len() >= n
        };
        let done = self
            .plan
            .sets
            .iter()
            .filter(|s| complete(self.log, s, self.opts.repeats))
            .count();
        if !self.log.rows().is_empty() || !captured.is_empty() {
            writeln!(self.out, "{done} of {total} sets complete on file")?;
        }
        for (name, n) in captured
            .iter()
            .filter(|(c, _)| self.plan.sets.iter().any(|s| &s.name == *c))
        {
            let file = self.plan.timestamps_path.as_deref().unwrap_or(Path::new(""));
            writeln!(
                self.out,
                "   set \"{name}\": {n} light-gate crossings in {} (captured): not typed",
                file.display()
            )?;
        }
        let mut skipped: BTreeSet<String> = BTreeSet::new();
        let mut current: Option<String> = None;
        while let Some((i, set)) = self
            .plan
            .sets
            .iter()
            .enumerate()
            .find(|(_, s)| !skipped.contains(&s.name) && !complete(self.log, s, self.opts.repeats))
        {
            let set = set.clone();
            let n = self.log.active(&set.name).len();
            if current.as_deref() != Some(set.name.as_str()) {
                writeln!(
                    self.out,
                    "\n== set \"{}\" ({} of {total}): {} ==",
                    set.name,
                    i + 1,
                    set.what
                )?;
                if n > 0 {
                    writeln!(self.out, "   resuming: {n} reading(s) already on file")?;
                }
                current = Some(set.name.clone());
            }
            write!(
                self.out,
                "{} reading {}/{} (s) [help skip undo correct quit]: ",
                set.name,
                n + 1,
                self.opts.repeats
            )?;
            self.out.flush()?;
            let Some(line) = self.read_line()? else {
                return self.stop("end of input");
            };
            let words: Vec<&str> = line.split_whitespace().collect();
            let Some(first) = words.first() else {
                continue;
            };
            match first.to_lowercase().as_str() {
                "help" | "h" | "?" => writeln!(self.out, "{HELP}")?,
                "skip" => {
                    skipped.insert(set.name.clone());
                    writeln!(
                        self.out,
                        "   skipped \"{}\": it stays incomplete; `spinbal enter` offers it again next time",
                        set.name
                    )?;
                }
                "quit" | "q" | "exit" => return self.stop("stopped"),
                c @ ("undo" | "correct") => {
                    let c = c.to_string();
                    self.amend(&set, &c, &words[1..], &line)?;
                }
                _ => {
                    if let Some(row) = self.record(&set, &line, None, &line)? {
                        self.stats_line("saved.", &set.name, &row)?;
                    }
                }
            }
        }
        let s = self.summary();
        if s.complete {
            writeln!(
                self.out,
                "\nall sets complete. Next: spinbal measure {}",
                self.plan.path.display()
            )?;
        } else {
            writeln!(
                self.out,
                "\nskipped sets are still incomplete: {}",
                s.incomplete.join(", ")
            )?;
        }
        Ok(s)
    }
}

/// Runs an entry session: prompts on `out`, answers from `input`, readings into `log`.
pub fn run_entry(
    plan: &EntryPlan,
    log: &mut PeriodLog,
    opts: EntryOptions,
    input: &mut dyn BufRead,
    out: &mut dyn Write,
) -> Result<EntrySummary, EntryError> {
    Session {
        plan,
        log,
        opts,
        input,
        out,
    }
    .run()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::log::NewRow;

    fn plan() -> EntryPlan {
        let role = |name: &str, role: SetRole| PlannedSet {
            name: name.into(),
            what: String::new(),
            role,
        };
        EntryPlan {
            path: "s.toml".into(),
            sets: vec![role("empty", SetRole::Empty), role("calibration", SetRole::Calibration)],
            periods_path: "periods.csv".into(),
            timestamps_path: None,
            timer_u_s: 3e-4,
            period_range_s: None,
            operator: String::new(),
        }
    }

    #[test]
    fn a_ten_times_typo_is_suspect_however_few_readings_there_are() {
        let d = tempfile::tempdir().unwrap();
        let (mut log, _) = PeriodLog::open(&d.path().join("periods.csv"), "t").unwrap();
        let p = plan();
        let empty = &p.sets[0];
        let check = |log: &PeriodLog, v: f64| check_reading(&p, log, empty, &v.to_string(), v, None);
        // Nothing to compare with (no range): the first reading cannot be judged.
        assert_eq!(check(&log, 7.313), Verdict::Ok);
        for (k, v) in ["0.7313", "0.7313", "0.7313"].iter().enumerate() {
            log.append(NewRow {
                set: "empty",
                period_text: v,
                ..Default::default()
            })
            .unwrap();
            assert!(
                matches!(check(&log, 7.313), Verdict::Suspect(_)),
                "after {} reading(s)",
                k + 1
            );
            assert!(matches!(check(&log, 0.07313), Verdict::Suspect(_)));
            assert_eq!(check(&log, 0.7315), Verdict::Ok, "within the timer's resolution");
        }
        // The calibration's first reading is judged against the empty table.
        let cal = &p.sets[1];
        assert!(matches!(
            check_reading(&p, &log, cal, "0.07313", 0.07313, None),
            Verdict::Suspect(m) if m.contains("not longer than the empty table")
        ));
    }
}
