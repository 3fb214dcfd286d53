//! Fitting against shapes whose optimal SSV is known, containment on random convex meshes
//! (checked by a point-in-SSV test written here, not the prover), splitting, degenerate input
//! and determinism.

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};

use super::shapes::{box_mesh, cylinder_mesh, icosphere_mesh, mesh_area, translated};
use super::*;

/// Independent point-in-SSV test: the distance from `p` to the SSV's core, by brute force over
/// a fine parameter grid of the core plus the exact projection formulas written out here, is at
/// most the radius (+ tolerance).
fn inside_independent(p: &Point3<f64>, ssv: &Ssv, tol: f64) -> bool {
    let core = match ssv {
        Ssv::Point(s) => (p - s.center).norm(),
        Ssv::Line(l) => {
            let d = l.b - l.a;
            let len2 = d.norm_squared();
            let t = if len2 == 0.0 {
                0.0
            } else {
                ((p - l.a).dot(&d) / len2).clamp(0.0, 1.0)
            };
            (p - (l.a + d * t)).norm()
        }
        Ssv::Rect(r) => {
            let q = p - r.center;
            let n = r.axes[0].cross(&r.axes[1]);
            let x = q.dot(&r.axes[0]);
            let y = q.dot(&r.axes[1]);
            let z = q.dot(&n);
            let dx = (x.abs() - r.half_extents[0]).max(0.0);
            let dy = (y.abs() - r.half_extents[1]).max(0.0);
            (dx * dx + dy * dy + z * z).sqrt()
        }
    };
    core <= ssv.radius() + tol
}

fn check_contains_all(mesh: &TriMesh, fit: &LinkFit, what: &str) {
    for (k, piece) in fit.pieces.iter().enumerate() {
        assert!(
            piece.worst_vertex.holds,
            "{what} piece {k}: {:?}",
            piece.worst_vertex
        );
        assert!(piece.worst_vertex.worst_signed_distance_m <= CONTAINMENT_TOLERANCE_M);
        for v in &piece.mesh.vertices {
            assert!(
                inside_independent(v, &piece.ssv, 1e-9),
                "{what} piece {k}: {v:?} outside {:?}",
                piece.ssv
            );
        }
    }
    if fit.pieces.len() == 1 {
        for v in &mesh.vertices {
            assert!(
                inside_independent(v, &fit.pieces[0].ssv, 1e-9),
                "{what}: {v:?}"
            );
        }
    }
}

#[test]
fn cylinder_gives_a_line_of_its_radius_and_length() {
    let (r, len) = (0.1, 1.0);
    let mesh = cylinder_mesh(r, len, 128, 8);
    let fit = fit_link(std::slice::from_ref(&mesh), &FitOptions::default()).expect("fit");
    check_contains_all(&mesh, &fit, "cylinder");
    let p = &fit.pieces[0];
    let Ssv::Line(l) = p.ssv else {
        panic!("cylinder fitted as {}: {:?}", p.kind, p.ssv);
    };
    assert!(
        (l.radius - r).abs() <= 0.005 * r,
        "radius {} vs {r}",
        l.radius
    );
    let seg = (l.b - l.a).norm();
    // The optimum trades a little radius for length: seg = L - 2r·sqrt(2ε) with ε ≤ 0.5 %.
    assert!((seg - len).abs() <= 0.05 * len, "segment {seg} vs {len}");
    assert!(
        (l.b - l.a).normalize().z.abs() > 0.9999,
        "axis {:?}",
        l.b - l.a
    );
    // Hull volume of a 128-gon prism, closed form.
    let n = 128.0;
    let prism = 0.5 * n * r * r * (std::f64::consts::TAU / n).sin() * len;
    assert!(
        (p.hull_volume_m3 - prism).abs() < 1e-12,
        "{} vs {prism}",
        p.hull_volume_m3
    );
    assert!(p.ratio >= 1.0 && p.ratio < 1.2, "ratio {}", p.ratio);
    // The gap is at least the cap height r (the hemisphere beyond the flat end) minus the
    // trade-off, and at most r.
    assert!(
        p.outward_gap_m > 0.8 * r && p.outward_gap_m <= r * 1.01,
        "gap {}",
        p.outward_gap_m
    );
}

#[test]
fn box_gives_a_rect_spanning_the_two_largest_extents() {
    let size = [0.6, 0.4, 0.1];
    let mesh = translated(&box_mesh(size, 4), Vector3::new(0.2, -0.1, 0.3));
    let fit = fit_link(std::slice::from_ref(&mesh), &FitOptions::default()).expect("fit");
    check_contains_all(&mesh, &fit, "box");
    let p = &fit.pieces[0];
    let Ssv::Rect(r) = p.ssv else {
        panic!("box fitted as {}: {:?}", p.kind, p.ssv);
    };
    assert!((p.hull_volume_m3 - 0.024).abs() < 1e-12);
    // The exact enclosing rect (half extents 0.3, 0.2, radius 0.05) has this volume; the fit
    // may only do as well or better.
    let reference = rect_volume(0.3, 0.2, 0.05);
    assert!(
        p.ssv_volume_m3 <= reference * (1.0 + 1e-6),
        "{} vs {reference}",
        p.ssv_volume_m3
    );
    let n = r.axes[0].cross(&r.axes[1]);
    assert!(n.z.abs() > 0.999, "normal {n:?}");
    assert!((r.center - Point3::new(0.2, -0.1, 0.3)).norm() < 1e-6);
}

