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
    let bytes = fs::read(path)?;
    let text = String::from_utf8(bytes)
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, format!("not UTF-8 text ({e})")))?;
    Ok(text.strip_prefix('\u{feff}').map(str::to_string).unwrap_or(text))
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

/// A TOML parse error as one line, `line L, column C: message (near `text`)`, from the
/// error's span in `text`.
pub fn toml_error_line(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let start = span.start.min(text.len());
            let line = text[..start].matches('\n').count() + 1;
            let col = start - text[..start].rfind('\n').map_or(0, |i| i + 1) + 1;
            // The whole source line, so a type error still shows its key.
            let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
            let snippet = text[line_start..].lines().next().unwrap_or("").trim();
            if snippet.is_empty() {
                format!("line {line}, column {col}: {msg}")
            } else {
                format!("line {line}, column {col}: {msg} (at `{snippet}`)")
            }
        }
        None => msg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
