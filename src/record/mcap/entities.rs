//! The Foxglove scene of a trace: link and obstacle SSVs as `foxglove.SceneEntity` primitives
//! (a capsule is a cylinder and two spheres; a rectangle SSV is a rounded slab: the core box,
//! a cylinder along each edge and a sphere at each corner, which is exactly the swept volume),
//! the nearest-pair and contact markers, and a C-space's TCP cloud. Pure conversions; what is
//! drawn when is `super`.

use std::collections::BTreeSet;

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, Duration, LinePrimitive, PackedElementField,
    PointCloud, Pose, Quaternion, SceneEntity, SpherePrimitive, TextPrimitive, Timestamp, Vector3,
    line_primitive, packed_element_field,
};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3 as V3};

use crate::cspace::CSpace;
use crate::geometry::Ssv;
use crate::sim::Clearance;

/// One colour per arm, distinct for up to 8 arms (Okabe–Ito-like, no red: red marks the
/// nearest pair and contacts); more arms repeat it.
const ARM_COLORS: [(f64, f64, f64); 8] = [
    (0.90, 0.62, 0.00),
    (0.34, 0.71, 0.91),
    (0.00, 0.62, 0.45),
    (0.94, 0.89, 0.26),
    (0.00, 0.45, 0.70),
    (0.80, 0.47, 0.65),
    (0.55, 0.34, 0.16),
    (0.60, 0.90, 0.30),
];

/// The colour of arm `i`, slightly transparent.
pub fn arm_color(i: usize) -> Color {
    let (r, g, b) = ARM_COLORS[i % ARM_COLORS.len()];
    Color { r, g, b, a: 0.85 }
}

/// Obstacles: grey-blue.
pub fn obstacle_color() -> Color {
    Color {
        r: 0.45,
        g: 0.55,
        b: 0.70,
        a: 0.85,
    }
}

/// Markers (nearest pair, contacts): red.
pub fn red() -> Color {
    Color {
        r: 1.0,
        g: 0.1,
        b: 0.1,
        a: 1.0,
    }
}

/// A Foxglove timestamp of `ns` nanoseconds of replay time (saturating past 2106).
pub fn stamp(ns: u64) -> Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// A Foxglove vector.
pub fn vector(v: &V3<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// A Foxglove quaternion.
pub fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    let q = q.as_ref();
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

fn pose(iso: &Isometry3<f64>) -> Option<Pose> {
    Some(Pose {
        position: Some(vector(&iso.translation.vector)),
        orientation: Some(quaternion(&iso.rotation)),
    })
}

fn at(p: &Point3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p.coords), UnitQuaternion::identity())
}

fn point(p: &Point3<f64>) -> foxglove::messages::Point3 {
    foxglove::messages::Point3 {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

/// The rotation taking the z axis onto `d` (a half turn about x for `d` along −z).
fn z_onto(d: &V3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&V3::z(), d)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&V3::x_axis(), std::f64::consts::PI))
}

fn sphere(p: &Point3<f64>, radius: f64, color: &Color) -> SpherePrimitive {
    SpherePrimitive {
        pose: pose(&at(p)),
        size: Some(vector(&V3::repeat(2.0 * radius))),
        color: Some(*color),
    }
}

/// A cylinder of `radius` from `a` to `b`.
fn cylinder(a: &Point3<f64>, b: &Point3<f64>, radius: f64, color: &Color) -> CylinderPrimitive {
    let d = b - a;
    let mid = Point3::from((a.coords + b.coords) * 0.5);
    CylinderPrimitive {
        pose: pose(&Isometry3::from_parts(
            Translation3::from(mid.coords),
            z_onto(&d),
        )),
        size: Some(vector(&V3::new(2.0 * radius, 2.0 * radius, d.norm()))),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Some(*color),
    }
}

/// An entity holding one SSV's primitives, in `frame_id` (the SSV's coordinates are in it).
pub fn ssv_entity(
    frame_id: &str,
    id: &str,
    ssv: &Ssv,
    color: &Color,
    frame_locked: bool,
) -> SceneEntity {
    let mut e = SceneEntity {
        timestamp: Some(stamp(0)),
        frame_id: frame_id.to_string(),
        id: id.to_string(),
        lifetime: Some(Duration::new(0, 0)),
        frame_locked,
        ..SceneEntity::default()
    };
    match ssv {
        Ssv::Point(p) => e.spheres.push(sphere(&p.center, p.radius, color)),
        Ssv::Line(l) => {
            e.spheres.push(sphere(&l.a, l.radius, color));
            e.spheres.push(sphere(&l.b, l.radius, color));
            e.cylinders.push(cylinder(&l.a, &l.b, l.radius, color));
        }
        Ssv::Rect(r) => {
            let (u, v) = (r.axes[0], r.axes[1]);
            let n = u.cross(&v);
            let m = Matrix3::from_columns(&[u, v, n]);
            let iso = Isometry3::from_parts(
                Translation3::from(r.center.coords),
                UnitQuaternion::from_matrix(&m),
            );
            let (hu, hv) = (r.half_extents[0], r.half_extents[1]);
            e.cubes.push(CubePrimitive {
                pose: pose(&iso),
                size: Some(vector(&V3::new(2.0 * hu, 2.0 * hv, 2.0 * r.radius))),
                color: Some(*color),
            });
            let corner = |su: f64, sv: f64| r.center + u * (su * hu) + v * (sv * hv);
            let corners = [
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
            ];
            for i in 0..4 {
                let (a, b) = (&corners[i], &corners[(i + 1) % 4]);
                e.cylinders.push(cylinder(a, b, r.radius, color));
                e.spheres.push(sphere(a, r.radius, color));
            }
        }
    }
    e
}

