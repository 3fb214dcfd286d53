//! One arm's step against another arm's step over the same tick, certified: the cull chain that
//! both time-aware strategies (`schedule` beyond two arms and `priority`) run for every step
//! of an arm against every arm already timed. Owns only that chain, not the trajectories.

use crate::collision::{ArmCollider, ball_gap, certify_pair};
use crate::geometry::BoundingBall;
use crate::robot::motion::certified;

/// The balls of one arm at both ends of a step: the ball enclosing the whole arm and one ball
/// per shape.
#[derive(Clone, Copy)]
pub(super) struct StepBalls<'p> {
    /// Enclosing balls at the step's start and end.
    pub hulls: (&'p BoundingBall, &'p BoundingBall),
    /// Per-shape balls at the step's start and end.
    pub shapes: (&'p [BoundingBall], &'p [BoundingBall]),
}

/// Whether the balls alone certify that two arms stay `margin` apart over a step in which
/// their shapes move by `delta` in all (both arms' motion bounds): the enclosing balls first,
/// then the closest pair of shape balls. No exact distance is computed.
pub(super) fn culled(a: StepBalls<'_>, b: StepBalls<'_>, delta: f64, margin: f64) -> bool {
    let g0 = ball_gap(a.hulls.0, b.hulls.0);
    let g1 = ball_gap(a.hulls.1, b.hulls.1);
    if certified(g0, g1, delta, margin) {
        return true;
    }
    let l0 = closest_balls(a.shapes.0, b.shapes.0);
    let l1 = closest_balls(a.shapes.1, b.shapes.1);
    certified(l0, l1, delta, margin)
}

/// The rest of the chain once the exact clearances `d0`, `d1` at the step's ends are known: the
/// motion bound on them, else [`certify_pair`] with up to `depth` halvings. Arm `a` moves
/// `qa.0 → qa.1`, arm `b` moves `qb.0 → qb.1` over the same tick.
#[allow(clippy::too_many_arguments)]
pub(super) fn certified_with_ends(
    (ca, qa): (&ArmCollider<'_>, (&[f64], &[f64])),
    (cb, qb): (&ArmCollider<'_>, (&[f64], &[f64])),
    (d0, d1): (f64, f64),
    delta: f64,
    margin: f64,
    depth: u32,
) -> bool {
    if certified(d0, d1, delta, margin) {
        return true;
    }
    if d0 < margin || d1 < margin {
        return false;
    }
    certify_pair(ca, cb, qa, qb, d0, d1, depth)
}

/// The smallest gap (m) between any ball of `a` and any ball of `b`: a lower bound on the
/// distance between the two arms.
pub(super) fn closest_balls(a: &[BoundingBall], b: &[BoundingBall]) -> f64 {
    a.iter()
        .flat_map(|x| b.iter().map(move |y| ball_gap(x, y)))
        .fold(f64::INFINITY, f64::min)
}
