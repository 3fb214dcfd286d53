//! The reviewer's independent program for plan files: run the real binary
//! (`workcell plan --quiet --algorithm X --out PLAN.json`) for each algorithm on the shipped
//! paper workcell, read the plan as plain JSON and check it with `reference` only (Table 1 DH
//! matrices, the DH file and the scene read as plain TOML, SSV distances by projection and
//! golden-section search, det J by Gaussian elimination). No crate code is called.
//!
//! What a plan must satisfy:
//! - the scene's SHA-256, the format string and consistent tick counts;
//! - every joint within the DH file's limits, first tick = `start_deg`, last tick = `goal_deg`;
//! - planning joints on the lattice, at most one lattice step per tick, every joint within its
//!   velocity limit at `tick_duration_s` (and that duration the least that does so);
//! - no singularity: |det J| of our own Jacobian well away from 0, |sin θ5| and |cos θ3| (the
//!   wrist and elbow factors of Table 1) at least 0.01, and det J of one sign throughout (all
//!   at the ticks and at the interpolated instants);
//! - clearances at least the margin, at every tick and at `SUBSTEPS - 1` evenly spaced instants
//!   between consecutive ticks (joint-space linear): R1 vs R2, each arm vs every obstacle, each
//!   arm's non-adjacent, non-allowed self pairs.
//!
//! `check_plan` collects violations instead of panicking, so the corrupted-plan test can assert
//! that each kind of fault is caught.

use std::fmt;
use std::sync::OnceLock;

use serde_json::Value;
use sha2::{Digest, Sha256};

use super::cli::{repo, scratch_file, workcell};
use super::reference::*;

const SCENE: &str = "scenes/paper_workcell.toml";
const ALGORITHMS: [&str; 3] = ["bfs", "astar", "lpastar"];
/// Each step between ticks is cut into this many parts: `SUBSTEPS - 1` interior instants.
const SUBSTEPS: usize = 10;
/// "Well away from 0" for |det J| (m³; the three linear rows are in metres). On the shipped
/// scene the least |det J| of the three plans is about 0.16, over ten times this.
const MIN_ABS_DET: f64 = 0.01;
/// |sin θ5| (wrist) and |cos θ3| (elbow) must stay at least this.
const MIN_FACTOR: f64 = 0.01;
const ANGLE_TOL: f64 = 1e-9;

// ---------------------------------------------------------------------------------------------
// The inputs, read independently: DH file limits, scene, obstacles, shapes.

struct JointLimits {
    name: String,
    lower_rad: f64,
    upper_rad: f64,
    velocity_rad_s: f64,
}

fn read_joint_limits() -> Vec<JointLimits> {
    let text = std::fs::read_to_string(repo("robots/kuka_kr.dh.toml")).expect("dh file");
    let table: toml::Table = text.parse().expect("dh file is toml");
    let joints: Vec<JointLimits> = table["joint"]
        .as_array()
        .expect("joints")
        .iter()
        .map(|j| JointLimits {
            name: j["name"].as_str().expect("joint name").to_string(),
            lower_rad: num(&j["lower_deg"], "lower_deg").to_radians(),
            upper_rad: num(&j["upper_deg"], "upper_deg").to_radians(),
            velocity_rad_s: num(&j["velocity_deg_s"], "velocity_deg_s").to_radians(),
        })
        .collect();
    assert_eq!(joints.len(), 6, "Table 1 has six rows");
    // The file's limits are Table 1's (as `reference` has them).
    for (j, (lo, hi)) in joints.iter().zip(LIMITS_DEG) {
        assert_eq!(
            (j.lower_rad, j.upper_rad),
            (lo.to_radians(), hi.to_radians()),
            "{}",
            j.name
        );
    }
    joints
}

pub(crate) struct Context {
    scene_path: String,
    scene_sha256: String,
    scene_name: String,
    margin_m: f64,
    planning_joints: Vec<usize>,
    resolution_rad: f64,
    arms: Vec<SceneArm>,
    obstacles: Vec<Vol>,
    model: ArmModel,
    joints: Vec<JointLimits>,
}

fn context() -> Context {
    context_of(SCENE)
}

