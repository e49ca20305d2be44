//! A simulated light-gate timer: a damped torsion pendulum whose flag crosses a gate at
//! its rest position, streamed as `vernier2` on the master side of a pseudo-terminal
//! (`spinbal capture --simulate`, the tests, docs/technician-guide.md "Capture from the
//! light gate"). Each edge carries Gaussian timer jitter and the stream's 1 µs
//! rounding; now and then the gate misses a pass (both edges).

use super::format::{Gate, GateEvent};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use std::f64::consts::PI;
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The simulated pendulum and timer.
#[derive(Debug, Clone, PartialEq)]
pub struct Pendulum {
    /// Undamped period T₀ (s).
    pub period_s: f64,
    /// Damping ratio ζ.
    pub damping_ratio: f64,
    /// Starting amplitude, in flag half-widths (the flag's half-width is 1).
    pub amplitude: f64,
    /// Time of the first zero crossing after the timer's zero (s).
    pub start_s: f64,
    /// Standard deviation of the timer's jitter on each edge (s).
    pub jitter_s: f64,
    /// Probability that the gate misses a pass.
    pub miss_probability: f64,
}

impl Pendulum {
    /// A pendulum of undamped period `period_s` with the defaults below.
    // NOTE: ζ = 5e-4 (Q ≈ 1000, a steel wire or flexure), an amplitude of 8 flag
    // half-widths (a 3 mm flag at 100 mm, ±7°), a 20 µs timer (an Arduino's micros()
    // and the gate's rise time) and a miss in 1 of ~300 passes.
    pub fn new(period_s: f64) -> Self {
        Self {
            period_s,
            damping_ratio: 5e-4,
            amplitude: 8.0,
            start_s: 0.4,
            jitter_s: 2e-5,
            miss_probability: 0.003,
        }
    }

    /// The damped period T_d = T₀/√(1 − ζ²) (s), what the crossings show.
    pub fn damped_period_s(&self) -> f64 {
        self.period_s / (1.0 - self.damping_ratio * self.damping_ratio).sqrt()
    }

    /// The angle at time `t` (flag half-widths): A e^{−ζω₀t'} sin(ω_d t'), t' = t − start.
    fn angle(&self, t_s: f64) -> f64 {
        let w0 = 2.0 * PI / self.period_s;
        let wd = 2.0 * PI / self.damped_period_s();
        let tp = t_s - self.start_s;
        self.amplitude * (-self.damping_ratio * w0 * tp).exp() * (wd * tp).sin()
    }

    /// The edges of the n-th pass (blocked, unblocked): where |θ| = 1 on either side
    /// of the zero crossing n·T_d/2, by bisection within a quarter period; `None` once
    /// the amplitude has decayed below the flag.
    fn edges(&self, n: u64) -> Option<(f64, f64)> {
        let td = self.damped_period_s();
        let zero = self.start_s + n as f64 * td / 2.0;
        let q = td / 4.0;
        if self.angle(zero + q).abs() <= 1.0 || self.angle(zero - q).abs() <= 1.0 {
            return None;
        }
        let solve = |lo: f64, hi: f64| {
            // |θ| − 1 changes sign once between the zero crossing and the turning point.
            let (mut a, mut b) = (lo, hi);
            let fa = self.angle(a).abs() - 1.0;
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if (self.angle(m).abs() - 1.0).signum() == fa.signum() {
                    a = m;
                } else {
                    b = m;
                }
            }
            0.5 * (a + b)
        };
        Some((solve(zero - q, zero), solve(zero + q, zero)))
    }
}

/// The gate changes of `passes` passes (two per period) as the timer reports them:
/// jitter, missed passes and 1 µs rounding applied, lines numbered from 1.
pub fn gate_changes(p: &Pendulum, passes: u64, seed: u64) -> Vec<GateEvent> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut out = Vec::new();
    for n in 0..passes {
        let Some((a, b)) = p.edges(n) else { break };
        if rng.random::<f64>() < p.miss_probability {
            continue;
        }
        for (t, gate) in [(a, Gate::Blocked), (b, Gate::Unblocked)] {
            let z: f64 = rng.sample(StandardNormal);
            let t_s = ((t + p.jitter_s * z) * 1e6).round() / 1e6;
            out.push(GateEvent {
                t_s,
                gate,
                line: out.len() as u64 + 1,
            });
        }
    }
    out
}

