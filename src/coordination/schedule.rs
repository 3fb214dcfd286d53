//! `schedule`: keeps every arm's path and chooses *when* each arm moves (path–velocity
//! decomposition). Two arms: the coordination diagram over the paths' tick indices, each cell
//! certified with [`certify_pair`] over the whole rectangle of the two segments, deadlock cells
//! (from which the goal corner cannot be reached) computed and excluded, and a minimum-makespan
//! monotone schedule by A*. More arms: prioritized scheduling along the fixed paths in a
//! (k, tick) space-time search with "step" and "wait", trying other priority orders on failure.
//! Only arm–arm clearance is checked here: each path was certified alone against the static
//! obstacles and itself, and waiting (repeating a configuration) adds no motion, so those
//! checks still hold for the timed paths.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::collision::{arm_arm_clearance, certify_pair, enclosing_ball};
use crate::geometry::BoundingBall;
use crate::robot::motion::lerp;

use super::ArmPath;
use super::arm::{ArmModel, PosedPath};
use super::step::{StepBalls, certified_with_ends, culled};

/// How often a diagram cell's rectangle may be split into quadrants while certifying it
/// (4^depth pieces at most).
const CELL_SUBDIVISION_DEPTH: u32 = 3;

/// Arrangements of the arms tried at most by the N-arm scheduler (4! = 24).
pub const MAX_ORDERS: usize = 24;

/// The coordination diagram of two arms' paths: cell `(i, j)` is the pair of segment `i` of arm
/// `a` (entries `i → i + 1`, or the hold at its goal for the last index) and segment `j` of arm
/// `b`; it is blocked when the two motions over that rectangle of times may come closer than
/// the margin. Plain data for the picture renderer and the statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagram {
    /// The arms (scene indices): `a` along the columns (i), `b` along the rows (j).
    pub arms: (usize, usize),
    /// Entries of arm `a`'s path (columns).
    pub cols: usize,
    /// Entries of arm `b`'s path (rows).
    pub rows: usize,
    /// Row-major `[j * cols + i]`: the cell was evaluated and is blocked.
    pub blocked: Vec<bool>,
    /// Row-major: the cell was evaluated (lazy diagrams leave most untouched).
    pub known: Vec<bool>,
    /// Row-major: a free cell from which the goal corner cannot be reached by monotone moves
    /// through free cells (the south-west closure of blocked regions). Only computed when every
    /// cell is evaluated; all `false` otherwise.
    pub deadlock: Vec<bool>,
    /// How many cells were certified.
    pub evaluated: u64,
    /// The chosen schedule: `(i, j)` per tick, from `(0, 0)` to `(cols - 1, rows - 1)`; empty when
    /// there is none.
    pub schedule: Vec<(usize, usize)>,
}

impl Diagram {
    /// Blocked cells (among the evaluated ones).
    pub fn blocked_count(&self) -> usize {
        self.blocked.iter().filter(|&&b| b).count()
    }

    /// Deadlock cells.
    pub fn deadlock_count(&self) -> usize {
        self.deadlock.iter().filter(|&&b| b).count()
    }
}

/// Why no schedule exists.
#[derive(Debug, Clone, PartialEq)]
pub enum NoSchedule {
    /// Two arms: the diagram has no monotone path from `(0, 0)` to the goal corner.
    Diagram {
        /// The arms of the diagram.
        arms: (usize, usize),
        /// Whether the start corner itself is blocked (the arms' starts are too close).
        start_blocked: bool,
        /// Whether the goal corner is blocked (the two goals are too close).
        goal_blocked: bool,
        /// `(arm, other, entry)`: `arm` holding its goal blocks `other` at that entry of its
        /// path, for ever (the first such entry; the other arm's goal side checked second).
        goal_blocks: Option<(usize, usize, usize)>,
    },
    /// N arms: for every order tried, some arm found no timing against the arms before it.
    Prioritized {
        /// Orders tried.
        orders_tried: usize,
        /// In the first order, the arm that failed and the arms scheduled before it.
        first_failure: (usize, Vec<usize>),
    },
}