/// The checker's view of a shipped scene of KUKA arms (any number) (`strategy` checks its scenes'
/// plans with it too).
pub(crate) fn context_of(scene_path: &str) -> Context {
    let bytes = std::fs::read(repo(scene_path)).expect("scene");
    let text = String::from_utf8(bytes.clone()).expect("utf-8 scene");
    let scene: toml::Table = text.parse().expect("scene is toml");
    let planning = &scene["planning"];
    let arms: Vec<SceneArm> = scene["arm"]
        .as_array()
        .expect("arms")
        .iter()
        .map(|a| {
            let robot = a["robot"].as_str().expect("robot");
            assert!(
                robot.ends_with("kuka_kr.dh.toml") || robot.ends_with("kuka_kr.urdf"),
                "this test models only the shipped KUKA, not {robot}"
            );
            SceneArm {
                name: a["name"].as_str().expect("name").to_string(),
                world_from_base: pose_mm_rpy(opt3(a, "base_xyz_mm"), opt3(a, "base_rpy_deg")),
                start_deg: joints6(&a["start_deg"], "start_deg"),
                goal_deg: joints6(&a["goal_deg"], "goal_deg"),
            }
        })
        .collect();
    assert!(!arms.is_empty(), "{scene_path}: no arm");
    Context {
        scene_path: scene_path.to_string(),
        scene_sha256: Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect(),
        scene_name: scene["name"].as_str().expect("name").to_string(),
        margin_m: num(&scene["safety_margin_mm"], "safety_margin_mm") * 1e-3,
        planning_joints: planning["joints"]
            .as_array()
            .expect("planning.joints")
            .iter()
            .map(|j| j.as_integer().expect("joint index") as usize)
            .collect(),
        resolution_rad: num(&planning["resolution_deg"], "resolution_deg").to_radians(),
        obstacles: scene_obstacles(&scene),
        arms,
        model: read_arm_model(),
        joints: read_joint_limits(),
    }
}

// ---------------------------------------------------------------------------------------------
// The checker.

/// One broken requirement. `tick` is the tick, or the earlier tick of a step; `at` the instant
/// (tick + fraction of the step) for the checks made between ticks, else the tick.
#[derive(Debug, Clone)]
pub(crate) struct Violation {
    kind: Kind,
    tick: usize,
    at: f64,
    detail: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Header,
    Ticks,
    Limits,
    Endpoints,
    Lattice,
    Step,
    Velocity,
    Singular,
    DetSign,
    Mutual,
    Obstacle,
    SelfPair,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?} at tick {}: {}", self.kind, self.tick, self.detail)
    }
}

/// The least distance of one kind of clearance and where it was found.
#[derive(Debug, Clone)]
struct Least {
    distance_m: f64,
    /// Tick plus the fraction of the step to the next tick.
    at: f64,
    a: String,
    b: String,
}

impl Default for Least {
    fn default() -> Self {
        Least {
            distance_m: f64::INFINITY,
            at: f64::NAN,
            a: String::new(),
            b: String::new(),
        }
    }
}

impl fmt::Display for Least {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:.2} mm at t = {:.1} ({} <-> {})",
            self.distance_m * 1e3,
            self.at,
            self.a,
            self.b
        )
    }
}

/// Minima at ticks (`[0]`) and between ticks (`[1]`).
#[derive(Debug, Default)]
pub(crate) struct Report {
    pub(crate) violations: Vec<Violation>,
    mutual: [Least; 2],
    obstacle: [Least; 2],
    self_pair: [Least; 2],
    min_abs_det: f64,
    min_sin5: f64,
    min_cos3: f64,
    max_step_rad: f64,
    max_velocity_ratio: f64,
    instants: usize,
    pair_distances: usize,
    max_path_length_error_m: f64,
}

impl Report {
    fn has(&self, kind: Kind, tick: usize) -> bool {
        self.violations
            .iter()
            .any(|v| v.kind == kind && v.tick == tick)
    }

    fn push(&mut self, kind: Kind, tick: usize, detail: String) {
        self.push_at(kind, tick, tick as f64, detail);
    }

    fn push_at(&mut self, kind: Kind, tick: usize, at: f64, detail: String) {
        self.violations.push(Violation {
            kind,
            tick,
            at,
            detail,
        });
    }

    pub(crate) fn summary(&self) -> String {
        let mut s = format!(
            "{} violation(s){}",
            self.violations.len(),
            if self.violations.is_empty() { "" } else { ":" }
        );
        for v in self.violations.iter().take(25) {
            s += &format!("\n  {v}");
        }
        if self.violations.len() > 25 {
            s += &format!("\n  ... {} more", self.violations.len() - 25);
        }
        s
    }
}

