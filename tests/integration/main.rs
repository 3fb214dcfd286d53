//! The one integration-test binary. Table of contents:
//! - `cli`: the real binary: exit codes, bad-input messages, JSON documents.
//! - `robot`: DH file and URDF against the paper's DH matrices; every file in `robots/` loads.
//! - `shipped`: every file in robots/ and scenes/ parses; shipped scenes are usable.

mod cli;
mod robot;
mod shipped;
