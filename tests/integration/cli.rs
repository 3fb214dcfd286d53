//! The real binary at the process boundary: exit codes, messages on bad input (file, field,
//! line and column, value, what is allowed) and the JSON documents.

use std::path::{Path, PathBuf};
use std::process::Command;

pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

pub fn workcell(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_workcell"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the workcell binary runs");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

pub fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Writes `text` as `name` in a fresh directory of this test's own and returns its path.
pub fn scratch_file(test: &str, name: &str, text: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(test);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let path = dir.join(name);
    std::fs::write(&path, text).expect("scratch file");
    path
}

/// A valid one-arm scene; tests break one thing at a time with `str::replace`.
pub fn base_scene() -> String {
    let robot = repo("robots/kuka_kr.dh.toml");
    format!(
        r#"name = "t"
safety_margin_mm = 20.0

[[arm]]
name = "R1"
robot = "{}"
start_deg = [0.0, -40.0, -180.0, 0.0, -135.0, 0.0]
goal_deg = [60.0, -40.0, -180.0, 0.0, -135.0, 0.0]

[[sphere]]
name = "ball"
center_mm = [-1500.0, 0.0, 500.0]
radius_mm = 100.0
"#,
        robot.display()
    )
}

#[track_caller]
pub fn assert_bad_input(run: &Run, needles: &[&str]) {
    assert_eq!(
        run.code, 1,
        "expected exit 1\nstdout:\n{}\nstderr:\n{}",
        run.stdout, run.stderr
    );
    assert!(
        !run.stderr.contains("panicked"),
        "panicked:\n{}",
        run.stderr
    );
    for n in needles {
        assert!(
            run.stderr.contains(n),
            "stderr lacks {n:?}:\n{}",
            run.stderr
        );
    }
}

fn check_text(test: &str, text: &str) -> (Run, String) {
    let path = scratch_file(test, "scene.toml", text);
    let p = path.display().to_string();
    (workcell(&["check", &p]), p)
}

#[test]
fn base_scene_is_usable() {
    let (run, _) = check_text("base_scene_is_usable", &base_scene());
    assert_eq!(
        run.code, 0,
        "stdout:\n{}\nstderr:\n{}",
        run.stdout, run.stderr
    );
}

#[test]
fn missing_scene_file() {
    let run = workcell(&["check", "scenes/does_not_exist.toml"]);
    assert_bad_input(&run, &["cannot read", "scenes/does_not_exist.toml"]);
}

#[test]
fn malformed_toml_names_line_and_column() {
    let text = base_scene().replace("radius_mm = 100.0", "radius_mm = [100.0");
    let (run, p) = check_text("malformed_toml", &text);
    assert_bad_input(&run, &[&format!("{p}:13:")]);
}

#[test]
fn unknown_key_is_named_with_its_line() {
    let text = base_scene().replace("radius_mm = 100.0", "radius_mm = 100.0\ncolour = \"red\"");
    let (run, p) = check_text("unknown_key", &text);
    assert_bad_input(&run, &[&format!("{p}:14:1"), "colour"]);
}

#[test]
fn wrong_unit_in_key_name_is_rejected() {
    let text = base_scene().replace("radius_mm = 100.0", "radius_cm = 10.0");
    let (run, p) = check_text("wrong_unit", &text);
    assert_bad_input(&run, &[&format!("{p}:13:1"), "radius_cm", "radius_mm"]);
}

#[test]
fn wrong_type_is_rejected() {
    let text = base_scene().replace("radius_mm = 100.0", "radius_mm = \"big\"");
    let (run, p) = check_text("wrong_type", &text);
    assert_bad_input(&run, &[&format!("{p}:13:"), "string"]);
}

#[test]
fn joint_outside_limits_names_field_and_limits() {
    let text = base_scene().replace("start_deg = [0.0, -40.0,", "start_deg = [0.0, -20.0,");
    let (run, p) = check_text("joint_outside_limits", &text);
    assert_bad_input(
        &run,
        &[
            &format!("{p}:7:"),
            "arm[0].start_deg[1]",
            "-20",
            "-55",
            "-30",
        ],
    );
}

#[test]
fn start_off_the_planning_lattice_is_rejected() {
    let text = base_scene().replace("start_deg = [0.0, -40.0,", "start_deg = [0.0, -40.5,");
    let (run, p) = check_text("off_lattice", &text);
    assert_bad_input(
        &run,
        &[
            &format!("{p}:7:"),
            "arm[0].start_deg[1]",
            "-40.5",
            "lattice",
            "-41",
            "-40",
        ],
    );
}

#[test]
fn nan_is_rejected() {
    let text = base_scene().replace("radius_mm = 100.0", "radius_mm = nan");
    let (run, p) = check_text("nan", &text);
    assert_bad_input(
        &run,
        &[&format!("{p}:13:"), "sphere[0].radius_mm", "NaN", "finite"],
    );
}

