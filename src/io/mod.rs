//! File helpers shared by every reader and writer: text input that tolerates a BOM
//! and CRLF, and atomic output (temporary file in the same directory, fsync, rename).

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Reads a UTF-8 text file, stripping a leading byte-order mark.
///
/// A directory, a missing file or invalid UTF-8 is an `io::Error` whose message says so.
pub fn read_text(path: &Path) -> io::Result<String> {
    let meta = fs::metadata(path)?;
    if meta.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "is a directory, not a file",
        ));
    }
    if let Some(kind) = not_regular(path) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("is {kind}, not a regular file"),
        ));
    }
    let bytes = fs::read(path)?;
    let text = String::from_utf8(bytes)
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, format!("not UTF-8 text ({e})")))?;
    Ok(text.strip_prefix('\u{feff}').map(str::to_string).unwrap_or(text))
}

/// What an existing path is when it is not a regular file ("a directory", "a FIFO",
/// "a device", "a socket"): an input that is one can block a read forever or never
/// end. `None` for a regular file or a path that does not exist.
pub fn not_regular(path: &Path) -> Option<&'static str> {
    use std::os::unix::fs::FileTypeExt;
    let t = fs::metadata(path).ok()?.file_type();
    if t.is_file() {
        None
    } else if t.is_dir() {
        Some("a directory")
    } else if t.is_fifo() {
        Some("a FIFO")
    } else if t.is_char_device() || t.is_block_device() {
        Some("a device")
    } else if t.is_socket() {
        Some("a socket")
    } else {
        Some("not a regular file")
    }
}

