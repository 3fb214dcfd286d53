//! Dense per-node storage that starts at +infinity without touching memory.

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
}
