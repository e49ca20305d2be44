//! The balance report: one self-contained HTML document, Markdown, the installation
//! sheet, JSON and SVG plots (`docs/engineer-guide.md`).
//!
//! | module | concept |
//! |---|---|
//! | [`document`] | the report's sections and their rendering |
//! | [`plot`] | SVG histograms, traces, hole maps |

pub mod document;
pub mod plot;

pub use document::*;
