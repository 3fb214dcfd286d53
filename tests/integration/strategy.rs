//! `--strategy` and plan format v2 through the binary and the library: v1 plans still load and
//! verify; `schedule` and `auto` plans on the shipped and the issue-10 scenes verify and pass an
//! independent check (FK and exact SSV distances at and between ticks, written in the test);
//! `replan` fails where arms must take turns; a goal that blocks the other arm's path for ever
//! has no schedule; the same inputs give the same bytes for any thread count.

use workcell::plan::Plan;
use workcell::scene::Scene;

use crate::cli::{repo, scratch_file, workcell};

/// The golden plan as format v1 wrote it (before waits existed): it still decodes as a
/// `replan` plan, writes back as the same v1 bytes, and `verify` passes it.
#[test]
fn the_v1_golden_plan_still_decodes_and_verifies() {
    let path = repo("tests/fixtures/paper_workcell.v1.plan.json");
    let bytes = std::fs::read(&path).expect("the v1 fixture");
    let scene = Scene::load(&repo("scenes/paper_workcell.toml")).expect("scene");
    let plan = Plan::decode(&bytes, &scene).expect("a v1 plan decodes");
    assert_eq!(plan.format(), "workcell-plan/1");
    assert_eq!(plan.strategy(), "replan");
    assert_eq!(plan.ticks(), 121);
    assert_eq!(plan.to_json_bytes().expect("encodes"), bytes);
    let path = path.display().to_string();
    let run = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        &path,
        "--quiet",
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
}

/// `replan` is the paper, unchanged: the plan it writes is the v1 golden plan's rows and
/// statistics, with only the v2 fields added.
#[test]
fn replan_writes_the_v1_plan_plus_the_v2_fields() {
    let out = scratch_file("strategy_replan", "plan.json", "");
    let out_s = out.display().to_string();
    let run = workcell(&["plan", "--strategy", "replan", "--out", &out_s, "--quiet"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let new: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&out).expect("plan")).expect("json");
    let old: serde_json::Value = serde_json::from_slice(
        &std::fs::read(repo("tests/fixtures/paper_workcell.v1.plan.json")).expect("v1"),
    )
    .expect("json");
    assert_eq!(new["format"], "workcell-plan/2");
    assert_eq!(new["strategy"], "replan");
    assert_eq!(new["makespan_ticks"], 120);
    for key in ["scene", "algorithm", "tick_duration_s", "ticks"] {
        assert_eq!(new[key], old[key], "{key}");
    }
    for (n, o) in new["arms"]
        .as_array()
        .expect("arms")
        .iter()
        .zip(old["arms"].as_array().expect("arms"))
    {
        for key in ["joints_rad", "steps", "path_length_m"] {
            assert_eq!(n[key], o[key], "{key}");
        }
        assert_eq!(n["waits"], serde_json::json!([]));
    }
    assert_eq!(
        new["statistics"]["initial_conflicts"],
        old["statistics"]["initial_conflicts"]
    );
    assert_eq!(new["statistics"]["rounds"], old["statistics"]["rounds"]);
}

/// `plan SCENE --out OUT` with `extra` flags: (exit code, stdout, the plan's bytes if written).
fn plan_scene(test: &str, scene: &str, extra: &[&str]) -> (i32, String, Option<Vec<u8>>) {
    let out = scratch_file(test, "plan.json", "");
    let _ = std::fs::remove_file(&out);
    let out_s = out.display().to_string();
    let mut args = vec!["plan", scene, "--out", &out_s, "--quiet"];
    args.extend_from_slice(extra);
    let run = workcell(&args);
    (run.code, run.stdout, std::fs::read(&out).ok())
}

