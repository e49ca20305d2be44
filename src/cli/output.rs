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

/// Prints one JSON document on stdout.
pub fn print_json<T: serde::Serialize>(value: &T) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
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

pub use spinbal::report::{pm, sig};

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