/// Writes `contents` to `path` atomically: a temporary file beside it is written,
/// flushed and synced, then renamed over `path`. A crash leaves either the old file
/// or the new one, never a partial file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp: PathBuf = dir.join(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, path).inspect_err(|_| {
        let _ = fs::remove_file(&tmp);
    })?;
    // NOTE: syncing the directory makes the rename itself durable on POSIX systems.
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// [`write_atomic`] for a program output: the error names the path (located in `--json`
/// errors).
pub fn write_output(path: &Path, contents: &[u8]) -> Result<(), OutputError> {
    write_atomic(path, contents).map_err(|source| OutputError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Creates an output directory and its parents, the error naming it.
pub fn create_output_dir(dir: &Path) -> Result<(), OutputError> {
    fs::create_dir_all(dir).map_err(|source| OutputError::Write {
        path: dir.to_path_buf(),
        source,
    })
}

/// Deserializes `[f64; N]` from an array of exactly N numbers: serde's fixed-size
/// array impl reads the first N of a longer TOML array and ignores the rest, which
/// would silently truncate `axis = [1, 0, 0, 0]`.
pub fn exact_array<'de, D, const N: usize>(d: D) -> Result<[f64; N], D::Error>
where
    D: serde::Deserializer<'de>,
{
    use serde::Deserialize;
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; N]>::try_from(v.as_slice())
        .map_err(|_| serde::de::Error::custom(format!("expected an array of exactly {N} numbers, found {}", v.len())))
}

/// The 1-based line an editor shows for byte offset `byte` of `text`: every `\r\n`,
/// lone `\n` and lone `\r` ends a line, as in every common editor. Every line number
/// spinbal cites (errors, warnings, `--exclude SET:LINE`) comes from here.
pub fn editor_line(text: &str, byte: usize) -> u64 {
    EditorLines::new(text).line(byte)
}

/// The line breaks of a text, indexed once so that the line of every record of a file
/// costs a binary search, not a count from the start ([`editor_line`]'s rules; counting
/// from the start makes reading a file quadratic in its length).
pub struct EditorLines {
    /// Byte offset where each line break starts (the `\r` of a `\r\n`).
    breaks: Vec<usize>,
}

impl EditorLines {
    pub fn new(text: &str) -> Self {
        let b = text.as_bytes();
        let mut breaks = Vec::new();
        let mut i = 0;
        while i < b.len() {
            match b[i] {
                b'\r' => {
                    breaks.push(i);
                    if b.get(i + 1) == Some(&b'\n') {
                        i += 1;
                    }
                }
                b'\n' => breaks.push(i),
                _ => {}
            }
            i += 1;
        }
        Self { breaks }
    }

    /// The 1-based editor line of byte offset `byte`: one more than the breaks that
    /// start before it.
    pub fn line(&self, byte: usize) -> u64 {
        1 + self.breaks.partition_point(|&s| s < byte) as u64
    }
}

/// A CSV file's text as every CSV reader of spinbal reads it, with the editor line of
/// each record ([`editor_line`]'s rules): the periods file read by `measure` and by
/// `enter`, the hole geometry, the weight catalogue, an installation sheet. One home,
/// so that every command cites the same line for the same row.
pub struct CsvText {
    /// The text with every lone CR made an LF: the same byte length, so byte offsets
    /// and editor lines are unchanged, and the csv reader's comment and record
    /// handling (which ends comments at LF only) sees ordinary lines.
    pub text: String,
    lines: EditorLines,
}

impl CsvText {
    pub fn new(raw: &str) -> Self {
        let b = raw.as_bytes();
        let mut out = Vec::with_capacity(b.len());
        for (i, &c) in b.iter().enumerate() {
            out.push(if c == b'\r' && b.get(i + 1) != Some(&b'\n') {
                b'\n'
            } else {
                c
            });
        }
        // Only ASCII bytes changed, so the text is still UTF-8.
        let text = String::from_utf8(out).unwrap_or_else(|_| raw.to_string());
        let lines = EditorLines::new(&text);
        Self { text, lines }
    }

    /// The editor line of the record the csv reader starts at `byte` (its
    /// `Position::byte`): the reader's position is where it began reading, before the
    /// blank and `#` comment lines it skipped, so those are skipped here too.
    pub fn record_line(&self, byte: usize) -> u64 {
        let b = self.text.as_bytes();
        let mut i = byte.min(b.len());
        loop {
            let rest = &b[i..];
            let end = rest
                .iter()
                .position(|&c| c == b'\n' || c == b'\r')
                .unwrap_or(rest.len());
            let line = &rest[..end];
            let skip = line.first() == Some(&b'#') || line.iter().all(|c| c.is_ascii_whitespace());
            if !skip || end == rest.len() {
                break;
            }
            i += end;
            // One line break: \r\n or \n (lone CRs are LFs here).
            i += if b[i] == b'\r' && b.get(i + 1) == Some(&b'\n') {
                2
            } else {
                1
            };
        }
        self.lines.line(i)
    }

    /// The line of a csv position (0 when the reader gave none).
    pub fn position_line(&self, pos: Option<&csv::Position>) -> u64 {
        pos.map_or(0, |p| self.record_line(p.byte() as usize))
    }

    /// The line after the last: where the next appended row goes.
    pub fn next_line(&self) -> u64 {
        self.lines.line(self.text.len()) + u64::from(!self.text.is_empty() && !self.text.ends_with('\n'))
    }
}

/// Errors of the output guards and the atomic file-set writer.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(
        "{output}: refusing to overwrite the input {input} (the same file): write the output elsewhere (another --out directory or file name)"
    )]
    WouldReplaceInput { output: PathBuf, input: PathBuf },
    #[error("{dir}: not usable as an output directory: {reason}")]
    NotAnOutputDir { dir: PathBuf, reason: String },
    // The cause is the error's source: the CLI prints the chain ("…: cannot write: File
    // exists (os error 17)"), so naming it here too printed it twice.
    #[error(
        "{dir}: not usable as an output directory: {files} changed since spinbal wrote it (a filled-in sheet, an annotated report?): move what you want to keep out of {dir}, or choose a new output directory"
    )]
    ChangedSinceWritten { dir: PathBuf, files: String },
    #[error("{path}: cannot write")]
    Write {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
}

/// The path as the file system resolves it: canonical when it exists, else its
/// canonical parent joined with its name (an output that does not exist yet).
fn resolved(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = fs::canonicalize(path) {
        return Some(p);
    }
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Some(fs::canonicalize(parent).ok()?.join(path.file_name()?))
}

