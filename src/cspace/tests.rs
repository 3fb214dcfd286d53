//! The fast builder against a straightforward per-node reference (full forward kinematics and
//! every distance through `collision::PosedArm` / `nearest_pair`), the rule at its ends,
//! determinism across thread counts and the cost/heuristic contracts (the PLY encoding is
//! `record::ply`).

use std::path::PathBuf;
use std::sync::OnceLock;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::build::Verdict;
use super::*;

fn paper_scene() -> Scene {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml");
    Scene::load(&path).expect("paper scene loads")
}

/// The paper scene with every arm's lattice step changed to `deg`.
fn paper_scene_at(deg: f64) -> Scene {
    let mut scene = paper_scene();
    for arm in &mut scene.arms {
        arm.planning.resolution_rad = deg.to_radians();
    }
    scene
}

/// One C-space per arm of the paper scene at 1°, built once for all tests (2 threads).
fn paper_cspaces() -> &'static (Scene, Vec<CSpace>) {
    static CELL: OnceLock<(Scene, Vec<CSpace>)> = OnceLock::new();
    CELL.get_or_init(|| {
        let scene = paper_scene();
        let options = BuildOptions {
            threads: 2,
            ..BuildOptions::default()
        };
        let spaces = (0..scene.arms.len())
            .map(|a| CSpace::build(&scene, a, &options).expect("paper cspace builds"))
            .collect();
        (scene, spaces)
    })
}

/// The straightforward check of one configuration: verdict (first failing check) and TCP.
/// The library's own (`preflight::check_node`), which also decides the start and goal.
fn reference(scene: &Scene, arm: usize, margins: &Margins, q: &[f64]) -> (Verdict, [f64; 3]) {
    let c = super::preflight::check_node(scene, arm, margins, q).expect("one value per joint");
    (c.verdict, c.tcp)
}

/// Compares `nodes` of `cspace` with the reference; returns the reference's blocked counts
/// (obstacle, self, singular) over them.
fn compare(
    scene: &Scene,
    cspace: &CSpace,
    nodes: impl Iterator<Item = u32>,
    what: &str,
) -> [usize; 3] {
    let mut counts = [0usize; 3];
    let mut q = vec![0.0; scene.arms[cspace.arm].robot.dof()];
    for node in nodes {
        cspace.configuration_into(node, &mut q);
        let (verdict, tcp) = reference(scene, cspace.arm, &cspace.margins, &q);
        assert_eq!(
            cspace.lattice.is_free(node),
            verdict == Verdict::Free,
            "{what}: node {node} (q = {q:?}): fast free = {}, reference {verdict:?}",
            cspace.lattice.is_free(node)
        );
        // The incremental frames are bit-identical to full forward kinematics; a blocked node
        // has no flange origin (NaN).
        let got = cspace.tcp_m[node as usize];
        if verdict == Verdict::Free {
            let want = tcp.map(|v| v as f32);
            assert_eq!(got, want, "{what}: node {node}: tcp");
        } else {
            assert!(
                got.iter().all(|v| v.is_nan()),
                "{what}: node {node}: tcp {got:?}"
            );
        }
        match verdict {
            Verdict::Free => {}
            Verdict::Obstacle => counts[0] += 1,
            Verdict::SelfCollision => counts[1] += 1,
            Verdict::Singular => counts[2] += 1,
        }
    }
    counts
}

/// Guards the incremental builder (cached frames, kept verdicts, bounding-ball culling): on a
/// 5° lattice every node must get the reference's verdict, and the per-reason counts must match.
#[test]
fn fast_builder_equals_reference_on_full_5_degree_lattice() {
    check_full_lattice(&paper_scene_at(5.0));
}

/// The paper scene has no singular node at its threshold of 0.01; at 0.8 many nodes are, which
/// exercises the singularity check of the builder. (At 5° the step's motion allowance blocks
/// every node before the singularity check, so this uses 1° and a seeded sample.)
#[test]
fn fast_builder_equals_reference_with_singular_nodes() {
    let mut scene = paper_scene();
    for arm in &mut scene.arms {
        arm.planning.singularity_threshold = 0.8;
    }
    let (cspace, counts) = compare_sample(&scene, 50_000, 0x5106_0001, "1° R1");
    assert!(counts[2] > 0, "no singular node at threshold 0.8");
    assert!(cspace.stats.blocked_singular > 0);
}

