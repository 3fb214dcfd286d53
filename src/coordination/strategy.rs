//! The strategy dispatch behind `--strategy`: `replan` (the paper's two steps), `schedule`
//! (keep the step-1 paths, choose when each arm moves), `priority` (prioritized planning in
//! configuration space-time, [`super::priority`]) and `auto` (`schedule`; if no schedule
//! exists, `replan` and then schedule the replanned paths; if `replan` fails too, `priority`). One function, [`run_strategy`],
//! returns the timed paths, the statistics and every attempt; it writes nothing.

use std::fmt;
use std::time::{Duration, Instant};

use crate::cspace::CSpace;
use crate::plan::{ArmStats, Conflict, Plan, PlanError};
use crate::scene::Scene;

use super::arm::{ArmModel, path_length};
use super::priority::{PriorityOptions, PriorityReport, prioritized};
use super::schedule::{self, Diagram, Evaluation, NoSchedule, ScheduleReport};
use super::{Algorithm, ArmPath, Coordinator, Options, Outcome, Report};

/// A coordination strategy as `--strategy` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Strategy {
    /// The paper's strategy: remove conflicting regions and replan, unchanged.
    Replan,
    /// Keep the step-1 paths and choose when each arm moves (waits allowed).
    Schedule,
    /// Prioritized planning in configuration space-time: arms one after another, each on its
    /// lattice with a wait action, the earlier arms moving obstacles.
    Priority,
    /// `schedule`; if no schedule exists, `replan` and then `schedule` on its paths; if
    /// `replan` fails too, `priority`.
    Auto,
}

impl Strategy {
    /// The strategies `compare --strategy all` runs, in its row order.
    pub const ALL: [Strategy; 4] = [
        Strategy::Replan,
        Strategy::Schedule,
        Strategy::Priority,
        Strategy::Auto,
    ];

    /// The name on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Strategy::Replan => "replan",
            Strategy::Schedule => "schedule",
            Strategy::Priority => "priority",
            Strategy::Auto => "auto",
        }
    }
}

impl fmt::Display for Strategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A strategy that found no plan, and why (one line).
#[derive(Debug, Clone, PartialEq)]
pub struct Attempt {
    /// What was tried: `schedule`, `replan`, ...
    pub strategy: &'static str,
    /// Why it found no plan.
    pub reason: String,
}

/// The strategy's options beyond the coordination's own.
#[derive(Debug, Clone, Copy)]
pub struct StrategyOptions {
    /// The coordination's limits.
    pub coordination: Options,
    /// Certify every diagram cell (for the picture and the deadlock count) or only those the
    /// search touches.
    pub evaluation: Evaluation,
}

/// What one strategy run produced.
#[derive(Debug, Clone)]
pub struct StrategyReport {
    /// The strategy asked for.
    pub requested: Strategy,
    /// What produced the plan: `replan`, `schedule` or `replan+schedule`; `None` without one.
    pub produced_by: Option<&'static str>,
    /// The last coordination run (step 1 only for `schedule`): search statistics, outcome.
    pub coordination: Report,
    /// Every arm's timed path (all of one length), when a plan was found.
    pub timed: Option<Vec<ArmPath>>,
    /// Per-arm statistics for the plan file (steps are moving ticks).
    pub stats: Vec<ArmStats>,
    /// Step-2 rounds behind the paths (0 for `schedule` on the step-1 paths).
    pub rounds: usize,
    /// Conflicts between the step-1 paths on the naive common clock.
    pub initial_conflicts: Vec<Conflict>,
    /// The strategies that failed before the one that produced the plan (all of them without
    /// a plan), in order.
    pub attempts: Vec<Attempt>,
    /// The last scheduling run, if any.
    pub schedule: Option<ScheduleReport>,
    /// The `priority` run, when one was made: orders tried, states expanded.
    pub priority: Option<PriorityReport>,
    /// Diagram cells (or space-time steps) certified over every scheduling run.
    pub cells_evaluated: u64,
    /// Wall time of everything.
    pub elapsed: Duration,
}

