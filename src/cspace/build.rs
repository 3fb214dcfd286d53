//! The builder: validates the lattice, then checks every node with an incremental checker.
//!
//! Speed comes from shortcuts that are all exact, so the free mask equals the straightforward
//! per-node check bit for bit (the tests compare them):
//! - Work unit = one value of lattice axis 0; inside it axis 1 varies, then axis 2 (the
//!   highest planning joint) fastest, back and forth (serpentine), so every node after the
//!   unit's first is one lattice step from the one before (the sweeps below rest on that).
//! - Kinematics by rows. Along a row (axes 0 and 1 fixed) only the joint of axis 2 and the
//!   rule joints move, so the frames before the first of them (`Setup::row_first`) are the
//!   row's: computed once per row. The frames from it on and the flange origin of every
//!   checked node of the row are computed together, four nodes at a time in SIMD lanes
//!   (`robot::suffix::SuffixFrames`, AVX2 where the CPU has it), with the very same
//!   floating-point operations as `Robot::forward_kinematics_into`, so the frames, posed
//!   shapes, distances, singularity measures and the flange origin are bit-identical to a
//!   full evaluation. A shape is posed (its link's frame read from the lanes) only when a
//!   distance needs it; the singularity measures read all frames. Blocked nodes store no
//!   flange origin (NaN); nothing reads one. (The lazy scalar chain this replaced updated
//!   the frames of 401 603 of the paper arm's 421 694 checked nodes one node at a time: about
//!   650 instructions each, against about 170 per node in AVX2 lanes; callgrind.)
//! - A verdict only needs its first failing category (self → obstacle → singular) and, within
//!   one, any failing shape or pair; the checks stop there (and try the shape and pair that
//!   blocked the previous node first).
//! - A shape pair whose bounding balls are more than `margin + CULL_SLACK_M` apart is clear
//!   without the exact distance (the exact distance is at least the ball gap; the slack
//!   dwarfs its rounding); the gap then serves as the clearance below.
//! - Sweeps. `MotionBound` bounds how far a shape's core points can move for a joint change
//!   `Δq`: `Σ_j ρ_j·|Δq_j|` (the relative motion of a self pair's far shape uses only the
//!   joints between their links). A clearance `d` computed at one node is therefore at least
//!   `d − Σ(bounds of the steps since)` at a later node, and at most `d + Σ`. Each shape (for
//!   its obstacles, per obstacle) and each self pair keeps such a sum, `moved`, and the limits
//!   "clear while `moved <= m0 + d − margin − SWEEP_SLACK`" and "blocked while
//!   `moved < m0 + margin − SWEEP_SLACK − d`"; only when a limit has run out is the distance
//!   computed again. The slack (1e-6 m) dwarfs the rounding of the distances (< 1e-9 m) and
//!   of the sums, so a kept verdict is the verdict the exact distance would give. The
//!   geometry's one inexact distance (line–rect and rect–rect with crossing cores) is
//!   `−(r_a + r_b)`, an upper bound on the signed distance; a pair is swept only when
//!   `−(r_a + r_b) < margin − SWEEP_SLACK`, so that value is surely "blocked" and a "clear"
//!   distance is exact.
//! - Step bounds. A step along axis 1 or 2 whose joint changes stay within precomputed caps
//!   (the lattice step on its planning joint, `step·|d_a|/|d|²·|goal − start|` on each rule
//!   joint, plus a little) adds precomputed bounds (`Σ_{j >= first} ρ_j·cap_j`) to the sums;
//!   any other step adds the exact `Σ ρ_j·|Δq_j|`. The caps only choose between the two; the
//!   check `|Δq_j| <= cap_j` is what makes the precomputed bounds valid.
//! - Pair tables. A self pair's links move relative to each other only through the joints
//!   between them. When those exclude axis 0's joint, its clearance depends on a node only
//!   through the axis-1/2 coordinates among them (the key) and the rule joints among them, so
//!   it is tabulated once per arm over the key (`PairTable`; an arm's tables together have
//!   at most one entry per 16 nodes and 2¹⁸ entries): the exact distance at a reference
//!   configuration (rule joints at the midpoint of start and goal). At a node the true
//!   clearance is within `b = Σ rate_r·|q_r − reference_r|` of the entry: `rate_r` is the
//!   generic motion bound of the far shape, or, for the far shape's own joint, its cores'
//!   largest distance from that joint's axis (a turn about an axis moves a point by at most
//!   its distance from the axis times the angle; the forearm tube rolling about axis 4 moves
//!   not at all, `b = 0`). A table with `b` possibly above 5 mm is not
//!   built. When a pair's sweep limit runs out, its entry decides the node if `entry + b`
//!   is below `margin − SWEEP_SLACK` (blocked) or `entry − b` at least `margin +
//!   SWEEP_SLACK` (clear), and sets the sweep limit from that bound; otherwise the exact
//!   distance is computed as before. The entry's distance was computed at another world
//!   pose of the same relative geometry; the two roundings differ by far less than the
//!   slack. Only sweepable pairs are tabulated, so an entry that is the inexact crossing
//!   value (an upper bound) only ever decides "blocked". On the paper arms the upper-arm and
//!   the shoulder against the forearm are tabulated (151 and 3 926 entries), which removes
//!   three quarters of the exact self distances.
//! - Blocked by a table. Self pairs are checked first (verdict order self → obstacle →
//!   singular), so where some table's entry plus its largest bound over all nodes is below
//!   `margin − SWEEP_SLACK`, every node with those axis-1/2 coordinates is blocked by itself,
//!   whatever axis 0 and the rule joints are (`blocked_by_table`; `Setup::rows` lists the
//!   others). Such nodes are counted without a look at the chain; the next node that is
//!   checked steps from the last checked one across them, a step beyond the one-step caps
//!   that `advance` bounds by its exact sum `Σ ρ_j·|Δq_j|` (sound for any straight
//!   joint-space step). On the paper arms this decides all 877 812 self-blocked nodes (2 652
//!   of the 3 926 axis-1/2 coordinates).
//! - Postures (`posture` module). Where the rule's `s` is clamped, the nodes of one `(c1,
//!   c2)` differ in axis 0's joint only; when that joint cannot change the self verdict or
//!   the singularity verdict, the worker's first such node decides it for the others, if it
//!   decides robustly (every quantity `SWEEP_SLACK` clear of its threshold; else each node is
//!   checked). On the paper arms 63 % of the checked nodes are clamped; the build took 0.85
//!   of its time before (CPU-time medians of 15 repeated builds, 58.5 vs 69 ms, 1 thread,
//!   alternating runs). An interior node (`s` strictly inside) reuses the self class last
//!   decided at its `(c1, c2)` while its `s` is within that decision's radius (the rooms over
//!   the rates of `robot::motion::turn_reach`): on the paper arm 132 507 of 154 165 interior
//!   self checks, criterion 48.2–48.6 against 50.0–50.7 ms.
//! - Singularity sweeps (spherical wrist, the three measures of `Robot::singularity`; a node
//!   is singular iff one is below the threshold). Wrist `|z4·(z5×z6)|`: joints 1–3 turn all
//!   three axes together and joint 4 turns z5, z6 about z4, which leaves the triple product
//!   unchanged; joint 5 turns z6 by `|Δq5|`, so the measure changes by at most `Σ|Δq5|`.
//!   Shoulder (the wrist centre `c`'s distance from axis 1, over `L`): joint 1 turns `c` about
//!   axis 1; joints 2–5 move `c` by at most `Σ ρ_c,j·|Δq_j|` (`ρ_c,j` as in `MotionBound`),
//!   so the measure changes by at most that over `L`. Elbow (`|sin|` of the angle between
//!   `u = z2×(c − p2)` and `v = z3×(c − p3)`): in link 2's frame `z2, p2, z3, p3` are fixed
//!   and only `c` moves (joints 3–5, by at most `a = Σ ρ_c,j·|Δq_j|`), so each of `u`, `v`
//!   moves by at most `a` and turns by at most `asin(a/|u|) <= (π/2)·a/|u|`; the measure
//!   changes by at most `(π/2)·a·(1/|u| + 1/|v|)` while `a <= min(|u|, |v|)/2` (which also
//!   keeps `|u|·|v|` far above the measure's `1e-24` cut-off). While all three measures
//!   provably stay at or above the threshold plus `SWEEP_SLACK`, `Robot::singularity` is not
//!   called.
//! - Memory: a unit's block keeps a free flag per node but flange origins of its free nodes
//!   only (about 30 % on the paper arms), with per value of axis 2 the count of free nodes
//!   before it, where the gather's cursors start. Workers keep their blocks and hand them back
//!   when joined (no channel; the main thread parks between progress reports).
//! - The blocks are gathered into node order (a transpose per value of axis 2) in tiles of 32
//!   blocks, block by block, so each block's run is read in order and the tile's part of the
//!   output stays in L1 while it is written. A plane's flange origins are first all set to
//!   NaN in one streaming pass; the free nodes', found by the set bits of each run's mask,
//!   are then copied over them (about 8 % faster than a branch-free copy of every node's
//!   entry: 7.3 vs 8.0 ms per gather of the paper arm, 4 builds each).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use nalgebra::Isometry3;

use crate::collision::distance_or_gap;
use crate::geometry::{BoundingBall, Ssv};
use crate::progress::Progress;
use crate::robot::lanes::Simd;
use crate::robot::motion::MotionBound;
use crate::robot::suffix::SuffixFrames;
use crate::robot::{Kinematics, Robot, joint_turned};
use crate::scene::{Arm, Scene};
use crate::search::Lattice;

use super::posture::{self, Postures};
use super::{
    ArmBuildError, Axis, BuildOptions, BuildStats, CSpace, CSpaceError, Margins, Rule,
    lattice_coordinate,
};

/// Extra gap (m) a bounding-sphere test needs before it may skip an exact distance.
const CULL_SLACK_M: f64 = 1e-6;

/// Slack (m for clearances, dimensionless for singularity measures) every sweep limit keeps:
/// it dwarfs the rounding of the distances, measures and summed bounds.
const SWEEP_SLACK: f64 = 1e-6;

/// Every core the process may use (`available_parallelism`, which honours cgroup quotas and
/// CPU affinity), at most [`MAX_THREADS`]; 1 when it cannot be told.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(MAX_THREADS))
}

/// Most worker threads a build uses (`--threads` accepts no more).
pub const MAX_THREADS: usize = 1024;

/// Why a node is blocked; `Free` when it is not (one definition, in `collision`).
pub(super) use crate::collision::Verdict;

pub(super) fn build(
    scene: &Scene,
    arm_index: usize,
    options: &BuildOptions,
    progress: &mut dyn Progress,
) -> Result<CSpace, CSpaceError> {
    let mut built = build_many(scene, &[arm_index], options, progress).map_err(|e| *e.source)?;
    built.pop().ok_or(CSpaceError::NoSuchArm {
        arm: arm_index,
        arms: scene.arms.len(),
    })
}

/// One arm's prepared build: its lattice, margins and the workers' shared setup.
struct Job<'a> {
    arm_index: usize,
    prepared: super::preflight::Prepared,
    dims: [usize; 3],
    nodes: usize,
    setup: Setup<'a>,
}

