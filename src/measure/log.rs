//! The periods CSV while `spinbal enter` runs: an exclusive lock, crash-safe appends in
//! the file's own column order, and an audit trail in which nothing is deleted
//! (docs/technician-guide.md, "Enter the readings").
//!
//! - **Lock.** The CSV itself is locked (`flock` through [`File::try_lock`]) for as long
//!   as the [`PeriodLog`] lives; the kernel releases it when the process ends, even on
//!   SIGKILL. Who holds it is written beside it in `.NAME.enter`, so a second `enter`
//!   is refused with a message naming the holder.
//! - **Appends.** Every row is written with the `csv` crate in the header's column order
//!   (unknown columns left empty), in one write, then `fsync`ed, before the caller
//!   confirms it. The period cell keeps exactly the digits typed.
//! - **A missing final newline.** A last line that parses as a reading is kept (the
//!   newline is added); only an unparseable torn fragment is set aside, into
//!   `NAME.torn` beside the CSV, and reported.
//! - **Audit.** Corrections and withdrawals are new rows with a `supersedes` cell naming
//!   the `repeat` they replace; the session reader applies them
//!   ([`crate::measure::session`]).

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Header of a new periods file: the contract columns first, the audit columns after,
/// `entered_at` last so that a row torn mid-write never parses as complete.
pub const PERIODS_HEADER: [&str; 8] = [
    "set",
    "repeat",
    "period_s",
    "note",
    "supersedes",
    "typed",
    "operator",
    "entered_at",
];

/// Errors of the period log.
#[derive(Debug, Error)]
pub enum LogError {
    /// A file operation failed.
    #[error("{path}: cannot {action}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// Another process holds the file.
    #[error("{path}: another {activity} ({holder}); finish or quit that one first — two at once would interleave rows")]
    Locked {
        path: PathBuf,
        holder: String,
        /// What the holder is doing, e.g. "`spinbal enter` is entering readings into this file".
        activity: &'static str,
    },
    /// The existing file cannot be appended to safely.
    #[error("{path}:{line}: {message}")]
    Csv { path: PathBuf, line: u64, message: String },
    /// The file has no column for what was asked.
    #[error("{path}: {message}")]
    Columns { path: PathBuf, message: String },
    /// The file on disk is no longer the one opened, or another program wrote to it.
    #[error(
        "{path}: {what} since it was opened: nothing was written (a row appended now would go to a file nobody reads, or beside rows not yet read); run the command again to read the file as it is now"
    )]
    Changed { path: PathBuf, what: String },
    /// The path names a directory, FIFO or device, which can block or never end.
    #[error("{path}: is {kind}, not a regular file: give a file")]
    NotAFile { path: PathBuf, kind: &'static str },
}

/// One row of the periods file as read or written.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRow {
    /// Line of the row in the file (1-based, header = 1).
    pub line: u64,
    /// Set name.
    pub set: String,
    /// Repeat number, when the file has a `repeat` column.
    pub repeat: Option<u64>,
    /// The period cell exactly as written (empty for a withdrawal).
    pub period_text: String,
    /// The period (s), `None` for a withdrawal row or an unparseable cell.
    pub period_s: Option<f64>,
    /// Repeat this row supersedes, if any.
    pub supersedes: Option<u64>,
}

/// A new row to append.
#[derive(Debug, Clone, Default)]
pub struct NewRow<'a> {
    /// Set name.
    pub set: &'a str,
    /// Period exactly as typed (empty for a withdrawal).
    pub period_text: &'a str,
    /// Repeat this row supersedes.
    pub supersedes: Option<u64>,
    /// What the operator typed.
    pub typed: &'a str,
    /// Free text (e.g. the warning a suspect reading was confirmed after).
    pub note: &'a str,
}

/// What [`PeriodLog::open`] had to do to the file, for the terminal.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OpenReport {
    /// One sentence per repair (newline added, torn fragment set aside).
    pub notes: Vec<String>,
}

