//! Sphere-swept-volume geometry: the primitives and closed-form minimum distances between them.
//! Knows nothing about robots or scenes; every function works on primitives in one common frame.

mod ssv;

pub use ssv::{LineSsv, PointSsv, RectSsv, Ssv};
