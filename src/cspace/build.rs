//! The builder: validates the lattice, then checks every node with an incremental checker.
//!
//! Speed comes from two exact shortcuts, so the free mask equals the straightforward per-node
//! check bit for bit (the tests compare them):
//! - Work unit = one value of lattice axis 0; inside it axis 1, then axis 2 (the highest
//!   planning joint) varies fastest. Between consecutive nodes only the joints from the first
//!   changed one on are recomputed, with the very same floating-point operations as
//!   `Robot::forward_kinematics_into`, so the frames, posed shapes, distances and singularity
//!   measures are bit-identical to a full evaluation; shapes on unchanged links keep their
//!   obstacle verdicts.
//! - A shape pair whose bounding spheres are more than `margin + CULL_SLACK_M` apart is clear
//!   without the exact distance (the exact distance is at least the bounding-sphere gap; the
//!   slack dwarfs its rounding).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Quaternion, UnitQuaternion};

use crate::geometry::{Ssv, distance_ssv_ssv};
use crate::robot::{Kinematics, Robot};
use crate::scene::{Arm, Scene};
use crate::search::Lattice;

use super::{
    Axis, BuildOptions, BuildStats, CSpace, CSpaceError, Margins, Rule, lattice_coordinate,
};

/// Extra gap (m) a bounding-sphere test needs before it may skip an exact distance.
const CULL_SLACK_M: f64 = 1e-6;

/// `available_parallelism`, capped at 2 (the machines we target have two cores).
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
}

/// Why a node is blocked; `Free` when it is not. The first failing check, in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub(super) enum Verdict {
    Free = 0,
    Obstacle = 1,
    SelfCollision = 2,
    Singular = 3,
}

