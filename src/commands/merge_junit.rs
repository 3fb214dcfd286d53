//! `workcell merge-junit OUT.xml IN.xml...`: the `JUnit` files of `verify-batch` shards merged
//! into the file the unsharded run writes (`batch::merge`), committed through the output set.
//! Exit code: the worst `exit_code` of the merged entries (4 > 3 > 1 > 0), so the merge step
//! gates CI as the unsharded batch would.

use anyhow::Context as _;

use crate::batch::EntryOutcome;
use crate::cli::MergeJunitArgs;
use crate::record::output::OutputSet;

use super::{Outcome, print_out};

/// `workcell merge-junit`.
pub fn run(args: &MergeJunitArgs) -> anyhow::Result<Outcome> {
    let inputs: Vec<(String, &std::path::Path)> = args
        .inputs
        .iter()
        .map(|p| ("JUnit file".to_string(), p.as_path()))
        .collect();
    let mut outputs = OutputSet::new(&inputs);
    let id = outputs.add("OUT.xml", &args.out)?;
    let mut texts = Vec::with_capacity(args.inputs.len());
    for path in &args.inputs {
        let text =
            crate::files::read_input_text(path).context("cannot read a shard's JUnit file")?;
        texts.push((path.clone(), text));
    }
    let merged = crate::batch::merge(&texts).context("cannot merge the JUnit files")?;
    let suites = crate::batch::junit::parse_document(&args.out, &merged)
        .context("cannot read back the merged JUnit file")?;
    let worst = suites
        .iter()
        .filter_map(|s| s.property("exit_code"))
        .map(|code| match code {
            "0" => EntryOutcome::Pass,
            "3" => EntryOutcome::NoPath,
            "4" => EntryOutcome::Fail,
            _ => EntryOutcome::Error,
        })
        .max()
        .unwrap_or(EntryOutcome::Pass);
    outputs.commit(vec![(id, merged.into_bytes())])?;
    print_out(&format!(
        "merged {} files: {} entries into {}; worst exit code {}\n",
        args.inputs.len(),
        suites.len(),
        args.out.display(),
        worst.exit_code()
    ))?;
    Ok(super::batch::outcome(worst))
}
