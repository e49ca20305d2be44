//! Gate-timer formats: the serial streams (`vernier2`, `lines`), read line by line as
//! they arrive, and the saved exports `import` also reads whole (`vernier3`, `csv`).
//! docs/measurement.md, "Gate-timer formats", describes each.

use std::fmt;

/// The state of the light gate after a gate change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gate {
    /// The flag is in the beam.
    Blocked,
    /// The beam is clear.
    Unblocked,
}

impl Gate {
    /// The word written in the gate-event log.
    pub fn word(self) -> &'static str {
        match self {
            Gate::Blocked => "blocked",
            Gate::Unblocked => "unblocked",
        }
    }
}

/// One gate change: the timer's time and the new state, with the line it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateEvent {
    /// Timer time (s).
    pub t_s: f64,
    /// The state after the change.
    pub gate: Gate,
    /// Line of the source (the gate-event log's for `capture`, the file's for `import`).
    pub line: u64,
}

/// A timer format (`--format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    /// Decided from the first lines.
    #[default]
    Auto,
    /// `Vernier Format 2` stream: `N<TAB>0|1<TAB>seconds` per gate change, 0 = blocked.
    Vernier2,
    /// One time in seconds per line, each a blocked edge.
    Lines,
    /// Logger Pro / Graphical Analysis text export (`Vernier Format 3` header block).
    Vernier3,
    /// CSV export: a time column, with or without a gate-state column.
    Csv,
}

impl Format {
    /// The names `--format` accepts.
    pub const NAMES: [&'static str; 5] = ["auto", "vernier2", "lines", "vernier3", "csv"];

    /// True for the formats a serial timer streams (`capture`).
    pub fn streams(self) -> bool {
        matches!(self, Format::Auto | Format::Vernier2 | Format::Lines)
    }

    /// True when every event is a blocked edge with no unblocked edge to pair it with.
    pub fn edges_only(self) -> bool {
        self == Format::Lines
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Auto => "auto",
            Format::Vernier2 => "vernier2",
            Format::Lines => "lines",
            Format::Vernier3 => "vernier3",
            Format::Csv => "csv",
        })
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "auto" => Format::Auto,
            "vernier2" => Format::Vernier2,
            "lines" => Format::Lines,
            "vernier3" => Format::Vernier3,
            "csv" => Format::Csv,
            _ => return Err(format!("unknown format `{s}` (known: {})", Format::NAMES.join(", "))),
        })
    }
}

/// What one line of a stream is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Parsed {
    /// A header line (`Vernier Format 2`, the title, the column header, the units).
    Header,
    /// A blank line.
    Blank,
    /// A gate change.
    Event { t_s: f64, gate: Gate },
    /// Left out, with why: `auto`'s first line when it is a bare number.
    Held(&'static str),
}

/// Why a line of a stream is not what its format allows.
#[derive(Debug, Clone, PartialEq)]
pub enum LineProblem {
    /// The line is not valid in the format (the reason).
    Bad(String),
    /// A `Vernier Format 2` header again after events: the timer restarted (its clock
    /// starts again from 0).
    Restarted,
}

/// Where a `vernier2` stream is in its four header lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    /// Before the first line that decides the format.
    Start,
    /// After `Vernier Format 2`: the title comes next.
    Title,
    /// After the title: `Event<TAB>State<TAB>Time(offset)`.
    Columns,
    /// After the column header: the units line `#<TAB>(n\a)<TAB>(s)`.
    Units,
    /// Gate changes.
    Data,
}

/// Reads a `vernier2` or `lines` stream one line at a time (`auto` decides on the
/// first non-blank line).
#[derive(Debug, Clone)]
pub struct LineParser {
    format: Format,
    stage: Stage,
    events: u64,
    /// `auto` has left out a first line that was a bare number.
    held: bool,
}

/// The first line of a `vernier2` stream.
pub const VERNIER2: &str = "Vernier Format 2";

