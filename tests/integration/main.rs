//! The one integration-test binary. Table of contents:
//! - `batch`: `verify-batch` and `merge-junit` through the binary: 1 vs 3 threads identical, 4
//!   shards merged == unsharded, every entry once for 1..=7 shards, failing and broken entries,
//!   shard variables, bad manifests, and the CI examples in `examples/ci/` run as written.
//! - `cli`: the real binary: exit codes, bad-input messages, JSON documents.
//! - `foxglove`: the MCAP trace read back as Foxglove reads it, by an MCAP parser written here from
//!   the spec and `prost-reflect` with the embedded descriptors: published schema fields, required
//!   fields set, frames resolving on `/tf`, series minima equal to the report's, contacts logged.
//! - `golden`: the shipped scene's plan, report, `JUnit`, check JSON, human summary and MCAP/plot
//!   digests byte for byte against `tests/golden/` (`UPDATE_GOLDEN=1` regenerates them).
//! - `grazing`: generated sweeps whose true minimum clearance (dense independent reference) is
//!   just under or over the margin between physics samples: FAIL below, PASS above.
//! - `hostile_io`: the I/O boundary under hostile use: closed pipes and `/dev/full` on stdout,
//!   FIFO, device, oversize and non-UTF-8 inputs, outputs onto inputs, each other, symlinks,
//!   FIFOs and devices, missing directories, SIGINT during `run`, plan/report/trace pairing,
//!   numbers in messages.
//! - `hostile_fuzz`: seeded mutations of the shipped scene, DH, URDF and plan files: thousands
//!   through the library (never a panic, always a message), a sample through the real binary
//!   (exit 0/1, file named, inputs unchanged, no temp files, 20 s timeout per process).
//! - `hostile_limits`: refused models and scenes (planning joints, per-joint vectors, huge or
//!   non-finite numbers, arm and obstacle counts) and bounded work (`--max-nodes`,
//!   `--max-steps`, `--max-trace-mb`), each under a timeout, inputs unchanged, no temp files.
//! - `hostile_rt1`: red-team regressions for `check`, `inspect`, `plan`, `compare` and `run`'s
//!   planning half: TOML errors naming their field, output paths ending as a directory, URDF
//!   constructs we cannot model (mimic, xacro) refused, numbers echoed short.
//! - `hostile_rt2`: red team of `verify`/`run`: adversarial plans (zig-zag, one arm holding,
//!   wrist-only, elbow folding, arms towards each other, joint limits, duplicated ticks,
//!   one-tick plans, tiny and large `--dt`, servo) must FAIL with the required clearance just
//!   above their dense reference minimum; outputs and processes at the boundary.
//! - `independent`: `inspect --json` and `check --json` against Table 1 FK, finite-difference
//!   Jacobians, Gaussian-elimination determinants and brute-force SSV distances written in the test.
//! - `mesh_cell`: two generated mesh arms facing each other: `fit` writes the sidecar, `plan`
//!   and `verify` pass, fit-on-load plans the same; every mesh vertex inside the loaded SSVs
//!   at 50 random configurations (independent FK and distances); stale and shrunk sidecars.
//! - `mesh_gen`: the generator of `mesh_robot`'s arm (also used by `benches/mesh_load.rs`).
//! - `mesh_robot`: a generated ROS-Industrial-style arm (Table 1 sizes, `base`/`flange`/`tool0`,
//!   negative axes, STL/OBJ/DAE meshes in a `package://` layout): each resolution route, frames
//!   against an independent 4×4 FK, meshes in their body frames, `tcp_link`, error paths.
//! - `layers`: the module layering read from `src/`: no `crate::` path reaches a layer above or
//!   beside its file's module.
//! - `plan_independent`: `plan --out` files of all three algorithms against the same independent
//!   code: hash, limits, endpoints, lattice steps, velocities, singularities and clearances at
//!   and between ticks; a corrupted plan must be caught.
//! - `planner`: C-space, two-step coordination, plan files, Table 2, no-path exit code.
//! - `priority`: the `priority` strategy on `three_arms` and `four_arms`: step-1 paths conflict,
//!   the timed plans replay in Rapier and pass a dense FK + exact-distance reference at and
//!   between ticks (lattice steps or waits, start/goal); determinism; the work bound.
//! - `process`: the hostile tests' shared helpers: the binary under a kill timeout, directory
//!   hashes before and after.
//! - `reference`: the independent Table 1 kinematics, Jacobian, determinant, SSV shapes, scene
//!   reading and distances that `independent` and `plan_independent` use (no crate code).
//! - `robot`: DH file and URDF against the paper's DH matrices; every file in `robots/` loads.
//! - `sim`: `verify` in Rapier: the paper plan passes, step-1 paths fail with an arm–arm contact,
//!   obstacle clearance, plan/scene mismatches, determinism, the narrow-phase lag.
//! - `strategy`: `--strategy` and plan format v2: v1 plans still load and verify; `replan` is the
//!   paper plus the v2 fields; `schedule`/`auto` plans on the shipped and issue-10 scenes verify
//!   and pass an independent FK + SSV check at and between ticks; no-schedule cases; determinism.
//! - `threads`: `plan` with 1, 2, 3 and 8 C-space threads writes byte-identical plans and PLYs.
//! - `trace`: the Foxglove MCAP trace against its contract (protobuf schemas with descriptor
//!   sets, topics, frames, clearance minima equal to the report's for 2 and 3 arms and a failing
//!   replay, C-space clouds, metadata, byte-identical reruns) and the shipped layout's topics.
//! - `shipped`: every file in robots/ and scenes/ parses; shipped scenes are usable.

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod batch;
mod cli;
mod foxglove;
mod golden;
mod grazing;
mod hostile_fuzz;
mod hostile_io;
mod hostile_limits;
mod hostile_rt1;
mod hostile_rt2;
mod independent;
mod layers;
mod mesh_cell;
mod mesh_gen;
mod mesh_robot;
mod plan_independent;
mod planner;
mod priority;
mod process;
mod reference;
mod robot;
mod shipped;
mod sim;
mod strategy;
mod threads;
mod trace;