/// Builds the C-spaces of `arms` together: every arm is validated and its size estimated
/// first (nothing per node is allocated before all passed), then one pool of workers checks
/// the work units of all arms (arm by arm, claimed dynamically), so no core idles between
/// two arms' builds. Each C-space is identical to a build of its arm alone, for every thread
/// count. The first arm (in `arms` order) that fails is the error. `stats.elapsed` of each
/// arm runs from the common start to its last unit; `stats.threads` is the pool's size.
pub(super) fn build_many(
    scene: &Scene,
    arms: &[usize],
    options: &BuildOptions,
    progress: &mut dyn Progress,
) -> Result<Vec<CSpace>, ArmBuildError> {
    let started = Instant::now();
    let mut jobs = Vec::with_capacity(arms.len());
    for &arm_index in arms {
        let failed = |source| ArmBuildError {
            arm: arm_index,
            source: Box::new(source),
        };
        // The size estimate comes first: nothing per node is allocated before it passed.
        let prepared =
            super::preflight::prepare(scene, arm_index, options.max_nodes).map_err(failed)?;
        let arm = &scene.arms[arm_index];
        let mut dims = [1usize; 3];
        for (d, axis) in dims.iter_mut().zip(&prepared.axes) {
            *d = axis.count;
        }
        // Validates the size before any work.
        let nodes = Lattice::new(dims).map_err(|e| failed(e.into()))?.len();
        let setup = Setup::new(
            scene,
            arm,
            &prepared.rule,
            &prepared.axes,
            &prepared.margins,
        );
        jobs.push(Job {
            arm_index,
            prepared,
            dims,
            nodes,
            setup,
        });
    }
    let units: usize = jobs.iter().map(|j| j.dims[0]).sum();
    // More workers than work units (values of the first planning joint) would only idle.
    let threads = options.threads.clamp(1, units.max(1));
    let (mut blocks, finished_at) = check_units(&jobs, threads, progress);
    let mut built = Vec::with_capacity(jobs.len());
    for (j, job) in jobs.iter().enumerate() {
        let mine = std::mem::take(&mut blocks[j]);
        let elapsed = finished_at[j].map_or(Duration::ZERO, |t| t.duration_since(started));
        let cspace =
            assemble(scene, job, mine, threads, elapsed).map_err(|source| ArmBuildError {
                arm: job.arm_index,
                source: Box::new(source),
            })?;
        built.push(cspace);
    }
    Ok(built)
}

/// One arm's blocks turned into its C-space: gathered into node order, counted, and the
/// endpoints located.
fn assemble(
    scene: &Scene,
    job: &Job<'_>,
    mut blocks: Vec<Block>,
    threads: usize,
    elapsed: Duration,
) -> Result<CSpace, CSpaceError> {
    let arm = &scene.arms[job.arm_index];
    let (dims, nodes) = (job.dims, job.nodes);
    // Blocks hold one value of axis 0 each, the lattice's fastest axis: gather them in node
    // order (`gather`).
    blocks.sort_unstable_by_key(|b| b.unit);
    let (free, tcp_m) = gather(&blocks, dims, nodes, threads);
    let mut counts = [0usize; 4];
    for block in &blocks {
        for (c, n) in counts.iter_mut().zip(block.counts) {
            *c += n;
        }
    }
    let stats = BuildStats {
        nodes,
        free: counts[Verdict::Free as usize],
        blocked_obstacle: counts[Verdict::Obstacle as usize],
        blocked_self: counts[Verdict::SelfCollision as usize],
        blocked_singular: counts[Verdict::Singular as usize],
        singularity_checked: arm.robot.dof() > 0,
        elapsed,
        threads,
    };
    let lattice = Lattice::with_free(dims, free)?;
    let index = |c: [usize; 3], endpoint: &'static str| {
        lattice
            .index(c)
            .ok_or_else(|| CSpaceError::EndpointOutside {
                arm: arm.name.clone(),
                endpoint,
            })
    };
    let prepared = &job.prepared;
    let (start, goal) = (
        index(prepared.start_coords, "start")?,
        index(prepared.goal_coords, "goal")?,
    );
    Ok(CSpace {
        arm: job.arm_index,
        lattice,
        axes: prepared.axes.clone(),
        start,
        goal,
        stats,
        margins: prepared.margins.clone(),
        rule: prepared.rule.clone(),
        tcp_m,
    })
}

/// Checks every work unit (one value of the first planning joint) of every job on `threads`
/// workers that claim units dynamically, in job order, reporting progress about every
/// 100 ms. The blocks come back per job, in any order, with the time each job's last unit
/// finished.
///
/// Each worker keeps its blocks and finish times and hands them back when it is joined (no
/// channel: a send per unit woke the main thread for every block). The main thread sleeps in
/// `park_timeout` between progress reports; the last worker to finish unparks it.
fn check_units(
    jobs: &[Job<'_>],
    threads: usize,
    progress: &mut dyn Progress,
) -> (Vec<Vec<Block>>, Vec<Option<Instant>>) {
    // `first_unit[j]`: the global number of job `j`'s unit 0.
    let mut first_unit = Vec::with_capacity(jobs.len() + 1);
    let mut total = 0usize;
    for job in jobs {
        first_unit.push(total);
        total += job.dims[0];
    }
    first_unit.push(total);
    let nodes: usize = jobs.iter().map(|j| j.nodes).sum();
    let mut blocks: Vec<Vec<Block>> = jobs.iter().map(|j| Vec::with_capacity(j.dims[0])).collect();
    let mut finished_at: Vec<Option<Instant>> = vec![None; jobs.len()];
    let next_unit = AtomicUsize::new(0);
    let done_nodes = AtomicUsize::new(0);
    let workers_done = AtomicUsize::new(0);
    let main = std::thread::current();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                let shared = (&first_unit, &next_unit, &done_nodes, &workers_done, &main);
                scope.spawn(move || worker(jobs, total, threads, shared))
            })
            .collect();
        let period = Duration::from_millis(100);
        let mut next_report = Instant::now() + period;
        while workers_done.load(Ordering::Acquire) < threads {
            let now = Instant::now();
            if now >= next_report {
                let done = done_nodes.load(Ordering::Relaxed);
                progress.advance(done as u64, nodes as u64);
                next_report = now + period;
            } else {
                // Spurious wake-ups only re-check the loop condition.
                std::thread::park_timeout(next_report - now);
            }
        }
        for handle in handles {
            // A worker that panicked lost its units: its panic is carried on.
            let mine = match handle.join() {
                Ok(mine) => mine,
                Err(panic) => std::panic::resume_unwind(panic),
            };
            for (j, (job_blocks, at)) in mine.into_iter().enumerate() {
                blocks[j].extend(job_blocks);
                finished_at[j] = match (finished_at[j], at) {
                    (Some(a), Some(b)) => Some(a.max(b)),
                    (a, b) => a.or(b),
                };
            }
        }
    });
    (blocks, finished_at)
}

/// What one worker shares with the others and the main thread: `first_unit`, the next unit
/// to claim, the nodes checked, the workers finished and the main thread (unparked by the
/// last worker).
type Shared<'r> = (
    &'r Vec<usize>,
    &'r AtomicUsize,
    &'r AtomicUsize,
    &'r AtomicUsize,
    &'r std::thread::Thread,
);

/// One worker of [`check_units`]: claims units until none is left; returns per job its
/// blocks and when its last unit of that job finished.
fn worker(
    jobs: &[Job<'_>],
    total: usize,
    threads: usize,
    (first_unit, next_unit, done_nodes, workers_done, main): Shared<'_>,
) -> Vec<(Vec<Block>, Option<Instant>)> {
    // Counts this worker as finished when it returns or unwinds (a panicking worker must
    // not leave the main thread waiting).
    let _finished = Finished {
        workers_done,
        threads,
        main,
    };
    let mut mine: Vec<(Vec<Block>, Option<Instant>)> =
        jobs.iter().map(|_| (Vec::new(), None)).collect();
    // One checker per job, made when the worker first claims one of its units.
    let mut checkers: Vec<Option<Checker<'_, '_>>> = jobs.iter().map(|_| None).collect();
    loop {
        let global = next_unit.fetch_add(1, Ordering::Relaxed);
        if global >= total {
            break;
        }
        // The job whose units contain `global` (first_unit is increasing).
        let j = first_unit.partition_point(|&f| f <= global) - 1;
        let job = &jobs[j];
        let checker = checkers[j].get_or_insert_with(|| Checker::new(&job.setup));
        let block = checker.unit(&job.prepared.rule, job.dims, global - first_unit[j]);
        done_nodes.fetch_add(job.dims[1] * job.dims[2], Ordering::Relaxed);
        mine[j].0.push(block);
        // Units are claimed in increasing order, so this worker's latest is its last.
        mine[j].1 = Some(Instant::now());
    }
    mine
}

/// Dropped when a worker of [`check_units`] ends: counts it, and the last one unparks the
/// main thread.
struct Finished<'r> {
    workers_done: &'r AtomicUsize,
    threads: usize,
    main: &'r std::thread::Thread,
}

impl Drop for Finished<'_> {
    fn drop(&mut self) {
        if self.workers_done.fetch_add(1, Ordering::AcqRel) + 1 == self.threads {
            self.main.unpark();
        }
    }
}

/// Blocks the gather transposes at a time: the tile's part of a plane (`dims[1]` rows of this
/// many nodes, about 10 KB of TCPs on the paper arm) stays in L1 while its blocks write it.
const GATHER_TILE_BLOCKS: usize = 32;

/// The blocks (sorted by unit) gathered into node order (axis 0 fastest): the free mask and
/// the TCPs (NaN for blocked nodes). For one value of axis 2 this is a transpose (a block
/// holds one value of axis 0, axis 1 fastest). It goes in tiles of [`GATHER_TILE_BLOCKS`]
/// blocks, and within a tile block by block: a block's run for the plane is read in order
/// and written down the tile's column (reading all ~330 blocks per row of the paper arm
/// missed L1 on every block; the column order ran about 2 % faster than row by row in the
/// tile, alternating runs of the paper arm's build). The values of axis 2 are split among
/// `threads` workers, each writing its own part of the output.
fn gather(
    blocks: &[Block],
    dims: [usize; 3],
    nodes: usize,
    threads: usize,
) -> (Vec<bool>, Vec<[f32; 3]>) {
    // The outputs are not initialised before the gather writes them (zeroing them first was
    // a memset of 17 MB per build of the paper arm, 3 % of its time in repeated builds,
    // perf), so every node must be written exactly once: the blocks are the units
    // `0..dims[0]` in order with a flag per `(c1, c2)`, and `gather_planes` writes, for every
    // block and every `c1`, node `c1·dims[0] + unit` of each plane `c2`.
    let complete = nodes == dims.iter().product::<usize>()
        && blocks.len() == dims[0]
        && blocks
            .iter()
            .enumerate()
            .all(|(k, b)| b.unit == k && b.free.len() == dims[1] * dims[2]);
    assert!(complete, "the gather needs every unit's block exactly once");
    let mut free = Box::<[bool]>::new_uninit_slice(nodes);
    let mut tcp_m = Box::<[[f32; 3]]>::new_uninit_slice(nodes);
    // Nodes per value of axis 2, and values of axis 2 per worker.
    let plane = (dims[0] * dims[1]).max(1);
    let per = dims[2].div_ceil(threads.max(1)).max(1);
    std::thread::scope(|scope| {
        let parts = free
            .chunks_mut(per * plane)
            .zip(tcp_m.chunks_mut(per * plane));
        for (k, (free, tcp)) in parts.enumerate() {
            scope.spawn(move || {
                let group = GATHER_GROUP_PLANES * plane;
                let groups = free.chunks_mut(group).zip(tcp.chunks_mut(group));
                for (i, (free, tcp)) in groups.enumerate() {
                    let c2 = k * per + i * GATHER_GROUP_PLANES;
                    gather_planes(blocks, dims, c2, free, tcp);
                }
            });
        }
    });
    // SAFETY: every element was written above (the check at the top and `gather_planes`).
    let (free, tcp_m) = unsafe { (free.assume_init(), tcp_m.assume_init()) };
    (free.into_vec(), tcp_m.into_vec())
}

/// Values of axis 2 the gather transposes together: each block's runs for them are read
/// at once, front to back (four planes: the gather's minimum over 15 builds of the paper arm
/// 6.1–6.9 ms in three rounds, against 6.8–7.5 ms plane by plane and 7.9–8.2 ms by sixteen).
const GATHER_GROUP_PLANES: usize = 4;