/// Builds arm 0's C-space of `scene` and compares `count` nodes drawn with `seed` with the
/// reference; returns the C-space and the reference's blocked counts over them.
fn compare_sample(scene: &Scene, count: usize, seed: u64, what: &str) -> (CSpace, [usize; 3]) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cspace = CSpace::build(scene, 0, &BuildOptions::default()).expect("builds");
    let n = cspace.lattice.len() as u32;
    let nodes: Vec<u32> = (0..count).map(|_| rng.random_range(0..n)).collect();
    let counts = compare(
        scene,
        &cspace,
        nodes.into_iter(),
        &format!("{what} (seed {seed:#x})"),
    );
    (cspace, counts)
}

/// A robot without a spherical wrist (joint 5 offset 80 mm along its x): the builder takes the
/// Jacobian measure at every node, which reads the flange frame; its verdicts must still be
/// the reference's, singular ones included.
#[test]
fn fast_builder_equals_reference_without_a_spherical_wrist() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_kr.dh.toml");
    let text = std::fs::read_to_string(&path).expect("robot file");
    let offset = crate::robot::test_support::replace_nth(&text, "a_mm = 0.0", "a_mm = 80.0", 2);
    let robot = crate::robot::Robot::from_text(&path, &offset).expect("offset wrist loads");
    assert!(
        robot.spherical_wrist().is_none(),
        "the offset wrist is not spherical"
    );
    let mut scene = paper_scene();
    scene.arms[0].robot = robot;
    scene.arms[0].planning.singularity_threshold = 0.05;
    let what = "1° R1 without a spherical wrist";
    let (_, counts) = compare_sample(&scene, 30_000, 0x5106_0002, what);
    assert!(counts[2] > 0, "no singular node on the lattice: {counts:?}");
}

/// Postures (`posture` module): where the rule's `s` is clamped, nodes that differ in axis 0
/// only share their self and singularity verdicts when axis 0 cannot change them. Moving the
/// base column 700 mm off axis 1 (at -120°, in the middle of the nodes clamped to the goal)
/// makes its pairs depend on joint 1, and joint 5 on axis 0 (joints 5 and 6 on the lattice)
/// the wrist measure: the builder must see that and still give the reference's verdicts (a
/// builder that shared the verdicts anyway fails here; checked by forcing it, for each part).
#[test]
fn fast_builder_equals_reference_where_axis_0_moves_the_posture() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_kr.dh.toml");
    let text = std::fs::read_to_string(&path).expect("robot file");
    let moved = crate::robot::test_support::replace_nth(
        &text,
        "from_mm = [0.0, 0.0, 0.0]\nto_mm = [0.0, 0.0, 500.0]",
        "from_mm = [-350.0, -606.0, 0.0]\nto_mm = [-350.0, -606.0, 1400.0]",
        0,
    );
    let robot = crate::robot::Robot::from_text(&path, &moved).expect("moved column loads");
    let mut scene = paper_scene();
    scene.arms[0].robot = robot;
    let what = "1° R1, base column off axis 1";
    let cspace = CSpace::build(&scene, 0, &BuildOptions::default()).expect("builds");
    let counts = compare(&scene, &cspace, 0..cspace.lattice.len() as u32, what);
    assert!(
        counts[1] > 0,
        "no self-blocked node on the lattice: {counts:?}"
    );

    let mut scene = paper_scene();
    for arm in &mut scene.arms {
        arm.planning.joints = vec![4, 5];
        arm.planning.singularity_threshold = 0.3;
    }
    let what = "1° R1, joints 5 and 6 on the lattice";
    let cspace = CSpace::build(&scene, 0, &BuildOptions::default()).expect("builds");
    let counts = compare(&scene, &cspace, 0..cspace.lattice.len() as u32, what);
    assert!(counts[1] > 0 && counts[2] > 0, "lattice counts {counts:?}");
}

/// Interior postures (`posture::Postures`): a self class decided at one `s` is kept for
/// nearby `s` at the same `(c1, c2)`, within the decision's room over the pairs' rates. With
/// joint 5's start moved to -30° the rule folds the tool back over the arm as `s` runs, so
/// the self verdict changes with `s` at fixed planning joints; every node of the lattice must
/// still get the reference's verdict (a builder that kept the classes for any `s`, rates 0,
/// fails here; on the shipped scenes it passes).
#[test]
fn fast_builder_equals_reference_where_the_rule_joints_move_the_self_verdict() {
    let mut scene = paper_scene();
    scene.arms[0].start_rad[4] = (-30.0f64).to_radians();
    let what = "1° R1, joint 5 from -30° to -150° by the rule";
    let cspace = CSpace::build(&scene, 0, &BuildOptions::default()).expect("builds");
    let counts = compare(&scene, &cspace, 0..cspace.lattice.len() as u32, what);
    assert!(
        counts[1] > cspace.stats.nodes / 2 && cspace.stats.free > 0,
        "{what}: counts {counts:?}, free {}",
        cspace.stats.free
    );
}