fn num_json(v: &Value, what: &str) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("{what}: not a number: {v}"))
}

fn str_json<'a>(v: &'a Value, what: &str) -> &'a str {
    v.as_str()
        .unwrap_or_else(|| panic!("{what}: not a string: {v}"))
}

fn usize_json(v: &Value, what: &str) -> usize {
    v.as_u64()
        .unwrap_or_else(|| panic!("{what}: not a count: {v}")) as usize
}

/// The `ticks × 6` joint table of one arm of the plan.
fn joint_table(arm: &Value, what: &str) -> Vec<[f64; 6]> {
    arm["joints_rad"]
        .as_array()
        .unwrap_or_else(|| panic!("{what}: joints_rad is not an array"))
        .iter()
        .enumerate()
        .map(|(t, row)| {
            let row = row
                .as_array()
                .unwrap_or_else(|| panic!("{what}: joints_rad[{t}] is not an array"));
            assert_eq!(row.len(), 6, "{what}: joints_rad[{t}] has 6 joints");
            std::array::from_fn(|j| num_json(&row[j], what))
        })
        .collect()
}

fn lerp6(a: &[f64; 6], b: &[f64; 6], s: f64) -> [f64; 6] {
    std::array::from_fn(|j| a[j] + (b[j] - a[j]) * s)
}

/// Lowest signed distance over `pairs` of the two volume lists.
fn least_pair<'a>(pairs: impl Iterator<Item = (&'a Vol, &'a Vol)>, n: &mut usize) -> Least {
    let mut best = Least::default();
    for (a, b) in pairs {
        *n += 1;
        let d = signed_distance(a, b);
        if d < best.distance_m {
            best = Least {
                distance_m: d,
                at: f64::NAN,
                a: a.name.clone(),
                b: b.name.clone(),
            };
        }
    }
    best
}