impl StrategyReport {
    /// The two-arm coordination diagram of the last scheduling run, if there was one.
    pub fn diagram(&self) -> Option<&Diagram> {
        self.schedule.as_ref().and_then(|s| s.diagram.as_ref())
    }

    /// The checked plan of the timed paths, `None` without a plan. An error means the paths
    /// break a plan rule (a bug).
    pub fn plan(&self, scene: &Scene) -> Result<Option<Plan>, PlanError> {
        let Some(timed) = &self.timed else {
            return Ok(None);
        };
        Plan::new(
            scene,
            self.coordination.algorithm.as_str(),
            timed,
            &self.stats,
            self.rounds,
            &self.initial_conflicts,
        )
        .map(Some)
    }
}

/// Runs `strategy` on `scene` with `algorithm`; `cspaces[i]` belongs to arm `i`.
pub fn run_strategy(
    scene: &Scene,
    cspaces: &[CSpace],
    algorithm: Algorithm,
    options: &StrategyOptions,
    strategy: Strategy,
) -> StrategyReport {
    let started = Instant::now();
    let mut report = match strategy {
        Strategy::Replan => replan(scene, cspaces, algorithm, options, strategy, false),
        Strategy::Schedule => schedule_step1(scene, cspaces, algorithm, options, strategy),
        Strategy::Priority => priority(scene, cspaces, algorithm, options, strategy, Vec::new()),
        Strategy::Auto => {
            let first = schedule_step1(scene, cspaces, algorithm, options, strategy);
            let step1_failed = matches!(first.coordination.outcome, Outcome::NoPath { .. });
            if first.timed.is_some() || step1_failed {
                first
            } else {
                let mut then = replan(scene, cspaces, algorithm, options, strategy, true);
                let mut attempts = first.attempts;
                attempts.append(&mut then.attempts);
                then.cells_evaluated += first.cells_evaluated;
                if then.timed.is_some() {
                    then.attempts = attempts;
                    then
                } else {
                    let mut last = priority(scene, cspaces, algorithm, options, strategy, attempts);
                    last.cells_evaluated += then.cells_evaluated;
                    last
                }
            }
        }
    };
    report.elapsed = started.elapsed();
    report
}

/// Step-1 paths, then a schedule on them.
fn schedule_step1(
    scene: &Scene,
    cspaces: &[CSpace],
    algorithm: Algorithm,
    options: &StrategyOptions,
    requested: Strategy,
) -> StrategyReport {
    let mut coordinator = Coordinator::new(scene, cspaces, algorithm, &options.coordination);
    let _ = coordinator.step1();
    let coordination = coordinator.finish();
    let (paths, initial_conflicts) = match &coordination.outcome {
        Outcome::Planned {
            paths,
            initial_conflicts,
            ..
        } => (paths.clone(), initial_conflicts.clone()),
        Outcome::Unresolved {
            initial, remaining, ..
        } => (initial.clone(), remaining.clone()),
        Outcome::NoPath { arm, .. } => {
            let reason = format!(
                "arm `{}` has no path among the static obstacles (step 1)",
                scene.arms[*arm].name
            );
            return failed(requested, coordination, "schedule", reason);
        }
    };
    let models = ArmModel::all(scene);
    let sched = schedule::schedule(
        &models,
        &paths,
        options.evaluation,
        options.coordination.max_subdivision_depth,
    );
    let stats = coordination.stats.clone();
    let evaluated = sched.evaluated;
    let (timed, attempts) = match &sched.result {
        Ok(t) => (Some(t.paths(&paths)), Vec::new()),
        Err(why) => (
            None,
            vec![Attempt {
                strategy: "schedule",
                reason: no_schedule_text(scene, why, evaluated),
            }],
        ),
    };
    StrategyReport {
        requested,
        produced_by: timed.is_some().then_some("schedule"),
        coordination,
        timed,
        stats,
        rounds: 0,
        initial_conflicts,
        attempts,
        schedule: Some(sched),
        priority: None,
        cells_evaluated: evaluated,
        elapsed: Duration::ZERO,
    }
}

