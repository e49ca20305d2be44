//! The one integration-test binary (`autotests = false`): CLI end to end on the
//! `data/` fixtures, bad inputs for their exact messages, determinism.

mod util;

mod balance;
mod capture;
mod enter;
mod errors;
mod faults;
mod fuzz;
mod hostile;
mod lab;
mod lab_places;
mod layering;
mod measure;
mod metrology;
mod plan;
mod plan_design;
mod prior;
mod report;
mod robustness;
mod simulate;
mod validate;
mod verdict;
mod verify;
