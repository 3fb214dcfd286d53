//! The `priority` strategy: prioritized planning in configuration space-time (Erdmann &
//! Lozano-Pérez 1987). The arms are planned one after another in a priority order; each searches
//! its lattice in space-time with the C-space's lattice moves plus "wait", treating the timed
//! trajectories of the arms planned before it as moving obstacles (an arm that has arrived holds
//! its goal for ever). The search is safe-interval path planning (SIPP, Phillips & Likhachev
//! 2011): a state is a node and one of its safe intervals, not a node and a tick, so waiting
//! does not multiply the states by the ticks. Every transition is certified against every earlier arm with
//! [`certify_pair`](crate::collision::certify_pair) after a bounding-ball cull; static obstacles and self-collision are the
//! C-space's (free nodes). Owns the space-time search and the order loop, not the C-space, the
//! plan file or the choice of strategy.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::hash::{BuildHasherDefault, Hasher};
use std::time::{Duration, Instant};

use crate::collision::{ArmCollider, PosedArm, arm_arm_clearance, ball_gap, enclosing_ball};
use crate::cspace::CSpace;
use crate::geometry::{BoundingBall, Ssv, distance_ssv_ssv};
use crate::scene::Scene;

use super::ArmPath;
use super::step::{StepBalls, certified_with_ends, closest_balls, culled};

#[cfg(test)]
mod tests;

/// Limits of [`prioritized`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PriorityOptions {
    /// Priority orders tried at most: the scene order first, then the other permutations in
    /// lexicographic order.
    pub max_orders: usize,
    /// The latest tick any arm may arrive at (tick 0 is the start).
    pub max_ticks: usize,
    /// Space-time states expanded at most, over all arms and orders together.
    pub max_expansions: usize,
    /// How often a step may be halved while certifying it against another arm.
    pub max_subdivision_depth: u32,
}

impl Default for PriorityOptions {
    /// 24 orders (every order of four arms), 2 000 ticks, 400 000 expansions (the shipped
    /// three- and four-arm cells need about 14 000 and `make_way` 192 000, which takes about
    /// 14 s of one core; a cell that reaches the bound takes about twice that), depth 6 (as the
    /// paper strategy's [`super::Options`]).
    fn default() -> Self {
        PriorityOptions {
            max_orders: 24,
            max_ticks: 2_000,
            max_expansions: 400_000,
            max_subdivision_depth: 6,
        }
    }
}

/// The result of [`prioritized`].
#[derive(Debug, Clone, PartialEq)]
pub struct PriorityReport {
    /// Timed paths: every arm the same number of entries (one per global tick; a wait repeats
    /// the previous node and configuration); `None` when no order worked.
    pub paths: Option<Vec<ArmPath>>,
    /// The order that worked (arm indices, highest priority first).
    pub order: Option<Vec<usize>>,
    /// Every order tried, in the order tried, with why it failed, or `"ok"`.
    pub orders_tried: Vec<(Vec<usize>, String)>,
    /// Space-time states expanded over every arm and order.
    pub nodes_expanded: usize,
    /// Wall time of the whole run.
    pub elapsed: Duration,
}

/// Plans every arm of `scene` with the `priority` strategy. `cspaces[i]` belongs to arm `i`.
/// `algorithm_heuristic_paths`, when given (e.g. the step-1 paths, one per arm), breaks ties
/// between equally good states towards the nodes of the arm's given path; it never changes
/// which states are admissible. Deterministic: the same inputs give the same report (apart
/// from `elapsed`).
pub fn prioritized(
    scene: &Scene,
    cspaces: &[CSpace],
    algorithm_heuristic_paths: Option<&[ArmPath]>,
    options: &PriorityOptions,
) -> PriorityReport {
    let started = Instant::now();
    let n = scene.arms.len().min(cspaces.len());
    let colliders: Vec<ArmCollider<'_>> = (0..n).map(|i| ArmCollider::new(scene, i)).collect();
    let hints: Vec<Vec<u32>> = (0..n)
        .map(|i| {
            let mut nodes = algorithm_heuristic_paths
                .and_then(|p| p.get(i))
                .map(|p| p.nodes.clone())
                .unwrap_or_default();
            nodes.sort_unstable();
            nodes.dedup();
            nodes
        })
        .collect();
    let distances: Vec<Option<GoalDistances>> =
        (0..n).map(|i| GoalDistances::new(&cspaces[i])).collect();
    let world = World {
        scene,
        cspaces,
        colliders: &colliders,
        hints: &hints,
        distances: &distances,
        options,
    };
    let mut report = PriorityReport {
        paths: None,
        order: None,
        orders_tried: Vec::new(),
        nodes_expanded: 0,
        elapsed: Duration::ZERO,
    };
    // Results per order prefix: consecutive orders share their first arms, whose plans only
    // depend on the arms before them.
    let mut memo: BTreeMap<Vec<usize>, Result<Vec<u32>, String>> = BTreeMap::new();
    for order in orders(n, options.max_orders) {
        match world.plan_order(&order, &mut memo, &mut report.nodes_expanded) {
            Ok(timed) => {
                report.orders_tried.push((order.clone(), "ok".to_string()));
                report.paths = Some(common_clock(cspaces, &order, &timed));
                report.order = Some(order);
                break;
            }
            Err(reason) => report.orders_tried.push((order, reason)),
        }
    }
    report.elapsed = started.elapsed();
    report
}