/// A schedule: per arm the index into its path at every tick (all of one length).
#[derive(Debug, Clone, PartialEq)]
pub struct Timed {
    /// `index[arm][t]`: the entry of arm's path at tick `t`.
    pub index: Vec<Vec<usize>>,
    /// The arrangement that succeeded (scene indices, highest priority first).
    pub order: Vec<usize>,
    /// Orders tried (1 when the scene order succeeded).
    pub orders_tried: usize,
}

impl Timed {
    /// The timed paths: each arm's path with its entries repeated where it waits.
    pub fn paths(&self, paths: &[ArmPath]) -> Vec<ArmPath> {
        self.index
            .iter()
            .zip(paths)
            .map(|(idx, p)| ArmPath {
                nodes: idx.iter().map(|&k| p.nodes[k]).collect(),
                configurations: idx.iter().map(|&k| p.configurations[k].clone()).collect(),
            })
            .collect()
    }
}

/// What a scheduling run did.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleReport {
    /// The schedule, or why there is none.
    pub result: Result<Timed, NoSchedule>,
    /// Diagram cells (two arms) or space-time steps against other arms (N arms) certified.
    pub evaluated: u64,
    /// The two-arm diagram (two arms only).
    pub diagram: Option<Diagram>,
}

/// Two arms' posed paths and their certification, with vertex clearances cached.
struct Pair<'m, 'a> {
    ma: &'m ArmModel<'a>,
    mb: &'m ArmModel<'a>,
    pa: &'m ArmPath,
    pb: &'m ArmPath,
    sa: &'m PosedPath,
    sb: &'m PosedPath,
    cols: usize,
    rows: usize,
    vertex: Vec<f64>,
    cell: Vec<u8>,
    evaluated: u64,
}

const UNKNOWN: u8 = 0;
const FREE: u8 = 1;
const BLOCKED: u8 = 2;

impl<'m, 'a> Pair<'m, 'a> {
    fn new(
        models: (&'m ArmModel<'a>, &'m ArmModel<'a>),
        paths: (&'m ArmPath, &'m ArmPath),
        posed: (&'m PosedPath, &'m PosedPath),
    ) -> Self {
        let (cols, rows) = (paths.0.nodes.len(), paths.1.nodes.len());
        Pair {
            ma: models.0,
            mb: models.1,
            pa: paths.0,
            pb: paths.1,
            sa: posed.0,
            sb: posed.1,
            cols,
            rows,
            vertex: vec![f64::NAN; cols * rows],
            cell: vec![UNKNOWN; cols * rows],
            evaluated: 0,
        }
    }

    /// Arm–arm clearance (m) with `a` at entry `i` and `b` at entry `j`.
    fn vertex(&mut self, i: usize, j: usize) -> f64 {
        let k = j * self.cols + i;
        if self.vertex[k].is_nan() {
            self.vertex[k] =
                arm_arm_clearance(self.sa.at(i), self.sb.at(j)).map_or(f64::INFINITY, |c| c.2);
        }
        self.vertex[k]
    }

    /// Whether cell `(i, j)` is free, certifying it on first use.
    fn free(&mut self, i: usize, j: usize) -> bool {
        let k = j * self.cols + i;
        if self.cell[k] == UNKNOWN {
            self.evaluated += 1;
            let ok = self.certify_cell(i, j);
            self.cell[k] = if ok { FREE } else { BLOCKED };
        }
        self.cell[k] == FREE
    }

    /// The cell's rectangle: `a` anywhere on segment `i` while `b` is anywhere on segment `j`.
    /// [`certify_pair`] without halving bounds the clearance at every point of the rectangle
    /// (any point is within `δa + δb` of the two diagonal corners together), so the rectangle
    /// is certified as a whole, split into quadrants where the bound is too loose.
    fn certify_cell(&mut self, i: usize, j: usize) -> bool {
        let (i1, j1) = ((i + 1).min(self.cols - 1), (j + 1).min(self.rows - 1));
        let d00 = self.vertex(i, j);
        let d11 = self.vertex(i1, j1);
        let d10 = self.vertex(i1, j);
        let d01 = self.vertex(i, j1);
        let margin = self.ma.scene.safety_margin_m;
        if d00.min(d11).min(d10).min(d01) < margin {
            return false;
        }
        let a = (
            self.pa.configurations[i].as_slice(),
            self.pa.configurations[i1].as_slice(),
        );
        let b = (
            self.pb.configurations[j].as_slice(),
            self.pb.configurations[j1].as_slice(),
        );
        certify_rect(
            self.ma,
            self.mb,
            a,
            b,
            [d00, d10, d01, d11],
            CELL_SUBDIVISION_DEPTH,
        )
    }
}