/// Every requirement on one plan document; panics only when the document lacks a field.
pub(crate) fn check_plan(label: &str, doc: &Value, algorithm: &str, ctx: &Context) -> Report {
    let mut r = Report {
        min_abs_det: f64::INFINITY,
        min_sin5: f64::INFINITY,
        min_cos3: f64::INFINITY,
        ..Report::default()
    };

    // Header.
    let format = str_json(&doc["format"], "format");
    if format != "workcell-plan/2" {
        r.push(Kind::Header, 0, format!("format {format:?}"));
    }
    let sha = str_json(&doc["scene"]["sha256"], "scene.sha256");
    if sha != ctx.scene_sha256 {
        r.push(
            Kind::Header,
            0,
            format!("scene.sha256 {sha}, the file's is {}", ctx.scene_sha256),
        );
    }
    for (key, want) in [
        ("name", ctx.scene_name.as_str()),
        ("path", ctx.scene_path.as_str()),
    ] {
        let got = str_json(&doc["scene"][key], key);
        if got != want {
            r.push(
                Kind::Header,
                0,
                format!("scene.{key} {got:?}, expected {want:?}"),
            );
        }
    }
    let alg = str_json(&doc["algorithm"], "algorithm");
    if alg != algorithm {
        r.push(
            Kind::Header,
            0,
            format!("algorithm {alg:?}, ran {algorithm:?}"),
        );
    }
    let margin = num_json(&doc["safety_margin_m"], "safety_margin_m");
    if (margin - ctx.margin_m).abs() > 1e-15 {
        r.push(
            Kind::Header,
            0,
            format!("safety_margin_m {margin}, the scene's is {}", ctx.margin_m),
        );
    }
    let interpolation = str_json(&doc["interpolation"], "interpolation");
    if !interpolation.starts_with("linear in joint space") {
        r.push(
            Kind::Header,
            0,
            format!("interpolation {interpolation:?}: this checker interpolates linearly"),
        );
    }
    let tick_s = num_json(&doc["tick_duration_s"], "tick_duration_s");

    // Arms and tick counts.
    let ticks = usize_json(&doc["ticks"], "ticks");
    let doc_arms = doc["arms"].as_array().expect("arms");
    assert_eq!(doc_arms.len(), ctx.arms.len(), "{label}: one entry per arm");
    let mut tables = Vec::new();
    let mut max_steps = 0;
    for (d, arm) in doc_arms.iter().zip(&ctx.arms) {
        let what = format!("{label}: arm {}", arm.name);
        assert_eq!(str_json(&d["name"], "name"), arm.name, "{what}: arm order");
        let names: Vec<&str> = d["joint_names"]
            .as_array()
            .expect("joint_names")
            .iter()
            .map(|n| str_json(n, "joint name"))
            .collect();
        let want: Vec<&str> = ctx.joints.iter().map(|j| j.name.as_str()).collect();
        if names != want {
            r.push(
                Kind::Header,
                0,
                format!("{}: joint_names {names:?}", arm.name),
            );
        }
        let pj: Vec<usize> = d["planning_joints"]
            .as_array()
            .expect("planning_joints")
            .iter()
            .map(|j| usize_json(j, "planning joint"))
            .collect();
        if pj != ctx.planning_joints {
            r.push(
                Kind::Header,
                0,
                format!("{}: planning_joints {pj:?}", arm.name),
            );
        }
        let res = num_json(&d["resolution_rad"], "resolution_rad");
        if (res - ctx.resolution_rad).abs() > 1e-15 {
            r.push(
                Kind::Header,
                0,
                format!("{}: resolution_rad {res}", arm.name),
            );
        }
        let table = joint_table(d, &what);
        if table.len() != ticks {
            r.push(
                Kind::Ticks,
                0,
                format!(
                    "{}: {} rows of joints_rad, ticks = {ticks}",
                    arm.name,
                    table.len()
                ),
            );
        }
        let steps = usize_json(&d["steps"], "steps");
        max_steps = max_steps.max(steps);
        // v2: the arm moves on exactly `steps` ticks (`moving_ticks`); every other tick repeats
        // its row, and the repeats before its last move are its `waits`, as recorded.
        let moving: Vec<usize> = (1..table.len())
            .filter(|&t| table[t] != table[t - 1])
            .collect();
        if moving.len() != steps || d["moving_ticks"].as_u64() != Some(steps as u64) {
            r.push(
                Kind::Ticks,
                0,
                format!(
                    "{}: moves on {} ticks, steps = {steps}, moving_ticks = {}",
                    arm.name,
                    moving.len(),
                    d["moving_ticks"]
                ),
            );
        }
        let last_move = moving.last().copied().unwrap_or(0);
        let mut waits: Vec<(usize, usize)> = Vec::new();
        for t in 1..=last_move {
            if table[t] == table[t - 1] {
                match waits.last_mut() {
                    Some((start, n)) if *start + *n == t - 1 => *n += 1,
                    _ => waits.push((t - 1, 1)),
                }
            }
        }
        let recorded: Vec<(usize, usize)> = d["waits"]
            .as_array()
            .map(|w| {
                w.iter()
                    .map(|x| {
                        (
                            usize_json(&x["tick"], "waits.tick"),
                            usize_json(&x["ticks"], "waits.ticks"),
                        )
                    })
                    .collect()
            })
            .unwrap_or_default();
        if recorded != waits {
            r.push(
                Kind::Ticks,
                0,
                format!("{}: waits {recorded:?}, the rows say {waits:?}", arm.name),
            );
        }
        // Path length: flange chords between ticks, by our FK (the planner stores TCPs as f32).
        let flange = |q: &[f64; 6]| origin(&fk(&arm.world_from_base, q).dh[6]);
        let length: f64 = table
            .windows(2)
            .map(|w| norm(sub(flange(&w[1]), flange(&w[0]))))
            .sum();
        let reported = num_json(&d["path_length_m"], "path_length_m");
        r.max_path_length_error_m = r.max_path_length_error_m.max((length - reported).abs());
        if (length - reported).abs() > 1e-4 {
            r.push(
                Kind::Header,
                0,
                format!(
                    "{}: path_length_m {reported}, flange chords sum to {length}",
                    arm.name
                ),
            );
        }
        tables.push(table);
    }
    // v2: arms may wait, so the clock is at least as long as the longest arm's moves, and the
    // makespan is the clock's length.
    let makespan = doc["makespan_ticks"].as_u64();
    if ticks < max_steps + 1 || makespan != Some(ticks as u64 - 1) {
        r.push(
            Kind::Ticks,
            0,
            format!(
                "ticks = {ticks}, makespan_ticks = {makespan:?}, the longest arm has {max_steps} steps"
            ),
        );
    }
    let ticks = tables.iter().map(Vec::len).min().unwrap_or(0);
    assert!(ticks >= 2, "{label}: a plan of {ticks} tick(s)");

    // Per arm: limits, endpoints, lattice, steps, velocities, singularities.
    let mut max_ratio: f64 = 0.0;
    for (arm, table) in ctx.arms.iter().zip(&tables) {
        for (t, q) in table.iter().enumerate() {
            for (j, lim) in ctx.joints.iter().enumerate() {
                if q[j] < lim.lower_rad - ANGLE_TOL || q[j] > lim.upper_rad + ANGLE_TOL {
                    r.push(
                        Kind::Limits,
                        t,
                        format!(
                            "{} {} = {:.6} deg outside [{}, {}]",
                            arm.name,
                            lim.name,
                            q[j].to_degrees(),
                            lim.lower_rad.to_degrees(),
                            lim.upper_rad.to_degrees()
                        ),
                    );
                }
            }
            for &pj in &ctx.planning_joints {
                let j = pj - 1;
                let k = (q[j] - ctx.joints[j].lower_rad) / ctx.resolution_rad;
                if (k - k.round()).abs() > 1e-6 {
                    r.push(
                        Kind::Lattice,
                        t,
                        format!(
                            "{} {} = {:.9} deg is off the lattice",
                            arm.name,
                            ctx.joints[j].name,
                            q[j].to_degrees()
                        ),
                    );
                }
            }
        }
        for (t, want_deg) in [(0, arm.start_deg), (table.len() - 1, arm.goal_deg)] {
            for j in 0..6 {
                let want = want_deg[j].to_radians();
                if (table[t][j] - want).abs() > ANGLE_TOL {
                    r.push(
                        Kind::Endpoints,
                        t,
                        format!(
                            "{} {} = {:.9} deg, the scene says {}",
                            arm.name,
                            ctx.joints[j].name,
                            table[t][j].to_degrees(),
                            want_deg[j]
                        ),
                    );
                }
            }
        }
        for (t, w) in table.windows(2).enumerate() {
            for (j, lim) in ctx.joints.iter().enumerate() {
                let dq = (w[1][j] - w[0][j]).abs();
                if ctx.planning_joints.contains(&(j + 1)) {
                    r.max_step_rad = r.max_step_rad.max(dq);
                    if dq > ctx.resolution_rad + ANGLE_TOL {
                        r.push(
                            Kind::Step,
                            t,
                            format!(
                                "{} {} moves {:.6} deg to tick {}",
                                arm.name,
                                lim.name,
                                dq.to_degrees(),
                                t + 1
                            ),
                        );
                    }
                }
                let ratio = dq / tick_s / lim.velocity_rad_s;
                max_ratio = max_ratio.max(ratio);
                if ratio > 1.0 + 1e-9 {
                    r.push(
                        Kind::Velocity,
                        t,
                        format!(
                            "{} {} at {:.3} deg/s, limit {}",
                            arm.name,
                            lim.name,
                            (dq / tick_s).to_degrees(),
                            lim.velocity_rad_s.to_degrees()
                        ),
                    );
                }
            }
        }
    }
    r.max_velocity_ratio = max_ratio;
    // The tick duration is the least that keeps every joint within its limit.
    if (max_ratio - 1.0).abs() > 1e-9 {
        r.push(
            Kind::Velocity,
            0,
            format!("tick_duration_s {tick_s} is not the least: the fastest joint runs at {max_ratio} of its limit"),
        );
    }

    // Every instant: ticks and the interior instants of each step.
    let mut det_sign = vec![0.0f64; ctx.arms.len()];
    for t in 0..ticks {
        let subs = if t + 1 < ticks { SUBSTEPS } else { 1 };
        for k in 0..subs {
            let s = k as f64 / SUBSTEPS as f64;
            let between = usize::from(k > 0);
            let at = t as f64 + s;
            let qs: Vec<[f64; 6]> = tables
                .iter()
                .map(|tab| {
                    if k == 0 {
                        tab[t]
                    } else {
                        lerp6(&tab[t], &tab[t + 1], s)
                    }
                })
                .collect();
            let vols: Vec<Vec<Vol>> = ctx
                .arms
                .iter()
                .zip(&qs)
                .map(|(arm, q)| posed(arm, &ctx.model, q))
                .collect();
            r.instants += 1;

            // Singularities of each arm.
            for (i, (arm, q)) in ctx.arms.iter().zip(&qs).enumerate() {
                let det = det6(jacobian_closed(&fk(&arm.world_from_base, q)));
                let (sin5, cos3) = (q[4].sin().abs(), q[2].cos().abs());
                r.min_abs_det = r.min_abs_det.min(det.abs());
                r.min_sin5 = r.min_sin5.min(sin5);
                r.min_cos3 = r.min_cos3.min(cos3);
                if det.abs() < MIN_ABS_DET || sin5 < MIN_FACTOR || cos3 < MIN_FACTOR {
                    r.push_at(
                        Kind::Singular,
                        t,
                        at,
                        format!(
                            "{} at t = {at:.1}: det J = {det:.3e}, |sin θ5| = {sin5:.3e}, |cos θ3| = {cos3:.3e}",
                            arm.name
                        ),
                    );
                }
                if det_sign[i] != 0.0 && det * det_sign[i] < 0.0 {
                    r.push_at(
                        Kind::DetSign,
                        t,
                        at,
                        format!(
                            "{}: det J changes sign to {det:.3e} at t = {at:.1}",
                            arm.name
                        ),
                    );
                }
                if det != 0.0 {
                    det_sign[i] = det.signum();
                }
            }

            // Clearances.
            let n = &mut r.pair_distances;
            let mut found: Vec<(Kind, Least)> = Vec::new();
            // Every pair of arms (the least over all of them is the mutual clearance).
            let mut mutual = Least::default();
            for (i, va) in vols.iter().enumerate() {
                for vb in &vols[i + 1..] {
                    let pair =
                        least_pair(va.iter().flat_map(|a| vb.iter().map(move |b| (a, b))), n);
                    if pair.distance_m < mutual.distance_m {
                        mutual = pair;
                    }
                }
            }
            if vols.len() > 1 {
                found.push((Kind::Mutual, mutual));
            }
            for v in &vols {
                let obstacle = least_pair(
                    v.iter()
                        .flat_map(|a| ctx.obstacles.iter().map(move |b| (a, b))),
                    n,
                );
                found.push((Kind::Obstacle, obstacle));
                let own = least_pair(ctx.model.self_pairs.iter().map(|&(i, j)| (&v[i], &v[j])), n);
                found.push((Kind::SelfPair, own));
            }
            for (kind, mut least) in found {
                least.at = at;
                if least.distance_m < ctx.margin_m {
                    r.push_at(
                        kind,
                        t,
                        at,
                        format!("{least} is below the {:.1} mm margin", ctx.margin_m * 1e3),
                    );
                }
                let slot = match kind {
                    Kind::Mutual => &mut r.mutual[between],
                    Kind::Obstacle => &mut r.obstacle[between],
                    _ => &mut r.self_pair[between],
                };
                if least.distance_m < slot.distance_m {
                    *slot = least;
                }
            }
        }
    }
    r
}

