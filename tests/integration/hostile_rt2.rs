//! Red team for `verify` and `run` (issue 7).
//!
//! Part 1, adversarial plans against the continuous-time certificate: zig-zag plans, one arm
//! holding while the other moves, wrist-only motion at the velocity limits, elbow folding
//! (self grazes), arms moving towards each other, one-tick plans with a huge declared
//! `resolution_rad` and `tick_duration_s`, duplicated ticks, plans at the joint limits, tiny and
//! large `--dt`, servo mode. For each plan an independent dense computation (the `reference`
//! module: its own FK, posed volumes and distances, no crate geometry) gives an upper bound `m`
//! on the true minimum clearance over the plan's polyline; the replay with the required
//! clearance set just above `m` must FAIL (a PASS there is a wrong PASS), and the same plan is
//! replayed with the required clearance well below `m`, which should pass (printed, so a
//! certificate that fails everything is visible too).
//!
//! Part 2, outputs and processes through the real binary, each bounded by a timeout: outputs
//! onto inputs and onto each other through `./`, `../`, symlinks and hard links, read-only
//! directories, `/dev/full`, `--quiet`, `| head -c1`, a plan on a pipe or `/dev/stdin`,
//! SIGTERM at random times, two concurrent `run`s on one `--out`.

use workcell::coordination::ArmPath;
use workcell::plan::{Plan, PlanFile};
use workcell::scene::Scene;
use workcell::sim::{self, ReplayOptions};

use crate::cli::{repo, scratch_file};
use crate::reference::*;

/// `file` checked against `scene` (the replay takes only checked plans).
fn checked(scene: &Scene, file: &PlanFile) -> Plan {
    Plan::from_file(file.clone(), scene).expect("the plan is valid for its scene")
}

// ---------------------------------------------------------------------------------------------
// Part 1: adversarial plans.

/// An arm of an adversarial scene: base pose and its configurations per tick (degrees).
struct AdvArm {
    base_xyz_mm: V3,
    base_yaw_deg: f64,
    ticks_deg: Vec<[f64; 6]>,
}

/// Obstacles of the adversarial scenes (TOML tables), shared by the reference reading.
const OBSTACLES: &str = r#"
[[sphere]]
name = "sphere_a"
center_mm = [950.0, 550.0, 550.0]
radius_mm = 80.0

[[sphere]]
name = "sphere_b"
center_mm = [1000.0, -550.0, 1000.0]
radius_mm = 120.0

[[capsule]]
name = "bar"
a_mm = [-300.0, -1500.0, 300.0]
b_mm = [300.0, -1500.0, 1300.0]
radius_mm = 40.0

[[platform]]
name = "shelf"
center_mm = [-900.0, 0.0, 600.0]
rpy_deg = [0.0, 20.0, 0.0]
half_extents_mm = [200.0, 400.0]
radius_mm = 10.0

[[box]]
name = "block"
center_mm = [1100.0, 650.0, 100.0]
rpy_deg = [0.0, 0.0, 0.0]
size_mm = [300.0, 600.0, 200.0]
"#;

fn joints_text(q: &[f64; 6]) -> String {
    let v: Vec<String> = q.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", v.join(", "))
}

fn adversarial_scene_text(arms: &[AdvArm], obstacles: bool) -> String {
    let mut s = String::from("name = \"adversarial\"\nsafety_margin_mm = 20.0\n");
    let robot = repo("robots/kuka_kr.dh.toml");
    for (i, a) in arms.iter().enumerate() {
        s += &format!(
            "\n[[arm]]\nname = \"R{}\"\nrobot = \"{}\"\nbase_xyz_mm = [{:?}, {:?}, {:?}]\nbase_rpy_deg = [0.0, 0.0, {:?}]\nstart_deg = {}\ngoal_deg = {}\n",
            i + 1,
            robot.display(),
            a.base_xyz_mm[0],
            a.base_xyz_mm[1],
            a.base_xyz_mm[2],
            a.base_yaw_deg,
            joints_text(&a.ticks_deg[0]),
            joints_text(a.ticks_deg.last().expect("ticks")),
        );
    }
    if obstacles {
        s += OBSTACLES;
    }
    s
}

