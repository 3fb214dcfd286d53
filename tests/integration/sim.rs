//! Simulation co-verification (`workcell verify`): the planned paper plan passes; the paper's
//! uncoordinated step-1 paths fail with an arm–arm contact at the right time between the right
//! links; a hand-made pass too close to an obstacle fails on clearance; plans for another scene or
//! with a joint outside its limits are rejected (exit 1); the report is deterministic; and the
//! contact data Rapier hands back describe the poses before the step (the one-step lag the
//! replay accounts for).

use std::path::PathBuf;
use std::sync::OnceLock;

use workcell::collision::PosedArm;
use workcell::coordination::{Algorithm, ArmPath, Options, Outcome, coordinate};
use workcell::cspace::{BuildOptions, CSpace};
use workcell::geometry::{Ssv, distance_ssv_ssv};
use workcell::plan::{Plan, PlanConflict, PlanFile};
use workcell::scene::Scene;
use workcell::sim::{self, Drive, FirstFailure, PairClass, ReplayOptions, SimWorld};

use crate::cli::{base_scene, repo, scratch_file, workcell};

/// `file` checked against `scene` (the replay takes only checked plans).
fn checked(scene: &Scene, file: &PlanFile) -> Plan {
    Plan::from_file(file.clone(), scene).expect("the plan is valid for its scene")
}

pub(crate) struct Paper {
    scene: Scene,
    initial: Vec<ArmPath>,
    planned: PlanFile,
    pub(crate) step1: PlanFile,
    conflicts: Vec<PlanConflict>,
}

/// The paper scene planned once (LPA*) for every test here.
pub(crate) fn paper() -> &'static Paper {
    static PAPER: OnceLock<Paper> = OnceLock::new();
    PAPER.get_or_init(|| {
        let scene = Scene::load(&repo("scenes/paper_workcell.toml")).expect("paper scene loads");
        let cspaces: Vec<CSpace> = (0..scene.arms.len())
            .map(|i| {
                CSpace::build(
                    &scene,
                    i,
                    &BuildOptions {
                        threads: 2,
                        ..BuildOptions::default()
                    },
                )
                .expect("C-space builds")
            })
            .collect();
        let report = coordinate(&scene, &cspaces, Algorithm::LpaStar, &Options::default());
        let Outcome::Planned {
            initial,
            paths,
            initial_conflicts,
            rounds,
        } = report.outcome
        else {
            panic!("the paper scene plans");
        };
        let planned = PlanFile::build(
            &scene,
            "lpastar",
            &paths,
            &report.stats,
            rounds,
            &initial_conflicts,
        );
        let step1 = PlanFile::build(
            &scene,
            "lpastar",
            &initial,
            &report.stats,
            0,
            &initial_conflicts,
        );
        let conflicts = planned.statistics.initial_conflicts.clone();
        Paper {
            scene,
            initial,
            planned,
            step1,
            conflicts,
        }
    })
}

pub(crate) fn write_plan(test: &str, plan: &PlanFile) -> PathBuf {
    let text = serde_json::to_string_pretty(plan).expect("plan serialises");
    scratch_file(test, "plan.json", &text)
}

fn at(p: &ArmPath, t: usize) -> &[f64] {
    &p.configurations[t.min(p.configurations.len() - 1)]
}

/// Exact arm–arm distance of the step-1 paths at (fractional) tick `s`, and all shape pairs.
fn arm_arm(scene: &Scene, paths: &[ArmPath], s: f64) -> Vec<(String, String, f64)> {
    let k = s.floor() as usize;
    let f = s - k as f64;
    let posed: Vec<PosedArm> = scene
        .arms
        .iter()
        .zip(paths)
        .map(|(arm, p)| {
            let q = workcell::robot::motion::lerp(at(p, k), at(p, k + 1), f);
            PosedArm::new(arm, &q).expect("poses")
        })
        .collect();
    let name = |a: usize, i: usize| {
        format!(
            "{}/{}",
            scene.arms[a].name, scene.arms[a].robot.shapes[i].name
        )
    };
    let mut out = Vec::new();
    for (i, x) in posed[0].ssvs.iter().enumerate() {
        for (j, y) in posed[1].ssvs.iter().enumerate() {
            out.push((name(0, i), name(1, j), distance_ssv_ssv(x, y).distance));
        }
    }
    out
}

