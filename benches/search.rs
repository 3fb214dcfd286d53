//! Search benchmarks on the full joint-1..3 lattice (331 × 26 × 151 = 1 299 506 cells).
//!
//! Obstacles: 15 % of cells blocked uniformly at random (`ChaCha8`, seed 7), start and goal
//! cleared. Embedding: node (x, y, z) sits at (x, 2.5 y, 1.3 z); the edge cost is the
//! Euclidean distance between the two points and the heuristic the distance to the goal's
//! point. For a like-for-like comparison with `pathfinding` (which needs `Ord` costs) BOTH
//! searches use the same integers in micro-units: cost = ceil(1e6 · d), heuristic =
//! floor(1e6 · `d_goal`), which keeps the heuristic consistent; ours receives them as f64
//! (exact below 2^53). Both count an expansion per node whose successors are examined, plus
//! the goal pop.
//!
//! Results (2-core dev machine, rustc 1.95, medians, 10 samples). Both runs were taken while
//! other worktrees were compiling (load average 4-5 on 2 cores), so absolute times are noisy
//! to about a factor of 2; compare within a run only. Expansions are deterministic.
//!
//! | bench                       | expansions | run 1  | ns/exp | run 2  | ns/exp |
//! |-----------------------------|------------|--------|--------|--------|--------|
//! | astar/ours                  | 754 067    | 1.08 s | 1 435  | 1.71 s | 2 265  |
//! | `astar/ours_coords_cost`      | 754 067    | -      | -      | 1.09 s | 1 452  |
//! | astar/pathfinding 4.14      | 754 067    | 1.88 s | 2 489  | 1.69 s | 2 246  |
//! | lpastar/initial (with new)  | 754 223    | 2.40 s | 3 189  | 1.70 s | 2 252  |
//! | lpastar/repair (50 removed) | 45 168     | 97 ms  | 2 158  | 59 ms  | 1 309  |
//!
//! The Euclidean heuristic is weak on a 26-connected lattice (optimal 435.3 vs straight line
//! 371.2), so A* expands ~68 % of the free cells; A* from scratch after the removal expands
//! 753 575, so the repair does 6 % of that work.
//!
//! Run: `cargo bench --bench search`.

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::cell::Cell;
use std::hint::black_box;
use std::time::Duration;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use workcell::search::{Lattice, LpaStar, astar};

const DIMS: [usize; 3] = [331, 26, 151];
const SCALE: [f64; 3] = [1.0, 2.5, 1.3];
const BLOCKED: f64 = 0.15;

struct World {
    lattice: Lattice,
    points: Vec<[f64; 3]>,
    start: u32,
    goal: u32,
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl World {
    fn new() -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let cells = DIMS.iter().product();
        let free = (0..cells).map(|_| !rng.random_bool(BLOCKED)).collect();
        let mut lattice = Lattice::with_free(DIMS, free).expect("valid dims");
        let start = lattice.index([5, 3, 5]).expect("in range");
        let goal = lattice.index([325, 22, 145]).expect("in range");
        lattice.set_free(start, true);
        lattice.set_free(goal, true);
        let points = (0..cells as u32)
            .map(|i| {
                let c = lattice.coords(i).expect("in range");
                [
                    c[0] as f64 * SCALE[0],
                    c[1] as f64 * SCALE[1],
                    c[2] as f64 * SCALE[2],
                ]
            })
            .collect();
        Self {
            lattice,
            points,
            start,
            goal,
        }
    }

    fn cost_micro(&self, a: u32, b: u32) -> u64 {
        (distance(self.points[a as usize], self.points[b as usize]) * 1e6).ceil() as u64
    }

    fn heuristic_micro(&self, n: u32) -> u64 {
        (distance(self.points[n as usize], self.points[self.goal as usize]) * 1e6).floor() as u64
    }

    fn pathfinding_astar(&self, expansions: &Cell<u64>) -> Option<(Vec<u32>, u64)> {
        pathfinding::directed::astar::astar(
            &self.start,
            |&n| {
                expansions.set(expansions.get() + 1);
                self.lattice
                    .neighbours(n)
                    .filter(|&m| self.lattice.is_free(m))
                    .map(move |m| (m, self.cost_micro(n, m)))
            },
            |&n| self.heuristic_micro(n),
            |&n| n == self.goal,
        )
    }
}

