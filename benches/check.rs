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
//! The verdict benchmarks (issue 12): per configuration, (a) `check/full_configuration` as
//! above, (b) `check/scalar_verdict`: the C-space's per-node reference (`PosedArm`, culled
//! nearest pairs, stopping at the first failing category, singularity last) with the margins
//! of the paper's 1° C-space of this arm, (c) `check/batched_verdict_x4`:
//! `collision::BatchChecker` on the same 256 configurations as 64 batches of 4 lanes (divide
//! by 4 for a configuration), whose verdicts are asserted equal to (b)'s before timing.
//!
//! SIMD dispatch (session 10): the kernel's lanes (`robot::lanes::f64x4`) are compiled twice,
//! for the build's target (SSE2 on a default x86-64 build) and with AVX2 enabled, and
//! `BatchChecker` runs the AVX2 copy where the CPU has it (`Simd::detect`), so the default
//! build gets 256-bit operations without `-C target-cpu`. `*_portable` benchmarks time the
//! other copy in the same run (what a CPU without AVX2 runs). Before session 10 the lanes were
//! `wide::f64x4`, whose instructions are fixed at compile time: session 8 measured (b)/(c)
//! 6.0–7.0× in the default build and 8.5–9.8× with `-C target-cpu=native` (README, "Session 8
//! check benchmarks and VAMP"). Nothing is fused on any target (no `mul_add`; the compiler
//! never contracts without fast-math), as the pose bound assumes.
//!
//! Session 8 cases: (b')/(c') the verdicts on free configurations only (every pair proved
//! clear, VAMP's "random valid" case), and (f)/(g) the conflict floods' check
//! (`any_closer_than` of R1 against R2 where the arms meet), scalar against
//! `BatchChecker::any_closer_than`.
//!
//! Run: `cargo bench --bench check -- --warm-up-time 1 --measurement-time 3`.
//!
//! Session 10 (2026-12-17, default build, load 1.1–1.5, 5 alternating rounds with the
//! issue's code `7bf9cfe` built here; medians of the rounds, per configuration):
//!
//! | benchmark | per configuration | issue's `full_configuration` / this |
//! |---|---:|---:|
//! | issue's `check/full_configuration` (its code) | 852 ns | 1.0× |
//! | `check/full_configuration` | 871 ns | 0.98× |
//! | `check/batched_verdict_x4` (AVX2 copy, dispatched) | 98.6 ns | 8.6× (8.3–8.8× per round) |
//! | `check/batched_verdict_x4_portable` (SSE2 copy) | 175 ns | 4.8× |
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
//! Verdicts, one run of `cargo bench --bench check -- --warm-up-time 1 --measurement-time 3
//! check/` (default build, SSE2; load average 4.0 → 2.8 during the run from the other
//! engineers' builds on the 2 cores; branch `kernel2`; (d) and (e) are the 4 lanes along one
//! motion, consecutive 1° steps of a3):
//!
//! | benchmark                                      | median per call | per configuration | (b) / this |
//! |------------------------------------------------|----------------:|------------------:|-----------:|
//! | (a) `check/full_configuration`                 |          828 ns |            828 ns |       1.0× |
//! | (b) `check/scalar_verdict`                     |          842 ns |            842 ns |       1.0× |
//! | (c) `check/batched_verdict_x4`                 |          596 ns |            149 ns |      5.65× |
//! | (d) `check/batched_verdict_x4_along_motion`    |          547 ns |            137 ns |      6.15× |
//! | (e) `check/scalar_verdict_along_motion`        |          870 ns |            870 ns |      0.97× |
//!
//! (c)/(a) = 5.56×, (d)/(e) = 6.36×. The 8× goal is not reached. A run under load 5.8 gave
//! (b) 1.90 µs, (c) 330 ns per configuration (5.8×), (d) 235 ns, (e) 1.49 µs (6.3×). (c)
//! computed 349 exact distances over its 256 lanes, (d) 331, and neither fell back. What
//! made (c) 3.0× → 5.65× (each step measured against (b) in one run): lane-wise exact
//! distances for point/line pairs (`collision::lane_distance`), DH rotations as signed
//! permutations and sparse shape points (3.0× → 4.0×), an adaptive self-pair order and an
//! obstacle ball pre-cull (→ 5.3×), and a sin/cos whose quadrant is found in f64 (wide's
//! emulates 64-bit integer lanes on SSE2). Profile of (c) before the last step: chain 40 %
//! (sin/cos most of it), posing and culling 35 %, lane distances 9 %, singularity 6 %.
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
use workcell::collision::{
    BatchChecker, PosedArm, Shapes, SplatShapes, all_pairs, any_closer_than, nearest_pair,
};
use workcell::cspace::{BuildOptions, CSpace};
use workcell::geometry::{BoundingBall, LineSsv, Ssv, distance_line_line, distance_ssv_ssv};
use workcell::robot::Kinematics;
use workcell::robot::batch::LANES;
use workcell::robot::lanes::Simd;
use workcell::scene::Scene;

