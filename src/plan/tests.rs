//! Unit tests of the plan rules and codec on a toy scene built in code: two KUKA arms, one
//! moving joint a1 by 3° in 1° lattice steps, the other holding still. Expected values are
//! worked by hand from the scene text (a1's velocity limit is 156°/s in the robot file).

use std::path::Path;

use super::*;

const TOY: &str = r#"
name = "toy"
safety_margin_mm = 20.0

[planning]
joints = [1, 2, 3]
resolution_deg = 1.0
singularity_threshold = 0.01

[[arm]]
name = "A"
robot = "../robots/kuka_kr.dh.toml"
base_xyz_mm = [0.0, 0.0, 0.0]
base_rpy_deg = [0.0, 0.0, 0.0]
start_deg = [10.0, -40.0, -180.0, -30.0, -120.0, 0.0]
goal_deg = [13.0, -40.0, -180.0, -30.0, -120.0, 0.0]

[[arm]]
name = "B"
robot = "../robots/kuka_kr.dh.toml"
base_xyz_mm = [3000.0, 0.0, 0.0]
base_rpy_deg = [0.0, 0.0, 180.0]
start_deg = [0.0, -40.0, -180.0, 0.0, -120.0, 0.0]
goal_deg = [0.0, -40.0, -180.0, 0.0, -120.0, 0.0]
"#;

fn toy_scene() -> Scene {
    // The path only resolves the robot file (scenes/ is next to robots/); nothing is written.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/toy_plan_test.toml");
    Scene::from_text(&path, TOY).expect("toy scene loads")
}

fn deg(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x.to_radians()).collect()
}

/// Arm A: a1 = 10°, 11°, 12°, 13° (written out, not interpolated); arm B: one configuration.
fn toy_paths() -> Vec<Vec<Vec<f64>>> {
    let a = |a1: f64| deg(&[a1, -40.0, -180.0, -30.0, -120.0, 0.0]);
    vec![
        vec![a(10.0), a(11.0), a(12.0), a(13.0)],
        vec![deg(&[0.0, -40.0, -180.0, 0.0, -120.0, 0.0])],
    ]
}

fn toy_conflict() -> Conflict {
    Conflict {
        tick: 2,
        a: crate::collision::ShapeRef { arm: 0, shape: 3 },
        b: crate::collision::ShapeRef { arm: 1, shape: 3 },
        distance_m: 0.0125,
    }
}

fn toy_file(scene: &Scene) -> PlanFile {
    let stats = vec![ArmStats::default(); 2];
    PlanFile::build(scene, "lpastar", &toy_paths(), &stats, 1, &[toy_conflict()])
}

/// The error message of `file` against the toy scene (panics if it is accepted).
fn refused(file: PlanFile) -> String {
    let scene = toy_scene();
    match Plan::from_file(file, &scene) {
        Ok(_) => panic!("a broken plan was accepted"),
        Err(e) => e.to_string(),
    }
}

/// A plan built in code is accepted, holds what was put in, and its bytes survive
/// encode → decode → encode unchanged (the plan file `plan --out` writes is this encoding).
#[test]
fn a_toy_plan_is_accepted_and_round_trips_byte_identically() {
    let scene = toy_scene();
    let stats = vec![ArmStats::default(); 2];
    let plan = Plan::new(
        &scene,
        "lpastar",
        &toy_paths(),
        &stats,
        1,
        &[toy_conflict()],
    )
    .expect("a correct plan is accepted");
    assert_eq!(plan.ticks(), 4);
    assert_eq!(plan.arms().len(), 2);
    assert_eq!(plan.arms()[0].name(), "A");
    assert_eq!(plan.arms()[0].joints_rad(), toy_paths()[0].as_slice());
    // B arrived at once and holds its goal for every tick.
    assert_eq!(
        plan.arms()[1].joints_rad(),
        vec![toy_paths()[1][0].clone(); 4]
    );
    assert_eq!(plan.arms()[0].planning_joints(), &[1, 2, 3]);
    // Only a1 moves, 1° per tick at 156°/s: 1/156 s per tick.
    assert!((plan.tick_duration_s() - 1.0 / 156.0).abs() < 1e-12);
    assert_eq!(plan.interpolation(), Interpolation::LinearJoint);
    assert_eq!(plan.scene().sha256, sha256_hex(TOY.as_bytes()));
    assert_eq!(plan.statistics().rounds, 1);
    assert_eq!(plan.statistics().initial_conflicts[0].a, "A/link3_elbow");

    let bytes = plan.to_json_bytes().expect("encodes");
    assert_eq!(bytes, toy_file(&scene).to_json_bytes().expect("encodes"));
    assert!(bytes.ends_with(b"}\n"));
    let decoded = Plan::decode(&bytes, &scene).expect("decodes");
    assert_eq!(decoded, plan);
    assert_eq!(decoded.to_json_bytes().expect("encodes"), bytes);
}

