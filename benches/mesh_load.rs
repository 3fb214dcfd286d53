//! Loading a URDF robot with collision meshes: the generated Table-1-shaped arm of
//! `tests/integration/mesh_gen.rs` (seven links; binary and ASCII STL, OBJ, DAE; 444
//! triangles), resolved through `package://` and read, parsed and placed in the body frames.
//!
//! | date       | machine                  | median  |
//! |------------|--------------------------|---------|
//! | 2026-12-16 | 2 cores shared with two other builds | 1.72 ms |

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};

#[allow(dead_code)]
#[path = "../tests/integration/mesh_gen.rs"]
mod mesh_gen;

fn load_mesh_robot(c: &mut Criterion) {
    let dir = mesh_gen::scratch("bench_mesh_load");
    let urdf = mesh_gen::write_package(&dir);
    let sources = workcell::robot::mesh::MeshSources::default()
        .with_cli(&[("my_robot_support".into(), dir.join("my_robot_support"))]);
    let robot = workcell::robot::Robot::from_file_with(&urdf, &sources).unwrap();
    assert_eq!(robot.meshes.len(), 7);
    c.bench_function("load generated mesh robot (7 meshes)", |b| {
        b.iter(|| workcell::robot::Robot::from_file_with(&urdf, &sources).unwrap());
    });
}

criterion_group!(benches, load_mesh_robot);
criterion_main!(benches);