/// Compares every node of every arm with the reference; returns the singular count.
fn check_full_lattice(scene: &Scene) -> usize {
    let mut singular = 0;
    for arm in 0..scene.arms.len() {
        let cspace = CSpace::build(scene, arm, &BuildOptions::default()).expect("builds");
        let what = format!("5° arm {}", scene.arms[arm].name);
        let counts = compare(scene, &cspace, 0..cspace.lattice.len() as u32, &what);
        let s = &cspace.stats;
        assert_eq!(
            counts,
            [s.blocked_obstacle, s.blocked_self, s.blocked_singular],
            "{what}"
        );
        assert_eq!(s.free + counts.iter().sum::<usize>(), s.nodes);
        singular += s.blocked_singular;
    }
    singular
}

/// The same on the paper's 1° lattice, on a seeded sample plus every node next to the start
/// and the goal.
#[test]
fn fast_builder_equals_reference_on_paper_lattice_sample() {
    let (scene, spaces) = paper_cspaces();
    let seed = 0x0c5a_ce01;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for cspace in spaces {
        let n = cspace.lattice.len() as u32;
        let mut nodes: Vec<u32> = (0..150_000).map(|_| rng.random_range(0..n)).collect();
        for end in [cspace.start, cspace.goal] {
            nodes.push(end);
            nodes.extend(cspace.lattice.neighbours(end));
        }
        let what = format!("1° arm {} (seed {seed:#x})", scene.arms[cspace.arm].name);
        compare(scene, cspace, nodes.into_iter(), &what);
    }
}

/// The acceptance test of the builder: on every shipped scene, 10⁶ seeded random nodes per
/// arm (plus every neighbour of the start and the goal) get the reference's verdict and TCP.
/// The arms' C-spaces come from the joint build; the samples are checked on two threads.
#[test]
fn fast_builder_equals_reference_on_a_million_nodes_per_arm_of_every_scene() {
    const SAMPLES: usize = 1_000_000;
    let files = crate::scene::test_support::shipped_scene_files();
    assert!(files.len() >= 6, "the shipped scenes: {files:?}");
    let seed = 0x0c5a_ce10_u64;
    for file in &files {
        let scene = Scene::load(file).expect("shipped scene");
        let spaces = CSpace::build_all(&scene, &BuildOptions::default(), &mut ()).expect("builds");
        for cspace in &spaces {
            let arm_seed = seed ^ ((cspace.arm as u64) << 32) ^ file.as_os_str().len() as u64;
            let mut rng = ChaCha8Rng::seed_from_u64(arm_seed);
            let n = cspace.lattice.len() as u32;
            let mut nodes: Vec<u32> = (0..SAMPLES).map(|_| rng.random_range(0..n)).collect();
            for end in [cspace.start, cspace.goal] {
                nodes.push(end);
                nodes.extend(cspace.lattice.neighbours(end));
            }
            let what = format!(
                "{} arm {} (seed {arm_seed:#x})",
                file.display(),
                scene.arms[cspace.arm].name
            );
            let half = nodes.len() / 2;
            let (a, b) = nodes.split_at(half);
            std::thread::scope(|scope| {
                for part in [a, b] {
                    let (scene, what) = (&scene, &what);
                    scope.spawn(move || compare(scene, cspace, part.iter().copied(), what));
                }
            });
        }
    }
}

#[test]
fn start_and_goal_are_free_and_carry_the_scene_configurations() {
    let (scene, spaces) = paper_cspaces();
    for cspace in spaces {
        let arm = &scene.arms[cspace.arm];
        assert!(cspace.lattice.is_free(cspace.start), "{}", arm.name);
        assert!(cspace.lattice.is_free(cspace.goal), "{}", arm.name);
        assert_eq!(cspace.configuration(cspace.start), arm.start_rad);
        assert_eq!(cspace.configuration(cspace.goal), arm.goal_rad);
        assert_eq!(cspace.interpolation(cspace.start), Some(0.0));
        assert_eq!(cspace.interpolation(cspace.goal), Some(1.0));
        assert_eq!(cspace.node_of(&arm.start_rad), Some(cspace.start));
        assert_eq!(cspace.node_of(&arm.goal_rad), Some(cspace.goal));
        assert_eq!(cspace.heuristic(cspace.goal), 0.0);
    }
}

