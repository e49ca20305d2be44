//! `spinbal bench`: throughput of the Monte Carlo hot loop (run-steps per second), and
//! with `--search` the exact search on the shipped layouts.

mod search;

use super::Outcome;
use super::output::{print_json_sorted, table};
use anyhow::Context;
use spinbal::dynamics::kernel::{self, Kernel};
use spinbal::montecarlo::{Study, scenario::builtin};
use std::time::Instant;

/// Measure Monte Carlo throughput on the thesis baseline study.
#[derive(clap::Args)]
#[command(
    long_about = "Times the thesis baseline study (1000 runs × 5000 RK4 steps by default) on 1 thread \
and on all threads, for every kernel path the CPU supports (AVX-512, AVX2, baseline; \
--kernel or SPINBAL_KERNEL times one), repeats it, and prints the best and median wall \
time, the CPU time per study, run-steps/s and the thread speed-up, and checks that every \
path and thread count gives identical results. A run-step is one RK4 step of one run \
including the κ, β sampling. With --search, times instead the exact discrete search (K = 5, \
the payloads' default limits, once each) on the shipped layouts: the example, the heavy \
imbalance (data/stress/heavy-session.toml), 80 and 160 holes, against the proof targets of \
docs/performance.md. Build with --release.",
    after_help = "EXAMPLES:\n  cargo run --release -- bench\n  spinbal bench --runs 10000 --repeat 5 --json\n  spinbal bench --kernel avx2 --no-workflow\n  spinbal bench --search"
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
    /// Time the exact search on the shipped layouts instead (K = 5, default limits).
    #[arg(long, conflicts_with_all = ["runs", "repeat", "threads", "no_workflow"])]
    search: bool,
}

/// `bench --search --json`.
#[derive(serde::Serialize)]
struct SearchBenchView<'a> {
    search: &'a [search::SearchRun],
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
    use spinbal::check::workflow::{Options, check_stage, design_stage, run as run_balance};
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
    let cont = problem.continuous()?;
    let mut stats = None;
    let t = best_of(repeat.min(3), || {
        stats = Some(problem.discrete(&cont, 5, hw.check.max_nodes)?.1);
        Ok(())
    })?;
    let detail = stats.map_or(String::new(), |s| {
        format!(
            "K = 5; {} head nodes, {} tail queries, {}",
            s.nodes,
            s.tail_queries,
            if s.complete { "proven optimal" } else { "not proven" }
        )
    });
    out.push(("exact discrete search (40 holes)".into(), t, detail));
    let opts = Options {
        candidates: 5,
        runs: 1000,
        seed: 1,
        installed: Vec::new(),
    };
    let mut studies = 0;
    let t = best_of(repeat.min(3), || {
        studies = run_balance(&session, &m, &hw, &opts)?.studies();
        Ok(())
    })?;
    out.push((
        format!("balance: K = {}, {} runs each", opts.candidates, opts.runs),
        t,
        format!("design + search + {studies} studies"),
    ));
    let designed = design_stage(&m, &hw, &opts)?;
    let t = best_of(repeat, || {
        check_stage(&session, &m, &hw, &opts, designed.clone())?;
        Ok(())
    })?;
    out.push((
        "balance after the search".into(),
        t,
        format!(
            "{studies} studies of {} runs (unbalanced, floor, K = {} candidates, other front points), ranking",
            opts.runs, opts.candidates
        ),
    ));
    let _ = std::fs::remove_dir_all(&dir);
    Ok(out)
}

/// CPU time (user + system) of this process so far (s), from `/proc/self/stat`;
/// `None` where that file does not exist.
///
/// NOTE: clock ticks of 1/100 s (USER_HZ, 100 on Linux): coarse, so it is summed over
/// all repetitions. It is the load-independent figure on a shared machine, where
/// wall time includes waiting for the cores.
fn cpu_time_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // Fields 14 and 15 of proc(5), counted after the `(comm)` field as 12 and 13.
    let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(ticks as f64 / 100.0)
}

/// One timed configuration: best and median wall time (s), CPU s per study
/// (mean over the repetitions), and κ_max, β_max and the drift of every run (for the identity check).
struct Timing {
    best: f64,
    median: f64,
    cpu_per_study: Option<f64>,
    /// κ_max, β_max and the norm drift of every run, as bits.
    bits: Vec<[u64; 3]>,
}

