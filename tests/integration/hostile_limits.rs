//! Issue 7, section 2: models and scenes that must be refused, and bounded work, at the process
//! boundary. Each case runs the real binary under a 20 s timeout (a hang fails the test), and
//! asserts the exit code, the message (<file:line:col>, field, value, what is allowed; or the
//! estimate, the limit and the flag), that no input changed and that no temporary file is left.
//! The robot files (1-DOF and 2-DOF, DH TOML and URDF) are written by the tests.
//!
//! The bugs: a 1-DOF robot with the default planning joints `[1, 2, 3]` panicked in `scene`;
//! `resolution_deg = 0.1` grew to 5.8 GB and aborted; `joints = [4, 5, 6]` aborted at 3.2 GB;
//! `verify --dt 1e-7` ran 42 M steps with no cap; `check` called a scene usable whose start its
//! C-space blocks (so `plan` could not start) and accepted six planning joints.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::process::{Run, snapshot, workcell_in as workcell};

/// A refusal must come before any real work: well under the timeout even on a loaded machine
/// (measured: 10 ms or less).
const FAST: Duration = Duration::from_secs(5);

const ONE_DOF_DH: &str = r#"name = "one"
base_link = "base"

[[joint]]
name = "j1"
link = "link1"
a_mm = 500.0
alpha_deg = 0.0
d_mm = 300.0
lower_deg = -90.0
upper_deg = 90.0
velocity_deg_s = 90.0
effort_nm = 100.0

[[shape]]
name = "arm"
link = "link1"
kind = "line"
from_mm = [0.0, 0.0, 300.0]
to_mm = [500.0, 0.0, 300.0]
radius_mm = 50.0
"#;

/// The same arm as [`ONE_DOF_DH`]: joint 1 about z at 300 mm height, a 500 mm capsule along x.
const ONE_DOF_URDF: &str = r#"<?xml version="1.0"?>
<robot name="one">
  <link name="base"/>
  <link name="link1">
    <collision name="arm">
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.05" length="0.5"/></geometry>
    </collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="1.5" effort="100"/>
  </joint>
</robot>
"#;

/// [`ONE_DOF_DH`] plus a second joint at the arm's tip with range `[lower2, upper2]` and a
/// 200 mm forearm (TOML appends the second `[[joint]]` after the first).
fn two_dof_dh(lower2: f64, upper2: f64) -> String {
    format!(
        r#"{ONE_DOF_DH}
[[joint]]
name = "j2"
link = "link2"
a_mm = 200.0
alpha_deg = 0.0
d_mm = 0.0
lower_deg = {lower2:?}
upper_deg = {upper2:?}
velocity_deg_s = 90.0
effort_nm = 50.0

[[shape]]
name = "forearm"
link = "link2"
kind = "line"
from_mm = [0.0, 0.0, 0.0]
to_mm = [200.0, 0.0, 0.0]
radius_mm = 30.0
"#
    )
}

/// A fresh directory `hostile_limits/<test>` with `robots/` (the shipped arms and the tiny
/// ones) and `scenes/`.
fn workdir(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("hostile_limits")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    let robots = dir.join("robots");
    std::fs::create_dir_all(&robots).expect("robots dir");
    std::fs::create_dir_all(dir.join("scenes")).expect("scenes dir");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    for name in ["kuka_kr.dh.toml", "kuka_kr.urdf"] {
        std::fs::copy(shipped.join(name), robots.join(name)).expect("copy robot");
    }
    std::fs::write(robots.join("one.dh.toml"), ONE_DOF_DH).expect("write robot");
    std::fs::write(robots.join("one.urdf"), ONE_DOF_URDF).expect("write robot");
    std::fs::write(robots.join("two.dh.toml"), two_dof_dh(0.0, 0.0)).expect("write robot");
    dir
}

fn paper_scene() -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml"),
    )
    .expect("paper scene")
}

