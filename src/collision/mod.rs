//! The collision layer: arms posed as world-frame SSVs, the nearest pair with bounding-ball
//! culling, threshold tests, certified motion steps (static and arm against arm), per-class
//! clearances and the typed identities of the volumes in a pair. Everything that checks a
//! clearance (`cspace`, `coordination`, `sim`, `check`) goes through it. It owns no scene
//! model (that is `scene`), no lattice and no search.

pub mod batch;
mod certify;
mod clearance;
mod lane_distance;
mod nearest;
mod posed;
mod readiness;
mod refs;
#[cfg(test)]
pub(crate) mod test_support;
mod verdict;

pub use batch::{BatchChecker, BatchStats, SplatShapes};
pub use certify::{ArmCollider, StaticEnds, certify_pair};
pub use clearance::{
    ArmClearance, PairClearance, arm_arm_clearance, arm_arm_nearest, arm_obstacle_nearest,
    arm_self_nearest,
};
pub use nearest::{
    Shapes, all_pairs, any_closer_than, ball_gap, distance_or_gap, enclosing_ball, nearest_pair,
};
pub use posed::PosedArm;
pub use readiness::{Endpoint, EndpointReport, Problem, endpoint_reports};
pub use refs::{Named, ObstacleRef, ShapeRef, VolumeRef};
pub use verdict::{Verdict, VerdictLimits, scalar_verdict};