/// Refuses any output that is one of the inputs (compared as canonical paths, so
/// `./a.toml`, `a.toml` and a symlink to it are the same file). Outputs must never
/// destroy what they were computed from.
pub fn refuse_overwriting_inputs(outputs: &[&Path], inputs: &[&Path]) -> Result<(), OutputError> {
    for o in outputs {
        let Some(ro) = resolved(o) else { continue };
        for i in inputs {
            if resolved(i).is_some_and(|ri| ri == ro) {
                return Err(OutputError::WouldReplaceInput {
                    output: o.to_path_buf(),
                    input: i.to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

/// Refuses two outputs that are the same file (`--trace x.csv --save-runs x.csv`).
pub fn refuse_duplicate_outputs(outputs: &[&Path]) -> Result<(), OutputError> {
    for (i, a) in outputs.iter().enumerate() {
        for b in &outputs[i + 1..] {
            if resolved(a).is_some_and(|ra| resolved(b).is_some_and(|rb| ra == rb)) {
                return Err(OutputError::WouldReplaceInput {
                    output: b.to_path_buf(),
                    input: a.to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

mod set;
pub use set::{SET_MANIFEST, add_to_set, check_output_dir, write_set_atomic};

/// Why a CSV header read as one cell is not the file's header: it is separated by `sep`
/// (a spreadsheet's export in a European locale), in words for every CSV reader.
pub fn separator_message(sep: &str, header: &[String]) -> String {
    format!(
        "the header is separated by {sep}, not commas (found: {}): save the file as CSV with commas and decimal points (a spreadsheet in a European locale writes semicolons and decimal commas)",
        header.join(", ")
    )
}

/// The separator a one-cell header is split by instead of commas, in words.
pub fn other_separator(header: &[String]) -> Option<&'static str> {
    match header {
        [one] if one.contains(';') => Some("semicolons (;)"),
        [one] if one.contains('\t') => Some("tabs"),
        _ => None,
    }
}

/// A csv reader's record error in words: a row whose field count differs from the
/// header's says both counts (every CSV reader of the tool uses this). `text` is the
/// file as read: a row with more fields than the header, no decimal point in any field,
/// and enough pairs of neighbouring fields that read as one number split at a comma gets
/// the decimal-comma hint (a spreadsheet in a German or French locale writes 3,05).
pub fn csv_record_message(e: &csv::Error, text: &str) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, pos } => {
            let mut m = format!("row has {len} fields, the header has {expected_len}");
            let row = pos.as_ref().map_or("", |p| record_text(text, p.byte() as usize));
            if *len > *expected_len && decimal_comma_pairs(row) >= (len - expected_len) as usize {
                m.push_str(
                    ": if numbers are written with a decimal comma (3,05), write them with a point (3.05) or export the sheet with `.` as the decimal separator",
                );
            }
            m
        }
        _ => e.to_string(),
    }
}

/// The text of the record the csv reader starts at `byte`: its first line (ended by
/// CRLF, LF or a lone CR) that is not blank or a `#` comment.
fn record_text(text: &str, byte: usize) -> &str {
    let mut rest = text.get(byte.min(text.len())..).unwrap_or("");
    loop {
        let end = rest.find(['\n', '\r']).unwrap_or(rest.len());
        let line = &rest[..end];
        let after = &rest[end..];
        let after = after
            .strip_prefix("\r\n")
            .or_else(|| after.strip_prefix(['\n', '\r']))
            .unwrap_or(after);
        let skip = line.starts_with('#') || line.trim().is_empty();
        if !skip || after.is_empty() {
            return line;
        }
        rest = after;
    }
}

/// How many disjoint pairs of neighbouring fields of an unquoted row read as one number
/// split at its decimal comma (an integer part, then digits with an optional exponent:
/// `3,05`, `2,00E-05`); none if a field has a decimal point (the file uses points).
fn decimal_comma_pairs(row: &str) -> usize {
    if row.contains(['"', '.']) {
        return 0;
    }
    let fields: Vec<&str> = row.split(',').map(str::trim).collect();
    let digits = |f: &str| !f.is_empty() && f.bytes().all(|c| c.is_ascii_digit());
    let integer = |f: &str| digits(f.strip_prefix(['-', '+']).unwrap_or(f));
    let fraction = |f: &str| match f.split_once(['e', 'E']) {
        Some((m, e)) => digits(m) && integer(e),
        None => digits(f),
    };
    let (mut pairs, mut i) = (0, 0);
    while i + 1 < fields.len() {
        if integer(fields[i]) && fraction(fields[i + 1]) {
            pairs += 1;
            i += 2;
        } else {
            i += 1;
        }
    }
    pairs
}

#[cfg(test)]
mod decimal_comma_tests {
    use super::*;

    #[test]
    fn the_hint_needs_enough_pairs_and_no_decimal_point() {
        assert_eq!(decimal_comma_pairs("Ixx,1,1,6238"), 1);
        assert_eq!(decimal_comma_pairs("Ixx,1,2,1.6238"), 0);
        assert_eq!(decimal_comma_pairs("B-M6-06,brass,0.00145,0.00002,6,10,spare"), 0);
        assert_eq!(decimal_comma_pairs("B-M6-06,brass,0,00145,2,00E-05,6,10"), 3);
        assert_eq!(decimal_comma_pairs("U01,1,upper,\"0,085\",0,0,0"), 0);
        assert_eq!(record_text("# c\r\rIzz,3,05\rnext", 0), "Izz,3,05");
        assert_eq!(record_text("\r\nIzz,3,05\r\n", 0), "Izz,3,05");
    }
}

/// For serde's "unknown field `x`, expected one of `a`, `b`, …": the known key nearest
/// to `x` (by normalised Damerau–Levenshtein similarity).
fn nearest_known_key(message: &str) -> Option<String> {
    let rest = message.split("unknown field `").nth(1)?;
    let (unknown, rest) = rest.split_once('`')?;
    let expected = rest.split_once("expected")?.1;
    expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|k| (strsim::normalized_damerau_levenshtein(unknown, k), k))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| k.to_string())
}

/// Where a TOML parse error is and what it says: every input file's parse error is
/// built from this one reading of the parser's error.
#[derive(Debug, Clone, PartialEq)]
pub struct TomlFault {
    /// The editor line the parser points at.
    pub line: Option<u64>,
    /// The dotted key of that line ([`toml_error_key`]).
    pub key: Option<String>,
    /// One line: position, message, hints ([`toml_error_line`]).
    pub message: String,
}

impl TomlFault {
    pub fn new(text: &str, e: &toml::de::Error) -> Self {
        Self {
            line: e.span().map(|s| editor_line(text, s.start.min(text.len()))),
            key: toml_error_key(text, e),
            message: toml_error_line(text, e),
        }
    }
}

/// The dotted key a TOML parse error is at (`check.max_nodes`): the key assigned on the
/// error's line, or on the nearest line above it that assigns one (a value spread over
/// lines), under the table header above that; a header itself when the error is on it
/// (with the key a table lacks, `mass.value_kg`).
/// `None` without a position or a key (a syntax error before any).
pub fn toml_error_key(text: &str, e: &toml::de::Error) -> Option<String> {
    let start = e.span()?.start.min(text.len());
    let line_end = text[start..].find(['\n', '\r']).map_or(text.len(), |i| start + i);
    let mut lines = text[..line_end].split(['\n', '\r']).rev();
    let own = lines.next()?;
    if let Some(header) = table_header(own) {
        // A table that lacks a key points at its header: the key is the one it lacks.
        let missing = e
            .message()
            .strip_prefix("missing field `")
            .and_then(|m| m.split_once('`'));
        return Some(match missing {
            Some((field, _)) => format!("{header}.{field}"),
            None => header,
        });
    }
    let key = std::iter::once(own)
        .chain(lines.by_ref())
        .map_while(|l| table_header(l).is_none().then_some(l))
        .find_map(assigned_key)?;
    match lines.find_map(table_header) {
        Some(table) => Some(format!("{table}.{key}")),
        None => Some(key),
    }
}

/// The editor line that sets the dotted `key` of a TOML text: `mass.u_kg`, an entry
/// of an array of tables by its index (`orientation[0].axis`, the first
/// `[[orientation]]`), or a table itself (`table.calibration`, its header line). `None`
/// when no line sets it (a default, or a key the file does not have).
pub fn toml_key_line(text: &str, key: &str) -> Option<u64> {
    // The table part, with the index of an array entry, and the key in it.
    let (table, index, leaf) = match key.rsplit_once('.') {
        Some((t, l)) => match t.split_once('[') {
            Some((name, i)) => (name.to_string(), i.trim_end_matches(']').parse::<usize>().ok(), l),
            None => (t.to_string(), None, l),
        },
        None => (String::new(), None, key),
    };
    let full = if table.is_empty() {
        leaf.to_string()
    } else {
        format!("{table}.{leaf}")
    };
    let mut current = String::new();
    let mut seen = 0usize;
    let lines = EditorLines::new(text);
    let mut start = 0;
    for raw in text.split_inclusive(['\n', '\r']) {
        let line = raw.trim_end_matches(['\n', '\r']);
        let here = lines.line(start);
        start += raw.len();
        if let Some(h) = table_header(line) {
            let entry = h == table && line.trim_start().starts_with("[[");
            if entry {
                seen += 1;
            }
            if index.is_none_or(|i| entry && seen == i + 1) && h == full {
                return Some(here);
            }
            current = h;
            continue;
        }
        let in_table = current == table && index.is_none_or(|i| seen == i + 1);
        if in_table && assigned_key(line).as_deref() == Some(leaf) {
            return Some(here);
        }
    }
    None
}

/// `name` of a `[name]` or `[[name]]` line (quotes and spaces around dots removed).
fn table_header(line: &str) -> Option<String> {
    let l = line.split('#').next().unwrap_or("").trim();
    let inner = l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]"));
    let inner = inner.or_else(|| l.strip_prefix('[').and_then(|r| r.strip_suffix(']')))?;
    dotted(inner)
}

/// The key of a `key = value` line, if the text before its `=` is a key.
fn assigned_key(line: &str) -> Option<String> {
    dotted(line.split_once('=')?.0)
}

/// A TOML key (bare or quoted parts joined by dots) as `a.b`, or `None` if it is not one.
fn dotted(raw: &str) -> Option<String> {
    let parts: Vec<&str> = raw.split('.').map(|p| p.trim().trim_matches(['"', '\''])).collect();
    let bare = |p: &&str| !p.is_empty() && p.chars().all(|c| c.is_alphanumeric() || "_- :".contains(c));
    parts.iter().all(bare).then(|| parts.join("."))
}

/// " (a decimal comma? write 3.05, not 3,05)" when `cell` reads as a number once its
/// commas are points, else nothing: the hint every number cell and value shares.
pub fn decimal_comma_hint(cell: &str) -> String {
    let c = cell.trim().trim_matches('"');
    let pointed = c.replace(',', ".");
    if c.matches(',').count() == 1 && pointed.parse::<f64>().is_ok_and(f64::is_finite) {
        format!(" (a decimal comma? write {pointed}, not {c})")
    } else {
        String::new()
    }
}

/// A TOML parse error as one line, `line L, column C: message (near `text`)`, from the
/// error's span in `text`.
pub fn toml_error_line(text: &str, e: &toml::de::Error) -> String {
    let mut msg = e.message().trim().replace('\n', " ");
    if let Some(key) = nearest_known_key(&msg) {
        msg.push_str(&format!(" — did you mean `{key}`?"));
    }
    let Some(span) = e.span() else {
        return msg;
    };
    let start = span.start.min(text.len());
    let line = editor_line(text, start);
    let line_start = text[..start].rfind(['\n', '\r']).map_or(0, |i| i + 1);
    let col = text[line_start..start].chars().count() + 1;
    // The whole source line, so a type error still shows its key.
    let snippet = text[line_start..].split(['\n', '\r']).next().unwrap_or("").trim();
    // `value_kg = 3,39826`: TOML reads the comma as the end of the value.
    if let Some((_, value)) = snippet.split_once('=') {
        msg.push_str(&decimal_comma_hint(value.split('#').next().unwrap_or("")));
    }
    if snippet.is_empty() {
        format!("line {line}, column {col}: {msg}")
    } else {
        format!("line {line}, column {col}: {msg} (at `{snippet}`)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// The indexed lines equal a count from the start, break by break (`\r\n`, lone
        /// `\n`, lone `\r`), at every byte offset, including between a `\r` and its `\n`.
        #[test]
        fn indexed_lines_equal_a_count_from_the_start(text in "[a\r\n]{0,40}") {
            let lines = EditorLines::new(&text);
            let b = text.as_bytes();
            for byte in 0..=b.len() + 1 {
                let (mut line, mut i) = (1u64, 0);
                while i < byte.min(b.len()) {
                    if b[i] == b'\r' {
                        line += 1;
                        if i + 1 < byte.min(b.len()) && b[i + 1] == b'\n' {
                            i += 1;
                        }
                    } else if b[i] == b'\n' {
                        line += 1;
                    }
                    i += 1;
                }
                proptest::prop_assert_eq!(lines.line(byte), line, "{:?} at {}", text, byte);
            }
        }
    }

    #[test]
    fn editor_lines_for_every_line_ending() {
        for nl in ["\n", "\r\n", "\r"] {
            let t = format!("a{nl}b{nl}{nl}c");
            let c = t.find('c').unwrap();
            assert_eq!(editor_line(&t, c), 4, "{nl:?}");
            assert_eq!(editor_line(&t, 0), 1);
        }
    }

    #[test]
    fn outputs_never_replace_inputs() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a.toml");
        fs::write(&a, "x").unwrap();
        let same = d.path().join(".").join("a.toml");
        assert!(refuse_overwriting_inputs(&[&same], &[&a]).is_err());
        assert!(refuse_overwriting_inputs(&[&d.path().join("b.csv")], &[&a]).is_ok());
    }

    #[test]
    fn file_set_appears_whole_and_leaves_nothing_behind() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("rep");
        write_set_atomic(
            &out,
            &[("a".into(), b"1".to_vec()), ("in/x".into(), b"1".to_vec())],
            &[],
        )
        .unwrap();
        write_set_atomic(
            &out,
            &[("a".into(), b"2".to_vec()), ("b".into(), b"2".to_vec())],
            &["in"],
        )
        .unwrap();
        assert_eq!(fs::read_to_string(out.join("a")).unwrap(), "2");
        assert_eq!(
            fs::read_to_string(out.join("in/x")).unwrap(),
            "1",
            "an earlier set's entry named to keep is kept"
        );
        // A file a user added inside one of the set's directories is not spinbal's: the
        // directory is refused, naming it, and the file stays.
        fs::write(out.join("in/mine.txt"), "keep").unwrap();
        let e = write_set_atomic(&out, &[("a".into(), b"2".to_vec())], &[]).unwrap_err();
        assert!(e.to_string().contains("in/mine.txt"), "{e}");
        assert_eq!(fs::read_to_string(out.join("in/mine.txt")).unwrap(), "keep");
        fs::remove_file(out.join("in/mine.txt")).unwrap();
        // One not named is not: a set replaces the earlier set whole.
        write_set_atomic(&out, &[("a".into(), b"2".to_vec())], &["b"]).unwrap();
        assert!(!out.join("in").exists());
        assert_eq!(fs::read_to_string(out.join("b")).unwrap(), "2");
        write_set_atomic(&out, &[("a".into(), b"2".to_vec()), ("b".into(), b"2".to_vec())], &[]).unwrap();
        let names: Vec<_> = fs::read_dir(d.path())
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        // A file spinbal did not write makes the directory unusable, and stays.
        fs::write(out.join("mine.txt"), "keep").unwrap();
        let e = write_set_atomic(&out, &[("a".into(), b"3".to_vec())], &[]).unwrap_err();
        assert!(e.to_string().contains("mine.txt"), "{e}");
        assert_eq!(fs::read_to_string(out.join("a")).unwrap(), "2");
        fs::remove_file(out.join("mine.txt")).unwrap();
        // The current directory is never swapped out.
        let cwd = std::env::current_dir().unwrap();
        assert!(
            write_set_atomic(&cwd, &[], &[])
                .unwrap_err()
                .to_string()
                .contains("current directory")
        );
        // A stale backup from a run killed mid-swap is restored when the target is gone.
        fs::rename(&out, d.path().join(".rep.old-1")).unwrap();
        write_set_atomic(&d.path().join("other"), &[], &[]).unwrap();
        write_set_atomic(&out, &[("c".into(), b"3".to_vec())], &["a"]).unwrap();
        assert_eq!(
            fs::read_to_string(out.join("a")).unwrap(),
            "2",
            "old set restored, then extended"
        );
        assert_eq!(fs::read_to_string(out.join("c")).unwrap(), "3");
    }

    #[test]
    fn atomic_write_replaces_and_bom_is_stripped() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.txt");
        write_atomic(&p, "\u{feff}a,b\r\n".as_bytes()).unwrap();
        assert_eq!(read_text(&p).unwrap(), "a,b\r\n");
        write_atomic(&p, b"new").unwrap();
        assert_eq!(read_text(&p).unwrap(), "new");
        assert_eq!(fs::read_dir(d.path()).unwrap().count(), 1, "no temporary file left");
        assert!(read_text(d.path()).unwrap_err().to_string().contains("directory"));
    }

    /// The key of a parse error, from each place a key can be: a value's type, an
    /// unknown key, a duplicate, a value over lines, a table header, an array of tables,
    /// CRLF lines, the root table.
    #[test]
    fn a_toml_error_names_its_dotted_key() {
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Check {
            max_nodes: Option<u64>,
            list: Option<Vec<u64>>,
        }
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct F {
            top: Option<u64>,
            check: Option<Check>,
            fixture: Option<Vec<Check>>,
            mass: Option<Mass>,
        }
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Mass {
            value_kg: f64,
        }
        let key = |text: &str| toml_error_key(text, &toml::from_str::<F>(text).unwrap_err());
        let cases = [
            ("[check]\nmax_nodes = \"x\"\n", Some("check.max_nodes")),
            ("[check] # c\nmax_nodez = 3\n", Some("check.max_nodez")),
            ("[check]\nmax_nodes = 3\nmax_nodes = 4\n", Some("check.max_nodes")),
            ("[check]\nlist = [\n  1,\n  \"two\",\n]\n", Some("check.list")),
            ("[check]\n[check]\n", Some("check")),
            ("[mass]\nu_kg = 1\n", Some("mass.value_kg")),
            (
                "[[fixture]]\nmax_nodes = 1\n[[fixture]]\nbogus = 2\n",
                Some("fixture.bogus"),
            ),
            ("[check]\r\nmax_nodes = 3\r\nmax_nodes = 4\r\n", Some("check.max_nodes")),
            ("top = \"x\"\n", Some("top")),
            ("\"top\" = \"x\"\n", Some("top")),
        ];
        for (text, want) in cases {
            assert_eq!(key(text).as_deref(), want, "{text:?}");
        }
    }

    /// The line of a dotted key: in a table, in the i-th entry of an array of tables,
    /// a table's own header, with CRLF lines; none for a key the text does not set.
    #[test]
    fn a_dotted_key_is_found_at_its_line() {
        let text = "top = 1\r\n[mass]\r\nvalue_kg = 3.4\r\nu_kg = -1\r\n[table.calibration]\r\nfixture = \"a\"\r\n\
                    [[orientation]]\r\naxis = [1, 0, 0]\r\n[[orientation]]\r\naxis = [0, 0, 0]\r\n";
        for (key, line) in [
            ("top", Some(1)),
            ("mass.u_kg", Some(4)),
            ("table.calibration", Some(5)),
            ("table.calibration.fixture", Some(6)),
            ("orientation[0].axis", Some(8)),
            ("orientation[1].axis", Some(10)),
            ("orientation[2].axis", None),
            ("mass.absent", None),
        ] {
            assert_eq!(toml_key_line(text, key), line, "{key}");
        }
    }

    #[test]
    fn toml_errors_are_one_line_with_position() {
        let text = "[a]\nx = 1\nbogus = 2\n";
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct A {
            x: i64,
        }
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct F {
            a: A,
        }
        let e = toml::from_str::<F>(text).unwrap_err();
        let l = toml_error_line(text, &e);
        assert!(
            l.starts_with("line 3, column 1: unknown field `bogus`") && !l.contains('\n'),
            "{l}"
        );
    }
}
