//! How an arm resolves its conflicts with the others' paths: the [`Resolution`] strategy seam and
//! today's strategy, [`RemoveAndReplan`]. Owns the policy only; finding conflicts and running the
//! rounds are the coordinator's, the searches and the geometry `arm`'s and `collision`'s.

use crate::collision::{ArmCollider, BatchChecker, PosedArm, SplatShapes, any_closer_than};
use crate::plan::{ArmStats, Conflict};
use crate::robot::batch::LANES;
use crate::scene::Scene;
use crate::search::SearchStats;

use super::arm::{ArmModel, ArmSearch, FLOOD_CAP, PosedPath, certified_search, flood};
use super::{Algorithm, ArmPath, parallel};

/// What a [`Resolution`] did about one arm's conflicts in a round.
#[derive(Debug, Clone, PartialEq)]
pub enum Resolved {
    /// The arm follows this path from now on: replanned around removed nodes, or the same
    /// nodes retimed (a node repeated holds the arm there for a tick). The coordinator poses it
    /// and checks it against the others in the next round, so a strategy need not prove it clear.
    Path(ArmPath),
    /// The arm cannot give way (e.g. its conflicts are at its own start or goal): its path stays
    /// and the other arm of each conflict must give way in its turn.
    Declined,
    /// The arm has no path any more; coordination ends with [`super::Outcome::NoPath`] (step 2).
    NoPath,
}

/// A conflict-resolution strategy: called once per round for each arm that has conflicts, in arm
/// order, with that arm's conflicts against every other arm's current path.
///
/// A strategy can (a) remove nodes from the arm's free space and replan
/// ([`ResolveContext::conflicting_region`], [`ResolveContext::remove`],
/// [`ResolveContext::replan`]; this is [`RemoveAndReplan`]), (b) change the arm's timing without
/// searching: return [`Resolved::Path`] with the current path ([`ResolveContext::path`]) in
/// which the configuration before a conflict's tick is repeated for as many ticks as the arm
/// must wait (the other arms' paths are in [`ResolveContext::paths`]), or (c) decline with
/// [`Resolved::Declined`] so that the other arm gives way, e.g. by priority. Strategies may keep
/// state across rounds in `self`.
pub trait Resolution {
    /// Resolves `conflicts` of arm `arm` (each with `a.arm == arm`, sorted by the other arm and
    /// then by tick) using `ctx`, which acts on `arm`'s search state and statistics.
    fn resolve(
        &mut self,
        ctx: &mut ResolveContext<'_, '_>,
        arm: usize,
        conflicts: &[Conflict],
    ) -> Resolved;
}

/// The paper's strategy: remove from the arm's free space every configuration connected to a
/// conflicting one that is closer than the margin to the other arm's pose at that tick (the
/// whole region, so the new path cannot slip into a neighbour 1° away), then replan. Declines
/// when nothing could be removed (the conflicts are at the arm's start or goal).
#[derive(Debug, Clone, Copy, Default)]
pub struct RemoveAndReplan;

impl Resolution for RemoveAndReplan {
    fn resolve(
        &mut self,
        ctx: &mut ResolveContext<'_, '_>,
        _arm: usize,
        conflicts: &[Conflict],
    ) -> Resolved {
        let mut victims: Vec<u32> = Vec::new();
        for (c, region) in conflicts.iter().zip(ctx.conflicting_regions(conflicts)) {
            victims.extend(region);
            victims.push(ctx.node_at(c.tick));
        }
        if ctx.remove(&victims) == 0 {
            // Only this arm's start or goal conflicts: the other arm must give way.
            return Resolved::Declined;
        }
        match ctx.replan() {
            Some(path) => Resolved::Path(path),
            None => Resolved::NoPath,
        }
    }
}

/// One arm's view of the coordination while a [`Resolution`] resolves its conflicts: the current
/// paths of every arm, and the operations on this arm's free space and search.
pub struct ResolveContext<'c, 'a> {
    arm: usize,
    search: &'c mut ArmSearch<'a>,
    model: &'c ArmModel<'a>,
    paths: &'c [ArmPath],
    posed: &'c [PosedPath],
    stats: &'c mut ArmStats,
    algorithm: Algorithm,
    depth: u32,
    /// Threads for the conflict regions of one round (`Options::threads`).
    threads: usize,
}

