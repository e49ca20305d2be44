//! The session's files during a capture or import, and the run as it goes.
//!
//! - **Gate-event log** (`gate-events.csv` beside the session, `capture` only): every
//!   line received, as received (bytes that are not UTF-8 as `\xNN`), with the time and
//!   state read from it and the wall-clock time; appended and `fsync`ed as it arrives,
//!   locked and torn-line-repaired like `enter`'s periods file
//!   ([`crate::measure::log::AppendFile`]), never rewritten.
//! - **Original file** (`import` only): copied unchanged beside the session when its
//!   crossings are appended.
//! - **Timestamps file** (`[periods] timestamps_file`): at the end, the set's kept
//!   crossings are appended in one write (with their cycle number and the line they
//!   came from), and each flagged event as a `#` comment line, which readers skip.

use super::CaptureError;
use super::crossings::{Analysis, ClockWentBack, Flag, PassBuilder, analyse};
use super::format::{Format, GateEvent, LineParser, LineProblem, Parsed, VERNIER2};
use super::serial::escape_bytes;
pub use super::summary::{FilesView, FlagView, Summary, ValueU};
use crate::measure::log::{AppendFile, AppendLine, Opener, is_complete_timestamp, rfc3339_utc};
use crate::measure::session::TIMESTAMPS_HEADER;
use std::path::{Path, PathBuf};

/// Header of the gate-event log; `received_at` last, so a torn row never parses whole.
pub const EVENT_LOG_HEADER: [&str; 8] = ["set", "run", "line", "state", "t_s", "text", "note", "received_at"];

/// Name of the gate-event log beside the session.
pub const EVENT_LOG_NAME: &str = "gate-events.csv";

/// What a technician should know about a run of blocked edges only.
pub const EDGES_ONLY_NOTE: &str = "blocked edges only: the edge is early by half the blocked time, which grows as the swing decays, so the period comes out short (by up to 1e-4 of it over a few hundred cycles of a lightly damped table); a timer that reports both edges (vernier2) avoids this";

/// Unparseable lines in a row after which the stream is taken as garbage.
// NOTE: one bad line is noise on the cable (reported, left out); three in a row is a
// wrong baud rate or not a timer at all.
const GARBAGE_RUN: u32 = 3;

const ACTIVITY: &str = "`spinbal capture` or `import` is writing this file";

/// Where a set's crossings go: the session and its files.
#[derive(Debug, Clone)]
pub struct Target {
    /// The session TOML.
    pub session: PathBuf,
    /// The set captured.
    pub set: String,
    /// `[periods] timestamps_file`.
    pub timestamps_path: PathBuf,
    /// `table.timer_u_s` (s).
    pub timer_u_s: f64,
    /// `table.period_range_s`, if given: the fitted period must fall in it.
    pub period_range_s: Option<[f64; 2]>,
    /// `[session] operator`.
    pub operator: String,
}

/// Reads the session for a capture of `set`: it must name a timestamps file and the
/// set, and the set must have no periods yet.
pub fn target(session: &Path, set: &str) -> Result<Target, CaptureError> {
    let plan = crate::measure::session::entry_plan(session)?;
    let timestamps_path = plan
        .timestamps_path
        .clone()
        .ok_or_else(|| CaptureError::NoTimestampsFile {
            path: session.to_path_buf(),
        })?;
    if !plan.sets.iter().any(|s| s.name == set) {
        return Err(CaptureError::UnknownSet {
            path: session.to_path_buf(),
            set: set.to_string(),
            known: plan.sets.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", "),
        });
    }
    if plan.periods_path.exists() {
        let (h, rows) = crate::measure::session::read_csv(&plan.periods_path)?;
        let cs = crate::measure::session::column(&h, "set", &plan.periods_path)?;
        if let Some((line, _)) = rows.iter().find(|(_, r)| r[cs] == set) {
            return Err(CaptureError::SetHasData {
                path: plan.periods_path.clone(),
                line: *line,
                set: set.to_string(),
                what: "period readings",
            });
        }
    }
    Ok(Target {
        session: session.to_path_buf(),
        set: set.to_string(),
        timestamps_path,
        timer_u_s: plan.timer_u_s,
        period_range_s: plan.period_range_s,
        operator: plan.operator,
    })
}

