//! The paper's two-step coordination (sections 2 and 3.2). Step 1 plans every arm among the
//! static obstacles only. Step 2 executes the paths on a common clock; each arm in turn treats
//! the other arms' links at the same tick as dynamic obstacles, removes its conflicting
//! configurations from its free space and replans (from scratch for BFS and A*, incrementally
//! for LPA*), until a full round finds no conflict. Every step between ticks is certified with
//! the bound of [`crate::robot::motion`]; nothing uncertified is returned as a plan.
//! Owns the search state per arm and the conflict bookkeeping, not the C-space or the searches:
//! `coordinator` runs the phases, `resolve` decides what an arm does about a conflict, `arm`
//! searches and certifies one arm, `conflicts` finds conflicts on the common clock. Beyond the
//! paper, `schedule` keeps the paths and chooses when each arm moves, and `strategy` dispatches
//! `--strategy` over both.

use std::fmt;
use std::time::Duration;

use crate::cspace::CSpace;
use crate::plan::{ArmStats, Conflict};
use crate::scene::Scene;

mod arm;
mod conflicts;
mod coordinator;
mod parallel;
mod planned;
pub mod priority;
mod resolve;
pub mod schedule;
mod step;
mod strategy;
#[cfg(test)]
mod tests;

pub use coordinator::{Coordinator, Progress};
pub use planned::plan;
pub use resolve::{RemoveAndReplan, Resolution, ResolveContext, Resolved};
pub use schedule::{Diagram, Evaluation, NoSchedule, ScheduleReport, Timed};
pub use strategy::{
    Attempt, Strategy, StrategyOptions, StrategyReport, no_schedule_text, pairwise_diagrams,
    run_strategy, schedule_paths,
};

/// The graph search each arm runs over its C-space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Algorithm {
    /// Breadth-first search (fewest steps), from scratch on every replan.
    Bfs,
    /// A* on the edge costs with the C-space's heuristic, from scratch on every replan.
    AStar,
    /// Lifelong Planning A*: replans incrementally after nodes are removed.
    LpaStar,
}

impl Algorithm {
    /// Every algorithm, in the order `compare` reports them.
    pub const ALL: [Algorithm; 3] = [Algorithm::Bfs, Algorithm::AStar, Algorithm::LpaStar];

    /// The name on the command line and in plan files (`bfs`, `astar`, `lpastar`).
    pub fn as_str(self) -> &'static str {
        match self {
            Algorithm::Bfs => "bfs",
            Algorithm::AStar => "astar",
            Algorithm::LpaStar => "lpastar",
        }
    }

    /// The name in human-readable tables.
    pub fn title(self) -> &'static str {
        match self {
            Algorithm::Bfs => "BFS",
            Algorithm::AStar => "A*",
            Algorithm::LpaStar => "Incremental A* (LPA*)",
        }
    }
}

impl fmt::Display for Algorithm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Limits of the coordination loop.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Replanning rounds (each round visits every arm once) before giving up.
    pub max_rounds: usize,
    /// How often a step may be halved while certifying it (2^depth pieces at most).
    pub max_subdivision_depth: u32,
    /// Threads for the work that is independent per arm (step 1's searches, one arm per
    /// thread). Results are identical for every count; 0 counts as 1.
    pub threads: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_rounds: 200,
            max_subdivision_depth: 6,
            threads: 1,
        }
    }
}

/// One arm's path: lattice nodes and the full joint vector of each.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmPath {
    /// Lattice nodes of the arm's C-space, start to goal, one per tick.
    pub nodes: Vec<u32>,
    /// `configurations[t]` is the full joint vector (rad) at `nodes[t]`.
    pub configurations: Vec<Vec<f64>>,
}

/// How a coordination run ended.
#[derive(Debug, Clone)]
pub enum Outcome {
    /// Mutually clear, certified paths for every arm.
    Planned {
        /// Each arm's step-1 path (static obstacles only).
        initial: Vec<ArmPath>,
        /// Each arm's final path.
        paths: Vec<ArmPath>,
        /// Conflicts between the step-1 paths (the paper's premise: they collide).
        initial_conflicts: Vec<Conflict>,
        /// Step-2 rounds run, the last of which changed nothing.
        rounds: usize,
    },
    /// Some arm has no path (statically, or after removals).
    NoPath {
        /// The arm without a path.
        arm: usize,
        /// 1: no path among the static obstacles; 2: none left after conflict removals.
        step: u8,
        /// Each arm's step-1 path, `None` for arms without one.
        initial: Vec<Option<ArmPath>>,
        /// Conflicts between the current paths when the arm ran out (empty after step 1).
        remaining: Vec<Conflict>,
    },
    /// The round limit was reached while paths still changed, or conflicts are left that no
    /// arm could resolve (each at an arm's own start or goal).
    Unresolved {
        /// Each arm's step-1 path.
        initial: Vec<ArmPath>,
        /// Conflicts between the current paths, by tick.
        remaining: Vec<Conflict>,
        /// Step-2 rounds run.
        rounds: usize,
    },
}

/// The result of one coordination run.
#[derive(Debug, Clone)]
pub struct Report {
    /// The search every arm used.
    pub algorithm: Algorithm,
    /// How the run ended, with the paths.
    pub outcome: Outcome,
    /// Search statistics per arm, by arm index.
    pub stats: Vec<ArmStats>,
    /// Wall time of the whole run.
    pub elapsed: Duration,
}

/// Runs both steps for every arm of `scene` with one algorithm and the paper's strategy
/// ([`RemoveAndReplan`]): [`Coordinator::run`]. `cspaces[i]` belongs to arm i.
pub fn coordinate(
    scene: &Scene,
    cspaces: &[CSpace],
    algorithm: Algorithm,
    options: &Options,
) -> Report {
    Coordinator::new(scene, cspaces, algorithm, options).run()
}
