//! `workcell compare SCENE`: BFS, A* and LPA* on the same scene and C-spaces, as the paper's
//! Table 2 plus path length, steps and wall time; with `--strategy`, one row per strategy and
//! algorithm (success, makespan, waits, path lengths, nodes, diagram cells, time).

use std::fmt::Write as _;

use serde::Serialize;

use crate::cli::{CompareArgs, CompareStrategyArg};
use crate::coordination::{self, Algorithm, Options, Outcome as Coordination, Report, Strategy};
use crate::cspace::CSpace;
use crate::scene::Scene;

use super::{Outcome, build_cspaces, load_usable_scene};

#[derive(Debug, Serialize)]
/// `compare --json`: one row per algorithm and arm.
pub struct CompareJson {
    /// Scene name.
    pub scene: String,
    /// Rows by algorithm (BFS, A*, LPA*), then arm in scene order.
    pub rows: Vec<CompareRow>,
}

#[derive(Debug, Serialize)]
/// One algorithm's result for one arm: the paper's Table 2 columns plus lengths and steps.
pub struct CompareRow {
    /// `bfs`, `astar` or `lpastar`.
    pub algorithm: String,
    /// Robot name of the arm.
    pub robot: String,
    /// `planned`, `no_path` or `unresolved`.
    pub outcome: String,
    /// Nodes searched by step 1 (among the static obstacles only).
    pub nodes_searched_initial: u64,
    /// Nodes searched by the last replanning of step 2.
    pub nodes_searched_final: u64,
    /// Step-2 replanning rounds.
    pub replanning_cycles: u32,
    /// Nodes searched over all step-2 rounds.
    pub nodes_searched_step2_total: u64,
    /// Lattice steps of the step-1 path.
    pub initial_steps: usize,
    /// TCP path length (m) of the step-1 path.
    pub initial_length_m: f64,
    /// Lattice steps of the final path.
    pub final_steps: usize,
    /// TCP path length (m) of the final path.
    pub final_length_m: f64,
    /// Wall time of this algorithm's whole coordination (both arms), not reproducible.
    pub wall_time_s: f64,
}

fn outcome_name(o: &Coordination) -> &'static str {
    match o {
        Coordination::Planned { .. } => "planned",
        Coordination::NoPath { .. } => "no_path",
        Coordination::Unresolved { .. } => "unresolved",
    }
}

/// The rows for `reports` (one per algorithm), arms in scene order.
pub fn rows(scene: &Scene, reports: &[Report]) -> Vec<CompareRow> {
    let mut rows = Vec::new();
    for r in reports {
        for (arm, s) in scene.arms.iter().zip(&r.stats) {
            rows.push(CompareRow {
                algorithm: r.algorithm.as_str().to_string(),
                robot: arm.name.clone(),
                outcome: outcome_name(&r.outcome).to_string(),
                nodes_searched_initial: s.initial_nodes_expanded,
                nodes_searched_final: s.final_nodes_expanded,
                replanning_cycles: s.replanning_cycles,
                nodes_searched_step2_total: s.step2_nodes_expanded,
                initial_steps: s.initial_steps,
                initial_length_m: s.initial_length_m,
                final_steps: s.final_steps,
                final_length_m: s.final_length_m,
                wall_time_s: r.elapsed.as_secs_f64(),
            });
        }
    }
    rows
}

/// The human table of `rows`, one line per row.
pub fn render_table(rows: &[CompareRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| algorithm | robot | outcome | nodes searched, initial path (step 1) | nodes searched, final path (step 2) | replanning cycles | step-2 nodes in all | steps initial/final | length initial/final (m) | wall time (s) |"
    );
    let _ = writeln!(out, "|---|---|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {}/{} | {:.3}/{:.3} | {:.2} |",
            r.algorithm,
            r.robot,
            r.outcome,
            r.nodes_searched_initial,
            r.nodes_searched_final,
            r.replanning_cycles,
            r.nodes_searched_step2_total,
            r.initial_steps,
            r.final_steps,
            r.initial_length_m,
            r.final_length_m,
            r.wall_time_s
        );
    }
    out
}

