//! The one integration-test binary. Table of contents:
//! - `cli`: the real binary: exit codes, bad-input messages, JSON documents.
//! - `independent`: `inspect --json` and `check --json` against Table 1 FK, finite-difference
//!   Jacobians, Gaussian-elimination determinants and brute-force SSV distances written in the test.
//! - `planner`: C-space, two-step coordination, plan files, Table 2, no-path exit code.
//! - `robot`: DH file and URDF against the paper's DH matrices; every file in `robots/` loads.
//! - `sim`: `verify` in Rapier: the paper plan passes, step-1 paths fail with an arm–arm contact,
//!   obstacle clearance, plan/scene mismatches, determinism, the narrow-phase lag.
//! - `shipped`: every file in robots/ and scenes/ parses; shipped scenes are usable.

mod cli;
mod independent;
mod planner;
mod robot;
mod shipped;
mod sim;
