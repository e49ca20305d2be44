//! `spinbal capture`: gate events live from a serial timer into the session (the logic
//! is in `spinbal::capture`).

use super::Outcome;
use spinbal::capture::record::{Progress, Recorder};
use spinbal::capture::run::Report;
use spinbal::capture::serial::{LineReader, catch_interrupt, interrupt_signal, open};
use spinbal::capture::simulate::{Pace, Pendulum, SimulatedTimer};
use spinbal::capture::{Finished, format::Format, run_capture, target};
use std::collections::BTreeSet;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// `eprint!` that never panics: after a hang-up (SIGHUP) the terminal is gone, and the
/// run must still append what it kept.
macro_rules! say {
    ($($arg:tt)*) => {{
        let _ = write!(std::io::stderr(), $($arg)*);
    }};
}

/// `eprintln!` that never panics (see [`say`]).
macro_rules! sayln {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// Record gate times from a light-gate timer as the set's beam crossings.
#[derive(clap::Args)]
#[command(
    long_about = "Reads gate changes live from a USB serial light-gate timer (or a pseudo-terminal) \
and records them as the session's original observations: every line received goes to \
gate-events.csv beside the session (fsynced as it arrives, never rewritten); the middle of each \
blocked interval is a pass of the flag, every second pass a same-direction crossing, numbered by \
cycle. The terminal shows the cycles so far, the period with its standard uncertainty and the \
scatter. A missed or extra crossing is flagged with its line and left out of the fit. The run \
stops at --cycles, on Ctrl-C, a hang-up or `kill` (SIGINT, SIGHUP, SIGTERM: everything kept) or \
when the timer disappears; then the kept crossings are appended to the session's \
`[periods] timestamps_file` for `measure` (a run of fewer than 3 crossings, or whose period is \
outside `table.period_range_s`, is not appended: exit 2). See \
docs/technician-guide.md, \"Capture from the light gate\".",
    after_help = "EXAMPLES:\n  spinbal capture sessions/SN-002/session.toml --set Izz --port /dev/ttyACM0 --cycles 300\n  \
spinbal capture session.toml --set Ixx --port /dev/ttyUSB0 --baud 115200 --format lines\n  \
spinbal capture new/session.toml --set Izz --port /dev/ttyACM0 --moi-rel 0.005 --plan-session last/session.toml\n  \
spinbal capture session.toml --set Izz --simulate 1.62 --speed 20 --cycles 200   # no hardware"
)]
pub struct Args {
    /// Session TOML file (its `[periods] timestamps_file` receives the crossings).
    session: PathBuf,
    /// The set the run measures (a set of the session).
    #[arg(long)]
    set: String,
    /// Serial device of the timer (e.g. /dev/ttyACM0, /dev/ttyUSB0, COM3).
    #[arg(long, required_unless_present = "simulate", conflicts_with = "simulate")]
    port: Option<String>,
    /// Baud rate.
    #[arg(long, default_value_t = 9600)]
    baud: u32,
    /// Stream format: auto (from the first lines), vernier2 or lines.
    #[arg(long, default_value = "auto", value_parser = stream_format)]
    format: Format,
    /// Stop once this many same-direction crossings are kept (`plan`'s cycles per set).
    #[arg(long, value_name = "N", conflicts_with_all = ["moi_rel", "poi", "plan_session"])]
    cycles: Option<usize>,
    /// Stop at `plan`'s cycles per set for this target relative u of Ixx, Iyy, Izz
    /// (the session as it stands must measure; with --poi the larger count).
    #[arg(long, value_name = "REL")]
    moi_rel: Option<f64>,
    /// Stop at `plan`'s cycles per set for this target u of the POIs (kg·m²).
    #[arg(long, value_name = "KG_M2")]
    poi: Option<f64>,
    /// The session `--moi-rel`/`--poi` plan from (default: this one, which must then
    /// measure already): e.g. the payload's last complete session on this pendulum.
    #[arg(long, value_name = "SESSION")]
    plan_session: Option<PathBuf>,
    /// Operator written in the lock note (default: `[session] operator`, else $USER).
    #[arg(long)]
    operator: Option<String>,
    /// No hardware: a simulated pendulum of this undamped period (s) on a
    /// pseudo-terminal, with timer jitter, slow decay and an occasional missed pass.
    #[arg(long, value_name = "PERIOD_S")]
    simulate: Option<f64>,
    /// Seed of the simulated timer.
    #[arg(long, default_value_t = 1, requires = "simulate")]
    seed: u64,
    /// Time of the simulated timer runs this many times faster.
    #[arg(long, default_value_t = 1.0, requires = "simulate")]
    speed: f64,
    /// Print one JSON summary document on stdout at the end.
    #[arg(long)]
    json: bool,
}

