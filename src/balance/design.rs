//! Balance design, re-exported from its parts (docs/balancing.md): the problem and its
//! exact evaluation ([`super::problem`]), the continuous optimum by sequential QP
//! ([`super::sqp`]), the exact discrete search ([`super::search`], bounds in
//! its `bounds`) and the trim after re-measurement ([`super::trim`]).

pub use super::problem::{
    Configuration, Continuous, DesignError, HoleOption, Problem, meets_targets, ratio_margins, residuals,
};
pub use super::search::{FrontPoint, Limit, SearchStats};
