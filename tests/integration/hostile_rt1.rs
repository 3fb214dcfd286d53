//! Red-team regressions for issue 7 on the inputs of `check`, `inspect`, `plan`, `compare` and
//! `run`'s planning half: one case per defect found, each through the real binary under a 20 s
//! kill timer, asserting the exit code, the message (file, line:column, field, value, what is
//! allowed), that every input file is byte-for-byte unchanged and that no file appeared (no
//! temporary, no partial output). The bugs each test guards are named in its doc comment.

use std::path::{Path, PathBuf};

use crate::process::{Run, snapshot, workcell_in as workcell};

/// A fresh directory `hostile_rt1/<test>` holding copies of the shipped robots and scene.
fn workdir(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("hostile_rt1")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"));
    for sub in ["robots", "scenes", "out"] {
        std::fs::create_dir_all(dir.join(sub)).expect("work dir");
    }
    for file in [
        "robots/kuka_kr.dh.toml",
        "robots/kuka_kr.urdf",
        "scenes/paper_workcell.toml",
    ] {
        std::fs::copy(shipped.join(file), dir.join(file)).expect("copy shipped file");
    }
    dir
}

fn read(dir: &Path, rel: &str) -> String {
    std::fs::read_to_string(dir.join(rel)).expect("read shipped copy")
}

/// Writes `text` as `rel` under `dir` and returns `rel`.
fn write<'a>(dir: &Path, rel: &'a str, text: &str) -> &'a str {
    std::fs::write(dir.join(rel), text).expect("write case file");
    rel
}

/// `text` with `from` replaced once; the test fails if `from` is absent, so a changed shipped
/// file cannot silently turn a case into a copy of the valid one.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from:?} not in the file");
    text.replacen(from, to, 1)
}

/// Runs `args` in `dir` and asserts exit `code`, every needle in stderr, no panic, no file
/// changed and no file added (so no temporary or partial output).
#[track_caller]
fn expect(dir: &Path, args: &[&str], code: i32, needles: &[&str]) -> Run {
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
    assert_eq!(snapshot(dir), before, "files changed or appeared: {shown}");
    run
}

const JOINTS: &str = "0,-40,-180,0,-135,0";

/// toml's own messages named neither the field of a wrong type (`invalid type: string "20",
/// expected f64`) nor the repeated key (`duplicate key`), and leaked serde's type names
/// (`expected struct PlanningFile`).
#[test]
fn toml_type_and_duplicate_errors_name_the_field() {
    let dir = workdir("toml_field_names");
    let scene = read(&dir, "scenes/paper_workcell.toml");
    let cases = [
        (
            edit(
                &scene,
                "safety_margin_mm = 20.0",
                "safety_margin_mm = 20.0\nsafety_margin_mm = 30.0",
            ),
            vec![
                ":13:1:",
                "duplicate key `safety_margin_mm` in the top level",
            ],
        ),
        (
            edit(
                &scene,
                "resolution_deg = 1.0",
                "resolution_deg = 1.0\nresolution_deg = 2.0",
            ),
            vec![":17:1:", "duplicate key `resolution_deg` in `[planning]`"],
        ),
        (
            edit(
                &scene,
                "safety_margin_mm = 20.0",
                "safety_margin_mm = \"20\"",
            ),
            vec![
                ":12:20:",
                "`safety_margin_mm`: invalid type: string \"20\", expected a number",
            ],
        ),
        (
            edit(&scene, "-120.0, 0.0]", "-120.0, \"x\"]"),
            vec!["`arm[0].start_deg[5]`: invalid type: string \"x\""],
        ),
        (
            edit(&scene, "joints = [1, 2, 3]", "joints = [1, 2, 3.5]"),
            vec!["`planning.joints[2]`: invalid type: floating point `3.5`, expected an integer"],
        ),
        (
            edit(
                &scene,
                "[[arm]]\nname = \"R1\"",
                "[[arm]]\nplanning = 3\nname = \"R1\"",
            ),
            vec!["`arm[0].planning`: invalid type: integer `3`, expected a table"],
        ),
        (
            edit(&scene, "radius_mm = 80.0", ""),
            vec![":36:1:", "missing field `radius_mm` in `[[sphere]]`"],
        ),
    ];
    for (text, needles) in &cases {
        let s = write(&dir, "scenes/case.toml", text);
        let mut all = vec!["scenes/case.toml"];
        all.extend(needles.iter().copied());
        for command in ["check", "compare"] {
            let run = expect(&dir, &[command, s], 1, &all);
            assert!(!run.stderr.contains("struct"), "{}", run.stderr);
        }
        expect(&dir, &["plan", s, "--out", "out/p.json"], 1, &all);
    }
    let dh = read(&dir, "robots/kuka_kr.dh.toml");
    let robot = write(
        &dir,
        "robots/dup.dh.toml",
        &edit(&dh, "d_mm = 715.0", "d_mm = 715.0\nd_mm = 700.0"),
    );
    expect(
        &dir,
        &["inspect", robot, "--joints-deg", JOINTS],
        1,
        &["robots/dup.dh.toml:", "duplicate key `d_mm` in `[[joint]]`"],
    );
    let robot = write(
        &dir,
        "robots/typed.dh.toml",
        &edit(&dh, "a_mm = 615.0", "a_mm = true"),
    );
    expect(
        &dir,
        &["inspect", robot, "--joints-deg", JOINTS],
        1,
        &["`joint[1].a_mm`: invalid type: boolean `true`, expected a number"],
    );
}

