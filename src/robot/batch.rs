//! Forward kinematics of [`LANES`] configurations at once, in structure-of-arrays `f64x4`
//! lanes ([`super::lanes`]: compiled for the build's target and for AVX2, chosen at run time
//! by the caller), with rotation matrices; the spherical-wrist singularity measures per lane;
//! and the proven bound [`BatchChain::pose_error_m`] on how far a batched pose is from the
//! scalar [`Robot::forward_kinematics_into`] one. It does not pose shapes or decide verdicts
//! (that is `collision::BatchChecker`).
//!
//! # Why f64x4
//! f32x8 would double the lanes, but an f32 pose is off by ~`1e-7·S` (S the scene scale, ~5 m:
//! 0.5 µm), so every pair within a few µm of its margin, and every flange origin whose f32
//! rounding is not certain, would fall back; and the C-space stores the f32 rounding of the
//! *f64* flange origin, which an f32 chain cannot reproduce. In f64 the bound below is ~1e-12 m
//! and fallbacks are rare (see the tests), and an AVX2 CPU runs each `f64x4` operation as
//! one 256-bit instruction (SSE2, the portable copy: two 128-bit ones).
//!
//! Every function between `collision::BatchChecker`'s entry points and the lane operations
//! is `#[inline(always)]`, and the small matrix products are written out without closures,
//! so the AVX2 entry points compile all of it with AVX2 (a call left out of line would run
//! in the default build's instructions); the kinematics and the singularity measures have
//! AVX2 copies of their own ([`BatchChain::forward_kinematics_avx2`],
//! [`BatchChain::singularity_avx2`]) that the checker's AVX2 copy calls.
//!
//! # The pose bound
//! Standard model: every `+ − × /` and `sqrt` is `fl(x∘y) = (x∘y)(1+δ)`, `|δ| <= u = 2⁻⁵³`
//! (no fused multiply-add is assumed; where the target fuses, the error is smaller). Both paths
//! compute a chain of `n = dof` joint steps from the base; frame `k` has a rotation `R_k`
//! (scalar: a unit quaternion, here: a 3×3 matrix) and a translation `t_k`.
//!
//! - Per joint step the rotation picks up a new error of at most `c_R·u` in operator norm
//!   (relative to the exact product of the exact factors): here the angle's sin/cos (`wide`'s
//!   `sin_cos`, Agner Fog's VCL polynomial with a three-part Cody–Waite reduction; measured
//!   at most `2u` (one ulp of 1) from std's for `|θ| <= 1e3` rad; [`lane_sin_cos`] is that
//!   polynomial with the quadrant found in f64, assumed `<= 4u`, so `2·4u` in Frobenius norm for the
//!   two entries of each), the constant joint rotation read once from its quaternion (`<= 12u`)
//!   and its entries within `4u` of `0` or `±1` snapped to them (`<= 3·4u` in Frobenius norm:
//!   a DH joint's `Rx(α)` then has its exact zeros and ones, whose products are skipped), and
//!   two 3×3 products (`γ₃ = 3u/(1−3u)` per entry, `<= 3·3u` in Frobenius norm each; a skipped
//!   term is a product with an exact `0` or `±1`, so the sum is the dense one up to the sign of
//!   a zero): `c_R <= 8 + 12 + 12 + 18 = 50`. In the scalar path the half-angle `sin_cos` (`< 1u` each), the
//!   quaternion product (`γ₄` per component) and the quaternion's action on a vector
//!   (`<= 12u`) give `c_R <= 30`. Errors compose additively to first order: after `k` steps a
//!   rotation is within `k·c_R·u` of the exact one (the norms of the factors are `1 + O(u)`).
//! - Translations: `t_{k+1} = t_k + R_k·v_k` (`v_k` the joint's fixed offset) adds
//!   `‖ΔR_k‖·|v_k| + c_t·u·(|t_k| + |v_k|)` with `c_t <= 6` (matrix–vector, here) or `<= 20`
//!   (quaternion rotation, scalar), and a posed point `t_n + R_n·x` adds the same for `x`.
//! - With `S = |t_base| + Σ|v_k| + |flange offset| + max |x|` (every body-frame core point,
//!   rectangle corners included, the wrist centre and the flange) every `|t_k|`, `|v_k|`, `|x|`
//!   is at most `S`, so each path is within `(n+2)·(c_R + c_t)·u·S` of the exact pose and the
//!   two within the sum: `|p_batch − p_scalar| <= (n+2)·(50+6+30+20)·u·S <= 110·(n+2)·u·S`.
//!   For `n = 6` and `S ≈ 4.8` m (the shipped robots at a base 1.4 m from the origin) this
//!   is `4.7e-13` m; the tests measured at most `7.2e-15` m on 10⁶ configurations.
//!
//! [`BatchChain::pose_error_m`] uses `1000×` that (with a floor of `1e-9` m): `1e-9` m for the
//! shipped robots, and a rotation (unit axis) bound [`BatchChain::rotation_error`] of
//! `max(1e-9, 1000·110·(n+2)·u)`. The tests measure the actual gap on 10⁶ random
//! configurations per robot (it is ~1e-15 m) and the sin/cos error itself. A lane whose angle
//! `|q + offset|` exceeds [`MAX_LANE_ANGLE_RAD`] (where the measured sin/cos error was not
//! checked) is marked out of range, and its caller must use the scalar path.

use nalgebra::{Isometry3, Matrix3, Vector3};

use super::lanes::{each3, each4, f64x4};
use super::{Robot, RobotError};

/// Configurations per batch: the lanes of `f64x4`.
pub const LANES: usize = 4;

/// Largest `|q + offset|` (rad) a lane may have; beyond it the lane is out of range (the
/// sin/cos error bound was measured up to here).
pub const MAX_LANE_ANGLE_RAD: f64 = 1e3;