/// The short spelling `linear` is the same rule; a written plan always says it in full.
#[test]
fn linear_is_accepted_and_written_in_full() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.interpolation = "linear".into();
    let plan = Plan::from_file(file, &scene).expect("`linear` is accepted");
    assert_eq!(plan.to_file().interpolation, INTERPOLATION);
}

#[test]
fn a_plan_that_does_not_end_at_the_goal_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.arms[0].joints_rad[3][0] = 12.5f64.to_radians();
    let msg = refused(file);
    assert!(
        msg.starts_with(
            "plan field `arms[0].joints_rad[3][0]` is 12.5° but the goal of joint `a1` of arm `A` in the scene is 13°, "
        ),
        "{msg}"
    );
}

#[test]
fn a_plan_that_does_not_start_at_the_start_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.arms[1].joints_rad[0][3] = 1f64.to_radians();
    let msg = refused(file);
    assert!(
        msg.starts_with(
            "plan field `arms[1].joints_rad[0][3]` is 1° but the start of joint `a4` of arm `B`"
        ),
        "{msg}"
    );
}

/// Half the tick duration allows 0.5° per tick at 156°/s; a1 moves 1°.
#[test]
fn a_jump_over_the_velocity_limit_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.tick_duration_s = 0.5 / 156.0;
    let msg = refused(file);
    assert!(
        msg.starts_with(
            "plan field `arms[0].joints_rad[1][0]`: joint `a1` of arm `A` moves 1° from tick 0 to the next, but its velocity limit 156°/s times the plan's tick_duration_s "
        ),
        "{msg}"
    );
    assert!(msg.ends_with(" allows at most 0.5° per tick"), "{msg}");
}

/// A declared lattice step of 0.5° is less than the 1° a1 moves per tick (the clock allows it).
#[test]
fn a_jump_over_the_lattice_step_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.arms[0].resolution_rad = 0.5f64.to_radians();
    let msg = refused(file);
    assert_eq!(
        msg,
        format!(
            "plan field `arms[0].joints_rad[1][0]`: joint `a1` of arm `A` moves 1° from tick 0 to the next, but one lattice step (the plan's resolution_rad = {}) allows at most 0.5° per tick",
            0.5f64.to_radians()
        )
    );
    // Joint a4 is not a planning joint: the lattice rule does not apply to it.
    let mut file = toy_file(&scene);
    file.arms[0].planning_joints = vec![2, 3];
    file.arms[0].resolution_rad = 0.5f64.to_radians();
    Plan::from_file(file, &scene).expect("a1 is not on the lattice");
}

#[test]
fn a_plan_with_another_arm_count_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.arms.pop();
    assert_eq!(
        refused(file),
        "plan field `arms` is 1 arm(s), but the scene has 2 arm(s)"
    );
}

#[test]
fn a_plan_with_another_arm_name_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.arms[1].name = "C".into();
    assert_eq!(
        refused(file),
        "plan field `arms[1].name` is `C`, but the scene has `B`"
    );
}

#[test]
fn a_plan_with_another_joint_count_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.arms[0].joints_rad[2].pop();
    assert_eq!(
        refused(file),
        "plan field `arms[0].joints_rad[2]` is 5 values, but the scene has 6 joints for arm `A`"
    );
}

#[test]
fn a_plan_with_fewer_rows_than_ticks_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.arms[1].joints_rad.pop();
    assert_eq!(
        refused(file),
        "plan field `arms[1].joints_rad` has 3 rows, but the plan's `ticks` is 4"
    );
}

#[test]
fn a_joint_outside_its_limits_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    let upper = scene.arms[0].robot.joints[1].upper_rad;
    file.arms[0].joints_rad[1][1] = upper + 0.01;
    let msg = refused(file);
    assert!(
        msg.starts_with("plan field `arms[0].joints_rad[1][1]` is ")
            && msg.contains("but joint `a2` of arm `A` allows ["),
        "{msg}"
    );
}

#[test]
fn another_interpolation_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.interpolation = "cubic".into();
    assert_eq!(
        refused(file),
        "plan field `interpolation` is \"cubic\", expected \"linear\" (linear in joint space between ticks, the only interpolation verify certifies)"
    );
}

#[test]
fn a_plan_for_another_scene_file_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    // The digest of the same scene text with one more byte: another file.
    let other = sha256_hex(format!("{TOY}\n").as_bytes());
    file.scene.sha256 = other.clone();
    let msg = refused(file);
    assert_eq!(
        msg,
        format!(
            "plan field `scene.sha256` is {other}, but the scene has {} ({}); the plan was made for another scene file",
            sha256_hex(TOY.as_bytes()),
            scene.path.display()
        )
    );
}

#[test]
fn another_format_is_refused() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    file.format = "workcell-plan/0".into();
    assert_eq!(
        refused(file),
        "plan field `format` is \"workcell-plan/0\", but the scene has \"workcell-plan/2\" or \"workcell-plan/1\" (this build)"
    );
}