impl Args {
    /// Where an error that names no file of its own is located: the session file.
    pub fn primary_input(&self) -> &std::path::Path {
        &self.session
    }
}

/// `plan`'s cycles per set for the targets of `--moi-rel`/`--poi`, from the session
/// as it stands (its scatter and sensitivities).
fn planned_cycles(args: &Args) -> anyhow::Result<usize> {
    super::plan::check_targets(args.moi_rel, args.poi)?;
    let from = args.plan_session.as_ref().unwrap_or(&args.session);
    let (s, m) = super::measure::load_and_measure(from, &[], 0, 1).map_err(|e| {
        anyhow::anyhow!(
            "--moi-rel/--poi plan the count from {}, which does not measure ({e:#}); plan from \
             a complete session with --plan-session SESSION, or give the count with --cycles N",
            from.display()
        )
    })?;
    let rows = spinbal::measure::plan(&s, &m, args.moi_rel, args.poi);
    let n =
        spinbal::measure::planned_cycles(&rows).map_err(|e| anyhow::anyhow!("{e}; give the count with --cycles N"))?;
    eprintln!(
        "plan: {n} cycles per set reach the targets at the scatter of {} (see `spinbal plan`)",
        from.display()
    );
    Ok(usize::try_from(n)?.max(3))
}

fn stream_format(s: &str) -> Result<Format, String> {
    let f: Format = s.parse()?;
    if !f.streams() {
        return Err(format!("`{f}` is a saved export: read it with `spinbal import`"));
    }
    Ok(f)
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    use anyhow::Context;
    super::output::ensure_flag(
        args.cycles.is_none_or(|n| n >= 3),
        "--cycles",
        args.cycles.map_or(String::new(), |n| n.to_string()),
        "at least 3 crossings are needed for a fit",
    )?;
    super::output::ensure_flag(
        args.baud > 0,
        "--baud",
        args.baud,
        "must be a baud rate above 0 (0 means hang up on a serial port); the timer's is usually 9600 or 115200",
    )?;
    let t = target(&args.session, &args.set)?;
    let cycles = match args.cycles {
        Some(n) => Some(n),
        None if args.moi_rel.is_some() || args.poi.is_some() => Some(planned_cycles(&args)?),
        None => None,
    };
    let operator = args
        .operator
        .clone()
        .or_else(|| (!t.operator.is_empty()).then(|| t.operator.clone()))
        .or_else(|| std::env::var("USER").ok())
        .unwrap_or_default();
    let simulated = match args.simulate {
        Some(period_s) => {
            anyhow::ensure!(
                period_s.is_finite() && period_s > 0.0 && args.speed.is_finite() && args.speed > 0.0,
                "--simulate {period_s} --speed {}: both must be positive",
                args.speed
            );
            let pace = Pace {
                speed: args.speed,
                max_events: None,
            };
            let passes = 2 * cycles.map_or(100_000, |n| n as u64 + 20);
            Some(
                SimulatedTimer::start(&Pendulum::new(period_s), passes, args.seed, pace)
                    .context("cannot start the simulated timer")?,
            )
        }
        None => None,
    };
    let device = simulated
        .as_ref()
        .map(|s| s.device.clone())
        .or(args.port.clone())
        .unwrap_or_default();
    let port = open(&device, args.baud).map_err(|source| spinbal::capture::CaptureError::Port {
        device: device.clone(),
        source,
    })?;
    // Before the gate-event log exists: a stop signal from then on keeps everything.
    catch_interrupt();
    let (mut rec, notes) = Recorder::capture(t, args.format, &operator)?;
    for n in notes {
        sayln!("note: {n}");
    }
    sayln!(
        "capturing set \"{}\" from {device}{} — gate events go to {}; Ctrl-C stops and keeps everything",
        args.set,
        if simulated.is_some() { " (simulated timer)" } else { "" },
        rec.source().display()
    );
    let mut live = Live::new(cycles, rec.source().display().to_string());
    let stop = run_capture(&mut rec, &mut LineReader::new(port), cycles, |r| live.show(r))?;
    drop(simulated);
    let format = rec.format();
    // The crossings are appended before anything more is printed.
    let finished = rec.finish(stop, format, cycles);
    live.end();
    let finished = finished?;
    if let Some(signal) = interrupt_signal() {
        sayln!("note: stopped by {signal}; everything received is kept");
    }
    if format.edges_only() {
        sayln!("note: {}", spinbal::capture::record::EDGES_ONLY_NOTE);
    }
    finish(finished, args.json, &live.shown_flags)
}