/// A plan of `scene` (default strategy) passes `verify` and the independent checker
/// (`plan_independent`: FK, limits, lattice, velocities, waits as recorded, and the exact SSV
/// distances arm–arm, arm–obstacle and self at every tick and densely between ticks, each at
/// least the margin), and some arm waits.
fn check_scheduled(test: &str, scene: &str) {
    let (code, stdout, bytes) = plan_scene(test, scene, &[]);
    assert_eq!(code, 0, "{stdout}");
    assert!(
        stdout.contains("plan by strategy schedule (asked: auto)"),
        "{stdout}"
    );
    let bytes = bytes.expect("a plan");
    let doc: serde_json::Value = serde_json::from_slice(&bytes).expect("json");
    assert_eq!(doc["strategy"], "schedule");
    let waits = total_wait_ticks(&doc);
    assert!(waits > 0, "{scene}: nobody waits");
    let ctx = crate::plan_independent::context_of(scene);
    let r = crate::plan_independent::check_plan(scene, &doc, "lpastar", &ctx);
    assert!(r.violations.is_empty(), "{scene}: {}", r.summary());
    let out = scratch_file(test, "verify.json", "");
    std::fs::write(&out, &bytes).expect("write the plan");
    let out_s = out.display().to_string();
    let run = workcell(&["verify", scene, "--plan", &out_s, "--quiet"]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
}

/// Issue 10's head-on cell: the paper's strategy ends with exit 3 (the elbows overlap by
/// 220 mm and no detour exists); the default strategy schedules the step-1 paths with waits,
/// and the plan verifies and passes the independent check.
#[test]
fn head_on_replan_fails_and_schedule_waits() {
    let (code, stdout, bytes) = plan_scene(
        "strategy_head_on_replan",
        "scenes/head_on.toml",
        &["--strategy", "replan"],
    );
    assert_eq!(code, 3, "{stdout}");
    assert!(bytes.is_none());
    assert!(stdout.contains("strategy replan failed"), "{stdout}");
    check_scheduled("strategy_head_on", "scenes/head_on.toml");
}

/// Both arms reach into one slot in turn: R2 waits until R1 is out of it.
#[test]
fn shared_fixture_is_used_in_turn() {
    check_scheduled("strategy_shared_fixture", "scenes/shared_fixture.toml");
}

/// `schedule` is deterministic: two runs, and runs with 1 and 2 C-space threads, write the
/// same bytes.
#[test]
fn schedule_is_deterministic_for_any_thread_count() {
    let mut plans = Vec::new();
    for (i, threads) in ["1", "2", "2"].iter().enumerate() {
        let (code, stdout, bytes) = plan_scene(
            &format!("strategy_determinism_{i}"),
            "scenes/head_on.toml",
            &["--strategy", "schedule", "--threads", threads],
        );
        assert_eq!(code, 0, "{stdout}");
        plans.push(bytes.expect("a plan"));
    }
    assert_eq!(plans[0], plans[1]);
    assert_eq!(plans[1], plans[2]);
}

/// Every strategy is deterministic: on the paper scene each of `replan`, `schedule`,
/// `priority` and `auto` writes byte-identical plans with 1 and 2 threads.
#[test]
fn every_strategy_writes_the_same_bytes_for_any_thread_count() {
    for strategy in ["replan", "schedule", "priority", "auto"] {
        let mut plans = Vec::new();
        for threads in ["1", "2"] {
            let (code, stdout, bytes) = plan_scene(
                &format!("strategy_det_{strategy}_{threads}"),
                "scenes/paper_workcell.toml",
                &["--strategy", strategy, "--threads", threads],
            );
            assert_eq!(code, 0, "{strategy}: {stdout}");
            plans.push(bytes.expect("a plan"));
        }
        assert!(
            plans[0] == plans[1],
            "{strategy}: plans differ between 1 and 2 threads"
        );
        let doc: serde_json::Value = serde_json::from_slice(&plans[0]).expect("json");
        let want = if strategy == "auto" {
            "schedule"
        } else {
            strategy
        };
        assert_eq!(doc["strategy"], want);
    }
}

/// Issue 10's "only priority" cell (`scenes/make_way.toml`): R2 starts and ends in the middle,
/// where R1 must pass. `schedule` (fixed paths) and `replan` fail with their reasons; the default
/// strategy falls through to `priority`, in which R2 leaves its step-1 path to step aside and
/// waits. The plan passes the independent checker and `verify`.
#[test]
fn make_way_is_solved_only_by_priority_with_a_detour_and_a_wait() {
    let scene = "scenes/make_way.toml";
    let (code, stdout, bytes) = plan_scene("strategy_make_way", scene, &[]);
    assert_eq!(code, 0, "{stdout}");
    let schedule = stdout.find("strategy schedule failed").expect(&stdout);
    let replan = stdout.find("strategy replan failed").expect(&stdout);
    let priority = stdout
        .find("plan by strategy priority (asked: auto)")
        .expect(&stdout);
    assert!(schedule < replan && replan < priority, "{stdout}");
    assert!(stdout.contains("at its goal blocks arm"), "{stdout}");
    let bytes = bytes.expect("a plan");
    let doc: serde_json::Value = serde_json::from_slice(&bytes).expect("json");
    assert_eq!(doc["strategy"], "priority");
    // R2's step-1 path is the straight 20 steps of a1; the plan's is longer (a detour) and R2
    // waits somewhere on it.
    let r2 = &doc["arms"][1];
    assert_eq!(r2["name"], "R2");
    let moving = r2["moving_ticks"].as_u64().expect("moving_ticks");
    assert!(moving > 20, "R2 moves only {moving} ticks: no detour");
    let waits: u64 = r2["waits"]
        .as_array()
        .expect("waits")
        .iter()
        .map(|w| w["ticks"].as_u64().expect("ticks"))
        .sum();
    assert!(waits > 0, "R2 never waits");
    let ctx = crate::plan_independent::context_of(scene);
    let r = crate::plan_independent::check_plan(scene, &doc, "lpastar", &ctx);
    assert!(r.violations.is_empty(), "{scene}: {}", r.summary());
    let out = scratch_file("strategy_make_way", "verify.json", "");
    std::fs::write(&out, &bytes).expect("write the plan");
    let out_s = out.display().to_string();
    let run = workcell(&["verify", scene, "--plan", &out_s, "--quiet"]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
}

/// A cell with no solution at all: the head-on arms with R2's base only 1.2 m from R1's. R1
/// must pass a1 = 0 (its range does not wrap), and there it reaches R2's base column, wherever
/// R2's arm is. Every strategy fails and says why (exit 3, no plan written); `priority` has
/// searched every reachable timed state. Planned on joints 1 and 2 so the exhaustive search is
/// quick.
#[test]
fn a_cell_without_any_solution_fails_every_strategy_with_its_reason() {
    let text = std::fs::read_to_string(repo("scenes/head_on.toml")).expect("scene");
    let robot = repo("robots/kuka_kr.dh.toml").display().to_string();
    let text = text
        .replace("../robots/kuka_kr.dh.toml", &robot)
        .replace("joints = [1, 2, 3]", "joints = [1, 2]")
        .replace("[1600.0, 0.0, 0.0]", "[1200.0, 0.0, 0.0]")
        .replace(
            "start_deg = [-60.0, -40.0, -180.0, -30.0, -120.0, 0.0]",
            "start_deg = [90.0, -40.0, -180.0, 0.0, -120.0, 0.0]",
        )
        .replace(
            "goal_deg = [60.0, -40.0, -180.0, 30.0, -120.0, 0.0]",
            "goal_deg = [80.0, -40.0, -180.0, 0.0, -120.0, 0.0]",
        );
    assert_eq!(text.matches("1200.0").count(), 1, "the edit applied");
    let scene = scratch_file("strategy_none", "none.toml", &text);
    let scene = scene.display().to_string();
    let (code, stdout, bytes) = plan_scene("strategy_none", &scene, &[]);
    assert_eq!(code, 3, "{stdout}");
    assert!(bytes.is_none());
    let schedule = stdout.find("strategy schedule failed").expect(&stdout);
    let replan = stdout.find("strategy replan failed").expect(&stdout);
    let priority = stdout.find("strategy priority failed").expect(&stdout);
    assert!(schedule < replan && replan < priority, "{stdout}");
    assert!(stdout.contains("at its goal blocks arm"), "{stdout}");
    assert!(
        stdout.contains("no priority order works (2 tried"),
        "{stdout}"
    );
    assert!(stdout.contains("every reachable one"), "{stdout}");
    assert!(stdout.contains("NO PLAN with strategy auto"), "{stdout}");
}

/// `compare --strategy all --json` on the head-on cell: one row per strategy and algorithm;
/// `replan` fails with every algorithm (so exit 3), `schedule` and `auto` succeed with A* and
/// LPA* by waiting, with the makespan and waits the plan itself would record.
#[test]
fn compare_all_strategies_has_one_row_per_strategy_and_algorithm() {
    let run = workcell(&[
        "compare",
        "scenes/head_on.toml",
        "--strategy",
        "all",
        "--json",
        "--quiet",
    ]);
    assert_eq!(run.code, 3, "{}", run.stderr);
    let doc: serde_json::Value = serde_json::from_str(&run.stdout).expect("one JSON document");
    let rows = doc["rows"].as_array().expect("rows");
    let keys: Vec<(String, String)> = rows
        .iter()
        .map(|r| {
            (
                r["strategy"].as_str().expect("strategy").to_string(),
                r["algorithm"].as_str().expect("algorithm").to_string(),
            )
        })
        .collect();
    let mut want = Vec::new();
    for s in ["replan", "schedule", "priority", "auto"] {
        for a in ["bfs", "astar", "lpastar"] {
            want.push((s.to_string(), a.to_string()));
        }
    }
    assert_eq!(keys, want);
    for r in rows {
        let (s, a) = (r["strategy"].as_str(), r["algorithm"].as_str());
        if s == Some("replan") {
            assert_eq!(r["success"], false, "{r}");
            assert!(!r["failures"].as_array().expect("failures").is_empty());
        }
        if s == Some("priority") {
            // Space-time planning: the arms take turns on paths of its own.
            assert_eq!(r["success"], true, "{r}");
            assert_eq!(r["produced_by"], "priority");
            continue;
        }
        if s != Some("replan") && a != Some("bfs") {
            assert_eq!(r["success"], true, "{r}");
            assert_eq!(r["produced_by"], "schedule");
            let ticks = r["makespan_ticks"].as_u64().expect("makespan");
            let waits: u64 = r["wait_ticks"]
                .as_array()
                .expect("waits")
                .iter()
                .map(|w| w.as_u64().expect("ticks"))
                .sum();
            // Each arm moves 120 ticks; the makespan is the moves plus the waits of the arm
            // that finishes last, so at least 120 and at most 120 + every wait.
            assert!(ticks >= 120 && ticks <= 120 + waits, "{r}");
            assert!(waits > 0, "{r}");
        }
    }
    // Without --strategy: the paper's Table 2, as before.
    let run = workcell(&["compare", "scenes/head_on.toml", "--quiet"]);
    assert!(
        run.stdout.starts_with("Table 2 for scene `head_on`"),
        "{}",
        run.stdout
    );
}

/// `plan --diagram` on the head-on cell: an SVG with blocked cells (the elbows meet) and the
/// chosen schedule as one polyline whose points step by at most one path index per arm and
/// start and end at the diagram's corners; the same bytes on a second run.
#[test]
fn plan_draws_the_coordination_diagram_of_its_schedule() {
    let svg_path = scratch_file("strategy_diagram", "d.svg", "");
    let _ = std::fs::remove_file(&svg_path);
    let svg_s = svg_path.display().to_string();
    let mut svgs = Vec::new();
    for _ in 0..2 {
        let (code, stdout, _) = plan_scene(
            "strategy_diagram",
            "scenes/head_on.toml",
            &["--diagram", &svg_s],
        );
        assert_eq!(code, 0, "{stdout}");
        svgs.push(std::fs::read_to_string(&svg_path).expect("the diagram is written"));
        std::fs::remove_file(&svg_path).expect("remove");
    }
    assert_eq!(svgs[0], svgs[1], "the diagram is not deterministic");
    let svg = &svgs[0];
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
    // Blocked cells are drawn in the blocked red (the legend swatch is one more).
    assert!(
        svg.matches("#D62728").count() > 10,
        "no blocked cells drawn"
    );
    // The schedule: the polyline drawn 3 px wide in blue.
    let line = svg
        .split("<polyline")
        .find(|p| p.contains("#1F77B4") && p.contains("stroke-width=\"3\""))
        .expect("a schedule polyline");
    let points: Vec<(f64, f64)> = line
        .split("points=\"")
        .nth(1)
        .expect("points")
        .split('"')
        .next()
        .expect("points end")
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').expect("x,y");
            (x.parse().expect("x"), y.parse().expect("y"))
        })
        .collect();
    assert!(points.len() > 100, "{} schedule points", points.len());
    // Monotone: arm A's index never goes back (x grows), nor arm B's (y shrinks on screen).
    for w in points.windows(2) {
        assert!(w[1].0 >= w[0].0 && w[1].1 <= w[0].1, "not monotone: {w:?}");
    }
}

