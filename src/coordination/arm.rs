//! One arm's side of the coordination: its search state over its C-space, its posed paths, the
//! flood that finds a conflicting region, and the certified search. Owns no policy: which arm
//! gives way and how is `resolve`'s, the rounds are `coordinator`'s.

use crate::collision::{ArmCollider, PosedArm, Shapes};
use crate::cspace::CSpace;
use crate::geometry::{BoundingBall, Ssv};
use crate::robot::Kinematics;
use crate::scene::Scene;
use crate::search::{
    EdgeCost, Heuristic, Lattice, LpaStar, SearchOutcome, SearchStats, astar, bfs,
};

use super::{Algorithm, ArmPath};

/// One arm's search state over its C-space.
pub(super) struct ArmSearch<'a> {
    pub(super) cspace: &'a CSpace,
    /// The C-space's free nodes minus every removal so far.
    pub(super) free: Lattice<3>,
    lpa: Option<LpaSearch<'a>>,
}

/// The C-space's edge cost and heuristic as a named type, so that LPA*'s loop calls them
/// directly (they were boxed closures: an indirect call per edge, and not `Send`).
#[derive(Clone, Copy)]
pub(super) struct TcpCost<'a>(&'a CSpace);

impl EdgeCost for TcpCost<'_> {
    #[inline]
    fn cost(&self, a: u32, b: u32) -> f64 {
        self.0.edge_cost(a, b)
    }
}

impl Heuristic for TcpCost<'_> {
    #[inline]
    fn estimate(&self, node: u32) -> f64 {
        self.0.heuristic(node)
    }
}

type LpaSearch<'a> = LpaStar<TcpCost<'a>, TcpCost<'a>, 3>;

impl<'a> ArmSearch<'a> {
    pub(super) fn new(cspace: &'a CSpace, algorithm: Algorithm) -> Self {
        let lpa = (algorithm == Algorithm::LpaStar).then(|| {
            LpaStar::new(
                cspace.lattice.clone(),
                cspace.start,
                cspace.goal,
                TcpCost(cspace),
                TcpCost(cspace),
            )
        });
        ArmSearch {
            cspace,
            free: cspace.lattice.clone(),
            lpa,
        }
    }

    pub(super) fn search(&mut self, algorithm: Algorithm) -> SearchOutcome {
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
    pub(super) fn remove(&mut self, nodes: &[u32]) -> u32 {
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

    pub(super) fn path(&self, nodes: &[u32]) -> ArmPath {
        ArmPath {
            nodes: nodes.to_vec(),
            configurations: nodes
                .iter()
                .map(|&n| self.cspace.configuration(n))
                .collect(),
        }
    }
}

/// The configurations connected to `seeds` (26-neighbourhood, over nodes free in `free`) for
/// which `conflicting` holds, at most `cap` of them (breadth-first order decides which), sorted.
/// This is how "the conflicting configurations" of a dynamic obstacle are found: not only the
/// node the path used, but the whole region of the lattice around it that the obstacle's pose
/// blocks, so that the replanned path cannot slip into a neighbour 1° away that conflicts just
/// the same.
///
/// `conflicting(nodes, out)` sets `out[i]` for `nodes[i]` (both the same length) and must
/// depend on the node only: the flood runs level by level and hands it all the new nodes of
/// a level at once (so a batched check can take them [`crate::robot::batch::LANES`] at a
/// time), which visits, tests and keeps the very nodes a node-by-node breadth-first flood
/// does, in its order (its queue holds exactly one level after the level before it).
pub(super) fn flood(
    free: &Lattice,
    seeds: &[u32],
    cap: usize,
    mut conflicting: impl FnMut(&[u32], &mut [bool]),
) -> Vec<u32> {
    // A bitmap over the lattice: for ~10^4-node regions it is several times faster than a
    // hash set, and one allocation per region is cheap next to the checks.
    let mut seen = vec![false; free.len()];
    let mut visit = |n: u32| -> bool { !std::mem::replace(&mut seen[n as usize], true) };
    let mut out = Vec::new();
    let mut candidates: Vec<u32> = seeds
        .iter()
        .copied()
        .filter(|&s| free.is_free(s) && visit(s))
        .collect();
    let mut verdicts: Vec<bool> = Vec::new();
    let mut level: Vec<u32> = Vec::new();
    'levels: while !candidates.is_empty() {
        verdicts.clear();
        verdicts.resize(candidates.len(), false);
        conflicting(&candidates, &mut verdicts);
        level.clear();
        level.extend(
            candidates
                .iter()
                .zip(&verdicts)
                .filter_map(|(&n, &c)| c.then_some(n)),
        );
        candidates.clear();
        for &n in &level {
            out.push(n);
            if out.len() >= cap {
                break 'levels;
            }
            free.for_each_free_neighbour(n, |m| {
                if visit(m) {
                    candidates.push(m);
                }
            });
        }
    }
    out.sort_unstable();
    out
}

/// Largest region a single conflict may remove.
pub(super) const FLOOD_CAP: usize = 50_000;

/// Adds the counters and time of one search to `stats`.
pub(super) fn add(stats: &mut SearchStats, s: &SearchStats) {
    stats.nodes_expanded += s.nodes_expanded;
    stats.nodes_generated += s.nodes_generated;
    stats.elapsed += s.elapsed;
}

/// An arm's posed shapes, with their bounding balls, at every configuration of a path.
pub(super) struct PosedPath {
    ssvs: Vec<Vec<Ssv>>,
    balls: Vec<Vec<BoundingBall>>,
}

impl PosedPath {
    /// The shapes at tick `t`; the arm holds its last configuration after its path ends.
    pub(super) fn at(&self, t: usize) -> Shapes<'_> {
        let k = t.min(self.ssvs.len() - 1);
        Shapes {
            ssvs: &self.ssvs[k],
            balls: &self.balls[k],
        }
    }
}

