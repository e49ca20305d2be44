//! Studies: N independent runs → per-run κ_max, β_max → statistics.
//!
//! Stages, as separate functions: dispersion ([`DispersionModel::draw`]), runs
//! ([`Study::run_one`], [`Study::run_range`]), statistics ([`StudyStats::from_records`]).
//! Run `i` draws from its own PRNG stream derived from (seed, i), so a study's result
//! is bit-identical whatever the thread count, and a study split into pieces gives
//! the same records as the whole.

use super::dispersion::{DispersionModel, RunInputs};
use super::scenario::{AttitudeInit, ModelKind, Scenario};
use crate::dynamics::kernel::{self, AVX2_LANES, AVX512_LANES, BASELINE_LANES, Kernel};
use crate::dynamics::{
    AngleProbe, BetaAxis, FullModel, MU_EARTH_M3_S2, RotationalModel, RunResult, RunSettings, TraceSample, ZeroMoment,
    run_full, run_rotational, run_rotational_batch_on, trace_rotational,
};
use crate::inertia::{PrincipalFrame, SpinAxisKind, principal_frame, spin_axis_kind, thesis_code_frame};
use crate::random::{retry_rng, run_rng};
use crate::stats::{Level, Summary};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;
use std::ops::Range;

/// Largest share of non-physical mass-property draws a study may reject (a verdict row).
// NOTE: 0.1 %: cutting 0.1 % from one tail of a normal moves its 99.7 % quantile from
// 2.75 σ to 2.65 σ (0.1 σ, the worst case); 1 % would move it 0.52 σ, and the rejected
// draws are the near-degenerate tensors κ's tail comes from. The thesis' and the
// example's studies reject none. docs/balancing.md, "Monte Carlo draws".
pub const MAX_REJECTED_SHARE: f64 = 0.001;

/// Largest quaternion norm drift of a study whose angles count (a verdict row).
// NOTE: 1 %: the attitude integration has failed, not merely lost digits. RK4's drift
// over N steps is about N (ωh/2)⁶/144: with dt_s = 1 ms and 5 s it is ~5e-4 at 50 Hz
// (valid, warned) and ~0.03 at 100 Hz; every shipped scenario drifts 2–3.5e-12.
pub const MAX_QUAT_NORM_DRIFT: f64 = 1e-2;

/// One run's outcome, keyed by its index so parallel order does not matter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunRecord {
    /// Run index within the study.
    pub index: u64,
    /// κ_max (deg).
    pub kappa_max_deg: f64,
    /// β_max (deg).
    pub beta_max_deg: f64,
    /// Quaternion norm drift over the run.
    pub quat_norm_drift: f64,
    /// Rejected (non-physical) mass-property draws.
    pub rejections: u32,
    /// The drawn body spun about a non-major principal axis.
    pub non_major_axis: bool,
}

impl RunRecord {
    /// The record of run `index` from its (κ_max, β_max, drift) and its inputs: a run
    /// without a physical mass-property draw has NaN angles, so it is counted as
    /// non-finite and fails the verdict rather than passing on the mean tensor.
    fn new(index: u64, (kappa, beta, drift): (f64, f64, f64), inputs: &RunInputs, frame: &PrincipalFrame) -> Self {
        let angle = |v: f64| if inputs.mass_drawn { v } else { f64::NAN };
        Self {
            index,
            kappa_max_deg: angle(kappa),
            beta_max_deg: angle(beta),
            quat_norm_drift: drift,
            rejections: inputs.rejections,
            non_major_axis: spin_axis_kind(frame) != SpinAxisKind::Major,
        }
    }
}

/// A study definition: how to draw a run and how to propagate it.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// Dispersion model.
    pub dispersion: DispersionModel,
    /// Propagation settings.
    pub settings: RunSettings,
    /// State model.
    pub model: ModelKind,
    /// B-field direction in I.
    pub b_field_i: Vector3<f64>,
    /// Axis β is measured to.
    pub beta_axis: BetaAxis,
    /// Initial-attitude construction.
    pub attitude_init: AttitudeInit,
}