/// The values `c2..` of axis 2 of [`gather`], as many as `free` and `tcp` hold
/// (`dims[0]·dims[1]` nodes each).
fn gather_planes(
    blocks: &[Block],
    dims: [usize; 3],
    c2: usize,
    free: &mut [std::mem::MaybeUninit<bool>],
    tcp: &mut [std::mem::MaybeUninit<[f32; 3]>],
) {
    let (d0, d1) = (dims[0], dims[1]);
    let plane = (d0 * d1).max(1);
    let planes = free.len() / plane;
    // Blocked nodes (about 70 % on the paper arms) get NaN in one pass; only the free ones
    // are then copied, found by the set bits of their run's mask. The NaN is all one bits
    // (a quiet NaN), so the pass is a `memset`: its string stores write whole cache lines
    // without reading them first (the loop of `[f32::NAN; 3]` stores it replaces took 6 %
    // of the build's perf samples).
    // SAFETY: any bytes are a valid `f32`; the slice is `tcp.len()` elements long.
    unsafe { std::ptr::write_bytes(tcp.as_mut_ptr(), 0xff, tcp.len()) };
    for (t, tile) in blocks.chunks(GATHER_TILE_BLOCKS).enumerate() {
        let first = t * GATHER_TILE_BLOCKS;
        // Block by block: its runs of the group's planes are read in order, and the tile's
        // columns of the planes (`d1` rows of `tile.len()` nodes each) stay in cache while
        // they are written.
        for (i, block) in tile.iter().enumerate() {
            let runs = &block.free[c2 * d1..(c2 + planes) * d1];
            let mut tcps = block.tcp_m[block.free_before[c2] as usize..].iter();
            for (p, frees) in runs.chunks(d1.max(1)).enumerate() {
                let at = p * plane + first + i;
                for (chunk, flags) in frees.chunks(64).enumerate() {
                    let mut mask = 0u64;
                    for (c1, &is_free) in flags.iter().enumerate() {
                        free[at + (chunk * 64 + c1) * d0].write(is_free);
                        mask |= u64::from(is_free) << c1;
                    }
                    while mask != 0 {
                        let c1 = chunk * 64 + mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        if let Some(p) = tcps.next() {
                            tcp[at + c1 * d0].write(*p);
                        }
                    }
                }
            }
        }
    }
}

/// Axes, rule and the start's and goal's lattice coordinates of one arm.
pub(super) type LatticeOf = (Vec<Axis>, Rule, [usize; 3], [usize; 3]);

/// The [`LatticeOf`] `arm`, validated.
pub(super) fn lattice_of(arm: &Arm) -> Result<LatticeOf, CSpaceError> {
    let planning = &arm.planning;
    let joints = &planning.joints;
    if joints.is_empty()
        || joints.len() > crate::scene::MAX_PLANNING_JOINTS
        || joints.iter().any(|&j| j >= arm.robot.dof())
    {
        return Err(CSpaceError::PlanningJoints {
            arm: arm.name.clone(),
            count: joints.len(),
        });
    }
    let dof = arm.robot.dof();
    let step = planning.resolution_rad;
    let (start, goal) = (&arm.start_rad, &arm.goal_rad);
    let mut axes = Vec::with_capacity(joints.len());
    let mut values = Vec::with_capacity(joints.len());
    let (mut start_coords, mut goal_coords) = ([0usize; 3], [0usize; 3]);
    for (a, &j) in joints.iter().enumerate() {
        let limits = &arm.robot.joints[j];
        let lower_rad = limits.lower_rad;
        let count = ((limits.upper_rad - lower_rad) / step + 1e-9).floor() as usize + 1;
        let axis = Axis {
            joint: j,
            lower_rad,
            step_rad: step,
            count,
        };
        let coordinate = |endpoint: &'static str, value_rad: f64| {
            lattice_coordinate(&axis, value_rad).ok_or_else(|| CSpaceError::NotOnLattice {
                arm: arm.name.clone(),
                endpoint,
                joint: j + 1,
                value_rad,
                lower_rad,
                step_rad: step,
                count,
            })
        };
        let ks = coordinate("start", start[j])?;
        let kg = coordinate("goal", goal[j])?;
        if ks == kg && start[j] != goal[j] {
            return Err(CSpaceError::EndpointsShareValue {
                arm: arm.name.clone(),
                joint: j + 1,
                start_rad: start[j],
                goal_rad: goal[j],
            });
        }
        let mut v: Vec<f64> = (0..count).map(|k| lower_rad + k as f64 * step).collect();
        v[ks] = start[j];
        v[kg] = goal[j];
        values.push(v);
        start_coords[a] = ks;
        goal_coords[a] = kg;
        axes.push(axis);
    }
    let others: Vec<usize> = (0..dof).filter(|j| !joints.contains(j)).collect();
    if start_coords == goal_coords
        && let Some(&j) = others.iter().find(|&&j| start[j] != goal[j])
    {
        return Err(CSpaceError::EndpointsShareNode {
            arm: arm.name.clone(),
            joint: j + 1,
        });
    }
    let direction: Vec<f64> = joints.iter().map(|&j| goal[j] - start[j]).collect();
    let mut direction_sq = 0.0;
    for d in &direction {
        direction_sq += d * d;
    }
    let rule = Rule {
        dof,
        joints: joints.clone(),
        values,
        start_rad: start.clone(),
        goal_rad: goal.clone(),
        direction,
        direction_sq,
        others,
    };
    Ok((axes, rule, start_coords, goal_coords))
}

/// Results of one work unit (one value of axis 0) in block order: axis 1 fastest, then axis
/// 2 (see `gather`).
struct Block {
    unit: usize,
    /// Per node, in block order: whether it is free.
    free: Vec<bool>,
    /// The flange origins of the free nodes only, in block order (blocked nodes have none).
    tcp_m: Vec<[f32; 3]>,
    /// `free_before[c2]`: free nodes of the block before value `c2` of axis 2, i.e. where the
    /// TCPs of that value's run start in `tcp_m` (the gather's cursors start there).
    free_before: Vec<u32>,
    /// Nodes per verdict (`Verdict as usize`).
    counts: [usize; 4],
}

type Ball = BoundingBall;

fn bounding_ball(ssv: &Ssv) -> Ball {
    ssv.bounding_ball()
}

/// Bit `i` set where `moved[i] <= until[i]` fails (a NaN limit has run out): the sweeps whose
/// clear limit must be refreshed. At most 64 sweeps.
#[inline]
fn expired_mask(moved: &[f64], until: &[f64]) -> u64 {
    moved
        .iter()
        .zip(until)
        .enumerate()
        .fold(0, |mask, (i, (m, u))| mask | ((1 - u64::from(m <= u)) << i))
}

/// The shapes whose link satisfies `pick`, as bits: shape `k` is bit `k % 64` of word
/// `k / 64`.
fn shape_bits(shape_link: &[usize], pick: impl Fn(usize) -> bool) -> Vec<u64> {
    let mut bits = vec![0u64; shape_link.len().div_ceil(64)];
    for (k, &link) in shape_link.iter().enumerate() {
        bits[k / 64] |= u64::from(pick(link)) << (k % 64);
    }
    bits
}

/// A sweep's "clear" limit holds (false for a NaN limit: then the distance is computed).
#[inline]
fn still_clear(moved: f64, until: f64) -> bool {
    moved <= until
}

/// Adds the motion bounds of the step `[from, to]` (joints from `first` on) to the sweeps
/// `moved`: the precomputed ones when every joint stays within its cap, else the exact sums
/// (`dq` takes `|Δq|` per joint).
fn advance(
    setup: &Setup<'_>,
    moved: &mut [f64],
    dq: &mut [f64],
    [from, to]: [&[f64]; 2],
    step: Step,
    first: usize,
) {
    let n = dq.len();
    let t = if step == Step::Axis1 { 0 } else { 1 };
    let mut within = true;
    for ((d, (a, b)), cap) in dq.iter_mut().zip(to.iter().zip(from)).zip(&setup.caps[t]) {
        *d = (a - b).abs();
        within &= *d <= *cap;
    }
    if within {
        let delta = &setup.delta[t][first * setup.sweeps..(first + 1) * setup.sweeps];
        for (m, d) in moved.iter_mut().zip(delta) {
            *m += d;
        }
    } else {
        for (m, rho) in moved.iter_mut().zip(setup.rho.chunks_exact(n)) {
            let sum: f64 = (first..n).map(|j| rho[j] * dq[j]).sum();
            *m += sum;
        }
    }
}

/// Everything the workers share: the arm, its obstacles, the half-angle tables and the motion
/// bounds of the sweeps.
#[derive(Clone)]
struct Setup<'a> {
    robot: &'a Robot,
    world_from_base: Isometry3<f64>,
    /// Clearance each shape needs from every obstacle.
    obstacle_margins: Vec<f64>,
    /// Clearance each self pair needs, in `pairs` order.
    pair_margins: Vec<f64>,
    threshold: f64,
    obstacles: Vec<Ssv>,
    obstacle_balls: Vec<Ball>,
    pairs: Vec<(usize, usize)>,
    /// `axis_of[j]`: the lattice axis of joint `j`, if it is a planning joint.
    axis_of: Vec<Option<usize>>,
    /// `half[axis][k]`: `(0.5 · (q + offset)).sin_cos()` of the axis value `k`.
    half: Vec<Vec<(f64, f64)>>,
    /// `terms[axis][k]`: `(values[axis][k] − start) · direction[axis]`, the summands of the
    /// rule's dot product, computed with the rule's operations.
    terms: Vec<Vec<f64>>,
    /// Link of each shape.
    shape_link: Vec<usize>,
    /// Per joint `j`, the shapes it moves (on links after it) as bits (`shape_bits`, one
    /// run of words per joint; a loop over the shapes per node had 1.5 % of the build's
    /// instructions).
    moved_from: Vec<u64>,
    /// Per shape: the radius of its [`bounding_ball`] (in its link frame).
    ball_radius_m: Vec<f64>,
    /// Per shape and obstacle (`k · obstacles + o`), then per pair: whether the sweeps may be
    /// used (`−(r_a + r_b) < margin − SWEEP_SLACK`, module docs).
    sweepable: Vec<bool>,
    /// Number of sweeps: one per shape (its clearance from the obstacles), one per pair, and
    /// with a spherical wrist three more (shoulder, elbow and wrist measure).
    sweeps: usize,
    /// `rho[s · dof + j]`: how much one radian of joint `j` can change the quantity of sweep
    /// `s` (metres of motion of a shape, of a pair's far shape relative to the near one, of
    /// the wrist centre; or, for the shoulder and wrist measure, of the measure itself).
    rho: Vec<f64>,
    /// `caps[t][j]`: the largest change of joint `j` a step of type `t` (0: along axis 1, 1:
    /// along axis 2) is expected to make; a step that stays within them advances the sweeps by
    /// `delta[t][first · sweeps + s]`, `Σ_{j >= first} rho[s][j] · caps[t][j]`.
    caps: [Vec<f64>; 2],
    delta: [Vec<f64>; 2],
    /// Per joint: its axis is `z` (the common case, with a cheaper rotation).
    axis_is_z: Vec<bool>,
    /// The first joint that can change along a row (axis 2 with axes 0 and 1 fixed): the
    /// joint of axis 2 or a rule joint, whichever comes first (`dof` when none). The frames
    /// before it are the row's, computed once per row; the others come from the row's
    /// `SuffixFrames`.
    row_first: usize,
    /// The instructions the row frames run (`Simd::detect`).
    simd: Simd,
    /// The robot has a spherical wrist (`Robot::singularity` has measures; three sweeps).
    wrist: bool,
    /// Per axis-1 coordinate `c1`: the checked nodes of its rows (`RowNodes`), the
    /// coordinates `(c1, c2)` where no pair table proves every node blocked by that self pair,
    /// whatever axis 0 and the rule joints are (module docs, `blocked_by_table`).
    rows: Vec<RowNodes>,
    /// Per self pair: its clearance tabulated over the lattice axes it depends on, when it
    /// does not depend on axis 0 (module docs, "Pair tables").
    pair_tables: Vec<Option<PairTable>>,
    /// Whether the self verdict and the singularity verdict depend on the posture only (not
    /// on axis 0), so that clamped nodes share them (`posture` module docs).
    posture_self: bool,
    posture_singular: bool,
    /// Per self pair: how much its clearance can change per unit of the rule's `s` with the
    /// planning joints fixed, `Σ_r rate_r·|goal_r − start_r|` over the rule joints between
    /// its links (`rate_r`: the far shape's `turn_reach`, at most its sweep rate).
    pair_rule_rate: Vec<f64>,
}

