//! Robot files against an independent reference: the paper's DH matrix `A_i` (section 3.1.2)
//! written out literally as a 4x4 product. Guards against the two loaders drifting apart and
//! against an off-by-one between DH rows and URDF joint origins.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix4, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use workcell::geometry::Ssv;
use workcell::robot::Robot;

fn robots_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("robots")
}

/// Table 1 of the paper: (`alpha_deg`, `a_mm`, `d_mm`), and joint ranges [low, high] in degrees.
const TABLE_1: [(f64, f64, f64); 6] = [
    (90.0, 280.0, 715.0),
    (0.0, 615.0, 0.0),
    (90.0, 0.0, 0.0),
    (90.0, 0.0, 540.0),
    (90.0, 0.0, 0.0),
    (0.0, 0.0, 0.0),
];
const RANGES_DEG: [(f64, f64); 6] = [
    (-180.0, 150.0),
    (-55.0, -30.0),
    (-210.0, -60.0),
    (-270.0, 90.0),
    (-300.0, 54.0),
    (-360.0, 310.0),
];

/// The paper's `A_i`, entry by entry.
fn paper_a(theta: f64, alpha: f64, a: f64, d: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct,
        st,
        ct * ca,
        -ct * sa,
        a * st,
        0.0,
        sa,
        ca,
        d,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

fn rot_z(theta: f64) -> Matrix4<f64> {
    paper_a(theta, 0.0, 0.0, 0.0)
}

/// Reference DH frames 0..=6 and link frames 0..=6 (link i = DH frame i-1 · `Rz(θ_i)`).
fn reference(world_from_base: &Matrix4<f64>, q: &[f64]) -> (Vec<Matrix4<f64>>, Vec<Matrix4<f64>>) {
    let mut dh = vec![*world_from_base];
    let mut links = vec![*world_from_base];
    for (i, &(alpha, a, d)) in TABLE_1.iter().enumerate() {
        let prev = dh[i];
        links.push(prev * rot_z(q[i]));
        dh.push(prev * paper_a(q[i], alpha.to_radians(), a * 1e-3, d * 1e-3));
    }
    (dh, links)
}

fn assert_pose_eq(got: &Isometry3<f64>, want: &Matrix4<f64>, what: &str) {
    let got = got.to_homogeneous();
    let dt = (got.fixed_view::<3, 1>(0, 3) - want.fixed_view::<3, 1>(0, 3)).norm();
    let dr = (got.fixed_view::<3, 3>(0, 0) - want.fixed_view::<3, 3>(0, 0)).norm();
    assert!(
        dt <= 1e-9 && dr <= 1e-9,
        "{what}: translation off by {dt} m, rotation by {dr}\n got {got}\n want {want}"
    );
}

fn random_base(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(0.0..1.0),
        ),
        UnitQuaternion::from_euler_angles(
            rng.random_range(-PI..PI),
            rng.random_range(-PI..PI),
            rng.random_range(-PI..PI),
        ),
    )
}

fn assert_ssv_eq(a: &Ssv, b: &Ssv, what: &str) {
    let close = |x: &nalgebra::Point3<f64>, y: &nalgebra::Point3<f64>| (x - y).norm() <= 1e-9;
    let same = match (a, b) {
        (Ssv::Point(p), Ssv::Point(q)) => close(&p.center, &q.center),
        (Ssv::Line(p), Ssv::Line(q)) => close(&p.a, &q.a) && close(&p.b, &q.b),
        (Ssv::Rect(p), Ssv::Rect(q)) => {
            close(&p.center, &q.center)
                && (p.axes[0] - q.axes[0]).norm() <= 1e-9
                && (p.axes[1] - q.axes[1]).norm() <= 1e-9
                && p.half_extents == q.half_extents
        }
        _ => false,
    };
    assert!(
        same && (a.radius() - b.radius()).abs() <= 1e-12,
        "{what}: {a:?} vs {b:?}"
    );
}