pub(super) fn build(
    scene: &Scene,
    arm_index: usize,
    options: &BuildOptions,
) -> Result<CSpace, CSpaceError> {
    let started = Instant::now();
    let arm = scene.arms.get(arm_index).ok_or(CSpaceError::NoSuchArm {
        arm: arm_index,
        arms: scene.arms.len(),
    })?;
    let (axes, rule, start_coords, goal_coords) = lattice_of(arm)?;
    let mut dims = [1usize; 3];
    for (d, axis) in dims.iter_mut().zip(&axes) {
        *d = axis.count;
    }
    // Validates the size before any work.
    let mut lattice = Lattice::new(dims)?;
    let nodes = lattice.len();
    let threads = options.threads.max(1);

    let steps: Vec<f64> = axes.iter().map(|a| a.step_rad).collect();
    let margins = Margins::new(scene, arm_index, &rule, &steps);
    let setup = Setup::new(scene, arm, &rule, &margins);
    let next_unit = AtomicUsize::new(0);
    let done_nodes = AtomicUsize::new(0);
    let mut blocks: Vec<Block> = Vec::with_capacity(dims[0]);
    std::thread::scope(|scope| {
        let (sender, receiver) = mpsc::channel::<Vec<Block>>();
        for _ in 0..threads {
            let sender = sender.clone();
            let (setup, rule, next_unit, done_nodes) = (&setup, &rule, &next_unit, &done_nodes);
            scope.spawn(move || {
                let mut checker = Checker::new(setup);
                let mut mine = Vec::new();
                loop {
                    let unit = next_unit.fetch_add(1, Ordering::Relaxed);
                    if unit >= dims[0] {
                        break;
                    }
                    mine.push(checker.unit(rule, dims, unit));
                    done_nodes.fetch_add(dims[1] * dims[2], Ordering::Relaxed);
                }
                // The receiver outlives every worker (it is dropped after the scope joins).
                let _ = sender.send(mine);
            });
        }
        drop(sender);
        let mut bar = Progress::new(options.progress, started);
        let mut finished = 0;
        while finished < threads {
            match receiver.recv_timeout(Duration::from_millis(100)) {
                Ok(mine) => {
                    blocks.extend(mine);
                    finished += 1;
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    bar.draw(done_nodes.load(Ordering::Relaxed), nodes);
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        bar.finish(nodes);
    });

    let mut verdicts = vec![Verdict::Free; nodes];
    let mut tcp_m = vec![[f32::NAN; 3]; nodes];
    for block in &blocks {
        let mut b = 0;
        for c1 in 0..dims[1] {
            for c2 in 0..dims[2] {
                let node = block.unit + dims[0] * (c1 + dims[1] * c2);
                verdicts[node] = block.verdicts[b];
                tcp_m[node] = block.tcp_m[b];
                b += 1;
            }
        }
    }
    let count = |v: Verdict| verdicts.iter().filter(|&&x| x == v).count();
    let stats = BuildStats {
        nodes,
        free: count(Verdict::Free),
        blocked_obstacle: count(Verdict::Obstacle),
        blocked_self: count(Verdict::SelfCollision),
        blocked_singular: count(Verdict::Singular),
        singularity_checked: arm.robot.spherical_wrist().is_some(),
        elapsed: Duration::ZERO,
        threads,
    };
    for (node, v) in verdicts.iter().enumerate() {
        if *v != Verdict::Free {
            lattice.set_free(node as u32, false);
        }
    }
    let index = |c: [usize; 3], endpoint: &'static str| {
        lattice
            .index(c)
            .ok_or_else(|| CSpaceError::EndpointOutside {
                arm: arm.name.clone(),
                endpoint,
            })
    };
    let (start, goal) = (index(start_coords, "start")?, index(goal_coords, "goal")?);
    let mut cspace = CSpace {
        arm: arm_index,
        lattice,
        axes,
        start,
        goal,
        stats,
        margins,
        rule,
        tcp_m,
    };
    cspace.stats.elapsed = started.elapsed();
    Ok(cspace)
}

/// Axes, rule and the start's and goal's lattice coordinates of one arm.
type LatticeOf = (Vec<Axis>, Rule, [usize; 3], [usize; 3]);

/// The [`LatticeOf`] `arm`, validated.
fn lattice_of(arm: &Arm) -> Result<LatticeOf, CSpaceError> {
    let planning = &arm.planning;
    let joints = &planning.joints;
    if joints.is_empty() || joints.len() > 3 {
        return Err(CSpaceError::PlanningJoints {
            arm: arm.name.clone(),
            count: joints.len(),
        });
    }
    let dof = arm.robot.dof();
    let step = planning.resolution_rad;
    let (start, goal) = (&arm.start_rad, &arm.goal_rad);
    let mut axes = Vec::with_capacity(joints.len());
    let mut values = Vec::with_capacity(joints.len());
    let (mut start_coords, mut goal_coords) = ([0usize; 3], [0usize; 3]);
    for (a, &j) in joints.iter().enumerate() {
        let limits = &arm.robot.joints[j];
        let lower_rad = limits.lower_rad;
        let count = ((limits.upper_rad - lower_rad) / step + 1e-9).floor() as usize + 1;
        let axis = Axis {
            joint: j,
            lower_rad,
            step_rad: step,
            count,
        };
        let coordinate = |endpoint: &'static str, value_rad: f64| {
            lattice_coordinate(&axis, value_rad).ok_or_else(|| CSpaceError::NotOnLattice {
                arm: arm.name.clone(),
                endpoint,
                joint: j + 1,
                value_rad,
                lower_rad,
                step_rad: step,
                count,
            })
        };
        let ks = coordinate("start", start[j])?;
        let kg = coordinate("goal", goal[j])?;
        if ks == kg && start[j] != goal[j] {
            return Err(CSpaceError::EndpointsShareValue {
                arm: arm.name.clone(),
                joint: j + 1,
                start_rad: start[j],
                goal_rad: goal[j],
            });
        }
        let mut v: Vec<f64> = (0..count).map(|k| lower_rad + k as f64 * step).collect();
        v[ks] = start[j];
        v[kg] = goal[j];
        values.push(v);
        start_coords[a] = ks;
        goal_coords[a] = kg;
        axes.push(axis);
    }
    let others: Vec<usize> = (0..dof).filter(|j| !joints.contains(j)).collect();
    if start_coords == goal_coords
        && let Some(&j) = others.iter().find(|&&j| start[j] != goal[j])
    {
        return Err(CSpaceError::EndpointsShareNode {
            arm: arm.name.clone(),
            joint: j + 1,
        });
    }
    let direction: Vec<f64> = joints.iter().map(|&j| goal[j] - start[j]).collect();
    let mut direction_sq = 0.0;
    for d in &direction {
        direction_sq += d * d;
    }
    let rule = Rule {
        dof,
        joints: joints.clone(),
        values,
        start_rad: start.clone(),
        goal_rad: goal.clone(),
        direction,
        direction_sq,
        others,
    };
    Ok((axes, rule, start_coords, goal_coords))
}

/// Results of one work unit (one value of axis 0), in iteration order (axis 2 fastest).
struct Block {
    unit: usize,
    verdicts: Vec<Verdict>,
    tcp_m: Vec<[f32; 3]>,
}

/// A ball enclosing a volume: centre and radius (m).
#[derive(Debug, Clone, Copy)]
struct Ball {
    center: Point3<f64>,
    radius: f64,
}

fn bounding_ball(ssv: &Ssv) -> Ball {
    match ssv {
        Ssv::Point(p) => Ball {
            center: p.center,
            radius: p.radius,
        },
        Ssv::Line(l) => Ball {
            center: nalgebra::center(&l.a, &l.b),
            radius: 0.5 * (l.b - l.a).norm() + l.radius,
        },
        Ssv::Rect(r) => Ball {
            center: r.center,
            radius: r.half_extents[0].hypot(r.half_extents[1]) + r.radius,
        },
    }
}

/// True when the balls are far enough apart that the volumes inside are surely clear by
/// `margin`.
#[inline]
fn surely_clear(a: &Ball, b: &Ball, margin: f64) -> bool {
    let reach = a.radius + b.radius + margin + CULL_SLACK_M;
    (a.center - b.center).norm_squared() >= reach * reach
}

/// Everything the workers share: the arm, its obstacles and the half-angle tables.
struct Setup<'a> {
    robot: &'a Robot,
    world_from_base: Isometry3<f64>,
    /// Clearance each shape needs from every obstacle.
    obstacle_margins: Vec<f64>,
    /// Clearance each self pair needs, in `pairs` order.
    pair_margins: Vec<f64>,
    threshold: f64,
    obstacles: Vec<Ssv>,
    obstacle_balls: Vec<Ball>,
    pairs: Vec<(usize, usize)>,
    /// `axis_of[j]`: the lattice axis of joint `j`, if it is a planning joint.
    axis_of: Vec<Option<usize>>,
    /// `half[axis][k]`: `(0.5 · (q + offset)).sin_cos()` of the axis value `k`.
    half: Vec<Vec<(f64, f64)>>,
}