/// The plan's configurations at fractional tick `s`, per arm (rad), linear between ticks.
fn at_tick(arms: &[AdvArm], s: f64) -> Vec<[f64; 6]> {
    arms.iter()
        .map(|a| {
            let last = a.ticks_deg.len() - 1;
            let s = s.clamp(0.0, last as f64);
            let k = (s.floor() as usize).min(last.saturating_sub(1));
            let f = if last == 0 { 0.0 } else { s - k as f64 };
            let (x, y) = (a.ticks_deg[k], a.ticks_deg[(k + 1).min(last)]);
            std::array::from_fn(|j| (x[j] + (y[j] - x[j]) * f).to_radians())
        })
        .collect()
}

/// The least signed clearance of every pair the verdict covers (arm pairs, arm–obstacle, self),
/// by the reference code, at fractional tick `s`.
fn reference_clearance(
    arms: &[AdvArm],
    scene_arms: &[SceneArm],
    model: &ArmModel,
    obstacles: &[Vol],
    s: f64,
) -> f64 {
    let q = at_tick(arms, s);
    let posed: Vec<Vec<Vol>> = scene_arms
        .iter()
        .zip(&q)
        .map(|(a, q)| posed(a, model, q))
        .collect();
    let mut best = f64::INFINITY;
    for (i, mine) in posed.iter().enumerate() {
        for other in &posed[i + 1..] {
            for a in mine {
                for b in other {
                    best = best.min(signed_distance(a, b));
                }
            }
        }
        for a in mine {
            for o in obstacles {
                best = best.min(signed_distance(a, o));
            }
        }
        for &(x, y) in &model.self_pairs {
            best = best.min(signed_distance(&mine[x], &mine[y]));
        }
    }
    best
}

/// An upper bound on the true minimum clearance over the whole plan: `per_tick` samples per
/// tick interval, then a golden-section search around the lowest few samples. Every value is
/// a real clearance of the plan's motion, so the true minimum is at most this.
fn dense_minimum(arms: &[AdvArm], scene_text: &str, per_tick: usize) -> (f64, f64) {
    let table: toml::Table = scene_text.parse().expect("scene toml");
    let obstacles = scene_obstacles(&table);
    let model = read_arm_model();
    let scene_arms: Vec<SceneArm> = arms
        .iter()
        .enumerate()
        .map(|(i, a)| SceneArm {
            name: format!("R{}", i + 1),
            world_from_base: pose_mm_rpy(a.base_xyz_mm, [0.0, 0.0, a.base_yaw_deg]),
            start_deg: a.ticks_deg[0],
            goal_deg: *a.ticks_deg.last().expect("ticks"),
        })
        .collect();
    let f = |s: f64| reference_clearance(arms, &scene_arms, &model, &obstacles, s);
    let last = arms
        .iter()
        .map(|a| a.ticks_deg.len() - 1)
        .max()
        .unwrap_or(0);
    let n = (last * per_tick).max(1);
    let mut samples: Vec<(f64, f64)> = (0..=n)
        .map(|i| {
            let s = i as f64 * last as f64 / n as f64;
            (f(s), s)
        })
        .collect();
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let h = last as f64 / n as f64;
    let mut best = samples[0];
    for &(_, s) in samples.iter().take(4) {
        let (lo, hi) = ((s - h).max(0.0), (s + h).min(last as f64));
        let m = min_convex(|t| f(lo + (hi - lo) * t));
        // `min_convex` returns a value, not where: search again for the place (for messages).
        if m < best.0 {
            best = (m, s);
        }
    }
    best
}

/// The scene written to disk and loaded, and the plan made of the arms' ticks.
fn adversarial_case(label: &str, arms: &[AdvArm], obstacles: bool) -> (String, Scene, PlanFile) {
    let text = adversarial_scene_text(arms, obstacles);
    let path = scratch_file(&format!("rt2_{label}"), "scene.toml", &text);
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{label}: {e:#}\n{text}"));
    let paths: Vec<ArmPath> = arms
        .iter()
        .map(|a| ArmPath {
            nodes: (0..a.ticks_deg.len() as u32).collect(),
            configurations: a
                .ticks_deg
                .iter()
                .map(|q| q.iter().map(|x| x.to_radians()).collect())
                .collect(),
        })
        .collect();
    let stats = vec![Default::default(); arms.len()];
    let mut plan = PlanFile::build(&scene, "adversarial", &paths, &stats, 0, &[]);
    // A plan may declare any lattice step: one that moves further than the scene's declares
    // it, so the jump rule lets a whole sweep be one tick.
    let widest = paths
        .iter()
        .flat_map(|p| p.configurations.windows(2))
        .flat_map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (b - a).abs()))
        .fold(0.0, f64::max);
    for a in &mut plan.arms {
        a.resolution_rad = a.resolution_rad.max(widest);
    }
    (text, scene, plan)
}