/// A one-arm scene for `robot` (in `robots/`), with `extra` appended (obstacles, planning).
fn small_scene(robot: &str, start: &str, goal: &str, extra: &str) -> String {
    format!(
        "name = \"small\"\nsafety_margin_mm = 20.0\n\n[[arm]]\nname = \"A\"\nrobot = \"../robots/{robot}\"\nstart_deg = {start}\ngoal_deg = {goal}\n{extra}"
    )
}

fn write_scene(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join("scenes").join(name);
    std::fs::write(&path, text).expect("write scene");
    format!("scenes/{name}")
}

/// Runs `args` in `dir` and asserts: exit `code`, every needle in stderr, no panic, every file
/// that existed before is unchanged, no other file appeared except `allowed_new`, and (for a
/// refusal) that it came fast.
#[track_caller]
fn expect(dir: &Path, args: &[&str], code: i32, needles: &[&str], allowed_new: &[&str]) -> Run {
    let before = snapshot(dir);
    let run = workcell(dir, args);
    let shown = format!(
        "workcell {args:?}\nexit {:?}\nstdout:\n{}\nstderr:\n{}",
        run.code, run.stdout, run.stderr
    );
    assert_eq!(run.code, Some(code), "{shown}");
    assert!(!run.stderr.contains("panicked"), "{shown}");
    for n in needles {
        assert!(run.stderr.contains(n), "stderr lacks {n:?}: {shown}");
    }
    let after = snapshot(dir);
    for (path, hash) in &before {
        let now = after.iter().find(|(p, _)| p == path);
        assert_eq!(
            now.map(|(_, h)| h),
            Some(hash),
            "{path} changed or vanished: {shown}"
        );
    }
    for (path, _) in &after {
        let new = !before.iter().any(|(p, _)| p == path);
        assert!(
            !new || allowed_new.contains(&path.as_str()),
            "unexpected new file {path} (a temporary left behind?): {shown}"
        );
    }
    if code == 1 {
        assert!(
            run.elapsed < FAST,
            "refusal took {:?}: {shown}",
            run.elapsed
        );
    }
    run
}

/// The panic of the issue, for both robot formats: the inherited default joints `[1, 2, 3]`
/// are named with the arm's position and what is allowed, by `check` and by `plan`.
#[test]
fn one_dof_robot_with_default_planning_joints_is_refused() {
    let dir = workdir("one_dof_default_joints");
    for robot in ["one.dh.toml", "one.urdf"] {
        let scene = write_scene(&dir, "s.toml", &small_scene(robot, "[-30.0]", "[30.0]", ""));
        for command in ["check", "plan", "compare", "run"] {
            expect(
                &dir,
                &[command, &scene],
                1,
                &[
                    &format!("{scene}:4:1: `arm[0].planning.joints` = [1, 2, 3]"),
                    "joint 2 does not exist",
                    "from 1 to 1",
                    "[arm.planning]",
                ],
                &[],
            );
        }
    }
}

/// The same arms with their one joint planned work end to end: the refusal above is about the
/// joint numbers, not about 1-DOF robots.
#[test]
fn one_dof_robot_with_its_own_joint_plans_and_verifies() {
    let dir = workdir("one_dof_plans");
    for robot in ["one.dh.toml", "one.urdf"] {
        let extra = "\n[arm.planning]\njoints = [1]\n";
        let scene = write_scene(
            &dir,
            "s.toml",
            &small_scene(robot, "[-30.0]", "[30.0]", extra),
        );
        expect(&dir, &["check", &scene], 0, &[], &[]);
        let _ = std::fs::remove_file(dir.join("p.json"));
        expect(
            &dir,
            &["plan", &scene, "--out", "p.json"],
            0,
            &[],
            &["p.json"],
        );
        expect(&dir, &["verify", &scene, "--plan", "p.json"], 0, &[], &[]);
    }
}

