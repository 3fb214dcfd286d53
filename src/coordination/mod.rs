//! The paper's two-step coordination (sections 2 and 3.2). Step 1 plans every arm among the
//! static obstacles only. Step 2 executes the paths on a common clock; each arm in turn treats
//! the other arms' links at the same tick as dynamic obstacles, removes its conflicting
//! configurations from its free space and replans (from scratch for BFS and A*, incrementally
//! for LPA*), until a full round finds no conflict. Every step between ticks is certified with
//! the bound of [`crate::robot::motion`]; nothing uncertified is returned as a plan.
//! Owns the search state per arm and the conflict bookkeeping, not the C-space or the searches.

use std::fmt;
use std::time::{Duration, Instant};

use crate::collision::{
    ArmCollider, PosedArm, ShapeRef, Shapes, any_closer_than, arm_arm_clearance, certify_pair,
};
use crate::cspace::CSpace;
use crate::geometry::{BoundingBall, Ssv};
use crate::plan::{ArmStats, Conflict};
use crate::robot::Kinematics;
use crate::scene::Scene;
use crate::search::{Lattice, LpaStar, SearchOutcome, SearchStats, astar, bfs};

mod planned;

pub use planned::plan;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Algorithm {
    Bfs,
    AStar,
    LpaStar,
}

impl Algorithm {
    pub const ALL: [Algorithm; 3] = [Algorithm::Bfs, Algorithm::AStar, Algorithm::LpaStar];

    pub fn as_str(self) -> &'static str {
        match self {
            Algorithm::Bfs => "bfs",
            Algorithm::AStar => "astar",
            Algorithm::LpaStar => "lpastar",
        }
    }

    pub fn title(self) -> &'static str {
        match self {
            Algorithm::Bfs => "BFS",
            Algorithm::AStar => "A*",
            Algorithm::LpaStar => "Incremental A* (LPA*)",
        }
    }
}

impl fmt::Display for Algorithm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Limits of the coordination loop.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Replanning rounds (each round visits every arm once) before giving up.
    pub max_rounds: usize,
    /// How often a step may be halved while certifying it (2^depth pieces at most).
    pub max_subdivision_depth: u32,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_rounds: 200,
            max_subdivision_depth: 6,
        }
    }
}

/// One arm's path: lattice nodes and the full joint vector of each.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmPath {
    pub nodes: Vec<u32>,
    pub configurations: Vec<Vec<f64>>,
}

#[derive(Debug, Clone)]
pub enum Outcome {
    /// Mutually clear, certified paths for every arm.
    Planned {
        initial: Vec<ArmPath>,
        paths: Vec<ArmPath>,
        /// Conflicts between the step-1 paths (the paper's premise: they collide).
        initial_conflicts: Vec<Conflict>,
        rounds: usize,
    },
    /// Some arm has no path (statically, or after removals).
    NoPath {
        arm: usize,
        step: u8,
        initial: Vec<Option<ArmPath>>,
        remaining: Vec<Conflict>,
    },
    /// The round limit was reached with conflicts left.
    Unresolved {
        initial: Vec<ArmPath>,
        remaining: Vec<Conflict>,
        rounds: usize,
    },
}

#[derive(Debug, Clone)]
pub struct Report {
    pub algorithm: Algorithm,
    pub outcome: Outcome,
    pub stats: Vec<ArmStats>,
    pub elapsed: Duration,
}

/// One arm's search state over its C-space.
struct ArmSearch<'a> {
    cspace: &'a CSpace,
    free: Lattice<3>,
    lpa: Option<LpaSearch<'a>>,
}

type BoxCost<'a> = Box<dyn Fn(u32, u32) -> f64 + 'a>;
type BoxHeuristic<'a> = Box<dyn Fn(u32) -> f64 + 'a>;
type LpaSearch<'a> = LpaStar<BoxCost<'a>, BoxHeuristic<'a>, 3>;

impl<'a> ArmSearch<'a> {
    fn new(cspace: &'a CSpace, algorithm: Algorithm) -> Self {
        let lpa = (algorithm == Algorithm::LpaStar).then(|| {
            LpaStar::new(
                cspace.lattice.clone(),
                cspace.start,
                cspace.goal,
                Box::new(move |a, b| cspace.edge_cost(a, b)) as BoxCost<'a>,
                Box::new(move |n| cspace.heuristic(n)) as BoxHeuristic<'a>,
            )
        });
        ArmSearch {
            cspace,
            free: cspace.lattice.clone(),
            lpa,
        }
    }

