//! `workcell plan SCENE`: the coordination strategy (`--strategy`), the plan file and a summary.

use std::fmt::Write as _;

use anyhow::Context as _;

use crate::cli::PlanArgs;
use crate::coordination::{
    self, Algorithm, Evaluation, Options, Outcome as Coordination, Report, Strategy,
    StrategyOptions, StrategyReport,
};
use crate::cspace::CSpace;
use crate::plan::{Plan, PlanAttempt, Timing};
use std::path::PathBuf;

use crate::coordination::ArmPath;
use crate::record::output::{OutputId, OutputSet};
use crate::record::plot::diagram::{DiagramView, diagram_svg};
use crate::scene::Scene;
use crate::sim::Trajectory;

use super::{Outcome, build_cspaces, load_usable_scene, print_err, print_out, scene_inputs};

/// `workcell plan`: builds the C-spaces, coordinates, writes the plan.
pub fn run(args: &PlanArgs) -> anyhow::Result<Outcome> {
    let scene = load_usable_scene(args.scene.as_deref(), &args.planning)?;
    // Every output path is checked before the C-spaces are built: a bad one costs nothing.
    let mut outputs = OutputSet::new(&scene_inputs(&scene));
    // The directory first: `--out DIR/plan.json --cspace-out DIR` may name a new DIR.
    let mut ply_ids = Vec::new();
    if let Some(dir) = &args.cspace_out {
        outputs.add_dir("--cspace-out", dir)?;
        for arm in &scene.arms {
            ply_ids.push(outputs.add("--cspace-out", &dir.join(format!("{}.ply", arm.name)))?);
        }
    }
    let plan_id = outputs.add("--out", &args.out)?;
    let mut diagram_ids = Vec::new();
    if let Some(path) = &args.diagram {
        for (pair, file) in diagram_files(&scene, path) {
            diagram_ids.push((pair, outputs.add("--diagram", &file)?));
        }
    }
    let planned = plan_in_memory(
        &scene,
        Algorithm::from(args.algorithm),
        Strategy::from(args.strategy),
        &args.planning,
    )?;
    let mut contents: Vec<_> = ply_ids
        .into_iter()
        .zip(&planned.cspaces)
        .map(|(id, cs)| (id, crate::record::ply::encode_ply(cs)))
        .collect();
    for (id, svg) in render_diagrams(&scene, &planned.report, &diagram_ids)? {
        contents.push((id, svg));
    }
    let found = planned.plan.is_some();
    if let Some(bytes) = planned.plan {
        contents.push((plan_id, bytes));
    }
    // The C-space clouds are written even without a path: they show why there is none.
    let written = outputs.commit(contents)?;
    print_out(&planned.summary)?;
    if found {
        print_out(&format!("plan written to {}\n", args.out.display()))?;
    }
    for path in written.iter().filter(|p| **p != args.out) {
        let what = if path.extension().is_some_and(|e| e == "ply") {
            "C-space"
        } else {
            "diagram"
        };
        print_out(&format!("{what} written to {}\n", path.display()))?;
    }
    if found {
        Ok(Outcome::Success)
    } else {
        print_err("no path found: see the summary above; no plan was written\n");
        Ok(Outcome::NoPath)
    }
}

/// A coordination run held in memory: nothing is written yet.
pub struct Planned {
    /// The arms' C-spaces, in scene order.
    pub cspaces: Vec<CSpace>,
    /// The readable summary ([`render_plan`]).
    pub summary: String,
    /// The plan file's exact bytes when every arm has a path.
    pub plan: Option<Vec<u8>>,
    /// The strategy run behind it.
    pub report: StrategyReport,
}

/// Builds the C-spaces and runs `strategy`; renders the summary and the plan file bytes.
pub fn plan_in_memory(
    scene: &Scene,
    algorithm: Algorithm,
    strategy: Strategy,
    planning: &crate::cli::PlanningArgs,
) -> anyhow::Result<Planned> {
    let cspaces = build_cspaces(scene, planning)?;
    let report = run_strategy(scene, &cspaces, algorithm, strategy, planning);
    let plan = timed_plan(scene, &report)?;
    let summary = render_strategy(scene, &cspaces, &report, plan.as_ref());
    let plan = plan.map(|plan| plan.to_json_bytes()).transpose()?;
    Ok(Planned {
        cspaces,
        summary,
        plan,
        report,
    })
}

/// Runs `strategy` with the limits of `planning`.
pub fn run_strategy(
    scene: &Scene,
    cspaces: &[CSpace],
    algorithm: Algorithm,
    strategy: Strategy,
    planning: &crate::cli::PlanningArgs,
) -> StrategyReport {
    let options = StrategyOptions {
        coordination: Options {
            max_rounds: planning.max_rounds,
            threads: super::threads(planning),
            ..Options::default()
        },
        evaluation: Evaluation::Lazy,
    };
    coordination::run_strategy(scene, cspaces, algorithm, &options, strategy)
}