/// Explicit joint lists: beyond the DOF, repeated, zero, more than the lattice's three axes.
#[test]
fn planning_joint_numbers_are_checked_against_the_robot_and_the_lattice() {
    let dir = workdir("planning_joint_numbers");
    let cases: [(&str, &str, &[&str]); 4] = [
        (
            "[1, 3]",
            "[0.0, 0.0]",
            &["`arm[0].planning.joints[1]` = 3", "from 1 to 2"],
        ),
        (
            "[1, 1]",
            "[0.0, 0.0]",
            &["`arm[0].planning.joints[1]` = 1", "distinct"],
        ),
        (
            "[0]",
            "[0.0, 0.0]",
            &["`arm[0].planning.joints[0]` = 0", "1-based"],
        ),
        (
            "[-1]",
            "[0.0, 0.0]",
            &["`arm[0].planning.joints[0]` = -1", "1-based"],
        ),
    ];
    for (joints, start, needles) in cases {
        let extra = format!("\n[arm.planning]\njoints = {joints}\n");
        let text = small_scene("two.dh.toml", start, "[30.0, 0.0]", &extra);
        let scene = write_scene(&dir, "s.toml", &text);
        let mut all = needles.to_vec();
        all.push(&scene);
        expect(&dir, &["check", &scene], 1, &all, &[]);
        expect(&dir, &["plan", &scene], 1, &all, &[]);
    }
    // Six planning joints: the lattice has three axes (the scene-wide table, line 15).
    let text = paper_scene().replace("joints = [1, 2, 3]", "joints = [1, 2, 3, 4, 5, 6]");
    let scene = write_scene(&dir, "six.toml", &text);
    for command in ["check", "plan"] {
        expect(
            &dir,
            &[command, &scene],
            1,
            &[
                &format!("{scene}:15:10: `planning.joints` = [1, 2, 3, 4, 5, 6]"),
                "at most 3",
            ],
            &[],
        );
    }
}

/// Per-joint vectors must have one value per joint of the arm's robot.
#[test]
fn joint_vector_lengths_are_checked_against_the_dof() {
    let dir = workdir("joint_vector_lengths");
    let extra = "\n[arm.planning]\njoints = [1]\n";
    let text = small_scene("two.dh.toml", "[0.0, 0.0, 0.0]", "[30.0, 0.0]", extra);
    let scene = write_scene(&dir, "s.toml", &text);
    expect(
        &dir,
        &["check", &scene],
        1,
        &["`arm[0].start_deg`", "3 values", "2 values"],
        &[],
    );
    let text = small_scene("one.urdf", "[0.0]", "[]", extra);
    let scene = write_scene(&dir, "g.toml", &text);
    expect(
        &dir,
        &["plan", &scene],
        1,
        &["`arm[0].goal_deg`", "0 values", "1 values"],
        &[],
    );
}

/// The issue's memory bombs: refused by every planning command and by `check`, with the
/// estimate, the limit and the flag, before any allocation (within milliseconds).
#[test]
fn oversized_lattices_are_refused_before_allocation() {
    let dir = workdir("oversized_lattices");
    let cases = [
        (
            "resolution_deg = 1.0",
            "resolution_deg = 0.1",
            "1 243 655 051 nodes",
        ),
        (
            "joints = [1, 2, 3]",
            "joints = [4, 5, 6]",
            "85 992 005 nodes",
        ),
        (
            "resolution_deg = 1.0",
            "resolution_deg = 1e-300",
            "more than 1e308 nodes (3.300e302 × 2.500e301 × 1.500e302 values",
        ),
    ];
    for (from, to, estimate) in cases {
        let scene = write_scene(&dir, "s.toml", &paper_scene().replace(from, to));
        for command in ["check", "plan", "compare", "run"] {
            expect(
                &dir,
                &[command, &scene],
                1,
                &[
                    estimate,
                    "the limit is 24 000 000 nodes per arm",
                    "--max-nodes",
                ],
                &[],
            );
        }
    }
    // Joint limits beyond ten turns (1e300 rad would be a lattice range beyond usize) stop at
    // the robot file, in both formats.
    let robot = ONE_DOF_DH.replace("lower_deg = -90.0", "lower_deg = -4000.0");
    std::fs::write(dir.join("robots/huge.dh.toml"), robot).expect("robot");
    let robot = ONE_DOF_URDF.replace("upper=\"1.5707963267948966\"", "upper=\"1e300\"");
    std::fs::write(dir.join("robots/huge.urdf"), robot).expect("robot");
    let extra = "\n[arm.planning]\njoints = [1]\n";
    for (robot, needle) in [
        ("huge.dh.toml", "`joint[0].lower_deg` = -4000"),
        ("huge.urdf", "upper` = 1e300"),
    ] {
        let scene = write_scene(
            &dir,
            "h.toml",
            &small_scene(robot, "[0.0]", "[10.0]", extra),
        );
        expect(
            &dir,
            &["plan", &scene],
            1,
            &[needle, "ten turns", robot],
            &[],
        );
    }
}