#[derive(Debug, Clone, Copy)]
struct Columns {
    set: usize,
    period: usize,
    repeat: Option<usize>,
    supersedes: Option<usize>,
    note: Option<usize>,
    typed: Option<usize>,
    operator: Option<usize>,
    entered_at: Option<usize>,
}

/// The periods CSV of one session, locked for this process.
#[derive(Debug)]
pub struct PeriodLog {
    file: AppendFile,
    cols: Columns,
    operator: String,
    rows: Vec<LogRow>,
}

/// A CSV file that is only ever appended to (the periods CSV, capture's gate-event log
/// and timestamps file): locked for this process, a torn last line set aside, every
/// append one write then `fsync`.
#[derive(Debug)]
pub struct AppendFile {
    path: PathBuf,
    holder_path: PathBuf,
    file: File,
    header: Vec<String>,
    crlf: bool,
    /// Editor line the next appended row will have.
    next_line: u64,
    /// The file's length after this process's last read or write: any other length at
    /// the next append means another program wrote to it.
    len: u64,
}

/// Who opens an [`AppendFile`], for the lock's holder note and a refused second opener.
#[derive(Debug, Clone, Copy)]
pub struct Opener<'a> {
    /// What a holder is doing, for the refusal ("`spinbal enter` is entering readings
    /// into this file").
    pub activity: &'static str,
    /// The operator written in the holder note.
    pub operator: &'a str,
}

/// `2026-12-13T21:30:05Z` for a time since the Unix epoch.
pub fn rfc3339_utc(t: std::time::SystemTime) -> String {
    let secs = t.duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let date = crate::date::civil_from_days((secs / 86_400) as i64);
    let s = secs % 86_400;
    format!("{date}T{:02}:{:02}:{:02}Z", s / 3600, s / 60 % 60, s % 60)
}

/// True for a complete `YYYY-MM-DDTHH:MM:SSZ` (a torn one is shorter or malformed).
pub(crate) fn is_complete_timestamp(s: &str) -> bool {
    let b = s.as_bytes();
    b.len() == 20
        && b.iter().enumerate().all(|(i, c)| match i {
            4 | 7 => *c == b'-',
            10 => *c == b'T',
            13 | 16 => *c == b':',
            19 => *c == b'Z',
            _ => c.is_ascii_digit(),
        })
}

fn reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes())
}

/// The error of an I/O `action` on the periods file.
fn io_error(path: &Path, action: &'static str) -> impl FnOnce(std::io::Error) -> LogError {
    let path = path.to_path_buf();
    move |source| LogError::Io { path, action, source }
}

/// Opens (creating it) and locks an append-only file for this process, naming the
/// holder in the holder file beside it.
fn lock_file(path: &Path, holder_path: &Path, opener: Opener<'_>) -> Result<File, LogError> {
    if let Some(kind) = crate::io::not_regular(path) {
        return Err(LogError::NotAFile {
            path: path.to_path_buf(),
            kind,
        });
    }
    let file = OpenOptions::new()
        .read(true)
        .append(true)
        .create(true)
        .open(path)
        .map_err(io_error(path, "open"))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            let holder = std::fs::read_to_string(holder_path)
                .map(|h| h.trim().to_string())
                .unwrap_or_else(|_| "holder unknown".into());
            return Err(LogError::Locked {
                path: path.to_path_buf(),
                holder,
                activity: opener.activity,
            });
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(io_error(path, "lock")(e)),
    }
    // Informational only: the lock is the flock above.
    let _ = crate::io::write_atomic(
        holder_path,
        format!(
            "pid {}, operator \"{}\", since {}\n",
            std::process::id(),
            opener.operator,
            rfc3339_utc(std::time::SystemTime::now())
        )
        .as_bytes(),
    );
    Ok(file)
}

