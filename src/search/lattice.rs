//! The dense joint-space lattice: node numbering, coordinates, 3^D − 1 neighbourhood, free mask.

use thiserror::Error;

/// Why a [`Lattice`] could not be built.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum LatticeError {
    /// Only 1 to 4 dimensions are supported (the neighbour tables grow as 4^D).
    #[error("unsupported lattice dimension {dimension} (supported: 1 to 4)")]
    UnsupportedDimension {
        /// The dimension asked for.
        dimension: usize,
    },
    /// Every axis needs at least one cell.
    #[error("lattice axis {axis} has zero cells")]
    EmptyAxis {
        /// 0-based axis index.
        axis: usize,
    },
    /// Node indices are `u32`, so the cell count must fit in one.
    #[error("lattice has {cells} cells, more than u32 can index")]
    TooManyCells {
        /// The product of the axis sizes.
        cells: u128,
    },
    /// The free mask must have one entry per cell.
    #[error("free mask has {got} entries, lattice has {expected} cells")]
    MaskLength {
        /// Lattice cells.
        expected: usize,
        /// Mask entries.
        got: usize,
    },
}

/// A dense D-dimensional grid of nodes `0..len()`, each with a free/blocked flag.
///
/// Node index of coordinates `c` is `c[0] + dims[0] * (c[1] + dims[1] * (c[2] + ...))`
/// (axis 0 varies fastest). Two nodes are adjacent when their coordinates differ by at most
/// one on every axis and they are not equal: 26 neighbours in 3-D for interior cells.
/// Neighbours are always listed in increasing order of node index.
#[derive(Debug, Clone, PartialEq)]
pub struct Lattice<const D: usize = 3> {
    dims: [usize; D],
    strides: [usize; D],
    free: Vec<bool>,
    /// Index deltas of in-bounds neighbours, concatenated per boundary class.
    deltas: Vec<i64>,
    /// `deltas[class_start[k]..class_start[k + 1]]` belongs to boundary class `k`.
    class_start: Vec<usize>,
}

/// Per-axis boundary state used to pick the neighbour table.
const INTERIOR: usize = 0;
const AT_LOW: usize = 1;
const AT_HIGH: usize = 2;
const AT_BOTH: usize = 3;

impl<const D: usize> Lattice<D> {
    /// A lattice with every cell free.
    pub fn new(dims: [usize; D]) -> Result<Self, LatticeError> {
        let cells = checked_cells(&dims)?;
        Self::build(dims, vec![true; cells])
    }

    /// A lattice with the given free mask (`free[node]` is true when the node may be visited).
    pub fn with_free(dims: [usize; D], free: Vec<bool>) -> Result<Self, LatticeError> {
        let cells = checked_cells(&dims)?;
        if free.len() != cells {
            return Err(LatticeError::MaskLength {
                expected: cells,
                got: free.len(),
            });
        }
        Self::build(dims, free)
    }

