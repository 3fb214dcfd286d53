//! Unit tests of the trace: hand-made samples through the observer interface, read back with
//! the `mcap` crate's reader and decoded with `prost` into the foxglove and workcell types.