fn time_study(study: &Study, kernel: Kernel, runs: u64, threads: usize, repeat: usize) -> anyhow::Result<Timing> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")?;
    let mut walls = Vec::new();
    let mut bits = Vec::new();
    // One untimed warm-up (pool start, page faults).
    pool.install(|| study.run_range_on(kernel, 1, 0..runs.min(64), &|_| {}));
    let cpu0 = cpu_time_s();
    for _ in 0..repeat.max(1) {
        let t0 = Instant::now();
        let r = pool.install(|| study.run_range_on(kernel, 1, 0..runs, &|_| {}));
        walls.push(t0.elapsed().as_secs_f64());
        bits = r
            .iter()
            .map(|r| [r.kappa_max_deg, r.beta_max_deg, r.quat_norm_drift].map(f64::to_bits))
            .collect();
    }
    let cpu_per_study = cpu0.zip(cpu_time_s()).map(|(a, b)| (b - a) / walls.len() as f64);
    walls.sort_by(f64::total_cmp);
    Ok(Timing {
        best: walls[0],
        median: walls[walls.len() / 2],
        cpu_per_study,
        bits,
    })
}

/// `bench --json`.
#[derive(serde::Serialize)]
struct BenchView<'a> {
    study: &'static str,
    runs: u64,
    steps_per_run: u64,
    threads: usize,
    kernel: &'static str,
    lanes: usize,
    wall_s_1_thread: WallView,
    wall_s_n_threads: WallView,
    run_steps_per_s: f64,
    run_steps_per_s_per_core: f64,
    speedup: f64,
    identical_results: bool,
    kernels: Vec<KernelView>,
    workflow: Vec<StageView<'a>>,
}

/// Best and median wall time of the repeats (s).
#[derive(serde::Serialize)]
struct WallView {
    best: f64,
    median: f64,
}

impl WallView {
    fn of(t: &Timing) -> Self {
        Self {
            best: t.best,
            median: t.median,
        }
    }
}

/// One kernel path, on one thread and on all.
#[derive(serde::Serialize)]
struct KernelView {
    kernel: &'static str,
    lanes: usize,
    wall_s_1_thread: WallView,
    wall_s_n_threads: WallView,
    cpu_s_per_study_1_thread: Option<f64>,
    cpu_s_per_study_n_threads: Option<f64>,
    run_steps_per_s_per_core: f64,
    run_steps_per_s: f64,
    fma_by_call: bool,
}

impl KernelView {
    fn of(k: Kernel, one: &Timing, many: &Timing, steps: f64) -> Self {
        Self {
            kernel: k.name(),
            lanes: k.lanes(),
            wall_s_1_thread: WallView::of(one),
            wall_s_n_threads: WallView::of(many),
            cpu_s_per_study_1_thread: one.cpu_per_study,
            cpu_s_per_study_n_threads: many.cpu_per_study,
            run_steps_per_s_per_core: steps / one.best,
            run_steps_per_s: steps / many.best,
            fma_by_call: k.fma_by_call(),
        }
    }
}