fn bench_search(c: &mut Criterion) {
    let world = World::new();
    let cost = |a: u32, b: u32| world.cost_micro(a, b) as f64;
    let heuristic = |n: u32| world.heuristic_micro(n) as f64;

    // One run of each outside the timing loop: check they agree and report expansions.
    let ours = astar(&world.lattice, world.start, world.goal, cost, heuristic);
    let ours_path = ours.path().expect("bench world has a path");
    let counter = Cell::new(0);
    let (_, theirs_cost) = world
        .pathfinding_astar(&counter)
        .expect("pathfinding finds it");
    let theirs_expanded = counter.get() + 1; // + the goal pop
    assert_eq!(ours_path.cost, theirs_cost as f64, "same optimum");
    let mut lpa = LpaStar::new(
        world.lattice.clone(),
        world.start,
        world.goal,
        cost,
        heuristic,
    );
    let initial = lpa.compute_shortest_path();
    let lpa_path = initial.path().expect("LPA* finds it").clone();
    assert_eq!(lpa_path.cost, ours_path.cost, "LPA* optimum");
    // ~50 nodes spread evenly along the interior of the path become blocked.
    let interior = &lpa_path.nodes[1..lpa_path.nodes.len() - 1];
    let stride = (interior.len() / 50).max(1);
    let removed: Vec<u32> = interior.iter().step_by(stride).take(50).copied().collect();
    let mut repaired_lpa = lpa.clone();
    repaired_lpa.remove_nodes(&removed);
    let repair = repaired_lpa.compute_shortest_path();
    let repaired_cost = repair.path().map(|p| p.cost);
    let fresh = astar(
        repaired_lpa.lattice(),
        world.start,
        world.goal,
        cost,
        heuristic,
    );
    assert_eq!(
        repaired_cost,
        fresh.path().map(|p| p.cost),
        "repair optimum"
    );
    eprintln!(
        "lattice {DIMS:?}, {} free of {}; path {} steps, cost {:.3}",
        world.lattice.free_count(),
        world.lattice.len(),
        ours_path.steps,
        ours_path.cost * 1e-6
    );
    eprintln!(
        "expansions: astar/ours {}, astar/pathfinding {theirs_expanded}, lpastar/initial {}, \
         lpastar/repair {} ({} nodes removed; A* from scratch afterwards: {})",
        ours.stats().nodes_expanded,
        initial.stats().nodes_expanded,
        repair.stats().nodes_expanded,
        removed.len(),
        fresh.stats().nodes_expanded
    );

    let mut group = c.benchmark_group("search");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    group.bench_function("astar/ours", |b| {
        b.iter(|| astar(&world.lattice, world.start, world.goal, cost, heuristic));
    });
    // Same numbers, but points computed from coordinates instead of read from the 30 MB table:
    // separates the search's own cost from the cost closure's memory traffic.
    let point_of = |n: u32| {
        let c = world.lattice.coords(n).unwrap_or([0; 3]);
        [
            c[0] as f64 * SCALE[0],
            c[1] as f64 * SCALE[1],
            c[2] as f64 * SCALE[2],
        ]
    };
    let goal_point = point_of(world.goal);
    let cost_coords = |a: u32, b: u32| (distance(point_of(a), point_of(b)) * 1e6).ceil();
    let heuristic_coords = |n: u32| (distance(point_of(n), goal_point) * 1e6).floor();
    let check = astar(
        &world.lattice,
        world.start,
        world.goal,
        cost_coords,
        heuristic_coords,
    );
    assert_eq!(
        check.path(),
        ours.path(),
        "coordinate costs are the same numbers"
    );
    group.bench_function("astar/ours_coords_cost", |b| {
        b.iter(|| {
            astar(
                &world.lattice,
                world.start,
                world.goal,
                cost_coords,
                heuristic_coords,
            )
        });
    });
    group.bench_function("astar/pathfinding", |b| {
        b.iter(|| world.pathfinding_astar(black_box(&Cell::new(0))));
    });
    group.bench_function("lpastar/initial", |b| {
        b.iter(|| {
            let mut lpa = LpaStar::new(
                world.lattice.clone(),
                world.start,
                world.goal,
                cost,
                heuristic,
            );
            lpa.compute_shortest_path()
        });
    });
    group.bench_function("lpastar/repair", |b| {
        b.iter_batched(
            || {
                let mut l = lpa.clone();
                l.remove_nodes(&removed);
                l
            },
            |mut l| l.compute_shortest_path(),
            BatchSize::LargeInput,
        );
    });
    group.finish();
}

criterion_group!(benches, bench_search);
criterion_main!(benches);