/// What one adversarial plan showed.
struct Probe {
    dense_min_m: f64,
    passed_below: bool,
}

/// Replays `plan` with the required clearance just above the dense minimum (must FAIL) and
/// 2 mm below it (reported).
fn probe(label: &str, arms: &mut [AdvArm], obstacles: bool, options: &ReplayOptions) -> Probe {
    if arms.len() == 2 {
        place_second_arm(arms, obstacles);
    }
    let (text, scene, plan) = adversarial_case(label, arms, obstacles);
    let (m, at) = dense_minimum(arms, &text, 12);
    for eps in [1e-3, 1e-5, 1e-7] {
        let required = (m + eps).max(0.0);
        let opts = ReplayOptions {
            min_clearance_m: Some(required),
            ..options.clone()
        };
        let report = sim::replay(&scene, &checked(&scene, &plan), &opts)
            .unwrap_or_else(|e| panic!("{label}: the plan is refused: {e}"));
        assert!(
            !report.passed(),
            "{label}: WRONG PASS: the dense reference finds {m} m at tick {at}, the required \
             clearance is {required} m, yet the replay passes with certified {:?}",
            report.summary.certified_min
        );
    }
    let opts = ReplayOptions {
        min_clearance_m: Some((m - 2e-3).max(0.0)),
        ..options.clone()
    };
    let report = sim::replay(&scene, &checked(&scene, &plan), &opts).expect("replays");
    eprintln!(
        "{label}: dense min {:.6} mm at tick {at:.3}; at min − 2 mm: {} ({:?})",
        m * 1e3,
        if report.passed() { "PASS" } else { "FAIL" },
        report
            .summary
            .first_failure
            .as_ref()
            .map(|f| format!("{f:?}").chars().take(120).collect::<String>())
    );
    Probe {
        dense_min_m: m,
        passed_below: report.passed(),
    }
}

/// Moves the second arm along x (facing the first) until the coarse dense minimum is between
/// 10 and 40 mm, so the two arms graze instead of colliding or never meeting.
fn place_second_arm(arms: &mut [AdvArm], obstacles: bool) {
    let (mut lo, mut hi) = (1000.0, 6000.0);
    for _ in 0..24 {
        let d = 0.5 * (lo + hi);
        arms[1].base_xyz_mm[0] = d;
        let text = adversarial_scene_text(arms, obstacles);
        let (m, _) = dense_minimum(arms, &text, 3);
        if m < 0.010 {
            lo = d;
        } else if m > 0.040 {
            hi = d;
        } else {
            return;
        }
    }
}

fn r1(ticks_deg: Vec<[f64; 6]>) -> AdvArm {
    AdvArm {
        base_xyz_mm: [0.0, 0.0, 0.0],
        base_yaw_deg: 0.0,
        ticks_deg,
    }
}

fn r2(ticks_deg: Vec<[f64; 6]>) -> AdvArm {
    AdvArm {
        base_xyz_mm: [2000.0, 0.0, 450.0],
        base_yaw_deg: 180.0,
        ticks_deg,
    }
}

/// Ticks from `a` to `b` in `n` equal steps (degrees).
fn line(a: [f64; 6], b: [f64; 6], n: usize) -> Vec<[f64; 6]> {
    (0..=n)
        .map(|k| std::array::from_fn(|j| a[j] + (b[j] - a[j]) * k as f64 / n as f64))
        .collect()
}

const PARK: [f64; 6] = [0.0, -40.0, -180.0, 0.0, -90.0, 0.0];