// ---------------------------------------------------------------------------------------------
// The tests.

/// The plan of `algorithm` on the shipped scene, from the real binary (run once per process).
fn plan(algorithm: &str) -> &'static Value {
    static PLANS: [OnceLock<Value>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    let i = ALGORITHMS
        .iter()
        .position(|a| *a == algorithm)
        .expect("known algorithm");
    PLANS[i].get_or_init(|| {
        let out = scratch_file("plan_independent", &format!("{algorithm}.json"), "");
        let out = out.display().to_string();
        let run = workcell(&["plan", "--quiet", "--algorithm", algorithm, "--out", &out]);
        assert_eq!(
            run.code, 0,
            "plan --algorithm {algorithm}: exit {}\nstdout:\n{}\nstderr:\n{}",
            run.code, run.stdout, run.stderr
        );
        let text = std::fs::read_to_string(&out).expect("plan file written");
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{out}: not one JSON document: {e}"))
    })
}

fn check_algorithm(algorithm: &str) {
    let ctx = context();
    let doc = plan(algorithm);
    let label = format!("plan --algorithm {algorithm}");
    let r = check_plan(&label, doc, algorithm, &ctx);
    eprintln!(
        "{label}: {} ticks, {} instants, {} pair distances\n  R1-R2:    at ticks {}; between ticks {}\n  obstacle: at ticks {}; between ticks {}\n  self:     at ticks {}; between ticks {}\n  min |det J| {:.4}, min |sin θ5| {:.4}, min |cos θ3| {:.4}; largest planning-joint step {:.6} deg; fastest joint at {:.12} of its limit; path length error {:.2e} m",
        usize_json(&doc["ticks"], "ticks"),
        r.instants,
        r.pair_distances,
        r.mutual[0],
        r.mutual[1],
        r.obstacle[0],
        r.obstacle[1],
        r.self_pair[0],
        r.self_pair[1],
        r.min_abs_det,
        r.min_sin5,
        r.min_cos3,
        r.max_step_rad.to_degrees(),
        r.max_velocity_ratio,
        r.max_path_length_error_m,
    );
    assert!(r.violations.is_empty(), "{label}: {}", r.summary());
    // The checker looked at what it claims to: two arms, every instant.
    let ticks = usize_json(&doc["ticks"], "ticks");
    assert_eq!(r.instants, (ticks - 1) * SUBSTEPS + 1);
    assert!(r.mutual[1].distance_m.is_finite() && r.self_pair[1].distance_m.is_finite());
}

