//! Dense per-node storage that starts at +infinity without touching memory, and the rank index
//! that lets a search store state only for the nodes it can ever visit.

/// A `Vec<f64>` whose entries all start at `f64::INFINITY`.
///
/// Stored as `bits ^ INF_BITS`, so the all-zero allocation (lazily zeroed pages from the OS)
/// means "infinity everywhere": creating one for 1.3 M nodes costs nothing until a page is used.
/// The encoding is exact for every f64.
#[derive(Clone)]
pub(crate) struct InfVec {
    bits: Vec<u64>,
}

const INF_BITS: u64 = 0x7ff0_0000_0000_0000;

impl InfVec {
    pub(crate) fn new(len: usize) -> Self {
        Self { bits: vec![0; len] }
    }

    #[inline]
    pub(crate) fn get(&self, i: u32) -> f64 {
        f64::from_bits(self.bits[i as usize] ^ INF_BITS)
    }

    #[inline]
    pub(crate) fn set(&mut self, i: u32, value: f64) {
        self.bits[i as usize] = value.to_bits() ^ INF_BITS;
    }
}

/// Two [`InfVec`]s interleaved (`pair(i).0` and `.1` side by side), for searches that read both
/// values of a node together (LPA*'s g and rhs): one cache line per node instead of two.
#[derive(Clone)]
pub(crate) struct InfPairVec {
    bits: Vec<[u64; 2]>,
}

impl InfPairVec {
    pub(crate) fn new(len: usize) -> Self {
        Self {
            bits: vec![[0; 2]; len],
        }
    }

    /// Like [`new`](Self::new), with every page written once now (with zeros, so every value
    /// is still +infinity). For a store the search will touch nearly everywhere: the pages
    /// are faulted in one tight loop, once each, instead of twice each during the search
    /// (a read maps the shared zero page, the first write then copies it).
    pub(crate) fn new_written(len: usize) -> Self {
        let mut store = Self::new(len);
        write_pages(&mut store.bits);
        store
    }

    /// The first value of `i`.
    #[inline]
    pub(crate) fn first(&self, i: u32) -> f64 {
        f64::from_bits(self.bits[i as usize][0] ^ INF_BITS)
    }

    /// The second value of `i`.
    #[inline]
    pub(crate) fn second(&self, i: u32) -> f64 {
        f64::from_bits(self.bits[i as usize][1] ^ INF_BITS)
    }

    /// Both values of `i`.
    #[inline]
    pub(crate) fn both(&self, i: u32) -> (f64, f64) {
        let [a, b] = self.bits[i as usize];
        (f64::from_bits(a ^ INF_BITS), f64::from_bits(b ^ INF_BITS))
    }

    #[inline]
    pub(crate) fn set_first(&mut self, i: u32, value: f64) {
        self.bits[i as usize][0] = value.to_bits() ^ INF_BITS;
    }

    #[inline]
    pub(crate) fn set_second(&mut self, i: u32, value: f64) {
        self.bits[i as usize][1] = value.to_bits() ^ INF_BITS;
    }
}

/// Writes a zero to one element of every 4 KiB page of `values`, without reading: faults each
/// page in once. The zero goes through `black_box` so the compiler cannot drop the stores as
/// redundant on zeroed memory.
pub(crate) fn write_pages<T: Copy + Default>(values: &mut [T]) {
    let per_page = (4096 / std::mem::size_of::<T>().max(1)).max(1);
    for v in values.iter_mut().step_by(per_page) {
        *v = std::hint::black_box(T::default());
    }
}

/// One word of a [`RankIndex`]: 64 nodes' stored flags and how many nodes before them are
/// stored. Together, so that a rank costs one cache line.
#[derive(Clone, Copy, Debug, Default)]
struct RankWord {
    bits: u64,
    before: u32,
}

/// The rank of each stored node among the stored nodes of `0..len`, in node order: slot
/// `rank(n)` of a store sized [`stored`](Self::stored) holds node `n`'s state.
///
/// A search builds it once from the lattice's free mask *as given*; nodes blocked later keep
/// their slots (blocking never frees a node, so the set only shrinks), and nodes never stored
/// have no slot (their state is the initial one forever). On the paper's C-spaces 30 % of the
/// nodes are free, so a store by rank is a third of the size of one by node. (It does not make
/// a search touch fewer pages: step 1 there reads nodes in about 1 500 of them per arm either
/// way, but a store by rank is small enough to be written in advance, see
/// [`InfPairVec::new_written`].)
#[derive(Clone, Debug)]
pub(crate) struct RankIndex {
    words: Vec<RankWord>,
    stored: u32,
}