impl LineParser {
    /// A parser for `format` (`auto`, `vernier2` or `lines`).
    pub fn new(format: Format) -> Self {
        Self {
            format,
            stage: Stage::Start,
            events: 0,
            held: false,
        }
    }

    /// The format, once decided (`Auto` before the first non-blank line).
    pub fn format(&self) -> Format {
        self.format
    }

    /// Classifies one line (without its line ending; a trailing `\r` is ignored).
    pub fn feed(&mut self, line: &str) -> Result<Parsed, LineProblem> {
        let line = line.trim_end_matches('\r');
        let text = line.trim();
        if text.is_empty() {
            return Ok(Parsed::Blank);
        }
        // NOTE: `ends_with`: a timer's reset can put a few bytes of noise on the
        // header's line; the header still counts.
        if text.ends_with(VERNIER2) {
            if self.events > 0 {
                return Err(LineProblem::Restarted);
            }
            if self.format == Format::Lines {
                return Err(LineProblem::Bad(format!(
                    "`{VERNIER2}` in a `lines` stream: give --format vernier2 (or auto)"
                )));
            }
            self.format = Format::Vernier2;
            self.stage = Stage::Title;
            return Ok(Parsed::Header);
        }
        if self.format == Format::Auto {
            // A capture that joins a running timer starts with the tail of a line cut
            // short, and the tail of `5<TAB>1<TAB>12.345` reads as a number: a bare number
            // first cannot tell a `lines` stream from a vernier2 one, so it is left out
            // (kept in the gate-event log) and the next line decides.
            if !self.held && text.parse::<f64>().is_ok() {
                self.held = true;
                return Ok(Parsed::Held(
                    "the first line, a bare number, may be the tail of a line the capture joined in the middle of: \
                     left out, the next line decides the format",
                ));
            }
            self.format = if text.parse::<f64>().is_ok() {
                Format::Lines
            } else if vernier2_event(text).is_ok() {
                Format::Vernier2
            } else {
                return Err(LineProblem::Bad(format!(
                    "neither `{VERNIER2}` nor a time in seconds{}: not a known timer format (wrong --baud?)",
                    crate::io::decimal_comma_hint(text)
                )));
            };
            self.stage = Stage::Data;
        }
        match (self.format, self.stage) {
            (Format::Vernier2, Stage::Title) => {
                self.stage = Stage::Columns;
                Ok(Parsed::Header)
            }
            (Format::Vernier2, Stage::Columns) => {
                let cols: Vec<&str> = text.split('\t').map(str::trim).collect();
                if cols.len() == 3 && cols[0] == "Event" && cols[1] == "State" && cols[2].starts_with("Time") {
                    self.stage = Stage::Units;
                    Ok(Parsed::Header)
                } else {
                    Err(LineProblem::Bad(
                        "expected the column header `Event<TAB>State<TAB>Time(offset)`".into(),
                    ))
                }
            }
            (Format::Vernier2, Stage::Units) => {
                if text.starts_with('#') {
                    self.stage = Stage::Data;
                    Ok(Parsed::Header)
                } else {
                    Err(LineProblem::Bad(
                        "expected the units line `#<TAB>(n\\a)<TAB>(s)`".into(),
                    ))
                }
            }
            (Format::Vernier2, _) => {
                let (t_s, gate) = vernier2_event(text).map_err(LineProblem::Bad)?;
                self.events += 1;
                Ok(Parsed::Event { t_s, gate })
            }
            _ => {
                let t_s = seconds(text).map_err(LineProblem::Bad)?;
                self.events += 1;
                Ok(Parsed::Event {
                    t_s,
                    gate: Gate::Blocked,
                })
            }
        }
    }
}

/// A time in seconds: finite and not negative.
fn seconds(cell: &str) -> Result<f64, String> {
    match cell.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        Ok(t) => Err(format!("time {t} is not a time in seconds (finite, ≥ 0)")),
        Err(_) => Err(format!(
            "\"{}\" is not a time in seconds{}",
            cell.trim(),
            crate::io::decimal_comma_hint(cell)
        )),
    }
}