/// The rule clamps s to [0, 1] and gives every node a configuration that `node_of` maps back.
#[test]
fn rule_is_clamped_and_node_of_inverts_configuration() {
    let (_, spaces) = paper_cspaces();
    let seed = 0x0c5a_ce02;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for cspace in spaces {
        let n = cspace.lattice.len() as u32;
        for _ in 0..2_000 {
            let node = rng.random_range(0..n);
            let s = cspace.interpolation(node).expect("in range");
            assert!(
                (0.0..=1.0).contains(&s),
                "seed {seed:#x} node {node}: s = {s}"
            );
            let q = cspace.configuration(node);
            assert_eq!(cspace.node_of(&q), Some(node), "seed {seed:#x} node {node}");
        }
        let mut q = cspace.configuration(cspace.start);
        q[3] += 1e-3;
        assert_eq!(cspace.node_of(&q), None, "a wrist joint off the rule");
    }
}

/// Guards determinism: work units are claimed dynamically, so a result that depended on the
/// claiming order would differ between 1 and 2 threads.
#[test]
fn one_and_two_threads_give_identical_masks_and_tcps() {
    let (scene, spaces) = paper_cspaces();
    let options = BuildOptions {
        threads: 1,
        ..BuildOptions::default()
    };
    for two in spaces {
        let one = CSpace::build(scene, two.arm, &options).expect("builds");
        assert_eq!(one.stats.threads, 1);
        assert_eq!(two.stats.threads, 2);
        assert!(one.lattice.free_mask() == two.lattice.free_mask());
        assert!(same_tcps(&one, two), "tcps differ");
    }
}

/// Guards the joint build: all arms on one pool must give each arm exactly its own build
/// (units of different arms share workers and a checker is made per arm and worker).
#[test]
fn building_all_arms_together_equals_building_each_alone() {
    let (scene, spaces) = paper_cspaces();
    for threads in [1, 2, 3] {
        let options = BuildOptions {
            threads,
            ..BuildOptions::default()
        };
        let together = CSpace::build_all(scene, &options, &mut ()).expect("builds");
        assert_eq!(together.len(), spaces.len());
        for (t, alone) in together.iter().zip(spaces) {
            assert_eq!(t.arm, alone.arm);
            assert_eq!(t.stats.threads, threads, "one pool of {threads}");
            assert!(
                t.lattice.free_mask() == alone.lattice.free_mask(),
                "arm {} with {threads} threads",
                t.arm
            );
            assert!(same_tcps(t, alone), "arm {} with {threads} threads", t.arm);
            assert_eq!((t.start, t.goal), (alone.start, alone.goal));
            assert_eq!(
                (t.stats.free, t.stats.blocked_obstacle, t.stats.blocked_self),
                (
                    alone.stats.free,
                    alone.stats.blocked_obstacle,
                    alone.stats.blocked_self
                )
            );
        }
    }
}

