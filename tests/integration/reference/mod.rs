//! Independent reference code shared by the tests that check the binary's documents: Table 1 as
//! the literal DH matrix of section 3.1.2 in plain `f64` arrays, link shapes read from
//! `robots/kuka_kr.dh.toml` as plain TOML tables, scene files read as plain TOML, and distances
//! by projection, dense sampling and golden-section search. No crate code is used, so a bug
//! shared by the loaders, the kinematics and the distance kernels cannot cancel itself out.

use super::cli::repo;

// ---------------------------------------------------------------------------------------------
// Table 1 and the paper's A_i.

/// Table 1 of the paper, in metres and degrees.
pub const A_M: [f64; 6] = [0.280, 0.615, 0.0, 0.0, 0.0, 0.0];
pub const ALPHA_DEG: [f64; 6] = [90.0, 0.0, 90.0, 90.0, 90.0, 0.0];
pub const D_M: [f64; 6] = [0.715, 0.0, 0.0, 0.540, 0.0, 0.0];
/// Joint ranges [low, high] (Table 1 prints joints 2 and 3 high to low).
pub const LIMITS_DEG: [(f64, f64); 6] = [
    (-180.0, 150.0),
    (-55.0, -30.0),
    (-210.0, -60.0),
    (-270.0, 90.0),
    (-300.0, 54.0),
    (-360.0, 310.0),
];

pub type V3 = [f64; 3];
pub type M4 = [[f64; 4]; 4];

pub const I4: M4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

pub fn mul(a: &M4, b: &M4) -> M4 {
    let mut m = [[0.0; 4]; 4];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = (0..4).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    m
}

/// `A_i = Rz(θ) Tz(d) Tx(a) Rx(α)`, entry by entry as printed in section 3.1.2.
pub fn paper_a(theta: f64, d: f64, a: f64, alpha: f64) -> M4 {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    [
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

pub fn rot_x(t: f64) -> M4 {
    let (s, c) = t.sin_cos();
    [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, c, -s, 0.0],
        [0.0, s, c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

pub fn rot_y(t: f64) -> M4 {
    let (s, c) = t.sin_cos();
    [
        [c, 0.0, s, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [-s, 0.0, c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

pub fn rot_z(t: f64) -> M4 {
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
pub fn pose_mm_rpy(xyz_mm: V3, rpy_deg: V3) -> M4 {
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

pub fn apply(m: &M4, p: V3) -> V3 {
    std::array::from_fn(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3])
}

pub fn rotate(m: &M4, v: V3) -> V3 {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

pub fn origin(m: &M4) -> V3 {
    [m[0][3], m[1][3], m[2][3]]
}

pub fn z_axis(m: &M4) -> V3 {
    [m[0][2], m[1][2], m[2][2]]
}

/// DH frames 0..=6 (frame 0 = the base) and link-body frames 0..=6 (link 0 = the base, link i =
/// DH frame i-1 turned by `Rz(θ_i)`, as the robot files define them), in the world.
pub struct Fk {
    pub dh: [M4; 7],
    pub link: [M4; 7],
}

pub fn fk(world_from_base: &M4, q_rad: &[f64; 6]) -> Fk {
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

pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

pub fn lerp(a: V3, b: V3, t: f64) -> V3 {
    add(a, scale(sub(b, a), t))
}

/// Jacobian at the flange origin from central differences of `fk` (rows 0..3) and the z axes of
/// DH frames 0..5 (rows 3..6).
pub fn jacobian_fd(world_from_base: &M4, q: &[f64; 6]) -> [[f64; 6]; 6] {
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
pub fn jacobian_closed(frames: &Fk) -> [[f64; 6]; 6] {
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
pub fn det6(mut m: [[f64; 6]; 6]) -> f64 {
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
pub enum BodyShape {
    Point(V3),
    Line(V3, V3),
}

#[derive(Debug, Clone)]
pub struct Shape {
    pub name: String,
    pub link: usize,
    pub body: BodyShape,
    pub radius_m: f64,
}

pub struct ArmModel {
    pub shapes: Vec<Shape>,
    /// Shape-index pairs checked for self-collision: different, non-adjacent links that are not
    /// an allowed pair.
    pub self_pairs: Vec<(usize, usize)>,
}

pub fn num(v: &toml::Value, what: &str) -> f64 {
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .unwrap_or_else(|| panic!("{what}: not a number: {v:?}"))
}

pub fn vec3(v: &toml::Value, what: &str) -> V3 {
    let a = v
        .as_array()
        .unwrap_or_else(|| panic!("{what}: not an array"));
    assert_eq!(a.len(), 3, "{what}");
    std::array::from_fn(|k| num(&a[k], what))
}

pub fn mm3(p: V3) -> V3 {
    scale(p, 1e-3)
}

pub fn read_arm_model() -> ArmModel {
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
pub enum Prim {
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
pub struct Vol {
    pub name: String,
    pub prim: Prim,
    pub radius: f64,
}

pub fn rect_corners(c: V3, u: V3, v: V3, h: [f64; 2]) -> [V3; 4] {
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
pub fn closest_point(p: &Prim, x: V3) -> V3 {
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

pub fn point_prim_distance(p: &Prim, x: V3) -> f64 {
    norm(sub(x, closest_point(p, x)))
}

/// Minimum of a convex function on [0, 1]: 200 samples, then golden-section search on the
/// bracket around the best sample.
pub fn min_convex(f: impl Fn(f64) -> f64) -> f64 {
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
pub fn core_distance(a: &Prim, b: &Prim) -> f64 {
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

pub fn signed_distance(a: &Vol, b: &Vol) -> f64 {
    core_distance(&a.prim, &b.prim) - a.radius - b.radius
}

/// World volumes of one arm at `q`, named `ARM/shape`.
pub fn posed(arm: &SceneArm, model: &ArmModel, q: &[f64; 6]) -> Vec<Vol> {
    let frames = fk(&arm.world_from_base, q);
    model
        .shapes
        .iter()
        .map(|s| {
            let m = &frames.link[s.link];
            Vol {
                name: format!("{}/{}", arm.name, s.name),
                prim: match &s.body {
                    BodyShape::Point(c) => Prim::Point(apply(m, *c)),
                    BodyShape::Line(a, b) => Prim::Seg(apply(m, *a), apply(m, *b)),
                },
                radius: s.radius_m,
            }
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// check --json

/// One arm of a scene file, read as plain TOML.
pub struct SceneArm {
    pub name: String,
    pub world_from_base: M4,
    pub start_deg: [f64; 6],
    pub goal_deg: [f64; 6],
}

pub fn opt3(t: &toml::Value, key: &str) -> V3 {
    t.get(key).map_or([0.0; 3], |v| vec3(v, key))
}

pub fn joints6(v: &toml::Value, what: &str) -> [f64; 6] {
    let a = v.as_array().unwrap_or_else(|| panic!("{what}"));
    assert_eq!(a.len(), 6, "{what}");
    std::array::from_fn(|k| num(&a[k], what))
}

/// The obstacle volumes a scene file describes, by our own reading of the scene format.
pub fn scene_obstacles(t: &toml::Table) -> Vec<Vol> {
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