/// Everything needed to pose one arm and certify its steps (the geometry is `collision`'s).
pub(super) struct ArmModel<'a> {
    pub(super) scene: &'a Scene,
    pub(super) index: usize,
    pub(super) collider: ArmCollider<'a>,
}

impl<'a> ArmModel<'a> {
    /// One model per arm of `scene`, in arm order.
    pub(super) fn all(scene: &'a Scene) -> Vec<ArmModel<'a>> {
        (0..scene.arms.len())
            .map(|i| ArmModel {
                scene,
                index: i,
                collider: ArmCollider::new(scene, i),
            })
            .collect()
    }

    pub(super) fn posed(&self, path: &ArmPath) -> PosedPath {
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
    pub(super) fn statically_closer_than(&self, posed: &PosedArm, obstacle: f64, own: f64) -> bool {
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

/// Searches until the path passes static certification, removing the far end of every failing
/// step. Returns the path, or `None` when no certified path exists.
pub(super) fn certified_search(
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
            let region = flood(&search.free, &seeds, FLOOD_CAP, |nodes, out| {
                for (&m, o) in nodes.iter().zip(out) {
                    cs.configuration_into(m, &mut q);
                    model.collider.pose(&q, &mut posed);
                    *o = model.statically_closer_than(&posed, threshold, self_threshold);
                }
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

/// The length of a lattice path: the sum of its edge costs.
pub(super) fn path_length(cs: &CSpace, nodes: &[u32]) -> f64 {
    nodes.windows(2).map(|w| cs.edge_cost(w[0], w[1])).sum()
}

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;

    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// The node-by-node breadth-first flood `flood` replaced (a node is tested when first
    /// seen, kept nodes are queued), written out as the reference.
    fn reference(
        free: &Lattice,
        seeds: &[u32],
        cap: usize,
        conflicting: impl Fn(u32) -> bool,
    ) -> Vec<u32> {
        let mut seen = vec![false; free.len()];
        let mut queue = VecDeque::new();
        let mut out = Vec::new();
        for &s in seeds {
            if free.is_free(s) && !std::mem::replace(&mut seen[s as usize], true) && conflicting(s)
            {
                queue.push_back(s);
            }
        }
        while let Some(n) = queue.pop_front() {
            out.push(n);
            if out.len() >= cap {
                break;
            }
            let mut next = Vec::new();
            free.for_each_free_neighbour(n, |m| next.push(m));
            for m in next {
                if !std::mem::replace(&mut seen[m as usize], true) && conflicting(m) {
                    queue.push_back(m);
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// The level-by-level flood keeps exactly the reference's nodes on random lattices and
    /// predicates, with caps that cut regions in the middle of a level, and hands every node to
    /// the predicate at most once.
    #[test]
    fn level_flood_equals_node_by_node_flood() {
        let seed = 0xf100_d5ed_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut cut = 0;
        for case in 0..300 {
            let dims = [
                rng.random_range(1..12),
                rng.random_range(1..12),
                rng.random_range(1..12),
            ];
            let len = dims[0] * dims[1] * dims[2];
            let p_free = rng.random_range(0.3..1.0);
            let free: Vec<bool> = (0..len).map(|_| rng.random_bool(p_free)).collect();
            let lattice = Lattice::with_free(dims, free).expect("lattice");
            let p_hit = rng.random_range(0.2..1.0);
            let hits: Vec<bool> = (0..len).map(|_| rng.random_bool(p_hit)).collect();
            let seeds: Vec<u32> = (0..rng.random_range(0..3))
                .map(|_| rng.random_range(0..len as u32))
                .collect();
            let cap = if case % 3 == 0 {
                usize::MAX
            } else {
                rng.random_range(1..=len)
            };
            let want = reference(&lattice, &seeds, cap, |n| hits[n as usize]);
            let mut asked = vec![0u32; len];
            let got = flood(&lattice, &seeds, cap, |nodes, out| {
                assert_eq!(nodes.len(), out.len());
                for (&n, o) in nodes.iter().zip(out) {
                    asked[n as usize] += 1;
                    *o = hits[n as usize];
                }
            });
            assert_eq!(
                got, want,
                "seed {seed:#x}, case {case}, dims {dims:?}, cap {cap}"
            );
            assert!(asked.iter().all(|&a| a <= 1), "seed {seed:#x}, case {case}");
            cut += usize::from(want.len() == cap);
        }
        assert!(cut > 20, "caps cut {cut} regions");
    }
}
