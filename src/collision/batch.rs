//! The batched collision kernel: verdicts of [`LANES`] configurations of one arm at once, equal
//! to the scalar f64 verdict ([`scalar_verdict`]) bit for bit by proof. Lanes are posed by
//! `robot::batch` (whose `E_pos` bounds their distance from the scalar poses), culled by their
//! bounding balls in SIMD, and decided with a slack; a lane that the slack cannot decide is
//! recomputed by the scalar path. The same posing, culling and slack answer "is any shape
//! closer than a threshold to these shapes" per lane ([`BatchChecker::any_closer_than`], the
//! coordination's conflict-region floods against another arm's pose). It does not build
//! lattices or know which arm the other shapes belong to.
//!
//! # Why the verdicts are exact
//! Let `E = E_pos` ([`BatchChain::pose_error_m`]) and `ρ = 1e-9` m the rounding of
//! `distance_ssv_ssv` (documented in `geometry/distance.rs`). Each path's posed cores are
//! within `E` of the exactly posed ones (the bound is the sum of the two paths' errors, so it
//! bounds each), and a core distance is 1-Lipschitz in each core's points, so:
//! - an exact distance computed on a lane's poses is within `2E + 2ρ` of the scalar one
//!   (point and line pairs are computed in lanes by `lane_distance`, bit for bit
//!   `distance_ssv_ssv` on the lane's poses, so the same `ρ`; pairs with a rectangle lane by
//!   lane with `distance_ssv_ssv` itself);
//! - a ball gap computed here is at most the exact-pose ball gap plus `2E` plus its own
//!   rounding (`< ρ`), and the exact-pose ball gap is at most the exact-pose distance, which
//!   is at most the scalar distance plus `2E + ρ`. Against an obstacle the "gap" is the
//!   distance from the shape's ball centre to the obstacle's core (segment, rectangle: a large
//!   platform's own ball would cull nothing) minus both radii, the same kind of lower bound.
//!
//! With `slack = 4E + 2ρ` a (lane, pair) is *clear* when its gap or distance is
//! `>= margin + slack`, *blocked* when its distance is `< margin − slack`, else *undecided*
//! (NaN included). A lane's category (self, then obstacle) is blocked when any pair is
//! blocked, clear when all are clear; otherwise the lane goes to the scalar path, and so does
//! a lane whose singularity measures are within their slacks of the threshold
//! ([`crate::robot::batch::LaneSingularity::decide`]), a lane out of the bound's angle
//! range, and every lane of a robot without a spherical wrist that reaches the singularity
//! check.

use nalgebra::{Isometry3, Point3};

use crate::geometry::{BoundingBall, LineSsv, PointSsv, RectSsv, Ssv, distance_ssv_ssv};
use crate::robot::batch::{BatchChain, BatchKinematics, LANES, LaneFrame, SparseVec, Vec4x3};
use crate::robot::lanes::{Simd, each3, f64x4};
use crate::robot::{Kinematics, RobotError};
use crate::scene::Arm;

use super::lane_distance::{
    distance_line_line_lanes, distance_point_line_lanes, distance_point_point_lanes,
};
use super::nearest::Shapes;
use super::posed::PosedArm;
use super::verdict::{Verdict, VerdictLimits, scalar_verdict};

/// Rounding of `distance_ssv_ssv` (m), as documented in `geometry/distance.rs`.
const DISTANCE_ROUNDING_M: f64 = 1e-9;

/// Safety factor on the derived pose bound for the f32 flange origins
/// ([`BatchChecker::tcp_f32_if_certain`]): the bound is first order and the tests measure
/// gaps ~90× below it; 16 covers the second-order terms (`O(n²u²S)`, ~1e-28 m) many times.
pub const TCP_SAFETY_FACTOR: f64 = 16.0;

/// A robot shape in its link frame with its link-frame bounding ball.
#[derive(Debug, Clone)]
struct LaneShape {
    link: usize,
    ssv: Ssv,
    ball_radius: f64,
    /// The body-frame points (and axes) posed per batch, without their zero coordinates:
    /// point `[centre, –, –]`, line `[a, b, ball centre]`, rect `[centre, axis 0, axis 1]`.
    body: [SparseVec; 3],
}

/// A shape posed in lanes: its core points (point: `[centre, –]`, line: `[a, b]`, rect:
/// `[centre, –]`), a rectangle's axes, and its ball centre.
#[derive(Debug, Clone, Copy)]
struct PosedLanes {
    points: [Vec4x3; 2],
    axes: [Vec4x3; 2],
    ball: Vec4x3,
}

impl PosedLanes {
    /// A world-frame shape, the same in every lane.
    fn splat(ssv: &Ssv) -> PosedLanes {
        let v = |x: &nalgebra::Vector3<f64>| -> Vec4x3 { [x.x, x.y, x.z].map(f64x4::splat) };
        let zero: Vec4x3 = [f64x4::ZERO; 3];
        let (points, axes) = match ssv {
            Ssv::Point(s) => ([v(&s.center.coords), zero], [zero; 2]),
            Ssv::Line(s) => ([v(&s.a.coords), v(&s.b.coords)], [zero; 2]),
            Ssv::Rect(s) => ([v(&s.center.coords), zero], [v(&s.axes[0]), v(&s.axes[1])]),
        };
        PosedLanes {
            points,
            axes,
            ball: points[0],
        }
    }
}

/// Per lane, `distance_ssv_ssv(a, b).distance` of two shapes posed in lanes (`a_ssv`, `b_ssv`
/// give their kinds and radii), bit for bit (`lane_distance`); `None` for a pair with a
/// rectangle, which the caller computes lane by lane.
#[inline(always)]
fn shape_distance_lanes(a_ssv: &Ssv, a: &PosedLanes, b_ssv: &Ssv, b: &PosedLanes) -> Option<f64x4> {
    let [a0, a1] = &a.points;
    let [b0, b1] = &b.points;
    Some(match (a_ssv, b_ssv) {
        (Ssv::Point(x), Ssv::Point(y)) => distance_point_point_lanes(a0, x.radius, b0, y.radius),
        (Ssv::Point(x), Ssv::Line(y)) => distance_point_line_lanes(a0, x.radius, b0, b1, y.radius),
        // `distance_ssv_ssv` swaps a line–point pair: the point's radius goes first.
        (Ssv::Line(x), Ssv::Point(y)) => distance_point_line_lanes(b0, y.radius, a0, a1, x.radius),
        (Ssv::Line(x), Ssv::Line(y)) => {
            distance_line_line_lanes(a0, a1, x.radius, b0, b1, y.radius)
        }
        _ => return None,
    })
}

