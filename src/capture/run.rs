//! The two sources of a run: a timer's stream read line by line until it stops
//! ([`run_capture`]), and a saved file read whole ([`import_file`]), a gate-event log
//! ([`EVENT_LOG_HEADER`]) included. Both feed a [`Recorder`].

use super::CaptureError;
use super::format::{Format, GateEvent};
use super::record::{EDGES_ONLY_NOTE, EVENT_LOG_HEADER, Finished, Progress, Recorder, Stop, Target};
use std::path::Path;

/// What a running capture tells the terminal.
#[derive(Debug, Clone, PartialEq)]
pub enum Report {
    /// A line left out, or a note.
    Warning(String),
    /// The crossings and fit after new events.
    Progress(Progress),
}

/// Reads lines from the timer until `cycles` crossings are kept, Ctrl-C, the device
/// disappears or the stream stops making sense. Every line is logged before it is read.
pub fn run_capture<R: std::io::Read>(
    rec: &mut Recorder,
    reader: &mut super::serial::LineReader<R>,
    cycles: Option<usize>,
    mut report: impl FnMut(Report),
) -> Result<Stop, CaptureError> {
    use super::serial::{Chunk, interrupt_signal, interrupted};
    loop {
        if interrupted() {
            // What the port already holds was sent before the stop: one last read, its
            // whole lines read as usual, the rest logged as unfinished.
            let partial = match reader.next_chunk() {
                Chunk::Lines(lines) => {
                    let (warnings, _) = rec.feed_lines(&lines, std::time::SystemTime::now())?;
                    warnings.into_iter().for_each(|w| report(Report::Warning(w)));
                    report(Report::Progress(rec.progress()));
                    reader.take_partial()
                }
                Chunk::Gone { partial, .. } => partial,
                Chunk::Idle | Chunk::NoLineEnd { .. } => reader.take_partial(),
            };
            if let Some(bytes) = partial {
                let note = format!(
                    "the capture was stopped by {} in the middle of this line",
                    interrupt_signal().unwrap_or("hand")
                );
                rec.feed_partial(&bytes, &note, std::time::SystemTime::now())?;
            }
            return Ok(Stop::Interrupted);
        }
        match reader.next_chunk() {
            Chunk::Idle => {}
            Chunk::NoLineEnd { bytes } => report(Report::Warning(format!(
                "{bytes} bytes are arriving but no line end (LF, CRLF or CR): a wrong --baud, or not a gate timer? (the bytes are logged once a line end comes)"
            ))),
            Chunk::Lines(lines) => {
                let (warnings, stop) = rec.feed_lines(&lines, std::time::SystemTime::now())?;
                warnings.into_iter().for_each(|w| report(Report::Warning(w)));
                let p = rec.progress();
                let done = cycles.is_some_and(|n| p.analysis.crossings.len() >= n);
                report(Report::Progress(p));
                if let Some(s) = stop {
                    return Ok(s);
                }
                if done {
                    return Ok(Stop::Cycles);
                }
            }
            Chunk::Gone { reason, partial } => {
                if let Some(bytes) = partial {
                    let note = "the device disappeared in the middle of this line";
                    rec.feed_partial(&bytes, note, std::time::SystemTime::now())?;
                }
                return Ok(Stop::Disconnected { reason });
            }
        }
    }
}

/// True when `text` is a gate-event log ([`EVENT_LOG_HEADER`]): `capture`'s record,
/// imported again when its crossings could not be appended.
fn is_event_log(text: &str) -> bool {
    text.trim_start_matches('\u{feff}').lines().next().map(str::trim_end) == Some(EVENT_LOG_HEADER.join(",").as_str())
}

/// The gate changes of set `set` in a gate-event log: its last run (a log holds every
/// run of every set), each event with its line in the log.
fn read_event_log(text: &str, set: &str) -> Result<super::format::FileEvents, super::format::FileProblem> {
    use super::format::{FileEvents, FileProblem, Gate};
    let lines = crate::io::EditorLines::new(text);
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).from_reader(text.as_bytes());
    let col = |n: &str| EVENT_LOG_HEADER.iter().position(|h| *h == n).unwrap_or(0);
    let (cset, crun, cstate, ct) = (col("set"), col("run"), col("state"), col("t_s"));
    let mut runs: Vec<(String, Vec<GateEvent>)> = Vec::new();
    let mut sets: Vec<String> = Vec::new();
    for rec in rdr.records() {
        // A torn last row (the log is repaired when next opened) holds no event.
        let Ok(rec) = rec else { continue };
        let line = rec.position().map_or(0, |p| lines.line(p.byte() as usize));
        let field = |c: usize| rec.get(c).unwrap_or("");
        if !sets.iter().any(|s| s == field(cset)) {
            sets.push(field(cset).to_string());
        }
        let gate = match field(cstate) {
            "blocked" => Gate::Blocked,
            "unblocked" => Gate::Unblocked,
            _ => continue,
        };
        if field(cset) != set {
            continue;
        }
        let t_s = field(ct).parse::<f64>().map_err(|_| FileProblem {
            line,
            message: format!("t_s = \"{}\" is not a time in seconds", field(ct)),
        })?;
        if runs.last().is_none_or(|(r, _)| r != field(crun)) {
            runs.push((field(crun).to_string(), Vec::new()));
        }
        if let Some((_, events)) = runs.last_mut() {
            events.push(GateEvent { t_s, gate, line });
        }
    }
    let Some((run, events)) = runs.pop() else {
        return Err(FileProblem {
            line: 1,
            message: format!(
                "a gate-event log with no gate change of set \"{set}\" (its sets: {})",
                sets.join(", ")
            ),
        });
    };
    let mut notes = vec![format!("gate-event log: run {run} of set \"{set}\"")];
    if !runs.is_empty() {
        notes.push(format!(
            "the log has {} earlier run(s) of set \"{set}\": only the last is read",
            runs.len()
        ));
    }
    Ok(FileEvents {
        format: Format::Csv,
        events,
        notes,
    })
}

/// Imports a saved file into `target`: read and checked first, then copied beside the
/// session, its crossings appended. Returns the outcome and the reader's notes.
pub fn import_file(
    target: Target,
    file: &Path,
    format: Format,
    column: Option<&str>,
    operator: &str,
) -> Result<(Finished, Vec<String>), CaptureError> {
    let bytes = std::fs::read(file).map_err(|source| CaptureError::Io {
        path: file.to_path_buf(),
        action: "read",
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        CaptureError::File {
            path: file.to_path_buf(),
            line: e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() as u64 + 1,
            message: "bytes that are not UTF-8 text: not a timer export (or saved in another encoding)".into(),
        }
    })?;
    let read = if is_event_log(&text) {
        read_event_log(&text, &target.set)
    } else {
        super::format::read_file(&text, format, column)
    }
    .map_err(|p| CaptureError::File {
        path: file.to_path_buf(),
        line: p.line,
        message: p.message,
    })?;
    let edges_only = read.format.edges_only() || read.events.iter().all(|e| e.gate == super::format::Gate::Blocked);
    let (mut rec, mut notes) = Recorder::import(target, file, read.format, edges_only, operator)?;
    notes.extend(read.notes);
    let stop = rec.feed_events(&read.events).unwrap_or(Stop::EndOfFile);
    if edges_only {
        notes.push(EDGES_ONLY_NOTE.into());
    }
    Ok((rec.finish(stop, read.format, None)?, notes))
}