/// The first `max` permutations of `0..n` in lexicographic order (the identity, the scene
/// order, is the first).
pub(super) fn orders(n: usize, max: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut p: Vec<usize> = (0..n).collect();
    while out.len() < max {
        out.push(p.clone());
        // Next permutation: the rightmost ascent, swapped with the smallest larger element to
        // its right, and the tail reversed.
        let Some(i) = (1..p.len()).rev().find(|&i| p[i - 1] < p[i]) else {
            break;
        };
        let pivot = i - 1;
        let Some(j) = (i..p.len()).rev().find(|&j| p[j] > p[pivot]) else {
            break;
        };
        p.swap(pivot, j);
        p[i..].reverse();
    }
    out
}

/// What a move or a wait costs per tick, on top of the TCP distance the move covers (m): a
/// millimetre, so that among paths of one length the earlier arrival wins, and waiting a tick
/// costs less than any detour of more than a millimetre.
const TICK_COST_M: f64 = 1e-3;

/// The heuristic's weight in the search's priority `g + w·h`. Above 1 the search dives towards
/// the goal and finds a path of at most about `w` times the least cost (weighted A*); the
/// heuristic itself stays admissible.
const HEURISTIC_WEIGHT: f64 = 2.0;

/// How far the backward Dijkstra runs, as a multiple of the start's distance to the goal.
const DIJKSTRA_REACH: f64 = 1.25;

/// The static lattice distances to an arm's goal, over its free nodes (the lattice is
/// undirected, so one backward search from the goal gives every node's distance).
struct GoalDistances {
    /// Shortest TCP path length (m) to the goal, scaled by `1 − 1e-12` against rounding
    /// (backward Dijkstra on [`CSpace::edge_cost`]), or a lower bound on it for nodes beyond
    /// [`DIJKSTRA_REACH`] times the start's; infinity where the goal cannot be reached.
    length_m: Vec<f64>,
    /// Lattice coordinates of the goal: a node needs at least its Chebyshev distance to them in
    /// lattice steps (each step changes every coordinate by at most one).
    goal: [usize; 3],
}

impl GoalDistances {
    /// `None` when the goal is blocked.
    fn new(cs: &CSpace) -> Option<GoalDistances> {
        if !cs.lattice.is_free(cs.goal) {
            return None;
        }
        let goal = cs.lattice.coords(cs.goal)?;
        // Dijkstra from the goal, stopped once it settles nodes 1.25 times as far as the start:
        // a node not settled by then is at least that far, so `radius` is an admissible value
        // for it, and the search hardly ever strays that far from the static shortest path.
        // When the queue runs dry instead, the nodes not settled cannot reach the goal.
        let mut length_m = vec![f64::INFINITY; cs.lattice.len()];
        let mut open = BinaryHeap::new();
        let mut radius = f64::INFINITY;
        let mut stop = f64::INFINITY;
        length_m[cs.goal as usize] = 0.0;
        open.push(Reverse((0.0f64.to_bits(), cs.goal)));
        while let Some(Reverse((bits, n))) = open.pop() {
            let d = f64::from_bits(bits);
            if d > length_m[n as usize] {
                continue;
            }
            if n == cs.start {
                stop = DIJKSTRA_REACH * d + TICK_COST_M;
            }
            if d > stop {
                radius = d;
                break;
            }
            cs.lattice.for_each_free_neighbour(n, |m| {
                let via = d + cs.edge_cost(n, m);
                if via < length_m[m as usize] {
                    length_m[m as usize] = via;
                    open.push(Reverse((via.to_bits(), m)));
                }
            });
        }
        for d in &mut length_m {
            // Settled nodes keep their distance; the rest are at least `radius` away.
            *d = d.min(radius) * (1.0 - 1e-12);
        }
        Some(GoalDistances { length_m, goal })
    }

