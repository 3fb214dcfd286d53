//! workcell: coordinated, collision-free path planning for several industrial arms sharing one
//! workcell (Chiddarwar & Babu), and the checks that prove a plan safe.
//!
//! Layers, bottom to top: [`geometry`] (SSV primitives and distances), [`robot`] (DH and URDF
//! models, kinematics, link SSVs), [`scene`] (files to validated types), [`collision`] (posed
//! arms, nearest pairs, certified steps, clearances),
//! [`search`] (graph search), [`cspace`] (one arm's free lattice and TCPs). `commands` is the
//! only layer that combines them.

pub mod cli;
pub mod collision;
pub mod commands;
// Documented on the coord branch; the lead removes this allow at merge.
#[allow(missing_docs, clippy::cast_lossless)]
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