/// The unit a column name states, when it is not seconds: `Time (ms)`, `t [us]`,
/// `time_ms`, `µs`, … → `ms`, `us`, `µs`; `None` for seconds or no unit.
fn non_second_unit(name: &str) -> Option<String> {
    const OTHER: [&str; 15] = [
        "ms",
        "msec",
        "millisecond",
        "milliseconds",
        "us",
        "µs",
        "μs",
        "usec",
        "microsecond",
        "microseconds",
        "ns",
        "min",
        "minute",
        "minutes",
        "h",
    ];
    let n = name.trim().to_lowercase();
    let bracketed = n
        .rfind(['(', '['])
        .map(|i| n[i + 1..].trim_end_matches([')', ']']).trim().to_string());
    let last_word = n.rsplit([' ', '_', '-', '/']).next().unwrap_or("").to_string();
    [bracketed, Some(last_word)]
        .into_iter()
        .flatten()
        .find(|u| OTHER.contains(&u.as_str()))
}

/// Refuses a time column whose name (or units cell) states another unit than seconds:
/// its times would be read as seconds, a thousand times too long for `ms`.
fn check_seconds(column: &str, unit_cell: Option<&str>, line: u64) -> Result<(), FileProblem> {
    let Some(unit) = non_second_unit(column).or_else(|| unit_cell.and_then(non_second_unit)) else {
        return Ok(());
    };
    Err(FileProblem {
        line,
        message: format!(
            "the time column `{column}` is in {unit}, not seconds: spinbal reads times in seconds; export the times in seconds (or convert the column)"
        ),
    })
}

/// The error of a CSV whose first line is a number, not a header: a plain list of
/// times (`--format lines`), or decimal commas cutting each time in two.
fn number_header(names: &[String]) -> Option<FileProblem> {
    let first = names.join(",");
    let comma = crate::io::decimal_comma_hint(&first);
    let message = if !comma.is_empty() {
        format!("\"{first}\" is not a time in seconds{comma}")
    } else if names.iter().all(|n| n.parse::<f64>().is_ok()) {
        format!(
            "the first line `{first}` is a number, not a header: a list of times is `--format lines`; a CSV export needs a header naming its columns"
        )
    } else {
        return None;
    };
    Some(FileProblem { line: 1, message })
}

/// A `vernier2` gate change `N<TAB>0|1<TAB>seconds` (any run of tabs or spaces).
fn vernier2_event(text: &str) -> Result<(f64, Gate), String> {
    let f: Vec<&str> = text.split_whitespace().collect();
    if f.len() != 3 {
        return Err(format!(
            "expected `event<TAB>state<TAB>time` (3 fields), found {} field(s)",
            f.len()
        ));
    }
    f[0].parse::<u64>()
        .map_err(|_| format!("event number \"{}\" is not a whole number", f[0]))?;
    let gate = gate_state(f[1], 0)?;
    Ok((seconds(f[2])?, gate))
}

/// A gate-state cell: `blocked` (0 or 1) is blocked, the other unblocked.
fn gate_state(cell: &str, blocked: u8) -> Result<Gate, String> {
    match cell.trim() {
        "0" | "1" => Ok(if cell.trim() == blocked.to_string() {
            Gate::Blocked
        } else {
            Gate::Unblocked
        }),
        other => Err(format!("gate state \"{other}\" is neither 0 nor 1")),
    }
}

/// A problem in a saved file, with its line.
#[derive(Debug, Clone, PartialEq)]
pub struct FileProblem {
    /// Editor line (1-based).
    pub line: u64,
    /// What is wrong.
    pub message: String,
}

/// Events of a whole saved file, with what the reader decided.
#[derive(Debug, Clone, PartialEq)]
pub struct FileEvents {
    /// The format read.
    pub format: Format,
    /// Gate changes in file order.
    pub events: Vec<GateEvent>,
    /// Notes for the terminal (the column read, which state is taken as blocked).
    pub notes: Vec<String>,
}