    /// Whether the goal can be reached from `node` at all.
    fn reachable(&self, node: u32) -> bool {
        self.length_m[node as usize].is_finite()
    }

    /// Admissible and consistent cost-to-go of `node` (coordinates `coords`) at tick `t` when
    /// the goal can be held from tick `hold`: the static length plus the tick cost of the
    /// larger of the lattice steps left and the ticks until `hold`.
    fn heuristic(&self, node: u32, coords: [usize; 3], t: u32, hold: u32) -> f64 {
        let steps = (0..3)
            .map(|a| coords[a].abs_diff(self.goal[a]))
            .max()
            .unwrap_or(0) as u32;
        let ticks = steps.max(hold.saturating_sub(t));
        self.length_m[node as usize] + TICK_COST_M * f64::from(ticks)
    }
}

/// Every arm's timed nodes on the common clock: all as long as the longest, an arm holding its
/// goal after it arrives. `timed[k]` belongs to arm `order[k]`; the result is by arm index.
fn common_clock(cspaces: &[CSpace], order: &[usize], timed: &[Vec<u32>]) -> Vec<ArmPath> {
    let ticks = timed.iter().map(Vec::len).max().unwrap_or(0);
    let mut paths = vec![
        ArmPath {
            nodes: Vec::new(),
            configurations: Vec::new(),
        };
        order.len()
    ];
    for (&arm, nodes) in order.iter().zip(timed) {
        let cs = &cspaces[arm];
        let nodes: Vec<u32> = (0..ticks).map(|t| nodes[t.min(nodes.len() - 1)]).collect();
        paths[arm] = ArmPath {
            configurations: nodes.iter().map(|&n| cs.configuration(n)).collect(),
            nodes,
        };
    }
    paths
}

/// What every arm's search shares.
struct World<'a> {
    scene: &'a Scene,
    cspaces: &'a [CSpace],
    colliders: &'a [ArmCollider<'a>],
    /// Per arm: the sorted nodes of its hint path (may be empty).
    hints: &'a [Vec<u32>],
    /// Per arm: its static distances to its goal.
    distances: &'a [Option<GoalDistances>],
    options: &'a PriorityOptions,
}

impl World<'_> {
    /// Plans the arms of `order` in turn; the timed nodes of each, in `order`'s order, or why
    /// the order failed.
    fn plan_order(
        &self,
        order: &[usize],
        memo: &mut BTreeMap<Vec<usize>, Result<Vec<u32>, String>>,
        expanded: &mut usize,
    ) -> Result<Vec<Vec<u32>>, String> {
        let mut timed: Vec<Vec<u32>> = Vec::with_capacity(order.len());
        let mut moving: Vec<Trajectory> = Vec::with_capacity(order.len());
        for (k, &arm) in order.iter().enumerate() {
            let prefix = order[..=k].to_vec();
            let result = match memo.get(&prefix) {
                Some(r) => r.clone(),
                None => {
                    let r = self.plan_arm(arm, &moving, expanded);
                    memo.insert(prefix, r.clone());
                    r
                }
            };
            let nodes = result.map_err(|why| {
                format!(
                    "arm `{}` (priority {} of {}): {why}",
                    self.scene.arms[arm].name,
                    k + 1,
                    order.len()
                )
            })?;
            moving.push(Trajectory::new(
                &self.colliders[arm],
                &self.cspaces[arm],
                &nodes,
            ));
            timed.push(nodes);
        }
        Ok(timed)
    }

    /// One arm's space-time search among the `moving` arms: its timed nodes (start at tick 0, goal
    /// at the last), or why there are none.
    fn plan_arm(
        &self,
        arm: usize,
        moving: &[Trajectory],
        expanded: &mut usize,
    ) -> Result<Vec<u32>, String> {
        let Some(dist) = self.distances[arm].as_ref() else {
            return Err("its goal is not a free node of its C-space".to_string());
        };
        let cs = &self.cspaces[arm];
        if !dist.reachable(cs.start) {
            return Err(
                "its goal cannot be reached from its start among the static obstacles \
                 (no lattice path)"
                    .to_string(),
            );
        }
        let mut st = SpaceTime::new(self, arm, moving);
        let nodes = st.search(dist, &self.hints[arm], expanded)?;
        st.check_static(&nodes)?;
        Ok(nodes)
    }
}

