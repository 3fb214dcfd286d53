//! The binary's `inspect --json` and `check --json` documents against computations written here
//! from the paper alone: Table 1 as the literal DH matrix of section 3.1.2 in plain `f64` arrays,
//! link shapes read from `robots/kuka_kr.dh.toml` as plain TOML tables, and distances by
//! projection, dense sampling and golden-section search. No crate code is called, so a bug shared
//! by the loaders, the kinematics and the distance kernels cannot cancel itself out.

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use super::cli::{repo, scratch_file, workcell};

// ---------------------------------------------------------------------------------------------
// Table 1 and the paper's A_i.

/// Table 1 of the paper, in metres and degrees.
const A_M: [f64; 6] = [0.280, 0.615, 0.0, 0.0, 0.0, 0.0];
const ALPHA_DEG: [f64; 6] = [90.0, 0.0, 90.0, 90.0, 90.0, 0.0];
const D_M: [f64; 6] = [0.715, 0.0, 0.0, 0.540, 0.0, 0.0];
/// Joint ranges [low, high] (Table 1 prints joints 2 and 3 high to low).
const LIMITS_DEG: [(f64, f64); 6] = [
    (-180.0, 150.0),
    (-55.0, -30.0),
    (-210.0, -60.0),
    (-270.0, 90.0),
    (-300.0, 54.0),
    (-360.0, 310.0),
];

type V3 = [f64; 3];
type M4 = [[f64; 4]; 4];

const I4: M4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

fn mul(a: &M4, b: &M4) -> M4 {
    let mut m = [[0.0; 4]; 4];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = (0..4).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    m
}