/// Counters of what the kernel did, for tests and benchmarks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BatchStats {
    /// Lanes checked.
    pub lanes: u64,
    /// Lanes recomputed by the scalar path.
    pub fallback_lanes: u64,
    /// Exact (lane, pair) distances computed after the ball cull.
    pub exact_distances: u64,
    /// Flange origins whose f32 rounding was not certain and were recomputed.
    pub tcp_recomputed: u64,
}

/// Verdicts of one arm's configurations, [`LANES`] at a time, against fixed obstacles, self
/// pairs and margins.
#[derive(Debug, Clone)]
pub struct BatchChecker<'a> {
    arm: &'a Arm,
    chain: BatchChain,
    kin: BatchKinematics,
    shapes: Vec<LaneShape>,
    posed: Vec<PosedLanes>,
    obstacles: Vec<Ssv>,
    /// The obstacles' cores in every lane (as [`PosedLanes`]), for the lane distances.
    obstacle_lanes: Vec<PosedLanes>,
    pairs: Vec<(usize, usize)>,
    /// The order the self pairs are tried in: a pair that blocks a lane moves one place
    /// forward, so the pairs that usually block (upper arm–forearm) are tried first and a
    /// batch is decided after fewer exact distances. The category verdict does not depend on
    /// the order (any blocked pair blocks), only the work does.
    pair_order: Vec<usize>,
    /// Per obstacle: its bounding ball (centre in every lane, radius m) when it is not a
    /// point, a cheaper first cull than the distance to its core.
    obstacle_balls: Vec<Option<(Vec4x3, f64)>>,
    obstacle_margins_m: Vec<f64>,
    pair_margins_m: Vec<f64>,
    threshold: f64,
    slack_m: f64,
    scalar: PosedArm,
    scalar_kin: Kinematics,
    stats: BatchStats,
    /// The frame of a shape whose link has none (it stays where it is).
    identity: LaneFrame,
    /// The instructions the lanes run ([`BatchChecker::with_simd`]).
    simd: Simd,
}

/// `|x|` of a point.
fn norm_of(p: &Point3<f64>) -> f64 {
    p.coords.norm()
}