/// The whole file as UTF-8 text.
fn read_utf8(file: &mut File, path: &Path) -> Result<String, LogError> {
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes).map_err(io_error(path, "read"))?;
    String::from_utf8(bytes).map_err(|e| {
        io_error(path, "read")(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text ({e})"),
        ))
    })
}

/// Empties the file and writes `header`; returns the new text.
fn write_new_header(file: &mut File, path: &Path, header: &[&str]) -> Result<String, LogError> {
    file.set_len(0).map_err(io_error(path, "truncate"))?;
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(|e| io_error(path, "write")(e.into()))?;
    let head = w.into_inner().map_err(|e| io_error(path, "write")(e.into_error()))?;
    file.write_all(&head).map_err(io_error(path, "write"))?;
    file.sync_data().map_err(io_error(path, "sync"))?;
    Ok(String::from_utf8_lossy(&head).into_owned())
}

/// The header and the columns entry uses; `set` and `period_s` are required.
fn read_header(header_line: &str, path: &Path) -> Result<(Vec<String>, Columns), LogError> {
    let header: Vec<String> = reader(header_line)
        .headers()
        .map_err(|e| LogError::Csv {
            path: path.to_path_buf(),
            line: 1,
            message: e.to_string(),
        })?
        .iter()
        .map(str::to_string)
        .collect();
    let col = |n: &str| header.iter().position(|h| h == n);
    let (Some(set), Some(period)) = (col("set"), col("period_s")) else {
        return Err(LogError::Csv {
            path: path.to_path_buf(),
            line: 1,
            message: match crate::io::other_separator(&header) {
                Some(sep) => crate::io::separator_message(sep, &header),
                None => format!(
                    "header must have `set` and `period_s` columns (found: {})",
                    header.join(", ")
                ),
            },
        });
    };
    let cols = Columns {
        set,
        period,
        repeat: col("repeat"),
        supersedes: col("supersedes"),
        note: col("note"),
        typed: col("typed"),
        operator: col("operator"),
        entered_at: col("entered_at"),
    };
    Ok((header, cols))
}

/// True when a last line without its newline is still a whole row: every field, a set,
/// a valid period and (with that column) a complete `entered_at`, written last — or,
/// for a row typed by hand, empty audit cells (`typed`, `operator`, `entered_at`): an
/// editor adds no final newline, and `enter` never writes a row without its audit.
fn is_complete_row(header_line: &str, fragment: &str, n_fields: usize, cols: Columns) -> bool {
    let mut r = reader(&format!("{header_line}\n{fragment}\n"))
        .into_records()
        .collect::<Vec<_>>();
    match r.pop() {
        Some(Ok(rec)) if r.is_empty() => {
            let cell = |c: Option<usize>| c.and_then(|c| rec.get(c)).unwrap_or("");
            rec.len() == n_fields
                && !cell(Some(cols.set)).is_empty()
                && crate::measure::session::parse_period(cell(Some(cols.period))).is_ok()
                && cols.entered_at.is_none_or(|_| {
                    is_complete_timestamp(cell(cols.entered_at))
                        || [cols.typed, cols.operator, cols.entered_at]
                            .iter()
                            .all(|&c| cell(c).is_empty())
                })
        }
        _ => false,
    }
}

/// Repairs a last line without its newline from byte `keep` on: a complete row (or a
/// comment) gets its newline, a torn one moves to `<name>.torn`. Returns the note.
fn finish_last_line(
    file: &mut File,
    text: &mut String,
    keep: usize,
    complete: bool,
    eol: &str,
    path: &Path,
) -> Result<String, LogError> {
    let fragment = text[keep..].to_string();
    let line_no = text[..keep].matches('\n').count() as u64 + 1;
    if complete || fragment.trim_start().starts_with('#') {
        file.write_all(eol.as_bytes()).map_err(io_error(path, "write"))?;
        file.sync_data().map_err(io_error(path, "sync"))?;
        text.push_str(eol);
        return Ok(format!(
            "{}:{line_no}: the last line had no final newline; it is kept and the newline added",
            path.display()
        ));
    }
    let side = set_aside(&fragment, path)?;
    file.set_len(keep as u64).map_err(io_error(path, "truncate"))?;
    file.sync_data().map_err(io_error(path, "sync"))?;
    text.truncate(keep);
    Ok(format!(
        "{}:{line_no}: an unfinished last line {fragment:?} (a reading torn mid-write, never confirmed) is not a complete row; it was moved to {}",
        path.display(),
        side.display()
    ))
}

