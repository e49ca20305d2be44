//! Balance design (thesis §4.3.1, §5.2; docs/balancing.md): payload hardware, the exact
//! mass-property update, the QP (the only module that talks to clarabel), the
//! continuous and discrete design, uncertainty-aware prediction and the Monte Carlo
//! check.

pub mod design;
#[cfg(test)]
mod fixtures;
pub mod hardware;
pub mod installed;
pub mod predict;
pub mod problem;
pub mod qp;
pub mod residuals;
pub mod search;
pub mod sheet;
mod sqp;
mod trim;
pub mod update;
mod validate;

pub use design::{Configuration, Continuous, DesignError, FrontPoint, Problem, SearchStats};
pub use hardware::{Hardware, Hole, Part, Targets};
pub use update::MassProperties;