impl Setup<'_> {
    /// The sweep of self pair `p`.
    fn pair_sweep(&self, p: usize) -> usize {
        self.shape_link.len() + p
    }
    /// The sweep of singularity measure `m` (`SHOULDER`, `ELBOW` or `WRIST`).
    fn measure_sweep(&self, m: usize) -> usize {
        self.shape_link.len() + self.pairs.len() + m
    }
}

const SHOULDER: usize = 0;
const ELBOW: usize = 1;
const WRIST: usize = 2;

impl<'a> Setup<'a> {
    fn new(
        scene: &'a Scene,
        arm: &'a Arm,
        rule: &Rule,
        axes: &[Axis],
        margins: &Margins,
    ) -> Setup<'a> {
        let robot = &arm.robot;
        let n = robot.dof();
        let obstacles: Vec<Ssv> = scene.obstacles.iter().map(|o| o.ssv).collect();
        let mut axis_of = vec![None; n];
        let mut half = Vec::new();
        let mut terms = Vec::new();
        for (a, &j) in rule.joints.iter().enumerate() {
            axis_of[j] = Some(a);
            let offset = robot.joints[j].offset_rad;
            half.push(
                rule.values[a]
                    .iter()
                    .map(|&q| (0.5 * (q + offset)).sin_cos())
                    .collect(),
            );
            let (start, d) = (rule.start_rad[j], rule.direction[a]);
            terms.push(rule.values[a].iter().map(|&q| (q - start) * d).collect());
        }
        let shape_link: Vec<usize> = robot.shapes.iter().map(|s| s.link).collect();
        // Link `l` moves when any joint `< l` changed, i.e. when `l > first`.
        let moved_from = (0..n)
            .flat_map(|first| shape_bits(&shape_link, |l| l > first))
            .collect();
        let pairs = robot.self_collision_pairs();

        let rho = sweep_rates(robot, &pairs);
        let sweeps = rho.len() / n.max(1);
        let caps = step_caps(rule, axes, n);
        let delta = caps
            .each_ref()
            .map(|cap| sweep_deltas(&rho, cap, n, sweeps));
        let axis_is_z = robot
            .joints
            .iter()
            .map(crate::robot::Joint::axis_is_z)
            .collect();
        let sweepable = sweepable(robot, &obstacles, &pairs, margins);
        let wrist = robot.spherical_wrist();
        let pair_sweepable = &sweepable[robot.shapes.len() * obstacles.len()..];
        // The tables of one arm share one budget of entries (each costs one full evaluation).
        let nodes: usize = axes.iter().map(|a| a.count).product();
        let mut budget = PAIR_TABLE_MAX_ENTRIES.min(nodes / PAIR_TABLE_NODES_PER_ENTRY);
        let pair_tables: Vec<Option<PairTable>> = pairs
            .iter()
            .zip(pair_sweepable)
            .enumerate()
            .map(|(p, (&pair, &sweep))| {
                let rates = &rho[(robot.shapes.len() + p) * n..][..n];
                // A table decides blocked nodes from an upper bound: sweepable pairs only.
                let table = if sweep {
                    PairTable::new(robot, arm.world_from_base, rule, axes, pair, rates, budget)
                } else {
                    None
                };
                budget -= table.as_ref().map_or(0, |t| t.distance_m.len());
                table
            })
            .collect();
        let blocked_by_table = blocked_by_table(axes, &pair_tables, &margins.pairs_m);
        let rows = RowNodes::all(axes, &blocked_by_table, half.get(2).map(Vec::as_slice));
        // Postures: at most three axes (the key is `(c1, c2)`), every self pair sweepable (a
        // robust class needs exact distances, module docs) and axis 0 not moving the part.
        let axis0 = rule
            .joints
            .first()
            .copied()
            .filter(|_| rule.joints.len() <= 3);
        let span_rad = rule.values.first().map_or(0.0, |v| {
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &q| {
                    (lo.min(q), hi.max(q))
                });
            hi - lo
        });
        let posture_self = axis0.is_some_and(|j| {
            pair_sweepable.iter().all(|&s| s)
                && super::posture::self_pairs_ignore(robot, &pairs, j, span_rad)
        });
        let posture_singular = axis0.is_some_and(|j| super::posture::singularity_ignores(robot, j));
        let pair_rule_rate = pairs
            .iter()
            .enumerate()
            .map(|(p, &(i, k))| {
                let rates = &rho[(robot.shapes.len() + p) * n..][..n];
                let far = if robot.shapes[i].link <= robot.shapes[k].link {
                    k
                } else {
                    i
                };
                rule.others
                    .iter()
                    .map(|&r| {
                        let rate = rates[r].min(crate::robot::motion::turn_reach(robot, far, r));
                        rate * (rule.goal_rad[r] - rule.start_rad[r]).abs()
                    })
                    .sum()
            })
            .collect();
        let row_first = rule
            .joints
            .get(2)
            .into_iter()
            .chain(&rule.others)
            .copied()
            .min()
            .unwrap_or(n)
            .min(n);
        Setup {
            robot,
            world_from_base: arm.world_from_base,
            obstacle_margins: margins.obstacle_m.clone(),
            pair_margins: margins.pairs_m.clone(),
            threshold: arm.planning.singularity_threshold,
            obstacle_balls: obstacles.iter().map(bounding_ball).collect(),
            obstacles,
            pairs,
            axis_of,
            half,
            terms,
            shape_link,
            moved_from,
            ball_radius_m: robot
                .shapes
                .iter()
                .map(|s| bounding_ball(&s.ssv).radius)
                .collect(),
            sweepable,
            sweeps,
            rho,
            caps,
            delta,
            axis_is_z,
            row_first,
            simd: Simd::detect(),
            wrist: wrist.is_some(),
            pair_tables,
            rows,
            posture_self,
            posture_singular,
            pair_rule_rate,
        }
    }
}

/// The checked nodes of the rows with axis-1 coordinate `c1`, the same in every unit: the
/// axis-2 coordinates that no table blocks (`blocked_by_table`) in visiting order (up
/// for even `c1`, down for odd ones), and the half angles' sines and cosines of axis 2's
/// joint there, in the layout of `SuffixFrames::compute` (the row copies them; filtering the
/// blocked coordinates and looking the half angles up per row had about 2.3 % of the build's
/// instructions, callgrind).
#[derive(Clone)]
struct RowNodes {
    c2: Vec<usize>,
    sin: Vec<f64>,
    cos: Vec<f64>,
}

impl RowNodes {
    fn all(
        axes: &[Axis],
        blocked_by_table: &[bool],
        half2: Option<&[(f64, f64)]>,
    ) -> Vec<RowNodes> {
        let count = |a: usize| axes.get(a).map_or(1, |axis| axis.count);
        let (d1, d2) = (count(1), count(2));
        (0..d1)
            .map(|c1| {
                let c2: Vec<usize> = (0..d2)
                    .map(|i| if c1 % 2 == 0 { i } else { d2 - 1 - i })
                    .filter(|&c2| blocked_by_table.is_empty() || !blocked_by_table[c1 * d2 + c2])
                    .collect();
                let half = |c: usize| half2.map_or((0.0, 1.0), |h| h[c]);
                RowNodes {
                    sin: c2.iter().map(|&c| half(c).0).collect(),
                    cos: c2.iter().map(|&c| half(c).1).collect(),
                    c2,
                }
            })
            .collect()
    }
}

/// Most entries the pair tables of one arm may have together, and at least how many lattice
/// nodes each entry must serve (an entry costs a full evaluation, a node a few lookups).
const PAIR_TABLE_MAX_ENTRIES: usize = 1 << 18;
const PAIR_TABLE_NODES_PER_ENTRY: usize = 16;

/// Largest bound (m) on how much the rule joints can change a tabulated clearance: a table
/// whose bound is larger would rarely decide a node, and is not built.
const PAIR_TABLE_MAX_BOUND_M: f64 = 5e-3;

/// A self pair's clearance over the lattice axes 1 and 2 its relative pose depends on. The
/// pair's links move relative to each other only through the joints between them; when those
/// exclude axis 0's joint, the clearance depends on the node only through the axes 1 and 2
/// among them (the key) and the rule joints among them. Each entry is the exact distance at a
/// reference configuration with the key's values, the rule joints at their reference values
/// and the others anywhere; at a node the true clearance is within
/// `Σ rate_r·|q_r − reference_r|` of it (`rate_r` the far shape's motion bound for joint `r`,
/// relative to the near link).
#[derive(Clone)]
struct PairTable {
    /// Table stride of the coordinate of lattice axis 1 and 2 (0: not a key axis).
    stride: [usize; 2],
    /// The pair's distance (m) per key.
    distance_m: Vec<f64>,
    /// Rule joints between the pair's links: (joint, reference value, rate).
    rule_joints: Vec<(usize, f64, f64)>,
    /// The largest `Σ rate_r·|q_r − reference_r|` at any node (the rule joints stay between
    /// their start and goal values).
    max_bound_m: f64,
}

impl PairTable {
    /// The table of self pair `(i, k)` (shape indices), or `None` when the pair depends on
    /// axis 0, the table would have more than `budget` entries, or the rule joints' bound is
    /// too loose. `rates[j]`: the pair's sweep rate per joint (the far shape's `MotionBound`
    /// relative to the near link).
    fn new(
        robot: &Robot,
        world_from_base: Isometry3<f64>,
        rule: &Rule,
        axes: &[Axis],
        (i, k): (usize, usize),
        rates: &[f64],
        budget: usize,
    ) -> Option<PairTable> {
        let (near, far) = if robot.shapes[i].link <= robot.shapes[k].link {
            (i, k)
        } else {
            (k, i)
        };
        let (from, to) = (robot.shapes[near].link, robot.shapes[far].link);
        let between = from..to;
        if between.contains(rule.joints.first()?)
            || rule.joints.iter().skip(3).any(|j| between.contains(j))
        {
            return None;
        }
        let mut stride = [0usize; 2];
        let mut entries = 1usize;
        let mut key_axes = Vec::new();
        for a in (1..rule.joints.len().min(3)).rev() {
            if between.contains(&rule.joints[a]) {
                stride[a - 1] = entries;
                entries = entries.checked_mul(axes[a].count)?;
                key_axes.push(a);
            }
        }
        if entries > budget {
            return None;
        }
        // The far shape turns about its own joint's axis by at most its cores' distance from
        // that axis; through any other joint, by the generic motion bound.
        let mut rule_joints = Vec::new();
        let mut largest = 0.0;
        for &j in rule.others.iter().filter(|j| between.contains(j)) {
            let rate = if j + 1 == to {
                let reach = crate::robot::motion::core_reach_from_axis(
                    &robot.shapes[far].ssv,
                    &robot.joints[j].axis,
                );
                reach.min(rates[j])
            } else {
                rates[j]
            };
            let reference = 0.5 * rule.start_rad[j] + 0.5 * rule.goal_rad[j];
            largest += rate * 0.5 * (rule.goal_rad[j] - rule.start_rad[j]).abs();
            rule_joints.push((j, reference, rate));
        }
        if largest.is_nan() || largest > PAIR_TABLE_MAX_BOUND_M {
            return None;
        }
        let mut q = vec![0.0; robot.dof()];
        for (a, &j) in rule.joints.iter().enumerate() {
            q[j] = rule.values[a][0];
        }
        for &(j, reference, _) in &rule_joints {
            q[j] = reference;
        }
        let mut kin = Kinematics::new(robot.dof());
        let mut distance_m = vec![0.0; entries];
        for (e, d) in distance_m.iter_mut().enumerate() {
            for &a in &key_axes {
                let coord = (e / stride[a - 1]) % axes[a].count;
                q[rule.joints[a]] = rule.values[a][coord];
            }
            robot
                .forward_kinematics_into(&world_from_base, &q, &mut kin)
                .ok()?;
            let (a, b) = (
                robot.shapes[i].posed(&kin.world_from_link),
                robot.shapes[k].posed(&kin.world_from_link),
            );
            *d = crate::geometry::distance_ssv_ssv(&a, &b).distance;
        }
        Some(PairTable {
            stride,
            distance_m,
            rule_joints,
            max_bound_m: largest,
        })
    }

