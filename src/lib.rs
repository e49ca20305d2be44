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
//! The folders follow the pipeline, measure → balance → check → report
//! (`docs/architecture.md`):
//!
//! | module | concept |
//! |---|---|
//! | [`measure`] | session files, pendulum sets, CoM, GUM/MC propagation → tensor about the CoM |
//! | [`mass_properties`] | the type that flows through: mass, CoM, tensor and their covariance |
//! | [`inertia`] | tensors, POI convention, principal frame |
//! | [`balance`] | hardware, exact update, clarabel QP, discrete design, trim, MC check |
//! | [`montecarlo`] | scenarios, dispersion, runs, study statistics |
//! | [`dynamics`] | 6-DOF equations of motion, integrators, Kepler truth |
//! | [`report`] | the report document and its SVG plots |
//! | [`stats`] | log-normal fit, percentiles, confidence intervals |
//! | [`units`] | hints naming the unit (mm, cm, g) an implausible value fits |
//! | [`io`] | BOM-tolerant reading, editor line numbers, atomic writing, input guards |
//! | [`error`] | the file, line and key an error names |
//! | [`lab`] | the lab database: sessions, calibrations, payload lineage, control charts |
//! | [`date`] | calendar dates of sessions and certificates |
//! | [`verdict`] | the one verdict: every requirement row, pass or fail |
//! | [`validation`] | the thesis verification cases |
//!

pub mod balance;
pub mod capture;
pub mod check;
pub mod date;
pub mod dynamics;
pub mod error;
pub mod format;
pub mod inertia;
pub mod io;
pub mod lab;
pub mod mass_properties;
pub mod measure;
pub mod montecarlo;
pub mod propagation;
pub mod random;
pub mod report;
pub mod stats;
pub mod units;
pub mod validation;
pub mod verify;
