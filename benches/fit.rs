//! Fitting SSVs to a generated 7-link robot's meshes (about 5 000 triangles per link:
//! cylinders, boxes and icospheres, 34 000 triangles in all), one link at a time on one thread,
//! and loading a sidecar (parse + containment re-check of every piece against its meshes);
//! then the generated mesh arm through the real loader (`generated_arm`).
//!
//! Run: `cargo bench --bench fit -- --warm-up-time 1 --measurement-time 5`.
//!
//! Results (criterion median; 2-core VM shared with two other builds, load 4–5, so expect up
//! to 2x; 2026-12-16, branch `fit`):
//!
//! | benchmark | median | target |
//! |-----------|-------:|-------:|
//! | `fit/seven_links_one_ssv_each` | 217 ms (load ~4), 326 ms (load 5.3) | ≤ 1 s |
//! | `fit/seven_links_up_to_3_each` | 1.12 s (load 5.3) | |
//! | `sidecar/parse_and_recheck_seven_links` | 0.28–0.35 ms | ≤ 50 ms |
//!
//! Through the real loader, the generated arm of `tests/integration/mesh_gen.rs` (7 mesh links,
//! 444 triangles; 2026-12-16, branch `wire`, load 1.6–3; same run: the two rows above 217 ms
//! and 0.22 ms, `up_to_3` 715 ms):
//!
//! | benchmark | median | target |
//! |-----------|-------:|-------:|
//! | `generated_arm/fit_sidecar_7_links` (fit, prove, digests, 2 000-sample pair check) | 14.5 ms | |
//! | `generated_arm/load_urdf_with_sidecar` (URDF + meshes read, digests, fresh, re-proof) | 1.01 ms | ≤ 50 ms |

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::path::Path;
use workcell::geometry::TriMesh;
use workcell::geometry::fit::shapes::{box_mesh, cylinder_mesh, icosphere_mesh, translated};

use workcell::geometry::fit::{FitOptions, fit_link};
use workcell::robot::fitted::{DEFAULT_SELF_CHECK, fit_sidecar, load_sidecar};
use workcell::robot::{
    MeshDigest, Sidecar, read_sidecar, recheck_containment, sha256_hex, sidecar_shapes,
    write_sidecar,
};

/// Seven links of about 5 000 triangles each.
fn robot_meshes() -> Vec<TriMesh> {
    vec![
        box_mesh([0.4, 0.4, 0.2], 20),
        cylinder_mesh(0.12, 0.4, 64, 38),
        translated(
            &box_mesh([0.7, 0.18, 0.15], 20),
            Vector3::new(0.3, 0.0, 0.0),
        ),
        cylinder_mesh(0.08, 0.6, 64, 38),
        icosphere_mesh(0.1, 4),
        cylinder_mesh(0.05, 0.15, 64, 38),
        icosphere_mesh(0.06, 4),
    ]
}

fn bench_fit(c: &mut Criterion) {
    let meshes = robot_meshes();
    let triangles: usize = meshes.iter().map(|m| m.triangles.len()).sum();
    eprintln!("fit: 7 links, {triangles} triangles");
    let mut g = c.benchmark_group("fit");
    g.sample_size(10);
    g.bench_function("seven_links_one_ssv_each", |b| {
        b.iter(|| {
            for m in &meshes {
                black_box(fit_link(std::slice::from_ref(m), &FitOptions::default()).unwrap());
            }
        });
    });
    g.bench_function("seven_links_up_to_3_each", |b| {
        let opts = FitOptions {
            max_per_link: 3,
            ..FitOptions::default()
        };
        b.iter(|| {
            for m in &meshes {
                black_box(fit_link(std::slice::from_ref(m), &opts).unwrap());
            }
        });
    });
    g.finish();
}

/// The sidecar text of the seven links (one SSV each) and the links' meshes by name.
fn sidecar_text() -> (String, BTreeMap<String, TriMesh>) {
    let mut shapes = Vec::new();
    let mut meshes = BTreeMap::new();
    for (k, m) in robot_meshes().into_iter().enumerate() {
        let link = format!("link_{k}");
        let fit = fit_link(std::slice::from_ref(&m), &FitOptions::default()).unwrap();
        shapes.extend(sidecar_shapes(&link, &m, &fit).unwrap());
        meshes.insert(link, m);
    }
    let sidecar = Sidecar {
        robot: "bench.urdf".into(),
        robot_sha256: sha256_hex(b"bench"),
        meshes: (0..7)
            .map(|k| MeshDigest {
                uri: format!("package://bench/meshes/link_{k}.stl"),
                sha256: sha256_hex(format!("{k}").as_bytes()),
            })
            .collect(),
        options: FitOptions::default(),
        shapes,
        allowed_pairs: Vec::new(),
        self_check: None,
    };
    (write_sidecar(&sidecar), meshes)
}

fn bench_load(c: &mut Criterion) {
    let (text, meshes) = sidecar_text();
    let path = Path::new("bench.ssv.toml");
    let mut g = c.benchmark_group("sidecar");
    g.bench_function("parse_and_recheck_seven_links", |b| {
        b.iter(|| {
            let sidecar = read_sidecar(path, black_box(&text)).unwrap();
            recheck_containment(&sidecar, path, &meshes).unwrap();
            black_box(sidecar)
        });
    });
    g.finish();
}

#[allow(dead_code)]
#[path = "../tests/integration/mesh_gen.rs"]
mod mesh_gen;

/// The generated arm of `tests/integration/mesh_gen.rs` through the real loader: `workcell
/// fit`'s work (fit, prove, digests, allowed-pair sampling; no file written) and loading the
/// URDF with its sidecar (URDF + meshes read, digests, freshness, containment re-proven).
fn bench_generated_arm(c: &mut Criterion) {
    let dir = mesh_gen::scratch("bench_fit_generated");
    let urdf = mesh_gen::write_package(&dir);
    let sources = workcell::robot::mesh::MeshSources::default()
        .with_cli(&[("my_robot_support".into(), dir.join("my_robot_support"))]);
    let robot = workcell::robot::Robot::from_file_with(&urdf, &sources).unwrap();
    let sidecar = fit_sidecar(&robot, &FitOptions::default(), &DEFAULT_SELF_CHECK).unwrap();
    let path = dir.join("my_robot.ssv.toml");
    std::fs::write(&path, write_sidecar(&sidecar)).unwrap();
    let mut g = c.benchmark_group("generated_arm");
    g.sample_size(20);
    g.bench_function("fit_sidecar_7_links", |b| {
        b.iter(|| {
            black_box(fit_sidecar(&robot, &FitOptions::default(), &DEFAULT_SELF_CHECK).unwrap())
        });
    });
    g.bench_function("load_urdf_with_sidecar", |b| {
        b.iter(|| {
            let robot = workcell::robot::Robot::from_file_with(&urdf, &sources).unwrap();
            black_box(load_sidecar(robot, &path).unwrap())
        });
    });
    g.finish();
}

criterion_group!(benches, bench_fit, bench_load, bench_generated_arm);
criterion_main!(benches);
