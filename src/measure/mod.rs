//! Measurement: a torsion-pendulum session → the tensor about the CoM with covariance.
//!
//! The pipeline, in reading order (`docs/measurement.md`):
//!
//! | module | concept |
//! |---|---|
//! | [`session`] | session files (TOML + periods CSV) and their checks |
//! | [`template`] | a blank session for a new payload |
//! | [`log`] | the periods CSV during entry: lock, crash-safe appends, audit rows |
//! | [`entry`] | guided entry: prompts, per-reading checks, undo and correct |
//! | [`pendulum`] | period sets: statistics, outliers, timestamp fits |
//! | [`com`] | centre of mass from load cells |
//! | [`prior`] | CAD prior: fusion with the measurement, E_n |
//! | [`design`] | orientation planner: A-optimal axes and repeats |
//! | [`physical`] | uncertainty-aware physical consistency (triangle inequality) |
//! | [`tilt`] | axis alignment: the tilt inputs of each orientation |
//! | [`determined`] | what a set of orientations determines (partial measurements) |
//! | [`consistency`] | the χ² of redundant orientations against their own covariance |
//! | [`tensor`] | periods → tensor about the CoM, principal axes, budget, plan |
//! | [`view`] | the `measure --json` document as typed views |
//! | [`synth`] | synthetic sessions with known truth (tests, coverage study) |

pub mod com;
pub mod consistency;
pub mod design;
pub mod determined;
pub mod entry;
pub mod log;
pub mod pendulum;
pub mod physical;
pub mod prior;
pub mod session;
pub mod synth;
pub mod tables;
pub mod template;
pub mod tensor;
pub mod tilt;
pub mod view;

pub use tensor::*;
pub use view::{DesignView, MeasurementView, PlanView, measurement_json};