/// Zig-zag: joint 1 advances 1° per tick while joints 2, 3 and the wrist flip direction every
/// tick.
fn zigzag() -> Vec<AdvArm> {
    let ticks: Vec<[f64; 6]> = (0..=40)
        .map(|t| {
            let odd = f64::from(t % 2);
            [
                -20.0 + f64::from(t),
                -40.0 + odd,
                -180.0 - odd,
                -30.0 + 40.0 * odd,
                -120.0 - 40.0 * odd,
                90.0 * odd,
            ]
        })
        .collect();
    vec![r1(ticks), r2(vec![PARK])]
}

/// R2 holds while R1 swings towards it and past it.
fn one_holds() -> Vec<AdvArm> {
    let a = [-30.0, -45.0, -190.0, 0.0, -90.0, 0.0];
    let b = [30.0, -31.0, -165.0, 60.0, -60.0, 200.0];
    vec![r1(line(a, b, 60)), r2(vec![PARK])]
}

/// Wrist joints only, large steps per tick (only joints 1–3 are held to the lattice step).
fn wrist_only() -> Vec<AdvArm> {
    let a = [0.0, -40.0, -180.0, -270.0, -150.0, -360.0];
    let b = [0.0, -40.0, -180.0, 30.0, -60.0, 310.0];
    vec![r1(line(a, b, 6)), r2(vec![PARK])]
}

/// Elbow folding towards joint 3's lower limit with the wrist turning: self clearance.
fn elbow_fold() -> Vec<AdvArm> {
    let a = [0.0, -55.0, -165.0, 0.0, -90.0, 0.0];
    let b = [0.0, -30.0, -210.0, 90.0, -300.0, 300.0];
    vec![r1(line(a, b, 45))]
}

/// Both arms swing towards each other at once.
fn towards_each_other() -> Vec<AdvArm> {
    let a = [-40.0, -50.0, -190.0, 0.0, -90.0, 0.0];
    let b = [0.0, -30.0, -170.0, 0.0, -90.0, 0.0];
    vec![r1(line(a, b, 40)), r2(line(a, b, 40))]
}

/// At the joint limits: joints 1 and 2 from their lower to their upper limits, joint 3 from its
/// lower limit, the wrist across its whole range.
fn at_the_limits() -> Vec<AdvArm> {
    let a = [-180.0, -55.0, -205.0, -270.0, -150.0, -360.0];
    let b = [150.0, -30.0, -175.0, 30.0, -60.0, 310.0];
    vec![r1(line(a, b, 330))]
}

/// Duplicated ticks: every tick written three times.
fn duplicated() -> Vec<AdvArm> {
    let mut v = Vec::new();
    for q in line(
        [-30.0, -45.0, -190.0, 0.0, -90.0, 0.0],
        [20.0, -35.0, -165.0, 40.0, -60.0, 100.0],
        50,
    ) {
        v.extend([q, q, q]);
    }
    vec![r1(v), r2(vec![PARK])]
}

#[test]
fn adversarial_plans_never_pass_below_their_dense_minimum() {
    let default = ReplayOptions::default();
    let mut cases: Vec<(&str, Vec<AdvArm>, bool)> = vec![
        ("zigzag", zigzag(), true),
        ("one_holds", one_holds(), true),
        ("wrist_only", wrist_only(), true),
        ("elbow_fold", elbow_fold(), false),
        ("towards_each_other", towards_each_other(), false),
        ("at_the_limits", at_the_limits(), false),
        ("duplicated", duplicated(), true),
    ];
    for (label, arms, obstacles) in &mut cases {
        let p = probe(label, arms, *obstacles, &default);
        // The cases are built collision-free, so the probe above tested the certificate at a
        // real minimum, and a certificate that fails everything would show here.
        assert!(p.dense_min_m > 0.0, "{label}: {}", p.dense_min_m);
        assert!(p.passed_below, "{label}: fails 2 mm below its minimum");
    }
}

