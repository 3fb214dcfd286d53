//! Fitting SSVs to a generated 7-link robot's meshes (about 5 000 triangles per link:
//! cylinders, boxes and icospheres, 34 000 triangles in all), one link at a time on one thread,
//! and loading a sidecar (parse + containment re-check of every piece against its meshes).
//!
//! Run: `cargo bench --bench fit -- --warm-up-time 1 --measurement-time 5`.
//!
//! Results (criterion median; 2-core VM shared with two other builds, so expect ±30 %):
//!
//! | benchmark | median | target |
//! |-----------|-------:|-------:|
//! | see the README table | | ≤ 1 s / ≤ 50 ms |

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use workcell::geometry::TriMesh;
use workcell::geometry::fit::shapes::{box_mesh, cylinder_mesh, icosphere_mesh, translated};
use workcell::geometry::fit::{FitOptions, fit_link};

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

criterion_group!(benches, bench_fit);
criterion_main!(benches);