/// The checked plan of a strategy run with the replay's timing recorded: the makespan and
/// every arm's waits in seconds under `verify`'s time scaling ([`Trajectory`]).
pub fn timed_plan(scene: &Scene, report: &StrategyReport) -> anyhow::Result<Option<Plan>> {
    let Some(plan) = report
        .plan(scene)
        .context("the planner's paths do not form a valid plan")?
    else {
        return Ok(None);
    };
    let trajectory = Trajectory::new(scene, &plan);
    let wait_s = plan
        .arms()
        .iter()
        .map(|a| {
            a.motion()
                .1
                .iter()
                .map(|w| {
                    // The bisection of both times can leave -1e-17 for a hold nobody moves in.
                    (trajectory.time_of_tick(w.tick + w.ticks) - trajectory.time_of_tick(w.tick))
                        .max(0.0)
                })
                // Not `sum()`: the sum of no f64 is -0.0, which a plan file would show.
                .fold(0.0, |a, b| a + b)
        })
        .collect();
    let timing = Timing {
        strategy: report.produced_by.unwrap_or("replan").to_string(),
        makespan_s: trajectory.duration_s(),
        wait_s,
        diagram_cells_evaluated: report.schedule.as_ref().map(|_| report.cells_evaluated),
        failed: report
            .attempts
            .iter()
            .map(|a| PlanAttempt {
                strategy: a.strategy.to_string(),
                reason: a.reason.clone(),
            })
            .collect(),
    };
    Ok(Some(plan.with_timing(timing)))
}

/// The summary of a strategy run: the coordination's summary ([`render_plan`]), then which
/// strategy produced the plan, why the earlier ones failed, the makespan and every arm's waits.
pub fn render_strategy(
    scene: &Scene,
    cspaces: &[CSpace],
    report: &StrategyReport,
    plan: Option<&Plan>,
) -> String {
    let step1_only = report.rounds == 0
        && report
            .coordination
            .stats
            .iter()
            .all(|s| s.replanning_cycles == 0);
    let mut out = if report.produced_by == Some("schedule") && step1_only {
        render_step1(scene, cspaces, report)
    } else {
        render_plan(scene, cspaces, &report.coordination)
    };
    for a in &report.attempts {
        let _ = writeln!(out, "  strategy {} failed: {}", a.strategy, a.reason);
    }
    let Some(plan) = plan else {
        let _ = writeln!(
            out,
            "  NO PLAN with strategy {} (planning took {:.0} ms in all)",
            report.requested,
            report.elapsed.as_secs_f64() * 1e3
        );
        return out;
    };
    let _ = writeln!(
        out,
        "  plan by strategy {} (asked: {}): makespan {} ticks, {:.3} s{} (planning took {:.0} ms in all)",
        plan.strategy(),
        report.requested,
        plan.makespan_ticks(),
        plan.makespan_s().unwrap_or(0.0),
        report.schedule.as_ref().map_or(String::new(), |_| format!(
            ", {} diagram cell(s) evaluated",
            report.cells_evaluated
        )),
        report.elapsed.as_secs_f64() * 1e3
    );
    if let Some(p) = &report.priority {
        let order: Vec<&str> = p
            .order
            .iter()
            .flatten()
            .map(|&i| scene.arms[i].name.as_str())
            .collect();
        let _ = writeln!(
            out,
            "    priority order {} ({} order(s) tried), {} space-time state(s) expanded",
            order.join(" > "),
            p.orders_tried.len(),
            p.nodes_expanded
        );
    }
    for (arm, st) in plan.arms().iter().zip(&plan.statistics().arms) {
        let (moving, waits) = arm.motion();
        let _ = writeln!(
            out,
            "    {}: {} moving tick(s), {:.3} m, waits {} tick(s) ({:.3} s) in {} hold(s)",
            arm.name(),
            moving,
            arm.path_length_m(),
            waits.iter().map(|w| w.ticks).sum::<usize>(),
            st.wait_s.unwrap_or(0.0).max(0.0),
            waits.len()
        );
    }
    out
}

/// The readable summary of one coordination run. Pure.
pub fn render_plan(scene: &Scene, cspaces: &[CSpace], report: &Report) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "scene `{}`: {} arm(s), algorithm {}",
        scene.name,
        scene.arms.len(),
        report.algorithm.title()
    );
    for (arm, cs) in scene.arms.iter().zip(cspaces) {
        render_cspace_line(&mut out, arm, cs);
    }
    for (arm, st) in scene.arms.iter().zip(&report.stats) {
        render_arm_line(&mut out, arm, st);
    }
    render_outcome(&mut out, scene, &report.outcome);
    let _ = writeln!(
        out,
        "  planning took {:.0} ms",
        report.elapsed.as_secs_f64() * 1e3
    );
    out
}