/// The same probe over replay options: tiny and the largest `--dt`, servo mode, and the
/// zig-zag and the towards-each-other plans squeezed into a single tick each (one straight
/// line, a huge declared `resolution_rad` and `tick_duration_s`).
#[test]
fn adversarial_plans_under_other_options_and_one_tick_plans() {
    let options = [
        (
            "dt=0.1",
            ReplayOptions {
                dt_s: 0.1,
                ..Default::default()
            },
        ),
        (
            "dt=1e-3",
            ReplayOptions {
                dt_s: 1e-3,
                ..Default::default()
            },
        ),
        (
            "servo",
            ReplayOptions {
                mode: sim::Mode::Servo,
                ..Default::default()
            },
        ),
    ];
    for (name, o) in &options {
        let p = probe(&format!("zigzag_{name}"), &mut zigzag(), true, o);
        assert!(p.dense_min_m > 0.0, "{name}");
    }
    let squeeze = |arms: Vec<AdvArm>| -> Vec<AdvArm> {
        arms.into_iter()
            .map(|a| {
                let (first, last) = (a.ticks_deg[0], *a.ticks_deg.last().expect("ticks"));
                AdvArm {
                    ticks_deg: if first == last {
                        vec![first]
                    } else {
                        vec![first, last]
                    },
                    ..a
                }
            })
            .collect()
    };
    for (label, arms) in [
        ("one_tick_holds", squeeze(one_holds())),
        ("one_tick_towards", squeeze(towards_each_other())),
        ("one_tick_fold", squeeze(elbow_fold())),
    ] {
        let mut arms = arms;
        probe(label, &mut arms, false, &ReplayOptions::default());
    }
}

// ---------------------------------------------------------------------------------------------
// Part 2: the real binary, every process bounded by a timeout.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A process that runs longer than this has hung.
const TIMEOUT: Duration = Duration::from_secs(20);

/// Runs the binary in `dir` with `stdin` as its standard input, killed after [`TIMEOUT`].
fn bounded(dir: &Path, args: &[&str], stdin: Stdio) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_workcell"))
        .args(args)
        .current_dir(dir)
        .env_remove("WORKCELL_MAX_INPUT_MIB")
        .stdin(stdin)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let err = child.stderr.take().expect("stderr");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut { err }, &mut s);
        s
    });
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("try_wait") {
            break s;
        }
        if started.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "`workcell {}` hung for more than {TIMEOUT:?}",
                args.join(" ")
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stderr = reader.join().expect("stderr thread");
    assert!(!stderr.contains("panicked"), "{stderr}");
    (status.code().unwrap_or(-1), stderr)
}

/// SHA-256 of every file under `dir`, and the names of leftover temp files.
fn snapshot(dir: &Path) -> (Vec<(PathBuf, String)>, Vec<String>) {
    let mut files = Vec::new();
    let mut temps = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir") {
            let p = e.expect("entry").path();
            let name = p.file_name().map(|n| n.to_string_lossy().into_owned());
            if name.as_deref().is_some_and(|n| n.ends_with(".tmp")) {
                temps.push(p.display().to_string());
            }
            if p.is_dir() {
                stack.push(p);
            } else if p.is_file() {
                let bytes = std::fs::read(&p).expect("read");
                files.push((p, workcell::plan::sha256_hex(&bytes)));
            }
        }
    }
    files.sort();
    (files, temps)
}

/// A cell with the shipped scene and robots and a plan of it.
fn planned_cell(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(test);
    let _ = std::fs::remove_dir_all(&dir);
    for sub in ["scenes", "robots"] {
        std::fs::create_dir_all(dir.join(sub)).expect("dir");
    }
    for f in [
        "scenes/paper_workcell.toml",
        "robots/kuka_kr.dh.toml",
        "robots/kuka_kr.urdf",
    ] {
        std::fs::copy(repo(f), dir.join(f)).expect("copy");
    }
    let (code, err) = bounded(
        &dir,
        &["plan", "scenes/paper_workcell.toml", "--out", "p.json"],
        Stdio::null(),
    );
    assert_eq!(code, 0, "{err}");
    dir
}