    fn search(&mut self, algorithm: Algorithm) -> SearchOutcome {
        let cs = self.cspace;
        match (&mut self.lpa, algorithm) {
            (Some(lpa), _) => lpa.compute_shortest_path(),
            (None, Algorithm::Bfs) => bfs(&self.free, cs.start, cs.goal),
            (None, _) => astar(
                &self.free,
                cs.start,
                cs.goal,
                |a, b| cs.edge_cost(a, b),
                |n| cs.heuristic(n),
            ),
        }
    }

    /// Removes `nodes` (never the start or goal) and returns how many were free before.
    fn remove(&mut self, nodes: &[u32]) -> u32 {
        let mut list: Vec<u32> = nodes
            .iter()
            .copied()
            .filter(|&n| n != self.cspace.start && n != self.cspace.goal && self.free.is_free(n))
            .collect();
        list.sort_unstable();
        list.dedup();
        for &n in &list {
            self.free.set_free(n, false);
        }
        if let Some(lpa) = &mut self.lpa {
            lpa.remove_nodes(&list);
        }
        list.len() as u32
    }

    fn path(&self, nodes: &[u32]) -> ArmPath {
        ArmPath {
            nodes: nodes.to_vec(),
            configurations: nodes
                .iter()
                .map(|&n| self.cspace.configuration(n))
                .collect(),
        }
    }
}

/// The configurations connected to `seeds` (26-neighbourhood, over nodes free in `search`) for
/// which `conflicting` holds, at most `cap` of them, sorted. This is how "the conflicting
/// configurations" of a dynamic obstacle are found: not only the node the path used, but the
/// whole region of the lattice around it that the obstacle's pose blocks, so that the replanned
/// path cannot slip into a neighbour 1° away that conflicts just the same.
fn flood(
    search: &ArmSearch<'_>,
    seeds: &[u32],
    cap: usize,
    mut conflicting: impl FnMut(u32) -> bool,
) -> Vec<u32> {
    // A bitmap over the lattice: for ~10^4-node regions it is several times faster than a
    // hash set, and one allocation per region is cheap next to the checks.
    let mut seen = vec![false; search.free.len()];
    let mut queue = std::collections::VecDeque::new();
    let mut out = Vec::new();
    let mut next = Vec::with_capacity(26);
    let visit = |n: u32, seen: &mut Vec<bool>| -> bool {
        let i = n as usize;
        if seen[i] {
            return false;
        }
        seen[i] = true;
        true
    };
    for &s in seeds {
        if search.free.is_free(s) && visit(s, &mut seen) && conflicting(s) {
            queue.push_back(s);
        }
    }
    while let Some(n) = queue.pop_front() {
        out.push(n);
        if out.len() >= cap {
            break;
        }
        next.clear();
        search.free.for_each_free_neighbour(n, |m| next.push(m));
        for &m in &next {
            if visit(m, &mut seen) && conflicting(m) {
                queue.push_back(m);
            }
        }
    }
    out.sort_unstable();
    out
}

/// Largest region a single conflict may remove.
const FLOOD_CAP: usize = 50_000;

fn add(stats: &mut SearchStats, s: &SearchStats) {
    stats.nodes_expanded += s.nodes_expanded;
    stats.nodes_generated += s.nodes_generated;
    stats.elapsed += s.elapsed;
}

/// An arm's posed shapes, with their bounding balls, at every configuration of a path.
struct PosedPath {
    ssvs: Vec<Vec<Ssv>>,
    balls: Vec<Vec<BoundingBall>>,
}

impl PosedPath {
    /// The shapes at tick `t`; the arm holds its last configuration after its path ends.
    fn at(&self, t: usize) -> Shapes<'_> {
        let k = t.min(self.ssvs.len() - 1);
        Shapes {
            ssvs: &self.ssvs[k],
            balls: &self.balls[k],
        }
    }
}

/// Everything needed to pose one arm and certify its steps (the geometry is `collision`'s).
struct ArmModel<'a> {
    scene: &'a Scene,
    index: usize,
    collider: ArmCollider<'a>,
}

