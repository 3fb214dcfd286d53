//! Everything the tool writes for people and programs: JSON documents, the verify report and
//! JUnit, human summaries, plans, plots, and the [`output`] layer that commits output files
//! (never onto an input, all or none). Owns the output formats, not the computations behind
//! them.

pub mod json;
pub mod junit;
pub mod mcap;
pub mod output;
pub mod plan;
pub mod plot;
pub mod report;
pub mod text;
mod write;

pub use write::write_atomically;

#[cfg(test)]
mod fixtures;
