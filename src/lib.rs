//! workcell: coordinated, collision-free path planning for several industrial arms sharing one
//! workcell (Chiddarwar & Babu), and the checks that prove a plan safe.
//!
//! Layers, bottom to top (README "Architecture"; `tests/integration/layers.rs` enforces them):
//! [`geometry`] and [`search`] (leaves), [`robot`], [`scene`], [`collision`], {[`cspace`],
//! [`plan`]}, {[`coordination`], [`sim`]}, [`record`], [`batch`], and [`commands`], the only
//! layer that combines them.

pub mod batch;
pub mod cli;
pub mod collision;
pub mod commands;
pub mod coordination;
pub mod cspace;
pub mod files;
pub mod geometry;
pub mod human;
pub mod limits;
pub mod plan;
pub mod progress;
pub mod record;
pub mod robot;
pub mod scene;
pub mod search;
pub mod sim;
