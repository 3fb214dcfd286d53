//! Kinematics of the 6R KUKA KR from `robots/kuka_kr.dh.toml`: forward kinematics (the
//! planner calls it ~1.3 M times per grid), the flange Jacobian and the singularity measures.
//!
//! Run: `cargo bench --bench kinematics -- --warm-up-time 1 --measurement-time 3`.
//!
//! Results (median, ns; 2-core machine under a load average of ~4.4 from parallel builds,
//! so expect lower numbers on an idle one; rustc 1.95, nalgebra 0.35):
//!
//! | version | fk_into | fk (allocating) | six_sin_cos | jacobian | singularity | posed_shapes |
//! |---------|---------|-----------------|-------------|----------|-------------|--------------|
//! | 0.1.0   | 141     | 177             | 52          | 38       | 62          | 75           |
//!

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use workcell::robot::{DEFAULT_SINGULARITY_THRESHOLD, Kinematics, Robot};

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

criterion_group!(benches, kinematics);
criterion_main!(benches);
