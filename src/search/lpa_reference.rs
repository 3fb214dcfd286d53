//! The LPA* of before the rank index, kept as the reference the rank-indexed
//! [`LpaStar`](super::LpaStar) is checked against: every node's g and rhs in stores sized by the
//! whole lattice and indexed by node (slot = node). Test-only; the code is unchanged but for the
//! name, visibility and the heap entry's slot.

use std::cmp::Ordering;
use std::time::Instant;

use super::lattice::Lattice;
use super::lpastar::{EdgeCost, Heuristic};
use super::outcome::{Path, SearchOutcome, SearchStats, path_cost};
use super::queue::{Entry, IndexedHeap};
use super::store::InfPairVec;

/// LPA* as it was (commit 725ea6c), by node.
#[derive(Clone)]
pub(super) struct FullSizeLpaStar<C, H, const D: usize = 3> {
    lattice: Lattice<D>,
    start: u32,
    goal: u32,
    cost: C,
    heuristic: H,
    /// g (first) and rhs (second) of every node, side by side: the search reads them together.
    values: InfPairVec,
    /// U: every locally inconsistent node once, with its current key (an indexed heap, so a
    /// key change moves the node's entry and no stale entries pile up).
    queue: IndexedHeap,
    /// Queue insertions made by `remove_nodes`, reported by the next search.
    pending_generated: u64,
    /// False between `remove_nodes` and the next `compute_shortest_path`.
    up_to_date: bool,
    /// Reused buffer for the neighbours touched by one expansion (no allocation per expansion).
    scratch: Vec<(u32, f64)>,
}