impl<'a> BatchChecker<'a> {
    /// A checker for `arm` against world-frame `obstacles`, with the self pairs `pairs` (shape
    /// indices), a margin per shape (`obstacle_margins_m`, one per robot shape) and per pair,
    /// and the singularity `threshold`. The lengths should match; a missing margin counts as `−∞`
    /// (never blocked), as the scalar reference, which zips them, never compares it.
    pub fn new(
        arm: &'a Arm,
        obstacles: &[Ssv],
        pairs: &[(usize, usize)],
        obstacle_margins_m: &[f64],
        pair_margins_m: &[f64],
        threshold: f64,
    ) -> BatchChecker<'a> {
        let robot = &arm.robot;
        let shapes: Vec<LaneShape> = robot
            .shapes
            .iter()
            .map(|s| {
                let ball = s.ssv.bounding_ball();
                let c = [ball.center.x, ball.center.y, ball.center.z];
                let sp = |x: &Point3<f64>| SparseVec::new(&[x.x, x.y, x.z]);
                let sv = |x: &nalgebra::Vector3<f64>| SparseVec::new(&[x.x, x.y, x.z]);
                let body = match &s.ssv {
                    Ssv::Point(p) => [sp(&p.center); 3],
                    Ssv::Line(l) => [sp(&l.a), sp(&l.b), SparseVec::new(&c)],
                    Ssv::Rect(r) => [sp(&r.center), sv(&r.axes[0]), sv(&r.axes[1])],
                };
                LaneShape {
                    body,
                    link: s.link,
                    ssv: s.ssv,
                    ball_radius: ball.radius,
                }
            })
            .collect();
        let extent = robot
            .shapes
            .iter()
            .map(|s| match &s.ssv {
                Ssv::Point(p) => norm_of(&p.center),
                Ssv::Line(l) => norm_of(&l.a).max(norm_of(&l.b)),
                Ssv::Rect(r) => norm_of(&r.center) + r.half_extents[0] + r.half_extents[1],
            })
            .fold(0.0, f64::max);
        let chain = BatchChain::new(robot, &arm.world_from_base, extent);
        let slack_m = 4.0 * chain.pose_error_m() + 2.0 * DISTANCE_ROUNDING_M;
        let zero: Vec4x3 = [f64x4::ZERO; 3];
        // Extra margins are ignored and missing ones are −∞ (see `Self::new`'s doc).
        let pad = |m: &[f64], n: usize| -> Vec<f64> {
            (0..n)
                .map(|i| m.get(i).copied().unwrap_or(f64::NEG_INFINITY))
                .collect()
        };
        BatchChecker {
            arm,
            kin: BatchKinematics::new(robot.dof()),
            posed: vec![
                PosedLanes {
                    points: [zero; 2],
                    axes: [zero; 2],
                    ball: zero,
                };
                shapes.len()
            ],
            obstacle_margins_m: pad(obstacle_margins_m, shapes.len()),
            pair_margins_m: pad(pair_margins_m, pairs.len()),
            shapes,
            obstacle_lanes: obstacles.iter().map(PosedLanes::splat).collect(),
            obstacle_balls: obstacles
                .iter()
                .map(|o| match o {
                    Ssv::Point(_) => None,
                    _ => {
                        let b = o.bounding_ball();
                        let c = [b.center.x, b.center.y, b.center.z].map(f64x4::splat);
                        Some((c, b.radius))
                    }
                })
                .collect(),
            pair_order: (0..pairs.len()).collect(),
            obstacles: obstacles.to_vec(),
            pairs: pairs.to_vec(),
            threshold,
            slack_m,
            chain,
            scalar: PosedArm::empty(arm),
            scalar_kin: Kinematics::new(robot.dof()),
            stats: BatchStats::default(),
            identity: LaneFrame::splat(&Isometry3::identity()),
            simd: Simd::detect(),
        }
    }

    /// The same checker running `simd`'s instructions; `None` when this CPU cannot run them.
    /// The answers are the same for every choice (the lane operations round alike); only the
    /// speed differs. [`BatchChecker::new`] takes [`Simd::detect`]'s.
    pub fn with_simd(mut self, simd: Simd) -> Option<BatchChecker<'a>> {
        if !Simd::available().contains(&simd) {
            return None;
        }
        self.simd = simd;
        Some(self)
    }

    /// The instructions the lanes run.
    pub fn simd(&self) -> Simd {
        self.simd
    }

    /// The slack (m) of the clear/blocked decisions: `4·E_pos + 2e-9`.
    pub fn slack_m(&self) -> f64 {
        self.slack_m
    }

    /// The lanes' chain and its error bounds.
    pub fn chain(&self) -> &BatchChain {
        &self.chain
    }

    /// The frames of the last batch.
    pub fn kinematics(&self) -> &BatchKinematics {
        &self.kin
    }

    /// What the checker did so far.
    pub fn stats(&self) -> BatchStats {
        self.stats
    }

    /// Verdicts of the configurations `q[joint][lane]`, each equal to [`scalar_verdict`] of
    /// that lane. Consecutive calls that share the first joints' values (a C-space row along
    /// its last axis) recompute only the frames from the first changed joint on. Fails only
    /// when `q` does not have one entry per joint.
    pub fn verdicts(&mut self, q: &[[f64; LANES]]) -> Result<[Verdict; LANES], RobotError> {
        match self.simd {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `simd` is `Avx2` only where the CPU has AVX2 (`Simd::detect`,
            // `with_simd`).
            Simd::Avx2 => unsafe { self.verdicts_avx2(q) },
            _ => self.verdicts_lanes::<false>(q),
        }
    }

    /// [`BatchChecker::verdicts`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn verdicts_avx2(&mut self, q: &[[f64; LANES]]) -> Result<[Verdict; LANES], RobotError> {
        self.verdicts_lanes::<true>(q)
    }

    /// [`BatchChecker::verdicts`] in the instructions of the caller (inlined into each).
    #[inline(always)]
    fn verdicts_lanes<const AVX2: bool>(
        &mut self,
        q: &[[f64; LANES]],
    ) -> Result<[Verdict; LANES], RobotError> {
        self.forward_kinematics::<AVX2>(q)?;
        self.pose_in::<AVX2>();
        self.stats.lanes += LANES as u64;
        let mut verdicts = [Verdict::Free; LANES];
        let mut active: u32 = 0;
        let mut fallback: u32 = 0;
        for (lane, &ok) in self.kin.in_range.iter().enumerate() {
            if ok {
                active |= 1 << lane;
            } else {
                fallback |= 1 << lane;
            }
        }
        let undecided = self.self_phase::<AVX2>(&mut verdicts, &mut active);
        fallback |= undecided;
        active &= !undecided;
        let undecided = self.obstacle_phase::<AVX2>(&mut verdicts, &mut active);
        fallback |= undecided;
        active &= !undecided;
        if active != 0 && self.arm.robot.dof() > 0 {
            match self.singularity::<AVX2>() {
                Some(s) => {
                    for (lane, decided) in s.decide(self.threshold).into_iter().enumerate() {
                        if active & (1 << lane) == 0 {
                            continue;
                        }
                        match decided {
                            Some(true) => verdicts[lane] = Verdict::Singular,
                            Some(false) => {}
                            None => fallback |= 1 << lane,
                        }
                    }
                }
                None => fallback |= active,
            }
        }
        for (lane, verdict) in verdicts.iter_mut().enumerate() {
            if fallback & (1 << lane) != 0 {
                *verdict = self.scalar_lane(lane)?;
            }
        }
        Ok(verdicts)
    }

    /// As [`BatchChecker::verdicts`] for [`LANES`] configurations given one by one.
    pub fn verdicts_of(
        &mut self,
        configs: [&[f64]; LANES],
    ) -> Result<[Verdict; LANES], RobotError> {
        let n = self.arm.robot.dof();
        if let Some(bad) = configs.iter().find(|c| c.len() != n) {
            return Err(RobotError::JointCount {
                expected: n,
                got: bad.len(),
            });
        }
        let q: Vec<[f64; LANES]> = (0..n)
            .map(|j| std::array::from_fn(|lane| configs[lane][j]))
            .collect();
        self.verdicts(&q)
    }

    /// The flange origin of `lane` in the last batch rounded to f32, when it is certainly the
    /// f32 rounding of the scalar f64 origin: both ends of `x ± e` round to the same f32
    /// (rounding is monotone, and the scalar origin lies between them), else `None`. `e` is
    /// [`TCP_SAFETY_FACTOR`] times the derived bound ([`BatchChain::derived_pose_error_m`],
    /// ~5e-13 m for the shipped robots) rather than `E_pos` with its `1e-9` m floor: a
    /// coordinate is uncertain only within `e` of an f32 rounding boundary, so far fewer
    /// origins are recomputed.
    pub fn tcp_f32_if_certain(&self, lane: usize) -> Option<[f32; 3]> {
        if !self.kin.in_range.get(lane).copied().unwrap_or(false) {
            return None;
        }
        let e = TCP_SAFETY_FACTOR * self.chain.derived_pose_error_m();
        let mut out = [0.0f32; 3];
        for (o, axis) in out.iter_mut().zip(&self.kin.flange) {
            let x = axis.as_array()[lane];
            let (lo, hi) = ((x - e) as f32, (x + e) as f32);
            // False for NaN.
            if lo != hi {
                return None;
            }
            *o = lo;
        }
        Some(out)
    }

    /// The f32 rounding of the scalar f64 flange origin of `lane` in the last batch: from the
    /// lanes when certain ([`BatchChecker::tcp_f32_if_certain`]), else by scalar kinematics.
    pub fn tcp_f32(&mut self, lane: usize) -> Result<[f32; 3], RobotError> {
        if let Some(t) = self.tcp_f32_if_certain(lane) {
            return Ok(t);
        }
        self.stats.tcp_recomputed += 1;
        let q: Vec<f64> = self.kin.q.iter().map(|j| j[lane % LANES]).collect();
        self.arm.robot.forward_kinematics_into(
            &self.arm.world_from_base,
            &q,
            &mut self.scalar_kin,
        )?;
        let t = self.scalar_kin.world_from_flange.translation.vector;
        Ok([t.x as f32, t.y as f32, t.z as f32])
    }

    /// Robot shape `shape` of `lane` in the last batch, posed by the lanes (within
    /// `E_pos` of the scalar pose in every core point).
    pub fn posed_ssv(&self, shape: usize, lane: usize) -> Ssv {
        let at = |v: &Vec4x3| {
            Point3::new(
                v[0].as_array()[lane],
                v[1].as_array()[lane],
                v[2].as_array()[lane],
            )
        };
        let p = &self.posed[shape];
        match &self.shapes[shape].ssv {
            Ssv::Point(s) => Ssv::Point(PointSsv {
                center: at(&p.points[0]),
                radius: s.radius,
            }),
            Ssv::Line(s) => Ssv::Line(LineSsv {
                a: at(&p.points[0]),
                b: at(&p.points[1]),
                radius: s.radius,
            }),
            Ssv::Rect(s) => Ssv::Rect(RectSsv {
                center: at(&p.points[0]),
                axes: [at(&p.axes[0]).coords, at(&p.axes[1]).coords],
                half_extents: s.half_extents,
                radius: s.radius,
            }),
        }
    }

    /// Shape `shape`'s bounding ball per lane: centre lanes and radius (m).
    pub fn ball(&self, shape: usize) -> (Vec4x3, f64) {
        (self.posed[shape].ball, self.shapes[shape].ball_radius)
    }

    /// The chain's kinematics of `q` into `self.kin`, in the AVX2 copy when `AVX2` (see
    /// [`bitmask`]).
    #[inline(always)]
    fn forward_kinematics<const AVX2: bool>(
        &mut self,
        q: &[[f64; LANES]],
    ) -> Result<(), RobotError> {
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: with `AVX2` the CPU has AVX2 (see `bitmask`).
            return unsafe { self.chain.forward_kinematics_avx2(q, &mut self.kin) };
        }
        self.chain.forward_kinematics(q, &mut self.kin)
    }

    /// The lanes' singularity measures, in the AVX2 copy when `AVX2`.
    #[inline(always)]
    fn singularity<const AVX2: bool>(&self) -> Option<crate::robot::batch::LaneSingularity> {
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: as in `forward_kinematics`.
            return unsafe { self.chain.singularity_avx2(&self.kin) };
        }
        self.chain.singularity(&self.kin)
    }

    /// [`BatchChecker::pose`], in the AVX2 copy when `AVX2` (a function of its own there).
    #[inline(always)]
    fn pose_in<const AVX2: bool>(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: as in `forward_kinematics`.
            unsafe { self.pose_avx2() };
            return;
        }
        self.pose();
    }

    /// [`BatchChecker::pose`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    fn pose_avx2(&mut self) {
        self.pose();
    }

    /// Poses every shape on the lanes' link frames (a shape of a link without a frame stays
    /// where it is, as `LinkShape::posed` leaves it).
    #[inline(always)]
    fn pose(&mut self) {
        for (shape, posed) in self.shapes.iter().zip(self.posed.iter_mut()) {
            let frame = self
                .kin
                .world_from_link
                .get(shape.link)
                .unwrap_or(&self.identity);
            let [b0, b1, b2] = &shape.body;
            match &shape.ssv {
                Ssv::Point(_) => {
                    posed.points[0] = frame.transform_sparse_point(b0);
                    posed.ball = posed.points[0];
                }
                Ssv::Line(_) => {
                    posed.points = [
                        frame.transform_sparse_point(b0),
                        frame.transform_sparse_point(b1),
                    ];
                    posed.ball = frame.transform_sparse_point(b2);
                }
                Ssv::Rect(_) => {
                    posed.points[0] = frame.transform_sparse_point(b0);
                    posed.axes = [
                        frame.transform_sparse_vector(b1),
                        frame.transform_sparse_vector(b2),
                    ];
                    posed.ball = posed.points[0];
                }
            }
        }
    }

    /// The obstacle category of the `active` lanes: blocked lanes get [`Verdict::Obstacle`]
    /// and leave `active`; returns the lanes still active that some pair left undecided.
    #[inline(always)]
    fn obstacle_phase<const AVX2: bool>(
        &mut self,
        verdicts: &mut [Verdict; LANES],
        active: &mut u32,
    ) -> u32 {
        let mut undecided = 0u32;
        for i in 0..self.shapes.len() {
            let margin = self.obstacle_margins_m[i];
            let (ball, radius) = (self.posed[i].ball, self.shapes[i].ball_radius);
            for j in 0..self.obstacles.len() {
                if *active & !undecided == 0 {
                    return undecided & *active;
                }
                // A copy: `distances_to` borrows the checker mutably.
                let o = self.obstacles[j];
                let mut need = *active & !undecided;
                // The obstacle's ball holds its core grown by its radius, so a lane clear of
                // the ball is clear of the core test below (up to its rounding, within ρ).
                if let Some((centre, obstacle_radius)) = &self.obstacle_balls[j] {
                    let limit = margin + self.slack_m + radius + obstacle_radius;
                    let clear = distance_lanes(&ball, centre).simd_ge(f64x4::splat(limit));
                    need &= !bitmask::<AVX2>(clear);
                    if need == 0 {
                        continue;
                    }
                }
                let limit = margin + self.slack_m + radius + o.radius();
                let clear = core_distance_lanes(&ball, &o).simd_ge(f64x4::splat(limit));
                let need = !bitmask::<AVX2>(clear) & need;
                if need == 0 {
                    continue;
                }
                let o_lanes = self.obstacle_lanes[j];
                let lane_d = self.distances_to(i, &o, &o_lanes, need);
                for lane in lanes(need) {
                    let d = lane_d[lane];
                    self.classify(
                        d,
                        margin,
                        lane,
                        Verdict::Obstacle,
                        verdicts,
                        active,
                        &mut undecided,
                    );
                }
            }
        }
        undecided & *active
    }

    /// The self category, as [`BatchChecker::obstacle_phase`].
    #[inline(always)]
    fn self_phase<const AVX2: bool>(
        &mut self,
        verdicts: &mut [Verdict; LANES],
        active: &mut u32,
    ) -> u32 {
        let mut undecided = 0u32;
        for at in 0..self.pair_order.len() {
            if *active & !undecided == 0 {
                break;
            }
            let p = self.pair_order[at];
            let (i, k) = self.pairs[p];
            let margin = self.pair_margins_m[p];
            let limit =
                margin + self.slack_m + self.shapes[i].ball_radius + self.shapes[k].ball_radius;
            let clear = distance_lanes(&self.posed[i].ball, &self.posed[k].ball)
                .simd_ge(f64x4::splat(limit));
            let need = !bitmask::<AVX2>(clear) & *active & !undecided;
            if need == 0 {
                continue;
            }
            self.stats.exact_distances += u64::from(need.count_ones());
            let lane_d = shape_distance_lanes(
                &self.shapes[i].ssv,
                &self.posed[i],
                &self.shapes[k].ssv,
                &self.posed[k],
            )
            .map(f64x4::to_array);
            for lane in lanes(need) {
                let d = match &lane_d {
                    Some(d) => d[lane],
                    None => {
                        distance_ssv_ssv(&self.posed_ssv(i, lane), &self.posed_ssv(k, lane))
                            .distance
                    }
                };
                self.classify(
                    d,
                    margin,
                    lane,
                    Verdict::SelfCollision,
                    verdicts,
                    active,
                    &mut undecided,
                );
            }
            if *active & need != need && at > 0 {
                self.pair_order.swap(at, at - 1);
            }
        }
        undecided & *active
    }

    /// `distance_ssv_ssv(shape i posed in the lane, o).distance` for the lanes in `need` (in
    /// lanes for point and line pairs, lane by lane with a rectangle; NaN in the other lanes),
    /// counted as exact distances. `o_lanes` is `o` in every lane.
    #[inline(always)]
    fn distances_to(&mut self, i: usize, o: &Ssv, o_lanes: &PosedLanes, need: u32) -> [f64; LANES] {
        self.stats.exact_distances += u64::from(need.count_ones());
        if let Some(d) = shape_distance_lanes(&self.shapes[i].ssv, &self.posed[i], o, o_lanes) {
            return d.to_array();
        }
        let mut d = [f64::NAN; LANES];
        for lane in lanes(need) {
            d[lane] = distance_ssv_ssv(&self.posed_ssv(i, lane), o).distance;
        }
        d
    }

    /// One (lane, pair) distance `d` against `margin`: blocked (the lane gets `blocked` and
    /// leaves `active`), clear, or undecided.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn classify(
        &self,
        d: f64,
        margin: f64,
        lane: usize,
        blocked: Verdict,
        verdicts: &mut [Verdict; LANES],
        active: &mut u32,
        undecided: &mut u32,
    ) {
        if d < margin - self.slack_m {
            verdicts[lane] = blocked;
            *active &= !(1 << lane);
        } else if d
            .partial_cmp(&(margin + self.slack_m))
            .is_none_or(std::cmp::Ordering::is_lt)
        {
            // Not surely clear (NaN included).
            *undecided |= 1 << lane;
        }
    }

    /// The scalar reference verdict of `lane` of the last batch.
    fn scalar_lane(&mut self, lane: usize) -> Result<Verdict, RobotError> {
        self.stats.fallback_lanes += 1;
        let q: Vec<f64> = self.kin.q.iter().map(|j| j[lane]).collect();
        let limits = VerdictLimits {
            obstacles: &self.obstacles,
            pairs: &self.pairs,
            obstacle_margins_m: &self.obstacle_margins_m,
            pair_margins_m: &self.pair_margins_m,
            singularity_threshold: self.threshold,
        };
        scalar_verdict(self.arm, &limits, &q, &mut self.scalar)
    }
}