/// An arm's timed trajectory, posed at every tick, as a moving obstacle.
struct Trajectory<'a> {
    collider: &'a ArmCollider<'a>,
    configurations: Vec<Vec<f64>>,
    ssvs: Vec<Vec<Ssv>>,
    balls: Vec<Vec<BoundingBall>>,
    /// Per tick: a ball enclosing the whole arm.
    hulls: Vec<BoundingBall>,
    /// Per tick `t`: the displacement bound of the step `t → t + 1` (the last is 0).
    deltas: Vec<f64>,
    /// Per block of [`BLOCK_TICKS`] ticks: a ball enclosing the arm over the block's ticks and
    /// the steps out of them (each tick's enclosing ball grown by its step's displacement
    /// bound), so one test clears a node for the whole block.
    blocks: Vec<BoundingBall>,
    /// The same per block and link: each link ball grown by its step's bound, enclosed.
    link_blocks: Vec<Vec<BoundingBall>>,
}

/// Ticks per block of [`Trajectory::blocks`].
const BLOCK_TICKS: usize = 16;

impl<'a> Trajectory<'a> {
    fn new(collider: &'a ArmCollider<'a>, cs: &CSpace, nodes: &[u32]) -> Trajectory<'a> {
        let configurations: Vec<Vec<f64>> = nodes.iter().map(|&n| cs.configuration(n)).collect();
        let mut posed = collider.posed_buffer();
        let (mut ssvs, mut balls, mut hulls) = (Vec::new(), Vec::new(), Vec::new());
        for q in &configurations {
            collider.pose(q, &mut posed);
            hulls.push(enclosing_ball(&posed.balls));
            ssvs.push(posed.ssvs.clone());
            balls.push(posed.balls.clone());
        }
        let mut deltas: Vec<f64> = configurations
            .windows(2)
            .map(|w| collider.bound.displacement(&w[0], &w[1]))
            .collect();
        deltas.push(0.0);
        let grown: Vec<BoundingBall> = hulls
            .iter()
            .zip(&deltas)
            .map(|(h, d)| BoundingBall {
                center: h.center,
                radius: h.radius + d,
            })
            .collect();
        let blocks = grown.chunks(BLOCK_TICKS).map(enclosing_ball).collect();
        let links = balls.first().map_or(0, Vec::len);
        let link_blocks = (0..hulls.len().div_ceil(BLOCK_TICKS))
            .map(|b| {
                let ticks = b * BLOCK_TICKS..((b + 1) * BLOCK_TICKS).min(hulls.len());
                (0..links)
                    .map(|i| {
                        let grown: Vec<BoundingBall> = ticks
                            .clone()
                            .map(|k| BoundingBall {
                                center: balls[k][i].center,
                                radius: balls[k][i].radius + deltas[k],
                            })
                            .collect();
                        enclosing_ball(&grown)
                    })
                    .collect()
            })
            .collect();
        Trajectory {
            collider,
            configurations,
            ssvs,
            balls,
            hulls,
            deltas,
            blocks,
            link_blocks,
        }
    }

    /// The last tick with motion; the arm holds its goal from here on.
    fn last(&self) -> usize {
        self.configurations.len() - 1
    }

    /// Whether an arm with link balls `balls` (enclosed by `hull`) is at least `margin` from
    /// this arm over every tick of block `b` and the steps out of them (past the last tick:
    /// from the held pose).
    fn block_clear(
        &self,
        b: usize,
        hull: &BoundingBall,
        balls: &[BoundingBall],
        margin: f64,
    ) -> bool {
        let (whole, links) = match (self.blocks.get(b), self.link_blocks.get(b)) {
            (Some(w), Some(l)) => (w, l.as_slice()),
            _ => (&self.hulls[self.last()], self.balls[self.last()].as_slice()),
        };
        ball_gap(hull, whole) >= margin || closest_balls(balls, links) >= margin
    }

    /// The displacement bound of the steps into and out of tick `t`, the larger.
    fn delta_around(&self, t: usize) -> f64 {
        let before = t
            .checked_sub(1)
            .map_or(0.0, |k| self.deltas[k.min(self.last())]);
        before.max(self.deltas[t.min(self.last())])
    }

    fn shapes(&self, t: usize) -> crate::collision::Shapes<'_> {
        let k = t.min(self.last());
        crate::collision::Shapes {
            ssvs: &self.ssvs[k],
            balls: &self.balls[k],
        }
    }
}