/// The format of a saved file from its first non-blank line.
pub fn detect(text: &str) -> Format {
    let first = text
        .trim_start_matches('\u{feff}')
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .unwrap_or("");
    if first == "Vernier Format 3" {
        Format::Vernier3
    } else if first == VERNIER2 || vernier2_event(first).is_ok() {
        Format::Vernier2
    } else if first.parse::<f64>().is_ok() || !crate::io::decimal_comma_hint(first).is_empty() {
        // A time with a decimal comma is a list of times too: its reader says so.
        Format::Lines
    } else {
        Format::Csv
    }
}

/// Reads a whole saved file: `format` (or the detected one) with `column` naming the
/// time column of a CSV or `vernier3` export.
pub fn read_file(text: &str, format: Format, column: Option<&str>) -> Result<FileEvents, FileProblem> {
    let text = text.trim_start_matches('\u{feff}');
    if text.trim().is_empty() {
        return Err(FileProblem {
            line: 1,
            message: "the file is empty: no reading to import (export the timer's readings into it)".into(),
        });
    }
    let format = if format == Format::Auto { detect(text) } else { format };
    match format {
        Format::Vernier3 => read_vernier3(text, column),
        Format::Csv => read_csv(text, column),
        _ => read_stream(text, format),
    }
}

/// A `vernier2` or `lines` file, line by line as [`LineParser`] reads a stream.
fn read_stream(text: &str, format: Format) -> Result<FileEvents, FileProblem> {
    let mut p = LineParser::new(format);
    let mut events = Vec::new();
    for (i, line) in text.split('\n').enumerate() {
        let line_no = i as u64 + 1;
        match p.feed(line) {
            Ok(Parsed::Event { t_s, gate }) => events.push(GateEvent {
                t_s,
                gate,
                line: line_no,
            }),
            Ok(_) => {}
            Err(LineProblem::Bad(message)) => return Err(FileProblem { line: line_no, message }),
            Err(LineProblem::Restarted) => {
                return Err(FileProblem {
                    line: line_no,
                    message: "a second `Vernier Format 2` header: the timer restarted; split the file and import each run into its own set".into(),
                });
            }
        }
    }
    Ok(FileEvents {
        format: p.format(),
        events,
        notes: Vec::new(),
    })
}

/// The time column: `column` if given, else the only column, else the first whose
/// name starts with `time`, `t (` or `t [`, is `t` / `t_s`, or is a unit of time alone
/// (any case; a unit other than seconds is then refused by [`check_seconds`]).
fn time_column(names: &[String], column: Option<&str>, line: u64) -> Result<usize, FileProblem> {
    let found = match column {
        Some(c) => names.iter().position(|n| n == c),
        None if names.len() == 1 => Some(0),
        None => names.iter().position(|n| {
            let n = n.to_ascii_lowercase();
            n.starts_with("time")
                || n == "t"
                || n == "t_s"
                || n.starts_with("t (")
                || n.starts_with("t [")
                || n == "s"
                || non_second_unit(&n).is_some_and(|u| u == n)
        }),
    };
    found.ok_or_else(|| FileProblem {
        line,
        message: format!(
            "{} (columns: {}); name the time column with --column",
            column.map_or("no time column".to_string(), |c| format!("no column `{c}`")),
            names.join(", ")
        ),
    })
}

/// The gate-state column: the first whose name contains `state` (any case).
fn state_column(names: &[String]) -> Option<usize> {
    names.iter().position(|n| n.to_ascii_lowercase().contains("state"))
}