impl BatchChecker<'_> {
    /// Per lane, whether any of the arm's shapes posed at `q[joint][lane]` is closer than
    /// `threshold` (m) to any of `others`: equal, lane by lane, to
    /// [`crate::collision::any_closer_than`] of the scalar-posed shapes ([`PosedArm::set`])
    /// and `others.shapes()`. The pairs are decided with the checker's slack, as the verdicts
    /// are (a ball gap or distance `>= threshold + slack` is clear, a distance
    /// `< threshold − slack` is closer, and `any_closer_than` equals the exhaustive "some pair
    /// is closer"); a lane that some pair leaves undecided, or out of the bound's angle range,
    /// is recomputed by the scalar path. Consecutive calls that share the first joints recompute
    /// only the frames from the first changed joint on. Fails only when `q` does not have one
    /// entry per joint.
    pub fn any_closer_than(
        &mut self,
        q: &[[f64; LANES]],
        others: &SplatShapes,
        threshold: f64,
    ) -> Result<[bool; LANES], RobotError> {
        match self.simd {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as in `verdicts`.
            Simd::Avx2 => unsafe { self.any_closer_than_avx2(q, others, threshold) },
            _ => self.any_closer_than_lanes::<false>(q, others, threshold),
        }
    }

    /// [`BatchChecker::any_closer_than`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn any_closer_than_avx2(
        &mut self,
        q: &[[f64; LANES]],
        others: &SplatShapes,
        threshold: f64,
    ) -> Result<[bool; LANES], RobotError> {
        self.any_closer_than_lanes::<true>(q, others, threshold)
    }

    /// [`BatchChecker::any_closer_than`] in the instructions of the caller.
    #[inline(always)]
    fn any_closer_than_lanes<const AVX2: bool>(
        &mut self,
        q: &[[f64; LANES]],
        others: &SplatShapes,
        threshold: f64,
    ) -> Result<[bool; LANES], RobotError> {
        self.forward_kinematics::<AVX2>(q)?;
        self.pose_in::<AVX2>();
        self.stats.lanes += LANES as u64;
        let mut closer = [false; LANES];
        // `open`: lanes not yet known to be closer; `undecided`: lanes the scalar path decides.
        let mut open: u32 = 0;
        let mut undecided: u32 = 0;
        for (lane, &ok) in self.kin.in_range.iter().enumerate() {
            if ok {
                open |= 1 << lane;
            } else {
                undecided |= 1 << lane;
            }
        }
        'shapes: for i in 0..self.shapes.len() {
            let (ball, radius) = (self.posed[i].ball, self.shapes[i].ball_radius);
            for j in 0..others.ssvs.len() {
                let need = open & !undecided;
                if need == 0 {
                    break 'shapes;
                }
                let limit = threshold + self.slack_m + radius + others.balls[j].radius;
                let clear = distance_lanes(&ball, &others.centres[j]).simd_ge(f64x4::splat(limit));
                let need = need & !bitmask::<AVX2>(clear);
                if need == 0 {
                    continue;
                }
                let lane_d = self.distances_to(i, &others.ssvs[j], &others.lanes[j], need);
                for lane in lanes(need) {
                    let d = lane_d[lane];
                    if d < threshold - self.slack_m {
                        closer[lane] = true;
                        open &= !(1 << lane);
                    } else if d
                        .partial_cmp(&(threshold + self.slack_m))
                        .is_none_or(std::cmp::Ordering::is_lt)
                    {
                        // Not surely clear (NaN included).
                        undecided |= 1 << lane;
                    }
                }
            }
        }
        for lane in lanes(undecided & open) {
            self.stats.fallback_lanes += 1;
            let q: Vec<f64> = self.kin.q.iter().map(|j| j[lane]).collect();
            self.scalar.set(self.arm, &q)?;
            closer[lane] =
                super::nearest::any_closer_than(self.scalar.shapes(), others.shapes(), threshold);
        }
        Ok(closer)
    }
}

