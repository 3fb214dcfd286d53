//! An indexed 4-ary min-heap over lattice nodes keyed by `[k1; k2]` (LPA*'s queue U): at most one
//! entry per node, so a key change moves the entry instead of pushing a second one. Positions are
//! kept per slot (the caller's dense numbering of the nodes it may queue), the order is by node.
//! Owns only the queue order, not what the keys mean.

use std::cmp::Ordering;

/// `x` as an integer whose unsigned order is [`f64::total_cmp`]'s order (the same bit trick
/// `total_cmp` uses, shifted so that unsigned comparison applies).
#[inline]
pub(crate) fn ordered_bits(x: f64) -> u64 {
    let bits = x.to_bits();
    // Negative values: flip every bit but the sign (reverses their order); then flip the sign
    // bit so that negatives sort below positives as unsigned integers.
    let flipped = bits ^ ((((bits as i64) >> 63) as u64) >> 1);
    flipped ^ (1 << 63)
}

/// One queued node with its key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Entry {
    /// [`ordered_bits`] of k1.
    k1: u64,
    /// [`ordered_bits`] of k2.
    k2: u64,
    /// The node.
    pub(crate) node: u32,
    /// The node's slot: its index in the heap's position table (fills the padding after
    /// `node`, so an entry stays 24 bytes).
    pub(crate) slot: u32,
}

impl Entry {
    /// The entry of `node`, whose slot is `slot`, with key `[k1; k2]`.
    #[inline]
    pub(crate) fn new(k1: f64, k2: f64, node: u32, slot: u32) -> Self {
        Entry {
            k1: ordered_bits(k1),
            k2: ordered_bits(k2),
            node,
            slot,
        }
    }

    /// The key order of [`f64::total_cmp`] on k1, then k2 (the node is not compared).
    #[inline]
    pub(crate) fn key_cmp(&self, other: &Entry) -> Ordering {
        (self.k1, self.k2).cmp(&(other.k1, other.k2))
    }

    /// Smallest key first, then smallest node: a strict total order, since a node is queued at
    /// most once. The slot is not compared (it follows the node).
    #[inline]
    fn less(&self, other: &Entry) -> bool {
        (self.k1, self.k2, self.node) < (other.k1, other.k2, other.node)
    }
}

/// Children per heap node: shallower than a binary heap, and the four children of a node share
/// about two cache lines.
const ARITY: usize = 4;

/// A min-heap of [`Entry`]s with at most one entry per slot `0..len`, and the position of each.
#[derive(Clone, Debug)]
pub(crate) struct IndexedHeap {
    heap: Vec<Entry>,
    /// `pos[slot]` is the heap index + 1 of the slot's node, or 0 when it is not queued (so the
    /// all-zero allocation is the empty queue and costs nothing until touched).
    pos: Vec<u32>,
}

impl IndexedHeap {
    /// An empty queue for slots `0..len`.
    pub(crate) fn new(len: usize) -> Self {
        IndexedHeap {
            heap: Vec::new(),
            pos: vec![0; len],
        }
    }

    /// Like [`new`](Self::new), with the position table's pages written now (see
    /// [`InfPairVec::new_written`](super::store::InfPairVec::new_written)).
    pub(crate) fn new_written(len: usize) -> Self {
        let mut heap = Self::new(len);
        super::store::write_pages(&mut heap.pos);
        heap
    }

    /// The smallest entry, if any.
    #[inline]
    pub(crate) fn peek(&self) -> Option<&Entry> {
        self.heap.first()
    }

    /// Removes and returns the smallest entry.
    pub(crate) fn pop(&mut self) -> Option<Entry> {
        let top = *self.heap.first()?;
        self.remove_at(0);
        Some(top)
    }

    /// Queues `entry.node` with `entry`'s key, replacing its previous key if it was queued.
    pub(crate) fn insert_or_update(&mut self, entry: Entry) {
        match self.pos[entry.slot as usize] {
            0 => {
                self.heap.push(entry);
                self.sift_up(self.heap.len() - 1);
            }
            p => {
                let i = (p - 1) as usize;
                let old = self.heap[i];
                self.heap[i] = entry;
                if entry.less(&old) {
                    self.sift_up(i);
                } else {
                    self.sift_down(i);
                }
            }
        }
    }

    /// Takes the node of `slot` out of the queue if it is queued.
    pub(crate) fn remove(&mut self, slot: u32) {
        if let p @ 1.. = self.pos[slot as usize] {
            self.remove_at((p - 1) as usize);
        }
    }