impl<'a> Setup<'a> {
    fn new(scene: &'a Scene, arm: &'a Arm, rule: &Rule, margins: &Margins) -> Setup<'a> {
        let robot = &arm.robot;
        let obstacles: Vec<Ssv> = scene.obstacles.iter().map(|o| o.ssv).collect();
        let mut axis_of = vec![None; robot.dof()];
        let mut half = Vec::new();
        for (a, &j) in rule.joints.iter().enumerate() {
            axis_of[j] = Some(a);
            let offset = robot.joints[j].offset_rad;
            half.push(
                rule.values[a]
                    .iter()
                    .map(|&q| (0.5 * (q + offset)).sin_cos())
                    .collect(),
            );
        }
        Setup {
            robot,
            world_from_base: arm.world_from_base,
            obstacle_margins: margins.obstacle_m.clone(),
            pair_margins: margins.pairs_m.clone(),
            threshold: arm.planning.singularity_threshold,
            obstacle_balls: obstacles.iter().map(bounding_ball).collect(),
            obstacles,
            pairs: robot.self_collision_pairs(),
            axis_of,
            half,
        }
    }
}

/// Verdict of one shape or pair, kept while its links do not move.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Known {
    Unknown,
    Clear,
    Blocked,
}

/// The incremental per-node check (one per worker).
struct Checker<'s, 'a> {
    setup: &'s Setup<'a>,
    kin: Kinematics,
    q: Vec<f64>,
    /// False before the first node of a unit: everything is recomputed then.
    valid: bool,
    coords: [usize; 3],
    /// Last `(q bits, sin, cos)` of the half angle of each joint.
    half_cache: Vec<(u64, f64, f64)>,
    shapes: Vec<Ssv>,
    balls: Vec<Ball>,
    shape_known: Vec<Known>,
    pair_known: Vec<Known>,
    moved: Vec<bool>,
    /// The shape and the self-collision pair that blocked the latest blocked node.
    last_blocking_shape: usize,
    last_blocking_pair: usize,
}