/// Unit roundoff of f64.
const UNIT_ROUNDOFF: f64 = f64::EPSILON / 2.0;

/// First-order constant of the pose bound (module doc: `c_R + c_t` of both paths, rounded up).
const POSE_BOUND_CONSTANT: f64 = 110.0;

/// Entries of a joint's fixed rotation within this of `0`, `1` or `−1` are snapped to it (`4u`;
/// module doc).
const SNAP: f64 = 4.0 * UNIT_ROUNDOFF;

/// Safety factor on the derived bound.
const SAFETY_FACTOR: f64 = 1000.0;

/// Smallest bound used, whatever the derivation gives (m for poses, 1 for axes).
const BOUND_FLOOR: f64 = 1e-9;

/// A 3-vector in lanes.
pub type Vec4x3 = [f64x4; 3];

/// A rigid frame in lanes: `rotation[r][c]` (row `r`, column `c`) and `translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneFrame {
    /// Rotation matrix, row-major.
    pub rotation: [[f64x4; 3]; 3],
    /// Translation (m).
    pub translation: Vec4x3,
}

impl LaneFrame {
    /// The same frame in every lane.
    pub fn splat(frame: &Isometry3<f64>) -> LaneFrame {
        let m = frame.rotation.to_rotation_matrix().into_inner();
        let t = frame.translation.vector;
        LaneFrame {
            rotation: std::array::from_fn(|r| std::array::from_fn(|c| f64x4::splat(m[(r, c)]))),
            translation: std::array::from_fn(|r| f64x4::splat(t[r])),
        }
    }

    /// `R·x + t` for a body-frame point `x` (m), the same in every lane.
    #[inline(always)]
    pub fn transform_point(&self, x: &[f64; 3]) -> Vec4x3 {
        let [r0, r1, r2] = row_times_vector(&self.rotation, x);
        let t = &self.translation;
        [r0 + t[0], r1 + t[1], r2 + t[2]]
    }

    /// `R·v` for a body-frame vector `v`.
    #[inline(always)]
    pub fn transform_vector(&self, v: &[f64; 3]) -> Vec4x3 {
        row_times_vector(&self.rotation, v)
    }

    /// As [`LaneFrame::transform_point`], skipping the terms of `x`'s exact zeros: the same
    /// value up to the sign of a zero (`r·0 = ±0` and `y + ±0 = y` for `y ≠ 0`, exactly).
    #[inline(always)]
    pub fn transform_sparse_point(&self, x: &SparseVec) -> Vec4x3 {
        match self.sparse_product(x) {
            Some(v) => [
                v[0] + self.translation[0],
                v[1] + self.translation[1],
                v[2] + self.translation[2],
            ],
            None => self.translation,
        }
    }

    /// As [`LaneFrame::transform_vector`], sparse as [`LaneFrame::transform_sparse_point`].
    #[inline(always)]
    pub fn transform_sparse_vector(&self, x: &SparseVec) -> Vec4x3 {
        self.sparse_product(x).unwrap_or([f64x4::ZERO; 3])
    }

    /// `R·x` over `x`'s nonzero coordinates, summed in ascending order as the dense sum;
    /// `None` for a zero `x`.
    #[inline(always)]
    fn sparse_product(&self, x: &SparseVec) -> Option<Vec4x3> {
        let r = &self.rotation;
        let mut terms = x.terms[..x.len].iter();
        let &(c, v) = terms.next()?;
        let v = f64x4::splat(v);
        let mut out = [r[0][c] * v, r[1][c] * v, r[2][c] * v];
        for &(c, v) in terms {
            let v = f64x4::splat(v);
            for (o, row) in out.iter_mut().zip(r) {
                *o += row[c] * v;
            }
        }
        Some(out)
    }

    /// The frame of one lane as an nalgebra rotation matrix and translation.
    pub fn lane(&self, lane: usize) -> (Matrix3<f64>, Vector3<f64>) {
        let m = Matrix3::from_fn(|r, c| self.rotation[r][c].as_array()[lane]);
        let t = Vector3::from_fn(|r, _| self.translation[r].as_array()[lane]);
        (m, t)
    }
}