/// The `nearest` entity: a red line between the witness points of `c` and a label
/// "a ↔ b 23.4 mm" at its midpoint, in `world`.
pub fn nearest_entity(ns: u64, c: &Clearance) -> SceneEntity {
    let mut entity = SceneEntity {
        timestamp: None,
        frame_id: "world".to_string(),
        id: "nearest".to_string(),
        lifetime: Some(Duration::new(0, 0)),
        frame_locked: false,
        lines: vec![LinePrimitive {
            r#type: line_primitive::Type::LineList as i32,
            pose: pose(&Isometry3::identity()),
            thickness: 3.0,
            scale_invariant: true,
            points: Vec::with_capacity(2),
            color: Some(red()),
            ..LinePrimitive::default()
        }],
        texts: vec![TextPrimitive {
            pose: None,
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: Some(red()),
            text: String::new(),
        }],
        ..SceneEntity::default()
    };
    set_nearest(&mut entity, ns, c);
    entity
}

/// Moves a [`nearest_entity`] to clearance `c` at `ns` in place: the same message as a new
/// `nearest_entity(ns, c)`, without allocating once its buffers have grown (the trace moves
/// it at every sample).
pub fn set_nearest(entity: &mut SceneEntity, ns: u64, c: &Clearance) {
    use std::fmt::Write as _;
    entity.timestamp = Some(stamp(ns));
    if let Some(line) = entity.lines.first_mut() {
        line.points.clear();
        line.points
            .extend([point(&c.witness_a), point(&c.witness_b)]);
    }
    if let Some(text) = entity.texts.first_mut() {
        let mid = Point3::from((c.witness_a.coords + c.witness_b.coords) * 0.5);
        text.pose = pose(&at(&mid));
        text.text.clear();
        // Writing into a String cannot fail.
        let _ = write!(text.text, "{} ↔ {} {:.1} mm", c.a, c.b, c.distance_m * 1e3);
    }
}

/// The `contact/<n>` entity: a red sphere (20 mm) at the contact point, in `world`.
pub fn contact_entity(ns: u64, n: usize, point_in_world: &Point3<f64>) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp(ns)),
        frame_id: "world".to_string(),
        id: format!("contact/{n}"),
        lifetime: Some(Duration::new(0, 0)),
        frame_locked: false,
        spheres: vec![sphere(point_in_world, 0.01, &red())],
        ..SceneEntity::default()
    }
}

/// Clouds with more free nodes than this are thinned onto a [`CSPACE_VOXEL_M`] grid.
pub const CSPACE_RAW_POINTS: usize = 100_000;

/// Voxel edge (m) of a thinned C-space cloud: one point (the voxel centre) per occupied voxel.
pub const CSPACE_VOXEL_M: f64 = 0.02;

