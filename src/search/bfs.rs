//! Breadth-first search: fewest edges, ignoring edge cost.

use std::time::Instant;

use super::astar::trace_parents;
use super::lattice::Lattice;
use super::outcome::{Path, SearchOutcome, SearchStats};

/// Path from `start` to `goal` through free nodes with the fewest edges.
///
/// Neighbours are visited in increasing index order, so the path is deterministic. The
/// search stops as soon as the goal is discovered; `nodes_expanded` counts dequeued nodes.
/// The returned [`Path::cost`] is the number of edges (unit cost); use
/// [`path_cost`](super::path_cost) for another metric. No path, blocked or out-of-range
/// endpoints give [`SearchOutcome::NoPath`].
pub fn bfs<const D: usize>(lattice: &Lattice<D>, start: u32, goal: u32) -> SearchOutcome {
    let started = Instant::now();
    let mut stats = SearchStats::default();
    if !lattice.is_free(start) || !lattice.is_free(goal) {
        stats.elapsed = started.elapsed();
        return SearchOutcome::NoPath { stats };
    }
    stats.nodes_generated = 1;
    if start == goal {
        stats.elapsed = started.elapsed();
        return SearchOutcome::Found {
            path: Path::new(vec![start], 0.0),
            stats,
        };
    }
    let n = lattice.len();
    let mut visited = vec![false; n];
    let mut parent = vec![0u32; n];
    let mut queue = Vec::new();
    let mut head = 0;
    visited[start as usize] = true;
    queue.push(start);
    while head < queue.len() {
        let u = queue[head];
        head += 1;
        stats.nodes_expanded += 1;
        let mut found = false;
        lattice.for_each_free_neighbour(u, |v| {
            if found || visited[v as usize] {
                return;
            }
            visited[v as usize] = true;
            parent[v as usize] = u;
            stats.nodes_generated += 1;
            if v == goal {
                found = true;
            } else {
                queue.push(v);
            }
        });
        if found {
            let nodes = trace_parents(&parent, start, goal);
            let steps = nodes.len() - 1;
            stats.elapsed = started.elapsed();
            return SearchOutcome::Found {
                path: Path::new(nodes, steps as f64),
                stats,
            };
        }
    }
    stats.elapsed = started.elapsed();
    SearchOutcome::NoPath { stats }
}