#[test]
fn infinity_is_rejected() {
    let text = base_scene().replace("[-1500.0, 0.0, 500.0]", "[-1500.0, inf, 500.0]");
    let (run, p) = check_text("infinity", &text);
    assert_bad_input(
        &run,
        &[
            &format!("{p}:12:"),
            "sphere[0].center_mm[1]",
            "inf",
            "finite",
        ],
    );
}

#[test]
fn negative_radius_is_rejected() {
    let text = base_scene().replace("radius_mm = 100.0", "radius_mm = -5.0");
    let (run, p) = check_text("negative_radius", &text);
    assert_bad_input(
        &run,
        &[
            &format!("{p}:13:"),
            "sphere[0].radius_mm",
            "-5",
            "greater than 0",
        ],
    );
}

#[test]
fn zero_radius_is_rejected() {
    let text = base_scene().replace("radius_mm = 100.0", "radius_mm = 0.0");
    let (run, p) = check_text("zero_radius", &text);
    assert_bad_input(
        &run,
        &[&format!("{p}:13:"), "sphere[0].radius_mm", "greater than 0"],
    );
}

#[test]
fn zero_length_capsule_is_rejected() {
    let text = format!(
        "{}\n[[capsule]]\nname = \"rod\"\na_mm = [0.0, 2000.0, 0.0]\nb_mm = [0.0, 2000.0, 0.0]\nradius_mm = 10.0\n",
        base_scene()
    );
    let (run, p) = check_text("zero_length_capsule", &text);
    assert_bad_input(
        &run,
        &[
            &format!("{p}:18:"),
            "capsule[0].b_mm",
            "different from a_mm",
        ],
    );
}

#[test]
fn too_few_joint_values_for_the_robot() {
    let text = base_scene().replace(
        "goal_deg = [60.0, -40.0, -180.0, 0.0, -135.0, 0.0]",
        "goal_deg = [60.0, -40.0, -180.0, 0.0, -135.0]",
    );
    let (run, p) = check_text("too_few_joints", &text);
    assert_bad_input(
        &run,
        &[
            &format!("{p}:8:"),
            "arm[0].goal_deg",
            "5 values",
            "6 values",
        ],
    );
}

#[test]
fn too_many_joint_values_for_the_robot() {
    let text = base_scene().replace(
        "goal_deg = [60.0, -40.0, -180.0, 0.0, -135.0, 0.0]",
        "goal_deg = [60.0, -40.0, -180.0, 0.0, -135.0, 0.0, 0.0]",
    );
    let (run, p) = check_text("too_many_joints", &text);
    assert_bad_input(
        &run,
        &[
            &format!("{p}:8:"),
            "arm[0].goal_deg",
            "7 values",
            "6 values",
        ],
    );
}

#[test]
fn duplicate_names_are_rejected() {
    let text = base_scene().replace("name = \"ball\"", "name = \"R1\"");
    let (run, p) = check_text("duplicate_names", &text);
    assert_bad_input(
        &run,
        &[&format!("{p}:11:"), "sphere[0].name", "already used"],
    );
}

#[test]
fn missing_robot_file_names_the_arm_and_path() {
    let text = base_scene().replace("kuka_kr.dh.toml", "nope.dh.toml");
    let (run, _) = check_text("missing_robot", &text);
    assert_bad_input(&run, &["R1", "nope.dh.toml", "cannot read"]);
}

#[test]
fn start_in_collision_names_the_pair_and_distance() {
    // Put a ball on R1's flange at its start configuration.
    let base = base_scene();
    let (run0, _) = check_text("start_in_collision_probe", &base);
    assert_eq!(run0.code, 0, "{}", run0.stderr);
    let doc: serde_json::Value = serde_json::from_str(
        &workcell(&[
            "check",
            "--json",
            &scratch_file("start_in_collision_probe", "scene.toml", &base)
                .display()
                .to_string(),
        ])
        .stdout,
    )
    .expect("json");
    let flange = &doc["endpoints"][0]["pose"]["flange"]["translation_m"];
    let c: Vec<f64> = (0..3)
        .map(|k| flange[k].as_f64().expect("number") * 1e3)
        .collect();
    let text = base.replace(
        "[-1500.0, 0.0, 500.0]",
        &format!("[{:.3}, {:.3}, {:.3}]", c[0], c[1], c[2]),
    );
    let (run, _) = check_text("start_in_collision", &text);
    assert_bad_input(&run, &["R1", "start", "ball", "mm apart", "safety margin"]);
}