    /// Lower and upper bound on the pair's clearance at lattice coordinates `coords`, joint
    /// vector `q` (before the slack).
    #[inline]
    fn bounds(&self, coords: [usize; 3], q: &[f64]) -> (f64, f64) {
        let d = self.distance_m[coords[1] * self.stride[0] + coords[2] * self.stride[1]];
        let b: f64 = self
            .rule_joints
            .iter()
            .map(|&(j, reference, rate)| rate * (q[j] - reference).abs())
            .sum();
        (d - b, d + b)
    }
}

/// Per `(c1, c2)`: whether some pair table's entry plus its largest bound is below the pair's
/// margin less `SWEEP_SLACK` (then every node with these coordinates is blocked by itself);
/// empty when there is no such pair (no table, or none that blocks), so nothing per
/// coordinate is stored or read for most robots.
fn blocked_by_table(axes: &[Axis], tables: &[Option<PairTable>], margins: &[f64]) -> Vec<bool> {
    let count = |a: usize| axes.get(a).map_or(1, |axis| axis.count);
    let (d1, d2) = (count(1), count(2));
    if tables.iter().all(Option::is_none) {
        return Vec::new();
    }
    let mut blocked = vec![false; d1 * d2];
    for (table, &margin) in tables.iter().zip(margins) {
        let Some(table) = table else { continue };
        for c1 in 0..d1 {
            for c2 in 0..d2 {
                let d = table.distance_m[c1 * table.stride[0] + c2 * table.stride[1]];
                if d + table.max_bound_m < margin - SWEEP_SLACK {
                    blocked[c1 * d2 + c2] = true;
                }
            }
        }
    }
    if !blocked.contains(&true) {
        blocked.clear();
        blocked.shrink_to_fit();
    }
    blocked
}

/// Motion bounds per sweep and joint (`rho[s·n + j]`: how far one radian of joint `j` can
/// change sweep `s`'s quantity), from `MotionBound` on unit steps of one joint: every shape
/// against the obstacles, every self pair, then (spherical wrist only) the shoulder, elbow and
/// wrist singularity measures.
fn sweep_rates(robot: &Robot, pairs: &[(usize, usize)]) -> Vec<f64> {
    let n = robot.dof();
    let bound = MotionBound::new(robot);
    let zero = vec![0.0; n];
    let unit = |j: usize| {
        let mut u = zero.clone();
        u[j] = 1.0;
        u
    };
    let mut rho = Vec::new();
    for k in 0..robot.shapes.len() {
        rho.extend((0..n).map(|j| bound.shape_displacement(k, &zero, &unit(j))));
    }
    for &(i, k) in pairs {
        rho.extend((0..n).map(|j| bound.relative_displacement(i, k, &zero, &unit(j))));
    }
    if let Some(w) = robot.spherical_wrist() {
        // How far one radian of joint `j` can move the wrist centre: the link offsets from
        // joint `j`'s axis to link 5 plus the centre's offset there (as in `MotionBound`).
        let reach = w.center_in_link5.coords.norm();
        let rho_c: Vec<f64> = (0..n)
            .map(|j| {
                let offsets: f64 = (j + 1..5.min(n))
                    .map(|i| robot.joints[i].parent_from_joint.translation.vector.norm())
                    .sum();
                offsets + reach
            })
            .collect();
        // Shoulder: joints 2..5 move the centre, joint 1 turns it about axis 1.
        rho.extend((0..n).map(|j| {
            if (1..5).contains(&j) {
                rho_c[j] / w.shoulder_length_m
            } else {
                0.0
            }
        }));
        // Elbow: the centre's motion relative to link 2 (joints 3..5).
        rho.extend((0..n).map(|j| if (2..5).contains(&j) { rho_c[j] } else { 0.0 }));
        // Wrist: only joint 5 turns axis 6 relative to axes 4 and 5.
        rho.extend((0..n).map(|j| if j == 4 { 1.0 } else { 0.0 }));
    }
    rho
}

/// Expected joint changes (rad) of a step along lattice axis 1 and axis 2 (generous: a step
/// beyond them only takes the exact path).
fn step_caps(rule: &Rule, axes: &[Axis], n: usize) -> [Vec<f64>; 2] {
    std::array::from_fn(|t| {
        let a = t + 1;
        let mut cap = vec![0.0; n];
        let Some(axis) = axes.get(a) else {
            return cap;
        };
        cap[axis.joint] = axis.step_rad * (1.0 + 1e-9);
        let ds = if rule.direction_sq > 0.0 {
            axis.step_rad * rule.direction[a].abs() / rule.direction_sq
        } else {
            0.0
        };
        for &j in &rule.others {
            cap[j] = ds * (rule.goal_rad[j] - rule.start_rad[j]).abs() * (1.0 + 1e-9) + 1e-12;
        }
        cap
    })
}

/// `d[first·sweeps + s]`: the bound on sweep `s`'s change over one step of `cap` that moves
/// joints `first..n` only.
fn sweep_deltas(rho: &[f64], cap: &[f64], n: usize, sweeps: usize) -> Vec<f64> {
    let mut d = vec![0.0; n * sweeps];
    for first in 0..n {
        for s in 0..sweeps {
            d[first * sweeps + s] = (first..n).map(|j| rho[s * n + j] * cap[j]).sum();
        }
    }
    d
}

/// Per sweep (shape × obstacle, then self pair): whether its clearance can be carried along a
/// sweep at all (the radii alone do not already put it inside the margin).
fn sweepable(
    robot: &Robot,
    obstacles: &[Ssv],
    pairs: &[(usize, usize)],
    margins: &Margins,
) -> Vec<bool> {
    let sweepable_radii = |a: f64, b: f64, margin: f64| -(a + b) < margin - SWEEP_SLACK;
    let mut sweepable = Vec::new();
    for (k, shape) in robot.shapes.iter().enumerate() {
        for o in obstacles {
            let margin = margins.obstacle_m[k];
            sweepable.push(sweepable_radii(shape.ssv.radius(), o.radius(), margin));
        }
    }
    for (&(i, k), &margin) in pairs.iter().zip(&margins.pairs_m) {
        let (a, b) = (&robot.shapes[i].ssv, &robot.shapes[k].ssv);
        sweepable.push(sweepable_radii(a.radius(), b.radius(), margin));
    }
    sweepable
}

/// The incremental per-node check (one per worker).
///
/// Sweep bookkeeping (module docs): `moved[s]` sums, over the steps of the current unit, a
/// bound on how much sweep `s`'s quantity changed. A clearance `d` computed when the sum was
/// `m0` is still at least `d − (m − m0)`, so "clear while `m <= m0 + d − margin − slack`" and
/// "blocked while `m < m0 + margin − slack − d`" are stored as `clear_until` and
/// `blocked_until`.
struct Checker<'s, 'a> {
    setup: &'s Setup<'a>,
    kin: Kinematics,
    /// The configuration of the last checked node of the previous row (the current node's
    /// is `row_q`'s entry `row_node`, the one before it the entry before, within a row).
    q: Vec<f64>,
    /// `|Δq|` per joint for the current step.
    dq: Vec<f64>,
    coords: [usize; 3],
    shapes: Vec<Ssv>,
    balls: Vec<Ball>,
    /// Whether `shapes[k]` and `balls[k]` are posed at the current node: bit `k % 64` of word
    /// `k / 64`.
    posed: Vec<u64>,
    moved: Vec<f64>,
    /// Per sweep: a shape clears every obstacle, a pair clears itself, a measure clears the
    /// threshold, while `moved[s] <= clear_until[s]`.
    clear_until: Vec<f64>,
    /// The same per shape and obstacle, `k · obstacles + o`.
    obstacle_until: Vec<f64>,
    /// Per shape and pair sweep: closer than its margin while `moved[s] < blocked_until[s]`.
    blocked_until: Vec<f64>,
    /// The shape and the self-collision pair that blocked the latest blocked node.
    last_blocking_shape: usize,
    last_blocking_pair: usize,
    /// The verdict of the previous node.
    verdict: Verdict,
    /// The current row's checked nodes (those no table blocks), in visiting order: their
    /// axis-2 coordinates, configurations (`dof` values each) and the half angles' `(sin,
    /// cos)` of joints `row_first..` (joint-major, see `SuffixFrames::compute`).
    row_c2: &'s [usize],
    row_q: Vec<f64>,
    row_sin: Vec<f64>,
    row_cos: Vec<f64>,
    /// The frames of joints `row_first..` and the flange origin of every checked node of the
    /// row; `kin` holds the frames before them, which the whole row shares.
    suffix: SuffixFrames,
    /// The current node's place in the row.
    row_node: usize,
    /// Whether all of the current node's suffix frames are in `kin` (the singularity
    /// measures read them all; a shape's pose copies only its link's frame).
    installed: bool,
    /// One unit's flange origins in block order, free nodes only valid (reused per unit).
    scratch_tcp_m: Vec<[f32; 3]>,
    /// Per checked node of the row: the rule's `s`.
    row_s: Vec<f64>,
    /// The current node's `s`, the side it is clamped to (`posture::side`) and its
    /// coordinates `c1 · dims[2] + c2`.
    s: f64,
    side: u8,
    plane_at: usize,
    /// The classes of the postures this worker has decided (empty when neither part of the
    /// verdict depends on the posture only).
    postures: Postures,
}

/// How the chain got to the current node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    /// First node of a unit: everything is computed.
    Jump,
    /// One lattice step along axis 1 or along axis 2.
    Axis1,
    Axis2,
}

impl<'s, 'a> Checker<'s, 'a> {
    fn new(setup: &'s Setup<'a>) -> Checker<'s, 'a> {
        let robot = setup.robot;
        let n = robot.dof();
        let mut kin = Kinematics::new(n);
        kin.world_from_link[0] = setup.world_from_base;
        // Shapes on the base never move; the others are posed when first needed.
        let shapes: Vec<Ssv> = robot
            .shapes
            .iter()
            .map(|s| s.posed(&kin.world_from_link))
            .collect();
        let ns = shapes.len();
        let np = setup.pairs.len();
        Checker {
            setup,
            kin,
            q: vec![0.0; n],
            dq: vec![0.0; n],
            coords: [0; 3],
            balls: shapes.iter().map(bounding_ball).collect(),
            posed: shape_bits(&setup.shape_link, |l| l == 0),
            moved: vec![0.0; setup.sweeps],
            clear_until: vec![f64::NEG_INFINITY; setup.sweeps],
            obstacle_until: vec![f64::NEG_INFINITY; ns * setup.obstacles.len()],
            blocked_until: vec![f64::NEG_INFINITY; ns + np],
            last_blocking_shape: 0,
            last_blocking_pair: 0,
            verdict: Verdict::Free,
            row_c2: &[],
            row_q: Vec::new(),
            row_sin: Vec::new(),
            row_cos: Vec::new(),
            suffix: SuffixFrames::default(),
            row_node: 0,
            installed: false,
            scratch_tcp_m: Vec::new(),
            row_s: Vec::new(),
            s: 0.0,
            side: posture::NO_POSTURE,
            plane_at: 0,
            postures: Postures::default(),
            shapes,
        }
    }

