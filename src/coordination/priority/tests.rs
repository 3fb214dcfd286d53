//! The `priority` strategy's parts and toy cases: the order sequence against a brute-force
//! enumeration, and the enclosing ball against every ball it should enclose.

use super::*;

/// Every permutation of `0..n` by brute force (all `n`-digit base-`n` numbers with distinct
/// digits, in increasing order, which is lexicographic order).
fn brute_permutations(n: usize) -> Vec<Vec<usize>> {
    let total = n.pow(n as u32);
    (0..total)
        .map(|mut k| {
            let mut digits = vec![0; n];
            for d in digits.iter_mut().rev() {
                *d = k % n;
                k /= n;
            }
            digits
        })
        .filter(|d| {
            let mut s = d.clone();
            s.sort_unstable();
            s.dedup();
            s.len() == n
        })
        .collect()
}

#[test]
fn orders_start_with_the_scene_order_and_follow_lexicographic_order() {
    for n in 1..=4 {
        let all = brute_permutations(n);
        assert_eq!(orders(n, 100), all, "n = {n}");
        assert_eq!(orders(n, 5), all[..all.len().min(5)].to_vec(), "n = {n}");
    }
    assert_eq!(orders(3, 0), Vec::<Vec<usize>>::new());
    assert_eq!(orders(3, 1), vec![vec![0, 1, 2]]);
}

#[test]
fn the_hull_encloses_every_ball() {
    let ball = |x: f64, y: f64, z: f64, r: f64| BoundingBall {
        center: nalgebra::Point3::new(x, y, z),
        radius: r,
    };
    let balls = [
        ball(0.0, 0.0, 0.0, 0.1),
        ball(1.0, 0.5, -0.2, 0.3),
        ball(-0.4, 2.0, 0.7, 0.05),
    ];
    let h = hull(&balls);
    for b in &balls {
        assert!((b.center - h.center).norm() + b.radius <= h.radius + 1e-12);
    }
}