impl RankIndex {
    /// The index of the nodes `i` with `mask[i]`, plus `extra` when it is below `mask.len()`.
    /// At most `u32::MAX` nodes (a lattice's limit).
    pub(crate) fn new(mask: &[bool], extra: Option<u32>) -> Self {
        let mut words: Vec<RankWord> = mask
            .chunks(64)
            .map(|chunk| RankWord {
                bits: chunk
                    .iter()
                    .enumerate()
                    .fold(0, |acc, (i, &b)| acc | (u64::from(b) << i)),
                before: 0,
            })
            .collect();
        if let Some(n) = extra.filter(|&n| (n as usize) < mask.len()) {
            words[n as usize / 64].bits |= 1 << (n % 64);
        }
        let mut stored = 0u32;
        for word in &mut words {
            word.before = stored;
            stored += word.bits.count_ones();
        }
        Self { words, stored }
    }

    /// How many nodes are stored: the size of a store by rank.
    pub(crate) fn stored(&self) -> usize {
        self.stored as usize
    }

    /// The slot of `node`, or `None` when it is not stored (or out of range).
    #[inline]
    pub(crate) fn slot(&self, node: u32) -> Option<u32> {
        let word = self.words.get(node as usize / 64)?;
        let bit = 1u64 << (node % 64);
        (word.bits & bit != 0).then(|| word.before + (word.bits & (bit - 1)).count_ones())
    }

    /// The slot of `node`, which the caller knows is stored (it is, or was, free): no check
    /// in release builds, so a node that is not stored gets its successor's slot.
    #[inline]
    pub(crate) fn slot_of_stored(&self, node: u32) -> u32 {
        debug_assert!(self.slot(node).is_some(), "node {node} is not stored");
        let word = self.words[node as usize / 64];
        word.before + (word.bits & ((1u64 << (node % 64)) - 1)).count_ones()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_infinite_and_round_trips_exactly() {
        let mut v = InfVec::new(4);
        assert_eq!(v.get(3), f64::INFINITY);
        for x in [0.0, -0.0, 1.5, f64::MIN_POSITIVE, 1e300] {
            v.set(1, x);
            assert_eq!(v.get(1).to_bits(), x.to_bits());
        }
    }

    #[test]
    fn pairs_start_infinite_and_keep_their_halves_apart() {
        let mut v = InfPairVec::new(3);
        assert_eq!(v.both(2), (f64::INFINITY, f64::INFINITY));
        for x in [0.0, -0.0, 1.5, f64::MIN_POSITIVE, 1e300] {
            v.set_first(1, x);
            v.set_second(1, -x);
            assert_eq!(v.first(1).to_bits(), x.to_bits());
            assert_eq!(v.second(1).to_bits(), (-x).to_bits());
            assert_eq!(v.first(0), f64::INFINITY);
            assert_eq!(v.second(2), f64::INFINITY);
        }
    }

    /// Writing the pages in advance must not change a value: every one is still +infinity
    /// (on a store several pages long, and on one shorter than a page).
    #[test]
    fn written_pages_stay_infinite() {
        for len in [0usize, 3, 255, 256, 257, 10_000] {
            let v = InfPairVec::new_written(len);
            assert_eq!(v.bits.len(), len);
            for i in 0..len as u32 {
                assert_eq!(
                    v.both(i),
                    (f64::INFINITY, f64::INFINITY),
                    "len {len} node {i}"
                );
            }
        }
    }

    /// Slots against a plain count of the stored nodes before each node, on masks whose
    /// lengths sit on and around the 64-node words, with and without an extra node (in range,
    /// already stored, out of range).
    #[test]
    fn slots_are_ranks_among_the_stored_nodes() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for len in [0usize, 1, 2, 63, 64, 65, 127, 128, 129, 1000] {
            for density in [0.0, 0.1, 0.5, 0.9, 1.0] {
                let mask: Vec<bool> = (0..len).map(|_| rng.random_bool(density)).collect();
                let extras = [
                    None,
                    Some(0),
                    Some(len as u32 / 2),
                    Some(len as u32),
                    Some(u32::MAX),
                ];
                for extra in extras {
                    let index = RankIndex::new(&mask, extra);
                    let stored = |n: usize| mask[n] || extra == Some(n as u32);
                    let mut count = 0u32;
                    for n in 0..len {
                        let want = stored(n).then_some(count);
                        assert_eq!(
                            index.slot(n as u32),
                            want,
                            "len {len} extra {extra:?} node {n}"
                        );
                        if let Some(slot) = want {
                            assert_eq!(index.slot_of_stored(n as u32), slot);
                            count += 1;
                        }
                    }
                    assert_eq!(index.stored(), count as usize, "len {len} extra {extra:?}");
                    for n in [len as u32, len as u32 + 64, u32::MAX] {
                        assert_eq!(index.slot(n), None, "len {len}: node {n} out of range");
                    }
                }
            }
        }
    }
}
