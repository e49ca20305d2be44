//! Benchmarks (divan): the Monte Carlo hot loop, one study, and the principal frame.
//! `cargo bench`; results in docs/performance.md.

use spinbal::dynamics::kernel::Kernel;
use spinbal::montecarlo::{Study, scenario::builtin};

fn main() {
    divan::main();
}

fn study() -> Study {
    Study::from_scenario(&builtin("thesis-baseline").expect("built-in scenario"))
}

/// The thesis study: 1000 runs × 5000 RK4 steps, all threads, `auto` kernel path.
#[divan::bench(sample_count = 10)]
fn thesis_study_1000_runs(b: divan::Bencher) {
    let st = study();
    b.bench(|| st.run_range(1, 0..1000, &|_| {}));
}

/// Names of the kernel paths this CPU supports (docs/performance.md, "Kernel paths").
fn kernels() -> Vec<&'static str> {
    Kernel::available().into_iter().map(Kernel::name).collect()
}

/// The thesis study on each kernel path the CPU supports, all threads.
#[divan::bench(sample_count = 10, args = kernels())]
fn thesis_study_per_kernel(b: divan::Bencher, kernel: &str) {
    let k = Kernel::ALL
        .into_iter()
        .find(|k| k.name() == kernel)
        .expect("a kernel name");
    let st = study();
    b.bench(|| st.run_range_on(k, 1, 0..1000, &|_| {}));
}

/// One run (5000 steps), scalar path.
#[divan::bench]
fn one_run_scalar(b: divan::Bencher) {
    let st = study();
    b.bench(|| st.run_one(1, divan::black_box(3)));
}

/// One run (5000 steps) of the full 13-state model, scalar path: the FMA copy of
/// `propagate` (docs/performance.md, "Fused multiply-adds on every path").
#[divan::bench]
fn one_run_full_model(b: divan::Bencher) {
    let mut st = study();
    st.model = spinbal::montecarlo::scenario::ModelKind::Full;
    b.bench(|| st.run_one(1, divan::black_box(3)));
}

/// Principal-frame eigen-decomposition of one drawn tensor.
#[divan::bench]
fn principal_frame(b: divan::Bencher) {
    let st = study();
    let j = st.inputs(1, 0).tensor_g_kg_m2;
    b.bench(|| spinbal::inertia::principal_frame(divan::black_box(&j)));
}
