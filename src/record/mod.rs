//! Everything the tool writes for people and programs: JSON documents, plans, plots, and the
//! [`output`] layer that commits output files (never onto an input, all or none). Owns the
//! output formats, not the computations behind them.

pub mod json;
pub mod output;
pub mod plot;
mod write;

pub use write::write_atomically;