impl Study {
    /// The study a scenario defines (thesis dispersion model).
    pub fn from_scenario(s: &Scenario) -> Self {
        Self {
            dispersion: DispersionModel::from_scenario(s),
            settings: RunSettings {
                t_final_s: s.simulation.t_final_s,
                dt_s: s.simulation.dt_s,
                method: s.simulation.integrator,
            },
            model: s.simulation.model,
            b_field_i: Vector3::from(s.ejection.b_field_i).normalize(),
            beta_axis: s.ejection.beta_axis,
            attitude_init: s.ejection.attitude_init,
        }
    }

    /// Draws the inputs of run `index`.
    pub fn inputs(&self, seed: u64, index: u64) -> RunInputs {
        self.dispersion
            .draw(&mut run_rng(seed, index), &mut retry_rng(seed, index))
    }

    fn frame(&self, inputs: &RunInputs) -> PrincipalFrame {
        let pf = Self::proper_frame(inputs);
        match self.attitude_init {
            AttitudeInit::Composed => pf,
            AttitudeInit::ThesisCode => thesis_code_frame(&pf),
        }
    }

    fn state13(&self, inputs: &RunInputs, pf: &PrincipalFrame) -> [f64; 13] {
        match self.attitude_init {
            AttitudeInit::Composed => inputs.init.state13(pf),
            AttitudeInit::ThesisCode => inputs.init.state13_thesis_code(pf),
        }
    }

    fn state7(&self, inputs: &RunInputs, pf: &PrincipalFrame) -> [f64; 7] {
        let s = self.state13(inputs, pf);
        [s[6], s[7], s[8], s[9], s[10], s[11], s[12]]
    }

    fn proper_frame(inputs: &RunInputs) -> PrincipalFrame {
        // NOTE: a drawn tensor is physical by construction (thesis model: small
        // relative errors of a valid tensor; measured model: rejection), so the
        // eigen-solve cannot fail on finite input; NaN input yields the identity frame
        // and a NaN result, which the statistics then report.
        principal_frame(&inputs.tensor_g_kg_m2).unwrap_or(PrincipalFrame {
            moments_kg_m2: Vector3::repeat(f64::NAN),
            c: nalgebra::Matrix3::identity(),
        })
    }

    /// Propagates run `index` and returns its figures of merit.
    pub fn run_one(&self, seed: u64, index: u64) -> RunRecord {
        let inputs = self.inputs(seed, index);
        let pf = self.frame(&inputs);
        let probe = AngleProbe::new(&pf, self.b_field_i, self.beta_axis);
        let i = [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z];
        let r: RunResult = match self.model {
            ModelKind::Rotational => run_rotational(
                &RotationalModel::new(i, ZeroMoment),
                &probe,
                self.state7(&inputs, &pf),
                &self.settings,
            ),
            ModelKind::Full => run_full(
                &FullModel::new(inputs.mass_kg, i, MU_EARTH_M3_S2, ZeroMoment),
                &probe,
                self.state13(&inputs, &pf),
                &self.settings,
            ),
        };
        RunRecord::new(
            index,
            (r.kappa_max_deg, r.beta_max_deg, r.quat_norm_drift),
            &inputs,
            &pf,
        )
    }

    /// Whether runs can take the batched RK4 hot loop (rotational, RK4, no moment).
    fn batchable(&self) -> bool {
        self.model == ModelKind::Rotational && self.settings.method == crate::dynamics::integrator::Method::Rk4
    }

    /// Propagates runs `first..first + n` (1 ≤ n ≤ L) side by side on `kernel`
    /// (bit-identical to calling [`Study::run_one`] on each).
    ///
    /// NOTE: a short batch (the end of a range) is padded with copies of its last run
    /// and the copies are dropped: one batch costs less than n scalar runs, and lanes
    /// are independent, so padding cannot change a result.
    fn run_batch<const L: usize, const SKIP: bool>(
        &self,
        kernel: Kernel,
        seed: u64,
        first: u64,
        n: usize,
    ) -> [RunRecord; L] {
        let index = |l: usize| first + l.min(n - 1) as u64;
        let inputs: [RunInputs; L] = std::array::from_fn(|l| self.inputs(seed, index(l)));
        let frames: [PrincipalFrame; L] = std::array::from_fn(|l| self.frame(&inputs[l]));
        let probes: [AngleProbe; L] =
            std::array::from_fn(|l| AngleProbe::new(&frames[l], self.b_field_i, self.beta_axis));
        let moments: [[f64; 3]; L] = std::array::from_fn(|l| {
            let m = frames[l].moments_kg_m2;
            [m.x, m.y, m.z]
        });
        let y0: [[f64; 7]; L] = std::array::from_fn(|l| self.state7(&inputs[l], &frames[l]));
        let r = run_rotational_batch_on::<L, SKIP>(
            kernel,
            moments,
            probes,
            y0,
            self.settings.t_final_s,
            self.settings.dt_s,
        );
        std::array::from_fn(|l| {
            let o = &r[l];
            RunRecord::new(
                index(l),
                (o.kappa_max_deg, o.beta_max_deg, o.quat_norm_drift),
                &inputs[l],
                &frames[l],
            )
        })
    }