/// Appends a torn fragment to `<name>.torn` beside the file, synced.
fn set_aside(fragment: &str, path: &Path) -> Result<PathBuf, LogError> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("log.csv");
    let side = path.with_file_name(format!("{name}.torn"));
    let write_err = |source| LogError::Io {
        path: side.clone(),
        action: "write",
        source,
    };
    let mut f = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&side)
        .map_err(write_err)?;
    f.write_all(format!("{fragment}\n").as_bytes())
        .and_then(|_| f.sync_all())
        .map_err(write_err)?;
    Ok(side)
}

/// Every row of the file (after the optional BOM).
fn read_rows(body: &str, cols: Columns, path: &Path) -> Result<Vec<LogRow>, LogError> {
    let mut rows = Vec::new();
    // The editor's lines, as `measure` cites them ([`crate::io::CsvText`]).
    let csv_text = crate::io::CsvText::new(body);
    let mut rdr = reader(&csv_text.text);
    for rec in rdr.records() {
        let rec = rec.map_err(|e| LogError::Csv {
            path: path.to_path_buf(),
            line: csv_text.position_line(e.position()),
            message: crate::io::csv_record_message(&e, &csv_text.text),
        })?;
        rows.push(log_row(&rec, csv_text.position_line(rec.position()), cols, path)?);
    }
    Ok(rows)
}

/// One record as a row: `repeat` and `supersedes` whole numbers when given.
fn log_row(rec: &csv::StringRecord, line: u64, cols: Columns, path: &Path) -> Result<LogRow, LogError> {
    let cell = |c: Option<usize>| c.and_then(|c| rec.get(c)).unwrap_or("").to_string();
    let whole = |c: Option<usize>, what: &str| -> Result<Option<u64>, LogError> {
        let v = cell(c);
        if v.is_empty() {
            return Ok(None);
        }
        v.parse().map(Some).map_err(|_| LogError::Csv {
            path: path.to_path_buf(),
            line,
            message: format!("{what} = \"{v}\" is not a whole number"),
        })
    };
    let period_text = cell(Some(cols.period));
    Ok(LogRow {
        line,
        set: cell(Some(cols.set)),
        repeat: whole(cols.repeat, "repeat")?,
        period_s: crate::measure::session::parse_period(&period_text).ok(),
        period_text,
        supersedes: whole(cols.supersedes, "supersedes")?,
    })
}

/// A note for every row whose period is not valid (and is not a withdrawal).
fn invalid_period_notes(rows: &[LogRow], path: &Path) -> Vec<String> {
    rows.iter()
        .filter(|r| r.period_s.is_none() && (r.supersedes.is_none() || !r.period_text.is_empty()))
        .map(|r| {
            format!(
                "{}:{}: period_s = \"{}\" is not a valid period; `measure` refuses the file until this line is fixed by hand",
                path.display(),
                r.line,
                r.period_text
            )
        })
        .collect()
}

