//! The rules a plan file must meet to be a [`super::Plan`] for a scene, checked once and in a
//! fixed order (the first broken rule is the error). Owns the rules, not the file format.

use super::Interpolation;
use super::error::{PlanError, PlanJump, degrees_text};
use super::file::{PLAN_FORMAT, PLAN_FORMAT_V1, PlanFile, motion_of_rows, sha256_hex};
use crate::scene::Scene;

fn mismatch(field: String, found: impl ToString, expected: impl ToString) -> PlanError {
    PlanError::Mismatch {
        field,
        found: found.to_string(),
        expected: expected.to_string(),
    }
}

/// Rejects a plan that does not belong to `scene`: format, scene hash, arm names, tick and joint
/// counts, non-finite values, joints outside their limits, then [`validate_motion`]'s rules.
/// Errors name the plan field; the first broken rule in this order is reported.
pub(super) fn validate_plan(scene: &Scene, plan: &PlanFile) -> Result<Interpolation, PlanError> {
    if plan.format != PLAN_FORMAT && plan.format != PLAN_FORMAT_V1 {
        return Err(mismatch(
            "format".into(),
            format!("\"{}\"", plan.format),
            format!("\"{PLAN_FORMAT}\" or \"{PLAN_FORMAT_V1}\" (this build)"),
        ));
    }
    let hash = sha256_hex(scene.text.as_bytes());
    if plan.scene.sha256 != hash {
        return Err(mismatch(
            "scene.sha256".into(),
            &plan.scene.sha256,
            format!(
                "{hash} ({}); the plan was made for another scene file",
                scene.path.display()
            ),
        ));
    }
    if !(plan.tick_duration_s.is_finite() && plan.tick_duration_s >= 0.0) {
        return Err(PlanError::InvalidValue {
            field: "tick_duration_s".into(),
            value: plan.tick_duration_s.to_string(),
            expected: "a finite number >= 0",
        });
    }
    if plan.ticks == 0 {
        return Err(PlanError::InvalidValue {
            field: "ticks".into(),
            value: "0".into(),
            expected: "at least 1",
        });
    }
    if plan.arms.len() != scene.arms.len() {
        return Err(mismatch(
            "arms".into(),
            format!("{} arm(s)", plan.arms.len()),
            format!("{} arm(s)", scene.arms.len()),
        ));
    }
    for (i, (p, arm)) in plan.arms.iter().zip(&scene.arms).enumerate() {
        if p.name != arm.name {
            return Err(mismatch(
                format!("arms[{i}].name"),
                format!("`{}`", p.name),
                format!("`{}`", arm.name),
            ));
        }
        if p.joints_rad.len() != plan.ticks {
            return Err(PlanError::Inconsistent {
                field: format!("arms[{i}].joints_rad"),
                found: format!("{} rows", p.joints_rad.len()),
                ticks: plan.ticks,
            });
        }
        let dof = arm.robot.dof();
        for (t, q) in p.joints_rad.iter().enumerate() {
            if q.len() != dof {
                return Err(mismatch(
                    format!("arms[{i}].joints_rad[{t}]"),
                    format!("{} values", q.len()),
                    format!("{dof} joints for arm `{}`", arm.name),
                ));
            }
            for (j, (v, joint)) in q.iter().zip(&arm.robot.joints).enumerate() {
                let field = format!("arms[{i}].joints_rad[{t}][{j}]");
                if !v.is_finite() {
                    return Err(PlanError::InvalidValue {
                        field,
                        value: v.to_string(),
                        expected: "a finite angle in radians",
                    });
                }
                let tol = 1e-9;
                if *v < joint.lower_rad - tol || *v > joint.upper_rad + tol {
                    return Err(PlanError::JointOutOfLimits {
                        field,
                        arm: arm.name.clone(),
                        joint: joint.name.clone(),
                        value_deg: v.to_degrees(),
                        lower_deg: joint.lower_rad.to_degrees(),
                        upper_deg: joint.upper_rad.to_degrees(),
                    });
                }
            }
        }
    }
    let interpolation = validate_motion(scene, plan)?;
    validate_timing(plan)?;
    Ok(interpolation)
}