/// World-frame shapes that are the same in every lane (another arm posed at one tick), with
/// their bounding balls, prepared once for [`BatchChecker::any_closer_than`].
#[derive(Debug, Clone)]
pub struct SplatShapes {
    ssvs: Vec<Ssv>,
    balls: Vec<BoundingBall>,
    lanes: Vec<PosedLanes>,
    centres: Vec<Vec4x3>,
}

impl SplatShapes {
    /// `shapes` in every lane.
    pub fn new(shapes: Shapes<'_>) -> SplatShapes {
        SplatShapes {
            ssvs: shapes.ssvs.to_vec(),
            balls: shapes.balls.to_vec(),
            lanes: shapes.ssvs.iter().map(PosedLanes::splat).collect(),
            centres: shapes
                .balls
                .iter()
                .map(|b| [b.center.x, b.center.y, b.center.z].map(f64x4::splat))
                .collect(),
        }
    }

    /// The shapes, as given.
    pub fn shapes(&self) -> Shapes<'_> {
        Shapes {
            ssvs: &self.ssvs,
            balls: &self.balls,
        }
    }
}

/// `|a − b|` per lane.
#[inline(always)]
fn distance_lanes(a: &Vec4x3, b: &Vec4x3) -> f64x4 {
    let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    (x * x + y * y + z * z).sqrt()
}

