//! Hand-built replay reports for the rendering tests: round numbers, so the expected texts
//! can be written out by hand.

use std::path::PathBuf;

use nalgebra::Point3;

use crate::scene::Scene;
use crate::sim::{
    ArmSummary, CertifiedBound, Clearance, ContactEvent, FirstFailure, Mode, PairClass, Summary,
    TimedClearance, VerifyReport,
};

/// The shipped scene (only its name and path appear in the rendered outputs).
pub(crate) fn scene() -> Scene {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml");
    Scene::load(&path).expect("the shipped scene loads")
}

/// An arm-arm clearance `R1/tool – R2/upper` of `distance_m` at `time_s` (tick `10 · time_s`),
/// witnesses fixed at (1, 0.5, 0.25) and (1, 0.5, 0.28).
pub(crate) fn timed(time_s: f64, distance_m: f64) -> TimedClearance {
    TimedClearance {
        time_s,
        tick: 10.0 * time_s,
        clearance: Clearance {
            channel: 0,
            class: PairClass::ArmArm,
            arm_a: 0,
            arm_b: Some(1),
            a: "R1/tool".into(),
            b: "R2/upper".into(),
            link_a: "R1/link6".into(),
            link_b: "R2/link2".into(),
            distance_m,
            witness_a: Point3::new(1.0, 0.5, 0.25),
            witness_b: Point3::new(1.0, 0.5, 0.28),
        },
    }
}

/// A certified bound `R1/tool – R2/upper` of `lower_bound_m` over `[from_s, from_s + 0.5]`.
pub(crate) fn bound(from_s: f64, lower_bound_m: f64) -> CertifiedBound {
    CertifiedBound {
        class: PairClass::ArmArm,
        arm_a: 0,
        arm_b: Some(1),
        lower_bound_m,
        from_tick: 10.0 * from_s,
        to_tick: 10.0 * (from_s + 0.5),
        from_s,
        to_s: from_s + 0.5,
        a: "R1/tool".into(),
        b: "R2/upper".into(),
    }
}

/// A contact of depth 1 mm between `R1/tool` and the obstacle `box` at 1.5 s.
pub(crate) fn contact() -> ContactEvent {
    ContactEvent {
        time_s: 1.5,
        tick: 15.0,
        class: PairClass::ArmObstacle,
        a: "R1/tool".into(),
        b: "box".into(),
        link_a: "R1/link6".into(),
        link_b: "box".into(),
        depth_m: 0.001,
        point_in_world: Point3::new(0.5, 0.0, 1.0),
    }
}

/// A passing kinematic replay of one arm `R1`: 2 s, dt 10 ms, ticks of 0.1 s, 30 mm sampled
/// and 25 mm certified against a required 20 mm; no obstacle or self pairs.
pub(crate) fn pass_report() -> VerifyReport {
    let arm = ArmSummary {
        name: "R1".into(),
        min_arm: Some(timed(1.0, 0.03)),
        min_obstacle: None,
        min_self: None,
        certified_arm: Some(bound(1.0, 0.025)),
        certified_obstacle: None,
        certified_self: None,
        contacts: 0,
        max_joint_error_rad: 0.0,
        max_tool_error_m: 0.0,
    };
    VerifyReport {
        mode: Mode::Kinematic,
        dt_s: 0.01,
        duration_s: 2.0,
        plan_ticks: 21,
        plan_tick_duration_s: 0.1,
        arm_steps: vec![20],
        physics_steps: 200,
        subdivided_steps: 3,
        required_clearance_m: 0.02,
        tracking_tolerance: (0.01, 0.01),
        rapier_self_contacts: false,
        summary: Summary {
            samples: 200,
            arms: vec![arm],
            contacts: Vec::new(),
            contact_samples: 0,
            max_clearance_residual_m: 0.0,
            max_pose_residual_m: 0.0,
            min_clearance: Some(timed(1.0, 0.03)),
            certified_min: Some(bound(1.0, 0.025)),
            certification_evaluations: 7,
            certification_bisections: 2,
            first_violation: None,
            first_uncertified: None,
            first_model_failure: None,
            first_failure: None,
        },
    }
}

/// [`pass_report`] with one contact ([`contact`]), which is the first failure.
pub(crate) fn contact_report() -> VerifyReport {
    let mut r = pass_report();
    let c = contact();
    r.summary.arms[0].contacts = 1;
    r.summary.contacts = vec![c.clone()];
    r.summary.contact_samples = 4;
    r.summary.first_failure = Some(FirstFailure::Contact(c));
    r
}

/// [`pass_report`] whose certified bound (15 mm over 1.0 .. 1.5 s) stays below the required
/// 20 mm although no sample is: an uncertified piece, the first failure.
pub(crate) fn uncertified_report() -> VerifyReport {
    let mut r = pass_report();
    let b = bound(1.0, 0.015);
    r.summary.arms[0].certified_arm = Some(b.clone());
    r.summary.certified_min = Some(b.clone());
    r.summary.first_uncertified = Some(b.clone());
    r.summary.first_failure = Some(FirstFailure::Uncertified {
        bound: b,
        required_m: 0.02,
    });
    r
}