const N: usize = 256;

fn v32(p: &Vector3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

fn parry_capsule(l: &LineSsv) -> Capsule {
    Capsule::new(v32(&l.a.coords), v32(&l.b.coords), l.radius as f32)
}

/// Configurations in batches of [`LANES`], joint-major (`batch[joint][lane]`); a last
/// partial chunk is dropped.
fn joint_major(configs: &[Vec<f64>]) -> Vec<Vec<[f64; LANES]>> {
    configs
        .chunks_exact(LANES)
        .map(|c| {
            (0..c[0].len())
                .map(|j| std::array::from_fn(|l| c[l][j]))
                .collect()
        })
        .collect()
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

    // (b) and (c): the C-space's verdict of a node (self → obstacle → singular, the first
    // failing category), with the margins of the paper's 1° C-space of this arm.
    let margins = CSpace::build(&scene, 0, &BuildOptions::default())
        .expect("paper cspace")
        .margins;
    let balls: Vec<BoundingBall> = obstacles.iter().map(Ssv::bounding_ball).collect();
    let threshold = arm.planning.singularity_threshold;
    let mut posed = PosedArm::empty(arm);
    // The scalar reference per node, as `cspace::preflight::check_node` decides it: culled
    // nearest pairs per shape, stopping at the first failing category.
    let mut scalar_verdict = |q: &[f64]| -> u8 {
        posed.set(arm, q).expect("pose");
        let all = Shapes {
            ssvs: &obstacles,
            balls: &balls,
        };
        for (p, &(i, k)) in self_pairs.iter().enumerate() {
            if distance_ssv_ssv(&posed.ssvs[i], &posed.ssvs[k]).distance < margins.pairs_m[p] {
                return 2;
            }
        }
        for (i, (s, ball)) in posed.ssvs.iter().zip(&posed.balls).enumerate() {
            if let Some((_, _, d)) =
                nearest_pair(Shapes::one(s, ball), all, all_pairs(1, obstacles.len()))
                && d.distance < margins.obstacle_m[i]
            {
                return 1;
            }
        }
        u8::from(
            robot
                .singularity(&posed.kin, threshold)
                .and_then(|s| s.kind)
                .is_some(),
        ) * 3
    };
    c.bench_function("check/scalar_verdict", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % N;
            scalar_verdict(black_box(&configs[i]))
        });
    });
    let mut checker = BatchChecker::new(
        arm,
        &obstacles,
        &self_pairs,
        &margins.obstacle_m,
        &margins.pairs_m,
        threshold,
    );
    // The same 256 configurations as 64 batches, joint-major.
    let batches = joint_major(&configs);
    let mut agree = 0;
    for (k, batch) in batches.iter().enumerate() {
        let got = checker.verdicts(batch).expect("verdicts");
        for (lane, v) in got.iter().enumerate() {
            agree += usize::from(*v as u8 == scalar_verdict(&configs[k * LANES + lane]));
        }
    }
    assert_eq!(agree, N, "batched verdicts differ from the scalar ones");
    let stats = checker.stats();
    eprintln!(
        "batched verdicts: {} exact distances and {} fallbacks over {} lanes",
        stats.exact_distances, stats.fallback_lanes, stats.lanes
    );
    c.bench_function("check/batched_verdict_x4", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % batches.len();
            checker.verdicts(black_box(&batches[i])).expect("verdicts")
        });
    });
    // (c) in the build target's instructions (SSE2 here), what a CPU without AVX2 runs.
    let mut portable = checker
        .clone()
        .with_simd(Simd::Portable)
        .expect("portable lanes run everywhere");
    eprintln!(
        "batched verdicts run {} lanes ({} in *_portable)",
        checker.simd().name(),
        portable.simd().name()
    );
    for batch in &batches {
        assert_eq!(
            portable.verdicts(batch).expect("verdicts"),
            checker.verdicts(batch).expect("verdicts"),
            "portable and dispatched lanes differ"
        );
    }
    c.bench_function("check/batched_verdict_x4_portable", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % batches.len();
            portable.verdicts(black_box(&batches[i])).expect("verdicts")
        });
    });

    // (c') and (b'): the same on free configurations only (VAMP's "random valid" case: every
    // pair of every lane is proved clear, no early exit), 256 of them drawn the same way.
    let free_configs: Vec<Vec<f64>> = std::iter::repeat_with(|| {
        robot
            .joints
            .iter()
            .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
            .collect::<Vec<f64>>()
    })
    .filter(|q| scalar_verdict(q) == 0)
    .take(N)
    .collect();
    let free_batches = joint_major(&free_configs);
    for batch in &free_batches {
        let got = checker.verdicts(batch).expect("verdicts");
        assert!(got.iter().all(|v| *v as u8 == 0), "free configurations");
    }
    c.bench_function("check/scalar_verdict_free", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % N;
            scalar_verdict(black_box(&free_configs[i]))
        });
    });
    c.bench_function("check/batched_verdict_x4_free", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % free_batches.len();
            checker
                .verdicts(black_box(&free_batches[i]))
                .expect("verdicts")
        });
    });

    // (d) VAMP's second case: the 4 lanes along one motion, consecutive 1° lattice steps of
    // joint a3 (the paper C-space's last axis) from each random configuration, kept inside
    // the joint's limits; (e) the scalar verdict of the same configurations.
    let step = 1f64.to_radians();
    let a3 = &robot.joints[2];
    let motion: Vec<Vec<[f64; LANES]>> = configs
        .chunks(LANES)
        .map(|c| {
            let start = c[0][2].min(a3.upper_rad - 3.0 * step);
            (0..robot.dof())
                .map(|j| {
                    std::array::from_fn(|l| {
                        if j == 2 {
                            start + step * l as f64
                        } else {
                            c[0][j]
                        }
                    })
                })
                .collect()
        })
        .collect();
    let motion_configs: Vec<Vec<f64>> = motion
        .iter()
        .flat_map(|b| (0..LANES).map(move |l| b.iter().map(|j| j[l]).collect()))
        .collect();
    let motion_scalar: Vec<u8> = motion_configs.iter().map(|q| scalar_verdict(q)).collect();
    let before = checker.stats();
    for (k, batch) in motion.iter().enumerate() {
        let got = checker.verdicts(batch).expect("verdicts");
        for (lane, v) in got.iter().enumerate() {
            assert_eq!(*v as u8, motion_scalar[k * LANES + lane], "along a motion");
        }
    }
    let after = checker.stats();
    eprintln!(
        "batched verdicts along a motion: {} exact distances and {} fallbacks over {} lanes",
        after.exact_distances - before.exact_distances,
        after.fallback_lanes - before.fallback_lanes,
        after.lanes - before.lanes
    );
    c.bench_function("check/batched_verdict_x4_along_motion", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % motion.len();
            checker.verdicts(black_box(&motion[i])).expect("verdicts")
        });
    });
    c.bench_function("check/scalar_verdict_along_motion", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % N;
            scalar_verdict(black_box(&motion_configs[i]))
        });
    });

    // (f) and (g): the conflict-region flood's check (issue 12): is any shape of R1 closer
    // than the safety margin to R2 posed at one configuration, (f) scalar posing +
    // `any_closer_than`, (g) `BatchChecker::any_closer_than` on 4 lanes (per call; divide by
    // 4). As in a flood, which runs where the arms meet: batch `k` has R1 at 4 configurations
    // scattered (±0.15 rad per joint) around the point a fraction `u_k` along its straight
    // start-to-goal motion, and R2 at the same fraction of its own (the paper's arms cross
    // mid-way). The answers are asserted equal first.
    let other_arm = &scene.arms[1];
    let lerp = |a: &[f64], b: &[f64], u: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + u * (y - x)).collect()
    };
    let fractions: Vec<f64> = (0..N / LANES)
        .map(|k| k as f64 / (N / LANES) as f64)
        .collect();
    let meet_configs: Vec<Vec<f64>> = (0..N)
        .map(|i| {
            let centre = lerp(&arm.start_rad, &arm.goal_rad, fractions[i / LANES]);
            centre
                .iter()
                .zip(&robot.joints)
                .map(|(c, j)| (c + rng.random_range(-0.15..0.15)).clamp(j.lower_rad, j.upper_rad))
                .collect()
        })
        .collect();
    let meet_batches = joint_major(&meet_configs);
    let others: Vec<PosedArm> = fractions
        .iter()
        .map(|&u| {
            let mut p = PosedArm::empty(other_arm);
            p.set(
                other_arm,
                &lerp(&other_arm.start_rad, &other_arm.goal_rad, u),
            )
            .expect("pose R2");
            p
        })
        .collect();
    let splats: Vec<SplatShapes> = others
        .iter()
        .map(|o| SplatShapes::new(o.shapes()))
        .collect();
    let margin = scene.safety_margin_m;
    let mut mine = PosedArm::empty(arm);
    let mut scalar_closer = |i: usize| -> bool {
        mine.set(arm, &meet_configs[i]).expect("pose");
        any_closer_than(mine.shapes(), others[i / LANES].shapes(), margin)
    };
    let mut flood_checker = BatchChecker::new(arm, &[], &[], &[], &[], 0.0);
    let mut closer = 0;
    for (k, batch) in meet_batches.iter().enumerate() {
        let got = flood_checker
            .any_closer_than(batch, &splats[k], margin)
            .expect("lanes");
        for (lane, g) in got.iter().enumerate() {
            assert_eq!(*g, scalar_closer(k * LANES + lane), "closer");
            closer += usize::from(*g);
        }
    }
    eprintln!(
        "conflict check: {closer} of {N} configurations closer than the margin; {} fallbacks",
        flood_checker.stats().fallback_lanes
    );
    c.bench_function("check/scalar_any_closer_than", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % N;
            scalar_closer(black_box(i))
        });
    });
    c.bench_function("check/batched_any_closer_than_x4", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % meet_batches.len();
            flood_checker
                .any_closer_than(black_box(&meet_batches[i]), &splats[i], margin)
                .expect("lanes")
        });
    });
    let mut portable_flood = flood_checker
        .clone()
        .with_simd(Simd::Portable)
        .expect("portable lanes run everywhere");
    c.bench_function("check/batched_any_closer_than_x4_portable", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % meet_batches.len();
            portable_flood
                .any_closer_than(black_box(&meet_batches[i]), &splats[i], margin)
                .expect("lanes")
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
