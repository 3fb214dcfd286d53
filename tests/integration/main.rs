//! The one integration-test binary. Table of contents:
//! - `cli`: the real binary: exit codes, bad-input messages, JSON documents.
//! - `robot`: DH and URDF models of the paper's arm agree with the paper's matrices.
//! - `shipped`: every file in robots/ and scenes/ parses; shipped scenes are usable.

mod cli;
mod shipped;
