//! The binary's `inspect --json` and `check --json` documents against computations written here
//! from the paper alone: Table 1 as the literal DH matrix of section 3.1.2 in plain `f64` arrays,
//! link shapes read from `robots/kuka_kr.dh.toml` as plain TOML tables, and distances by
//! projection, dense sampling and golden-section search. No crate code is called, so a bug shared
//! by the loaders, the kinematics and the distance kernels cannot cancel itself out. That
//! reference code lives in `reference` (shared with `plan_independent`).

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use super::cli::{repo, scratch_file, workcell};
use super::reference::*;

// ---------------------------------------------------------------------------------------------
// Reading and checking the JSON documents.

fn f(v: &Value, what: &str) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("{what}: not a number: {v}"))
}

fn v3(v: &Value, what: &str) -> V3 {
    std::array::from_fn(|k| f(&v[k], what))
}

fn m4(v: &Value, what: &str) -> M4 {
    std::array::from_fn(|r| std::array::from_fn(|c| f(&v[r][c], what)))
}

fn s<'a>(v: &'a Value, what: &str) -> &'a str {
    v.as_str()
        .unwrap_or_else(|| panic!("{what}: not a string: {v}"))
}

fn arr<'a>(v: &'a Value, what: &str) -> &'a Vec<Value> {
    v.as_array()
        .unwrap_or_else(|| panic!("{what}: not an array: {v}"))
}

#[track_caller]
fn assert_close(label: &str, what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{label}: {what}: got {got:.15e}, expected {want:.15e} (diff {:.3e} > {tol:.0e})",
        got - want
    );
}

#[track_caller]
fn assert_close3(label: &str, what: &str, got: V3, want: V3, tol: f64) {
    let d = norm(sub(got, want));
    assert!(
        d <= tol,
        "{label}: {what}: got {got:?}, expected {want:?} (|diff| {d:.3e} > {tol:.0e})"
    );
}

#[track_caller]
fn assert_frame(label: &str, what: &str, got: &Value, want: &M4) {
    let m = m4(&got["matrix"], what);
    for r in 0..4 {
        for c in 0..4 {
            assert_close(
                label,
                &format!("{what} matrix[{r}][{c}]"),
                m[r][c],
                want[r][c],
                1e-9,
            );
        }
    }
    assert_close3(
        label,
        &format!("{what} translation_m"),
        v3(&got["translation_m"], what),
        origin(want),
        1e-9,
    );
}

/// A world-frame SSV of a JSON document as a `Vol`. Rectangles are rebuilt from their corners
/// (and the corners checked against `center_m`, `axes`, `half_extents_m`).
fn vol_from_json(j: &Value, label: &str) -> Vol {
    let name = s(&j["name"], "ssv name").to_string();
    let what = format!("ssv `{name}`");
    let pts: Vec<V3> = arr(&j["points_m"], &what)
        .iter()
        .map(|p| v3(p, &what))
        .collect();
    let prim = match s(&j["kind"], &what) {
        "point" => {
            assert_eq!(pts.len(), 1, "{label}: {what}");
            Prim::Point(pts[0])
        }
        "line" => {
            assert_eq!(pts.len(), 2, "{label}: {what}");
            Prim::Seg(pts[0], pts[1])
        }
        "rect" => {
            assert_eq!(pts.len(), 4, "{label}: {what}");
            let c = scale(add(add(pts[0], pts[1]), add(pts[2], pts[3])), 0.25);
            let half_u = scale(sub(pts[0], pts[1]), 0.5);
            let half_v = scale(sub(pts[0], pts[3]), 0.5);
            let h = [norm(half_u), norm(half_v)];
            let unit = |w: V3, n: f64| if n > 0.0 { scale(w, 1.0 / n) } else { [0.0; 3] };
            let (u, v) = (unit(half_u, h[0]), unit(half_v, h[1]));
            assert!(
                dot(u, v).abs() < 1e-9,
                "{label}: {what}: corners are not a rectangle"
            );
            assert_close3(
                label,
                &format!("{what} center_m"),
                v3(&j["center_m"], &what),
                c,
                1e-9,
            );
            for k in 0..2 {
                assert_close(
                    label,
                    &format!("{what} half_extents_m[{k}]"),
                    f(&j["half_extents_m"][k], &what),
                    h[k],
                    1e-9,
                );
            }
            if h[0] > 0.0 && h[1] > 0.0 {
                assert_close3(
                    label,
                    &format!("{what} axes[0]"),
                    v3(&j["axes"][0], &what),
                    u,
                    1e-9,
                );
                assert_close3(
                    label,
                    &format!("{what} axes[1]"),
                    v3(&j["axes"][1], &what),
                    v,
                    1e-9,
                );
            }
            Prim::Rect { c, u, v, h }
        }
        other => panic!("{label}: {what}: unknown kind {other}"),
    };
    Vol {
        name,
        prim,
        radius: f(&j["radius_m"], &what),
    }
}

