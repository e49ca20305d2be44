//! The check stage: every balance candidate, the unbalanced payload and the
//! measurement floor through the Monte Carlo ejection study with the measured
//! dispersion ([`study`]), judged against the requirements by the one verdict
//! ([`verdict`]); the balance workflow that runs design then check and ranks the
//! candidates ([`workflow`]); and the typed views of `balance --json` ([`view`]) and
//! `simulate --json` ([`simulation`]).

pub mod simulation;
pub mod study;
pub mod verdict;
pub mod view;
pub mod wording;
pub mod workflow;

pub use simulation::{SimulationView, StudyRun};