#[test]
fn planned_paper_plan_passes_with_exact_kinematic_replay() {
    let p = paper();
    let report = sim::replay(
        &p.scene,
        &checked(&p.scene, &p.planned),
        &ReplayOptions::default(),
    )
    .expect("replays");
    assert!(report.passed(), "{:?}", report.summary.first_failure);
    assert!(report.summary.contacts.is_empty());
    assert!(
        report.summary.max_pose_residual_m < 1e-9,
        "{}",
        report.summary.max_pose_residual_m
    );
    assert!(report.summary.max_clearance_residual_m < 1e-9);
    let min = report
        .summary
        .min_clearance
        .as_ref()
        .expect("has clearances");
    assert!(min.clearance.distance_m >= p.scene.safety_margin_m);

    let plan = write_plan("sim_planned_passes", &p.planned);
    let run = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(
        run.code, 0,
        "stdout:\n{}\nstderr:\n{}",
        run.stdout, run.stderr
    );
    assert!(run.stdout.contains("verdict: PASS"), "{}", run.stdout);
    assert!(run.stdout.contains("R1:") && run.stdout.contains("R2:"));
}

/// The paper's premise, now in physics: the independent step-1 paths collide. Rapier's first
/// arm–arm contact must come between the last tick where the exact SSV distance is positive
/// and the first where it is not, between shapes that really overlap there.
#[test]
fn step1_paths_fail_with_an_arm_arm_contact_at_the_right_time_and_links() {
    let p = paper();
    let first_overlap = (0..p.step1.ticks)
        .find(|&t| {
            arm_arm(&p.scene, &p.initial, t as f64)
                .iter()
                .any(|x| x.2 <= 0.0)
        })
        .expect("the step-1 paths overlap at some tick");
    // The planner's first conflict (below the margin) comes no later.
    let first_conflict = p.conflicts.first().expect("step-1 conflicts").tick;
    assert!(first_conflict <= first_overlap);

    let options = ReplayOptions {
        min_clearance_m: Some(0.0),
        ..ReplayOptions::default()
    };
    let report = sim::replay(&p.scene, &checked(&p.scene, &p.step1), &options).expect("replays");
    assert!(!report.passed());
    let contact = report
        .summary
        .contacts
        .first()
        .expect("Rapier reports a contact");
    assert_eq!(contact.class, PairClass::ArmArm, "{contact:?}");
    assert!(
        contact.tick > first_overlap as f64 - 1.0 && contact.tick <= first_overlap as f64 + 1.0,
        "first contact at tick {} but the SSVs first overlap at tick {first_overlap}",
        contact.tick
    );
    let pairs = arm_arm(&p.scene, &p.initial, contact.tick);
    let (a, b) = if contact.a.starts_with("R1/") {
        (&contact.a, &contact.b)
    } else {
        (&contact.b, &contact.a)
    };
    let d = pairs
        .iter()
        .find(|x| &x.0 == a && &x.1 == b)
        .expect("named shapes exist")
        .2;
    assert!(d <= 1e-3, "{a} and {b} are {d} m apart at the contact");

    // At the process boundary: exit 4, the contact named with time and links.
    let plan = write_plan("sim_step1_fails", &p.step1);
    let run = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        plan.to_str().unwrap(),
        "--min-clearance-mm",
        "0",
    ]);
    assert_eq!(
        run.code, 4,
        "stdout:\n{}\nstderr:\n{}",
        run.stdout, run.stderr
    );
    let verdict = run.stdout.lines().last().unwrap_or_default();
    assert!(
        verdict.contains("FAIL") && verdict.contains("contact"),
        "{verdict}"
    );
    assert!(
        verdict.contains(&contact.link_a) && verdict.contains(&contact.link_b),
        "{verdict}"
    );

    // With the scene's margin the first violation is the clearance, at the planner's first
    // conflicting tick (times tick duration on the plan's clock).
    let report = sim::replay(
        &p.scene,
        &checked(&p.scene, &p.step1),
        &ReplayOptions::default(),
    )
    .expect("replays");
    let Some(FirstFailure::Clearance { at, .. }) = &report.summary.first_failure else {
        panic!(
            "expected a clearance failure, got {:?}",
            report.summary.first_failure
        );
    };
    assert_eq!(at.clearance.class, PairClass::ArmArm);
    assert!(
        at.tick > first_conflict as f64 - 1.0 && at.tick <= first_conflict as f64,
        "first violation at tick {} vs the planner's first conflict at tick {first_conflict}",
        at.tick
    );
}