#[test]
fn bfs_plan_passes_the_independent_checks() {
    check_algorithm("bfs");
}

#[test]
fn astar_plan_passes_the_independent_checks() {
    check_algorithm("astar");
}

#[test]
fn lpastar_plan_passes_the_independent_checks() {
    check_algorithm("lpastar");
}

/// Sets joint `j` of arm `arm` at tick `t` of a plan document.
fn set_joint(doc: &mut Value, arm: usize, t: usize, j: usize, q: f64) {
    doc["arms"][arm]["joints_rad"][t][j] = Value::from(q);
}

/// The checker is not vacuous: each corruption of a valid plan is reported, at its tick.
#[test]
fn corrupted_plans_are_caught() {
    let ctx = context();
    let valid = plan("bfs");
    let ticks = usize_json(&valid["ticks"], "ticks");
    let k = ticks / 2;
    let r1 = joint_table(&valid["arms"][0], "R1");
    let r2 = joint_table(&valid["arms"][1], "R2");
    let check = |doc: &Value| check_plan("corrupted", doc, "bfs", &ctx);

    // R1 at tick k turned towards R2's pose at tick k, into collision: on a grid over the arm
    // joints (within limits, elbow in [-210, -150] deg so not singular), the configuration
    // deepest into R2.
    let r2_vols = posed(&ctx.arms[1], &ctx.model, &r2[k]);
    let mut worst = (f64::INFINITY, r1[k]);
    let mut n = 0;
    for a1 in (-180..=150).step_by(5) {
        for a2 in [-55, -45, -35, -30] {
            for a3 in [-210, -190, -170, -150] {
                let mut q = r1[k];
                q[..3].copy_from_slice(&[a1, a2, a3].map(|x| f64::from(x).to_radians()));
                let mine = posed(&ctx.arms[0], &ctx.model, &q);
                let d = least_pair(
                    mine.iter()
                        .flat_map(|a| r2_vols.iter().map(move |b| (a, b))),
                    &mut n,
                )
                .distance_m;
                if d < worst.0 {
                    worst = (d, q);
                }
            }
        }
    }
    assert!(
        worst.0 < -0.05,
        "no colliding R1 configuration found: {}",
        worst.0
    );
    let mut doc = valid.clone();
    for j in 0..6 {
        set_joint(&mut doc, 0, k, j, worst.1[j]);
    }
    let r = check(&doc);
    assert!(
        r.has(Kind::Mutual, k),
        "collision at tick {k} missed: {}",
        r.summary()
    );
    // Both steps into and out of tick k are jumps now.
    assert!(
        r.has(Kind::Step, k - 1) && r.has(Kind::Step, k),
        "{}",
        r.summary()
    );
    assert!(
        r.mutual[0].distance_m < -0.05 && r.mutual[0].at == k as f64,
        "least mutual clearance {}",
        r.mutual[0]
    );
    eprintln!(
        "corrupted R1 at tick {k}: {:.1} mm deep; checker: {}",
        -worst.0 * 1e3,
        r.summary()
    );

    // A collision only between ticks: R1 swings a1 from `worst` - δ at tick k to `worst` + δ at
    // tick k + 1, both ends clear of R2 by the margin; half-way it is at `worst`, inside R2.
    let clear_of_r2 = |q: &[f64; 6], t: usize| {
        let mine = posed(&ctx.arms[0], &ctx.model, q);
        let theirs = posed(&ctx.arms[1], &ctx.model, &r2[t]);
        let mut n = 0;
        least_pair(
            mine.iter().flat_map(|a| theirs.iter().map(move |b| (a, b))),
            &mut n,
        )
        .distance_m
            >= ctx.margin_m
    };
    let (lo, hi) = (ctx.joints[0].lower_rad, ctx.joints[0].upper_rad);
    let swing = (1..=36)
        .map(|i| f64::from(5 * i).to_radians())
        .map(|delta| {
            let (mut qa, mut qb) = (worst.1, worst.1);
            qa[0] -= delta;
            qb[0] += delta;
            (qa, qb)
        })
        .find(|(qa, qb)| qa[0] >= lo && qb[0] <= hi && clear_of_r2(qa, k) && clear_of_r2(qb, k + 1))
        .expect("a swing of R1's a1 whose ends clear R2");
    let mut doc = valid.clone();
    for j in 0..6 {
        set_joint(&mut doc, 0, k, j, swing.0[j]);
        set_joint(&mut doc, 0, k + 1, j, swing.1[j]);
    }
    let r = check(&doc);
    // The jumps from tick k - 1 and to tick k + 2 pass near R2 as well; what matters is that
    // every tick is clear and the deep collision is found inside step k.
    let between = |v: &Violation| v.at.fract() != 0.0;
    assert!(
        r.violations
            .iter()
            .filter(|v| v.kind == Kind::Mutual)
            .all(between),
        "every tick is clear of R2: {}",
        r.summary()
    );
    assert!(r.has(Kind::Mutual, k), "{}", r.summary());
    assert!(
        r.mutual[0].distance_m >= ctx.margin_m
            && r.mutual[1].distance_m < -0.05
            && r.mutual[1].at > k as f64
            && r.mutual[1].at < (k + 1) as f64,
        "at ticks {}, between ticks {}",
        r.mutual[0],
        r.mutual[1]
    );
    eprintln!(
        "corrupted R1 swing of a1 by ±{:.0} deg across ticks {k}..{}: least at ticks {}, between ticks {}",
        (swing.1[0] - worst.1[0]).to_degrees(),
        k + 1,
        r.mutual[0],
        r.mutual[1]
    );

    // R2's wrist at θ5 = 0 at tick k: singular (and a jump in a5).
    let mut doc = valid.clone();
    set_joint(&mut doc, 1, k, 4, 0.0);
    let r = check(&doc);
    assert!(
        r.has(Kind::Singular, k),
        "wrist singularity missed: {}",
        r.summary()
    );
    assert!(r.has(Kind::Velocity, k), "a5 jump missed: {}", r.summary());

    // R1's a2 one step below its lower limit at the last tick: out of limits, off the goal.
    let mut doc = valid.clone();
    set_joint(&mut doc, 0, ticks - 1, 1, (-56.0f64).to_radians());
    let r = check(&doc);
    assert!(r.has(Kind::Limits, ticks - 1), "{}", r.summary());
    assert!(r.has(Kind::Endpoints, ticks - 1), "{}", r.summary());

    // Too short a tick: every joint over its speed at the fastest steps.
    let mut doc = valid.clone();
    doc["tick_duration_s"] = Value::from(num_json(&valid["tick_duration_s"], "t") * 0.9);
    let r = check(&doc);
    assert!(
        r.violations.iter().any(|v| v.kind == Kind::Velocity),
        "{}",
        r.summary()
    );

    // Another scene's hash.
    let mut doc = valid.clone();
    doc["scene"]["sha256"] = Value::from("0".repeat(64));
    let r = check(&doc);
    assert!(r.has(Kind::Header, 0), "{}", r.summary());

    // An arm dropped from the last tick: tick counts no longer agree.
    let mut doc = valid.clone();
    doc["arms"][1]["joints_rad"]
        .as_array_mut()
        .expect("rows")
        .pop();
    let r = check(&doc);
    assert!(r.has(Kind::Ticks, 0), "{}", r.summary());
}
