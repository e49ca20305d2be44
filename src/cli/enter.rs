//! `spinbal enter`: guided, crash-safe entry of period readings.

use super::Outcome;
use anyhow::Context;
use spinbal::measure::pendulum::outliers;
use spinbal::measure::session::{parse_period, planned_sets};
use std::collections::BTreeMap;
use std::fs::OpenOptions;
use std::io::{BufRead, Read, Seek, SeekFrom, Write};
use std::path::PathBuf;

/// Enter period readings set by set; every reading is on disk before it is confirmed.
#[derive(clap::Args)]
#[command(
    long_about = "Guides a technician through the session's period sets in measuring order \
(empty table, calibration body, then each fixture's tare and the orientations in it). Type one \
period in seconds per line; after each reading the running mean, standard deviation and an \
outlier flag are shown. Every reading is appended to the periods CSV and flushed to disk \
(fsync) before it is confirmed, so closing the terminal or a crash loses nothing; running \
`enter` again resumes where the file ends. Commands: `skip` (next set), `undo` is not \
offered on purpose (edit the CSV and keep a note), `quit` (or end of input) to stop.",
    after_help = "EXAMPLES:\n  spinbal enter sessions/SN-002/session.toml\n  \
spinbal enter session.toml --repeats 20\n  \
printf '1.6238\\n1.6235\\n' | spinbal enter session.toml"
)]
pub struct Args {
    /// Session TOML file.
    session: PathBuf,
    /// Readings per set.
    #[arg(long, default_value_t = 10)]
    repeats: usize,
    /// Prompts go to stderr; at the end one JSON document (file, readings per set,
    /// complete) is printed on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    anyhow::ensure!(
        args.repeats >= 3,
        "--repeats {}: at least 3 readings per set are needed",
        args.repeats
    );
    let (sets, csv_path, _timer) = planned_sets(&args.session)?;
    // Existing readings: count per set; drop a torn last line (a reading that was
    // never confirmed because the process died mid-write).
    let mut counts: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut file = OpenOptions::new()
        .read(true)
        .append(true)
        .create(true)
        .open(&csv_path)
        .with_context(|| format!("cannot open {}", csv_path.display()))?;
    let mut text = String::new();
    file.read_to_string(&mut text)
        .with_context(|| format!("cannot read {}", csv_path.display()))?;
    if !text.is_empty() && !text.ends_with('\n') {
        let keep = text.rfind('\n').map_or(0, |i| i + 1);
        eprintln!(
            "note: dropping an unconfirmed partial line at the end of {}: {:?}",
            csv_path.display(),
            &text[keep..]
        );
        file.set_len(keep as u64)?;
        file.seek(SeekFrom::End(0))?;
        text.truncate(keep);
    }
    if text.trim().is_empty() {
        file.write_all(b"set,repeat,period_s\n")?;
        file.sync_data()?;
    } else {
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(str::trim).collect();
        let (cs, cp) = (
            header.iter().position(|h| *h == "set"),
            header.iter().position(|h| *h == "period_s"),
        );
        let (Some(cs), Some(cp)) = (cs, cp) else {
            anyhow::bail!(
                "{}:1: header must have `set` and `period_s` columns",
                csv_path.display()
            );
        };
        anyhow::ensure!(
            header.len() == 3 && header.contains(&"repeat"),
            "{}:1: `enter` appends rows `set,repeat,period_s`; this file has the header {:?}",
            csv_path.display(),
            header
        );
        for l in lines.filter(|l| !l.trim().is_empty() && !l.starts_with('#')) {
            let f: Vec<&str> = l.split(',').collect();
            if let (Some(s), Some(p)) = (f.get(cs), f.get(cp).and_then(|p| p.trim().parse::<f64>().ok())) {
                counts.entry(s.trim().to_string()).or_default().push(p);
            }
        }
    }
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let mut out: Box<dyn Write> = if args.json {
        Box::new(std::io::stderr())
    } else {
        Box::new(std::io::stdout())
    };
    let summary = |counts: &BTreeMap<String, Vec<f64>>, complete: bool| -> anyhow::Result<()> {
        if args.json {
            let per_set: BTreeMap<&String, usize> = counts.iter().map(|(k, v)| (k, v.len())).collect();
            super::output::print_json(&serde_json::json!({
                "file": csv_path.display().to_string(),
                "readings": per_set,
                "complete": complete,
            }))?;
        }
        Ok(())
    };
    for set in &sets {
        let have = counts.entry(set.name.clone()).or_default();
        if have.len() >= args.repeats {
            continue;
        }
        writeln!(out, "\n== set \"{}\": {} ==", set.name, set.what)?;
        if !have.is_empty() {
            writeln!(out, "   resuming: {} reading(s) already on file", have.len())?;
        }
        while have.len() < args.repeats {
            write!(out, "{} reading {}/{} (s): ", set.name, have.len() + 1, args.repeats)?;
            out.flush()?;
            let mut line = String::new();
            if input.read_line(&mut line)? == 0 {
                writeln!(
                    out,
                    "\nend of input: everything entered is saved in {}",
                    csv_path.display()
                )?;
                drop(out);
                summary(&counts, false)?;
                return Ok(Outcome::Ok);
            }
            let t = line.trim();
            match t {
                "quit" | "q" => {
                    writeln!(
                        out,
                        "saved in {}; run `spinbal enter` again to resume",
                        csv_path.display()
                    )?;
                    drop(out);
                    summary(&counts, false)?;
                    return Ok(Outcome::Ok);
                }
                "skip" => break,
                "" => continue,
                _ => {}
            }
            let p = match parse_period(t) {
                Ok(p) => p,
                Err(e) => {
                    writeln!(out, "   not recorded: {e}")?;
                    continue;
                }
            };
            // NOTE: one write of the whole line, then fsync, then the confirmation:
            // a confirmed reading is on disk; a kill mid-write leaves at most a torn
            // last line, which the next run drops (above).
            file.write_all(format!("{},{},{}\n", set.name, have.len() + 1, p).as_bytes())?;
            file.sync_data()?;
            have.push(p);
            let n = have.len() as f64;
            let mean = have.iter().sum::<f64>() / n;
            let std = if have.len() > 1 {
                (have.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                0.0
            };
            let tagged: Vec<(f64, u64)> = have.iter().enumerate().map(|(i, v)| (*v, i as u64)).collect();
            let flag = if outliers(&tagged).contains(&(have.len() as u64 - 1)) {
                "  <-- OUTLIER? re-measure or note it"
            } else {
                ""
            };
            writeln!(
                out,
                "   saved. n = {}, mean = {mean:.5} s, std = {std:.2e} s{flag}",
                have.len()
            )?;
        }
    }
    writeln!(
        out,
        "\nall sets complete. Next: spinbal measure {}",
        args.session.display()
    )?;
    drop(out);
    summary(&counts, true)?;
    Ok(Outcome::Ok)
}