/// True when `fragment` (a last line without its newline) is a whole row of a file
/// whose header is `header_line`: every field, and `check` on the record.
fn whole_row(header_line: &str, fragment: &str, check: impl Fn(&csv::StringRecord) -> bool) -> bool {
    let text = format!("{header_line}\n{fragment}\n");
    let mut r = csv::ReaderBuilder::new().has_headers(true).from_reader(text.as_bytes());
    let n = r.headers().map_or(0, |h| h.len());
    match r.records().next() {
        Some(Ok(rec)) => rec.len() == n && check(&rec),
        _ => false,
    }
}

/// The timestamps file, locked, with its columns and the set checked absent.
struct Timestamps {
    file: AppendFile,
    set_col: usize,
    t_col: usize,
}

fn open_timestamps(t: &Target, operator: &str, notes: &mut Vec<String>) -> Result<Timestamps, CaptureError> {
    let opener = Opener {
        activity: ACTIVITY,
        operator,
    };
    let (mut file, mut text) = AppendFile::open(&t.timestamps_path, &TIMESTAMPS_HEADER, opener)?;
    let header = file.header().to_vec();
    let col = |n: &str| header.iter().position(|h| h == n);
    let (Some(set_col), Some(t_col)) = (col("set"), col("t_s")) else {
        return Err(CaptureError::File {
            path: t.timestamps_path.clone(),
            line: 1,
            message: format!(
                "header must have `set` and `t_s` columns (found: {})",
                header.join(", ")
            ),
        });
    };
    // A torn row is one without all its fields, or with its time cut short of a number.
    notes.extend(file.repair_last_line(&mut text, |h, frag| {
        whole_row(h, frag, |rec| {
            rec.get(t_col).is_some_and(|t| t.trim().parse::<f64>().is_ok())
        })
    })?);
    drop(text);
    let (_, rows) = crate::measure::session::read_csv(&t.timestamps_path)?;
    if let Some((line, _)) = rows.iter().find(|(_, r)| r[set_col] == t.set) {
        return Err(CaptureError::SetHasData {
            path: t.timestamps_path.clone(),
            line: *line,
            set: t.set.clone(),
            what: "crossings",
        });
    }
    Ok(Timestamps { file, set_col, t_col })
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// `--cycles` crossings were kept.
    Cycles,
    /// Ctrl-C, or a hang-up or `kill` (SIGINT, SIGHUP, SIGTERM).
    Interrupted,
    /// The imported file ended.
    EndOfFile,
    /// The device disappeared (unplugged cable, timer switched off).
    Disconnected { reason: String },
    /// The timer's clock went back (a restart).
    ClockWentBack(ClockWentBack),
    /// The timer printed its header again (a restart).
    Restarted { line: u64 },
    /// Lines in a row that are not the format (wrong baud rate?).
    Garbage { line: u64, reason: String },
}

impl Stop {
    /// The word in the summary.
    pub fn word(&self) -> &'static str {
        match self {
            Stop::Cycles => "cycles",
            Stop::Interrupted => "interrupted",
            Stop::EndOfFile => "end_of_file",
            Stop::Disconnected { .. } => "disconnected",
            Stop::ClockWentBack(_) => "clock_went_back",
            Stop::Restarted { .. } => "restarted",
            Stop::Garbage { .. } => "garbage",
        }
    }

    /// True for the stops a technician asked for (or the end of a file).
    pub fn is_normal(&self) -> bool {
        matches!(self, Stop::Cycles | Stop::Interrupted | Stop::EndOfFile)
    }
}

/// A run of one set: its lines logged as they arrive, its passes and flags so far.
pub struct Recorder {
    target: Target,
    /// The gate-event log (`capture`), or `None` (`import`: the original copy is the record).
    events_log: Option<AppendFile>,
    /// The file the lines of events and flags are in (for `import`, the imported file
    /// until [`Recorder::finish`] copies it beside the session).
    source: PathBuf,
    /// `import`: the target of the copy, made only when the crossings are appended.
    copy_to: Option<PathBuf>,
    timestamps: Timestamps,
    parser: LineParser,
    builder: PassBuilder,
    run: String,
    received: u64,
    bad_in_a_row: u32,
}

/// Live progress: what the terminal shows after each event.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// Gate changes received.
    pub events: u64,
    pub analysis: Analysis,
}