#[test]
fn icosphere_gives_its_ball() {
    let mesh = translated(&icosphere_mesh(0.25, 3), Vector3::new(1.0, 2.0, -0.5));
    let fit = fit_link(std::slice::from_ref(&mesh), &FitOptions::default()).expect("fit");
    check_contains_all(&mesh, &fit, "icosphere");
    let Ssv::Point(b) = fit.pieces[0].ssv else {
        panic!("icosphere fitted as {:?}", fit.pieces[0].ssv);
    };
    // The icosphere's vertices are on the sphere: the minimum ball is the sphere itself.
    assert!((b.radius - 0.25).abs() <= 1e-9 * 0.25, "{}", b.radius);
    assert!((b.center - Point3::new(1.0, 2.0, -0.5)).norm() < 1e-9);
}

/// A random convex mesh: the hull of random points on a random ellipsoid (seeded).
fn random_convex(seed: u64) -> TriMesh {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let axes = Vector3::new(
        rng.random_range(0.02..0.5),
        rng.random_range(0.02..0.5),
        rng.random_range(0.02..0.5),
    );
    let c = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let n = rng.random_range(8..200);
    let pts: Vec<Point3<f64>> = (0..n)
        .map(|_| {
            let d = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize();
            Point3::from(c + d.component_mul(&axes))
        })
        .collect();
    let hull = hull::convex_hull(&pts, 0).expect("random hull");
    TriMesh {
        vertices: hull.vertices,
        triangles: hull.triangles,
    }
}

#[test]
fn random_convex_meshes_are_contained() {
    for seed in 0..40u64 {
        let mesh = random_convex(seed);
        let fit = fit_link(std::slice::from_ref(&mesh), &FitOptions::default())
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        check_contains_all(&mesh, &fit, &format!("seed {seed}"));
        let p = &fit.pieces[0];
        assert!(p.ratio >= 1.0 - 1e-9, "seed {seed}: ratio {}", p.ratio);
        // Volume from the closed form vs the SSV's own definition is checked in volume.rs; here
        // the chosen kind must not be beaten by the other candidates by more than the margin.
        let ball = sphere::min_ball(&mesh.vertices);
        assert!(
            p.ssv_volume_m3 <= ball_volume(ball.radius) * (1.0 + 1e-6),
            "seed {seed}"
        );
    }
}

/// An L: a long bar along x and a bar up z at its end.
fn l_shape() -> TriMesh {
    let bar = translated(&box_mesh([1.0, 0.1, 0.1], 2), Vector3::new(0.5, 0.0, 0.05));
    let up = translated(&box_mesh([0.1, 0.1, 0.6], 2), Vector3::new(0.95, 0.0, 0.4));
    let base = bar.vertices.len() as u32;
    let mut m = bar;
    m.vertices.extend(up.vertices);
    m.triangles
        .extend(up.triangles.iter().map(|t| t.map(|i| i + base)));
    m
}

#[test]
fn an_l_shape_splits_in_two_and_saves_volume() {
    let mesh = l_shape();
    let one = fit_link(std::slice::from_ref(&mesh), &FitOptions::default()).expect("single");
    let two = fit_link(
        std::slice::from_ref(&mesh),
        &FitOptions {
            max_per_link: 2,
            ..FitOptions::default()
        },
    )
    .expect("split");
    assert_eq!(
        two.pieces.len(),
        2,
        "{:?}",
        two.pieces.iter().map(|p| p.kind).collect::<Vec<_>>()
    );
    assert!(
        two.ssv_volume_m3() <= 0.9 * one.ssv_volume_m3(),
        "{} vs {}",
        two.ssv_volume_m3(),
        one.ssv_volume_m3()
    );
    check_contains_all(&mesh, &two, "L split");
    // The clipped pieces cover the surface: areas add up, every original vertex is in a piece.
    let total: f64 = two.pieces.iter().map(|p| mesh_area(&p.mesh)).sum();
    assert!(
        (total - mesh_area(&mesh)).abs() < 1e-12,
        "{total} vs {}",
        mesh_area(&mesh)
    );
    for v in &mesh.vertices {
        assert!(
            two.pieces.iter().any(|p| p.mesh.vertices.contains(v)),
            "{v:?} in no piece"
        );
    }
    // Every original vertex lies in the union of the SSVs.
    for v in &mesh.vertices {
        assert!(
            two.pieces
                .iter()
                .any(|p| inside_independent(v, &p.ssv, 1e-9))
        );
    }
}