/// Arm–arm clearance (m) of `ma` at `qa` and `mb` at `qb`.
fn clearance_at(ma: &ArmModel<'_>, mb: &ArmModel<'_>, qa: &[f64], qb: &[f64]) -> f64 {
    let (mut pa, mut pb) = (ma.collider.posed_buffer(), mb.collider.posed_buffer());
    ma.collider.pose(qa, &mut pa);
    mb.collider.pose(qb, &mut pb);
    arm_arm_clearance(pa.shapes(), pb.shapes()).map_or(f64::INFINITY, |c| c.2)
}

/// Certifies the rectangle `a0 → a1` × `b0 → b1` with corner clearances
/// `[d(a0,b0), d(a1,b0), d(a0,b1), d(a1,b1)]`, splitting it into four at most `depth` times.
fn certify_rect(
    ma: &ArmModel<'_>,
    mb: &ArmModel<'_>,
    (a0, a1): (&[f64], &[f64]),
    (b0, b1): (&[f64], &[f64]),
    [d00, d10, d01, d11]: [f64; 4],
    depth: u32,
) -> bool {
    let margin = ma.scene.safety_margin_m;
    if d00.min(d10).min(d01).min(d11) < margin {
        return false;
    }
    if certify_pair(&ma.collider, &mb.collider, (a0, a1), (b0, b1), d00, d11, 0) {
        return true;
    }
    if depth == 0 {
        return false;
    }
    let (am, bm) = (lerp(a0, a1, 0.5), lerp(b0, b1, 0.5));
    let dm0 = clearance_at(ma, mb, &am, b0);
    let d0m = clearance_at(ma, mb, a0, &bm);
    let dmm = clearance_at(ma, mb, &am, &bm);
    let d1m = clearance_at(ma, mb, a1, &bm);
    let dm1 = clearance_at(ma, mb, &am, b1);
    let lo_a = (a0, am.as_slice());
    let hi_a = (am.as_slice(), a1);
    let lo_b = (b0, bm.as_slice());
    let hi_b = (bm.as_slice(), b1);
    certify_rect(ma, mb, lo_a, lo_b, [d00, dm0, d0m, dmm], depth - 1)
        && certify_rect(ma, mb, hi_a, lo_b, [dm0, d10, dmm, d1m], depth - 1)
        && certify_rect(ma, mb, lo_a, hi_b, [d0m, dmm, d01, dm1], depth - 1)
        && certify_rect(ma, mb, hi_a, hi_b, [dmm, d1m, dm1, d11], depth - 1)
}

/// Whether to certify every cell (for the picture and the deadlock count) or only the cells
/// the search touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evaluation {
    /// Every cell; deadlock cells are computed and excluded before the search.
    Full,
    /// Only the cells A* touches (deadlock cells are then never entered, but not counted).
    Lazy,
}

/// The two-arm coordination diagram of `paths` (arms `a`, `b`) and its minimum-makespan
/// schedule.
pub(super) fn schedule_two(
    models: (&ArmModel<'_>, &ArmModel<'_>),
    paths: (&ArmPath, &ArmPath),
    posed: (&PosedPath, &PosedPath),
    evaluation: Evaluation,
) -> (Diagram, Result<Vec<(usize, usize)>, NoSchedule>) {
    let arms = (models.0.index, models.1.index);
    let mut pair = Pair::new(models, paths, posed);
    let (cols, rows) = (pair.cols, pair.rows);
    let mut deadlock = vec![false; cols * rows];
    if evaluation == Evaluation::Full {
        deadlock = deadlock_cells(&mut pair);
    }
    let found = astar_diagram(&mut pair, &deadlock);
    let reason = found.is_none().then(|| {
        let start_blocked = !pair.free(0, 0);
        let goal_blocked = !pair.free(cols - 1, rows - 1);
        let a_blocks = (0..rows).find(|&j| !pair.free(cols - 1, j));
        let b_blocks = (0..cols).find(|&i| !pair.free(i, rows - 1));
        let goal_blocks = match (a_blocks, b_blocks) {
            (Some(j), _) => Some((arms.0, arms.1, j)),
            (None, Some(i)) => Some((arms.1, arms.0, i)),
            (None, None) => None,
        };
        NoSchedule::Diagram {
            arms,
            start_blocked,
            goal_blocked,
            goal_blocks,
        }
    });
    let diagram = Diagram {
        arms,
        cols,
        rows,
        blocked: pair.cell.iter().map(|&c| c == BLOCKED).collect(),
        known: pair.cell.iter().map(|&c| c != UNKNOWN).collect(),
        deadlock,
        evaluated: pair.evaluated,
        schedule: found.clone().unwrap_or_default(),
    };
    let result = match (found, reason) {
        (Some(s), _) => Ok(s),
        (None, Some(r)) => Err(r),
        (None, None) => Err(NoSchedule::Diagram {
            arms,
            start_blocked: false,
            goal_blocked: false,
            goal_blocks: None,
        }),
    };
    (diagram, result)
}