/// `(sin x, cos x)` per lane: `wide`'s `sin_cos` (Agner Fog's VCL polynomials and three-part
/// Cody–Waite reduction, the same constants and operation order, never fused) with the
/// quadrant found in f64 instead of through 64-bit integer lanes, which SSE2 lacks (`wide`
/// emulates its `round_int` and 64-bit compares lane by lane there: three quarters of the
/// chain's time). `y = round(|x|·2/π)` by the `1.5·2⁵²` shift (exact for `|x| < 2⁵⁰`), its two
/// low bits by exact halvings. Valid, like the pose bound, for `|x| <=` [`MAX_LANE_ANGLE_RAD`]
/// (tested against std there); NaN for a non-finite `x`; any finite value beyond.
// The constants are wide's (VCL's) digits verbatim, so the polynomial is the measured one.
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub fn lane_sin_cos(x: f64x4) -> (f64x4, f64x4) {
    let c = f64x4::splat;
    let shift = c(6_755_399_441_055_744.0);
    let round = |v: f64x4| (v + shift) - shift;
    let sign = c(-0.0);
    let xa = x.abs();
    let y = round(xa * c(2.0 / std::f64::consts::PI));
    // floor(y/2) = round(y/2 − 1/4) for an integer y (no tie), so both bits are exact.
    let half = round(y * c(0.5) - c(0.25));
    let bit0 = y - half * c(2.0);
    let quarter = round(half * c(0.5) - c(0.25));
    let bit1 = half - quarter * c(2.0);
    let (swap, b1) = (bit0.simd_eq(c(1.0)), bit1.simd_eq(c(1.0)));

    let dp1 = c(7.853981554508209228515625E-1 * 2.);
    let dp2 = c(7.94662735614792836714E-9 * 2.);
    let dp3 = c(3.06161699786838294307E-17 * 2.);
    let r = ((xa - y * dp1) - y * dp2) - y * dp3;
    let r2 = r * r;
    let r4 = r2 * r2;
    // wide's `polynomial_5!`: (c3·x + c2)·x² + ((c5·x + c4)·x⁴ + (c1·x + c0)), x = r².
    let poly = |k: [f64; 6]| {
        (c(k[3]) * r2 + c(k[2])) * r4
            + ((c(k[5]) * r2 + c(k[4])) * (r4 * r4) + (c(k[1]) * r2 + c(k[0])))
    };
    let ps = poly([
        -1.66666666666666307295E-1,
        8.33333333332211858878E-3,
        -1.98412698295895385996E-4,
        2.75573136213857245213E-6,
        -2.50507477628578072866E-8,
        1.58962301576546568060E-10,
    ]);
    let pc = poly([
        4.16666666666665929218E-2,
        -1.38888888888730564116E-3,
        2.48015872888517045348E-5,
        -2.75573141792967388112E-7,
        2.08757008419747316778E-9,
        -1.13585365213876817300E-11,
    ]);
    let s = (r * r2) * ps + r;
    let co = r4 * pc + (c(1.0) - r2 * c(0.5));
    // sin: negative when bit 1 of the quadrant differs from the sign of x; cos: when
    // bit 0 differs from bit 1.
    let sin = swap.bitselect(co, s) ^ ((x ^ b1) & sign);
    let cos = swap.bitselect(s, co) ^ ((swap ^ b1) & sign);
    // `x − x` is 0 exactly for a finite x and NaN for ±∞ and NaN.
    #[allow(clippy::eq_op)]
    let finite = (x - x).simd_eq(f64x4::ZERO);
    let nan = c(f64::NAN);
    (finite.bitselect(sin, nan), finite.bitselect(cos, nan))
}

/// A body-frame vector or point without its exact-zero coordinates (most shape points and
/// DH offsets have one or two), for [`LaneFrame::transform_sparse_point`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SparseVec {
    /// `(coordinate, value)` of the nonzero coordinates, ascending; the first `len` are used.
    terms: [(usize, f64); 3],
    len: usize,
}

impl SparseVec {
    /// `x` without its exact zeros (a NaN coordinate is kept).
    pub fn new(x: &[f64; 3]) -> SparseVec {
        let mut out = SparseVec {
            terms: [(0, 0.0); 3],
            len: 0,
        };
        for (c, &v) in x.iter().enumerate() {
            if v != 0.0 {
                out.terms[out.len] = (c, v);
                out.len += 1;
            }
        }
        out
    }
}

/// A joint's fixed rotation as the lanes multiply it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FixedRotation {
    /// Every column is `±` a unit vector (a DH joint's `Rx(α)` for α a multiple of 90°, after
    /// snapping): column `c` of `R·P` is `±` column `source` of `R`, moved, not multiplied.
    SignedPermutation([(usize, bool); 3]),
    /// Any other rotation, row-major.
    Dense([[f64; 3]; 3]),
}

impl FixedRotation {
    /// The rotation `m` (row-major) with its entries [`snapped`].
    fn new(m: &[[f64; 3]; 3]) -> FixedRotation {
        let m: [[f64; 3]; 3] = m.map(|row| row.map(snapped));
        let column = |c: usize| -> Option<(usize, bool)> {
            let nonzero: Vec<usize> = (0..3).filter(|&r| m[r][c] != 0.0).collect();
            match nonzero[..] {
                [r] if m[r][c].abs() == 1.0 => Some((r, m[r][c] < 0.0)),
                _ => None,
            }
        };
        match (column(0), column(1), column(2)) {
            (Some(a), Some(b), Some(c)) => FixedRotation::SignedPermutation([a, b, c]),
            _ => FixedRotation::Dense(m),
        }
    }

    /// `r · self`, per lane.
    #[inline(always)]
    fn right_multiply(&self, r: &[[f64x4; 3]; 3]) -> [[f64x4; 3]; 3] {
        match self {
            FixedRotation::SignedPermutation(columns) => [
                permuted_row(&r[0], columns),
                permuted_row(&r[1], columns),
                permuted_row(&r[2], columns),
            ],
            FixedRotation::Dense(p) => [
                row_times(&r[0], p),
                row_times(&r[1], p),
                row_times(&r[2], p),
            ],
        }
    }
}

// The kernel's small matrix products are written out entry by entry (no closures): a
// closure called three times may not be inlined, and a call that is not inlined runs in the
// default build's instructions inside the AVX2 copy (`lanes::each3`).

/// `m · x` for a lane matrix `m` and a vector `x` the same in every lane, each entry summed
/// as `m[i][0]·x[0] + m[i][1]·x[1] + m[i][2]·x[2]`.
#[inline(always)]
fn row_times_vector(m: &[[f64x4; 3]; 3], x: &[f64; 3]) -> Vec4x3 {
    [
        m[0][0] * x[0] + m[0][1] * x[1] + m[0][2] * x[2],
        m[1][0] * x[0] + m[1][1] * x[1] + m[1][2] * x[2],
        m[2][0] * x[0] + m[2][1] * x[1] + m[2][2] * x[2],
    ]
}

/// The row `row · m`, entry `c` summed as `row[0]·m[0][c] + row[1]·m[1][c] + row[2]·m[2][c]`.
#[inline(always)]
fn row_times<T: Copy>(row: &[f64x4; 3], m: &[[T; 3]; 3]) -> [f64x4; 3]
where
    f64x4: std::ops::Mul<T, Output = f64x4>,
{
    [
        row[0] * m[0][0] + row[1] * m[1][0] + row[2] * m[2][0],
        row[0] * m[0][1] + row[1] * m[1][1] + row[2] * m[2][1],
        row[0] * m[0][2] + row[1] * m[1][2] + row[2] * m[2][2],
    ]
}

