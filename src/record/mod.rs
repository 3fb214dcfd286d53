//! Everything the tool writes for people and programs: JSON documents (and, with later issues,
//! plans, reports and MCAP traces). Owns the output formats, not the computations behind them.

pub mod json;
pub mod plan;
pub mod plot;
mod write;

pub use write::write_atomically;