impl<C, H, const D: usize> FullSizeLpaStar<C, H, D>
where
    C: EdgeCost,
    H: Heuristic,
{
    /// Prepares a search on `lattice` (taken over: blocking goes through
    /// [`remove_nodes`](Self::remove_nodes)). Does no search yet. Out-of-range or blocked
    /// endpoints are accepted and make every search return `NoPath`.
    pub(super) fn new(lattice: Lattice<D>, start: u32, goal: u32, cost: C, heuristic: H) -> Self {
        let n = lattice.len();
        let mut search = Self {
            lattice,
            start,
            goal,
            cost,
            heuristic,
            values: InfPairVec::new(n),
            queue: IndexedHeap::new(n),
            pending_generated: 0,
            up_to_date: false,
            scratch: Vec::new(),
        };
        if search.lattice.contains(start) {
            search.values.set_second(start, 0.0);
            search.update_queue(start);
        }
        search
    }

    /// The lattice with every removal applied so far.
    pub(super) fn lattice(&self) -> &Lattice<D> {
        &self.lattice
    }

    /// Current g of `node` (+infinity when unknown or out of range).
    pub(super) fn g(&self, node: u32) -> f64 {
        if self.lattice.contains(node) {
            self.values.first(node)
        } else {
            f64::INFINITY
        }
    }

    /// Current rhs of `node` (+infinity when unknown or out of range).
    pub(super) fn rhs(&self, node: u32) -> f64 {
        if self.lattice.contains(node) {
            self.values.second(node)
        } else {
            f64::INFINITY
        }
    }

    fn key(&self, node: u32) -> Entry {
        let (g, rhs) = self.values.both(node);
        let m = g.min(rhs);
        Entry::new(m + self.heuristic.estimate(node), m, node, node)
    }

    /// The queue half of `UpdateVertex`: remove `node` from U, reinsert it if inconsistent.
    /// Returns 1 when it is (re)inserted, the count `nodes_generated` adds up.
    fn update_queue(&mut self, node: u32) -> u64 {
        let (g, rhs) = self.values.both(node);
        if g != rhs {
            let key = self.key(node);
            self.queue.insert_or_update(key);
            1
        } else {
            self.queue.remove(node);
            0
        }
    }

    /// rhs(node) from scratch: min over free neighbours s' of g(s') + cost(s', node).
    fn recompute_rhs(&self, node: u32) -> f64 {
        let mut best = f64::INFINITY;
        self.lattice.for_each_free_neighbour(node, |pred| {
            let candidate = self.values.first(pred) + self.cost.cost(pred, node);
            if candidate < best {
                best = candidate;
            }
        });
        best
    }

    /// Runs LPA*'s `ComputeShortestPath` until the goal is locally consistent and no queued key is
    /// smaller than the goal's, then extracts the path.
    ///
    /// The first call is an A*-like search; later calls only repair what
    /// [`remove_nodes`](Self::remove_nodes) changed. `nodes_expanded` counts vertex expansions
    /// (both kinds) in this call.
    pub(super) fn compute_shortest_path(&mut self) -> SearchOutcome {
        let started = Instant::now();
        let mut stats = SearchStats {
            nodes_generated: std::mem::take(&mut self.pending_generated),
            ..SearchStats::default()
        };
        if !self.lattice.is_free(self.start) || !self.lattice.is_free(self.goal) {
            self.up_to_date = true;
            stats.elapsed = started.elapsed();
            return SearchOutcome::NoPath { stats };
        }
        let goal = self.goal;
        while let Some(&top) = self.queue.peek() {
            let top_is_smaller = top.key_cmp(&self.key(goal)) == Ordering::Less;
            let (g_goal, rhs_goal) = self.values.both(goal);
            if !top_is_smaller && rhs_goal == g_goal {
                break;
            }
            // u leaves U.
            self.queue.pop();
            let u = top.node;
            stats.nodes_expanded += 1;
            let (g_u, rhs_u) = self.values.both(u);
            if g_u > rhs_u {
                // Overconsistent: settle g and relax successors.
                self.values.set_first(u, rhs_u);
                let mut improved = std::mem::take(&mut self.scratch);
                self.lattice.for_each_free_neighbour(u, |s| {
                    if s != self.start {
                        let candidate = rhs_u + self.cost.cost(u, s);
                        if candidate < self.values.second(s) {
                            improved.push((s, candidate));
                        }
                    }
                });
                for &(s, candidate) in &improved {
                    self.values.set_second(s, candidate);
                    stats.nodes_generated += self.update_queue(s);
                }
                improved.clear();
                self.scratch = improved;
            } else {
                // Underconsistent: raise g to infinity and repair everything that used it.
                self.values.set_first(u, f64::INFINITY);
                let mut dependent = std::mem::take(&mut self.scratch);
                self.lattice.for_each_free_neighbour(u, |s| {
                    // rhs(s) was built as g(u) + cost(u, s) with the same operands when u was its
                    // best predecessor, so the float comparison is exact.
                    if s != self.start && self.values.second(s) == g_u + self.cost.cost(u, s) {
                        dependent.push((s, 0.0));
                    }
                });
                for &(s, _) in &dependent {
                    let rhs_s = self.recompute_rhs(s);
                    self.values.set_second(s, rhs_s);
                    stats.nodes_generated += self.update_queue(s);
                }
                dependent.clear();
                self.scratch = dependent;
                stats.nodes_generated += self.update_queue(u);
            }
        }
        self.up_to_date = true;
        let path = self.path();
        stats.elapsed = started.elapsed();
        match path {
            Some(path) => SearchOutcome::Found { path, stats },
            None => SearchOutcome::NoPath { stats },
        }
    }

    /// Blocks `nodes` (already-blocked and out-of-range ones are ignored) and updates the
    /// affected vertices as LPA* prescribes for edge-cost increases: each removed node loses
    /// all its edges, so its rhs becomes infinite, and every free neighbour's rhs is recomputed.
    /// The search itself waits for the next [`compute_shortest_path`](Self::compute_shortest_path).
    pub(super) fn remove_nodes(&mut self, nodes: &[u32]) {
        let mut removed = Vec::with_capacity(nodes.len());
        for &v in nodes {
            if self.lattice.is_free(v) {
                self.lattice.set_free(v, false);
                removed.push(v);
            }
        }
        if removed.is_empty() {
            return;
        }
        self.up_to_date = false;
        let mut affected = Vec::new();
        for &v in &removed {
            affected.push(v);
            self.lattice
                .for_each_free_neighbour(v, |s| affected.push(s));
        }
        affected.sort_unstable();
        affected.dedup();
        for s in affected {
            if s == self.start {
                continue;
            }
            let rhs_s = if self.lattice.is_free(s) {
                self.recompute_rhs(s)
            } else {
                f64::INFINITY
            };
            self.values.set_second(s, rhs_s);
            self.pending_generated += self.update_queue(s);
        }
    }

    /// The current shortest path, traced from the goal by always stepping to the free neighbour
    /// s' minimising g(s') + cost(s', s) (ties to the smaller index). `None` when the goal is
    /// unreachable, or when nodes were removed since the last
    /// [`compute_shortest_path`](Self::compute_shortest_path).
    pub(super) fn path(&self) -> Option<Path> {
        if !self.up_to_date
            || !self.lattice.is_free(self.start)
            || !self.lattice.is_free(self.goal)
            || self.values.first(self.goal) == f64::INFINITY
        {
            return None;
        }
        let mut nodes = vec![self.goal];
        let mut u = self.goal;
        while u != self.start {
            if nodes.len() > self.lattice.len() {
                return None;
            }
            let mut best = (f64::INFINITY, u);
            self.lattice.for_each_free_neighbour(u, |pred| {
                let candidate = self.values.first(pred) + self.cost.cost(pred, u);
                if candidate < best.0 {
                    best = (candidate, pred);
                }
            });
            if best.0 == f64::INFINITY {
                return None;
            }
            u = best.1;
            nodes.push(u);
        }
        nodes.reverse();
        let cost = path_cost(&nodes, |a, b| self.cost.cost(a, b));
        Some(Path::new(nodes, cost))
    }
}
