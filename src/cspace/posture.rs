//! Postures: the part of a node's verdict that lattice axis 0 cannot change, cached per
//! coordinates of axes 1 and 2.
//!
//! Where the rule's `s` is clamped (to 0 or to 1), every rule joint takes exactly its start
//! (or goal) value, bit for bit, so the nodes of one `(c1, c2)` and one clamp side share every
//! joint value except axis 0's: their *posture* (joints other than axis 0's). On the paper
//! arms 63 % of the checked nodes lie there (267 529 of 421 694 at 1°). Two parts of the
//! verdict depend on the posture only, in exact arithmetic:
//! - the self verdict, when no self pair's relative pose depends on axis 0's joint: the joint
//!   is not between the pair's links, or it is the first joint after the near shape's link
//!   and that shape's core lies on the joint's axis (the paper arms' base column stands on
//!   axis 1, so turning joint 1 moves the far shape around a volume that the turn maps onto
//!   itself);
//! - the singularity verdict of a spherical wrist, when axis 0 samples joint 1: the three
//!   measures (wrist centre's distance from axis 1, the elbow's angle, the wrist's triple
//!   product) are unchanged by a rigid turn of the whole arm about axis 1.
//!
//! So the first node of a posture that a worker checks decides it for all others, *robustly*:
//! the posture is "blocked" only when some clearance is below its margin by more than
//! `SWEEP_SLACK`, "clear" only when every clearance exceeds its margin by that much, and the
//! same for the singularity measures against the threshold; otherwise it is "undecided" and
//! every node of it is checked as before. Computed at another turn of axis 0, the same
//! distance differs only by rounding (f64 at metre scale: far below 1e-9 m) plus, for a near
//! shape whose core is within [`ON_AXIS_REACH_M`] of the axis, that reach times the turn: both
//! far below the slack, so a robust class is the exact verdict at every node of the posture.
//! The cached class never depends on which node decided it, so the C-space is the same for
//! every thread count and claim order.

use crate::geometry::Ssv;
use crate::robot::Robot;
use crate::robot::motion::core_reach_from_axis;

/// Largest distance (m) of a near shape's core from axis 0's joint axis, times the joint's
/// lattice span, for its pair to count as independent of that joint: a turn moves the core
/// by at most this, which stays far below `SWEEP_SLACK` (1e-6 m).
pub(super) const ON_AXIS_REACH_M: f64 = 1e-8;

/// The class of one part (self pairs, or singularity) of a posture, two bits each.
pub(super) const UNKNOWN: u8 = 0;
pub(super) const BLOCKED: u8 = 1;
pub(super) const CLEAR: u8 = 2;
pub(super) const UNDECIDED: u8 = 3;

/// The clamp side of a node whose `s` is clamped (0: at the start, 1: at the goal), else
/// [`NO_POSTURE`].
pub(super) const NO_POSTURE: u8 = 2;

/// Which side `s` is clamped to, if it is (`s == 0.0` also holds for `-0.0`, which gives the
/// same joint values).
pub(super) fn side(s: f64) -> u8 {
    if s == 0.0 {
        0
    } else if s == 1.0 {
        1
    } else {
        NO_POSTURE
    }
}

/// Whether the clearance of every self pair is independent of joint `axis0` (the joint of
/// lattice axis 0, which turns through at most `span_rad`): see the module docs.
pub(super) fn self_pairs_ignore(
    robot: &Robot,
    pairs: &[(usize, usize)],
    axis0: usize,
    span_rad: f64,
) -> bool {
    pairs.iter().all(|&(i, k)| {
        let (a, b) = (&robot.shapes[i], &robot.shapes[k]);
        let (near, from, to) = if a.link <= b.link {
            (&a.ssv, a.link, b.link)
        } else {
            (&b.ssv, b.link, a.link)
        };
        if !(from..to).contains(&axis0) {
            return true;
        }
        axis0 == from && on_axis(robot, near, axis0, span_rad)
    })
}

/// Whether `near` (a shape on joint `j`'s parent link) lies on joint `j`'s axis, closely
/// enough that a turn of `span_rad` moves its core by at most [`ON_AXIS_REACH_M`].
fn on_axis(robot: &Robot, near: &Ssv, j: usize, span_rad: f64) -> bool {
    let joint = &robot.joints[j];
    // In the joint frame the axis passes through the origin along `joint.axis`.
    let in_joint = near.transformed(&joint.parent_from_joint.inverse());
    let reach = core_reach_from_axis(&in_joint, &joint.axis);
    reach * span_rad.abs() <= ON_AXIS_REACH_M
}

/// Whether the singularity verdict is independent of joint `axis0`: a spherical wrist (the
/// three measures are invariant under a turn of the whole arm about axis 1) and `axis0` is
/// joint 1 (0-based 0).
pub(super) fn singularity_ignores(robot: &Robot, axis0: usize) -> bool {
    axis0 == 0 && robot.spherical_wrist().is_some()
}

