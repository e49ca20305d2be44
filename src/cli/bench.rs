//! `spinbal bench`: throughput of the Monte Carlo hot loop (run-steps per second).

use super::Outcome;
use super::output::{print_json, table};
use anyhow::Context;
use spinbal::montecarlo::{Study, scenario::builtin};
use std::time::Instant;

/// Measure Monte Carlo throughput on the thesis baseline study.
#[derive(clap::Args)]
#[command(
    long_about = "Times the thesis baseline study (1000 runs × 5000 RK4 steps by default) on 1 thread \
and on all threads, repeats it, and prints the best and median wall time, run-steps/s, \
run-steps/s per core and the thread speed-up. A run-step is one RK4 step of one run \
including the κ, β sampling. Build with --release.",
    after_help = "EXAMPLES:\n  cargo run --release -- bench\n  spinbal bench --runs 10000 --repeat 5 --json"
)]
pub struct Args {
    /// Runs per study.
    #[arg(long, default_value_t = 1000)]
    runs: u64,
    /// Repetitions (best and median are reported).
    #[arg(long, default_value_t = 7)]
    repeat: usize,
    /// Threads for the parallel measurement (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
    /// Skip the workflow timings (measure, QP, balance) on the shipped example.
    #[arg(long)]
    no_workflow: bool,
}

/// Best-of-`repeat` wall time of `f` (s).
fn best_of(repeat: usize, mut f: impl FnMut() -> anyhow::Result<()>) -> anyhow::Result<f64> {
    let mut best = f64::INFINITY;
    for _ in 0..repeat.max(1) {
        let t0 = Instant::now();
        f()?;
        best = best.min(t0.elapsed().as_secs_f64());
    }
    Ok(best)
}

/// Timings of the measurement and balance stages on the shipped example:
/// (name, best wall s, detail).
fn workflow_timings(repeat: usize) -> anyhow::Result<Vec<(String, f64, String)>> {
    use spinbal::balance::design::Problem;
    use spinbal::balance::hardware::Hardware;
    use spinbal::balance::workflow::{Options, run as run_balance};
    use spinbal::measure::session::{LoadOptions, Session};
    use spinbal::measure::{MeasureOptions, measure};
    let dir = std::env::temp_dir().join(format!("spinbal-bench-{}", std::process::id()));
    super::demo::write_example(&dir)?;
    let mut out = Vec::new();
    let session = Session::load(&dir.join("session.toml"), &LoadOptions::default())?;
    let t = best_of(repeat, || {
        let s = Session::load(&dir.join("session.toml"), &LoadOptions::default())?;
        measure(&s, &MeasureOptions::default())?;
        Ok(())
    })?;
    out.push((
        "measure: read + GUM + 1e5-draw MC".into(),
        t,
        "10-repeat session, 11 sets".into(),
    ));
    let m = measure(
        &session,
        &MeasureOptions {
            mc_draws: 20_000,
            seed: 1,
        },
    )?;
    let hw = Hardware::load(&dir.join("payload.toml"))?;
    let problem = Problem {
        base: m.estimate().value,
        hw: &hw,
        installed: vec![None; hw.holes.len()],
    };
    let mut iters = 1;
    let t = best_of(repeat, || {
        iters = problem.continuous()?.iterations;
        Ok(())
    })?;
    out.push((
        "one QP solve (40 holes), incl. linearisation".into(),
        t / iters as f64,
        format!("continuous SQP: {iters} QPs in {:.2} ms", t * 1e3),
    ));
    let opts = Options {
        candidates: 5,
        runs: 1000,
        seed: 1,
        installed: Vec::new(),
    };
    let t = best_of(repeat.min(3), || {
        run_balance(&session, &m, &hw, &opts)?;
        Ok(())
    })?;
    out.push((
        "balance: K = 5, 1000 runs each (7 studies)".into(),
        t,
        "design + B&B + checks + floor".into(),
    ));
    let _ = std::fs::remove_dir_all(&dir);
    Ok(out)
}

fn time_study(study: &Study, runs: u64, threads: usize, repeat: usize) -> anyhow::Result<(f64, f64, Vec<f64>)> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")?;
    let mut walls = Vec::new();
    let mut check = Vec::new();
    for _ in 0..repeat.max(1) {
        let t0 = Instant::now();
        let r = pool.install(|| study.run_range(1, 0..runs, &|_| {}));
        walls.push(t0.elapsed().as_secs_f64());
        check = r.iter().map(|r| r.kappa_max_deg).collect();
    }
    walls.sort_by(f64::total_cmp);
    Ok((walls[0], walls[walls.len() / 2], check))
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let scenario = builtin("thesis-baseline").context("built-in thesis-baseline scenario missing")?;
    let study = Study::from_scenario(&scenario);
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let steps = (args.runs * study.steps_per_run()) as f64;
    let (best1, med1, r1) = time_study(&study, args.runs, 1, args.repeat)?;
    let (best_n, med_n, rn) = time_study(&study, args.runs, threads, args.repeat)?;
    let identical = r1 == rn;
    let speedup = best1 / best_n;
    let workflow = if args.no_workflow {
        Vec::new()
    } else {
        workflow_timings(args.repeat.min(5))?
    };
    if args.json {
        print_json(&serde_json::json!({
            "study": "thesis-baseline",
            "runs": args.runs,
            "steps_per_run": study.steps_per_run(),
            "threads": threads,
            "wall_s_1_thread": {"best": best1, "median": med1},
            "wall_s_n_threads": {"best": best_n, "median": med_n},
            "run_steps_per_s": steps / best_n,
            "run_steps_per_s_per_core": steps / best1,
            "speedup": speedup,
            "identical_results": identical,
            "workflow": workflow.iter().map(|(n, t, d)| serde_json::json!({"stage": n, "best_wall_s": t, "detail": d})).collect::<Vec<_>>(),
        }))?;
    } else {
        let mut t = table(&["threads", "best wall (s)", "median wall (s)", "run-steps/s (best)"]);
        t.add_row(vec![
            "1".into(),
            format!("{best1:.4}"),
            format!("{med1:.4}"),
            format!("{:.1}e6", steps / best1 / 1e6),
        ]);
        t.add_row(vec![
            threads.to_string(),
            format!("{best_n:.4}"),
            format!("{med_n:.4}"),
            format!("{:.1}e6", steps / best_n / 1e6),
        ]);
        outln!(
            "thesis-baseline: {} runs × {} steps = {:.1e} run-steps, best of {}",
            args.runs,
            study.steps_per_run(),
            steps,
            args.repeat
        );
        outln!("{t}");
        outln!("speed-up {speedup:.2}× on {threads} threads; results identical across thread counts: {identical}");
        if !workflow.is_empty() {
            let mut t = table(&["stage (shipped example)", "best wall", "detail"]);
            for (n, w, d) in &workflow {
                let wall = if *w < 0.01 {
                    format!("{:.2} ms", w * 1e3)
                } else {
                    format!("{w:.3} s")
                };
                t.add_row(vec![n.clone(), wall, d.clone()]);
            }
            outln!("{t}");
        }
    }
    Ok(Outcome::Ok)
}