impl ArmModel<'_> {
    fn posed(&self, path: &ArmPath) -> PosedPath {
        let mut posed = self.collider.posed_buffer();
        let (mut ssvs, mut balls) = (Vec::new(), Vec::new());
        for q in &path.configurations {
            self.collider.pose(q, &mut posed);
            ssvs.push(posed.ssvs.clone());
            balls.push(posed.balls.clone());
        }
        PosedPath { ssvs, balls }
    }

    /// Whether the posed arm is closer than `obstacle` to any obstacle or than `own` on any
    /// self-collision pair.
    fn statically_closer_than(&self, posed: &PosedArm, obstacle: f64, own: f64) -> bool {
        self.collider.obstacle_clearance(posed.shapes()) < obstacle
            || self
                .collider
                .self_distances(&posed.ssvs)
                .iter()
                .any(|d| *d < own)
    }

    fn det_sign(&self, q: &[f64], kin: &mut Kinematics) -> f64 {
        let arm = &self.scene.arms[self.index];
        if arm
            .robot
            .forward_kinematics_into(&arm.world_from_base, q, kin)
            .is_err()
        {
            return 0.0;
        }
        arm.robot
            .singularity(kin, arm.planning.singularity_threshold)
            .map_or(1.0, |s| s.det.signum())
    }

    /// The largest relative displacement bound of any self pair over the steps of `path`.
    fn max_self_displacement(&self, path: &ArmPath) -> f64 {
        path.configurations
            .windows(2)
            .flat_map(|w| {
                let bound = &self.collider.bound;
                self.collider
                    .self_pairs
                    .iter()
                    .map(move |&(i, k)| bound.relative_displacement(i, k, &w[0], &w[1]))
            })
            .fold(0.0, f64::max)
    }

    /// The largest displacement bound over the steps of `path`.
    fn max_step_displacement(&self, path: &ArmPath) -> f64 {
        path.configurations
            .windows(2)
            .map(|w| self.collider.bound.displacement(&w[0], &w[1]))
            .fold(0.0, f64::max)
    }

    /// Indices `i` of steps `path[i] → path[i+1]` that fail static certification or cross a
    /// singularity (det J changes sign).
    fn uncertified_steps(&self, path: &ArmPath, depth: u32) -> Vec<usize> {
        let mut kin = Kinematics::new(self.scene.arms[self.index].robot.dof());
        let mut bad = Vec::new();
        for (i, w) in path.configurations.windows(2).enumerate() {
            let crosses = self.det_sign(&w[0], &mut kin) * self.det_sign(&w[1], &mut kin) < 0.0;
            if crosses || !self.collider.certify_static(&w[0], &w[1], depth) {
                bad.push(i);
            }
        }
        bad
    }
}

/// Configuration of a path at tick `t`: the arm holds its goal once it has arrived.
fn at(path: &ArmPath, t: usize) -> &[f64] {
    &path.configurations[t.min(path.configurations.len() - 1)]
}