/// `A_i = Rz(θ) Tz(d) Tx(a) Rx(α)`, entry by entry as printed in section 3.1.2.
fn paper_a(theta: f64, d: f64, a: f64, alpha: f64) -> M4 {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    [
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn rot_x(t: f64) -> M4 {
    let (s, c) = t.sin_cos();
    [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, c, -s, 0.0],
        [0.0, s, c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn rot_y(t: f64) -> M4 {
    let (s, c) = t.sin_cos();
    [
        [c, 0.0, s, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [-s, 0.0, c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn rot_z(t: f64) -> M4 {
    let (s, c) = t.sin_cos();
    [
        [c, -s, 0.0, 0.0],
        [s, c, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// `x_from_local` for a translation in mm and URDF roll-pitch-yaw in degrees:
/// `T(xyz) Rz(yaw) Ry(pitch) Rx(roll)`.
fn pose_mm_rpy(xyz_mm: V3, rpy_deg: V3) -> M4 {
    let mut m = mul(
        &rot_z(rpy_deg[2].to_radians()),
        &mul(
            &rot_y(rpy_deg[1].to_radians()),
            &rot_x(rpy_deg[0].to_radians()),
        ),
    );
    for k in 0..3 {
        m[k][3] = xyz_mm[k] * 1e-3;
    }
    m
}

fn apply(m: &M4, p: V3) -> V3 {
    std::array::from_fn(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3])
}

fn rotate(m: &M4, v: V3) -> V3 {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

fn origin(m: &M4) -> V3 {
    [m[0][3], m[1][3], m[2][3]]
}

fn z_axis(m: &M4) -> V3 {
    [m[0][2], m[1][2], m[2][2]]
}

/// DH frames 0..=6 (frame 0 = the base) and link-body frames 0..=6 (link 0 = the base, link i =
/// DH frame i-1 turned by Rz(θ_i), as the robot files define them), in the world.
struct Fk {
    dh: [M4; 7],
    link: [M4; 7],
}

fn fk(world_from_base: &M4, q_rad: &[f64; 6]) -> Fk {
    let mut dh = [*world_from_base; 7];
    let mut link = [*world_from_base; 7];
    for i in 0..6 {
        link[i + 1] = mul(&dh[i], &rot_z(q_rad[i]));
        dh[i + 1] = mul(
            &dh[i],
            &paper_a(q_rad[i], D_M[i], A_M[i], ALPHA_DEG[i].to_radians()),
        );
    }
    Fk { dh, link }
}

// ---------------------------------------------------------------------------------------------
// Small vector algebra, the Jacobian and a determinant by Gaussian elimination.

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

fn lerp(a: V3, b: V3, t: f64) -> V3 {
    add(a, scale(sub(b, a), t))
}

/// Jacobian at the flange origin from central differences of `fk` (rows 0..3) and the z axes of
/// DH frames 0..5 (rows 3..6).
fn jacobian_fd(world_from_base: &M4, q: &[f64; 6]) -> [[f64; 6]; 6] {
    const H: f64 = 1e-6;
    let frames = fk(world_from_base, q);
    let mut jac = [[0.0; 6]; 6];
    for i in 0..6 {
        let (mut qp, mut qm) = (*q, *q);
        qp[i] += H;
        qm[i] -= H;
        let dp = scale(
            sub(
                origin(&fk(world_from_base, &qp).dh[6]),
                origin(&fk(world_from_base, &qm).dh[6]),
            ),
            0.5 / H,
        );
        let z = z_axis(&frames.dh[i]);
        for r in 0..3 {
            jac[r][i] = dp[r];
            jac[r + 3][i] = z[r];
        }
    }
    jac
}

/// Jacobian at the flange origin from the frames: column i is `[z_{i-1} × (p_6 − p_{i-1}); z_{i-1}]`.
fn jacobian_closed(frames: &Fk) -> [[f64; 6]; 6] {
    let p6 = origin(&frames.dh[6]);
    let mut jac = [[0.0; 6]; 6];
    for (i, dh) in frames.dh[..6].iter().enumerate() {
        let z = z_axis(dh);
        let v = cross(z, sub(p6, origin(dh)));
        for r in 0..3 {
            jac[r][i] = v[r];
            jac[r + 3][i] = z[r];
        }
    }
    jac
}

/// Determinant by Gaussian elimination with partial pivoting.
fn det6(mut m: [[f64; 6]; 6]) -> f64 {
    let mut det = 1.0;
    for col in 0..6 {
        let pivot = (col..6)
            .max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))
            .expect("rows");
        if m[pivot][col] == 0.0 {
            return 0.0;
        }
        if pivot != col {
            m.swap(pivot, col);
            det = -det;
        }
        det *= m[col][col];
        for r in col + 1..6 {
            let pivot_row = m[col];
            let f = m[r][col] / pivot_row[col];
            for (x, p) in m[r][col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
        }
    }
    det
}

// ---------------------------------------------------------------------------------------------
// The link shapes of robots/kuka_kr.dh.toml, read as plain TOML.

#[derive(Debug, Clone)]
enum BodyShape {
    Point(V3),
    Line(V3, V3),
}

#[derive(Debug, Clone)]
struct Shape {
    name: String,
    link: usize,
    body: BodyShape,
    radius_m: f64,
}

struct ArmModel {
    shapes: Vec<Shape>,
    /// Shape-index pairs checked for self-collision: different, non-adjacent links that are not
    /// an allowed pair.
    self_pairs: Vec<(usize, usize)>,
}

fn num(v: &toml::Value, what: &str) -> f64 {
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .unwrap_or_else(|| panic!("{what}: not a number: {v:?}"))
}

fn vec3(v: &toml::Value, what: &str) -> V3 {
    let a = v
        .as_array()
        .unwrap_or_else(|| panic!("{what}: not an array"));
    assert_eq!(a.len(), 3, "{what}");
    std::array::from_fn(|k| num(&a[k], what))
}

fn mm3(p: V3) -> V3 {
    scale(p, 1e-3)
}

fn read_arm_model() -> ArmModel {
    let text = std::fs::read_to_string(repo("robots/kuka_kr.dh.toml")).expect("dh file");
    let table: toml::Table = text.parse().expect("dh file is toml");
    let mut links = vec![table["base_link"].as_str().expect("base_link").to_string()];
    for j in table["joint"].as_array().expect("joints") {
        links.push(j["link"].as_str().expect("joint link").to_string());
    }
    assert_eq!(links.len(), 7, "Table 1 has six rows");
    let link_index = |name: &str| {
        links
            .iter()
            .position(|l| l == name)
            .unwrap_or_else(|| panic!("unknown link {name}"))
    };
    let mut shapes = Vec::new();
    for s in table["shape"].as_array().expect("shapes") {
        let name = s["name"].as_str().expect("name").to_string();
        let body = match s["kind"].as_str().expect("kind") {
            "point" => BodyShape::Point(mm3(vec3(&s["center_mm"], &name))),
            "line" => BodyShape::Line(
                mm3(vec3(&s["from_mm"], &name)),
                mm3(vec3(&s["to_mm"], &name)),
            ),
            other => panic!(
                "shape {name}: kind {other} is not used by the shipped arm; extend this test"
            ),
        };
        shapes.push(Shape {
            link: link_index(s["link"].as_str().expect("link")),
            radius_m: num(&s["radius_mm"], &name) * 1e-3,
            name,
            body,
        });
    }
    let allowed: Vec<(usize, usize)> = table
        .get("allowed_pair")
        .and_then(|v| v.as_array())
        .map(|a| {
            a.iter()
                .map(|p| {
                    (
                        link_index(p["a"].as_str().expect("a")),
                        link_index(p["b"].as_str().expect("b")),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let mut self_pairs = Vec::new();
    for i in 0..shapes.len() {
        for j in i + 1..shapes.len() {
            let (li, lj) = (shapes[i].link, shapes[j].link);
            if li.abs_diff(lj) > 1 && !allowed.contains(&(li, lj)) && !allowed.contains(&(lj, li)) {
                self_pairs.push((i, j));
            }
        }
    }
    ArmModel { shapes, self_pairs }
}

// ---------------------------------------------------------------------------------------------
// Volumes in the world and their distances, written independently of `geometry`.

#[derive(Debug, Clone)]
enum Prim {
    Point(V3),
    Seg(V3, V3),
    /// Centre, unit in-plane axes (zero when that half extent is zero) and half extents.
    Rect {
        c: V3,
        u: V3,
        v: V3,
        h: [f64; 2],
    },
}

#[derive(Debug, Clone)]
struct Vol {
    name: String,
    prim: Prim,
    radius: f64,
}

fn rect_corners(c: V3, u: V3, v: V3, h: [f64; 2]) -> [V3; 4] {
    let (hu, hv) = (scale(u, h[0]), scale(v, h[1]));
    [
        add(add(c, hu), hv),
        add(sub(c, hu), hv),
        sub(sub(c, hu), hv),
        sub(add(c, hu), hv),
    ]
}

/// The point of `p` nearest to `x`: a segment by projection and clamping, a rectangle by
/// projection into its plane coordinates and clamping.
fn closest_point(p: &Prim, x: V3) -> V3 {
    match p {
        Prim::Point(c) => *c,
        Prim::Seg(a, b) => {
            let d = sub(*b, *a);
            let l2 = dot(d, d);
            let t = if l2 > 0.0 {
                (dot(sub(x, *a), d) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            lerp(*a, *b, t)
        }
        Prim::Rect { c, u, v, h } => {
            let r = sub(x, *c);
            let s = dot(r, *u).clamp(-h[0], h[0]);
            let t = dot(r, *v).clamp(-h[1], h[1]);
            add(add(*c, scale(*u, s)), scale(*v, t))
        }
    }
}

fn point_prim_distance(p: &Prim, x: V3) -> f64 {
    norm(sub(x, closest_point(p, x)))
}

/// Minimum of a convex function on [0, 1]: 200 samples, then golden-section search on the
/// bracket around the best sample.
fn min_convex(f: impl Fn(f64) -> f64) -> f64 {
    const N: usize = 200;
    let (mut k_best, mut f_best) = (0, f(0.0));
    for k in 1..=N {
        let v = f(k as f64 / N as f64);
        if v < f_best {
            (k_best, f_best) = (k, v);
        }
    }
    let mut lo = (k_best.saturating_sub(1)) as f64 / N as f64;
    let mut hi = ((k_best + 1).min(N)) as f64 / N as f64;
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..80 {
        if f1 <= f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    f_best.min(f1).min(f2).min(f(lo)).min(f(hi))
}

/// Distance between two cores. Along a segment, the distance to a convex set is convex, so
/// `min_convex` finds it; two rectangles that meet do so on an edge of one of them.
fn core_distance(a: &Prim, b: &Prim) -> f64 {
    match (a, b) {
        (Prim::Point(p), _) => point_prim_distance(b, *p),
        (_, Prim::Point(p)) => point_prim_distance(a, *p),
        (Prim::Seg(p0, p1), _) => min_convex(|t| point_prim_distance(b, lerp(*p0, *p1, t))),
        (_, Prim::Seg(..)) => core_distance(b, a),
        (Prim::Rect { c, u, v, h }, Prim::Rect { .. }) => {
            let edges = |c: V3, u: V3, v: V3, h: [f64; 2]| {
                let k = rect_corners(c, u, v, h);
                (0..4).map(move |i| Prim::Seg(k[i], k[(i + 1) % 4]))
            };
            let Prim::Rect {
                c: c2,
                u: u2,
                v: v2,
                h: h2,
            } = b
            else {
                unreachable!()
            };
            edges(*c, *u, *v, *h)
                .map(|e| core_distance(&e, b))
                .chain(edges(*c2, *u2, *v2, *h2).map(|e| core_distance(&e, a)))
                .fold(f64::INFINITY, f64::min)
        }
    }
}

fn signed_distance(a: &Vol, b: &Vol) -> f64 {
    core_distance(&a.prim, &b.prim) - a.radius - b.radius
}

// ---------------------------------------------------------------------------------------------
// Reading and checking the JSON documents.

fn f(v: &Value, what: &str) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("{what}: not a number: {v}"))
}

fn v3(v: &Value, what: &str) -> V3 {
    std::array::from_fn(|k| f(&v[k], what))
}

fn m4(v: &Value, what: &str) -> M4 {
    std::array::from_fn(|r| std::array::from_fn(|c| f(&v[r][c], what)))
}

fn s<'a>(v: &'a Value, what: &str) -> &'a str {
    v.as_str()
        .unwrap_or_else(|| panic!("{what}: not a string: {v}"))
}

fn arr<'a>(v: &'a Value, what: &str) -> &'a Vec<Value> {
    v.as_array()
        .unwrap_or_else(|| panic!("{what}: not an array: {v}"))
}

#[track_caller]
fn assert_close(label: &str, what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{label}: {what}: got {got:.15e}, expected {want:.15e} (diff {:.3e} > {tol:.0e})",
        got - want
    );
}

#[track_caller]
fn assert_close3(label: &str, what: &str, got: V3, want: V3, tol: f64) {
    let d = norm(sub(got, want));
    assert!(
        d <= tol,
        "{label}: {what}: got {got:?}, expected {want:?} (|diff| {d:.3e} > {tol:.0e})"
    );
}

#[track_caller]
fn assert_frame(label: &str, what: &str, got: &Value, want: &M4) {
    let m = m4(&got["matrix"], what);
    for r in 0..4 {
        for c in 0..4 {
            assert_close(
                label,
                &format!("{what} matrix[{r}][{c}]"),
                m[r][c],
                want[r][c],
                1e-9,
            );
        }
    }
    assert_close3(
        label,
        &format!("{what} translation_m"),
        v3(&got["translation_m"], what),
        origin(want),
        1e-9,
    );
}

/// A world-frame SSV of a JSON document as a `Vol`. Rectangles are rebuilt from their corners
/// (and the corners checked against `center_m`, `axes`, `half_extents_m`).
fn vol_from_json(j: &Value, label: &str) -> Vol {
    let name = s(&j["name"], "ssv name").to_string();
    let what = format!("ssv `{name}`");
    let pts: Vec<V3> = arr(&j["points_m"], &what)
        .iter()
        .map(|p| v3(p, &what))
        .collect();
    let prim = match s(&j["kind"], &what) {
        "point" => {
            assert_eq!(pts.len(), 1, "{label}: {what}");
            Prim::Point(pts[0])
        }
        "line" => {
            assert_eq!(pts.len(), 2, "{label}: {what}");
            Prim::Seg(pts[0], pts[1])
        }
        "rect" => {
            assert_eq!(pts.len(), 4, "{label}: {what}");
            let c = scale(add(add(pts[0], pts[1]), add(pts[2], pts[3])), 0.25);
            let half_u = scale(sub(pts[0], pts[1]), 0.5);
            let half_v = scale(sub(pts[0], pts[3]), 0.5);
            let h = [norm(half_u), norm(half_v)];
            let unit = |w: V3, n: f64| if n > 0.0 { scale(w, 1.0 / n) } else { [0.0; 3] };
            let (u, v) = (unit(half_u, h[0]), unit(half_v, h[1]));
            assert!(
                dot(u, v).abs() < 1e-9,
                "{label}: {what}: corners are not a rectangle"
            );
            assert_close3(
                label,
                &format!("{what} center_m"),
                v3(&j["center_m"], &what),
                c,
                1e-9,
            );
            for k in 0..2 {
                assert_close(
                    label,
                    &format!("{what} half_extents_m[{k}]"),
                    f(&j["half_extents_m"][k], &what),
                    h[k],
                    1e-9,
                );
            }
            if h[0] > 0.0 && h[1] > 0.0 {
                assert_close3(
                    label,
                    &format!("{what} axes[0]"),
                    v3(&j["axes"][0], &what),
                    u,
                    1e-9,
                );
                assert_close3(
                    label,
                    &format!("{what} axes[1]"),
                    v3(&j["axes"][1], &what),
                    v,
                    1e-9,
                );
            }
            Prim::Rect { c, u, v, h }
        }
        other => panic!("{label}: {what}: unknown kind {other}"),
    };
    Vol {
        name,
        prim,
        radius: f(&j["radius_m"], &what),
    }
}

/// The posed SSVs of a `pose` object against the shapes placed by `frames`.
fn check_posed_ssvs(label: &str, pose: &Value, model: &ArmModel, frames: &Fk) {
    let ssvs = arr(&pose["ssvs"], "pose.ssvs");
    assert_eq!(ssvs.len(), model.shapes.len(), "{label}: number of ssvs");
    for (j, shape) in ssvs.iter().zip(&model.shapes) {
        let got = vol_from_json(j, label);
        let what = format!("ssv `{}`", shape.name);
        assert_eq!(got.name, shape.name, "{label}: shape order");
        assert_close(
            label,
            &format!("{what} radius_m"),
            got.radius,
            shape.radius_m,
            1e-12,
        );
        let world_from_link = &frames.link[shape.link];
        match (&shape.body, &got.prim) {
            (BodyShape::Point(c), Prim::Point(g)) => {
                assert_close3(label, &what, *g, apply(world_from_link, *c), 1e-9);
            }
            (BodyShape::Line(a, b), Prim::Seg(ga, gb)) => {
                let (wa, wb) = (apply(world_from_link, *a), apply(world_from_link, *b));
                // The segment as a set: either end order.
                let fwd = norm(sub(*ga, wa)).max(norm(sub(*gb, wb)));
                let rev = norm(sub(*ga, wb)).max(norm(sub(*gb, wa)));
                assert!(
                    fwd.min(rev) <= 1e-9,
                    "{label}: {what}: got {ga:?}-{gb:?}, expected {wa:?}-{wb:?}"
                );
            }
            (want, got) => panic!("{label}: {what}: kind {got:?}, expected {want:?}"),
        }
    }
}

/// Frames, shapes, Jacobian and determinant of one `inspect --json` document.
fn check_inspect_doc(label: &str, doc: &Value, q_deg: &[f64; 6], model: &ArmModel) {
    let q: [f64; 6] = std::array::from_fn(|i| q_deg[i].to_radians());
    for (i, x) in arr(&doc["joints_rad"], "joints_rad").iter().enumerate() {
        assert_close(label, &format!("joints_rad[{i}]"), f(x, "q"), q[i], 1e-12);
    }
    let frames = fk(&I4, &q);
    let pose = &doc["pose"];
    let dh = arr(&pose["dh_frames"], "dh_frames");
    assert_eq!(dh.len(), 7, "{label}: dh_frames");
    for (i, frame) in dh.iter().enumerate() {
        assert_frame(label, &format!("dh_frames[{i}]"), frame, &frames.dh[i]);
    }
    let links = arr(&pose["link_frames"], "link_frames");
    assert_eq!(links.len(), 7, "{label}: link_frames");
    for (i, frame) in links.iter().enumerate() {
        assert_frame(label, &format!("link_frames[{i}]"), frame, &frames.link[i]);
    }
    assert_frame(label, "flange", &pose["flange"], &frames.dh[6]);
    check_posed_ssvs(label, pose, model, &frames);

    let jac: Vec<Vec<f64>> = arr(&doc["jacobian"], "jacobian")
        .iter()
        .map(|row| arr(row, "row").iter().map(|x| f(x, "jacobian")).collect())
        .collect();
    assert_eq!(jac.len(), 6, "{label}: jacobian rows");
    let fd = jacobian_fd(&I4, &q);
    let closed = jacobian_closed(&frames);
    for r in 0..6 {
        assert_eq!(jac[r].len(), 6, "{label}: jacobian row {r}");
        for c in 0..6 {
            let what = format!("jacobian[{r}][{c}]");
            assert_close(
                label,
                &format!("{what} vs finite differences"),
                jac[r][c],
                fd[r][c],
                1e-6,
            );
            assert_close(
                label,
                &format!("{what} vs closed form"),
                jac[r][c],
                closed[r][c],
                1e-9,
            );
        }
    }
    let sing = &doc["singularity"];
    assert!(sing.is_object(), "{label}: the KUKA has a spherical wrist");
    let det_fd = det6(fd);
    let det = det6(closed);
    assert_close(
        label,
        "det_j vs LU of the FD Jacobian",
        f(&sing["det_j"], "det"),
        det_fd,
        1e-6,
    );
    assert_close(
        label,
        "det_j vs LU of the closed-form Jacobian",
        f(&sing["det_j"], "det"),
        det,
        1e-9,
    );
    assert_close(
        label,
        "manipulability",
        f(&sing["manipulability"], "m"),
        det.abs(),
        1e-9,
    );
}

fn inspect_json(robot: &str, q_deg: &[f64; 6]) -> (Value, String) {
    let q: Vec<String> = q_deg.iter().map(|x| format!("{x}")).collect();
    let arg = format!("--joints-deg={}", q.join(","));
    let run = workcell(&["inspect", robot, &arg, "--json"]);
    assert_eq!(
        run.code, 0,
        "inspect {robot} {arg}: exit {}\n{}",
        run.code, run.stderr
    );
    let doc = serde_json::from_str(&run.stdout)
        .unwrap_or_else(|e| panic!("inspect {robot} {arg}: stdout is not one JSON document: {e}"));
    (doc, arg)
}

/// 200 seeded random configurations plus the limit corners and a wrist singularity, each through
/// both robot files: frames to 1e-9, Jacobian to 1e-6 of central differences of Table 1 and
/// det J to Gaussian elimination.
#[test]
fn inspect_json_matches_table_1_forward_kinematics_jacobian_and_det() {
    let model = read_arm_model();
    let seed = 0x1de9_0001_u64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut configs: Vec<[f64; 6]> = vec![
        std::array::from_fn(|i| LIMITS_DEG[i].0),
        std::array::from_fn(|i| LIMITS_DEG[i].1),
        [10.0, -40.0, -180.0, 20.0, 0.0, 30.0], // θ5 = 0: wrist singular, det J = 0
        [10.0, -40.0, -90.0, 20.0, -60.0, 30.0], // θ3 = -90°: elbow folded, det J = 0
    ];
    for _ in 0..200 {
        configs.push(std::array::from_fn(|i| {
            rng.random_range(LIMITS_DEG[i].0..=LIMITS_DEG[i].1)
        }));
    }
    let mut runs = 0;
    for (case, q_deg) in configs.iter().enumerate() {
        for robot in ["robots/kuka_kr.dh.toml", "robots/kuka_kr.urdf"] {
            let (doc, arg) = inspect_json(robot, q_deg);
            let label = format!("seed {seed:#x} case {case}: inspect {robot} {arg}");
            check_inspect_doc(&label, &doc, q_deg, &model);
            runs += 1;
        }
    }
    assert_eq!(runs, 2 * 204);
}

// ---------------------------------------------------------------------------------------------
// check --json

/// One arm of a scene file, read as plain TOML.
struct SceneArm {
    name: String,
    world_from_base: M4,
    start_deg: [f64; 6],
    goal_deg: [f64; 6],
}

fn opt3(t: &toml::Value, key: &str) -> V3 {
    t.get(key).map_or([0.0; 3], |v| vec3(v, key))
}

fn joints6(v: &toml::Value, what: &str) -> [f64; 6] {
    let a = v.as_array().unwrap_or_else(|| panic!("{what}"));
    assert_eq!(a.len(), 6, "{what}");
    std::array::from_fn(|k| num(&a[k], what))
}

/// The obstacle volumes a scene file describes, by our own reading of the scene format.
fn scene_obstacles(t: &toml::Table) -> Vec<Vol> {
    let list = |key: &str| {
        t.get(key)
            .and_then(|v| v.as_array())
            .cloned()
            .unwrap_or_default()
    };
    let name = |o: &toml::Value| o["name"].as_str().expect("name").to_string();
    let mut out = Vec::new();
    for o in list("sphere") {
        out.push(Vol {
            name: name(&o),
            prim: Prim::Point(mm3(vec3(&o["center_mm"], "center_mm"))),
            radius: num(&o["radius_mm"], "radius_mm") * 1e-3,
        });
    }
    for o in list("capsule") {
        out.push(Vol {
            name: name(&o),
            prim: Prim::Seg(mm3(vec3(&o["a_mm"], "a_mm")), mm3(vec3(&o["b_mm"], "b_mm"))),
            radius: num(&o["radius_mm"], "radius_mm") * 1e-3,
        });
    }
    for o in list("platform") {
        let m = pose_mm_rpy(vec3(&o["center_mm"], "center_mm"), opt3(&o, "rpy_deg"));
        let h = o["half_extents_mm"].as_array().expect("half_extents_mm");
        out.push(Vol {
            name: name(&o),
            prim: Prim::Rect {
                c: origin(&m),
                u: rotate(&m, [1.0, 0.0, 0.0]),
                v: rotate(&m, [0.0, 1.0, 0.0]),
                h: [num(&h[0], "h") * 1e-3, num(&h[1], "h") * 1e-3],
            },
            radius: num(&o["radius_mm"], "radius_mm") * 1e-3,
        });
    }
    for o in list("box") {
        // The rectangle over the two largest edges, swept by half the smallest.
        let m = pose_mm_rpy(vec3(&o["center_mm"], "center_mm"), opt3(&o, "rpy_deg"));
        let size = mm3(vec3(&o["size_mm"], "size_mm"));
        let mut order = [0, 1, 2];
        order.sort_by(|&a, &b| size[b].total_cmp(&size[a]));
        assert!(
            size[order[1]] != size[order[2]],
            "box {}: tied smaller edges make the enclosing rectangle ambiguous",
            name(&o)
        );
        let axis = |k: usize| {
            let mut e = [0.0; 3];
            e[k] = 1.0;
            rotate(&m, e)
        };
        out.push(Vol {
            name: name(&o),
            prim: Prim::Rect {
                c: origin(&m),
                u: axis(order[0]),
                v: axis(order[1]),
                h: [size[order[0]] / 2.0, size[order[1]] / 2.0],
            },
            radius: size[order[2]] / 2.0,
        });
    }
    out
}

/// The same volume: equal radius and equal point sets (segment ends and rectangle corners in
/// any order).
fn assert_same_vol(label: &str, got: &Vol, want: &Vol) {
    let what = format!("obstacle `{}`", want.name);
    assert_close(
        label,
        &format!("{what} radius"),
        got.radius,
        want.radius,
        1e-12,
    );
    let points = |p: &Prim| -> Vec<V3> {
        match p {
            Prim::Point(c) => vec![*c],
            Prim::Seg(a, b) => vec![*a, *b],
            Prim::Rect { c, u, v, h } => rect_corners(*c, *u, *v, *h).to_vec(),
        }
    };
    let (g, w) = (points(&got.prim), points(&want.prim));
    assert_eq!(g.len(), w.len(), "{label}: {what}: kind");
    for p in &w {
        assert!(
            g.iter().any(|x| norm(sub(*x, *p)) <= 1e-9),
            "{label}: {what}: expected point {p:?} not among {g:?}"
        );
    }
}

/// Counts what `check_check_doc` verified, for the final sanity assertion.
#[derive(Debug, Default)]
struct Tally {
    endpoints: usize,
    clearances: usize,
    pair_distances: usize,
    /// Reported clearances below zero (volumes overlap) and those whose cores meet.
    overlaps: usize,
    cores_meet: usize,
    /// Largest |reported - recomputed| distance (m).
    max_error_m: f64,
}

impl Tally {
    fn add(&mut self, t: &Tally) {
        self.endpoints += t.endpoints;
        self.clearances += t.clearances;
        self.pair_distances += t.pair_distances;
        self.overlaps += t.overlaps;
        self.cores_meet += t.cores_meet;
        self.max_error_m = self.max_error_m.max(t.max_error_m);
    }
}

/// One reported clearance: the distance is the minimum over `pairs`, the named pair attains it,
/// the witnesses lie on the two surfaces and, when apart, span the distance.
fn check_clearance(
    label: &str,
    c: &Value,
    pairs: &[(&Vol, &Vol, String, String)],
    tally: &mut Tally,
) -> f64 {
    let (a, b) = (s(&c["a"], "a"), s(&c["b"], "b"));
    let label = format!("{label}: clearance {a} <-> {b}");
    let reported = f(&c["distance_m"], "distance_m");
    let dists: Vec<f64> = pairs
        .iter()
        .map(|(x, y, ..)| signed_distance(x, y))
        .collect();
    tally.pair_distances += dists.len();
    tally.clearances += 1;
    let min = dists.iter().copied().fold(f64::INFINITY, f64::min);
    tally.max_error_m = tally.max_error_m.max((reported - min).abs());
    tally.overlaps += usize::from(reported < 0.0);
    assert_close(
        &label,
        "distance_m vs the minimum over all pairs",
        reported,
        min,
        1e-7,
    );
    let k = pairs
        .iter()
        .position(|(_, _, na, nb)| na == a && nb == b)
        .unwrap_or_else(|| panic!("{label}: the named pair is not one of the candidate pairs"));
    assert_close(
        &label,
        "the named pair's own distance vs the minimum",
        dists[k],
        min,
        1e-7,
    );
    let (va, vb) = (pairs[k].0, pairs[k].1);
    let wa = v3(&c["witness_a_m"], "witness_a_m");
    let wb = v3(&c["witness_b_m"], "witness_b_m");
    let core = core_distance(&va.prim, &vb.prim);
    if core > 1e-9 {
        let on_a = point_prim_distance(&va.prim, wa);
        let on_b = point_prim_distance(&vb.prim, wb);
        assert_close(
            &label,
            "witness_a on the surface of a",
            on_a,
            va.radius,
            1e-7,
        );
        assert_close(
            &label,
            "witness_b on the surface of b",
            on_b,
            vb.radius,
            1e-7,
        );
        if reported > 0.0 {
            assert_close(
                &label,
                "|witness_a - witness_b|",
                norm(sub(wa, wb)),
                reported,
                1e-7,
            );
            let a_to_b = point_prim_distance(&vb.prim, wa) - vb.radius;
            let b_to_a = point_prim_distance(&va.prim, wb) - va.radius;
            assert_close(&label, "witness_a's distance to b", a_to_b, reported, 1e-7);
            assert_close(&label, "witness_b's distance to a", b_to_a, reported, 1e-7);
        }
    } else {
        // Cores meet: both witnesses are the common core point.
        tally.cores_meet += 1;
        for (w, n) in [(wa, "witness_a"), (wb, "witness_b")] {
            assert!(
                point_prim_distance(&va.prim, w) <= 1e-7
                    && point_prim_distance(&vb.prim, w) <= 1e-7,
                "{label}: {n} {w:?} is not on both cores"
            );
        }
    }
    reported
}

/// Everything numeric in one `check --json` document against the scene file `scene_text`.
fn check_check_doc(label: &str, doc: &Value, scene_text: &str, model: &ArmModel) -> Tally {
    let scene: toml::Table = scene_text.parse().expect("scene is toml");
    let margin = num(&scene["safety_margin_mm"], "safety_margin_mm") * 1e-3;
    assert_close(
        label,
        "safety_margin_m",
        f(&doc["scene"]["safety_margin_m"], "m"),
        margin,
        1e-15,
    );
    let arms: Vec<SceneArm> = scene["arm"]
        .as_array()
        .expect("arms")
        .iter()
        .map(|a| {
            let robot = a["robot"].as_str().expect("robot");
            assert!(
                robot.ends_with("kuka_kr.dh.toml") || robot.ends_with("kuka_kr.urdf"),
                "{label}: this test models only the shipped KUKA, not {robot}"
            );
            SceneArm {
                name: a["name"].as_str().expect("name").to_string(),
                world_from_base: pose_mm_rpy(opt3(a, "base_xyz_mm"), opt3(a, "base_rpy_deg")),
                start_deg: joints6(&a["start_deg"], "start_deg"),
                goal_deg: joints6(&a["goal_deg"], "goal_deg"),
            }
        })
        .collect();
    let doc_arms = arr(&doc["arms"], "arms");
    assert_eq!(doc_arms.len(), arms.len(), "{label}: arms");
    for (d, a) in doc_arms.iter().zip(&arms) {
        assert_eq!(s(&d["name"], "name"), a.name, "{label}: arm order");
        assert_frame(
            label,
            &format!("arm {} world_from_base", a.name),
            &d["world_from_base"],
            &a.world_from_base,
        );
    }

    let obstacles: Vec<Vol> = arr(&doc["obstacles"], "obstacles")
        .iter()
        .map(|o| vol_from_json(&o["ssv"], label))
        .collect();
    let from_file = scene_obstacles(&scene);
    assert_eq!(obstacles.len(), from_file.len(), "{label}: obstacles");
    for (g, w) in obstacles.iter().zip(&from_file) {
        assert_eq!(g.name, w.name, "{label}: obstacle order");
        assert_same_vol(label, g, w);
    }

    let endpoints = arr(&doc["endpoints"], "endpoints");
    assert_eq!(endpoints.len(), 2 * arms.len(), "{label}: endpoints");
    // World volumes of each (arm, endpoint), read from the document.
    let mut posed: BTreeMap<(String, String), Vec<Vol>> = BTreeMap::new();
    for e in endpoints {
        let vols = arr(&e["pose"]["ssvs"], "ssvs")
            .iter()
            .map(|j| vol_from_json(j, label))
            .collect();
        posed.insert(
            (
                s(&e["arm"], "arm").to_string(),
                s(&e["endpoint"], "endpoint").to_string(),
            ),
            vols,
        );
    }

    let mut tally = Tally::default();
    let mut below_margin = false;
    let mut singular = false;
    for e in endpoints {
        let (arm_name, endpoint) = (s(&e["arm"], "arm"), s(&e["endpoint"], "endpoint"));
        let label = format!("{label}: {arm_name} at {endpoint}");
        let (ai, arm) = arms
            .iter()
            .enumerate()
            .find(|(_, a)| a.name == arm_name)
            .unwrap_or_else(|| panic!("{label}: unknown arm"));
        let q_deg = match endpoint {
            "start" => arm.start_deg,
            "goal" => arm.goal_deg,
            other => panic!("{label}: endpoint {other}"),
        };
        let q: [f64; 6] = std::array::from_fn(|i| q_deg[i].to_radians());
        for (i, x) in arr(&e["joints_rad"], "joints_rad").iter().enumerate() {
            assert_close(&label, &format!("joints_rad[{i}]"), f(x, "q"), q[i], 1e-12);
        }
        let frames = fk(&arm.world_from_base, &q);
        for (i, frame) in arr(&e["pose"]["dh_frames"], "dh").iter().enumerate() {
            assert_frame(&label, &format!("dh_frames[{i}]"), frame, &frames.dh[i]);
        }
        check_posed_ssvs(&label, &e["pose"], model, &frames);
        let me = &posed[&(arm_name.to_string(), endpoint.to_string())];
        let me_named = |v: &Vol| format!("{arm_name}/{}", v.name);

        let oc = arr(&e["obstacle_clearances"], "obstacle_clearances");
        assert_eq!(
            oc.len(),
            obstacles.len(),
            "{label}: one clearance per obstacle"
        );
        for (c, o) in oc.iter().zip(&obstacles) {
            assert_eq!(s(&c["b"], "b"), o.name, "{label}: obstacle order");
            let pairs: Vec<_> = me
                .iter()
                .map(|v| (v, o, me_named(v), o.name.clone()))
                .collect();
            below_margin |= check_clearance(&label, c, &pairs, &mut tally) < margin;
        }

        let ac = arr(&e["arm_clearances"], "arm_clearances");
        let others: Vec<&SceneArm> = arms
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != ai)
            .map(|(_, a)| a)
            .collect();
        assert_eq!(
            ac.len(),
            others.len(),
            "{label}: one clearance per other arm"
        );
        for (c, other) in ac.iter().zip(&others) {
            let theirs = &posed[&(other.name.clone(), endpoint.to_string())];
            let mut pairs = Vec::new();
            for v in me {
                for w in theirs {
                    pairs.push((v, w, me_named(v), format!("{}/{}", other.name, w.name)));
                }
            }
            below_margin |= check_clearance(&label, c, &pairs, &mut tally) < margin;
        }

        let pairs: Vec<_> = model
            .self_pairs
            .iter()
            .map(|&(i, j)| (&me[i], &me[j], me_named(&me[i]), me_named(&me[j])))
            .collect();
        let sc = &e["self_clearance"];
        assert!(sc.is_object(), "{label}: the KUKA has self-collision pairs");
        below_margin |= check_clearance(&label, sc, &pairs, &mut tally) < margin;

        let sing = &e["singularity"];
        let det = det6(jacobian_closed(&frames));
        assert_close(&label, "det_j vs LU", f(&sing["det_j"], "det"), det, 1e-9);
        assert_close(
            &label,
            "manipulability",
            f(&sing["manipulability"], "m"),
            det.abs(),
            1e-9,
        );
        singular |= !sing["kind"].is_null();
        tally.endpoints += 1;
    }
    let usable = doc["usable"].as_bool().expect("usable");
    let problems = arr(&doc["problems"], "problems");
    assert_eq!(usable, problems.is_empty(), "{label}: usable vs problems");
    if below_margin {
        assert!(
            !usable,
            "{label}: a clearance is below the margin but the scene is usable"
        );
    }
    if !usable {
        assert!(
            below_margin || singular,
            "{label}: unusable without a reason: {problems:?}"
        );
    }
    tally
}

fn check_json(scene: &str) -> (Value, bool) {
    let run = workcell(&["check", scene, "--json"]);
    assert!(
        run.code == 0 || run.code == 1,
        "check {scene}: exit {}\n{}",
        run.code,
        run.stderr
    );
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
    let doc: Value = serde_json::from_str(&run.stdout).unwrap_or_else(|e| {
        panic!(
            "check {scene} --json (exit {}): stdout is not one JSON document: {e}\nstderr:\n{}",
            run.code, run.stderr
        )
    });
    let usable = doc["usable"].as_bool().expect("usable");
    assert_eq!(run.code == 0, usable, "check {scene}: exit code vs usable");
    (doc, usable)
}

#[test]
fn check_json_of_the_paper_workcell_matches_independent_fk_and_distances() {
    let model = read_arm_model();
    let path = "scenes/paper_workcell.toml";
    let text = std::fs::read_to_string(repo(path)).expect("scene");
    let (doc, usable) = check_json(path);
    assert!(usable, "the shipped scene is usable");
    let t = check_check_doc(path, &doc, &text, &model);
    assert_eq!(t.endpoints, 4);
    // Per endpoint: 3 obstacles + 1 other arm + self.
    assert_eq!(t.clearances, 4 * 5);
    eprintln!(
        "paper workcell: largest distance error {:.2e} m",
        t.max_error_m
    );
}

/// A scene with two KUKA arms (the DH file and the URDF) on randomly placed and tilted bases and
/// random spheres and boxes; start and goal on the lattice, elbow a3 in [-210, -150] deg and
/// a5 in [-170, -100] deg.
fn random_scene(rng: &mut ChaCha8Rng) -> String {
    let mut r = |lo: f64, hi: f64| (rng.random_range(lo..=hi) * 1e3).round() / 1e3;
    let mut text = String::from("name = \"random\"\nsafety_margin_mm = 20.0\n");
    let robots = [repo("robots/kuka_kr.dh.toml"), repo("robots/kuka_kr.urdf")];
    for (i, robot) in robots.iter().enumerate() {
        let (x, yaw) = if i == 0 { (0.0, 0.0) } else { (2000.0, 180.0) };
        let xyz = [r(x - 200.0, x + 200.0), r(-200.0, 200.0), r(0.0, 100.0)];
        let rpy = [r(-10.0, 10.0), r(-10.0, 10.0), r(yaw - 40.0, yaw + 40.0)];
        let mut endpoint = || {
            // Planning joints a1..a3 on the 1° lattice from the lower limits (all integers).
            let q = [
                r(-180.0, 150.0).round(),
                r(-55.0, -30.0).round(),
                r(-210.0, -150.0).round(),
                r(-270.0, 90.0),
                r(-170.0, -100.0),
                r(-360.0, 310.0),
            ];
            format!("{q:?}")
        };
        let (start, goal) = (endpoint(), endpoint());
        text += &format!(
            "\n[[arm]]\nname = \"R{}\"\nrobot = \"{}\"\nbase_xyz_mm = {xyz:?}\nbase_rpy_deg = {rpy:?}\nstart_deg = {start}\ngoal_deg = {goal}\n",
            i + 1,
            robot.display()
        );
    }
    let spheres = r(1.0, 3.0).round() as usize;
    for k in 0..spheres {
        let c = [r(200.0, 1800.0), r(-900.0, 900.0), r(0.0, 1500.0)];
        text += &format!(
            "\n[[sphere]]\nname = \"ball{k}\"\ncenter_mm = {c:?}\nradius_mm = {}\n",
            r(50.0, 200.0)
        );
    }
    let boxes = r(1.0, 2.0).round() as usize;
    for k in 0..boxes {
        let c = [r(200.0, 1800.0), r(-900.0, 900.0), r(0.0, 1500.0)];
        let rpy = [r(-180.0, 180.0), r(-90.0, 90.0), r(-180.0, 180.0)];
        let size = [r(100.0, 600.0), r(100.0, 600.0), r(100.0, 600.0)];
        text += &format!(
            "\n[[box]]\nname = \"block{k}\"\ncenter_mm = {c:?}\nrpy_deg = {rpy:?}\nsize_mm = {size:?}\n"
        );
    }
    text
}

/// Random variants, usable or not: `check --json` prints its document either way (exit 1 when
/// unusable) and every number in it must hold.
#[test]
fn check_json_of_random_scenes_matches_independent_fk_and_distances() {
    let model = read_arm_model();
    let seed = 0x1de9_0002_u64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut usable_count, mut unusable_count) = (0, 0);
    let mut total = Tally::default();
    for case in 0..40 {
        let text = random_scene(&mut rng);
        let path = scratch_file("independent_random", &format!("scene{case}.toml"), &text);
        let p = path.display().to_string();
        let (doc, usable) = check_json(&p);
        if usable {
            usable_count += 1;
        } else {
            unusable_count += 1;
        }
        let label = format!("seed {seed:#x} case {case} ({p})");
        let t = check_check_doc(&label, &doc, &text, &model);
        total.add(&t);
    }
    eprintln!(
        "random scenes: {usable_count} usable, {unusable_count} unusable; {} endpoints, {} clearances ({} overlapping, {} with meeting cores), {} pair distances recomputed; largest error {:.2e} m",
        total.endpoints,
        total.clearances,
        total.overlaps,
        total.cores_meet,
        total.pair_distances,
        total.max_error_m
    );
    assert_eq!(total.endpoints, 40 * 4);
    assert!(
        unusable_count > 0 && usable_count > 0,
        "the variants should cover both outcomes"
    );
}