impl Recorder {
    /// Starts a capture: opens the gate-event log and the timestamps file (both locked).
    pub fn capture(target: Target, format: Format, operator: &str) -> Result<(Recorder, Vec<String>), CaptureError> {
        let mut notes = Vec::new();
        let timestamps = open_timestamps(&target, operator, &mut notes)?;
        let dir = target.session.parent().unwrap_or(Path::new("."));
        let path = dir.join(EVENT_LOG_NAME);
        let opener = Opener {
            activity: ACTIVITY,
            operator,
        };
        let (mut log, mut text) = AppendFile::open(&path, &EVENT_LOG_HEADER, opener)?;
        let last = EVENT_LOG_HEADER.len() - 1;
        notes.extend(log.repair_last_line(&mut text, |h, frag| {
            whole_row(h, frag, |rec| rec.get(last).is_some_and(is_complete_timestamp))
        })?);
        let edges_only = format.edges_only();
        Ok((
            Self::new(target, Some(log), path, timestamps, format, edges_only),
            notes,
        ))
    }

    /// Starts an import: opens the timestamps file (locked); `file` is copied unchanged
    /// beside the session when its crossings are appended. `edges_only`: the file has
    /// blocked edges only.
    pub fn import(
        target: Target,
        file: &Path,
        format: Format,
        edges_only: bool,
        operator: &str,
    ) -> Result<(Recorder, Vec<String>), CaptureError> {
        let mut notes = Vec::new();
        let timestamps = open_timestamps(&target, operator, &mut notes)?;
        let copy = copy_name(&target, file);
        let mut rec = Self::new(target, None, file.to_path_buf(), timestamps, format, edges_only);
        rec.copy_to = Some(copy);
        Ok((rec, notes))
    }

    fn new(
        target: Target,
        events_log: Option<AppendFile>,
        source: PathBuf,
        timestamps: Timestamps,
        format: Format,
        edges_only: bool,
    ) -> Recorder {
        let now = rfc3339_utc(std::time::SystemTime::now());
        Recorder {
            run: format!("{}@{now}", target.set),
            target,
            events_log,
            source,
            copy_to: None,
            timestamps,
            parser: LineParser::new(format),
            builder: PassBuilder::new(edges_only),
            received: 0,
            bad_in_a_row: 0,
        }
    }

    /// The file the lines of events and flags refer to.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Takes lines as received: logs every one (one write, then fsync), then reads
    /// them. Returns the warnings for the terminal and a stop, if one happened.
    pub fn feed_lines(
        &mut self,
        lines: &[Vec<u8>],
        now: std::time::SystemTime,
    ) -> Result<(Vec<String>, Option<Stop>), CaptureError> {
        let received_at = rfc3339_utc(now);
        let first_line = self
            .events_log
            .as_ref()
            .map_or(self.received + 1, AppendFile::next_line);
        let mut rows = Vec::new();
        let mut events = Vec::new();
        let mut warnings = Vec::new();
        let mut stop = None;
        for (i, bytes) in lines.iter().enumerate() {
            let line = first_line + i as u64;
            self.received += 1;
            let raw = bytes.strip_suffix(b"\r").unwrap_or(bytes);
            let text = escape_bytes(raw);
            let (state, t_s, note) = if stop.is_some() {
                ("after_stop", String::new(), String::new())
            } else {
                let text_or_header = match std::str::from_utf8(raw) {
                    Ok(s) => Ok(s),
                    // Bytes of a reset before the header, on its line: the header counts.
                    Err(_) if String::from_utf8_lossy(raw).ends_with(VERNIER2) => Ok(VERNIER2),
                    Err(e) => Err(e),
                };
                match text_or_header.map(|s| self.parser.feed(s)) {
                    Ok(Ok(Parsed::Event { t_s, gate })) => {
                        self.bad_in_a_row = 0;
                        events.push(GateEvent { t_s, gate, line });
                        (gate.word(), t_s.to_string(), String::new())
                    }
                    Ok(Ok(Parsed::Header)) => ("header", String::new(), String::new()),
                    Ok(Ok(Parsed::Blank)) => ("blank", String::new(), String::new()),
                    Ok(Ok(Parsed::Held(why))) => ("held", String::new(), why.to_string()),
                    Ok(Err(LineProblem::Restarted)) => {
                        stop = Some(Stop::Restarted { line });
                        ("restart", String::new(), "the timer printed its header again".into())
                    }
                    Ok(Err(LineProblem::Bad(why))) => self.bad_line(line, &text, why, &mut warnings, &mut stop),
                    Err(_) => self.bad_line(
                        line,
                        &text,
                        "bytes that are not UTF-8 text".into(),
                        &mut warnings,
                        &mut stop,
                    ),
                }
            };
            rows.push(AppendLine::Row(vec![
                self.target.set.clone(),
                self.run.clone(),
                self.received.to_string(),
                state.to_string(),
                t_s,
                text,
                note,
                received_at.clone(),
            ]));
        }
        if let Some(log) = self.events_log.as_mut() {
            log.append(&rows)?;
        }
        // Only events on disk are read on.
        for e in events {
            if let Err(back) = self.builder.push(e) {
                stop.get_or_insert(Stop::ClockWentBack(back));
                break;
            }
        }
        Ok((warnings, stop))
    }

