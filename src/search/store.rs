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
}
