//! Verification at CI scale: the batch manifest ([`Manifest`]), the deterministic shard split
//! ([`Shard`], from `--shard` or the engines' index variables), each entry's result and the
//! batch's JSON summary, and the batch `JUnit` document with its `merge-junit` merge. Running
//! the replays is `commands::batch`'s; this layer decides nothing about a plan.

pub mod junit;
pub mod manifest;
pub mod result;
pub mod shard;

pub use junit::{BatchCase, BatchSuite, CaseResult, MergeError, merge, render_document};
pub use manifest::{Entry, MAX_ENTRIES, Manifest};
pub use result::{EntryOutcome, EntryResult, render_batch, summary_json, worst};
pub use shard::{Shard, ShardChoice, ShardError};
