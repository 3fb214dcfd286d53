//! Lifelong Planning A* (Koenig & Likhachev): A* that repairs its previous search when nodes
//! become blocked, instead of starting again.

use std::cmp::Ordering;
use std::time::Instant;

use super::lattice::Lattice;
use super::outcome::{Path, SearchOutcome, SearchStats, path_cost};
use super::queue::{Entry, IndexedHeap};
use super::store::{InfPairVec, RankIndex};

/// An edge cost for [`LpaStar`]: any `Fn(u32, u32) -> f64`, or a type of its own so that the
/// search's hot loop calls it directly (a boxed closure costs an indirect call per edge).
pub trait EdgeCost {
    /// The cost of the edge `a → b` (see [`LpaStar`] for the contract).
    fn cost(&self, a: u32, b: u32) -> f64;
}

impl<F: Fn(u32, u32) -> f64> EdgeCost for F {
    #[inline]
    fn cost(&self, a: u32, b: u32) -> f64 {
        self(a, b)
    }
}

/// A heuristic for [`LpaStar`]: any `Fn(u32) -> f64`, or a type of its own (see [`EdgeCost`]).
pub trait Heuristic {
    /// The estimated cost from `node` to the goal (see [`LpaStar`] for the contract).
    fn estimate(&self, node: u32) -> f64;
}

impl<F: Fn(u32) -> f64> Heuristic for F {
    #[inline]
    fn estimate(&self, node: u32) -> f64 {
        self(node)
    }
}

/// Incremental A* (LPA*) from a fixed `start` to a fixed `goal` on a lattice whose nodes can
/// become blocked between searches.
///
/// Keeps g (cost-so-far estimate) and rhs (one-step lookahead, `rhs(s) = min over free
/// neighbours s' of g(s') + cost(s', s)`, `rhs(start) = 0`) for every node free at
/// [`new`](Self::new) (the others stay at +infinity and take no memory), and a priority
/// queue U of locally inconsistent nodes (g ≠ rhs) keyed by
/// `[min(g, rhs) + h(s); min(g, rhs)]`. [`remove_nodes`](Self::remove_nodes) updates only
/// the vertices next to the blocked ones; the next
/// [`compute_shortest_path`](Self::compute_shortest_path) reuses every other g.
///
/// Closure contracts: `cost(a, b)` is finite, positive and symmetric for adjacent free nodes
/// (the lattice is undirected); `heuristic(n)` estimates the cost from `n` to `goal` and must be
/// consistent, `h(goal) = 0` and `h(a) <= cost(a, b) + h(b)`: LPA*'s optimality proof needs it.
/// Euclidean end-effector distance is consistent for Euclidean end-effector edge costs by the
/// triangle inequality. Both closures must return the same value for the same arguments for
/// the lifetime of the struct.
#[derive(Clone)]
pub struct LpaStar<C, H, const D: usize = 3> {
    lattice: Lattice<D>,
    start: u32,
    goal: u32,
    cost: C,
    heuristic: H,
    /// The slots of the nodes free at `new` (and of the start): every node the search can
    /// ever touch. Blocking keeps slots, it only clears lattice bits.
    slots: RankIndex,
    /// g (first) and rhs (second) of every slot, side by side: the search reads them together.
    values: InfPairVec,
    /// U: every locally inconsistent node once, with its current key (an indexed heap, so a
    /// key change moves the node's entry and no stale entries pile up), positions by slot.
    queue: IndexedHeap,
    /// Queue insertions made by `remove_nodes`, reported by the next search.
    pending_generated: u64,
    /// False between `remove_nodes` and the next `compute_shortest_path`.
    up_to_date: bool,
    /// Reused buffer for the neighbours touched by one expansion, with their slots (no
    /// allocation per expansion).
    scratch: Vec<(u32, u32, f64)>,
}

