//! Simulation co-verification: replays a plan in Rapier (f64) with the same joint frames and SSV
//! shapes as our models, and proves it contact-free. `world` builds the Rapier scene,
//! `trajectory` times the plan's ticks, `replay` steps the world, `monitor` judges every
//! physics sample; a [`ReplayObserver`] sees every sample (`record` turns them into an MCAP
//! trace and plots). Planning, plan files and output formats live elsewhere.

mod budget;
mod certify;
mod monitor;
mod replay;
mod trajectory;
mod warm;
mod world;

pub use budget::{
    DEFAULT_MAX_STEPS, DEFAULT_MAX_TRACE_MB, PLOT_BYTES_PER_POINT, ReplayEstimate,
    TRACE_BYTES_PER_ITEM,
};
pub use certify::CertifyOptions;
pub use monitor::{
    ArmSummary, CertifiedBound, Clearance, ContactEvent, FirstFailure, Monitor, PairClass,
    StepClearances, Summary, TimedClearance,
};
pub use replay::{
    Mode, ReplayObserver, ReplayOptions, SampleView, VerifyReport, replay, replay_with,
};
pub use trajectory::{Sample, Trajectory};
pub use world::{ColliderOwner, Drive, RapierContact, ServoGains, SimWorld};

/// Kinematic-mode residual between Rapier's link poses and our forward kinematics above which
/// the replay reports a model mismatch (m).
pub const MODEL_MISMATCH_TOLERANCE_M: f64 = 1e-5;

/// Default physics step (s): 240 Hz.
pub const DEFAULT_DT_S: f64 = 1.0 / 240.0;

/// Why a checked plan cannot be replayed against a scene.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The plan breaks a rule for this scene (kept for the world's own joint-count check).
    #[error(transparent)]
    Plan(#[from] crate::plan::PlanError),
    /// A replay option out of range.
    #[error(
        "option `{option}` is {}, expected {expected}",
        crate::human::echo(value)
    )]
    InvalidOption {
        /// The option (e.g. `--dt`).
        option: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        expected: &'static str,
    },
    /// The replay would take more physics steps than allowed; nothing was built.
    #[error(
        "the replay would take {} physics steps ({} s of motion at a step of {} s); the limit \
         is {} steps: raise it with --max-steps N, or use a larger --dt",
        crate::human::count(*steps),
        crate::human::short(*duration_s),
        crate::human::short(*dt_s),
        crate::human::count(*limit as f64)
    )]
    TooManySteps {
        /// Estimated physics steps.
        steps: f64,
        /// Plan duration (s).
        duration_s: f64,
        /// Physics time step (s).
        dt_s: f64,
        /// The step limit (`--max-steps`).
        limit: u64,
    },
    /// The replay took more physics steps than allowed: steps are subdivided near obstacles, so
    /// the estimate made before the replay is a lower bound.
    #[error(
        "the replay needed more than {limit} physics steps (steps are subdivided where the motion bound exceeds the clearance; with --mcap or --plot the limit also keeps the in-memory records within --max-trace-mb); raise --max-steps or --max-trace-mb"
    )]
    StepsExceeded {
        /// The step limit (`--max-steps`).
        limit: u64,
    },
    /// The MCAP trace and plot histories would need more memory than allowed.
    #[error(
        "the replay's MCAP trace and plot histories would hold about {} in memory ({} samples); \
         the limit is {limit_mb} MB: raise it with --max-trace-mb MB, use a larger --dt, or \
         drop --mcap/--plot (`run` writes the trace unless --no-mcap)",
        crate::human::bytes(*bytes),
        crate::human::count(*steps)
    )]
    RecordsTooLarge {
        /// Estimated trace size (bytes).
        bytes: f64,
        /// Estimated physics steps.
        steps: f64,
        /// The trace limit (`--max-trace-mb`).
        limit_mb: u64,
    },
    /// Rapier refused a multibody joint (it would close a loop).
    #[error("rapier refused joint {joint} of arm `{arm}`")]
    JointRejected {
        /// Arm name.
        arm: String,
        /// 0-based joint index.
        joint: usize,
    },
}
