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
