//! `spinbal template`: a blank measurement session for a new payload.

use super::Outcome;
use spinbal::measure::template::{read_design, write_template};
use std::path::PathBuf;

/// Write a blank session (TOML with instructions, empty periods CSV) into a directory.
#[derive(clap::Args)]
#[command(
    long_about = "Writes DIR/session.toml and DIR/periods.csv for a new payload: every set named \
(empty table, calibration body, one tare per fixture, six body orientations), with comments \
saying what to measure in which fixture; the periods CSV has the audit columns `enter` fills \
(note, supersedes, typed, operator, entered_at). Fill in the mass, CoM and calibration certificate, \
then enter periods with `spinbal enter DIR/session.toml`. Existing files are never overwritten.",
    after_help = "EXAMPLES:\n  spinbal template sessions/SN-002 --payload \"ASSP SN-002\"\n  \
spinbal template sessions/SN-003 --design eight-axes.toml\n  \
spinbal enter sessions/SN-002/session.toml"
)]
pub struct Args {
    /// Directory to write into (created if missing).
    dir: PathBuf,
    /// Payload name for the [session] block.
    #[arg(long, default_value = "new payload")]
    payload: String,
    /// Operator name.
    #[arg(long, default_value = "")]
    operator: String,
    /// A design file with `[[orientation]]` blocks (and optionally `[[fixture]]` blocks,
    /// same keys as the session) to use instead of the six default orientations.
    #[arg(long, value_name = "FILE")]
    design: Option<PathBuf>,
    /// Print one JSON document `{ "session", "periods", "timestamps" }` (the paths
    /// written) on stdout.
    #[arg(long)]
    json: bool,
}

impl Args {
    /// Where an error that names no file of its own is located: the directory the template is written to.
    pub fn primary_input(&self) -> &std::path::Path {
        &self.dir
    }
}

/// `template --json`: the files written.
#[derive(serde::Serialize)]
struct WrittenView {
    session: String,
    periods: String,
    timestamps: String,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let date = spinbal::date::today_utc();
    let design = args.design.as_deref().map(read_design).transpose()?;
    let files = write_template(&args.dir, &args.payload, &args.operator, &date, design.as_ref())?;
    let (toml, csv) = (&files.session, &files.periods);
    if args.json {
        super::output::print_json_sorted(&WrittenView {
            session: toml.display().to_string(),
            periods: csv.display().to_string(),
            timestamps: files.timestamps.display().to_string(),
        })?;
    } else {
        outln!(
            "wrote {}, {} and {}",
            toml.display(),
            csv.display(),
            files.timestamps.display()
        );
        outln!(
            "next: fill in [mass], [com] and the calibration certificate, then `spinbal enter {}`",
            toml.display()
        );
    }
    Ok(Outcome::Ok)
}