/// The v2 fields: all present in a v2 file (except the optional `makespan_s`), none in a v1
/// file; `makespan_ticks` is `ticks - 1`, `makespan_s` finite and >= 0, and every arm's
/// `moving_ticks` and `waits` are what its rows say.
fn validate_timing(plan: &PlanFile) -> Result<(), PlanError> {
    let v2 = plan.format == PLAN_FORMAT;
    let presence = |field: String, present: bool| -> Result<(), PlanError> {
        if present == v2 {
            return Ok(());
        }
        Err(PlanError::InvalidValue {
            field,
            value: if present { "present" } else { "missing" }.into(),
            expected: if v2 {
                "present in a workcell-plan/2 file"
            } else {
                "absent from a workcell-plan/1 file (it is a v2 field)"
            },
        })
    };
    presence("strategy".into(), plan.strategy.is_some())?;
    presence("makespan_ticks".into(), plan.makespan_ticks.is_some())?;
    if !v2 && plan.makespan_s.is_some() {
        presence("makespan_s".into(), true)?;
    }
    if let Some(m) = plan.makespan_ticks
        && m + 1 != plan.ticks
    {
        return Err(mismatch(
            "makespan_ticks".into(),
            m,
            format!("ticks - 1 = {} (the plan's rows)", plan.ticks - 1),
        ));
    }
    if let Some(s) = plan.makespan_s
        && !(s.is_finite() && s >= 0.0)
    {
        return Err(PlanError::InvalidValue {
            field: "makespan_s".into(),
            value: s.to_string(),
            expected: "a finite duration >= 0 in seconds",
        });
    }
    for (i, a) in plan.arms.iter().enumerate() {
        presence(format!("arms[{i}].moving_ticks"), a.moving_ticks.is_some())?;
        presence(format!("arms[{i}].waits"), a.waits.is_some())?;
        let (moving, waits) = motion_of_rows(&a.joints_rad);
        if let Some(m) = a.moving_ticks
            && m != moving
        {
            return Err(mismatch(
                format!("arms[{i}].moving_ticks"),
                m,
                format!("{moving} (ticks whose row differs from the next)"),
            ));
        }
        if let Some(w) = &a.waits
            && *w != waits
        {
            let text = |w: &[super::file::PlanWait]| {
                let items: Vec<String> = w
                    .iter()
                    .map(|w| format!("{{tick {}, ticks {}}}", w.tick, w.ticks))
                    .collect();
                format!("[{}]", items.join(", "))
            };
            return Err(mismatch(
                format!("arms[{i}].waits"),
                text(w),
                format!("{} (the repeated rows before the last move)", text(&waits)),
            ));
        }
    }
    Ok(())
}

/// Tolerance (rad) for a plan's endpoints against the scene's start and goal: the plan file
/// stores f64 values as decimal text.
const ENDPOINT_TOLERANCE_RAD: f64 = 1e-9;

/// What a plan claims: every arm starts at the scene's start and ends at its goal, and no two
/// consecutive ticks are further apart than the plan's own interpolation allows: linear in joint
/// space, each joint at most `velocity limit × tick_duration_s` per tick (the plan's clock), and
/// each planning joint at most `resolution_rad` per tick (one lattice step).
fn validate_motion(scene: &Scene, plan: &PlanFile) -> Result<Interpolation, PlanError> {
    let Some(interpolation) = Interpolation::from_file_text(&plan.interpolation) else {
        return Err(PlanError::InvalidValue {
            field: "interpolation".into(),
            value: format!("\"{}\"", plan.interpolation),
            expected: "\"linear\" (linear in joint space between ticks, the only interpolation verify certifies)",
        });
    };
    for (i, (p, arm)) in plan.arms.iter().zip(&scene.arms).enumerate() {
        let dof = arm.robot.dof();
        if !(p.resolution_rad.is_finite() && p.resolution_rad > 0.0) {
            return Err(PlanError::InvalidValue {
                field: format!("arms[{i}].resolution_rad"),
                value: p.resolution_rad.to_string(),
                expected: "a finite angle > 0 in radians",
            });
        }
        for (k, j) in p.planning_joints.iter().enumerate() {
            if *j == 0 || *j > dof {
                return Err(PlanError::Mismatch {
                    field: format!("arms[{i}].planning_joints[{k}]"),
                    found: j.to_string(),
                    expected: format!("joints 1..={dof} for arm `{}`", arm.name),
                });
            }
        }
        let last = p.joints_rad.len().saturating_sub(1);
        for (tick, endpoint, expected) in
            [(0, "start", &arm.start_rad), (last, "goal", &arm.goal_rad)]
        {
            for (j, (v, e)) in p.joints_rad[tick].iter().zip(expected).enumerate() {
                if (v - e).abs() > ENDPOINT_TOLERANCE_RAD {
                    return Err(PlanError::Endpoint {
                        field: format!("arms[{i}].joints_rad[{tick}][{j}]"),
                        arm: arm.name.clone(),
                        joint: arm.robot.joints[j].name.clone(),
                        endpoint,
                        value_rad: *v,
                        expected_rad: *e,
                    });
                }
            }
        }
        for (t, w) in p.joints_rad.windows(2).enumerate() {
            for (j, ((a, b), joint)) in w[0].iter().zip(&w[1]).zip(&arm.robot.joints).enumerate() {
                let step = (b - a).abs();
                let by_clock = joint.velocity_rad_s * plan.tick_duration_s;
                let mut limits = vec![(
                    by_clock,
                    format!(
                        "its velocity limit {}°/s times the plan's tick_duration_s {}",
                        degrees_text(joint.velocity_rad_s),
                        plan.tick_duration_s
                    ),
                )];
                if p.planning_joints.contains(&(j + 1)) {
                    limits.push((
                        p.resolution_rad,
                        format!(
                            "one lattice step (the plan's resolution_rad = {})",
                            p.resolution_rad
                        ),
                    ));
                }
                for (allowed, rule) in limits {
                    if step > allowed * (1.0 + 1e-9) + 1e-12 {
                        return Err(PlanError::Jump(Box::new(PlanJump {
                            field: format!("arms[{i}].joints_rad[{}][{j}]", t + 1),
                            arm: arm.name.clone(),
                            joint: joint.name.clone(),
                            from_tick: t,
                            step_deg: degrees_text(step),
                            allowed_deg: degrees_text(allowed),
                            rule,
                        })));
                    }
                }
            }
        }
    }
    Ok(interpolation)
}