impl AppendFile {
    /// Opens (creating it with `new_header` if missing or blank) and locks the file.
    /// Returns the file and its whole text (with any BOM); the caller reads the header
    /// and then calls [`AppendFile::repair_last_line`].
    pub fn open(path: &Path, new_header: &[&str], opener: Opener<'_>) -> Result<(AppendFile, String), LogError> {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("log.csv");
        let holder_path = path.with_file_name(format!(".{name}.enter"));
        let mut file = lock_file(path, &holder_path, opener)?;
        let mut text = read_utf8(&mut file, path)?;
        if text[bom_len(&text)..].trim().is_empty() {
            // Nothing but whitespace: no row to keep; start with the full header.
            text = write_new_header(&mut file, path, new_header)?;
        }
        let bom = bom_len(&text);
        let header_line = csv_header_line(&text[bom..]);
        let header = reader(&header_line)
            .headers()
            .map(|h| h.iter().map(str::to_string).collect())
            .unwrap_or_default();
        let crlf = text.contains("\r\n");
        let next_line = crate::io::CsvText::new(&text).next_line();
        let mut f = AppendFile {
            path: path.to_path_buf(),
            holder_path,
            file,
            header,
            crlf,
            next_line,
            len: 0,
        };
        f.len = f.file_len()?;
        Ok((f, text))
    }

    /// Repairs a last line without its newline: kept (newline added) when
    /// `complete(header_line, fragment)`, else moved to `<name>.torn`. Returns the note.
    pub fn repair_last_line(
        &mut self,
        text: &mut String,
        complete: impl Fn(&str, &str) -> bool,
    ) -> Result<Option<String>, LogError> {
        if text.ends_with('\n') || text.ends_with('\r') {
            return Ok(None);
        }
        let bom = bom_len(text);
        let keep = text.rfind('\n').map_or(0, |i| i + 1);
        let header_line = csv_header_line(&text[bom..]);
        let complete = keep <= bom || complete(&header_line, &text[keep..]);
        let eol = if self.crlf { "\r\n" } else { "\n" };
        let note = finish_last_line(&mut self.file, text, keep, complete, eol, &self.path)?;
        self.next_line = crate::io::CsvText::new(text).next_line();
        self.len = self.file_len()?;
        Ok(Some(note))
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The header's column names.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// Editor line the next appended row will have.
    pub fn next_line(&self) -> u64 {
        self.next_line
    }

    /// Appends rows (each in the header's column order) and comment lines in one write,
    /// then syncs them to disk; only after this returns may the caller confirm them.
    pub fn append(&mut self, rows: &[AppendLine]) -> Result<(), LogError> {
        let io = |action: &'static str| {
            let path = self.path.clone();
            move |source| LogError::Io { path, action, source }
        };
        let eol = if self.crlf { "\r\n" } else { "\n" };
        let mut bytes = Vec::new();
        for row in rows {
            match row {
                AppendLine::Row(cells) => {
                    let mut w = csv::WriterBuilder::new()
                        .terminator(if self.crlf {
                            csv::Terminator::CRLF
                        } else {
                            csv::Terminator::Any(b'\n')
                        })
                        .from_writer(Vec::new());
                    w.write_record(cells).map_err(|e| io("write")(e.into()))?;
                    bytes.extend(w.into_inner().map_err(|e| io("write")(e.into_error()))?);
                }
                AppendLine::Comment(text) => {
                    let one_line = text.replace(['\r', '\n'], " ");
                    bytes.extend(format!("# {one_line}{eol}").as_bytes());
                }
            }
        }
        // NOTE: one write of every line, then fsync, then the confirmation: a confirmed
        // row is on disk; a kill mid-write leaves at most a torn last line, which the
        // next `open` sets aside (never a confirmed one).
        self.check_unchanged()?;
        self.file.write_all(&bytes).map_err(io("write"))?;
        self.file.sync_data().map_err(io("sync"))?;
        self.next_line += rows.len() as u64;
        self.len = self.file_len()?;
        Ok(())
    }

    fn file_len(&self) -> Result<u64, LogError> {
        self.file
            .metadata()
            .map(|m| m.len())
            .map_err(io_error(&self.path, "stat"))
    }