/// A multiplicative hasher for the search's small integer keys (`SipHash` dominated the profile).
/// Only lookups use it: no map's iteration order reaches a result.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u32(&mut self, n: u32) {
        self.write_u64(u64::from(n));
    }

    fn write_usize(&mut self, n: usize) {
        self.write_u64(n as u64);
    }

    fn write_u64(&mut self, n: u64) {
        self.0 = (self.0.rotate_left(5) ^ n).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

type HashMap<K, V> = std::collections::HashMap<K, V, BuildHasherDefault<KeyHasher>>;

/// One lattice node of the planned arm, posed once.
struct NodePose {
    q: Vec<f64>,
    ssvs: Vec<Ssv>,
    balls: Vec<BoundingBall>,
    hull: BoundingBall,
    /// Sign of det J (1 without singularity measures): a step between opposite signs crosses
    /// a singularity and is not taken, as in the other strategies.
    det_sign: f64,
}

/// A safe-interval state: lattice node and the index of one of its safe intervals.
type Key = (u32, u32);

/// A tick range `[from, to]` over which the arm can stay at one node: clear of every moving
/// arm at each tick and certified while holding between them. `to == FOREVER` when it
/// reaches past the moving arms' last tick (nothing moves any more).
type Interval = (u32, u32);

/// The end of an interval that lasts for ever.
const FOREVER: u32 = u32::MAX;

/// An open entry, least first: f and g (m, as bits: both are non-negative, so the bits order
/// like the values), deeper (larger g) first, on the hint path first, the state, its arrival
/// tick and its parent state.
type Open = Reverse<(u64, Reverse<u64>, u8, Key, u32, Option<Key>)>;

/// A closed state: arrival tick and parent state.
type Closed = HashMap<Key, (u32, Option<Key>)>;

/// The space-time search of one arm among moving ones.
struct SpaceTime<'w, 'a> {
    world: &'w World<'a>,
    arm: usize,
    cs: &'a CSpace,
    collider: &'a ArmCollider<'a>,
    moving: &'w [Trajectory<'a>],
    /// The last tick at which any moving arm moves (0 without any).
    horizon: usize,
    margin: f64,
    depth: u32,
    poses: Vec<NodePose>,
    /// Per lattice node: its index in `poses` + 1, or 0 before it is posed (a flat array: the
    /// search asks for a pose several times per step, and a hash lookup dominated).
    pose_of: Vec<u32>,
    /// Exact arm–arm clearance (m) of (node, tick capped at `horizon`, moving arm).
    clearances: HashMap<(u32, u32, usize), f64>,
    /// Per node: where its safe intervals (in time order) lie in `interval_store`, as
    /// (first, count).
    intervals: HashMap<u32, (u32, u32)>,
    /// Every node's safe intervals, back to back, so that the search reads a node's intervals
    /// in place instead of copying them out per successor.
    interval_store: Vec<Interval>,
    scratch: PosedArm,
}

