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

/// Table 1 of the paper: (alpha_deg, a_mm, d_mm), and joint ranges [low, high] in degrees.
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

/// Reference DH frames 0..=6 and link frames 0..=6 (link i = DH frame i-1 · Rz(θ_i)).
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