    fn bad_line(
        &mut self,
        line: u64,
        text: &str,
        why: String,
        warnings: &mut Vec<String>,
        stop: &mut Option<Stop>,
    ) -> (&'static str, String, String) {
        self.bad_in_a_row += 1;
        warnings.push(format!("{}:{line}: {why}: {text:?} (left out)", self.source.display()));
        if self.bad_in_a_row >= GARBAGE_RUN {
            *stop = Some(Stop::Garbage {
                line,
                reason: why.clone(),
            });
        }
        ("bad", String::new(), why)
    }

    /// Logs an unfinished last line (the bytes received after the last line end), with
    /// why it ended there (`note`).
    pub fn feed_partial(&mut self, bytes: &[u8], note: &str, now: std::time::SystemTime) -> Result<(), CaptureError> {
        self.received += 1;
        let row = AppendLine::Row(vec![
            self.target.set.clone(),
            self.run.clone(),
            self.received.to_string(),
            "unfinished".into(),
            String::new(),
            escape_bytes(bytes),
            note.into(),
            rfc3339_utc(now),
        ]);
        if let Some(log) = self.events_log.as_mut() {
            log.append(&[row])?;
        }
        Ok(())
    }

    /// Takes the gate changes of a whole imported file.
    pub fn feed_events(&mut self, events: &[GateEvent]) -> Option<Stop> {
        self.received += events.len() as u64;
        for e in events {
            if let Err(back) = self.builder.push(*e) {
                return Some(Stop::ClockWentBack(back));
            }
        }
        None
    }

    /// The crossings and fit so far.
    pub fn progress(&self) -> Progress {
        Progress {
            events: self.received,
            analysis: analyse(
                &self.target.set,
                &self.builder.passes,
                &self.builder.flags,
                self.target.timer_u_s,
            ),
        }
    }

    /// The format read (once decided).
    pub fn format(&self) -> Format {
        self.parser.format()
    }