/// A one-arm scene whose ball sits `gap_m` beyond the tool ball at the goal.
fn obstacle_scene(test: &str, gap_m: f64) -> (PathBuf, Scene) {
    let text = base_scene();
    let path = scratch_file(test, "probe.toml", &text);
    let probe = Scene::load(&path).expect("base scene loads");
    let arm = &probe.arms[0];
    let posed = PosedArm::new(arm, &arm.goal_rad).expect("poses");
    let flange = posed.kin.world_from_flange.translation.vector;
    let (k, tool) = arm
        .robot
        .shapes
        .iter()
        .enumerate()
        .find(|(_, s)| s.name.contains("tool"))
        .expect("a tool shape");
    let Ssv::Point(ball) = posed.ssvs[k] else {
        panic!("the tool shape {} is a ball", tool.name);
    };
    let out = (ball.center.coords - flange).normalize();
    let radius = 0.1;
    let c = ball.center.coords + out * (ball.radius + radius + gap_m);
    let text = text.replace(
        "center_mm = [-1500.0, 0.0, 500.0]",
        &format!("center_mm = [{}, {}, {}]", c.x * 1e3, c.y * 1e3, c.z * 1e3),
    );
    let path = scratch_file(test, "scene.toml", &text);
    let scene = Scene::load(&path).expect("obstacle scene loads");
    (path, scene)
}

/// Start to goal on a straight joint-space line, at most 1° per joint and tick (what a plan
/// may declare; see `validate_plan`).
fn straight_plan(scene: &Scene) -> PlanFile {
    let paths: Vec<ArmPath> = scene
        .arms
        .iter()
        .map(|a| {
            let steps = a
                .start_rad
                .iter()
                .zip(&a.goal_rad)
                .map(|(x, y)| ((y - x).abs() / 1f64.to_radians()).ceil() as usize)
                .max()
                .unwrap_or(0)
                .max(1);
            ArmPath {
                nodes: (0..=steps as u32).collect(),
                configurations: (0..=steps)
                    .map(|k| {
                        workcell::robot::motion::lerp(
                            &a.start_rad,
                            &a.goal_rad,
                            k as f64 / steps as f64,
                        )
                    })
                    .collect(),
            }
        })
        .collect();
    let stats = vec![Default::default(); scene.arms.len()];
    PlanFile::build(scene, "hand", &paths, &stats, 0, &[])
}

