//! The planner on real scenes: the paper's premise (independent paths collide), coordinated
//! paths clear at every tick and between ticks (checked by dense sampling, independently of the
//! planner's certification bound), plan files, Table 2, and the no-path exit code.

use std::path::Path;

use workcell::collision::PosedArm;
use workcell::coordination::{Algorithm, ArmPath, Options, Outcome, coordinate};
use workcell::cspace::{BuildOptions, CSpace};
use workcell::geometry::distance_ssv_ssv;
use workcell::scene::Scene;

use crate::cli::{repo, scratch_file, workcell};

fn paper() -> Scene {
    Scene::load(&repo("scenes/paper_workcell.toml")).expect("paper scene loads")
}

fn cspaces(scene: &Scene) -> Vec<CSpace> {
    (0..scene.arms.len())
        .map(|i| {
            CSpace::build(
                scene,
                i,
                &BuildOptions {
                    threads: 2,
                    ..BuildOptions::default()
                },
            )
            .expect("C-space builds")
        })
        .collect()
}

fn at(p: &ArmPath, t: usize) -> &[f64] {
    &p.configurations[t.min(p.configurations.len() - 1)]
}

fn min_distance(a: &PosedArm, b: &PosedArm) -> f64 {
    let mut d = f64::INFINITY;
    for x in &a.ssvs {
        for y in &b.ssvs {
            d = d.min(distance_ssv_ssv(x, y).distance);
        }
    }
    d
}

/// Dense sampling of every step of both arms (and of each arm against the obstacles): the
/// smallest clearance seen, arm–arm and arm–obstacle.
fn sampled_clearances(scene: &Scene, paths: &[ArmPath], samples: usize) -> (f64, f64) {
    let ticks = paths
        .iter()
        .map(|p| p.configurations.len())
        .max()
        .unwrap_or(0);
    let (mut arm_arm, mut obstacle) = (f64::INFINITY, f64::INFINITY);
    for t in 0..ticks.saturating_sub(1) {
        for k in 0..=samples {
            let s = k as f64 / samples as f64;
            let posed: Vec<PosedArm> = paths
                .iter()
                .zip(&scene.arms)
                .map(|(p, arm)| {
                    let (q0, q1) = (at(p, t), at(p, t + 1));
                    let q: Vec<f64> = q0.iter().zip(q1).map(|(a, b)| a + (b - a) * s).collect();
                    PosedArm::new(arm, &q).expect("pose")
                })
                .collect();
            arm_arm = arm_arm.min(min_distance(&posed[0], &posed[1]));
            for p in &posed {
                for o in &scene.obstacles {
                    for x in &p.ssvs {
                        obstacle = obstacle.min(distance_ssv_ssv(x, &o.ssv).distance);
                    }
                }
            }
        }
    }
    (arm_arm, obstacle)
}

#[test]
fn paper_scene_step1_paths_collide_and_every_algorithm_coordinates_them() {
    let scene = paper();
    let cs = cspaces(&scene);
    let mut final_lengths = Vec::new();
    for alg in Algorithm::ALL {
        let report = coordinate(&scene, &cs, alg, &Options::default());
        final_lengths.push(
            report
                .stats
                .iter()
                .map(|s| s.final_length_m)
                .collect::<Vec<_>>(),
        );
        let Outcome::Planned {
            initial,
            paths,
            initial_conflicts,
            ..
        } = &report.outcome
        else {
            panic!("{alg}: not planned: {:?}", report.outcome);
        };
        // The paper's premise, for the searches that minimise Cartesian length. BFS minimises
        // steps only, and its step-1 paths in this scene happen to pass each other.
        let (initial_arm_arm, _) = sampled_clearances(&scene, initial, 4);
        if alg != Algorithm::Bfs {
            assert!(
                !initial_conflicts.is_empty(),
                "{alg}: the step-1 paths should collide"
            );
            assert!(
                initial_arm_arm < scene.safety_margin_m,
                "{alg}: step-1 paths are {initial_arm_arm} m apart, expected a conflict"
            );
            assert!(
                report.stats.iter().any(|s| s.replanning_cycles > 0),
                "{alg}: no replanning"
            );
        } else {
            assert_eq!(
                initial_conflicts.is_empty(),
                initial_arm_arm >= scene.safety_margin_m
            );
        }
        let (arm_arm, obstacle) = sampled_clearances(&scene, paths, 16);
        assert!(
            arm_arm >= scene.safety_margin_m,
            "{alg}: arms {arm_arm} m apart"
        );
        assert!(
            obstacle >= scene.safety_margin_m,
            "{alg}: obstacle at {obstacle} m"
        );
        for (p, arm) in paths.iter().zip(&scene.arms) {
            assert_eq!(
                p.configurations.first().map(Vec::as_slice),
                Some(arm.start_rad.as_slice())
            );
            assert_eq!(
                p.configurations.last().map(Vec::as_slice),
                Some(arm.goal_rad.as_slice())
            );
        }
    }
}