/// The distance (m) from the points `p` to the core of `o` (its centre, segment or
/// rectangle), per lane: the closest core point by clamped projection. Its rounding (a
/// clamped parameter off by `~u·|p − o|`, so a core point that far from the closest one) is
/// `< 1e-12` m at workcell scale: a shape inside the ball of radius `r` around `p` is then at
/// least this minus `r` minus the obstacle's radius from it, up to that rounding.
#[inline(always)]
fn core_distance_lanes(p: &Vec4x3, o: &Ssv) -> f64x4 {
    let v3 = |v: &nalgebra::Vector3<f64>| [f64x4::splat(v.x), f64x4::splat(v.y), f64x4::splat(v.z)];
    let delta = |c: &Point3<f64>| -> Vec4x3 {
        let c = v3(&c.coords);
        [p[0] - c[0], p[1] - c[1], p[2] - c[2]]
    };
    let dot = |a: &Vec4x3, b: &Vec4x3| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    match o {
        Ssv::Point(s) => {
            let d = delta(&s.center);
            dot(&d, &d).sqrt()
        }
        Ssv::Line(s) => {
            let d = delta(&s.a);
            let ab = s.b - s.a;
            let len2 = ab.norm_squared();
            let ab = v3(&ab);
            let t = if len2 > 0.0 {
                (dot(&d, &ab) / f64x4::splat(len2))
                    .max(f64x4::ZERO)
                    .min(f64x4::ONE)
            } else {
                f64x4::ZERO
            };
            let r: Vec4x3 = each3(|k| d[k] - ab[k] * t);
            dot(&r, &r).sqrt()
        }
        Ssv::Rect(s) => {
            let d = delta(&s.center);
            let (a0, a1) = (v3(&s.axes[0]), v3(&s.axes[1]));
            let (h0, h1) = (
                f64x4::splat(s.half_extents[0]),
                f64x4::splat(s.half_extents[1]),
            );
            let u = dot(&d, &a0).max(-h0).min(h0);
            let w = dot(&d, &a1).max(-h1).min(h1);
            let r: Vec4x3 = each3(|k| d[k] - a0[k] * u - a1[k] * w);
            dot(&r, &r).sqrt()
        }
    }
}

/// The lanes whose bit is set in `mask`, ascending.
/// `mask.to_bitmask()`, by AVX2's single instruction when `AVX2` (the compiler does not
/// combine the portable form's two SSE2 ones, and splits the comparison before it in halves).
/// `AVX2` is true only in code reached through a `#[target_feature(enable = "avx2")]` entry
/// point (`verdicts_avx2`, `any_closer_than_avx2`), which runs only where the CPU has AVX2.
#[inline(always)]
fn bitmask<const AVX2: bool>(mask: f64x4) -> u32 {
    if AVX2 {
        // SAFETY: see above: with `AVX2` the CPU has AVX2.
        unsafe { mask.to_bitmask_avx2() }
    } else {
        mask.to_bitmask()
    }
}

#[inline(always)]
fn lanes(mask: u32) -> impl Iterator<Item = usize> {
    (0..LANES).filter(move |lane| mask & (1 << lane) != 0)
}

#[cfg(test)]
mod tests {

    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::scene::Scene;

    /// Every shipped scene.
    fn scenes() -> Vec<(String, Scene)> {
        crate::scene::test_support::shipped_scene_files()
            .into_iter()
            .map(|p| {
                let name = p.file_name().expect("name").to_string_lossy().into_owned();
                (name, Scene::load(&p).expect("shipped scene loads"))
            })
            .collect()
    }

    /// One arm's limits as the tests use them: the scene's margin plus a per-shape and
    /// per-pair extra (as the C-space's motion allowance varies), owned.
    struct Limits {
        obstacles: Vec<Ssv>,
        pairs: Vec<(usize, usize)>,
        obstacle_m: Vec<f64>,
        pairs_m: Vec<f64>,
        threshold: f64,
    }

    impl Limits {
        fn of(scene: &Scene, arm: &Arm, threshold: f64) -> Limits {
            let pairs = arm.robot.self_collision_pairs();
            let m = scene.safety_margin_m;
            Limits {
                obstacles: scene.obstacles.iter().map(|o| o.ssv).collect(),
                obstacle_m: (0..arm.robot.shapes.len())
                    .map(|i| m + 0.004 * i as f64)
                    .collect(),
                pairs_m: (0..pairs.len())
                    .map(|p| m + 0.003 * (p % 5) as f64)
                    .collect(),
                pairs,
                threshold,
            }
        }