/// `--out out/p.json/` (or `/.`) was written as the file `out/p.json`: `Path` drops the
/// trailing `/`, so a path the user wrote as a directory became a file.
#[test]
fn an_output_path_ending_as_a_directory_is_refused() {
    let dir = workdir("trailing_slash");
    for out in ["out/p.json/", "out/p.json/.", "."] {
        for command in ["plan", "run"] {
            expect(
                &dir,
                &[command, "scenes/paper_workcell.toml", "--out", out],
                1,
                &[
                    &format!("--out `{out}`"),
                    "names a directory; expected a file path",
                ],
            );
        }
    }
    // An existing file named with the slash: still refused, still unchanged.
    write(&dir, "out/p.json", "keep");
    expect(
        &dir,
        &["plan", "scenes/paper_workcell.toml", "--out", "out/p.json/"],
        1,
        &["names a directory"],
    );
}

/// urdf-rs ignores elements it does not know, so a `<mimic>` joint loaded as an independent
/// joint (planned and verified as if it moved on its own) and unexpanded xacro loaded with its
/// properties, macros and includes dropped: wrong models that loaded with exit 0.
#[test]
fn urdf_mimic_joints_and_unexpanded_xacro_are_refused() {
    let dir = workdir("urdf_constructs");
    let urdf = read(&dir, "robots/kuka_kr.urdf");
    let robot_open = "<robot name=\"kuka_kr\">";
    let xacro_ns = "<robot name=\"kuka_kr\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">";
    let cases = [
        (
            edit(
                &urdf,
                "<child link=\"link3\"/>",
                "<child link=\"link3\"/>\n    <mimic joint=\"a2\" multiplier=\"1\"/>",
            ),
            "joint `a3` has a <mimic>: only independent revolute joints are supported",
        ),
        (
            edit(
                &urdf,
                robot_open,
                &format!("{xacro_ns}\n<xacro:property name=\"r\" value=\"0.1\"/>"),
            ),
            "element <xacro:property>: unexpanded xacro; run `xacro` first",
        ),
        (
            edit(
                &urdf,
                "<link name=\"flange\"/>",
                "<link name=\"flange\"/>\n  <xacro:include filename=\"$(find kuka)/tool.xacro\"/>",
            ),
            "element <xacro:include>",
        ),
        (
            edit(
                &urdf,
                "<sphere radius=\"0.1\"/>",
                "<sphere radius=\"${r}\"/>",
            ),
            "<sphere> attribute radius=\"${r}\": unexpanded xacro",
        ),
    ];
    let scene = edit(
        &read(&dir, "scenes/paper_workcell.toml"),
        "../robots/kuka_kr.urdf",
        "../robots/case.urdf",
    );
    let scene = write(&dir, "scenes/case.toml", &scene);
    for (text, needle) in &cases {
        let robot = write(&dir, "robots/case.urdf", text);
        expect(
            &dir,
            &["inspect", robot, "--joints-deg", JOINTS],
            1,
            &["robots/case.urdf:", needle],
        );
        for args in [
            vec!["check", scene],
            vec!["compare", scene],
            vec!["plan", scene, "--out", "out/p.json"],
            vec!["run", scene, "--out", "out/p.json"],
        ] {
            expect(&dir, &args, 1, &["robots/case.urdf:", "arm `R2`", needle]);
        }
    }
    // The namespace declaration alone is what xacro leaves in the URDF it prints: still fine.
    let plain = write(&dir, "robots/ns.urdf", &edit(&urdf, robot_open, xacro_ns));
    let run = workcell(&dir, &["inspect", plain, "--joints-deg", JOINTS]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
}

/// A huge URDF vector was echoed with every digit (`1000000...0 0 0`, 301 digits), against the
/// rule that numbers in messages print short.
#[test]
fn urdf_vectors_in_messages_print_short() {
    let dir = workdir("urdf_vector_echo");
    let urdf = read(&dir, "robots/kuka_kr.urdf");
    let cases = [
        (
            edit(&urdf, "xyz=\"0.615 0 0\"", "xyz=\"1e300 0 0\""),
            "`joint[a3].origin.xyz` = 1e300 0 0: three finite numbers within ±1000",
        ),
        (
            edit(&urdf, "<axis xyz=\"0 0 1\"/>", "<axis xyz=\"1e-300 0 0\"/>"),
            "`joint[a1].axis.xyz` = 1e-300 0 0: a finite, non-zero direction",
        ),
    ];
    for (text, needle) in &cases {
        let robot = write(&dir, "robots/case.urdf", text);
        let run = expect(
            &dir,
            &["inspect", robot, "--joints-deg", JOINTS],
            1,
            &["robots/case.urdf:", needle],
        );
        assert!(!run.stderr.contains("00000000"), "{}", run.stderr);
    }
}

/// A robot file that is missing, a directory or of an unknown kind was reported as
/// `scene.toml: arm `R1`: cannot load robot model: ...` without the line and column of the
/// scene's `robot` key; a directory was called an "unsupported robot file extension"; a NUL
/// in the path reached the message (and the terminal) raw.
#[test]
fn a_bad_robot_path_is_named_at_the_scene_key() {
    let dir = workdir("robot_path_key");
    std::fs::create_dir_all(dir.join("robots/dir.urdf")).expect("dir");
    let scene = read(&dir, "scenes/paper_workcell.toml");
    let key = "robot = \"../robots/kuka_kr.dh.toml\"";
    for (robot, needle) in [
        (
            "../robots/nope.dh.toml",
            "cannot read scenes/../robots/nope.dh.toml",
        ),
        (
            "../robots/dir.urdf",
            "is a directory; expected a regular file",
        ),
        (
            "../robots/kuka_kr.txt",
            "unsupported robot file extension \"txt\"",
        ),
        ("../robots/kuka_kr.urdf/", "kuka_kr.urdf/"),
    ] {
        let text = edit(&scene, key, &format!("robot = \"{robot}\""));
        let s = write(&dir, "scenes/case.toml", &text);
        let field = "scenes/case.toml:21:9: `arm[0].robot` of arm `R1`: cannot load robot model";
        for args in [
            vec!["check", s],
            vec!["compare", s],
            vec!["plan", s, "--out", "out/p.json"],
            vec!["run", s, "--out", "out/p.json"],
        ] {
            expect(&dir, &args, 1, &[field, needle]);
        }
    }
    let text = edit(&scene, key, "robot = \"../robots/kuka_kr.urdf\\u0000x\"");
    let s = write(&dir, "scenes/case.toml", &text);
    let run = expect(
        &dir,
        &["check", s],
        1,
        &[
            "scenes/case.toml:21:9: `arm[0].robot` = \"../robots/kuka_kr.urdf\\0x\"",
            "without control characters",
        ],
    );
    assert!(!run.stderr.contains('\0'), "{:?}", run.stderr);
    expect(
        &dir,
        &["inspect", "robots", "--joints-deg", JOINTS],
        1,
        &["robots: is a directory; expected a regular file"],
    );
}

/// Joint limits and lattice values in scene messages were printed with six decimals
/// (`[-180.000000, 150.000000] deg`, `e.g. 59.400000 or 60.100000`), not in the short form every
/// other message uses.
#[test]
fn limit_and_lattice_messages_print_short_numbers() {
    let dir = workdir("short_limits");
    let scene = read(&dir, "scenes/paper_workcell.toml");
    let start = "start_deg = [60.0, -40.0, -180.0, -30.0, -120.0, 0.0]";
    for (text, needles) in [
        (
            edit(
                &scene,
                start,
                "start_deg = [160.0, -40.0, -180.0, -30.0, -120.0, 0.0]",
            ),
            vec![
                "scenes/case.toml:24:14: `arm[0].start_deg[0]` = 160",
                "within the limits of joint `a1`: [-180, 150] deg",
            ],
        ),
        (
            edit(&scene, "resolution_deg = 1.0", "resolution_deg = 0.7"),
            vec![
                "scenes/case.toml:24:14: `arm[0].start_deg[0]` = 60",
                "lower limit -180 deg plus a multiple of 0.7 deg, e.g. 59.4 or 60.1",
            ],
        ),
    ] {
        let s = write(&dir, "scenes/case.toml", &text);
        for args in [vec!["check", s], vec!["plan", s, "--out", "out/p.json"]] {
            let run = expect(&dir, &args, 1, &needles);
            assert!(!run.stderr.contains("00000"), "{}", run.stderr);
        }
    }
}

/// A valid 250-byte output name failed only at commit, after the planning, because its temp
/// file `.NAME.PID.tmp` exceeded the 255-byte name limit; a 300-character arm name did the same
/// for `--cspace-out DIR/<arm>.ply`, and a 5000-character name was echoed whole.
#[test]
fn long_names_are_written_or_refused_before_work() {
    let dir = workdir("long_names");
    let long = format!("out/{}.json", "a".repeat(250));
    let run = workcell(
        &dir,
        &[
            "plan",
            "scenes/paper_workcell.toml",
            "--out",
            &long,
            "--quiet",
        ],
    );
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let written = std::fs::read_to_string(dir.join(&long)).expect("the long-named plan");
    assert!(written.contains("workcell-plan/2"));
    let listing: Vec<String> = std::fs::read_dir(dir.join("out"))
        .expect("out")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(listing.len(), 1, "a temp file left: {listing:?}");
    std::fs::remove_file(dir.join(&long)).expect("remove");

    let scene = read(&dir, "scenes/paper_workcell.toml");
    let arm = "R".repeat(300);
    let s = write(
        &dir,
        "scenes/case.toml",
        &edit(&scene, "name = \"R1\"", &format!("name = \"{arm}\"")),
    );
    let needles = [
        "scenes/case.toml:20:8: `arm[0].name` = \"RRRR",
        "...\" (300 characters): a non-empty name of at most 64 ASCII letters",
    ];
    for args in [
        vec!["check", s],
        vec!["plan", s, "--out", "out/p.json", "--cspace-out", "out/c"],
    ] {
        let run = expect(&dir, &args, 1, &needles);
        assert!(!run.stderr.contains(&arm), "echoed whole: {}", run.stderr);
    }
}

/// Names in robot files were not checked at all: an empty joint, link, shape or robot name
/// loaded (and read `one of the links base, , link2` in later messages), and a newline or an
/// ESC sequence in a name went raw into `inspect`'s output, forging lines or recolouring the
/// terminal.
#[test]
fn robot_file_names_are_non_empty_and_free_of_control_characters() {
    let dir = workdir("robot_names");
    let rule = "a non-empty name of at most 128 characters without control characters";
    let dh = read(&dir, "robots/kuka_kr.dh.toml");
    for (from, to, needle) in [
        (
            "name = \"a1\"",
            "name = \"\"",
            "robots/case.dh.toml:31:8: `joint[0].name` = \"\"",
        ),
        (
            "name = \"a1\"",
            "name = \"a\\n1\"",
            "`joint[0].name` = \"a\\n1\"",
        ),
        ("link = \"link1\"", "link = \"\"", "`joint[0].link` = \"\""),
        (
            "base_link = \"base\"",
            "base_link = \" \"",
            "`base_link` = \" \"",
        ),
        (
            "name = \"base_column\"",
            "name = \"\"",
            "`shape[0].name` = \"\"",
        ),
        (
            "name = \"kuka_kr\"",
            "name = \"k\\u001b[31mred\"",
            "`name` = \"k\\u{1b}[31mred\"",
        ),
    ] {
        let robot = write(&dir, "robots/case.dh.toml", &edit(&dh, from, to));
        let run = expect(
            &dir,
            &["inspect", robot, "--joints-deg", JOINTS],
            1,
            &[needle, rule],
        );
        assert!(!run.stderr.contains('\u{1b}'), "{:?}", run.stderr);
        assert!(run.stdout.is_empty(), "{}", run.stdout);
    }
    let urdf = read(&dir, "robots/kuka_kr.urdf");
    for (from, to, needle) in [
        (
            "<robot name=\"kuka_kr\">",
            "<robot name=\"\">",
            "`robot.name` = \"\"",
        ),
        (
            "<joint name=\"a2\"",
            "<joint name=\"a&#10;2\"",
            "`joint[a\\n2]` = \"a\\n2\"",
        ),
        (
            "<collision name=\"link5_wrist\">",
            "<collision name=\"w&#9;rist\">",
            "`link[link5].collision[0].name` = \"w\\trist\"",
        ),
    ] {
        let robot = write(&dir, "robots/case.urdf", &edit(&urdf, from, to));
        expect(
            &dir,
            &["inspect", robot, "--joints-deg", JOINTS],
            1,
            &["robots/case.urdf:", needle, rule],
        );
    }
}
