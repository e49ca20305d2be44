//! One function per report section, each building its [`Section`] from the typed
//! results (`docs/engineer-guide.md` §3 describes what each shows).

pub mod design;
pub mod evidence;
mod holes;
mod measurement;
pub(crate) mod provenance;
mod signoff;
mod summary;
pub mod verification;

pub use design::design;
pub use evidence::evidence;
pub use holes::holes;
pub use measurement::{measurement, readings_appendix, readings_plots};
pub use provenance::{BUILD_ID, BUILD_ID_SHORT, Input, inputs, provenance, sha256_file};
pub use signoff::signoff;
pub use summary::summary;
pub use verification::verification;

use super::ReportData;
use super::render::Section;
use crate::check::workflow::Candidate;
use crate::stats::Level;

/// What every section reads: the report's data, the recommended candidate and the
/// requirement level.
pub struct Ctx<'a> {
    pub d: &'a ReportData<'a>,
    pub best: &'a Candidate,
    pub level: Level,
}

/// (id, title) of every section, in order.
pub const SECTIONS: [(&str, &str); 9] = [
    ("summary", "Summary verdict"),
    ("verification", "Verification of the installation"),
    ("measurement", "Measurement"),
    ("design", "Balance design"),
    ("evidence", "Monte Carlo evidence"),
    ("holes", "Hole map"),
    ("provenance", "Provenance"),
    ("signoff", "Review and sign-off"),
    ("readings", "Appendix: period readings"),
];

/// The title of section `id` ("" for an unknown id).
pub fn title(id: &str) -> &'static str {
    SECTIONS.iter().find(|(i, _)| *i == id).map_or("", |(_, t)| t)
}

/// An empty section `id` with its title.
fn section(id: &'static str) -> Section {
    Section {
        id,
        title: title(id),
        blocks: Vec::new(),
    }
}

/// The payload's name: the session's, else the payload file's.
pub fn payload<'a>(d: &'a ReportData) -> &'a str {
    if d.session.info.payload.is_empty() {
        &d.hw.name
    } else {
        &d.session.info.payload
    }
}
