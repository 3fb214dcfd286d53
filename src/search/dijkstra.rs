//! Plain Dijkstra: the reference the faster searches are checked against.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Instant;

use super::astar::trace_parents;
use super::lattice::Lattice;
use super::outcome::{Path, SearchOutcome, SearchStats};

/// Minimum-cost path from `start` to `goal` through free nodes by Dijkstra's algorithm.
///
/// `cost(a, b)` must be finite and non-negative. Deliberately simple (settled flags, a
/// `(distance, node)` heap with lazy deletion, ties to the smaller node) so it can serve as
/// an independent reference for [`astar`](super::astar) and [`LpaStar`](super::LpaStar).
/// Stops when the goal is settled. No path, blocked or out-of-range endpoints give
/// [`SearchOutcome::NoPath`].
pub fn dijkstra<const D: usize, C>(
    lattice: &Lattice<D>,
    start: u32,
    goal: u32,
    cost: C,
) -> SearchOutcome
where
    C: Fn(u32, u32) -> f64,
{
    let started = Instant::now();
    let mut stats = SearchStats::default();
    if !lattice.is_free(start) || !lattice.is_free(goal) {
        stats.elapsed = started.elapsed();
        return SearchOutcome::NoPath { stats };
    }
    let n = lattice.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut parent = vec![0u32; n];
    let mut settled = vec![false; n];
    // `f64` is not `Ord`; its bit pattern orders correctly for non-negative values.
    let mut open = BinaryHeap::new();
    dist[start as usize] = 0.0;
    open.push(Reverse((0.0f64.to_bits(), start)));
    stats.nodes_generated = 1;
    while let Some(Reverse((d_bits, u))) = open.pop() {
        if settled[u as usize] {
            continue;
        }
        settled[u as usize] = true;
        stats.nodes_expanded += 1;
        let d_u = f64::from_bits(d_bits);
        if u == goal {
            stats.elapsed = started.elapsed();
            return SearchOutcome::Found {
                path: Path::new(trace_parents(&parent, start, goal), d_u),
                stats,
            };
        }
        for v in lattice.neighbours(u) {
            if !lattice.is_free(v) || settled[v as usize] {
                continue;
            }
            let d_v = d_u + cost(u, v);
            if d_v < dist[v as usize] {
                dist[v as usize] = d_v;
                parent[v as usize] = u;
                open.push(Reverse((d_v.to_bits(), v)));
                stats.nodes_generated += 1;
            }
        }
    }
    stats.elapsed = started.elapsed();
    SearchOutcome::NoPath { stats }
}