/// The posed SSVs of a `pose` object against the shapes placed by `frames`.
fn check_posed_ssvs(label: &str, pose: &Value, model: &ArmModel, frames: &Fk) {
    let ssvs = arr(&pose["ssvs"], "pose.ssvs");
    assert_eq!(ssvs.len(), model.shapes.len(), "{label}: number of ssvs");
    for (j, shape) in ssvs.iter().zip(&model.shapes) {
        let got = vol_from_json(j, label);
        let what = format!("ssv `{}`", shape.name);
        assert_eq!(got.name, shape.name, "{label}: shape order");
        assert_close(
            label,
            &format!("{what} radius_m"),
            got.radius,
            shape.radius_m,
            1e-12,
        );
        let world_from_link = &frames.link[shape.link];
        match (&shape.body, &got.prim) {
            (BodyShape::Point(c), Prim::Point(g)) => {
                assert_close3(label, &what, *g, apply(world_from_link, *c), 1e-9);
            }
            (BodyShape::Line(a, b), Prim::Seg(ga, gb)) => {
                let (wa, wb) = (apply(world_from_link, *a), apply(world_from_link, *b));
                // The segment as a set: either end order.
                let fwd = norm(sub(*ga, wa)).max(norm(sub(*gb, wb)));
                let rev = norm(sub(*ga, wb)).max(norm(sub(*gb, wa)));
                assert!(
                    fwd.min(rev) <= 1e-9,
                    "{label}: {what}: got {ga:?}-{gb:?}, expected {wa:?}-{wb:?}"
                );
            }
            (want, got) => panic!("{label}: {what}: kind {got:?}, expected {want:?}"),
        }
    }
}

/// Frames, shapes, Jacobian and determinant of one `inspect --json` document.
fn check_inspect_doc(label: &str, doc: &Value, q_deg: &[f64; 6], model: &ArmModel) {
    let q: [f64; 6] = std::array::from_fn(|i| q_deg[i].to_radians());
    for (i, x) in arr(&doc["joints_rad"], "joints_rad").iter().enumerate() {
        assert_close(label, &format!("joints_rad[{i}]"), f(x, "q"), q[i], 1e-12);
    }
    let frames = fk(&I4, &q);
    let pose = &doc["pose"];
    let dh = arr(&pose["dh_frames"], "dh_frames");
    assert_eq!(dh.len(), 7, "{label}: dh_frames");
    for (i, frame) in dh.iter().enumerate() {
        assert_frame(label, &format!("dh_frames[{i}]"), frame, &frames.dh[i]);
    }
    let links = arr(&pose["link_frames"], "link_frames");
    assert_eq!(links.len(), 7, "{label}: link_frames");
    for (i, frame) in links.iter().enumerate() {
        assert_frame(label, &format!("link_frames[{i}]"), frame, &frames.link[i]);
    }
    assert_frame(label, "flange", &pose["flange"], &frames.dh[6]);
    check_posed_ssvs(label, pose, model, &frames);

    let jac: Vec<Vec<f64>> = arr(&doc["jacobian"], "jacobian")
        .iter()
        .map(|row| arr(row, "row").iter().map(|x| f(x, "jacobian")).collect())
        .collect();
    assert_eq!(jac.len(), 6, "{label}: jacobian rows");
    let fd = jacobian_fd(&I4, &q);
    let closed = jacobian_closed(&frames);
    for r in 0..6 {
        assert_eq!(jac[r].len(), 6, "{label}: jacobian row {r}");
        for c in 0..6 {
            let what = format!("jacobian[{r}][{c}]");
            assert_close(
                label,
                &format!("{what} vs finite differences"),
                jac[r][c],
                fd[r][c],
                1e-6,
            );
            assert_close(
                label,
                &format!("{what} vs closed form"),
                jac[r][c],
                closed[r][c],
                1e-9,
            );
        }
    }
    let sing = &doc["singularity"];
    assert!(sing.is_object(), "{label}: the KUKA has a spherical wrist");
    let det_fd = det6(fd);
    let det = det6(closed);
    assert_close(
        label,
        "det_j vs LU of the FD Jacobian",
        f(&sing["det_j"], "det"),
        det_fd,
        1e-6,
    );
    assert_close(
        label,
        "det_j vs LU of the closed-form Jacobian",
        f(&sing["det_j"], "det"),
        det,
        1e-9,
    );
    assert_close(
        label,
        "manipulability",
        f(&sing["manipulability"], "m"),
        det.abs(),
        1e-9,
    );
}

