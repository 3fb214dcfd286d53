//! The coordination's result as a [`Plan`]: the one place the planner's paths become the plan
//! domain type. Owns the conversion only; the rules are `plan`'s.

use crate::plan::{Plan, PlanError};
use crate::scene::Scene;

use super::{ArmPath, Outcome, Report};

impl AsRef<[Vec<f64>]> for ArmPath {
    /// The path's configurations, start to goal (rad).
    fn as_ref(&self) -> &[Vec<f64>] {
        &self.configurations
    }
}

/// The checked plan of a coordination run, `None` unless every arm has a path
/// ([`Outcome::Planned`]). An error means the planner's paths break a plan rule (a bug).
pub fn plan(scene: &Scene, report: &Report) -> Result<Option<Plan>, PlanError> {
    match &report.outcome {
        Outcome::Planned {
            paths,
            initial_conflicts,
            rounds,
            ..
        } => Plan::new(
            scene,
            report.algorithm.as_str(),
            paths,
            &report.stats,
            *rounds,
            initial_conflicts,
        )
        .map(Some),
        Outcome::NoPath { .. } | Outcome::Unresolved { .. } => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use crate::coordination::Algorithm;
    use crate::plan::{ArmStats, Conflict};
    use crate::robot::motion::lerp;

    fn paper() -> Scene {
        crate::scene::test_support::paper_scene()
    }

    /// Start to goal in 1° steps of the widest joint (a1, 60° to -60°: 120 steps).
    fn straight(scene: &Scene, arm: usize) -> ArmPath {
        let a = &scene.arms[arm];
        let configurations: Vec<Vec<f64>> = (0..=120)
            .map(|k| lerp(&a.start_rad, &a.goal_rad, f64::from(k) / 120.0))
            .collect();
        ArmPath {
            nodes: (0..=120).collect(),
            configurations,
        }
    }

    fn report(outcome: Outcome) -> Report {
        let stats = ArmStats {
            final_steps: 120,
            replanning_cycles: 2,
            ..ArmStats::default()
        };
        Report {
            algorithm: Algorithm::AStar,
            outcome,
            stats: vec![stats; 2],
            elapsed: Duration::ZERO,
        }
    }

    /// A planned outcome becomes the plan of its paths, with the report's algorithm, rounds,
    /// conflicts and statistics; the other outcomes have no plan.
    #[test]
    fn a_planned_outcome_becomes_its_plan_and_the_others_none() {
        let scene = paper();
        let conflict = Conflict {
            tick: 60,
            a: crate::collision::ShapeRef { arm: 0, shape: 3 },
            b: crate::collision::ShapeRef { arm: 1, shape: 3 },
            distance_m: 0.01,
        };
        let paths = vec![straight(&scene, 0), straight(&scene, 1)];
        let planned = report(Outcome::Planned {
            initial: paths.clone(),
            paths: paths.clone(),
            initial_conflicts: vec![conflict],
            rounds: 3,
        });
        let found = plan(&scene, &planned)
            .expect("straight paths are a valid plan")
            .expect("planned");
        assert_eq!(found.algorithm(), "astar");
        assert_eq!(found.ticks(), 121);
        assert_eq!(
            found.arms()[1].joints_rad(),
            paths[1].configurations.as_slice()
        );
        assert_eq!(found.arms()[0].steps(), 120);
        assert_eq!(found.statistics().rounds, 3);
        assert_eq!(found.statistics().initial_conflicts[0].tick, 60);
        assert_eq!(found.statistics().arms[1].replanning_cycles, 2);
        // a1 moves 1° per tick at 156°/s and is the slowest relative to its limit.
        assert!((found.tick_duration_s() - 1.0 / 156.0).abs() < 1e-12);

        let no_path = report(Outcome::NoPath {
            arm: 1,
            step: 1,
            initial: vec![None, None],
            remaining: vec![],
        });
        assert_eq!(plan(&scene, &no_path), Ok(None));
        let unresolved = report(Outcome::Unresolved {
            initial: paths,
            remaining: vec![],
            rounds: 200,
        });
        assert_eq!(plan(&scene, &unresolved), Ok(None));
    }
}
