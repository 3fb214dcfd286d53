//! Sphere-swept-volume geometry: the primitives and closed-form minimum distances between them.
//! Knows nothing about robots or scenes; every function works on primitives in one common frame.

mod distance;
// The closed forms' degeneracy cut-offs, shared with the batched lane distances.
pub(crate) use distance::{PARALLEL_SIN_SQUARED, ZERO_LENGTH_SQUARED};
pub mod fit;
mod mesh;
mod ssv;

pub use distance::{
    SsvDistance, distance_line_line, distance_line_rect, distance_point_line, distance_point_point,
    distance_point_rect, distance_rect_rect, distance_ssv_ssv,
};
pub use mesh::TriMesh;
pub use ssv::{BoundingBall, LineSsv, PointSsv, RectSsv, Ssv};
