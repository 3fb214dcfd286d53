//! A PASS must hold over continuous time, not only at the physics samples. Before the
//! certificate, a fast sweep past an obstacle could dip below the margin between two samples and
//! still PASS (about 26 µm under a 20 mm margin at the default `--dt`).
//!
//! The generator: one arm sweeps (joint 1 alone, or joints 1–5 together) at its velocity limits
//! past a sphere, a capsule, a platform edge or a second, parked arm, placed outward of the tool
//! at the middle of the sweep, where the replay is fastest. The obstacle's radius (or the parked
//! arm's base distance, by bisection) is set so that the *true* minimum clearance over the
//! plan's interpolation (linear in joint space between ticks), computed densely with the
//! independent reference code, is `margin − ε` for ε from 1 mm down to 1 µm: each must FAIL with
//! the default `--dt`. The same plans with the minimum at `margin + 0.5 mm` must PASS.

use std::path::PathBuf;

use workcell::coordination::ArmPath;
use workcell::plan::{Plan, PlanFile};
use workcell::scene::Scene;
use workcell::sim::{self, ReplayOptions};

use crate::cli::{repo, scratch_file, workcell};
use crate::reference::*;

/// `file` checked against `scene` (the replay takes only checked plans).
fn checked(scene: &Scene, file: &PlanFile) -> Plan {
    Plan::from_file(file.clone(), scene).expect("the plan is valid for its scene")
}

const MARGIN_M: f64 = 0.020;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Sweep {
    /// Joint 1 alone, −40° → 40°.
    Single,
    /// Joints 1–5 together.
    Multi,
}

impl Sweep {
    fn ends_deg(self) -> ([f64; 6], [f64; 6]) {
        match self {
            Sweep::Single => (
                [-40.0, -40.0, -180.0, 0.0, -135.0, 0.0],
                [40.0, -40.0, -180.0, 0.0, -135.0, 0.0],
            ),
            Sweep::Multi => (
                [-40.0, -48.0, -195.0, -30.0, -120.0, 0.0],
                [40.0, -36.0, -170.0, 30.0, -150.0, 0.0],
            ),
        }
    }

