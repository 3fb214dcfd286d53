//! Differential tests: BFS, Dijkstra, A* and LPA* must agree on seeded random lattices, and
//! LPA* repairs must match A* from scratch. Every assertion names the seed that broke it.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

/// A random lattice with a random embedding: node i sits at `points[i]`, edge cost is the
/// Euclidean distance between the endpoints, the heuristic the distance to the goal's point
/// (consistent by the triangle inequality).
struct Case {
    lattice: Lattice,
    points: Vec<[f64; 3]>,
    start: u32,
    goal: u32,
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl Case {
    /// Sides uniform in `min_side..=max_side`, blocked fraction uniform in `0..max_blocked`.
    fn random(seed: u64, min_side: usize, max_side: usize, max_blocked: f64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let dims = [
            rng.random_range(min_side..=max_side),
            rng.random_range(min_side..=max_side),
            rng.random_range(min_side..=max_side),
        ];
        let cells = dims[0] * dims[1] * dims[2];
        let blocked_fraction = rng.random_range(0.0..max_blocked);
        let free: Vec<bool> = (0..cells)
            .map(|_| !rng.random_bool(blocked_fraction))
            .collect();
        let lattice = Lattice::with_free(dims, free).unwrap();
        // Half the cases: points near their grid position (informative heuristic); the other
        // half: arbitrary points in a box (weak heuristic, costs unrelated to the grid).
        let near_grid = rng.random_bool(0.5);
        let points = (0..cells as u32)
            .map(|i| {
                let c = lattice.coords(i).unwrap();
                if near_grid {
                    [
                        c[0] as f64 + rng.random_range(-0.45..0.45),
                        c[1] as f64 + rng.random_range(-0.45..0.45),
                        c[2] as f64 + rng.random_range(-0.45..0.45),
                    ]
                } else {
                    [
                        rng.random_range(0.0..10.0),
                        rng.random_range(0.0..10.0),
                        rng.random_range(0.0..10.0),
                    ]
                }
            })
            .collect();
        let start = rng.random_range(0..cells as u32);
        let goal = if rng.random_bool(0.05) {
            start
        } else {
            rng.random_range(0..cells as u32)
        };
        Self {
            lattice,
            points,
            start,
            goal,
        }
    }

    fn cost(&self) -> impl Fn(u32, u32) -> f64 + '_ {
        |a, b| distance(self.points[a as usize], self.points[b as usize])
    }

