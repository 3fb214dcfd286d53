//! One full configuration check of one arm of `scenes/paper_workcell.toml`: forward kinematics,
//! the world SSVs, every distance of the arm's shapes to the scene's obstacles and every
//! self-collision pair (7 shapes x 3 obstacles + 13 self pairs = 34 distances), through the
//! public library API. Peer: parry3d's GJK `query::distance` against our closed form on the same
//! capsule pairs (the arm's line-line self-collision pairs, posed).
//!
//! Each benchmark cycles through 256 seeded random in-limit configurations (1024 capsule pairs
//! for the peer), so branches are not trivially predicted; the reported time is per call.
//! parry3d is built with its default `f32` scalar; ours is `f64`.
//!
//! Run: `cargo bench --bench check -- --warm-up-time 1 --measurement-time 3`.
//!
//! Results (criterion median per call, from `estimates.json`; 2-core VM shared with other
//! builds, load about 4, so expect ±30 %; rustc 1.95; commit "benches/check.rs"):
//!
//! | benchmark                                      | median ns | 95 % CI of the median |
//! |------------------------------------------------|----------:|----------------------:|
//! | `check/full_configuration` (FK + 34 distances)   |       882 |             781 – 990 |
//! | `check/forward_kinematics_and_posed_shapes`      |       183 |             182 – 185 |
//! | `capsule_pair/workcell` (closed form, f64)       |      17.2 |           17.2 – 17.2 |
//! | `capsule_pair/parry3d_gjk` (GJK, f32)            |       884 |             882 – 888 |
//!
//! On the 1024 capsule pairs parry's distance was above ours by 9e-9 m to 8.1 mm over the
//! separated pairs (GJK over-estimates clearance; see FACTS.md), never below.

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use parry3d::math::{Pose, Vector};
use parry3d::shape::Capsule;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use workcell::geometry::{LineSsv, Ssv, distance_line_line, distance_ssv_ssv};
use workcell::robot::Kinematics;
use workcell::scene::Scene;

const N: usize = 256;

fn v32(p: &Vector3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

fn parry_capsule(l: &LineSsv) -> Capsule {
    Capsule::new(v32(&l.a.coords), v32(&l.b.coords), l.radius as f32)
}

fn check(c: &mut Criterion) {
    let scene =
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml"))
            .expect("paper scene");
    let arm = &scene.arms[0];
    let robot = &arm.robot;
    let obstacles: Vec<Ssv> = scene.obstacles.iter().map(|o| o.ssv).collect();
    let self_pairs = robot.self_collision_pairs();

    let mut rng = ChaCha8Rng::seed_from_u64(0xc4ec_0001);
    let configs: Vec<Vec<f64>> = (0..N)
        .map(|_| {
            robot
                .joints
                .iter()
                .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
                .collect()
        })
        .collect();

    let mut kin = Kinematics::new(robot.dof());
    let mut ssvs: Vec<Ssv> = Vec::with_capacity(robot.shapes.len());
    eprintln!(
        "one check = FK + {} shapes x {} obstacles + {} self pairs = {} distances",
        robot.shapes.len(),
        obstacles.len(),
        self_pairs.len(),
        robot.shapes.len() * obstacles.len() + self_pairs.len()
    );

    c.bench_function("check/full_configuration", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % N;
            robot
                .forward_kinematics_into(&arm.world_from_base, black_box(&configs[i]), &mut kin)
                .expect("fk");
            robot.posed_shapes(&kin, &mut ssvs);
            let mut nearest = f64::INFINITY;
            for s in &ssvs {
                for o in &obstacles {
                    nearest = nearest.min(distance_ssv_ssv(s, o).distance);
                }
            }
            for &(a, b) in &self_pairs {
                nearest = nearest.min(distance_ssv_ssv(&ssvs[a], &ssvs[b]).distance);
            }
            nearest
        });
    });

    c.bench_function("check/forward_kinematics_and_posed_shapes", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % N;
            robot
                .forward_kinematics_into(&arm.world_from_base, black_box(&configs[i]), &mut kin)
                .expect("fk");
            robot.posed_shapes(&kin, &mut ssvs);
            ssvs.len()
        });
    });

    // The arm's capsule-capsule self-collision pairs, posed at every configuration.
    let mut capsule_pairs: Vec<(LineSsv, LineSsv)> = Vec::new();
    for q in &configs {
        robot
            .forward_kinematics_into(&arm.world_from_base, q, &mut kin)
            .expect("fk");
        robot.posed_shapes(&kin, &mut ssvs);
        for &(a, b) in &self_pairs {
            if let (Ssv::Line(x), Ssv::Line(y)) = (ssvs[a], ssvs[b]) {
                capsule_pairs.push((x, y));
            }
        }
    }
    let parry_pairs: Vec<(Capsule, Capsule)> = capsule_pairs
        .iter()
        .map(|(a, b)| (parry_capsule(a), parry_capsule(b)))
        .collect();
    let gjk = |a: &Capsule, b: &Capsule| {
        parry3d::query::distance(&Pose::IDENTITY, a, &Pose::IDENTITY, b)
            .map_or(f64::NAN, |d| f64::from(d.distance))
    };
    let (lo, hi) = capsule_pairs
        .iter()
        .zip(&parry_pairs)
        .map(|((a, b), (pa, pb))| (distance_line_line(a, b).distance, gjk(pa, pb)))
        .filter(|(ours, _)| *ours > 1e-3)
        .map(|(ours, parry)| parry - ours)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    eprintln!(
        "{} capsule pairs; parry minus workcell over separated pairs, (min, max) m: ({lo:.3e}, {hi:.3e})",
        capsule_pairs.len()
    );
    let m = capsule_pairs.len();

    c.bench_function("capsule_pair/workcell", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % m;
            let (x, y) = black_box(&capsule_pairs[i]);
            distance_line_line(x, y).distance
        });
    });
    c.bench_function("capsule_pair/parry3d_gjk", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % m;
            let (x, y) = black_box(&parry_pairs[i]);
            gjk(x, y)
        });
    });
}

criterion_group!(benches, check);
criterion_main!(benches);