    fn build(dims: [usize; D], free: Vec<bool>) -> Result<Self, LatticeError> {
        let mut strides = [0usize; D];
        let mut stride = 1usize;
        for (axis, s) in strides.iter_mut().enumerate() {
            *s = stride;
            stride *= dims[axis];
        }
        let classes = 4usize.pow(D as u32);
        let mut deltas = Vec::new();
        let mut class_start = Vec::with_capacity(classes + 1);
        let offsets = 3usize.pow(D as u32);
        for class in 0..classes {
            class_start.push(deltas.len());
            // Every offset in {-1, 0, 1}^D except zero that stays inside the lattice for this
            // class; sorted below so neighbours come in increasing index order.
            'offset: for code in 0..offsets {
                let mut delta = 0i64;
                let mut rest = code;
                let mut all_zero = true;
                for (axis, &stride) in strides.iter().enumerate() {
                    let step = (rest % 3) as i64 - 1;
                    rest /= 3;
                    let state = (class >> (2 * axis)) & 3;
                    let blocked = match step {
                        -1 => state == AT_LOW || state == AT_BOTH,
                        1 => state == AT_HIGH || state == AT_BOTH,
                        _ => false,
                    };
                    if blocked {
                        continue 'offset;
                    }
                    all_zero &= step == 0;
                    delta += step * stride as i64;
                }
                if !all_zero {
                    deltas.push(delta);
                }
            }
        }
        class_start.push(deltas.len());
        for k in 0..classes {
            deltas[class_start[k]..class_start[k + 1]].sort_unstable();
        }
        Ok(Self {
            dims,
            strides,
            free,
            deltas,
            class_start,
        })
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; D] {
        self.dims
    }

    /// Number of nodes (free or blocked).
    pub fn len(&self) -> usize {
        self.free.len()
    }

    /// Never true for a built lattice (every axis has a cell); here for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.free.is_empty()
    }

    /// Node index of `coords`, or `None` when any coordinate is out of range.
    pub fn index(&self, coords: [usize; D]) -> Option<u32> {
        let mut index = 0usize;
        for ((&c, &dim), &stride) in coords.iter().zip(&self.dims).zip(&self.strides) {
            if c >= dim {
                return None;
            }
            index += c * stride;
        }
        Some(index as u32)
    }

    /// Coordinates of `node`, or `None` when `node >= len()`.
    pub fn coords(&self, node: u32) -> Option<[usize; D]> {
        if !self.contains(node) {
            return None;
        }
        let mut rest = node as usize;
        let mut coords = [0usize; D];
        for (c, &dim) in coords.iter_mut().zip(&self.dims) {
            *c = rest % dim;
            rest /= dim;
        }
        Some(coords)
    }

    /// True when `node` is a valid index.
    pub fn contains(&self, node: u32) -> bool {
        (node as usize) < self.free.len()
    }

    /// True when `node` is in range and free.
    pub fn is_free(&self, node: u32) -> bool {
        self.free.get(node as usize).copied().unwrap_or(false)
    }

    /// Marks `node` free or blocked; out-of-range nodes are ignored.
    pub fn set_free(&mut self, node: u32, free: bool) {
        if let Some(cell) = self.free.get_mut(node as usize) {
            *cell = free;
        }
    }

    /// The free mask, indexed by node.
    pub fn free_mask(&self) -> &[bool] {
        &self.free
    }

    /// Number of free nodes.
    pub fn free_count(&self) -> usize {
        self.free.iter().filter(|&&f| f).count()
    }

    /// True when `a` and `b` are distinct in-range nodes that differ by at most 1 on every axis.
    pub fn are_adjacent(&self, a: u32, b: u32) -> bool {
        match (self.coords(a), self.coords(b)) {
            (Some(ca), Some(cb)) => {
                a != b && ca.iter().zip(cb.iter()).all(|(&x, &y)| x.abs_diff(y) <= 1)
            }
            _ => false,
        }
    }

    /// Index deltas of the in-bounds neighbours of `node` (which must be in range).
    #[inline]
    fn deltas_of(&self, node: u32) -> &[i64] {
        let mut rest = node as usize;
        let mut class = 0usize;
        for axis in 0..D {
            let dim = self.dims[axis];
            let c = rest % dim;
            rest /= dim;
            let state = match (c == 0, c + 1 == dim) {
                (false, false) => INTERIOR,
                (true, false) => AT_LOW,
                (false, true) => AT_HIGH,
                (true, true) => AT_BOTH,
            };
            class |= state << (2 * axis);
        }
        &self.deltas[self.class_start[class]..self.class_start[class + 1]]
    }

    /// In-bounds neighbours of `node` (free or not), in increasing index order; empty when
    /// `node` is out of range.
    pub fn neighbours(&self, node: u32) -> impl Iterator<Item = u32> + '_ {
        let deltas: &[i64] = if self.contains(node) {
            self.deltas_of(node)
        } else {
            &[]
        };
        deltas.iter().map(move |&d| (i64::from(node) + d) as u32)
    }

    /// Calls `visit` on each free in-bounds neighbour of `node`, in increasing index order.
    /// Does nothing when `node` is out of range. The hot loop of every search.
    #[inline]
    pub fn for_each_free_neighbour(&self, node: u32, mut visit: impl FnMut(u32)) {
        if !self.contains(node) {
            return;
        }
        for &d in self.deltas_of(node) {
            let nb = (i64::from(node) + d) as usize;
            if self.free[nb] {
                visit(nb as u32);
            }
        }
    }
}

