//! `spinbal template`: a blank measurement session for a new payload.

use super::Outcome;
use anyhow::Context;
use std::path::PathBuf;

/// Write a blank session (TOML with instructions, empty periods CSV) into a directory.
#[derive(clap::Args)]
#[command(
    long_about = "Writes DIR/session.toml and DIR/periods.csv for a new payload: every set named \
(empty table, calibration body, one tare per fixture, six body orientations), with comments \
saying what to measure in which fixture. Fill in the mass, CoM and calibration certificate, \
then enter periods with `spinbal enter DIR/session.toml`. Existing files are never overwritten.",
    after_help = "EXAMPLES:\n  spinbal template sessions/SN-002 --payload \"ASSP SN-002\"\n  \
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
    /// Print one JSON document `{ "session", "periods" }` (the paths written) on stdout.
    #[arg(long)]
    json: bool,
}

/// The template text (also used by tests).
pub fn template_toml(payload: &str, operator: &str, date: &str) -> String {
    format!(
        r#"# Torsion-pendulum measurement session for spinbal (see docs/technician-guide.md).
# POI convention: Pxy = integral of x*y dm (tensor element -Pxy). Units: SI.
# Frame G: origin at the geometric centre, -z along the magnetometer boom,
# +x along E-field boom #1.

[session]
payload = "{payload}"
date = "{date}"
operator = "{operator}"

[mass]
value_kg = 0.0        # FILL IN: scale reading
u_kg = 0.0005         # standard uncertainty of the scale

[com]
value_m = [0.0, 0.0, 0.0]   # FILL IN: CoM in G from the CoM table (m)
u_m = [5e-05, 5e-05, 5e-05]

[table]
timer_u_s = 0.0003    # standard uncertainty of one period reading (optical timer)
# period_range_s = [0.3, 3.0]   # optional: readings outside are refused as typos

# Calibrate the stiffness in this session (or give stiffness_nm_per_rad and
# stiffness_u under [table] instead).
[table.calibration]
inertia_kg_m2 = 0.00612      # FILL IN: certified MOI of the calibration body
inertia_u_kg_m2 = 3e-06      # its standard uncertainty (from the certificate)
empty_set = "empty"          # MEASURE: empty table, nothing mounted
loaded_set = "calibration"   # MEASURE: calibration body on the empty table

# One tare per fixture: MEASURE the fixture alone after every fixture change.
[[fixture]]
name = "vertical"            # body spin axis (z) vertical
tare_set = "tare-vertical"

[[fixture]]
name = "horizontal"          # body on its spin-up bearings, z horizontal
tare_set = "tare-horizontal"

[[fixture]]
name = "45deg"               # body tilted 45 degrees
tare_set = "tare-45deg"

# Six orientations: `axis` is the shaft direction in G, `through_m` a point of the
# shaft axis in G. MEASURE each with the body mounted as described.
[[orientation]]
name = "Ixx"                 # horizontal fixture, x axis vertical
fixture = "horizontal"
axis = [1, 0, 0]
through_m = [0, 0, 0]

[[orientation]]
name = "Iyy"                 # horizontal fixture, turned 90 deg on the bearings
fixture = "horizontal"
axis = [0, 1, 0]
through_m = [0, 0, 0]

[[orientation]]
name = "Izz"                 # vertical fixture
fixture = "vertical"
axis = [0, 0, 1]
through_m = [0, 0, 0]

[[orientation]]
name = "Axy"                 # horizontal fixture, turned 45 deg between x and y
fixture = "horizontal"
axis = [0.7071067812, 0.7071067812, 0]
through_m = [0, 0, 0]

[[orientation]]
name = "Axz"                 # 45-degree fixture, between x and z
fixture = "45deg"
axis = [0.7071067812, 0, 0.7071067812]
through_m = [0, 0, 0]

[[orientation]]
name = "Ayz"                 # 45-degree fixture, between y and z
fixture = "45deg"
axis = [0, 0.7071067812, 0.7071067812]
through_m = [0, 0, 0]

[periods]
file = "periods.csv"         # one reading per row: set,repeat,period_s
"#
    )
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    std::fs::create_dir_all(&args.dir).with_context(|| format!("cannot create {}", args.dir.display()))?;
    let toml = args.dir.join("session.toml");
    let csv = args.dir.join("periods.csv");
    for p in [&toml, &csv] {
        anyhow::ensure!(!p.exists(), "{} exists: refusing to overwrite it", p.display());
    }
    let date = spinbal::report::today_utc();
    spinbal::io::write_atomic(&toml, template_toml(&args.payload, &args.operator, &date).as_bytes())
        .with_context(|| format!("cannot write {}", toml.display()))?;
    spinbal::io::write_atomic(&csv, b"set,repeat,period_s\n")
        .with_context(|| format!("cannot write {}", csv.display()))?;
    if args.json {
        super::output::print_json(&serde_json::json!({
            "session": toml.display().to_string(),
            "periods": csv.display().to_string(),
        }))?;
    } else {
        println!("wrote {} and {}", toml.display(), csv.display());
        println!(
            "next: fill in [mass], [com] and the calibration certificate, then `spinbal enter {}`",
            toml.display()
        );
    }
    Ok(Outcome::Ok)
}