#[derive(Debug, Serialize)]
/// `compare --strategy ... --json`: one row per strategy and algorithm.
pub struct StrategyCompareJson {
    /// Scene path.
    pub scene: String,
    /// Rows by strategy (replan, schedule, auto), then algorithm (BFS, A*, LPA*).
    pub rows: Vec<StrategyRow>,
}

#[derive(Debug, Serialize)]
/// One strategy with one algorithm on one scene.
pub struct StrategyRow {
    /// `replan`, `schedule` or `auto`.
    pub strategy: String,
    /// `bfs`, `astar` or `lpastar`.
    pub algorithm: String,
    /// Whether a plan was found.
    pub success: bool,
    /// What produced the plan (`replan`, `schedule`, `replan+schedule`), if any.
    pub produced_by: Option<String>,
    /// Steps of the common clock (ticks - 1), with a plan.
    pub makespan_ticks: Option<usize>,
    /// The replay's duration of the plan (s), with a plan.
    pub makespan_s: Option<f64>,
    /// Per arm (scene order): ticks waited before its last move.
    pub wait_ticks: Vec<usize>,
    /// Per arm: replay time (s) of those waits.
    pub wait_s: Vec<f64>,
    /// Per arm: TCP path length (m) of the plan.
    pub path_length_m: Vec<f64>,
    /// Nodes expanded by every search of every arm (step 1 and step 2).
    pub nodes_expanded: u64,
    /// Coordination-diagram cells (or space-time steps) certified.
    pub diagram_cells_evaluated: u64,
    /// Why the strategies tried failed, one line each.
    pub failures: Vec<String>,
    /// Wall time of this strategy run (not reproducible).
    pub wall_time_s: f64,
}

/// Runs every `strategies` × algorithm on one scene and its C-spaces.
pub fn strategy_rows(
    scene: &Scene,
    cspaces: &[CSpace],
    strategies: &[Strategy],
    planning: &crate::cli::PlanningArgs,
) -> anyhow::Result<Vec<StrategyRow>> {
    let mut rows = Vec::new();
    for &strategy in strategies {
        for algorithm in Algorithm::ALL {
            let report = super::plan::run_strategy(scene, cspaces, algorithm, strategy, planning);
            let plan = super::plan::timed_plan(scene, &report)?;
            let stats = plan.as_ref().map(|p| &p.statistics().arms);
            rows.push(StrategyRow {
                strategy: strategy.as_str().to_string(),
                algorithm: algorithm.as_str().to_string(),
                success: plan.is_some(),
                produced_by: report.produced_by.map(str::to_string),
                makespan_ticks: plan.as_ref().map(crate::plan::Plan::makespan_ticks),
                makespan_s: plan.as_ref().and_then(crate::plan::Plan::makespan_s),
                wait_ticks: stats.map_or_else(Vec::new, |s| {
                    s.iter().map(|a| a.wait_ticks.unwrap_or(0)).collect()
                }),
                wait_s: stats.map_or_else(Vec::new, |s| {
                    s.iter().map(|a| a.wait_s.unwrap_or(0.0)).collect()
                }),
                path_length_m: plan.as_ref().map_or_else(Vec::new, |p| {
                    p.arms()
                        .iter()
                        .map(crate::plan::ArmPlan::path_length_m)
                        .collect()
                }),
                nodes_expanded: report
                    .stats
                    .iter()
                    .map(|s| s.initial_nodes_expanded + s.step2_nodes_expanded)
                    .sum::<u64>()
                    // The space-time states of `priority` (beyond its step-1 searches).
                    + report
                        .priority
                        .as_ref()
                        .map_or(0, |p| p.nodes_expanded as u64),
                diagram_cells_evaluated: report.cells_evaluated,
                failures: report
                    .attempts
                    .iter()
                    .map(|a| format!("{}: {}", a.strategy, a.reason))
                    .collect(),
                wall_time_s: report.elapsed.as_secs_f64(),
            });
        }
    }
    Ok(rows)
}