/// Joint 1 alone at 0.0001°: 3.3 M nodes fit the node limit, but start and goal are 1.2 M steps
/// apart, and planning that many ticks ran for over 100 s and 3.1 GB. Refused up front.
#[test]
fn plans_of_too_many_ticks_are_refused_before_planning() {
    let dir = workdir("too_many_ticks");
    let text = paper_scene()
        .replace("joints = [1, 2, 3]", "joints = [1]")
        .replace("resolution_deg = 1.0", "resolution_deg = 0.0001");
    let scene = write_scene(&dir, "s.toml", &text);
    for command in ["check", "plan", "run", "compare"] {
        expect(
            &dir,
            &[command, &scene],
            1,
            &[
                "1 200 000 lattice steps apart on joint 1",
                "the limit is 10 000 ticks",
            ],
            &[],
        );
    }
}

/// `--max-nodes` is the limit in both directions: the paper's 1 299 506 nodes per arm are
/// refused under a limit of 1 000 000 and accepted by default.
#[test]
fn max_nodes_flag_sets_the_limit() {
    let dir = workdir("max_nodes_flag");
    let scene = write_scene(&dir, "s.toml", &paper_scene());
    expect(
        &dir,
        &["check", &scene, "--max-nodes", "1000000"],
        1,
        &["1 299 506 nodes", "the limit is 1 000 000 nodes per arm"],
        &[],
    );
    expect(
        &dir,
        &["plan", &scene, "--max-nodes", "1000000"],
        1,
        &["1 299 506 nodes"],
        &[],
    );
    expect(&dir, &["check", &scene], 0, &[], &[]);
    // `check --json` still prints its one document, unusable, with the estimate as a problem.
    let run = expect(
        &dir,
        &["check", &scene, "--json", "--max-nodes", "1000000"],
        1,
        &[],
        &[],
    );
    let doc: serde_json::Value = serde_json::from_str(&run.stdout).expect("one JSON document");
    assert_eq!(doc["usable"], false);
    let problems = doc["problems"].as_array().expect("problems");
    assert_eq!(problems.len(), 2, "{problems:?}");
    assert!(
        problems[0]
            .as_str()
            .is_some_and(|p| p.contains("1 299 506 nodes"))
    );
    // Out-of-range flags are usage errors.
    for bad in [
        ["--max-nodes", "0"],
        ["--max-nodes", "5000000000"],
        ["--threads", "100000"],
        ["--max-rounds", "18446744073709551615"],
    ] {
        expect(&dir, &["plan", &scene, bad[0], bad[1]], 2, &[bad[0]], &[]);
    }
}