fn inspect_json(robot: &str, q_deg: &[f64; 6]) -> (Value, String) {
    let q: Vec<String> = q_deg.iter().map(|x| format!("{x}")).collect();
    let arg = format!("--joints-deg={}", q.join(","));
    let run = workcell(&["inspect", robot, &arg, "--json"]);
    assert_eq!(
        run.code, 0,
        "inspect {robot} {arg}: exit {}\n{}",
        run.code, run.stderr
    );
    let doc = serde_json::from_str(&run.stdout)
        .unwrap_or_else(|e| panic!("inspect {robot} {arg}: stdout is not one JSON document: {e}"));
    (doc, arg)
}

/// 200 seeded random configurations plus the limit corners and a wrist singularity, each through
/// both robot files: frames to 1e-9, Jacobian to 1e-6 of central differences of Table 1 and
/// det J to Gaussian elimination.
#[test]
fn inspect_json_matches_table_1_forward_kinematics_jacobian_and_det() {
    let model = read_arm_model();
    let seed = 0x1de9_0001_u64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut configs: Vec<[f64; 6]> = vec![
        std::array::from_fn(|i| LIMITS_DEG[i].0),
        std::array::from_fn(|i| LIMITS_DEG[i].1),
        [10.0, -40.0, -180.0, 20.0, 0.0, 30.0], // θ5 = 0: wrist singular, det J = 0
        [10.0, -40.0, -90.0, 20.0, -60.0, 30.0], // θ3 = -90°: elbow folded, det J = 0
    ];
    for _ in 0..200 {
        configs.push(std::array::from_fn(|i| {
            rng.random_range(LIMITS_DEG[i].0..=LIMITS_DEG[i].1)
        }));
    }
    let mut runs = 0;
    for (case, q_deg) in configs.iter().enumerate() {
        for robot in ["robots/kuka_kr.dh.toml", "robots/kuka_kr.urdf"] {
            let (doc, arg) = inspect_json(robot, q_deg);
            let label = format!("seed {seed:#x} case {case}: inspect {robot} {arg}");
            check_inspect_doc(&label, &doc, q_deg, &model);
            runs += 1;
        }
    }
    assert_eq!(runs, 2 * 204);
}

/// The same volume: equal radius and equal point sets (segment ends and rectangle corners in
/// any order).
fn assert_same_vol(label: &str, got: &Vol, want: &Vol) {
    let what = format!("obstacle `{}`", want.name);
    assert_close(
        label,
        &format!("{what} radius"),
        got.radius,
        want.radius,
        1e-12,
    );
    let points = |p: &Prim| -> Vec<V3> {
        match p {
            Prim::Point(c) => vec![*c],
            Prim::Seg(a, b) => vec![*a, *b],
            Prim::Rect { c, u, v, h } => rect_corners(*c, *u, *v, *h).to_vec(),
        }
    };
    let (g, w) = (points(&got.prim), points(&want.prim));
    assert_eq!(g.len(), w.len(), "{label}: {what}: kind");
    for p in &w {
        assert!(
            g.iter().any(|x| norm(sub(*x, *p)) <= 1e-9),
            "{label}: {what}: expected point {p:?} not among {g:?}"
        );
    }
}