impl<'s, 'a> Checker<'s, 'a> {
    fn new(setup: &'s Setup<'a>) -> Checker<'s, 'a> {
        let robot = setup.robot;
        let n = robot.dof();
        let mut kin = Kinematics::new(n);
        kin.world_from_link[0] = setup.world_from_base;
        // Shapes on the base never move; the others are posed by the first `move_from(0)`.
        let shapes: Vec<Ssv> = robot
            .shapes
            .iter()
            .map(|s| match kin.world_from_link.get(s.link) {
                Some(world_from_link) => s.ssv.transformed(world_from_link),
                None => s.ssv,
            })
            .collect();
        Checker {
            setup,
            kin,
            q: vec![0.0; n],
            valid: false,
            coords: [0; 3],
            half_cache: vec![(f64::NAN.to_bits(), 0.0, 1.0); n],
            balls: shapes.iter().map(bounding_ball).collect(),
            shape_known: vec![Known::Unknown; shapes.len()],
            pair_known: vec![Known::Unknown; setup.pairs.len()],
            moved: vec![true; shapes.len()],
            last_blocking_shape: 0,
            last_blocking_pair: 0,
            shapes,
        }
    }

    /// Checks every node with axis-0 coordinate `unit`.
    fn unit(&mut self, rule: &Rule, dims: [usize; 3], unit: usize) -> Block {
        let len = dims[1] * dims[2];
        let mut verdicts = Vec::with_capacity(len);
        let mut tcp_m = Vec::with_capacity(len);
        let mut next = vec![0.0; self.q.len()];
        self.valid = false;
        for c1 in 0..dims[1] {
            for c2 in 0..dims[2] {
                self.coords = [unit, c1, c2];
                rule.configuration_into(self.coords, &mut next);
                let verdict = self.check(&next);
                let p = self.kin.world_from_flange.translation.vector;
                verdicts.push(verdict);
                tcp_m.push([p.x as f32, p.y as f32, p.z as f32]);
            }
        }
        Block {
            unit,
            verdicts,
            tcp_m,
        }
    }

    /// Moves the chain to `next` (recomputing only from the first changed joint) and returns
    /// the node's verdict.
    fn check(&mut self, next: &[f64]) -> Verdict {
        let n = self.q.len();
        let first = if self.valid {
            (0..n)
                .find(|&i| self.q[i].to_bits() != next[i].to_bits())
                .unwrap_or(n)
        } else {
            0
        };
        self.valid = true;
        self.q.copy_from_slice(next);
        if first < n {
            self.move_from(first);
        }
        // The order of checks within one category never changes the verdict, so the shape
        // and the pair that blocked the previous node are tried first: neighbours are usually
        // blocked by the same one.
        if self.obstacle_blocked() {
            return Verdict::Obstacle;
        }
        if self.self_blocked() {
            return Verdict::SelfCollision;
        }
        let singular = self
            .setup
            .robot
            .singularity(&self.kin, self.setup.threshold)
            .is_some_and(|s| s.kind.is_some());
        if singular {
            Verdict::Singular
        } else {
            Verdict::Free
        }
    }

    /// True when some shape is closer than the margin to an obstacle.
    fn obstacle_blocked(&mut self) -> bool {
        let n = self.shapes.len();
        if n == 0 {
            return false;
        }
        let last = self.last_blocking_shape;
        for i in std::iter::once(last).chain((0..n).filter(|&i| i != last)) {
            if self.shape_known[i] == Known::Unknown {
                self.shape_known[i] = if self.shape_clear(i) {
                    Known::Clear
                } else {
                    Known::Blocked
                };
            }
            if self.shape_known[i] == Known::Blocked {
                self.last_blocking_shape = i;
                return true;
            }
        }
        false
    }

    /// True when some self-collision pair is closer than the margin.
    fn self_blocked(&mut self) -> bool {
        let n = self.setup.pairs.len();
        if n == 0 {
            return false;
        }
        let last = self.last_blocking_pair;
        for p in std::iter::once(last).chain((0..n).filter(|&p| p != last)) {
            if self.pair_known[p] == Known::Unknown {
                let (i, j) = self.setup.pairs[p];
                let margin = self.setup.pair_margins[p];
                let clear = surely_clear(&self.balls[i], &self.balls[j], margin)
                    || distance_ssv_ssv(&self.shapes[i], &self.shapes[j]).distance >= margin;
                self.pair_known[p] = if clear { Known::Clear } else { Known::Blocked };
            }
            if self.pair_known[p] == Known::Blocked {
                self.last_blocking_pair = p;
                return true;
            }
        }
        false
    }