#[test]
fn dh_file_and_urdf_match_the_paper_matrices_on_random_configurations() {
    let dh = Robot::from_file(&robots_dir().join("kuka_kr.dh.toml")).expect("dh file");
    let urdf = Robot::from_file(&robots_dir().join("kuka_kr.urdf")).expect("urdf file");
    let seed: u64 = 0x7ab1_e001;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut posed_dh = Vec::new();
    let mut posed_urdf = Vec::new();
    for case in 0..1000 {
        let base = random_base(&mut rng);
        let q: Vec<f64> = RANGES_DEG
            .iter()
            .map(|&(lo, hi)| rng.random_range(lo..=hi).to_radians())
            .collect();
        let (want_dh, want_links) = reference(&base.to_homogeneous(), &q);
        for (name, robot) in [("dh", &dh), ("urdf", &urdf)] {
            let kin = robot.forward_kinematics(&base, &q).expect("fk");
            let at = |what: String| format!("seed {seed:#x} case {case} {name} {what}: q = {q:?}");
            for i in 0..=6 {
                assert_pose_eq(
                    &kin.world_from_dh[i],
                    &want_dh[i],
                    &at(format!("dh frame {i}")),
                );
                assert_pose_eq(
                    &kin.world_from_link[i],
                    &want_links[i],
                    &at(format!("link frame {i}")),
                );
            }
            assert_pose_eq(&kin.world_from_flange, &want_dh[6], &at("flange".into()));
        }
        let kd = dh.forward_kinematics(&base, &q).expect("fk");
        let ku = urdf.forward_kinematics(&base, &q).expect("fk");
        dh.posed_shapes(&kd, &mut posed_dh);
        urdf.posed_shapes(&ku, &mut posed_urdf);
        assert_eq!(posed_dh.len(), posed_urdf.len());
        for (k, (a, b)) in posed_dh.iter().zip(&posed_urdf).enumerate() {
            assert_ssv_eq(a, b, &format!("seed {seed:#x} case {case} shape {k}"));
        }
    }
}

#[test]
fn dh_file_and_urdf_have_the_same_limits_names_and_pairs() {
    let dh = Robot::from_file(&robots_dir().join("kuka_kr.dh.toml")).expect("dh file");
    let urdf = Robot::from_file(&robots_dir().join("kuka_kr.urdf")).expect("urdf file");
    assert_eq!(dh.dof(), 6);
    assert_eq!(dh.links, urdf.links);
    for ((a, b), (lo, hi)) in dh.joints.iter().zip(&urdf.joints).zip(RANGES_DEG) {
        assert_eq!(a.name, b.name);
        assert!((a.lower_rad - lo.to_radians()).abs() < 1e-12, "{a:?}");
        assert!((a.upper_rad - hi.to_radians()).abs() < 1e-12, "{a:?}");
        assert!((a.lower_rad - b.lower_rad).abs() < 1e-12, "{a:?} vs {b:?}");
        assert!((a.upper_rad - b.upper_rad).abs() < 1e-12, "{a:?} vs {b:?}");
        assert!(
            (a.velocity_rad_s - b.velocity_rad_s).abs() < 1e-12,
            "{a:?} vs {b:?}"
        );
        let (Some(aa), Some(ba)) = (a.acceleration_rad_s2, b.acceleration_rad_s2) else {
            panic!("both files give accelerations: {a:?} vs {b:?}");
        };
        assert!((aa - ba).abs() < 1e-12, "{a:?} vs {b:?}");
        assert_eq!(a.effort_nm, b.effort_nm);
    }
    let names = |r: &Robot| {
        r.shapes
            .iter()
            .map(|s| (s.name.clone(), s.link))
            .collect::<Vec<_>>()
    };
    assert_eq!(names(&dh), names(&urdf));
    assert_eq!(dh.allowed_pairs, urdf.allowed_pairs);
    assert_eq!(dh.self_collision_pairs(), urdf.self_collision_pairs());
}

/// Every shipped robot file must load; a broken fixture should fail here, not in a scene.
#[test]
fn every_file_in_robots_parses() {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(robots_dir())
        .expect("robots/ exists")
        .map(|e| e.expect("dir entry").path())
        .collect();
    entries.sort();
    let mut loaded = 0;
    for path in entries {
        match Robot::from_file(&path) {
            Ok(robot) => {
                assert!(robot.dof() > 0, "{}", path.display());
                loaded += 1;
            }
            Err(e) => panic!("{e:#}"),
        }
    }
    assert!(loaded >= 2, "expected at least the DH and URDF files");
}

/// Closest distance between segments `p1–q1` and `p2–q2` (either may be a point), after
/// Ericson, *Real-Time Collision Detection*, 5.1.9. Test-only: the crate's SSV distances live
/// in `geometry`.
fn segment_distance(
    p1: nalgebra::Point3<f64>,
    q1: nalgebra::Point3<f64>,
    p2: nalgebra::Point3<f64>,
    q2: nalgebra::Point3<f64>,
) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    let eps = 1e-18;
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s = if denom > eps {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).norm()
}

/// Clearance (m, negative = overlap) between two point/line SSVs.
fn clearance(a: &Ssv, b: &Ssv) -> f64 {
    let ends = |s: &Ssv| match s {
        Ssv::Point(p) => (p.center, p.center),
        Ssv::Line(l) => (l.a, l.b),
        Ssv::Rect(_) => panic!("the KUKA model has no rect shapes"),
    };
    let ((p1, q1), (p2, q2)) = (ends(a), ends(b));
    segment_distance(p1, q1, p2, q2) - a.radius() - b.radius()
}