/// Counts what `check_check_doc` verified, for the final sanity assertion.
#[derive(Debug, Default)]
struct Tally {
    endpoints: usize,
    clearances: usize,
    pair_distances: usize,
    /// Reported clearances below zero (volumes overlap) and those whose cores meet.
    overlaps: usize,
    cores_meet: usize,
    /// Largest |reported - recomputed| distance (m).
    max_error_m: f64,
}

impl Tally {
    fn add(&mut self, t: &Tally) {
        self.endpoints += t.endpoints;
        self.clearances += t.clearances;
        self.pair_distances += t.pair_distances;
        self.overlaps += t.overlaps;
        self.cores_meet += t.cores_meet;
        self.max_error_m = self.max_error_m.max(t.max_error_m);
    }
}

/// One reported clearance: the distance is the minimum over `pairs`, the named pair attains it,
/// the witnesses lie on the two surfaces and, when apart, span the distance.
fn check_clearance(
    label: &str,
    c: &Value,
    pairs: &[(&Vol, &Vol, String, String)],
    tally: &mut Tally,
) -> f64 {
    let (a, b) = (s(&c["a"], "a"), s(&c["b"], "b"));
    let label = format!("{label}: clearance {a} <-> {b}");
    let reported = f(&c["distance_m"], "distance_m");
    let dists: Vec<f64> = pairs
        .iter()
        .map(|(x, y, ..)| signed_distance(x, y))
        .collect();
    tally.pair_distances += dists.len();
    tally.clearances += 1;
    let min = dists.iter().copied().fold(f64::INFINITY, f64::min);
    tally.max_error_m = tally.max_error_m.max((reported - min).abs());
    tally.overlaps += usize::from(reported < 0.0);
    assert_close(
        &label,
        "distance_m vs the minimum over all pairs",
        reported,
        min,
        1e-7,
    );
    let k = pairs
        .iter()
        .position(|(_, _, na, nb)| na == a && nb == b)
        .unwrap_or_else(|| panic!("{label}: the named pair is not one of the candidate pairs"));
    assert_close(
        &label,
        "the named pair's own distance vs the minimum",
        dists[k],
        min,
        1e-7,
    );
    let (va, vb) = (pairs[k].0, pairs[k].1);
    let wa = v3(&c["witness_a_m"], "witness_a_m");
    let wb = v3(&c["witness_b_m"], "witness_b_m");
    let core = core_distance(&va.prim, &vb.prim);
    if core > 1e-9 {
        let on_a = point_prim_distance(&va.prim, wa);
        let on_b = point_prim_distance(&vb.prim, wb);
        assert_close(
            &label,
            "witness_a on the surface of a",
            on_a,
            va.radius,
            1e-7,
        );
        assert_close(
            &label,
            "witness_b on the surface of b",
            on_b,
            vb.radius,
            1e-7,
        );
        if reported > 0.0 {
            assert_close(
                &label,
                "|witness_a - witness_b|",
                norm(sub(wa, wb)),
                reported,
                1e-7,
            );
            let a_to_b = point_prim_distance(&vb.prim, wa) - vb.radius;
            let b_to_a = point_prim_distance(&va.prim, wb) - va.radius;
            assert_close(&label, "witness_a's distance to b", a_to_b, reported, 1e-7);
            assert_close(&label, "witness_b's distance to a", b_to_a, reported, 1e-7);
        }
    } else {
        // Cores meet: both witnesses are the common core point.
        tally.cores_meet += 1;
        for (w, n) in [(wa, "witness_a"), (wb, "witness_b")] {
            assert!(
                point_prim_distance(&va.prim, w) <= 1e-7
                    && point_prim_distance(&vb.prim, w) <= 1e-7,
                "{label}: {n} {w:?} is not on both cores"
            );
        }
    }
    reported
}