/// A start clear by the safety margin (22 mm > 20 mm) but not by the C-space's margin (the
/// margin plus half the motion bound of one lattice step): `plan` could not start from it, so
/// `check` must not call it usable. The same with a zero-range planning joint, whose only
/// lattice value is the start's. With the sphere 40 mm away both are usable.
#[test]
fn check_refuses_what_plan_refuses() {
    let dir = workdir("check_like_plan");
    // The sphere lies on the arm's line at -30°, `gap_mm` beyond the end cap of the outermost
    // shape (reach and radius in mm), at its height of 300 mm.
    let sphere = |reach: f64, radius: f64, gap_mm: f64| {
        let r = reach + radius + 50.0 + gap_mm;
        let (s, c) = (-30f64).to_radians().sin_cos();
        format!(
            "\n[[sphere]]\nname = \"ball\"\ncenter_mm = [{:.6}, {:.6}, 300.0]\nradius_mm = 50.0\n",
            r * c,
            r * s
        )
    };
    let arms = [
        (
            "one.dh.toml",
            "[-30.0]",
            "[30.0]",
            "joints = [1]",
            500.0,
            50.0,
            "`A/arm`",
        ),
        (
            "two.dh.toml",
            "[-30.0, 0.0]",
            "[30.0, 0.0]",
            "joints = [1, 2]",
            700.0,
            30.0,
            "`A/forearm`",
        ),
    ];
    for (robot, start, goal, joints, reach, radius, shape) in arms {
        let planning = format!("\n[arm.planning]\n{joints}\n");
        let near = small_scene(
            robot,
            start,
            goal,
            &(planning.clone() + &sphere(reach, radius, 22.0)),
        );
        let scene = write_scene(&dir, "near.toml", &near);
        let needles = [
            "arm `A` at its start: blocked in the arm's C-space",
            shape,
            "22.0 mm",
            "`ball`",
        ];
        expect(&dir, &["check", &scene], 1, &needles, &[]);
        expect(&dir, &["plan", &scene], 1, &needles, &[]);
        let far = small_scene(
            robot,
            start,
            goal,
            &(planning + &sphere(reach, radius, 40.0)),
        );
        let scene = write_scene(&dir, "far.toml", &far);
        expect(&dir, &["check", &scene], 0, &[], &[]);
    }
}

/// Numbers a scene cannot mean: `1e308` mm, NaN, infinity, angles of 1e300 degrees.
#[test]
fn huge_and_non_finite_numbers_are_refused_at_the_file() {
    let dir = workdir("huge_numbers");
    let cases = [
        (
            "center_mm = [950.0, 550.0, 550.0]",
            "center_mm = [1e308, 550.0, 550.0]",
            "`sphere[0].center_mm[0]` = 1e308",
        ),
        (
            "center_mm = [950.0, 550.0, 550.0]",
            "center_mm = [nan, 550.0, 550.0]",
            "`sphere[0].center_mm[0]` = NaN",
        ),
        (
            "radius_mm = 80.0",
            "radius_mm = inf",
            "`sphere[0].radius_mm` = inf",
        ),
        (
            "safety_margin_mm = 20.0",
            "safety_margin_mm = 1e300",
            "`safety_margin_mm`",
        ),
        (
            "base_rpy_deg = [0.0, 0.0, 180.0]",
            "base_rpy_deg = [0.0, 0.0, 1e300]",
            "`arm[1].base_rpy_deg[2]`",
        ),
    ];
    for (from, to, needle) in cases {
        let text = paper_scene().replace(from, to);
        assert_ne!(text, paper_scene(), "{from} not found");
        let scene = write_scene(&dir, "s.toml", &text);
        expect(
            &dir,
            &["check", &scene],
            1,
            &[needle, &format!("{scene}:")],
            &[],
        );
    }
}

/// The same at the robot file: a 1e308 mm link overflowed the kinematics to infinity, which
/// made `check` call the scene usable and `plan` search from a node blocked by an infinite
/// margin (exit 3).
#[test]
fn huge_robot_numbers_are_refused_at_the_robot_file() {
    let dir = workdir("huge_robot_numbers");
    let dh = ONE_DOF_DH.replace("a_mm = 500.0", "a_mm = 1e308");
    std::fs::write(dir.join("robots/big.dh.toml"), dh).expect("robot");
    let urdf = ONE_DOF_URDF.replace("xyz=\"0 0 0.3\"", "xyz=\"0 0 1e300\"");
    std::fs::write(dir.join("robots/big.urdf"), urdf).expect("robot");
    let extra = "\n[arm.planning]\njoints = [1]\n";
    for (robot, needle) in [
        ("big.dh.toml", "`joint[0].a_mm`"),
        ("big.urdf", "origin.xyz"),
    ] {
        let scene = write_scene(
            &dir,
            "s.toml",
            &small_scene(robot, "[0.0]", "[10.0]", extra),
        );
        for command in ["check", "plan"] {
            expect(
                &dir,
                &[command, &scene],
                1,
                &[needle, "within ±", robot],
                &[],
            );
        }
    }
}