    /// Ends the run: appends the kept crossings (the first `cycles` of them, when
    /// given; the lines after are in the log) and the flags before the last as comments
    /// to the timestamps file in one write (for `import`, after copying the file beside
    /// the session), unless [`Recorder::refusal`] says not to; returns the outcome.
    pub fn finish(mut self, stop: Stop, format: Format, cycles: Option<usize>) -> Result<Finished, CaptureError> {
        let mut a = self.progress().analysis;
        if let Some(n) = cycles
            && a.crossings.len() > n
        {
            a.crossings.truncate(n);
            let last = a.crossings.last().map_or(0, |c| c.line);
            a.flagged.retain(|f| f.line <= last);
            a.fit = None;
        }
        let header = self.timestamps.file.header().to_vec();
        let col = |n: &str| header.iter().position(|h| h == n);
        let (ca, cc, csrc) = (col("amplitude"), col("cycle"), col("source"));
        let mut kept = a.crossings.clone();
        let mut flagged = a.flagged.clone();
        if cc.is_none() {
            flagged.extend(keep_longest_unbroken(&mut kept, &self.timestamps.file));
        }
        let fit = if kept.len() == a.crossings.len() && a.fit.is_some() {
            a.fit.clone()
        } else {
            let c: Vec<_> = kept
                .iter()
                .map(|c| crate::measure::pendulum::Crossing {
                    t_s: c.t_s,
                    amplitude: c.amplitude,
                    cycle: Some(c.cycle),
                })
                .collect();
            crate::measure::pendulum::fit_timestamps(&self.target.set, &c, self.target.timer_u_s)
        };
        let not_appended = self.refusal(kept.len(), fit.as_ref().map(|f| f.mean_s));
        if not_appended.is_none()
            && let Some(copy) = self.copy_to.take()
        {
            copy_original(&self.source, &copy)?;
            self.source = copy;
        }
        let source_name = self.source.file_name().map_or_else(
            || self.source.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let mut lines = Vec::new();
        if !kept.is_empty() || !flagged.is_empty() {
            lines.push(AppendLine::Comment(format!(
                "{} run {}: {} crossings from {source_name} ({format}), stopped: {}",
                self.target.set,
                self.run,
                kept.len(),
                stop.word()
            )));
        }
        for c in &kept {
            let mut cells = vec![String::new(); header.len()];
            cells[self.timestamps.set_col] = self.target.set.clone();
            cells[self.timestamps.t_col] = seconds_text(c.t_s);
            let mut put = |col: Option<usize>, v: String| {
                if let Some(i) = col {
                    cells[i] = v;
                }
            };
            // NOTE: 7 significant digits are far below the amplitude's own scatter.
            put(ca, c.amplitude.map_or(String::new(), |v| format!("{v:.7}")));
            put(cc, c.cycle.to_string());
            put(csrc, format!("{source_name}:{}", c.line));
            lines.push(AppendLine::Row(cells));
        }
        for f in &flagged {
            lines.push(AppendLine::Comment(format!(
                "{} flagged {source_name}:{} t = {} s ({:?}): {}",
                self.target.set,
                f.line,
                seconds_text(f.t_s),
                f.kind,
                f.message
            )));
        }
        if not_appended.is_none() && !lines.is_empty() {
            self.timestamps
                .file
                .append(&lines)
                .map_err(|e| self.append_failed(&e))?;
        }
        let shown = |p: &Path| p.display().to_string();
        let copied = self.events_log.is_none() && not_appended.is_none();
        let summary = Summary {
            set: self.target.set.clone(),
            format: format.to_string(),
            cycles: kept.len(),
            passes: a.passes,
            period_s: fit.as_ref().map(|f| ValueU {
                value: f.mean_s,
                u: f.u_mean_s,
            }),
            scatter_s: a.scatter_s,
            damping_ratio: fit.as_ref().and_then(|f| f.damping_ratio),
            flagged: flagged
                .into_iter()
                .map(|flag| FlagView {
                    file: shown(&self.source),
                    flag,
                })
                .collect(),
            stopped: stop.word(),
            stop_message: stop_message(&stop, &self.source),
            not_appended,
            files: FilesView {
                events_log: self.events_log.as_ref().map(|l| shown(l.path())),
                original: copied.then(|| shown(&self.source)),
                timestamps: shown(&self.target.timestamps_path),
            },
        };
        Ok(Finished {
            summary,
            stop,
            source: self.source,
        })
    }
}

impl Recorder {
    /// Why the run's crossings must not go to the timestamps file, if they must not:
    /// fewer than 3 (no fit; `measure` would refuse the set, and the set could not be
    /// captured again), or a fitted period `measure` would refuse.
    fn refusal(&self, kept: usize, period_s: Option<f64>) -> Option<String> {
        let timestamps = self.target.timestamps_path.display();
        let kept_in = match &self.events_log {
            Some(log) => format!("every gate event received is in {}", log.path().display()),
            None => format!("{} is not copied beside the session", self.source.display()),
        };
        if kept < 3 {
            let again = match self.events_log {
                Some(_) => "run the capture again",
                None => "import a longer record of the set",
            };
            return Some(format!(
                "nothing appended to {timestamps}: {kept} crossing(s) of set \"{}\" kept, and a period fit needs at least 3; {kept_in}; {again}",
                self.target.set
            ));
        }
        let problem = crate::measure::session::implausible_period(period_s?, self.target.period_range_s)?;
        // NOTE: 6 significant digits tell a wrong unit or set from a plausible period.
        Some(format!(
            "set \"{}\": the period fitted from its {kept} crossings, T = {} s, {problem}: nothing appended to {timestamps}; {kept_in} (check the timer's time unit and that this is set \"{}\", or widen table.period_range_s)",
            self.target.set,
            crate::format::sig(period_s?, 6),
            self.target.set
        ))
    }