/// Everything numeric in one `check --json` document against the scene file `scene_text`.
fn check_check_doc(label: &str, doc: &Value, scene_text: &str, model: &ArmModel) -> Tally {
    let scene: toml::Table = scene_text.parse().expect("scene is toml");
    let margin = num(&scene["safety_margin_mm"], "safety_margin_mm") * 1e-3;
    assert_close(
        label,
        "safety_margin_m",
        f(&doc["scene"]["safety_margin_m"], "m"),
        margin,
        1e-15,
    );
    let arms: Vec<SceneArm> = scene["arm"]
        .as_array()
        .expect("arms")
        .iter()
        .map(|a| {
            let robot = a["robot"].as_str().expect("robot");
            assert!(
                robot.ends_with("kuka_kr.dh.toml") || robot.ends_with("kuka_kr.urdf"),
                "{label}: this test models only the shipped KUKA, not {robot}"
            );
            SceneArm {
                name: a["name"].as_str().expect("name").to_string(),
                world_from_base: pose_mm_rpy(opt3(a, "base_xyz_mm"), opt3(a, "base_rpy_deg")),
                start_deg: joints6(&a["start_deg"], "start_deg"),
                goal_deg: joints6(&a["goal_deg"], "goal_deg"),
            }
        })
        .collect();
    let doc_arms = arr(&doc["arms"], "arms");
    assert_eq!(doc_arms.len(), arms.len(), "{label}: arms");
    for (d, a) in doc_arms.iter().zip(&arms) {
        assert_eq!(s(&d["name"], "name"), a.name, "{label}: arm order");
        assert_frame(
            label,
            &format!("arm {} world_from_base", a.name),
            &d["world_from_base"],
            &a.world_from_base,
        );
    }

    let obstacles: Vec<Vol> = arr(&doc["obstacles"], "obstacles")
        .iter()
        .map(|o| vol_from_json(&o["ssv"], label))
        .collect();
    let from_file = scene_obstacles(&scene);
    assert_eq!(obstacles.len(), from_file.len(), "{label}: obstacles");
    for (g, w) in obstacles.iter().zip(&from_file) {
        assert_eq!(g.name, w.name, "{label}: obstacle order");
        assert_same_vol(label, g, w);
    }

    let endpoints = arr(&doc["endpoints"], "endpoints");
    assert_eq!(endpoints.len(), 2 * arms.len(), "{label}: endpoints");
    // World volumes of each (arm, endpoint), read from the document.
    let mut posed: BTreeMap<(String, String), Vec<Vol>> = BTreeMap::new();
    for e in endpoints {
        let vols = arr(&e["pose"]["ssvs"], "ssvs")
            .iter()
            .map(|j| vol_from_json(j, label))
            .collect();
        posed.insert(
            (
                s(&e["arm"], "arm").to_string(),
                s(&e["endpoint"], "endpoint").to_string(),
            ),
            vols,
        );
    }

    let mut tally = Tally::default();
    let mut below_margin = false;
    let mut singular = false;
    for e in endpoints {
        let (arm_name, endpoint) = (s(&e["arm"], "arm"), s(&e["endpoint"], "endpoint"));
        let label = format!("{label}: {arm_name} at {endpoint}");
        let (ai, arm) = arms
            .iter()
            .enumerate()
            .find(|(_, a)| a.name == arm_name)
            .unwrap_or_else(|| panic!("{label}: unknown arm"));
        let q_deg = match endpoint {
            "start" => arm.start_deg,
            "goal" => arm.goal_deg,
            other => panic!("{label}: endpoint {other}"),
        };
        let q: [f64; 6] = std::array::from_fn(|i| q_deg[i].to_radians());
        for (i, x) in arr(&e["joints_rad"], "joints_rad").iter().enumerate() {
            assert_close(&label, &format!("joints_rad[{i}]"), f(x, "q"), q[i], 1e-12);
        }
        let frames = fk(&arm.world_from_base, &q);
        for (i, frame) in arr(&e["pose"]["dh_frames"], "dh").iter().enumerate() {
            assert_frame(&label, &format!("dh_frames[{i}]"), frame, &frames.dh[i]);
        }
        check_posed_ssvs(&label, &e["pose"], model, &frames);
        let me = &posed[&(arm_name.to_string(), endpoint.to_string())];
        let me_named = |v: &Vol| format!("{arm_name}/{}", v.name);

        let oc = arr(&e["obstacle_clearances"], "obstacle_clearances");
        assert_eq!(
            oc.len(),
            obstacles.len(),
            "{label}: one clearance per obstacle"
        );
        for (c, o) in oc.iter().zip(&obstacles) {
            assert_eq!(s(&c["b"], "b"), o.name, "{label}: obstacle order");
            let pairs: Vec<_> = me
                .iter()
                .map(|v| (v, o, me_named(v), o.name.clone()))
                .collect();
            below_margin |= check_clearance(&label, c, &pairs, &mut tally) < margin;
        }

        let ac = arr(&e["arm_clearances"], "arm_clearances");
        let others: Vec<&SceneArm> = arms
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != ai)
            .map(|(_, a)| a)
            .collect();
        assert_eq!(
            ac.len(),
            others.len(),
            "{label}: one clearance per other arm"
        );
        for (c, other) in ac.iter().zip(&others) {
            let theirs = &posed[&(other.name.clone(), endpoint.to_string())];
            let mut pairs = Vec::new();
            for v in me {
                for w in theirs {
                    pairs.push((v, w, me_named(v), format!("{}/{}", other.name, w.name)));
                }
            }
            below_margin |= check_clearance(&label, c, &pairs, &mut tally) < margin;
        }

        let pairs: Vec<_> = model
            .self_pairs
            .iter()
            .map(|&(i, j)| (&me[i], &me[j], me_named(&me[i]), me_named(&me[j])))
            .collect();
        let sc = &e["self_clearance"];
        assert!(sc.is_object(), "{label}: the KUKA has self-collision pairs");
        below_margin |= check_clearance(&label, sc, &pairs, &mut tally) < margin;

        let sing = &e["singularity"];
        let det = det6(jacobian_closed(&frames));
        assert_close(&label, "det_j vs LU", f(&sing["det_j"], "det"), det, 1e-9);
        assert_close(
            &label,
            "manipulability",
            f(&sing["manipulability"], "m"),
            det.abs(),
            1e-9,
        );
        singular |= !sing["kind"].is_null();
        tally.endpoints += 1;
    }
    let usable = doc["usable"].as_bool().expect("usable");
    let problems = arr(&doc["problems"], "problems");
    assert_eq!(usable, problems.is_empty(), "{label}: usable vs problems");
    if below_margin {
        assert!(
            !usable,
            "{label}: a clearance is below the margin but the scene is usable"
        );
    }
    if !usable {
        // The third reason is the planner's own: an end node its C-space blocks (the margin
        // plus half the motion bound of one lattice step), which `check` reports since `plan`
        // could not start there. That allowance is not computed independently here.
        let blocked = problems.iter().all(|p| {
            p.as_str()
                .is_some_and(|t| t.contains("blocked in the arm's C-space"))
        });
        assert!(
            below_margin || singular || blocked,
            "{label}: unusable without a reason: {problems:?}"
        );
    }
    tally
}