/// Pair counts: at most 8 arms and 256 obstacles, named at the first one over the limit.
#[test]
fn arm_and_obstacle_counts_are_bounded() {
    let dir = workdir("pair_counts");
    let mut text = String::from("name = \"many\"\nsafety_margin_mm = 20.0\n");
    for i in 0..9 {
        text += &format!(
            "\n[[arm]]\nname = \"A{i}\"\nrobot = \"../robots/one.dh.toml\"\nbase_xyz_mm = [{}.0, 0.0, 0.0]\nstart_deg = [0.0]\ngoal_deg = [10.0]\n[arm.planning]\njoints = [1]\n",
            i * 3000
        );
    }
    let scene = write_scene(&dir, "arms.toml", &text);
    expect(
        &dir,
        &["check", &scene],
        1,
        &["`arm[8]`", "9 [[arm]] tables", "at most 8 arms"],
        &[],
    );
    let mut text = small_scene(
        "one.dh.toml",
        "[0.0]",
        "[10.0]",
        "\n[arm.planning]\njoints = [1]\n",
    );
    for i in 0..257 {
        text += &format!(
            "\n[[sphere]]\nname = \"s{i}\"\ncenter_mm = [{}.0, 5000.0, 0.0]\nradius_mm = 1.0\n",
            i * 10
        );
    }
    let scene = write_scene(&dir, "obstacles.toml", &text);
    expect(
        &dir,
        &["check", &scene],
        1,
        &["`sphere[256]`", "257 obstacles", "at most 256"],
        &[],
    );
}

/// The issue's replay without a cap: `--dt 1e-7` is refused with the estimate, the limit and
/// the flag; `--max-steps` sets the limit; the in-memory trace has its own limit, and a refused
/// `--mcap` leaves no file.
#[test]
fn replays_are_bounded_in_steps_and_trace_memory() {
    let dir = workdir("replay_bounds");
    let extra = "\n[arm.planning]\njoints = [1]\n";
    let scene = write_scene(
        &dir,
        "s.toml",
        &small_scene("one.dh.toml", "[-30.0]", "[30.0]", extra),
    );
    expect(
        &dir,
        &["plan", &scene, "--out", "p.json"],
        0,
        &[],
        &["p.json"],
    );
    expect(
        &dir,
        &["verify", &scene, "--plan", "p.json", "--dt", "1e-7"],
        1,
        &[
            "physics steps",
            "at a step of 1e-7 s",
            "the limit is 500 000 steps",
            "--max-steps",
        ],
        &[],
    );
    expect(
        &dir,
        &["verify", &scene, "--plan", "p.json", "--max-steps", "10"],
        1,
        &["the limit is 10 steps", "--max-steps"],
        &[],
    );
    expect(
        &dir,
        &[
            "verify",
            &scene,
            "--plan",
            "p.json",
            "--dt",
            "1e-5",
            "--mcap",
            "t.mcap",
            "--max-trace-mb",
            "1",
        ],
        1,
        &["MCAP trace", "the limit is 1 MB", "--max-trace-mb"],
        &[],
    );
    // `run` plans and then refuses the replay before it starts: no trace is left.
    expect(
        &dir,
        &["run", &scene, "--out", "r.json", "--dt", "1e-7"],
        1,
        &["the limit is 500 000 steps", "--max-steps"],
        &["r.json"],
    );
    // Within the limits the same plan passes and the trace is written.
    expect(
        &dir,
        &["verify", &scene, "--plan", "p.json", "--mcap", "t.mcap"],
        0,
        &[],
        &["t.mcap"],
    );
}