/// Rows of (line, time, state cell) → gate events. Which state is blocked is decided
/// from the data: the flag is in the beam for the shorter intervals.
// NOTE: exports differ (the Arduino sketches write 0 = blocked, Logger Pro's photogate
// "Gate State" 1 = blocked); a flag crosses the beam in a small part of each swing, so
// the state held for the shorter median time is the blocked one.
fn gate_events(rows: &[(u64, f64, Option<String>)], notes: &mut Vec<String>) -> Result<Vec<GateEvent>, FileProblem> {
    if rows.iter().all(|r| r.2.is_none()) {
        notes.push("no gate-state column: every time is read as a blocked edge".into());
        return Ok(rows
            .iter()
            .map(|(line, t_s, _)| GateEvent {
                t_s: *t_s,
                gate: Gate::Blocked,
                line: *line,
            })
            .collect());
    }
    let mut held: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for w in rows.windows(2) {
        let s = w[0].2.as_deref().unwrap_or("");
        if let Some(i) = ["0", "1"].iter().position(|x| *x == s.trim()) {
            held[i].push(w[1].1 - w[0].1);
        }
    }
    let med = |v: &[f64]| crate::measure::pendulum::median(v);
    let blocked = if held[1].is_empty() || (!held[0].is_empty() && med(&held[0]) <= med(&held[1])) {
        0
    } else {
        1
    };
    notes.push(format!(
        "gate state {blocked} read as blocked (the state held for the shorter intervals)"
    ));
    rows.iter()
        .map(|(line, t_s, s)| {
            let gate = gate_state(s.as_deref().unwrap_or(""), blocked)
                .map_err(|message| FileProblem { line: *line, message })?;
            Ok(GateEvent {
                t_s: *t_s,
                gate,
                line: *line,
            })
        })
        .collect()
}

/// A CSV export: a header row, a time column and optionally a gate-state column.
fn read_csv(text: &str, column: Option<&str>) -> Result<FileEvents, FileProblem> {
    let lines = crate::io::EditorLines::new(text);
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let line_of = |p: Option<&csv::Position>| p.map_or(0, |p| lines.line(p.byte() as usize));
    let names: Vec<String> = rdr
        .headers()
        .map_err(|e| FileProblem {
            line: 1,
            message: e.to_string(),
        })?
        .iter()
        .map(str::to_string)
        .collect();
    if let Some(sep) = crate::io::other_separator(&names) {
        return Err(FileProblem {
            line: 1,
            message: crate::io::separator_message(sep, &names),
        });
    }
    if let Some(p) = number_header(&names) {
        return Err(p);
    }
    let ct = time_column(&names, column, 1)?;
    check_seconds(&names[ct], None, 1)?;
    let cs = state_column(&names).filter(|c| *c != ct);
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| FileProblem {
            line: line_of(e.position()),
            message: crate::io::csv_record_message(&e, text),
        })?;
        let line = line_of(rec.position());
        let t_s = seconds(&rec[ct]).map_err(|message| FileProblem { line, message })?;
        rows.push((line, t_s, cs.map(|c| rec[c].to_string())));
    }
    let mut notes = vec![format!("time column `{}`", names[ct])];
    let events = gate_events(&rows, &mut notes)?;
    Ok(FileEvents {
        format: Format::Csv,
        events,
        notes,
    })
}