fn check_json(scene: &str) -> (Value, bool) {
    let run = workcell(&["check", scene, "--json"]);
    assert!(
        run.code == 0 || run.code == 1,
        "check {scene}: exit {}\n{}",
        run.code,
        run.stderr
    );
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
    let doc: Value = serde_json::from_str(&run.stdout).unwrap_or_else(|e| {
        panic!(
            "check {scene} --json (exit {}): stdout is not one JSON document: {e}\nstderr:\n{}",
            run.code, run.stderr
        )
    });
    let usable = doc["usable"].as_bool().expect("usable");
    assert_eq!(run.code == 0, usable, "check {scene}: exit code vs usable");
    (doc, usable)
}

#[test]
fn check_json_of_the_paper_workcell_matches_independent_fk_and_distances() {
    let model = read_arm_model();
    let path = "scenes/paper_workcell.toml";
    let text = std::fs::read_to_string(repo(path)).expect("scene");
    let (doc, usable) = check_json(path);
    assert!(usable, "the shipped scene is usable");
    let t = check_check_doc(path, &doc, &text, &model);
    assert_eq!(t.endpoints, 4);
    // Per endpoint: 3 obstacles + 1 other arm + self.
    assert_eq!(t.clearances, 4 * 5);
    eprintln!(
        "paper workcell: largest distance error {:.2e} m",
        t.max_error_m
    );
}