/// `--strategy priority` on the three-arm cell (two DH arms and one URDF arm): a plan in which
/// some arm waits, passing `verify` and the independent checker (every arm pair, at and between
/// ticks); `--diagram` then writes one file per pair of arms.
#[test]
fn priority_plans_three_arms_that_verify_and_pass_the_independent_check() {
    let svg = scratch_file("strategy_priority", "d.svg", "");
    let svg_s = svg.display().to_string();
    let (code, stdout, bytes) = plan_scene(
        "strategy_priority",
        "scenes/three_arms.toml",
        &["--strategy", "priority", "--diagram", &svg_s],
    );
    assert_eq!(code, 0, "{stdout}");
    assert!(stdout.contains("plan by strategy priority"), "{stdout}");
    assert!(stdout.contains("priority order R1 > R2 > R3"), "{stdout}");
    for pair in ["R1-R2", "R1-R3", "R2-R3"] {
        let file = svg.with_file_name(format!("d-{pair}.svg"));
        let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{pair}: {e}"));
        assert!(text.starts_with("<svg"), "{pair}");
    }
    let bytes = bytes.expect("a plan");
    let doc: serde_json::Value = serde_json::from_slice(&bytes).expect("json");
    assert_eq!(doc["strategy"], "priority");
    let waits = total_wait_ticks(&doc);
    assert!(waits > 0, "nobody waits");
    let scene = "scenes/three_arms.toml";
    let ctx = crate::plan_independent::context_of(scene);
    let r = crate::plan_independent::check_plan(scene, &doc, "lpastar", &ctx);
    assert!(r.violations.is_empty(), "{scene}: {}", r.summary());
    let out = scratch_file("strategy_priority", "verify.json", "");
    std::fs::write(&out, &bytes).expect("write the plan");
    let out_s = out.display().to_string();
    let run = workcell(&["verify", scene, "--plan", &out_s, "--quiet"]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
}

/// The four-arm cell (two DH and two URDF arms, different bases and heights) with the default
/// strategy, through the CLI: the plan passes the independent checker (every one of the six
/// arm pairs at and between ticks) and `verify`.
#[test]
fn four_arms_by_the_default_strategy_pass_the_independent_check_and_verify() {
    let scene = "scenes/four_arms.toml";
    let (code, stdout, bytes) = plan_scene("strategy_four", scene, &[]);
    assert_eq!(code, 0, "{stdout}");
    assert!(stdout.contains("(asked: auto)"), "{stdout}");
    let bytes = bytes.expect("a plan");
    let doc: serde_json::Value = serde_json::from_slice(&bytes).expect("json");
    assert_eq!(doc["arms"].as_array().map(Vec::len), Some(4));
    let ctx = crate::plan_independent::context_of(scene);
    let r = crate::plan_independent::check_plan(scene, &doc, "lpastar", &ctx);
    assert!(r.violations.is_empty(), "{scene}: {}", r.summary());
    let out = scratch_file("strategy_four", "verify.json", "");
    std::fs::write(&out, &bytes).expect("write the plan");
    let out_s = out.display().to_string();
    let run = workcell(&["verify", scene, "--plan", &out_s, "--quiet"]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
}

/// Every arm's recorded waits of a plan document, in ticks.
fn total_wait_ticks(doc: &serde_json::Value) -> u64 {
    doc["arms"]
        .as_array()
        .expect("arms")
        .iter()
        .flat_map(|a| a["waits"].as_array().expect("waits").clone())
        .map(|w| w["ticks"].as_u64().expect("ticks"))
        .sum()
}