/// A Logger Pro / Graphical Analysis text export: `Vernier Format 3`, the source and
/// date, the data-set name, long names, short names, units (tab-separated), a blank
/// line, then the rows. Only the first data set is read.
fn read_vernier3(text: &str, column: Option<&str>) -> Result<FileEvents, FileProblem> {
    let all: Vec<&str> = text.split('\n').map(|l| l.trim_end_matches('\r')).collect();
    let start = all
        .iter()
        .position(|l| l.trim() == "Vernier Format 3")
        .ok_or(FileProblem {
            line: 1,
            message: "no `Vernier Format 3` line".into(),
        })?;
    let header = |k: usize| -> Result<Vec<String>, FileProblem> {
        all.get(start + k)
            .map(|l| l.split('\t').map(|c| c.trim().trim_matches('"').to_string()).collect())
            .ok_or(FileProblem {
                line: (start + k + 1) as u64,
                message: "the `Vernier Format 3` header block ends early (expected source, name, long names, short names, units)".into(),
            })
    };
    let (long, short, units) = (header(3)?, header(4)?, header(5)?);
    let ct = match column {
        Some(c) => long
            .iter()
            .position(|n| n == c)
            .or_else(|| short.iter().position(|n| n == c)),
        None => time_column(&long, None, 0)
            .or_else(|_| time_column(&short, None, 0))
            .ok(),
    }
    .ok_or_else(|| FileProblem {
        line: (start + 4) as u64,
        message: format!(
            "{} (columns: {}); name the time column with --column",
            column.map_or("no time column".to_string(), |c| format!("no column `{c}`")),
            long.join(", ")
        ),
    })?;
    for (k, names) in [(3, &long), (4, &short)] {
        let name = names.get(ct).map_or("", String::as_str);
        let unit = (k == 3).then(|| units.get(ct).map(String::as_str)).flatten();
        check_seconds(name, unit, (start + k + 1) as u64)?;
    }
    let cs = state_column(&long)
        .or_else(|| state_column(&short))
        .filter(|c| *c != ct);
    let mut rows = Vec::new();
    for (i, l) in all.iter().enumerate().skip(start + 6) {
        let line = i as u64 + 1;
        if l.trim().is_empty() {
            continue;
        }
        if l.trim() == "Vernier Format 3" {
            break;
        }
        let cells: Vec<&str> = l.split('\t').collect();
        let cell = |c: usize| cells.get(c).map_or("", |s| s.trim());
        if cell(ct).is_empty() {
            // Columns may have different lengths: a row without a time ends the column.
            continue;
        }
        let t_s = seconds(cell(ct)).map_err(|message| FileProblem { line, message })?;
        rows.push((line, t_s, cs.map(|c| cell(c).to_string())));
    }
    let mut notes = vec![format!("time column `{}`", long.get(ct).map_or("", |s| s.as_str()))];
    let events = gate_events(&rows, &mut notes)?;
    Ok(FileEvents {
        format: Format::Vernier3,
        events,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const V2: &str = "Vernier Format 2\nPhotogate run\nEvent\tState\tTime(offset)\n#\t(n\\a)\t(s)\n1\t0\t0.000000\n2\t1\t0.021000\n3\t0\t0.810000\n";

    #[test]
    fn vernier2_with_lf_and_crlf() {
        for text in [V2.to_string(), V2.replace('\n', "\r\n")] {
            let f = read_file(&text, Format::Auto, None).unwrap();
            assert_eq!(f.format, Format::Vernier2);
            assert_eq!(f.events.len(), 3);
            assert_eq!(
                f.events[1],
                GateEvent {
                    t_s: 0.021,
                    gate: Gate::Unblocked,
                    line: 6
                }
            );
        }
    }

    #[test]
    fn bad_lines_are_named_with_their_line() {
        let bad = V2.replace("2\t1\t0.021000", "2\t7\t0.021000");
        let e = read_file(&bad, Format::Auto, None).unwrap_err();
        assert_eq!(e.line, 6);
        assert!(e.message.contains("gate state \"7\""), "{e:?}");
        let e = read_file(&V2.replace("Event\tState", "Evt\tState"), Format::Vernier2, None).unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.message.contains("Event<TAB>State<TAB>Time(offset)"), "{e:?}");
        let e = read_file("0.5\n1.3\nabc\n", Format::Auto, None).unwrap_err();
        assert_eq!((e.line, e.message.as_str()), (3, "\"abc\" is not a time in seconds"));
        let e = read_file(&format!("{V2}Vernier Format 2\n"), Format::Auto, None).unwrap_err();
        assert!(e.message.contains("restarted"), "{e:?}");
    }

    #[test]
    fn a_stream_starts_in_either_format() {
        let mut p = LineParser::new(Format::Auto);
        assert!(matches!(p.feed("0.25\r"), Ok(Parsed::Held(_))));
        assert_eq!(
            p.feed("0.5\r"),
            Ok(Parsed::Event {
                t_s: 0.5,
                gate: Gate::Blocked
            })
        );
        assert_eq!(p.format(), Format::Lines);
        // Joined mid-line: the tail of a vernier2 line first, then whole ones.
        let mut p = LineParser::new(Format::Auto);
        assert!(matches!(p.feed("345678"), Ok(Parsed::Held(_))));
        assert_eq!(
            p.feed("6\t1\t12.951"),
            Ok(Parsed::Event {
                t_s: 12.951,
                gate: Gate::Unblocked
            })
        );
        assert_eq!(p.format(), Format::Vernier2);
        let mut p = LineParser::new(Format::Auto);
        assert!(matches!(p.feed("\u{fffd}\u{fffd}x"), Err(LineProblem::Bad(m)) if m.contains("--baud")));
        // Reset noise on the header's line.
        let mut p = LineParser::new(Format::Vernier2);
        assert_eq!(p.feed("\u{fffd}\u{fffd}Vernier Format 2"), Ok(Parsed::Header));
        assert_eq!(p.format(), Format::Vernier2);
    }

    #[test]
    fn decimal_commas_get_the_hint() {
        let e = read_file("0,489976\n1,300000\n", Format::Auto, None).unwrap_err();
        assert_eq!(e.line, 1);
        assert!(e.message.contains("a decimal comma? write 0.489976"), "{e:?}");
        let e = read_file("0,489976\n1,300000\n", Format::Csv, Some("t")).unwrap_err();
        assert!(e.message.contains("a decimal comma? write 0.489976"), "{e:?}");
        let e = read_file("0.489976\n1.3\n", Format::Csv, Some("t")).unwrap_err();
        assert!(e.message.contains("`--format lines`"), "{e:?}");
        let mut p = LineParser::new(Format::Auto);
        assert!(matches!(p.feed("0,489976"), Err(LineProblem::Bad(m)) if m.contains("write 0.489976")));
    }

    #[test]
    fn csv_and_vernier3_exports() {
        // Logger Pro's convention (1 = blocked) is recognised from the short intervals.
        let csv = "Time (s),Gate State\n0.000,1\n0.020,0\n0.800,1\n0.821,0\n1.600,1\n";
        let f = read_file(csv, Format::Auto, None).unwrap();
        assert_eq!(f.format, Format::Csv);
        assert_eq!(f.events[0].gate, Gate::Blocked);
        assert_eq!(f.events[1].gate, Gate::Unblocked);
        assert_eq!(f.events[4].line, 6);
        let plain = "run,t\n1,0.5\n1,1.3\n";
        let e = read_file(plain, Format::Csv, Some("time")).unwrap_err();
        assert!(e.message.contains("no column `time`"), "{e:?}");
        let f = read_file(plain, Format::Csv, Some("t")).unwrap();
        assert_eq!(f.events.len(), 2);
        assert!(f.events.iter().all(|e| e.gate == Gate::Blocked));
        for header in [
            "Time (ms)",
            "t [ms]",
            "time_ms",
            "ms",
            "Time (us)",
            "t (µs)",
            "Time (min)",
        ] {
            let e = read_file(&format!("{header},Gate State\n0,1\n20,0\n"), Format::Auto, None).unwrap_err();
            assert_eq!(e.line, 1);
            assert!(e.message.contains(&format!("`{header}` is in ")), "{header}: {e:?}");
        }
        let e = read_file(
            "Vernier Format 3\nLP\nRun 1\nTime\tGate State\nt\tGS\nms\t\n\n0\t1\n",
            Format::Auto,
            None,
        )
        .unwrap_err();
        assert_eq!((e.line, e.message.contains("`Time` is in ms")), (4, true), "{e:?}");
        let v3 = "Vernier Format 3\nLogger Pro 3.16 12/25/2026\nRun 1\nTime\tGate State\nt\tGS\ns\t\n\n0.0\t1\n0.02\t0\n0.8\t1\n0.821\t0\n";
        let f = read_file(v3, Format::Auto, None).unwrap();
        assert_eq!(f.format, Format::Vernier3);
        assert_eq!(f.events.len(), 4);
        assert_eq!((f.events[0].line, f.events[0].gate), (8, Gate::Blocked));
    }
}