#[test]
fn usage_error_exits_2() {
    let run = workcell(&["check", "--no-such-flag"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
}

#[test]
fn inspect_rejects_wrong_joint_count_and_limits() {
    let robot = repo("robots/kuka_kr.dh.toml").display().to_string();
    let run = workcell(&["inspect", &robot, "--joints-deg", "0,-40,-120"]);
    assert_bad_input(&run, &["--joints-deg", "3 value(s)", "expected 6"]);
    let run = workcell(&["inspect", &robot, "--joints-deg", "0,-40,-300,0,-135,0"]);
    assert_bad_input(&run, &["--joints-deg", "-300", "limits"]);
    let run = workcell(&["inspect", &robot, "--joints-deg", "0,-40,abc,0,-135,0"]);
    assert_bad_input(&run, &["--joints-deg", "abc"]);
}

// ---------------------------------------------------------------------------------------------
// Bad robot files referenced by a scene, bad `inspect` arguments, and `check --json` on an
// unusable scene.

/// `base_scene()` with its robot replaced by `robot`.
fn scene_with_robot(robot: &Path) -> String {
    base_scene().replace(
        &repo("robots/kuka_kr.dh.toml").display().to_string(),
        &robot.display().to_string(),
    )
}

fn shipped(rel: &str) -> String {
    std::fs::read_to_string(repo(rel)).expect("shipped robot file")
}

/// 1-based line of the first line containing `needle` at or after line `from`.
fn line_of(text: &str, needle: &str, from: usize) -> usize {
    text.lines()
        .enumerate()
        .skip(from.saturating_sub(1))
        .find(|(_, l)| l.contains(needle))
        .map_or_else(|| panic!("{needle:?} not in the text"), |(i, _)| i + 1)
}

/// Replaces the only occurrence of `from` in `text`.
fn edit_once(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "{from:?} must occur once");
    text.replacen(from, to, 1)
}

#[test]
fn malformed_urdf_names_the_urdf_with_line_and_column() {
    // An unclosed <child> tag: the XML reader fails at the `</joint>` that closes a3.
    let text = edit_once(
        &shipped("robots/kuka_kr.urdf"),
        r#"<child link="link3"/>"#,
        r#"<child link="link3">"#,
    );
    let broken = line_of(&text, r#"<child link="link3">"#, 1);
    let line = line_of(&text, "</joint>", broken);
    let urdf = scratch_file("malformed_urdf", "bad.urdf", &text);
    let (run, scene) = check_text("malformed_urdf", &scene_with_robot(&urdf));
    assert_bad_input(
        &run,
        &[
            &scene,
            "R1",
            &format!("{}:{line}:", urdf.display()),
            "malformed xml",
        ],
    );
}

#[test]
fn urdf_joint_with_an_undefined_child_link_is_named() {
    let text = edit_once(
        &shipped("robots/kuka_kr.urdf"),
        r#"<child link="link3"/>"#,
        r#"<child link="link3_missing"/>"#,
    );
    let line = line_of(&text, r#"<joint name="a3""#, 1);
    let urdf = scratch_file("urdf_missing_link", "bad.urdf", &text);
    let (run, _) = check_text("urdf_missing_link", &scene_with_robot(&urdf));
    assert_bad_input(
        &run,
        &[
            &format!("{}:{line}:", urdf.display()),
            "joint `a3`",
            "child link `link3_missing`",
        ],
    );
}

/// Without joint a6 (and link6, the flange re-parented to link5) the URDF is a valid 5-joint
/// chain; the scene's 6 joint values are then the error, named by field and counts.
#[test]
fn urdf_with_a_joint_removed_makes_the_scene_joint_count_wrong() {
    let text = shipped("robots/kuka_kr.urdf");
    let cut = |text: &str, open: &str, close: &str| {
        let start = text.find(open).expect("element");
        let end = start + text[start..].find(close).expect("end") + close.len() + 1;
        format!("{}{}", &text[..start], &text[end..])
    };
    let text = cut(&text, r#"  <joint name="a6""#, "</joint>");
    let text = cut(&text, r#"  <link name="link6">"#, "</link>");
    let text = edit_once(
        &text,
        r#"<parent link="link6"/>"#,
        r#"<parent link="link5"/>"#,
    );
    let urdf = scratch_file("urdf_five_joints", "five.urdf", &text);
    let (run, scene) = check_text("urdf_five_joints", &scene_with_robot(&urdf));
    assert_bad_input(
        &run,
        &[
            &format!("{scene}:7:"),
            "arm[0].start_deg",
            "6 values",
            "5 values",
            &urdf.display().to_string(),
        ],
    );
}

#[test]
fn dh_file_with_a_negative_shape_radius_is_located() {
    let text = edit_once(
        &shipped("robots/kuka_kr.dh.toml"),
        "radius_mm = 110.0",
        "radius_mm = -110.0",
    );
    let line = line_of(&text, "radius_mm = -110.0", 1);
    let robot = scratch_file("dh_negative_radius", "bad.dh.toml", &text);
    let (run, _) = check_text("dh_negative_radius", &scene_with_robot(&robot));
    assert_bad_input(
        &run,
        &[
            &format!("{}:{line}:13", robot.display()),
            "shape[3].radius_mm",
            "-110",
            "> 0",
        ],
    );
}

#[test]
fn dh_file_with_lower_above_upper_is_located() {
    let text = edit_once(
        &shipped("robots/kuka_kr.dh.toml"),
        "lower_deg = -270.0",
        "lower_deg = 100.0",
    );
    let line = line_of(
        &text,
        "upper_deg = 90.0",
        line_of(&text, "lower_deg = 100.0", 1),
    );
    let robot = scratch_file("dh_lower_above_upper", "bad.dh.toml", &text);
    let (run, _) = check_text("dh_lower_above_upper", &scene_with_robot(&robot));
    assert_bad_input(
        &run,
        &[
            &format!("{}:{line}:", robot.display()),
            "joint[3].upper_deg",
            "90",
            "lower_deg = 100",
        ],
    );
}

#[test]
fn dh_file_with_an_unknown_key_is_located() {
    let text = edit_once(
        &shipped("robots/kuka_kr.dh.toml"),
        "d_mm = 540.0",
        "d_mm = 540.0\nlength_mm = 3.0",
    );
    let line = line_of(&text, "length_mm = 3.0", 1);
    let robot = scratch_file("dh_unknown_key", "bad.dh.toml", &text);
    let (run, _) = check_text("dh_unknown_key", &scene_with_robot(&robot));
    assert_bad_input(
        &run,
        &[
            &format!("{}:{line}:1", robot.display()),
            "length_mm",
            "d_mm",
        ],
    );
    // `inspect` of the same file reports the same position.
    let p = robot.display().to_string();
    let run = workcell(&["inspect", &p, "--joints-deg", "0,-40,-180,0,-135,0"]);
    assert_bad_input(&run, &[&format!("{p}:{line}:1"), "length_mm"]);
}

#[test]
fn inspect_of_a_missing_robot_file_names_it() {
    let run = workcell(&[
        "inspect",
        "robots/no_such_robot.dh.toml",
        "--joints-deg",
        "0,-40,-180,0,-135,0",
    ]);
    assert_bad_input(&run, &["cannot read", "robots/no_such_robot.dh.toml"]);
}

#[test]
fn inspect_rejects_nan_joint_values() {
    let robot = repo("robots/kuka_kr.dh.toml").display().to_string();
    for (arg, index) in [
        ("nan,-40,-180,0,-135,0", "value 1"),
        ("0,-40,-180,0,NaN,0", "value 5"),
    ] {
        let run = workcell(&["inspect", &robot, "--joints-deg", arg, "--json"]);
        assert_bad_input(&run, &["--joints-deg", index, "finite"]);
        assert!(
            run.stdout.is_empty(),
            "no JSON on bad input: {}",
            run.stdout
        );
    }
}

/// An unusable scene is still reported in full: one JSON document on stdout, the reasons on
/// stderr, exit 1.
#[test]
fn check_json_of_an_unusable_scene_prints_one_document_and_exits_1() {
    // The ball sits inside R1's base column.
    let text = base_scene().replace("[-1500.0, 0.0, 500.0]", "[0.0, 0.0, 300.0]");
    let path = scratch_file("unusable_json", "scene.toml", &text);
    let p = path.display().to_string();
    let run = workcell(&["check", &p, "--json"]);
    assert_bad_input(&run, &["R1", "ball", "safety margin"]);
    let docs: Vec<serde_json::Value> = serde_json::Deserializer::from_str(&run.stdout)
        .into_iter()
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("stdout is not JSON: {e}\n{}", run.stdout));
    assert_eq!(docs.len(), 1, "exactly one document:\n{}", run.stdout);
    let doc = &docs[0];
    assert_eq!(doc["usable"], serde_json::Value::Bool(false));
    let problems = doc["problems"].as_array().expect("problems");
    assert!(!problems.is_empty());
    // Start and goal both put the base column into the ball.
    for endpoint in ["start", "goal"] {
        assert!(
            problems.iter().any(|p| {
                let p = p.as_str().expect("string");
                p.contains(&format!("at its {endpoint}"))
                    && p.contains("R1/base_column")
                    && p.contains("ball")
            }),
            "no {endpoint} problem for the base column: {problems:?}"
        );
    }
    // Each problem is also on stderr, and stdout holds nothing but the document.
    for p in problems {
        assert!(
            run.stderr.contains(p.as_str().expect("string")),
            "{}",
            run.stderr
        );
    }
    assert!(!run.stdout.contains("NOT usable"), "{}", run.stdout);
}