/// The paper's two steps; with `then_schedule`, the replanned paths are scheduled again (they
/// are mutually clear on the common clock, so they keep that timing if the diagram's
/// conservative cells refuse every other).
fn replan(
    scene: &Scene,
    cspaces: &[CSpace],
    algorithm: Algorithm,
    options: &StrategyOptions,
    requested: Strategy,
    then_schedule: bool,
) -> StrategyReport {
    let coordination = super::coordinate(scene, cspaces, algorithm, &options.coordination);
    let (paths, initial_conflicts, rounds) = match &coordination.outcome {
        Outcome::Planned {
            paths,
            initial_conflicts,
            rounds,
            ..
        } => (paths.clone(), initial_conflicts.clone(), *rounds),
        Outcome::NoPath {
            arm,
            step,
            remaining,
            ..
        } => {
            let reason = format!(
                "arm `{}` has no path in step {step}{}",
                scene.arms[*arm].name,
                if remaining.is_empty() {
                    String::new()
                } else {
                    format!(" ({} conflict(s) left)", remaining.len())
                }
            );
            return failed(requested, coordination, "replan", reason);
        }
        Outcome::Unresolved {
            remaining, rounds, ..
        } => {
            let reason = format!(
                "{} conflict(s) remain after {rounds} round(s){}",
                remaining.len(),
                remaining
                    .first()
                    .map_or(String::new(), |c| format!(" (first: {})", c.display(scene)))
            );
            return failed(requested, coordination, "replan", reason);
        }
    };
    let stats = coordination.stats.clone();
    let (mut timed, mut sched, mut produced_by) = (paths.clone(), None, "replan");
    if then_schedule {
        let models = ArmModel::all(scene);
        let s = schedule::schedule(
            &models,
            &paths,
            options.evaluation,
            options.coordination.max_subdivision_depth,
        );
        if let Ok(t) = &s.result {
            timed = t.paths(&paths);
            produced_by = "replan+schedule";
        }
        sched = Some(s);
    }
    let cells_evaluated = sched.as_ref().map_or(0, |s| s.evaluated);
    StrategyReport {
        requested,
        produced_by: Some(produced_by),
        coordination,
        timed: Some(timed),
        stats,
        rounds,
        initial_conflicts,
        attempts: Vec::new(),
        schedule: sched,
        priority: None,
        cells_evaluated,
        elapsed: Duration::ZERO,
    }
}

/// Step 1 for the hint paths, then prioritized planning in configuration space-time; `earlier`
/// are the attempts that failed before it (under `auto`).
fn priority(
    scene: &Scene,
    cspaces: &[CSpace],
    algorithm: Algorithm,
    options: &StrategyOptions,
    requested: Strategy,
    earlier: Vec<Attempt>,
) -> StrategyReport {
    let mut coordinator = Coordinator::new(scene, cspaces, algorithm, &options.coordination);
    let _ = coordinator.step1();
    let coordination = coordinator.finish();
    let hints: Option<Vec<ArmPath>> = match &coordination.outcome {
        Outcome::Planned { initial, .. } | Outcome::Unresolved { initial, .. } => {
            Some(initial.clone())
        }
        Outcome::NoPath { initial, .. } => initial.iter().cloned().collect(),
    };
    let prio_options = PriorityOptions {
        max_subdivision_depth: options.coordination.max_subdivision_depth,
        ..PriorityOptions::default()
    };
    let run = prioritized(scene, cspaces, hints.as_deref(), &prio_options);
    let mut attempts = earlier;
    if run.paths.is_none() {
        let orders: Vec<String> = run
            .orders_tried
            .iter()
            .map(|(order, why)| {
                let names: Vec<&str> = order.iter().map(|&i| scene.arms[i].name.as_str()).collect();
                format!("[{}]: {why}", names.join(", "))
            })
            .collect();
        attempts.push(Attempt {
            strategy: "priority",
            reason: format!(
                "no priority order works ({} tried, {} state(s) expanded): {}",
                run.orders_tried.len(),
                run.nodes_expanded,
                orders.join("; ")
            ),
        });
    }
    let initial_conflicts = match &coordination.outcome {
        Outcome::Planned {
            initial_conflicts, ..
        } => initial_conflicts.clone(),
        Outcome::Unresolved { remaining, .. } => remaining.clone(),
        Outcome::NoPath { .. } => Vec::new(),
    };
    // The final paths are the space-time ones: their moving steps and flange length (holds
    // cost nothing), not step 1's.
    let mut stats = coordination.stats.clone();
    if let Some(paths) = &run.paths {
        for ((st, path), cs) in stats.iter_mut().zip(paths).zip(cspaces) {
            st.final_steps = path.nodes.windows(2).filter(|w| w[0] != w[1]).count();
            st.final_length_m = path_length(cs, &path.nodes);
        }
    }
    StrategyReport {
        requested,
        produced_by: run.paths.is_some().then_some("priority"),
        stats,
        coordination,
        timed: run.paths.clone(),
        rounds: 0,
        initial_conflicts,
        attempts,
        schedule: None,
        priority: Some(run),
        cells_evaluated: 0,
        elapsed: Duration::ZERO,
    }
}