    /// The configuration at fraction `s` of the sweep (rad).
    fn at(self, s: f64) -> [f64; 6] {
        let (a, b) = self.ends_deg();
        std::array::from_fn(|j| (a[j] + (b[j] - a[j]) * s).to_radians())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Target {
    Sphere,
    Capsule,
    PlatformEdge,
    OtherArm,
}

fn mm(v: V3) -> String {
    format!("[{}, {}, {}]", v[0] * 1e3, v[1] * 1e3, v[2] * 1e3)
}

fn joints_toml(q: [f64; 6]) -> String {
    format!(
        "[{}]",
        q.iter()
            .map(std::string::ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    )
}

fn unit(v: V3) -> V3 {
    scale(v, 1.0 / norm(v))
}

/// Where along the sweep the obstacles are placed: near the middle, where the replay is fastest,
/// but off the symmetric middle, which the time scaling tends to put on a physics sample.
const PLACE_AT: f64 = 0.437;

/// Where the tool ball is at `PLACE_AT` of the sweep, which way it moves and an outward
/// direction perpendicular to the motion.
fn middle(sweep: Sweep, model: &ArmModel) -> (V3, V3, V3) {
    let tool = model
        .shapes
        .iter()
        .position(|s| s.name.contains("tool"))
        .expect("a tool shape");
    let centre = |s: f64| {
        let vols = posed(&arm_at_origin(), model, &sweep.at(s));
        match vols[tool].prim {
            Prim::Point(c) => c,
            _ => panic!("the tool shape is a ball"),
        }
    };
    let p = centre(PLACE_AT);
    let v = unit(sub(centre(PLACE_AT + 1e-6), centre(PLACE_AT - 1e-6)));
    let radial = [p[0], p[1], 0.0];
    let n = unit(sub(radial, scale(v, dot(radial, v))));
    (p, v, n)
}

fn arm_at_origin() -> SceneArm {
    SceneArm {
        name: "R1".into(),
        world_from_base: I4,
        start_deg: [0.0; 6],
        goal_deg: [0.0; 6],
    }
}

/// The least signed distance between the moving arm (at fraction `s`) and `others`.
fn clearance_at(sweep: Sweep, model: &ArmModel, others: &[Vol], s: f64) -> f64 {
    let mine = posed(&arm_at_origin(), model, &sweep.at(s));
    let mut best = f64::INFINITY;
    for a in &mine {
        for b in others {
            best = best.min(signed_distance(a, b));
        }
    }
    best
}

/// The true minimum over the whole sweep: 200 dense samples, then golden-section search around
/// the best one (`reference::min_convex`; the clearance is smooth and unimodal near its minimum
/// here).
fn true_minimum(sweep: Sweep, model: &ArmModel, others: &[Vol]) -> f64 {
    min_convex(|s| clearance_at(sweep, model, others, s))
}

/// Rotation to roll-pitch-yaw (degrees) for columns `u`, `v`, `u × v` (R = Rz·Ry·Rx).
fn rpy_deg(u: V3, v: V3) -> V3 {
    let w = cross(u, v);
    let r = [[u[0], v[0], w[0]], [u[1], v[1], w[1]], [u[2], v[2], w[2]]];
    let pitch = (-r[2][0]).asin();
    let roll = r[2][1].atan2(r[2][2]);
    let yaw = r[1][0].atan2(r[0][0]);
    [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()]
}

fn scene_head(sweep: Sweep) -> String {
    let (a, b) = sweep.ends_deg();
    format!(
        r#"name = "grazing"
safety_margin_mm = {}

[[arm]]
name = "R1"
robot = "{}"
start_deg = {}
goal_deg = {}
"#,
        MARGIN_M * 1e3,
        repo("robots/kuka_kr.dh.toml").display(),
        joints_toml(a),
        joints_toml(b),
    )
}

/// The scene text whose true minimum clearance over the sweep is `target_m`.
fn grazing_scene(sweep: Sweep, target: Target, target_m: f64) -> String {
    let model = read_arm_model();
    let (p, v, n) = middle(sweep, &model);
    let w = unit(cross(v, n));
    let head = scene_head(sweep);
    // Every obstacle's core is placed 150 mm outward of the tool ball's surface; its radius
    // closes the gap to the target.
    let gap = 0.060 + 0.150;
    let radius_for = |prim: Prim| {
        let core = Vol {
            name: "probe".into(),
            prim,
            radius: 0.0,
        };
        let r = true_minimum(sweep, &model, &[core]) - target_m;
        assert!(r > 0.01, "the obstacle radius {r} m must be positive");
        r
    };
    match target {
        Target::Sphere => {
            let c = add(p, scale(n, gap));
            let r = radius_for(Prim::Point(c));
            format!(
                "{head}\n[[sphere]]\nname = \"ball\"\ncenter_mm = {}\nradius_mm = {}\n",
                mm(c),
                r * 1e3
            )
        }
        Target::Capsule => {
            let c = add(p, scale(n, gap));
            let (a, b) = (add(c, scale(w, -0.2)), add(c, scale(w, 0.2)));
            let r = radius_for(Prim::Seg(a, b));
            format!(
                "{head}\n[[capsule]]\nname = \"bar\"\na_mm = {}\nb_mm = {}\nradius_mm = {}\n",
                mm(a),
                mm(b),
                r * 1e3
            )
        }
        Target::PlatformEdge => {
            // The rectangle extends away from the path; its near edge (along w) is what the tool
            // passes.
            let h = [0.15, 0.25];
            let c = add(p, scale(n, gap + h[0]));
            let r = radius_for(Prim::Rect { c, u: n, v: w, h });
            format!(
                "{head}\n[[platform]]\nname = \"shelf\"\ncenter_mm = {}\nrpy_deg = {:?}\nhalf_extents_mm = [{}, {}]\nradius_mm = {}\n",
                mm(c),
                rpy_deg(n, w),
                h[0] * 1e3,
                h[1] * 1e3,
                r * 1e3
            )
        }
        Target::OtherArm => other_arm_scene(sweep, &model, &head, n, target_m),
    }
}

/// A second arm, parked facing the first along `n`; its base distance is found by bisection so
/// that the true minimum is `target_m`.
fn other_arm_scene(sweep: Sweep, model: &ArmModel, head: &str, n: V3, target_m: f64) -> String {
    let yaw = n[1].atan2(n[0]) + std::f64::consts::PI;
    let park_deg: [f64; 6] = [0.0, -40.0, -180.0, 0.0, -135.0, 0.0];
    let park: [f64; 6] = std::array::from_fn(|j| park_deg[j].to_radians());
    let parked = |d: f64| {
        let base = scale([n[0], n[1], 0.0], d);
        let arm = SceneArm {
            name: "R2".into(),
            world_from_base: pose_mm_rpy(scale(base, 1e3), [0.0, 0.0, yaw.to_degrees()]),
            start_deg: park_deg,
            goal_deg: park_deg,
        };
        (base, posed(&arm, model, &park))
    };
    let f = |d: f64| true_minimum(sweep, model, &parked(d).1) - target_m;
    // Regula falsi (Illinois) on a bracket: the clearance is smooth in the base distance, so
    // this converges in a few evaluations of the expensive dense minimum.
    // The roots for different targets are within millimetres of each other: start from the
    // last one found for this sweep.
    static LAST_ROOT: std::sync::Mutex<Vec<(usize, f64)>> = std::sync::Mutex::new(Vec::new());
    let key = sweep as usize;
    let last = LAST_ROOT
        .lock()
        .expect("lock")
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, d)| *d);
    let (mut lo, mut hi) = match last {
        Some(d) => (d - 0.005, d + 0.005),
        None => (1.0, 4.0),
    };
    let (mut f_lo, mut f_hi) = (f(lo), f(hi));
    assert!(f_lo < 0.0 && f_hi > 0.0, "bracket: {f_lo} {f_hi}");
    let mut d = hi;
    for _ in 0..60 {
        d = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
        let fd = f(d);
        if fd.abs() < 1e-12 {
            break;
        }
        if fd < 0.0 {
            (lo, f_lo) = (d, fd);
            f_hi *= 0.5;
        } else {
            (hi, f_hi) = (d, fd);
            f_lo *= 0.5;
        }
    }
    {
        let mut roots = LAST_ROOT.lock().expect("lock");
        roots.retain(|(k, _)| *k != key);
        roots.push((key, d));
    }
    let (base, _) = parked(d);
    format!(
        "{head}\n[[arm]]\nname = \"R2\"\nrobot = \"{}\"\nbase_xyz_mm = {}\nbase_rpy_deg = [0.0, 0.0, {}]\nstart_deg = {}\ngoal_deg = {}\n",
        repo("robots/kuka_kr.dh.toml").display(),
        mm(base),
        yaw.to_degrees(),
        joints_toml(park_deg),
        joints_toml(park_deg),
    )
}

/// The sweep as plan ticks of at most 1° per joint, collinear, so the replay times it as one
/// straight segment at the velocity limits; a second arm holds still.
fn sweep_plan(scene: &Scene) -> PlanFile {
    let (a, b) = (&scene.arms[0].start_rad, &scene.arms[0].goal_rad);
    let steps = a
        .iter()
        .zip(b)
        .map(|(x, y)| ((y - x).abs() / 1f64.to_radians()).ceil() as usize)
        .max()
        .unwrap_or(1)
        .max(1);
    let mut paths = vec![ArmPath {
        nodes: (0..=steps as u32).collect(),
        configurations: (0..=steps)
            .map(|k| workcell::robot::motion::lerp(a, b, k as f64 / steps as f64))
            .collect(),
    }];
    for arm in &scene.arms[1..] {
        paths.push(ArmPath {
            nodes: vec![0],
            configurations: vec![arm.start_rad.clone()],
        });
    }
    let stats = vec![Default::default(); scene.arms.len()];
    PlanFile::build(scene, "grazing", &paths, &stats, 0, &[])
}

struct Case {
    label: String,
    scene_path: PathBuf,
    scene: Scene,
    plan: PlanFile,
}

/// `test` names the scratch directory: tests run in parallel and must not share files.
fn case(test: &str, sweep: Sweep, target: Target, offset_m: f64) -> Case {
    let label = format!("{sweep:?}-{target:?}-{:+.0}nm", offset_m * 1e9);
    let text = grazing_scene(sweep, target, MARGIN_M + offset_m);
    let scene_path = scratch_file(&format!("{test}_{label}"), "scene.toml", &text);
    let scene = Scene::load(&scene_path).unwrap_or_else(|e| panic!("{label}: {e:#}\n{text}"));
    // The scene file as written (read back independently) has the intended minimum.
    let table: toml::Table = text.parse().expect("toml");
    let mut others = scene_obstacles(&table);
    if target == Target::OtherArm {
        let arm = &table["arm"].as_array().expect("arms")[1];
        let r2 = SceneArm {
            name: "R2".into(),
            world_from_base: pose_mm_rpy(
                vec3(&arm["base_xyz_mm"], "base"),
                vec3(&arm["base_rpy_deg"], "rpy"),
            ),
            start_deg: joints6(&arm["start_deg"], "start"),
            goal_deg: joints6(&arm["goal_deg"], "goal"),
        };
        let q = r2.start_deg.map(f64::to_radians);
        others.extend(posed(&r2, &read_arm_model(), &q));
    }
    let truth = true_minimum(sweep, &read_arm_model(), &others);
    assert!(
        (truth - (MARGIN_M + offset_m)).abs() < 2e-9,
        "{label}: the generated scene's true minimum is {truth} m"
    );
    let plan = sweep_plan(&scene);
    Case {
        label,
        scene_path,
        scene,
        plan,
    }
}

const SWEEPS: [Sweep; 2] = [Sweep::Single, Sweep::Multi];
const TARGETS: [Target; 4] = [
    Target::Sphere,
    Target::Capsule,
    Target::PlatformEdge,
    Target::OtherArm,
];
const EPSILONS_M: [f64; 4] = [1e-3, 1e-4, 1e-5, 1e-6];

#[test]
fn grazing_plans_below_the_margin_fail_and_above_it_pass() {
    let mut missed_by_samples = 0;
    let mut runs = 0;
    for sweep in SWEEPS {
        for target in TARGETS {
            for eps in EPSILONS_M {
                let c = case("grazing", sweep, target, -eps);
                let report = sim::replay(
                    &c.scene,
                    &checked(&c.scene, &c.plan),
                    &ReplayOptions::default(),
                )
                .expect("replays");
                runs += 1;
                assert!(
                    !report.passed(),
                    "{}: true minimum {} mm under the margin, yet PASS: {:?}",
                    c.label,
                    eps * 1e3,
                    report.summary.certified_min
                );
                let sampled = report
                    .summary
                    .min_clearance
                    .as_ref()
                    .map_or(f64::INFINITY, |m| m.clearance.distance_m);
                eprintln!(
                    "{}: sampled min − margin {:+.4} µm, {} physics steps, {} subdivided",
                    c.label,
                    (sampled - MARGIN_M) * 1e6,
                    report.physics_steps,
                    report.subdivided_steps
                );
                if sampled >= MARGIN_M {
                    missed_by_samples += 1;
                }
            }
            let c = case("grazing", sweep, target, 0.5e-3);
            let report = sim::replay(
                &c.scene,
                &checked(&c.scene, &c.plan),
                &ReplayOptions::default(),
            )
            .expect("replays");
            assert!(
                report.passed(),
                "{}: true minimum 0.5 mm over the margin, yet {:?}",
                c.label,
                report.summary.first_failure
            );
            let certified = report
                .summary
                .certified_min
                .as_ref()
                .expect("a certified bound")
                .lower_bound_m;
            assert!(
                (MARGIN_M..=MARGIN_M + 0.5e-3 + 1e-9).contains(&certified),
                "{}: certified {certified} must lie between the margin and the true minimum",
                c.label
            );
        }
    }
    // The cases are meant to graze between samples: the samples alone must miss most dips,
    // otherwise this test would not exercise the certificate.
    assert!(
        missed_by_samples * 2 >= runs,
        "only {missed_by_samples} of {runs} dips were missed by the physics samples"
    );
}

/// The same verdicts through the binary: exit 4 and the report's certified figures, exit 0.
#[test]
fn grazing_verdicts_through_the_binary() {
    for (offset, code) in [(-1e-6, 4), (0.5e-3, 0)] {
        let c = case("grazing_bin", Sweep::Single, Target::Sphere, offset);
        let plan_path = scratch_file(
            &format!("grazing_bin_{}", c.label),
            "plan.json",
            &serde_json::to_string_pretty(&c.plan).expect("plan"),
        );
        let report_path = plan_path.with_file_name("report.json");
        let run = workcell(&[
            "verify",
            c.scene_path.to_str().expect("path"),
            "--plan",
            plan_path.to_str().expect("path"),
            "--report",
            report_path.to_str().expect("path"),
        ]);
        assert_eq!(
            run.code, code,
            "{}: {}\n{}",
            c.label, run.stdout, run.stderr
        );
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report_path).expect("report"))
                .expect("json");
        assert_eq!(doc["passed"], code == 0, "{}", c.label);
        if code == 0 {
            let lb = doc["certified_min"]["lower_bound_m"]
                .as_f64()
                .expect("bound");
            assert!(lb >= MARGIN_M, "{}: {lb}", c.label);
            assert!(
                run.stdout.contains("certified min clearance"),
                "{}",
                run.stdout
            );
        }
    }
}

