//! Graph search on the dense joint-space lattice: the [`Lattice`] (numbering, 26-neighbourhood,
//! free mask) and BFS, Dijkstra, A* and incremental LPA* over it, generic over edge-cost and
//! heuristic closures. Knows nothing of robots: what is free and what an edge costs come from
//! the caller. "No path" is a [`SearchOutcome`], not an error.

mod astar;
mod bfs;
mod dijkstra;
mod lattice;
#[cfg(test)]
mod lpa_reference;
mod lpastar;
mod outcome;
mod queue;
mod store;

#[cfg(test)]
mod differential_tests;

pub use astar::astar;
pub use bfs::bfs;
pub use dijkstra::dijkstra;
pub use lattice::{Lattice, LatticeError};
pub use lpastar::{EdgeCost, Heuristic, LpaStar};
pub use outcome::{Path, SearchOutcome, SearchStats, path_cost};
