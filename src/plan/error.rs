//! Why a plan file is not a plan for a scene. Every variant names the plan field; the messages
//! are the ones `verify` has always printed (tests assert them).

/// An angle in degrees for messages (`60`, not `59.99999999999999`): [`crate::human::num`].
pub(super) fn degrees_text(rad: f64) -> String {
    crate::human::num(rad.to_degrees())
}

/// Two consecutive ticks of one arm further apart than the plan's interpolation allows.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "plan field `{field}`: joint `{joint}` of arm `{arm}` moves {step_deg}° from tick {from_tick} to the next, but {rule} allows at most {allowed_deg}° per tick"
)]
pub struct PlanJump {
    /// The later tick's value, `arms[i].joints_rad[t][j]`.
    pub field: String,
    /// Scene name of the arm.
    pub arm: String,
    /// Robot name of the joint.
    pub joint: String,
    /// The earlier tick.
    pub from_tick: usize,
    /// The step, in degrees as text.
    pub step_deg: String,
    /// The most the rule allows, in degrees as text.
    pub allowed_deg: String,
    /// Which rule: the velocity limit times the tick duration, or one lattice step.
    pub rule: String,
}

/// Why a plan file cannot be a [`super::Plan`] for a scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A plan field disagrees with the scene (hash, arm names, joint counts, tick counts).
    #[error(
        "plan field `{field}` is {}, but the scene has {}",
        crate::human::echo(found),
        crate::human::echo(expected)
    )]
    Mismatch {
        /// The plan field.
        field: String,
        /// What the plan holds.
        found: String,
        /// What the scene needs.
        expected: String,
    },
    /// A planned joint value is outside its limits.
    #[error(
        "plan field `{field}` is {value_deg:.4}° but joint `{joint}` of arm `{arm}` allows [{lower_deg:.4}°, {upper_deg:.4}°]"
    )]
    JointOutOfLimits {
        /// The plan field.
        field: String,
        /// Scene name of the arm.
        arm: String,
        /// Robot name of the joint.
        joint: String,
        /// The planned value (°).
        value_deg: f64,
        /// The joint's lower limit (°).
        lower_deg: f64,
        /// The joint's upper limit (°).
        upper_deg: f64,
    },
    /// An arm's first tick is not the scene's start or its last tick is not the scene's goal.
    #[error(
        "plan field `{field}` is {}° but the {endpoint} of joint `{joint}` of arm `{arm}` in the scene is {}°, {} rad apart where at most 1e-9 rad is allowed (a plan must start at the scene's start and end at its goal)",
        degrees_text(*value_rad),
        degrees_text(*expected_rad),
        crate::human::short((*value_rad - *expected_rad).abs())
    )]
    Endpoint {
        /// The plan field.
        field: String,
        /// Scene name of the arm.
        arm: String,
        /// Robot name of the joint.
        joint: String,
        /// `start` or `goal`.
        endpoint: &'static str,
        /// The planned value (rad).
        value_rad: f64,
        /// The scene's value (rad).
        expected_rad: f64,
    },
    /// Two consecutive ticks further apart than the plan's own interpolation allows.
    #[error("{0}")]
    Jump(Box<PlanJump>),
    /// Two fields of the plan disagree with each other (a row count against `ticks`).
    #[error("plan field `{field}` has {found}, but the plan's `ticks` is {ticks}")]
    Inconsistent {
        /// The plan field.
        field: String,
        /// What it holds.
        found: String,
        /// The plan's `ticks`.
        ticks: usize,
    },
    /// A plan value that is not a finite number or not positive where it must be.
    #[error(
        "plan field `{field}` is {}, expected {expected}",
        crate::human::echo(value)
    )]
    InvalidValue {
        /// The plan field.
        field: String,
        /// The value as text.
        value: String,
        /// What is allowed.
        expected: &'static str,
    },
}