#[test]
fn plan_command_writes_a_reproducible_plan() {
    let out1 = scratch_file("plan_reproducible", "a.json", "");
    let out2 = scratch_file("plan_reproducible", "b.json", "");
    for out in [&out1, &out2] {
        let run = workcell(&[
            "plan",
            "--quiet",
            "--algorithm",
            "lpastar",
            "--out",
            &out.display().to_string(),
        ]);
        assert_eq!(
            run.code, 0,
            "stdout:\n{}\nstderr:\n{}",
            run.stdout, run.stderr
        );
    }
    let a = std::fs::read(&out1).expect("plan a");
    let b = std::fs::read(&out2).expect("plan b");
    assert!(!a.is_empty());
    assert_eq!(a, b, "the same scene must give byte-identical plans");
    let doc: serde_json::Value = serde_json::from_slice(&a).expect("plan is JSON");
    assert_eq!(doc["format"], "workcell-plan/2");
    assert_eq!(doc["arms"].as_array().map(Vec::len), Some(2));
    let ticks = doc["ticks"].as_u64().expect("ticks") as usize;
    for arm in doc["arms"].as_array().expect("arms") {
        assert_eq!(arm["joints_rad"].as_array().map(Vec::len), Some(ticks));
    }
    assert!(doc["tick_duration_s"].as_f64().expect("tick") > 0.0);
    let text = std::fs::read_to_string(repo("scenes/paper_workcell.toml")).expect("scene");
    assert_eq!(
        doc["scene"]["sha256"],
        workcell::plan::sha256_hex(text.as_bytes())
    );
}

#[test]
fn compare_json_has_three_algorithms_for_both_robots() {
    let run = workcell(&["compare", "--quiet", "--json"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let doc: serde_json::Value = serde_json::from_str(&run.stdout).expect("json");
    let rows = doc["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 6);
    for (row, (alg, robot)) in rows.iter().zip(
        ["bfs", "bfs", "astar", "astar", "lpastar", "lpastar"]
            .iter()
            .zip(["R1", "R2", "R1", "R2", "R1", "R2"]),
    ) {
        assert_eq!(row["algorithm"], *alg);
        assert_eq!(row["robot"], robot);
        assert_eq!(row["outcome"], "planned");
        assert!(row["nodes_searched_initial"].as_u64().expect("n") > 0);
    }
}

#[test]
fn unsolvable_scene_exits_3() {
    // A wall across the cell at y = 0 in front of R1: joint 1 cannot wrap around (its range is
    // [-180, 150] deg), so R1 cannot get from y > 0 to y < 0.
    let text = std::fs::read_to_string(repo("scenes/paper_workcell.toml"))
        .expect("scene")
        .replace("../robots/", &format!("{}/", repo("robots").display()));
    let text = format!(
        "{text}\n[[platform]]\nname = \"wall\"\ncenter_mm = [1000.0, 0.0, 700.0]\nrpy_deg = [90.0, 0.0, 0.0]\nhalf_extents_mm = [650.0, 700.0]\nradius_mm = 10.0\n"
    );
    let path = scratch_file("unsolvable", "scene.toml", &text);
    let run = workcell(&[
        "plan",
        "--quiet",
        &path.display().to_string(),
        "--out",
        &Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("unsolvable/plan.json")
            .display()
            .to_string(),
    ]);
    assert_eq!(
        run.code, 3,
        "stdout:\n{}\nstderr:\n{}",
        run.stdout, run.stderr
    );
    assert!(run.stdout.contains("NO PATH"), "{}", run.stdout);
    assert!(run.stderr.contains("no path found"), "{}", run.stderr);
}

#[test]
fn cspace_export_writes_one_point_cloud_per_arm() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cspace_export");
    let _ = std::fs::remove_dir_all(&dir);
    let plan = dir.join("plan.json");
    let run = workcell(&[
        "plan",
        "--quiet",
        "--algorithm",
        "astar",
        "--out",
        &plan.display().to_string(),
        "--cspace-out",
        &dir.display().to_string(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let scene = paper();
    for (arm, cs) in scene.arms.iter().zip(cspaces(&scene)) {
        let bytes = std::fs::read(dir.join(format!("{}.ply", arm.name))).expect("ply written");
        let header_end = bytes
            .windows(11)
            .position(|w| w == b"end_header\n")
            .expect("a PLY header");
        let header = String::from_utf8_lossy(&bytes[..header_end]);
        assert!(header.starts_with("ply\n"), "{header}");
        let count: usize = header
            .lines()
            .find_map(|l| l.strip_prefix("element vertex "))
            .and_then(|n| n.trim().parse().ok())
            .expect("vertex count");
        assert_eq!(count, cs.stats.free, "{}", arm.name);
    }
}