/// `toy_file` as the v1 format wrote it: no strategy, makespan or waits.
fn as_v1(mut file: PlanFile) -> PlanFile {
    file.format = PLAN_FORMAT_V1.into();
    file.strategy = None;
    file.makespan_ticks = None;
    file.makespan_s = None;
    for a in &mut file.arms {
        a.moving_ticks = None;
        a.waits = None;
    }
    for a in &mut file.statistics.arms {
        a.wait_ticks = None;
        a.wait_s = None;
    }
    file
}

/// v1 plans (every plan written before waits existed, e.g. `batches/plans/`) still load, as
/// `replan` plans, and write back as v1 byte for byte; a v1 file with a v2 field is refused.
#[test]
fn a_v1_plan_still_loads_as_replan_and_round_trips() {
    let scene = toy_scene();
    let file = as_v1(toy_file(&scene));
    let bytes = file.to_json_bytes().expect("encodes");
    let text = String::from_utf8(bytes.clone()).expect("utf-8");
    assert!(
        !text.contains("makespan") && !text.contains("waits"),
        "{text}"
    );
    let plan = Plan::decode(&bytes, &scene).expect("a v1 plan is accepted");
    assert_eq!(plan.strategy(), "replan");
    assert_eq!(plan.format(), PLAN_FORMAT_V1);
    assert_eq!(plan.makespan_ticks(), 3);
    assert_eq!(plan.to_json_bytes().expect("encodes"), bytes);

    let mut mixed = as_v1(toy_file(&scene));
    mixed.arms[1].waits = Some(Vec::new());
    assert_eq!(
        refused(mixed),
        "plan field `arms[1].waits` is present, expected absent from a workcell-plan/1 file (it is a v2 field)"
    );
}

/// Waits are the repeated rows before an arm's last move; the hold at the goal after it is not
/// a wait. Rows written by hand: move, hold 2, move, hold 1, move, hold at the goal 2.
#[test]
fn waits_are_the_repeats_before_the_last_move() {
    let r = |x: f64| vec![x, 0.0];
    let rows = vec![
        r(0.0),
        r(1.0),
        r(1.0),
        r(1.0),
        r(2.0),
        r(2.0),
        r(3.0),
        r(3.0),
        r(3.0),
    ];
    let (moving, waits) = motion_of_rows(&rows);
    assert_eq!(moving, 3);
    assert_eq!(
        waits,
        vec![
            PlanWait { tick: 1, ticks: 2 },
            PlanWait { tick: 4, ticks: 1 }
        ]
    );
    // An arm that never moves never waits.
    assert_eq!(motion_of_rows(&[r(0.0), r(0.0)]), (0, vec![]));
}

/// A v2 file whose recorded waits, moving ticks or makespan disagree with its rows is refused,
/// naming the field and what the rows say.
#[test]
fn v2_timing_fields_must_match_the_rows() {
    let scene = toy_scene();
    let mut file = toy_file(&scene);
    assert_eq!(file.arms[0].moving_ticks, Some(3));
    assert_eq!(file.arms[1].moving_ticks, Some(0));
    file.arms[0].waits = Some(vec![PlanWait { tick: 1, ticks: 1 }]);
    assert_eq!(
        refused(file),
        "plan field `arms[0].waits` is [{tick 1, ticks 1}], but the scene has [] (the repeated rows before the last move)"
    );
    let mut file = toy_file(&scene);
    file.arms[0].moving_ticks = Some(2);
    assert!(refused(file).contains("`arms[0].moving_ticks` is 2"));
    let mut file = toy_file(&scene);
    file.makespan_ticks = Some(4);
    assert!(refused(file).contains("`makespan_ticks` is 4"));
    let mut file = toy_file(&scene);
    file.makespan_s = Some(f64::NAN);
    assert!(refused(file).contains("`makespan_s`"));
    let mut file = toy_file(&scene);
    file.strategy = None;
    assert!(refused(file).contains("`strategy` is missing"));
}

/// The digest is SHA-256: the well-known digest of "abc".
#[test]
fn sha256_hex_is_sha256() {
    assert_eq!(
        sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
}

/// The shipped scene's golden plan (what `run` writes, 168 ticks of real f64 joint values)
/// decodes against its scene and encodes back to exactly the same bytes: `serde_json` parses
/// with `float_roundtrip`, so every decimal comes back as the f64 that was written (without it,
/// 121 of the file's 1 472 decimals came back one ulp off).
#[test]
fn the_golden_plan_decodes_and_encodes_to_the_same_bytes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = Scene::load(&root.join("scenes/paper_workcell.toml")).expect("paper scene");
    let bytes =
        std::fs::read(root.join("tests/golden/paper_workcell.plan.json")).expect("golden plan");
    let plan = Plan::decode(&bytes, &scene).expect("the golden plan is valid");
    assert_eq!(plan.ticks(), 168);
    let again = plan.to_json_bytes().expect("encodes");
    let (want, got) = (
        String::from_utf8_lossy(&bytes),
        String::from_utf8_lossy(&again),
    );
    for (n, (w, g)) in want.lines().zip(got.lines()).enumerate() {
        assert_eq!(w, g, "line {} came back different", n + 1);
    }
    assert!(bytes == again, "the plan does not round-trip byte for byte");
}