    fn heuristic(&self) -> impl Fn(u32) -> f64 + '_ {
        let goal_point = self.points[self.goal as usize];
        move |n| distance(self.points[n as usize], goal_point)
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

/// Panics (naming `seed` and `what`) unless `path` runs start→goal through free, adjacent
/// nodes and its cost is the sum of its edge costs.
fn check_path(
    seed: u64,
    what: &str,
    lattice: &Lattice,
    path: &Path,
    start: u32,
    goal: u32,
    cost: impl Fn(u32, u32) -> f64,
) {
    assert_eq!(
        path.nodes.first(),
        Some(&start),
        "seed {seed} {what}: start"
    );
    assert_eq!(path.nodes.last(), Some(&goal), "seed {seed} {what}: goal");
    assert_eq!(
        path.steps + 1,
        path.nodes.len(),
        "seed {seed} {what}: steps"
    );
    for &n in &path.nodes {
        assert!(lattice.is_free(n), "seed {seed} {what}: node {n} blocked");
    }
    for w in path.nodes.windows(2) {
        assert!(
            lattice.are_adjacent(w[0], w[1]),
            "seed {seed} {what}: {} and {} not adjacent",
            w[0],
            w[1]
        );
    }
    let sum = path_cost(&path.nodes, cost);
    assert!(
        close(sum, path.cost),
        "seed {seed} {what}: cost {} but edges sum to {sum}",
        path.cost
    );
}

const CASES: u64 = 300;

#[test]
fn astar_lpastar_dijkstra_agree_on_random_lattices() {
    let mut found_cases = 0;
    for seed in 0..CASES {
        let case = Case::random(seed, 1, 12, 0.45);
        let reference = dijkstra(&case.lattice, case.start, case.goal, case.cost());
        let a = astar(
            &case.lattice,
            case.start,
            case.goal,
            case.cost(),
            case.heuristic(),
        );
        let mut lpa = LpaStar::new(
            case.lattice.clone(),
            case.start,
            case.goal,
            case.cost(),
            case.heuristic(),
        );
        let l = lpa.compute_shortest_path();
        assert_eq!(a.is_found(), reference.is_found(), "seed {seed}: A* found");
        assert_eq!(
            l.is_found(),
            reference.is_found(),
            "seed {seed}: LPA* found"
        );
        let Some(best) = reference.path() else {
            continue;
        };
        found_cases += 1;
        check_path(
            seed,
            "dijkstra",
            &case.lattice,
            best,
            case.start,
            case.goal,
            case.cost(),
        );
        for (what, outcome) in [("A*", &a), ("LPA*", &l)] {
            let Some(path) = outcome.path() else {
                continue;
            };
            check_path(
                seed,
                what,
                &case.lattice,
                path,
                case.start,
                case.goal,
                case.cost(),
            );
            assert!(
                close(path.cost, best.cost),
                "seed {seed} {what}: cost {} vs Dijkstra {}",
                path.cost,
                best.cost
            );
        }
    }
    // Guard against a generator that makes every case trivially unreachable.
    assert!(
        found_cases > CASES / 2,
        "only {found_cases} cases had a path"
    );
}

#[test]
fn bfs_finds_fewest_steps() {
    for seed in 0..CASES {
        let case = Case::random(seed, 1, 12, 0.45);
        let b = bfs(&case.lattice, case.start, case.goal);
        let unit = dijkstra(&case.lattice, case.start, case.goal, |_, _| 1.0);
        let a = astar(
            &case.lattice,
            case.start,
            case.goal,
            case.cost(),
            case.heuristic(),
        );
        assert_eq!(b.is_found(), unit.is_found(), "seed {seed}: BFS found");
        let (Some(bp), Some(up), Some(ap)) = (b.path(), unit.path(), a.path()) else {
            continue;
        };
        check_path(
            seed,
            "bfs",
            &case.lattice,
            bp,
            case.start,
            case.goal,
            |_, _| 1.0,
        );
        assert_eq!(
            bp.steps, up.steps,
            "seed {seed}: BFS steps vs unit Dijkstra"
        );
        assert!(bp.steps <= ap.steps, "seed {seed}: BFS steps > A* steps");
    }
}

/// The nodes one repair round removes: one to three interior nodes of the current `path`
/// (when it has any), plus up to ten random nodes of the `len`-node lattice (which may hit an
/// endpoint or an already blocked node).
fn nodes_to_remove(rng: &mut ChaCha8Rng, path: Option<Path>, len: usize) -> Vec<u32> {
    let mut remove = Vec::new();
    if let Some(path) = path
        && path.nodes.len() > 2
    {
        for _ in 0..rng.random_range(1..=3) {
            remove.push(path.nodes[rng.random_range(1..path.nodes.len() - 1)]);
        }
    }
    for _ in 0..rng.random_range(0..=10) {
        remove.push(rng.random_range(0..len as u32));
    }
    remove
}

/// Checks one `repaired` LPA* outcome against A* and a fresh LPA* on the `changed` lattice:
/// the same found-ness, the same path as a fresh LPA*, a valid path as cheap as A*'s. Returns
/// the nodes expanded by the repair, the fresh LPA* and A* when there was a path to compare.
fn check_repair(
    seed: u64,
    round: usize,
    case: &Case,
    repaired: &SearchOutcome,
    changed: &Lattice,
) -> Option<[u64; 3]> {
    let fresh = astar(
        changed,
        case.start,
        case.goal,
        case.cost(),
        case.heuristic(),
    );
    let mut fresh_lpa = LpaStar::new(
        changed.clone(),
        case.start,
        case.goal,
        case.cost(),
        case.heuristic(),
    );
    let fresh_l = fresh_lpa.compute_shortest_path();
    assert_eq!(
        repaired.is_found(),
        fresh.is_found(),
        "seed {seed} round {round}: found after repair"
    );
    assert_eq!(
        repaired.path(),
        fresh_l.path(),
        "seed {seed} round {round}: \
        repaired and fresh LPA* disagree"
    );
    let (Some(rp), Some(fp)) = (repaired.path(), fresh.path()) else {
        return None;
    };
    check_path(
        seed,
        "repaired LPA*",
        changed,
        rp,
        case.start,
        case.goal,
        case.cost(),
    );
    assert!(
        close(rp.cost, fp.cost),
        "seed {seed} round {round}: repaired {} vs A* {}",
        rp.cost,
        fp.cost
    );
    Some([
        repaired.stats().nodes_expanded,
        fresh_l.stats().nodes_expanded,
        fresh.stats().nodes_expanded,
    ])
}

#[test]
fn lpastar_repair_matches_astar_from_scratch() {
    let mut repair_expanded = 0u64;
    let mut scratch_expanded = 0u64;
    let mut astar_expanded = 0u64;
    let mut rounds_checked = 0;
    for seed in 0..200u64 {
        let case = Case::random(1_000 + seed, 4, 12, 0.3);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut lpa = LpaStar::new(
            case.lattice.clone(),
            case.start,
            case.goal,
            case.cost(),
            case.heuristic(),
        );
        let _ = lpa.compute_shortest_path();
        for round in 0..5 {
            let remove = nodes_to_remove(&mut rng, lpa.path(), case.lattice.len());
            let changes = remove.iter().any(|&n| lpa.lattice().is_free(n));
            lpa.remove_nodes(&remove);
            if changes {
                assert!(
                    lpa.path().is_none(),
                    "seed {seed} round {round}: stale path"
                );
            }
            let repaired = lpa.compute_shortest_path();
            let changed = lpa.lattice().clone();
            for &n in &remove {
                assert!(
                    !changed.is_free(n),
                    "seed {seed} round {round}: not blocked"
                );
            }
            if let Some([repair, scratch, astar]) =
                check_repair(seed, round, &case, &repaired, &changed)
            {
                rounds_checked += 1;
                repair_expanded += repair;
                scratch_expanded += scratch;
                astar_expanded += astar;
            }
        }
    }
    println!(
        "LPA* repair: {rounds_checked} rounds, expanded {repair_expanded} (repair) vs \
         {scratch_expanded} (fresh LPA*) vs {astar_expanded} (fresh A*)"
    );
    assert!(
        rounds_checked > 300,
        "only {rounds_checked} rounds had a path"
    );
    // Aggregate only: a single repair near the start can cost more than starting again.
    assert!(
        repair_expanded < scratch_expanded,
        "repair expanded {repair_expanded}, from scratch {scratch_expanded}"
    );
}

/// Degenerate inputs must give outcomes, not panics.
#[test]
fn degenerate_inputs_are_outcomes() {
    let unit = |_: u32, _: u32| 1.0;
    let zero = |_: u32| 0.0;
    // n = 1, start == goal.
    let single = Lattice::new([1, 1, 1]).unwrap();
    let mut lpa = LpaStar::new(single.clone(), 0, 0, unit, zero);
    for outcome in [
        bfs(&single, 0, 0),
        dijkstra(&single, 0, 0, unit),
        astar(&single, 0, 0, unit, zero),
        lpa.compute_shortest_path(),
    ] {
        let path = outcome.path().unwrap();
        assert_eq!(
            (path.nodes.as_slice(), path.cost, path.steps),
            (&[0][..], 0.0, 0)
        );
    }
    // Blocked start, blocked goal, out of range: NoPath for every algorithm.
    let mut lattice = Lattice::new([3, 3, 3]).unwrap();
    lattice.set_free(13, false);
    for (start, goal) in [(13, 0), (0, 13), (0, 27), (99, 0)] {
        let mut lpa = LpaStar::new(lattice.clone(), start, goal, unit, zero);
        for outcome in [
            bfs(&lattice, start, goal),
            dijkstra(&lattice, start, goal, unit),
            astar(&lattice, start, goal, unit, zero),
            lpa.compute_shortest_path(),
        ] {
            assert!(!outcome.is_found(), "{start}->{goal}");
            assert_eq!(outcome.stats().nodes_expanded, 0);
        }
    }
    // Walled off: a full plane blocked between start and goal.
    let mut walled = Lattice::new([3, 3, 3]).unwrap();
    for y in 0..3 {
        for z in 0..3 {
            walled.set_free(walled.index([1, y, z]).unwrap(), false);
        }
    }
    let mut lpa = LpaStar::new(walled.clone(), 0, 2, unit, zero);
    assert!(!bfs(&walled, 0, 2).is_found());
    assert!(!astar(&walled, 0, 2, unit, zero).is_found());
    assert!(!lpa.compute_shortest_path().is_found());
    assert!(lpa.path().is_none());
}

/// Removing the start or the goal ends the LPA* path; removing nothing new keeps it.
#[test]
fn lpastar_removing_endpoints_gives_no_path() {
    let unit = |_: u32, _: u32| 1.0;
    let zero = |_: u32| 0.0;
    let lattice = Lattice::new([4, 4, 4]).unwrap();
    for blocked in [0u32, 63] {
        let mut lpa = LpaStar::new(lattice.clone(), 0, 63, unit, zero);
        assert_eq!(lpa.compute_shortest_path().path().map(|p| p.steps), Some(3));
        lpa.remove_nodes(&[blocked, blocked, 500]);
        assert!(!lpa.compute_shortest_path().is_found(), "blocked {blocked}");
        assert!(lpa.path().is_none());
    }
}

/// Same inputs, same paths and counts: expansion order has no hidden nondeterminism.
#[test]
fn searches_are_reproducible() {
    for seed in 0..20 {
        let case = Case::random(seed, 1, 12, 0.3);
        let run = || {
            let a = astar(
                &case.lattice,
                case.start,
                case.goal,
                case.cost(),
                case.heuristic(),
            );
            let mut lpa = LpaStar::new(
                case.lattice.clone(),
                case.start,
                case.goal,
                case.cost(),
                case.heuristic(),
            );
            let l = lpa.compute_shortest_path();
            (
                a.path().cloned(),
                a.stats().nodes_expanded,
                l.path().cloned(),
                l.stats().nodes_expanded,
            )
        };
        assert_eq!(run(), run(), "seed {seed}");
    }
}

/// Unit costs on an open grid: the A* path of 26-connected steps is the Chebyshev distance.
#[test]
fn astar_open_grid_uses_diagonals() {
    let lattice = Lattice::new([10, 10, 10]).unwrap();
    let start = lattice.index([0, 0, 0]).unwrap();
    let goal = lattice.index([9, 5, 2]).unwrap();
    let cheb = |n: u32| {
        let c = lattice.coords(n).unwrap();
        let g = [9usize, 5, 2];
        (0..3).map(|i| c[i].abs_diff(g[i])).max().unwrap_or(0) as f64
    };
    let outcome = astar(&lattice, start, goal, |_, _| 1.0, cheb);
    let path = outcome.path().unwrap();
    assert_eq!(path.steps, 9);
    assert_eq!(path.cost, 9.0);
    assert_eq!(bfs(&lattice, start, goal).path().map(|p| p.steps), Some(9));
}

/// Panics (naming `at` and the node) unless the rank-indexed `lpa` and the full-size
/// `reference` have the same lattice and bit-identical g and rhs on every node (blocked,
/// never-free and out-of-range nodes included).
fn assert_same_values<C: EdgeCost, H: Heuristic>(
    at: &str,
    lpa: &LpaStar<C, H>,
    reference: &lpa_reference::FullSizeLpaStar<C, H>,
) {
    assert_eq!(lpa.lattice(), reference.lattice(), "{at}: lattice");
    for n in 0..lpa.lattice().len() as u32 + 3 {
        assert_eq!(lpa.g(n).to_bits(), reference.g(n).to_bits(), "{at}: g({n})");
        assert_eq!(
            lpa.rhs(n).to_bits(),
            reference.rhs(n).to_bits(),
            "{at}: rhs({n})"
        );
    }
}

/// Panics (naming `at`) unless two outcomes have the same path, cost bits and counts.
fn assert_same_outcome(at: &str, got: &SearchOutcome, want: &SearchOutcome) {
    assert_eq!(got.path(), want.path(), "{at}: path");
    if let (Some(a), Some(b)) = (got.path(), want.path()) {
        assert_eq!(a.cost.to_bits(), b.cost.to_bits(), "{at}: path cost bits");
    }
    let (gs, ws) = (got.stats(), want.stats());
    assert_eq!(gs.nodes_expanded, ws.nodes_expanded, "{at}: expanded");
    assert_eq!(gs.nodes_generated, ws.nodes_generated, "{at}: generated");
}

/// LPA*'s state lives in slots of the nodes free at `new` (a rank index), not in arrays over the
/// whole lattice. On mostly blocked lattices (up to 90 % blocked, as the paper's C-spaces are
/// 70 %), through rounds of removals on and off the path, it must behave exactly as the
/// full-size implementation it replaced, and its g(goal) must be Dijkstra's distance. A slot
/// off by one, a removed node losing its state, or a never-free node read through a
/// neighbour's slot shows up as a g, rhs, count or tie-break difference here.
#[test]
fn lpastar_by_rank_matches_the_full_size_reference() {
    let mut found_rounds = 0;
    for seed in 0..150u64 {
        let case = Case::random(7_000 + seed, 2, 14, 0.9);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (cost, heuristic) = (case.cost(), case.heuristic());
        let mut lpa = LpaStar::new(
            case.lattice.clone(),
            case.start,
            case.goal,
            &cost,
            &heuristic,
        );
        let mut reference = lpa_reference::FullSizeLpaStar::new(
            case.lattice.clone(),
            case.start,
            case.goal,
            &cost,
            &heuristic,
        );
        assert_same_values(&format!("seed {seed} before"), &lpa, &reference);
        for round in 0..6 {
            let at = format!("seed {seed} round {round}");
            let got = lpa.compute_shortest_path();
            let want = reference.compute_shortest_path();
            assert_same_outcome(&at, &got, &want);
            assert_same_values(&at, &lpa, &reference);
            let dijkstra = dijkstra(lpa.lattice(), case.start, case.goal, &cost);
            assert_eq!(got.is_found(), dijkstra.is_found(), "{at}: found");
            if let Some(best) = dijkstra.path() {
                found_rounds += 1;
                assert!(
                    close(lpa.g(case.goal), best.cost),
                    "{at}: g(goal) {} vs Dijkstra {}",
                    lpa.g(case.goal),
                    best.cost
                );
            }
            let remove = nodes_to_remove(&mut rng, lpa.path(), case.lattice.len());
            lpa.remove_nodes(&remove);
            reference.remove_nodes(&remove);
            assert_same_values(&format!("{at} after removal"), &lpa, &reference);
        }
    }
    assert!(found_rounds > 150, "only {found_rounds} rounds had a path");
}