    /// Appends the records of `range` to `out`, in batches of `L` runs on `kernel`
    /// (`SKIP`: the sampling variant of [`run_rotational_batch_on`]).
    fn run_batches<const L: usize, const SKIP: bool>(
        &self,
        kernel: Kernel,
        seed: u64,
        range: Range<u64>,
        out: &mut Vec<RunRecord>,
    ) {
        let mut i = range.start;
        while i < range.end {
            let n = (range.end - i).min(L as u64) as usize;
            out.extend_from_slice(&self.run_batch::<L, SKIP>(kernel, seed, i, n)[..n]);
            i += n as u64;
        }
    }

    /// Runs `range` in parallel (rayon's current pool) on the process-wide kernel path
    /// ([`kernel::selected`]), calling `progress(k)` after each chunk of k runs.
    /// Records come back in index order.
    pub fn run_range(&self, seed: u64, range: Range<u64>, progress: &(dyn Fn(u64) + Sync)) -> Vec<RunRecord> {
        self.run_range_on(kernel::selected(), seed, range, progress)
    }

    /// [`Study::run_range`] on a given kernel path (bit-identical on every path; a
    /// path the CPU lacks falls back to the baseline).
    pub fn run_range_on(
        &self,
        kernel: Kernel,
        seed: u64,
        range: Range<u64>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Vec<RunRecord> {
        // NOTE: chunks of 64 runs (milliseconds of work) keep progress reporting and rayon's
        // scheduling overhead negligible without starving the second core; 64 is a
        // multiple of every path's lane count.
        const CHUNK: u64 = 64;
        let kernel = if kernel.supported() { kernel } else { Kernel::Baseline };
        let starts: Vec<u64> = range.clone().step_by(CHUNK as usize).collect();
        let chunks: Vec<Vec<RunRecord>> = starts
            .par_iter()
            .map(|&s| {
                let e = (s + CHUNK).min(range.end);
                let mut v: Vec<RunRecord> = Vec::with_capacity((e - s) as usize);
                if self.batchable() {
                    // NOTE: lane counts and the κ/β sampling variant per path are
                    // measured choices (crate::dynamics::kernel, docs/performance.md).
                    match kernel {
                        Kernel::Avx512 => self.run_batches::<AVX512_LANES, false>(kernel, seed, s..e, &mut v),
                        Kernel::Avx2 => self.run_batches::<AVX2_LANES, false>(kernel, seed, s..e, &mut v),
                        Kernel::Baseline => self.run_batches::<BASELINE_LANES, true>(kernel, seed, s..e, &mut v),
                    }
                } else {
                    v.extend((s..e).map(|i| self.run_one(seed, i)));
                }
                progress(e - s);
                v
            })
            .collect();
        chunks.into_iter().flatten().collect()
    }

    /// The κ(t), β(t) history of run `index` (rotational model), every `every` samples.
    pub fn trace(&self, seed: u64, index: u64, every: usize) -> Vec<TraceSample> {
        let inputs = self.inputs(seed, index);
        let pf = self.frame(&inputs);
        let probe = AngleProbe::new(&pf, self.b_field_i, self.beta_axis);
        let i = [pf.moments_kg_m2.x, pf.moments_kg_m2.y, pf.moments_kg_m2.z];
        trace_rotational(
            &RotationalModel::new(i, ZeroMoment),
            &probe,
            self.state7(&inputs, &pf),
            &self.settings,
            every,
        )
    }

    /// Run-steps per run (for throughput figures).
    pub fn steps_per_run(&self) -> u64 {
        crate::dynamics::integrator::step_count(0.0, self.settings.t_final_s, self.settings.dt_s) as u64
    }
}

/// A study's outcome with only κ_max and β_max kept per run; everything else is
/// reduced as the runs stream by.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRuns {
    /// Index of the first run.
    pub first: u64,
    /// (κ_max, β_max) per run, degrees, in run order.
    pub kappa_beta_deg: Vec<(f64, f64)>,
    /// Total rejected mass-property draws.
    pub rejections: u64,
    /// Runs whose drawn body spun about a non-major axis.
    pub non_major_axis_runs: u64,
    /// Largest quaternion norm drift.
    pub max_quat_norm_drift: f64,
}

