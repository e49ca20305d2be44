//! Review and sign-off: prepared, checked, approved.

use super::{Ctx, section};
use crate::report::render::{Block, Section};

pub fn signoff(c: &Ctx, date: &str) -> Section {
    let mut s = section("signoff");
    s.blocks = vec![
        Block::Para(format!(
            "Report generated {date} by spinbal {} for {}. Prepared: the engineer who ran the analysis on the \
             inputs listed in the provenance; checked: an independent engineer who verified the inputs, the installation \
             sheet and the results; approved: for the review board.",
            super::provenance::BUILD_ID_SHORT,
            super::payload(c.d)
        )),
        Block::SignOff(vec!["Prepared by", "Checked by", "Approved by"]),
    ];
    s
}