/// The row times a signed permutation: entry `c` is `±row[source]` for `columns[c]`.
#[inline(always)]
fn permuted_row(row: &[f64x4; 3], columns: &[(usize, bool); 3]) -> [f64x4; 3] {
    [
        signed_entry(row, columns[0]),
        signed_entry(row, columns[1]),
        signed_entry(row, columns[2]),
    ]
}

/// `±row[source]` (see [`permuted_row`]).
#[inline(always)]
fn signed_entry(row: &[f64x4; 3], (source, negate): (usize, bool)) -> f64x4 {
    let v = row[source];
    if negate { -v } else { v }
}

/// The row times `Rot_z(θ)` (`c = cos θ`, `s = sin θ`): columns 0 and 1 turn, 2 stays.
#[inline(always)]
fn turned_about_z(row: &[f64x4; 3], c: f64x4, s: f64x4) -> [f64x4; 3] {
    [row[0] * c + row[1] * s, row[1] * c - row[0] * s, row[2]]
}

/// `x` snapped to `0`, `1` or `−1` when within [`SNAP`] of it (a rotation entry read from a
/// quaternion: `cos 90°` comes out as ~`1e-16`).
fn snapped(x: f64) -> f64 {
    [0.0, 1.0, -1.0]
        .into_iter()
        .find(|v| (x - v).abs() <= SNAP)
        .unwrap_or(x)
}

/// One joint, prepared for the lanes: its fixed frame in the parent link as a matrix.
#[derive(Debug, Clone)]
struct LaneJoint {
    /// `parent_from_joint` rotation.
    rotation: FixedRotation,
    /// `parent_from_joint` translation (m).
    translation: SparseVec,
    axis: [f64; 3],
    sparse_axis: SparseVec,
    axis_is_z: bool,
    offset_rad: f64,
}

/// Link frames and the flange origin of [`LANES`] configurations, from
/// [`BatchChain::forward_kinematics`].
#[derive(Debug, Clone)]
pub struct BatchKinematics {
    /// `dof + 1` link body frames; `[0]` is the base.
    pub world_from_link: Vec<LaneFrame>,
    /// The flange (TCP) origin in the world (m).
    pub flange: Vec4x3,
    /// Per lane: every angle within [`MAX_LANE_ANGLE_RAD`] and finite, so the pose bound
    /// applies. A lane that is not must be decided by the scalar path.
    pub in_range: [bool; LANES],
    /// The joint values (rad) these frames are for, `q[joint][lane]`.
    pub q: Vec<[f64; LANES]>,
    /// Joints from this one on must be recomputed before the frames are valid (`0` after
    /// [`BatchKinematics::new`]: nothing computed yet).
    valid_below: usize,
}

impl BatchKinematics {
    /// Buffers for a chain of `dof` joints, nothing computed yet.
    pub fn new(dof: usize) -> BatchKinematics {
        let identity = LaneFrame::splat(&Isometry3::identity());
        BatchKinematics {
            world_from_link: vec![identity; dof + 1],
            flange: [f64x4::ZERO; 3],
            in_range: [false; LANES],
            q: vec![[f64::NAN; LANES]; dof],
            valid_below: 0,
        }
    }
}

/// Spherical-wrist singularity measures of one batch, each with the slack within which the
/// scalar [`Robot::singularity`] measure of the same lane may differ.
#[derive(Debug, Clone, Copy)]
pub struct LaneSingularity {
    /// Shoulder, elbow and wrist measures (as [`super::Singularity`]), per lane.
    pub measures: [[f64; LANES]; 3],
    /// Per measure and lane: the scalar measure is within this of the batched one; `+∞`
    /// when no bound is known (the lane is then undecided).
    pub slack: [[f64; LANES]; 3],
}

impl LaneSingularity {
    /// Per lane: `Some(true)` when the scalar `Robot::singularity(kin, threshold).kind` is
    /// surely `Some`, `Some(false)` when surely `None`, `None` when the slack does not tell.
    #[inline(always)]
    pub fn decide(&self, threshold: f64) -> [Option<bool>; LANES] {
        each4(|lane| {
            let mut all_above = true;
            for k in 0..3 {
                let (m, s) = (self.measures[k][lane], self.slack[k][lane]);
                if m < threshold - s {
                    return Some(true);
                }
                // False for NaN: then undecided.
                all_above &= m >= threshold + s;
            }
            all_above.then_some(false)
        })
    }
}

/// A robot's chain prepared for lanes, with its base placement and the proven error bounds.
#[derive(Debug, Clone)]
pub struct BatchChain {
    joints: Vec<LaneJoint>,
    world_from_base: LaneFrame,
    flange: [f64; 3],
    pose_error_m: f64,
    rotation_error: f64,
    derived_pose_error_m: f64,
    /// The wrist centre in link 5 and the shoulder length (m).
    wrist: Option<([f64; 3], f64)>,
}