/// When the bisection limit is reached before the bound proves the clearance, the answer is
/// FAIL (`uncertified`), never PASS: the same +0.5 mm plan that passes with the default limit
/// fails with a limit too small to certify it.
#[test]
fn an_undecided_piece_fails_the_replay() {
    let c = case("grazing_undecided", Sweep::Single, Target::Capsule, 0.5e-3);
    let options = ReplayOptions {
        certify: sim::CertifyOptions {
            max_depth: 1,
            ..Default::default()
        },
        ..Default::default()
    };
    let report = sim::replay(&c.scene, &checked(&c.scene, &c.plan), &options).expect("replays");
    assert!(
        matches!(
            report.summary.first_failure,
            Some(sim::FirstFailure::Uncertified { .. })
        ),
        "{:?}",
        report.summary.first_failure
    );
    let bound = report
        .summary
        .first_uncertified
        .expect("an undecided piece");
    assert!(bound.lower_bound_m < MARGIN_M, "{bound:?}");
    assert!(bound.from_tick < bound.to_tick, "{bound:?}");
    // The same with the evaluation budget of one step, then of the whole replay, spent.
    for certify in [
        sim::CertifyOptions {
            max_step_evaluations: 1,
            ..Default::default()
        },
        sim::CertifyOptions {
            max_evaluations: 3,
            ..Default::default()
        },
    ] {
        let options = ReplayOptions {
            certify,
            ..Default::default()
        };
        let report = sim::replay(&c.scene, &checked(&c.scene, &c.plan), &options).expect("replays");
        assert!(
            matches!(
                report.summary.first_failure,
                Some(sim::FirstFailure::Uncertified { .. })
            ),
            "{certify:?}: {:?}",
            report.summary.first_failure
        );
    }
}

/// Subdivided steps are not in the estimate made before the replay: the loop itself stops at
/// `--max-steps` (exit 1 naming the flag), so subdivision cannot grow the work or the records
/// without bound.
#[test]
fn the_replay_loop_stops_at_max_steps() {
    let plan = scratch_file("grazing_max_steps", "keep", "").with_file_name("plan.json");
    let plan = plan.to_str().expect("path");
    // The paper's plan (`replan`): its step counts are the ones below.
    let run = workcell(&["plan", "--strategy", "replan", "--out", plan, "--quiet"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let full = workcell(&["verify", "scenes/paper_workcell.toml", "--plan", plan]);
    assert_eq!(full.code, 0, "{}", full.stderr);
    // 1087 physics steps with subdivision, about 1017 without.
    let run = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        plan,
        "--max-steps",
        "1050",
    ]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stderr.contains("more than 1050 physics steps") && run.stderr.contains("--max-steps"),
        "{}",
        run.stderr
    );
}