fn failed(
    requested: Strategy,
    coordination: Report,
    strategy: &'static str,
    reason: String,
) -> StrategyReport {
    StrategyReport {
        requested,
        produced_by: None,
        stats: coordination.stats.clone(),
        coordination,
        timed: None,
        rounds: 0,
        initial_conflicts: Vec::new(),
        attempts: vec![Attempt { strategy, reason }],
        schedule: None,
        priority: None,
        cells_evaluated: 0,
        elapsed: Duration::ZERO,
    }
}

/// Schedules given paths (one per arm of `scene`, each certified alone): what `schedule` does
/// after step 1. The two-arm diagram is evaluated as `evaluation` says.
pub fn schedule_paths(
    scene: &Scene,
    paths: &[ArmPath],
    evaluation: Evaluation,
    options: &Options,
) -> ScheduleReport {
    schedule::schedule(
        &ArmModel::all(scene),
        paths,
        evaluation,
        options.max_subdivision_depth,
    )
}

/// Every pairwise coordination diagram of `paths` (one per arm of `scene`), each cell
/// certified, with its deadlock cells and schedule: what the picture of N arms shows.
pub fn pairwise_diagrams(scene: &Scene, paths: &[ArmPath]) -> Vec<Diagram> {
    schedule::pairwise_diagrams(&ArmModel::all(scene), paths)
}

/// One line on why no schedule exists, with the arms' names.
pub fn no_schedule_text(scene: &Scene, why: &NoSchedule, evaluated: u64) -> String {
    let name = |i: usize| scene.arms[i].name.as_str();
    match why {
        NoSchedule::Diagram {
            arms,
            start_blocked,
            goal_blocked,
            goal_blocks,
        } => {
            let cause = if *start_blocked {
                "the arms' starts are closer than the margin".to_string()
            } else if *goal_blocked {
                "the arms' goals are closer than the margin".to_string()
            } else if let Some((arm, other, entry)) = goal_blocks {
                format!(
                    "arm `{}` at its goal blocks arm `{}`'s path for ever (at entry {entry})",
                    name(*arm),
                    name(*other)
                )
            } else {
                "the blocked cells cut every monotone path".to_string()
            };
            format!(
                "no schedule in the `{}` × `{}` coordination diagram ({evaluated} cells evaluated): {cause}",
                name(arms.0),
                name(arms.1)
            )
        }
        NoSchedule::Prioritized {
            orders_tried,
            first_failure: (arm, before),
        } => {
            let before: Vec<String> = before.iter().map(|&b| format!("`{}`", name(b))).collect();
            format!(
                "no priority order schedules the arms along their paths ({orders_tried} order(s) tried); in scene order arm `{}` finds no timing after {}",
                name(*arm),
                if before.is_empty() {
                    "no other arm".to_string()
                } else {
                    before.join(", ")
                }
            )
        }
    }
}