/// Ticks at which arm `a` conflicts with arm `b` on the common clock: too close at the tick, or
/// the step into that tick cannot be certified. Sorted by tick.
fn conflicts(
    models: &[ArmModel<'_>],
    paths: &[ArmPath],
    posed: &[PosedPath],
    a: usize,
    b: usize,
    depth: u32,
) -> Vec<Conflict> {
    let margin = models[a].scene.safety_margin_m;
    let ticks = paths[a]
        .configurations
        .len()
        .max(paths[b].configurations.len());
    let mut out = Vec::new();
    let mut prev: Option<f64> = None;
    for t in 0..ticks {
        let Some((i, j, d)) = arm_arm_clearance(posed[a].at(t), posed[b].at(t)) else {
            return out;
        };
        let mut bad = d < margin;
        if !bad && let Some(d0) = prev {
            bad = !certify_pair(
                &models[a].collider,
                &models[b].collider,
                (at(&paths[a], t - 1), at(&paths[a], t)),
                (at(&paths[b], t - 1), at(&paths[b], t)),
                d0,
                d,
                depth,
            );
        }
        if bad {
            out.push(Conflict {
                tick: t,
                a: ShapeRef { arm: a, shape: i },
                b: ShapeRef { arm: b, shape: j },
                distance_m: d,
            });
        }
        prev = Some(d);
    }
    out
}

/// Searches until the path passes static certification, removing the far end of every failing
/// step. Returns the path, or `None` when no certified path exists.
fn certified_search(
    search: &mut ArmSearch<'_>,
    model: &ArmModel<'_>,
    algorithm: Algorithm,
    depth: u32,
    totals: &mut SearchStats,
    removed_static: &mut u32,
) -> Option<ArmPath> {
    loop {
        let outcome = search.search(algorithm);
        add(totals, outcome.stats());
        let path = search.path(&outcome.into_path()?.nodes);
        let bad = model.uncertified_steps(&path, depth);
        if bad.is_empty() {
            return Some(path);
        }
        // Remove the region near the obstacle that the failing steps skimmed: every connected
        // configuration whose static clearance is below margin + δ/2, where every step is
        // certified without subdivision. Fall back to the step's far end.
        let threshold = model.scene.safety_margin_m + 0.5 * model.max_step_displacement(&path);
        let self_threshold = model.scene.safety_margin_m + 0.5 * model.max_self_displacement(&path);
        let cs = search.cspace;
        let mut posed = model.collider.posed_buffer();
        let mut q = vec![0.0; posed.q.len()];
        let mut victims = Vec::new();
        for &i in &bad {
            let seeds = [path.nodes[i], path.nodes[i + 1]];
            let region = flood(search, &seeds, FLOOD_CAP, |m| {
                cs.configuration_into(m, &mut q);
                model.collider.pose(&q, &mut posed);
                model.statically_closer_than(&posed, threshold, self_threshold)
            });
            victims.extend(region);
            let next = path.nodes[i + 1];
            victims.push(if next == cs.goal { path.nodes[i] } else { next });
        }
        let removed = search.remove(&victims);
        *removed_static += removed;
        if removed == 0 {
            // Both ends are start and goal: the direct step itself is not certifiable.
            return None;
        }
    }
}

fn path_length(cs: &CSpace, nodes: &[u32]) -> f64 {
    nodes.windows(2).map(|w| cs.edge_cost(w[0], w[1])).sum()
}

/// Runs both steps for every arm of `scene` with one algorithm. `cspaces[i]` belongs to arm i.
pub fn coordinate(
    scene: &Scene,
    cspaces: &[CSpace],
    algorithm: Algorithm,
    options: &Options,
) -> Report {
    let started = Instant::now();
    let depth = options.max_subdivision_depth;
    let n = scene.arms.len();
    let models: Vec<ArmModel<'_>> = (0..n)
        .map(|i| ArmModel {
            scene,
            index: i,
            collider: ArmCollider::new(scene, i),
        })
        .collect();
    let mut searches: Vec<ArmSearch<'_>> = cspaces
        .iter()
        .map(|c| ArmSearch::new(c, algorithm))
        .collect();
    let mut stats = vec![ArmStats::default(); n];

    // Step 1: static obstacles only.
    let mut initial: Vec<Option<ArmPath>> = Vec::with_capacity(n);
    for i in 0..n {
        let mut totals = SearchStats::default();
        let t0 = Instant::now();
        let path = certified_search(
            &mut searches[i],
            &models[i],
            algorithm,
            depth,
            &mut totals,
            &mut stats[i].removed_static,
        );
        stats[i].search_time += t0.elapsed();
        stats[i].initial_nodes_expanded = totals.nodes_expanded;
        stats[i].initial_nodes_generated = totals.nodes_generated;
        if let Some(p) = &path {
            stats[i].initial_steps = p.nodes.len() - 1;
            stats[i].initial_length_m = path_length(&cspaces[i], &p.nodes);
        }
        initial.push(path);
    }
    if let Some(arm) = initial.iter().position(Option::is_none) {
        return Report {
            algorithm,
            outcome: Outcome::NoPath {
                arm,
                step: 1,
                initial,
                remaining: Vec::new(),
            },
            stats,
            elapsed: started.elapsed(),
        };
    }
    let initial: Vec<ArmPath> = initial.into_iter().flatten().collect();

    // Step 2: the other arms' links are dynamic obstacles.
    let mut paths = initial.clone();
    let mut posed: Vec<PosedPath> = (0..n).map(|i| models[i].posed(&paths[i])).collect();
    let initial_conflicts = all_conflicts(&models, &paths, &posed, depth);
    let mut rounds = 0;
    loop {
        let mut changed = false;
        for a in 0..n {
            let mut found: Vec<Conflict> = Vec::new();
            let mut victims: Vec<u32> = Vec::new();
            let cs = searches[a].cspace;
            let mut mine = models[a].collider.posed_buffer();
            let mut q = vec![0.0; mine.q.len()];
            for b in (0..n).filter(|&b| b != a) {
                // Configurations of `a` closer than the margin to `b`'s pose at a conflicting tick
                // are the conflicting ones; steps near the region's edge are certified (or
                // subdivided) when the new path is checked.
                let threshold = scene.safety_margin_m;
                for c in conflicts(&models, &paths, &posed, a, b, depth) {
                    let last = paths[a].nodes.len() - 1;
                    let k = c.tick.min(last);
                    let seeds = [paths[a].nodes[k], paths[a].nodes[k.saturating_sub(1)]];
                    let other = posed[b].at(c.tick);
                    let region = flood(&searches[a], &seeds, FLOOD_CAP, |m| {
                        cs.configuration_into(m, &mut q);
                        models[a].collider.pose(&q, &mut mine);
                        any_closer_than(mine.shapes(), other, threshold)
                    });
                    victims.extend(region);
                    victims.push(paths[a].nodes[k]);
                    found.push(c);
                }
            }
            if found.is_empty() {
                continue;
            }
            let removed = searches[a].remove(&victims);
            stats[a].removed_dynamic += removed;
            if removed == 0 {
                // Only this arm's start or goal conflicts: the other arm must give way.
                continue;
            }
            stats[a].replanning_cycles += 1;
            changed = true;
            let mut totals = SearchStats::default();
            let t0 = Instant::now();
            let path = certified_search(
                &mut searches[a],
                &models[a],
                algorithm,
                depth,
                &mut totals,
                &mut stats[a].removed_static,
            );
            stats[a].search_time += t0.elapsed();
            stats[a].step2_nodes_expanded += totals.nodes_expanded;
            stats[a].step2_nodes_generated += totals.nodes_generated;
            stats[a].final_nodes_expanded = totals.nodes_expanded;
            let Some(path) = path else {
                let remaining = all_conflicts(&models, &paths, &posed, depth);
                return Report {
                    algorithm,
                    outcome: Outcome::NoPath {
                        arm: a,
                        step: 2,
                        initial: initial.into_iter().map(Some).collect(),
                        remaining,
                    },
                    stats,
                    elapsed: started.elapsed(),
                };
            };
            posed[a] = models[a].posed(&path);
            paths[a] = path;
        }
        rounds += 1;
        if !changed {
            break;
        }
        if rounds >= options.max_rounds {
            let remaining = all_conflicts(&models, &paths, &posed, depth);
            return Report {
                algorithm,
                outcome: Outcome::Unresolved {
                    initial,
                    remaining,
                    rounds,
                },
                stats,
                elapsed: started.elapsed(),
            };
        }
    }
    let remaining = all_conflicts(&models, &paths, &posed, depth);
    for (i, p) in paths.iter().enumerate() {
        if stats[i].replanning_cycles == 0 {
            // The step-1 path was already final.
            stats[i].final_nodes_expanded = stats[i].initial_nodes_expanded;
        }
        stats[i].final_steps = p.nodes.len() - 1;
        stats[i].final_length_m = path_length(&cspaces[i], &p.nodes);
    }
    let outcome = if remaining.is_empty() {
        Outcome::Planned {
            initial,
            paths,
            initial_conflicts,
            rounds,
        }
    } else {
        // Every arm's own conflicts were at its start or goal, so nobody could give way.
        Outcome::Unresolved {
            initial,
            remaining,
            rounds,
        }
    };
    Report {
        algorithm,
        outcome,
        stats,
        elapsed: started.elapsed(),
    }
}

fn all_conflicts(
    models: &[ArmModel<'_>],
    paths: &[ArmPath],
    posed: &[PosedPath],
    depth: u32,
) -> Vec<Conflict> {
    let n = paths.len();
    let Some(scene) = models.first().map(|m| m.scene) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            out.extend(conflicts(models, paths, posed, a, b, depth));
        }
    }
    // By tick, then by the name of `a` as a string (the order the plan file has always had).
    out.sort_by(|x, y| {
        x.tick
            .cmp(&y.tick)
            .then_with(|| x.a.cmp_by_name(y.a, scene))
    });
    out
}