    /// The error of a failed final append: the crossings are not in the timestamps
    /// file, but every line received is in the gate-event log (or the original copy).
    fn append_failed(&self, e: &crate::measure::log::LogError) -> CaptureError {
        let mut cause = e.to_string();
        let mut source = std::error::Error::source(e);
        while let Some(s) = source {
            cause.push_str(&format!(": {s}"));
            source = s.source();
        }
        CaptureError::Stopped {
            path: self.target.timestamps_path.clone(),
            line: None,
            message: format!(
                "{cause}: the crossings of set \"{}\" were not appended; every gate event is safe in {}{}",
                self.target.set,
                self.source.display(),
                match self.events_log {
                    Some(_) => format!(
                        " — once the timestamps file can be written, `spinbal import {} --session {} --set {}` appends them",
                        self.source.display(),
                        self.target.session.display(),
                        self.target.set
                    ),
                    None => String::new(),
                }
            ),
        }
    }
}

/// A time for the file: 9 decimals (1 ns, below any timer's resolution; a midpoint
/// of µs times needs 7), trailing zeros dropped.
fn seconds_text(t_s: f64) -> String {
    let s = format!("{t_s:.9}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Without a `cycle` column a gap cannot be written: only the longest run of crossings
/// in consecutive cycles is kept, the others flagged.
fn keep_longest_unbroken(kept: &mut Vec<super::crossings::CycleCrossing>, file: &AppendFile) -> Vec<Flag> {
    let mut best = 0..0;
    let mut start = 0;
    for i in 0..kept.len() {
        if i > 0 && kept[i].cycle != kept[i - 1].cycle + 1 {
            start = i;
        }
        if i + 1 - start > best.len() {
            best = start..i + 1;
        }
    }
    let flags = kept
        .iter()
        .enumerate()
        .filter(|(i, _)| !best.contains(i))
        .map(|(_, c)| Flag {
            line: c.line,
            t_s: c.t_s,
            kind: super::crossings::FlagKind::Missed,
            message: format!(
                "left out: {} has no `cycle` column to record the missed cycle with, so only the longest unbroken run is written (add `cycle` to its header to keep every crossing)",
                file.path().display()
            ),
        })
        .collect();
    *kept = kept[best].to_vec();
    flags
}

/// The message of an abnormal stop, saying what was kept.
fn stop_message(stop: &Stop, source: &Path) -> Option<String> {
    let at = |line: u64| format!("{}:{line}", source.display());
    match stop {
        Stop::Cycles | Stop::Interrupted | Stop::EndOfFile => None,
        Stop::Disconnected { reason } => Some(format!(
            "the timer disappeared ({reason}): unplugged or switched off? Everything received is kept in {}",
            source.display()
        )),
        Stop::ClockWentBack(b) => Some(format!(
            "{}: the timer's clock went back from {} s to {} s (the timer restarted?): the run stops there; everything before it is kept",
            at(b.line),
            b.previous_t_s,
            b.t_s
        )),
        Stop::Restarted { line } => Some(format!(
            "{}: the timer printed its `Vernier Format 2` header again (it restarted, its clock from 0): the run stops there; everything before it is kept",
            at(*line)
        )),
        Stop::Garbage { line, reason } => Some(format!(
            "{}: {GARBAGE_RUN} lines in a row are not timer lines (last: {reason}): a wrong baud rate (--baud) or not a gate timer? Capture stopped; everything received is kept",
            at(*line)
        )),
    }
}

/// Where `file` is copied beside the session: `import-SET-STAMP-NAME`, numbered when
/// that name is taken.
fn copy_name(t: &Target, file: &Path) -> PathBuf {
    let dir = t.session.parent().unwrap_or(Path::new("."));
    let stamp = rfc3339_utc(std::time::SystemTime::now()).replace(':', "");
    let name = file
        .file_name()
        .map_or("file".into(), |n| n.to_string_lossy().into_owned());
    let safe_set: String = t
        .set
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let mut copy = dir.join(format!("import-{safe_set}-{stamp}-{name}"));
    let mut n = 2;
    while copy.exists() {
        copy = dir.join(format!("import-{safe_set}-{stamp}-{n}-{name}"));
        n += 1;
    }
    copy
}

/// Copies `file` byte for byte to `copy`.
fn copy_original(file: &Path, copy: &Path) -> Result<(), CaptureError> {
    let bytes = std::fs::read(file).map_err(|source| CaptureError::Io {
        path: file.to_path_buf(),
        action: "read",
        source,
    })?;
    crate::io::write_atomic(copy, &bytes).map_err(|source| CaptureError::Io {
        path: copy.to_path_buf(),
        action: "write",
        source,
    })
}

/// The outcome of a run: its summary, why it stopped, and the file its lines cite.
#[derive(Debug, Clone)]
pub struct Finished {
    pub summary: Summary,
    pub stop: Stop,
    pub source: PathBuf,
}

impl Finished {
    /// The error of an abnormal stop (everything kept), for the exit status.
    pub fn error(&self) -> Option<CaptureError> {
        self.summary.stop_error(&self.stop, &self.source)
    }
}

#[cfg(test)]
mod tests;