/// Plan files whose fields disagree with each other or with the scene are refused with a
/// message that says what is wrong. Before: a `ticks` field that disagreed with the rows was
/// reported as "... but the scene has `ticks` = 5 rows" (the scene has no ticks), and a start
/// 2e-9 rad off the scene's printed both angles as the same "60°".
#[test]
fn inconsistent_plan_fields_are_named_with_what_is_wrong() {
    let dir = planned_cell("rt2_inconsistent_plans");
    let text = std::fs::read_to_string(dir.join("p.json")).expect("plan");
    let plan: serde_json::Value = serde_json::from_str(&text).expect("json");
    let mut cases: Vec<(&str, String, Vec<&str>)> = Vec::new();
    let mut v = plan.clone();
    v["ticks"] = 5.into();
    cases.push((
        "ticks",
        v.to_string(),
        vec!["arms[0].joints_rad", "168 rows", "plan's `ticks` is 5"],
    ));
    let mut v = plan.clone();
    let q = v["arms"][0]["joints_rad"][0][0].as_f64().expect("angle");
    v["arms"][0]["joints_rad"][0][0] = (q + 2e-9).into();
    cases.push((
        "endpoint",
        v.to_string(),
        vec!["arms[0].joints_rad[0][0]", "rad apart", "at most 1e-9 rad"],
    ));
    let mut v = plan.clone();
    v["tick_duration_s"] = (-1.0).into();
    cases.push(("negative", v.to_string(), vec!["tick_duration_s", "-1"]));
    cases.push((
        "overflow",
        text.replacen("\"safety_margin_m\": 0.02", "\"safety_margin_m\": 1e999", 1),
        vec!["number out of range", "line"],
    ));
    let mut v = plan.clone();
    v["extra"] = 1.into();
    cases.push(("unknown", v.to_string(), vec!["unknown field `extra`"]));
    for (label, bad, needles) in cases {
        let name = format!("{label}.json");
        std::fs::write(dir.join(&name), &bad).expect("write");
        let before = snapshot(&dir);
        let (code, err) = bounded(
            &dir,
            &["verify", "scenes/paper_workcell.toml", "--plan", &name],
            Stdio::null(),
        );
        assert_eq!(code, 1, "{label}: {err}");
        for n in needles {
            assert!(err.contains(n), "{label}: `{n}` missing in {err}");
        }
        assert!(err.contains(&name), "{label}: the file is not named: {err}");
        assert_eq!(snapshot(&dir), before, "{label}: files changed");
    }
}

/// A plan on a pipe (`/dev/stdin` fed by a pipe) is refused at once instead of read or waited
/// on; redirected from a regular file it is read. Outputs onto the plan through `./`, `../`, a
/// symlink or a hard link are refused, and `/dev/full` as any output commits nothing.
#[test]
fn plans_on_stdin_and_outputs_onto_inputs_or_full_devices() {
    let dir = planned_cell("rt2_stdin_outputs");
    let scene = "scenes/paper_workcell.toml";
    std::os::unix::fs::symlink("p.json", dir.join("link.json")).expect("symlink");
    std::fs::hard_link(dir.join("p.json"), dir.join("hard.json")).expect("hard link");
    let before = snapshot(&dir);
    let (code, err) = bounded(
        &dir,
        &["verify", scene, "--plan", "/dev/stdin"],
        Stdio::piped(),
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("expected a regular file"), "{err}");
    let plan_file = std::fs::File::open(dir.join("p.json")).expect("plan");
    let (code, err) = bounded(
        &dir,
        &["verify", scene, "--plan", "/dev/stdin", "--quiet"],
        Stdio::from(plan_file),
    );
    assert_eq!(code, 0, "{err}");
    let parent = format!("../{}/p.json", "rt2_stdin_outputs");
    for (flag, path) in [
        ("--report", "./p.json"),
        ("--junit", parent.as_str()),
        ("--plot", "link.json"),
        ("--mcap", "hard.json"),
    ] {
        let (code, err) = bounded(
            &dir,
            &["verify", scene, "--plan", "p.json", flag, path],
            Stdio::null(),
        );
        assert_eq!(code, 1, "{flag} {path}: {err}");
        assert!(err.contains("refusing to overwrite an input"), "{err}");
    }
    for flag in ["--report", "--junit", "--mcap", "--plot"] {
        let mut args = vec!["verify", scene, "--plan", "p.json", flag, "/dev/full"];
        if flag != "--report" {
            // A second output that must not be committed when the device fails.
            args.extend(["--report", "r.json"]);
        }
        let (code, err) = bounded(&dir, &args, Stdio::null());
        assert_eq!(code, 1, "{flag} /dev/full: {err}");
        assert!(
            err.contains("no output of this command was committed"),
            "{err}"
        );
        assert!(!dir.join("r.json").exists(), "{flag}: a partial set");
    }
    assert_eq!(snapshot(&dir), before);
}
