//! Shared terminal output: table style, JSON printing, progress bars, number format.

use comfy_table::{ContentArrangement, Table, presets};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A table in the house style (UTF-8 borders, dynamic width).
pub fn table(header: &[&str]) -> Table {
    let mut t = Table::new();
    t.load_style(presets::UTF8_FULL_CONDENSED)
        .set_content_arrangement(ContentArrangement::Dynamic)
        .set_header(header.iter().copied());
    if !std::io::stdout().is_terminal() {
        t.force_no_tty();
    }
    t
}

/// A table built by the library ([`spinbal::format::Table`]) for the terminal: a last
/// column of PASS/FAIL cells is coloured as [`row_with_verdict`] does.
pub fn render(t: &spinbal::format::Table) -> Table {
    let header: Vec<&str> = t.header.iter().map(String::as_str).collect();
    let mut out = table(&header);
    for r in &t.rows {
        match r.split_last() {
            Some((last, rest)) if last == "PASS" || last == "FAIL" => {
                out.add_row(row_with_verdict(rest.to_vec(), last == "PASS"));
            }
            _ => {
                out.add_row(r.clone());
            }
        }
    }
    out
}

/// Writes to stdout. A closed pipe (`spinbal measure | head -1`) ends the program
/// quietly with exit 0, as `head` asked for no more; any other write error is exit 2.
/// Every line the CLI prints on stdout goes through here (the `outln!`/`out!` macros).
pub fn write_stdout(s: &str) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_all(s.as_bytes()).and_then(|()| o.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("spinbal: error: cannot write to standard output: {e}");
        std::process::exit(2);
    }
}

/// Prints one JSON document on stdout.
pub fn print_json<T: serde::Serialize>(value: &T) -> anyhow::Result<()> {
    write_stdout(&(serde_json::to_string_pretty(value)? + "\n"));
    Ok(())
}

/// Prints one JSON document with its keys sorted at every level.
// NOTE: the documents of `measure`, `simulate`, `validate`, `plan`, `template`, `bench`,
// `completions` and `demo` have their keys sorted at every level, which scripts that
// compare them byte for byte rely on; a `serde_json::Value`'s maps sort their keys, so
// printing the typed views through one keeps that order whatever their field order.
pub fn print_json_sorted<T: serde::Serialize>(value: &T) -> anyhow::Result<()> {
    print_json(&serde_json::to_value(value)?)
}

/// Most worker threads `--threads` accepts.
// NOTE: 256 is far above the cores of any machine this runs on; more threads only
// add scheduling overhead (results are identical for any count).
pub const MAX_THREADS: usize = 256;

/// A flag's value refused: "FLAG VALUE: PROBLEM", located at the flag.
pub fn flag_error(flag: &str, value: impl std::fmt::Display, problem: impl std::fmt::Display) -> anyhow::Error {
    spinbal::error::FlagError {
        flag: flag.to_string(),
        value: value.to_string(),
        problem: problem.to_string(),
    }
    .into()
}

/// Refuses a flag's value unless `ok` ([`flag_error`]).
pub fn ensure_flag(
    ok: bool,
    flag: &str,
    value: impl std::fmt::Display,
    problem: impl std::fmt::Display,
) -> anyhow::Result<()> {
    if ok {
        Ok(())
    } else {
        Err(flag_error(flag, value, problem))
    }
}

/// A worker pool of `threads` (default: one per core), refusing 0 and absurd counts.
pub fn thread_pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    if let Some(t) = threads {
        ensure_flag(
            (1..=MAX_THREADS).contains(&t),
            "--threads",
            t,
            format!("expected 1 to {MAX_THREADS}"),
        )?;
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start worker threads: {e}"))
}

/// A progress bar on stderr, hidden when stderr is not a terminal or `quiet`.
pub fn progress(len: u64, what: &str, quiet: bool) -> ProgressBar {
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if quiet || !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb.set_style(
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

pub use spinbal::format::{pm, sig};

/// "pass"/"FAIL" for a pass flag.
pub fn pass_str(p: bool) -> &'static str {
    if p { "pass" } else { "FAIL" }
}

/// A table row whose last cell is a pass flag, coloured green/red (comfy-table drops
/// the colour when stdout is not a terminal, see [`table`]).
pub fn row_with_verdict(cells: Vec<String>, pass: bool) -> Vec<comfy_table::Cell> {
    let mut row: Vec<comfy_table::Cell> = cells.into_iter().map(comfy_table::Cell::new).collect();
    let color = if pass {
        comfy_table::Color::Green
    } else {
        comfy_table::Color::Red
    };
    row.push(comfy_table::Cell::new(pass_str(pass)).fg(color));
    row
}