    /// True when shape `i` is at least the margin from every obstacle.
    fn shape_clear(&self, i: usize) -> bool {
        let margin = self.setup.obstacle_margins[i];
        let (shape, ball) = (&self.shapes[i], &self.balls[i]);
        self.setup
            .obstacles
            .iter()
            .zip(&self.setup.obstacle_balls)
            .all(|(o, ob)| {
                surely_clear(ball, ob, margin) || distance_ssv_ssv(shape, o).distance >= margin
            })
    }

    /// Recomputes the frames of joints `first..` and everything attached to them, with the
    /// operations of `Robot::forward_kinematics_into` in the same order (bit-identical).
    fn move_from(&mut self, first: usize) {
        let robot = self.setup.robot;
        let n = robot.dof();
        let mut world_from_link = self.kin.world_from_link[first];
        for i in first..n {
            let joint = &robot.joints[i];
            let qi = self.q[i];
            let world_from_joint = world_from_link * joint.parent_from_joint;
            self.kin.world_from_dh[i] = world_from_joint;
            let (s, c) = match self.setup.axis_of[i] {
                Some(a) => self.setup.half[a][self.coords[a]],
                None => {
                    let cached = &mut self.half_cache[i];
                    if cached.0 != qi.to_bits() {
                        let (s, c) = (0.5 * (qi + joint.offset_rad)).sin_cos();
                        *cached = (qi.to_bits(), s, c);
                    }
                    (cached.1, cached.2)
                }
            };
            let a = joint.axis.as_ref();
            let r = world_from_joint.rotation.as_ref();
            let rotation = if a.x == 0.0 && a.y == 0.0 && a.z == 1.0 {
                Quaternion::new(
                    r.w * c - r.k * s,
                    r.i * c + r.j * s,
                    r.j * c - r.i * s,
                    r.k * c + r.w * s,
                )
            } else {
                r * Quaternion::new(c, a.x * s, a.y * s, a.z * s)
            };
            world_from_link = Isometry3::from_parts(
                world_from_joint.translation,
                UnitQuaternion::new_unchecked(rotation),
            );
            self.kin.world_from_link[i + 1] = world_from_link;
        }
        let world_from_flange = world_from_link * robot.link_n_from_flange;
        self.kin.world_from_dh[n] = world_from_flange;
        self.kin.world_from_flange = world_from_flange;

        // Link `l` moves when any joint `< l` changed, i.e. when `l > first`.
        for (k, shape) in robot.shapes.iter().enumerate() {
            let moved = shape.link > first;
            self.moved[k] = moved;
            if moved {
                self.shapes[k] = match self.kin.world_from_link.get(shape.link) {
                    Some(world_from_link) => shape.ssv.transformed(world_from_link),
                    None => shape.ssv,
                };
                self.balls[k] = bounding_ball(&self.shapes[k]);
                self.shape_known[k] = Known::Unknown;
            }
        }
        for (p, &(i, j)) in self.setup.pairs.iter().enumerate() {
            if self.moved[i] || self.moved[j] {
                self.pair_known[p] = Known::Unknown;
            }
        }
    }
}

/// A progress bar on stderr, drawn only when asked for and once the build has run > 1 s.
struct Progress {
    enabled: bool,
    started: Instant,
    drawn: bool,
}

impl Progress {
    fn new(enabled: bool, started: Instant) -> Progress {
        Progress {
            enabled,
            started,
            drawn: false,
        }
    }

    fn draw(&mut self, done: usize, total: usize) {
        if !self.enabled || self.started.elapsed() < Duration::from_secs(1) {
            return;
        }
        const WIDTH: usize = 30;
        let filled = (done * WIDTH)
            .checked_div(total)
            .unwrap_or(WIDTH)
            .min(WIDTH);
        eprint!(
            "\rC-space [{}{}] {:>3}%  {done}/{total} nodes",
            "#".repeat(filled),
            " ".repeat(WIDTH - filled),
            (done * 100).checked_div(total).unwrap_or(100),
        );
        self.drawn = true;
    }

    fn finish(&mut self, total: usize) {
        if self.drawn {
            self.draw(total, total);
            eprintln!();
        }
    }
}
