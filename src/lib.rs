//! # spinbal
//!
//! Mass-properties balancing for small spin-stabilised payloads: from torsion-pendulum
//! periods to an inertia tensor with honest uncertainty, to a balance-weight
//! installation plan, checked by a Monte Carlo 6-DOF ejection simulation.
//!
//! The physics follows W. Nelson's 2013 thesis on the ejection dynamics of the ASSP
//! sounding-rocket secondary payload; `docs/conventions.md` lists the frames, units,
//! sign conventions and every place the tool deliberately differs from the thesis'
//! MATLAB code.
//!
//! Modules are named after physical concepts:
//!
//! | module | concept |
//! |---|---|
//! | [`inertia`] | tensors, POI convention, principal frame |
//! | [`integrator`] | Runge–Kutta methods as Butcher tables |
//! | [`dynamics`] | 6-DOF equations of motion, initial conditions, κ and β |
//! | [`kepler`] | analytic two-body orbit (validation truth) |
//! | [`stats`] | log-normal fit, percentiles, confidence intervals |
//! | [`pendulum`] | torsion-pendulum periods, set statistics, outliers, timestamp fits |
//! | [`session`] | measurement-session files and their checks |
//! | [`com`] | centre of mass from load cells |
//! | [`uncertainty`] | GUM linear and Monte Carlo propagation |
//! | [`measure`] | periods → tensor about the CoM with covariance |
//! | [`synth`] | synthetic sessions with known truth (tests, coverage study) |
//! | [`balance`] | hardware, exact update, clarabel QP, discrete design, MC check |
//! | [`montecarlo`] | scenarios, dispersion, runs, study statistics |
//! | [`plot`] | SVG histograms, traces, hole maps |
//! | [`io`] | BOM-tolerant reading, atomic writing |
//! | [`validation`] | the thesis verification cases |

pub mod balance;
pub mod com;
pub mod dynamics;
pub mod inertia;
pub mod integrator;
pub mod io;
pub mod kepler;
pub mod measure;
pub mod montecarlo;
pub mod pendulum;
pub mod plot;
pub mod report;
pub mod session;
pub mod stats;
pub mod synth;
pub mod uncertainty;
pub mod validation;
