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
    validate_plan,
};
pub use trajectory::{Sample, Trajectory};
pub use world::{ColliderOwner, Drive, RapierContact, ServoGains, SimWorld};

/// Two consecutive ticks of one arm further apart than the plan's interpolation allows.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "plan field `{field}`: joint `{joint}` of arm `{arm}` moves {step_deg}° from tick {from_tick} to the next, but {rule} allows at most {allowed_deg}° per tick"
)]
pub struct PlanJump {
    pub field: String,
    pub arm: String,
    pub joint: String,
    pub from_tick: usize,
    pub step_deg: String,
    pub allowed_deg: String,
    pub rule: String,
}

/// Kinematic-mode residual between Rapier's link poses and our forward kinematics above which
/// the replay reports a model mismatch (m).
pub const MODEL_MISMATCH_TOLERANCE_M: f64 = 1e-5;

/// An angle in degrees for messages (`60`, not `59.99999999999999`): [`crate::human::num`].
pub(crate) fn degrees_text(rad: f64) -> String {
    crate::human::num(rad.to_degrees())
}

/// Default physics step (s): 240 Hz.
pub const DEFAULT_DT_S: f64 = 1.0 / 240.0;

/// Why a plan cannot be replayed against a scene. Every variant names the plan field.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A plan field disagrees with the scene (hash, arm names, joint counts, tick counts).
    #[error(
        "plan field `{field}` is {}, but the scene has {}",
        crate::human::echo(found),
        crate::human::echo(expected)
    )]
    PlanMismatch {
        field: String,
        found: String,
        expected: String,
    },
    /// A planned joint value is outside its limits.
    #[error(
        "plan field `{field}` is {value_deg:.4}° but joint `{joint}` of arm `{arm}` allows [{lower_deg:.4}°, {upper_deg:.4}°]"
    )]
    JointOutOfLimits {
        field: String,
        arm: String,
        joint: String,
        value_deg: f64,
        lower_deg: f64,
        upper_deg: f64,
    },
    /// An arm's first tick is not the scene's start or its last tick is not the scene's goal.
    #[error(
        "plan field `{field}` is {}° but the {endpoint} of joint `{joint}` of arm `{arm}` in the scene is {}°, {} rad apart where at most 1e-9 rad is allowed (a plan must start at the scene's start and end at its goal)",
        degrees_text(*value_rad),
        degrees_text(*expected_rad),
        crate::limits::short((*value_rad - *expected_rad).abs())
    )]
    PlanEndpoint {
        field: String,
        arm: String,
        joint: String,
        endpoint: &'static str,
        value_rad: f64,
        expected_rad: f64,
    },
    /// Two consecutive ticks further apart than the plan's own interpolation allows.
    #[error("{0}")]
    PlanJump(Box<PlanJump>),
    /// Two fields of the plan disagree with each other (a row count against `ticks`).
    #[error("plan field `{field}` has {found}, but the plan's `ticks` is {ticks}")]
    PlanInconsistent {
        field: String,
        found: String,
        ticks: usize,
    },
    /// A plan value that is not a finite number or not positive where it must be.
    #[error(
        "plan field `{field}` is {}, expected {expected}",
        crate::human::echo(value)
    )]
    InvalidValue {
        field: String,
        value: String,
        expected: &'static str,
    },
    /// A replay option out of range.
    #[error(
        "option `{option}` is {}, expected {expected}",
        crate::human::echo(value)
    )]
    InvalidOption {
        option: &'static str,
        value: String,
        expected: &'static str,
    },
    /// The replay would take more physics steps than allowed; nothing was built.
    #[error(
        "the replay would take {} physics steps ({} s of motion at a step of {} s); the limit \
         is {} steps: raise it with --max-steps N, or use a larger --dt",
        crate::limits::count(*steps),
        crate::limits::short(*duration_s),
        crate::limits::short(*dt_s),
        crate::limits::count(*limit as f64)
    )]
    TooManySteps {
        steps: f64,
        duration_s: f64,
        dt_s: f64,
        limit: u64,
    },
    /// The replay took more physics steps than allowed: steps are subdivided near obstacles, so
    /// the estimate made before the replay is a lower bound.
    #[error(
        "the replay needed more than {limit} physics steps (steps are subdivided where the motion bound exceeds the clearance; with --mcap or --plot the limit also keeps the in-memory records within --max-trace-mb); raise --max-steps or --max-trace-mb"
    )]
    StepsExceeded { limit: u64 },
    /// The MCAP trace and plot histories would need more memory than allowed.
    #[error(
        "the replay's MCAP trace and plot histories would hold about {} in memory ({} samples); \
         the limit is {limit_mb} MB: raise it with --max-trace-mb MB, use a larger --dt, or \
         drop --mcap/--plot (`run` writes the trace unless --no-mcap)",
        crate::limits::bytes(*bytes),
        crate::limits::count(*steps)
    )]
    RecordsTooLarge {
        bytes: f64,
        steps: f64,
        limit_mb: u64,
    },
    /// Rapier refused a multibody joint (it would close a loop).
    #[error("rapier refused joint {joint} of arm `{arm}`")]
    JointRejected { arm: String, joint: usize },
}