    /// Checks every node with axis-0 coordinate `unit`. Axis 2 runs back and forth (up in
    /// even rows of axis 1, down in odd ones), so every node after the first is one lattice
    /// step from the one before.
    fn unit(&mut self, rule: &Rule, dims: [usize; 3], unit: usize) -> Block {
        match self.setup.simd {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Simd::Avx2` is only ever made by `Simd::detect` on a CPU with AVX2.
            Simd::Avx2 => unsafe { self.unit_avx2(rule, dims, unit) },
            _ => self.unit_in(rule, dims, unit),
        }
    }

    /// [`Checker::unit`] compiled for AVX2 (the default build targets SSE2 only): the same
    /// operations (Rust never fuses a multiply and an add), wider and VEX-encoded. CPU-time
    /// minima 38.7 against 39.9–40.0 ms per build of the paper arm (1 thread, alternating).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn unit_avx2(&mut self, rule: &Rule, dims: [usize; 3], unit: usize) -> Block {
        self.unit_in(rule, dims, unit)
    }

    #[inline(always)]
    fn unit_in(&mut self, rule: &Rule, dims: [usize; 3], unit: usize) -> Block {
        let len = dims[1] * dims[2];
        let mut free = vec![false; len];
        // The nodes are visited in serpentine order but stored in block order: the TCPs go to
        // the reused dense scratch first and are compacted below.
        self.scratch_tcp_m.resize(len, [0.0; 3]);
        let mut counts = [0usize; 4];
        let n = self.q.len();
        if self.setup.posture_self || self.setup.posture_singular {
            self.postures.ensure(len);
        }
        let mut step = Step::Jump;
        for c1 in 0..dims[1] {
            counts[Verdict::SelfCollision as usize] += self.row(rule, dims, [unit, c1]);
            for k in 0..self.row_c2.len() {
                let c2 = self.row_c2[k];
                self.coords = [unit, c1, c2];
                self.row_node = k;
                self.s = self.row_s[k];
                (self.side, self.plane_at) = (posture::side(self.s), c1 * dims[2] + c2);
                self.installed = false;
                let verdict = self.check(step);
                step = Step::Axis2;
                counts[verdict as usize] += 1;
                // Axis 1 fastest within the block (see `gather`). Only free nodes keep their
                // flange origin.
                let b = c2 * dims[1] + c1;
                if verdict == Verdict::Free {
                    let p = self.suffix.tcp(k);
                    free[b] = true;
                    self.scratch_tcp_m[b] = [p.x as f32, p.y as f32, p.z as f32];
                }
            }
            if step != Step::Jump {
                step = Step::Axis1;
            }
            // The next row's first node steps from this row's last.
            // (`row_q` holds this row's nodes only when it has some: `row` returns early.)
            if !self.row_c2.is_empty() {
                let last = self.row_q.len() - n;
                self.q.copy_from_slice(&self.row_q[last..]);
            }
        }
        // Compacted without a branch per node (free and blocked nodes alternate
        // unpredictably): every entry is written at the cursor, which only free ones advance;
        // the one spare slot takes a trailing blocked node's write.
        let kept = counts[Verdict::Free as usize];
        let mut tcp_m = vec![[0.0f32; 3]; kept + 1];
        let mut free_before = Vec::with_capacity(dims[2]);
        let mut cursor = 0usize;
        let runs = free
            .chunks(dims[1].max(1))
            .zip(self.scratch_tcp_m.chunks(dims[1].max(1)));
        for (run, tcps) in runs {
            // At most `len <= u32::MAX` nodes per arm (`Lattice::new` checked it).
            free_before.push(cursor as u32);
            for (&is_free, p) in run.iter().zip(tcps) {
                if let Some(slot) = tcp_m.get_mut(cursor) {
                    *slot = *p;
                }
                cursor += usize::from(is_free);
            }
        }
        tcp_m.truncate(kept);
        Block {
            unit,
            free,
            tcp_m,
            free_before,
            counts,
        }
    }

    /// Prepares row `c1` of unit `c0`: the axis-2 coordinates of its nodes that no table
    /// blocks (in visiting order: up in even rows, down in odd ones), their configurations
    /// and half angles, the row's shared frames (joints before `row_first`, into `kin`) and
    /// the suffix frames of every node. Returns how many nodes a table blocks: they are
    /// blocked by themselves without a look at the chain, and the next checked node's step
    /// from the last checked one spans them, which `advance` bounds by its exact sum (it is
    /// beyond the one-step caps).
    fn row(&mut self, rule: &Rule, dims: [usize; 3], [c0, c1]: [usize; 2]) -> usize {
        let setup = self.setup;
        let (n, first) = (self.q.len(), setup.row_first);
        let nodes = &setup.rows[c1];
        self.row_c2 = &nodes.c2;
        let len = self.row_c2.len();
        let skipped = dims[2] - len;
        if len == 0 {
            return skipped;
        }
        let mut row_q = std::mem::take(&mut self.row_q);
        let mut row_s = std::mem::take(&mut self.row_s);
        row_q.resize(len * n, 0.0);
        row_s.resize(len, 0.0);
        self.row_configurations(rule, [c0, c1], &mut row_q, &mut row_s);
        self.row_s = row_s;
        // Half angles, joint-major. Every lane is written below (the padding lanes with a
        // finite value), so the buffers are not cleared (clearing them wrote 84 MB per build
        // of the paper arm).
        let stride = len.next_multiple_of(crate::robot::suffix::LANES);
        let (sin, cos) = (&mut self.row_sin, &mut self.row_cos);
        sin.resize(sin.len().max((n - first) * stride), 0.0);
        cos.resize(cos.len().max((n - first) * stride), 1.0);
        for i in first..n {
            let at = (i - first) * stride;
            sin[at + len..at + stride].fill(0.0);
            cos[at + len..at + stride].fill(1.0);
            match setup.axis_of[i] {
                Some(2) => {
                    sin[at..at + len].copy_from_slice(&nodes.sin);
                    cos[at..at + len].copy_from_slice(&nodes.cos);
                }
                Some(a) => {
                    let (s, c) = setup.half[a][[c0, c1][a.min(1)]];
                    sin[at..at + len].fill(s);
                    cos[at..at + len].fill(c);
                }
                None => {
                    let offset = setup.robot.joints[i].offset_rad;
                    let mut last = f64::NAN.to_bits();
                    let mut half = (0.0, 1.0);
                    for (k, q) in row_q.chunks_exact(n.max(1)).enumerate() {
                        // A rule joint that kept its value keeps its half angle.
                        if q[i].to_bits() != last {
                            last = q[i].to_bits();
                            half = (0.5 * (q[i] + offset)).sin_cos();
                        }
                        (sin[at + k], cos[at + k]) = half;
                    }
                }
            }
        }
        // The frames before `row_first` are the same at every node of the row (planning
        // joints of axes 0 and 1 only): computed once, with the operations of
        // `Robot::forward_kinematics_into`.
        let robot = setup.robot;
        let coords = [c0, c1, self.row_c2[0]];
        let mut world_from_link = self.kin.world_from_link[0];
        for (i, joint) in robot.joints.iter().enumerate().take(first) {
            let world_from_joint = world_from_link * joint.parent_from_joint;
            self.kin.world_from_dh[i] = world_from_joint;
            let half = match setup.axis_of[i] {
                Some(a) => setup.half[a][coords[a]],
                None => (0.5 * (row_q[i] + joint.offset_rad)).sin_cos(),
            };
            world_from_link = joint_turned(&world_from_joint, joint, setup.axis_is_z[i], half);
            self.kin.world_from_link[i + 1] = world_from_link;
        }
        let start = if first < n {
            let world_from_joint = world_from_link * robot.joints[first].parent_from_joint;
            self.kin.world_from_dh[first] = world_from_joint;
            world_from_joint
        } else {
            world_from_link
        };
        self.suffix.compute(
            robot,
            setup.simd,
            first,
            &start,
            (&self.row_sin, &self.row_cos),
            len,
        );
        self.row_q = row_q;
        skipped
    }

    /// `Rule::configuration_into` of the row's checked nodes (`row_c2`) into `row_q` (`dof`
    /// values each) and their rule's `s` into `row_s`, with the very same operations but the
    /// rule's summands from the table. With three planning joints the sum of the first two
    /// summands, `(0 + t0) + t1` as the rule adds them, is the row's, and the nodes' `s` go
    /// in one tight loop before their joint values (per node, interleaved, this had 7.5 % of
    /// the build's perf samples).
    fn row_configurations(
        &self,
        rule: &Rule,
        [c0, c1]: [usize; 2],
        row_q: &mut [f64],
        row_s: &mut [f64],
    ) {
        let (setup, n) = (self.setup, rule.dof.max(1));
        let [j0, j1, j2] = match rule.joints[..] {
            [j0, j1, j2] if rule.direction_sq != 0.0 => [j0, j1, j2],
            _ => {
                let nodes = self.row_c2.iter().zip(row_q.chunks_exact_mut(n));
                for ((&c2, q), s) in nodes.zip(row_s.iter_mut()) {
                    *s = self.configuration_into([c0, c1, c2], rule, q);
                }
                return;
            }
        };
        let prefix = (0.0 + setup.terms[0][c0]) + setup.terms[1][c1];
        let (terms, direction_sq) = (&setup.terms[2][..], rule.direction_sq);
        for (s, &c2) in row_s.iter_mut().zip(self.row_c2) {
            *s = ((prefix + terms[c2]) / direction_sq).clamp(0.0, 1.0);
        }
        let (q0, q1, values) = (rule.values[0][c0], rule.values[1][c1], &rule.values[2][..]);
        let nodes = self.row_c2.iter().zip(row_q.chunks_exact_mut(n));
        for ((&c2, q), &s) in nodes.zip(row_s.iter()) {
            q[j0] = q0;
            q[j1] = q1;
            q[j2] = values[c2];
            for &j in &rule.others {
                q[j] = (1.0 - s) * rule.start_rad[j] + s * rule.goal_rad[j];
            }
        }
    }

    /// `Rule::configuration_into` of `coords` into `out`, with the very same operations but
    /// the rule's summands from the table. Returns the rule's `s`.
    fn configuration_into(&self, coords: [usize; 3], rule: &Rule, out: &mut [f64]) -> f64 {
        let setup = self.setup;
        let mut dot = 0.0;
        for (a, &j) in rule.joints.iter().enumerate() {
            let k = coords[a];
            out[j] = rule.values[a][k];
            dot += setup.terms[a][k];
        }
        let s = if rule.direction_sq == 0.0 {
            0.0
        } else {
            (dot / rule.direction_sq).clamp(0.0, 1.0)
        };
        for &j in &rule.others {
            out[j] = (1.0 - s) * rule.start_rad[j] + s * rule.goal_rad[j];
        }
        s
    }

    /// The current node's configuration.
    fn current_q(&self) -> &[f64] {
        let n = self.q.len();
        &self.row_q[self.row_node * n..][..n]
    }

    /// Moves the chain to the current node (`row_node` of the row; recomputing only from the
    /// first changed joint) and returns the node's verdict.
    fn check(&mut self, step: Step) -> Verdict {
        let n = self.q.len();
        if step == Step::Jump {
            self.moved.fill(0.0);
            self.clear_until.fill(f64::NEG_INFINITY);
            self.obstacle_until.fill(f64::NEG_INFINITY);
            self.blocked_until.fill(f64::NEG_INFINITY);
            self.moved_joints_from(0);
        } else {
            let k = self.row_node;
            let (prev, next) = if k == 0 {
                (&self.q[..], &self.row_q[..n])
            } else {
                let (before, at) = self.row_q[(k - 1) * n..(k + 1) * n].split_at(n);
                (before, at)
            };
            let first = (0..n)
                .find(|&i| prev[i].to_bits() != next[i].to_bits())
                .unwrap_or(n);
            if first == n {
                // The same configuration as the previous node.
                return self.verdict;
            }
            advance(
                self.setup,
                &mut self.moved,
                &mut self.dq,
                [prev, next],
                step,
                first,
            );
            self.moved_joints_from(first);
        }
        // The order of checks within one category never changes the verdict, so the shape
        // and the pair that blocked the previous node are tried first: neighbours are usually
        // blocked by the same one.
        let key = if self.setup.posture_self || self.setup.posture_singular {
            self.postures.key(self.side, self.plane_at)
        } else {
            None
        };
        let verdict = if self.self_blocked_in(key) {
            Verdict::SelfCollision
        } else if self.obstacle_blocked() {
            Verdict::Obstacle
        } else if self.singular_in(key) {
            Verdict::Singular
        } else {
            Verdict::Free
        };
        self.verdict = verdict;
        verdict
    }

    /// Marks the shapes on links that joints `first..` move as not posed.
    fn moved_joints_from(&mut self, first: usize) {
        let words = self.posed.len();
        let moved = &self.setup.moved_from[first * words..(first + 1) * words];
        for (posed, moved) in self.posed.iter_mut().zip(moved) {
            *posed &= !moved;
        }
    }

    /// Puts every frame of the current node into `kin`, as `forward_kinematics_into` would
    /// (the row's shared frames are there already).
    #[inline]
    fn ensure_kinematics(&mut self) {
        if !self.installed {
            let (k, first, n) = (self.row_node, self.setup.row_first, self.q.len());
            for l in first + 1..=n {
                self.kin.world_from_link[l] = self.suffix.link(k, l);
            }
            // The DH frames as `forward_kinematics_into` computes them (only the singularity
            // measures read them).
            let robot = self.setup.robot;
            for i in first + 1..n {
                self.kin.world_from_dh[i] =
                    self.kin.world_from_link[i] * robot.joints[i].parent_from_joint;
            }
            // The Jacobian measure (robots without a spherical wrist) reads the flange frame.
            let world_from_flange = self.kin.world_from_link[n] * robot.link_n_from_flange;
            self.kin.world_from_dh[n] = world_from_flange;
            self.kin.world_from_flange = world_from_flange;
            self.installed = true;
        }
    }

    /// Poses shape `k` at the current node if it is not yet.
    #[inline]
    fn pose(&mut self, k: usize) {
        let bit = 1u64 << (k % 64);
        if self.posed[k / 64] & bit == 0 {
            let l = self.setup.shape_link[k];
            if l > self.setup.row_first && !self.installed {
                self.kin.world_from_link[l] = self.suffix.link(self.row_node, l);
            }
            self.shapes[k] = self.setup.robot.shapes[k].posed(&self.kin.world_from_link);
            // The ball's radius is the shape's own (a rigid motion keeps it; computed in the
            // link frame once, it differs from the posed shape's by rounding, far below
            // `CULL_SLACK_M`): only the centre is posed, without the square root per pose
            // (`bounding_ball` had 2.1 % of the build's perf samples).
            self.balls[k] = Ball {
                center: self.shapes[k].core_center(),
                radius: self.setup.ball_radius_m[k],
            };
            self.posed[k / 64] |= bit;
        }
    }

    /// True when some shape is closer than the margin to an obstacle.
    fn obstacle_blocked(&mut self) -> bool {
        let n = self.shapes.len();
        if n == 0 {
            return false;
        }
        let last = self.last_blocking_shape;
        if self.moved[last] < self.blocked_until[last] {
            return true;
        }
        if n <= 64 {
            // Only the shapes whose clear limit ran out, the last blocking one first.
            let mut expired = expired_mask(&self.moved[..n], &self.clear_until[..n]);
            let mut k = last;
            while expired != 0 {
                if expired & (1 << k) == 0 {
                    k = expired.trailing_zeros() as usize;
                }
                expired &= !(1 << k);
                if self.moved[k] < self.blocked_until[k] || !self.shape_clear(k) {
                    self.last_blocking_shape = k;
                    return true;
                }
            }
            return false;
        }
        let all_clear = self.moved[..n]
            .iter()
            .zip(&self.clear_until[..n])
            .fold(true, |all, (m, until)| all & (m <= until));
        if all_clear {
            return false;
        }
        for k in std::iter::once(last).chain((0..n).filter(|&k| k != last)) {
            let m = self.moved[k];
            if m <= self.clear_until[k] {
                continue;
            }
            if m < self.blocked_until[k] || !self.shape_clear(k) {
                self.last_blocking_shape = k;
                return true;
            }
        }
        false
    }

    /// True when shape `k` is at least its margin from every obstacle; refreshes the expired
    /// sweep limits of its obstacles.
    fn shape_clear(&mut self, k: usize) -> bool {
        self.pose(k);
        let setup = self.setup;
        let margin = setup.obstacle_margins[k];
        let m = self.moved[k];
        let no = setup.obstacles.len();
        let mut until = f64::INFINITY;
        for o in 0..no {
            let idx = k * no + o;
            if !still_clear(m, self.obstacle_until[idx]) {
                let d = distance_or_gap(
                    &self.shapes[k],
                    &self.balls[k],
                    &setup.obstacles[o],
                    &setup.obstacle_balls[o],
                    margin + CULL_SLACK_M,
                );
                let sweep = setup.sweepable[idx];
                if d < margin {
                    self.blocked_until[k] = if sweep {
                        m + (margin - SWEEP_SLACK - d)
                    } else {
                        f64::NEG_INFINITY
                    };
                    return false;
                }
                self.obstacle_until[idx] = if sweep {
                    m + (d - margin - SWEEP_SLACK)
                } else {
                    f64::NEG_INFINITY
                };
            }
            until = until.min(self.obstacle_until[idx]);
        }
        self.clear_until[k] = until;
        true
    }

    /// The self verdict of the node (true: some self-collision pair is closer than its
    /// margin), from the worker's class of its posture when there is one (`posture`).
    fn self_blocked_in(&mut self, key: Option<usize>) -> bool {
        if !self.setup.posture_self {
            return self.self_blocked();
        }
        let Some(key) = key else {
            // An interior node: the class decided at a nearby `s` holds within its radius.
            let at = self.plane_at;
            if let Some(blocked) = self.postures.interior(at, self.s) {
                return blocked;
            }
            let (blocked, class, radius) = self.self_posture();
            self.postures.set_interior(at, self.s, class, radius);
            return blocked;
        };
        match self.postures.self_class(key) {
            posture::BLOCKED => true,
            posture::CLEAR => false,
            posture::UNKNOWN => {
                let (blocked, class, _) = self.self_posture();
                self.postures.set_self(key, class);
                blocked
            }
            _ => self.self_blocked(),
        }
    }

    /// The self verdict of the node, the class of its posture and how far the rule's `s`
    /// may move with the class kept (`posture::Postures`, interior nodes): every pair is
    /// looked at (unless one blocks robustly), so "clear" means every pair robustly clear.
    fn self_posture(&mut self) -> (bool, u8, f64) {
        let setup = self.setup;
        let mut blocked = false;
        let mut robust = true;
        let mut radius = f64::INFINITY;
        for p in 0..setup.pairs.len() {
            let (pair_blocked, room) = self.pair_state(p);
            // The clearance moves by at most `rate·|Δs|` when only `s` changes.
            let rate = setup.pair_rule_rate[p];
            let reach = if rate > 0.0 {
                room / rate
            } else {
                f64::INFINITY
            };
            if pair_blocked {
                self.last_blocking_pair = p;
                if room > 0.0 {
                    return (true, posture::BLOCKED, reach);
                }
                blocked = true;
            }
            robust &= room >= 0.0;
            radius = radius.min(reach);
        }
        if robust && !blocked {
            (false, posture::CLEAR, radius)
        } else {
            (blocked, posture::UNDECIDED, 0.0)
        }
    }

    /// True when some self-collision pair is closer than the margin.
    fn self_blocked(&mut self) -> bool {
        let setup = self.setup;
        let np = setup.pairs.len();
        if np == 0 {
            return false;
        }
        let last = self.last_blocking_pair;
        let (from, to) = (setup.pair_sweep(0), setup.pair_sweep(np));
        let s = setup.pair_sweep(last);
        if self.moved[s] < self.blocked_until[s] {
            return true;
        }
        if np <= 64 {
            // Only the pairs whose clear limit ran out, the last blocking one first (the
            // loop below called `pair_state` for every pair, 1.4 M calls per build of the
            // paper arm, most of them returning at once).
            let mut expired = expired_mask(&self.moved[from..to], &self.clear_until[from..to]);
            let mut p = last;
            while expired != 0 {
                if expired & (1 << p) == 0 {
                    p = expired.trailing_zeros() as usize;
                }
                expired &= !(1 << p);
                if self.pair_state(p).0 {
                    self.last_blocking_pair = p;
                    return true;
                }
            }
            return false;
        }
        let all_clear = self.moved[from..to]
            .iter()
            .zip(&self.clear_until[from..to])
            .fold(true, |all, (m, until)| all & (m <= until));
        if all_clear {
            return false;
        }
        for p in std::iter::once(last).chain((0..np).filter(|&p| p != last)) {
            if self.pair_state(p).0 {
                self.last_blocking_pair = p;
                return true;
            }
        }
        false
    }

    /// Whether self pair `p` is closer than its margin at the node, and the room: how much
    /// further than `SWEEP_SLACK` its clearance is known to be from the margin on the decided
    /// side (`posture` module docs); robust when the room is positive (blocked) or at least
    /// 0 (clear). Refreshes the pair's expired sweep limits.
    fn pair_state(&mut self, p: usize) -> (bool, f64) {
        let setup = self.setup;
        let s = setup.pair_sweep(p);
        let m = self.moved[s];
        // A limit that holds keeps its clearance `SWEEP_SLACK` beyond the margin, by its
        // distance from `moved` more.
        if m <= self.clear_until[s] {
            return (false, self.clear_until[s] - m);
        }
        if m < self.blocked_until[s] {
            return (true, self.blocked_until[s] - m);
        }
        let margin = setup.pair_margins[p];
        if let Some(table) = &setup.pair_tables[p] {
            // Tabulated pairs are sweepable (`Setup::new` builds no other table).
            let (low, high) = table.bounds(self.coords, self.current_q());
            if high < margin - SWEEP_SLACK {
                self.blocked_until[s] = m + (margin - SWEEP_SLACK - high);
                return (true, margin - SWEEP_SLACK - high);
            }
            if low - margin - SWEEP_SLACK >= 0.0 {
                self.clear_until[s] = m + (low - margin - SWEEP_SLACK);
                return (false, low - margin - SWEEP_SLACK);
            }
        }
        let (i, j) = setup.pairs[p];
        self.pose(i);
        self.pose(j);
        let d = distance_or_gap(
            &self.shapes[i],
            &self.balls[i],
            &self.shapes[j],
            &self.balls[j],
            margin + CULL_SLACK_M,
        );
        let sweep = setup.sweepable[setup.obstacles.len() * self.shapes.len() + p];
        // A pair that is not sweepable keeps no limit (`m + −∞`) and decides no posture.
        if d < margin {
            let room = if sweep {
                margin - SWEEP_SLACK - d
            } else {
                f64::NEG_INFINITY
            };
            self.blocked_until[s] = m + room;
            return (true, room);
        }
        let room = if sweep {
            d - margin - SWEEP_SLACK
        } else {
            f64::NEG_INFINITY
        };
        self.clear_until[s] = m + room;
        (false, room)
    }

    /// The singularity verdict of the node, from the worker's class of its posture when there
    /// is one (`posture`).
    fn singular_in(&mut self, key: Option<usize>) -> bool {
        let Some(key) = key.filter(|_| self.setup.posture_singular) else {
            return self.singular().0;
        };
        match self.postures.singular_class(key) {
            posture::BLOCKED => true,
            posture::CLEAR => false,
            posture::UNKNOWN => {
                let (singular, class) = self.singular();
                self.postures.set_singular(key, class);
                singular
            }
            _ => self.singular().0,
        }
    }

    /// True when the node is singular: `Robot::singularity` names a kind. Skipped while the
    /// sweeps prove every measure still at or above the threshold. Also returns the class the
    /// node gives its posture: singular or not by more than `SWEEP_SLACK` on every measure
    /// (`posture` module docs), else undecided.
    fn singular(&mut self) -> (bool, u8) {
        let setup = self.setup;
        if !setup.wrist {
            self.ensure_kinematics();
            // No spherical wrist: the Jacobian measure at every node (no sweep bound for it,
            // so it is evaluated at the nodes only).
            let singular = setup
                .robot
                .singularity(&self.kin, setup.threshold)
                .is_some_and(|s| s.kind.is_some());
            return (singular, posture::UNDECIDED);
        }
        let [sh, el, wr] = [SHOULDER, ELBOW, WRIST].map(|m| setup.measure_sweep(m));
        // Each limit keeps its measure `SWEEP_SLACK` above the threshold.
        if self.moved[sh] <= self.clear_until[sh]
            && self.moved[el] <= self.clear_until[el]
            && self.moved[wr] <= self.clear_until[wr]
        {
            return (false, posture::CLEAR);
        }
        self.ensure_kinematics();
        let robot = setup.robot;
        let threshold = setup.threshold;
        let Some(s) = robot.singularity(&self.kin, threshold) else {
            return (false, posture::UNDECIDED);
        };
        // Each limit is above `moved` only when the measure clears the threshold by more
        // than the slack. Shoulder and wrist: `rho` bounds the measure's change directly.
        // Elbow: `rho` bounds the wrist centre's motion `a` relative to link 2, which turns
        // each column by at most `asin(a / |column|) <= (π/2)·a / |column|`.
        self.clear_until[sh] = self.moved[sh] + (s.shoulder - threshold - SWEEP_SLACK);
        self.clear_until[wr] = self.moved[wr] + (s.wrist - threshold - SWEEP_SLACK);
        self.clear_until[el] = f64::NEG_INFINITY;
        // The elbow measure is cut to 0 where `|u|·|v| <= 1e-24`: robust only far from there.
        let mut elbow_away_from_cut = false;
        if let Some(c) = robot.wrist_center(&self.kin) {
            let (z2, p2) = robot.joint_axis(&self.kin, 1);
            let (z3, p3) = robot.joint_axis(&self.kin, 2);
            // A relative 1e-9 below the computed norms absorbs their rounding.
            let u = z2.cross(&(c.coords - p2)).norm() * (1.0 - 1e-9);
            let v = z3.cross(&(c.coords - p3)).norm() * (1.0 - 1e-9);
            elbow_away_from_cut = u > 1e-9 && v > 1e-9;
            let room = s.elbow - threshold - SWEEP_SLACK;
            if elbow_away_from_cut && room > 0.0 {
                let allowed = room / (std::f64::consts::FRAC_PI_2 * (1.0 / u + 1.0 / v));
                self.clear_until[el] = self.moved[el] + allowed.min(0.5 * u.min(v));
            }
        }
        // `f64::min` would pass over a NaN measure: such a node decides nothing for others.
        let measures = [s.shoulder, s.elbow, s.wrist];
        let smallest = measures.iter().fold(f64::INFINITY, |a, &m| a.min(m));
        let class = if measures.iter().any(|m| m.is_nan()) {
            posture::UNDECIDED
        } else if smallest < threshold - SWEEP_SLACK {
            posture::BLOCKED
        } else if smallest - threshold - SWEEP_SLACK >= 0.0 && elbow_away_from_cut {
            posture::CLEAR
        } else {
            posture::UNDECIDED
        };
        (s.kind.is_some(), class)
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::preflight::{Prepared, prepare};
    use super::*;

    /// Calls `visit` with every arm of every shipped scene, prepared as a build prepares it.
    fn for_each_shipped_arm(
        mut visit: impl FnMut(&std::path::Path, &Scene, usize, &Prepared, &Setup<'_>),
    ) {
        for file in crate::scene::test_support::shipped_scene_files() {
            let scene = Scene::load(&file).expect("shipped scene");
            for (a, arm) in scene.arms.iter().enumerate() {
                let prepared = prepare(&scene, a, u64::MAX).expect("shipped arm prepares");
                let setup = Setup::new(
                    &scene,
                    arm,
                    &prepared.rule,
                    &prepared.axes,
                    &prepared.margins,
                );
                visit(&file, &scene, a, &prepared, &setup);
            }
        }
    }

    /// Both compilations of a unit's checks (`Checker::unit`: the AVX2 copy where the CPU has
    /// it, the portable one) give the same blocks, bit for bit, on random units of every
    /// shipped arm (the C-space reference tests run the copy `Simd::detect` picks).
    #[test]
    fn unit_copies_for_each_simd_give_the_same_blocks() {
        let seed = 0x51_3d_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for_each_shipped_arm(|file, _scene, _a, prepared, setup| {
            let mut dims = [1usize; 3];
            for (d, axis) in dims.iter_mut().zip(&prepared.axes) {
                *d = axis.count;
            }
            let units: Vec<usize> = (0..3).map(|_| rng.random_range(0..dims[0])).collect();
            // Per copy, per unit: the free flags, the flange origins' bits and the counts.
            type Bits = (Vec<bool>, Vec<[u32; 3]>, [usize; 4]);
            let blocks: Vec<Vec<Bits>> = Simd::available()
                .into_iter()
                .map(|simd| {
                    let setup = Setup {
                        simd,
                        ..setup.clone()
                    };
                    let mut checker = Checker::new(&setup);
                    units
                        .iter()
                        .map(|&u| {
                            let b = checker.unit(&prepared.rule, dims, u);
                            let tcp = b.tcp_m.iter().map(|p| p.map(f32::to_bits)).collect();
                            (b.free, tcp, b.counts)
                        })
                        .collect()
                })
                .collect();
            for other in &blocks[1..] {
                assert!(
                    *other == blocks[0],
                    "seed {seed:#x}: {} units {units:?}",
                    file.display()
                );
            }
        });
    }

    /// The row kinematics against full forward kinematics at every checked node of random
    /// rows of every shipped arm: every link and DH frame, the flange frame and the flange
    /// origin, bit for bit (what `pose` and the singularity measures read).
    #[test]
    fn row_frames_equal_full_forward_kinematics_bit_for_bit() {
        let seed = 0x20f5_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let bits = |iso: &Isometry3<f64>| {
            let (c, t) = (&iso.rotation.as_ref().coords, &iso.translation.vector);
            [c[0], c[1], c[2], c[3], t[0], t[1], t[2]].map(f64::to_bits)
        };
        let mut compared = 0usize;
        for_each_shipped_arm(|file, scene, a, prepared, setup| {
            let arm = &scene.arms[a];
            let n = arm.robot.dof();
            let mut dims = [1usize; 3];
            for (d, axis) in dims.iter_mut().zip(&prepared.axes) {
                *d = axis.count;
            }
            let mut checker = Checker::new(setup);
            for _ in 0..8 {
                let (c0, c1) = (rng.random_range(0..dims[0]), rng.random_range(0..dims[1]));
                checker.row(&prepared.rule, dims, [c0, c1]);
                for k in 0..checker.row_c2.len() {
                    let q = checker.row_q[k * n..(k + 1) * n].to_vec();
                    let want = arm
                        .robot
                        .forward_kinematics(&arm.world_from_base, &q)
                        .expect("fk");
                    (checker.row_node, checker.installed) = (k, false);
                    checker.ensure_kinematics();
                    let got = &checker.kin;
                    let at = format!(
                        "seed {seed:#x}: {} {} row ({c0}, {c1}) node {k}",
                        file.display(),
                        arm.name
                    );
                    for l in 0..=n {
                        let (g, w) = (&got.world_from_link[l], &want.world_from_link[l]);
                        assert_eq!(bits(g), bits(w), "{at}: link {l}");
                    }
                    for i in 0..=n {
                        let (g, w) = (&got.world_from_dh[i], &want.world_from_dh[i]);
                        assert_eq!(bits(g), bits(w), "{at}: DH frame {i}");
                    }
                    let (g, w) = (&got.world_from_flange, &want.world_from_flange);
                    assert_eq!(bits(g), bits(w), "{at}: flange");
                    let tcp = checker.suffix.tcp(k).map(f64::to_bits);
                    assert_eq!(tcp, w.translation.vector.map(f64::to_bits), "{at}: tcp");
                    compared += 1;
                }
            }
        });
        assert!(compared > 1000, "{compared} nodes compared");
    }

    /// Every pair table of every shipped scene's arms against the exact distance at random
    /// nodes (full forward kinematics at the node's own configuration): the true clearance
    /// lies within the table's bounds, up to rounding far below `SWEEP_SLACK`. The paper
    /// arms' elbow pairs must be tabulated, so the check is not vacuous.
    #[test]
    fn pair_tables_bound_the_exact_distance_at_random_nodes() {
        let seed = 0x7ab1e_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut checked = 0usize;
        for_each_shipped_arm(|file, scene, a, prepared, setup| {
            let arm = &scene.arms[a];
            let (rule, axes) = (&prepared.rule, &prepared.axes);
            let tables = setup.pair_tables.iter().flatten().count();
            if file.ends_with("paper_workcell.toml") {
                assert!(
                    tables >= 1,
                    "{}: {} has no pair table",
                    file.display(),
                    arm.name
                );
            }
            let robot = &arm.robot;
            let mut q = vec![0.0; robot.dof()];
            for (p, table) in setup.pair_tables.iter().enumerate() {
                let Some(table) = table else { continue };
                let (i, k) = setup.pairs[p];
                for _ in 0..4000 {
                    let mut coords = [0usize; 3];
                    for (c, axis) in coords.iter_mut().zip(axes) {
                        *c = rng.random_range(0..axis.count);
                    }
                    rule.configuration_into(coords, &mut q);
                    let kin = robot
                        .forward_kinematics(&arm.world_from_base, &q)
                        .expect("fk");
                    let (sa, sb) = (
                        robot.shapes[i].posed(&kin.world_from_link),
                        robot.shapes[k].posed(&kin.world_from_link),
                    );
                    let d = crate::geometry::distance_ssv_ssv(&sa, &sb).distance;
                    let (low, high) = table.bounds(coords, &q);
                    assert!(
                        low - 1e-9 <= d && d <= high + 1e-9,
                        "seed {seed:#x}: {} {} pair {p} at {coords:?}: distance {d} \
                         outside [{low}, {high}]",
                        file.display(),
                        arm.name
                    );
                    checked += 1;
                }
            }
        });
        assert!(checked > 0);
    }

    /// Every node that `blocked_by_table` skips is blocked by itself in the per-node reference
    /// (`preflight::check_node`, full kinematics, every distance exact), at random values of
    /// axis 0; on the paper arms it skips something.
    #[test]
    fn nodes_blocked_by_a_table_are_self_blocked_in_the_reference() {
        let seed = 0x5e1f_b10c_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for_each_shipped_arm(|file, scene, a, prepared, setup| {
            let arm = &scene.arms[a];
            let (rule, axes) = (&prepared.rule, &prepared.axes);
            let d2 = axes.get(2).map_or(1, |x| x.count);
            // The coordinates the rows skip.
            let marked: Vec<usize> = (0..setup.rows.len() * d2)
                .filter(|&k| !setup.rows[k / d2].c2.contains(&(k % d2)))
                .collect();
            if file.ends_with("paper_workcell.toml") {
                assert!(!marked.is_empty(), "{}: nothing skipped", arm.name);
            }
            let mut q = vec![0.0; arm.robot.dof()];
            for _ in 0..(if marked.is_empty() { 0 } else { 1500 }) {
                let k = marked[rng.random_range(0..marked.len())];
                let coords = [rng.random_range(0..axes[0].count), k / d2, k % d2];
                rule.configuration_into(coords, &mut q);
                let node = super::super::preflight::check_node(scene, a, &prepared.margins, &q)
                    .expect("one value per joint");
                assert_eq!(
                    node.verdict,
                    Verdict::SelfCollision,
                    "seed {seed:#x}: {} {} at {coords:?}",
                    file.display(),
                    arm.name
                );
            }
        });
    }
}
