//! Monte Carlo coning studies (thesis §4.3, §5): scenario → dispersion → runs →
//! statistics, each a separate stage.

pub mod dispersion;
pub mod scenario;
pub mod study;

pub use dispersion::{DispersionModel, MassModel, MeasuredMassProperties, RunInputs, ThesisMassProperties};
pub use scenario::{Scenario, ScenarioError};
pub use study::{RunRecord, Study, StudyRuns, StudyStats, run_rng};