impl<'w, 'a> SpaceTime<'w, 'a> {
    fn new(world: &'w World<'a>, arm: usize, moving: &'w [Trajectory<'a>]) -> Self {
        let collider = &world.colliders[arm];
        SpaceTime {
            world,
            arm,
            cs: &world.cspaces[arm],
            collider,
            moving,
            horizon: moving.iter().map(Trajectory::last).max().unwrap_or(0),
            margin: world.scene.safety_margin_m,
            depth: world.options.max_subdivision_depth,
            poses: Vec::new(),
            pose_of: vec![0; world.cspaces[arm].lattice.len()],
            clearances: HashMap::default(),
            intervals: HashMap::default(),
            interval_store: Vec::new(),
            scratch: collider.posed_buffer(),
        }
    }

    /// Index into `poses` of `node`, posing it on first use.
    fn pose(&mut self, node: u32) -> usize {
        if let Some(&i @ 1..) = self.pose_of.get(node as usize) {
            return i as usize - 1;
        }
        let q = self.cs.configuration(node);
        self.collider.pose(&q, &mut self.scratch);
        let arm = &self.world.scene.arms[self.arm];
        let det_sign = arm
            .robot
            .singularity(&self.scratch.kin, arm.planning.singularity_threshold)
            .map_or(1.0, |s| s.det.signum());
        self.poses.push(NodePose {
            q,
            ssvs: self.scratch.ssvs.clone(),
            balls: self.scratch.balls.clone(),
            hull: enclosing_ball(&self.scratch.balls),
            det_sign,
        });
        let i = self.poses.len() - 1;
        if let Some(slot) = self.pose_of.get_mut(node as usize) {
            *slot = i as u32 + 1;
        }
        i
    }

    /// Exact clearance (m) of the arm at `node` to moving arm `j` at tick `t`.
    fn clearance(&mut self, node: u32, t: usize, j: usize) -> f64 {
        let key = (node, t.min(self.horizon) as u32, j);
        if let Some(&d) = self.clearances.get(&key) {
            return d;
        }
        let p = self.pose(node);
        let pose = &self.poses[p];
        let mine = crate::collision::Shapes {
            ssvs: &pose.ssvs,
            balls: &pose.balls,
        };
        let d = arm_arm_clearance(mine, self.moving[j].shapes(t)).map_or(f64::INFINITY, |c| c.2);
        self.clearances.insert(key, d);
        d
    }

    /// The safe intervals of `node` (computed on first use): maximal runs of ticks at which
    /// the arm there is clear of every moving arm, with every hold between consecutive ticks
    /// certified. The last run reaches [`FOREVER`] when it includes the moving arms' last tick.
    fn intervals(&mut self, node: u32) -> &[Interval] {
        let (first, count) = self.interval_span(node);
        &self.interval_store[first..first + count]
    }

    /// Where [`SpaceTime::intervals`] of `node` lie in `interval_store`: (first, count).
    fn interval_span(&mut self, node: u32) -> (usize, usize) {
        let (first, count) = match self.intervals.get(&node) {
            Some(&span) => span,
            None => {
                let runs = self.compute_intervals(node);
                let span = (self.interval_store.len() as u32, runs.len() as u32);
                self.interval_store.extend_from_slice(&runs);
                self.intervals.insert(node, span);
                span
            }
        };
        (first as usize, count as usize)
    }

    /// Whether the step `n → m` over ticks `t → t + 1` is certified against every moving arm
    /// (and crosses no singularity): a cull by the arms' enclosing balls swept by their motion
    /// bounds, then the exact end clearances, then [`certify_pair`](crate::collision::certify_pair) with subdivision.
    fn step_clear(&mut self, n: u32, m: u32, t: usize) -> bool {
        let (pn, pm) = (self.pose(n), self.pose(m));
        if self.poses[pn].det_sign * self.poses[pm].det_sign < 0.0 {
            return false;
        }
        let own = self
            .collider
            .bound
            .displacement(&self.poses[pn].q, &self.poses[pm].q);
        let moving = self.moving;
        for (j, other) in moving.iter().enumerate() {
            let (k0, k1) = (t.min(other.last()), (t + 1).min(other.last()));
            let delta = own + other.deltas[k0];
            let mine = StepBalls {
                hulls: (&self.poses[pn].hull, &self.poses[pm].hull),
                shapes: (&self.poses[pn].balls, &self.poses[pm].balls),
            };
            let theirs = StepBalls {
                hulls: (&other.hulls[k0], &other.hulls[k1]),
                shapes: (&other.balls[k0], &other.balls[k1]),
            };
            if culled(mine, theirs, delta, self.margin) {
                continue;
            }
            let ends = (self.clearance(n, t, j), self.clearance(m, t + 1, j));
            let ok = certified_with_ends(
                (self.collider, (&self.poses[pn].q, &self.poses[pm].q)),
                (
                    other.collider,
                    (&other.configurations[k0], &other.configurations[k1]),
                ),
                ends,
                delta,
                self.margin,
                self.depth,
            );
            if !ok {
                return false;
            }
        }
        true
    }

    /// [`SpaceTime::intervals`], computed: blocks of ticks whose balls are clear of the node's
    /// balls are clear at once, with every hold in them; the rest tick by tick.
    fn compute_intervals(&mut self, node: u32) -> Vec<Interval> {
        let p = self.pose(node);
        let ticks = self.horizon + 1;
        // The arm cannot be here before the lattice steps from its start (each tick moves
        // every coordinate by at most one), so earlier ticks are never asked about.
        let first = self.earliest_tick(node).min(self.horizon);
        // Per tick: clear, and whether it is clear by at least the steps' bounds around it
        // (then the holds into and out of it need no further test).
        let mut clear = vec![false; ticks];
        let mut strong = vec![false; ticks];
        for b in first / BLOCK_TICKS..ticks.div_ceil(BLOCK_TICKS) {
            let range = (b * BLOCK_TICKS).max(first)..((b + 1) * BLOCK_TICKS).min(ticks);
            let pose = &self.poses[p];
            let far = self
                .moving
                .iter()
                .all(|o| o.block_clear(b, &pose.hull, &pose.balls, self.margin));
            for t in range {
                if far {
                    clear[t] = true;
                    strong[t] = true;
                } else {
                    (clear[t], strong[t]) = self.tick_clearance(node, t);
                }
            }
        }
        let mut runs: Vec<Interval> = Vec::new();
        let mut open: Option<u32> = None;
        for t in first..ticks {
            let held = t > first
                && clear[t - 1]
                && clear[t]
                && ((strong[t - 1] && strong[t]) || self.step_clear(node, node, t - 1));
            match open {
                Some(from) if !(clear[t] && held) => {
                    runs.push((from, t as u32 - 1));
                    open = clear[t].then_some(t as u32);
                }
                None if clear[t] => open = Some(t as u32),
                _ => {}
            }
        }
        if let Some(from) = open {
            runs.push((from, FOREVER));
        }
        runs
    }

    /// The lattice steps from the start to `node`: the earliest tick the arm can be there.
    fn earliest_tick(&self, node: u32) -> usize {
        let (Some(a), Some(b)) = (
            self.cs.lattice.coords(node),
            self.cs.lattice.coords(self.cs.start),
        ) else {
            return 0;
        };
        (0..3).map(|i| a[i].abs_diff(b[i])).max().unwrap_or(0)
    }

    /// Whether the arm at `node` is clear of every moving arm at tick `t`, and whether by at
    /// least the moving arms' step bounds around `t` (so a hold into or out of `t` is
    /// certified: `0.5·(d0 + d1 − δ) ≥ margin` when both ends are `margin + δ` away).
    fn tick_clearance(&mut self, node: u32, t: usize) -> (bool, bool) {
        let p = self.pose(node);
        let pose = &self.poses[p];
        let mut strong = true;
        for other in self.moving {
            let k = t.min(other.last());
            let needed = self.margin + other.delta_around(t);
            if ball_gap(&pose.hull, &other.hulls[k]) >= needed {
                continue;
            }
            // A threshold query, not the clearance: only shape pairs whose balls are closer
            // than `needed` are measured, and the first one inside the margin decides.
            for (a, ball_a) in pose.ssvs.iter().zip(&pose.balls) {
                for (b, ball_b) in other.ssvs[k].iter().zip(&other.balls[k]) {
                    if ball_gap(ball_a, ball_b) >= needed {
                        continue;
                    }
                    let d = distance_ssv_ssv(a, b).distance;
                    if d < self.margin {
                        return (false, false);
                    }
                    strong &= d >= needed;
                }
            }
        }
        (true, strong)
    }

    /// Safe-interval path planning (Phillips & Likhachev 2011) over the arm's lattice: weighted
    /// A* over (node, safe interval) from the start's first interval to the goal's last one
    /// (which lasts for ever). A successor is a lattice move departing at the earliest tick
    /// within both intervals whose step is certified; the arm waits at its node until then. A
    /// move costs its TCP distance plus [`TICK_COST_M`] per tick from arrival to arrival (so
    /// waiting costs the tick cost alone). A state is expanded again when it is reached at a
    /// strictly earlier tick than when it was expanded, so no timed path is lost to the cost
    /// order: every state is eventually expanded at the earliest tick it can be reached.
    fn search(
        &mut self,
        dist: &GoalDistances,
        hint: &[u32],
        expanded: &mut usize,
    ) -> Result<Vec<u32>, String> {
        let (start, goal) = (self.cs.start, self.cs.goal);
        if self.intervals(start).first().is_none_or(|iv| iv.0 != 0) {
            return Err(
                "its start is closer than the safety margin to an earlier arm at tick 0"
                    .to_string(),
            );
        }
        let goal_intervals = self.intervals(goal).to_vec();
        let Some(&(hold, FOREVER)) = goal_intervals.last() else {
            return Err(
                "its goal is closer than the safety margin to an earlier arm's final \
                 pose, so it can never stay there"
                    .to_string(),
            );
        };
        let final_goal: Key = (goal, goal_intervals.len() as u32 - 1);
        let options = self.world.options;
        let max_ticks = options.max_ticks.min(u32::MAX as usize - 1) as u32;
        if hold > max_ticks {
            return Err(format!(
                "it could hold its goal only from tick {hold}, after max_ticks = {max_ticks}"
            ));
        }
        let on_hint = |node: u32| -> u8 { u8::from(hint.binary_search(&node).is_err()) };
        let mut open: BinaryHeap<Open> = BinaryHeap::new();
        // Per state: the best (arrival tick, g) pushed, and the arrival it was expanded at.
        let mut best: HashMap<Key, (u32, f64)> = HashMap::default();
        let mut closed: Closed = HashMap::default();
        let f = |node: u32, t: u32, g: f64| -> u64 {
            let coords = self.cs.lattice.coords(node).unwrap_or_default();
            let h = dist.heuristic(node, coords, t, hold);
            (g + HEURISTIC_WEIGHT * h).to_bits()
        };
        open.push(Reverse((
            f(start, 0, 0.0),
            Reverse(0),
            on_hint(start),
            (start, 0),
            0,
            None,
        )));
        best.insert((start, 0), (0, 0.0));
        let mut here = 0usize;
        let mut neighbours = Vec::with_capacity(26);
        while let Some(Reverse((_, Reverse(g_bits), _, state, t, parent))) = open.pop() {
            if closed.get(&state).is_some_and(|&(at, _)| at <= t) {
                continue;
            }
            closed.insert(state, (t, parent));
            if state == final_goal {
                return Ok(unwind(&closed, state));
            }
            if *expanded >= options.max_expansions {
                return Err(format!(
                    "the work bound was reached: {} states expanded in all (this arm {here}, \
                     max_expansions = {})",
                    *expanded, options.max_expansions
                ));
            }
            *expanded += 1;
            here += 1;
            let (node, iv) = state;
            let stay_until = self.intervals(node)[iv as usize].1;
            let g = f64::from_bits(g_bits);
            neighbours.clear();
            self.cs
                .lattice
                .for_each_free_neighbour(node, |m| neighbours.push(m));
            for &m in &neighbours {
                if !dist.reachable(m) {
                    continue;
                }
                let edge = self.cs.edge_cost(node, m);
                let (first, count) = self.interval_span(m);
                for k in 0..count {
                    let (from, to) = self.interval_store[first + k];
                    let next: Key = (m, k as u32);
                    // Departure ticks: at or after arrival here, while this node's interval
                    // lasts, arriving within `m`'s interval, by max_ticks.
                    let lo = t.max(from.saturating_sub(1));
                    let hi = stay_until.min(to.saturating_sub(1)).min(max_ticks - 1);
                    if lo > hi {
                        if from > stay_until {
                            break;
                        }
                        continue;
                    }
                    // Only an earlier arrival than the one expanded, or a cheaper one than
                    // any pushed at least as early, can help.
                    if closed.get(&next).is_some_and(|&(at, _)| at <= lo + 1)
                        || best.get(&next).is_some_and(|&(at, bg)| {
                            at <= lo + 1 && bg <= g + edge + TICK_COST_M * f64::from(lo + 1 - t)
                        })
                    {
                        continue;
                    }
                    let Some(depart) = self.earliest_departure(node, m, lo, hi) else {
                        continue;
                    };
                    let arrive = depart + 1;
                    let g_next = g + edge + TICK_COST_M * f64::from(arrive - t);
                    if closed.get(&next).is_some_and(|&(at, _)| at <= arrive)
                        || best
                            .get(&next)
                            .is_some_and(|&(at, bg)| at <= arrive && bg <= g_next)
                    {
                        continue;
                    }
                    best.insert(next, (arrive, g_next));
                    open.push(Reverse((
                        f(m, arrive, g_next),
                        Reverse(g_next.to_bits()),
                        on_hint(m),
                        next,
                        arrive,
                        Some(state),
                    )));
                }
            }
        }
        Err(format!(
            "no timed path arrives by max_ticks = {max_ticks} ({here} states expanded, every \
             reachable one)"
        ))
    }

    /// The earliest tick in `lo..=hi` at which the step `n → m` can depart, certified. Past
    /// the moving arms' last tick nothing changes, so one tick there stands for all later ones.
    fn earliest_departure(&mut self, n: u32, m: u32, lo: u32, hi: u32) -> Option<u32> {
        let last_distinct = (self.horizon as u32).max(lo);
        (lo..=hi.min(last_distinct)).find(|&t| self.step_clear(n, m, t as usize))
    }

    /// Certifies every move of `nodes` against the obstacles and the arm itself (the C-space's
    /// margins already guarantee it; this is the same check the other strategies run).
    fn check_static(&self, nodes: &[u32]) -> Result<(), String> {
        for (t, w) in nodes.windows(2).enumerate() {
            if w[0] == w[1] {
                continue;
            }
            let (q0, q1) = (self.cs.configuration(w[0]), self.cs.configuration(w[1]));
            if !self.collider.certify_static(&q0, &q1, self.depth) {
                return Err(format!(
                    "its step from tick {t} to {} fails static certification",
                    t + 1
                ));
            }
        }
        Ok(())
    }
}

/// The timed nodes from tick 0 to `state`'s arrival, one per tick: each state's node from its
/// arrival until the tick before its successor's arrival (a wait), following the parents.
fn unwind(closed: &Closed, state: Key) -> Vec<u32> {
    let mut visits: Vec<(u32, u32)> = Vec::new();
    let mut at = Some(state);
    while let Some(key) = at {
        let Some(&(t, parent)) = closed.get(&key) else {
            break;
        };
        visits.push((key.0, t));
        at = parent;
    }
    visits.reverse();
    let mut out = Vec::new();
    for (i, &(node, t)) in visits.iter().enumerate() {
        let until = visits.get(i + 1).map_or(t + 1, |&(_, next)| next);
        out.extend(std::iter::repeat_n(node, (until - t) as usize));
    }
    out
}