fn checked_cells<const D: usize>(dims: &[usize; D]) -> Result<usize, LatticeError> {
    if D == 0 || D > 4 {
        return Err(LatticeError::UnsupportedDimension { dimension: D });
    }
    let mut cells: u128 = 1;
    for (axis, &dim) in dims.iter().enumerate() {
        if dim == 0 {
            return Err(LatticeError::EmptyAxis { axis });
        }
        cells = cells.saturating_mul(dim as u128);
    }
    if cells > u128::from(u32::MAX) {
        return Err(LatticeError::TooManyCells { cells });
    }
    Ok(cells as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force neighbours from coordinates, to check the boundary-class tables.
    fn brute_neighbours(lattice: &Lattice<3>, node: u32) -> Vec<u32> {
        let mut out: Vec<u32> = (0..lattice.len() as u32)
            .filter(|&other| lattice.are_adjacent(node, other))
            .collect();
        out.sort_unstable();
        out
    }

    #[test]
    fn neighbour_tables_match_brute_force_on_every_cell_and_shape() {
        for dims in [
            [1, 1, 1],
            [1, 2, 3],
            [3, 1, 2],
            [2, 2, 2],
            [4, 3, 5],
            [1, 1, 4],
        ] {
            let lattice = Lattice::new(dims).unwrap();
            for node in 0..lattice.len() as u32 {
                let got: Vec<u32> = lattice.neighbours(node).collect();
                assert_eq!(
                    got,
                    brute_neighbours(&lattice, node),
                    "dims {dims:?} node {node}"
                );
            }
        }
    }

    #[test]
    fn interior_cell_has_26_neighbours() {
        let lattice = Lattice::new([3, 3, 3]).unwrap();
        let centre = lattice.index([1, 1, 1]).unwrap();
        assert_eq!(lattice.neighbours(centre).count(), 26);
    }

    #[test]
    fn index_and_coords_round_trip() {
        let lattice = Lattice::new([4, 3, 5]).unwrap();
        for node in 0..lattice.len() as u32 {
            let c = lattice.coords(node).unwrap();
            assert_eq!(lattice.index(c), Some(node));
        }
        assert_eq!(lattice.index([4, 0, 0]), None);
        assert_eq!(lattice.coords(60), None);
        assert_eq!(lattice.index([1, 2, 3]), Some(1 + 4 * (2 + 3 * 3)));
    }

    #[test]
    fn free_neighbours_skip_blocked_cells() {
        let mut lattice = Lattice::new([3, 3, 3]).unwrap();
        let centre = lattice.index([1, 1, 1]).unwrap();
        lattice.set_free(0, false);
        let mut seen = Vec::new();
        lattice.for_each_free_neighbour(centre, |nb| seen.push(nb));
        assert_eq!(seen.len(), 25);
        assert!(!seen.contains(&0));
    }

    #[test]
    fn other_dimensions_work() {
        let line = Lattice::new([5]).unwrap();
        assert_eq!(line.neighbours(2).collect::<Vec<_>>(), vec![1, 3]);
        let plane = Lattice::new([3, 3]).unwrap();
        assert_eq!(plane.neighbours(4).count(), 8);
        let hyper = Lattice::new([3, 3, 3, 3]).unwrap();
        assert_eq!(hyper.neighbours(40).count(), 80);
    }

    #[test]
    fn invalid_shapes_are_errors() {
        assert_eq!(
            Lattice::new([2, 0, 2]).unwrap_err(),
            LatticeError::EmptyAxis { axis: 1 }
        );
        assert!(matches!(
            Lattice::new([1 << 11, 1 << 11, 1 << 11]),
            Err(LatticeError::TooManyCells { .. })
        ));
        assert_eq!(
            Lattice::with_free([2, 2, 2], vec![true; 7]).unwrap_err(),
            LatticeError::MaskLength {
                expected: 8,
                got: 7
            }
        );
        assert!(Lattice::<5>::new([1; 5]).is_err());
    }
}