#[test]
fn segment_distance_reference_cases() {
    use nalgebra::Point3;
    let o = Point3::origin();
    let x = Point3::new(1.0, 0.0, 0.0);
    // Crossing skew segments 1 apart.
    let d = segment_distance(
        o,
        x,
        Point3::new(0.5, -1.0, 1.0),
        Point3::new(0.5, 1.0, 1.0),
    );
    assert!((d - 1.0).abs() < 1e-15);
    // Parallel, overlapping in x.
    let d = segment_distance(o, x, Point3::new(0.5, 0.3, 0.0), Point3::new(2.0, 0.3, 0.0));
    assert!((d - 0.3).abs() < 1e-15);
    // Point to segment end.
    let d = segment_distance(o, x, Point3::new(2.0, 1.0, 0.0), Point3::new(2.0, 1.0, 0.0));
    assert!((d - 2f64.sqrt()).abs() < 1e-15);
}

fn random_in_limits(robot: &Robot, rng: &mut ChaCha8Rng) -> Vec<f64> {
    robot
        .joints
        .iter()
        .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
        .collect()
}

/// The allowed pairs of the shipped files claim "never within limits"; this is the check.
#[test]
fn allowed_pairs_stay_clear_everywhere_inside_the_limits() {
    let robot = Robot::from_file(&robots_dir().join("kuka_kr.dh.toml")).expect("dh file");
    let seed: u64 = 0xa110_0ed0;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut posed = Vec::new();
    let mut worst = vec![f64::INFINITY; robot.allowed_pairs.len()];
    for _ in 0..20_000 {
        let q = random_in_limits(&robot, &mut rng);
        let kin = robot
            .forward_kinematics(&Isometry3::identity(), &q)
            .expect("fk");
        robot.posed_shapes(&kin, &mut posed);
        for (k, pair) in robot.allowed_pairs.iter().enumerate() {
            let (la, lb) = (robot.link_index(&pair.a), robot.link_index(&pair.b));
            for (i, si) in robot.shapes.iter().enumerate() {
                for (j, sj) in robot.shapes.iter().enumerate() {
                    if Some(si.link) == la && Some(sj.link) == lb {
                        worst[k] = worst[k].min(clearance(&posed[i], &posed[j]));
                    }
                }
            }
        }
    }
    for (pair, w) in robot.allowed_pairs.iter().zip(&worst) {
        println!(
            "allowed pair {}–{}: smallest clearance {:.1} mm",
            pair.a,
            pair.b,
            w * 1e3
        );
        assert!(
            *w > 0.02,
            "seed {seed:#x}: allowed pair {}–{} comes within {w} m",
            pair.a,
            pair.b
        );
    }
}

/// Radii that are too fat would make every configuration self-colliding and the planner's
/// free space empty. Prints which pairs collide and how often, for scene design.
#[test]
fn the_arm_is_not_permanently_self_colliding() {
    let robot = Robot::from_file(&robots_dir().join("kuka_kr.dh.toml")).expect("dh file");
    let pairs = robot.self_collision_pairs();
    let check = |q: &[f64], hits: &mut Vec<usize>, posed: &mut Vec<Ssv>| -> bool {
        let kin = robot
            .forward_kinematics(&Isometry3::identity(), q)
            .expect("fk");
        robot.posed_shapes(&kin, posed);
        let mut free = true;
        for (k, &(i, j)) in pairs.iter().enumerate() {
            if clearance(&posed[i], &posed[j]) < 0.0 {
                hits[k] += 1;
                free = false;
            }
        }
        free
    };
    let mut hits = vec![0; pairs.len()];
    let mut posed = Vec::new();
    // A named, comfortable pose: elbow at a right angle, wrist bent, tool pointing out.
    let home = [
        0.0,
        -40f64.to_radians(),
        -180f64.to_radians(),
        0.0,
        -90f64.to_radians(),
        0.0,
    ];
    let home_free = check(&home, &mut hits, &mut posed);
    let home_hits: Vec<String> = pairs
        .iter()
        .zip(&hits)
        .filter(|(_, h)| **h > 0)
        .map(|(&(i, j), _)| format!("{} – {}", robot.shapes[i].name, robot.shapes[j].name))
        .collect();
    assert!(home_free, "home pose self-collides: {home_hits:?}");
    let seed: u64 = 0x5e1f_c011;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut hits = vec![0; pairs.len()];
    let n = 20_000;
    let mut free = 0;
    for _ in 0..n {
        let q = random_in_limits(&robot, &mut rng);
        if check(&q, &mut hits, &mut posed) {
            free += 1;
        }
    }
    println!("self-collision free: {free} of {n} random in-limit configurations");
    for (&(i, j), h) in pairs.iter().zip(&hits) {
        if *h > 0 {
            println!("  {} – {}: {h}", robot.shapes[i].name, robot.shapes[j].name);
        }
    }
    assert!(
        free * 5 > n,
        "seed {seed:#x}: only {free} of {n} configurations are self-collision free"
    );
}