#[test]
fn passing_an_obstacle_closer_than_the_margin_fails_on_clearance() {
    let (path, scene) = obstacle_scene("sim_obstacle_close", 0.010);
    let plan = straight_plan(&scene);
    let report =
        sim::replay(&scene, &checked(&scene, &plan), &ReplayOptions::default()).expect("replays");
    assert!(
        report.summary.contacts.is_empty(),
        "10 mm away is no contact"
    );
    let Some(FirstFailure::Clearance { at, required_m }) = &report.summary.first_failure else {
        panic!(
            "expected a clearance failure, got {:?}",
            report.summary.first_failure
        );
    };
    assert_eq!(at.clearance.class, PairClass::ArmObstacle);
    assert_eq!(&*at.clearance.b, "ball");
    assert!(*required_m == scene.safety_margin_m);
    let min = &report.summary.arms[0]
        .min_obstacle
        .as_ref()
        .expect("obstacle clearance")
        .clearance;
    assert!((min.distance_m - 0.010).abs() < 1e-6, "{}", min.distance_m);

    let plan_path = write_plan("sim_obstacle_close", &plan);
    let run = workcell(&[
        "verify",
        path.to_str().unwrap(),
        "--plan",
        plan_path.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 4, "{}\n{}", run.stdout, run.stderr);
    assert!(run.stdout.contains("ball"), "{}", run.stdout);
    // The override accepts it.
    let run = workcell(&[
        "verify",
        path.to_str().unwrap(),
        "--plan",
        plan_path.to_str().unwrap(),
        "--min-clearance-mm",
        "5",
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
}

#[test]
fn a_plan_for_another_scene_is_rejected_naming_the_hash() {
    let p = paper();
    let plan = write_plan("sim_hash_mismatch", &p.planned);
    let other = scratch_file("sim_hash_mismatch", "other.toml", &base_scene());
    let run = workcell(&[
        "verify",
        other.to_str().unwrap(),
        "--plan",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(run.stderr.contains("scene.sha256"), "{}", run.stderr);
}

/// `verify` used to pass plans that stop halfway or have a single tick: nothing checked that an
/// arm ends at the scene's goal, nor that consecutive ticks are as close as the plan declares.
#[test]
fn plans_that_do_not_do_what_they_claim_are_rejected() {
    let p = paper();
    let verify = |test: &str, plan: &PlanFile| {
        let path = write_plan(test, plan);
        workcell(&[
            "verify",
            "scenes/paper_workcell.toml",
            "--plan",
            path.to_str().unwrap(),
        ])
    };
    // Stops halfway: the last tick is not the goal.
    let mut half = p.planned.clone();
    half.ticks = 60;
    for a in &mut half.arms {
        a.joints_rad.truncate(60);
    }
    let run = verify("sim_claim_half", &half);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stderr.contains("arms[0].joints_rad[59]")
            && run.stderr.contains("goal")
            && run.stderr.contains("arm `R1`"),
        "{}",
        run.stderr
    );
    // A single tick: start only.
    let mut one = p.planned.clone();
    one.ticks = 1;
    for a in &mut one.arms {
        a.joints_rad.truncate(1);
    }
    let run = verify("sim_claim_one", &one);
    assert_eq!(run.code, 1, "{}", run.stdout);
    assert!(run.stderr.contains("joints_rad[0]"), "{}", run.stderr);
    // Not starting at the start (joint a2 of R2 one degree off at tick 0).
    let mut moved = p.planned.clone();
    moved.arms[1].joints_rad[0][1] += 1f64.to_radians();
    let run = verify("sim_claim_start", &moved);
    assert_eq!(run.code, 1, "{}", run.stdout);
    assert!(
        run.stderr.contains("arms[1].joints_rad[0][1]") && run.stderr.contains("start"),
        "{}",
        run.stderr
    );
    // A tick dropped from the middle: R1 jumps two lattice steps at once.
    let mut jump = p.planned.clone();
    jump.ticks -= 1;
    for a in &mut jump.arms {
        a.joints_rad.remove(30);
    }
    let run = verify("sim_claim_jump", &jump);
    assert_eq!(run.code, 1, "{}", run.stdout);
    assert!(
        run.stderr.contains("from tick 29") && run.stderr.contains("per tick"),
        "{}",
        run.stderr
    );
    // The untouched plan passes.
    let run = verify("sim_claim_ok", &p.planned);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
}

#[test]
fn a_joint_outside_its_limits_is_rejected_naming_the_field() {
    let p = paper();
    let mut plan = p.planned.clone();
    plan.arms[1].joints_rad[3][0] = 4.0;
    let path = write_plan("sim_joint_limits", &plan);
    let run = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        path.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stderr.contains("arms[1].joints_rad[3][0]"),
        "{}",
        run.stderr
    );

    let mut plan = p.planned.clone();
    plan.arms[0].name = "R9".into();
    let path = write_plan("sim_arm_name", &plan);
    let run = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        path.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("arms[0].name"), "{}", run.stderr);
}

#[test]
fn same_scene_and_plan_give_a_byte_identical_report_and_summary() {
    let p = paper();
    let plan = write_plan("sim_determinism", &p.step1);
    let dir = plan.parent().expect("scratch dir").to_path_buf();
    let mut outputs = Vec::new();
    // The same command line twice (the trace's metadata records it), reading and removing the
    // outputs in between.
    for _ in 0..2 {
        let report = dir.join("report.json");
        let mcap = dir.join("trace.mcap");
        let plot = dir.join("plot.svg");
        let run = workcell(&[
            "verify",
            "scenes/paper_workcell.toml",
            "--plan",
            plan.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            "--mcap",
            mcap.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
        ]);
        assert_eq!(run.code, 4);
        outputs.push((
            run.stdout,
            std::fs::read(&report).expect("report written"),
            std::fs::read(&mcap).expect("mcap written"),
            std::fs::read(&plot).expect("plot written"),
        ));
        for f in [&report, &mcap, &plot] {
            std::fs::remove_file(f).expect("output removed");
        }
    }
    assert!(
        outputs[0] == outputs[1],
        "summary, report, MCAP or plot differ between runs"
    );
    let svg = String::from_utf8_lossy(&outputs[0].3);
    assert!(svg.starts_with("<svg"), "the plot is an SVG image");
    // arm-arm, each arm to obstacles, each arm's self pairs, named in the legend.
    for name in [
        "arm-arm (closest pair)",
        "R1 to obstacles",
        "R2 to obstacles",
        "R1 self",
        "R2 self",
    ] {
        assert!(svg.contains(&format!("{name}\n")), "legend names {name}");
    }
    assert!(svg.contains("required 20.000 mm"));
    assert!(svg.contains("FAIL: first failure at"), "{svg:.600}");
    let json: serde_json::Value = serde_json::from_slice(&outputs[0].1).expect("report is json");
    assert_eq!(json["passed"], false);
    assert_eq!(json["first_failure"]["kind"], "clearance");
}

/// Guards the stepping order in `replay`: after `step()`, Rapier's contacts describe the poses
/// *before* the step. An arm jumped into an obstacle in one step reports the contact only on
/// the following step.
#[test]
fn rapier_contacts_lag_one_step_behind_the_bodies() {
    let (_, scene) = obstacle_scene("sim_lag", -0.02);
    let arm = &scene.arms[0];
    let dt = 1.0 / 240.0;
    let mut world = SimWorld::new(
        &scene,
        std::slice::from_ref(&arm.start_rad),
        Drive::Kinematic,
        dt,
    )
    .expect("world");
    world.step(dt);
    assert!(world.touching_contacts().is_empty(), "start is clear");
    let v: Vec<f64> = arm
        .goal_rad
        .iter()
        .zip(&arm.start_rad)
        .map(|(g, s)| (g - s) / dt)
        .collect();
    world.set_joint_velocities(0, &v);
    world.step(dt);
    let q = world.joint_positions(0);
    for (x, y) in q.iter().zip(&arm.goal_rad) {
        assert!((x - y).abs() < 1e-12, "kinematic joints land on the target");
    }
    assert!(
        world.touching_contacts().is_empty(),
        "contacts still describe the start"
    );
    world.set_joint_velocities(0, &vec![0.0; arm.robot.dof()]);
    world.step(dt);
    let contacts = world.touching_contacts();
    assert_eq!(contacts.len(), 1, "{contacts:?}");
    assert!((contacts[0].depth_m - 0.02).abs() < 1e-3, "{contacts:?}");
}

/// Servo mode: dynamic arms under gravity with position motors limited to the robot file's
/// efforts. The paper plan is still clear on the reached poses and tracks within the stated
/// tolerance (10 mrad, 10 mm); the step-1 paths still collide.
#[test]
fn servo_replay_tracks_the_paper_plan_and_still_catches_step1() {
    let p = paper();
    let options = ReplayOptions {
        mode: sim::Mode::Servo,
        ..ReplayOptions::default()
    };
    let report = sim::replay(&p.scene, &checked(&p.scene, &p.planned), &options).expect("replays");
    assert!(report.passed(), "{:?}", report.summary.first_failure);
    for arm in &report.summary.arms {
        assert!(arm.max_joint_error_rad > 0.0, "servo is not exact");
        assert!(arm.max_joint_error_rad <= options.tracking_tolerance.0);
        assert!(arm.max_tool_error_m <= options.tracking_tolerance.1);
    }
    let report = sim::replay(&p.scene, &checked(&p.scene, &p.step1), &options).expect("replays");
    assert!(
        report
            .summary
            .contacts
            .iter()
            .any(|c| c.class == PairClass::ArmArm)
    );

    let plan = write_plan("sim_servo", &p.planned);
    let run = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        plan.to_str().unwrap(),
        "--mode",
        "servo",
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout.contains("tracking: max joint error"),
        "{}",
        run.stdout
    );
}

/// `--mcap`, `--junit` and `--report` at the process boundary; the trace read back with the
/// `mcap` crate and `prost`: one scene update at t = 0 naming every link shape and obstacle,
/// then one `nearest` update per judged sample, link frames covering every link, one
/// clearance message per sample and class, contacts for the step-1 plan.
#[test]
fn mcap_trace_junit_and_report_read_back() {
    use prost::Message as _;
    let p = paper();
    let plan = write_plan("sim_mcap", &p.step1);
    let dir = plan.parent().expect("scratch dir").to_path_buf();
    let (mcap, junit, report) = (dir.join("t.mcap"), dir.join("t.xml"), dir.join("t.json"));
    let run = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        plan.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
        "--junit",
        junit.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 4, "{}\n{}", run.stdout, run.stderr);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("json");
    let samples = json["samples"].as_u64().expect("samples") as usize;

    let bytes = std::fs::read(&mcap).expect("mcap written");
    let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
    let mut first_tf = None;
    let mut first_scene = None;
    for message in mcap::MessageStream::new(&bytes).expect("mcap parses") {
        let message = message.expect("message reads");
        let topic = message.channel.topic.clone();
        if topic == "/tf" && first_tf.is_none() {
            first_tf =
                Some(foxglove::messages::FrameTransforms::decode(&message.data[..]).expect("tf"));
        }
        if topic == "/contacts" {
            let log = foxglove::messages::Log::decode(&message.data[..]).expect("log");
            assert_eq!((log.name.as_str(), log.level), ("workcell.contact", 4));
            assert!(
                log.message.contains(" ↔ ") && log.message.contains("mm"),
                "{}",
                log.message
            );
            let t = log.timestamp.expect("stamped");
            assert_eq!(
                u64::from(t.sec()) * 1_000_000_000 + u64::from(t.nsec()),
                message.log_time
            );
        }
        if topic == "/scene" && first_scene.is_none() {
            first_scene =
                Some(foxglove::messages::SceneUpdate::decode(&message.data[..]).expect("scene"));
        }
        *counts.entry(topic).or_default() += 1;
    }
    assert_eq!(counts.get("/scene"), Some(&(samples + 1)));
    for class in [
        "R1-R2",
        "R1-obstacles",
        "R1-self",
        "R2-obstacles",
        "R2-self",
    ] {
        assert_eq!(
            counts.get(&format!("/clearance/{class}")),
            Some(&samples),
            "{class}"
        );
    }
    assert_eq!(
        counts.get("/contacts").copied().unwrap_or(0),
        json["contacts"].as_array().expect("contacts").len(),
        "one log entry per contact event"
    );
    assert!(counts.contains_key("/contacts"), "step 1 touches");
    let links: usize = p.scene.arms.iter().map(|a| a.robot.dof() + 1).sum();
    assert_eq!(first_tf.expect("a transform").transforms.len(), links);
    let shapes: usize = p.scene.arms.iter().map(|a| a.robot.shapes.len()).sum();
    let entities = first_scene.expect("scene").entities.len();
    assert_eq!(entities, shapes + p.scene.obstacles.len());

    let xml = std::fs::read_to_string(&junit).expect("junit written");
    assert!(xml.contains(r#"tests="3" failures="2""#), "{xml}");
    assert!(
        xml.contains(r#"name="rapier_contacts">"#) && xml.contains("<failure"),
        "{xml}"
    );
}

/// The MCAP metadata record, read by hand from the MCAP byte layout (magic, then records of
/// opcode u8 + length u64 LE; Metadata = opcode 0x0C: name, then a map as a u32 byte length
/// of (u32-length key, u32-length value) pairs), not by the crate that wrote it.
fn mcap_metadata_by_hand(bytes: &[u8]) -> std::collections::BTreeMap<String, String> {
    const MAGIC: &[u8] = b"\x89MCAP0\r\n";
    assert!(bytes.starts_with(MAGIC), "not an MCAP file");
    let u32_at = |b: &[u8], i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap()) as usize;
    let string_at = |b: &[u8], i: usize| {
        let n = u32_at(b, i);
        (
            String::from_utf8(b[i + 4..i + 4 + n].to_vec()).unwrap(),
            i + 4 + n,
        )
    };
    let mut out = std::collections::BTreeMap::new();
    let mut i = MAGIC.len();
    while i + 9 <= bytes.len() - MAGIC.len() {
        let opcode = bytes[i];
        let len = u64::from_le_bytes(bytes[i + 1..i + 9].try_into().unwrap()) as usize;
        let body = &bytes[i + 9..i + 9 + len];
        if opcode == 0x0C {
            let (name, mut j) = string_at(body, 0);
            assert_eq!(name, "workcell");
            let end = j + 4 + u32_at(body, j);
            j += 4;
            while j < end {
                let (k, next) = string_at(body, j);
                let (v, next) = string_at(body, next);
                out.insert(k, v);
                j = next;
            }
        }
        i += 9 + len;
    }
    out
}

/// The trace carries the same certified and sampled figures and the same plan digest as the
/// report of the same command (read independently of the `mcap` crate).
#[test]
fn mcap_metadata_matches_the_report() {
    let p = paper();
    let plan = write_plan("sim_mcap_metadata", &p.planned);
    let dir = plan.parent().expect("scratch dir").to_path_buf();
    let (mcap, report) = (dir.join("m.mcap"), dir.join("m.json"));
    let run = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        plan.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("json");
    let meta = mcap_metadata_by_hand(&std::fs::read(&mcap).expect("mcap"));
    let number = |k: &str| -> f64 {
        meta[k]
            .parse()
            .unwrap_or_else(|_| panic!("{k}: {}", meta[k]))
    };
    assert_eq!(
        meta["plan_sha256"],
        json["plan"]["sha256"].as_str().expect("sha")
    );
    assert_eq!(meta["passed"], "true");
    assert_eq!(
        number("certified_min_m"),
        json["certified_min"]["lower_bound_m"]
            .as_f64()
            .expect("bound")
    );
    assert_eq!(
        number("sampled_min_m"),
        json["min_clearance"]["distance_m"]
            .as_f64()
            .expect("sampled")
    );
    assert_eq!(
        number("R1.arm.certified_min_m"),
        json["arms"][0]["certified_arm"]["lower_bound_m"]
            .as_f64()
            .expect("R1 arm")
    );
    assert!(number("certified_min_m") >= number("required_clearance_m"));
    assert!(run.stdout.contains(&format!(
        "certified min clearance {:.3} mm",
        number("certified_min_m") * 1e3
    )));
}

/// `workcell run`: plans the paper scene with LPA*, writes the plan where asked and verifies it.
#[test]
fn run_plans_and_verifies_the_paper_scene() {
    let out = scratch_file("sim_run", "placeholder", "").with_file_name("plan.json");
    let run = workcell(&["run", "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(out.exists(), "the plan is written");
    assert!(
        out.with_extension("mcap").exists(),
        "run writes the MCAP trace next to the plan by default"
    );
    assert!(
        run.stdout
            .lines()
            .last()
            .unwrap_or_default()
            .starts_with("verdict: PASS"),
        "{}",
        run.stdout
    );
}