impl Study {
    /// Runs `range` in blocks of 16 384 runs (parallel inside each block), keeping
    /// only (κ_max, β_max) per run: memory is 16 bytes per run plus one block.
    pub fn run_streamed(&self, seed: u64, range: Range<u64>, progress: &(dyn Fn(u64) + Sync)) -> StudyRuns {
        // NOTE: 16 384 runs × 40-byte records = 0.6 MB per block: small next to the
        // 16 bytes/run kept, large enough that rayon's per-block start-up is noise.
        const BLOCK: u64 = 16_384;
        let mut out = StudyRuns {
            first: range.start,
            kappa_beta_deg: Vec::with_capacity((range.end - range.start) as usize),
            rejections: 0,
            non_major_axis_runs: 0,
            max_quat_norm_drift: 0.0,
        };
        let mut s = range.start;
        while s < range.end {
            let e = (s + BLOCK).min(range.end);
            for r in self.run_range(seed, s..e, progress) {
                out.kappa_beta_deg.push((r.kappa_max_deg, r.beta_max_deg));
                out.rejections += r.rejections as u64;
                out.non_major_axis_runs += r.non_major_axis as u64;
                out.max_quat_norm_drift = out.max_quat_norm_drift.max(r.quat_norm_drift);
            }
            s = e;
        }
        out
    }
}

/// Statistics of a study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyStats {
    /// Number of runs.
    pub runs: u64,
    /// κ_max statistics (deg).
    pub coning_deg: Summary,
    /// β_max statistics (deg).
    pub b_field_deg: Summary,
    /// Total rejected mass-property draws.
    pub rejections: u64,
    /// Runs whose drawn body spun about a non-major axis.
    pub non_major_axis_runs: u64,
    /// Largest quaternion norm drift of any run.
    pub max_quat_norm_drift: f64,
    /// Runs whose κ or β came out NaN (counted, excluded from the statistics).
    pub non_finite_runs: u64,
}

impl StudyStats {
    /// Statistics of a set of run records (any order).
    pub fn from_records(records: &[RunRecord]) -> Self {
        Self::from_runs(&StudyRuns {
            first: 0,
            kappa_beta_deg: records.iter().map(|r| (r.kappa_max_deg, r.beta_max_deg)).collect(),
            rejections: records.iter().map(|r| r.rejections as u64).sum(),
            non_major_axis_runs: records.iter().filter(|r| r.non_major_axis).count() as u64,
            max_quat_norm_drift: records.iter().map(|r| r.quat_norm_drift).fold(0.0, f64::max),
        })
    }

    /// Statistics of a streamed study.
    pub fn from_runs(runs: &StudyRuns) -> Self {
        let finite = |(k, b): &&(f64, f64)| k.is_finite() && b.is_finite();
        let k: Vec<f64> = runs.kappa_beta_deg.iter().filter(finite).map(|v| v.0).collect();
        let nf = k.len();
        let coning_deg = Summary::from_values(&k);
        drop(k);
        let b: Vec<f64> = runs.kappa_beta_deg.iter().filter(finite).map(|v| v.1).collect();
        Self {
            runs: runs.kappa_beta_deg.len() as u64,
            coning_deg,
            b_field_deg: Summary::from_values(&b),
            rejections: runs.rejections,
            non_major_axis_runs: runs.non_major_axis_runs,
            max_quat_norm_drift: runs.max_quat_norm_drift,
            non_finite_runs: (runs.kappa_beta_deg.len() - nf) as u64,
        }
    }