    /// The path still names the locked file (not deleted, not replaced by a rename)
    /// and nothing else wrote to it since this process last did.
    fn check_unchanged(&self) -> Result<(), LogError> {
        use std::os::unix::fs::MetadataExt;
        let changed = |what: String| LogError::Changed {
            path: self.path.clone(),
            what,
        };
        let ours = self.file.metadata().map_err(io_error(&self.path, "stat"))?;
        match std::fs::metadata(&self.path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(changed("the file was deleted".into())),
            Err(e) => Err(io_error(&self.path, "stat")(e)),
            Ok(now) if (now.dev(), now.ino()) != (ours.dev(), ours.ino()) => Err(changed(
                "the file was replaced by another one (an editor saving by rename, `sed -i`)".into(),
            )),
            Ok(_) if ours.len() != self.len => Err(changed(format!(
                "another program wrote to the file ({} bytes now, {} when last read)",
                ours.len(),
                self.len
            ))),
            Ok(_) => Ok(()),
        }
    }
}

/// One line for [`AppendFile::append`].
#[derive(Debug, Clone, PartialEq)]
pub enum AppendLine {
    /// A CSV row, cells in the header's column order.
    Row(Vec<String>),
    /// A `# ` comment line (readers skip it), for notes a person should see in the file.
    Comment(String),
}

impl Drop for AppendFile {
    fn drop(&mut self) {
        // Before the file (and its lock) is closed, so a successor's note survives.
        let _ = std::fs::remove_file(&self.holder_path);
    }
}

/// The header line as the csv reader sees it (a lone CR ends a line there too).
fn csv_header_line(body: &str) -> String {
    crate::io::CsvText::new(body)
        .text
        .lines()
        .next()
        .unwrap_or("")
        .to_string()
}

/// Length of a leading UTF-8 BOM (0 or 3).
fn bom_len(text: &str) -> usize {
    if text.starts_with('\u{feff}') { 3 } else { 0 }
}

impl PeriodLog {
    /// Opens (creating it with [`PERIODS_HEADER`] if missing or empty) and locks the
    /// periods file, repairs a missing final newline and reads every row.
    pub fn open(path: &Path, operator: &str) -> Result<(PeriodLog, OpenReport), LogError> {
        let opener = Opener {
            activity: "`spinbal enter` is entering readings into this file",
            operator,
        };
        let (mut file, mut text) = AppendFile::open(path, &PERIODS_HEADER, opener)?;
        let mut report = OpenReport::default();
        let bom = bom_len(&text);
        let header_line = csv_header_line(&text[bom..]);
        let (header, cols) = read_header(&header_line, path)?;
        let n_fields = header.len();
        report
            .notes
            .extend(file.repair_last_line(&mut text, |h, frag| is_complete_row(h, frag, n_fields, cols))?);
        let rows = read_rows(&text[bom..], cols, path)?;
        report.notes.extend(invalid_period_notes(&rows, path));
        Ok((
            PeriodLog {
                file,
                cols,
                operator: operator.to_string(),
                rows,
            },
            report,
        ))
    }

    /// The periods file.
    pub fn path(&self) -> &Path {
        self.file.path()
    }

    /// Every row read or written, in file order.
    pub fn rows(&self) -> &[LogRow] {
        &self.rows
    }

    /// True when the file has the `repeat` and `supersedes` columns `undo` and
    /// `correct` need.
    pub fn can_audit(&self) -> bool {
        self.cols.repeat.is_some() && self.cols.supersedes.is_some()
    }

    /// [`LogError::Columns`] unless [`PeriodLog::can_audit`].
    pub fn require_audit(&self) -> Result<(), LogError> {
        if self.can_audit() {
            return Ok(());
        }
        Err(LogError::Columns {
            path: self.file.path().to_path_buf(),
            message: format!(
                "undo and correct need `repeat` and `supersedes` columns, and this file's header is `{}`; \
                 add them by hand (empty cells in existing rows) or start from `spinbal template`",
                self.file.header().join(",")
            ),
        })
    }