/// The summary of step 1 alone (the paths `schedule` kept): as [`render_plan`], with the
/// step-1 paths' conflicts on the naive common clock instead of a step-2 outcome.
fn render_step1(scene: &Scene, cspaces: &[CSpace], report: &StrategyReport) -> String {
    let mut out = String::new();
    let c = &report.coordination;
    let _ = writeln!(
        out,
        "scene `{}`: {} arm(s), algorithm {}",
        scene.name,
        scene.arms.len(),
        c.algorithm.title()
    );
    for (arm, cs) in scene.arms.iter().zip(cspaces) {
        render_cspace_line(&mut out, arm, cs);
    }
    for (arm, st) in scene.arms.iter().zip(&c.stats) {
        render_arm_line(&mut out, arm, st);
    }
    let _ = writeln!(
        out,
        "  step-1 paths conflict at {} tick(s) when all arms move at once{}; kept as they are, the arms wait instead",
        report.initial_conflicts.len(),
        report
            .initial_conflicts
            .first()
            .map_or(String::new(), |c| format!(" (first: {})", c.display(scene)))
    );
    let _ = writeln!(
        out,
        "  step 1: planning took {:.0} ms",
        c.elapsed.as_secs_f64() * 1e3
    );
    out
}

/// One arm's C-space line: free and blocked counts, build time, the per-shape free distances.
fn render_cspace_line(out: &mut String, arm: &crate::scene::Arm, cs: &CSpace) {
    let s = &cs.stats;
    let _ = writeln!(
        out,
        "  C-space {}: {} of {} configurations free ({} blocked by itself, {} more by obstacles, {} singular), built in {:.0} ms (all arms together, from their common start); free means {:.1}..{:.1} mm from obstacles and {:.1}..{:.1} mm between own links, per shape (margin plus half the motion bound of one lattice step)",
        arm.name,
        s.free,
        s.nodes,
        s.blocked_self,
        s.blocked_obstacle,
        s.blocked_singular,
        s.elapsed.as_secs_f64() * 1e3,
        cs.margins
            .obstacle_m
            .iter()
            .copied()
            .fold(f64::NAN, f64::min)
            * 1e3,
        cs.margins
            .obstacle_m
            .iter()
            .copied()
            .fold(f64::NAN, f64::max)
            * 1e3,
        cs.margins.pairs_m.iter().copied().fold(f64::NAN, f64::min) * 1e3,
        cs.margins.pairs_m.iter().copied().fold(f64::NAN, f64::max) * 1e3
    );
}

/// One arm's search figures of both steps.
fn render_arm_line(out: &mut String, arm: &crate::scene::Arm, st: &crate::plan::ArmStats) {
    let _ = writeln!(
        out,
        "  {}: step 1 {} steps, {:.3} m, {} nodes expanded; step 2 {} replanning cycle(s), final {} steps, {:.3} m, {} nodes expanded in the last search ({} in all); {} configurations removed for other arms, {} for uncertified steps",
        arm.name,
        st.initial_steps,
        st.initial_length_m,
        st.initial_nodes_expanded,
        st.replanning_cycles,
        st.final_steps,
        st.final_length_m,
        st.final_nodes_expanded,
        st.step2_nodes_expanded,
        st.removed_dynamic,
        st.removed_static
    );
}

/// The outcome: coordinated, no path, or unresolved with (up to 10 of) its conflicts.
fn render_outcome(out: &mut String, scene: &Scene, outcome: &Coordination) {
    match outcome {
        Coordination::Planned {
            initial_conflicts,
            rounds,
            ..
        } => {
            let _ = writeln!(
                out,
                "  step-1 paths conflict at {} tick(s){}; coordinated after {} round(s): every tick clear by the {:.1} mm margin and every step certified",
                initial_conflicts.len(),
                initial_conflicts
                    .first()
                    .map_or(String::new(), |c| format!(" (first: {})", c.display(scene))),
                rounds,
                scene.safety_margin_m * 1e3
            );
        }
        Coordination::NoPath {
            arm,
            step,
            remaining,
            ..
        } => {
            let _ = writeln!(
                out,
                "  NO PATH: arm `{}` has no path in step {step}{}",
                scene.arms[*arm].name,
                if remaining.is_empty() {
                    String::new()
                } else {
                    format!("; {} conflict(s) were left", remaining.len())
                }
            );
            for c in remaining.iter().take(10) {
                let _ = writeln!(out, "    {}", c.display(scene));
            }
        }
        Coordination::Unresolved {
            remaining, rounds, ..
        } => {
            let _ = writeln!(
                out,
                "  NO PATH: {} conflict(s) remain after {rounds} round(s):",
                remaining.len()
            );
            for c in remaining.iter().take(10) {
                let _ = writeln!(out, "    {}", c.display(scene));
            }
        }
    }
}

