//! `workcell run [SCENE]`: `plan` with LPA* and then `verify` on the plan bytes just planned
//! (held in memory, never re-read), with the MCAP trace on by default. The plan and every
//! verify output are committed together after the verdict, then listed on stdout.

use crate::cli::RunArgs;
use crate::coordination::{Algorithm, Strategy};
use crate::record::output::OutputSet;

use super::verify::{PlanInput, ReplayOutputs};
use super::{Outcome, load_usable_scene, print_err, print_out, scene_inputs};

/// `workcell run`: `plan` and then `verify`.
pub fn run(args: &RunArgs) -> anyhow::Result<Outcome> {
    let mut replay_args = args.replay.clone();
    let mut mcap_flag = "--mcap";
    if replay_args.mcap.is_none() && !args.no_mcap {
        replay_args.mcap = Some(args.out.with_extension("mcap"));
        mcap_flag = "the default trace (<--out>.mcap; --mcap or --no-mcap to change)";
    }
    let options = super::verify::options(&replay_args)?;
    let scene = load_usable_scene(args.scene.as_deref(), &args.planning)?;
    // Every output (plan, trace, report, ...) is validated before planning starts.
    let mut outputs = OutputSet::new(&scene_inputs(&scene));
    let plan_id = outputs.add("--out", &args.out)?;
    let ids = ReplayOutputs::add(&mut outputs, &replay_args, mcap_flag)?;
    let planned = super::plan::plan_in_memory(
        &scene,
        Algorithm::LpaStar,
        Strategy::from(args.strategy),
        &args.planning,
    )?;
    print_out(&planned.summary)?;
    let Some(bytes) = planned.plan else {
        print_err("no path found: see the summary above; nothing was written\n");
        return Ok(Outcome::NoPath);
    };
    let plan = PlanInput::from_bytes(&args.out, bytes)?;
    // The planner's C-spaces go into the trace as /cspace/<arm> (no rebuild).
    let trace = super::verify::TraceSetup {
        tf_hz: replay_args.tf_hz,
        cspaces: &planned.cspaces,
    };
    let verified = super::verify::replay_with_trace(
        &scene,
        &plan,
        &options,
        &ids,
        args.planning.quiet,
        &trace,
    )?;
    super::verify::finish(
        verified,
        outputs,
        vec![(plan_id, plan.bytes)],
        args.planning.quiet,
        true,
    )
}
