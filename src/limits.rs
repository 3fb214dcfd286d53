//! Every documented limit on work and memory in one list (each is defined beside the code it
//! guards; estimates print with [`crate::human`]'s `count`, `bytes` and `short`). A refused
//! input names its estimate, the limit and the flag that raises it. An index only: nothing in
//! the crate imports from here, so it sits above every layer it lists.

pub use crate::batch::MAX_ENTRIES as MAX_BATCH_ENTRIES;
pub use crate::cspace::{BYTES_PER_NODE, BYTES_PER_UNIT, DEFAULT_MAX_NODES, MAX_PLAN_TICKS};
pub use crate::scene::{
    MAX_ANGLE_DEG, MAX_ARMS, MAX_LENGTH_MM, MAX_OBSTACLES, MAX_PLANNING_JOINTS,
};
pub use crate::sim::{
    DEFAULT_MAX_STEPS, DEFAULT_MAX_TRACE_MB, PLOT_BYTES_PER_POINT, TRACE_BYTES_PER_ITEM,
};