/// `|v|` of a fixed-size vector.
fn norm3(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl BatchChain {
    /// `robot` at `world_from_base`. `extent_m` is the largest `|x|` of any body-frame point
    /// the caller will pose with these frames (the shapes' core points and rectangle corners);
    /// it enters the scale `S` of the bound.
    pub fn new(robot: &Robot, world_from_base: &Isometry3<f64>, extent_m: f64) -> BatchChain {
        let joints: Vec<LaneJoint> = robot
            .joints
            .iter()
            .map(|j| {
                let m = j
                    .parent_from_joint
                    .rotation
                    .to_rotation_matrix()
                    .into_inner();
                let t = j.parent_from_joint.translation.vector;
                let a = j.axis.as_ref();
                LaneJoint {
                    rotation: FixedRotation::new(&std::array::from_fn(|r| {
                        std::array::from_fn(|c| m[(r, c)])
                    })),
                    translation: SparseVec::new(&[t.x, t.y, t.z]),
                    axis: [a.x, a.y, a.z],
                    sparse_axis: SparseVec::new(&[a.x, a.y, a.z]),
                    axis_is_z: j.axis_is_z(),
                    offset_rad: j.offset_rad,
                }
            })
            .collect();
        let f = robot.link_n_from_flange.translation.vector;
        let flange = [f.x, f.y, f.z];
        let wrist = robot.wrist.as_ref().map(|w| {
            let c = w.center_in_link5;
            ([c.x, c.y, c.z], w.shoulder_length_m)
        });
        let wrist_extent = wrist.as_ref().map_or(0.0, |(c, _)| norm3(c));
        let scale = world_from_base.translation.vector.norm()
            + robot
                .joints
                .iter()
                .map(|j| j.parent_from_joint.translation.vector.norm())
                .sum::<f64>()
            + norm3(&flange)
            + extent_m.max(wrist_extent).max(norm3(&flange));
        let steps = (robot.dof() + 2) as f64;
        let derived = POSE_BOUND_CONSTANT * steps * UNIT_ROUNDOFF * scale;
        BatchChain {
            joints,
            world_from_base: LaneFrame::splat(world_from_base),
            flange,
            // NaN-safe: a NaN scale gives an infinite bound (every lane undecided).
            pose_error_m: if derived.is_nan() {
                f64::INFINITY
            } else {
                (SAFETY_FACTOR * derived).max(BOUND_FLOOR)
            },
            rotation_error: (SAFETY_FACTOR * POSE_BOUND_CONSTANT * steps * UNIT_ROUNDOFF)
                .max(BOUND_FLOOR),
            derived_pose_error_m: derived,
            wrist,
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// `E_pos` (m): a proven bound, with the safety factor, on `|p_batch − p_scalar|` for every
    /// link-frame origin, posed point within the extent, wrist centre and flange origin of an
    /// in-range lane (module doc).
    pub fn pose_error_m(&self) -> f64 {
        self.pose_error_m
    }

    /// The derived bound before the safety factor and floor (m), for reports.
    pub fn derived_pose_error_m(&self) -> f64 {
        self.derived_pose_error_m
    }

    /// As [`BatchChain::pose_error_m`] for unit vectors turned by a link rotation (joint axes,
    /// rectangle axes): dimensionless.
    pub fn rotation_error(&self) -> f64 {
        self.rotation_error
    }

    /// Frames of the configurations `q[joint][lane]` into `kin`, recomputing only from the
    /// first joint whose values differ (bit for bit) from those `kin` holds. Fails only when
    /// `q` does not have one entry per joint.
    #[inline(always)]
    pub fn forward_kinematics(
        &self,
        q: &[[f64; LANES]],
        kin: &mut BatchKinematics,
    ) -> Result<(), RobotError> {
        let n = self.dof();
        if q.len() != n {
            return Err(RobotError::JointCount {
                expected: n,
                got: q.len(),
            });
        }
        if kin.world_from_link.len() != n + 1 || kin.q.len() != n {
            *kin = BatchKinematics::new(n);
        }
        let same = |a: &[f64; LANES], b: &[f64; LANES]| {
            a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
        };
        let first = (0..n)
            .find(|&i| !same(&q[i], &kin.q[i]))
            .unwrap_or(n)
            .min(kin.valid_below);
        kin.world_from_link[0] = self.world_from_base;
        for (i, qi) in q.iter().enumerate().skip(first) {
            kin.q[i] = *qi;
            kin.world_from_link[i + 1] = self.joint_step(i, &kin.world_from_link[i], qi);
        }
        // Range of every angle (cheap; recomputed so a partial update cannot keep a stale flag).
        kin.in_range = [true; LANES];
        for (joint, qi) in self.joints.iter().zip(q) {
            for (flag, &v) in kin.in_range.iter_mut().zip(qi) {
                let angle = v + joint.offset_rad;
                *flag &= angle.abs() <= MAX_LANE_ANGLE_RAD;
            }
        }
        kin.flange = kin.world_from_link[n].transform_sparse_point(&SparseVec::new(&self.flange));
        kin.valid_below = n;
        Ok(())
    }

    /// Link `i + 1`'s frame from link `i`'s: the fixed joint frame, then the turn about the
    /// axis by `q + offset`.
    #[inline(always)]
    fn joint_step(&self, i: usize, world_from_link: &LaneFrame, q: &[f64; LANES]) -> LaneFrame {
        let joint = &self.joints[i];
        let r = &world_from_link.rotation;
        // world_from_joint = world_from_link * parent_from_joint (a DH joint's `Rx(α)` only
        // moves and negates columns).
        let rj = joint.rotation.right_multiply(r);
        let translation = world_from_link.transform_sparse_point(&joint.translation);
        let angle = f64x4::from(*q) + f64x4::splat(joint.offset_rad);
        let (s, c) = lane_sin_cos(angle);
        let rotation = if joint.axis_is_z {
            // rj · Rot_z(θ): columns 0 and 1 turn, column 2 stays.
            [
                turned_about_z(&rj[0], c, s),
                turned_about_z(&rj[1], c, s),
                turned_about_z(&rj[2], c, s),
            ]
        } else {
            // Rodrigues: Rot = c·I + s·[a]× + (1 − c)·a·aᵀ.
            let a = joint.axis;
            let one_c = f64x4::ONE - c;
            let k: [[f64x4; 3]; 3] = [
                [
                    c + one_c * (a[0] * a[0]),
                    one_c * (a[0] * a[1]) - s * a[2],
                    one_c * (a[0] * a[2]) + s * a[1],
                ],
                [
                    one_c * (a[1] * a[0]) + s * a[2],
                    c + one_c * (a[1] * a[1]),
                    one_c * (a[1] * a[2]) - s * a[0],
                ],
                [
                    one_c * (a[2] * a[0]) - s * a[1],
                    one_c * (a[2] * a[1]) + s * a[0],
                    c + one_c * (a[2] * a[2]),
                ],
            ];
            [
                row_times(&rj[0], &k),
                row_times(&rj[1], &k),
                row_times(&rj[2], &k),
            ]
        };
        LaneFrame {
            rotation,
            translation,
        }
    }

    /// [`BatchChain::forward_kinematics`] compiled for AVX2, as a function of its own (one
    /// function for the whole batched check ran out of vector registers).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    pub unsafe fn forward_kinematics_avx2(
        &self,
        q: &[[f64; LANES]],
        kin: &mut BatchKinematics,
    ) -> Result<(), RobotError> {
        self.forward_kinematics(q, kin)
    }

    /// [`BatchChain::singularity`] compiled for AVX2 (as `forward_kinematics_avx2`).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    pub unsafe fn singularity_avx2(&self, kin: &BatchKinematics) -> Option<LaneSingularity> {
        self.singularity(kin)
    }

    /// World axis `z_i` and origin `p_i` of joint `i` (0-based) per lane, as
    /// [`Robot::joint_axis`] defines them (from link `i + 1`'s frame).
    #[inline(always)]
    pub fn joint_axis(&self, kin: &BatchKinematics, i: usize) -> (Vec4x3, Vec4x3) {
        let link = &kin.world_from_link[i + 1];
        (
            link.transform_sparse_vector(&self.joints[i].sparse_axis),
            link.translation,
        )
    }

    /// The shoulder, elbow and wrist measures of [`Robot::singularity`] per lane, with the
    /// slack each may differ from the scalar one by. `None` without a spherical wrist.
    ///
    /// Slacks (with `E` = [`BatchChain::pose_error_m`], `E_r` = [`BatchChain::rotation_error`],
    /// `c` the wrist centre; `1e-12` absorbs the rounding of the measures themselves, whose
    /// inputs are normalised):
    /// - shoulder `|w|/L`, `w` the part of `v = c − p1` normal to `z1`: moving `v` by `2E` and
    ///   `z1` by `E_r` moves `|w|` by at most `2E + 2·E_r·|v|`; divided by `L`.
    /// - elbow `|u × v|/(|u||v|)` with `u = z2 × (c − p2)`: `|Δu| <= δu = E_r·|c − p2| + 2E`
    ///   (+ rounding), which turns `u` by at most `(π/2)·δu/(|u| − δu)`; the `|sin|` of the
    ///   angle between `u` and `v` moves by at most the sum of both turns. Only when
    ///   `|u| > 4δu + 1e-9` (and so for `v`); otherwise the lane is undecided.
    /// - wrist `|z4·(z5 × z6)|`: each axis moves by `E_r`, so the triple product by `<= 4·E_r`.
    #[inline(always)]
    pub fn singularity(&self, kin: &BatchKinematics) -> Option<LaneSingularity> {
        let (center, length) = self.wrist?;
        if self.dof() != 6 {
            return None;
        }
        let e = self.pose_error_m;
        let er = self.rotation_error;
        let c = kin.world_from_link[5].transform_sparse_point(&SparseVec::new(&center));
        let axis = |i: usize| self.joint_axis(kin, i);
        let (z1, p1) = axis(0);
        let (z2, p2) = axis(1);
        let (z3, p3) = axis(2);
        let (z4, _) = axis(3);
        let (z5, _) = axis(4);
        let (z6, _) = axis(5);
        let v = sub(&c, &p1);
        let along = dot(&z1, &v);
        let w: Vec4x3 = each3(|k| v[k] - z1[k] * along);
        let l = f64x4::splat(length);
        let shoulder = (norm(&w) / l).max(f64x4::ZERO).min(f64x4::ONE);
        let shoulder_slack =
            (f64x4::splat(2.0 * e) + f64x4::splat(2.0 * er) * norm(&v)) / l + f64x4::splat(1e-12);

        let c2 = sub(&c, &p2);
        let c3 = sub(&c, &p3);
        let col2 = cross(&z2, &c2);
        let col3 = cross(&z3, &c3);
        let (n2, n3) = (norm(&col2), norm(&col3));
        let elbow = (norm(&cross(&col2, &col3)) / (n2 * n3))
            .max(f64x4::ZERO)
            .min(f64x4::ONE);
        let rounding = f64x4::splat(1e-12);
        let du = f64x4::splat(er) * norm(&c2) + f64x4::splat(2.0 * e) + rounding * norm(&c2);
        let dv = f64x4::splat(er) * norm(&c3) + f64x4::splat(2.0 * e) + rounding * norm(&c3);
        let half_pi = f64x4::splat(std::f64::consts::FRAC_PI_2);
        let elbow_slack = half_pi * (du / (n2 - du) + dv / (n3 - dv)) + rounding;

        let triple = dot(&z4, &cross(&z5, &z6));
        let wrist = triple.abs().min(f64x4::ONE);
        let wrist_slack = 4.0 * er + 1e-12;

        let mut out = LaneSingularity {
            measures: [shoulder.to_array(), elbow.to_array(), wrist.to_array()],
            slack: [
                shoulder_slack.to_array(),
                elbow_slack.to_array(),
                [wrist_slack; LANES],
            ],
        };
        let (n2, n3, du, dv) = (n2.to_array(), n3.to_array(), du.to_array(), dv.to_array());
        for lane in 0..LANES {
            // `>` is false for NaN: such a lane has no bound.
            let room = n2[lane] > 4.0 * du[lane] + 1e-9 && n3[lane] > 4.0 * dv[lane] + 1e-9;
            if !room {
                out.slack[1][lane] = f64::INFINITY;
            }
            for k in 0..3 {
                if out.slack[k][lane].is_nan() {
                    out.slack[k][lane] = f64::INFINITY;
                }
            }
        }
        Some(out)
    }
}

#[inline(always)]
fn sub(a: &Vec4x3, b: &Vec4x3) -> Vec4x3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn dot(a: &Vec4x3, b: &Vec4x3) -> f64x4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross(a: &Vec4x3, b: &Vec4x3) -> Vec4x3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn norm(a: &Vec4x3) -> f64x4 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use nalgebra::{Point3, Translation3, Unit, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::test_support::kuka_toml;
    use super::*;

    /// The batch of `LANES` random in-limit configurations, `q[joint][lane]`.
    pub(crate) fn random_lanes(robot: &Robot, rng: &mut ChaCha8Rng) -> Vec<[f64; LANES]> {
        robot
            .joints
            .iter()
            .map(|j| std::array::from_fn(|_| rng.random_range(j.lower_rad..=j.upper_rad)))
            .collect()
    }

    fn urdf_robot() -> Robot {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_kr.urdf");
        Robot::from_file(&path).expect("shipped urdf")
    }

    /// The DH robot with every joint axis turned to a seeded random direction (so the
    /// Rodrigues branch runs), the wrist no longer spherical.
    fn tilted_robot(rng: &mut ChaCha8Rng) -> Robot {
        let mut robot = Robot::from_file(&kuka_toml()).expect("kuka dh file");
        for j in &mut robot.joints {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            j.axis = Unit::new_normalize(v);
        }
        robot.wrist = None;
        robot
    }

    /// Guards the sin/cos error the pose bound assumes (`<= 4u` against the true value): std's
    /// `sin_cos` is within 1 ulp of it, so [`lane_sin_cos`] must be within 3u of std over the
    /// lane range, on random angles and on the quadrant edges `k·π/4` (± a few ulps), where
    /// its f64 quadrant bits and signs switch. Non-finite angles give NaN.
    #[test]
    fn lane_sin_cos_is_within_three_unit_roundoffs_of_std() {
        let seed = 0x51c0_0001;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut worst = 0.0f64;
        for case in 0..600_000 {
            let scale = [1.0, 10.0, 100.0, MAX_LANE_ANGLE_RAD][case % 4];
            let x: [f64; LANES] = std::array::from_fn(|_| {
                if case % 3 == 0 {
                    let k = rng.random_range(-1273i64..=1273);
                    let edge = k as f64 * std::f64::consts::FRAC_PI_4;
                    edge + f64::from(rng.random_range(-4i32..=4)) * edge.abs().max(1.0) * 1e-16
                } else {
                    rng.random_range(-scale..=scale)
                }
            });
            let (s, c) = lane_sin_cos(f64x4::from(x));
            for (lane, &xi) in x.iter().enumerate() {
                let (ws, wc) = xi.sin_cos();
                worst = worst
                    .max((s.as_array()[lane] - ws).abs())
                    .max((c.as_array()[lane] - wc).abs());
            }
        }
        println!(
            "lane sin_cos vs std: max |error| = {worst:.3e} ({:.2} u)",
            worst / UNIT_ROUNDOFF
        );
        assert!(worst <= 3.0 * UNIT_ROUNDOFF, "seed {seed:#x}: {worst:e}");
        let (s, c) = lane_sin_cos(f64x4::from([
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
        ]));
        assert!(
            s.as_array()[..3]
                .iter()
                .chain(&c.as_array()[..3])
                .all(|v| v.is_nan())
        );
        assert_eq!((s.as_array()[3], c.as_array()[3]), (0.0, 1.0));
    }

    /// The largest gap between batched and scalar poses over `batches` random batches: link
    /// origins, flange, every link's rotation applied to the unit axes, and body points at
    /// the extent. Returns (worst position gap m, worst axis gap).
    fn worst_gap(robot: &Robot, base: &Isometry3<f64>, batches: usize, seed: u64) -> (f64, f64) {
        let extent = 1.5;
        let chain = BatchChain::new(robot, base, extent);
        let mut kin = BatchKinematics::new(robot.dof());
        let mut scalar = crate::robot::Kinematics::new(robot.dof());
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let body = [[extent, 0.0, 0.0], [0.0, -extent, 0.0], [0.6, 0.8, -0.9]];
        let (mut pos, mut rot) = (0.0f64, 0.0f64);
        let mut q = vec![0.0; robot.dof()];
        for _ in 0..batches {
            let lanes = random_lanes(robot, &mut rng);
            chain.forward_kinematics(&lanes, &mut kin).expect("fk");
            for lane in 0..LANES {
                for (qj, l) in q.iter_mut().zip(&lanes) {
                    *qj = l[lane];
                }
                robot
                    .forward_kinematics_into(base, &q, &mut scalar)
                    .expect("fk");
                for (frame, iso) in kin.world_from_link.iter().zip(&scalar.world_from_link) {
                    let (m, t) = frame.lane(lane);
                    pos = pos.max((t - iso.translation.vector).norm());
                    for x in &body {
                        let xb = m * Vector3::from(*x) + t;
                        let xs = iso * Point3::from(*x);
                        pos = pos.max((xb - xs.coords).norm());
                    }
                    for a in [Vector3::x(), Vector3::y(), Vector3::z()] {
                        rot = rot.max((m * a - iso.rotation * a).norm());
                    }
                }
                let f = Vector3::from_fn(|r, _| kin.flange[r].as_array()[lane]);
                pos = pos.max((f - scalar.world_from_flange.translation.vector).norm());
            }
        }
        (pos, rot)
    }

    /// Guards the pose bound: on 10⁶ random configurations of the DH robot, the URDF robot
    /// and a robot with tilted (non-z) axes, each at a moved and turned base, the batched
    /// poses stay within the *derived* bound (before the safety factor), far below `E_pos`.
    #[test]
    fn batched_poses_are_within_the_derived_bound_on_a_million_configurations() {
        let mut rng = ChaCha8Rng::seed_from_u64(0xba7c_0002);
        let base = Isometry3::from_parts(
            Translation3::new(1.2, -0.7, 0.3),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 2.3),
        );
        let robots = [
            ("dh", Robot::from_file(&kuka_toml()).expect("kuka dh file")),
            ("urdf", urdf_robot()),
            ("tilted", tilted_robot(&mut rng)),
        ];
        for (k, (what, robot)) in robots.iter().enumerate() {
            let chain = BatchChain::new(robot, &base, 1.5);
            let (pos, rot) = worst_gap(robot, &base, 250_000, 0xba7c_0010 + k as u64);
            println!(
                "{what}: worst position gap {pos:.3e} m (derived bound {:.3e}, E_pos {:.1e}), worst axis gap {rot:.3e} (bound {:.1e})",
                chain.derived_pose_error_m(),
                chain.pose_error_m(),
                chain.rotation_error()
            );
            assert!(pos <= chain.derived_pose_error_m(), "{what}: {pos:e}");
            assert!(
                rot <= chain.rotation_error() / SAFETY_FACTOR,
                "{what}: {rot:e}"
            );
        }
    }

    /// Guards the sparse products' payoff (a silent slowdown otherwise): after snapping, the
    /// DH robot's fixed joint rotations are `Rx(α)` for α ∈ {0°, 90°}: signed permutations,
    /// every entry an exact `0` or `±1`, so the products only move and negate lanes.
    #[test]
    fn dh_joint_rotations_are_snapped_to_exact_zeros_and_ones() {
        let robot = Robot::from_file(&kuka_toml()).expect("kuka dh file");
        let chain = BatchChain::new(&robot, &Isometry3::identity(), 1.0);
        for j in &chain.joints {
            assert!(
                matches!(j.rotation, FixedRotation::SignedPermutation(_)),
                "{j:?}"
            );
        }
        // And a rotation that is not one stays dense, unsnapped.
        let m = nalgebra::Rotation3::from_euler_angles(0.3, 0.0, 0.0).into_inner();
        let dense =
            FixedRotation::new(&std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])));
        assert!(matches!(dense, FixedRotation::Dense(p) if p[1][1] == m[(1, 1)]));
    }

    /// Only the joints from the first changed one are recomputed, and the result equals a
    /// fresh computation bit for bit.
    #[test]
    fn partial_recompute_equals_a_fresh_chain() {
        let robot = Robot::from_file(&kuka_toml()).expect("kuka dh file");
        let chain = BatchChain::new(&robot, &Isometry3::identity(), 1.0);
        let mut rng = ChaCha8Rng::seed_from_u64(0xba7c_0003);
        let mut kin = BatchKinematics::new(robot.dof());
        let mut q = random_lanes(&robot, &mut rng);
        chain.forward_kinematics(&q, &mut kin).expect("fk");
        for first in [5, 2, 0, 3] {
            for qj in q.iter_mut().skip(first) {
                *qj = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            }
            chain.forward_kinematics(&q, &mut kin).expect("fk");
            let mut fresh = BatchKinematics::new(robot.dof());
            chain.forward_kinematics(&q, &mut fresh).expect("fk");
            assert_eq!(kin.world_from_link, fresh.world_from_link, "first {first}");
            assert_eq!(kin.flange, fresh.flange);
        }
        let err = chain
            .forward_kinematics(&q[..5], &mut kin)
            .expect_err("5 joints for 6");
        assert!(matches!(
            err,
            RobotError::JointCount {
                expected: 6,
                got: 5
            }
        ));
    }

    /// The lane measures stay within their slacks of `Robot::singularity`'s on random
    /// configurations (and `decide` never contradicts the scalar kind).
    #[test]
    fn lane_singularity_measures_are_within_their_slacks() {
        let robot = Robot::from_file(&kuka_toml()).expect("kuka dh file");
        let base = Isometry3::translation(0.5, 0.2, 0.0);
        let chain = BatchChain::new(&robot, &base, 1.0);
        let mut kin = BatchKinematics::new(robot.dof());
        let mut rng = ChaCha8Rng::seed_from_u64(0xba7c_0004);
        let mut q = vec![0.0; 6];
        for _ in 0..20_000 {
            let lanes = random_lanes(&robot, &mut rng);
            chain.forward_kinematics(&lanes, &mut kin).expect("fk");
            let s = chain.singularity(&kin).expect("spherical wrist");
            let threshold = rng.random_range(0.0..0.9);
            let decided = s.decide(threshold);
            for lane in 0..LANES {
                for (qj, l) in q.iter_mut().zip(&lanes) {
                    *qj = l[lane];
                }
                let k = robot.forward_kinematics(&base, &q).expect("fk");
                let want = robot.singularity(&k, threshold).expect("wrist");
                for (m, (got, slack)) in [want.shoulder, want.elbow, want.wrist]
                    .iter()
                    .zip(s.measures.iter().zip(&s.slack))
                {
                    assert!((got[lane] - m).abs() <= slack[lane], "{} vs {m}", got[lane]);
                }
                if let Some(d) = decided[lane] {
                    assert_eq!(d, want.kind.is_some());
                }
            }
        }
    }
}