/// Certifies every cell and returns the free cells from which the goal corner cannot be
/// reached: a backward sweep, `reach(i, j) = free(i, j) && (goal || reach of a successor)`.
fn deadlock_cells(pair: &mut Pair<'_, '_>) -> Vec<bool> {
    let (cols, rows) = (pair.cols, pair.rows);
    let mut reach = vec![false; cols * rows];
    let mut deadlock = vec![false; cols * rows];
    for j in (0..rows).rev() {
        for i in (0..cols).rev() {
            let k = j * cols + i;
            if !pair.free(i, j) {
                continue;
            }
            let goal = i + 1 == cols && j + 1 == rows;
            let next = successors(i, j, cols, rows)
                .into_iter()
                .flatten()
                .any(|(x, y)| reach[y * cols + x]);
            reach[k] = goal || next;
            deadlock[k] = !reach[k];
        }
    }
    deadlock
}

/// The moves out of `(i, j)`: both step, `a` steps, `b` steps (in that order of preference).
fn successors(i: usize, j: usize, cols: usize, rows: usize) -> [Option<(usize, usize)>; 3] {
    let (ca, cb) = (i + 1 < cols, j + 1 < rows);
    [
        (ca && cb).then_some((i + 1, j + 1)),
        ca.then_some((i + 1, j)),
        cb.then_some((i, j + 1)),
    ]
}

/// A* from `(0, 0)` to the goal corner, one tick per move, heuristic `max(remaining a,
/// remaining b)` (admissible and consistent: each tick advances each arm by at most one entry).
/// Among the schedules of least makespan it takes one with the fewest changes of move (so the
/// arms stop and start as rarely as possible: every stop costs replay time to brake and
/// accelerate): the cost is (ticks, changes) compared in that order, over states (cell, last
/// move). Remaining ties go to the smaller state index; deterministic.
fn astar_diagram(pair: &mut Pair<'_, '_>, deadlock: &[bool]) -> Option<Vec<(usize, usize)>> {
    let (cols, rows) = (pair.cols, pair.rows);
    let goal = (cols - 1, rows - 1);
    let h = |i: usize, j: usize| (goal.0 - i).max(goal.1 - j);
    let usable =
        |pair: &mut Pair<'_, '_>, i: usize, j: usize| !deadlock[j * cols + i] && pair.free(i, j);
    if !usable(pair, 0, 0) {
        return None;
    }
    // State = cell * 3 + last move (0 both, 1 a, 2 b); the start counts as "both".
    let mut g = vec![(usize::MAX, usize::MAX); cols * rows * 3];
    let mut parent = vec![usize::MAX; cols * rows * 3];
    let mut heap = BinaryHeap::new();
    g[0] = (0, 0);
    heap.push(Reverse((h(0, 0), 0usize, 0usize, 0usize)));
    while let Some(Reverse((_, changes, ticks_done, state))) = heap.pop() {
        if (ticks_done, changes) > g[state] {
            continue;
        }
        let (cell, last) = (state / 3, state % 3);
        let (i, j) = (cell % cols, cell / cols);
        if (i, j) == goal {
            let mut out = vec![(i, j)];
            let mut at = state;
            while parent[at] != usize::MAX {
                at = parent[at];
                out.push(((at / 3) % cols, (at / 3) / cols));
            }
            out.reverse();
            return Some(out);
        }
        for (m, next) in successors(i, j, cols, rows).into_iter().enumerate() {
            let Some((x, y)) = next else { continue };
            let n = (y * cols + x) * 3 + m;
            let cost = (ticks_done + 1, changes + usize::from(m != last));
            if cost < g[n] && usable(pair, x, y) {
                g[n] = cost;
                parent[n] = state;
                heap.push(Reverse((cost.0 + h(x, y), cost.1, cost.0, n)));
            }
        }
    }
    None
}