/// The diagram files of `--diagram FILE`: `FILE` itself for two arms; for more, one per pair of
/// arms (scene order), `FILE-<A>-<B>.<ext>`.
fn diagram_files(scene: &Scene, path: &std::path::Path) -> Vec<((usize, usize), PathBuf)> {
    let n = scene.arms.len();
    let mut out = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            let file = if n == 2 {
                path.to_path_buf()
            } else {
                let stem = path.file_stem().map_or_else(
                    || "diagram".to_string(),
                    |s| s.to_string_lossy().into_owned(),
                );
                let ext = path
                    .extension()
                    .map_or_else(|| "svg".to_string(), |e| e.to_string_lossy().into_owned());
                path.with_file_name(format!(
                    "{stem}-{}-{}.{ext}",
                    scene.arms[a].name, scene.arms[b].name
                ))
            };
            out.push(((a, b), file));
        }
    }
    out
}

/// The paths a strategy run put on one clock, without their waits (each arm's distinct
/// consecutive entries); without a plan, the step-1 paths when every arm has one.
fn scheduled_paths(report: &StrategyReport) -> Option<Vec<ArmPath>> {
    if let Some(timed) = &report.timed {
        return Some(timed.iter().map(without_waits).collect());
    }
    match &report.coordination.outcome {
        Coordination::Planned { initial, .. } | Coordination::Unresolved { initial, .. } => {
            Some(initial.clone())
        }
        Coordination::NoPath { initial, .. } => initial.iter().cloned().collect(),
    }
}

fn without_waits(p: &ArmPath) -> ArmPath {
    let mut out = ArmPath {
        nodes: Vec::with_capacity(p.nodes.len()),
        configurations: Vec::with_capacity(p.nodes.len()),
    };
    for (n, q) in p.nodes.iter().zip(&p.configurations) {
        if out.configurations.last() != Some(q) {
            out.nodes.push(*n);
            out.configurations.push(q.clone());
        }
    }
    out
}

/// The chosen schedule of arms `a` and `b` as diagram points: each arm's path index at every
/// global tick of the timed paths.
fn chosen_schedule(timed: &[ArmPath], (a, b): (usize, usize)) -> Vec<(usize, usize)> {
    let index = |p: &ArmPath| -> Vec<usize> {
        let mut k = 0;
        let mut out = Vec::with_capacity(p.configurations.len());
        for (t, q) in p.configurations.iter().enumerate() {
            if t > 0 && *q != p.configurations[t - 1] {
                k += 1;
            }
            out.push(k);
        }
        out
    };
    let (ia, ib) = (index(&timed[a]), index(&timed[b]));
    let mut points: Vec<(usize, usize)> = ia.into_iter().zip(ib).collect();
    points.dedup();
    points
}

/// Every requested diagram as SVG bytes: each pair's diagram of the scheduled paths, every cell
/// certified (deadlock cells included), with the schedule the plan uses (without a plan, the
/// pair's own best schedule, empty when there is none).
fn render_diagrams(
    scene: &Scene,
    report: &StrategyReport,
    ids: &[((usize, usize), OutputId)],
) -> anyhow::Result<Vec<(OutputId, Vec<u8>)>> {
    if ids.is_empty() {
        return Ok(Vec::new());
    }
    // "No path" is an outcome (exit 3), not an error: the diagram is left out and said so.
    let Some(paths) = scheduled_paths(report) else {
        print_err(
            "--diagram: nothing drawn: an arm has no path among the static obstacles, so there is no coordination diagram\n",
        );
        return Ok(Vec::new());
    };
    let diagrams = coordination::pairwise_diagrams(scene, &paths);
    let mut out = Vec::new();
    for ((pair, id), diagram) in ids.iter().zip(&diagrams) {
        debug_assert_eq!(*pair, diagram.arms);
        let schedule = match &report.timed {
            Some(timed) => chosen_schedule(timed, *pair),
            None => diagram.schedule.clone(),
        };
        let title = format!(
            "coordination diagram: scene `{}`, {} x {} ({})",
            scene.name,
            scene.arms[pair.0].name,
            scene.arms[pair.1].name,
            report.produced_by.unwrap_or("no plan"),
        );
        let view = DiagramView {
            title: &title,
            arm_a: &scene.arms[pair.0].name,
            arm_b: &scene.arms[pair.1].name,
            cols: diagram.cols,
            rows: diagram.rows,
            blocked: &diagram.blocked,
            deadlock: &diagram.deadlock,
            evaluated: &diagram.known,
            schedule: &schedule,
        };
        out.push((*id, diagram_svg(&view)?.into_bytes()));
    }
    Ok(out)
}