/// One workflow stage's best wall time.
#[derive(serde::Serialize)]
struct StageView<'a> {
    stage: &'a str,
    best_wall_s: f64,
    detail: &'a str,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    if args.search {
        let runs = search::run_layouts(5)?;
        if args.json {
            print_json_sorted(&SearchBenchView { search: &runs })?;
        } else {
            outln!("{}", search::table(&runs));
        }
        return Ok(Outcome::Ok);
    }
    spinbal::montecarlo::check_runs(args.runs).map_err(|e| super::output::flag_error("--runs", args.runs, e))?;
    if let Some(t) = args.threads {
        super::output::ensure_flag(
            (1..=super::output::MAX_THREADS).contains(&t),
            "--threads",
            t,
            format!("expected 1 to {}", super::output::MAX_THREADS),
        )?;
    }
    let scenario = builtin("thesis-baseline").context("built-in thesis-baseline scenario missing")?;
    let study = Study::from_scenario(&scenario);
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let steps = (args.runs * study.steps_per_run()) as f64;
    // Every path the CPU supports, widest first, unless --kernel / SPINBAL_KERNEL forces one.
    let auto = kernel::selected();
    let paths = match kernel::forced() {
        Some(k) => vec![k],
        None => Kernel::available(),
    };
    let mut rows = Vec::new();
    for &k in &paths {
        let one = time_study(&study, k, args.runs, 1, args.repeat)?;
        let many = time_study(&study, k, args.runs, threads, args.repeat)?;
        rows.push((k, one, many));
    }
    let reference = &rows[0].1.bits;
    let identical = rows
        .iter()
        .all(|(_, a, b)| &a.bits == reference && &b.bits == reference);
    let (_, sel1, sel_n) = rows.iter().find(|r| r.0 == auto).unwrap_or(&rows[0]);
    let speedup = sel1.best / sel_n.best;
    let workflow = if args.no_workflow {
        Vec::new()
    } else {
        workflow_timings(args.repeat.min(5))?
    };
    if args.json {
        print_json_sorted(&BenchView {
            study: "thesis-baseline",
            runs: args.runs,
            steps_per_run: study.steps_per_run(),
            threads,
            kernel: auto.name(),
            lanes: auto.lanes(),
            wall_s_1_thread: WallView::of(sel1),
            wall_s_n_threads: WallView::of(sel_n),
            run_steps_per_s: steps / sel_n.best,
            run_steps_per_s_per_core: steps / sel1.best,
            speedup,
            identical_results: identical,
            kernels: rows.iter().map(|(k, a, b)| KernelView::of(*k, a, b, steps)).collect(),
            workflow: workflow
                .iter()
                .map(|(n, t, d)| StageView {
                    stage: n,
                    best_wall_s: *t,
                    detail: d,
                })
                .collect(),
        })?;
    } else {
        outln!(
            "thesis-baseline: {} runs × {} steps = {:.1e} run-steps, best of {}; kernel paths: {} (auto: {auto})",
            args.runs,
            study.steps_per_run(),
            steps,
            args.repeat,
            paths.iter().map(|k| k.name()).collect::<Vec<_>>().join(", "),
        );
        outln!("{}", kernel_table(&rows, threads, steps));
        if auto.fma_by_call() {
            outln!(
                "note: the {auto} path computes each fused multiply-add through a call (the CPU's FMA where it \
                 has one, else software): the same results, several times the time of a path with FMA \
                 instructions (docs/performance.md, \"Fused multiply-adds on every path\")"
            );
        }
        outln!(
            "{auto}: speed-up {speedup:.2}× on {threads} threads; results identical across thread counts and kernel paths: {identical}"
        );
        if !workflow.is_empty() {
            outln!("{}", workflow_table(&workflow));
        }
    }
    Ok(Outcome::Ok)
}

/// The kernel rows: each path on one thread and on `threads`.
fn kernel_table(rows: &[(Kernel, Timing, Timing)], threads: usize, steps: f64) -> comfy_table::Table {
    let mut t = table(&[
        "kernel (lanes)",
        "threads",
        "best wall (s)",
        "median wall (s)",
        "CPU s/study",
        "run-steps/s (best)",
    ]);
    for (k, a, b) in rows {
        for (n, x) in [(1, a), (threads, b)] {
            t.add_row(vec![
                format!("{k} ({})", k.lanes()),
                n.to_string(),
                format!("{:.4}", x.best),
                format!("{:.4}", x.median),
                x.cpu_per_study.map_or("n/a".into(), |c| format!("{c:.3}")),
                format!("{:.1}e6", steps / x.best / 1e6),
            ]);
        }
    }
    t
}

/// The workflow rows: (stage, best wall s, detail).
fn workflow_table(workflow: &[(String, f64, String)]) -> comfy_table::Table {
    let mut t = table(&["stage (shipped example)", "best wall", "detail"]);
    for (n, w, d) in workflow {
        let wall = if *w < 0.01 {
            format!("{:.2} ms", w * 1e3)
        } else {
            format!("{w:.3} s")
        };
        t.add_row(vec![n.clone(), wall, d.clone()]);
    }
    t
}
