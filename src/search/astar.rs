//! A* over a [`Lattice`] with caller-supplied edge cost and heuristic.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::time::Instant;

use super::lattice::Lattice;
use super::outcome::{Path, SearchOutcome, SearchStats};
use super::store::InfVec;

/// Open-list entry. Heap order: smallest `f`, then largest `g` (i.e. smallest h = f − g),
/// then smallest node index, so expansion order is fully deterministic.
#[derive(Clone, Copy)]
struct OpenEntry {
    f: f64,
    g: f64,
    node: u32,
}

impl Ord for OpenEntry {
    fn cmp(&self, other: &Self) -> Ordering {
        // BinaryHeap is a max-heap: the "greatest" entry is the one to expand next.
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| self.g.total_cmp(&other.g))
            .then_with(|| other.node.cmp(&self.node))
    }
}

impl PartialOrd for OpenEntry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for OpenEntry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for OpenEntry {}

/// Shortest path from `start` to `goal` through free nodes of `lattice` by A*.
///
/// * `cost(a, b)`: cost of the edge between adjacent free nodes `a` and `b`; must be finite and
///   positive. It is only called with `a` the node being expanded and `b` a neighbour.
/// * `heuristic(n)`: estimate of the cost from `n` to `goal`; must be finite, non-negative and
///   never overestimate (admissible), else the path may not be optimal. With a consistent
///   heuristic (`h(a) <= cost(a, b) + h(b)`) every node is expanded at most once. The planner's
///   heuristic, Euclidean distance between end-effector positions, is consistent for its edge
///   cost, the Euclidean distance between the two end-effector positions, by the triangle
///   inequality.
///
/// Returns [`SearchOutcome::NoPath`] when the goal is unreachable or `start`/`goal` is blocked
/// or out of range; `start == goal` gives a one-node path of cost 0. Nodes are expanded in
/// order of f = g + h, ties broken by smaller h, then smaller node index.
pub fn astar<const D: usize, C, H>(
    lattice: &Lattice<D>,
    start: u32,
    goal: u32,
    cost: C,
    heuristic: H,
) -> SearchOutcome
where
    C: Fn(u32, u32) -> f64,
    H: Fn(u32) -> f64,
{
    let started = Instant::now();
    let mut stats = SearchStats::default();
    if !lattice.is_free(start) || !lattice.is_free(goal) {
        stats.elapsed = started.elapsed();
        return SearchOutcome::NoPath { stats };
    }
    let n = lattice.len();
    let mut g = InfVec::new(n);
    // Valid only where g is finite; zero-initialised so untouched pages cost nothing.
    let mut parent = vec![0u32; n];
    let mut open = BinaryHeap::new();
    g.set(start, 0.0);
    open.push(OpenEntry {
        f: heuristic(start),
        g: 0.0,
        node: start,
    });
    stats.nodes_generated = 1;
    while let Some(OpenEntry {
        g: g_u, node: u, ..
    }) = open.pop()
    {
        // Entries are pushed only on strict improvement, so a stale one has a larger g.
        if g_u > g.get(u) {
            continue;
        }
        stats.nodes_expanded += 1;
        if u == goal {
            let nodes = trace_parents(&parent, start, goal);
            stats.elapsed = started.elapsed();
            return SearchOutcome::Found {
                path: Path::new(nodes, g_u),
                stats,
            };
        }
        lattice.for_each_free_neighbour(u, |v| {
            let g_v = g_u + cost(u, v);
            if g_v < g.get(v) {
                g.set(v, g_v);
                parent[v as usize] = u;
                open.push(OpenEntry {
                    f: g_v + heuristic(v),
                    g: g_v,
                    node: v,
                });
                stats.nodes_generated += 1;
            }
        });
    }
    stats.elapsed = started.elapsed();
    SearchOutcome::NoPath { stats }
}

/// Follows `parent` from `goal` back to `start`; returns the nodes start-first.
pub(crate) fn trace_parents(parent: &[u32], start: u32, goal: u32) -> Vec<u32> {
    let mut nodes = vec![goal];
    let mut u = goal;
    while u != start {
        u = parent[u as usize];
        nodes.push(u);
    }
    nodes.reverse();
    nodes
}