        /// The checker running `simd`'s instructions.
        fn checker<'a>(&self, arm: &'a Arm, simd: Simd) -> BatchChecker<'a> {
            BatchChecker::new(
                arm,
                &self.obstacles,
                &self.pairs,
                &self.obstacle_m,
                &self.pairs_m,
                self.threshold,
            )
            .with_simd(simd)
            .expect("an available instruction set")
        }

        /// The independent reference: full scalar kinematics, every distance exact, no
        /// culling, categories in order (written out here, not `scalar_verdict`).
        fn reference(&self, arm: &Arm, q: &[f64]) -> Verdict {
            let kin = arm
                .robot
                .forward_kinematics(&arm.world_from_base, q)
                .expect("fk");
            let mut ssvs = Vec::new();
            arm.robot.posed_shapes(&kin, &mut ssvs);
            for (p, &(i, k)) in self.pairs.iter().enumerate() {
                if distance_ssv_ssv(&ssvs[i], &ssvs[k]).distance < self.pairs_m[p] {
                    return Verdict::SelfCollision;
                }
            }
            for (i, s) in ssvs.iter().enumerate() {
                for o in &self.obstacles {
                    if distance_ssv_ssv(s, o).distance < self.obstacle_m[i] {
                        return Verdict::Obstacle;
                    }
                }
            }
            match arm.robot.singularity(&kin, self.threshold) {
                Some(s) if s.kind.is_some() => Verdict::Singular,
                _ => Verdict::Free,
            }
        }
    }

    fn random_q(arm: &Arm, rng: &mut ChaCha8Rng) -> Vec<f64> {
        arm.robot
            .joints
            .iter()
            .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
            .collect()
    }

    /// `samples` random configurations per arm of every shipped scene, at the scene's
    /// threshold and at 0.8 (many singular nodes): every verdict and every f32 flange origin
    /// equals the scalar reference. Returns (lanes, fallbacks) over all.
    fn compare_every_scene(samples: usize) -> (u64, u64) {
        let (mut lanes, mut fallbacks, mut tcp) = (0, 0, 0);
        let mut counts = [0usize; 4];
        for (name, scene) in scenes() {
            for (a, arm) in scene.arms.iter().enumerate() {
                for (t, threshold) in [arm.planning.singularity_threshold, 0.8]
                    .into_iter()
                    .enumerate()
                {
                    let limits = Limits::of(&scene, arm, threshold);
                    // Every instruction set this CPU runs sees the same configurations.
                    for simd in Simd::available() {
                        let mut checker = limits.checker(arm, simd);
                        let seed = 0xba7c_1000 + (a as u64) * 16 + t as u64;
                        let mut rng = ChaCha8Rng::seed_from_u64(seed);
                        let per = if t == 0 { samples } else { samples / 4 };
                        for _ in 0..per / LANES {
                            let qs: [Vec<f64>; LANES] =
                                std::array::from_fn(|_| random_q(arm, &mut rng));
                            let got = checker
                                .verdicts_of(std::array::from_fn(|l| qs[l].as_slice()))
                                .expect("verdicts");
                            for (lane, q) in qs.iter().enumerate() {
                                let want = limits.reference(arm, q);
                                assert_eq!(
                                    got[lane],
                                    want,
                                    "{name} arm {} ({}, seed {seed:#x}) q = {q:?}",
                                    arm.name,
                                    simd.name()
                                );
                                counts[want as usize] += 1;
                                let kin = arm
                                    .robot
                                    .forward_kinematics(&arm.world_from_base, q)
                                    .expect("fk");
                                let t = kin.world_from_flange.translation.vector;
                                let tcp = checker.tcp_f32(lane).expect("tcp");
                                assert_eq!(
                                    tcp,
                                    [t.x as f32, t.y as f32, t.z as f32],
                                    "{name}: tcp"
                                );
                            }
                        }
                        let s = checker.stats();
                        tcp += s.tcp_recomputed;
                        lanes += s.lanes;
                        fallbacks += s.fallback_lanes;
                    }
                }
            }
        }
        println!(
            "verdicts (free, obstacle, self, singular) = {counts:?}; {fallbacks} of {lanes} lanes fell back; {tcp} flange origins recomputed"
        );
        // Every category occurs, so each decision path ran.
        assert!(counts.iter().all(|&c| c > 0), "{counts:?}");
        (lanes, fallbacks)
    }

    /// Guards the soundness argument of the module doc on random configurations (10⁵ per arm
    /// here; the ignored test below runs 10⁶).
    #[test]
    fn batched_verdicts_equal_the_scalar_reference_on_every_scene() {
        compare_every_scene(100_000);
    }

    /// As above with 10⁶ configurations per arm (`cargo test --release -- --ignored`).
    #[test]
    #[ignore = "10^6 per arm: about a minute in release"]
    fn batched_verdicts_equal_the_scalar_reference_on_a_million_per_arm() {
        compare_every_scene(1_000_000);
    }

    /// Adversarial: pairs of configurations bisected (along the segment between two random
    /// ones with different verdicts) until they are one f64 apart, so a distance or measure
    /// lies within ~1e-15 of its margin. Each such pair must make the slack undecided, so the
    /// scalar fallback fires, and the verdicts must still equal the reference.
    #[test]
    fn configurations_on_a_margin_fall_back_and_still_equal_the_reference() {
        let scene = crate::scene::test_support::paper_scene();
        let seed = 0xba7c_2000;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut cases = 0;
        let mut closest = 0.0f64;
        for (a, arm) in scene.arms.iter().enumerate() {
            for threshold in [arm.planning.singularity_threshold, 0.8] {
                let limits = Limits::of(&scene, arm, threshold);
                let mut checkers: Vec<_> = Simd::available()
                    .into_iter()
                    .map(|simd| limits.checker(arm, simd))
                    .collect();
                for _ in 0..150 {
                    let (qa, qb) = (random_q(arm, &mut rng), random_q(arm, &mut rng));
                    let (va, vb) = (limits.reference(arm, &qa), limits.reference(arm, &qb));
                    if va == vb {
                        continue;
                    }
                    let at = |t: f64| -> Vec<f64> {
                        qa.iter().zip(&qb).map(|(x, y)| x + t * (y - x)).collect()
                    };
                    let (mut lo, mut hi) = (0.0f64, 1.0f64);
                    for _ in 0..200 {
                        let mid = 0.5 * (lo + hi);
                        if mid == lo || mid == hi || at(mid) == at(lo) || at(mid) == at(hi) {
                            break;
                        }
                        if limits.reference(arm, &at(mid)) == va {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    let (q_lo, q_hi) = (at(lo), at(hi));
                    let want = [&q_lo, &q_hi, &q_hi, &q_lo].map(|q| limits.reference(arm, q));
                    assert_ne!(want[0], want[1]);
                    for checker in &mut checkers {
                        let simd = checker.simd().name();
                        let before = checker.stats().fallback_lanes;
                        let got = checker
                            .verdicts_of([&q_lo, &q_hi, &q_hi, &q_lo])
                            .expect("verdicts");
                        assert_eq!(
                            got, want,
                            "{simd}, seed {seed:#x} arm {a}: q = {q_lo:?} / {q_hi:?}"
                        );
                        let fell = checker.stats().fallback_lanes - before;
                        assert!(
                            fell >= 2,
                            "{simd}, seed {seed:#x} arm {a}: no fallback at a verdict boundary {q_lo:?}"
                        );
                    }
                    let dq = q_lo
                        .iter()
                        .zip(&q_hi)
                        .map(|(x, y)| (x - y).abs())
                        .fold(0.0, f64::max);
                    closest = closest.max(dq);
                    cases += 1;
                }
            }
        }
        println!("{cases} boundary pairs, largest joint gap inside a pair {closest:.2e} rad");
        assert!(cases >= 100, "only {cases} boundary pairs");
    }

    /// Lanes out of the angle range and with a NaN joint go to the scalar path (which poses NaN
    /// shapes: clear, as its comparisons are false), never a panic.
    #[test]
    fn non_finite_and_out_of_range_lanes_fall_back() {
        let scene = crate::scene::test_support::paper_scene();
        let arm = &scene.arms[0];
        let limits = Limits::of(&scene, arm, arm.planning.singularity_threshold);
        for simd in Simd::available() {
            let mut checker = limits.checker(arm, simd);
            let good = arm.start_rad.clone();
            let mut nan = good.clone();
            nan[2] = f64::NAN;
            let mut far = good.clone();
            far[5] += 2.0 * crate::robot::batch::MAX_LANE_ANGLE_RAD;
            let got = checker
                .verdicts_of([&good, &nan, &far, &good])
                .expect("verdicts");
            for (lane, q) in [&good, &nan, &far, &good].into_iter().enumerate() {
                assert_eq!(got[lane], limits.reference(arm, q), "lane {lane}");
            }
            assert_eq!(checker.stats().fallback_lanes, 2);
            assert!(checker.tcp_f32_if_certain(1).is_none());
            assert!(checker.tcp_f32_if_certain(2).is_none());
            let err = checker
                .verdicts_of([&good[..5], &good, &good, &good])
                .expect_err("5 joints");
            assert!(matches!(
                err,
                RobotError::JointCount {
                    expected: 6,
                    got: 5
                }
            ));
        }
    }

    /// `any_closer_than` in lanes against an exhaustive reference (every pair's exact
    /// distance, no culling): every arm of every shipped scene at random configurations
    /// against every other arm posed at random configurations, with thresholds drawn around
    /// each lane's true minimum distance (half of them within 1e-9 m of it, where only the
    /// scalar fallback can decide), plus the scene's own margin. Prints the seed on failure.
    #[test]
    fn any_closer_than_lanes_equal_the_exhaustive_answer() {
        let exhaustive = |mine: &[Ssv], other: &[Ssv], threshold: f64| {
            mine.iter().any(|a| {
                other
                    .iter()
                    .any(|b| distance_ssv_ssv(a, b).distance < threshold)
            })
        };
        let posed = |arm: &Arm, q: &[f64]| -> PosedArm {
            let mut p = PosedArm::empty(arm);
            p.set(arm, q).expect("pose");
            p
        };
        let (mut lanes_checked, mut closer) = (0u64, 0u64);
        let mut fallback_by_case = [0u64; 4];
        for (name, scene) in scenes() {
            for (a, arm) in scene.arms.iter().enumerate() {
                for (b, other_arm) in scene.arms.iter().enumerate() {
                    if a == b {
                        continue;
                    }
                    let seed = 0xc105_e700 + (a as u64) * 64 + b as u64;
                    let mut rng = ChaCha8Rng::seed_from_u64(seed);
                    let mut checkers: Vec<_> = Simd::available()
                        .into_iter()
                        .filter_map(|simd| {
                            BatchChecker::new(arm, &[], &[], &[], &[], 0.0).with_simd(simd)
                        })
                        .collect();
                    for round in 0..400 {
                        let other = posed(other_arm, &random_q(other_arm, &mut rng));
                        let splat = SplatShapes::new(other.shapes());
                        let qs: Vec<Vec<f64>> =
                            (0..LANES).map(|_| random_q(arm, &mut rng)).collect();
                        // A threshold near one lane's true minimum distance.
                        let mins: Vec<f64> = qs
                            .iter()
                            .map(|q| {
                                let mine = posed(arm, q);
                                mine.shapes()
                                    .ssvs
                                    .iter()
                                    .flat_map(|x| {
                                        other
                                            .shapes()
                                            .ssvs
                                            .iter()
                                            .map(move |y| distance_ssv_ssv(x, y).distance)
                                    })
                                    .fold(f64::INFINITY, f64::min)
                            })
                            .collect();
                        let pick = mins[round % LANES];
                        let threshold = match round % 4 {
                            0 => scene.safety_margin_m,
                            1 => pick + rng.random_range(-1e-9..1e-9),
                            2 => pick,
                            _ => pick + rng.random_range(-0.05..0.05),
                        };
                        let q: Vec<[f64; LANES]> = (0..arm.robot.dof())
                            .map(|j| std::array::from_fn(|lane| qs[lane][j]))
                            .collect();
                        let want: Vec<bool> = qs
                            .iter()
                            .map(|q| {
                                let mine = posed(arm, q);
                                exhaustive(mine.shapes().ssvs, other.shapes().ssvs, threshold)
                            })
                            .collect();
                        for checker in &mut checkers {
                            let simd = checker.simd().name();
                            let before = checker.stats().fallback_lanes;
                            let got = checker
                                .any_closer_than(&q, &splat, threshold)
                                .expect("lanes");
                            if simd == Simd::Portable.name() {
                                fallback_by_case[round % 4] +=
                                    checker.stats().fallback_lanes - before;
                                lanes_checked += LANES as u64;
                                closer += want.iter().map(|&w| u64::from(w)).sum::<u64>();
                            }
                            assert_eq!(
                                &got[..],
                                &want[..],
                                "{name}: arm {a} vs {b}, {simd}, seed {seed:#x}, round {round}, threshold {threshold}"
                            );
                        }
                    }
                }
            }
        }
        // Both answers occur often. Thresholds at a lane's minimum reach the fallback (often
        // for every lane: the minimum is often a base shape's, the same in every lane); the
        // others (the scene's margin, ±5 cm) almost never do.
        assert!(
            closer > lanes_checked / 10 && closer < lanes_checked * 9 / 10,
            "{closer} of {lanes_checked}"
        );
        let [margin, near, at, spread] = fallback_by_case;
        assert!(near > 0 && at > 0, "{fallback_by_case:?}");
        assert!(
            (margin + spread) * 100 < lanes_checked / 2,
            "{fallback_by_case:?} of {lanes_checked}"
        );
    }
}
