//! Kinematics of the 6R KUKA KR from `robots/kuka_kr.dh.toml`: forward kinematics (the
//! planner calls it ~1.3 M times per grid), the flange Jacobian and the singularity measures.
//!
//! Run: `cargo bench --bench kinematics -- --warm-up-time 1 --measurement-time 3`.
//!
//! Results (median, ns; 2-core machine under a load average of ~4.4 from parallel builds,
//! so expect lower numbers on an idle one; rustc 1.95, nalgebra 0.35):
//!
//! | version | `fk_into` | fk (allocating) | `six_sin_cos` | jacobian | singularity | `posed_shapes` |
//! |---------|---------|-----------------|-------------|----------|-------------|--------------|
//! | 0.1.0   | 141     | 177             | 52          | 38       | 62          | 75           |
//!
//! `suffix_64_configurations` (issue 12, 2026-12-17, load about 1.2, one run): the frames from
//! joint 3 on and the flange origins of 64 configurations of one C-space row, half angles
//! given: AVX2 lanes 737 ns (11.5 ns per configuration), portable (SSE2) lanes 1.19 µs,
//! the scalar chain one configuration at a time 3.62 µs: 4.9x and 3.0x.
//!

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use workcell::robot::lanes::Simd;
use workcell::robot::suffix::{self, SuffixFrames};
use workcell::robot::{DEFAULT_SINGULARITY_THRESHOLD, Kinematics, Robot, joint_turned};

fn kinematics(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_kr.dh.toml");
    let Ok(robot) = Robot::from_file(&path) else {
        eprintln!("cannot load {}", path.display());
        return;
    };
    let base = Isometry3::from_parts(
        Translation3::new(0.5, -0.3, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4),
    );
    let q = [0.3, -0.7, -2.6, 0.4, -1.0, 0.2];
    let mut kin = Kinematics::new(robot.dof());

    c.bench_function("fk_into", |b| {
        b.iter(|| {
            let _ = robot.forward_kinematics_into(black_box(&base), black_box(&q), &mut kin);
            black_box(&kin);
        });
    });
    // Reference: the six sin_cos calls FK cannot avoid.
    c.bench_function("six_sin_cos", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &x in black_box(&q) {
                let (s, c) = (0.5 * x).sin_cos();
                acc += s * c;
            }
            black_box(acc)
        });
    });
    c.bench_function("fk", |b| {
        b.iter(|| black_box(robot.forward_kinematics(black_box(&base), black_box(&q))));
    });
    let _ = robot.forward_kinematics_into(&base, &q, &mut kin);
    c.bench_function("jacobian", |b| {
        b.iter(|| black_box(robot.jacobian(black_box(&kin))));
    });
    c.bench_function("singularity", |b| {
        b.iter(|| black_box(robot.singularity(black_box(&kin), DEFAULT_SINGULARITY_THRESHOLD)));
    });
    let mut shapes = Vec::with_capacity(robot.shapes.len());
    c.bench_function("posed_shapes", |b| {
        b.iter(|| {
            robot.posed_shapes(black_box(&kin), &mut shapes);
            black_box(&shapes);
        });
    });
}

/// The C-space builder's row kinematics (`robot::suffix`): 64 configurations that share
/// joints 1 and 2, their link frames from joint 3 on and flange origins, in SIMD lanes (each
/// instruction set the CPU runs) against the same frames one configuration at a time with
/// the scalar chain's operations (what the builder did before, `Checker::move_from`). The
/// half angles come precomputed in both, as the builder has them.
fn suffix_rows(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_kr.dh.toml");
    let Ok(robot) = Robot::from_file(&path) else {
        eprintln!("cannot load {}", path.display());
        return;
    };
    let n = robot.dof();
    let (first, len) = (2usize, 64usize);
    let base = Isometry3::identity();
    let qs: Vec<Vec<f64>> = (0..len)
        .map(|k| {
            let t = k as f64 / len as f64;
            vec![0.3, -0.7, -2.6 + t, 0.4 - t, -1.0 + 0.5 * t, 0.2 + t]
        })
        .collect();
    let kin = robot.forward_kinematics(&base, &qs[0]).unwrap();
    let start = kin.world_from_dh[first];
    let stride = len.next_multiple_of(suffix::LANES);
    let (mut sin, mut cos) = (
        vec![0.0; (n - first) * stride],
        vec![1.0; (n - first) * stride],
    );
    for (k, q) in qs.iter().enumerate() {
        for i in first..n {
            let (s, c) = (0.5 * (q[i] + robot.joints[i].offset_rad)).sin_cos();
            sin[(i - first) * stride + k] = s;
            cos[(i - first) * stride + k] = c;
        }
    }
    let mut group = c.benchmark_group("suffix_64_configurations");
    for simd in Simd::available() {
        let mut frames = SuffixFrames::default();
        group.bench_function(format!("lanes_{}", simd.name()), |b| {
            b.iter(|| {
                frames.compute(&robot, simd, first, black_box(&start), (&sin, &cos), len);
                black_box(frames.tcp(len - 1));
            });
        });
    }
    let mut links = vec![Isometry3::identity(); n + 1];
    group.bench_function("scalar_chain", |b| {
        b.iter(|| {
            let mut last = Vector3::zeros();
            for k in 0..len {
                let mut link = black_box(start);
                for i in first..n {
                    let joint = &robot.joints[i];
                    let frame = if i == first {
                        link
                    } else {
                        link * joint.parent_from_joint
                    };
                    let half = (sin[(i - first) * stride + k], cos[(i - first) * stride + k]);
                    link = joint_turned(&frame, joint, joint.axis_is_z(), half);
                    links[i + 1] = link;
                }
                let shift = link
                    .rotation
                    .transform_vector(&robot.link_n_from_flange.translation.vector);
                last = link.translation.vector + shift;
            }
            black_box((&links, last));
        });
    });
    group.finish();
}

criterion_group!(benches, kinematics, suffix_rows);
criterion_main!(benches);
