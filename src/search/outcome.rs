//! What every search returns: the path found (if any) and how much work it took.

use std::time::Duration;

/// A path through the lattice, from start to goal inclusive.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// Node indices, `nodes[0]` = start, last = goal. Never empty.
    pub nodes: Vec<u32>,
    /// Sum of edge costs along `nodes` (for [`bfs`](super::bfs): the number of edges).
    pub cost: f64,
    /// Number of edges, `nodes.len() - 1`.
    pub steps: usize,
}

impl Path {
    pub(crate) fn new(nodes: Vec<u32>, cost: f64) -> Self {
        let steps = nodes.len().saturating_sub(1);
        Self { nodes, cost, steps }
    }
}

/// Work done by one search call.
///
/// * `nodes_expanded` (the paper's "nodes searched"): nodes removed from the open list whose
///   successors were then examined; the goal counts when it is removed. Stale heap entries
///   (lazy deletion) do not count. For BFS: nodes dequeued. For [`LpaStar`](super::LpaStar):
///   vertex expansions (over- and under-consistent) in that `compute_shortest_path` call.
/// * `nodes_generated`: entries pushed onto the open list (start included): for A* and
///   Dijkstra each strict improvement of a node's g, for BFS each newly discovered node, for
///   LPA* each (re)insertion of an inconsistent vertex, including those made by `remove_nodes`
///   since the previous call.
/// * `elapsed`: wall-clock time of the call. The only field that is not reproducible.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SearchStats {
    /// Nodes taken off the open list.
    pub nodes_expanded: u64,
    /// Nodes put on the open list (or relaxed).
    pub nodes_generated: u64,
    /// Wall time of the search.
    pub elapsed: Duration,
}

/// Result of a search. "No path" is an outcome, not an error.
#[must_use]
#[derive(Debug, Clone, PartialEq)]
pub enum SearchOutcome {
    /// A path from start to goal.
    Found {
        /// The path.
        path: Path,
        /// What the search did.
        stats: SearchStats,
    },
    /// Goal unreachable, or start/goal blocked or out of range.
    NoPath {
        /// What the search did.
        stats: SearchStats,
    },
}

impl SearchOutcome {
    /// The statistics, whichever the outcome.
    pub fn stats(&self) -> &SearchStats {
        match self {
            Self::Found { stats, .. } | Self::NoPath { stats } => stats,
        }
    }

    /// The path, when one was found.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Self::Found { path, .. } => Some(path),
            Self::NoPath { .. } => None,
        }
    }

    /// Consumes the outcome, returning the path when one was found.
    pub fn into_path(self) -> Option<Path> {
        match self {
            Self::Found { path, .. } => Some(path),
            Self::NoPath { .. } => None,
        }
    }

    /// True for `Found`.
    pub fn is_found(&self) -> bool {
        matches!(self, Self::Found { .. })
    }
}

/// Sum of `cost(a, b)` over consecutive pairs of `nodes` (0 for fewer than two nodes).
pub fn path_cost(nodes: &[u32], cost: impl Fn(u32, u32) -> f64) -> f64 {
    nodes.windows(2).map(|w| cost(w[0], w[1])).sum()
}