/// The four header lines of a `vernier2` stream.
pub fn vernier2_header(title: &str) -> String {
    format!("Vernier Format 2\r\n{title}\r\nEvent\tState\tTime(offset)\r\n#\t(n\\a)\t(s)\r\n")
}

/// One `vernier2` gate-change line (0 = blocked), CRLF-terminated as the sketches print.
pub fn vernier2_line(event: u64, e: &GateEvent) -> String {
    let state = if e.gate == Gate::Blocked { 0 } else { 1 };
    format!("{event}\t{state}\t{:.6}\r\n", e.t_s)
}

/// How [`stream`] paces and ends the stream.
#[derive(Debug, Clone, Copy)]
pub struct Pace {
    /// Time runs this many times faster than the pendulum's.
    pub speed: f64,
    /// Stop after this many gate changes (then the writer is dropped: an unplug).
    pub max_events: Option<usize>,
}

/// Writes `events` as a `vernier2` stream to `w` in (accelerated) real time until
/// they run out, `pace.max_events`, `stop` or a write error. Returns events written.
pub fn stream(w: &mut impl Write, events: &[GateEvent], pace: Pace, stop: &AtomicBool) -> usize {
    if w.write_all(vernier2_header("spinbal simulated timer").as_bytes())
        .is_err()
    {
        return 0;
    }
    let start = Instant::now();
    let limit = pace.max_events.unwrap_or(usize::MAX).min(events.len());
    for (i, e) in events[..limit].iter().enumerate() {
        let due = Duration::from_secs_f64((e.t_s / pace.speed.max(1e-9)).max(0.0));
        while let Some(wait) = due.checked_sub(start.elapsed()) {
            if stop.load(Ordering::Relaxed) {
                return i;
            }
            std::thread::sleep(wait.min(Duration::from_millis(50)));
        }
        if stop.load(Ordering::Relaxed) || w.write_all(vernier2_line(i as u64 + 1, e).as_bytes()).is_err() {
            return i;
        }
        let _ = w.flush();
    }
    limit
}

/// A simulated timer on a pseudo-terminal: the device path to capture from, and the
/// thread writing to the master side.
pub struct SimulatedTimer {
    /// The slave device (e.g. `/dev/pts/7`).
    pub device: String,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<usize>>,
    // The slave side stays open here so that the master never sees a hangup before
    // the capture opens the device.
    _slave: serialport::TTYPort,
}

impl SimulatedTimer {
    /// Opens a pseudo-terminal pair and streams the pendulum's gate changes on it.
    pub fn start(p: &Pendulum, passes: u64, seed: u64, pace: Pace) -> std::io::Result<SimulatedTimer> {
        let (mut master, slave) = serialport::TTYPort::pair().map_err(std::io::Error::other)?;
        let device = serialport::SerialPort::name(&slave)
            .ok_or_else(|| std::io::Error::other("the pseudo-terminal has no device name"))?;
        // The stream's times are offsets from its first event, as the sketches print them.
        let mut events = gate_changes(p, passes, seed);
        let t0 = events.first().map_or(0.0, |e| e.t_s);
        events.iter_mut().for_each(|e| e.t_s -= t0);
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let n = stream(&mut master, &events, pace, &flag);
            // Leave time for the reader to drain the pseudo-terminal before the master
            // closes (closing it discards what is unread).
            std::thread::sleep(Duration::from_millis(300));
            n
        });
        Ok(SimulatedTimer {
            device,
            stop,
            thread: Some(thread),
            _slave: slave,
        })
    }
}

impl Drop for SimulatedTimer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