/// A bad second arm fails the joint build before any node is checked, naming that arm.
#[test]
fn joint_build_names_the_first_failing_arm() {
    let mut scene = paper_scene();
    scene.arms[1].goal_rad[0] += 0.3f64.to_radians();
    let err = CSpace::build_all(&scene, &BuildOptions::default(), &mut ()).expect_err("off");
    assert_eq!(err.arm, 1, "{err}");
    assert!(
        matches!(
            *err.source,
            CSpaceError::NotOnLattice {
                endpoint: "goal",
                joint: 1,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn edge_cost_is_symmetric_and_heuristic_consistent() {
    let (_, spaces) = paper_cspaces();
    let seed = 0x0c5a_ce03;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for cspace in spaces {
        let n = cspace.lattice.len() as u32;
        let mut checked = 0;
        while checked < 20_000 {
            let a = rng.random_range(0..n);
            if !cspace.lattice.is_free(a) {
                continue;
            }
            cspace.lattice.for_each_free_neighbour(a, |b| {
                let (ab, ba) = (cspace.edge_cost(a, b), cspace.edge_cost(b, a));
                assert_eq!(ab, ba, "seed {seed:#x}: edge {a}-{b}");
                assert!(ab > 0.0, "seed {seed:#x}: edge {a}-{b} has zero cost");
                let (ha, hb) = (cspace.heuristic(a), cspace.heuristic(b));
                assert!(
                    ha <= ab + hb,
                    "seed {seed:#x}: h({a}) = {ha} > {ab} + h({b}) = {hb}"
                );
            });
            checked += 1;
        }
    }
}

#[test]
fn start_off_the_lattice_is_an_error() {
    let mut scene = paper_scene();
    scene.arms[0].start_rad[1] += 0.3f64.to_radians();
    let err = CSpace::build(&scene, 0, &BuildOptions::default()).expect_err("off lattice");
    assert!(
        matches!(
            err,
            CSpaceError::NotOnLattice {
                endpoint: "start",
                joint: 2,
                ..
            }
        ),
        "{err}"
    );
    let err = CSpace::build(&scene, 7, &BuildOptions::default()).expect_err("no arm 7");
    assert!(matches!(err, CSpaceError::NoSuchArm { arm: 7, arms: 2 }));
}

/// Reports the paper scene's counts (run with `--nocapture` to see them).
#[test]
fn paper_scene_counts() {
    let (scene, spaces) = paper_cspaces();
    for cspace in spaces {
        let s = &cspace.stats;
        println!(
            "arm {}: {} nodes, {} free, blocked: {} obstacle, {} self, {} singular ({} threads, {:?})",
            scene.arms[cspace.arm].name,
            s.nodes,
            s.free,
            s.blocked_obstacle,
            s.blocked_self,
            s.blocked_singular,
            s.threads,
            s.elapsed
        );
        assert_eq!(s.nodes, 331 * 26 * 151);
        assert!(s.singularity_checked);
        assert_eq!(
            s.free + s.blocked_obstacle + s.blocked_self + s.blocked_singular,
            s.nodes
        );
    }
}

/// The free criterion relies on `largest_step` bounding the joint change of every lattice step
/// (planning joints and rule joints alike); if it did not, an edge between free nodes could be
/// uncertified.
#[test]
fn largest_step_bounds_every_lattice_step() {
    let (_, spaces) = paper_cspaces();
    let seed = 0x57e9_0001;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for cspace in spaces {
        let steps: Vec<f64> = cspace.axes.iter().map(|a| a.step_rad).collect();
        let bound = cspace.rule.largest_step(&steps);
        let n = cspace.lattice.len() as u32;
        for _ in 0..20_000 {
            let a = rng.random_range(0..n);
            let qa = cspace.configuration(a);
            for b in cspace.lattice.neighbours(a) {
                let qb = cspace.configuration(b);
                for (j, (x, y)) in qa.iter().zip(&qb).enumerate() {
                    assert!(
                        (y - x).abs() <= bound[j] + 1e-12,
                        "seed {seed:#x}: step {a}->{b} moves joint {} by {} > {}",
                        j + 1,
                        (y - x).abs(),
                        bound[j]
                    );
                }
            }
        }
    }
}

/// Bit-for-bit equality of two C-spaces' flange origins (blocked nodes hold NaN, which `==`
/// never equals).
fn same_tcps(a: &CSpace, b: &CSpace) -> bool {
    let bits =
        |c: &CSpace| -> Vec<[u32; 3]> { c.tcp_m.iter().map(|p| p.map(f32::to_bits)).collect() };
    bits(a) == bits(b)
}
/// Records every progress report.
struct Reports(Vec<(u64, u64)>);

impl crate::progress::Progress for Reports {
    fn advance(&mut self, done: u64, total: u64) {
        self.0.push((done, total));
    }
}

/// Progress without a channel: the main thread parks between reports and must still report
/// about every 100 ms while the workers run (and not hang once they are done), with counts
/// that only grow and never pass the lattices' nodes.
#[test]
fn build_reports_progress_while_the_workers_run() {
    let scene = paper_scene();
    let options = BuildOptions {
        threads: 1,
        ..BuildOptions::default()
    };
    let mut reports = Reports(Vec::new());
    let built = CSpace::build_all(&scene, &options, &mut reports).expect("paper scene builds");
    let nodes: u64 = built.iter().map(|c| c.stats.nodes as u64).sum();
    let elapsed = built
        .iter()
        .map(|c| c.stats.elapsed)
        .max()
        .unwrap_or_default();
    let mut last = 0;
    for &(done, total) in &reports.0 {
        assert_eq!(total, nodes, "reports {:?}", reports.0);
        assert!(done >= last && done <= total, "reports {:?}", reports.0);
        last = done;
    }
    // The first report is due 100 ms after the start; 400 ms leaves room for a loaded machine.
    if elapsed >= std::time::Duration::from_millis(400) {
        assert!(!reports.0.is_empty(), "no report in {elapsed:?}");
    }
}