    /// The readings of `set` in use: not withdrawn, not superseded (as the session
    /// reader applies them).
    pub fn active(&self, set: &str) -> Vec<&LogRow> {
        let superseded: Vec<u64> = self
            .rows
            .iter()
            .filter(|r| r.set == set)
            .filter_map(|r| r.supersedes)
            .collect();
        self.rows
            .iter()
            .filter(|r| r.set == set && !r.period_text.is_empty())
            .filter(|r| r.repeat.is_none_or(|n| !superseded.contains(&n)))
            .collect()
    }

    /// The readings of `set` in use, numbered as `enter`'s prompt numbers them: reading
    /// k is the k-th in the order they were first typed, a correction taking the place
    /// of the reading it supersedes (a withdrawn reading leaves no gap: the ones after
    /// it move up). `correct N` refers to these numbers.
    pub fn readings(&self, set: &str) -> Vec<&LogRow> {
        let rows: Vec<&LogRow> = self.rows.iter().filter(|r| r.set == set).collect();
        // The file position of the first row of a chain of corrections.
        let origin = |row: &LogRow| -> u64 {
            let mut cur = row;
            // NOTE: a chain is at most as long as the set's rows; the bound also stops a
            // hand-edited cycle (a row superseding itself).
            for _ in 0..rows.len() {
                match cur
                    .supersedes
                    .and_then(|k| rows.iter().find(|r| r.repeat == Some(k) && r.line < cur.line))
                {
                    Some(prev) => cur = prev,
                    None => break,
                }
            }
            cur.line
        };
        let mut active = self.active(set);
        active.sort_by_key(|r| (origin(r), r.line));
        active
    }

    /// Number of readings in use per set.
    pub fn counts(&self) -> BTreeMap<String, usize> {
        let mut m = BTreeMap::new();
        let sets: std::collections::BTreeSet<&str> = self.rows.iter().map(|r| r.set.as_str()).collect();
        for s in sets {
            m.insert(s.to_string(), self.active(s).len());
        }
        m
    }

    /// Next repeat number of `set`: the largest on file + 1 (not the count, so a hand
    /// edit that left gaps or reordered rows cannot make two rows collide).
    pub fn next_repeat(&self, set: &str) -> u64 {
        self.rows
            .iter()
            .filter(|r| r.set == set)
            .filter_map(|r| r.repeat)
            .max()
            .map_or(1, |m| m + 1)
    }

    /// Appends one row (in the header's column order) and syncs it to disk; only after
    /// this returns may the caller confirm it.
    pub fn append(&mut self, row: NewRow<'_>) -> Result<LogRow, LogError> {
        if row.supersedes.is_some() {
            self.require_audit()?;
        }
        let repeat = self.cols.repeat.map(|_| self.next_repeat(row.set));
        let now = rfc3339_utc(std::time::SystemTime::now());
        let mut cells = vec![String::new(); self.file.header().len()];
        let c = self.cols;
        let mut put = |col: Option<usize>, v: String| {
            if let Some(i) = col {
                cells[i] = v;
            }
        };
        put(Some(c.set), row.set.to_string());
        put(Some(c.period), row.period_text.to_string());
        put(c.repeat, repeat.map_or(String::new(), |r| r.to_string()));
        put(c.supersedes, row.supersedes.map_or(String::new(), |r| r.to_string()));
        put(c.note, row.note.to_string());
        put(c.typed, row.typed.to_string());
        put(c.operator, self.operator.clone());
        put(c.entered_at, now);
        let line = self.file.next_line();
        self.file.append(&[AppendLine::Row(cells)])?;
        let r = LogRow {
            line,
            set: row.set.to_string(),
            repeat,
            period_text: row.period_text.to_string(),
            period_s: crate::measure::session::parse_period(row.period_text).ok(),
            supersedes: row.supersedes,
        };
        self.rows.push(r.clone());
        Ok(r)
    }
}

#[cfg(test)]
mod tests;