    /// The share of all mass-property draws that were non-physical and rejected:
    /// rejections / (runs + rejections) (each run keeps one draw).
    pub fn rejected_share(&self) -> f64 {
        let all = self.runs + self.rejections;
        if all == 0 {
            0.0
        } else {
            self.rejections as f64 / all as f64
        }
    }

    /// What a reader of these statistics must be told: non-major-axis runs, rejected
    /// draws, non-finite runs, quaternion drift, and a percentile the run count cannot
    /// bound. Every command that runs a study shows these.
    pub fn warnings(&self, runs: u64, level: Level) -> Vec<String> {
        let mut w = Vec::new();
        if self.non_major_axis_runs > 0 {
            w.push(format!(
                "{} of {} runs spin about a non-major principal axis (Izz is not the largest moment): \
                 a minor-axis spinner is unstable with energy dissipation, an intermediate-axis spinner always",
                self.non_major_axis_runs, runs
            ));
        }
        if self.rejections > 0 {
            let (share, limit) = (100.0 * self.rejected_share(), 100.0 * MAX_REJECTED_SHARE);
            w.push(if share > limit {
                format!(
                    "too many non-physical mass-property draws: {} rejected, {share:.3} % of all draws (the verdict fails above {limit} %): the mass-property covariance reaches tensors no body can have, so the study cannot sample it — check the input uncertainties",
                    self.rejections
                )
            } else {
                format!(
                    "{} non-physical mass-property draws were rejected ({share:.3} % of all draws, within the {limit} % the verdict allows)",
                    self.rejections
                )
            });
        }
        if self.non_finite_runs > 0 {
            w.push(format!(
                "{} of {} runs produced non-finite angles: they are excluded from the statistics and the verdict fails",
                self.non_finite_runs, runs
            ));
        }
        // NOTE: a warning from 1e-6, six orders above the shipped scenarios' 2–3.5e-12
        // (the angles have lost digits: reduce dt); the verdict fails from
        // `MAX_QUAT_NORM_DRIFT`, where the integration has failed.
        let drift = self.max_quat_norm_drift;
        if drift > MAX_QUAT_NORM_DRIFT || drift.is_nan() {
            w.push(format!(
                "quaternion norm drift up to {drift:.2e}: the attitude integration failed and the verdict fails; reduce dt"
            ));
        } else if drift > 1e-6 {
            w.push(format!("quaternion norm drift up to {drift:.2e}: reduce dt"));
        }
        // An angle is at most 180°: a log-normal point beyond it is the fit's tail, not a
        // coning or pointing angle any run can have.
        for (name, stat) in [("κ", &self.coning_deg), ("β", &self.b_field_deg)] {
            let v = stat.at(level);
            if level.is_lognormal() && v > 180.0 {
                w.push(format!(
                    "{name} at {} = {v:.0}° is beyond 180°: the runs are not log-normal (largest run {:.0}°), so the fit's tail says nothing; read an empirical level",
                    level.label(),
                    stat.max
                ));
            }
        }
        // NOTE: an empirical 99.7 % needs ≥ ~2000 runs for its order statistic to have
        // a two-sided confidence interval.
        if runs < 2000 && matches!(level, Level::P997) {
            w.push(format!(
                "{runs} runs cannot bound an empirical 99.7 % percentile; use ≥ 2000 runs or a log-normal level"
            ));
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn scenario(extra: &str) -> Scenario {
        Scenario::from_toml(
            &format!(
                "[body]\nconvention = \"thesis\"\nixx = 0.010601\niyy = 0.010601\nizz = 0.013255\nixy = -1.3e-5\nixz = 2.6e-5\niyz = -5.5e-5\n{extra}"
            ),
            Path::new("t.toml"),
        )
        .unwrap()
    }

    /// A log-normal point beyond 180° is named (no angle can be there); the empirical
    /// level of the same runs is not.
    #[test]
    fn a_lognormal_angle_beyond_180_degrees_is_named() {
        let records: Vec<RunRecord> = [1.0, 2.0, 5.0, 10.0, 50.0, 100.0, 170.0]
            .iter()
            .cycle()
            .take(70)
            .enumerate()
            .map(|(i, &k)| RunRecord {
                index: i as u64,
                kappa_max_deg: k,
                beta_max_deg: 10.0,
                quat_norm_drift: 0.0,
                rejections: 0,
                non_major_axis: false,
            })
            .collect();
        let stats = StudyStats::from_records(&records);
        let w = stats.warnings(70, Level::P997Lognormal);
        assert!(
            w.iter().any(|w| w.starts_with("κ at 99.7 % (log-normal) = ")
                && w.contains("is beyond 180°: the runs are not log-normal (largest run 170°)")),
            "{w:?}"
        );
        assert!(!w.iter().any(|w| w.starts_with("β")), "{w:?}");
        assert!(!stats.warnings(70, Level::P95).iter().any(|w| w.contains("180°")));
    }

    #[test]
    fn results_are_identical_across_thread_counts_and_pieces() {
        let st = Study::from_scenario(&scenario("[simulation]\nt_final_s = 0.5\n"));
        let whole = st.run_range(9, 0..200, &|_| {});
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| st.run_range(9, 0..200, &|_| {}));
        let mut pieces = st.run_range(9, 0..77, &|_| {});
        pieces.extend(st.run_range(9, 77..200, &|_| {}));
        assert_eq!(whole, one);
        assert_eq!(whole, pieces);
        assert!(whole.iter().enumerate().all(|(k, r)| r.index == k as u64));
        // The batched hot loop equals the scalar path for every run.
        for r in whole.iter().take(12) {
            assert_eq!(*r, st.run_one(9, r.index));
        }
    }

    /// Every kernel path the CPU supports gives the scalar path's records bit for bit,
    /// including the padded short batches at the ends of odd ranges.
    #[test]
    fn every_kernel_path_gives_identical_records() {
        let st = Study::from_scenario(&scenario("[simulation]\nt_final_s = 0.3\n"));
        let scalar: Vec<RunRecord> = (3..150).map(|i| st.run_one(5, i)).collect();
        let bits = |v: &[RunRecord]| -> Vec<[u64; 3]> {
            v.iter()
                .map(|r| {
                    [
                        r.kappa_max_deg.to_bits(),
                        r.beta_max_deg.to_bits(),
                        r.quat_norm_drift.to_bits(),
                    ]
                })
                .collect()
        };
        for k in Kernel::ALL {
            if !k.supported() {
                println!("skipped: CPU lacks {}", k.missing_features().join("+"));
                continue;
            }
            let mut pieces = st.run_range_on(k, 5, 3..70, &|_| {});
            pieces.extend(st.run_range_on(k, 5, 70..150, &|_| {}));
            assert_eq!(pieces, scalar, "{k}");
            assert_eq!(bits(&pieces), bits(&scalar), "{k}");
        }
    }

    #[test]
    fn streamed_study_equals_records() {
        let st = Study::from_scenario(&scenario("[simulation]\nt_final_s = 0.2\n"));
        let rec = st.run_range(3, 5..300, &|_| {});
        let runs = st.run_streamed(3, 5..300, &|_| {});
        assert_eq!(StudyStats::from_records(&rec), StudyStats::from_runs(&runs));
        assert_eq!(runs.kappa_beta_deg[0], (rec[0].kappa_max_deg, rec[0].beta_max_deg));
    }

    #[test]
    fn isolation_pointing_is_deterministic_coning_of_cad_tensor() {
        let st = Study::from_scenario(&scenario(
            "[dispersion.mass_properties]\nenabled = false\n[dispersion.rates]\nenabled = false\n",
        ));
        let s = StudyStats::from_records(&st.run_range(1, 0..20, &|_| {}));
        assert!(s.coning_deg.std < 1e-9, "{}", s.coning_deg.std);
        assert!((s.coning_deg.mean - 2.37).abs() < 0.02, "{}", s.coning_deg.mean);
    }

    #[test]
    fn full_and_rotational_models_agree_on_a_dispersed_run() {
        let rot = Study::from_scenario(&scenario("[simulation]\nt_final_s = 1.0\n"));
        let full = Study::from_scenario(&scenario("[simulation]\nt_final_s = 1.0\nmodel = \"full\"\n"));
        for i in 0..5 {
            let (a, b) = (rot.run_one(4, i), full.run_one(4, i));
            assert!((a.kappa_max_deg - b.kappa_max_deg).abs() < 1e-10);
            assert!((a.beta_max_deg - b.beta_max_deg).abs() < 1e-10);
        }
    }
}