/// One worker's classes of the postures of one arm: per clamp side and `(c1, c2)`, the self
/// class in bits 0–1 and the singularity class in bits 2–3: two bytes per `(c1, c2)` and
/// worker, beside the 13 that the worker's per-unit scratch already takes.
///
/// Interior nodes (`s` strictly between 0 and 1) share no posture exactly, but with the
/// planning joints fixed a clearance moves by at most `rate·|Δs|` (the pair's far shape turning
/// about each rule joint by `|goal − start|·|Δs|`): a self class decided at `s_ref` with every
/// pair's room (how far beyond its margin plus `SWEEP_SLACK` the clearance is known to be, or
/// below it for the blocking pair) holds while `|s − s_ref| <= min room / rate` (clear) or
/// `< room / rate` (blocked). One entry per `(c1, c2)`, the latest decision: 16 more bytes.
#[derive(Debug, Default)]
pub(super) struct Postures {
    classes: Vec<u8>,
    /// Per `(c1, c2)`: `[s_ref, radius]`, radius `> 0` clear within it, `< 0` blocked within
    /// its magnitude, `0` none.
    interior: Vec<[f64; 2]>,
    plane: usize,
}

impl Postures {
    /// Sized for `plane` coordinates `(c1, c2)` per side, all unknown; keeps what it knows
    /// when the size is unchanged.
    pub(super) fn ensure(&mut self, plane: usize) {
        if self.plane != plane || self.classes.len() != 2 * plane {
            self.plane = plane;
            self.classes = vec![0; 2 * plane];
            self.interior = vec![[0.0, 0.0]; plane];
        }
    }

    /// The self verdict (true: blocked) of an interior node at `at` with rule value `s`,
    /// when the latest decision there covers it.
    #[inline]
    pub(super) fn interior(&self, at: usize, s: f64) -> Option<bool> {
        let [s_ref, radius] = self.interior[at];
        let ds = (s - s_ref).abs();
        if radius > 0.0 && ds <= radius {
            Some(false)
        } else if radius < 0.0 && ds < -radius {
            Some(true)
        } else {
            None
        }
    }

    /// Records the self decision at `at` and `s`: `class` with `radius` (robust classes only).
    pub(super) fn set_interior(&mut self, at: usize, s: f64, class: u8, radius: f64) {
        let radius = match class {
            CLEAR if radius > 0.0 => radius,
            BLOCKED if radius > 0.0 => -radius,
            _ => 0.0,
        };
        self.interior[at] = [s, radius];
    }

    /// The key of coordinates `at = c1·dims[2] + c2` on clamp side `side`, if clamped.
    #[inline]
    pub(super) fn key(&self, side: u8, at: usize) -> Option<usize> {
        (side < NO_POSTURE).then(|| usize::from(side) * self.plane + at)
    }

    #[inline]
    pub(super) fn self_class(&self, key: usize) -> u8 {
        self.classes[key] & 3
    }

    #[inline]
    pub(super) fn singular_class(&self, key: usize) -> u8 {
        (self.classes[key] >> 2) & 3
    }

    pub(super) fn set_self(&mut self, key: usize, class: u8) {
        self.classes[key] = (self.classes[key] & !3) | class;
    }

    pub(super) fn set_singular(&mut self, key: usize, class: u8) {
        self.classes[key] = (self.classes[key] & !(3 << 2)) | (class << 2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{LineSsv, Ssv};

    fn paper_robot() -> Robot {
        Robot::from_file(&crate::robot::test_support::kuka_toml()).expect("shipped robot")
    }

    #[test]
    fn the_paper_arm_qualifies_for_both_parts() {
        let robot = paper_robot();
        let pairs = robot.self_collision_pairs();
        // The base column's pairs span joint 1; the column stands on axis 1.
        assert!(pairs.iter().any(|&(i, _)| robot.shapes[i].link == 0));
        assert!(self_pairs_ignore(&robot, &pairs, 0, 6.0));
        assert!(singularity_ignores(&robot, 0));
        // Axis 0 on joint 2: the shoulder's pairs span it and it does not stand on axis 2.
        assert!(!self_pairs_ignore(&robot, &pairs, 1, 1.0));
        assert!(!singularity_ignores(&robot, 1));
    }

    #[test]
    fn a_base_shape_off_axis_1_depends_on_joint_1() {
        let mut robot = paper_robot();
        let pairs = robot.self_collision_pairs();
        let base = robot
            .shapes
            .iter()
            .position(|s| s.link == 0)
            .expect("base shape");
        let Ssv::Line(line) = robot.shapes[base].ssv else {
            panic!("the base column is a line")
        };
        for (offset, ignores) in [(0.0, true), (1e-9, true), (1e-6, false), (0.1, false)] {
            robot.shapes[base].ssv = Ssv::Line(LineSsv {
                a: line.a + nalgebra::Vector3::new(offset, 0.0, 0.0),
                b: line.b,
                radius: line.radius,
            });
            assert_eq!(
                self_pairs_ignore(&robot, &pairs, 0, 6.0),
                ignores,
                "offset {offset} m"
            );
        }
    }

    #[test]
    fn sides_are_the_exact_ends_only() {
        assert_eq!(side(0.0), 0);
        assert_eq!(side(-0.0), 0);
        assert_eq!(side(1.0), 1);
        assert_eq!(side(1e-300), NO_POSTURE);
        assert_eq!(side(1.0 - f64::EPSILON), NO_POSTURE);
        assert_eq!(side(0.5), NO_POSTURE);
    }
}
