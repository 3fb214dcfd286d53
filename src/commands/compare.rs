//! `workcell compare SCENE`: BFS, A* and LPA* on the same scene and C-spaces, as the paper's
//! Table 2 plus path length, steps and wall time.

use std::fmt::Write as _;

use serde::Serialize;

use crate::cli::CompareArgs;
use crate::coordination::{self, Algorithm, Options, Outcome as Coordination, Report};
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

/// `workcell compare`: every algorithm on one scene.
pub fn run(args: &CompareArgs) -> anyhow::Result<Outcome> {
    let scene = load_usable_scene(args.scene.as_deref(), args.planning.max_nodes)?;
    let cspaces = build_cspaces(&scene, &args.planning)?;
    let options = Options {
        max_rounds: args.planning.max_rounds,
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
