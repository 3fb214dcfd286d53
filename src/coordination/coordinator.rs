//! The two-step coordination as a [`Coordinator`] with one method per phase: [`Coordinator::step1`]
//! (static obstacles only), [`Coordinator::step2_round`] (one round of conflict resolution) and
//! [`Coordinator::finish`] (remaining conflicts, final statistics, the [`Report`]). Owns the
//! rounds and the per-arm state; what an arm does about a conflict is the [`Resolution`]'s.

use std::time::Instant;

use crate::cspace::CSpace;
use crate::plan::{ArmStats, Conflict};
use crate::scene::Scene;
use crate::search::SearchStats;

use super::arm::{ArmModel, ArmSearch, PosedPath, certified_search, path_length};
use super::conflicts::{all_conflicts, conflicts};
use super::parallel;
use super::resolve::{RemoveAndReplan, Resolution, ResolveContext, Resolved};
use super::{Algorithm, ArmPath, Options, Outcome, Report};

/// What one phase of the coordinator did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[must_use]
pub enum Progress {
    /// Some arm's path changed in this round: another round is needed to confirm it.
    Changed,
    /// No path changed (after step 1: every arm has a path).
    Settled,
    /// Arm `arm` has no path; the run is over and [`Coordinator::finish`] reports
    /// [`Outcome::NoPath`].
    NoPath {
        /// The arm without a path.
        arm: usize,
    },
}

/// The coordination of every arm of a scene with one algorithm and one [`Resolution`] strategy.
/// [`Coordinator::run`] (and [`super::coordinate`]) calls the phases in order; a caller may also
/// call them itself, e.g. to observe each round.
pub struct Coordinator<'a, R: Resolution = RemoveAndReplan> {
    scene: &'a Scene,
    cspaces: &'a [CSpace],
    algorithm: Algorithm,
    options: Options,
    resolution: R,
    started: Instant,
    models: Vec<ArmModel<'a>>,
    searches: Vec<ArmSearch<'a>>,
    stats: Vec<ArmStats>,
    /// Each arm's step-1 path; `None` until step 1 has run.
    initial: Option<Vec<Option<ArmPath>>>,
    /// Every arm's current path and its poses (empty until step 1 found every path).
    paths: Vec<ArmPath>,
    posed: Vec<PosedPath>,
    initial_conflicts: Vec<Conflict>,
    rounds: usize,
    last_round_changed: bool,
    /// The arm without a path and the step (1 or 2) that found it.
    no_path: Option<(usize, u8)>,
}

impl<'a> Coordinator<'a, RemoveAndReplan> {
    /// A coordinator with the paper's strategy, [`RemoveAndReplan`]. `cspaces[i]` belongs to
    /// arm `i` of `scene`.
    pub fn new(
        scene: &'a Scene,
        cspaces: &'a [CSpace],
        algorithm: Algorithm,
        options: &Options,
    ) -> Self {
        Coordinator::with_resolution(scene, cspaces, algorithm, options, RemoveAndReplan)
    }
}

impl<'a, R: Resolution> Coordinator<'a, R> {
    /// A coordinator that resolves conflicts with `resolution`. `cspaces[i]` belongs to arm `i`
    /// of `scene`. The report's elapsed time counts from here.
    pub fn with_resolution(
        scene: &'a Scene,
        cspaces: &'a [CSpace],
        algorithm: Algorithm,
        options: &Options,
        resolution: R,
    ) -> Self {
        let started = Instant::now();
        let n = scene.arms.len();
        let models = ArmModel::all(scene);
        // Each search copies its C-space's lattice and writes its stores' pages once: the
        // arms' set-ups are independent, so they run side by side (same result for any count).
        let searches = parallel::map_indices(
            cspaces.len(),
            options.threads,
            || (),
            |i, _| ArmSearch::new(&cspaces[i], algorithm),
        );
        Coordinator {
            scene,
            cspaces,
            algorithm,
            options: *options,
            resolution,
            started,
            models,
            searches,
            stats: vec![ArmStats::default(); n],
            initial: None,
            paths: Vec::new(),
            posed: Vec::new(),
            initial_conflicts: Vec::new(),
            rounds: 0,
            last_round_changed: false,
            no_path: None,
        }
    }