impl<'c, 'a> ResolveContext<'c, 'a> {
    /// The context for `arm`; `paths` and `posed` are every arm's current paths.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        arm: usize,
        search: &'c mut ArmSearch<'a>,
        model: &'c ArmModel<'a>,
        paths: &'c [ArmPath],
        posed: &'c [PosedPath],
        stats: &'c mut ArmStats,
        algorithm: Algorithm,
        depth: u32,
        threads: usize,
    ) -> Self {
        ResolveContext {
            arm,
            search,
            model,
            paths,
            posed,
            stats,
            algorithm,
            depth,
            threads,
        }
    }

    /// The scene being coordinated.
    pub fn scene(&self) -> &'a Scene {
        self.model.scene
    }

    /// Every arm's current path, by arm index (this arm's included).
    pub fn paths(&self) -> &[ArmPath] {
        self.paths
    }

    /// This arm's current path.
    pub fn path(&self) -> &ArmPath {
        &self.paths[self.arm]
    }

    /// This arm's lattice node at tick `tick` (its goal once its path has ended).
    pub fn node_at(&self, tick: usize) -> u32 {
        let nodes = &self.path().nodes;
        nodes[tick.min(nodes.len() - 1)]
    }

    /// The free configurations of this arm connected (26-neighbourhood) to its nodes at
    /// `conflict.tick` and the tick before, that are closer than the safety margin to the other
    /// arm (`conflict.b.arm`) posed at `conflict.tick`; sorted, at most 50 000. Steps near the
    /// region's edge are certified (or subdivided) when the replanned path is checked.
    pub fn conflicting_region(&mut self, conflict: &Conflict) -> Vec<u32> {
        self.conflicting_regions(std::slice::from_ref(conflict))
            .pop()
            .unwrap_or_default()
    }

    /// [`Self::conflicting_region`] of every conflict, in `conflicts` order, on up to
    /// `Options::threads` threads (the free space does not change between them, so each region
    /// is the one a call of its own gives, for every thread count).
    pub fn conflicting_regions(&mut self, conflicts: &[Conflict]) -> Vec<Vec<u32>> {
        // One thread (or one conflict) runs inline with one scratch.
        let region = Region::of(self);
        let collider = &self.model.collider;
        parallel::map_indices(
            conflicts.len(),
            self.threads,
            || FloodScratch::new(collider),
            |i, scratch| region.flood(&conflicts[i], scratch),
        )
    }

    /// Removes `nodes` from this arm's free space (never its start or goal) and returns how many
    /// were free before; they count as the arm's dynamically removed nodes.
    pub fn remove(&mut self, nodes: &[u32]) -> u32 {
        let removed = self.search.remove(nodes);
        self.stats.removed_dynamic += removed;
        removed
    }

    /// Searches this arm's free space again until the path passes static certification (one
    /// replanning cycle in the statistics). `None`: no certified path is left.
    pub fn replan(&mut self) -> Option<ArmPath> {
        self.stats.replanning_cycles += 1;
        let mut totals = SearchStats::default();
        let t0 = std::time::Instant::now();
        let path = certified_search(
            self.search,
            self.model,
            self.algorithm,
            self.depth,
            &mut totals,
            &mut self.stats.removed_static,
        );
        self.stats.search_time += t0.elapsed();
        self.stats.step2_nodes_expanded += totals.nodes_expanded;
        self.stats.step2_nodes_generated += totals.nodes_generated;
        self.stats.final_nodes_expanded = totals.nodes_expanded;
        path
    }
}

/// What one conflict region's flood reads: this arm's free space and path, and the others'
/// posed paths. Shared by the threads of [`ResolveContext::conflicting_regions`].
struct Region<'r, 'a> {
    search: &'r ArmSearch<'a>,
    model: &'r ArmModel<'a>,
    path: &'r ArmPath,
    posed: &'r [PosedPath],
}

impl<'r, 'a> Region<'r, 'a> {
    fn of(ctx: &'r ResolveContext<'_, 'a>) -> Region<'r, 'a> {
        Region {
            search: ctx.search,
            model: ctx.model,
            path: &ctx.paths[ctx.arm],
            posed: ctx.posed,
        }
    }

    /// The region of one conflict: [`flood`] with the batched check, the new nodes of each
    /// level [`LANES`] at a time ([`BatchChecker::any_closer_than`], equal to
    /// [`any_closer_than`] of the scalar-posed arm lane by lane).
    fn flood(&self, conflict: &Conflict, scratch: &mut FloodScratch<'_>) -> Vec<u32> {
        let nodes = &self.path.nodes;
        let k = conflict.tick.min(nodes.len() - 1);
        let seeds = [nodes[k], nodes[k.saturating_sub(1)]];
        let other = self.posed[conflict.b.arm].at(conflict.tick);
        let splat = SplatShapes::new(other);
        let threshold = self.model.scene.safety_margin_m;
        let cs = self.search.cspace;
        let collider = &self.model.collider;
        let FloodScratch {
            checker,
            lanes,
            q,
            mine,
        } = scratch;
        flood(&self.search.free, &seeds, FLOOD_CAP, |nodes, out| {
            for (chunk, out) in nodes.chunks(LANES).zip(out.chunks_mut(LANES)) {
                for (lane, &m) in chunk.iter().enumerate() {
                    cs.configuration_into(m, q);
                    for (joint, &v) in lanes.iter_mut().zip(q.iter()) {
                        joint[lane] = v;
                    }
                }
                // Unused lanes of a short chunk repeat its last node (their answers are
                // dropped).
                for joint in lanes.iter_mut() {
                    let last = joint[chunk.len() - 1];
                    joint[chunk.len()..].fill(last);
                }
                match checker.any_closer_than(lanes, &splat, threshold) {
                    Ok(closer) => out.copy_from_slice(&closer[..chunk.len()]),
                    // Only a joint-count mismatch fails, impossible for a validated scene;
                    // the scalar check answers then.
                    Err(_) => {
                        for (&m, o) in chunk.iter().zip(out.iter_mut()) {
                            cs.configuration_into(m, q);
                            collider.pose(q, mine);
                            *o = any_closer_than(mine.shapes(), other, threshold);
                        }
                    }
                }
            }
        })
    }
}

/// One thread's buffers for conflict floods: the batched checker of the arm, its lanes'
/// joint values, one configuration, and scalar posing buffers.
struct FloodScratch<'a> {
    checker: BatchChecker<'a>,
    lanes: Vec<[f64; LANES]>,
    q: Vec<f64>,
    mine: PosedArm,
}

impl<'a> FloodScratch<'a> {
    fn new(collider: &ArmCollider<'a>) -> FloodScratch<'a> {
        let arm = &collider.scene.arms[collider.index];
        let mine = collider.posed_buffer();
        let n = mine.q.len();
        FloodScratch {
            // Only the posing and the slack of the checker are used: no obstacles or pairs.
            checker: BatchChecker::new(arm, &[], &[], &[], &[], 0.0),
            lanes: vec![[0.0; LANES]; n],
            q: vec![0.0; n],
            mine,
        }
    }
}
