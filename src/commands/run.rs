//! `workcell run [SCENE]`: `plan` with LPA* (writes the plan) and then `verify` on it, with the
//! MCAP trace on by default.

use crate::cli::{AlgorithmArg, PlanArgs, RunArgs};

use super::{Outcome, load_usable_scene};

pub fn run(args: &RunArgs) -> anyhow::Result<Outcome> {
    let plan_args = PlanArgs {
        scene: args.scene.clone(),
        algorithm: AlgorithmArg::Lpastar,
        out: args.out.clone(),
        cspace_out: None,
        planning: crate::cli::PlanningArgs {
            max_rounds: args.planning.max_rounds,
            threads: args.planning.threads,
            max_nodes: args.planning.max_nodes,
            quiet: args.planning.quiet,
        },
    };
    let planned = super::plan::run(&plan_args)?;
    if planned != Outcome::Success {
        return Ok(planned);
    }
    let scene = load_usable_scene(args.scene.as_deref(), args.planning.max_nodes)?;
    let mut replay = args.replay.clone();
    if replay.mcap.is_none() && !args.no_mcap {
        replay.mcap = Some(args.out.with_extension("mcap"));
    }
    super::verify::verify(&scene, &args.out, &replay, args.planning.quiet)
}