    /// Rounds of step 2 run so far.
    pub fn rounds(&self) -> usize {
        self.rounds
    }

    /// Every arm's current path: the step-1 paths after step 1, updated by each round; empty
    /// before step 1 or when an arm has no step-1 path.
    pub fn paths(&self) -> &[ArmPath] {
        &self.paths
    }

    /// Runs every phase in order: step 1, then rounds until one changes nothing, an arm has no
    /// path, or [`Options::max_rounds`] rounds have run; then [`Coordinator::finish`].
    pub fn run(mut self) -> Report {
        if self.step1() == Progress::Settled {
            while self.step2_round() == Progress::Changed {
                if self.rounds >= self.options.max_rounds {
                    break;
                }
            }
        }
        self.finish()
    }

    /// Step 1: plans every arm among the static obstacles only, in arm order. Returns
    /// [`Progress::Settled`] when every arm has a certified path, else [`Progress::NoPath`]
    /// for the first arm without one. Runs once; later calls return the same answer.
    pub fn step1(&mut self) -> Progress {
        if self.initial.is_some() {
            return self
                .no_path
                .map_or(Progress::Settled, |(arm, _)| Progress::NoPath { arm });
        }
        let n = self.scene.arms.len();
        // Each arm's step 1 depends on its own C-space only, so the arms run side by side and
        // every result lands in its arm's slot: the same for any thread count.
        let (algorithm, depth) = (self.algorithm, self.options.max_subdivision_depth);
        let models = &self.models;
        let cspaces = self.cspaces;
        let mut jobs: Vec<(&mut ArmSearch<'a>, &mut ArmStats)> = self
            .searches
            .iter_mut()
            .zip(self.stats.iter_mut())
            .collect();
        let initial: Vec<Option<ArmPath>> =
            parallel::map_mut(&mut jobs, self.options.threads, |i, (search, stats)| {
                let mut totals = SearchStats::default();
                let t0 = Instant::now();
                let path = certified_search(
                    search,
                    &models[i],
                    algorithm,
                    depth,
                    &mut totals,
                    &mut stats.removed_static,
                );
                stats.search_time += t0.elapsed();
                stats.initial_nodes_expanded = totals.nodes_expanded;
                stats.initial_nodes_generated = totals.nodes_generated;
                if let Some(p) = &path {
                    stats.initial_steps = p.nodes.len() - 1;
                    stats.initial_length_m = path_length(&cspaces[i], &p.nodes);
                }
                path
            });
        debug_assert_eq!(initial.len(), n);
        let missing = initial.iter().position(Option::is_none);
        if let Some(arm) = missing {
            self.initial = Some(initial);
            self.no_path = Some((arm, 1));
            return Progress::NoPath { arm };
        }
        self.paths = initial.iter().flatten().cloned().collect();
        self.initial = Some(initial);
        self.posed = (0..n)
            .map(|i| self.models[i].posed(&self.paths[i]))
            .collect();
        self.initial_conflicts = self.all_conflicts();
        Progress::Settled
    }

    /// One round of step 2: each arm in turn, its conflicts with the other arms' current paths
    /// (the other arms' links as dynamic obstacles) are handed to the [`Resolution`], and a new
    /// path replaces the old one at once (the next arm sees it). Runs step 1 first if it has not
    /// run. Returns whether any path changed, or the arm left without a path.
    pub fn step2_round(&mut self) -> Progress {
        if self.initial.is_none()
            && let progress @ Progress::NoPath { .. } = self.step1()
        {
            return progress;
        }
        if let Some((arm, _)) = self.no_path {
            return Progress::NoPath { arm };
        }
        let depth = self.options.max_subdivision_depth;
        let mut changed = false;
        for a in 0..self.scene.arms.len() {
            let found: Vec<Conflict> = (0..self.scene.arms.len())
                .filter(|&b| b != a)
                .flat_map(|b| conflicts(&self.models, &self.paths, &self.posed, a, b, depth))
                .collect();
            if found.is_empty() {
                continue;
            }
            let mut ctx = ResolveContext::new(
                a,
                &mut self.searches[a],
                &self.models[a],
                &self.paths,
                &self.posed,
                &mut self.stats[a],
                self.algorithm,
                depth,
                self.options.threads,
            );
            match self.resolution.resolve(&mut ctx, a, &found) {
                Resolved::Declined => {}
                Resolved::Path(path) => {
                    changed = true;
                    self.posed[a] = self.models[a].posed(&path);
                    self.paths[a] = path;
                }
                Resolved::NoPath => {
                    self.no_path = Some((a, 2));
                    return Progress::NoPath { arm: a };
                }
            }
        }
        self.rounds += 1;
        self.last_round_changed = changed;
        if changed {
            Progress::Changed
        } else {
            Progress::Settled
        }
    }

    /// Ends the run: [`Outcome::NoPath`] if an arm has no path; [`Outcome::Unresolved`] if the
    /// last round still changed a path (the round limit stopped it) or conflicts remain that no
    /// arm could resolve; otherwise [`Outcome::Planned`] with the final statistics. Runs step 1
    /// first if it has not run.
    pub fn finish(mut self) -> Report {
        if self.initial.is_none() {
            let _ = self.step1();
        }
        let initial = self.initial.take().unwrap_or_default();
        let outcome = if let Some((arm, step)) = self.no_path {
            let remaining = if step == 1 {
                Vec::new()
            } else {
                self.all_conflicts()
            };
            Outcome::NoPath {
                arm,
                step,
                initial,
                remaining,
            }
        } else {
            let initial: Vec<ArmPath> = initial.into_iter().flatten().collect();
            let remaining = self.all_conflicts();
            if self.last_round_changed {
                // Stopped by the round limit: the final statistics are not filled in.
                Outcome::Unresolved {
                    initial,
                    remaining,
                    rounds: self.rounds,
                }
            } else {
                self.final_statistics();
                let paths = std::mem::take(&mut self.paths);
                self.settled_outcome(initial, paths, remaining)
            }
        };
        Report {
            algorithm: self.algorithm,
            outcome,
            stats: self.stats,
            elapsed: self.started.elapsed(),
        }
    }

    /// Final steps, lengths and node counts of every arm once no round changes anything.
    fn final_statistics(&mut self) {
        for (i, p) in self.paths.iter().enumerate() {
            let stats = &mut self.stats[i];
            if stats.replanning_cycles == 0 {
                // The step-1 path was already final.
                stats.final_nodes_expanded = stats.initial_nodes_expanded;
            }
            stats.final_steps = p.nodes.len() - 1;
            stats.final_length_m = path_length(&self.cspaces[i], &p.nodes);
        }
    }

    /// Planned when no conflict remains, else unresolved: every arm's own conflicts were at its
    /// start or goal, so nobody could give way.
    fn settled_outcome(
        &mut self,
        initial: Vec<ArmPath>,
        paths: Vec<ArmPath>,
        remaining: Vec<Conflict>,
    ) -> Outcome {
        if remaining.is_empty() {
            Outcome::Planned {
                initial,
                paths,
                initial_conflicts: std::mem::take(&mut self.initial_conflicts),
                rounds: self.rounds,
            }
        } else {
            Outcome::Unresolved {
                initial,
                remaining,
                rounds: self.rounds,
            }
        }
    }

    fn all_conflicts(&self) -> Vec<Conflict> {
        all_conflicts(
            &self.models,
            &self.paths,
            &self.posed,
            self.options.max_subdivision_depth,
        )
    }
}