/// The ball enclosing every shape's bounding ball at each entry of a posed path.
fn enclosing_balls(posed: &PosedPath, entries: usize) -> Vec<BoundingBall> {
    (0..entries)
        .map(|t| enclosing_ball(posed.at(t).balls))
        .collect()
}

/// One scheduled arm's timed trajectory, as the later arms see it.
struct Scheduled<'p> {
    arm: usize,
    path: &'p ArmPath,
    index: Vec<usize>,
}

impl Scheduled<'_> {
    fn at(&self, t: usize) -> usize {
        self.index[t.min(self.index.len() - 1)]
    }
}

/// The space-time search context of the N-arm scheduler.
struct SpaceTime<'m, 'a> {
    models: &'m [ArmModel<'a>],
    paths: &'m [ArmPath],
    posed: &'m [PosedPath],
    balls: Vec<Vec<BoundingBall>>,
    depth: u32,
    evaluated: u64,
}

impl SpaceTime<'_, '_> {
    /// Whether arm `a` moving from entry `k0` to `k1` during tick `t → t + 1` keeps the margin
    /// to every scheduled arm, which move as their timed trajectories say.
    fn step_ok(
        &mut self,
        a: usize,
        (k0, k1): (usize, usize),
        t: usize,
        done: &[Scheduled<'_>],
    ) -> bool {
        let margin = self.models[a].scene.safety_margin_m;
        let ma = &self.models[a];
        let da = ma.collider.bound.displacement(
            &self.paths[a].configurations[k0],
            &self.paths[a].configurations[k1],
        );
        for s in done {
            let (b0, b1) = (s.at(t), s.at(t + 1));
            let mb = &self.models[s.arm];
            let pb = s.path;
            let db = mb
                .collider
                .bound
                .displacement(&pb.configurations[b0], &pb.configurations[b1]);
            let delta = da + db;
            let mine = StepBalls {
                hulls: (&self.balls[a][k0], &self.balls[a][k1]),
                shapes: (self.posed[a].at(k0).balls, self.posed[a].at(k1).balls),
            };
            let theirs = StepBalls {
                hulls: (&self.balls[s.arm][b0], &self.balls[s.arm][b1]),
                shapes: (
                    self.posed[s.arm].at(b0).balls,
                    self.posed[s.arm].at(b1).balls,
                ),
            };
            if culled(mine, theirs, delta, margin) {
                continue;
            }
            self.evaluated += 1;
            let d = |k: usize, b: usize| {
                arm_arm_clearance(self.posed[a].at(k), self.posed[s.arm].at(b))
                    .map_or(f64::INFINITY, |c| c.2)
            };
            let ok = certified_with_ends(
                (
                    &ma.collider,
                    (
                        &self.paths[a].configurations[k0],
                        &self.paths[a].configurations[k1],
                    ),
                ),
                (
                    &mb.collider,
                    (&pb.configurations[b0], &pb.configurations[b1]),
                ),
                (d(k0, b0), d(k1, b1)),
                delta,
                margin,
                self.depth,
            );
            if !ok {
                return false;
            }
        }
        true
    }

    /// The earliest timing of arm `a` along its path against the scheduled arms: breadth-first
    /// over (entry k, tick t) with "step" (k + 1) preferred to "wait" (k), until `horizon`
    /// ticks. At its goal the arm must be able to hold until every scheduled arm is done.
    fn earliest(&mut self, a: usize, done: &[Scheduled<'_>], horizon: usize) -> Option<Vec<usize>> {
        let len = self.paths[a].nodes.len();
        let others_end = done.iter().map(|s| s.index.len() - 1).max().unwrap_or(0);
        let width = horizon + 1;
        let mut parent = vec![u32::MAX; len * width];
        let mut layer = vec![0usize];
        parent[0] = 0;
        for t in 0..horizon {
            if let Some(&k) = layer.iter().find(|&&k| k + 1 == len)
                && self.holds_until(a, k, t, others_end, done)
            {
                return Some(unwind(&parent, width, k, t));
            }
            let mut next = Vec::new();
            for &k in &layer {
                for k1 in [(k + 1).min(len - 1), k] {
                    let cell = k1 * width + t + 1;
                    if parent[cell] != u32::MAX || !self.step_ok(a, (k, k1), t, done) {
                        continue;
                    }
                    parent[cell] = k as u32;
                    next.push(k1);
                }
            }
            next.sort_unstable_by(|x, y| y.cmp(x));
            next.dedup();
            layer = next;
            if layer.is_empty() {
                return None;
            }
        }
        None
    }

    /// Whether arm `a` can hold entry `k` from tick `t` until tick `end` (and after).
    fn holds_until(
        &mut self,
        a: usize,
        k: usize,
        t: usize,
        end: usize,
        done: &[Scheduled<'_>],
    ) -> bool {
        (t..end.max(t + 1)).all(|u| self.step_ok(a, (k, k), u, done))
    }
}

/// The entries of the arm from tick 0 to `t` (at entry `k`), from the parent table.
fn unwind(parent: &[u32], width: usize, k: usize, t: usize) -> Vec<usize> {
    let mut out = vec![k];
    let mut k = k;
    for u in (1..=t).rev() {
        k = parent[k * width + u] as usize;
        out.push(k);
    }
    out.reverse();
    out
}

/// Prioritized scheduling of every arm along its fixed path.
pub(super) fn schedule_prioritized(
    models: &[ArmModel<'_>],
    paths: &[ArmPath],
    posed: &[PosedPath],
    depth: u32,
) -> (Result<Timed, NoSchedule>, u64) {
    let n = paths.len();
    let mut ctx = SpaceTime {
        models,
        paths,
        posed,
        balls: (0..n)
            .map(|a| enclosing_balls(&posed[a], paths[a].nodes.len()))
            .collect(),
        depth,
        evaluated: 0,
    };
    // Waiting for every other arm to finish first always fits in the sum of the lengths.
    let horizon: usize = paths.iter().map(|p| p.nodes.len()).sum::<usize>() + 1;
    let orders = super::priority::orders(n, MAX_ORDERS);
    let mut first_failure = None;
    for (tried, order) in orders.iter().enumerate() {
        let mut done: Vec<Scheduled<'_>> = Vec::with_capacity(n);
        let mut failed = None;
        for &a in order {
            match ctx.earliest(a, &done, horizon) {
                Some(index) => done.push(Scheduled {
                    arm: a,
                    path: &paths[a],
                    index,
                }),
                None => {
                    failed = Some(a);
                    break;
                }
            }
        }
        match failed {
            None => {
                let ticks = done.iter().map(|s| s.index.len()).max().unwrap_or(1);
                let mut index = vec![Vec::new(); n];
                for s in &done {
                    index[s.arm] = (0..ticks).map(|t| s.at(t)).collect();
                }
                let timed = Timed {
                    index,
                    order: order.clone(),
                    orders_tried: tried + 1,
                };
                return (Ok(timed), ctx.evaluated);
            }
            Some(a) if first_failure.is_none() => {
                first_failure = Some((a, done.iter().map(|s| s.arm).collect()));
            }
            Some(_) => {}
        }
    }
    let result = Err(NoSchedule::Prioritized {
        orders_tried: orders.len(),
        first_failure: first_failure.unwrap_or((0, Vec::new())),
    });
    (result, ctx.evaluated)
}

/// Schedules `paths` (one per arm of `models`, each certified alone): the coordination diagram
/// for two arms, prioritized space-time scheduling for more; one arm needs no schedule.
pub(super) fn schedule(
    models: &[ArmModel<'_>],
    paths: &[ArmPath],
    evaluation: Evaluation,
    depth: u32,
) -> ScheduleReport {
    let posed: Vec<PosedPath> = models.iter().zip(paths).map(|(m, p)| m.posed(p)).collect();
    match paths.len() {
        0 | 1 => ScheduleReport {
            result: Ok(Timed {
                index: paths.iter().map(|p| (0..p.nodes.len()).collect()).collect(),
                order: (0..paths.len()).collect(),
                orders_tried: 1,
            }),
            evaluated: 0,
            diagram: None,
        },
        2 => {
            let (diagram, found) = schedule_two(
                (&models[0], &models[1]),
                (&paths[0], &paths[1]),
                (&posed[0], &posed[1]),
                evaluation,
            );
            let result = found.map(|s| Timed {
                index: vec![
                    s.iter().map(|c| c.0).collect(),
                    s.iter().map(|c| c.1).collect(),
                ],
                order: vec![0, 1],
                orders_tried: 1,
            });
            ScheduleReport {
                result,
                evaluated: diagram.evaluated,
                diagram: Some(diagram),
            }
        }
        _ => {
            let (result, evaluated) = schedule_prioritized(models, paths, &posed, depth);
            ScheduleReport {
                result,
                evaluated,
                diagram: None,
            }
        }
    }
}

/// Every pairwise diagram of `paths` (fully evaluated), for the picture of N arms.
pub(super) fn pairwise_diagrams(models: &[ArmModel<'_>], paths: &[ArmPath]) -> Vec<Diagram> {
    let posed: Vec<PosedPath> = models.iter().zip(paths).map(|(m, p)| m.posed(p)).collect();
    let n = paths.len();
    let mut out = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            out.push(
                schedule_two(
                    (&models[a], &models[b]),
                    (&paths[a], &paths[b]),
                    (&posed[a], &posed[b]),
                    Evaluation::Full,
                )
                .0,
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;

    use super::*;
    use crate::collision::PosedArm;
    use crate::coordination::{Algorithm, Coordinator, Options};
    use crate::cspace::{BuildOptions, CSpace};
    use crate::geometry::distance_ssv_ssv;
    use crate::scene::Scene;

    fn step1_paths(scene: &Scene) -> Vec<ArmPath> {
        let cspaces: Vec<CSpace> = (0..scene.arms.len())
            .map(|i| {
                CSpace::build(
                    scene,
                    i,
                    &BuildOptions {
                        threads: 2,
                        ..BuildOptions::default()
                    },
                )
                .expect("C-space")
            })
            .collect();
        let mut c = Coordinator::new(scene, &cspaces, Algorithm::AStar, &Options::default());
        let _ = c.step1();
        c.paths().to_vec()
    }

    /// The smallest arm–arm SSV distance (m) of the timed paths at every tick and at 16
    /// instants between ticks, posed by FK and measured pair by pair with no culling.
    fn dense_min_distance(scene: &Scene, timed: &[ArmPath]) -> f64 {
        let ticks = timed[0].configurations.len();
        let mut posed: Vec<PosedArm> = scene.arms.iter().map(PosedArm::empty).collect();
        let mut best = f64::INFINITY;
        for t in 0..ticks - 1 {
            for k in 0..16 {
                let s = f64::from(k) / 16.0;
                for (a, p) in timed.iter().enumerate() {
                    let q = lerp(&p.configurations[t], &p.configurations[t + 1], s);
                    posed[a].set(&scene.arms[a], &q).expect("pose");
                }
                for a in 0..timed.len() {
                    for b in a + 1..timed.len() {
                        for x in &posed[a].ssvs {
                            for y in &posed[b].ssvs {
                                best = best.min(distance_ssv_ssv(x, y).distance);
                            }
                        }
                    }
                }
            }
        }
        best
    }

    /// Shortest monotone path (moves) from (0, 0) to the goal corner through cells that are
    /// free and not deadlocked, by plain BFS over the diagram's own cells.
    fn bfs_makespan(d: &Diagram) -> Option<usize> {
        let ok = |i: usize, j: usize| !d.blocked[j * d.cols + i] && !d.deadlock[j * d.cols + i];
        let mut dist = vec![usize::MAX; d.cols * d.rows];
        let mut queue = VecDeque::from([(0usize, 0usize)]);
        if !ok(0, 0) {
            return None;
        }
        dist[0] = 0;
        while let Some((i, j)) = queue.pop_front() {
            for (x, y) in [(i + 1, j + 1), (i + 1, j), (i, j + 1)] {
                if x < d.cols && y < d.rows && ok(x, y) && dist[y * d.cols + x] == usize::MAX {
                    dist[y * d.cols + x] = dist[j * d.cols + i] + 1;
                    queue.push_back((x, y));
                }
            }
        }
        let goal = dist[d.cols * d.rows - 1];
        (goal != usize::MAX).then_some(goal)
    }

    /// On the paper's step-1 paths (which collide when both move at once): the full and the
    /// lazy diagram find schedules of the same makespan, which an independent BFS over the
    /// full diagram confirms is the least; every deadlock cell really cannot reach the goal
    /// (checked by a forward search from it); and the timed paths keep the margin at and
    /// between ticks by dense FK sampling.
    #[test]
    fn the_paper_schedule_is_minimal_clear_and_the_same_lazy_or_full() {
        let scene = crate::scene::test_support::paper_scene();
        let paths = step1_paths(&scene);
        let m = ArmModel::all(&scene);
        let full = schedule(&m, &paths, Evaluation::Full, 6);
        let lazy = schedule(&m, &paths, Evaluation::Lazy, 6);
        let (df, dl) = (
            full.diagram.as_ref().expect("diagram"),
            lazy.diagram.as_ref().expect("diagram"),
        );
        assert_eq!(df.evaluated as usize, df.cols * df.rows);
        assert!(dl.evaluated < df.evaluated);
        assert!(df.blocked_count() > 0, "the step-1 paths collide");
        assert_eq!(df.schedule.len(), dl.schedule.len());
        assert_eq!(bfs_makespan(df), Some(df.schedule.len() - 1));
        // Each deadlock cell: no monotone path through free cells to the goal.
        let free = |i: usize, j: usize| !df.blocked[j * df.cols + i];
        for (k, _) in df.deadlock.iter().enumerate().filter(|(_, d)| **d) {
            let mut seen = vec![false; df.cols * df.rows];
            let mut stack = vec![(k % df.cols, k / df.cols)];
            while let Some((i, j)) = stack.pop() {
                assert!(
                    (i, j) != (df.cols - 1, df.rows - 1),
                    "deadlock cell {k} reaches the goal"
                );
                for (x, y) in [(i + 1, j + 1), (i + 1, j), (i, j + 1)] {
                    if x < df.cols && y < df.rows && free(x, y) && !seen[y * df.cols + x] {
                        seen[y * df.cols + x] = true;
                        stack.push((x, y));
                    }
                }
            }
        }
        let timed = full.result.expect("a schedule").paths(&paths);
        let d = dense_min_distance(&scene, &timed);
        assert!(d >= scene.safety_margin_m, "{d}");
    }

    /// Three arms: the paper's two and a third far away (6 m off). The prioritized scheduler
    /// schedules them in scene order, the far arm never waits, and the timed paths keep the
    /// margin by dense FK sampling.
    #[test]
    fn three_arms_are_scheduled_by_priority() {
        let paper = crate::scene::test_support::paper_scene();
        let text = paper.text.clone()
            + "\n[[arm]]\nname = \"R3\"\nrobot = \"../robots/kuka_kr.dh.toml\"\n\
               base_xyz_mm = [0.0, 6000.0, 0.0]\n\
               start_deg = [60.0, -40.0, -180.0, -30.0, -120.0, 0.0]\n\
               goal_deg = [-60.0, -35.0, -170.0, 30.0, -150.0, 90.0]\n";
        let scene = Scene::from_text(&paper.path, &text).expect("three arms");
        let paths = step1_paths(&scene);
        let report = schedule(&ArmModel::all(&scene), &paths, Evaluation::Lazy, 6);
        let timed = report.result.expect("a schedule");
        assert_eq!(timed.orders_tried, 1);
        assert_eq!(timed.order, vec![0, 1, 2]);
        let far = &timed.index[2];
        assert!(
            far.windows(2)
                .take(paths[2].nodes.len() - 1)
                .all(|w| w[1] == w[0] + 1)
        );
        let timed = timed.paths(&paths);
        assert!(timed.iter().all(|p| p.nodes.len() == timed[0].nodes.len()));
        let d = dense_min_distance(&scene, &timed);
        assert!(d >= scene.safety_margin_m, "{d}");
    }
}