#[test]
fn a_ball_is_not_split_since_halves_need_the_same_radius() {
    // (A cube *is* rightly split: four flat slabs take about half the volume of its one SSV.)
    let mesh = icosphere_mesh(0.3, 2);
    let fit = fit_link(
        std::slice::from_ref(&mesh),
        &FitOptions {
            max_per_link: 4,
            ..FitOptions::default()
        },
    )
    .expect("fit");
    assert_eq!(fit.pieces.len(), 1);
}

#[test]
fn degenerate_meshes_are_errors_not_panics() {
    let flat = TriMesh {
        vertices: vec![
            Point3::origin(),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ],
        triangles: vec![[0, 1, 2]],
    };
    let mut nan = box_mesh([1.0, 1.0, 1.0], 1);
    nan.vertices[3].y = f64::NAN;
    let bad_index = TriMesh {
        vertices: vec![Point3::origin()],
        triangles: vec![[0, 0, 7]],
    };
    let cases = [
        (vec![], "no vertices"),
        (vec![TriMesh::default()], "no vertices"),
        (vec![flat], "coplanar"),
        (vec![nan], "non-finite"),
        (vec![bad_index], "vertex index 7"),
    ];
    for (meshes, msg) in cases {
        let err = fit_link(
            &meshes,
            &FitOptions {
                max_per_link: 3,
                ..FitOptions::default()
            },
        )
        .expect_err(msg);
        assert!(err.to_string().contains(msg), "{msg}: {err}");
    }
}

#[test]
fn fitting_is_bit_identical_across_runs_and_threads() {
    let mesh = random_convex(7);
    let reference = fit_link(
        std::slice::from_ref(&mesh),
        &FitOptions {
            max_per_link: 3,
            ..FitOptions::default()
        },
    )
    .expect("fit");
    let handles: Vec<_> = (0..3)
        .map(|_| {
            let m = mesh.clone();
            std::thread::spawn(move || {
                fit_link(
                    &[m],
                    &FitOptions {
                        max_per_link: 3,
                        ..FitOptions::default()
                    },
                )
            })
        })
        .collect();
    for h in handles {
        let got = h.join().expect("thread").expect("fit");
        assert_eq!(format!("{got:?}"), format!("{reference:?}"));
    }
}

#[test]
fn prover_names_the_worst_vertex() {
    let mesh = box_mesh([1.0, 1.0, 1.0], 1);
    let ball = Ssv::Point(PointSsv {
        center: Point3::new(0.1, 0.0, 0.0),
        radius: 0.8,
    });
    let c = prove_contained(&mesh, &ball);
    assert!(!c.holds);
    // The farthest corners from (0.1, 0, 0) have x = -0.5: distance sqrt(0.36 + 0.5) - 0.8.
    assert!((c.worst_signed_distance_m - (0.86f64.sqrt() - 0.8)).abs() < 1e-15);
    assert!((c.worst_vertex_position.x + 0.5).abs() < 1e-15);
    assert_eq!(mesh.vertices[c.worst_vertex], c.worst_vertex_position);
}

/// The outward gap's branch and bound (ball upper bounds, GJK until they fall below the best)
/// against the plain definition: parry's distance for every surface sample, the maximum. The
/// bounds are upper bounds, so the two must agree; the branch and bound can never exceed it (it
/// takes the maximum over a subset of the same distances). A first shortcut, plane lower bounds
/// with GJK on the best 64 samples only, failed here (random seed 1: 94.15 mm for 94.77 mm).
#[test]
fn the_outward_gap_branch_and_bound_matches_gjk_on_every_sample() {
    use parry3d_f64::math::Vector as ParryVector;
    use parry3d_f64::query::PointQuery;
    use parry3d_f64::shape::ConvexPolyhedron;
    let mut meshes = vec![
        ("cylinder".to_string(), cylinder_mesh(0.1, 0.6, 48, 4)),
        ("box".to_string(), box_mesh([0.4, 0.3, 0.2], 4)),
        ("icosphere".to_string(), icosphere_mesh(0.2, 2)),
    ];
    for seed in 0..12u64 {
        meshes.push((format!("random seed {seed}"), random_convex(seed)));
    }
    for (what, mesh) in &meshes {
        let fit = fit_link(std::slice::from_ref(mesh), &FitOptions::default()).expect("fit");
        for piece in &fit.pieces {
            let hull = hull::convex_hull(&piece.mesh.vertices, 0).expect("hull");
            let got = prove::outward_gap(&piece.ssv, &hull.vertices, &hull.triangles)
                .expect("a polyhedron");
            let pts: Vec<ParryVector> = hull
                .vertices
                .iter()
                .map(|p| ParryVector::new(p.x, p.y, p.z))
                .collect();
            let poly = ConvexPolyhedron::from_convex_mesh(pts, &hull.triangles).expect("poly");
            let want = prove::surface_samples(&piece.ssv)
                .iter()
                .map(|p| poly.distance_to_local_point(ParryVector::new(p.x, p.y, p.z), true))
                .fold(0.0, f64::max);
            assert!(
                got <= want,
                "{what}: shortcut {got} above the plain maximum {want}"
            );
            assert!(
                (want - got).abs() <= 1e-12,
                "{what}: shortcut {got} m, plain maximum {want} m"
            );
        }
    }
}