impl<C, H, const D: usize> LpaStar<C, H, D>
where
    C: EdgeCost,
    H: Heuristic,
{
    /// Prepares a search on `lattice` (taken over: blocking goes through
    /// [`remove_nodes`](Self::remove_nodes)). Does no search yet. Out-of-range or blocked
    /// endpoints are accepted and make every search return `NoPath`.
    ///
    /// State is sized by the lattice's free nodes, not all of them, and its pages are written
    /// here once: a search reaches most of them, and faulting them in now costs one fault per
    /// page where the search's first reads and writes cost two (on the paper scene 22 400
    /// faults for the whole `plan` instead of 24 000).
    pub fn new(lattice: Lattice<D>, start: u32, goal: u32, cost: C, heuristic: H) -> Self {
        // The start is stored even when blocked: `new` gives it rhs 0 either way, as `rhs`
        // reports.
        let slots = RankIndex::new(lattice.free_mask(), Some(start));
        let n = slots.stored();
        let mut search = Self {
            lattice,
            start,
            goal,
            cost,
            heuristic,
            slots,
            values: InfPairVec::new_written(n),
            queue: IndexedHeap::new_written(n),
            pending_generated: 0,
            up_to_date: false,
            scratch: Vec::new(),
        };
        if let Some(slot) = search.slots.slot(start) {
            search.values.set_second(slot, 0.0);
            search.update_queue(start, slot);
        }
        search
    }

    /// The lattice with every removal applied so far.
    pub fn lattice(&self) -> &Lattice<D> {
        &self.lattice
    }

    /// The start node.
    pub fn start(&self) -> u32 {
        self.start
    }

    /// The goal node.
    pub fn goal(&self) -> u32 {
        self.goal
    }

    /// Current g of `node` (+infinity when unknown, out of range or blocked since `new`).
    pub fn g(&self, node: u32) -> f64 {
        self.slots
            .slot(node)
            .map_or(f64::INFINITY, |slot| self.values.first(slot))
    }

    /// Current rhs of `node` (+infinity when unknown, out of range or blocked since `new`).
    pub fn rhs(&self, node: u32) -> f64 {
        self.slots
            .slot(node)
            .map_or(f64::INFINITY, |slot| self.values.second(slot))
    }

    /// The slot of `node`, which is free or was free at `new` (every node the search reaches
    /// through the lattice's free neighbours, or its queue).
    #[inline]
    fn slot(&self, node: u32) -> u32 {
        self.slots.slot_of_stored(node)
    }

    /// g of a node that is free or was free at `new`.
    #[inline]
    fn g_of(&self, node: u32) -> f64 {
        self.values.first(self.slot(node))
    }

    fn key(&self, node: u32, slot: u32) -> Entry {
        let (g, rhs) = self.values.both(slot);
        let m = g.min(rhs);
        Entry::new(m + self.heuristic.estimate(node), m, node, slot)
    }

    /// The queue half of `UpdateVertex`: remove `node` from U, reinsert it if inconsistent.
    /// Returns 1 when it is (re)inserted, the count `nodes_generated` adds up.
    fn update_queue(&mut self, node: u32, slot: u32) -> u64 {
        let (g, rhs) = self.values.both(slot);
        if g != rhs {
            let key = self.key(node, slot);
            self.queue.insert_or_update(key);
            1
        } else {
            self.queue.remove(slot);
            0
        }
    }

    /// rhs(node) from scratch: min over free neighbours s' of g(s') + cost(s', node).
    fn recompute_rhs(&self, node: u32) -> f64 {
        let mut best = f64::INFINITY;
        self.lattice.for_each_free_neighbour(node, |pred| {
            let candidate = self.g_of(pred) + self.cost.cost(pred, node);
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
    pub fn compute_shortest_path(&mut self) -> SearchOutcome {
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
        let goal_slot = self.slot(goal);
        while let Some(&top) = self.queue.peek() {
            let top_is_smaller = top.key_cmp(&self.key(goal, goal_slot)) == Ordering::Less;
            let (g_goal, rhs_goal) = self.values.both(goal_slot);
            if !top_is_smaller && rhs_goal == g_goal {
                break;
            }
            // u leaves U.
            self.queue.pop();
            let u = top.node;
            let u_slot = top.slot;
            stats.nodes_expanded += 1;
            let (g_u, rhs_u) = self.values.both(u_slot);
            if g_u > rhs_u {
                // Overconsistent: settle g and relax successors.
                self.values.set_first(u_slot, rhs_u);
                let mut improved = std::mem::take(&mut self.scratch);
                self.lattice.for_each_free_neighbour(u, |s| {
                    if s != self.start {
                        let candidate = rhs_u + self.cost.cost(u, s);
                        let s_slot = self.slot(s);
                        if candidate < self.values.second(s_slot) {
                            improved.push((s, s_slot, candidate));
                        }
                    }
                });
                for &(s, s_slot, candidate) in &improved {
                    self.values.set_second(s_slot, candidate);
                    stats.nodes_generated += self.update_queue(s, s_slot);
                }
                improved.clear();
                self.scratch = improved;
            } else {
                // Underconsistent: raise g to infinity and repair everything that used it.
                self.values.set_first(u_slot, f64::INFINITY);
                let mut dependent = std::mem::take(&mut self.scratch);
                self.lattice.for_each_free_neighbour(u, |s| {
                    // rhs(s) was built as g(u) + cost(u, s) with the same operands when u was its
                    // best predecessor, so the float comparison is exact.
                    let s_slot = self.slot(s);
                    if s != self.start && self.values.second(s_slot) == g_u + self.cost.cost(u, s) {
                        dependent.push((s, s_slot, 0.0));
                    }
                });
                for &(s, s_slot, _) in &dependent {
                    let rhs_s = self.recompute_rhs(s);
                    self.values.set_second(s_slot, rhs_s);
                    stats.nodes_generated += self.update_queue(s, s_slot);
                }
                dependent.clear();
                self.scratch = dependent;
                stats.nodes_generated += self.update_queue(u, u_slot);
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
    pub fn remove_nodes(&mut self, nodes: &[u32]) {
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
        // Every affected node was free before this call (a removed node or a free neighbour
        // of one), so it has a slot.
        for s in affected {
            if s == self.start {
                continue;
            }
            let rhs_s = if self.lattice.is_free(s) {
                self.recompute_rhs(s)
            } else {
                f64::INFINITY
            };
            let s_slot = self.slot(s);
            self.values.set_second(s_slot, rhs_s);
            self.pending_generated += self.update_queue(s, s_slot);
        }
    }

    /// The current shortest path, traced from the goal by always stepping to the free neighbour
    /// s' minimising g(s') + cost(s', s) (ties to the smaller index). `None` when the goal is
    /// unreachable, or when nodes were removed since the last
    /// [`compute_shortest_path`](Self::compute_shortest_path).
    pub fn path(&self) -> Option<Path> {
        if !self.up_to_date
            || !self.lattice.is_free(self.start)
            || !self.lattice.is_free(self.goal)
            || self.g_of(self.goal) == f64::INFINITY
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
                let candidate = self.g_of(pred) + self.cost.cost(pred, u);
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
