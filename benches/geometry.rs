//! Per-call cost of the closed-form SSV distances, and of parry3d's GJK `query::distance` on the
//! same capsule / rounded-rectangle pairs as a peer.
//!
//! Each benchmark cycles through 256 fixed, seeded random pairs (coordinates in ±1 m, radii up to
//! 0.15 m, half extents up to 0.6 m) so branches are not trivially predicted; the reported time is
//! per call. parry3d is built with its default `f32` scalar; ours is `f64`.
//!
//! Run: `cargo bench --bench geometry -- --warm-up-time 1 --measurement-time 3`.
//!
//! Results (criterion median ns per call; 2-core VM shared with other builds, load ~4.3, so
//! expect ±30 %; rustc 1.95; commit "segment-rectangle in the rectangle's frame"):
//!
//! | pair         | workcell (f64) | parry3d 0.31 GJK (f32) | parry / workcell |
//! |--------------|---------------:|-----------------------:|-----------------:|
//! | point–point  |            3.0 |                        |                  |
//! | point–line   |            9.9 |                        |                  |
//! | point–rect   |           11.5 |                        |                  |
//! | line–line    |           23.3 |                   1363 |              58x |
//! | line–rect    |           55.5 |                   1216 |              22x |
//! | rect–rect    |            230 |                    861 |             3.7x |
//! | line–line via `distance_ssv_ssv` | 22.3 |            |                  |
//!
//! On these pairs parry's distance was never below ours by more than 6e-8 m (its f32) and above
//! it by up to 5.9 mm (GJK over-estimates clearance; see FACTS.md).

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Point3, Vector3};
use parry3d::math::{Matrix, Pose, Rotation, Vector};
use parry3d::shape::{Capsule, Cuboid, RoundCuboid};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use workcell::geometry::{
    LineSsv, PointSsv, RectSsv, Ssv, distance_line_line, distance_line_rect, distance_point_line,
    distance_point_point, distance_point_rect, distance_rect_rect, distance_ssv_ssv,
};

const N: usize = 256;

fn rand_point(rng: &mut ChaCha8Rng) -> Point3<f64> {
    Point3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    )
}

fn rand_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = rand_point(rng).coords;
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

fn rand_radius(rng: &mut ChaCha8Rng) -> f64 {
    rng.random_range(0.0..0.15)
}

fn rand_ball(rng: &mut ChaCha8Rng) -> PointSsv {
    PointSsv {
        center: rand_point(rng),
        radius: rand_radius(rng),
    }
}

fn rand_capsule(rng: &mut ChaCha8Rng) -> LineSsv {
    LineSsv {
        a: rand_point(rng),
        b: rand_point(rng),
        radius: rand_radius(rng),
    }
}

fn rand_rect(rng: &mut ChaCha8Rng) -> RectSsv {
    let e0 = rand_unit(rng);
    let e1 = loop {
        let w = e0.cross(&rand_unit(rng));
        if w.norm() > 0.1 {
            break w.normalize();
        }
    };
    RectSsv {
        center: rand_point(rng),
        axes: [e0, e1],
        half_extents: [rng.random_range(0.0..0.6), rng.random_range(0.0..0.6)],
        radius: rand_radius(rng),
    }
}

fn pairs<A, B>(
    seed: u64,
    fa: fn(&mut ChaCha8Rng) -> A,
    fb: fn(&mut ChaCha8Rng) -> B,
) -> Vec<(A, B)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..N).map(|_| (fa(&mut rng), fb(&mut rng))).collect()
}

fn v32(p: &Vector3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

fn parry_capsule(l: &LineSsv) -> Capsule {
    Capsule::new(v32(&l.a.coords), v32(&l.b.coords), l.radius as f32)
}

/// The rounded rectangle as a parry round cuboid of zero thickness, and its pose.
fn parry_round_rect(r: &RectSsv) -> (Pose, RoundCuboid) {
    let n = r.axes[0].cross(&r.axes[1]);
    let rotation = Rotation::from_mat3(&Matrix::from_cols(
        v32(&r.axes[0]),
        v32(&r.axes[1]),
        v32(&n),
    ));
    let shape = RoundCuboid {
        inner_shape: Cuboid::new(Vector::new(
            r.half_extents[0] as f32,
            r.half_extents[1] as f32,
            0.0,
        )),
        border_radius: r.radius as f32,
    };
    (Pose::from_parts(v32(&r.center.coords), rotation), shape)
}

/// Range `(min, max)` of `parry - workcell` over the pairs that are separated (parry reports 0
/// on overlap), printed so a wrong conversion of the peer's inputs shows up.
fn excess_range(ours: impl Iterator<Item = f64>, parry: impl Iterator<Item = f64>) -> (f64, f64) {
    ours.zip(parry)
        .filter(|(o, _)| *o > 1e-3)
        .map(|(o, p)| p - o)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        })
}