/// The TCP positions of `cspace`'s free nodes as a `foxglove.PointCloud` in `world` (float32
/// x, y, z, stride 12): every node in node order up to [`CSPACE_RAW_POINTS`], else one point
/// per occupied voxel of [`CSPACE_VOXEL_M`], in voxel order.
pub fn cspace_cloud(cspace: &CSpace) -> PointCloud {
    let free = cspace
        .lattice
        .free_mask()
        .iter()
        .enumerate()
        .filter(|(_, f)| **f)
        .map(|(node, _)| cspace.tcp(node as u32));
    let points: Vec<[f64; 3]> = if cspace.lattice.free_count() <= CSPACE_RAW_POINTS {
        free.map(|p| [p.x, p.y, p.z]).collect()
    } else {
        let voxel = |x: f64| (x / CSPACE_VOXEL_M).floor() as i64;
        let cells: BTreeSet<[i64; 3]> =
            free.map(|p| [voxel(p.x), voxel(p.y), voxel(p.z)]).collect();
        cells
            .iter()
            .map(|c| c.map(|i| (i as f64 + 0.5) * CSPACE_VOXEL_M))
            .collect()
    };
    let mut data = Vec::with_capacity(points.len() * 12);
    for p in &points {
        for v in p {
            data.extend_from_slice(&(*v as f32).to_le_bytes());
        }
    }
    let f32_field = |name: &str, offset: u32| PackedElementField {
        name: name.to_string(),
        offset,
        r#type: packed_element_field::NumericType::Float32 as i32,
    };
    PointCloud {
        timestamp: Some(stamp(0)),
        frame_id: "world".to_string(),
        pose: pose(&Isometry3::identity()),
        point_stride: 12,
        fields: vec![f32_field("x", 0), f32_field("y", 4), f32_field("z", 8)],
        data: data.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{LineSsv, RectSsv};

    /// The trace moves one kept `nearest` entity from sample to sample: after moves from other
    /// clearances (longer names, farther witnesses) it must encode to the bytes of an entity
    /// made fresh for the last one (no stale points or text left behind).
    #[test]
    fn a_moved_nearest_entity_equals_a_fresh_one() {
        use prost::Message;
        let first = crate::record::fixtures::timed(0.5, 0.031).clearance;
        let mut second = first.clone();
        second.a = "R2/link6_tool_with_a_longer_name".into();
        second.witness_b = Point3::new(-3.0, 2.0, 1.0);
        let last = crate::record::fixtures::timed(1.25, 0.0224).clearance;
        let mut kept = nearest_entity(1_000, &first);
        set_nearest(&mut kept, 2_000, &second);
        set_nearest(&mut kept, 3_000, &last);
        let fresh = nearest_entity(3_000, &last);
        assert_eq!(kept.encode_to_vec(), fresh.encode_to_vec());
        let text = &fresh.texts[0].text;
        assert_eq!(text, "R1/tool ↔ R2/upper 22.4 mm");
        assert_eq!(fresh.lines[0].points.len(), 2);
    }

    /// A capsule from (0,0,0) to (0,0,-2): the cylinder's centre is the midpoint, its height
    /// the length and its axis turned onto −z (a half turn, since z onto −z has no unique
    /// shortest rotation); the spheres sit at both ends.
    #[test]
    fn a_capsule_is_a_cylinder_and_two_spheres() {
        let ssv = Ssv::Line(LineSsv {
            a: Point3::origin(),
            b: Point3::new(0.0, 0.0, -2.0),
            radius: 0.1,
        });
        let e = ssv_entity("R1/link1", "R1/s", &ssv, &arm_color(0), true);
        assert_eq!(
            (e.spheres.len(), e.cylinders.len(), e.cubes.len()),
            (2, 1, 0)
        );
        let c = &e.cylinders[0];
        let size = c.size.as_ref().expect("size");
        assert_eq!((size.x, size.y, size.z), (0.2, 0.2, 2.0));
        let p = c
            .pose
            .as_ref()
            .and_then(|p| p.position.as_ref())
            .expect("pos");
        assert_eq!((p.x, p.y, p.z), (0.0, 0.0, -1.0));
        let q = c
            .pose
            .as_ref()
            .and_then(|p| p.orientation.as_ref())
            .expect("q");
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
        let z = q * V3::z();
        assert!((z - V3::new(0.0, 0.0, -1.0)).norm() < 1e-12, "{z}");
    }

    /// A 2 × 1 rectangle swept by 0.1: the core box is 2 × 1 × 0.2, the four edge cylinders
    /// have the edge lengths 2, 1, 2, 1 and the four corner spheres sit on the corners.
    #[test]
    fn a_rectangle_is_a_rounded_slab() {
        let ssv = Ssv::Rect(RectSsv {
            center: Point3::new(1.0, 0.0, 0.0),
            axes: [V3::x(), V3::y()],
            half_extents: [1.0, 0.5],
            radius: 0.1,
        });
        let e = ssv_entity("world", "obstacle/p", &ssv, &obstacle_color(), false);
        let size = e.cubes[0].size.as_ref().expect("size");
        assert_eq!((size.x, size.y, size.z), (2.0, 1.0, 0.2));
        let lengths: Vec<f64> = e
            .cylinders
            .iter()
            .map(|c| c.size.as_ref().expect("size").z)
            .collect();
        assert_eq!(lengths, [2.0, 1.0, 2.0, 1.0]);
        let mut corners: Vec<(f64, f64)> = e
            .spheres
            .iter()
            .map(|s| {
                let p = s
                    .pose
                    .as_ref()
                    .and_then(|p| p.position.as_ref())
                    .expect("p");
                (p.x, p.y)
            })
            .collect();
        corners.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        assert_eq!(corners, [(0.0, -0.5), (0.0, 0.5), (2.0, -0.5), (2.0, 0.5)]);
    }

    /// Eight arms, eight different colours, none of them the markers' red or the obstacles'.
    #[test]
    fn arm_colors_are_distinct() {
        let mut all: Vec<[u64; 3]> = (0..8)
            .map(arm_color)
            .chain([red(), obstacle_color()])
            .map(|c| [c.r.to_bits(), c.g.to_bits(), c.b.to_bits()])
            .collect();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), 10);
    }
}
