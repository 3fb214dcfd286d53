//! The statistics a plan records about how it was found: per-arm search figures and the
//! conflicts between the step-1 paths. Plain data, produced by `coordination`; this module does
//! not compute them.

use std::fmt;
use std::time::Duration;

/// Search statistics of one arm.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ArmStats {
    /// Nodes expanded by the search that produced the step-1 path (the paper's "nodes searched
    /// to determine initial path"), including searches repeated after static certification
    /// removed a node.
    pub initial_nodes_expanded: u64,
    pub initial_nodes_generated: u64,
    /// Nodes expanded by the last search of step 2, the one that produced the final path
    /// (the paper's "nodes searched to determine final path").
    pub final_nodes_expanded: u64,
    /// All nodes expanded in step 2 over every replanning cycle.
    pub step2_nodes_expanded: u64,
    pub step2_nodes_generated: u64,
    /// Times this arm replanned because of the other arms (the paper's "replanning cycles").
    pub replanning_cycles: u32,
    /// Configurations removed because another arm's links were in the way.
    pub removed_dynamic: u32,
    /// Configurations removed because a step to or from them could not be certified against
    /// static obstacles, the arm itself, or passed a singularity.
    pub removed_static: u32,
    pub initial_steps: usize,
    pub initial_length_m: f64,
    pub final_steps: usize,
    pub final_length_m: f64,
    pub search_time: Duration,
}

/// A conflict left when the loop stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct Conflict {
    pub tick: usize,
    pub a: String,
    pub b: String,
    pub distance_m: f64,
}

impl fmt::Display for Conflict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "tick {}: `{}` and `{}` at {:.1} mm",
            self.tick,
            self.a,
            self.b,
            self.distance_m * 1e3
        )
    }
}