/// Benchmarks `f` on the pairs, one pair per call, cycling.
fn bench_cycle<T>(c: &mut Criterion, name: &str, items: &[T], f: impl Fn(&T) -> f64) {
    c.bench_function(name, |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % N;
            f(black_box(&items[i]))
        });
    });
}

fn geometry(c: &mut Criterion) {
    let pp = pairs(1, rand_ball, rand_ball);
    let pl = pairs(2, rand_ball, rand_capsule);
    let pr = pairs(3, rand_ball, rand_rect);
    let ll = pairs(4, rand_capsule, rand_capsule);
    let lr = pairs(5, rand_capsule, rand_rect);
    let rr = pairs(6, rand_rect, rand_rect);

    bench_cycle(c, "point_point/workcell", &pp, |(a, b)| {
        distance_point_point(a, b).distance
    });
    bench_cycle(c, "point_line/workcell", &pl, |(a, b)| {
        distance_point_line(a, b).distance
    });
    bench_cycle(c, "point_rect/workcell", &pr, |(a, b)| {
        distance_point_rect(a, b).distance
    });
    bench_cycle(c, "line_line/workcell", &ll, |(a, b)| {
        distance_line_line(a, b).distance
    });
    bench_cycle(c, "line_rect/workcell", &lr, |(a, b)| {
        distance_line_rect(a, b).distance
    });
    bench_cycle(c, "rect_rect/workcell", &rr, |(a, b)| {
        distance_rect_rect(a, b).distance
    });

    let ll_enum: Vec<(Ssv, Ssv)> = ll
        .iter()
        .map(|(a, b)| (Ssv::Line(*a), Ssv::Line(*b)))
        .collect();
    bench_cycle(c, "line_line/workcell_ssv_dispatch", &ll_enum, |(a, b)| {
        distance_ssv_ssv(a, b).distance
    });

    // parry3d peers on the same pairs. A pair parry does not support scores NaN (none expected).
    let ll_parry: Vec<(Capsule, Capsule)> = ll
        .iter()
        .map(|(a, b)| (parry_capsule(a), parry_capsule(b)))
        .collect();
    bench_cycle(c, "line_line/parry3d_gjk", &ll_parry, |(a, b)| {
        parry3d::query::distance(&Pose::IDENTITY, a, &Pose::IDENTITY, b)
            .map_or(f64::NAN, |d| f64::from(d.distance))
    });
    let lr_parry: Vec<(Capsule, (Pose, RoundCuboid))> = lr
        .iter()
        .map(|(a, b)| (parry_capsule(a), parry_round_rect(b)))
        .collect();
    bench_cycle(c, "line_rect/parry3d_gjk", &lr_parry, |(a, (pose, b))| {
        parry3d::query::distance(&Pose::IDENTITY, a, pose, b)
            .map_or(f64::NAN, |d| f64::from(d.distance))
    });
    let rr_parry: Vec<((Pose, RoundCuboid), (Pose, RoundCuboid))> = rr
        .iter()
        .map(|(a, b)| (parry_round_rect(a), parry_round_rect(b)))
        .collect();
    let gjk =
        |p1: &Pose, s1: &dyn parry3d::shape::Shape, p2: &Pose, s2: &dyn parry3d::shape::Shape| {
            parry3d::query::distance(p1, s1, p2, s2).map_or(f64::NAN, |d| f64::from(d.distance))
        };
    eprintln!(
        "parry minus workcell over separated pairs, (min, max) m: line_line {:?}, line_rect {:?}, rect_rect {:?}",
        excess_range(
            ll.iter().map(|(a, b)| distance_line_line(a, b).distance),
            ll_parry
                .iter()
                .map(|(a, b)| gjk(&Pose::IDENTITY, a, &Pose::IDENTITY, b)),
        ),
        excess_range(
            lr.iter().map(|(a, b)| distance_line_rect(a, b).distance),
            lr_parry
                .iter()
                .map(|(a, (p, b))| gjk(&Pose::IDENTITY, a, p, b)),
        ),
        excess_range(
            rr.iter().map(|(a, b)| distance_rect_rect(a, b).distance),
            rr_parry.iter().map(|((pa, a), (pb, b))| gjk(pa, a, pb, b)),
        ),
    );
    bench_cycle(
        c,
        "rect_rect/parry3d_gjk",
        &rr_parry,
        |((pa, a), (pb, b))| {
            parry3d::query::distance(pa, a, pb, b).map_or(f64::NAN, |d| f64::from(d.distance))
        },
    );
}

criterion_group!(benches, geometry);
criterion_main!(benches);