/// The human table of strategy rows. Pure.
pub fn render_strategy_table(rows: &[StrategyRow]) -> String {
    let list = |v: Vec<String>| v.join(" / ");
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| strategy | algorithm | success | makespan (ticks, s) | waits per arm (ticks, s) | path length per arm (m) | nodes expanded | diagram cells | wall time (s) |"
    );
    let _ = writeln!(out, "|---|---|---|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.2} |",
            r.strategy,
            r.algorithm,
            r.produced_by
                .as_deref()
                .map_or("no".to_string(), |p| format!("yes ({p})")),
            match (r.makespan_ticks, r.makespan_s) {
                (Some(t), Some(s)) => format!("{t}, {s:.3}"),
                _ => "-".to_string(),
            },
            if r.success {
                list(
                    r.wait_ticks
                        .iter()
                        .zip(&r.wait_s)
                        .map(|(t, s)| format!("{t}, {s:.3}"))
                        .collect(),
                )
            } else {
                "-".to_string()
            },
            if r.success {
                list(r.path_length_m.iter().map(|l| format!("{l:.3}")).collect())
            } else {
                "-".to_string()
            },
            r.nodes_expanded,
            r.diagram_cells_evaluated,
            r.wall_time_s
        );
    }
    for r in rows.iter().filter(|r| !r.failures.is_empty()) {
        for f in &r.failures {
            let _ = writeln!(out, "- {} with {}: {f}", r.strategy, r.algorithm);
        }
    }
    out
}

/// `compare --strategy`: the strategy table instead of Table 2.
fn run_strategies(
    args: &CompareArgs,
    which: CompareStrategyArg,
    scene: &Scene,
    cspaces: &[CSpace],
) -> anyhow::Result<Outcome> {
    let strategies: Vec<Strategy> = match which {
        CompareStrategyArg::Replan => vec![Strategy::Replan],
        CompareStrategyArg::Schedule => vec![Strategy::Schedule],
        CompareStrategyArg::Priority => vec![Strategy::Priority],
        CompareStrategyArg::Auto => vec![Strategy::Auto],
        CompareStrategyArg::All => Strategy::ALL.to_vec(),
    };
    let rows = strategy_rows(scene, cspaces, &strategies, &args.planning)?;
    if args.json {
        let doc = StrategyCompareJson {
            scene: scene.path.display().to_string(),
            rows,
        };
        let mut text = serde_json::to_string_pretty(&doc)?;
        text.push('\n');
        super::print_out(&text)?;
        return Ok(if doc.rows.iter().all(|r| r.success) {
            Outcome::Success
        } else {
            Outcome::NoPath
        });
    }
    super::print_out(&format!(
        "Strategies for scene `{}`:\n\n{}",
        scene.name,
        render_strategy_table(&rows)
    ))?;
    Ok(if rows.iter().all(|r| r.success) {
        Outcome::Success
    } else {
        Outcome::NoPath
    })
}

/// `workcell compare`: every algorithm on one scene.
pub fn run(args: &CompareArgs) -> anyhow::Result<Outcome> {
    let scene = load_usable_scene(args.scene.as_deref(), &args.planning)?;
    let cspaces = build_cspaces(&scene, &args.planning)?;
    if let Some(which) = args.strategy {
        return run_strategies(args, which, &scene, &cspaces);
    }
    let options = Options {
        max_rounds: args.planning.max_rounds,
        threads: super::threads(&args.planning),
        ..Options::default()
    };
    let reports: Vec<Report> = Algorithm::ALL
        .iter()
        .map(|&a| coordination::coordinate(&scene, &cspaces, a, &options))
        .collect();
    let rows = rows(&scene, &reports);
    if args.json {
        let doc = CompareJson {
            scene: scene.path.display().to_string(),
            rows,
        };
        let mut text = serde_json::to_string_pretty(&doc)?;
        text.push('\n');
        super::print_out(&text)?;
    } else {
        super::print_out(&format!(
            "Table 2 for scene `{}`:\n\n{}",
            scene.name,
            render_table(&rows)
        ))?;
    }
    let all_planned = reports
        .iter()
        .all(|r| matches!(r.outcome, Coordination::Planned { .. }));
    Ok(if all_planned {
        Outcome::Success
    } else {
        Outcome::NoPath
    })
}