    fn remove_at(&mut self, i: usize) {
        let gone = self.heap[i].slot;
        self.pos[gone as usize] = 0;
        let Some(last) = self.heap.pop() else {
            return;
        };
        if i < self.heap.len() {
            self.heap[i] = last;
            if i > 0 && last.less(&self.heap[(i - 1) / ARITY]) {
                self.sift_up(i);
            } else {
                self.sift_down(i);
            }
        }
    }

    /// Moves the entry at `i` up to its place and records every position it passes.
    fn sift_up(&mut self, mut i: usize) {
        let entry = self.heap[i];
        while i > 0 {
            let parent = (i - 1) / ARITY;
            let p = self.heap[parent];
            if !entry.less(&p) {
                break;
            }
            self.heap[i] = p;
            self.pos[p.slot as usize] = i as u32 + 1;
            i = parent;
        }
        self.heap[i] = entry;
        self.pos[entry.slot as usize] = i as u32 + 1;
    }

    /// Moves the entry at `i` down to its place and records every position it passes.
    fn sift_down(&mut self, mut i: usize) {
        let entry = self.heap[i];
        let n = self.heap.len();
        loop {
            let first = ARITY * i + 1;
            if first >= n {
                break;
            }
            let mut best = first;
            for c in first + 1..(first + ARITY).min(n) {
                if self.heap[c].less(&self.heap[best]) {
                    best = c;
                }
            }
            let b = self.heap[best];
            if !b.less(&entry) {
                break;
            }
            self.heap[i] = b;
            self.pos[b.slot as usize] = i as u32 + 1;
            i = best;
        }
        self.heap[i] = entry;
        self.pos[entry.slot as usize] = i as u32 + 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::collections::BTreeMap;

    /// `ordered_bits` sorts like `total_cmp` on values from every class (signed zeros,
    /// subnormals, infinities, NaNs of both signs).
    #[test]
    fn ordered_bits_is_total_cmp() {
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for _ in 0..200 {
            values.push(f64::from_bits(rng.random()));
            values.push(rng.random_range(-3.0..3.0));
        }
        for a in &values {
            for b in &values {
                assert_eq!(
                    ordered_bits(*a).cmp(&ordered_bits(*b)),
                    a.total_cmp(b),
                    "{a:e} vs {b:e}"
                );
            }
        }
    }

    /// A queue with its pages written in advance is empty, with every position "not queued".
    #[test]
    fn written_queue_starts_empty() {
        let mut heap = IndexedHeap::new_written(5_000);
        assert!(heap.pos.iter().all(|&p| p == 0));
        assert!(heap.pop().is_none());
        heap.insert_or_update(Entry::new(1.0, 1.0, 7, 4_999));
        heap.remove(4_999);
        assert!(heap.peek().is_none());
    }

    /// Random inserts, key changes and removals against a plain ordered map of the live keys:
    /// every pop is the map's smallest (key, node). Slots run against node order (slot 0 is the
    /// largest node) and nodes are sparse, so a heap that ordered ties by slot, or indexed its
    /// positions by node, fails here.
    #[test]
    fn pops_in_the_order_of_a_sorted_map_of_the_live_entries() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let slots = 300u32;
        let node_of = |slot: u32| (slots - 1 - slot) * 5 + 3;
        let mut heap = IndexedHeap::new(slots as usize);
        // Live entries by node, and the same ordered by (k1, k2, node) bits.
        let mut live: BTreeMap<u32, (u64, u64)> = BTreeMap::new();
        for step in 0..20_000 {
            let slot = rng.random_range(0..slots);
            let node = node_of(slot);
            match rng.random_range(0..10) {
                0..=5 => {
                    // Few distinct keys, so ties on k1 and on both keys are common.
                    let k1 = f64::from(rng.random_range(0..20u32)) * 0.5;
                    let k2 = f64::from(rng.random_range(0..4u32));
                    heap.insert_or_update(Entry::new(k1, k2, node, slot));
                    live.insert(node, (ordered_bits(k1), ordered_bits(k2)));
                }
                6 => {
                    heap.remove(slot);
                    live.remove(&node);
                }
                _ => {
                    let want = live
                        .iter()
                        .map(|(&n, &(a, b))| (a, b, n))
                        .min()
                        .map(|(_, _, n)| n);
                    let got = heap.pop().map(|e| e.node);
                    assert_eq!(got, want, "step {step}");
                    if let Some(n) = want {
                        live.remove(&n);
                    }
                }
            }
            assert_eq!(heap.heap.len(), live.len(), "step {step}");
        }
    }
}
