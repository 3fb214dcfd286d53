//! Everything the tool writes for people and programs: JSON documents, the verify report and
//! `JUnit`, human summaries, plans, the MCAP trace, plots, PLY clouds, and the [`output`] layer
//! that commits output files (never onto an input, all or none; the one way files are
//! written). Owns the output formats, not the computations behind them; imports only from the
//! layers below.

pub mod json;
pub mod junit;
pub mod mcap;
pub mod output;
pub mod plot;
pub mod ply;
pub mod report;
pub mod text;

#[cfg(test)]
mod fixtures;
