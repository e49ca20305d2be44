//! The dynamics engine: 6-DOF equations of motion, Runge–Kutta integrators and the
//! analytic two-body truth used to validate them (`docs/conventions.md`,
//! `docs/validation.md`).
//!
//! | module | concept |
//! |---|---|
//! | [`eom`] | 13-state equations of motion (thesis Eqs 4.1–4.13), ICs, κ and β probes |
//! | [`integrator`] | Runge–Kutta methods as Butcher tables |
//! | [`kernel`] | run-time choice of the batched kernel's instruction set (AVX-512, AVX2, baseline) |
//! | [`kepler`] | analytic two-body orbit (validation truth) |

pub mod eom;
pub mod integrator;
pub mod kepler;
pub mod kernel;

pub use eom::*;