/// A scene with two KUKA arms (the DH file and the URDF) on randomly placed and tilted bases and
/// random spheres and boxes; start and goal on the lattice, elbow a3 in [-210, -150] deg and
/// a5 in [-170, -100] deg.
fn random_scene(rng: &mut ChaCha8Rng) -> String {
    let mut r = |lo: f64, hi: f64| (rng.random_range(lo..=hi) * 1e3).round() / 1e3;
    let mut text = String::from("name = \"random\"\nsafety_margin_mm = 20.0\n");
    let robots = [repo("robots/kuka_kr.dh.toml"), repo("robots/kuka_kr.urdf")];
    for (i, robot) in robots.iter().enumerate() {
        let (x, yaw) = if i == 0 { (0.0, 0.0) } else { (2000.0, 180.0) };
        let xyz = [r(x - 200.0, x + 200.0), r(-200.0, 200.0), r(0.0, 100.0)];
        let rpy = [r(-10.0, 10.0), r(-10.0, 10.0), r(yaw - 40.0, yaw + 40.0)];
        let mut endpoint = || {
            // Planning joints a1..a3 on the 1° lattice from the lower limits (all integers).
            let q = [
                r(-180.0, 150.0).round(),
                r(-55.0, -30.0).round(),
                r(-210.0, -150.0).round(),
                r(-270.0, 90.0),
                r(-170.0, -100.0),
                r(-360.0, 310.0),
            ];
            format!("{q:?}")
        };
        let (start, goal) = (endpoint(), endpoint());
        text += &format!(
            "\n[[arm]]\nname = \"R{}\"\nrobot = \"{}\"\nbase_xyz_mm = {xyz:?}\nbase_rpy_deg = {rpy:?}\nstart_deg = {start}\ngoal_deg = {goal}\n",
            i + 1,
            robot.display()
        );
    }
    let spheres = r(1.0, 3.0).round() as usize;
    for k in 0..spheres {
        let c = [r(200.0, 1800.0), r(-900.0, 900.0), r(0.0, 1500.0)];
        text += &format!(
            "\n[[sphere]]\nname = \"ball{k}\"\ncenter_mm = {c:?}\nradius_mm = {}\n",
            r(50.0, 200.0)
        );
    }
    let boxes = r(1.0, 2.0).round() as usize;
    for k in 0..boxes {
        let c = [r(200.0, 1800.0), r(-900.0, 900.0), r(0.0, 1500.0)];
        let rpy = [r(-180.0, 180.0), r(-90.0, 90.0), r(-180.0, 180.0)];
        let size = [r(100.0, 600.0), r(100.0, 600.0), r(100.0, 600.0)];
        text += &format!(
            "\n[[box]]\nname = \"block{k}\"\ncenter_mm = {c:?}\nrpy_deg = {rpy:?}\nsize_mm = {size:?}\n"
        );
    }
    text
}

/// Random variants, usable or not: `check --json` prints its document either way (exit 1 when
/// unusable) and every number in it must hold.
#[test]
fn check_json_of_random_scenes_matches_independent_fk_and_distances() {
    let model = read_arm_model();
    let seed = 0x1de9_0002_u64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut usable_count, mut unusable_count) = (0, 0);
    let mut total = Tally::default();
    for case in 0..40 {
        let text = random_scene(&mut rng);
        let path = scratch_file("independent_random", &format!("scene{case}.toml"), &text);
        let p = path.display().to_string();
        let (doc, usable) = check_json(&p);
        if usable {
            usable_count += 1;
        } else {
            unusable_count += 1;
        }
        let label = format!("seed {seed:#x} case {case} ({p})");
        let t = check_check_doc(&label, &doc, &text, &model);
        total.add(&t);
    }
    eprintln!(
        "random scenes: {usable_count} usable, {unusable_count} unusable; {} endpoints, {} clearances ({} overlapping, {} with meeting cores), {} pair distances recomputed; largest error {:.2e} m",
        total.endpoints,
        total.clearances,
        total.overlaps,
        total.cores_meet,
        total.pair_distances,
        total.max_error_m
    );
    assert_eq!(total.endpoints, 40 * 4);
    assert!(
        unusable_count > 0 && usable_count > 0,
        "the variants should cover both outcomes"
    );
}