/// Prints the summary (stderr, or stdout as JSON) and turns an abnormal stop, or a
/// run not appended, into the error exit, after everything was kept. The flags whose
/// lines are in `shown` were printed live and are not repeated.
pub fn finish(f: Finished, json: bool, shown: &BTreeSet<u64>) -> anyhow::Result<Outcome> {
    let s = &f.summary;
    let unseen: Vec<_> = s.flagged.iter().filter(|fl| !shown.contains(&fl.flag.line)).collect();
    // NOTE: 20 lines are enough to see what went wrong; all of them are in the
    // summary and as comments in the timestamps file.
    for fl in unseen.iter().take(20) {
        sayln!("flagged: {}:{}: {}", fl.file, fl.flag.line, fl.flag.message);
    }
    if unseen.len() > 20 {
        sayln!(
            "flagged: … and {} more (all in {} as comments)",
            unseen.len() - 20,
            s.files.timestamps
        );
    }
    let period = s.period_s.map_or("no period (fewer than 3 crossings)".into(), |p| {
        format!("T = {} s", super::output::pm(p.value, p.u))
    });
    sayln!(
        "set \"{}\": {} crossings kept from {} passes, {period}, {} flagged; stopped: {}",
        s.set,
        s.cycles,
        s.passes,
        s.flagged.len(),
        s.stopped
    );
    let mut written: Vec<&str> = s
        .files
        .events_log
        .iter()
        .chain(&s.files.original)
        .map(String::as_str)
        .collect();
    if s.not_appended.is_none() && (s.cycles > 0 || !s.flagged.is_empty()) {
        written.push(&s.files.timestamps);
    }
    if written.is_empty() {
        sayln!("wrote: nothing");
    } else {
        sayln!("wrote: {}", written.join(", "));
    }
    if let Some(e) = f.error() {
        return Err(e.into());
    }
    if json {
        super::output::print_json(s)?;
    }
    Ok(Outcome::Ok)
}

/// The live line on stderr: rewritten in place on a terminal, every 10 crossings
/// otherwise; each new flag once, as it is found (the summary does not repeat it).
struct Live {
    tty: bool,
    /// The file the flags' lines are in.
    source: String,
    target: Option<usize>,
    shown_flags: BTreeSet<u64>,
    last_printed: usize,
    drawn: bool,
}

impl Live {
    fn new(target: Option<usize>, source: String) -> Self {
        Self {
            tty: std::io::stderr().is_terminal(),
            source,
            target,
            shown_flags: Default::default(),
            last_printed: 0,
            drawn: false,
        }
    }

    fn clear(&mut self) {
        if self.tty && self.drawn {
            say!("\r\x1b[K");
            self.drawn = false;
        }
    }

    fn show(&mut self, r: Report) {
        match r {
            Report::Warning(w) => {
                self.clear();
                sayln!("warning: {w}");
            }
            Report::Progress(p) => self.progress(&p),
        }
    }

    fn progress(&mut self, p: &Progress) {
        let a = &p.analysis;
        for f in &a.flagged {
            if self.shown_flags.insert(f.line) {
                self.clear();
                sayln!("flagged: {}:{}: {}", self.source, f.line, f.message);
            }
        }
        // Past --cycles within the last chunk read: only the first N are kept.
        let n = self.target.map_or(a.crossings.len(), |t| a.crossings.len().min(t));
        let of = self.target.map_or(String::new(), |t| format!("/{t}"));
        let fit = a.fit.as_ref().map_or("period: waiting for 3 crossings".into(), |f| {
            format!(
                "T = {} s · scatter {}",
                super::output::pm(f.mean_s, f.u_mean_s),
                a.scatter_s.map_or("-".into(), |s| format!("{s:.1e} s"))
            )
        });
        let line = format!(
            "cycles {n}{of} · {fit} · flagged {} · events {}",
            a.flagged.len(),
            p.events
        );
        if self.tty {
            say!("\r\x1b[K{line}");
            self.drawn = true;
        } else if n >= self.last_printed + 10 {
            self.last_printed = n - n % 10;
            sayln!("{line}");
        }
    }

    fn end(&mut self) {
        if self.tty && self.drawn {
            sayln!();
        }
    }
}
