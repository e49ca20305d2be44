//! Hole map: both correction planes with the recommended weights.

use super::{Ctx, section};
use crate::report::ReportError;
use crate::report::plot::hole_map_svg;
use crate::report::render::{Block, Section};

pub fn holes(c: &Ctx) -> Result<Section, ReportError> {
    let holes = crate::report::map_holes(c.d.hw, &c.best.config.weights);
    let svg = hole_map_svg("recommended installation (seen from +z, weights drawn by mass)", &holes)?;
    let mut s = section("holes");
    s.blocks = vec![Block::Figure {
        file: "hole_map.svg".into(),
        caption: format!(
            "Both correction planes to scale, each seen from +z; filled circles are the recommended weights, \
             labelled with hole and part; empty holes are labelled inside the ring. The arrow marks 0° and the \
             arc the sense of the clock angle. {}",
            crate::balance::sheet::CLOCK_CONVENTION
        ),
        svg,
    }];
    Ok(s)
}
